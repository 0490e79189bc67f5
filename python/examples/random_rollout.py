"""A random policy over the admissible centroids, on the decision-level env.

    python python/examples/random_rollout.py
"""

import gymnasium as gym
import numpy as np

import objsearch  # noqa: F401  (registers the environments)

env = gym.make("objsearch/Apartment-v0")
rng = np.random.default_rng(0)
for episode in range(3):
    obs, info = env.reset(seed=episode)
    total, done = 0.0, False
    while not done:
        goal = rng.choice(np.flatnonzero(info["action_mask"]))
        obs, reward, terminated, truncated, info = env.step(goal)
        total += reward
        done = terminated or truncated
    r = info["result"]
    print(f"episode {episode}: {r['outcome']} after {r['primitives']} primitives, {r['decisions']} goals, return {total:.2f}")
