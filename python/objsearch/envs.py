"""Gymnasium environments over the objsearch simulator.

:class:`SearchEnv` is the decision level, as BBDPS's DQN sees it (paper
Sec. III-C d): the observation is the belief tensor ``T_t``
(``Box(0, 255, (C, H, W), uint8)``: target posterior, entropy, occupancy and
robot planes, ``x * 255``), the action a goal cell (``Discrete(H * W)``,
row-major ``y * W + x``), and ``info["action_mask"]`` marks the admissible
cluster centroids (the convention of sb3-contrib's MaskablePPO, which also
reads :meth:`SearchEnv.action_masks`). ``step`` runs motion primitives until
the searcher needs its next goal, the target is declared, or the horizon
``0.75 |F|`` ends the episode. Reward ``r_t = -0.01 * n_prim + 1_succ``
(Sec. III-C d); ``terminated`` when the searcher declares the target (a
success within 1 m, else a false declaration), ``truncated`` at the horizon.

An action that is not an admissible centroid is moved to the nearest
admissible one (Euclidean, in cells) and ``info["snapped"]`` says so: a
random ``action_space.sample()`` is a valid step, as Gymnasium's checker
expects; masked policies never see it.

:class:`DriveEnv` is the primitive level: the caller drives
(``Discrete(3)``: forward 0.25 m, turn left 30 deg, turn right 30 deg) and the
core keeps the belief; the observation is a dict of the same tensor and the
pose, ``info["suggested"]`` the searcher's own primitive (PCSS's path
following).

``reset(seed=)`` is deterministic: the seed fixes the start (a reachable cell,
a heading, the target class among the world's training targets unless
``target=`` names one) and every sensor draw. ``options={"eval_index": i,
"eval_seed": s}`` starts at episode ``i`` of the evaluation protocol instead
(the start ``objsearch eval --seed s`` gives every method).
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _objsearch

#: Bound of the pose's x and y in the observation space, metres.
_FAR = 1.0e4

#: Tries of a training draw whose episode ends before its first decision.
_RESETS = 16


class _Base(gym.Env):
    metadata: Dict[str, Any] = {"render_modes": []}

    def _setup(self, info: Tuple[str, int, int, int, int, float]) -> None:
        name, width, height, free, horizon, resolution = info
        self.world_name = name
        self.width, self.height = int(width), int(height)
        self.free_cells, self.horizon, self.resolution = int(free), int(horizon), float(resolution)

    def _starts(self, seed: Optional[int], options: Optional[Dict[str, Any]]):
        """The arguments of the simulator's reset: eval start or a draw."""
        super().reset(seed=seed)
        options = options or {}
        if "eval_index" in options:
            yield (int(options.get("eval_seed", 2024)), None, int(options["eval_index"]))
            return
        for _ in range(_RESETS):
            yield (int(self.np_random.integers(0, 2**63 - 1)), self.target, None)

    def close(self) -> None:
        self._env.close()


class SearchEnv(_Base):
    """The decision-level environment (see the module doc).

    ``world``: ``office``, ``apartment``, ``generated:SEED`` or a ROS map
    ``.yaml``; ``target``: a COCO class name (default: the world's training
    targets, drawn per episode); ``channels``: 4 (the paper's tensor) or 5
    (with the geodesic-distance plane); ``calibration``, ``object_seed``,
    ``resolution``, ``config`` (a search configuration TOML): as the CLI's
    options.
    """

    def __init__(
        self,
        world: str = "office",
        *,
        target: Optional[str] = None,
        channels: int = 4,
        calibration: Optional[str] = None,
        object_seed: int = 0,
        resolution: Optional[float] = None,
        config: Optional[str] = None,
    ) -> None:
        from . import _options

        self.target = target
        self._env = _objsearch.SearchEnv(
            world, channels=channels, **_options(calibration, object_seed, resolution, config)
        )
        self._setup(self._env.info())
        self.channels = channels
        shape = (channels, self.height, self.width)
        self.observation_space = spaces.Box(0, 255, shape, np.uint8)
        self.action_space = spaces.Discrete(self.width * self.height)
        self._obs = np.zeros(shape, np.uint8)
        self._admissible: List[int] = []
        self._result: Optional[Dict[str, Any]] = None

    def _observe(self, state) -> None:
        tensor, admissible = state
        self._obs = np.frombuffer(tensor, np.uint8).reshape(self.observation_space.shape).copy()
        self._admissible = list(admissible)

    def action_masks(self) -> np.ndarray:
        """The admissible goal cells of the current state, ``(H * W,)`` bool."""
        mask = np.zeros(self.width * self.height, dtype=bool)
        mask[self._admissible] = True
        return mask

    def _info(self) -> Dict[str, Any]:
        return {"action_mask": self.action_masks(), "admissible": list(self._admissible)}

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        self._result = None
        for s, target, index in self._starts(seed, options):
            state = self._env.reset(s, target, index)
            if state is not None:
                self._observe(state)
                return self._obs.copy(), self._info()
        raise RuntimeError(
            f"{self.world_name}: every start tried ended before its first decision"
        )

    def snap(self, action: int) -> int:
        """The admissible centroid nearest to cell ``action`` (itself if it is one)."""
        if action in self._admissible:
            return action
        cells = np.asarray(self._admissible)
        ax, ay = action % self.width, action // self.width
        d = (cells % self.width - ax) ** 2 + (cells // self.width - ay) ** 2
        return int(cells[int(np.argmin(d))])

    def step(self, action):
        if not self._admissible:
            raise RuntimeError("step before reset, or after the episode ended")
        a = int(action)
        goal = self.snap(a)
        state, reward = self._env.step(goal)
        info: Dict[str, Any] = {"goal": goal, "snapped": goal != a}
        if state is not None:
            self._observe(state)
            info.update(self._info())
            return self._obs.copy(), float(reward), False, False, info
        import json

        self._result = self._env.result()
        self._admissible = []
        info.update(
            {"action_mask": self.action_masks(), "admissible": [], "outcome": self._result["outcome"],
             "result": self._result}
        )
        truncated = self._result["outcome"] == "gave_up"
        return self._obs.copy(), float(reward), not truncated, truncated, info


class DriveEnv(_Base):
    """The primitive-level environment (see the module doc); options as
    :class:`SearchEnv` (four planes)."""

    PRIMITIVES = ("move_forward", "turn_left", "turn_right")

    def __init__(
        self,
        world: str = "office",
        *,
        target: Optional[str] = None,
        calibration: Optional[str] = None,
        object_seed: int = 0,
        resolution: Optional[float] = None,
        config: Optional[str] = None,
    ) -> None:
        from . import _options

        self.target = target
        self._env = _objsearch.DriveEnv(world, **_options(calibration, object_seed, resolution, config))
        self._setup(self._env.info())
        shape = (4, self.height, self.width)
        self.observation_space = spaces.Dict(
            {
                "belief": spaces.Box(0, 255, shape, np.uint8),
                # x, y in metres (map frame), yaw in radians.
                "pose": spaces.Box(
                    np.array([-_FAR, -_FAR, -np.pi], np.float32),
                    np.array([_FAR, _FAR, np.pi], np.float32),
                ),
            }
        )
        self.action_space = spaces.Discrete(3)
        self._obs = {"belief": np.zeros(shape, np.uint8), "pose": np.zeros(3, np.float32)}
        self._live = False
        self._suggested = 0

    def _observe(self, frame) -> Dict[str, Any]:
        tensor, pose, detections, suggested = frame
        self._obs = {
            "belief": np.frombuffer(tensor, np.uint8).reshape(4, self.height, self.width).copy(),
            "pose": np.asarray(pose, dtype=np.float32),
        }
        self._suggested = int(suggested)
        return {"detections": int(detections), "suggested": self._suggested}

    def _copy(self) -> Dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._obs.items()}

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        for s, target, index in self._starts(seed, options):
            frame = self._env.reset(s, target, index)
            if frame is not None:
                self._live = True
                info = self._observe(frame)
                return self._copy(), info
        raise RuntimeError(f"{self.world_name}: every start tried ended at its first frame")

    def step(self, action):
        if not self._live:
            raise RuntimeError("step before reset, or after the episode ended")
        frame, reward = self._env.step(int(action))
        if frame is not None:
            info = self._observe(frame)
            return self._copy(), float(reward), False, False, info
        import json

        self._live = False
        result = self._env.result()
        truncated = result["outcome"] == "gave_up"
        info = {"outcome": result["outcome"], "result": result}
        return self._copy(), float(reward), not truncated, truncated, info


def register_envs() -> None:
    """Register the environments with Gymnasium (done on import)."""
    specs = {
        "objsearch/Office-v0": ("objsearch.envs:SearchEnv", {"world": "office"}),
        "objsearch/Apartment-v0": ("objsearch.envs:SearchEnv", {"world": "apartment"}),
        "objsearch/RosMap-v0": ("objsearch.envs:RosMapEnv", {}),
        "objsearch/Generated-v0": ("objsearch.envs:GeneratedEnv", {}),
        "objsearch/Drive-v0": ("objsearch.envs:DriveEnv", {}),
    }
    for env_id, (entry, kwargs) in specs.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry, kwargs=kwargs)


def RosMapEnv(yaml: str, **kwargs: Any) -> SearchEnv:
    """``objsearch/RosMap-v0``: a ROS ``map_server`` map (``yaml=`` path)."""
    return SearchEnv(str(yaml), **kwargs)


def GeneratedEnv(map_seed: int = 1, **kwargs: Any) -> SearchEnv:
    """``objsearch/Generated-v0``: the procedural floor plan ``map_seed``
    (``objsearch generate``'s)."""
    return SearchEnv(f"generated:{int(map_seed)}", **kwargs)


__all__: Sequence[str] = ("SearchEnv", "DriveEnv", "RosMapEnv", "GeneratedEnv", "register_envs")
