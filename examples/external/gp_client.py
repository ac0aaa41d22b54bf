#!/usr/bin/env python3
"""The paper's GP controller as an external program for cpt-arena (standard library only).

It reads a model file written by `cpt-arena train` / `gp fit` (robots/moth-gp.json: the
training inputs and outputs and the fitted kernel, constant * RBF + white noise), factorises
the kernel matrix itself, and then does what the built-in `gp` controller does, outside Rust
[paper 4.3 and 6.1, eq. 4.5]:

  * until four samples exist, a random walk at the moth's 11 mm/s (scaled to the robot);
  * then, every control period, the last four sensor voltages (newest first: c0 = C_t ...
    c3 = C_t-3) give the predictive mean and standard deviation of the moth's displacement
    (dx, dy) over 0.2 s in the wind frame; a displacement is drawn from N(mu, sigma) for each,
    multiplied by the displacement scale, and sent as a wind-frame displacement to cover
    within the control period.

Run it through the simulator:

    cpt-arena run --arena arenas/robot-open.toml --controller external \\
        --exec 'python3 examples/external/gp_client.py --model robots/moth-gp.json' --out out

or print predictions for input rows read from stdin (one `c0,c1,c2,c3` per line), as
`{"mean": [dx, dy], "std": [dx, dy]}` lines:

    echo 0.2,0.15,0.12,0.12 | python3 examples/external/gp_client.py --predict

Factorising the shipped model's 1500 x 1500 kernel matrix in pure Python takes about 15 s
(once per program: the simulator reuses one program for a worker's trials), and each
prediction about 15 ms; an input seen recently (the ADC quantises them, so they repeat) reuses
its prediction, as the built-in controller does.
"""
import argparse
import functools
import json
import math
import operator
import random
import sys

# The moth's walking speed for the random walk, m/s [paper: silkworm moths walk about 11 mm/s].
RANDOM_WALK_SPEED_MPS = 0.011
# Moth time over which a training displacement is measured: 3 frames at 15 Hz [paper 4.3].
MOTH_WINDOW_S = 3.0 / 15.0
GP_INPUTS = 4

_mul = operator.mul
_sumprod = getattr(math, "sumprod", None)  # Python 3.12+


def dot(a, b):
    """Sum of a[i] * b[i] over the shorter of the two."""
    if _sumprod is not None and len(a) == len(b):
        return _sumprod(a, b)
    return sum(map(_mul, a, b))


class Gp:
    """Exact GP predictions from a cpt-arena model file (format cpt-arena-gp, version 1)."""

    def __init__(self, path):
        with open(path, encoding="utf-8") as f:
            m = json.load(f)
        if m.get("format") != "cpt-arena-gp" or m.get("version") != 1:
            raise SystemExit(f"{path}: not a cpt-arena-gp version 1 model")
        if m.get("kernel_form") != "constant * rbf + white":
            raise SystemExit(f"{path}: kernel {m.get('kernel_form')!r} is not constant * rbf + white")
        k = m["kernel"]
        self.c = k["constant"]
        self.noise = k["noise_level"]
        scales = k["length_scales"]
        self.d = m["input_dim"]
        self.inv = [1.0 / scales[i if len(scales) > 1 else 0] for i in range(self.d)]
        self.y_mean = m["y_mean"]
        self.y_std = m["y_std"]
        self.z = [[v * s for v, s in zip(row, self.inv)] for row in m["x_train"]]
        n = len(self.z)
        diag = self.c + self.noise + m["diagonal_alpha"] + m["jitter"]
        # Lower triangle of K, row by row, then its Cholesky factor in place (row-oriented).
        c, z = self.c, self.z
        exp = math.exp
        L = []
        for i in range(n):
            zi = z[i]
            krow = []
            for j in range(i):
                zj = z[j]
                s = 0.0
                for p in range(self.d):
                    q = zi[p] - zj[p]
                    s += q * q
                krow.append(c * exp(-0.5 * s))
            # Row i of L: L_ij = (K_ij - sum_k<j L_ik L_jk) / L_jj. Row i's entries from j on are
            # still 0 while L_ij is computed, so the product over all of row j (length j + 1)
            # adds only the terms k < j.
            row = [0.0] * (i + 1)
            for j in range(i):
                lj = L[j]
                row[j] = (krow[j] - sum(map(_mul, row, lj))) / lj[j]
            v = diag - sum(map(_mul, row, row))
            if v <= 0.0:
                raise SystemExit(f"{path}: the kernel matrix is not positive definite")
            row[i] = math.sqrt(v)
            L.append(row)
        self.L = L
        # alpha = K^-1 yn per output.
        self.alpha = []
        for o in range(2):
            yn = [(y[o] - self.y_mean[o]) / self.y_std[o] for y in m["y_train"]]
            self.alpha.append(self._solve_lt(self._solve_l(yn)))

    def _solve_l(self, b):
        """L v = b (forward substitution); row i of L has i + 1 entries, v has i so far."""
        v = []
        for i, row in enumerate(self.L):
            v.append((b[i] - sum(map(_mul, row, v))) / row[i])
        return v

    def _solve_lt(self, b):
        """L^T x = b (back substitution)."""
        n = len(b)
        x = [0.0] * n
        for i in range(n - 1, -1, -1):
            s = b[i]
            for k in range(i + 1, n):
                s -= self.L[k][i] * x[k]
            x[i] = s / self.L[i][i]
        return x

    def predict(self, x):
        """Mean and standard deviation of (dx, dy) at inputs x = [c0, c1, c2, c3], in metres."""
        zq = [v * s for v, s in zip(x, self.inv)]
        exp, c = math.exp, self.c
        ks = []
        for zi in self.z:
            s = 0.0
            for p in range(self.d):
                q = zi[p] - zq[p]
                s += q * q
            ks.append(c * exp(-0.5 * s))
        mean_n = [dot(ks, a) for a in self.alpha]
        v = self._solve_l(ks)
        var = self.c + self.noise - dot(v, v)
        sd = math.sqrt(max(var, 0.0))
        return (
            [self.y_std[o] * mean_n[o] + self.y_mean[o] for o in range(2)],
            [self.y_std[o] * sd for o in range(2)],
        )


def send(msg):
    sys.stdout.write(json.dumps(msg) + "\n")
    sys.stdout.flush()


def serve(gp):
    # The ADC quantises the inputs, so the same four values come back again and again (clean air
    # above all): reuse their prediction, as the built-in controller does. The result is the same.
    predict = functools.lru_cache(maxsize=4096)(lambda x: gp.predict(list(x)))
    trial = None
    history = []
    rng = random.Random(0)
    for line in sys.stdin:
        msg = json.loads(line)
        kind = msg["type"]
        if kind in ("hello", "reset"):
            if msg.get("protocol") != 1:
                print(f"gp_client speaks protocol 1, not {msg.get('protocol')}", file=sys.stderr)
                return 1
            trial = msg
            history = []
            rng = random.Random(msg["seed"])
        elif kind == "samples":
            history.extend(s["volts"] for s in msg["samples"])
            del history[:-GP_INPUTS]
            scale = trial["displacement_scale"]
            period = trial["execution_s"]
            if len(history) < GP_INPUTS:
                # Random walk until four samples exist, at the moth's speed on the robot's scale.
                speed = RANDOM_WALK_SPEED_MPS * scale * MOTH_WINDOW_S / period
                a = rng.uniform(0.0, 2.0 * math.pi)
                send({"type": "command", "frame": "body", "state": "random",
                      "velocity": {"vx_mps": speed * math.cos(a), "vy_mps": speed * math.sin(a)}})
                continue
            x = history[::-1]  # c0 is the newest sample
            mean, std = predict(tuple(x))
            d = [mean[o] + std[o] * rng.gauss(0.0, 1.0) for o in range(2)]
            send({"type": "command", "frame": "wind", "state": "gp",
                  "displacement": {"dx_m": scale * d[0], "dy_m": scale * d[1]}})
        elif kind == "bye":
            return 0
        else:
            print(f"gp_client: unknown message type {kind!r}", file=sys.stderr)
            return 1
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default="robots/moth-gp.json", help="model file (cpt-arena-gp JSON)")
    ap.add_argument("--predict", action="store_true",
                    help="print mean and std for c0,c1,c2,c3 rows read from stdin, and exit")
    args = ap.parse_args()
    gp = Gp(args.model)
    if args.predict:
        for line in sys.stdin:
            if line.strip():
                x = [float(v) for v in line.split(",")]
                mean, std = gp.predict(x)
                print(json.dumps({"mean": mean, "std": std}))
        return 0
    return serve(gp)


if __name__ == "__main__":
    sys.exit(main())
