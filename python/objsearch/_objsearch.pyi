"""Types of the Rust extension (python/src/lib.rs). Private to the package:
use the functions and classes of ``objsearch`` instead."""

from typing import Any, Dict, List, Optional, Sequence, Tuple

__version__: str

_Info = Tuple[str, int, int, int, int, float]  # name, width, height, free cells, horizon, resolution
_State = Tuple[bytes, List[int]]  # tensor (C*H*W bytes), admissible cells
_Frame = Tuple[bytes, Tuple[float, float, float], int, int]  # tensor, pose, detections, suggested primitive

class SearchEnv:
    def __init__(
        self,
        world: str,
        *,
        channels: int = 4,
        config: Optional[str] = None,
        calibration: Optional[str] = None,
        object_seed: int = 0,
        resolution: Optional[float] = None,
    ) -> None: ...
    def info(self) -> _Info: ...
    def reset(self, seed: int, target: Optional[str] = None, eval_index: Optional[int] = None) -> Optional[_State]: ...
    def step(self, goal: int) -> Tuple[Optional[_State], float]: ...
    def result(self) -> Optional[Dict[str, Any]]: ...
    def close(self) -> None: ...

class DriveEnv:
    def __init__(
        self,
        world: str,
        *,
        config: Optional[str] = None,
        calibration: Optional[str] = None,
        object_seed: int = 0,
        resolution: Optional[float] = None,
    ) -> None: ...
    def info(self) -> _Info: ...
    def reset(self, seed: int, target: Optional[str] = None, eval_index: Optional[int] = None) -> Optional[_Frame]: ...
    def step(self, primitive: int) -> Tuple[Optional[_Frame], float]: ...
    def result(self) -> Optional[Dict[str, Any]]: ...
    def close(self) -> None: ...

def evaluate(
    *,
    worlds: Sequence[str],
    methods: Sequence[str],
    externals: Sequence[Tuple[int, str, Any, int]],
    defaults: bool,
    episodes: int,
    seed: int,
    weights: Optional[str] = None,
    config: Optional[str] = None,
    calibration: Optional[str] = None,
    target: Optional[str] = None,
    object_seed: int = 0,
    resolution: Optional[float] = None,
    brain: str = "native",
    board: str = "f405",
    elf: Optional[str] = None,
    link_faults: float = 0.0,
    out: Optional[str] = None,
    threads: Optional[int] = None,
) -> Tuple[Dict[str, Any], List[Dict[str, Any]]]: ...
def layer_shapes(channels: int) -> List[Tuple[int, int, int, int]]: ...
def export_int8(
    channels: int,
    w: Sequence[Sequence[float]],
    b: Sequence[Sequence[float]],
    out_dir: str,
    world: str,
    *,
    episodes: int,
    seed: int,
    config: Optional[str] = None,
    calibration: Optional[str] = None,
    object_seed: int = 0,
    resolution: Optional[float] = None,
) -> Tuple[str, int, int]: ...
def q_int8(weights: bytes, tensor: bytes, width: int, height: int, cells: Sequence[int]) -> List[float]: ...
def q_float(path: str, tensor: bytes, width: int, height: int, cells: Sequence[int]) -> List[float]: ...
def data_files() -> List[Tuple[str, bytes]]: ...
def default_resolution() -> float: ...
