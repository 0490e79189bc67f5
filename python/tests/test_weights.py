"""Weights from Python: NumPy float weights -> the project's int8 `.bin`, as
`objsearch export` writes it, and loaded by the core."""

import subprocess

import numpy as np
import pytest

import objsearch


def test_export_from_numpy_is_the_cli_export_and_the_core_runs_it(cli, root, tmp_path):
    layers = objsearch.load_float_weights(root / "weights" / "office.float.json")
    assert [w.shape[:2] for w, _ in layers][0] == (objsearch.layer_shapes(4)[0][0], 4)
    py_dir, cli_dir = tmp_path / "py", tmp_path / "cli"
    path = objsearch.export_int8(layers, py_dir, "office", calibration_episodes=20)
    subprocess.run(
        [cli, "export", "--world", "office", "--calibration-episodes", "20", "--out", str(cli_dir)],
        cwd=root, check=True, capture_output=True,
    )
    assert path == py_dir / "office.bin"
    assert path.read_bytes() == (cli_dir / "office.bin").read_bytes()
    # The core loads it (CRC, shapes, trained-for checks) and BBDPS runs it.
    r = objsearch.evaluate(["office"], ["bbdps"], episodes=3, weights=py_dir)
    assert r["worlds"][0]["methods"][0]["episodes"] == 3


def test_int8_q_values_follow_the_float_network(root, tmp_path):
    layers = objsearch.load_float_weights(root / "weights" / "office.float.json")
    # A network trained in Python: here the committed one, perturbed.
    rng = np.random.default_rng(0)
    layers = [(w * (1 + 0.05 * rng.standard_normal(w.shape)).astype(np.float32), b) for w, b in layers]
    path = objsearch.export_int8(layers, tmp_path, "office", calibration_episodes=20)
    env = objsearch.SearchEnv("office")
    obs, info = env.reset(seed=2)
    cells = np.flatnonzero(info["action_mask"])
    q8 = objsearch.q_values(path, obs, cells)
    ref = tmp_path / "ref.float.json"
    ref.write_text(objsearch._float_json(layers))
    qf = objsearch.q_values(ref, obs, cells)
    assert q8.shape == qf.shape == (len(cells),)
    assert np.abs(q8 - qf).max() <= 0.05 * (np.abs(qf).max() + 1e-3) + 1e-3


def test_wrong_shapes_and_values_are_refused_naming_the_layer(root, tmp_path):
    layers = objsearch.load_float_weights(root / "weights" / "office.float.json")
    bad = list(layers)
    bad[2] = (bad[2][0][:, :-1], bad[2][1])
    with pytest.raises(ValueError, match="layer 2: w has shape"):
        objsearch.export_int8(bad, tmp_path, "office")
    nan = list(layers)
    w = nan[1][0].copy()
    w[0, 0, 0, 0] = np.nan
    nan[1] = (w, nan[1][1])
    with pytest.raises(ValueError, match="layer 1: non-finite"):
        objsearch.export_int8(nan, tmp_path, "office")
    with pytest.raises(ValueError, match="layers"):
        objsearch.export_int8(layers[:-1], tmp_path, "office")
    assert not (tmp_path / "office.bin").exists()


def test_the_general_network_exports_as_the_cli_does(cli, root, tmp_path):
    layers = objsearch.load_float_weights(root / "weights" / "general.float.json")
    path = objsearch.export_int8(layers, tmp_path / "py", "general", calibration_episodes=8)
    subprocess.run(
        [cli, "export", "--general", "--calibration-episodes", "8", "--out", str(tmp_path / "cli")],
        cwd=root, check=True, capture_output=True,
    )
    assert path.name == "general.bin"
    assert path.read_bytes() == (tmp_path / "cli" / "general.bin").read_bytes()
    assert (tmp_path / "py" / "general.float.json").exists()
    r = objsearch.evaluate(["generated:3"], ["bbdps-general"], episodes=2, weights=tmp_path / "py")
    assert r["worlds"][0]["methods"][0]["method"] == "bbdps-general"
