//! Editing the state: velocities set by id give the ballistic path; a frozen sphere stays put
//! bit for bit and carries another resting on it at the Hertz overlap; an external force and
//! torque give the closed-form motion and the ledger books their work; removal keeps the other
//! particles' ids and contact histories and accounts for the mass; bad edits are refused with
//! nothing changed; frozen flags and external forces survive a checkpoint.

use crate::common::*;
use dem_core::material::EffectiveModuli;
use dem_core::{Material, ParticleId, Partner, Simulation, Vec3};
use std::path::Path;

const R: f64 = 0.005;

fn material() -> Material {
    Material::new(2500.0, 1e7, 0.25).unwrap()
}

fn scene(gravity: Vec3) -> (Simulation, dem_core::MaterialId) {
    let mut sim = Simulation::new(1e-5, gravity).unwrap();
    let m = sim.add_material(material());
    sim.set_interaction(m, m, Law::hertz(0.3, 0.5).params()).unwrap();
    (sim, m)
}

fn position(sim: &Simulation, id: ParticleId) -> Vec3 {
    let k = sim.indices_of(&[id]).unwrap()[0];
    sim.particles().state.position[k]
}

#[test]
fn set_velocities_by_id_give_the_ballistic_path() {
    let (mut sim, m) = scene(Vec3::new(0.0, 0.0, -9.81));
    let ids = sim
        .add_particles(&[particle(Vec3::zeros(), R, Vec3::zeros(), Vec3::zeros()), particle(Vec3::new(1.0, 0.0, 0.0), R, Vec3::zeros(), Vec3::zeros())], m)
        .unwrap();
    sim.set_velocities(&[ids[1]], &[Vec3::new(0.5, 0.0, 2.0)]).unwrap();
    sim.set_angular_velocities(&[ids[1]], &[Vec3::new(0.0, 30.0, 0.0)]).unwrap();
    sim.step_n(10_000).unwrap();
    let t = sim.time();
    let x = position(&sim, ids[1]);
    // Velocity Verlet is exact for a constant force.
    assert_rel("x", x.x, 1.0 + 0.5 * t, 1e-12);
    assert_rel("z", x.z, 2.0 * t - 0.5 * 9.81 * t * t, 1e-9);
    let k = sim.indices_of(&[ids[1]]).unwrap()[0];
    assert_eq!(sim.particles().state.angular_velocity[k], Vec3::new(0.0, 30.0, 0.0));
    // The other one only fell.
    assert_eq!(position(&sim, ids[0]).x, 0.0);
}

#[test]
fn a_frozen_sphere_stays_put_and_carries_a_resting_one_at_the_hertz_overlap() {
    let (mut sim, m) = scene(Vec3::new(0.0, 0.0, -9.81));
    let base = Vec3::new(0.0, 0.0, 0.1);
    let ids = sim
        .add_particles(
            &[particle(base, R, Vec3::zeros(), Vec3::zeros()), particle(base + Vec3::new(0.0, 0.0, 2.0 * R + 1e-4), R, Vec3::zeros(), Vec3::zeros())],
            m,
        )
        .unwrap();
    sim.set_frozen(&[ids[0]], true).unwrap();
    sim.step_n(30_000).unwrap();
    // Held exactly, at rest, while the other sits on it.
    let k = sim.indices_of(&[ids[0]]).unwrap()[0];
    assert_eq!(sim.particles().state.position[k], base);
    assert_eq!(sim.particles().state.velocity[k], Vec3::zeros());
    let top = position(&sim, ids[1]);
    let e = EffectiveModuli::of(&material(), &material()).unwrap().youngs;
    let weight = sphere_mass(2500.0, R) * 9.81;
    let hertz = (3.0 * weight / (4.0 * e * (0.5 * R).sqrt())).powf(2.0 / 3.0);
    assert_rel("overlap on the frozen sphere", 2.0 * R - (top - base).norm(), hertz, 2e-3);
    // Freed, it falls.
    sim.set_frozen(&[ids[0]], false).unwrap();
    sim.step_n(100).unwrap();
    assert!(position(&sim, ids[0]).z < base.z);
}

#[test]
fn external_force_and_torque_give_the_closed_form_motion_and_their_work_is_booked() {
    let (mut sim, m) = scene(Vec3::zeros());
    let ids = sim.add_particles(&[particle(Vec3::zeros(), R, Vec3::zeros(), Vec3::zeros())], m).unwrap();
    let (f, t) = (Vec3::new(0.0, 2e-3, 0.0), Vec3::new(1e-6, 0.0, 0.0));
    sim.set_external(&ids, &[f], &[t]).unwrap();
    sim.set_energy_tracking(true);
    let start = sim.energy().unwrap();
    sim.step_n(5_000).unwrap();
    let time = sim.time();
    let p = sim.particles();
    let (mass, inertia) = (p.mass[0], p.inertia[0]);
    assert_rel("y = F t²/2m", p.state.position[0].y, 0.5 * f.y / mass * time * time, 1e-9);
    assert_rel("ω = T t/I", p.state.angular_velocity[0].x, t.x / inertia * time, 1e-9);
    let end = sim.energy().unwrap();
    assert_rel("kinetic energy = work of the external force and torque", end.kinetic_translational + end.kinetic_rotational, end.ledger.external_work, 1e-9);
    assert!((end.total() - start.total()).abs() < 1e-9 * end.ledger.external_work);
    // Zeros take it off again.
    sim.set_external(&ids, &[Vec3::zeros()], &[Vec3::zeros()]).unwrap();
    let v = sim.particles().state.velocity[0];
    sim.step_n(100).unwrap();
    assert_eq!(sim.particles().state.velocity[0], v);
}

/// A settled bed of 300 spheres in a box.
fn bed() -> (Simulation, Vec<ParticleId>) {
    let (mut sim, m) = scene(Vec3::new(0.0, 0.0, -9.81));
    open_box(&mut sim, 0.05, m);
    let mut rnd = stream(3);
    let ps: Vec<_> = (0..300)
        .map(|k| {
            let (ix, iy, iz) = (k % 8, (k / 8) % 8, k / 64);
            particle(
                Vec3::new(-0.042 + 0.012 * ix as f64, -0.042 + 0.012 * iy as f64, 0.006 + 0.012 * iz as f64) + Vec3::new(rnd(), rnd(), rnd()) * 1e-3,
                R,
                Vec3::zeros(),
                Vec3::zeros(),
            )
        })
        .collect();
    let ids = sim.add_particles(&ps, m).unwrap();
    sim.step_n(8_000).unwrap();
    (sim, ids)
}

#[test]
fn removal_keeps_the_others_ids_and_histories_and_accounts_for_the_mass() {
    let (mut sim, ids) = bed();
    let mass0: f64 = sim.particles().mass.iter().sum();
    let gone: Vec<ParticleId> = ids.iter().copied().filter(|i| i.0 % 3 == 0).collect();
    let gone_set: std::collections::HashSet<u64> = gone.iter().map(|i| i.0).collect();
    // The springs of the contacts between kept particles, by their ids.
    let springs = |sim: &Simulation| {
        let mut out: Vec<((u64, u64), Vec3)> = sim
            .contacts()
            .iter()
            .filter_map(|c| match c.j {
                Partner::Particle(j) => Some(((c.i.0, j.0), c.history.tangential.spring)),
                Partner::Wall(..) => None,
            })
            .collect();
        out.sort_by_key(|(k, _)| *k);
        out
    };
    let before: Vec<_> = springs(&sim).into_iter().filter(|((i, j), _)| !gone_set.contains(i) && !gone_set.contains(j)).collect();
    assert!(before.len() > 50, "a bed with contacts: {}", before.len());
    let removed = sim.remove_particles(&gone).unwrap();
    assert_eq!(removed.count, gone.len());
    let mass1: f64 = sim.particles().mass.iter().sum();
    assert_rel("present + removed = initial mass", mass1 + removed.mass, mass0, 1e-12);
    assert_eq!(sim.removed(), (gone.len() as u64, removed.mass));
    assert_eq!(sim.particles().len(), ids.len() - gone.len());
    // The others keep their ids (in their order) and their contacts' histories: a spring one
    // step later is within 30 % of what it was (the bed shifts where a third of it went), where
    // a lost history would restart from v_t Δt, orders of magnitude shorter.
    let kept: Vec<u64> = ids.iter().map(|i| i.0).filter(|i| !gone_set.contains(i)).collect();
    let mut now: Vec<u64> = sim.particles().id.iter().map(|i| i.0).collect();
    now.sort_unstable();
    assert_eq!(now, kept);
    sim.step_n(1).unwrap();
    let after = springs(&sim);
    let carried = before.iter().filter(|(k, s)| after.iter().any(|(k2, s2)| k2 == k && (*s2 - *s).norm() <= 0.3 * s.norm())).count();
    println!("{carried} of {} contacts kept their springs across the removal and a step", before.len());
    assert!(carried as f64 >= 0.9 * before.len() as f64, "{carried} of {}", before.len());
    assert!(sim.contacts().iter().all(|c| !gone_set.contains(&c.i.0)));
    // Ids are never reused.
    let new = sim.add_particles(&[particle(Vec3::new(0.0, 0.0, 0.2), R, Vec3::zeros(), Vec3::zeros())], sim.particles().material[0]).unwrap();
    assert!(new[0].0 >= ids.len() as u64);
    sim.step_n(200).unwrap();
}

#[test]
fn bad_edits_are_refused_and_change_nothing() {
    let (mut sim, ids) = bed();
    let x0 = sim.particles().state.position.clone();
    let err = sim.set_velocities(&[ParticleId(9999)], &[Vec3::zeros()]).unwrap_err().to_string();
    assert!(err.contains("ids") && err.contains("9999"), "{err}");
    let err = sim.set_velocities(&[ids[0], ids[0]], &[Vec3::zeros(); 2]).unwrap_err().to_string();
    assert!(err.contains("twice"), "{err}");
    let err = sim.set_velocities(&[ids[0]], &[Vec3::new(f64::NAN, 0.0, 0.0)]).unwrap_err().to_string();
    assert!(err.contains("velocities") && err.contains("finite"), "{err}");
    // Onto another particle, or through a wall.
    let other = position(&sim, ids[1]);
    let err = sim.set_positions(&[ids[0]], &[other + Vec3::new(0.001, 0.0, 0.0)], 0.05).unwrap_err().to_string();
    assert!(err.contains("positions") && err.contains("overlap"), "{err}");
    let err = sim.set_positions(&[ids[0]], &[Vec3::new(0.0, 0.0, 0.001)], 0.05).unwrap_err().to_string();
    assert!(err.contains("wall"), "{err}");
    sim.set_frozen(&[ids[2]], true).unwrap();
    let err = sim.set_velocities(&[ids[2]], &[Vec3::new(1.0, 0.0, 0.0)]).unwrap_err().to_string();
    assert!(err.contains("frozen"), "{err}");
    assert_eq!(sim.particles().state.position, x0);
    let err = sim.remove_particles(&[ids[3], ParticleId(12345)]).unwrap_err().to_string();
    assert!(err.contains("12345"), "{err}");
    assert_eq!(sim.particles().len(), ids.len());
    // A free spot is fine, and the run goes on.
    sim.set_positions(&[ids[0]], &[Vec3::new(0.0, 0.0, 0.3)], 0.05).unwrap();
    sim.step_n(10).unwrap();
}

#[test]
fn frozen_flags_and_external_forces_survive_a_checkpoint() {
    let (mut sim, ids) = bed();
    sim.set_frozen(&ids[..20], true).unwrap();
    sim.set_external(&ids[20..30], &[Vec3::new(0.0, 0.0, 5e-3); 10], &[Vec3::new(1e-6, 0.0, 0.0); 10]).unwrap();
    sim.step_n(50).unwrap();
    let bytes = sim.to_checkpoint_bytes().unwrap();
    let mut resumed = Simulation::from_checkpoint_bytes(&bytes, Path::new("<memory>")).unwrap();
    sim.step_n(300).unwrap();
    resumed.step_n(300).unwrap();
    assert_eq!(resumed.particles().state.position, sim.particles().state.position);
    assert_eq!(resumed.particles().frozen, sim.particles().frozen);
    // (The frozen ones stayed at their place of the freeze.)
    assert!(ids[..20].iter().all(|&i| sim.particles().state.velocity[sim.indices_of(&[i]).unwrap()[0]] == Vec3::zeros()));
}

#[test]
fn a_sink_takes_what_enters_it_and_logs_the_mass_it_took() {
    use dem_core::Region;
    // A column of spheres falls through a sink 5 cm down, checked every 20 steps: each is
    // taken within 20 steps of crossing, the log's mass and the particles left add up to the
    // start, and the log survives a checkpoint.
    let (mut sim, m) = scene(Vec3::new(0.0, 0.0, -9.81));
    let ps: Vec<_> = (0..40).map(|k| particle(Vec3::new(0.0, 0.0, 0.02 * k as f64), R, Vec3::zeros(), Vec3::zeros())).collect();
    sim.add_particles(&ps, m).unwrap();
    let mass0: f64 = sim.particles().mass.iter().sum();
    let sink = sim.add_sink(Region::Beyond { point: Vec3::new(0.0, 0.0, -0.05), normal: Vec3::new(0.0, 0.0, -2.0) }, 20).unwrap();
    assert!(sim.add_sink(Region::Box { lo: Vec3::zeros(), hi: Vec3::new(1.0, -1.0, 1.0) }, 1).unwrap_err().to_string().contains("hi"));
    assert!(sim.add_sink(Region::Beyond { point: Vec3::zeros(), normal: Vec3::zeros() }, 1).unwrap_err().to_string().contains("normal"));
    sim.step_n(30_000).unwrap();
    let log = sim.sink_log(sink).unwrap().to_vec();
    assert!(log.len() >= 2 && sim.particles().len() < 40, "{} removals, {} left", log.len(), sim.particles().len());
    let taken: f64 = log.iter().map(|e| e.mass).sum();
    let left: f64 = sim.particles().mass.iter().sum();
    assert_rel("present + taken = initial", left + taken, mass0, 1e-12);
    // The lowest sphere crosses z = −0.05 at t = √(2·0.05/g); it is taken at the next check.
    let first = log.first().expect("something was taken").time;
    let cross = (2.0 * 0.05 / 9.81f64).sqrt();
    assert!(first >= cross && first <= cross + 20.0 * 1e-5 + 1e-12, "first removal at {first} s, crossing at {cross} s");
    assert!(sim.particles().state.position.iter().all(|x| x.z >= -0.05 - 20.0 * 1e-5 * 2.0));
    let bytes = sim.to_checkpoint_bytes().unwrap();
    let resumed = Simulation::from_checkpoint_bytes(&bytes, Path::new("<memory>")).unwrap();
    assert_eq!(resumed.sink_log(sink).unwrap(), &log[..]);
}

#[test]
fn a_source_feeding_a_sink_conserves_particles_and_mass() {
    use dem_core::{Rate, Region, SizeDistribution};
    // A source inserts spheres of two sizes into a box at 2 000 per second; they fall into a
    // sink 10 cm below. Inserted = present + removed, in count and in mass; nothing is placed
    // overlapping; the rate is met while the box has room, and throttled when it has none.
    let (mut sim, m) = scene(Vec3::new(0.0, 0.0, -9.81));
    let sizes = SizeDistribution { radius: vec![0.004, 0.006], weight: vec![3.0, 1.0] };
    let region = Region::Box { lo: Vec3::new(-0.05, -0.05, 0.0), hi: Vec3::new(0.05, 0.05, 0.05) };
    let src = sim.add_source(region, sizes.clone(), m, Rate::Count(2000.0), Vec3::new(0.0, 0.0, -0.5), 100, (0.0, f64::INFINITY), 7).unwrap();
    let sink = sim.add_sink(Region::Beyond { point: Vec3::new(0.0, 0.0, -0.1), normal: Vec3::new(0.0, 0.0, -1.0) }, 50).unwrap();
    sim.step_n(100).unwrap();
    assert_eq!(sim.particles().len(), 2, "2 000/s for 1 ms");
    for _ in 0..50 {
        let before = sim.particles().len();
        sim.step_n(100).unwrap();
        // Just inserted (appended after the others): none overlaps another sphere. (Older ones
        // may touch: those inserted earlier fall faster and catch up.)
        let x = &sim.particles().state.position;
        let r = &sim.particles().radius;
        for a in before..x.len() {
            for b in 0..x.len() {
                assert!(a == b || (x[a] - x[b]).norm() >= r[a] + r[b], "new sphere {a} overlaps {b}");
            }
        }
    }
    sim.step_n(30_000).unwrap();
    let (count, mass) = sim.source(src).unwrap().inserted;
    let log = sim.sink_log(sink).unwrap();
    let removed: (u64, f64) = log.iter().fold((0, 0.0), |(c, m), e| (c + e.count, m + e.mass));
    let present: f64 = sim.particles().mass.iter().sum();
    println!("inserted {count} ({mass:.4} kg), present {}, removed {}", sim.particles().len(), removed.0);
    assert_eq!(count, sim.particles().len() as u64 + removed.0);
    assert_rel("inserted mass = present + removed", present + removed.1, mass, 1e-12);
    assert!(removed.0 > 300, "the sink took {}", removed.0);
    // 2 000/s for 0.351 s: the box (10 × 10 × 5 cm) holds them, so the count is met.
    assert_eq!(count, (2000.0 * sim.time()).floor() as u64);
    // A mass rate: within one sphere of q t; and a full region throttles.
    let (mut sim2, m2) = scene(Vec3::zeros());
    let small = Region::Box { lo: Vec3::zeros(), hi: Vec3::new(0.03, 0.03, 0.03) };
    let s2 = sim2.add_source(small, sizes, m2, Rate::Mass(10.0), Vec3::zeros(), 10, (0.0, 0.01), 1).unwrap();
    sim2.step_n(1_000).unwrap();
    let (n2, m2_in) = sim2.source(s2).unwrap().inserted;
    println!("a 3 cm box asked for 0.1 kg: it took {n2} spheres, {m2_in:.4} kg");
    assert!(m2_in < 0.1 && n2 > 10, "throttled by room: {n2} spheres");
    assert!(sim2
        .add_source(
            Region::Beyond { point: Vec3::zeros(), normal: Vec3::z() },
            SizeDistribution { radius: vec![0.004], weight: vec![1.0] },
            m2,
            Rate::Count(1.0),
            Vec3::zeros(),
            1,
            (0.0, 1.0),
            0
        )
        .is_err());
}
