//! Where the dam break's mechanical energy goes: the remeshes against the solves, and within the
//! remeshes, which stage and where.
//!
//! Usage: `cargo run --release -p validation --bin energy_budget -- [--n 40] [--t-end 0.24]
//! [--remesh "insert_radius = 1.1"] [--slip] [--beyond 1,1.5,2]`
//!
//! Runs `cases/dam_break.toml`'s dam break (column a × 2a, a = 0.146 m, tank 4a × 3a, water,
//! the default solver and remesh settings) at spacing a/n and prints, every 0.02 s, the water's
//! kinetic energy, its potential energy against the start, and the change of the two together
//! summed over the run, split into the remeshes and the solves (the Newton loop and the position
//! update, Steps 1–8). The kinetic energy is counted twice: with lumped nodal masses (the series'
//! `fluid_kinetic_energy`) and as the P1 field's, ½ ρ ∫ |v|² dV. The solves' change is printed
//! with the volume they changed, and with the sliding wall nodes' parts
//! ([`fluid::solver::SlidingEnergy`], zero without slip walls, so in practice with `--slip`):
//! their carry of the water's velocity, what holding them in place changes, and gravity's work
//! on them.
//!
//! The remeshes' change of the field's energy is then split, from the triangles each remesh took
//! out and put in ([`fluid::mesh::record`]):
//! - by stage: the mesh of the moved and kept nodes (node removal, Delaunay, alpha shape, volume
//!   control), the insertion of nodes in large triangles, and the rest, which the record does not
//!   hold: a wall node that stops sliding takes the wall's velocity and the surface correction
//!   moves nodes, after the mesh is built, and `remesh.wall_contact_tracking` slides wall nodes
//!   before it (off in this scene);
//! - by place, the two stages only: how far behind the front (the largest x of a fluid node in
//!   the mesh before the remesh) the triangle's centroid lies, or whether it lies ahead of it,
//!   and whether it is in the floor's layer (centroid below a/10), each with the volume the
//!   remeshes moved there; and the volume they added beyond each x of `--beyond`; the inserting
//!   stage alone in the floor's layer (triangles with a wall node, and of fluid nodes only) and
//!   above it;
//! - the floor's segments (between two floor nodes) that a remesh wets or dries at the nose: a
//!   floor triangle put in whose segment was in no triangle taken out, or the other way round,
//!   with how many, their mean area and the mean height of their third node; both stages, and
//!   the inserting stage alone.
//!
//! The water has no source of energy, so the sum can only fall; viscosity takes little of it
//! before the impact on the right wall (`validation/README.md`, "A peer of another family").

use anyhow::{Context, Result};
use clap::Parser;
use fluid::mesh::record::{RemeshRecord, TriangleChanges, TriangleState};
use fluid::nodes::Vec2;
use fluid::solver::SlidingEnergy;
use fluid::FluidSolver;
use validation::dam_break::{fluid_scene, A};

#[derive(Parser)]
struct Args {
    /// Spacings per column width a.
    #[arg(long, default_value_t = 40.0)]
    n: f64,
    /// End time, s.
    #[arg(long, default_value_t = 0.24)]
    t_end: f64,
    /// Extra lines of the fluid's `[remesh]` table, e.g. "insert_radius = 1.1" (the scene
    /// field `fluid.remesh`, `cases/README.md`).
    #[arg(long, default_value = "")]
    remesh: String,
    /// Distances from the back wall, in a, beyond which to print the volume the remeshes added
    /// (`surge_volume.py` measures what the surge holds there, against interFoam's).
    #[arg(long, value_delimiter = ',', default_value = "1,1.5,2")]
    beyond: Vec<f64>,
    /// Make the tank's walls slip walls (`condition = "slip"`, no shear) instead of no-slip.
    #[arg(long)]
    slip: bool,
}

/// Bands of distance behind the front, in a: a triangle whose centroid lies between two bounds
/// (below 0: ahead of the front's last fluid node, as a floor triangle under the nose may be).
const BEHIND: [f64; 6] = [f64::NEG_INFINITY, 0.0, 0.1, 0.25, 1.0, f64::INFINITY];

/// The nose: triangles whose centroid lies less than this far behind the front, in a, or ahead
/// of it.
const NOSE: f64 = 0.25;

/// What the remeshes changed in one place: volume, field kinetic and potential energy.
#[derive(Default, Clone, Copy)]
struct Moved {
    volume: f64,
    kinetic: f64,
    potential: f64,
}

impl Moved {
    fn add(
        &mut self,
        c: &TriangleChanges,
        rho: f64,
        g: Vec2,
        within: impl Fn(&TriangleState) -> bool,
    ) {
        let only =
            |f: &dyn Fn(&TriangleState) -> f64| c.change(|t| if within(t) { f(t) } else { 0.0 });
        self.volume += only(&TriangleState::area);
        self.kinetic += only(&|t| t.kinetic_energy(rho));
        self.potential += only(&|t| t.potential_energy(rho, g));
    }

    /// The sum of `parts`.
    fn sum<'a>(parts: impl IntoIterator<Item = &'a Moved>) -> Moved {
        parts.into_iter().fold(Moved::default(), |s, m| Moved {
            volume: s.volume + m.volume,
            kinetic: s.kinetic + m.kinetic,
            potential: s.potential + m.potential,
        })
    }

    fn energy(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// The run's budget, J per m.
#[derive(Default)]
struct Budget {
    /// Kinetic (lumped) plus potential energy: remeshes, solves.
    lumped: [f64; 2],
    /// Kinetic (field) plus potential energy: remeshes, solves.
    field: [f64; 2],
    /// The field's remesh change by stage: meshed, inserted.
    stage: [Moved; 2],
    /// The meshed and inserted stages together, by band of [`BEHIND`].
    behind: [Moved; 5],
    /// Each stage alone (meshing, inserting): in the floor's layer in triangles with a wall
    /// node, of those at the [`NOSE`], in triangles of fluid nodes only, and above the layer.
    stage_places: [[Moved; 4]; 2],
    /// The volume the remeshes added beyond each of `Args::beyond`, m².
    beyond: Vec<f64>,
    /// Floor segments wetted and dried at the nose: count, summed area (m²) and summed height
    /// of the third node (m), by stage (meshing, inserting).
    wetted: [[(usize, f64, f64); 2]; 2],
    /// Remeshes done, and those of them that inserted nodes.
    remeshes: (usize, usize),
    /// Nodes inserted at walls (a triangle with a wall node) and inside the water.
    inserted: (usize, usize),
    /// What the sliding wall nodes did in the solves, summed over the run.
    sliding: SlidingEnergy,
    /// The solves' change of the water's volume, m².
    solve_volume: f64,
    /// Surface corrections after the mesh (`remesh.volume_surface_correction`), and the
    /// volume they moved the surface out by, m².
    corrections: (usize, f64),
}

fn main() -> Result<()> {
    let args = Args::parse();
    anyhow::ensure!(
        args.n >= 4.0 && args.t_end > 0.0,
        "need --n >= 4 and --t-end > 0"
    );
    let (cfg, mut walls) = fluid_scene(args.n, &args.remesh)?;
    if args.slip {
        for w in &mut walls {
            w.condition = fluid::config::WallCondition::Slip;
        }
    }
    let mut s = FluidSolver::new(cfg, &walls, [0.0, -9.81])?;
    s.remesh_record = Some(RemeshRecord::default());
    let (rho, g) = (s.material.density, s.gravity);
    let p0 = s.potential_energy();
    let mut last = (s.kinetic_energy() + p0, s.field_kinetic_energy() + p0);
    let mut b = Budget {
        beyond: vec![0.0; args.beyond.len()],
        ..Default::default()
    };
    let mut next = 0.02;
    println!(
        "energies in J per metre of depth; a/{}; kinetic energy with lumped masses, ½ Σ m_i |v_i|², \
         and of the P1 field, ½ ρ ∫ |v|² dV",
        args.n
    );
    while s.t < args.t_end - 1e-12 {
        let front = front(&s);
        let r = s
            .step(args.t_end - s.t)
            .with_context(|| format!("step at t = {}", s.t))?;
        let record = s.remesh_record.as_ref().expect("set above");
        if !r.changes.skipped {
            b.remeshes.0 += 1;
            b.remeshes.1 += usize::from(r.changes.inserted > 0);
        }
        b.inserted.0 += r.changes.inserted_at_walls;
        b.inserted.1 += r.changes.inserted - r.changes.inserted_at_walls;
        if r.changes.surface_correction != 0.0 {
            b.corrections.0 += 1;
            b.corrections.1 += r.changes.surface_correction;
        }
        for (stage, c) in [&record.meshed, &record.inserted].into_iter().enumerate() {
            let at_nose = |t: &TriangleState| front - t.centroid().x < NOSE * A;
            for (k, (put, taken)) in [(&c.added, &c.removed), (&c.removed, &c.added)]
                .into_iter()
                .enumerate()
            {
                let others: Vec<(f64, f64)> = taken
                    .iter()
                    .filter_map(floor_segment)
                    .map(|f| f.0)
                    .collect();
                for t in put.iter().filter(|t| at_nose(t)) {
                    if let Some((segment, top)) = floor_segment(t) {
                        if !others.contains(&segment) {
                            let w = &mut b.wetted[stage][k];
                            *w = (w.0 + 1, w.1 + t.area(), w.2 + top);
                        }
                    }
                }
            }
        }
        for (k, c) in [&record.meshed, &record.inserted].into_iter().enumerate() {
            b.stage[k].add(c, rho, g, |_| true);
            for (j, band) in b.behind.iter_mut().enumerate() {
                band.add(c, rho, g, |t| {
                    let d = (front - t.centroid().x) / A;
                    BEHIND[j] <= d && d < BEHIND[j + 1]
                });
            }
            for (x, added) in args.beyond.iter().zip(&mut b.beyond) {
                *added += c.change(|t| clipped_area(t, x * A));
            }
            let on_floor = |t: &TriangleState| t.centroid().y < 0.1 * A;
            let at_nose = |t: &TriangleState| front - t.centroid().x < NOSE * A;
            let places = &mut b.stage_places[k];
            places[0].add(c, rho, g, |t| on_floor(t) && t.wall_nodes > 0);
            places[1].add(c, rho, g, |t| on_floor(t) && t.wall_nodes > 0 && at_nose(t));
            places[2].add(c, rho, g, |t| on_floor(t) && t.wall_nodes == 0);
            places[3].add(c, rho, g, |t| !on_floor(t));
        }
        let p = s.potential_energy();
        let end = (s.kinetic_energy() + p, s.field_kinetic_energy() + p);
        b.lumped[0] += r.energy_after_remesh - last.0;
        b.lumped[1] += end.0 - r.energy_after_remesh;
        b.field[0] += r.field_energy_after_remesh - last.1;
        b.field[1] += end.1 - r.field_energy_after_remesh;
        b.sliding += r.sliding;
        b.solve_volume += r.volume - r.volume_after_remesh;
        last = end;
        if s.t >= next - 1e-9 || s.t >= args.t_end - 1e-12 {
            print_line(&s, &b, p - p0);
            next += 0.02;
        }
    }
    print_places(&b);
    let h = A / args.n;
    let both = |k: usize| {
        let (m, i) = (b.wetted[0][k], b.wetted[1][k]);
        (m.0 + i.0, m.1 + i.1, m.2 + i.2)
    };
    for (which, rows) in [
        ("", [both(0), both(1)]),
        (" by the inserting stage", b.wetted[1]),
    ] {
        for ((count, area, top), name) in rows.into_iter().zip(["wetted", "dried"]) {
            let n = count.max(1) as f64;
            println!(
                "  floor segments {name} at the nose{which}: {count}, {:.1} mm² in all, {:.2} h² \
                 and the third node {:.2} h high on average",
                area * 1e6,
                area / n / (h * h),
                top / n / h
            );
        }
    }
    for (x, added) in args.beyond.iter().zip(&b.beyond) {
        println!(
            "  beyond x = {x} a: the remeshes added {:+.1} mm²",
            added * 1e6
        );
    }
    Ok(())
}

/// The area of triangle `t` with x > `xc`, m².
fn clipped_area(t: &TriangleState, xc: f64) -> f64 {
    let mut poly: Vec<Vec2> = Vec::with_capacity(4);
    for k in 0..3 {
        let (p, q) = (t.x[k], t.x[(k + 1) % 3]);
        if p.x >= xc {
            poly.push(p);
        }
        if (p.x - xc) * (q.x - xc) < 0.0 {
            poly.push(p + (q - p) * ((xc - p.x) / (q.x - p.x)));
        }
    }
    let n = poly.len();
    (0..n)
        .map(|k| 0.5 * poly[k].perp(&poly[(k + 1) % n]))
        .sum::<f64>()
        .abs()
}

/// The floor segment of a triangle with two nodes on the floor (y = 0), as the x of its ends,
/// and the height of its third node.
fn floor_segment(t: &TriangleState) -> Option<((f64, f64), f64)> {
    let on_floor: Vec<f64> = t.x.iter().filter(|p| p.y == 0.0).map(|p| p.x).collect();
    let top = t.x.iter().map(|p| p.y).fold(0.0, f64::max);
    (on_floor.len() == 2).then(|| {
        (
            (on_floor[0].min(on_floor[1]), on_floor[0].max(on_floor[1])),
            top,
        )
    })
}

/// The largest x of a fluid node in the mesh, m.
fn front(s: &FluidSolver) -> f64 {
    s.mesh
        .elements
        .iter()
        .flatten()
        .map(|&i| i as usize)
        .filter(|&i| s.nodes.is_fluid(i))
        .map(|i| s.nodes.x[i].x)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn print_line(s: &FluidSolver, b: &Budget, potential: f64) {
    let stages = b.stage[0].energy() + b.stage[1].energy();
    println!(
        "t {:.3} s: potential {potential:+.2}; remeshes {} ({} inserting {} nodes at walls, {} \
         inside)\n  lumped kinetic {:.2}: change {:+.3}, remeshes {:+.3}, solves {:+.3}\n  field \
         kinetic {:.2}: change {:+.3}, remeshes {:+.3} (meshing {:+.3}, inserting {:+.3}, after \
         {:+.3}), solves {:+.3} ({:+.1} mm²)\n  sliding wall nodes in the solves: their carry {:+.3}, \
         holding them in place {:+.3} (kinetic {:+.3}, potential {:+.3}), gravity's work on \
         them {:+.3}\n  surface corrections {} ({:+.1} mm²)",
        s.t,
        b.remeshes.0,
        b.remeshes.1,
        b.inserted.0,
        b.inserted.1,
        s.kinetic_energy(),
        b.lumped[0] + b.lumped[1],
        b.lumped[0],
        b.lumped[1],
        s.field_kinetic_energy(),
        b.field[0] + b.field[1],
        b.field[0],
        b.stage[0].energy(),
        b.stage[1].energy(),
        b.field[0] - stages,
        b.field[1],
        b.solve_volume * 1e6,
        b.sliding.carried,
        b.sliding.held[0] + b.sliding.held[1],
        b.sliding.held[0],
        b.sliding.held[1],
        b.sliding.gravity_work,
        b.corrections.0,
        b.corrections.1 * 1e6,
    );
}

fn print_places(b: &Budget) {
    println!("where the remeshes (both stages) changed the field's energy and the volume:");
    let row = |name: String, m: &Moved| {
        println!(
            "  {name:<34} volume {:+8.1} mm², kinetic {:+.3}, potential {:+.3}",
            m.volume * 1e6,
            m.kinetic,
            m.potential
        )
    };
    for (j, m) in b.behind.iter().enumerate() {
        row(
            if j == 0 {
                "ahead of the front".to_string()
            } else {
                format!("{}–{} a behind the front", BEHIND[j], BEHIND[j + 1])
            },
            m,
        );
    }
    // Both stages, by place: the stages' parts summed.
    let both = |j: usize| Moved::sum(b.stage_places.iter().map(|p| &p[j]));
    let [walls, nose, fluid, above] = [0, 1, 2, 3].map(both);
    row(
        "floor layer (below a/10)".into(),
        &Moved::sum([&walls, &fluid]),
    );
    row("  of it with a wall node".into(), &walls);
    row(format!("      at the nose (< {NOSE} a behind)"), &nose);
    row("  of it of fluid nodes only".into(), &fluid);
    row("above a/10".into(), &above);
    let parts = [
        "  of it in the floor layer, wall node",
        "      at the nose",
        "  of it in the floor layer, fluid only",
        "  of it above a/10",
    ];
    for (k, name) in ["meshing stage", "inserting stage"].into_iter().enumerate() {
        row(name.into(), &b.stage[k]);
        for (part, m) in parts.into_iter().zip(&b.stage_places[k]) {
            row(part.into(), m);
        }
    }
}
