//! Chung & Ooi (2011) tests 1 and 2: elastic normal impacts against Hertz theory.
//!
//! Maximum overlap, maximum force and contact duration must agree with the closed-form Hertz
//! solution within 0.5 % at Δt ≈ t_c/1000 (the contact duration is interpolated between steps).

use crate::common::*;
use dem_core::{Material, Vec3};

#[test]
fn test1_two_identical_glass_spheres() {
    // Glass: E = 48 GPa, ν = 0.2, ρ = 2800 kg/m³, R = 10 mm, each sphere at 10 m/s.
    let mat = Material::new(2800.0, 4.8e10, 0.2).unwrap();
    let (r, v) = (0.010, 10.0);
    let m = sphere_mass(2800.0, r);
    let e_star = 4.8e10 / (2.0 * (1.0 - 0.04));
    let (d, f, t) = hertz_theory(e_star, r / 2.0, m / 2.0, 2.0 * v);
    let out = two_spheres(mat, r, v, Law::hertz(1.0, 0.0), t / 997.3);
    assert_rel("test 1 max overlap", out.max_overlap, d, 5e-3);
    assert_rel("test 1 max force", out.max_normal_force, f, 5e-3);
    assert_rel("test 1 contact time", out.contact_time, t, 5e-3);
    // Elastic: both rebound with their impact speed; momentum conserved to round-off.
    assert_rel("test 1 rebound speed", -out.velocity_after.x, v, 1e-4);
    assert!((out.velocity_after.x + out.velocity_after_j.x).abs() < 1e-9 * v);
}

#[test]
fn test2_sphere_on_rigid_plane_alumina_and_cast_iron() {
    // R = 0.1 m at 0.2 m/s; alumina E = 380 GPa, ν = 0.23, ρ = 4000; cast iron E = 100 GPa,
    // ν = 0.25, ρ = 7000. The plane is rigid (E = ∞), so E* = E/(1−ν²), R* = R, m* = m.
    for (name, rho, e, nu) in [("alumina", 4000.0, 3.8e11, 0.23), ("cast iron", 7000.0, 1.0e11, 0.25)] {
        let mat = Material::new(rho, e, nu).unwrap();
        let (r, v) = (0.1, 0.2);
        let (d, f, t) = hertz_theory(e / (1.0 - nu * nu), r, sphere_mass(rho, r), v);
        let out = sphere_on_plane(mat, r, Vec3::new(0.0, 0.0, -v), Vec3::zeros(), Law::hertz(1.0, 0.0), t / 997.3);
        assert_rel(&format!("test 2 {name} max overlap"), out.max_overlap, d, 5e-3);
        assert_rel(&format!("test 2 {name} max force"), out.max_normal_force, f, 5e-3);
        assert_rel(&format!("test 2 {name} contact time"), out.contact_time, t, 5e-3);
        assert_rel(&format!("test 2 {name} rebound speed"), out.velocity_after.z, v, 1e-4);
    }
}
