//! The contacts the engine reports are the forces that acted: summed per particle with gravity,
//! they give the force and torque sums the step applied, to rounding (the sums are taken in
//! another order here), while the spheres land and once they have settled. A report evaluated
//! afresh at the end of the step would miss this by the dashpots' share of the half kick (a few
//! per cent of the load during impacts, more for rolling dashpots). A run that keeps no pair
//! forces gives the same bits and reports NaN for them.

use crate::common::*;
use dem_core::contact::rolling::MuUnit;
use dem_core::contact::rolling::{EpsdParams, RollingStiffness};
use dem_core::world::Partner;
use dem_core::{InteractionParams, Material, NormalModel, RollingSpec, Simulation, Vec3};

/// A bed of 400 spheres in a box of planes, with model C rolling resistance.
fn bed() -> Simulation {
    let mut sim = Simulation::new(2e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    let m = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    let w = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    let rolling = RollingSpec::C(EpsdParams { mu_r: 0.1, eta_r: 0.3, j_n: 0.4, stiffness: RollingStiffness::Seed, unit: MuUnit::PerRadius });
    for b in [m, w] {
        sim.set_interaction(m, b, InteractionParams::new(0.5, 0.5, NormalModel::Hertz, false, rolling).unwrap()).unwrap();
    }
    open_box(&mut sim, 0.05, w);
    let mut rnd = stream(11);
    let ps: Vec<_> = (0..400)
        .map(|k| {
            let (ix, iy, iz) = (k % 5, (k / 5) % 5, k / 25);
            let x = Vec3::new(-0.04 + 0.02 * ix as f64, -0.04 + 0.02 * iy as f64, 0.01 + 0.02 * iz as f64) + Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd()) * 0.002;
            particle(x, 0.006 + 0.003 * rnd(), Vec3::zeros(), Vec3::zeros())
        })
        .collect();
    sim.add_particles(&ps, m).unwrap();
    sim
}

/// The largest gap between the reported contacts' sums (with the weight) and the step's force
/// and torque sums, relative to the particle's load: its weight and the sum of its contact
/// forces' magnitudes (times its radius for torques).
fn worst_gap(sim: &Simulation) -> (f64, f64) {
    let p = sim.particles();
    let index = |id| p.id.iter().position(|&x| x == id).expect("a particle of the scene");
    let g = Vec3::new(0.0, 0.0, -9.81);
    let mut f: Vec<Vec3> = p.mass.iter().map(|&m| g * m).collect();
    let mut load: Vec<f64> = p.mass.iter().map(|&m| 9.81 * m).collect();
    let mut t = vec![Vec3::zeros(); p.len()];
    for c in sim.contacts() {
        let i = index(c.i);
        let fc = c.forces.force();
        f[i] += fc;
        t[i] += c.forces.torque_i;
        load[i] += fc.norm();
        if let Partner::Particle(j) = c.j {
            let j = index(j);
            f[j] -= fc;
            t[j] += c.forces.torque_j;
            load[j] += fc.norm();
        }
    }
    let (mut df, mut dt) = (0.0f64, 0.0f64);
    for k in 0..p.len() {
        df = df.max((f[k] - p.state.force[k]).norm() / load[k]);
        dt = dt.max((t[k] - p.state.torque[k]).norm() / (load[k] * p.radius[k]));
    }
    (df, dt)
}

#[test]
fn reported_contacts_sum_to_the_forces_the_step_applied() {
    let mut sim = bed();
    // While the spheres land (fast, damped contacts), then settled.
    sim.step_n(2_500).unwrap();
    let (df, dt) = worst_gap(&sim);
    println!("landing: force gap {df:.2e}, torque gap {dt:.2e} of the load ({} contacts)", sim.n_contacts());
    assert!(df < 1e-12 && dt < 1e-12, "landing: {df:.2e}, {dt:.2e}");
    sim.step_n(20_000).unwrap();
    let (df, dt) = worst_gap(&sim);
    println!("settled: force gap {df:.2e}, torque gap {dt:.2e} of the load ({} contacts)", sim.n_contacts());
    assert!(sim.n_contacts() > 800, "a dense bed: {} contacts", sim.n_contacts());
    assert!(df < 1e-12 && dt < 1e-12, "settled: {df:.2e}, {dt:.2e}");
}

#[test]
fn a_run_without_pair_forces_gives_the_same_bits_and_reports_nan_pair_forces() {
    let (mut kept, mut skipped) = (bed(), bed());
    skipped.set_keep_pair_forces(false);
    kept.step_n(3_000).unwrap();
    skipped.step_n(3_000).unwrap();
    assert_eq!(kept.particles().state.position, skipped.particles().state.position);
    assert_eq!(kept.particles().state.angular_velocity, skipped.particles().state.angular_velocity);
    assert!(skipped.memory_bytes() < kept.memory_bytes(), "{} vs {} B", skipped.memory_bytes(), kept.memory_bytes());
    let (a, b) = (kept.contacts(), skipped.contacts());
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.i, x.j, x.overlap.to_bits(), x.history), (y.i, y.j, y.overlap.to_bits(), y.history));
        match y.j {
            Partner::Particle(_) => assert!(y.forces.force().x.is_nan() && y.forces.torque_j.z.is_nan()),
            Partner::Wall(..) => assert_eq!(x.forces, y.forces),
        }
    }
    // Back on: the next step's forces are kept again, and they are the ones that acted.
    skipped.set_keep_pair_forces(true);
    assert!(skipped.contacts().iter().any(|c| c.forces.force().x.is_nan()));
    skipped.step().unwrap();
    let (df, dt) = worst_gap(&skipped);
    assert!(df < 1e-12 && dt < 1e-12, "{df:.2e}, {dt:.2e}");
}
