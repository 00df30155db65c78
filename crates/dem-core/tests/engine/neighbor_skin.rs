//! The neighbour list's skin trades rebuilds for candidate pairs; the physics does not depend on
//! it: a bed settled with a thin and with a thick skin has the same contacts to rounding and
//! chaos (the order of the sums differs), and far fewer rebuilds with the thick one.

use crate::common::*;
use dem_core::{Material, Simulation, Vec3};

/// 400 spheres of diameter ratio 3 poured into an open box, stepped `steps` with `skin`.
fn pour(skin: f64, steps: u64) -> Simulation {
    let mut sim = Simulation::new(1.5e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    sim.set_skin(skin).unwrap();
    let m = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    sim.set_interaction(m, m, Law::hertz(0.5, 0.5).params()).unwrap();
    open_box(&mut sim, 0.05, m);
    let mut rnd = stream(5);
    let ps: Vec<_> = (0..400)
        .map(|k| {
            let (ix, iy, iz) = (k % 8, (k / 8) % 8, k / 64);
            let x = Vec3::new(-0.0435 + 0.0124 * ix as f64, -0.0435 + 0.0124 * iy as f64, 0.007 + 0.0124 * iz as f64)
                + Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.0005;
            particle(x, 0.002 + 0.004 * rnd(), Vec3::zeros(), Vec3::zeros())
        })
        .collect();
    sim.add_particles(&ps, m).unwrap();
    sim.step_n(steps).unwrap();
    sim
}

#[test]
fn a_thicker_skin_rebuilds_less_and_settles_the_same_bed() {
    let (thin, thick) = (pour(0.2, 25_000), pour(1.5, 25_000));
    let (zt, zk) = (thin.n_contacts() as f64, thick.n_contacts() as f64);
    let height = |s: &Simulation| s.particles().state.position.iter().map(|x| x.z).sum::<f64>() / s.particles().len() as f64;
    let (ht, hk) = (height(&thin), height(&thick));
    println!(
        "skin 0.2: {} builds, {zt} contacts, mean height {ht:.5} m; skin 1.5: {} builds, {zk} contacts, mean height {hk:.5} m",
        thin.neighbor_builds(),
        thick.neighbor_builds(),
    );
    assert!(zt > 700.0, "a settled bed: {zt} contacts");
    assert!(thick.neighbor_builds() * 3 < thin.neighbor_builds(), "{} vs {} builds", thick.neighbor_builds(), thin.neighbor_builds());
    assert!((zk / zt - 1.0).abs() < 0.03, "contacts {zk} vs {zt}");
    assert!((hk / ht - 1.0).abs() < 0.01, "mean height {hk} vs {ht}");
}

#[test]
fn a_skin_out_of_range_is_refused_by_name() {
    let mut sim = Simulation::new(1e-5, Vec3::zeros()).unwrap();
    for bad in [0.0, -0.1, f64::NAN, f64::INFINITY, 11.0] {
        let e = sim.set_skin(bad).unwrap_err().to_string();
        assert!(e.contains("skin") && e.contains(&bad.to_string()), "{e}");
    }
    assert_eq!(sim.skin(), 0.2, "a refused value changes nothing");
}
