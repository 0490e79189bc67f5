"""A tree-search peer: pomdp-py's POUCT (Silver & Veness 2010) choosing the
cluster goal, with a histogram belief of its own over the target's cell.

It runs as an external :class:`objsearch.Method` through
:func:`objsearch.evaluate`, so it searches from the same shared starts, with
the same searcher, planner, perception and stopping rule as RWS / PCSS /
BBUMS / BBDPS; only the goal choice is its own. Needs ``pip install
pomdp-py``.

**Belief** (its own, not the core's Dirichlet): a histogram over the grid's
candidate cells, uniform at the start, updated every frame from the same
detections the core fuses (:class:`objsearch.Frame`): each visible candidate
cell without a detection is multiplied by ``1 - p_d(rho)``, the miss
probability at range ``rho`` (``p_d = p_max * max(0, 1 - rho / range)``), and
the cell a detection lands in by ``1 + gain * p``, ``p`` its calibrated
target probability.

**Planning model** (per decision, a fresh tree): the state is (robot cell,
target cell, seen); an action is an admissible centroid; going there costs
``cost_per_m`` per metre (straight line) and sees the target with
probability ``p_see`` if it lies within ``view_m`` of the centroid
(observation: seen or not); seeing it pays 1 and ends. POUCT samples the
target from ``particles`` draws of the histogram and runs ``num_sims``
simulations of depth ``max_depth`` (deterministic per episode and decision:
the draws are seeded and one tree is planned at a time).
"""

from __future__ import annotations

import math
import random
import threading
import time
from dataclasses import dataclass, field
from typing import Dict, List, Tuple

import numpy as np

from . import Frame, Method


@dataclass
class POUCTConfig:
    """The peer's parameters (its own choices; the paper has no POUCT)."""

    #: Simulations per decision.
    num_sims: int = 300
    #: Tree depth (goals ahead).
    max_depth: int = 4
    #: Discount per goal.
    discount: float = 0.95
    #: UCB1 exploration constant.
    exploration: float = 1.0
    #: Target draws from the histogram per decision.
    particles: int = 256
    #: Reward per metre travelled (about 4 primitives of 0.01 per metre).
    cost_per_m: float = 0.05
    #: A centroid sees targets within this distance, metres.
    view_m: float = 2.5
    #: ... with this probability.
    p_see: float = 0.85
    #: Belief update: detection probability at range 0, and the range where it reaches 0.
    p_max: float = 0.5
    range_m: float = 5.0
    #: Belief update: weight gain of a detection's cell per unit of target probability.
    gain: float = 9.0
    #: Grid resolution, metres (the built-in worlds' and generated maps').
    resolution: float = 0.30


class POUCTMethod(Method):
    """POUCT over the admissible centroids with its own histogram belief."""

    name = "pouct"

    def __init__(self, config: POUCTConfig = POUCTConfig(), seed: int = 0) -> None:
        import pomdp_py  # noqa: F401  (fail early if it is missing)

        self.cfg = config
        self.seed = seed
        self._log_w: Dict[Tuple[int, int], np.ndarray] = {}
        self._decisions: Dict[Tuple[int, int], int] = {}
        self._lock = threading.Lock()
        #: Planning time of every decision, seconds.
        self.plan_times: List[float] = []

    # -- belief ---------------------------------------------------------

    def _belief(self, episode) -> np.ndarray:
        if episode not in self._log_w:
            self._log_w[episode] = np.zeros(1 << 16, dtype=np.float64)
        return self._log_w[episode]

    def observe(self, episode, frame: Frame) -> None:
        c = self.cfg
        log_w = self._belief(episode)
        hit = {cell for cell, _ in frame.detections}
        if len(frame.visible):
            miss = np.array([v not in hit for v in frame.visible.tolist()], dtype=bool)
            p_d = c.p_max * np.clip(1.0 - frame.ranges / c.range_m, 0.0, 1.0)
            np.add.at(log_w, frame.visible[miss], np.log1p(-p_d[miss]))
        for cell, p in frame.detections:
            log_w[cell] += math.log1p(c.gain * p)

    def finish(self, episode) -> None:
        self._log_w.pop(episode, None)
        self._decisions.pop(episode, None)

    # -- planning -------------------------------------------------------

    def decide(self, episode, obs: np.ndarray, mask: np.ndarray) -> int:
        import pomdp_py

        c = self.cfg
        _, h, w = obs.shape
        goals = np.flatnonzero(mask)
        if len(goals) == 1:
            return int(goals[0])
        # Candidate cells carry a posterior (plane 0) or an entropy (plane 1).
        cand = np.flatnonzero((obs[0].ravel() > 0) | (obs[1].ravel() > 0))
        log_w = self._belief(episode)[: h * w][cand]
        p = np.exp(log_w - log_w.max())
        p /= p.sum()
        robot = int(np.argmax(obs[3].ravel()))
        n = self._decisions.get(episode, 0)
        self._decisions[episode] = n + 1
        key = (self.seed * 1_000_003 + episode[0]) * 1_000_003 + episode[1]
        rng = np.random.default_rng([key, n])
        targets = rng.choice(cand, size=c.particles, p=p).tolist()
        model = _Model(w, goals.tolist(), c)
        particles = [_State(robot, t, False) for t in targets]
        agent = pomdp_py.Agent(
            pomdp_py.Particles(particles), model.policy, model.transition, model.observation, model.reward
        )
        planner = pomdp_py.POUCT(
            max_depth=c.max_depth,
            discount_factor=c.discount,
            num_sims=c.num_sims,
            exploration_const=c.exploration,
            rollout_policy=model.policy,
        )
        with self._lock:  # POUCT draws from `random`: one tree at a time, seeded
            random.seed(int(rng.integers(0, 2**62)))
            t0 = time.perf_counter()
            action = planner.plan(agent)
            self.plan_times.append(time.perf_counter() - t0)
        return int(action.cell)


# -- the planning model (pomdp-py classes) ----------------------------------


def _State(robot: int, target: int, seen: bool):
    """A planning state: (robot cell, target cell, seen)."""
    return _state_class()(robot, target, seen)


_STATE = None


def _state_class():
    global _STATE
    if _STATE is None:
        import pomdp_py

        class State(pomdp_py.State):
            __slots__ = ("robot", "target", "seen")

            def __init__(self, robot: int, target: int, seen: bool) -> None:
                self.robot, self.target, self.seen = robot, target, seen

            def __hash__(self) -> int:
                return hash((self.robot, self.target, self.seen))

            def __eq__(self, other) -> bool:
                return (self.robot, self.target, self.seen) == (other.robot, other.target, other.seen)

        _STATE = State
    return _STATE


@dataclass
class _Model:
    width: int
    goals: List[int]
    cfg: POUCTConfig
    policy: object = field(init=False)
    transition: object = field(init=False)
    observation: object = field(init=False)
    reward: object = field(init=False)

    def __post_init__(self) -> None:
        import pomdp_py

        width, cfg = self.width, self.cfg
        actions = [_goal_action(pomdp_py, g) for g in self.goals]
        seen_obs, none_obs = pomdp_py.SimpleObservation(True), pomdp_py.SimpleObservation(False)
        view2 = (cfg.view_m / cfg.resolution) ** 2

        def dist_m(a: int, b: int) -> float:
            return math.hypot(a % width - b % width, a // width - b // width) * cfg.resolution

        class Transition(pomdp_py.TransitionModel):
            def sample(self, state, action):
                if state.seen:
                    return state
                g, t = action.cell, state.target
                near = (g % width - t % width) ** 2 + (g // width - t // width) ** 2 <= view2
                return _State(g, t, near and random.random() < cfg.p_see)

        class Observation(pomdp_py.ObservationModel):
            def sample(self, next_state, action):
                return seen_obs if next_state.seen else none_obs

            def probability(self, observation, next_state, action):
                return 1.0 if observation.data == next_state.seen else 0.0

        class Reward(pomdp_py.RewardModel):
            def sample(self, state, action, next_state):
                if state.seen:
                    return 0.0
                r = -cfg.cost_per_m * dist_m(state.robot, action.cell)
                return r + (1.0 if next_state.seen else 0.0)

        class Policy(pomdp_py.RolloutPolicy):
            def get_all_actions(self, state=None, history=None):
                return actions

            def rollout(self, state, history=None):
                return random.choice(actions)

            def sample(self, state):
                return random.choice(actions)

        self.policy, self.transition = Policy(), Transition()
        self.observation, self.reward = Observation(), Reward()


_GOAL = None


def _goal_action(pomdp_py, cell: int):
    """A planning action: go to centroid ``cell``."""
    global _GOAL
    if _GOAL is None:

        class Goal(pomdp_py.Action):
            def __init__(self, cell: int) -> None:
                self.cell = cell

            def __hash__(self) -> int:
                return hash(self.cell)

            def __eq__(self, other) -> bool:
                return isinstance(other, Goal) and other.cell == self.cell

            def __repr__(self) -> str:
                return f"goto({self.cell})"

        _GOAL = Goal
    return _GOAL(cell)
