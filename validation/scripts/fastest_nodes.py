#!/usr/bin/env python3
"""The largest kinetic energy of each run and its fastest node in each frame.

    python3 validation/scripts/fastest_nodes.py RUN [RUN ...] [--at 0.13] [--a 0.146]

For each run folder (a coupler output: `series.csv`, `fluid.pvd`, `vtk/`) it prints the
largest `fluid_kinetic_energy` of `series.csv` and when, and for each frame (or only the
frame at `--at` s) the fastest node: its speed, where it is (in units of a) and its velocity.
With several runs it ends with the range over them per frame time, and how many runs have a
node faster than `--bound` m/s (by default 2 sqrt(g 2a), the front speed of the ideal
fluid's dam break on a dry bed). The dam break's energy bound, the column's potential energy
less that of the same area spread flat over the tank 4a wide, is 1.5 rho g a^3
(validation/README.md, "The whole run, by resolution").
"""

import argparse
import csv
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from plot_front_tip import frames, read_vtu  # noqa: E402


def largest_kinetic_energy(run):
    with open(f"{run}/series.csv") as f:
        rows = csv.DictReader(f)
        best = max(rows, key=lambda r: float(r["fluid_kinetic_energy"]))
    return float(best["fluid_kinetic_energy"]), float(best["t"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--at", type=float, help="only the frame at this time, s")
    ap.add_argument("--a", type=float, default=0.146, help="the column's width a, m")
    ap.add_argument("--bound", type=float, help="a speed to count runs above, m/s")
    args = ap.parse_args()
    a = args.a
    bound = args.bound if args.bound is not None else 2.0 * math.sqrt(9.81 * 2.0 * a)
    print(f"energy bound 1.5 rho g a^3 = {1.5 * 1000.0 * 9.81 * a**3:.1f} J/m; "
          f"speed bound {bound:.2f} m/s")
    by_time = {}
    for run in args.runs:
        run = run.rstrip("/")
        ke, t_ke = largest_kinetic_energy(run)
        print(f"{os.path.basename(run)}: largest kinetic energy {ke:.1f} J/m at t = {t_ke:.3f} s")
        for t, f in frames(run)[1:]:
            if args.at is not None and abs(t - args.at) > 1e-9:
                continue
            arrays = read_vtu(f"{run}/{f}")
            x = arrays["Points"].reshape(-1, 3)[:, :2]
            v = arrays["velocity"].reshape(-1, 3)[:, :2]
            speed = np.hypot(v[:, 0], v[:, 1])
            k = int(np.argmax(speed))
            by_time.setdefault(round(t, 9), []).append(speed[k])
            print(f"  t = {t:.4f} s: {speed[k]:.2f} m/s at x = {x[k, 0] / a:.3f} a, "
                  f"y = {x[k, 1] / a:.3f} a, v = ({v[k, 0]:.2f}, {v[k, 1]:.2f})")
    if len(args.runs) > 1:
        for t, s in sorted(by_time.items()):
            above = sum(1 for x in s if x > bound)
            print(f"t = {t:.4f} s: fastest node {min(s):.1f}-{max(s):.1f} m/s "
                  f"(median {np.median(s):.1f}); {above} of {len(s)} runs above {bound:.2f}")


if __name__ == "__main__":
    main()
