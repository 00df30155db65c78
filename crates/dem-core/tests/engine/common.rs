//! Shared set-up for the single-contact verification tests.
#![allow(dead_code)]

use dem_core::{InteractionParams, Material, MaterialId, NewParticle, NormalModel, Plane, RollingSpec, Simulation, Vec3};

/// What one impact produced.
#[derive(Debug, Clone, Copy)]
pub struct Impact {
    pub max_overlap: f64,
    pub max_normal_force: f64,
    pub contact_time: f64,
    pub velocity_after: Vec3,
    pub spin_after: Vec3,
    /// Second sphere's velocity (two-sphere impacts), else zero.
    pub velocity_after_j: Vec3,
}

/// Contact settings of a test.
#[derive(Debug, Clone, Copy)]
pub struct Law {
    pub restitution: f64,
    pub friction: f64,
    pub normal: NormalModel,
    pub no_tension: bool,
}

impl Law {
    pub fn hertz(restitution: f64, friction: f64) -> Self {
        Law { restitution, friction, normal: NormalModel::Hertz, no_tension: false }
    }
    pub fn params(&self) -> InteractionParams {
        InteractionParams::new(self.restitution, self.friction, self.normal, self.no_tension, RollingSpec::None).unwrap()
    }
}

pub fn particle(position: Vec3, radius: f64, velocity: Vec3, angular_velocity: Vec3) -> NewParticle {
    NewParticle { position, radius, velocity, angular_velocity }
}

/// Signed overlap of the single contact of a test scene: a sphere over the plane z = 0, or two
/// spheres.
fn signed_overlap(sim: &Simulation) -> f64 {
    let p = sim.particles();
    let x = &p.state.position;
    if p.len() == 1 {
        p.radius[0] - x[0].z
    } else {
        p.radius[0] + p.radius[1] - (x[0] - x[1]).norm()
    }
}

/// Steps until the (single) contact has come and gone, recording the peak values. The contact
/// duration is found from the zero crossings of the overlap, interpolated linearly between steps.
pub fn measure(sim: &mut Simulation, max_steps: u64) -> Impact {
    let (mut max_overlap, mut max_force) = (0.0f64, 0.0f64);
    let mut start = None;
    let mut end = None;
    let mut prev = (sim.time(), signed_overlap(sim));
    for _ in 0..max_steps {
        sim.step().unwrap();
        let now = (sim.time(), signed_overlap(sim));
        let crossing = || prev.0 + (now.0 - prev.0) * prev.1 / (prev.1 - now.1);
        if start.is_none() && prev.1 <= 0.0 && now.1 > 0.0 {
            start = Some(crossing());
        } else if start.is_some() && prev.1 > 0.0 && now.1 <= 0.0 {
            end = Some(crossing());
        }
        if let Some(c) = sim.contacts().first() {
            max_overlap = max_overlap.max(c.overlap);
            max_force = max_force.max(c.forces.normal_force.norm());
        }
        prev = now;
        if end.is_some() {
            break;
        }
    }
    let (Some(start), Some(end)) = (start, end) else { panic!("contact did not start and end within {max_steps} steps") };
    assert!(sim.contacts().is_empty());
    let s = &sim.particles().state;
    Impact {
        max_overlap,
        max_normal_force: max_force,
        contact_time: end - start,
        velocity_after: s.velocity[0],
        spin_after: s.angular_velocity[0],
        velocity_after_j: if s.len() > 1 { s.velocity[1] } else { Vec3::zeros() },
    }
}

/// A sphere of radius `r` hitting the rigid plane z = 0 (normal +z) from just above it.
pub fn sphere_on_plane(mat: Material, r: f64, v0: Vec3, w0: Vec3, law: Law, dt: f64) -> Impact {
    let mut sim = Simulation::new(dt, Vec3::zeros()).unwrap();
    let m = sim.add_material(mat);
    let wall = sim.add_material(Material::new(1.0, f64::INFINITY, mat.poisson_ratio).unwrap());
    sim.set_interaction(m, wall, law.params()).unwrap();
    sim.set_interaction(m, m, law.params()).unwrap();
    sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), wall).unwrap();
    // Start a fraction of a step above the plane so contact begins on the first step.
    let gap = 0.5 * (-v0.z) * dt;
    sim.add_particles(&[particle(Vec3::new(0.0, 0.0, r + gap), r, v0, w0)], m).unwrap();
    measure(&mut sim, 10_000_000)
}

/// Two equal spheres approaching head-on along x, each with speed `v` (relative 2v).
pub fn two_spheres(mat: Material, r: f64, v: f64, law: Law, dt: f64) -> Impact {
    let mut sim = Simulation::new(dt, Vec3::zeros()).unwrap();
    let m = sim.add_material(mat);
    sim.set_interaction(m, m, law.params()).unwrap();
    let gap = 0.5 * v * dt;
    sim.add_particles(
        &[
            particle(Vec3::new(-r - gap, 0.0, 0.0), r, Vec3::new(v, 0.0, 0.0), Vec3::zeros()),
            particle(Vec3::new(r + gap, 0.0, 0.0), r, Vec3::new(-v, 0.0, 0.0), Vec3::zeros()),
        ],
        m,
    )
    .unwrap();
    measure(&mut sim, 10_000_000)
}

/// Hertz theory of an elastic impact at approach speed `v`: (δ_max, F_max, t_c).
pub fn hertz_theory(e_star: f64, r_star: f64, m_star: f64, v: f64) -> (f64, f64, f64) {
    let delta = (15.0 * m_star * v * v / (16.0 * e_star * r_star.sqrt())).powf(0.4);
    let force = 4.0 / 3.0 * e_star * r_star.sqrt() * delta.powf(1.5);
    // t_c = 2 (δ_max/v) ∫₀¹ (1 − x^{5/2})^{−1/2} dx = 2 · 1.471 6 … · δ_max / v (≈ 2.868 (m*²/(R*E*²v))^{1/5}).
    let time = 2.0 * 1.471_610_6 * delta / v;
    (delta, force, time)
}

pub fn sphere_mass(density: f64, r: f64) -> f64 {
    density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
}

/// Asserts |measured/expected − 1| ≤ tol and prints both.
pub fn assert_rel(what: &str, measured: f64, expected: f64, tol: f64) {
    let err = (measured / expected - 1.0).abs();
    println!("{what}: measured {measured:.6e}, analytical {expected:.6e}, rel. error {err:.2e} (tol {tol:.1e})");
    assert!(err <= tol, "{what}: measured {measured:e} vs analytical {expected:e}: rel. error {err:e} > {tol:e}");
}

/// A deterministic pseudo-random stream in [0, 1) (a 64-bit LCG) for the tests' jitter.
pub fn stream(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// An open box of planes of `material`: the floor z = 0 and walls at x = ±half and y = ±half,
/// facing in.
pub fn open_box(sim: &mut Simulation, half: f64, material: MaterialId) {
    for (p, n) in [
        (Vec3::zeros(), Vec3::z()),
        (Vec3::new(-half, 0.0, 0.0), Vec3::x()),
        (Vec3::new(half, 0.0, 0.0), -Vec3::x()),
        (Vec3::new(0.0, -half, 0.0), Vec3::y()),
        (Vec3::new(0.0, half, 0.0), -Vec3::y()),
    ] {
        sim.add_plane(Plane::new(p, n).unwrap(), material).unwrap();
    }
}
