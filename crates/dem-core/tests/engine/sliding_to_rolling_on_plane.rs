//! A sphere thrown onto a plane without spin slides, then rolls: rigid-body theory says it
//! reaches v = (5/7) v₀ at t* = 2 v₀ / (7 μ g), and rolls on at that speed.
//! Tolerance: 1 % on t* (the Mindlin spring makes the transition a few steps wide), 0.2 % on
//! the rolling speed.

use crate::common::*;
use dem_core::{Material, Plane, Simulation, Vec3};

#[test]
fn reaches_five_sevenths_of_launch_speed_at_two_v0_over_seven_mu_g() {
    let (r, rho, g, mu, v0) = (0.01, 2500.0, 9.81, 0.3, 1.0);
    let mat = Material::new(rho, 1e7, 0.25).unwrap();
    let mut sim = Simulation::new(1e-5, Vec3::new(0.0, 0.0, -g)).unwrap();
    let m = sim.add_material(mat);
    let wall = sim.add_material(Material::new(1.0, f64::INFINITY, 0.25).unwrap());
    sim.set_interaction(m, wall, Law::hertz(0.5, mu).params()).unwrap();
    sim.set_interaction(m, m, Law::hertz(0.5, mu).params()).unwrap();
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), wall).unwrap();
    // Start at the static Hertz overlap so the normal load is m g from the first step.
    let mass = sphere_mass(rho, r);
    let e_star = 1e7 / (1.0 - 0.0625);
    let delta = (mass * g / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    sim.add_particles(&[particle(Vec3::new(0.0, 0.0, r - delta), r, Vec3::new(v0, 0.0, 0.0), Vec3::zeros())], m).unwrap();
    let t_star = 2.0 * v0 / (7.0 * mu * g);
    let mut t_roll = None;
    while sim.time() < 2.0 * t_star {
        sim.step().unwrap();
        let s = &sim.particles().state;
        let slip = s.velocity[0].x - s.angular_velocity[0].y * r;
        if t_roll.is_none() && slip < 1e-3 * v0 {
            t_roll = Some(sim.time());
        }
    }
    let t_roll = t_roll.expect("the sphere never started rolling");
    assert_rel("time to rolling", t_roll, t_star, 0.01);
    assert_rel("rolling speed", sim.particles().state.velocity[0].x, 5.0 / 7.0 * v0, 2e-3);
}
