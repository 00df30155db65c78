//! Rolling resistance of a single sphere on a plane against the rigid-sphere solutions.
//!
//! Sphere: R = 5 mm, E = 40 MPa, ν = 0.49, ρ = 1056 kg/m³, μ_s = 0.8, e = 0.9, launched at
//! v₀ = 1 m/s without spin. With model A (torque μ_r R m g against the rolling, R_r = R at a wall):
//! - sliding until t₁ = 2v₀ / (g(7μ_s − 5μ_r)) with v₁ = v₀ − μ_s g t₁ (the friction spins it up
//!   against the rolling torque);
//! - then rolling with deceleration (5/7) μ_r g, stopping at t₂ = t₁ + v₁ / ((5/7) μ_r g);
//! - distance v₀ t₁ − μ_s g t₁²/2 + v₁² / (2 (5/7) μ_r g).
//!
//! Tolerances: 1 % on t₁, v₁; 2 % on the stopping time and distance.
//!
//! On an incline of angle θ a resisting torque μ_r R N holds the sphere iff tan θ ≤ μ_r.

use crate::common::*;
use dem_core::contact::rolling::{ParamValue, RollingSpec};
use dem_core::{InteractionParams, Material, NormalModel, Plane, Simulation, Vec3};

const R: f64 = 0.005;
const RHO: f64 = 1056.0;
const G: f64 = 9.81;
const MU_S: f64 = 0.8;

fn spec(key: &str, mu_r: f64) -> RollingSpec {
    RollingSpec::build(key, &[("mu_r".into(), ParamValue::Number(mu_r))]).unwrap()
}

/// A sphere resting at its static overlap on the plane z = 0, with gravity tilted by `tilt`
/// radians about y (an incline), launched at `v0` along x.
fn setup(rolling: RollingSpec, v0: f64, tilt: f64) -> Simulation {
    let mut sim = Simulation::new(2e-5, Vec3::new(G * tilt.sin(), 0.0, -G * tilt.cos())).unwrap();
    let m = sim.add_material(Material::new(RHO, 4e7, 0.49).unwrap());
    let wall = sim.add_material(Material::new(1.0, f64::INFINITY, 0.49).unwrap());
    sim.set_interaction(m, wall, InteractionParams::new(0.9, MU_S, NormalModel::Hertz, false, rolling).unwrap()).unwrap();
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), wall).unwrap();
    let mass = sphere_mass(RHO, R);
    let e_star = 4e7 / (1.0 - 0.49 * 0.49);
    let delta = (mass * G * tilt.cos() / (4.0 / 3.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    sim.add_particles(&[particle(Vec3::new(0.0, 0.0, R - delta), R, Vec3::new(v0, 0.0, 0.0), Vec3::zeros())], m).unwrap();
    sim
}

#[test]
fn model_a_slip_time_rolling_speed_stopping_time_and_distance() {
    for mu_r in [0.05, 0.1, 0.3] {
        let v0 = 1.0;
        let t1 = 2.0 * v0 / (G * (7.0 * MU_S - 5.0 * mu_r));
        let v1 = v0 - MU_S * G * t1;
        let decel = 5.0 / 7.0 * mu_r * G;
        let t2 = t1 + v1 / decel;
        let dist = v0 * t1 - 0.5 * MU_S * G * t1 * t1 + v1 * v1 / (2.0 * decel);
        let mut sim = setup(spec("A", mu_r), v0, 0.0);
        let (mut t_slip, mut v_slip, mut t_stop, mut x_stop) = (None, 0.0, None, 0.0);
        while sim.time() < 1.2 * t2 && t_stop.is_none() {
            sim.step().unwrap();
            let s = &sim.particles().state;
            let (v, w) = (s.velocity[0].x, s.angular_velocity[0].y);
            if t_slip.is_none() && v - w * R < 1e-4 {
                t_slip = Some(sim.time());
                v_slip = v;
            }
            if t_stop.is_none() && v <= 0.0 {
                t_stop = Some(sim.time());
                x_stop = s.position[0].x;
            }
        }
        assert_rel(&format!("A mu_r={mu_r} slip time"), t_slip.expect("rolling reached"), t1, 0.01);
        assert_rel(&format!("A mu_r={mu_r} rolling speed"), v_slip, v1, 0.01);
        assert_rel(&format!("A mu_r={mu_r} stopping time"), t_stop.expect("stopped"), t2, 0.02);
        assert_rel(&format!("A mu_r={mu_r} stopping distance"), x_stop, dist, 0.02);
    }
}

#[test]
fn model_c_brings_the_sphere_to_rest_and_keeps_it_there() {
    let mu_r = 0.1;
    let mut sim = setup(spec("C", mu_r), 1.0, 0.0);
    let t1 = 2.0 / (G * (7.0 * MU_S - 5.0 * mu_r));
    let t2 = t1 + (1.0 - MU_S * G * t1) / (5.0 / 7.0 * mu_r * G);
    sim.run(1.2 * t2 + 0.5).unwrap();
    let x_rest = sim.particles().state.position[0].x;
    sim.run(1.0).unwrap();
    let s = &sim.particles().state;
    println!("C: rest at x = {x_rest:.6} m, 1 s later {:.6} m, |v| = {:.2e} m/s", s.position[0].x, s.velocity[0].norm());
    assert!(s.velocity[0].norm() < 1e-5, "at rest: |v| = {}", s.velocity[0].norm());
    assert!((s.position[0].x - x_rest).abs() < 1e-6, "stays put: moved {} m", s.position[0].x - x_rest);
    // It stops close to where the rigid solution says (the spring adds its small elastic roll).
    let dist = t1 * 1.0 - 0.5 * MU_S * G * t1 * t1 + (1.0 - MU_S * G * t1).powi(2) / (2.0 * 5.0 / 7.0 * mu_r * G);
    assert_rel("C stopping distance", x_rest, dist, 0.05);
}

/// Distance rolled between t = 1.5 s and 2 s on an incline.
fn late_drift(rolling: RollingSpec, tilt: f64) -> f64 {
    let mut sim = setup(rolling, 0.0, tilt);
    sim.run(1.5).unwrap();
    let x = sim.particles().state.position[0].x;
    sim.run(0.5).unwrap();
    sim.particles().state.position[0].x - x
}

#[test]
fn incline_holds_below_the_critical_angle_and_rolls_above_it() {
    let mu_r: f64 = 0.1;
    let critical = mu_r.atan();
    for key in ["A", "C"] {
        let below = late_drift(spec(key, mu_r), 0.98 * critical);
        let above = late_drift(spec(key, mu_r), 1.02 * critical);
        println!("{key}: drift in the last 0.5 s at 0.98 θc {below:.2e} m, at 1.02 θc {above:.2e} m");
        assert!(below.abs() < 5e-5, "{key} holds at 0.98 θc: drift {below}");
        assert!(above > 2e-3, "{key} rolls at 1.02 θc: drift {above}");
    }
    // Viscous B never holds: zero torque at zero speed.
    let b = late_drift(spec("B", 10.0), 0.5 * critical);
    assert!(b > 2e-3, "B rolls even at half the critical angle: drift {b}");
}
