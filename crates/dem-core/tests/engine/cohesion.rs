//! Cohesion against its closed forms: the JKR pull-off force (3/2) π W R* and the separation
//! δ_c = (3/4)(π² W² R*/E*²)^{1/3} at which a contact breaks, at a wall and between two spheres
//! (through a rebuild of the neighbour list); the equilibrium overlap of a sphere resting on a
//! plane under gravity and adhesion (JKR and SJKR); the energy ledger closing with adhesion; a
//! checkpoint mid-stretch; and the refusals.

use crate::common::*;
use dem_core::contact::cohesion::{sjkr_area, CohesionInput, Jkr};
use dem_core::contact::Cohesion;
use dem_core::material::EffectiveModuli;
use dem_core::{InteractionParams, Material, Motion, NormalModel, Plane, RollingSpec, Simulation, Translate, Vec3, WallShape};
use std::path::Path;

const R: f64 = 0.005;

fn material(density: f64) -> Material {
    Material::new(density, 1e7, 0.25).unwrap()
}

fn law(restitution: f64, cohesion: Cohesion) -> InteractionParams {
    InteractionParams::new(restitution, 0.5, NormalModel::Hertz, false, RollingSpec::None).unwrap().with_cohesion(cohesion).unwrap()
}

fn youngs(m: &Material) -> f64 {
    EffectiveModuli::of(m, m).unwrap().youngs
}

/// The normal force on the particle and the overlap of the scene's one contact, if any.
fn one_contact(sim: &Simulation) -> Option<(f64, f64)> {
    let c = sim.contacts();
    assert!(c.len() <= 1, "one contact at most");
    c.first().map(|c| (c.forces.normal_force.dot(&c.normal), c.overlap))
}

/// Pulls the scene's one contact apart quasi-statically for `steps` steps; returns the least
/// normal force seen, the overlap of the last evaluation that had the contact, and the overlap
/// of the first that did not.
fn pull(sim: &mut Simulation, steps: usize, gap: impl Fn(&Simulation) -> f64) -> (f64, f64, f64) {
    let (mut fmin, mut last) = (f64::INFINITY, f64::NAN);
    for _ in 0..steps {
        sim.step().unwrap();
        match one_contact(sim) {
            Some((f, d)) => {
                fmin = fmin.min(f);
                last = d;
            }
            None if last.is_finite() => return (fmin, last, gap(sim)),
            None => panic!("the contact never formed"),
        }
    }
    panic!("the contact did not break in {steps} steps (last overlap {last:e})");
}

#[test]
fn jkr_pull_off_from_a_wall_matches_the_closed_forms() {
    // A sphere so heavy it stays put (it moves 1e-9 m over the pull) and a plane pulled away at
    // 1 mm/s: the force follows the static JKR curve (no damping, e = 1).
    let work = 0.5;
    let m = material(2.5e9);
    let mut sim = Simulation::new(1e-5, Vec3::zeros()).unwrap();
    let id = sim.add_material(m);
    sim.set_interaction(id, id, law(1.0, Cohesion::Jkr { work })).unwrap();
    let motion = Motion { translations: vec![Translate::new(Vec3::new(0.0, 0.0, -1e-3), 0.0, f64::INFINITY).unwrap()], rotations: vec![] };
    sim.add_wall(WallShape::Plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap()), id, motion).unwrap();
    sim.add_particles(&[particle(Vec3::new(0.0, 0.0, R - 1e-5), R, Vec3::zeros(), Vec3::zeros())], id).unwrap();
    let j = Jkr::new(work, R, youngs(&m));
    let (fmin, last, first_gone) = pull(&mut sim, 5000, |s| s.particles().radius[0] - (s.particles().state.position[0].z - s.walls()[0].pose.translation.z));
    assert_rel("least force (−F_c)", -fmin, j.pull_off_force(), 2e-3);
    // The contact holds to −δ_c and no further: the last overlap seen is within one step's
    // travel (1e-8 m) of it.
    println!("δ_c {:.6e} m; last overlap {last:.6e}, first without contact {first_gone:.6e}", j.separation());
    assert!(last > -j.separation() && last < -j.separation() + 2e-8, "last overlap {last:e} vs −δ_c {:e}", -j.separation());
    assert!(first_gone <= -j.separation() + 1e-12);
}

#[test]
fn jkr_pull_off_between_two_spheres_survives_a_list_rebuild() {
    // Two heavy spheres drawn apart at 0.5 mm/s each; the skin is small, so the list is rebuilt
    // while the contact is stretched and the contact must carry over.
    let work = 0.5;
    let m = material(2.5e9);
    let mut sim = Simulation::new(1e-5, Vec3::zeros()).unwrap();
    let id = sim.add_material(m);
    sim.set_interaction(id, id, law(1.0, Cohesion::Jkr { work })).unwrap();
    sim.set_skin(0.002).unwrap();
    let v = Vec3::new(5e-4, 0.0, 0.0);
    let d0 = 2.0 * R - 1e-5;
    sim.add_particles(&[particle(Vec3::new(-0.5 * d0, 0.0, 0.0), R, -v, Vec3::zeros()), particle(Vec3::new(0.5 * d0, 0.0, 0.0), R, v, Vec3::zeros())], id)
        .unwrap();
    let j = Jkr::new(work, 0.5 * R, youngs(&m));
    let (fmin, last, _) = pull(&mut sim, 5000, |s| {
        let x = &s.particles().state.position;
        2.0 * R - (x[0] - x[1]).norm()
    });
    assert_rel("least force (−F_c), two spheres", -fmin, j.pull_off_force(), 2e-3);
    println!("δ_c {:.6e} m; last overlap {last:.6e}", j.separation());
    assert!(last > -j.separation() && last < -j.separation() + 2e-8, "last overlap {last:e} vs −δ_c {:e}", -j.separation());
    assert!(sim.neighbor_builds() >= 2, "the list was rebuilt during the pull");
}

/// A sphere let settle on a plane under gravity (damped, e = 0.3); returns its overlap.
fn settle(cohesion: Cohesion, dt: f64, steps: usize) -> (f64, Material) {
    let m = material(2500.0);
    let mut sim = Simulation::new(dt, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    let id = sim.add_material(m);
    sim.set_interaction(id, id, law(0.3, cohesion)).unwrap();
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), id).unwrap();
    sim.add_particles(&[particle(Vec3::new(0.0, 0.0, R - 1e-7), R, Vec3::zeros(), Vec3::zeros())], id).unwrap();
    sim.step_n(steps as u64).unwrap();
    let (_, overlap) = one_contact(&sim).expect("resting on the plane");
    let v = sim.particles().state.velocity[0].norm();
    assert!(v < 1e-6, "at rest: |v| = {v:e}");
    (overlap, m)
}

#[test]
fn a_sphere_resting_under_adhesion_has_the_jkr_equilibrium_overlap() {
    let work = 1.0;
    let (overlap, m) = settle(Cohesion::Jkr { work }, 1e-5, 20_000);
    let j = Jkr::new(work, R, youngs(&m));
    let weight = sphere_mass(2500.0, R) * 9.81;
    let expected = j.overlap(j.radius_at_force(weight));
    // Without adhesion the overlap would be Hertz's, (3 m g / (4 E* √R))^{2/3}; adhesion pulls
    // it deeper.
    let hertz = (3.0 * weight / (4.0 * youngs(&m) * R.sqrt())).powf(2.0 / 3.0);
    println!("JKR equilibrium overlap {expected:.6e} m (Hertz alone {hertz:.6e} m)");
    assert!(expected > 1.5 * hertz);
    assert_rel("JKR overlap at rest", overlap, expected, 2e-3);
}

#[test]
fn a_sphere_resting_under_sjkr_adhesion_has_its_equilibrium_overlap() {
    for coh in [Cohesion::Sjkr { energy_density: 2e5 }, Cohesion::Sjkr2 { energy_density: 1e5 }] {
        let (overlap, m) = settle(coh, 1e-5, 20_000);
        let weight = sphere_mass(2500.0, R) * 9.81;
        let e = youngs(&m);
        // Solve 4/3 E* √R δ^{3/2} − k A(δ) = m g by bisection.
        let net = |d: f64| {
            let area = sjkr_area(&CohesionInput { overlap: d, radii: [R, f64::INFINITY], radius: R, wall: true }, matches!(coh, Cohesion::Sjkr2 { .. }));
            4.0 / 3.0 * e * R.sqrt() * d.powf(1.5) - coh.energy_density() * area - weight
        };
        let (mut lo, mut hi) = (1e-9, 1e-3);
        // The root past the attractive dip: net < 0 below, > 0 above.
        assert!(net(hi) > 0.0);
        while net(lo) > 0.0 {
            lo *= 0.5;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if net(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        assert_rel(&format!("{} overlap at rest", coh.key()), overlap, 0.5 * (lo + hi), 2e-3);
    }
}

/// |total(end) − total(start)| within 1 % of the dissipated energy, of which the adhesion's
/// share is `adhesion` (checked > 0 when expected).
fn balance(what: &str, sim: &mut Simulation, steps: u64, hysteresis: bool) {
    let start = sim.energy().unwrap();
    sim.step_n(steps).unwrap();
    let end = sim.energy().unwrap();
    let d = end.dissipated() - start.dissipated();
    let err = end.total() - start.total();
    println!("{what}: dissipated {d:.6e} J (adhesion {:.3e} J), error {err:.3e} J = {:.3} %", end.ledger.adhesion, 100.0 * err.abs() / d);
    assert!(d > 0.0);
    assert_eq!(end.ledger.adhesion > 0.0, hysteresis, "{what}: hysteresis booked iff JKR");
    assert!(err.abs() <= 0.01 * d, "{what}: balance error {err:.3e} J exceeds 1 % of the {d:.3e} J dissipated");
}

#[test]
fn the_energy_ledger_closes_with_adhesion() {
    for (coh, e) in [
        (Cohesion::Jkr { work: 0.05 }, 1.0),
        (Cohesion::Jkr { work: 0.05 }, 0.8),
        (Cohesion::Sjkr { energy_density: 1e5 }, 0.8),
        (Cohesion::Sjkr2 { energy_density: 1e5 }, 0.8),
    ] {
        // A sphere hits a plane and a second sphere, obliquely, with gravity: both contacts
        // form, stretch and break (or stick).
        let m = material(2500.0);
        let mut sim = Simulation::new(2e-7, Vec3::new(0.0, 0.0, -9.81)).unwrap();
        let id = sim.add_material(m);
        sim.set_interaction(id, id, law(e, coh)).unwrap();
        sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), id).unwrap();
        sim.add_particles(
            &[
                particle(Vec3::new(0.0, 0.0, R * 1.001), R, Vec3::new(0.05, 0.0, -0.3), Vec3::zeros()),
                particle(Vec3::new(0.0, 2.2 * R, 2.0 * R), R, Vec3::new(0.0, -0.4, -0.2), Vec3::new(0.0, 0.0, 30.0)),
            ],
            id,
        )
        .unwrap();
        sim.set_energy_tracking(true);
        balance(&format!("{} e = {e}", coh.key()), &mut sim, 40_000, coh.is_jkr());
    }
}

#[test]
fn a_jkr_bounce_loses_the_hysteresis_of_the_closed_form() {
    // A normal impact, elastic (e = 1), frictionless, no gravity: all the kinetic energy lost is
    // the JKR loop's, 7.09 (W⁵ R*⁴/E*²)^{1/3} (the area between loading at δ = 0 and unloading
    // to −δ_c), and the ledger books exactly that.
    let work = 0.05;
    let m = material(2500.0);
    let p = InteractionParams::new(1.0, 0.0, NormalModel::Hertz, false, RollingSpec::None).unwrap().with_cohesion(Cohesion::Jkr { work }).unwrap();
    let mut sim = Simulation::new(1e-7, Vec3::zeros()).unwrap();
    let id = sim.add_material(m);
    sim.set_interaction(id, id, p).unwrap();
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), id).unwrap();
    sim.add_particles(&[particle(Vec3::new(0.0, 0.0, R + 2e-6), R, Vec3::new(0.0, 0.0, -0.05), Vec3::zeros())], id).unwrap();
    sim.set_energy_tracking(true);
    let start = sim.energy().unwrap();
    sim.step_n(30_000).unwrap();
    assert!(sim.contacts().is_empty(), "bounced off");
    let end = sim.energy().unwrap();
    let e = youngs(&m);
    let loop_energy = 7.09 * (work.powi(5) * R.powi(4) / (e * e)).cbrt();
    let j = Jkr::new(work, R, e);
    assert_rel("formation loss vs 7.09 (W⁵R⁴/E²)^{1/3}", j.formation_loss(), loop_energy, 3e-3);
    let lost = start.kinetic_translational - end.kinetic_translational;
    assert_rel("kinetic energy lost in the bounce", lost, j.formation_loss(), 1e-2);
    assert_rel("adhesion booked", end.ledger.adhesion, j.formation_loss(), 1e-12);
    let err = end.total() - start.total();
    assert!(err.abs() < 1e-2 * end.ledger.adhesion, "balance error {err:e} J vs {:e} J lost", end.ledger.adhesion);
}

#[test]
fn a_checkpoint_mid_stretch_continues_with_the_same_bits() {
    let m = material(2.5e9);
    let build = || {
        let mut sim = Simulation::new(1e-5, Vec3::zeros()).unwrap();
        let id = sim.add_material(m);
        sim.set_interaction(id, id, law(0.9, Cohesion::Jkr { work: 0.5 })).unwrap();
        let v = Vec3::new(5e-4, 0.0, 0.0);
        let d0 = 2.0 * R - 1e-5;
        sim.add_particles(&[particle(Vec3::new(-0.5 * d0, 0.0, 0.0), R, -v, Vec3::zeros()), particle(Vec3::new(0.5 * d0, 0.0, 0.0), R, v, Vec3::zeros())], id)
            .unwrap();
        sim
    };
    let mut straight = build();
    straight.step_n(1200).unwrap();
    let mut first = build();
    first.step_n(1100).unwrap();
    // Stretched now: the contact holds with a negative overlap.
    let (_, overlap) = one_contact(&first).unwrap();
    assert!(overlap < 0.0, "stretched: {overlap:e}");
    let bytes = first.to_checkpoint_bytes().unwrap();
    let mut resumed = Simulation::from_checkpoint_bytes(&bytes, Path::new("<memory>")).unwrap();
    resumed.step_n(100).unwrap();
    assert_eq!(resumed.particles().state.position, straight.particles().state.position);
    assert_eq!(resumed.particles().state.velocity, straight.particles().state.velocity);
    let overlaps = |s: &Simulation| s.contacts().iter().map(|c| c.overlap).collect::<Vec<_>>();
    assert_eq!(overlaps(&resumed), overlaps(&straight));
}

#[test]
fn bad_cohesion_is_refused_with_its_name() {
    let base = InteractionParams::new(0.5, 0.5, NormalModel::Hertz, false, RollingSpec::None).unwrap();
    let err = base.with_cohesion(Cohesion::Sjkr { energy_density: -1.0 }).unwrap_err().to_string();
    assert!(err.contains("energy_density") && err.contains("-1"), "{err}");
    let err = base.with_cohesion(Cohesion::Jkr { work: f64::NAN }).unwrap_err().to_string();
    assert!(err.contains("work"), "{err}");
    let hooke = InteractionParams::new(0.5, 0.5, NormalModel::Hooke(dem_core::HookeStiffness::Given(1e3)), false, RollingSpec::None).unwrap();
    let err = hooke.with_cohesion(Cohesion::Jkr { work: 0.1 }).unwrap_err().to_string();
    assert!(err.contains("hertz"), "{err}");
    // A reach beyond the skin is refused at the first step, and nothing is lost.
    let m = Material::new(2500.0, 1e5, 0.25).unwrap();
    let mut sim = Simulation::new(1e-5, Vec3::zeros()).unwrap();
    let id = sim.add_material(m);
    sim.set_interaction(id, id, base.with_cohesion(Cohesion::Jkr { work: 50.0 }).unwrap()).unwrap();
    sim.add_particles(&[particle(Vec3::zeros(), R, Vec3::zeros(), Vec3::zeros())], id).unwrap();
    let err = sim.step().unwrap_err().to_string();
    assert!(err.contains("cohesion") && err.contains("skin"), "{err}");
    assert_eq!(sim.time(), 0.0);
}
