//! Two touching spheres spinning in opposite senses about the same axis have contact points
//! moving together: no slip, so no tangential force and no change of spin. Spinning in the
//! same sense they slip, and friction acts (the control that shows the test can fail).

use crate::common::*;
use dem_core::{Material, Simulation, Vec3};

fn pair(w_i: Vec3, w_j: Vec3) -> Simulation {
    let mut sim = Simulation::new(1e-6, Vec3::zeros()).unwrap();
    let m = sim.add_material(Material::new(2500.0, 1e8, 0.25).unwrap());
    sim.set_interaction(m, m, Law::hertz(0.5, 0.5).params()).unwrap();
    let r = 0.005;
    // A small initial overlap along x; spins about z (perpendicular to n).
    sim.add_particles(&[particle(Vec3::new(-r + 1e-6, 0.0, 0.0), r, Vec3::zeros(), w_i), particle(Vec3::new(r - 1e-6, 0.0, 0.0), r, Vec3::zeros(), w_j)], m)
        .unwrap();
    sim
}

#[test]
fn counter_rotating_spheres_do_not_slip() {
    let w = Vec3::new(0.0, 0.0, 50.0);
    let mut sim = pair(w, -w);
    for _ in 0..20 {
        sim.step().unwrap();
        let c = sim.contacts()[0];
        assert!(c.forces.tangential_force.norm() < 1e-12, "tangential force {}", c.forces.tangential_force.norm());
    }
    let s = &sim.particles().state;
    assert!((s.angular_velocity[0] - w).norm() < 1e-12 && (s.angular_velocity[1] + w).norm() < 1e-12);
}

#[test]
fn co_rotating_spheres_slip_and_feel_friction() {
    let w = Vec3::new(0.0, 0.0, 50.0);
    let mut sim = pair(w, w);
    sim.step_n(5).unwrap();
    let c = sim.contacts()[0];
    assert!(c.forces.tangential_force.norm() > 1e-3 * c.forces.normal_force.norm());
    assert!(sim.particles().state.angular_velocity[0].z < 50.0, "friction slows the spin");
}
