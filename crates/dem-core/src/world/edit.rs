//! Editing the state between steps: positions, velocities and angular velocities of chosen
//! particles, freezing, external forces and torques, and removal. Each edit is checked whole
//! before anything changes (an unknown or repeated id, a value that is not finite, an overlap
//! beyond the insertion limit) and leaves the forces to be evaluated again at the next step.
//!
//! Frozen particles keep their place and take part in contacts (a rough wall of glued
//! spheres): the integrator moves them, and [`Simulation::hold_frozen`] puts them back, in passes
//! that run only when something is frozen. External forces are added to the weight at the
//! start of each force sum, likewise only when set, and their work is booked in the energy
//! ledger ([`EnergyLedger::external_work`]).

use super::*;
use std::collections::HashMap;

/// What [`Simulation::remove_particles`] took out.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Removed {
    /// How many particles.
    pub count: usize,
    /// Their total mass, kg.
    pub mass: f64,
}

impl Simulation {
    /// The array indices of particles `ids`, refusing an unknown or repeated id.
    pub fn indices_of(&self, ids: &[ParticleId]) -> Result<Vec<usize>> {
        let p = &self.state.particles;
        let index: HashMap<u64, usize> = p.id.iter().enumerate().map(|(k, id)| (id.0, k)).collect();
        let mut seen = vec![false; p.len()];
        ids.iter()
            .map(|id| {
                let &k = index.get(&id.0).ok_or_else(|| DemError::param("ids", id.0, "is not the id of a particle in the simulation"))?;
                if std::mem::replace(&mut seen[k], true) {
                    return Err(DemError::param("ids", id.0, "appears twice"));
                }
                Ok(k)
            })
            .collect()
    }

    /// One value per id, finite.
    fn check_values(ids: &[ParticleId], values: &[Vec3], what: &str) -> Result<()> {
        if values.len() != ids.len() {
            return Err(DemError::param(what, format!("{} rows", values.len()), format!("needs one row per id ({})", ids.len())));
        }
        if let Some(k) = values.iter().position(|v| !crate::math::finite(v)) {
            return Err(DemError::param(what, format!("{:?} (row {k})", values[k]), "must be finite"));
        }
        Ok(())
    }

    /// Refuses to set the motion of a frozen particle.
    fn check_not_frozen(&self, ks: &[usize], what: &str) -> Result<()> {
        let frozen = &self.state.particles.frozen;
        match ks.iter().find(|&&k| frozen.get(k).copied().unwrap_or(false)) {
            Some(&k) => {
                Err(DemError::param(what, format!("particle {}", self.state.particles.id[k].0), "is frozen: unfreeze it (set_frozen(..., false)) first"))
            }
            None => Ok(()),
        }
    }

    /// Sets the velocities of particles `ids` (m/s); the forces are evaluated again at the
    /// next step (the dashpots see the new velocities).
    pub fn set_velocities(&mut self, ids: &[ParticleId], v: &[Vec3]) -> Result<()> {
        self.set_motion(ids, v, "velocities", |s| &mut s.velocity)
    }

    /// Sets the angular velocities of particles `ids` (rad/s), as [`Simulation::set_velocities`].
    pub fn set_angular_velocities(&mut self, ids: &[ParticleId], w: &[Vec3]) -> Result<()> {
        self.set_motion(ids, w, "angular_velocities", |s| &mut s.angular_velocity)
    }

    /// Writes `values` (named `what`) into the rows of `ids` of the state's array `field`, checked.
    fn set_motion(&mut self, ids: &[ParticleId], values: &[Vec3], what: &str, field: fn(&mut ParticleState) -> &mut Vec<Vec3>) -> Result<()> {
        Self::check_values(ids, values, what)?;
        let ks = self.indices_of(ids)?;
        self.check_not_frozen(&ks, what)?;
        let rows = field(&mut self.state.particles.state);
        for (&k, v) in ks.iter().zip(values) {
            rows[k] = *v;
        }
        self.state.ready = false;
        Ok(())
    }

    /// Moves particles `ids` to `x` (m), refusing a move that leaves one overlapping a wall or
    /// another particle by more than `max_overlap` of the smaller radius (∞: no check). Their
    /// contacts carry on where the spheres still touch; the neighbour list is rebuilt.
    pub fn set_positions(&mut self, ids: &[ParticleId], x: &[Vec3], max_overlap: f64) -> Result<()> {
        overlap_limit(max_overlap)?;
        Self::check_values(ids, x, "positions")?;
        let ks = self.indices_of(ids)?;
        if max_overlap.is_finite() {
            let p = &self.state.particles;
            let mut pos = p.state.position.clone();
            for (&k, x) in ks.iter().zip(x) {
                pos[k] = self.wrapped(x).0;
            }
            let mut moved = vec![false; p.len()];
            ks.iter().for_each(|&k| moved[k] = true);
            let refuse = |k: usize, what: String, overlap: f64, r: f64| {
                DemError::param(
                    "positions",
                    format!("particle {}", p.id[k].0),
                    format!(
                        "would overlap {what} by {overlap:.3e} m = {:.1} % of the smaller radius (max_overlap = {:.1} %): move it elsewhere, or raise max_overlap",
                        100.0 * overlap / r,
                        100.0 * max_overlap
                    ),
                )
            };
            let mut scratch = Vec::new();
            for &k in &ks {
                for (w, wall) in self.state.walls.iter().enumerate() {
                    scratch.clear();
                    wall.contacts(&pos[k], p.radius[k], &mut scratch);
                    if let Some((_, c)) = scratch.iter().find(|(_, c)| c.overlap > max_overlap * p.radius[k]) {
                        return Err(refuse(k, format!("wall {w}"), c.overlap, p.radius[k]));
                    }
                }
            }
            let mut pairs = Vec::new();
            let periodic = &self.state.periodic;
            crate::broad_phase::CellList::default().overlapping_pairs_periodic(&pos, &p.radius, periodic, &mut pairs)?;
            let overlap = |a: usize, b: usize| p.radius[a] + p.radius[b] - (periodic.image(&pos[a], &pos[b]) - pos[a]).norm();
            let bad = pairs
                .iter()
                .map(|&(a, b)| (a as usize, b as usize))
                .filter(|&(a, b)| (moved[a] || moved[b]) && overlap(a, b) > max_overlap * p.radius[a].min(p.radius[b]))
                .min_by_key(|&(a, b)| (p.id[a].0.min(p.id[b].0), p.id[a].0.max(p.id[b].0)));
            if let Some((a, b)) = bad {
                let (k, o) = if moved[a] { (a, b) } else { (b, a) };
                return Err(refuse(k, format!("particle {}", p.id[o].0), overlap(a, b), p.radius[a].min(p.radius[b])));
            }
        }
        // (With periodic axes, into the span: the image flags count from the new place.)
        for (&k, x) in ks.iter().zip(x) {
            let (x, img) = self.wrapped(x);
            let p = &mut self.state.particles;
            p.state.position[k] = x;
            if let Some(image) = &mut p.image {
                image[k] = img;
            }
        }
        self.state.list.invalidate();
        self.state.ready = false;
        Ok(())
    }

    /// Freezes (`frozen = true`: held in place, velocities zero, still in contact with the
    /// others) or frees particles `ids`.
    pub fn set_frozen(&mut self, ids: &[ParticleId], frozen: bool) -> Result<()> {
        let ks = self.indices_of(ids)?;
        let p = &mut self.state.particles;
        if p.frozen.is_empty() {
            if !frozen {
                return Ok(());
            }
            let n = p.len();
            crate::error::try_room(&mut p.frozen, n, || format!("the frozen flags of {n} particles"))?;
            p.frozen.resize(n, false);
        }
        for &k in &ks {
            p.frozen[k] = frozen;
            if frozen {
                p.state.velocity[k] = Vec3::zeros();
                p.state.angular_velocity[k] = Vec3::zeros();
            }
        }
        if !p.frozen.iter().any(|&f| f) {
            p.frozen = Vec::new();
        }
        self.state.ready = false;
        Ok(())
    }

    /// Applies force `force[k]` (N) and torque `torque[k]` (N·m) to particle `ids[k]` from now on,
    /// besides gravity and the contacts (zeros remove them).
    pub fn set_external(&mut self, ids: &[ParticleId], force: &[Vec3], torque: &[Vec3]) -> Result<()> {
        Self::check_values(ids, force, "force")?;
        Self::check_values(ids, torque, "torque")?;
        let ks = self.indices_of(ids)?;
        let p = &mut self.state.particles;
        if p.external.is_empty() {
            if force.iter().chain(torque).all(|v| *v == Vec3::zeros()) {
                return Ok(());
            }
            let n = p.len();
            crate::error::try_room(&mut p.external, n, || format!("the external forces of {n} particles"))?;
            p.external.resize(n, (Vec3::zeros(), Vec3::zeros()));
        }
        for ((&k, f), t) in ks.iter().zip(force).zip(torque) {
            p.external[k] = (*f, *t);
        }
        if p.external.iter().all(|(f, t)| *f == Vec3::zeros() && *t == Vec3::zeros()) {
            p.external = Vec::new();
        }
        self.state.ready = false;
        Ok(())
    }

    /// Removes particles `ids`: their contacts and histories go with them, the others keep
    /// their ids (never reused), order and histories. Returns how many and their mass.
    pub fn remove_particles(&mut self, ids: &[ParticleId]) -> Result<Removed> {
        let ks = self.indices_of(ids)?;
        let p = &self.state.particles;
        let mut gone = vec![false; p.len()];
        ks.iter().for_each(|&k| gone[k] = true);
        let removed = Removed { count: ks.len(), mass: ks.iter().map(|&k| p.mass[k]).sum() };
        if ks.is_empty() {
            return Ok(removed);
        }
        let keep: Vec<u32> = (0..p.len() as u32).filter(|&k| !gone[k as usize]).collect();
        let mut new_index = vec![NONE; p.len()];
        for (k, &o) in keep.iter().enumerate() {
            new_index[o as usize] = k as u32;
        }
        self.state.particles.select(&keep);
        // The list's pairs follow; a pair with a removed particle matches no pair of the next
        // list, so its contact ends there (the rebuild carries the others by their particles).
        self.state.list.renumber(&new_index);
        let mut records: Vec<WallRecord> = self.state.wall_blocks.iter_mut().flat_map(|b| b.records.drain(..)).filter(|r| !gone[r.a as usize]).collect();
        for r in &mut records {
            r.a = new_index[r.a as usize];
        }
        self.state.wall_blocks.truncate(self.state.particles.len().div_ceil(WALL_BLOCK));
        for b in &mut self.state.wall_blocks {
            b.records.clear();
        }
        for r in records {
            self.state.wall_blocks[r.a as usize / WALL_BLOCK].records.push(r);
        }
        self.state.removed.count += removed.count as u64;
        self.state.removed.mass += removed.mass;
        self.state.ready = false;
        Ok(removed)
    }

    /// How many particles were removed since the simulation began, and their mass (kg).
    pub fn removed(&self) -> (u64, f64) {
        (self.state.removed.count, self.state.removed.mass)
    }

    /// After the first half of a step: frozen particles back in place and at rest, and the
    /// external forces added to the weights that start the new sums (only when there are any).
    pub(super) fn after_first_half(&self, next: &mut ParticleState) {
        let p = &self.state.particles;
        for (k, &f) in p.frozen.iter().enumerate() {
            if f {
                next.position[k] = p.state.position[k];
            }
        }
        self.hold_frozen(next);
        for (k, (f, t)) in p.external.iter().enumerate() {
            next.force[k] += f;
            next.torque[k] += t;
        }
    }

    /// Frozen particles at rest in `s` (after a kick).
    pub(super) fn hold_frozen(&self, s: &mut ParticleState) {
        for (k, &f) in self.state.particles.frozen.iter().enumerate() {
            if f {
                s.velocity[k] = Vec3::zeros();
                s.angular_velocity[k] = Vec3::zeros();
            }
        }
    }

    /// The work of the external forces over a step from `old` to `new`, J: F·Δx and
    /// T·(ω_old + ω_new)/2 Δt.
    pub(super) fn external_work(&self, old: &ParticleState, new: &ParticleState) -> f64 {
        let dt = self.state.dt;
        self.state
            .particles
            .external
            .iter()
            .enumerate()
            .map(|(k, (f, t))| f.dot(&(new.position[k] - old.position[k])) + t.dot(&(old.angular_velocity[k] + new.angular_velocity[k])) * (0.5 * dt))
            .sum()
    }
}
