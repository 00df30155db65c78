//! A step that makes the state non-finite stops with an error naming the step and the particle,
//! and leaves the state of the start of that step in place.

mod common;
use common::*;
use dem_core::{DemError, Material, Simulation, Vec3};

#[test]
fn non_finite_state_is_an_error_naming_step_and_particle() {
    let mut sim = Simulation::new(1.0, Vec3::zeros()).unwrap();
    let m = sim.add_material(Material::new(1000.0, 1e7, 0.3).unwrap());
    sim.set_interaction(m, m, Law::hertz(0.5, 0.5).params()).unwrap();
    sim.add_particles(
        &[
            particle(Vec3::new(0.0, 0.0, 0.0), 0.01, Vec3::new(1.0, 0.0, 0.0), Vec3::zeros()),
            particle(Vec3::new(1.0, 0.0, 0.0), 0.01, Vec3::new(f64::MAX, 0.0, 0.0), Vec3::zeros()),
        ],
        m,
    )
    .unwrap();
    // Step 0: particle 0 moves to x = 1, particle 1's x = 1 + MAX·1 stays finite (rounds to MAX).
    sim.step().unwrap();
    let before: Vec<Vec3> = sim.particles().state.position.clone();
    match sim.step() {
        Err(DemError::Diverged { step, particle, quantity, .. }) => {
            assert_eq!((step, particle, quantity.as_str()), (1, 1, "position"));
        }
        other => panic!("expected divergence, got {other:?}"),
    }
    assert_eq!(sim.particles().state.position, before, "last good state kept");
    assert_eq!(sim.steps(), 1);
    assert_eq!(sim.time(), 1.0);
    let msg = sim.step().unwrap_err().to_string();
    assert!(msg.contains("step 1") && msg.contains("particle 1"), "{msg}");
}
