"""The Gymnasium environments: registration, the checker, determinism, and
that they are the simulator's (a driven episode is the CLI's episode)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import objsearch


def test_ids_are_registered_on_import():
    for env_id in [
        "objsearch/Office-v0",
        "objsearch/Apartment-v0",
        "objsearch/RosMap-v0",
        "objsearch/Generated-v0",
        "objsearch/Drive-v0",
    ]:
        assert env_id in gym.registry, env_id


@pytest.mark.parametrize(
    "env_id,kwargs",
    [
        ("objsearch/Office-v0", {}),
        ("objsearch/Apartment-v0", {}),
        ("objsearch/Generated-v0", {"map_seed": 2}),
        ("objsearch/Drive-v0", {"world": "office"}),
    ],
)
def test_check_env_passes(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    check_env(env.unwrapped, skip_render_check=True)


def test_check_env_passes_on_a_ros_map(fixture_map):
    env = gym.make("objsearch/RosMap-v0", yaml=fixture_map)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped.world_name.endswith("map.yaml")


def rollout(env, seed, pick):
    obs, info = env.reset(seed=seed)
    trace = [obs.tobytes()]
    rewards, done = [], False
    while not done:
        obs, r, term, trunc, info = env.step(pick(obs, info))
        trace.append(obs.tobytes())
        rewards.append(r)
        done = term or trunc
    return trace, rewards, info


def first(obs, info):
    return int(np.flatnonzero(info["action_mask"])[0])


def test_reset_seed_fixes_the_episode():
    env = gym.make("objsearch/Apartment-v0").unwrapped
    a = rollout(env, 11, first)
    b = rollout(env, 11, first)
    c = rollout(env, 12, first)
    assert a[0] == b[0] and a[1] == b[1]
    assert a[0][0] != c[0][0], "another seed, another start"
    # A fresh environment replays it too.
    d = rollout(gym.make("objsearch/Apartment-v0").unwrapped, 11, first)
    assert d[0] == a[0]


def test_observation_mask_and_reward_follow_the_paper():
    env = objsearch.SearchEnv("office")
    obs, info = env.reset(seed=5)
    assert obs.shape == (4, env.height, env.width) and obs.dtype == np.uint8
    mask = info["action_mask"]
    assert mask.shape == (env.width * env.height,) and mask.any()
    assert sorted(np.flatnonzero(mask)) == sorted(info["admissible"])
    assert np.array_equal(env.action_masks(), mask)
    total, steps, done = 0.0, 0, False
    while not done:
        obs, r, term, trunc, info = env.step(first(obs, info))
        total += r
        steps += 1
        done = term or trunc
    res = info["result"]
    bonus = 1.0 if res["outcome"] == "success" else 0.0
    # r_t = -0.01 n_prim + 1_succ, summed over the episode.
    assert total == pytest.approx(-0.01 * res["primitives"] + bonus, abs=1e-4)
    assert term == (res["outcome"] != "gave_up") and trunc == (res["outcome"] == "gave_up")
    assert steps == res["decisions"]
    with pytest.raises(RuntimeError):
        env.step(0)


def test_an_inadmissible_action_snaps_to_the_nearest_centroid():
    env = objsearch.SearchEnv("office")
    obs, info = env.reset(seed=5)
    cells = np.flatnonzero(info["action_mask"])
    off = int(np.flatnonzero(~info["action_mask"])[0])
    w = env.width
    nearest = min(cells, key=lambda c: ((c % w) - off % w) ** 2 + ((c // w) - off // w) ** 2)
    _, _, _, _, step_info = env.step(off)
    assert step_info["snapped"] and step_info["goal"] == nearest


def test_drive_env_taking_the_suggestion_is_the_pcss_episode():
    """Driving with the searcher's own suggestion is PCSS's episode: the same
    primitives and outcome as `evaluate`'s episode of the same start."""
    env = objsearch.DriveEnv("office")
    obs, info = env.reset(options={"eval_index": 2, "eval_seed": 2024})
    done, n = False, 0
    while not done:
        obs, r, term, trunc, info = env.step(info.get("suggested", 0))
        n += 1
        done = term or trunc
    ev = objsearch.evaluate(["office"], ["pcss"], episodes=3, seed=2024)
    row = ev["episodes"][2]
    assert info["result"]["primitives"] == row["primitives"] == n
    assert info["result"]["outcome"] == "success" and row["outcome"] == "Success"


def test_drive_env_moves_and_refuses_a_bad_primitive():
    env = objsearch.DriveEnv("apartment")
    obs, _ = env.reset(seed=4)
    p0 = obs["pose"].copy()
    obs, r, *_ = env.step(1)  # turn left 30 degrees
    assert r == pytest.approx(-0.01)
    dyaw = (obs["pose"][2] - p0[2] + np.pi) % (2 * np.pi) - np.pi
    assert dyaw == pytest.approx(np.pi / 6, abs=1e-4)
    with pytest.raises(ValueError, match="primitive 3"):
        env.step(3)


def test_bad_world_and_target_are_clear_errors():
    with pytest.raises(ValueError, match="unknown world"):
        objsearch.SearchEnv("nowhere")
    with pytest.raises(ValueError, match="not a tracked class|unknown COCO class"):
        objsearch.SearchEnv("office", target="zebra").reset(seed=1)
