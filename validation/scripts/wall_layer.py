#!/usr/bin/env python3
"""The water beside the dam break's left wall, frame by frame (numpy).

Usage: wall_layer.py RUN_DIR H [--a 0.146] [--from 0.09]

RUN_DIR is a coupler output folder (fluid.pvd and vtk/), H the scene's node spacing (m). For each
frame from t = --from on it prints:

- sliver: the highest fluid node within H of the left wall (x = 0) above the highest one 4-8 H
  out, in units of a (water held up against the wall);
- first row: the vertical velocity of the fluid nodes within H of the wall over that of the nodes
  4-8 H out at the same height (bands of 2 H from 0.3 a up to 0.15 a below the surface, each band
  weighted by its near-wall nodes), and the spread (standard deviation) of that ratio over the
  near-wall nodes;
- wall nodes: the vertical velocity of the left wall's nodes in the mesh from 0.2 a up to 3 H
  below the surface (not on it) over that of the fluid nodes within 3 H of the wall and H of
  their height (0 on a no-slip wall at rest; 1 where a slip wall's nodes move with the water);
- divergence: the largest |r_j| / (H V) over the fluid nodes within 3 H of the wall, where
  r_j = sum over the frame's triangles of the integral of N_j div(v_h), for v_h = (0, -V) at
  every fluid node and zero at the wall nodes (no-slip, at rest), and the same with the left
  wall's nodes moving with it (a slip wall). A uniform flow has no divergence; what the P1 ramp
  from a wall node at rest to its moving neighbours has is the mass balance's share of the
  one-element layer (validation/README.md, "The whole run, by resolution").
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_front_tip import frames, read_vtu  # noqa: E402


def triangles(v):
    conn = v["connectivity"].astype(int)
    offsets = v["offsets"].astype(int)
    starts = np.concatenate([[0], offsets[:-1]])
    return np.array([conn[s:e] for s, e in zip(starts, offsets) if e - s == 3])


def weak_divergence(x, tris, vel):
    """r_j = sum_e int_e N_j div(v_h) dA, P1 triangles (div is constant per triangle)."""
    r = np.zeros(len(x))
    for tri in tris:
        p = x[tri]
        jac = np.array([p[1] - p[0], p[2] - p[0]]).T
        inv = np.linalg.inv(jac)
        grads = np.vstack([-inv.sum(axis=0), inv[0], inv[1]])
        div = sum(grads[k] @ vel[tri[k]] for k in range(3))
        r[tri] += div * abs(np.linalg.det(jac)) / 6.0
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("h", type=float)
    ap.add_argument("--a", type=float, default=0.146)
    ap.add_argument("--from", dest="t_from", type=float, default=0.09)
    args = ap.parse_args()
    h, a = args.h, args.a
    for t, file in frames(args.run):
        if t < args.t_from:
            continue
        v = read_vtu(f"{args.run}/{file}")
        x = v["Points"].reshape(-1, 3)[:, :2]
        vel = v["velocity"].reshape(-1, 3)[:, :2]
        fluid = v["wall"] < 0
        near = fluid & (x[:, 0] < h)
        out = fluid & (x[:, 0] > 4 * h) & (x[:, 0] < 8 * h)
        top = x[out, 1].max()
        sliver = (x[near, 1].max() - top) / a if near.any() else float("nan")
        ratios = []
        for y0 in np.arange(0.3 * a, top - 0.15 * a, 2 * h):
            band = (x[:, 1] >= y0) & (x[:, 1] < y0 + 2 * h)
            if (near & band).any() and (out & band).any():
                ratios += list(vel[near & band, 1] / vel[out & band, 1].mean())
        row = f"{np.mean(ratios):.2f} ± {np.std(ratios):.2f} ({len(ratios)})" if ratios else "-"
        tris = triangles(v)
        in_mesh = np.zeros(len(x), bool)
        in_mesh[tris.ravel()] = True
        surface = v["free_surface"] > 0
        left_top = x[fluid & (x[:, 0] < 3 * h), 1].max()
        walls = []
        for i in np.where(~fluid & (x[:, 0] < 1e-9) & in_mesh & ~surface
                          & (x[:, 1] > 0.2 * a) & (x[:, 1] < left_top - 3 * h))[0]:
            beside = fluid & (x[:, 0] < 3 * h) & (np.abs(x[:, 1] - x[i, 1]) < h)
            if beside.any():
                walls.append(vel[i, 1] / vel[beside, 1].mean())
        wall = f"{np.mean(walls):.2f} ± {np.std(walls):.2f} ({len(walls)})" if walls else "-"
        left = ~fluid & (x[:, 0] < 1e-9) & (x[:, 1] > 1e-9)
        layer = fluid & (x[:, 0] < 3 * h) & (x[:, 1] > 0.3 * a)
        largest = []
        for slide in (False, True):
            u = np.zeros_like(x)
            u[fluid, 1] = -1.0
            if slide:
                u[left, 1] = -1.0
            r = weak_divergence(x, tris, u)
            largest.append(np.abs(r[layer]).max() / h if layer.any() else float("nan"))
        print(f"t = {t:.3f} s  sliver {sliver:+.3f} a  first row {row}  wall nodes {wall}  "
              f"divergence: at rest {largest[0]:.3f}, sliding {largest[1]:.3f}")


if __name__ == "__main__":
    main()
