#!/usr/bin/env python3
"""A random policy and the built-in GP through the Gymnasium environment (trains nothing).

    pip install ./python gymnasium==1.4.0        # once, from the repository
    python3 examples/python/random_and_gp.py [--seed 3] [--env cpt_arena/RobotOpen-v0] [--out paths.png]

Runs one episode with uniformly random actions and one with the GP expert's actions on the
same seed (the same plume, start and wheels), prints how each ended, and plots both paths
over the arena's first frame with matplotlib when it is installed.
"""
import argparse
import sys

import gymnasium
import numpy as np

import cpt_arena.gym  # noqa: F401  (registers the cpt_arena/... ids)


def episode(env, seed, policy):
    obs, info = env.reset(seed=seed)
    path, total = [info["pose"][:2]], 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        path.append(info["pose"][:2])
        total += reward
        if terminated or truncated:
            return np.array(path), total, info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--env", default="cpt_arena/RobotOpen-v0", help="a registered id")
    ap.add_argument("--seed", type=int, default=3, help="the trial's master seed")
    ap.add_argument("--out", default="paths.png", help="the figure (PNG), with matplotlib")
    args = ap.parse_args()

    env = gymnasium.make(args.env, expert="gp", render_mode="rgb_array")
    rng = np.random.default_rng(args.seed)
    space = env.action_space
    runs = {
        "random": episode(env, args.seed, lambda obs, info: rng.uniform(space.low, space.high)),
        "gp": episode(env, args.seed, lambda obs, info: np.array(info["expert_action"])),
    }
    for name, (path, total, info) in runs.items():
        print(
            f"{name:>6}: {info['outcome']} at {info['t_s']:.1f} s, {len(path) - 1} steps, "
            f"{info['distance_to_source_m']:.3f} m from the source, return {total:.2f}"
        )

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure", file=sys.stderr)
        return 0
    env.reset(seed=args.seed)
    frame = env.render()
    (x0, x1, y0, y1), (sx, sy) = env.unwrapped.bounds, env.unwrapped.source
    radius = env.unwrapped.success_radius_m
    fig, ax = plt.subplots(figsize=(7, 7 * (y1 - y0) / (x1 - x0)))
    ax.imshow(frame, extent=(x0, x1, y0, y1))
    for name, (path, _, info) in runs.items():
        ax.plot(path[:, 0], path[:, 1], label=f"{name} ({info['outcome']})")
    ax.add_patch(plt.Circle((sx, sy), radius, fill=False, color="crimson"))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="lower right")
    fig.savefig(args.out, dpi=120, bbox_inches="tight")
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
