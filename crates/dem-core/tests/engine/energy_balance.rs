//! The energy ledger closes: K + V + U + D − W at the end equals its value at the start within
//! 1 % of the energy dissipated (the criterion), for an impact, a bed settling, a
//! rolling heap and a bed stirred by a moving wall; and the dissipation of a normal impact is
//! the analytical (1 − e²) of the impact energy.

use crate::common::*;
use dem_core::contact::rolling::ParamValue;
use dem_core::energy::Energy;
use dem_core::{AabbBox, InteractionParams, Material, Motion, NormalModel, Plane, RollingSpec, Simulation, Translate, Vec3};

fn energy(sim: &mut Simulation) -> Energy {
    sim.energy().unwrap()
}

/// |total(end) − total(start)| ≤ 1 % of the dissipated energy, printed for the record.
fn assert_balance(what: &str, start: &Energy, end: &Energy) {
    let d = end.dissipated() - start.dissipated();
    let err = end.total() - start.total();
    println!(
        "{what}: start {:.6e} J, end {:.6e} J, dissipated {:.6e} J (normal {:.3e}, tangential dashpot {:.3e}, friction {:.3e}, rolling {:.3e}), wall work {:.3e} J, \
         error {:.3e} J = {:.3} % of dissipated",
        start.total(),
        end.total(),
        d,
        end.ledger.normal_damping,
        end.ledger.tangential_damping,
        end.ledger.friction,
        end.ledger.rolling,
        end.ledger.wall_work,
        err,
        100.0 * err.abs() / d
    );
    assert!(d > 0.0, "{what}: something must be dissipated");
    assert!(err.abs() <= 0.01 * d, "{what}: balance error {err:.3e} J exceeds 1 % of the {d:.3e} J dissipated");
}

fn one_sphere(law: InteractionParams, v0: Vec3, w0: Vec3, gravity: Vec3) -> Simulation {
    let r = 0.005;
    let mat = Material::new(2500.0, 1e8, 0.25).unwrap();
    let mut sim = Simulation::new(1e-6, gravity).unwrap();
    let m = sim.add_material(mat);
    sim.set_interaction(m, m, law).unwrap();
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), m).unwrap();
    sim.add_particles(&[particle(Vec3::new(0.0, 0.0, r * 1.0001), r, v0, w0)], m).unwrap();
    sim.set_energy_tracking(true);
    sim
}

#[test]
fn normal_impact_dissipates_one_minus_e_squared() {
    for e in [0.3, 0.5, 0.9] {
        let mut sim = one_sphere(Law::hertz(e, 0.0).params(), Vec3::new(0.0, 0.0, -1.0), Vec3::zeros(), Vec3::zeros());
        let start = energy(&mut sim);
        sim.step_n(1000).unwrap();
        let end = energy(&mut sim);
        assert!(end.ledger.elastic_normal == 0.0, "the sphere has left the plane");
        assert_balance(&format!("normal impact e = {e}"), &start, &end);
        // The coefficient of restitution is the model's, so D = (1 − e²) K0 (to the accuracy of
        // the restitution, checked elsewhere to 0.5 %).
        let k0 = start.kinetic_translational;
        assert_rel("dissipated / K0", end.dissipated() / k0, 1.0 - e * e, 0.01);
    }
}

#[test]
fn elastic_impact_dissipates_nothing() {
    let mut sim = one_sphere(Law::hertz(1.0, 0.0).params(), Vec3::new(0.0, 0.0, -1.0), Vec3::zeros(), Vec3::zeros());
    let start = energy(&mut sim);
    sim.step_n(1000).unwrap();
    let end = energy(&mut sim);
    assert_eq!(end.dissipated(), 0.0);
    assert_rel("kinetic energy after an elastic impact", end.kinetic_translational, start.kinetic_translational, 1e-4);
}

#[test]
fn oblique_impact_with_spin_balances() {
    // Sliding and sticking both occur: μ = 0.3, an oblique impact with back-spin, gravity on,
    // the sphere bouncing several times along the plane.
    let c_modified = RollingSpec::build("C-modified", &[("mu_r".into(), ParamValue::Number(0.05))]).unwrap();
    for (mu, rolling) in [(0.3, RollingSpec::None), (0.3, c_modified), (0.05, RollingSpec::None)] {
        let law = InteractionParams::new(0.5, mu, NormalModel::Hertz, false, rolling).unwrap();
        let mut sim = one_sphere(law, Vec3::new(2.0, 0.5, -1.0), Vec3::new(30.0, -100.0, 5.0), Vec3::new(0.0, 0.0, -9.81));
        let start = energy(&mut sim);
        sim.step_n(60_000).unwrap();
        let end = energy(&mut sim);
        assert_balance(&format!("oblique impact mu = {mu}, rolling {}", rolling.key()), &start, &end);
        assert!(end.ledger.friction > 0.0);
    }
}

/// A jittered lattice of polydisperse spheres in a box of planes.
fn bed(n: usize, law: InteractionParams, dt: f64) -> Simulation {
    let mut sim = Simulation::new(dt, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    sim.set_threads(Some(2)).unwrap();
    let m = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    sim.set_interaction(m, m, law).unwrap();
    open_box(&mut sim, 0.06, m);
    let mut rnd = stream(11);
    let ps: Vec<_> = (0..n)
        .map(|k| {
            let (ix, iy, iz) = (k % 6, (k / 6) % 6, k / 36);
            let x = Vec3::new(-0.05 + 0.02 * ix as f64, -0.05 + 0.02 * iy as f64, 0.01 + 0.02 * iz as f64) + Vec3::new(rnd(), rnd(), rnd()) * 0.002;
            let v = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.4;
            particle(x, 0.005 + 0.003 * rnd(), v, Vec3::zeros())
        })
        .collect();
    sim.add_particles(&ps, m).unwrap();
    sim.set_energy_tracking(true);
    sim
}

#[test]
fn settling_bed_balances() {
    let mut sim = bed(360, Law::hertz(0.5, 0.5).params(), 2e-5);
    let start = energy(&mut sim);
    sim.step_n(20_000).unwrap();
    let end = energy(&mut sim);
    assert!(end.kinetic_translational < 0.02 * start.kinetic_translational.max(end.dissipated()), "the bed has settled");
    assert!(end.ledger.elastic_normal > 0.0 && end.ledger.elastic_tangential > 0.0, "a resting bed stores energy in its contacts");
    assert_balance("settling bed", &start, &end);
}

#[test]
fn rolling_heap_balances_for_every_rolling_model() {
    for key in ["A", "B", "C", "C-modified", "D", "E", "F"] {
        let rolling = RollingSpec::build(key, &[("mu_r".into(), ParamValue::Number(if key == "B" { 0.002 } else { 0.1 }))]).unwrap();
        let law = InteractionParams::new(0.5, 0.5, NormalModel::Hertz, false, rolling).unwrap();
        let mut sim = bed(216, law, 2e-5);
        let start = energy(&mut sim);
        sim.step_n(15_000).unwrap();
        let end = energy(&mut sim);
        assert_balance(&format!("heap with rolling model {key}"), &start, &end);
        assert!(end.ledger.rolling > 0.0, "model {key} resists rolling: {:.3e} J", end.ledger.rolling);
    }
}

#[test]
fn moving_wall_work_is_booked() {
    // A bed pushed by a box wall that slides in at 0.2 m/s: the wall puts energy in.
    let mut sim = bed(216, Law::hertz(0.5, 0.5).params(), 2e-5);
    sim.step_n(10_000).unwrap();
    let m = sim.particles().material[0];
    let motion = Motion { translations: vec![Translate::new(Vec3::new(0.2, 0.0, 0.0), 0.0, f64::INFINITY).unwrap()], rotations: vec![] };
    sim.add_box(AabbBox::new(Vec3::new(-0.09, -0.06, 0.0), Vec3::new(-0.06, 0.06, 0.1), false).unwrap(), m, motion).unwrap();
    sim.set_energy_tracking(true);
    let start = energy(&mut sim);
    sim.step_n(10_000).unwrap();
    let end = energy(&mut sim);
    assert!(end.ledger.wall_work > 0.0, "the pusher did work: {:.3e} J", end.ledger.wall_work);
    assert_balance("bed pushed by a moving wall", &start, &end);
}

#[test]
fn ledger_is_the_same_for_one_and_two_threads() {
    let run = |t: usize| {
        let mut sim = bed(216, Law::hertz(0.5, 0.5).params(), 2e-5);
        sim.set_threads(Some(t)).unwrap();
        sim.step_n(3_000).unwrap();
        energy(&mut sim)
    };
    assert_eq!(run(1), run(2));
}
