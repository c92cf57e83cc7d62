//! The DEM cross-checks of `validation/README.md`, against the recorded LIGGGHTS 3.8 and YADE
//! 2023.02 outputs (`validation/liggghts/out`, `validation/yade/out`) and against theory. The
//! cases are the scene files of `cases/`; neither program is needed to run these tests.

use particles::material::PairCoefficients;
use particles::{Dem, Space3};
use std::path::PathBuf;
use validation::dem::{self, rel, Impact};

fn case(name: &str) -> PathBuf {
    validation::workspace_root()
        .join("cases")
        .join(format!("{name}.toml"))
}

fn reference(code: &str, file: &str) -> std::collections::BTreeMap<String, f64> {
    dem::read_quantities(
        &validation::workspace_root()
            .join("validation")
            .join(code)
            .join("out")
            .join(file),
    )
    .unwrap()
}

/// Gap and relative normal velocity of the impacting bodies.
type Gap = dyn Fn(&Dem<Space3>) -> (f64, f64);

/// Runs a case's first impact, optionally with its restitution replaced.
fn impact(name: &str, restitution: Option<f64>) -> (Impact, Dem<Space3>) {
    let mut c = dem::load_case(&case(name)).unwrap();
    if let Some(e) = restitution {
        c.config.materials[0].restitution = e;
    }
    let mut d: Dem<Space3> = c.config.build(&c.gravity).unwrap();
    let r = d.particles().radius[0];
    let gap: Box<Gap> = if d.particles().len() == 1 {
        Box::new(move |d| (d.particles().x[0].z - r, d.particles().v[0].z))
    } else {
        Box::new(move |d| {
            let p = d.particles();
            (p.x[1].x - p.x[0].x - 2.0 * r, p.v[1].x - p.v[0].x)
        })
    };
    let i = dem::measure_impact(&mut d, &*gap, c.end).unwrap();
    (i, d)
}

/// Checks one impact case at e = 0.5 and e = 1 against LIGGGHTS, YADE and theory.
fn check_impact(name: &str, wall: bool) {
    let (ours, d) = impact(name, None);
    let (elastic, _) = impact(name, Some(1.0));
    let m = &d.materials[0];
    let c = PairCoefficients::new(m, m);
    let (mass, r) = (d.particles().mass[0], d.particles().radius[0]);
    let (meff, reff, g) = if wall {
        (mass, r, 9.81)
    } else {
        (0.5 * mass, 0.5 * r, 0.0)
    };
    let hertz =
        particles::contact::hertz::contact_duration(meff, reff, c.y_eff, elastic.impact_speed);
    let (damped, damped_rebound) = dem::damped_hertz_impact(&c, reff, meff, ours.impact_speed, g);
    let lig = reference("liggghts", &format!("{name}.csv"));
    let lig_el = reference("liggghts", &format!("{name}_elastic.csv"));
    let yade = reference("yade", &format!("{name}.csv"));
    let q = |m: &std::collections::BTreeMap<String, f64>, k| dem::quantity(m, k).unwrap();
    println!(
        "{name}: e = {:.5} (set 0.5; LIGGGHTS {:.5}, YADE {:.5}, damped-Hertz ODE {:.5}); t_c = {:.4e} s (LIGGGHTS {:.4e}, YADE {:.4e}, damped-Hertz ODE {:.4e}); e = 1: t_c = {:.4e} s (Hertz {:.4e}, LIGGGHTS {:.4e})",
        ours.restitution(),
        q(&lig, "restitution"),
        q(&yade, "restitution"),
        damped_rebound / ours.impact_speed,
        ours.contact_duration,
        q(&lig, "contact_duration"),
        q(&yade, "contact_duration"),
        damped,
        elastic.contact_duration,
        hertz,
        q(&lig_el, "contact_duration"),
    );
    assert!((ours.impact_speed - 1.0).abs() < 0.01);
    // Restitution within 1% of the set value and of LIGGGHTS (and of YADE).
    assert!(rel(ours.restitution(), 0.5).abs() < 0.01);
    assert!(rel(ours.restitution(), q(&lig, "restitution")).abs() < 0.01);
    assert!(rel(ours.restitution(), q(&yade, "restitution")).abs() < 0.01);
    // Contact duration within 2% of Hertz theory (closed form for e = 1; the ODE of the same
    // damped law for e = 0.5) and of LIGGGHTS (and of YADE).
    assert!(rel(elastic.contact_duration, hertz).abs() < 0.02);
    assert!(rel(elastic.contact_duration, q(&lig_el, "contact_duration")).abs() < 0.02);
    assert!(rel(ours.contact_duration, damped).abs() < 0.02);
    assert!(rel(ours.contact_duration, q(&lig, "contact_duration")).abs() < 0.02);
    assert!(rel(ours.contact_duration, q(&yade, "contact_duration")).abs() < 0.02);
    assert!((elastic.restitution() - 1.0).abs() < 1e-3);
}

#[test]
fn bounce_on_a_plane_against_liggghts_yade_and_hertz() {
    check_impact("bounce", true);
}

#[test]
fn two_spheres_head_on_against_liggghts_yade_and_hertz() {
    check_impact("two_spheres", false);
}

/// Our lattice generator reproduces the initial positions the reference codes read.
#[test]
fn settling_bed_starts_where_the_references_start() {
    let c = dem::load_case(&case("settling_bed")).unwrap();
    let d: Dem<Space3> = c.config.build(&c.gravity).unwrap();
    let path = validation::workspace_root().join("validation/dem_inputs/settling_bed_initial.csv");
    let text = std::fs::read_to_string(path).unwrap();
    let mut n = 0;
    for (i, line) in text.lines().skip(1).enumerate() {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let x = d.particles().x[i];
        assert_eq!(v[0] as usize, i);
        for k in 0..3 {
            // 0.0025 + 0.005 i here, 0.005 (i + 0.5) there: equal to the last bit or two.
            assert!((x[k] - v[k + 1]).abs() < 1e-15, "particle {i} axis {k}");
        }
        n += 1;
    }
    assert_eq!(n, 2000);
}

/// The full settling bed (2,000 spheres, 50,000 steps of 1e-5 s; about 15 s): final centre-of-mass
/// height within 1% of LIGGGHTS and of YADE, solid fraction within 2%, and the time the kinetic
/// energy falls below 1e-6 of its peak within 10%.
#[test]
fn settling_bed_against_liggghts_and_yade() {
    let c = dem::load_case(&case("settling_bed")).unwrap();
    let mut d: Dem<Space3> = c.config.build(&c.gravity).unwrap();
    let probes = &c.config.probes;
    let mut ke = Vec::new();
    for k in 1..=500 {
        d.advance_to(k as f64 * 1e-3).unwrap();
        ke.push((d.time(), d.particles().kinetic_energy()));
    }
    let value = |name: &str| {
        probes
            .iter()
            .find(|p| p.name() == name)
            .unwrap()
            .evaluate(&d)
    };
    let (z_cm, phi) = (value("z_cm"), value("solid_fraction"));
    let t_quiet = validation::dem::time_below_fraction_of_peak(&ke, 1e-6).unwrap();
    for code in ["liggghts", "yade"] {
        let r = reference(code, "settling_bed_final.csv");
        let q = |k| dem::quantity(&r, k).unwrap();
        println!(
            "settling bed vs {code}: z_cm {z_cm:.6e} vs {:.6e} ({:+.3}%), solid fraction {phi:.4} vs {:.4} ({:+.3}%), KE < 1e-6 peak at {t_quiet:.4} s vs {:.4} s ({:+.2}%)",
            q("z_cm"),
            100.0 * rel(z_cm, q("z_cm")),
            q("solid_fraction"),
            100.0 * rel(phi, q("solid_fraction")),
            q("t_ke_below_1e-6_peak"),
            100.0 * rel(t_quiet, q("t_ke_below_1e-6_peak")),
        );
        assert!(rel(z_cm, q("z_cm")).abs() < 0.01);
        assert!(rel(phi, q("solid_fraction")).abs() < 0.02);
        assert!(rel(t_quiet, q("t_ke_below_1e-6_peak")).abs() < 0.1);
    }
}
