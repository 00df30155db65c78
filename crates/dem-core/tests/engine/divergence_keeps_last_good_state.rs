//! A step that makes the state non-finite stops with an error naming the step and the particle,
//! and leaves the state of the start of that step in place.

use crate::common::*;
use dem_core::{DemError, Material, Simulation, Vec3};

#[test]
fn non_finite_state_is_an_error_naming_step_and_particle() {
    let mut sim = Simulation::new(1.0, Vec3::zeros()).unwrap();
    let m = sim.add_material(Material::new(1000.0, 1e7, 0.3).unwrap());
    sim.set_interaction(m, m, Law::hertz(0.5, 0.5).params()).unwrap();
    sim.add_particles(
        &[
            particle(Vec3::new(0.0, 0.0, 0.0), 0.01, Vec3::new(1.0, 0.0, 0.0), Vec3::zeros()),
            particle(Vec3::new(1.0, 0.0, 0.0), 0.01, Vec3::new(f64::MAX, 0.0, 0.0), Vec3::zeros()),
        ],
        m,
    )
    .unwrap();
    // Step 0: particle 0 moves to x = 1, particle 1's x = 1 + MAX·1 stays finite (rounds to MAX).
    sim.step().unwrap();
    let before: Vec<Vec3> = sim.particles().state.position.clone();
    match sim.step() {
        Err(DemError::Diverged { step, particle, quantity, .. }) => {
            assert_eq!((step, particle, quantity.as_str()), (1, 1, "position"));
        }
        other => panic!("expected divergence, got {other:?}"),
    }
    assert_eq!(sim.particles().state.position, before, "last good state kept");
    assert_eq!(sim.steps(), 1);
    assert_eq!(sim.time(), 1.0);
    let msg = sim.step().unwrap_err().to_string();
    assert!(msg.contains("step 1") && msg.contains("particle 1"), "{msg}");
}

/// A sphere squeezed between two planes by a linear spring at a step beyond its stability
/// (ω Δt = 3): it oscillates with growing amplitude until its state overflows, with neighbour-list
/// rebuilds on the way. Far from it, between the same planes, a soft cluster of small spheres
/// rests in contact (the step suits it). After the error, what the simulation reports is the last
/// good state: every touching pair is listed once with its geometry, and the listed contact
/// forces add up to the forces the particles carry.
#[test]
fn after_divergence_the_contacts_describe_the_last_good_state() {
    use dem_core::{HookeStiffness, InteractionParams, NormalModel, Plane, RollingSpec};
    let (big, k) = (0.005, 1e5);
    let omega = (2.0 * k / (2500.0 * 4.0 / 3.0 * std::f64::consts::PI * big * big * big)).sqrt();
    let mut sim = Simulation::new(3.0 / omega, Vec3::zeros()).unwrap();
    let stiff = sim.add_material(Material::new(2500.0, 1e7, 0.25).unwrap());
    let soft = sim.add_material(Material::new(2500.0, 1e2, 0.25).unwrap());
    let wall = sim.add_material(Material::new(1.0, f64::INFINITY, 0.25).unwrap());
    let hooke = InteractionParams::new(1.0, 0.0, NormalModel::Hooke(HookeStiffness::Given(k)), false, RollingSpec::None).unwrap();
    sim.set_interaction(stiff, wall, hooke).unwrap();
    for (a, b) in [(stiff, soft), (soft, soft), (soft, wall)] {
        sim.set_interaction(a, b, Law::hertz(0.5, 0.5).params()).unwrap();
    }
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), wall).unwrap();
    sim.add_plane(Plane::new(Vec3::new(0.0, 0.0, 2.0 * big - 2e-5), -Vec3::z()).unwrap(), wall).unwrap();
    sim.add_particles(&[particle(Vec3::new(0.0, 0.0, big - 1e-5 + 1e-7), big, Vec3::zeros(), Vec3::zeros())], stiff).unwrap();
    let r = 0.25 * big;
    let cluster: Vec<_> = (0..4)
        .map(|k| particle(Vec3::new(1.0 + (k % 2) as f64 * (2.0 * r - 1e-7), (k / 2) as f64 * (2.0 * r - 1e-7), big), r, Vec3::zeros(), Vec3::zeros()))
        .collect();
    sim.add_particles(&cluster, soft).unwrap();
    let builds_before = sim.neighbor_builds();
    let err = (0..100_000).find_map(|_| sim.step().err()).expect("the step is far too large: the run must diverge");
    assert!(matches!(err, DemError::Diverged { .. }), "{err}");
    assert!(sim.neighbor_builds() > builds_before + 1, "the list was rebuilt on the way");
    let p = sim.particles();
    let s = &p.state;
    assert!(s.position.iter().chain(&s.velocity).all(|v| v.iter().all(|c| c.is_finite())), "last good state finite");
    let mut listed = Vec::new();
    let mut force = vec![Vec3::zeros(); p.len()];
    let index = |id: dem_core::ParticleId| p.id.iter().position(|&x| x == id).unwrap();
    for c in sim.contacts() {
        let dem_core::Partner::Particle(j) = c.j else {
            force[index(c.i)] += c.forces.force();
            continue;
        };
        let (a, b) = (index(c.i), index(j));
        let gap = p.radius[a] + p.radius[b] - (s.position[a] - s.position[b]).norm();
        assert!(c.overlap > 0.0 && (c.overlap - gap).abs() <= 1e-9 * r, "pair ({a}, {b})");
        listed.push((a.min(b), a.max(b)));
        force[a] += c.forces.force();
        force[b] -= c.forces.force();
    }
    let mut touching = Vec::new();
    for a in 0..p.len() {
        for b in a + 1..p.len() {
            if (s.position[a] - s.position[b]).norm() < p.radius[a] + p.radius[b] {
                touching.push((a, b));
            }
        }
    }
    listed.sort_unstable();
    assert_eq!(touching.len(), 4, "the soft cluster's square touches");
    assert_eq!(listed, touching, "each touching pair listed once");
    for (k, (summed, held)) in force.iter().zip(&s.force).enumerate() {
        let scale = held.norm().max(1e-300);
        assert!((*summed - *held).norm() <= 1e-9 * scale, "particle {k}: contacts sum to {summed:?}, state holds {held:?}");
    }
}
