//! Results are invariant under a uniform change of length scale λ (lengths ×λ, times ×λ at the
//! same speeds, same materials): an oblique, spinning Hertz–Mindlin impact gives the same
//! dimensionless rebound at λ = 10⁻⁶ (micron particles), 1 and 10³ to 1e-9 relative.

use crate::common::*;
use dem_core::{Material, Vec3};

fn rebound(lambda: f64) -> (f64, f64, f64, f64) {
    let r = 0.005 * lambda;
    let mat = Material::new(2500.0, 5e7, 0.3).unwrap();
    let v0 = Vec3::new(1.0, 0.3, -2.0);
    let w0 = Vec3::new(20.0, -40.0, 5.0) / lambda;
    let out = sphere_on_plane(mat, r, v0, w0, Law::hertz(0.6, 0.4), 2e-6 * lambda);
    (out.velocity_after.x, out.velocity_after.z, out.spin_after.y * lambda, out.max_overlap / lambda)
}

#[test]
fn oblique_spinning_impact_is_scale_free() {
    let base = rebound(1.0);
    for lambda in [1e-6, 1e3] {
        let s = rebound(lambda);
        for (a, b, what) in [(s.0, base.0, "v_x'"), (s.1, base.1, "v_z'"), (s.2, base.2, "ω_y' R"), (s.3, base.3, "δ_max/R")] {
            assert!((a / b - 1.0).abs() < 1e-9, "λ = {lambda}: {what} {a} vs {b}");
        }
    }
}
