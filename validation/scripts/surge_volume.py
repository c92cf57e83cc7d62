#!/usr/bin/env python3
"""How much water the dam break's surge holds beyond a few distances from the back wall: our PFEM
mesh against interFoam's volume fraction, at the same times.

Usage: surge_volume.py PFEM_RUN OPENFOAM_OUT N T0,T1,... [--x 1.5,2,2.5] [--a 0.146]

PFEM_RUN is a coupler output folder (fluid.pvd and vtk/); OPENFOAM_OUT is a folder written by
openfoam_dam_break.py with --n N (its case/ holds the fields). For each time t (s), the PFEM frame
and interFoam's written time nearest to it; for each x_c (in a), the water area with x > x_c in
mm² per metre of depth: PFEM's triangles clipped at x = x_c, interFoam's cells weighted by their
alpha (cells split at x_c count by the part beyond it). Needs numpy.
"""
import argparse
from pathlib import Path

import numpy as np

from openfoam_dam_break import read_alpha, written_times
from plot_front_tip import frames, mesh, read_vtu


def area_beyond(x, tris, xc):
    """Area of the triangles (points x, in any unit) to the right of the line x = xc."""
    total = 0.0
    for t in tris:
        poly = [x[i] for i in t]
        clipped = []
        for k in range(3):
            p, q = poly[k], poly[(k + 1) % 3]
            if p[0] >= xc:
                clipped.append(p)
            if (p[0] - xc) * (q[0] - xc) < 0:
                s = (xc - p[0]) / (q[0] - p[0])
                clipped.append(p + s * (q - p))
        if len(clipped) >= 3:
            c = np.array(clipped)
            total += 0.5 * abs(np.dot(c[:, 0], np.roll(c[:, 1], -1)) - np.dot(c[:, 1], np.roll(c[:, 0], -1)))
    return total


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("pfem")
    ap.add_argument("openfoam")
    ap.add_argument("n", type=int)
    ap.add_argument("times")
    ap.add_argument("--x", default="1.5,2,2.5")
    ap.add_argument("--a", type=float, default=0.146)
    args = ap.parse_args()
    a, n = args.a, args.n
    pfem = frames(args.pfem)
    foam = written_times(Path(args.openfoam) / "case")
    cuts = [float(c) for c in args.x.split(",")]
    T = (2 * 9.81 / a) ** 0.5
    # interFoam's cells: uniform, a/n wide, 4n by 3n, row by row from the floor.
    left = np.arange(4 * n) / n
    for t in (float(s) for s in args.times.split(",")):
        tp, file = min(pfem, key=lambda f: abs(f[0] - t))
        tf, d = min(foam, key=lambda f: abs(f[0] - t))
        x, tris = mesh(read_vtu(f"{args.pfem}/{file}"), a)
        alpha = read_alpha(d / "alpha.water", 12 * n * n).reshape(3 * n, 4 * n)
        print(f"PFEM t = {tp:.4f} s (T = {tp * T:.3f}), interFoam t = {tf:.4f} s:")
        for xc in cuts:
            ours = area_beyond(x * a, tris, xc * a) * 1e6
            share = np.clip((left + 1 / n - xc) * n, 0.0, 1.0)
            theirs = float((alpha * share[None, :]).sum()) * (a / n) ** 2 * 1e6
            print(f"  x > {xc:g} a: PFEM {ours:7.1f} mm², interFoam {theirs:7.1f} mm², "
                  f"PFEM less interFoam {ours - theirs:+6.1f} mm²")


if __name__ == "__main__":
    main()
