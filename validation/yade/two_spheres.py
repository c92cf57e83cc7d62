# Case 2, two_spheres (YADE): two spheres, no gravity, no walls, centres x = -/+(r + 0.1 mm),
# velocities +/-0.5 m/s towards each other. dt = 1e-6 s, 2,000 steps.
# Writes <raw_dir>/two_spheres_raw.txt: "step x1 x2 vx1 vx2" (state after each step).
# Run: yade -n -j1 -x two_spheres.py <raw_dir>
import os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade sets argv[0] = script
from common import *

raw = sys.argv[1] if len(sys.argv) > 1 else '.'
mat = material()
b1 = O.bodies.append(utils.sphere((-(R + 1e-4), 0, 0), R, material=mat))
b2 = O.bodies.append(utils.sphere((R + 1e-4, 0, 0), R, material=mat))
O.bodies[b1].state.vel = Vector3(0.5, 0, 0)
O.bodies[b2].state.vel = Vector3(-0.5, 0, 0)
engines((0, 0, 0))
O.dt = 1e-6
rows = []


def rec():
    s1, s2 = O.bodies[b1].state, O.bodies[b2].state
    rows.append((O.iter + 1, s1.pos[0], s2.pos[0], s1.vel[0], s2.vel[0]))


O.engines = O.engines + [PyRunner(command='rec()', iterPeriod=1, initRun=True)]
O.run(2000, True)
with open(os.path.join(raw, 'two_spheres_raw.txt'), 'w') as f:
    f.write('step x1 x2 vx1 vx2\n')
    for r in rows:
        f.write(f'{r[0]} ' + ' '.join(fmt(v) for v in r[1:]) + '\n')
