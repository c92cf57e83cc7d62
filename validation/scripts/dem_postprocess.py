#!/usr/bin/env python3
"""Post-processing shared by the LIGGGHTS and YADE DEM reference runs.

Both codes write the same raw files into a scratch directory; this script turns them into the
committed CSVs of validation/<code>/out/. One definition of every measured figure for both codes:

Contact events (bounce, two_spheres), from the per-step raw trace (one row per time step n,
t = n*dt, the state at the end of step n):
  overlap delta_n = r - z_n (sphere on the plane z = 0) or 2r - (x2_n - x1_n) (two spheres).
  first contact step a = first n with delta_n > 0; separation step b = first n > a with
  delta_n <= 0.
  contact_duration = (b - a)*dt  (number of steps with overlap > 0, times dt).
  impact_speed     = |v| at step a-1 (bounce: -vz; two spheres: vx1 - vx2).
  rebound_speed    = v at step b (bounce: vz; two spheres: vx2 - vx1).
  restitution      = rebound_speed / impact_speed.
  hertz_contact_duration_theory = 2.8683*(m*^2/(R* E*^2 v))^(1/5), E* = E/(2(1-nu^2)),
  v = impact_speed; bounce: R* = r, m* = m; two spheres: R* = r/2, m* = m/2.
Row n is the state after n steps. LIGGGHTS prints x_n, v_n of velocity Verlet (x_n is the
position the contact force of step n used); YADE records after NewtonIntegrator, labelled
O.iter + 1: the position after n steps and the leapfrog velocity that produced it (v_{n-1/2}).

Settling bed: series every 1e-3 s; kinetic_energy = translational + rotational (I = 2/5 m r^2);
t_ke_below_1e-6_peak = first time after the peak sample at which KE < 1e-6*peak, linearly
interpolated (linear in KE and t) between the two 1e-3 s samples that bracket the crossing.
solid_fraction: particles with 0.01 <= x <= 0.09 and 0.01 <= y <= 0.09; exact volume of each
sphere between z = 0 and z = H = 0.008, summed, divided by 0.08*0.08*H.

Usage:
  dem_postprocess.py liggghts-atoms <initial.csv> <include.in>
  dem_postprocess.py liggghts-settling-raw <settling log> <final dump> <raw_dir>
  dem_postprocess.py bounce      <raw_dir> <out_dir> [suffix]
  dem_postprocess.py two_spheres <raw_dir> <out_dir> [suffix]
  (suffix, e.g. _elastic: summary written to bounce<suffix>.csv, no trace)
  dem_postprocess.py settling    <raw_dir> <out_dir>
Raw files: bounce_raw.txt (step z vz), two_spheres_raw.txt (step x1 x2 vx1 vx2),
settling_bed_series_raw.txt (step z_cm z_max ke_trans ke_rot), settling_bed_final_raw.txt
(id x y z r, ids 0-based), settling_bed_wall_seconds.txt (one number).
"""
import math
import sys

R = 0.002
RHO = 2500.0
E = 5e6
NU = 0.3
MASS = 4.0 / 3.0 * math.pi * R ** 3 * RHO
ESTAR = E / (2.0 * (1.0 - NU ** 2))
H_SLAB = 0.008
N_PART = 2000
N_STEPS = 50000


def hertz_time(mstar, rstar, v):
    return 2.8683 * (mstar ** 2 / (rstar * ESTAR ** 2 * v)) ** 0.2


def read_rows(path):
    rows = []
    with open(path) as f:
        for line in f:
            s = line.split()
            if not s or not (s[0][0].isdigit() or s[0][0] == '-'):
                continue  # header / title lines
            rows.append([float(v) for v in s])
    return rows


def write_summary(path, items):
    with open(path, "w") as f:
        f.write("quantity,value\n")
        for k, v in items:
            f.write(f"{k},{v!r}\n")


def duration(nsteps, dt):
    # nsteps*dt, written without the binary noise of the product (684*1e-6 = 0.0006839999...)
    return nsteps / round(1.0 / dt)


def contact_event(steps, overlap):
    a = next(n for n in range(len(steps)) if overlap[n] > 0.0)
    b = next(n for n in range(a + 1, len(steps)) if overlap[n] <= 0.0)
    return a, b


def bounce(raw_dir, out_dir, suffix="", dt=1e-6):
    rows = read_rows(f"{raw_dir}/bounce_raw.txt")
    steps = [int(r[0]) for r in rows]
    assert all(steps[i] == i + steps[0] for i in range(len(steps))), "missing steps"
    z = [r[1] for r in rows]
    vz = [r[2] for r in rows]
    a, b = contact_event(steps, [R - zi for zi in z])
    v_in = -vz[a - 1]
    v_out = vz[b]
    tc = duration(steps[b] - steps[a], dt)
    write_summary(f"{out_dir}/bounce{suffix}.csv", [
        ("dt", dt), ("impact_speed", v_in), ("rebound_speed", v_out),
        ("restitution", v_out / v_in), ("contact_duration", tc),
        ("hertz_contact_duration_theory", hertz_time(MASS, R, v_in))])
    w = int(round(2e-4 / dt))
    if suffix:
        return v_in, v_out, tc  # diagnostic runs: summary only
    with open(f"{out_dir}/bounce_trace.csv", "w") as f:
        f.write("t,z,vz\n")
        for n in range(max(0, a - w), min(len(steps), b + w + 1)):
            f.write(f"{steps[n] * dt!r},{z[n]!r},{vz[n]!r}\n")
    return v_in, v_out, tc


def two_spheres(raw_dir, out_dir, suffix="", dt=1e-6):
    rows = read_rows(f"{raw_dir}/two_spheres_raw.txt")
    steps = [int(r[0]) for r in rows]
    assert all(steps[i] == i + steps[0] for i in range(len(steps))), "missing steps"
    ov = [2 * R - (r[2] - r[1]) for r in rows]
    a, b = contact_event(steps, ov)
    v_in = rows[a - 1][3] - rows[a - 1][4]
    v_out = rows[b][4] - rows[b][3]
    tc = duration(steps[b] - steps[a], dt)
    write_summary(f"{out_dir}/two_spheres{suffix}.csv", [
        ("dt", dt), ("impact_speed", v_in), ("rebound_speed", v_out),
        ("restitution", v_out / v_in), ("contact_duration", tc),
        ("hertz_contact_duration_theory", hertz_time(MASS / 2, R / 2, v_in))])


def slab_volume(zc, r=R, h=H_SLAB):
    lo = max(0.0, zc - r)
    hi = min(h, zc + r)
    if hi <= lo:
        return 0.0
    return math.pi * (r * r * (hi - lo) - ((hi - zc) ** 3 - (lo - zc) ** 3) / 3.0)


def solid_fraction(parts):
    vol = sum(slab_volume(z, r) for (_, x, y, z, r) in parts
              if 0.01 <= x <= 0.09 and 0.01 <= y <= 0.09)
    return vol / (0.08 * 0.08 * H_SLAB)


def settling(raw_dir, out_dir, dt=1e-5):
    rows = read_rows(f"{raw_dir}/settling_bed_series_raw.txt")
    series = []
    for r in rows:
        t = int(r[0]) * dt
        series.append((t, r[1], r[2], r[3] + r[4], r[3]))
    assert len(series) == 501, len(series)
    with open(f"{out_dir}/settling_bed_series.csv", "w") as f:
        f.write("t,z_cm,z_max,kinetic_energy,translational_kinetic_energy\n")
        for s in series:
            f.write(",".join(repr(v) for v in s) + "\n")
    parts = [(int(r[0]), r[1], r[2], r[3], r[4]) for r in read_rows(f"{raw_dir}/settling_bed_final_raw.txt")]
    parts.sort()
    assert [p[0] for p in parts] == list(range(N_PART))
    with open(f"{out_dir}/settling_bed_final_positions.csv", "w") as f:
        f.write("id,x,y,z,r\n")
        for p in parts:
            f.write(f"{p[0]},{p[1]!r},{p[2]!r},{p[3]!r},{p[4]!r}\n")
    ke = [s[3] for s in series]
    ipk = max(range(len(ke)), key=lambda i: ke[i])
    thr = 1e-6 * ke[ipk]
    t_below = float("nan")
    for i in range(ipk + 1, len(ke)):
        if ke[i] < thr:
            t0, t1, k0, k1 = series[i - 1][0], series[i][0], ke[i - 1], ke[i]
            t_below = t0 + (k0 - thr) / (k0 - k1) * (t1 - t0)
            break
    with open(f"{raw_dir}/settling_bed_wall_seconds.txt") as f:
        wall = float(f.read().split()[0])
    zs = [p[3] for p in parts]
    write_summary(f"{out_dir}/settling_bed_final.csv", [
        ("z_cm", sum(zs) / len(zs)), ("z_max", max(zs)),
        ("solid_fraction", solid_fraction(parts)), ("ke_peak", ke[ipk]),
        ("t_ke_peak", series[ipk][0]),
        ("t_ke_below_1e-6_peak", t_below), ("wall_seconds", wall),
        ("particle_steps_per_second", N_PART * N_STEPS / wall), ("threads", 1)])


def liggghts_settling_raw(log_path, dump_path, raw_dir):
    """LIGGGHTS settling_bed.in log + final dump -> the common raw files."""
    lines = open(log_path).read().splitlines()
    i = next(k for k, l in enumerate(lines) if l.split()[:6] == ["Step", "Atoms", "zave", "zmax", "ket", "ker"])
    rows = []
    for l in lines[i + 1:]:
        if l.startswith("Loop time"):
            wall = float(l.split()[3])
            assert l.split()[8] == "50000", l
            break
        s = l.split()
        assert int(s[1]) == N_PART, l  # no atom lost
        rows.append((int(s[0]), s[2], s[3], s[4], s[5]))
    with open(f"{raw_dir}/settling_bed_series_raw.txt", "w") as f:
        f.write("step z_cm z_max ke_trans ke_rot\n")
        for r in rows:
            f.write(" ".join(str(v) for v in r) + "\n")
    with open(f"{raw_dir}/settling_bed_wall_seconds.txt", "w") as f:
        f.write(f"{wall!r}\n")
    dump = open(dump_path).read().splitlines()
    k = next(n for n, l in enumerate(dump) if l.startswith("ITEM: ATOMS"))
    with open(f"{raw_dir}/settling_bed_final_raw.txt", "w") as f:
        f.write("id x y z r\n")
        for l in dump[k + 1:]:
            s = l.split()
            f.write(f"{int(s[0]) - 1} {s[1]} {s[2]} {s[3]} {float(s[4])!r}\n")  # radius column (radius, not diameter)


def liggghts_atoms(csv_path, include_path):
    with open(csv_path) as f, open(include_path, "w") as g:
        header = f.readline().strip().split(",")
        assert header == ["id", "x", "y", "z", "r"], header
        for n, line in enumerate(f):
            pid, x, y, z, r = line.strip().split(",")
            assert int(pid) == n
            g.write(f"create_atoms 1 single {x} {y} {z} units box\n")


def main():
    cmd = sys.argv[1]
    if cmd == "liggghts-atoms":
        liggghts_atoms(sys.argv[2], sys.argv[3])
    elif cmd == "liggghts-settling-raw":
        liggghts_settling_raw(sys.argv[2], sys.argv[3], sys.argv[4])
    elif cmd == "bounce":
        bounce(sys.argv[2], sys.argv[3], *sys.argv[4:5])
    elif cmd == "two_spheres":
        two_spheres(sys.argv[2], sys.argv[3], *sys.argv[4:5])
    elif cmd == "settling":
        settling(sys.argv[2], sys.argv[3])
    else:
        sys.exit(f"unknown command {cmd}")


if __name__ == "__main__":
    main()
