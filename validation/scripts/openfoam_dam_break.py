#!/usr/bin/env python3
"""The issue-2 dam break in OpenFOAM's interFoam (VOF), a peer for our PFEM front.

Martin & Moyce's front is ahead of ours early on (validation/README.md, "Issue 2, check by
check"). This runs the same dam break in a code of another family on the same machine:
a column a x 2a at the left wall of a tank 4a wide and 3a high (open top), water
rho = 1000, mu = 1e-3, air rho = 1, nu = 1.48e-5, g = 9.81, no-slip walls, laminar, a uniform
mesh of n cells per a. Its fronts are measured as ours are and written as a series.csv that
`cargo run --release -p validation --bin dam_break -- OUT --a A` compares with the experiment.

    python3 validation/scripts/openfoam_dam_break.py --n 40 --out out/of_n40
    cargo run --release -p validation --bin dam_break -- out/of_n40 --a 0.146

Options: --sigma (surface tension, N/m; default 0, as the PFEM model has none), --rho-air
(kg/m3, default 1), --a (column
width, m; 0.146 as cases/dam_break.toml, 0.05715 is Martin & Moyce's 2.25 in), --t-end (s;
default T = 3.2), --write-dt (s; default 0.025 in T), --max-co (interFoam's maxCo and
maxAlphaCo, default 0.5).

Fronts, from alpha.water (the water fraction) at each written time:
- front_x: the largest x where alpha = 0.5, over the cells with alpha >= 0.5 that connect
  (through faces) to the column's corner cell, interpolated linearly between cell centres.
  A VOF field cannot carry water thinner than about a cell, so this is the counterpart of a
  front a cell deep, not of our front_x's film one node thick.
- front_x_deep: the largest x where the water is at least a/10 deep (our front_x_deep,
  min_depth = 0.1 a): the last alpha = 0.5 crossing along the line y = a/10.
- column_height: sum(alpha dy) over the first column of cells, dx/2 from the left wall;
  column_height_005a: the same 0.05 a from the wall, interpolated between the columns.
- fluid_kinetic_energy: the water's, sum(1/2 rho_water alpha |U|^2) over the cells, J per metre
  of depth as ours; max_water_speed: the largest |U| of a cell with alpha >= 0.5.

Needs the Debian package openfoam (installed here if missing, as rerun_dem_references
installs LIGGGHTS and YADE) and numpy.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
from collections import deque
from pathlib import Path

import numpy as np

RHO_WATER = 1000.0

HEADER = """FoamFile
{{
    version     2.0;
    format      ascii;
    class       {cls};
    location    "{loc}";
    object      {obj};
}}
"""


def foam(cls, loc, obj, body):
    return HEADER.format(cls=cls, loc=loc, obj=obj) + body


def write_case(case, n, a, sigma, rho_air, t_end, max_co, write_dt):
    nx, ny = 4 * n, 3 * n
    (case / "system").mkdir(parents=True)
    (case / "constant").mkdir()
    (case / "0").mkdir()
    files = {
        "system/blockMeshDict": foam("dictionary", "system", "blockMeshDict", f"""
scale {a!r};
vertices ((0 0 0) (4 0 0) (4 3 0) (0 3 0) (0 0 0.1) (4 0 0.1) (4 3 0.1) (0 3 0.1));
blocks (hex (0 1 2 3 4 5 6 7) ({nx} {ny} 1) simpleGrading (1 1 1));
edges ();
boundary
(
    leftWall {{ type wall; faces ((0 4 7 3)); }}
    rightWall {{ type wall; faces ((1 2 6 5)); }}
    lowerWall {{ type wall; faces ((0 1 5 4)); }}
    atmosphere {{ type patch; faces ((3 7 6 2)); }}
);
mergePatchPairs ();
"""),
        "system/setFieldsDict": foam("dictionary", "system", "setFieldsDict", f"""
defaultFieldValues (volScalarFieldValue alpha.water 0);
regions
(
    boxToCell
    {{
        box (-1 -1 -1) ({a * (1 + 1e-9)!r} {2 * a * (1 + 1e-9)!r} 1);
        fieldValues (volScalarFieldValue alpha.water 1);
    }}
);
"""),
        "system/controlDict": foam("dictionary", "system", "controlDict", f"""
application     interFoam;
startFrom       startTime;
startTime       0;
stopAt          endTime;
endTime         {t_end!r};
deltaT          1e-5;
writeControl    adjustable;
writeInterval   {write_dt!r};
purgeWrite      0;
writeFormat     ascii;
writePrecision  8;
writeCompression off;
timeFormat      general;
timePrecision   8;
runTimeModifiable no;
adjustTimeStep  yes;
maxCo           {max_co!r};
maxAlphaCo      {max_co!r};
maxDeltaT       1;
"""),
        "system/fvSchemes": foam("dictionary", "system", "fvSchemes", """
ddtSchemes { default Euler; }
gradSchemes { default Gauss linear; }
divSchemes
{
    div(rhoPhi,U)  Gauss linearUpwind grad(U);
    div(phi,alpha)  Gauss vanLeer;
    div(phirb,alpha) Gauss linear;
    div(((rho*nuEff)*dev2(T(grad(U))))) Gauss linear;
}
laplacianSchemes { default Gauss linear corrected; }
interpolationSchemes { default linear; }
snGradSchemes { default corrected; }
"""),
        "system/fvSolution": foam("dictionary", "system", "fvSolution", """
solvers
{
    "alpha.water.*"
    {
        nAlphaCorr 2; nAlphaSubCycles 1; cAlpha 1; MULESCorr yes; nLimiterIter 5;
        solver smoothSolver; smoother symGaussSeidel; tolerance 1e-8; relTol 0;
    }
    "pcorr.*" { solver PCG; preconditioner DIC; tolerance 1e-5; relTol 0; }
    p_rgh { solver PCG; preconditioner DIC; tolerance 1e-07; relTol 0.05; }
    p_rghFinal { $p_rgh; relTol 0; }
    U { solver smoothSolver; smoother symGaussSeidel; tolerance 1e-06; relTol 0; }
}
PIMPLE { momentumPredictor no; nOuterCorrectors 1; nCorrectors 3; nNonOrthogonalCorrectors 0; }
relaxationFactors { equations { ".*" 1; } }
"""),
        "constant/g": foam("uniformDimensionedVectorField", "constant", "g", """
dimensions [0 1 -2 0 0 0 0];
value (0 -9.81 0);
"""),
        "constant/turbulenceProperties": foam("dictionary", "constant", "turbulenceProperties",
                                              "simulationType laminar;\n"),
        "constant/transportProperties": foam("dictionary", "constant", "transportProperties", f"""
phases (water air);
water {{ transportModel Newtonian; nu 1e-06; rho {RHO_WATER!r}; }}
air {{ transportModel Newtonian; nu 1.48e-05; rho {rho_air!r}; }}
sigma {sigma!r};
"""),
        "0/U": foam("volVectorField", "0", "U", """
dimensions [0 1 -1 0 0 0 0];
internalField uniform (0 0 0);
boundaryField
{
    leftWall { type noSlip; }
    rightWall { type noSlip; }
    lowerWall { type noSlip; }
    atmosphere { type pressureInletOutletVelocity; value uniform (0 0 0); }
    defaultFaces { type empty; }
}
"""),
        "0/p_rgh": foam("volScalarField", "0", "p_rgh", """
dimensions [1 -1 -2 0 0 0 0];
internalField uniform 0;
boundaryField
{
    leftWall { type fixedFluxPressure; value uniform 0; }
    rightWall { type fixedFluxPressure; value uniform 0; }
    lowerWall { type fixedFluxPressure; value uniform 0; }
    atmosphere { type totalPressure; p0 uniform 0; }
    defaultFaces { type empty; }
}
"""),
        "0/alpha.water": foam("volScalarField", "0", "alpha.water", """
dimensions [0 0 0 0 0 0 0];
internalField uniform 0;
boundaryField
{
    leftWall { type zeroGradient; }
    rightWall { type zeroGradient; }
    lowerWall { type zeroGradient; }
    atmosphere { type inletOutlet; inletValue uniform 0; value uniform 0; }
    defaultFaces { type empty; }
}
"""),
    }
    for name, text in files.items():
        (case / name).write_text(text)


def ensure_openfoam():
    if shutil.which("interFoam"):
        return
    sudo = [] if os.geteuid() == 0 else ["sudo"]
    print("interFoam not found: installing the Debian package openfoam", flush=True)
    subprocess.run(sudo + ["apt-get", "update", "-qq"], check=True)
    subprocess.run(sudo + ["apt-get", "install", "-y", "--no-install-recommends", "openfoam"],
                   check=True)


def run(case, tool, log):
    env = dict(os.environ)
    # Debian's binaries find their etc/ through WM_PROJECT_DIR (no bashrc needs sourcing).
    env.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    with open(case / f"log.{tool}", "w") as f:
        r = subprocess.run([tool, "-case", str(case)], stdout=f, stderr=subprocess.STDOUT,
                           env=env)
    if r.returncode != 0:
        sys.exit(f"{tool} failed (exit {r.returncode}); see {case / ('log.' + tool)}")
    if log:
        print(f"{tool}: done", flush=True)


def read_alpha(path, count):
    text = path.read_text()
    m = re.search(r"internalField\s+nonuniform\s+List<scalar>\s*(\d+)\s*\(", text)
    if m is None:
        m = re.search(r"internalField\s+uniform\s+([-+0-9.eE]+)", text)
        if m is None:
            sys.exit(f"{path}: no internalField")
        return np.full(count, float(m.group(1)))
    n = int(m.group(1))
    if n != count:
        sys.exit(f"{path}: {n} values, expected {count}")
    end = text.index(")", m.end())
    return np.array(text[m.end():end].split(), dtype=float)


def written_times(case):
    """(t, folder) of every time directory of `case` with an alpha.water, in order."""
    return sorted((float(d.name), d) for d in Path(case).iterdir()
                  if re.fullmatch(r"[0-9.eE+-]+", d.name) and (d / "alpha.water").exists())


def read_velocity(path, count):
    """The cell velocities of a U file, (count, 2)."""
    text = path.read_text()
    m = re.search(r"internalField\s+nonuniform\s+List<vector>\s*(\d+)\s*\(", text)
    if m is None:
        if re.search(r"internalField\s+uniform\s+\(", text):
            return np.zeros((count, 2))
        sys.exit(f"{path}: no internalField")
    if int(m.group(1)) != count:
        sys.exit(f"{path}: {m.group(1)} vectors, expected {count}")
    end = text.index("\n)", m.end())
    values = np.array(text[m.end():end].replace("(", " ").replace(")", " ").split(), dtype=float)
    return values.reshape(count, 3)[:, :2]


def connected(wet):
    """Cells of `wet` (ny x nx booleans) face-connected to the corner cell (0, 0)."""
    ny, nx = wet.shape
    seen = np.zeros_like(wet)
    if not wet[0, 0]:
        return seen
    seen[0, 0] = True
    queue = deque([(0, 0)])
    while queue:
        j, i = queue.popleft()
        for dj, di in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            q, r = j + dj, i + di
            if 0 <= q < ny and 0 <= r < nx and wet[q, r] and not seen[q, r]:
                seen[q, r] = True
                queue.append((q, r))
    return seen


def last_crossing(values, x, level):
    """The largest x where `values` (at cell centres x) falls through `level`, interpolated."""
    above = np.nonzero(values >= level)[0]
    if above.size == 0:
        return float("nan")
    i = above[-1]
    if i + 1 >= values.size:
        return float(x[i])
    v0, v1 = values[i], values[i + 1]
    return float(x[i] + (v0 - level) / (v0 - v1) * (x[i + 1] - x[i]))


def fronts(alpha, n, a):
    nx, ny = 4 * n, 3 * n
    d = a / n
    f = alpha.reshape(ny, nx)
    x = (np.arange(nx) + 0.5) * d
    body = connected(f >= 0.5)
    front = float("nan")
    for j in range(ny):
        cols = np.nonzero(body[j])[0]
        if cols.size == 0:
            continue
        i = cols[-1]
        row = f[j, : min(i + 2, nx)]
        front = np.nanmax([front, last_crossing(row, x[: row.size], 0.5)])
    # Where the surface is single-valued, "the water column is at least a/10 deep at x" is
    # "alpha(x, a/10) >= 0.5": the 0.5 crossing along the line y = a/10, with alpha
    # interpolated linearly between the two rows of cell centres around it.
    y = 0.1 * a / d - 0.5
    j = int(np.floor(y))
    line = f[j] + (f[j + 1] - f[j]) * (y - j)
    deep = last_crossing(line, x, 0.5)
    heights = f.sum(axis=0) * d
    return front, deep, heights[0], float(np.interp(0.05 * a, x, heights))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=40, help="cells per column width a")
    p.add_argument("--a", type=float, default=0.146, help="column width, m")
    p.add_argument("--sigma", type=float, default=0.0, help="surface tension, N/m")
    p.add_argument("--rho-air", type=float, default=1.0, help="air density, kg/m3")
    p.add_argument("--t-end", type=float, default=None, help="end time, s (default T = 3.2)")
    p.add_argument("--write-dt", type=float, default=None,
                   help="interval of the written fields, s (default 0.025 in T)")
    p.add_argument("--max-co", type=float, default=0.5, help="maxCo and maxAlphaCo")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--reuse", action="store_true", help="extract from an existing case")
    args = p.parse_args()
    if args.n < 4 or args.a <= 0 or args.sigma < 0 or args.max_co <= 0 or args.rho_air <= 0 \
            or (args.write_dt is not None and args.write_dt <= 0):
        sys.exit("need --n >= 4, --a > 0, --sigma >= 0, --max-co > 0, --rho-air > 0, --write-dt > 0")
    g = 9.81
    t_scale = (args.a / (2 * g)) ** 0.5
    t_end = args.t_end if args.t_end is not None else 3.2 * t_scale
    write_dt = args.write_dt if args.write_dt is not None else 0.025 * t_scale
    case = args.out / "case"
    if not args.reuse:
        ensure_openfoam()
        if case.exists():
            shutil.rmtree(case)
        write_case(case, args.n, args.a, args.sigma, args.rho_air, t_end, args.max_co, write_dt)
        for tool in ("blockMesh", "setFields", "interFoam"):
            run(case, tool, log=True)
    count = 12 * args.n * args.n
    times = written_times(case)
    if len(times) < 2:
        sys.exit(f"{case}: no written times")
    rows = []
    for t, d in times:
        if t == 0.0:
            continue
        alpha = read_alpha(d / "alpha.water", count)
        front, deep, height, height_out = fronts(alpha, args.n, args.a)
        u = read_velocity(d / "U", count)
        speed2 = (u ** 2).sum(axis=1)
        # Per metre of depth, as our 2D fluid_kinetic_energy: the water's share of each cell.
        energy = 0.5 * RHO_WATER * (alpha * speed2).sum() * (args.a / args.n) ** 2
        water = alpha >= 0.5
        fastest = float(np.sqrt(speed2[water].max())) if water.any() else 0.0
        rows.append((t, front, deep, height, height_out, energy, fastest))
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "series.csv", "w") as f:
        f.write("t,front_x,front_x_deep,column_height,column_height_005a,fluid_kinetic_energy,"
                "max_water_speed\n")
        for r in rows:
            f.write(",".join(f"{v:.10e}" for v in r) + "\n")
    print(f"{len(rows)} times to t = {rows[-1][0]:.4f} s in {args.out / 'series.csv'}")


if __name__ == "__main__":
    main()
