//! Chung & Ooi (2011) tests 4–6: oblique and spinning impacts on a rigid plane, compared with
//! the rigid-body impulse solution in the gross-sliding regime.
//!
//! In gross sliding the friction impulse is μ(1+e) m v_n throughout, so with no initial spin
//! v_t' = v_t − μ(1+e) v_n and ω' = 5 μ (1+e) v_n / (2R); the regime holds while
//! v_t/v_n ≥ 3.5 μ (1+e). Tolerance: 1 % of the incident speed for velocities, 1 % of the
//! rigid-body spin.

use crate::common::*;
use dem_core::{Material, Vec3};

// Test 4 material: aluminium oxide sphere, R = 2.55 mm, E = 380 GPa, ν = 0.23, ρ = 4000 kg/m³,
// μ = 0.092, incident speed 3.9 m/s, elastic (e = 1).
const R: f64 = 0.00255;

fn alumina() -> Material {
    Material::new(4000.0, 3.8e11, 0.23).unwrap()
}

fn dt() -> f64 {
    let (_, _, t) = hertz_theory(3.8e11 / (1.0 - 0.23 * 0.23), R, sphere_mass(4000.0, R), 3.9);
    t / 1000.0
}

#[test]
fn test4_constant_speed_varying_angle_gross_sliding() {
    let (mu, e, v) = (0.092, 1.0, 3.9);
    for angle_deg in [40.0f64, 50.0, 60.0, 70.0, 80.0] {
        let a = angle_deg.to_radians(); // from the normal
        let (vt, vn) = (v * a.sin(), v * a.cos());
        assert!(vt / vn >= 3.5 * mu * (1.0 + e), "angle {angle_deg} is in the sliding regime");
        let out = sphere_on_plane(alumina(), R, Vec3::new(vt, 0.0, -vn), Vec3::zeros(), Law::hertz(e, mu), dt());
        let vt_rigid = vt - mu * (1.0 + e) * vn;
        let w_rigid = 2.5 * mu * (1.0 + e) * vn / R;
        println!("angle {angle_deg}: v_t' {:.5} (rigid {vt_rigid:.5}), ω' {:.3} (rigid {w_rigid:.3})", out.velocity_after.x, out.spin_after.y);
        assert!((out.velocity_after.x - vt_rigid).abs() < 0.01 * v);
        assert_rel(&format!("test 4 angle {angle_deg} spin"), out.spin_after.y, w_rigid, 0.01);
        assert_rel(&format!("test 4 angle {angle_deg} normal rebound"), out.velocity_after.z, vn, 1e-3);
    }
}

#[test]
fn test5_constant_normal_speed_varying_tangential_speed() {
    // Normal speed fixed at 5 m/s, tangential speed 10–30 m/s (all in gross sliding).
    let (mu, e, vn) = (0.092, 1.0, 5.0);
    for vt in [10.0, 20.0, 30.0] {
        let out = sphere_on_plane(alumina(), R, Vec3::new(vt, 0.0, -vn), Vec3::zeros(), Law::hertz(e, mu), dt());
        let impulse = mu * (1.0 + e) * vn;
        assert!((out.velocity_after.x - (vt - impulse)).abs() < 0.01 * impulse, "v_t' = {}", out.velocity_after.x);
        assert_rel(&format!("test 5 v_t={vt} spin"), out.spin_after.y, 2.5 * impulse / R, 0.01);
    }
}

#[test]
fn test6_spinning_sphere_normal_impact() {
    // A sphere spinning about y hits the plane head-on: the contact point slides backwards, the
    // friction impulse μ(1+e)m v_n pushes the sphere forward and slows the spin.
    let (mu, e, vn) = (0.092, 1.0, 3.9);
    for w0 in [-8000.0f64, -4000.0] {
        assert!(R * w0.abs() >= 3.5 * mu * (1.0 + e) * vn);
        let out = sphere_on_plane(alumina(), R, Vec3::new(0.0, 0.0, -vn), Vec3::new(0.0, w0, 0.0), Law::hertz(e, mu), dt());
        let impulse = mu * (1.0 + e) * vn;
        // Contact point velocity ω × r = ω_y ŷ × (−R ẑ) = −R ω_y x̂ > 0, so friction acts along −x.
        assert!((out.velocity_after.x + impulse).abs() < 0.01 * impulse, "v_x' = {}", out.velocity_after.x);
        assert_rel(&format!("test 6 ω0={w0} spin"), out.spin_after.y, w0 + 2.5 * impulse / R, 0.01);
    }
}
