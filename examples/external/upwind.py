#!/usr/bin/env python3
"""The smallest external controller for cpt-arena: walk straight upwind (standard library only).

The simulator starts it and speaks JSON Lines on its stdin/stdout (protocol version 1, see
`cpt_arena::formats`, "External controller protocol"):

    cpt-arena run --arena arenas/robot-open.toml --controller external \\
        --exec 'python3 examples/external/upwind.py' --out out

It answers every `samples` message with one `command`: a velocity toward upwind in the wind
frame (x downwind, y to the left of downwind), whatever the odour. `--speed` sets the speed in
m/s (default 0.1, about the robot's top speed in every direction).
"""
import argparse
import json
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--speed", type=float, default=0.1, help="walking speed, m/s")
    args = ap.parse_args()
    command = json.dumps({"type": "command", "frame": "wind", "state": "upwind",
                          "velocity": {"vx_mps": -args.speed, "vy_mps": 0.0}}) + "\n"
    for line in sys.stdin:
        kind = json.loads(line)["type"]
        if kind == "samples":
            sys.stdout.write(command)
            sys.stdout.flush()
        elif kind in ("hello", "reset"):
            pass
        elif kind == "bye":
            break
    return 0


if __name__ == "__main__":
    sys.exit(main())
