//! Quantities a scene asks to record every step (one `series.csv` column each).
//!
//! Geometric probes look at the *main body* of fluid: the connected set of fluid elements
//! (connected through shared fluid nodes; wall nodes do not connect) with the largest area, so
//! that a detached droplet does not count as the front.

use crate::mesh::{signed_area, Mesh};
use crate::nodes::{Nodes, Vec2};
use serde::{Deserialize, Serialize};

/// A probe of the fluid, by kind (`kind = "..."` in the scene).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FluidProbe {
    /// Pressure interpolated at `point` (Pa, positive in tension as in the paper); NaN when no
    /// fluid element covers the point.
    Pressure {
        /// Column name.
        name: String,
        /// [x, y] in m.
        point: [f64; 2],
    },
    /// Largest x of the main fluid body, minus `origin` (m): the surge front.
    FrontX {
        /// Column name.
        name: String,
        /// x of the reference (e.g. the back wall), m.
        #[serde(default)]
        origin: f64,
    },
    /// Highest point of the main fluid body on the vertical line at `x`, minus `origin` (m).
    SurfaceHeight {
        /// Column name.
        name: String,
        /// x of the line, m.
        x: f64,
        /// y of the reference (e.g. the floor), m.
        #[serde(default)]
        origin: f64,
    },
    /// Largest speed of a fluid node in the mesh (m/s).
    MaxSpeed {
        /// Column name.
        name: String,
    },
}

impl FluidProbe {
    /// The column name.
    pub fn name(&self) -> &str {
        match self {
            FluidProbe::Pressure { name, .. }
            | FluidProbe::FrontX { name, .. }
            | FluidProbe::SurfaceHeight { name, .. }
            | FluidProbe::MaxSpeed { name } => name,
        }
    }

    /// The probe's value for the current state.
    pub fn evaluate(&self, nodes: &Nodes, mesh: &Mesh) -> f64 {
        match self {
            FluidProbe::Pressure { point, .. } => {
                pressure_at(nodes, mesh, Vec2::new(point[0], point[1]))
            }
            FluidProbe::FrontX { origin, .. } => {
                let body = main_body(nodes, mesh);
                body.iter()
                    .flat_map(|&e| mesh.elements[e].iter())
                    .filter(|&&i| nodes.is_fluid(i as usize))
                    .map(|&i| nodes.x[i as usize].x)
                    .fold(f64::NAN, f64::max)
                    - origin
            }
            FluidProbe::SurfaceHeight { x, origin, .. } => {
                let body = main_body(nodes, mesh);
                body.iter()
                    .filter_map(|&e| highest_on_vertical(nodes, &mesh.elements[e], *x))
                    .fold(f64::NAN, f64::max)
                    - origin
            }
            FluidProbe::MaxSpeed { .. } => (0..nodes.len())
                .filter(|&i| nodes.is_fluid(i) && mesh.in_mesh[i])
                .map(|i| nodes.v[i].norm())
                .fold(0.0, f64::max),
        }
    }
}

/// Pressure interpolated linearly in the element containing `p` (NaN if none does).
pub fn pressure_at(nodes: &Nodes, mesh: &Mesh, p: Vec2) -> f64 {
    for e in &mesh.elements {
        let [a, b, c] = e.map(|i| nodes.x[i as usize]);
        let area = signed_area(&nodes.x, e);
        let l0 = (b - p).perp(&(c - p)) / (2.0 * area);
        let l1 = (c - p).perp(&(a - p)) / (2.0 * area);
        let l2 = 1.0 - l0 - l1;
        let tol = -1e-9;
        if l0 >= tol && l1 >= tol && l2 >= tol {
            let [pa, pb, pc] = e.map(|i| nodes.p[i as usize]);
            return l0 * pa + l1 * pb + l2 * pc;
        }
    }
    f64::NAN
}

/// Highest y at which the vertical line at `x` meets triangle `e`.
fn highest_on_vertical(nodes: &Nodes, e: &[u32; 3], x: f64) -> Option<f64> {
    let mut best: Option<f64> = None;
    for k in 0..3 {
        let (a, b) = (nodes.x[e[k] as usize], nodes.x[e[(k + 1) % 3] as usize]);
        let (lo, hi) = if a.x <= b.x { (a, b) } else { (b, a) };
        if x < lo.x || x > hi.x {
            continue;
        }
        let y = if hi.x == lo.x {
            lo.y.max(hi.y)
        } else {
            lo.y + (x - lo.x) / (hi.x - lo.x) * (hi.y - lo.y)
        };
        best = Some(best.map_or(y, |b: f64| b.max(y)));
    }
    best
}

/// Elements of the largest connected fluid body ([`Mesh::bodies`]).
pub fn main_body(nodes: &Nodes, mesh: &Mesh) -> Vec<usize> {
    let (body, count) = mesh.bodies(nodes, false);
    if count == 0 {
        return Vec::new();
    }
    let mut area = vec![0.0; count];
    for (e, &b) in body.iter().enumerate() {
        area[b] += signed_area(&nodes.x, &mesh.elements[e]);
    }
    // The largest; among equal areas the first (as numbered by their first element).
    let root = (0..count)
        .max_by(|&a, &b| area[a].total_cmp(&area[b]).then(b.cmp(&a)))
        .unwrap();
    (0..body.len()).filter(|&e| body[e] == root).collect()
}
