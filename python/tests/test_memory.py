"""Nothing leaks per call: ``q_values`` on an int8 ``.bin`` (the weights
bytes are owned by the network and freed with it) and ``evaluate`` with a
weights folder on disk."""

import os

import numpy as np

import objsearch


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_q_int8_in_a_loop_does_not_grow_the_process(root):
    weights = (root / "weights" / "office.bin").read_bytes()
    env = objsearch.SearchEnv("office")
    obs, info = env.reset(seed=1)
    _, h, w = obs.shape
    cells = [int(c) for c in np.flatnonzero(info["action_mask"])]
    tensor = obs.tobytes()
    q = lambda: objsearch._objsearch.q_int8(weights, tensor, w, h, cells)  # noqa: E731
    for _ in range(200):  # warm up the allocator and the per-thread scratch
        q()
    before = rss_bytes()
    for _ in range(10_000):
        q()
    grown = rss_bytes() - before
    # A leaked copy per call would be 10 000 x 7.5 KiB = 75 MB.
    assert grown < 8 << 20, f"grew {grown / 2**20:.1f} MiB over 10 000 calls"
    # The path form gives the same values.
    path_q = objsearch.q_values(root / "weights" / "office.bin", obs, cells)
    assert np.array_equal(path_q, np.asarray(q(), dtype=np.float32))
