#!/usr/bin/env python3
"""The dam break's front at a few times: our PFEM mesh against interFoam's alpha = 0.5 contour.

Usage: compare_interfoam.py PFEM_RUN OPENFOAM_OUT N OUT.png T0,T1,... [--x 1,3] [--y 0,0.6]
       [--a 0.146]

PFEM_RUN is a coupler output folder (fluid.pvd and vtk/); OPENFOAM_OUT is a folder written by
openfoam_dam_break.py with --n N (its case/ holds the fields). Each requested time t (s) takes
the PFEM frame nearest to it and interFoam's written time nearest to it, and says both in the
panel's title, so make the two write at the same times (for the default scene's frames every
0.02 s: openfoam_dam_break.py --write-dt 0.002). Axes in units of a. Needs numpy, matplotlib.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from openfoam_dam_break import read_alpha, written_times  # noqa: E402
from plot_front_tip import frame_axes, frames, mesh, read_vtu  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("pfem")
    ap.add_argument("openfoam")
    ap.add_argument("n", type=int)
    ap.add_argument("out")
    ap.add_argument("times")
    ap.add_argument("--x", default="1,3")
    ap.add_argument("--y", default="0,0.6")
    ap.add_argument("--a", type=float, default=0.146)
    args = ap.parse_args()
    a, n = args.a, args.n
    pfem = frames(args.pfem)
    foam = written_times(Path(args.openfoam) / "case")
    times = [float(t) for t in args.times.split(",")]
    xc = (np.arange(4 * n) + 0.5) / n
    yc = (np.arange(3 * n) + 0.5) / n
    fig, axes = plt.subplots(len(times), 1, figsize=(11, 2.6 * len(times)), squeeze=False)
    for ax, t in zip(axes[:, 0], times):
        tp, file = min(pfem, key=lambda f: abs(f[0] - t))
        tf, d = min(foam, key=lambda f: abs(f[0] - t))
        v = read_vtu(f"{args.pfem}/{file}")
        x, tris = mesh(v, a)
        ax.tripcolor(x[:, 0], x[:, 1], tris, np.ones(len(tris)), cmap="Blues", vmin=0,
                     vmax=2.5, edgecolors="none")
        alpha = read_alpha(d / "alpha.water", 12 * n * n).reshape(3 * n, 4 * n)
        ax.contour(xc, yc, alpha, levels=[0.5], colors="tab:red", linewidths=1.0)
        ax.axhline(0.1, color="0.5", lw=0.5, ls=":")
        frame_axes(ax, args.x, args.y)
        T = (2 * 9.81 / a) ** 0.5
        ax.set_title(f"PFEM (blue) t = {tp:.4f} s, T = {tp * T:.3f};  interFoam a/{n} "
                     f"alpha = 0.5 (red) t = {tf:.4f} s;  dotted: y = 0.1 a", fontsize=9)
    axes[-1, 0].set_xlabel("x / a")
    plt.tight_layout()
    plt.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
