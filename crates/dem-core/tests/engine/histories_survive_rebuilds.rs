//! Contact histories follow the particle ids through rebuilds of the neighbour list.
//!
//! Two spheres pressed together, one spinning, build up a tangential spring and (model C) a
//! rolling spring. A third sphere far away flies fast enough to force a rebuild of the Verlet
//! list every few steps. It never touches the pair, so the pair's motion must be bit-identical
//! with and without it; a history dropped, reset or mixed up at a rebuild would change it.

use crate::common::*;
use dem_core::contact::rolling::MuUnit;
use dem_core::contact::rolling::{EpsdParams, RollingStiffness};
use dem_core::{InteractionParams, Material, NormalModel, RollingSpec, Simulation, Vec3};

fn run(with_flyer: bool, steps: u64) -> (Simulation, Vec<Vec3>) {
    let mut sim = Simulation::new(1e-6, Vec3::zeros()).unwrap();
    let m = sim.add_material(Material::new(2500.0, 1e7, 0.25).unwrap());
    let rolling = RollingSpec::C(EpsdParams { mu_r: 0.5, eta_r: 0.0, j_n: 0.4, stiffness: RollingStiffness::Seed, unit: MuUnit::PerRadius });
    sim.set_interaction(m, m, InteractionParams::new(0.5, 0.8, NormalModel::Hertz, false, rolling).unwrap()).unwrap();
    let r = 0.005;
    let mut ps = vec![
        particle(Vec3::new(-r + 2e-5, 0.0, 0.0), r, Vec3::new(0.0, 0.02, 0.0), Vec3::new(0.0, 0.0, 3.0)),
        particle(Vec3::new(r - 2e-5, 0.0, 0.0), r, Vec3::zeros(), Vec3::zeros()),
    ];
    if with_flyer {
        ps.push(particle(Vec3::new(0.0, 0.0, 0.5), r, Vec3::new(0.0, 0.0, 200.0), Vec3::zeros()));
    }
    sim.add_particles(&ps, m).unwrap();
    let mut trace = Vec::new();
    for _ in 0..steps {
        sim.step().unwrap();
        let s = &sim.particles().state;
        trace.push(s.position[0]);
        trace.push(s.angular_velocity[0]);
    }
    (sim, trace)
}

#[test]
fn a_far_particle_forcing_rebuilds_does_not_change_the_pair() {
    let steps = 400;
    let (quiet, a) = run(false, steps);
    let (busy, b) = run(true, steps);
    println!("neighbour-list builds: {} alone, {} with the flyer", quiet.neighbor_builds(), busy.neighbor_builds());
    assert!(busy.neighbor_builds() >= 50, "the flyer forces rebuilds: {}", busy.neighbor_builds());
    assert!(quiet.neighbor_builds() <= 2);
    // The pair has springs worth keeping: a tangential force and a rolling torque.
    let c = quiet.contacts()[0];
    assert!(c.forces.tangential_force.norm() > 1e-3 * c.forces.normal_force.norm());
    assert!(c.forces.rolling_torque_i.norm() > 0.0);
    assert_eq!(a, b, "the pair's motion changed when the list was rebuilt around it");
}

/// Switching the rolling model mid-run changes how the histories are stored (each model keeps
/// only what it needs); the tangential springs carry over, the rolling state of the old model
/// is dropped and the new model's starts afresh.
#[test]
fn changing_the_rolling_model_keeps_tangential_springs() {
    let (mut sim, _) = run(false, 100);
    let before = sim.contacts()[0].history;
    assert!(before.tangential.spring.norm() > 0.0 && matches!(before.rolling, dem_core::contact::RollingHistory::Epsd(_)));
    let m = sim.particles().material[0];
    let c_modified = RollingSpec::CModified(EpsdParams { mu_r: 0.5, eta_r: 0.0, j_n: 0.4, stiffness: RollingStiffness::Seed, unit: MuUnit::PerRadius });
    sim.set_interaction(m, m, InteractionParams::new(0.5, 0.8, NormalModel::Hertz, false, c_modified).unwrap()).unwrap();
    sim.step().unwrap();
    let after = sim.contacts()[0].history;
    let (a, b) = (before.tangential.spring.norm(), after.tangential.spring.norm());
    assert!((b / a - 1.0).abs() < 0.01, "tangential spring kept: {a:.3e} m before, {b:.3e} m after");
    assert!(matches!(after.rolling, dem_core::contact::RollingHistory::EpsdPair(_)), "{:?}", after.rolling);
}
