//! The dam break at a coarse resolution (a/20, to T = 3): Newton iterations, mass and the front
//! against Martin & Moyce. The full-resolution comparison is `validation/README.md`'s command;
//! the bounds here are the where a/20 meets them and are stated where it does not.
//!
//! Why not a/10 (the resolution this test had before): there the front is a tongue one element
//! thick, and whether it stays attached to the main body decides the front error. Two step
//! sequences of the same a/10 scene (this loop, and the coupler with frames every 0.02 s) gave a
//! largest front error of 42% and 31%, the tongue attached in one and detached in the other; at
//! a/20 the same pair agrees within 2 points (validation/README.md).

use fluid::probes::FluidProbe;
use fluid::FluidSolver;
use validation::dam_break::{errors, fluid_scene, Curves, Setup, A};
use validation::{workspace_root, Series};

#[test]
fn coarse_dam_break_front_mass_and_iterations() {
    let a = A;
    let n = 20.0;
    let (cfg, walls) = fluid_scene(n, "").unwrap();
    let mut s = FluidSolver::new(cfg, &walls, [0.0, -9.81]).unwrap();
    let front = FluidProbe::FrontX {
        name: "front_x".into(),
        origin: 0.0,
        min_depth: 0.0,
    };
    // The front where the body is a/10 deep, as `cases/dam_break.toml` records it.
    let deep = FluidProbe::FrontX {
        name: "front_x_deep".into(),
        origin: 0.0,
        min_depth: 0.1 * a,
    };
    let height = FluidProbe::SurfaceHeight {
        name: "column_height".into(),
        x: 0.5 * a / n,
        origin: 0.0,
    };
    let t_end = 3.0 / (2.0 * 9.81 / a).sqrt();
    let v0 = s.volume();
    let mut rows = Vec::new();
    let mut its = Vec::new();
    let mut max_dv: f64 = 0.0;
    while s.t < t_end - 1e-12 {
        let r = s.step(t_end - s.t).unwrap();
        its.push(r.iterations);
        max_dv = max_dv.max(((r.volume - v0) / v0).abs());
        // Section 10.2: no fluid node ever leaks through a wall.
        let leaked = (0..s.nodes.len())
            .filter(|&i| s.nodes.is_fluid(i))
            .any(|i| {
                let x = s.nodes.x[i];
                x.x < 0.0 || x.y < 0.0 || x.x > 4.0 * a
            });
        assert!(!leaked, "a fluid node crossed a wall at t = {}", s.t);
        rows.push(vec![
            s.t,
            front.evaluate(&s.nodes, &s.mesh),
            height.evaluate(&s.nodes, &s.mesh),
            deep.evaluate(&s.nodes, &s.mesh),
        ]);
    }
    its.sort_unstable();
    let median = its[its.len() / 2];
    let series = Series {
        columns: vec![
            "t".into(),
            "front_x".into(),
            "column_height".into(),
            "front_x_deep".into(),
        ],
        rows,
    };
    let curves = Curves::from_series(&series, Setup { a, g: 9.81 }).unwrap();
    let e = errors(&curves, &workspace_root().join("validation/reference")).unwrap();
    let deep_curves =
        Curves::from_series_with_front(&series, Setup { a, g: 9.81 }, "front_x_deep").unwrap();
    let e_deep = errors(&deep_curves, &workspace_root().join("validation/reference")).unwrap();
    println!("a/20: median iterations {median}, max volume change {max_dv:.4}, {e:#?}, a/10 deep: {e_deep:#?}");
    // Issue: median ≤ 4 Newton iterations.
    assert!(median <= 4);
    // The figures are for the default resolution (a/40); at a/20 the front runs ahead
    // of the experiment by up to about 25% (see validation/README.md): bounds stated for this
    // resolution.
    assert!(
        e.mean_relative_front_error > 0.0,
        "a release at once runs ahead of the experiment"
    );
    // The volume control (fluid/src/mesh/volume_control.rs) keeps the stretched triangles of
    // the thin front tongue, which the alpha shape alone drops, so the tip runs further ahead
    // near T = 1.2-1.6 (a/20: largest 20% before the control, 26% with it, 21-25% with the
    // volume-neutral surface term; see validation/README.md for a/40). This bound guards that
    // figure.
    assert!(e.max_relative_front_error < 0.30);
    assert!(e.rms_shifted < 0.15 && e.best_shift < 0.4);
    // Without the one-node film ahead of the front (validation/README.md, "Two fronts"), the
    // front a/10 deep stays within 15.4% of the experiment at every point in five a/20 runs of
    // the coupler (time-step factors 0.9-1.1; front_x 31-32%), 16.1% in this loop's step
    // sequence (front_x 21%); bound for this resolution.
    assert!(
        e_deep.max_relative_front_error < 0.2,
        "front a/10 deep: largest error {}",
        e_deep.max_relative_front_error
    );
    assert!(e_deep.mean_relative_front_error < e.mean_relative_front_error);
    // Mass: the bound (< 1%, for the default resolution) holds at a/20 too (measured
    // 0.06%; 0.80% with Box 1's free-surface term as printed, `volume_neutral_surface = false`).
    assert!(max_dv < 0.01, "volume change {max_dv}");
}
