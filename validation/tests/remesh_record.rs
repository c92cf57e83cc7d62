//! The remesh record ([`fluid::mesh::record`]) accounts for what a remesh changes: on a coarse
//! dam break, the P1 field's kinetic plus potential energy after each remesh less that at the end
//! of the step before is what the record's added triangles bring less what its removed ones took,
//! to rounding. `energy_budget` splits the dam break's energy by this record.

use fluid::mesh::record::{RemeshRecord, TriangleState};
use fluid::FluidSolver;
use validation::dam_break::fluid_scene;

#[test]
fn the_record_accounts_for_each_remeshs_change_of_energy() {
    let (cfg, walls) = fluid_scene(20.0, "").unwrap();
    let mut s = FluidSolver::new(cfg, &walls, [0.0, -9.81]).unwrap();
    s.remesh_record = Some(RemeshRecord::default());
    let (rho, g) = (s.material.density, s.gravity);
    let energy = |t: &TriangleState| t.kinetic_energy(rho) + t.potential_energy(rho, g);
    let mut last = s.field_kinetic_energy() + s.potential_energy();
    let (mut checked, mut inserting, mut largest) = (0, 0, 0.0_f64);
    while s.t < 0.2 {
        let r = s.step(0.2 - s.t).unwrap();
        let record = s.remesh_record.as_ref().unwrap();
        let recorded = record.meshed.change(energy) + record.inserted.change(energy);
        let change = r.field_energy_after_remesh - last;
        // The surface correction moves nodes after the mesh is built; none moved here.
        if r.changes.surface_correction == 0.0 && !r.changes.skipped {
            assert!(
                (recorded - change).abs() < 1e-9 * last.abs(),
                "t = {}: the record has {recorded} J/m, the remesh changed {change}",
                s.t
            );
            checked += 1;
            inserting += usize::from(!record.inserted.added.is_empty());
            largest = largest.max(change.abs());
        }
        last = s.field_kinetic_energy() + s.potential_energy();
    }
    // The check saw remeshes of both kinds, and ones that changed the energy.
    assert!(
        checked > 20 && inserting > 5,
        "{checked} remeshes, {inserting} inserting"
    );
    assert!(largest > 1e-4, "largest change {largest} J/m");
}
