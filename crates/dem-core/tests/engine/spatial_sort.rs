//! Particles re-ordered in memory by their cell in space (Simulation::set_sort_every): ids stay,
//! histories follow, the physics is that of the unsorted run to rounding, and the bits do not
//! depend on the thread count.

use crate::common::*;
use dem_core::contact::rolling::ParamValue;
use dem_core::{AabbBox, Material, Motion, Partner, RollingSpec, Simulation, Vec3};
use std::collections::HashMap;

/// 2 197 spheres added in a scrambled order, falling into a box with spin and sideways
/// velocities (sliding contacts, loaded springs), rolling model C.
fn bed(sort_every: u64, threads: usize) -> Simulation {
    let mut sim = Simulation::new(2e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    sim.set_threads(Some(threads)).unwrap();
    sim.set_sort_every(sort_every);
    let m = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    let mut law = Law::hertz(0.5, 0.5).params();
    law.rolling = RollingSpec::build("C", &[("mu_r".into(), ParamValue::Number(0.1))]).unwrap();
    sim.set_interaction(m, m, law).unwrap();
    let n = 13;
    let a = 0.0102;
    sim.add_box(AabbBox::new(Vec3::zeros(), Vec3::new(n as f64 * a, n as f64 * a, 1.0), true).unwrap(), m, Motion::default()).unwrap();
    let mut ps = Vec::new();
    for k in 0..n * n * n {
        // A scrambled insertion order: the sort has work to do.
        let s = (k * 1021) % (n * n * n);
        let (ix, iy, iz) = (s % n, (s / n) % n, s / (n * n));
        let x = Vec3::new(ix as f64 + 0.5, iy as f64 + 0.5, iz as f64 + 0.5) * a;
        let v = Vec3::new(((s * 7) % 11) as f64 * 0.02 - 0.1, ((s * 5) % 13) as f64 * 0.02 - 0.12, 0.0);
        ps.push(particle(x, 0.005, v, Vec3::new(0.0, 0.0, ((s % 9) as f64 - 4.0) * 2.0)));
    }
    sim.add_particles(&ps, m).unwrap();
    sim
}

/// Positions by id, and the tangential springs of the particle pairs by id pair.
fn state(sim: &Simulation) -> (Vec<Vec3>, HashMap<(u64, u64), Vec3>) {
    let p = sim.particles();
    let mut x = vec![Vec3::zeros(); p.len()];
    for (k, id) in p.id.iter().enumerate() {
        x[id.0 as usize] = p.state.position[k];
    }
    let springs = sim
        .contacts()
        .iter()
        .filter_map(|c| match c.j {
            Partner::Particle(j) => Some(((c.i.0, j.0), c.history.tangential.spring)),
            _ => None,
        })
        .collect();
    (x, springs)
}

#[test]
fn sorted_runs_follow_the_unsorted_physics_with_histories_kept() {
    let mut plain = bed(0, 1);
    let mut sorted = bed(40, 1);
    plain.step_n(200).unwrap();
    sorted.step_n(200).unwrap();
    let moved = sorted.particles().id.iter().enumerate().filter(|(k, id)| id.0 != *k as u64).count();
    assert!(moved > 1000, "the sort re-ordered the particles ({moved} moved)");
    assert!(plain.particles().id.iter().enumerate().all(|(k, id)| id.0 == k as u64), "sort_every = 0 never sorts");
    let (xa, sa) = state(&plain);
    let (xb, sb) = state(&sorted);
    assert!(sa.len() > 1000, "a colliding bed: {} pair contacts", sa.len());
    // Only the order of the force sums differs: rounding, far below the radius.
    let dx = xa.iter().zip(&xb).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(dx < 1e-9, "positions by id differ by {dx:e} m");
    // Every contact is found with its spring: histories followed the particles.
    let smax = sa.values().map(|s| s.norm()).fold(0.0, f64::max);
    assert!(smax > 1e-7, "loaded springs ({smax:e} m)");
    assert_eq!(sa.len(), sb.len());
    for (k, s) in &sa {
        let t = sb.get(k).unwrap_or_else(|| panic!("contact {k:?} lost by the sort"));
        assert!((s - t).norm() <= 1e-6 * smax, "spring of {k:?}: {s:?} vs {t:?}");
    }
}

#[test]
fn sorted_runs_give_the_same_bits_for_one_and_two_threads() {
    let mut one = bed(40, 1);
    let mut two = bed(40, 2);
    one.step_n(120).unwrap();
    two.step_n(120).unwrap();
    let (a, b) = (&one.particles().state, &two.particles().state);
    assert_eq!(one.particles().id, two.particles().id);
    assert!(a.position.iter().zip(&b.position).all(|(p, q)| p.iter().zip(q.iter()).all(|(x, y)| x.to_bits() == y.to_bits())));
    assert!(a.angular_velocity.iter().zip(&b.angular_velocity).all(|(p, q)| p.iter().zip(q.iter()).all(|(x, y)| x.to_bits() == y.to_bits())));
}

#[test]
fn a_restart_across_sorts_gives_the_same_bits() {
    // Saved between two sorts (every 25 steps), loaded, continued across the next sort: the
    // same bits as the run that never stopped.
    let mut whole = bed(25, 2);
    whole.step_n(70).unwrap();
    let mut first = bed(25, 2);
    first.step_n(40).unwrap();
    let bytes = first.to_checkpoint_bytes().unwrap();
    let mut second = Simulation::from_checkpoint_bytes(&bytes, std::path::Path::new("<memory>")).unwrap();
    second.set_threads(Some(1)).unwrap();
    second.step_n(30).unwrap();
    assert_eq!(whole.particles().id, second.particles().id, "the same order after the sorts");
    let (a, b) = (&whole.particles().state, &second.particles().state);
    for (p, q) in [(&a.position, &b.position), (&a.velocity, &b.velocity), (&a.angular_velocity, &b.angular_velocity)] {
        assert!(p.iter().zip(q.iter()).all(|(u, v)| u.iter().zip(v.iter()).all(|(x, y)| x.to_bits() == y.to_bits())));
    }
    let (ca, cb) = (whole.contacts(), second.contacts());
    assert_eq!(ca.len(), cb.len());
    assert!(ca.iter().zip(&cb).all(|(x, y)| x.i == y.i && x.j == y.j && x.history == y.history));
}
