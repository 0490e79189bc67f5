"""objsearch from Python: the simulator, the evaluation protocol and the int8
weights format of the Rust workspace (no second implementation: every call
goes to the same library code the ``objsearch`` CLI runs).

- Gymnasium environments, registered on import: ``objsearch/Office-v0``,
  ``objsearch/Apartment-v0``, ``objsearch/RosMap-v0`` (``yaml=``),
  ``objsearch/Generated-v0`` (``map_seed=``) at the decision level (the DQN's
  view, :class:`objsearch.envs.SearchEnv`), and ``objsearch/Drive-v0``
  (``world=``) at the primitive level (:class:`objsearch.envs.DriveEnv`).
- :func:`evaluate`: the paper's protocol (``objsearch eval``), with Python
  callables as methods beside the built-in ones.
- :func:`export_int8`, :func:`load_float_weights`, :func:`q_values`: float
  weights from NumPy to the project's int8 ``.bin`` (the same calibration and
  checks as ``objsearch export``), and Q values of either form.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _objsearch

__version__ = _objsearch.__version__

#: Default eval seed and episodes (the CLI's).
DEFAULT_SEED = 2024
DEFAULT_EPISODES = 100

#: A policy callable: ``(obs, mask) -> goal cell``. ``obs`` is the belief
#: tensor ``(C, H, W)`` uint8, ``mask`` the admissible cells ``(H*W,)`` bool.
Policy = Callable[[np.ndarray, np.ndarray], int]


def data_dir() -> Path:
    """The committed weights and calibration this build embeds (the library's
    built-in defaults, which every call uses unless told otherwise), written
    once to a cache folder (``$OBJSEARCH_DATA`` if set): ``weights/`` and
    ``config/calibration.json`` as in the repository."""
    env = os.environ.get("OBJSEARCH_DATA")
    if env:
        return Path(env)
    files = _objsearch.data_files()
    digest = hashlib.sha256()
    for name, data in files:
        digest.update(name.encode())
        digest.update(data)
    root = Path(tempfile.gettempdir()) / f"objsearch-data-{__version__}-{digest.hexdigest()[:12]}"
    for name, data in files:
        path = root / name
        if path.exists() and path.read_bytes() == data:
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + f".{os.getpid()}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, path)
    return root


def _options(
    calibration: Optional[Union[str, Path]] = None,
    object_seed: int = 0,
    resolution: Optional[float] = None,
    config: Optional[Union[str, Path]] = None,
) -> Dict[str, Any]:
    """Keyword arguments shared by every simulating call of the extension
    (the CLI's ``--calibration``, ``--object-seed``, ``--resolution``,
    ``--config``; ``None``: the library's defaults)."""
    return {
        "calibration": None if calibration is None else str(calibration),
        "object_seed": int(object_seed),
        "resolution": None if resolution is None else float(resolution),
        "config": None if config is None else str(config),
    }


@dataclass
class Frame:
    """One camera frame as a :class:`Method` observes it: the core's own
    perception of the simulated detections (paper Sec. III-A), in grid
    cells (row-major ``y * W + x``)."""

    #: ``(x, y, yaw)``, metres and radians, map frame.
    pose: Tuple[float, float, float]
    #: Candidate cells in the camera's view (where background evidence goes).
    visible: np.ndarray
    #: Camera distance to each visible cell, metres.
    ranges: np.ndarray
    #: ``(cell, p)``: each detection's candidate cell and its calibrated
    #: probability of the target class.
    detections: List[Tuple[int, float]]


class Method:
    """A Python method with a state of its own, for :func:`evaluate`.

    Episodes of an evaluation run in parallel, so every call names its
    episode, ``(world_index, episode_index)``; keep one state per episode.
    Override :meth:`decide`; override :meth:`observe` to see every frame
    (e.g. to keep a belief of your own) and :meth:`finish` to drop an
    episode's state. ``name`` is the method's name in the tables.
    """

    name: str = "python"

    def decide(self, episode: Tuple[int, int], obs: np.ndarray, mask: np.ndarray) -> int:
        """The goal cell for belief tensor ``obs`` ``(C, H, W)`` uint8 and the
        admissible-centroid mask ``(H * W,)`` bool."""
        raise NotImplementedError

    def observe(self, episode: Tuple[int, int], frame: Frame) -> None:
        """Every frame of ``episode``, before the searcher's step."""

    def finish(self, episode: Tuple[int, int]) -> None:
        """``episode`` ended."""


class _Method:
    """What the Rust side calls: bytes and cells in, NumPy out to the user's
    callable or :class:`Method`."""

    def __init__(self, m: Union[Policy, Method]) -> None:
        self.m = m
        self.is_method = isinstance(m, Method)
        self.wants_frames = self.is_method and type(m).observe is not Method.observe

    def decide(self, key, tensor: bytes, width: int, height: int, channels: int, admissible: List[int]) -> int:
        # A writable copy: the policy may keep or change it.
        obs = np.frombuffer(tensor, dtype=np.uint8).reshape(channels, height, width).copy()
        mask = np.zeros(width * height, dtype=bool)
        mask[admissible] = True
        if self.is_method:
            return int(self.m.decide(tuple(key), obs, mask))
        return int(self.m(obs, mask))

    def observe(self, key, pose, visible, detections) -> None:
        cells = np.fromiter((c for c, _ in visible), dtype=np.int64, count=len(visible))
        ranges = np.fromiter((r for _, r in visible), dtype=np.float32, count=len(visible))
        frame = Frame(tuple(pose), cells, ranges, [(int(c), float(p)) for c, p in detections])
        self.m.observe(tuple(key), frame)

    def finish(self, key) -> None:
        if self.is_method:
            self.m.finish(tuple(key))


_INT = ("episode", "primitives", "decisions", "dropped")
_FLOAT = ("distance_m", "shortest_m", "spl")


def _row(r: Dict[str, str]) -> Dict[str, Any]:
    """A row of ``episodes.csv`` (as ``csv.DictReader`` reads it) with its
    numbers converted: what :func:`evaluate` returns per episode."""
    out: Dict[str, Any] = dict(r)
    for k in _INT:
        out[k] = int(r[k])
    for k in _FLOAT:
        out[k] = float(r[k])
    out["found_cell"] = int(r["found_cell"]) if r["found_cell"] else None
    return out


#: ``objsearch eval`` options ``args`` may still name, and their keywords.
_EVAL_ARGS = {
    "--brain": "brain",
    "--board": "board",
    "--elf": "elf",
    "--link-faults": "link_faults",
    "--config": "config",
    "--out": "out",
    "--target": "target",
    "--weights": "weights",
    "--calibration": "calibration",
    "--object-seed": "object_seed",
    "--resolution": "resolution",
}


def _eval_args(args: Sequence[str]) -> Dict[str, str]:
    """``args`` (``objsearch eval`` options, ``--name value``) as keywords."""
    out: Dict[str, str] = {}
    items = [str(a) for a in args]
    i = 0
    while i < len(items):
        token = name = items[i]
        value = None
        if "=" in name:
            name, value = name.split("=", 1)
        elif i + 1 < len(items):
            value = items[i + 1]
            i += 1
        if name not in _EVAL_ARGS or value is None:
            raise ValueError(f"args: {token!r}: not an option evaluate takes ({', '.join(_EVAL_ARGS)})")
        out[_EVAL_ARGS[name]] = value
        i += 1
    return out


MethodLike = Union[str, Policy, "Method", Tuple[str, Policy]]


def evaluate(
    worlds: Optional[Sequence[str]] = None,
    methods: Optional[Sequence[MethodLike]] = None,
    episodes: int = DEFAULT_EPISODES,
    seed: int = DEFAULT_SEED,
    *,
    weights: Optional[Union[str, Path]] = None,
    calibration: Optional[Union[str, Path]] = None,
    config: Optional[Union[str, Path]] = None,
    target: Optional[str] = None,
    object_seed: int = 0,
    resolution: Optional[float] = None,
    channels: int = 4,
    brain: str = "native",
    board: Optional[str] = None,
    link_faults: Optional[float] = None,
    out: Optional[Union[str, Path]] = None,
    force: bool = False,
    threads: Optional[int] = None,
    args: Sequence[str] = (),
) -> Dict[str, Any]:
    """Run the paper's evaluation protocol, as ``objsearch eval`` does.

    ``worlds``: ``office``, ``apartment``, ``generated:SEED``, a ROS map
    ``.yaml`` or a folder of them (default: office and apartment).
    ``methods``: CLI method names (``rws``, ``pcss``, ``bbums``,
    ``bbums-ratio``, ``bbdps``, ``bbdps-float``, ``bbdps-general``, ...) and
    Python callables ``f(obs, mask) -> cell`` (or ``(name, f)``), in table
    order; default: the CLI's. A :class:`Method` object is a callable with a
    state of its own per episode, which may observe every frame. A callable decides in BBDPS's place: at every
    decision it sees the belief tensor ``(channels, H, W)`` uint8 and the mask
    of admissible centroids, and returns one of them; the searcher then goes
    there, so it runs on the same 100 shared starts and seeds as every method.
    ``weights`` / ``calibration`` default to the committed files, built in
    (``$OBJSEARCH_WEIGHTS`` / ``$OBJSEARCH_CALIBRATION`` if set);
    ``config``: a search configuration TOML (``objsearch config --print``;
    default ``$OBJSEARCH_CONFIG``, else the paper's values); ``brain``,
    ``board``, ``link_faults``: as the CLI's; ``out``: also write
    ``results.json`` and ``episodes.csv`` there (refused if they exist,
    unless ``force``); ``threads``: worker threads
    (default: one per core; results do not depend on it); ``args``: further
    ``objsearch eval`` options among those keywords (``["--brain", "firmware"]``).

    Returns ``results.json`` as a dict, with ``"episodes"``: the rows of
    ``episodes.csv`` as dicts (numbers converted).
    """
    kw: Dict[str, Any] = dict(_options(calibration, object_seed, resolution, config))
    kw.update(target=target, brain=brain, board=board, force=force)
    kw.update(link_faults=None if link_faults is None else float(link_faults))
    kw.update(weights=None if weights is None else str(weights), out=None if out is None else str(out))
    for k, v in _eval_args(args).items():
        kw[k] = {"object_seed": int, "link_faults": float, "resolution": float}.get(k, str)(v)
    names: List[str] = []
    externals = []
    for i, m in enumerate(methods or []):
        if isinstance(m, str):
            names.append(m)
            continue
        if isinstance(m, tuple):
            name, f = m
        elif isinstance(m, Method):
            name, f = m.name, m
        elif callable(m):
            name, f = getattr(m, "__name__", f"python-{i}"), m
        else:
            raise TypeError(f"methods[{i}]: a method name, a callable or (name, callable), not {m!r}")
        if not (callable(f) or isinstance(f, Method)):
            raise TypeError(f"methods[{i}]: {f!r} is not callable")
        externals.append((i, str(name), _Method(f), int(channels)))
    result, rows = _objsearch.evaluate(
        worlds=[str(w) for w in worlds or []],
        methods=names,
        externals=externals,
        defaults=methods is None,
        episodes=int(episodes),
        seed=int(seed),
        threads=None if threads is None else int(threads),
        **kw,
    )
    result["episodes"] = rows
    return result


def layer_shapes(channels: int = 4) -> List[Tuple[int, int, int, int]]:
    """Per layer ``(cout, cin, k, dilation)`` of the project's network."""
    return [tuple(s) for s in _objsearch.layer_shapes(channels)]


Layers = Sequence[Tuple[np.ndarray, np.ndarray]]


def _float_layers(layers: Layers) -> Tuple[int, List[List[float]], List[List[float]]]:
    """Float weights ``[(w[cout, cin, k, k], b[cout]), ...]`` as
    ``(channels, w, b)`` with each layer flattened, checked against the
    architecture layer by layer."""
    if not layers:
        raise ValueError("no layers")
    channels = int(np.asarray(layers[0][0]).shape[1]) if np.asarray(layers[0][0]).ndim == 4 else -1
    if channels not in (4, 5):
        raise ValueError(f"layer 0: w must be (cout, 4 or 5, k, k), got shape {np.asarray(layers[0][0]).shape}")
    shapes = layer_shapes(channels)
    if len(layers) != len(shapes):
        raise ValueError(f"{len(layers)} layers; the network has {len(shapes)}")
    ws, bs = [], []
    for i, ((w, b), (cout, cin, k, _)) in enumerate(zip(layers, shapes)):
        w, b = np.asarray(w, dtype=np.float32), np.asarray(b, dtype=np.float32)
        if w.shape != (cout, cin, k, k):
            raise ValueError(f"layer {i}: w has shape {w.shape}, expected {(cout, cin, k, k)}")
        if b.shape != (cout,):
            raise ValueError(f"layer {i}: b has shape {b.shape}, expected {(cout,)}")
        if not (np.isfinite(w).all() and np.isfinite(b).all()):
            raise ValueError(f"layer {i}: non-finite weight")
        ws.append([float(x) for x in w.ravel()])
        bs.append([float(x) for x in b])
    return channels, ws, bs


def _float_json(layers: Layers) -> str:
    """Float weights as the store's float JSON (``*.float.json``)."""
    channels, ws, bs = _float_layers(layers)
    return json.dumps({"channels": channels, "w": ws, "b": bs})


def load_float_weights(path: Union[str, Path]) -> List[Tuple[np.ndarray, np.ndarray]]:
    """A ``*.float.json`` of the weights store as ``[(w, b), ...]`` float32
    arrays, ``w`` shaped ``(cout, cin, k, k)``."""
    net = json.loads(Path(path).read_text())
    shapes = layer_shapes(int(net["channels"]))
    return [
        (np.asarray(w, dtype=np.float32).reshape(cout, cin, k, k), np.asarray(b, dtype=np.float32))
        for w, b, (cout, cin, k, _) in zip(net["w"], net["b"], shapes)
    ]


def export_int8(
    layers: Layers,
    out_dir: Union[str, Path],
    world: str = "office",
    *,
    calibration_episodes: int = 200,
    seed: int = 1,
    calibration: Optional[Union[str, Path]] = None,
    object_seed: int = 0,
    resolution: Optional[float] = None,
    config: Optional[Union[str, Path]] = None,
) -> Path:
    """Quantise float weights (NumPy, the project's architecture) into the
    project's int8 ``.bin`` for ``world``, exactly as ``objsearch export``:
    activation scales calibrated on ``calibration_episodes`` greedy episodes
    of the world's training targets (seeds from ``seed``), the same checks,
    written as ``<out_dir>/<world's weights name>.bin`` so that
    ``evaluate(..., weights=out_dir, methods=["bbdps"])`` and the firmware
    load it. ``world="general"``: the general network, calibrated on the first
    eight of its generated training maps as ``objsearch export --general``
    does, written as ``<out_dir>/general.bin`` with ``general.float.json``.
    Returns the path."""
    channels, ws, bs = _float_layers(layers)
    path, _, _ = _objsearch.export_int8(
        channels,
        ws,
        bs,
        str(out_dir),
        world,
        episodes=int(calibration_episodes),
        seed=int(seed),
        **_options(calibration, object_seed, resolution, config),
    )
    return Path(path)


def q_values(weights: Union[str, Path], obs: np.ndarray, cells: Sequence[int]) -> np.ndarray:
    """Q at ``cells`` for a belief tensor ``obs`` ``(C, H, W)`` uint8, from an
    int8 ``.bin`` (the core's engine, as the MCU runs it) or a
    ``.float.json`` (the float reference)."""
    obs = np.ascontiguousarray(obs, dtype=np.uint8)
    if obs.ndim != 3:
        raise ValueError(f"obs must be (C, H, W), got shape {obs.shape}")
    _, h, w = obs.shape
    p = Path(weights)
    cells = [int(c) for c in cells]
    if p.name.endswith(".float.json"):
        q = _objsearch.q_float(str(p), obs.tobytes(), w, h, cells)
    else:
        q = _objsearch.q_int8(p.read_bytes(), obs.tobytes(), w, h, cells)
    return np.asarray(q, dtype=np.float32)


from .envs import DriveEnv, SearchEnv, register_envs  # noqa: E402

register_envs()

__all__ = [
    "DriveEnv",
    "Frame",
    "Method",
    "SearchEnv",
    "data_dir",
    "evaluate",
    "export_int8",
    "layer_shapes",
    "load_float_weights",
    "q_values",
    "register_envs",
]
