//! What the particle tests share: a scene's `[particles]` table from TOML text, and the glass
//! of the DEM cross-checks.
#![allow(dead_code)] // each test file uses a part

use particles::DemConfig;

/// The `[particles]` table of `text`.
pub fn config(text: &str) -> DemConfig {
    toml::from_str(text).expect("test scene parses")
}

/// The material of the DEM cross-checks (validation/liggghts/common_physics.in).
pub const GLASS: &str = r#"
[[materials]]
name = "glass"
density = 2500.0
youngs_modulus = 5e6
poisson_ratio = 0.3
restitution = 0.5
friction = 0.5
"#;
