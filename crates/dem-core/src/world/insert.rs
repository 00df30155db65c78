//! What enters the world: particles and walls, each checked against what is there before
//! anything changes (a new particle against the walls and the other particles, a new wall
//! against the particles), with the limits of radius and size range that keep a scene runnable.

use super::*;

/// Default of [`Simulation::set_max_insert_overlap`].
pub const MAX_INSERT_OVERLAP: f64 = 0.05;

/// The smallest radius a particle may have, m: a 1 nm sphere is a few atoms across (the scale
/// invariance tests run 5 nm spheres); a radius such as 1e-100 m made every step diverge.
pub const MIN_RADIUS: f64 = 1e-9;

/// The largest ratio of the largest to the smallest radius in one simulation: the smallest
/// sphere sets the time step (∝ R) and the largest the neighbour cells (∝ R), so a bed's cost
/// grows with the cube of the ratio. A few huge spheres standing in for walls (10⁵ in the
/// tests) still run; past 10⁶ nothing does.
pub const MAX_SIZE_RATIO: f64 = 1e6;

/// Refuses radii whose largest-to-smallest ratio exceeds [`MAX_SIZE_RATIO`].
fn check_size_ratio(radii: impl Iterator<Item = f64>) -> Result<()> {
    let (lo, hi) = radii.fold((f64::INFINITY, 0.0f64), |(lo, hi), r| (lo.min(r), hi.max(r)));
    if hi > MAX_SIZE_RATIO * lo {
        return Err(DemError::param(
            "radii",
            format!("from {lo:e} to {hi:e} m"),
            format!(
                "span a ratio of {:.3e}, above {MAX_SIZE_RATIO:e}: the smallest sets the time step and the largest the neighbour cells, so such a scene cannot be run (model the large body as a wall)",
                hi / lo
            ),
        ));
    }
    Ok(())
}

/// A valid insertion overlap limit (≥ 0; ∞ disables the check).
pub(super) fn overlap_limit(fraction: f64) -> Result<f64> {
    if fraction.is_nan() || fraction < 0.0 {
        return Err(DemError::param("max_overlap", fraction, "must be >= 0 (inf disables the check)"));
    }
    Ok(fraction)
}

impl Simulation {
    /// The largest overlap a new particle may have with another particle or a wall, as a
    /// fraction of the smaller radius (default [`MAX_INSERT_OVERLAP`]; ∞ disables the check).
    /// A larger overlap would launch the particles apart when the run starts.
    pub fn set_max_insert_overlap(&mut self, fraction: f64) -> Result<()> {
        self.state.max_insert_overlap = Some(overlap_limit(fraction)?);
        Ok(())
    }

    /// See [`Simulation::set_max_insert_overlap`].
    pub fn max_insert_overlap(&self) -> f64 {
        self.state.max_insert_overlap.unwrap_or(MAX_INSERT_OVERLAP)
    }

    /// Refuses new particles that overlap a wall, an existing particle or each other by more
    /// than the insertion limit: the first offender is named with its overlap.
    fn check_insertion(&self, new: &[NewParticle], limit: f64) -> Result<()> {
        if !limit.is_finite() || new.is_empty() {
            return Ok(());
        }
        let refuse = |k: usize, what: String, overlap: f64, r: f64| {
            DemError::param(
                "positions",
                format!("row {k}"),
                format!(
                    "the new particle overlaps {what} by {overlap:.3e} m = {:.1} % of the smaller radius (max_overlap = {:.1} %); \
                     it would be launched when the run starts. Move it, or raise max_overlap if the overlap is intended",
                    100.0 * overlap / r,
                    100.0 * limit
                ),
            )
        };
        let mut scratch = Vec::new();
        for (k, p) in new.iter().enumerate() {
            for (w, wall) in self.state.walls.iter().enumerate() {
                scratch.clear();
                wall.contacts(&p.position, p.radius, &mut scratch);
                if let Some((_, c)) = scratch.iter().find(|(_, c)| c.overlap > limit * p.radius) {
                    return Err(refuse(k, format!("wall {w}"), c.overlap, p.radius));
                }
            }
        }
        // The overlapping pairs of old and new particles together (the broad phase's cell list),
        // of which those with a new particle count; the lowest new row is named.
        let old = &self.state.particles;
        let n_old = old.len();
        let pos: Vec<Vec3> = old.state.position.iter().copied().chain(new.iter().map(|p| p.position)).collect();
        let rad: Vec<f64> = old.radius.iter().copied().chain(new.iter().map(|p| p.radius)).collect();
        let mut pairs = Vec::new();
        let periodic = &self.state.periodic;
        crate::broad_phase::CellList::default().overlapping_pairs_periodic(&pos, &rad, periodic, &mut pairs)?;
        let overlap = |k: usize, o: usize| rad[k] + rad[o] - (periodic.image(&pos[k], &pos[o]) - pos[k]).norm();
        let worst =
            pairs.iter().map(|&(a, b)| (a.max(b) as usize, a.min(b) as usize)).filter(|&(k, o)| k >= n_old && overlap(k, o) > limit * rad[k].min(rad[o])).min();
        if let Some((k, o)) = worst {
            let what = if o < n_old { format!("particle {}", old.id[o].0) } else { format!("new row {}", o - n_old) };
            return Err(refuse(k - n_old, what, overlap(k, o), rad[k].min(rad[o])));
        }
        Ok(())
    }

    /// Adds spheres of one material; all are checked before any is added (values, and overlaps
    /// against [`Simulation::set_max_insert_overlap`]).
    pub fn add_particles(&mut self, new: &[NewParticle], material: MaterialId) -> Result<Vec<ParticleId>> {
        self.add_particles_with_overlap(new, material, self.max_insert_overlap())
    }

    /// [`Simulation::add_particles`] with this call's own overlap limit (fraction of the smaller
    /// radius; ∞ disables the check).
    pub fn add_particles_with_overlap(&mut self, new: &[NewParticle], material: MaterialId, max_overlap: f64) -> Result<Vec<ParticleId>> {
        overlap_limit(max_overlap)?;
        let mat = *self.state.materials.get(material, "material")?;
        if mat.is_rigid() {
            return Err(DemError::param("material", material.0, "is rigid (youngs_modulus = inf); rigid materials are for walls only"));
        }
        for (k, p) in new.iter().enumerate() {
            // Each complaint names the row of the batch.
            let row = |e: DemError| match e {
                DemError::Parameter { name, value, reason } => DemError::Parameter { name, value: format!("{value} (row {k})"), reason },
                other => other,
            };
            positive("radii", p.radius).map_err(row)?;
            if p.radius < MIN_RADIUS {
                return Err(row(DemError::param(
                    "radii",
                    format!("{:e}", p.radius),
                    format!("must be at least {MIN_RADIUS:e} m: below it a sphere is a few atoms across and contact mechanics does not apply"),
                )));
            }
            finite3("positions", &p.position).map_err(row)?;
            finite3("velocities", &p.velocity).map_err(row)?;
            finite3("angular_velocities", &p.angular_velocity).map_err(row)?;
        }
        check_size_ratio(self.state.particles.radius.iter().copied().chain(new.iter().map(|p| p.radius)))?;
        // With periodic axes a particle placed outside the span enters it at its image (the
        // periods crossed are its image flags: its unwrapped position is where it was placed).
        let (owned, images): (Vec<NewParticle>, Vec<[i32; 3]>) = if self.state.periodic.active() {
            new.iter()
                .map(|p| {
                    let (position, img) = self.wrapped(&p.position);
                    (NewParticle { position, ..*p }, img)
                })
                .unzip()
        } else {
            (Vec::new(), Vec::new())
        };
        let new = if self.state.periodic.active() { &owned[..] } else { new };
        self.state.particles.try_reserve(new.len())?;
        self.check_insertion(new, max_overlap)?;
        self.state.list.invalidate();
        self.state.ready = false;
        let n0 = self.state.particles.len();
        let ids = new.iter().map(|p| self.state.particles.push(p, mat.density, material)).collect();
        if let Some(img) = &mut self.state.particles.image {
            img[n0..].copy_from_slice(&images);
        }
        Ok(ids)
    }

    /// Adds a wall of any shape with a prescribed motion, refusing it where it overlaps a
    /// particle by more than the insertion limit ([`Simulation::max_insert_overlap`]), as new
    /// particles are refused over walls.
    pub fn add_wall(&mut self, shape: WallShape, material: MaterialId, motion: Motion) -> Result<WallId> {
        self.add_wall_with_overlap(shape, material, motion, self.max_insert_overlap())
    }

    /// [`Simulation::add_wall`] with the overlap limit given (a fraction of the radius; ∞
    /// disables the check).
    pub fn add_wall_with_overlap(&mut self, shape: WallShape, material: MaterialId, motion: Motion, max_overlap: f64) -> Result<WallId> {
        overlap_limit(max_overlap)?;
        self.state.materials.get(material, "material")?;
        let wall = Wall::new(shape, material, motion);
        self.check_wall_over_particles(&wall, max_overlap)?;
        self.state.walls.push(wall);
        self.state.ready = false;
        Ok(WallId(self.state.walls.len() as u32 - 1))
    }

    /// Refuses a new wall that overlaps a particle by more than `limit` of its radius, naming
    /// the particle of lowest id among those that do.
    fn check_wall_over_particles(&self, wall: &Wall, limit: f64) -> Result<()> {
        if !limit.is_finite() {
            return Ok(());
        }
        let p = &self.state.particles;
        let mut found = Vec::new();
        let worst = (0..p.len())
            .filter_map(|k| {
                found.clear();
                wall.contacts(&p.state.position[k], p.radius[k], &mut found);
                let deepest = found.iter().map(|(_, c)| c.overlap).fold(0.0, f64::max);
                (deepest > limit * p.radius[k]).then_some((p.id[k].0, deepest, p.radius[k]))
            })
            .min_by_key(|w| w.0);
        if let Some((id, overlap, r)) = worst {
            let kind = match wall.shape {
                WallShape::Plane(_) => "plane",
                WallShape::Box(_) => "box",
                WallShape::Mesh(_) => "mesh",
            };
            return Err(DemError::param(
                "wall",
                format!("new {kind} {}", self.state.walls.len()),
                format!(
                    "overlaps particle {id} by {overlap:.3e} m = {:.1} % of its radius (max_overlap = {:.1} %); it would launch the particle when \
                     the run starts. Move the wall, remove the particles first, or raise max_overlap if the overlap is intended",
                    100.0 * overlap / r,
                    100.0 * limit
                ),
            ));
        }
        Ok(())
    }

    /// Adds an infinite plane wall.
    pub fn add_plane(&mut self, plane: Plane, material: MaterialId) -> Result<WallId> {
        self.add_wall(WallShape::Plane(plane), material, Motion::default())
    }

    /// Adds an axis-aligned box wall.
    pub fn add_box(&mut self, b: AabbBox, material: MaterialId, motion: Motion) -> Result<WallId> {
        self.add_wall(WallShape::Box(b), material, motion)
    }

    /// Adds a triangle-mesh wall; returns its id and what the mesh builder merged or dropped.
    pub fn add_mesh(&mut self, vertices: &[Vec3], triangles: &[[u32; 3]], material: MaterialId, motion: Motion, what: &str) -> Result<(WallId, MeshReport)> {
        self.add_mesh_with_overlap(vertices, triangles, material, motion, what, self.max_insert_overlap())
    }

    /// [`Simulation::add_mesh`] with the overlap limit of [`Simulation::add_wall_with_overlap`].
    pub fn add_mesh_with_overlap(
        &mut self,
        vertices: &[Vec3],
        triangles: &[[u32; 3]],
        material: MaterialId,
        motion: Motion,
        what: &str,
        max_overlap: f64,
    ) -> Result<(WallId, MeshReport)> {
        self.state.materials.get(material, "material")?;
        let (mesh, report) = MeshShape::new(vertices, triangles, what)?;
        Ok((self.add_wall_with_overlap(WallShape::Mesh(mesh), material, motion, max_overlap)?, report))
    }
}
