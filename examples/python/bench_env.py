#!/usr/bin/env python3
"""Control periods per second, stepping the Gymnasium environment from Python on one core.

    python3 examples/python/bench_env.py [--steps 20000]

Steps each body with uniformly random actions (resetting at each episode's end, resets
counted in the time) and prints periods per second, for the point agent in the wind tunnel
(0.07 s periods) and the robot (0.4 s periods). Pin it to one core with `taskset -c 0`.
"""
import argparse
import time

import gymnasium
import numpy as np

import cpt_arena.gym  # noqa: F401


def rate(env_id, steps, seed=1):
    env = gymnasium.make(env_id).unwrapped
    rng = np.random.default_rng(seed)
    actions = rng.uniform(env.action_space.low, env.action_space.high, size=(steps, 3))
    env.reset(seed=seed)
    episodes = 1
    start = time.perf_counter()
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[k])
        if terminated or truncated:
            env.reset()
            episodes += 1
    return steps / (time.perf_counter() - start), episodes


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args()
    for env_id in ("cpt_arena/TunnelOpen-v0", "cpt_arena/RobotOpen-v0"):
        periods, episodes = rate(env_id, args.steps)
        print(f"{env_id}: {periods:,.0f} control periods per second ({args.steps} steps, {episodes} episodes)")


if __name__ == "__main__":
    main()
