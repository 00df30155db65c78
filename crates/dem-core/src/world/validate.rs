//! What a state read from a checkpoint must satisfy before the engine touches it.
//!
//! A checkpoint's checksum catches a damaged file; this catches a state that decodes but
//! could not have been written by the engine (a hand-made or foreign file, a bug in an older
//! writer): every length agrees with the particle count, every index is in range, every value
//! is finite and every coefficient passes the check its constructor makes. Each new piece of
//! state brings its check here.

use super::*;
use crate::math::{finite, finite_pose};
use crate::walls::{Rotate, Translate};

/// The first violation, described.
type Check = std::result::Result<(), String>;

fn all_finite(what: &str, v: &[Vec3]) -> Check {
    match v.iter().position(|x| !finite(x)) {
        Some(k) => Err(format!("{what} of row {k} is not finite")),
        None => Ok(()),
    }
}

fn all_positive(what: &str, v: &[f64]) -> Check {
    match v.iter().position(|&x| !(x.is_finite() && x > 0.0)) {
        Some(k) => Err(format!("{what} of row {k} is {} (must be finite and > 0)", v[k])),
        None => Ok(()),
    }
}

/// Whether the contacts' histories are of model `R`.
fn holds<R: RollingModel>(c: &PairContacts) -> bool {
    <R::History as Stored>::get(&c.history).is_some()
}

fn engine(e: DemError) -> String {
    e.to_string()
}

impl Simulation {
    /// Checks the invariants of a decoded state (see the module documentation).
    pub(super) fn validate(&self) -> Check {
        positive("dt", self.state.dt).map_err(engine)?;
        if !finite(&self.state.gravity) || !self.state.time.is_finite() {
            return Err("gravity or time is not finite".into());
        }
        let n_mat = self.state.materials.len();
        for (id, m) in self.state.materials.iter() {
            Material::new(m.density, m.youngs_modulus, m.poisson_ratio).map_err(|e| format!("material {}: {e}", id.0))?;
        }
        for ((a, b), p) in self.state.interactions.iter() {
            if a.0 as usize >= n_mat || b.0 as usize >= n_mat {
                return Err(format!("an interaction of materials ({}, {}) with {n_mat} materials", a.0, b.0));
            }
            InteractionParams::new(p.restitution, p.sliding_friction, p.normal, p.no_tension, p.rolling)
                .and_then(|q| q.with_cohesion(p.cohesion))
                .and_then(|_| p.rolling.check())
                .map_err(|e| format!("interaction ({}, {}): {e}", a.0, b.0))?;
        }
        for (k, sink) in self.state.sinks.iter().enumerate() {
            if sink.region.checked().is_err() || sink.every == 0 || sink.log.iter().any(|e| !(e.time.is_finite() && e.mass.is_finite())) {
                return Err(format!("sink {k}: {sink:?}"));
            }
        }
        for (k, src) in self.state.sources.iter().enumerate() {
            let (Rate::Count(q) | Rate::Mass(q)) = src.rate;
            let sizes_ok = !src.sizes.radius.is_empty()
                && src.sizes.radius.len() == src.sizes.weight.len()
                && src.sizes.radius.iter().all(|r| r.is_finite() && *r > 0.0)
                && src.sizes.weight.iter().all(|w| w.is_finite() && *w >= 0.0);
            if src.region.checked().is_err() || !sizes_ok || !(q.is_finite() && q > 0.0) || src.every == 0 || src.material.0 as usize >= n_mat {
                return Err(format!("source {k}: {src:?}"));
            }
        }
        self.validate_particles(n_mat)?;
        self.validate_walls(n_mat)?;
        let n = self.state.particles.len();
        self.state.list.check(n, self.state.walls.len())?;
        self.validate_contacts(n)?;
        if let Some(f) = self.state.max_insert_overlap {
            overlap_limit(f).map_err(engine)?;
        }
        if let Some(s) = self.state.skin {
            if !(s.is_finite() && s > 0.0 && s <= 10.0) {
                return Err(format!("skin {s}"));
            }
        }
        if self.state.ready {
            // A state saved ready to step skips `prepare`: its rolling kind and histories must be
            // the ones `prepare` would have made.
            let kind = self.rolling_kind_of().map_err(engine)?;
            if kind != self.state.rolling_kind {
                return Err(format!("rolling kind {:?}, but the interactions make {kind:?}", self.state.rolling_kind));
            }
            let fits = with_model!(kind.unwrap_or(RollingKind::None), R => holds::<R>(&self.state.pair_contacts));
            if !fits {
                return Err("the contacts' histories are not of the rolling model in use".into());
            }
        }
        Ok(())
    }

    fn validate_particles(&self, n_mat: usize) -> Check {
        let p = &self.state.particles;
        let n = p.len();
        let s = &p.state;
        let lengths = [p.radius.len(), p.mass.len(), p.inertia.len(), p.material.len(), s.position.len(), s.velocity.len(), s.angular_velocity.len()];
        if lengths.iter().any(|&l| l != n) || !(s.force.len() == n || s.force.is_empty()) || s.torque.len() != s.force.len() {
            return Err(format!("particle arrays of different lengths ({n} ids, {lengths:?}, {} forces)", s.force.len()));
        }
        all_positive("radius", &p.radius)?;
        all_positive("mass", &p.mass)?;
        all_positive("inertia", &p.inertia)?;
        if let Some(k) = p.material.iter().position(|m| m.0 as usize >= n_mat) {
            return Err(format!("material {} of row {k} with {n_mat} materials", p.material[k].0));
        }
        if !(p.frozen.is_empty() || p.frozen.len() == n) || !(p.external.is_empty() || p.external.len() == n) {
            return Err(format!("{} frozen flags and {} external forces for {n} particles", p.frozen.len(), p.external.len()));
        }
        match (&p.image, self.state.periodic.active()) {
            (Some(img), true) if img.len() == n => {}
            (None, false) => {}
            (img, on) => {
                return Err(format!(
                    "{} image flags for {n} particles with periodic axes {}",
                    img.as_ref().map_or(0, |i| i.len()),
                    if on { "on" } else { "off" }
                ))
            }
        }
        for k in 0..3 {
            if let Some((lo, hi)) = self.state.periodic.span(k) {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(format!("periodic span [{lo}, {hi}) along axis {k}"));
                }
            }
        }
        if let Some(k) = p.external.iter().position(|(f, t)| !(finite(f) && finite(t))) {
            return Err(format!("the external force of row {k} is not finite"));
        }
        all_finite("position", &s.position)?;
        all_finite("velocity", &s.velocity)?;
        all_finite("angular velocity", &s.angular_velocity)?;
        all_finite("force", &s.force)?;
        all_finite("torque", &s.torque)?;
        let mut ids: Vec<u64> = p.id.iter().map(|i| i.0).collect();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("particle id {} appears twice", w[0]));
        }
        if ids.last().is_some_and(|&last| last >= p.next_id()) {
            return Err(format!("particle id {} at or beyond the next id {}", ids[n - 1], p.next_id()));
        }
        Ok(())
    }

    fn validate_walls(&self, n_mat: usize) -> Check {
        for (w, wall) in self.state.walls.iter().enumerate() {
            let bad = |why: String| format!("wall {w}: {why}");
            if wall.material.0 as usize >= n_mat {
                return Err(bad(format!("material {} with {n_mat} materials", wall.material.0)));
            }
            match &wall.shape {
                WallShape::Plane(pl) => {
                    let fresh = Plane::new(pl.point, pl.normal).map_err(|e| bad(e.to_string()))?;
                    if (fresh.normal - pl.normal).norm() > 1e-12 {
                        return Err(bad("plane normal is not a unit vector".into()));
                    }
                }
                WallShape::Box(b) => {
                    AabbBox::new(b.lo, b.hi, b.inside).map_err(|e| bad(e.to_string()))?;
                }
                WallShape::Mesh(m) => m.check().map_err(bad)?,
            }
            for t in &wall.motion.translations {
                Translate::new(t.velocity, t.start, t.stop).map_err(|e| bad(e.to_string()))?;
            }
            for r in &wall.motion.rotations {
                Rotate::new(r.point, r.axis, r.omega, r.start, r.stop).map_err(|e| bad(e.to_string()))?;
            }
            if !finite_pose(&wall.pose) || !finite(&wall.force) || !finite(&wall.torque) {
                return Err(bad("non-finite pose or load".into()));
            }
        }
        Ok(())
    }

    fn validate_contacts(&self, n: usize) -> Check {
        let c = &self.state.pair_contacts;
        if c.history.len() != c.pair.len() {
            return Err(format!("{} pair contacts with {} histories", c.pair.len(), c.history.len()));
        }
        let pairs = self.state.list.pairs.len();
        if let Some(k) = c.pair.iter().position(|&p| p != NONE && p as usize >= pairs) {
            return Err(format!("pair contact {k} refers to list entry {} of {pairs}", c.pair[k]));
        }
        if (0..c.history.len()).any(|k| !finite(&c.history.get(k).0.spring)) {
            return Err("a tangential spring is not finite".into());
        }
        if !(self.state.pair_forces.is_empty() || self.state.pair_forces.len() == c.pair.len()) {
            return Err(format!("{} pair forces for {} pair contacts", self.state.pair_forces.len(), c.pair.len()));
        }
        if !(self.state.wall_blocks.is_empty() || self.state.wall_blocks.len() == n.div_ceil(WALL_BLOCK)) {
            return Err(format!("{} wall blocks for {n} particles", self.state.wall_blocks.len()));
        }
        for (b, block) in self.state.wall_blocks.iter().enumerate() {
            let rows = b * WALL_BLOCK..((b + 1) * WALL_BLOCK).min(n);
            for r in &block.records {
                if !rows.contains(&(r.a as usize)) || r.w as usize >= self.state.walls.len() {
                    return Err(format!("a wall contact of particle row {} with wall {} in block {b}", r.a, r.w));
                }
                if !(r.overlap.is_finite() && finite(&r.normal) && finite(&r.point) && finite(&r.history.tangential.spring)) {
                    return Err(format!("a wall contact of particle row {} is not finite", r.a));
                }
            }
        }
        if !self.state.ledger.is_finite() {
            return Err("the energy ledger is not finite".into());
        }
        Ok(())
    }
}
