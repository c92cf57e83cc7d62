#!/usr/bin/env python3
"""Initial positions of the settling-bed DEM case (both LIGGGHTS and YADE read them).

2,000 spheres (r = 2 mm) on a 20 x 20 x 5 cubic lattice of 5 mm spacing:
    x = 0.005*(i + 0.5) + dx,  y = 0.005*(j + 0.5) + dy,  z = 0.05 + 0.005*k
loop order k (outermost), j, i (innermost); id = 0-based index in that order.
dx then dy (two draws per particle, in that order) = (2u - 1)*0.3e-3 with
u = (s >> 11) * 2**-53, s = next SplitMix64 output, seed 20261212.
All arithmetic in IEEE double exactly as written; floats written with repr() (round-trip exact).

Usage: generate_lattice.py [output.csv]   (default: settling_bed_initial.csv next to this file)
"""
import os
import sys

MASK = (1 << 64) - 1
SEED = 20261212
R = 0.002
JITTER = 0.3e-3


class SplitMix64:
    def __init__(self, seed):
        self.state = seed & MASK

    def next(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)

    def uniform(self):
        # (s >> 11) is an integer < 2**53, exactly representable; * 2**-53 is exact.
        return float(self.next() >> 11) * (2.0 ** -53)


def lattice():
    rng = SplitMix64(SEED)
    rows = []
    pid = 0
    for k in range(5):
        for j in range(20):
            for i in range(20):
                dx = (2.0 * rng.uniform() - 1.0) * JITTER
                dy = (2.0 * rng.uniform() - 1.0) * JITTER
                x = 0.005 * (i + 0.5) + dx
                y = 0.005 * (j + 0.5) + dy
                z = 0.05 + 0.005 * k
                rows.append((pid, x, y, z, R))
                pid += 1
    return rows


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "settling_bed_initial.csv")
    with open(out, "w") as f:
        f.write("id,x,y,z,r\n")
        for pid, x, y, z, r in lattice():
            f.write(f"{pid},{x!r},{y!r},{z!r},{r!r}\n")


if __name__ == "__main__":
    main()
