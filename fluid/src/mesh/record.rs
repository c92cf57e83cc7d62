//! What a remesh changed, triangle by triangle, for a run that asks for it
//! ([`FluidSolver::remesh_record`](crate::FluidSolver::remesh_record)): the triangles the fluid
//! lost and gained, with their nodes' positions and velocities, so that a diagnostic can say where
//! a remesh moved volume, kinetic and potential energy (`validation`'s `energy_budget`).
//!
//! A triangle is the same in two meshes when it has the same three nodes. A triangle of the
//! first mesh that is not in the second is `removed`, with its state in the first; one of the
//! second that is not in the first is `added`. Every other triangle is in both with the same
//! nodes at the same places, so the change of any sum over triangles (volume, energy) is what
//! the `added` bring less what the `removed` took. That holds while no node moves or changes
//! velocity inside the remesh outside the two stages recorded. Three steps of the remesh do, and
//! the record leaves them out: `remesh.wall_contact_tracking` slides wall nodes before the mesh is
//! built (a triangle it reshapes without changing its nodes is in neither list); after it, a
//! sliding wall node that stops sliding takes the wall's velocity, and the surface correction
//! moves surface nodes.

use crate::nodes::{Nodes, Vec2};

/// One fluid triangle: its nodes' positions and velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleState {
    /// Node positions, m.
    pub x: [Vec2; 3],
    /// Node velocities, m/s.
    pub v: [Vec2; 3],
    /// How many of the nodes are wall nodes.
    pub wall_nodes: u8,
}

impl TriangleState {
    /// Triangle `e` of the cloud `nodes` as it stands.
    pub fn of(nodes: &Nodes, e: &[u32; 3]) -> Self {
        Self {
            x: e.map(|i| nodes.x[i as usize]),
            v: e.map(|i| nodes.v[i as usize]),
            wall_nodes: e.iter().filter(|&&i| !nodes.is_fluid(i as usize)).count() as u8,
        }
    }

    /// Area, m² per unit thickness.
    pub fn area(&self) -> f64 {
        0.5 * (self.x[1] - self.x[0]).perp(&(self.x[2] - self.x[0])).abs()
    }

    /// Centroid, m.
    pub fn centroid(&self) -> Vec2 {
        (self.x[0] + self.x[1] + self.x[2]) / 3.0
    }

    /// Kinetic energy of the P1 velocity over the triangle, ½ ρ ∫ |v|² dA
    /// = ρ A/24 (Σ|v_i|² + |Σ v_i|²), J per m.
    pub fn kinetic_energy(&self, density: f64) -> f64 {
        let [a, b, c] = self.v;
        density * self.area() / 24.0
            * (a.norm_squared() + b.norm_squared() + c.norm_squared() + (a + b + c).norm_squared())
    }

    /// Potential energy in gravity `g`, −ρ ∫ g·x dA, J per m (zero at the origin).
    pub fn potential_energy(&self, density: f64, g: Vec2) -> f64 {
        -density * self.area() * g.dot(&self.centroid())
    }
}

/// The triangles one stage of a remesh took out of the fluid and put in.
#[derive(Debug, Clone, Default)]
pub struct TriangleChanges {
    /// Fluid triangles before the stage that are not after it, as they were before.
    pub removed: Vec<TriangleState>,
    /// Fluid triangles after the stage that were not before it.
    pub added: Vec<TriangleState>,
}

impl TriangleChanges {
    /// The triangles of `before` not in `after` and those of `after` not in `before`, each
    /// list of triangles being given as sorted node triplets with their states.
    pub fn between(
        before: &[([u32; 3], TriangleState)],
        after: &[([u32; 3], TriangleState)],
    ) -> Self {
        let sorted = |list: &[([u32; 3], TriangleState)]| {
            let mut keys: Vec<[u32; 3]> = list.iter().map(|(k, _)| *k).collect();
            keys.sort_unstable();
            keys
        };
        let (keys_before, keys_after) = (sorted(before), sorted(after));
        let missing = |list: &[([u32; 3], TriangleState)], other: &[[u32; 3]]| {
            list.iter()
                .filter(|(k, _)| other.binary_search(k).is_err())
                .map(|(_, s)| *s)
                .collect()
        };
        Self {
            removed: missing(before, &keys_after),
            added: missing(after, &keys_before),
        }
    }

    /// What the stage changed of a sum over the fluid's triangles: Σ_added f − Σ_removed f.
    pub fn change(&self, f: impl Fn(&TriangleState) -> f64) -> f64 {
        self.added.iter().map(&f).sum::<f64>() - self.removed.iter().map(&f).sum::<f64>()
    }
}

/// The fluid triangles `elements` of `nodes`, each under its sorted node triplet.
pub fn keyed(nodes: &Nodes, elements: &[[u32; 3]]) -> Vec<([u32; 3], TriangleState)> {
    elements
        .iter()
        .map(|e| {
            let mut k = *e;
            k.sort_unstable();
            (k, TriangleState::of(nodes, e))
        })
        .collect()
}

/// What the last remesh changed in its two stages (not what it does before and after them, see
/// the module documentation). Empty after a skipped remesh.
#[derive(Debug, Clone, Default)]
pub struct RemeshRecord {
    /// From the old mesh at the new positions to the mesh of the kept nodes: the removal of
    /// nodes, the Delaunay triangulation, the alpha shape with its wall rules, and the volume
    /// control.
    pub meshed: TriangleChanges,
    /// From that mesh to the one with the nodes inserted in its large triangles (the same
    /// steps again on the grown cloud). Empty when no node was inserted.
    pub inserted: TriangleChanges,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(x: [[f64; 2]; 3], v: [[f64; 2]; 3]) -> TriangleState {
        TriangleState {
            x: x.map(|p| Vec2::new(p[0], p[1])),
            v: v.map(|p| Vec2::new(p[0], p[1])),
            wall_nodes: 0,
        }
    }

    #[test]
    fn a_triangle_at_one_velocity_has_its_mass_times_half_the_square() {
        let t = state([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]], [[3.0, 4.0]; 3]);
        // A = 1, |v|² = 25: ½ ρ A |v|².
        assert!((t.kinetic_energy(1000.0) - 12_500.0).abs() < 1e-9);
        // Centroid at y = 1/3, g = −9.81 ŷ: ρ A g y.
        let p = t.potential_energy(1000.0, Vec2::new(0.0, -9.81));
        assert!((p - 9810.0 / 3.0).abs() < 1e-9);
    }

    #[test]
    fn the_field_energy_of_one_moving_node_is_a_sixth_of_the_area() {
        // ∫ N_i² dA = A/6 for a P1 hat function.
        let t = state(
            [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            [[0.0; 2], [0.0; 2], [1.0, 0.0]],
        );
        assert!((t.kinetic_energy(2.0) - 0.5 * 2.0 * 0.5 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn a_centroid_split_keeps_the_fields_energy_and_lumping_loses_a_eighteenth() {
        // Split at the centroid with the P1 value there, the mean v̄: the field is unchanged, so
        // is its energy. With lumped masses (A/3 per node before; 2A/9 per old node and A/3 for
        // the new one after) the kinetic energy falls by ρ A/18 Σ|v_i − v̄|².
        let (x, v) = (
            [[0.0, 0.0], [3.0, 0.5], [1.0, 2.0]].map(|p| Vec2::new(p[0], p[1])),
            [[1.0, 0.0], [-2.0, 1.0], [0.5, 3.0]].map(|p| Vec2::new(p[0], p[1])),
        );
        let whole = TriangleState {
            x,
            v,
            wall_nodes: 0,
        };
        let (g, vg) = (whole.centroid(), (v[0] + v[1] + v[2]) / 3.0);
        let part = |i: usize, j: usize| TriangleState {
            x: [x[i], x[j], g],
            v: [v[i], v[j], vg],
            wall_nodes: 0,
        };
        let rho = 1000.0;
        let split: f64 = [part(0, 1), part(1, 2), part(2, 0)]
            .iter()
            .map(|t| t.kinetic_energy(rho))
            .sum();
        assert!((split - whole.kinetic_energy(rho)).abs() < 1e-9 * split);
        let a = whole.area();
        let spread: f64 = v.iter().map(|vi| (vi - vg).norm_squared()).sum();
        let lumped_before: f64 = v
            .iter()
            .map(|vi| 0.5 * rho * a / 3.0 * vi.norm_squared())
            .sum();
        let lumped_after = v
            .iter()
            .map(|vi| 0.5 * rho * 2.0 * a / 9.0 * vi.norm_squared())
            .sum::<f64>()
            + 0.5 * rho * a / 3.0 * vg.norm_squared();
        let loss = lumped_before - lumped_after;
        assert!((loss - rho * a / 18.0 * spread).abs() < 1e-9 * loss);
    }

    #[test]
    fn changes_are_the_triangles_in_one_list_only() {
        let s = |y| state([[0.0, y], [1.0, y], [0.0, y + 1.0]], [[0.0; 2]; 3]);
        let before = vec![([0, 1, 2], s(0.0)), ([1, 2, 3], s(1.0))];
        let after = vec![
            ([1, 2, 3], s(1.0)),
            ([2, 3, 4], s(2.0)),
            ([0, 1, 5], s(3.0)),
        ];
        let c = TriangleChanges::between(&before, &after);
        assert_eq!(c.removed, vec![s(0.0)]);
        assert_eq!(c.added, vec![s(2.0), s(3.0)]);
        assert!((c.change(TriangleState::area) - 0.5).abs() < 1e-12);
    }
}
