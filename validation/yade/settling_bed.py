# Case 3, settling_bed (YADE): 2,000 spheres from validation/dem_inputs/settling_bed_initial.csv
# (read here; body id = CSV id, walls are appended after the spheres) settle in a 0.1 x 0.1 m
# box with an open top: utils.wall planes z = 0, x = 0, x = 0.1, y = 0, y = 0.1 (same material,
# Ig2_Wall_Sphere_ScGeom(hertzian=True)). dt = 1e-5 s, 50,000 steps (0.5 s), one thread (-j1).
# Writes into <raw_dir>: settling_bed_series_raw.txt (step z_cm z_max ke_trans ke_rot, every
# 100 steps from step 0; ke_rot = sum 1/2 w.(I w) with YADE's sphere inertia 2/5 m r^2;
# velocities are YADE's leapfrog v_{n-1/2}), settling_bed_final_raw.txt (id x y z r after
# 50,000 steps), settling_bed_wall_seconds.txt (wall time of the 500 x O.run(100) loop,
# recording included; setup excluded).
# Run: yade -n -j1 -x settling_bed.py <initial.csv> <raw_dir>
import csv, os, sys, time
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade sets argv[0] = script
from common import *

init_csv, raw = sys.argv[1], sys.argv[2]
mat = material()
ids = []
with open(init_csv) as f:
    for n, row in enumerate(csv.DictReader(f)):
        assert int(row['id']) == n
        ids.append(O.bodies.append(utils.sphere((float(row['x']), float(row['y']), float(row['z'])),
                                                float(row['r']), material=mat)))
assert ids == list(range(2000))
for pos, axis in (((0, 0, 0), 2), ((0, 0, 0), 0), ((0.1, 0, 0), 0), ((0, 0, 0), 1), ((0, 0.1, 0), 1)):
    O.bodies.append(utils.wall(pos, axis=axis, sense=0, material=mat))
engines((0, 0, -9.81))
O.dt = 1e-5

series = []


def record():
    zs = []
    ket = 0.0
    ker = 0.0
    for i in ids:
        s = O.bodies[i].state
        zs.append(s.pos[2])
        ket += 0.5 * s.mass * s.vel.squaredNorm()
        w = s.angVel
        ker += 0.5 * (s.inertia[0] * w[0] ** 2 + s.inertia[1] * w[1] ** 2 + s.inertia[2] * w[2] ** 2)
    series.append((O.iter, sum(zs) / len(zs), max(zs), ket, ker))


record()
t0 = time.perf_counter()
t_rec = 0.0
for k in range(500):
    O.run(100, True)
    t1 = time.perf_counter()
    record()
    t_rec += time.perf_counter() - t1
wall = time.perf_counter() - t0
assert O.iter == 50000
print(f'wall {wall:.3f} s, of which recording {t_rec:.3f} s')
with open(os.path.join(raw, 'settling_bed_series_raw.txt'), 'w') as f:
    f.write('step z_cm z_max ke_trans ke_rot\n')
    for r in series:
        f.write(f'{r[0]} ' + ' '.join(fmt(v) for v in r[1:]) + '\n')
with open(os.path.join(raw, 'settling_bed_final_raw.txt'), 'w') as f:
    f.write('id x y z r\n')
    for i in ids:
        b = O.bodies[i]
        f.write(f'{i} {fmt(b.state.pos[0])} {fmt(b.state.pos[1])} {fmt(b.state.pos[2])} {fmt(b.shape.radius)}\n')
with open(os.path.join(raw, 'settling_bed_wall_seconds.txt'), 'w') as f:
    f.write(f'{wall!r}\n')
