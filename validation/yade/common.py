# Shared YADE setup of the DEM cross-checks (imported by bounce.py, two_spheres.py,
# settling_bed.py; run with `yade -n -j1 -x <script> <raw_dir>`).
# Physics: spheres r = 2 mm, rho = 2500, E = 5e6 Pa, nu = 0.3, e = 0.5 (en = es = 0.5, given
# explicitly: without en/es the Mindlin law is undamped), mu = 0.5 (frictionAngle = atan 0.5),
# walls of the same material. Hertz-Mindlin with tangential history:
# Ip2_FrictMat_FrictMat_MindlinPhys + Law2_ScGeom_MindlinPhys_Mindlin, no adhesion, no moments.
# Sphere-wall: Ig2_Wall_Sphere_ScGeom(hertzian=True) (the wall's equivalent radius is 1e8 r, so
# R* = r to 1e-8; the default hertzian=False uses R1 = r, i.e. R* = r/2, a 2r "wall sphere").
# NewtonIntegrator(damping=0): its default numerical damping is 0.2.
import math
import os
from yade import *
from yade import utils

R = 0.002
RHO = 2500.0
E = 5e6
NU = 0.3
EN = float(os.environ.get("DEM_REFERENCE_RESTITUTION", "0.5"))  # diagnostic override only
MU = 0.5


def material():
    return O.materials.append(FrictMat(young=E, poisson=NU, density=RHO,
                                       frictionAngle=math.atan(MU), label='grain'))


def engines(gravity):
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
        InteractionLoop(
            [Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom(hertzian=True)],
            [Ip2_FrictMat_FrictMat_MindlinPhys(en=MatchMaker(algo='val', val=EN),
                                               es=MatchMaker(algo='val', val=EN))],
            [Law2_ScGeom_MindlinPhys_Mindlin()]),
        NewtonIntegrator(damping=0.0, gravity=gravity),
    ]


def fmt(v):
    return repr(float(v))
