//! Moving walls and rolling resistance against theory.

use particles::{Dem, Plane, Space3};

mod common;

use common::{config, GLASS};

/// A plane moving at v_w hits a disc at rest (no gravity): the disc leaves at (1 + e) v_w, the
/// result of an impact on a body of infinite mass.
#[test]
fn a_moving_wall_kicks_a_disc_to_one_plus_e_times_its_speed() {
    for e in [1.0, 0.6] {
        let text = format!(
            r#"
contact = {{ model = "linear", normal_stiffness = 1e4 }}
dt = 1e-7
[[materials]]
name = "disc"
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = {e}
[[single]]
position = [0.0, 0.0012]
radius = 0.001
[[walls]]
kind = "plane"
point = [0.0, 0.0]
normal = [0.0, 1.0]
velocity = [0.0, 0.3]
"#
        );
        let mut dem: Dem<Plane> = config(&text).build(&[0.0, 0.0]).unwrap();
        dem.advance_to(0.01).unwrap();
        let v = dem.particles().v[0].y;
        println!(
            "e = {e}: disc leaves at {v:.6} m/s, (1 + e) v_w = {:.6}",
            (1.0 + e) * 0.3
        );
        assert!((v / ((1.0 + e) * 0.3) - 1.0).abs() < 1e-3, "{v}");
        assert_eq!(dem.particles().v[0].x, 0.0);
    }
}

/// A sphere rolling on a plane with rolling resistance μ_r (constant directional torque)
/// decelerates at μ_r g / (1 + 2/5) while it rolls without slipping.
#[test]
fn rolling_resistance_decelerates_a_rolling_sphere_at_the_predicted_rate() {
    let (r, v0, mu_r) = (0.002, 0.05, 0.02);
    let text = format!(
        r#"
contact = {{ model = "hertz" }}
dt = 1e-6
{GLASS}rolling_friction = {mu_r}
[[single]]
position = [0.0, 0.0, {r}]
radius = {r}
[[walls]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#
    );
    let mut dem: Dem<Space3> = config(&text).build(&[0.0, 0.0, -9.81]).unwrap();
    // Let it settle on the plane, then set it rolling along x: ω = v / r about y.
    dem.advance_to(0.02).unwrap();
    dem.particles_mut().v[0].x = v0;
    dem.particles_mut().w[0].y = v0 / r;
    dem.compute_forces(false);
    let t0 = dem.time();
    let t = 0.1;
    dem.advance_to(t0 + t).unwrap();
    let v = dem.particles().v[0].x;
    let predicted = v0 - mu_r * 9.81 / 1.4 * t;
    println!("rolling: v = {v:.6} m/s after {t} s, predicted {predicted:.6}");
    assert!(
        (v - predicted).abs() < 0.01 * (v0 - predicted),
        "{v} vs {predicted}"
    );
}
