//! The neighbour list's skin trades rebuilds for candidate pairs; the physics does not depend on
//! it: a bed settled with a thin and with a thick skin has the same contacts to rounding and
//! chaos (the order of the sums differs), and far fewer rebuilds with the thick one. A skin that
//! follows each particle's speed (`set_skin_steps`) rebuilds a falling stream less and misses
//! no contact: at every step the contacts are exactly the overlapping pairs a brute-force search
//! finds.

use crate::common::*;
use dem_core::broad_phase::CellList;
use dem_core::walls::{Motion, Translate};
use dem_core::world::Partner;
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

/// 300 spheres resting on the floor of an open box and 300 more dropped onto them from 0.25 m
/// (they land at about 2.2 m/s), with every share of the skin half of it or following speed.
fn falling(skin_steps: Option<u32>, threads: usize) -> Simulation {
    let mut sim = Simulation::new(1.5e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    sim.set_threads(Some(threads)).unwrap();
    sim.set_skin_steps(skin_steps).unwrap();
    let m = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    sim.set_interaction(m, m, Law::hertz(0.5, 0.5).params()).unwrap();
    open_box(&mut sim, 0.05, m);
    let mut rnd = stream(11);
    let ps: Vec<_> = (0..600)
        .map(|k| {
            let (ix, iy, iz) = (k % 8, (k / 8) % 8, (k / 64) as f64);
            let lift = if k < 300 { 0.0 } else { 0.2 };
            let x = Vec3::new(-0.0435 + 0.0124 * ix as f64, -0.0435 + 0.0124 * iy as f64, 0.007 + 0.0124 * iz + lift)
                + Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.0005;
            particle(x, 0.002 + 0.004 * rnd(), Vec3::zeros(), Vec3::zeros())
        })
        .collect();
    sim.add_particles(&ps, m).unwrap();
    sim
}

/// The particle pairs that overlap now, by brute force over the cell grid (no list).
fn overlapping(sim: &Simulation) -> usize {
    let mut out = Vec::new();
    let p = sim.particles();
    CellList::default().overlapping_pairs(&p.state.position, &p.radius, &mut out).unwrap();
    out.len()
}

#[test]
fn a_skin_that_follows_speed_rebuilds_a_stream_less_and_misses_no_contact() {
    let (mut fixed, mut follows) = (falling(None, 2), falling(Some(40), 2));
    let mut impacts = 0;
    // Through the fall and the impact (the upper spheres land after about 0.2 s), checking every
    // step of the impact.
    for step in 0..16_000 {
        for sim in [&mut fixed, &mut follows] {
            sim.step().unwrap();
        }
        if step >= 12_000 {
            let pairs = follows.contacts().iter().filter(|c| matches!(c.j, Partner::Particle(_))).count();
            assert_eq!(pairs, overlapping(&follows), "step {step}: a contact the list missed");
            impacts += 1;
        }
    }
    let (bf, bs) = (fixed.neighbor_builds(), follows.neighbor_builds());
    let height = |s: &Simulation| s.particles().state.position.iter().map(|x| x.z).sum::<f64>() / s.particles().len() as f64;
    println!("half skin: {bf} builds, shares by speed: {bs} builds; mean heights {:.5} and {:.5} m", height(&fixed), height(&follows));
    assert!(impacts > 0 && bs * 3 < bf, "{bs} builds with shares by speed, {bf} without");
    // The same fall (chaos grows from the last bits only after the impact).
    assert!((height(&fixed) - height(&follows)).abs() < 1e-3, "mean heights {} and {}", height(&fixed), height(&follows));
}

#[test]
fn a_skin_that_follows_speed_gives_the_same_bits_on_any_thread_count() {
    let run = |threads| {
        let mut sim = falling(Some(40), threads);
        sim.step_n(14_000).unwrap();
        sim.particles().state.position.iter().flat_map(|x| x.iter().map(|c| c.to_bits()).collect::<Vec<_>>()).collect::<Vec<u64>>()
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn skin_steps_out_of_range_are_refused_by_name() {
    let mut sim = Simulation::new(1e-5, Vec3::zeros()).unwrap();
    for bad in [0, 10_001] {
        let e = sim.set_skin_steps(Some(bad)).unwrap_err().to_string();
        assert!(e.contains("skin_steps") && e.contains(&bad.to_string()), "{e}");
    }
    assert_eq!(sim.skin_steps(), None, "a refused value changes nothing");
}

/// The (particle id, wall) pairs touching now, by brute force over every particle and wall.
fn touching_walls(sim: &Simulation) -> Vec<(u64, u32)> {
    let p = sim.particles();
    let mut out = Vec::new();
    let mut found = Vec::new();
    for (w, wall) in sim.walls().iter().enumerate() {
        for k in 0..p.len() {
            found.clear();
            wall.contacts(&p.state.position[k], p.radius[k], &mut found);
            if !found.is_empty() {
                out.push((p.id[k].0, w as u32));
            }
        }
    }
    out.sort_unstable();
    out
}

#[test]
fn a_translating_wall_with_a_share_by_speed_misses_no_contact() {
    // A paddle (a vertical square of two triangles) sweeping the resting lower bed along x at
    // 0.4 m/s while the upper spheres fall onto it: its share of the skin follows its speed.
    let (mut fixed, mut follows) = (falling(None, 2), falling(Some(40), 2));
    for sim in [&mut fixed, &mut follows] {
        let v = [Vec3::new(-0.0499, -0.05, 0.0), Vec3::new(-0.0499, 0.05, 0.0), Vec3::new(-0.0499, 0.05, 0.03), Vec3::new(-0.0499, -0.05, 0.03)];
        let sweep = Motion { translations: vec![Translate::new(Vec3::new(0.4, 0.0, 0.0), 0.0, 0.2).unwrap()], rotations: vec![] };
        let m = dem_core::MaterialId(0);
        sim.add_mesh(&v, &[[0, 1, 2], [0, 2, 3]], m, sweep, "paddle").unwrap();
    }
    let mut touched = 0;
    for step in 0..13_000 {
        for sim in [&mut fixed, &mut follows] {
            sim.step().unwrap();
        }
        if step % 2 == 0 {
            let mut listed: Vec<(u64, u32)> =
                follows.contacts().iter().filter_map(|c| if let Partner::Wall(w, _) = c.j { Some((c.i.0, w.0)) } else { None }).collect();
            listed.sort_unstable();
            listed.dedup();
            let brute = touching_walls(&follows);
            touched = touched.max(brute.iter().filter(|c| c.1 == 5).count());
            assert_eq!(listed, brute, "step {step}: the wall contacts differ from a brute-force search");
        }
    }
    let (bf, bs) = (fixed.neighbor_builds(), follows.neighbor_builds());
    println!("paddle: half skin {bf} builds, shares by speed {bs} builds; up to {touched} spheres on the paddle");
    assert!(touched > 10, "the paddle pushed the bed: {touched} spheres on it");
    assert!(bs * 2 < bf, "{bs} builds with shares by speed, {bf} without");
}
