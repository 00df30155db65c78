//! Particles stored as arrays (structure of arrays) with stable ids.

use crate::material::MaterialId;
use crate::math::Vec3;

/// Stable id of a particle, unchanged for the life of a simulation (array indices may change).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct ParticleId(pub u64);

/// The dynamic state of all particles: what the integrator advances.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct ParticleState {
    /// Centre positions, m.
    pub position: Vec<Vec3>,
    /// Velocities, m/s.
    pub velocity: Vec<Vec3>,
    /// Angular velocities, rad/s.
    pub angular_velocity: Vec<Vec3>,
    /// Total force (contacts + gravity) at `position`, N.
    pub force: Vec<Vec3>,
    /// Total torque at `position`, N·m.
    pub torque: Vec<Vec3>,
}

impl ParticleState {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Exchanges the force and torque buffers with `other`'s (the step hands the forces between
    /// its two states this way, so they are kept once).
    pub(crate) fn swap_forces(&mut self, other: &mut ParticleState) {
        std::mem::swap(&mut self.force, &mut other.force);
        std::mem::swap(&mut self.torque, &mut other.torque);
    }

    fn push(&mut self, x: Vec3, v: Vec3, w: Vec3) {
        self.position.push(x);
        self.velocity.push(v);
        self.angular_velocity.push(w);
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
    }
}

/// Constant properties of the particles, indexed like [`ParticleState`].
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct ParticleSet {
    /// Stable ids.
    pub id: Vec<ParticleId>,
    /// Radii R, m.
    pub radius: Vec<f64>,
    /// Masses m = ρ (4/3) π R³, kg.
    pub mass: Vec<f64>,
    /// Moments of inertia I = (2/5) m R², kg·m².
    pub inertia: Vec<f64>,
    /// Material of each particle.
    pub material: Vec<MaterialId>,
    /// The state at the current time.
    pub state: ParticleState,
    next_id: u64,
    /// Which particles are frozen (held in place, still in contact with the others); empty
    /// while none ever was (see [`crate::Simulation::set_frozen`]).
    pub frozen: Vec<bool>,
    /// A force and a torque applied to each particle besides gravity and the contacts, N and
    /// N·m; empty while none was set (see [`crate::Simulation::set_external`]).
    pub external: Vec<(Vec3, Vec3)>,
    /// With periodic boundaries: how many periods each particle has crossed along x, y and z
    /// (LAMMPS' image flags; the unwrapped position is `position + image · L`). `None` while no
    /// axis is periodic (see [`crate::Simulation::set_periodic`]); an `Option`, not an empty
    /// vector, since a periodic simulation may have no particles yet.
    pub image: Option<Vec<[i32; 3]>>,
}

/// A particle to insert.
#[derive(Debug, Clone, Copy)]
pub struct NewParticle {
    /// Centre, m.
    pub position: Vec3,
    /// Radius, m.
    pub radius: f64,
    /// Velocity, m/s.
    pub velocity: Vec3,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vec3,
}

impl ParticleSet {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Room for `extra` more particles in every array, or a [`crate::DemError::Memory`].
    pub fn try_reserve(&mut self, extra: usize) -> crate::Result<()> {
        let what = || format!("{extra} more particles");
        crate::error::try_room(&mut self.id, extra, what)?;
        crate::error::try_room(&mut self.radius, extra, what)?;
        crate::error::try_room(&mut self.mass, extra, what)?;
        crate::error::try_room(&mut self.inertia, extra, what)?;
        crate::error::try_room(&mut self.material, extra, what)?;
        let s = &mut self.state;
        for v in [&mut s.position, &mut s.velocity, &mut s.angular_velocity, &mut s.force, &mut s.torque] {
            crate::error::try_room(v, extra, what)?;
        }
        if !self.frozen.is_empty() {
            crate::error::try_room(&mut self.frozen, extra, what)?;
        }
        if !self.external.is_empty() {
            crate::error::try_room(&mut self.external, extra, what)?;
        }
        if let Some(img) = &mut self.image {
            crate::error::try_room(img, extra, what)?;
        }
        Ok(())
    }

    /// The id the next particle will get (ids are never reused).
    pub fn next_id(&self) -> u64 {
        self.next_id
    }

    /// Appends a sphere of the given density (inputs already validated) and returns its id.
    pub(crate) fn push(&mut self, p: &NewParticle, density: f64, material: MaterialId) -> ParticleId {
        let id = ParticleId(self.next_id);
        self.next_id += 1;
        let m = density * 4.0 / 3.0 * std::f64::consts::PI * p.radius.powi(3);
        self.id.push(id);
        self.radius.push(p.radius);
        self.mass.push(m);
        self.inertia.push(0.4 * m * p.radius * p.radius);
        self.material.push(material);
        self.state.push(p.position, p.velocity, p.angular_velocity);
        if !self.frozen.is_empty() {
            self.frozen.push(false);
        }
        if !self.external.is_empty() {
            self.external.push((Vec3::zeros(), Vec3::zeros()));
        }
        if let Some(img) = &mut self.image {
            img.push([0; 3]);
        }
        id
    }

    /// Re-orders every per-particle array so that index k holds the particle that was at
    /// `order[k]` (a permutation of 0..len); ids travel with their particles.
    pub(crate) fn permute(&mut self, order: &[u32]) {
        assert_eq!(self.len(), order.len(), "a permutation of every particle");
        self.select(order);
    }

    /// Keeps the particles at `order` (distinct indices), in that order: index k holds the
    /// particle that was at `order[k]`; the others are dropped. (The optional arrays, `frozen`
    /// and `external`, stay empty when they are.)
    pub(crate) fn select(&mut self, order: &[u32]) {
        let n = self.len();
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32], n: usize) {
            assert_eq!(v.len(), n, "a per-particle array out of step with the particles");
            *v = order.iter().map(|&o| v[o as usize]).collect();
        }
        apply(&mut self.id, order, n);
        apply(&mut self.radius, order, n);
        apply(&mut self.mass, order, n);
        apply(&mut self.inertia, order, n);
        apply(&mut self.material, order, n);
        let s = &mut self.state;
        for v in [&mut s.position, &mut s.velocity, &mut s.angular_velocity, &mut s.force, &mut s.torque] {
            apply(v, order, n);
        }
        if !self.frozen.is_empty() {
            apply(&mut self.frozen, order, n);
        }
        if !self.external.is_empty() {
            apply(&mut self.external, order, n);
        }
        if let Some(img) = &mut self.image {
            apply(img, order, n);
        }
    }

    /// Translational and rotational kinetic energy, J.
    pub fn kinetic_energy(&self) -> (f64, f64) {
        let s = &self.state;
        let mut t = 0.0;
        let mut r = 0.0;
        for k in 0..self.len() {
            t += 0.5 * self.mass[k] * s.velocity[k].norm_squared();
            r += 0.5 * self.inertia[k] * s.angular_velocity[k].norm_squared();
        }
        (t, r)
    }
}
