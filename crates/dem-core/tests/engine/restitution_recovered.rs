//! Chung & Ooi (2011) test 3: the restitution coefficient recovered from an impact, for the
//! Hertz model with and without tension, and the linear model's exact restitution and duration.

use crate::common::*;
use dem_core::contact::normal::damping_beta;
use dem_core::{HookeStiffness, Material, NormalModel, Vec3};

fn measured_e(law: Law) -> f64 {
    let mat = Material::new(2500.0, 1e8, 0.3).unwrap();
    let (r, v) = (0.005, 1.0);
    let (_, _, t) = hertz_theory(1e8 / (1.0 - 0.09), r, sphere_mass(2500.0, r), v);
    let out = sphere_on_plane(mat, r, Vec3::new(0.0, 0.0, -v), Vec3::zeros(), law, t / 2000.0);
    out.velocity_after.z / v
}

/// Independent reference: the damped Hertz impact in dimensionless form (units m* = K = v₀ = 1
/// with F_el = K δ^{3/2}), x'' = −x^{3/2} + 2√(5/6) β √(3/2) x^{1/4} x', integrated by classical
/// RK4 with a step of 5·10⁻⁶. Returns the rebound speed ratio when the overlap returns to zero, or,
/// with `no_tension`, when the clipped force vanishes while separating (free flight after).
fn reference_e(e: f64, no_tension: bool) -> f64 {
    // With F_el = K δ^{3/2}, S_n = (3/2) K δ^{1/2}, γ_n = −2√(5/6) β √(S_n m): choose units
    // m = K = v0 = 1. Then x'' = −x^{3/2} + 2√(5/6) β √(1.5) x^{1/4} x'.
    let beta = damping_beta(e);
    let c = 2.0 * (5.0f64 / 6.0).sqrt() * beta * 1.5f64.sqrt();
    let acc = |x: f64, v: f64| {
        if x <= 0.0 {
            return 0.0;
        }
        let f = -x.powf(1.5) + c * x.powf(0.25) * v;
        if no_tension {
            f.min(0.0)
        } else {
            f
        }
    };
    let h = 5e-6;
    let (mut x, mut v) = (0.0f64, 1.0f64); // x = overlap, v = approach speed
    loop {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if x <= 0.0 && v < 0.0 {
            return -v;
        }
        if no_tension && v < 0.0 && acc(x, v) == 0.0 {
            // Force has vanished while separating: free flight from here on.
            return -v;
        }
    }
}

#[test]
fn hertz_restitution_equals_input_with_tension() {
    for e in [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0] {
        let got = measured_e(Law::hertz(e, 0.0));
        assert_rel(&format!("hertz e_in={e} e_out"), got, e, 2e-3);
    }
}

#[test]
fn hertz_no_tension_matches_independent_quadrature() {
    // The known e_out table of the no_tension option: above e_in, e.g. 0.2 → 0.325, 0.5 → 0.550.
    for e in [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0] {
        let got = measured_e(Law { no_tension: true, ..Law::hertz(e, 0.0) });
        let reference = reference_e(e, true);
        assert_rel(&format!("hertz no_tension e_in={e} e_out"), got, reference, 2e-3);
        assert!(got >= e - 1e-9, "clipping can only reduce dissipation");
    }
    // The quadrature with tension reproduces e itself: the reference is sound.
    for e in [0.2, 0.6] {
        assert_rel(&format!("quadrature with tension e={e}"), reference_e(e, false), e, 1e-3);
    }
}

#[test]
fn hooke_restitution_and_contact_time_are_exact() {
    let mat = Material::new(2500.0, 1e8, 0.3).unwrap();
    let (r, v, k) = (0.005, 1.0, 2e4);
    let m = sphere_mass(2500.0, r);
    for e in [0.2, 0.5, 0.8, 1.0] {
        let zeta = -damping_beta(e);
        let tc = std::f64::consts::PI * (m / k).sqrt() / (1.0 - zeta * zeta).sqrt();
        let law = Law { restitution: e, friction: 0.0, normal: NormalModel::Hooke(HookeStiffness::Given(k)), no_tension: false };
        let out = sphere_on_plane(mat, r, Vec3::new(0.0, 0.0, -v), Vec3::zeros(), law, tc / 1997.0);
        assert_rel(&format!("hooke e={e} restitution"), out.velocity_after.z / v, e, 2e-3);
        assert_rel(&format!("hooke e={e} contact time"), out.contact_time, tc, 2e-3);
    }
}
