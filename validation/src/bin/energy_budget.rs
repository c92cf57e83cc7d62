//! Where the dam break's mechanical energy goes: the remeshes against the solves.
//!
//! Usage: `cargo run --release -p validation --bin energy_budget -- [--n 40] [--t-end 0.24]
//! [--remesh "insert_radius = 1.1"]`
//!
//! Runs `cases/dam_break.toml`'s dam break (column a × 2a, a = 0.146 m, tank 4a × 3a, water,
//! the default solver and remesh settings) at spacing a/n and prints, every 0.02 s, the water's
//! kinetic energy, its potential energy against the start, and the change of the two together
//! summed over the run, split by where it happened:
//! - in the remeshes of the steps that inserted nodes (and of those that only removed nodes, and
//!   of those where only the volume control acted, and of the rest);
//! - in the solves (the Newton loop and the position update, Steps 1–8).
//!
//! The water has no source of energy, so the sum can only fall; viscosity takes little of it
//! before the impact on the right wall (`validation/README.md`, "A peer of another family").

use anyhow::{Context, Result};
use clap::Parser;
use fluid::FluidSolver;
use validation::dam_break::fluid_scene;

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
}

/// Where a remesh's change of energy is counted.
#[derive(Clone, Copy)]
enum Remesh {
    Inserted = 0,
    OnlyRemoved = 1,
    OnlyControl = 2,
    Other = 3,
}

fn main() -> Result<()> {
    let args = Args::parse();
    anyhow::ensure!(
        args.n >= 4.0 && args.t_end > 0.0,
        "need --n >= 4 and --t-end > 0"
    );
    let (cfg, walls) = fluid_scene(args.n, &args.remesh)?;
    let mut s = FluidSolver::new(cfg, &walls, [0.0, -9.81])?;
    let p0 = s.potential_energy();
    let mut last = s.kinetic_energy() + p0;
    let mut remesh = [0.0; 4];
    let mut solve = 0.0;
    let mut inserted = (0, 0);
    let mut next = 0.02;
    println!("energies in J per metre of depth; a/{}", args.n);
    while s.t < args.t_end - 1e-12 {
        let r = s
            .step(args.t_end - s.t)
            .with_context(|| format!("step at t = {}", s.t))?;
        let c = &r.changes;
        let kind = if c.inserted > 0 {
            Remesh::Inserted
        } else if c.removed_close + c.removed_wall + c.removed_outside > 0 {
            Remesh::OnlyRemoved
        } else if c.control.added + c.control.removed > 0 || c.surface_correction != 0.0 {
            Remesh::OnlyControl
        } else {
            Remesh::Other
        };
        remesh[kind as usize] += r.energy_after_remesh - last;
        inserted.0 += c.inserted_at_walls;
        inserted.1 += c.inserted - c.inserted_at_walls;
        let (k, p) = (s.kinetic_energy(), s.potential_energy());
        solve += k + p - r.energy_after_remesh;
        last = k + p;
        if s.t >= next - 1e-9 || s.t >= args.t_end - 1e-12 {
            println!(
                "t {:.3} s: kinetic {:.2}, potential {:+.2}; change {:+.3}: remeshes inserting \
                 {:+.3} ({} nodes at walls, {} inside), only removing {:+.3}, only the volume \
                 control {:+.3}, the rest {:+.3}; solves {:+.3}",
                s.t,
                k,
                p - p0,
                remesh.iter().sum::<f64>() + solve,
                remesh[Remesh::Inserted as usize],
                inserted.0,
                inserted.1,
                remesh[Remesh::OnlyRemoved as usize],
                remesh[Remesh::OnlyControl as usize],
                remesh[Remesh::Other as usize],
                solve
            );
            next += 0.02;
        }
    }
    Ok(())
}
