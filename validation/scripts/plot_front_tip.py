#!/usr/bin/env python3
"""Plots the mesh near a dam break's surge front at a few frames of a run (numpy, matplotlib).

Usage: plot_front_tip.py RUN_DIR OUT.png T0,T1,... [--x 2.2,3.0] [--y -0.02,0.2] [--a 0.146]

RUN_DIR is a coupler output folder (fluid.pvd and vtk/); each requested time t (s) plots the
frame nearest to it. Axes are in units of a; fluid nodes black, wall nodes red. To see every step
of an event as it happened, run the scene with `time.step_frames = [t0, t1]` (cases/README.md):
those frames do not shorten the steps.
"""
import argparse
import base64
import re
import struct

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

TYPES = {"Float64": "<f8", "Float32": "<f4", "Int64": "<i8", "Int32": "<i4",
         "UInt64": "<u8", "UInt8": "u1"}


def read_vtu(path):
    """The inline binary DataArrays of our .vtu files (UInt64 header), by name."""
    text = open(path).read()
    arrays = {}
    for m in re.finditer(r"<DataArray([^>]*)>([^<]*)</DataArray>", text):
        attrs, data = m.groups()
        kind = re.search(r'type="(\w+)"', attrs).group(1)
        name = re.search(r'Name="(\w+)"', attrs)
        raw = base64.b64decode(data.strip())
        n = struct.unpack("<Q", raw[:8])[0]
        arrays[name.group(1) if name else "Points"] = np.frombuffer(raw[8:8 + n], TYPES[kind])
    return arrays


def mesh(v, a):
    """Points (in units of a) and triangles of a frame read by read_vtu."""
    x = v["Points"].reshape(-1, 3)[:, :2] / a
    offsets = v["offsets"].astype(int)
    conn = v["connectivity"].astype(int)
    starts = np.concatenate([[0], offsets[:-1]])
    tris = np.array([conn[s:e] for s, e in zip(starts, offsets) if e - s == 3])
    return x, tris


def frame_axes(ax, xlim, ylim):
    ax.set_xlim(*map(float, xlim.split(",")))
    ax.set_ylim(*map(float, ylim.split(",")))
    ax.set_aspect("equal")
    ax.set_ylabel("y / a")


def frames(run):
    pvd = open(f"{run}/fluid.pvd").read()
    return [(float(t), f) for t, f in re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', pvd)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("out")
    ap.add_argument("times")
    ap.add_argument("--x", default="2.2,3.0")
    ap.add_argument("--y", default="-0.02,0.2")
    ap.add_argument("--a", type=float, default=0.146)
    args = ap.parse_args()
    a = args.a
    available = frames(args.run)
    times = [float(t) for t in args.times.split(",")]
    fig, axes = plt.subplots(len(times), 1, figsize=(11, 2.3 * len(times)), squeeze=False)
    for ax, t in zip(axes[:, 0], times):
        tf, file = min(available, key=lambda f: abs(f[0] - t))
        v = read_vtu(f"{args.run}/{file}")
        x, tris = mesh(v, a)
        wall = v["wall"] >= 0
        ax.triplot(x[:, 0], x[:, 1], tris, lw=0.4, color="tab:blue")
        ax.plot(x[~wall, 0], x[~wall, 1], ".", ms=2.5, color="k")
        ax.plot(x[wall, 0], x[wall, 1], "s", ms=1.8, color="tab:red")
        frame_axes(ax, args.x, args.y)
        ax.set_title(f"t = {tf:.4f} s, T = {tf * (2 * 9.81 / a) ** 0.5:.3f}", fontsize=9)
    axes[-1, 0].set_xlabel("x / a")
    plt.tight_layout()
    plt.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
