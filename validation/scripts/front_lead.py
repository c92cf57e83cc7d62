#!/usr/bin/env python3
"""How far a dam break's last node runs ahead of its deep front, how much it jumps, and how the
floor slows the surge (numpy; frames are read with plot_front_tip.py, which needs matplotlib).

Usage: front_lead.py RUN_DIR... [--window 1.5,2.5] [--profile 0.195] [--plot OUT.png [--title TEXT]] [--a 0.146]

Each RUN_DIR is a coupler output folder of the dam break whose series.csv has the probes
`front_x` (the main body's last node) and `front_x_deep` (where the body is a/10 deep). Over the
window of T = t sqrt(2g/a) it prints per run, in units of a:
  lead  the mean of front_x - front_x_deep: the leading edge thinner than a/10;
  jump  the largest change of front_x from one step to the next: a film that the alpha shape
        joins to the body or cuts off moves it by its length, a front that only advances by
        about one spacing.
and the mean and sample standard deviation over the runs given. A run that has not reached
the end of the window is skipped (named on stderr).

With --profile t (s): the frame nearest t of every run; over the nodes within 0.5 a behind the
deep front (the last fluid node more than a/10 above the floor), the mean horizontal velocity in
bands of height above the floor, relative to that of the band 0.1 a to 0.2 a; the mean over the
runs. Frames are those of the run's output (`time.output_interval`, or `time.step_frames`).

With --plot OUT.png: front_x and front_x_deep of every run against T over the window.
"""
import argparse
import csv
import math
import sys
import warnings

import numpy as np

from plot_front_tip import frames, read_vtu

BANDS_MM = [0, 0.5, 1, 2, 3, 4, 6, 9, 14.6]


def fronts(run, a):
    """T, front_x / a and front_x_deep / a of every step of a run."""
    with open(f"{run}/series.csv") as f:
        rows = list(csv.DictReader(f))
    t_scale = math.sqrt(2 * 9.81 / a)
    T = np.array([float(r["t"]) for r in rows]) * t_scale
    front = np.array([float(r["front_x"]) for r in rows]) / a
    deep = np.array([float(r["front_x_deep"]) for r in rows]) / a
    return T, front, deep


def plot(runs, window, a, out, title):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, run in enumerate(runs):
        T, front, deep = fronts(run, a)
        m = (T >= window[0]) & (T <= window[1])
        line, = ax.plot(T[m], front[m], lw=0.9, label=run.rstrip("/").split("/")[-1])
        ax.plot(T[m], deep[m], lw=0.9, ls="--", color=line.get_color(),
                label="a/10 deep" if k == 0 else None)
    ax.set_xlabel("T = t (2g/a)^1/2")
    ax.set_ylabel("Z = x / a")
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    plt.tight_layout()
    plt.savefig(out, dpi=110)


def measures(run, window, a):
    T, front, deep = fronts(run, a)
    if T[-1] < window[1]:
        return None
    m = (T >= window[0]) & (T <= window[1])
    return (front - deep)[m].mean(), np.abs(np.diff(front[m])).max()


def profile(run, t, a):
    """u / U per band of BANDS_MM at the frame nearest t, or None if the run has no frame."""
    available = frames(run)
    if not available:
        return None
    _, file = min(available, key=lambda f: abs(f[0] - t))
    v = read_vtu(f"{run}/{file}")
    x = v["Points"].reshape(-1, 3)[:, :2]
    u = v["velocity"].reshape(-1, 3)[:, 0]
    fluid = (v["wall"] < 0) & (x[:, 1] < 0.3 * a)
    deep = x[fluid & (x[:, 1] > 0.1 * a), 0].max()
    band = fluid & (x[:, 0] > deep - 0.5 * a) & (x[:, 0] < deep)
    y = x[:, 1]
    body = u[band & (y >= 0.1 * a) & (y < 0.2 * a)].mean()
    out = []
    for lo, hi in zip(BANDS_MM[:-1], BANDS_MM[1:]):
        m = band & (y >= lo / 1000) & (y < hi / 1000)
        out.append(u[m].mean() / body if m.any() else np.nan)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--window", default="1.5,2.5")
    ap.add_argument("--profile", type=float, help="time t (s) of the velocity profile")
    ap.add_argument("--plot", help="PNG of front_x and front_x_deep against T")
    ap.add_argument("--title", help="title of the --plot figure")
    ap.add_argument("--a", type=float, default=0.146)
    args = ap.parse_args()
    if args.profile is not None:
        found = [p for p in (profile(r, args.profile, args.a) for r in args.runs) if p]
        if not found:
            sys.exit("no run has frames")
        with warnings.catch_warnings():  # a band no run has a node in stays NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(np.array(found), axis=0)
        print(f"u / U at t = {args.profile} s, {len(found)} runs: " + ", ".join(
            f"{lo}-{hi} mm {q:.2f}" for lo, hi, q in zip(BANDS_MM[:-1], BANDS_MM[1:], mean)
            if not np.isnan(q)))
        return
    window = [float(w) for w in args.window.split(",")]
    if args.plot:
        plot(args.runs, window, args.a, args.plot, args.title)
    found = []
    for run in args.runs:
        m = measures(run, window, args.a)
        if m is None:
            print(f"{run}: does not reach T = {window[1]}; skipped", file=sys.stderr)
            continue
        print(f"{run}: lead {m[0]:.3f} a, largest jump {m[1]:.3f} a")
        found.append(m)
    if not found:
        sys.exit("no run covers the window")
    v = np.array(found)
    sd = v.std(axis=0, ddof=1) if len(v) > 1 else np.zeros(2)
    print(f"{len(v)} runs, T = {window[0]} to {window[1]}: lead {v[:, 0].mean():.3f} "
          f"± {sd[0]:.3f} a, largest jump {v[:, 1].mean():.3f} ± {sd[1]:.3f} a "
          f"(at most {v[:, 1].max():.3f} a)")


if __name__ == "__main__":
    main()
