# Case 1, bounce (YADE): one sphere dropped from rest, centre at z = r + 0.05097 m, onto the wall
# z = 0 (utils.wall, Hertz sphere-plane contact). dt = 1e-6 s, 110,000 steps (0.11 s).
# Writes <raw_dir>/bounce_raw.txt: "step z vz" per step; step n = state after n steps
# (PyRunner after NewtonIntegrator: position x_n and leapfrog velocity v_{n-1/2}).
# Run: yade -n -j1 -x bounce.py <raw_dir>
import os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade sets argv[0] = script
from common import *

raw = sys.argv[1] if len(sys.argv) > 1 else '.'
mat = material()
O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=0, material=mat))
b = O.bodies.append(utils.sphere((0, 0, R + 0.05097), R, material=mat))
engines((0, 0, -9.81))
O.dt = 1e-6
rows = []


def rec():
    s = O.bodies[b].state
    rows.append((O.iter + 1, s.pos[2], s.vel[2]))


O.engines = O.engines + [PyRunner(command='rec()', iterPeriod=1, initRun=True)]
O.run(110000, True)
with open(os.path.join(raw, 'bounce_raw.txt'), 'w') as f:
    f.write('step z vz\n')
    for n, z, vz in rows:
        f.write(f'{n} {fmt(z)} {fmt(vz)}\n')
