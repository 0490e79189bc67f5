"""Train MaskablePPO (sb3-contrib) on the office, then evaluate it on the
paper's protocol beside the built-in methods. SB3's MLP is not the project's
network, so it stays on the host; a network of the project's architecture
(`objsearch.layer_shapes`) goes to the MCU through `objsearch.export_int8`.

    pip install "./python[train]"
    python python/examples/train_maskable_ppo.py --steps 20000
"""

import argparse

import numpy as np
from sb3_contrib import MaskablePPO

import objsearch

ap = argparse.ArgumentParser()
ap.add_argument("--steps", type=int, default=20_000)
a = ap.parse_args()

env = objsearch.SearchEnv("office")  # action_masks() is what MaskablePPO reads
model = MaskablePPO("MlpPolicy", env, seed=0, verbose=1)
model.learn(total_timesteps=a.steps)


def ppo(obs: np.ndarray, mask: np.ndarray) -> int:
    action, _ = model.predict(obs, action_masks=mask, deterministic=True)
    return int(action)


r = objsearch.evaluate(["office"], ["pcss", "bbums", "bbdps", ("ppo", ppo)], episodes=100)
for m in r["worlds"][0]["methods"]:
    print(f"{m['method']:>6}: SR {m['sr']:.2f}, joint actions {m['joint']['actions_mean']:.1f}")
