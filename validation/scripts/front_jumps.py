#!/usr/bin/env python3
"""Where the jumps of a dam break's `front_x` come from, step by step (numpy).

Usage: front_jumps.py RUN_DIR... [--h 0.001825] [--min 1.5] [--a 0.146]

Each RUN_DIR is a coupler output folder written with `time.step_frames = [t0, t1]`
(cases/README.md), so that there is a frame after every step of the window. `front_x` is the
main body's last fluid node (the largest body of triangles joined through fluid nodes, as the
probe takes it). For every pair of consecutive step frames in which it moves by more than --min
spacings h, this prints where the new last node came from (a jump forward) or where the old one
went (a jump back), and a count of each kind over the runs.

Nodes carry no identity in the frames, so a node is followed across a step by its position:
the node of frame k+1 at x with velocity v is the one of frame k nearest x − v Δt, if that is
within h/4 (the step moves a node by ½(vⁿ + vⁿ⁺¹) Δt, so the error is ½ |vⁿ⁺¹ − vⁿ| Δt, plus at
most 0.1 h where the remesh's surface correction shifts a node: well below that). A node with
no such predecessor was inserted by the remesh. A forward jump onto a node that was not in the
main body is followed back, within the window of step frames, to the step where that node left
it; if it was inserted off the body, or was off it when the window began, that is said.
"""
import argparse
import math
import sys

import numpy as np

from plot_front_tip import frames, mesh, read_vtu


def load(path):
    """Points, velocities, triangles, isolated nodes and the wall mask of a frame."""
    v = read_vtu(path)
    x, tris = mesh(v, 1.0)
    vel = v["velocity"].reshape(-1, 3)[:, :2]
    offsets = v["offsets"].astype(int)
    conn = v["connectivity"].astype(int)
    starts = np.concatenate([[0], offsets[:-1]])
    isolated = {int(conn[s]) for s, e in zip(starts, offsets) if e - s == 1}
    return x, vel, tris, isolated, v["wall"] >= 0


def main_body(x, tris, wall):
    """Per node: in the main body; in another body. Bodies are triangles joined through
    shared fluid nodes (`Mesh::bodies` without walls); the main one has the largest area."""
    parent = list(range(len(tris)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    owner = {}
    for e, el in enumerate(tris):
        for k in el:
            if wall[k]:
                continue
            if k not in owner:
                owner[k] = e
            else:
                ra, rb = find(owner[k]), find(e)
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
    label = np.array([find(e) for e in range(len(tris))])
    a, b, c = (x[tris[:, i]] for i in range(3))
    area = 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    roots, inverse = np.unique(label, return_inverse=True)
    total = np.bincount(inverse, weights=area)
    # The largest; among equal areas the first (as the probe takes it).
    root = roots[np.lexsort((roots, -total))[0]]
    in_main = np.zeros(len(x), bool)
    in_main[tris[label == root].ravel()] = True
    in_other = np.zeros(len(x), bool)
    in_other[tris[label != root].ravel()] = True
    in_main &= ~wall
    in_other &= ~wall & ~in_main
    return in_main, in_other


class Frame:
    def __init__(self, t, path):
        self.t = t
        self.x, self.v, self.tris, self.isolated, self.wall = load(path)
        self.main, self.other = main_body(self.x, self.tris, self.wall)
        idx = np.where(self.main)[0]
        self.front = idx[np.argmax(self.x[idx, 0])]

    def state(self, i):
        if self.main[i]:
            return "main body"
        if self.other[i]:
            return "another body"
        if i in self.isolated:
            return "a free node"
        return "not meshed"

    def nearest(self, p, tol):
        """The fluid node nearest p, or None beyond tol."""
        d = np.hypot(*(self.x - p).T)
        d[self.wall] = np.inf
        k = int(np.argmin(d))
        return k if d[k] < tol else None


def study(run, h, a, min_jump, counts):
    window = frames(run)
    dts = np.diff([t for t, _ in window])
    # Frame k follows frame k - 1 by one step where their gap is within ten times the median
    # gap: the step frames outnumber the output frames, and a dam break's steps vary by less
    # than that over the window, while the output interval is far longer.
    step = np.median(dts)
    one_step = [False] + [bool(d <= 10 * step) for d in dts]
    fs = []
    t_scale = math.sqrt(2 * 9.81 / a)
    for k, (t, f) in enumerate(window):
        fr = Frame(t, f"{run}/{f}")
        fs.append(fr)
        if not one_step[k]:
            continue
        p, q = fs[k - 1], fr
        dt = q.t - p.t
        jump = q.x[q.front, 0] - p.x[p.front, 0]
        if abs(jump) <= min_jump * h:
            continue
        head = f"{run} T = {q.t * t_scale:.4f}: {jump / h:+.2f} h"
        if jump > 0:
            back = p.nearest(q.x[q.front] - q.v[q.front] * dt, 0.25 * h)
            if back is None:
                kind = "forward, onto a node inserted in this step"
                detail = ""
            elif p.main[back]:
                kind = "forward, onto a node of the main body"
                detail = ""
            else:
                # Follow it back, step by step within the window, to the step at which it left
                # the main body.
                j, i, seen, inserted = k - 1, back, {p.state(back)}, False
                while one_step[j] and not fs[j].main[i]:
                    prev = fs[j - 1].nearest(fs[j].x[i] - fs[j].v[i] * (fs[j].t - fs[j - 1].t),
                                             0.25 * h)
                    if prev is None:
                        inserted = True
                        break
                    i, j = prev, j - 1
                    seen.add(fs[j].state(i))
                seen.discard("main body")
                speeds = (f"speed {np.hypot(*q.v[q.front]):.2f} m/s against the old front's "
                          f"{np.hypot(*p.v[p.front]):.2f}")
                if not fs[j].main[i]:
                    kind = ("forward, onto a node inserted into a piece already off the main "
                            "body" if inserted else "forward, onto a node already off the main "
                            "body when the window began")
                    detail = f"; traced back {k - j} steps (as {', '.join(sorted(seen))}), {speeds}"
                else:
                    kind = ("forward, onto the front's own node that had left the main body"
                            if fs[j].front == i else "forward, onto a node that had left the "
                            "main body behind the front")
                    behind = (fs[j].x[fs[j].front, 0] - fs[j].x[i, 0]) / h
                    detail = (f"; it left {k - j} steps before ({behind:.2f} h behind the front "
                              f"then; since as {', '.join(sorted(seen))}), {speeds}")
        else:
            fwd = q.nearest(p.x[p.front] + p.v[p.front] * dt, 0.25 * h)
            kind = ("back, the old front removed" if fwd is None
                    else f"back, the old front now in {q.state(fwd)}")
            detail = ""
        counts[kind] = counts.get(kind, 0) + 1
        print(f"{head}, {kind}{detail}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--h", type=float, default=0.001825)
    ap.add_argument("--min", type=float, default=1.5)
    ap.add_argument("--a", type=float, default=0.146)
    args = ap.parse_args()
    counts = {}
    for run in args.runs:
        study(run, args.h, args.a, args.min, counts)
    print(f"\njumps of more than {args.min} h over {len(args.runs)} runs:", file=sys.stderr)
    for kind, n in sorted(counts.items(), key=lambda kv: -kv[1]):
        print(f"  {n:3d}  {kind}", file=sys.stderr)


if __name__ == "__main__":
    main()
