//! A run continued from a checkpoint gives the same bits as one that never stopped: particles,
//! contact histories, wall poses and loads, and the energy ledger, in a scene with a moving box,
//! a rotating mesh, a plane and a rolling model with history (C-modified).

use crate::common::*;
use dem_core::contact::rolling::ParamValue;
use dem_core::{AabbBox, DemError, InteractionParams, Material, Motion, NormalModel, Plane, RollingSpec, Rotate, Simulation, Translate, Vec3};

fn scene() -> Simulation {
    scene_of(300)
}

/// The scene with `n` spheres.
pub(crate) fn scene_of(n: usize) -> Simulation {
    let mut sim = Simulation::new(2e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    let m = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    let w = sim.add_material(Material::new(7800.0, 2e11, 0.3).unwrap());
    let rolling = RollingSpec::build("C-modified", &[("mu_r".into(), ParamValue::Number(0.1))]).unwrap();
    let law = InteractionParams::new(0.5, 0.5, NormalModel::Hertz, false, rolling).unwrap();
    for b in [m, w] {
        sim.set_interaction(m, b, law).unwrap();
    }
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), w).unwrap();
    let slide = Motion { translations: vec![Translate::new(Vec3::new(0.05, 0.0, 0.0), 0.01, f64::INFINITY).unwrap()], rotations: vec![] };
    sim.add_box(AabbBox::new(Vec3::new(-0.06, -0.06, -0.01), Vec3::new(0.08, 0.06, 0.2), true).unwrap(), w, slide).unwrap();
    // A paddle: two triangles turning about z.
    let v = [Vec3::new(-0.03, 0.0, 0.0), Vec3::new(0.03, 0.0, 0.0), Vec3::new(0.03, 0.0, 0.03), Vec3::new(-0.03, 0.0, 0.03)];
    let spin = Motion { translations: vec![], rotations: vec![Rotate::new(Vec3::zeros(), Vec3::z(), 2.0, 0.0, f64::INFINITY).unwrap()] };
    sim.add_mesh(&v, &[[0, 1, 2], [0, 2, 3]], w, spin, "paddle").unwrap();
    let mut rnd = stream(3);
    let ps: Vec<_> = (0..n)
        .map(|k| {
            let (ix, iy, iz) = (k % 6, (k / 6) % 6, k / 36);
            let x = Vec3::new(-0.05 + 0.018 * ix as f64, -0.05 + 0.018 * iy as f64, 0.04 + 0.018 * iz as f64) + Vec3::new(rnd(), rnd(), rnd()) * 0.002;
            particle(x, 0.004 + 0.003 * rnd(), Vec3::zeros(), Vec3::zeros())
        })
        .collect();
    sim.add_particles(&ps, m).unwrap();
    sim.set_energy_tracking(true);
    sim
}

/// Everything that must match, as bits.
fn fingerprint(sim: &mut Simulation) -> Vec<u64> {
    let mut out = vec![sim.time().to_bits(), sim.steps()];
    let s = &sim.particles().state;
    for v in s.position.iter().chain(&s.velocity).chain(&s.angular_velocity).chain(&s.force).chain(&s.torque) {
        out.extend(v.iter().map(|c| c.to_bits()));
    }
    for c in sim.contacts() {
        out.push(c.i.0);
        let h = c.history;
        out.extend(h.tangential.spring.iter().map(|c| c.to_bits()));
        out.extend(format!("{:?}", h.rolling).bytes().map(u64::from));
    }
    for w in sim.walls() {
        out.extend(w.pose.translation.vector.iter().chain(w.pose.rotation.coords.iter()).chain(w.force.iter()).map(|c| c.to_bits()));
    }
    let e = sim.energy().unwrap();
    out.extend([e.total(), e.dissipated(), e.ledger.wall_work, e.ledger.elastic_rolling].map(f64::to_bits));
    out
}

#[test]
fn restart_is_bit_identical() {
    // With every particle's share of the skin half of it, and with shares that follow speed
    // (saved with the list, so the resumed run rebuilds when the straight one does).
    for skin_steps in [None, Some(20)] {
        let dir = std::env::temp_dir().join(format!("demcal-ck-{}-{skin_steps:?}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("state.demcal");
        let mut straight = scene();
        straight.set_skin_steps(skin_steps).unwrap();
        straight.step_n(8_000).unwrap();
        straight.save(&path).unwrap();
        let builds_before = straight.neighbor_builds();
        straight.step_n(4_000).unwrap();
        assert!(straight.neighbor_builds() > builds_before, "the list is rebuilt after the checkpoint, so carrying it over is tested");
        assert!(straight.n_contacts() > 150, "a dense scene: {} contacts", straight.n_contacts());
        let mut resumed = Simulation::load(&path).unwrap();
        assert_eq!(resumed.skin_steps(), skin_steps);
        resumed.set_threads(Some(1)).unwrap();
        resumed.step_n(4_000).unwrap();
        assert_eq!(resumed.neighbor_builds(), straight.neighbor_builds(), "{skin_steps:?}");
        assert_eq!(fingerprint(&mut straight), fingerprint(&mut resumed), "{skin_steps:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn bad_checkpoints_are_refused_by_name() {
    let dir = std::env::temp_dir().join(format!("demcal-ck-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let junk = dir.join("junk.bin");
    std::fs::write(&junk, b"hello world, not a checkpoint").unwrap();
    let e = Simulation::load(&junk).unwrap_err();
    assert!(matches!(&e, DemError::Checkpoint { reason, .. } if reason.contains("not a demcal checkpoint")), "{e}");
    let mut sim = scene();
    sim.step_n(10).unwrap();
    let bytes = sim.to_checkpoint_bytes().unwrap();
    let cut = dir.join("cut.demcal");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = Simulation::load(&cut).unwrap_err();
    assert!(e.to_string().contains("cut.demcal") && e.to_string().contains("truncated"), "{e}");
    let missing = Simulation::load(&dir.join("missing.demcal")).unwrap_err();
    assert!(missing.to_string().contains("missing.demcal"), "{missing}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A small scene with every kind of state a checkpoint holds (walls of each kind, a moving one,
/// C-modified histories, pair and wall contacts, the ledger), stepped until it has contacts.
pub(crate) fn small_checkpoint() -> (Simulation, Vec<u8>) {
    let mut sim = scene_of(48);
    sim.step_n(9_000).unwrap();
    assert!(sim.n_contacts() > 10, "{} contacts", sim.n_contacts());
    let bytes = sim.to_checkpoint_bytes().unwrap();
    (sim, bytes)
}

/// The header's length and checksum rewritten for a changed payload (a forged file: what the
/// checksum cannot catch, the validation on load must).
pub(crate) fn reseal(bytes: &mut [u8]) {
    let crc = crc32c::crc32c(&bytes[24..]);
    bytes[20..24].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn every_flipped_byte_of_a_checkpoint_is_refused() {
    let (_, bytes) = small_checkpoint();
    let what = std::path::Path::new("flipped.demcal");
    let mut refused = 0;
    for k in 0..bytes.len() {
        for flip in [0x01u8, 0xff] {
            let mut b = bytes.clone();
            b[k] ^= flip;
            match Simulation::from_checkpoint_bytes(&b, what) {
                Err(DemError::Checkpoint { path, .. }) if path == "flipped.demcal" => refused += 1,
                Err(e) => panic!("byte {k} ^ {flip:#x}: {e} (not a checkpoint error)"),
                Ok(_) => panic!("byte {k} ^ {flip:#x} of {} loaded", bytes.len()),
            }
        }
    }
    assert_eq!(refused, 2 * bytes.len());
    let mut cut = bytes.clone();
    cut.truncate(bytes.len() - 1);
    assert!(Simulation::from_checkpoint_bytes(&cut, what).unwrap_err().to_string().contains("truncated"));
}

/// A forged checkpoint (any byte changed, the checksum made to match) is refused, or loads into
/// a state that steps without a panic: refused cleanly, or stepped to an end or to a
/// `DemError`. Every byte of the state is tried, three values each.
#[test]
fn a_forged_checkpoint_is_refused_or_runs_without_a_panic() {
    let (_, bytes) = small_checkpoint();
    let what = std::path::Path::new("forged.demcal");
    let (mut refused, mut ran, mut stopped) = (0usize, 0usize, 0usize);
    let mut panics = Vec::new();
    for k in 24..bytes.len() {
        for value in [bytes[k] ^ 0x01, bytes[k] ^ 0x80, 0xff] {
            if value == bytes[k] {
                continue;
            }
            let mut b = bytes.clone();
            b[k] = value;
            reseal(&mut b);
            let outcome = std::panic::catch_unwind(|| match Simulation::from_checkpoint_bytes(&b, what) {
                Err(DemError::Checkpoint { .. }) => 0,
                Err(e) => panic!("not a checkpoint error: {e}"),
                Ok(mut sim) => {
                    sim.set_threads(Some(1)).unwrap();
                    match sim.step_n(20) {
                        Ok(()) => 1,
                        Err(_) => 2,
                    }
                }
            });
            match outcome {
                Ok(0) => refused += 1,
                Ok(1) => ran += 1,
                Ok(_) => stopped += 1,
                Err(_) => panics.push(k),
            }
        }
    }
    eprintln!("forged checkpoints of {} bytes: {refused} refused, {ran} ran, {stopped} stopped with an error, {} panicked", bytes.len(), panics.len());
    assert!(panics.is_empty(), "{} forged states panicked, at bytes {:?}", panics.len(), &panics[..panics.len().min(20)]);
}
