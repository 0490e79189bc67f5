"""`objsearch.evaluate` is `objsearch eval`: the same results for the same
seed, and Python callables run on the same starts."""

import csv
import json
import subprocess

import numpy as np
import pytest

import objsearch


def strip_wall(r):
    r = json.loads(json.dumps(r))
    for w in r["worlds"]:
        for m in w["methods"]:
            m.pop("wall_time_s")
    return r


def test_same_results_as_the_cli(cli, root, tmp_path):
    args = ["--world", "office", "--world", "apartment", "--method", "pcss", "--method", "bbums",
            "--method", "bbdps", "--episodes", "6", "--seed", "7", "--out", str(tmp_path)]
    subprocess.run([cli, "eval", *args], cwd=root, check=True, capture_output=True)
    cli_json = json.loads((tmp_path / "results.json").read_text())
    with open(tmp_path / "episodes.csv") as f:
        cli_rows = list(csv.DictReader(f))
    py = objsearch.evaluate(["office", "apartment"], ["pcss", "bbums", "bbdps"], episodes=6, seed=7)
    rows = py.pop("episodes")
    assert strip_wall(py) == strip_wall(cli_json)
    assert len(rows) == len(cli_rows) == 2 * 3 * 6
    assert rows == [objsearch._row(b) for b in cli_rows]
    assert {r["method"] for r in rows} == {"pcss", "bbums", "bbdps"}


def nearest_to_robot(obs, mask):
    """Goal: the admissible centroid nearest (in cells) to the robot plane's peak."""
    robot = np.unravel_index(int(np.argmax(obs[3])), obs[3].shape)
    cells = np.flatnonzero(mask)
    w = obs.shape[2]
    d = (cells // w - robot[0]) ** 2 + (cells % w - robot[1]) ** 2
    return int(cells[int(np.argmin(d))])


def test_a_callable_is_a_method_on_the_shared_starts():
    calls = []

    def first(obs, mask):
        calls.append(obs.shape)
        return int(np.flatnonzero(mask)[0])

    r = objsearch.evaluate(["office"], ["pcss", first, ("near", nearest_to_robot)], episodes=5, seed=3)
    names = [m["method"] for m in r["worlds"][0]["methods"]]
    assert names == ["pcss", "first", "near"]
    assert calls and all(s == (4, 20, 33) for s in calls)
    by = {n: [e for e in r["episodes"] if e["method"] == n] for n in names}
    assert [e["episode"] for e in by["first"]] == list(range(5))
    # The callable's episodes are those of a manual decision-level rollout
    # from the same protocol starts.
    env = objsearch.SearchEnv("office")
    for i in range(5):
        obs, info = env.reset(options={"eval_index": i, "eval_seed": 3})
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(int(np.flatnonzero(info["action_mask"])[0]))
            done = term or trunc
        assert info["result"]["primitives"] == by["first"][i]["primitives"], i
    # Different policies, different episodes.
    assert [e["primitives"] for e in by["first"]] != [e["primitives"] for e in by["near"]]


def test_a_failing_callable_raises_and_an_inadmissible_goal_is_refused():
    def boom(obs, mask):
        raise KeyError("policy broke")

    with pytest.raises(KeyError, match="policy broke"):
        objsearch.evaluate(["office"], [boom], episodes=2)

    def outside(obs, mask):
        return int(np.flatnonzero(~mask)[0])

    with pytest.raises(ValueError, match="not an admissible centroid"):
        objsearch.evaluate(["office"], [outside], episodes=2)
    with pytest.raises(TypeError):
        objsearch.evaluate(["office"], [42], episodes=2)
    with pytest.raises(ValueError, match="invalid value"):
        objsearch.evaluate(["office"], ["bbdps5"], episodes=2)


class Counting(objsearch.Method):
    """A stateful method: counts each episode's frames and detections, and
    goes to the admissible centroid of the highest target posterior."""

    name = "counting"

    def __init__(self):
        self.frames, self.finished, self.visible = {}, set(), 0

    def observe(self, episode, frame):
        assert len(frame.visible) == len(frame.ranges) and len(frame.pose) == 3
        assert all(0.0 <= p <= 1.0 for _, p in frame.detections)
        self.visible += len(frame.visible)
        self.frames[episode] = self.frames.get(episode, 0) + 1

    def decide(self, episode, obs, mask):
        cells = np.flatnonzero(mask)
        return int(cells[np.argmax(obs[0].ravel()[cells])])

    def finish(self, episode):
        self.finished.add(episode)


def test_a_method_object_observes_every_frame_of_its_episodes():
    m = Counting()
    r = objsearch.evaluate(["office", "apartment"], [m], episodes=3, seed=5)
    keys = {(w, e) for w in range(2) for e in range(3)}
    assert set(m.frames) == keys and m.finished == keys
    assert m.visible > 0
    rows = {(e["world"], e["episode"]): e for e in r["episodes"]}
    names = ["office", "apartment"]
    for (w, e), n in m.frames.items():
        # One frame per primitive, plus the frame the episode ended on.
        assert n == rows[(names[w], e)]["primitives"] + 1, (w, e)
    assert r["worlds"][0]["methods"][0]["method"] == "counting"


def test_a_config_file_is_the_clis_and_the_committed_one_is_the_defaults(cli, root, tmp_path):
    base = objsearch.evaluate(["office"], ["pcss"], episodes=3, seed=4)
    same = objsearch.evaluate(["office"], ["pcss"], episodes=3, seed=4, config=root / "config" / "search.toml")
    assert strip_wall(same) == strip_wall(base)
    border = root / "config" / "border3.toml"
    py = objsearch.evaluate(["office"], ["pcss"], episodes=3, seed=4, config=border, out=tmp_path / "py")
    assert py["episodes"] != base["episodes"]
    subprocess.run([cli, "eval", "--world", "office", "--method", "pcss", "--episodes", "3", "--seed", "4",
                    "--config", str(border), "--out", str(tmp_path / "cli")], cwd=root, check=True, capture_output=True)
    for f in ("episodes.csv",):
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes()
    with open(tmp_path / "cli" / "episodes.csv") as f:
        assert py["episodes"] == [objsearch._row(r) for r in csv.DictReader(f)]
    with pytest.raises(ValueError, match="unknown field `goal`"):
        (tmp_path / "bad.toml").write_text("[search.border]\ngoal = 3\n")
        objsearch.evaluate(["office"], ["pcss"], episodes=1, config=tmp_path / "bad.toml")
