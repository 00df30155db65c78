//! The same inputs give bit-identical results for 1, 2 and 3 threads and for repeated runs
//! (the pair loop cuts its contacts into a few pieces per thread, so each count cuts them
//! differently, and pairs them differently into its two-contact lanes), and for each compiled
//! copy of the pair loop (the baseline and the AVX or AVX-512 ones the processor picks).

use crate::common::*;
use dem_core::contact::rolling::MuUnit;
use dem_core::contact::rolling::{EpsdParams, RollingSpec, RollingStiffness};
use dem_core::{Material, Simulation, Vec3};

fn settle(threads: usize) -> Vec<Vec3> {
    settle_with(threads, RollingSpec::None)
}

fn settle_with(threads: usize, rolling: RollingSpec) -> Vec<Vec3> {
    settle_law(threads, dem_core::InteractionParams { rolling, ..Law::hertz(0.5, 0.5).params() })
}

fn settle_law(threads: usize, law: dem_core::InteractionParams) -> Vec<Vec3> {
    let mut sim = Simulation::new(2e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    sim.set_threads(Some(threads)).unwrap();
    let m = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    let w = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    for b in [m, w] {
        sim.set_interaction(m, b, law).unwrap();
    }
    open_box(&mut sim, 0.1, w);
    // A jittered lattice of 1 000 polydisperse spheres.
    let mut rnd = stream(7);
    let mut ps = Vec::new();
    for k in 0..1000 {
        let (ix, iy, iz) = (k % 10, (k / 10) % 10, k / 100);
        let x = Vec3::new(-0.09 + 0.02 * ix as f64, -0.09 + 0.02 * iy as f64, 0.01 + 0.02 * iz as f64) + Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd()) * 0.002;
        ps.push(particle(x, 0.005 + 0.0035 * rnd(), Vec3::zeros(), Vec3::zeros()));
    }
    sim.add_particles(&ps, m).unwrap();
    sim.step_n(6_000).unwrap();
    println!("{} contacts after {} steps", sim.contacts().len(), sim.steps());
    assert!(sim.contacts().len() > 400, "the bed is dense: {} contacts", sim.contacts().len());
    sim.particles().state.position.clone()
}

#[test]
fn one_two_and_three_threads_give_the_same_bits() {
    let one = settle(1);
    let two = settle(2);
    let three = settle(3);
    let again = settle(2);
    let same = |u: &[Vec3], v: &[Vec3]| {
        u.iter().zip(v).all(|(a, b)| a.x.to_bits() == b.x.to_bits() && a.y.to_bits() == b.y.to_bits() && a.z.to_bits() == b.z.to_bits())
    };
    assert!(same(&one, &two), "1 and 2 threads differ");
    assert!(same(&one, &three), "1 and 3 threads differ");
    assert_eq!(two, again);
}

#[test]
fn cohesive_beds_give_the_same_bits_on_any_thread_count() {
    use dem_core::contact::Cohesion;
    // JKR (stretched contacts kept by the contact test, through list rebuilds) and SJKR.
    for coh in [Cohesion::Jkr { work: 0.3 }, Cohesion::Sjkr { energy_density: 2e4 }] {
        let law = Law::hertz(0.5, 0.5).params().with_cohesion(coh).unwrap();
        let one = settle_law(1, law);
        assert!(same_bits(&one, &settle_law(2, law)), "{}: 1 and 2 threads differ", coh.key());
        assert!(same_bits(&one, &settle_law(3, law)), "{}: 1 and 3 threads differ", coh.key());
    }
}

fn same_bits(u: &[Vec3], v: &[Vec3]) -> bool {
    u.len() == v.len() && u.iter().zip(v).all(|(a, b)| a.x.to_bits() == b.x.to_bits() && a.y.to_bits() == b.y.to_bits() && a.z.to_bits() == b.z.to_bits())
}

#[test]
fn every_compiled_copy_of_the_pair_loop_gives_the_same_bits() {
    use std::sync::atomic::Ordering;
    let c = RollingSpec::C(EpsdParams { mu_r: 0.05, eta_r: 0.3, j_n: 0.4, stiffness: RollingStiffness::Iwashita, unit: MuUnit::PerRadius });
    for rolling in [RollingSpec::None, c] {
        dem_core::world::SIMD_DISPATCH.store(true, Ordering::Relaxed);
        let widest = settle_with(2, rolling);
        dem_core::world::SIMD_DISPATCH.store(false, Ordering::Relaxed);
        let baseline = settle_with(2, rolling);
        dem_core::world::SIMD_DISPATCH.store(true, Ordering::Relaxed);
        assert!(same_bits(&widest, &baseline), "{rolling:?}: the vector copy and the baseline differ");
    }
}
