//! Periodic boundaries (issue 28, item 1).
//!
//! - A sphere rolling on a floor across a periodic boundary has, step for step, the same bits of
//!   velocity, spin and floor contact history (tangential and rolling springs) as the same motion
//!   in a domain twice as long; its wrapped position plus its image count times the period is
//!   the reference position within 10⁻¹² m.
//! - Two spheres that collide across the boundary come apart as the same collision in the middle
//!   of an open domain (velocities within 10⁻¹² relative; the pair's history, read mid-contact,
//!   within 10⁻⁹: the branch vector taken across the boundary differs in the last bits).
//! - A bed settled in a box periodic in x and y has the contacts of the same bed with its images
//!   placed explicitly around it (3 × 3 copies, no periodic axis): coordination number and mean
//!   overlap of the middle copy within 10⁻⁹ (the issue asks 2 %).
//! - The periodic bed gives the same bits on 1, 2 and 3 threads, and a restart from a
//!   checkpoint taken mid-run is bit-identical.
//! - Bad spans are refused by name.

use crate::common::*;
use dem_core::contact::rolling::{ParamValue, RollingSpec};
use dem_core::{InteractionParams, Material, Partner, Plane, Simulation, Vec3};

fn law(rolling: RollingSpec) -> InteractionParams {
    InteractionParams { rolling, ..Law::hertz(0.5, 0.3).params() }
}

fn epsd() -> RollingSpec {
    RollingSpec::build("C", &[("mu_r".into(), ParamValue::Number(0.05))]).unwrap()
}

/// A sphere launched along x without spin onto the floor z = 0 (it slides, then rolls), x
/// periodic over [0, 0.05) when `periodic`.
fn roller(periodic: bool) -> Simulation {
    let (r, rho, g) = (0.01, 2500.0, 9.81);
    let mut sim = Simulation::new(1e-5, Vec3::new(0.0, 0.0, -g)).unwrap();
    let m = sim.add_material(Material::new(rho, 1e7, 0.25).unwrap());
    sim.set_interaction(m, m, law(epsd())).unwrap();
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), m).unwrap();
    if periodic {
        sim.set_periodic(0, Some((0.0, 0.05))).unwrap();
    }
    let e_star = 1e7 / (2.0 * (1.0 - 0.0625));
    let delta = (sphere_mass(rho, r) * g / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    sim.add_particles(&[particle(Vec3::new(0.03, 0.0, r - delta), r, Vec3::new(1.0, 0.0, 0.0), Vec3::zeros())], m).unwrap();
    sim
}

#[test]
fn a_sphere_rolling_across_the_boundary_keeps_its_history_bit_for_bit() {
    let (mut wrapped, mut open) = (roller(true), roller(false));
    let bits = |v: &Vec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    let mut crossings = 0;
    let mut last_image = 0;
    for step in 0..30_000 {
        wrapped.step().unwrap();
        open.step().unwrap();
        let (a, b) = (wrapped.particles(), open.particles());
        assert_eq!(bits(&a.state.velocity[0]), bits(&b.state.velocity[0]), "velocity at step {step}");
        assert_eq!(bits(&a.state.angular_velocity[0]), bits(&b.state.angular_velocity[0]), "spin at step {step}");
        let (ca, cb) = (wrapped.contacts(), open.contacts());
        assert_eq!(ca.len(), 1, "the floor contact at step {step}");
        assert_eq!(ca[0].history, cb[0].history, "floor contact history at step {step}");
        let image = a.image.as_ref().unwrap()[0][0];
        let x = a.state.position[0].x + 0.05 * image as f64;
        assert!((x - b.state.position[0].x).abs() < 1e-12, "step {step}: unwrapped {x} vs {}", b.state.position[0].x);
        assert!((0.0..0.05).contains(&a.state.position[0].x), "step {step}: x = {} outside the span", a.state.position[0].x);
        crossings += (image != last_image) as u32;
        last_image = image;
    }
    let s = &open.particles().state;
    let slip = s.velocity[0].x - s.angular_velocity[0].y * 0.01;
    println!("{crossings} crossings; slip at the end {slip:.2e} m/s, rolling at {:.4} m/s", s.velocity[0].x);
    // It crossed while sliding (the first 0.02 s) and while rolling.
    assert!(crossings >= 4, "only {crossings} crossings");
    assert!(slip.abs() < 1e-3, "never rolled: slip {slip}");
    assert_eq!(wrapped.unwrapped_positions()[0].x, wrapped.particles().state.position[0].x + 0.05 * last_image as f64);
}

/// Two spheres meeting off-centre (no gravity): in a box periodic in x over [0, 0.1) across
/// the boundary, or in the open at the same unwrapped places.
fn collision(periodic: bool) -> Simulation {
    let r = 0.01;
    let mut sim = Simulation::new(1e-6, Vec3::zeros()).unwrap();
    let m = sim.add_material(Material::new(2500.0, 1e7, 0.25).unwrap());
    sim.set_interaction(m, m, law(epsd())).unwrap();
    let (xa, xb) = (0.095, 0.02);
    // The open scene's b sits where the periodic one's image is (the same sum, so the same bits).
    let xb = if periodic { xb } else { xb + 0.1 };
    let ps = [
        particle(Vec3::new(xa, 0.0, 0.0), r, Vec3::new(1.0, 0.0, 0.0), Vec3::zeros()),
        particle(Vec3::new(xb, 0.008, 0.0), r, Vec3::new(-1.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 20.0)),
    ];
    if periodic {
        sim.set_periodic(0, Some((0.0, 0.1))).unwrap();
    }
    sim.add_particles(&ps, m).unwrap();
    sim
}

#[test]
fn a_collision_across_the_boundary_matches_the_same_collision_in_the_open() {
    let (mut wrapped, mut open) = (collision(true), collision(false));
    let (mut seen, mut worst) = (0, 0.0f64);
    for _ in 0..40_000 {
        wrapped.step().unwrap();
        open.step().unwrap();
        let (ca, cb) = (wrapped.contacts(), open.contacts());
        assert_eq!(ca.len(), cb.len(), "contacts at t = {}", wrapped.time());
        if let (Some(a), Some(b)) = (ca.first(), cb.first()) {
            assert!(matches!(a.j, Partner::Particle(_)));
            seen += 1;
            let (ta, tb) = (a.history.tangential.spring, b.history.tangential.spring);
            // (Within 10⁻⁹ relative, or 10⁻¹⁵ m while the contact is new: the positions differ
            // in their last bits, ~10⁻¹⁷ m, which a spring of nanometres feels.)
            assert!((ta - tb).norm() <= (1e-9 * tb.norm()).max(1e-15), "tangential spring {ta:?} vs {tb:?}");
            assert!((a.overlap - b.overlap).abs() <= (1e-9 * b.overlap.abs()).max(1e-15), "overlap {} vs {}", a.overlap, b.overlap);
            worst = worst.max((ta - tb).norm() / tb.norm().max(1e-300));
        }
    }
    println!("in contact for {seen} steps; tangential springs apart by at most {worst:.1e} of their length");
    assert!(seen > 100, "the spheres met for {seen} steps only");
    let (a, b) = (&wrapped.particles().state, &open.particles().state);
    for k in 0..2 {
        for (u, v, what) in [(a.velocity[k], b.velocity[k], "velocity"), (a.angular_velocity[k], b.angular_velocity[k], "spin")] {
            assert!((u - v).norm() <= 1e-12 * v.norm(), "{what} of {k}: {u:?} vs {v:?}");
        }
    }
    let moved = (b.velocity[0] - Vec3::new(1.0, 0.0, 0.0)).norm();
    assert!(moved > 0.1, "the collision changed nothing: {moved}");
}

/// A bed of 500 spheres (radii 2–2.7 mm) settled on the floor of a 4 cm × 4 cm box periodic in
/// x and y, on `threads` threads; checkpointed at half time when `checkpoint` is given, to
/// check the restart.
fn periodic_bed(threads: usize, checkpoint: Option<&std::path::Path>) -> Simulation {
    let l = 0.04;
    let mut sim = Simulation::new(2e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    sim.set_threads(Some(threads)).unwrap();
    let m = sim.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    sim.set_interaction(m, m, law(epsd())).unwrap();
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), m).unwrap();
    sim.set_periodic(0, Some((0.0, l))).unwrap();
    sim.set_periodic(1, Some((0.0, l))).unwrap();
    let mut rnd = stream(11);
    let ps: Vec<_> = (0..500)
        .map(|k| {
            let (ix, iy, iz) = (k % 7, (k / 7) % 7, k / 49);
            let x = Vec3::new(0.003 + 0.0057 * ix as f64, 0.003 + 0.0057 * iy as f64, 0.004 + 0.0065 * iz as f64)
                + Vec3::new(rnd() - 0.5, rnd() - 0.5, 0.0) * 0.0002;
            // Sideways speeds carry spheres across the boundaries while they fall.
            particle(x, 0.002 + 0.0007 * rnd(), Vec3::new(rnd() - 0.5, rnd() - 0.5, 0.0) * 0.6, Vec3::zeros())
        })
        .collect();
    sim.add_particles(&ps, m).unwrap();
    sim.step_n(6_000).unwrap();
    if let Some(path) = checkpoint {
        sim.save(path).unwrap();
    }
    sim.step_n(6_000).unwrap();
    sim
}

fn state_bits(sim: &Simulation) -> Vec<u64> {
    let s = &sim.particles().state;
    s.position.iter().chain(&s.velocity).chain(&s.angular_velocity).flat_map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]).collect()
}

/// Contacts per particle and mean overlap of particle pairs whose lower member `counts`
/// (every pair's overlap once per member that counts, as the coordination number counts it).
fn coordination(sim: &Simulation, counts: impl Fn(u64) -> bool, n: usize) -> (f64, f64) {
    let (mut z, mut sum) = (0usize, 0.0);
    for c in sim.contacts() {
        let Partner::Particle(j) = c.j else { continue };
        for id in [c.i.0, j.0] {
            if counts(id) {
                z += 1;
                sum += c.overlap;
            }
        }
    }
    (z as f64 / n as f64, sum / z as f64)
}

#[test]
fn a_periodic_bed_has_the_contacts_of_its_explicit_images() {
    let bed = periodic_bed(2, None);
    let p = bed.particles();
    let n = p.len();
    let images = p.image.as_ref().unwrap();
    let crossed = images.iter().filter(|i| i[0] != 0 || i[1] != 0).count();
    assert!(crossed > 20, "only {crossed} particles crossed a boundary");
    let (z_periodic, overlap_periodic) = coordination(&bed, |_| true, n);
    // Pairs across the boundaries.
    let s = &p.state;
    let across = bed
        .contacts()
        .iter()
        .filter_map(|c| match c.j {
            Partner::Particle(j) => {
                let (a, b) = (p.id.iter().position(|&x| x == c.i).unwrap(), p.id.iter().position(|&x| x == j).unwrap());
                Some((s.position[a] - s.position[b]).norm() > p.radius[a] + p.radius[b])
            }
            _ => None,
        })
        .filter(|&x| x)
        .count();
    // The same bed and its 8 neighbouring copies, nothing periodic; the middle copy's ids are
    // the first n (it is added first).
    let l = 0.04;
    let mut tiled = Simulation::new(2e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    let m = tiled.add_material(Material::new(2500.0, 5e6, 0.25).unwrap());
    tiled.set_interaction(m, m, law(epsd())).unwrap();
    tiled.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), m).unwrap();
    for (dx, dy) in [(0, 0), (-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)] {
        let shift = Vec3::new(dx as f64 * l, dy as f64 * l, 0.0);
        let ps: Vec<_> = (0..n).map(|k| particle(s.position[k] + shift, p.radius[k], s.velocity[k], s.angular_velocity[k])).collect();
        tiled.add_particles_with_overlap(&ps, m, f64::INFINITY).unwrap();
    }
    // The explicit images' contacts at this state (an evaluation without a step: the energy
    // ledger's first reading evaluates the forces), next to the periodic bed's last evaluation,
    // which was at these positions too (wrapping moves none relative to its neighbours).
    tiled.set_energy_tracking(true);
    tiled.energy().unwrap();
    let (z_t, overlap_t) = coordination(&tiled, |id| id < n as u64, n);
    println!("periodic bed: Z = {z_periodic:.6}, mean overlap {overlap_periodic:.6e} m, {across} contacts across a boundary, {crossed} particles crossed one");
    println!("explicit images: Z = {z_t:.6}, mean overlap {overlap_t:.6e} m");
    let (z_p, overlap_p) = (z_periodic, overlap_periodic);
    assert!(across > 20, "only {across} contacts across a boundary");
    assert!(z_periodic > 3.0, "not a bed: Z = {z_periodic}");
    assert!((z_p - z_t).abs() <= 1e-9 * z_t, "coordination {z_p} vs {z_t}");
    assert!((overlap_p - overlap_t).abs() <= 1e-9 * overlap_t, "mean overlap {overlap_p} vs {overlap_t}");
}

#[test]
fn a_periodic_bed_gives_the_same_bits_on_any_thread_count_and_after_a_restart() {
    let dir = std::env::temp_dir().join(format!("demcal_periodic_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("half.ck");
    let one = state_bits(&periodic_bed(1, Some(&path)));
    let two = state_bits(&periodic_bed(2, None));
    let three = state_bits(&periodic_bed(3, None));
    assert!(one == two, "1 and 2 threads differ");
    assert!(one == three, "1 and 3 threads differ");
    let mut restarted = Simulation::load(&path).unwrap();
    restarted.set_threads(Some(2)).unwrap();
    restarted.step_n(6_000).unwrap();
    assert!(state_bits(&restarted) == one, "the restart differs");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_periodic_spans_are_refused_by_name() {
    let mut sim = Simulation::new(1e-5, Vec3::zeros()).unwrap();
    let m = sim.add_material(Material::new(2500.0, 1e7, 0.25).unwrap());
    sim.set_interaction(m, m, law(RollingSpec::None)).unwrap();
    sim.add_particles(&[particle(Vec3::new(0.05, 0.0, 0.0), 0.01, Vec3::zeros(), Vec3::zeros())], m).unwrap();
    let msg = |e: dem_core::DemError| e.to_string();
    assert!(msg(sim.set_periodic(3, Some((0.0, 1.0))).unwrap_err()).starts_with("axis = 3"));
    assert!(msg(sim.set_periodic(0, Some((1.0, 0.0))).unwrap_err()).contains("needs finite lo < hi"));
    let outside = msg(sim.set_periodic(0, Some((0.0, 0.04))).unwrap_err());
    assert!(outside.contains("1 particles lie outside it (first: particle 0 at x = 0.05)"), "{outside}");
    assert!(!sim.periodic().active(), "a refused span changed the simulation");
    // Too short for the particles: refused at the step, which leaves the state as it was.
    sim.set_periodic(1, Some((-0.02, 0.02))).unwrap();
    let short = msg(sim.step().unwrap_err());
    assert!(short.starts_with("periodic = y in [-0.02, 0.02): the period 4.0000e-2 m must exceed twice the neighbour reach"), "{short}");
    // Two spheres that would overlap through the boundary.
    let mut two = Simulation::new(1e-5, Vec3::zeros()).unwrap();
    let m = two.add_material(Material::new(2500.0, 1e7, 0.25).unwrap());
    two.set_interaction(m, m, law(RollingSpec::None)).unwrap();
    let ps =
        [particle(Vec3::new(0.001, 0.0, 0.0), 0.01, Vec3::zeros(), Vec3::zeros()), particle(Vec3::new(0.095, 0.0, 0.0), 0.01, Vec3::zeros(), Vec3::zeros())];
    two.add_particles(&ps, m).unwrap();
    let through = msg(two.set_periodic(0, Some((0.0, 0.1))).unwrap_err());
    assert!(through.contains("particles 0 and 1 would overlap through the boundary"), "{through}");
}
