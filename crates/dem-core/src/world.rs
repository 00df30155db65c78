//! The simulation: data sets, the force pipeline and the integrator loop.

use crate::contact::lanes::{Simd, F, W};
use crate::contact::pair::{self, PairBodies};
use crate::contact::rolling::{self, AnyRolling, Bodies, NoRolling, RollingKind, RollingModel, Stored};
use crate::contact::tangential::mindlin::TangentialHistory;
use crate::contact::{self, ContactForces, ContactHistory, ContactInput, PairParams};
use crate::energy::{ContactEnergy, Energy, EnergyLedger};
use crate::error::{positive, DemError, Result};
use crate::integrator::{self, HalfStep, HalfStepOptions};
use crate::interaction::{CompiledInteractions, InteractionParams, InteractionTable};
use crate::material::{Material, MaterialId, MaterialSet};
use crate::math::Vec3;
use crate::neighbors::{reserve_headroom, NeighborList, PairContacts, PairForces, WallBlock, WallForces, WallRecord, NONE, WALL_BLOCK};
use crate::particles::{NewParticle, ParticleId, ParticleSet, ParticleState};
use crate::real::{Coef, Mask, Real, Vector};
use crate::team::{piece_range, Disjoint, Team};
use crate::timestep::{suggest_dt, DtSuggestion};
use crate::walls::{AabbBox, MeshReport, MeshShape, Motion, Plane, Wall, WallId, WallShape};
use rayon::prelude::*;
use std::mem::MaybeUninit;
use std::sync::{Arc, OnceLock};

mod checkpoint;
mod timings;
mod workspace;

use timings::Lap;
pub use timings::Timings;
use workspace::Workspace;

/// Runs `$body` with `$R` the marker type of rolling kind `$kind` (the one place that maps
/// the runtime kind to the generic force loop).
macro_rules! with_model {
    ($kind:expr, $R:ident => $body:expr) => {
        match $kind {
            RollingKind::None => {
                type $R = NoRolling;
                $body
            }
            RollingKind::A => {
                type $R = rolling::type_a::TypeA;
                $body
            }
            RollingKind::B => {
                type $R = rolling::type_b::TypeB;
                $body
            }
            RollingKind::C => {
                type $R = rolling::type_c::TypeC;
                $body
            }
            RollingKind::CModified => {
                type $R = rolling::type_c_modified::TypeCModified;
                $body
            }
            RollingKind::D => {
                type $R = rolling::type_d::TypeD;
                $body
            }
            RollingKind::E => {
                type $R = rolling::type_e::TypeE;
                $body
            }
            RollingKind::F => {
                type $R = rolling::type_f::TypeF;
                $body
            }
            RollingKind::Mixed => {
                type $R = AnyRolling;
                $body
            }
        }
    };
}

// (Declared after `with_model!`, which they use.)
mod balance;
mod force;
mod pairs;
mod step;
mod validate;
mod walls;

use balance::PieceBalance;
use force::ForceContext;
pub use pairs::SIMD_DISPATCH;
use pairs::{Kinematics, Replays};

/// Converts the accepted pair histories to the type of rolling kind `kind` (after the
/// interactions changed; a rolling state of another model starts afresh).
fn relayout(c: &mut PairContacts, kind: RollingKind) {
    with_model!(kind, R => relayout_to::<R>(c))
}

fn relayout_to<R: RollingModel>(c: &mut PairContacts) {
    if <R::History as Stored>::get(&c.history).is_none() {
        let v: Vec<(TangentialHistory, R::History)> = (0..c.history.len())
            .map(|k| {
                let (t, r) = c.history.get(k);
                (t, R::load(&r))
            })
            .collect();
        *<R::History as Stored>::get_mut(&mut c.history) = v;
    }
}

/// The other side of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Partner {
    /// Another particle.
    Particle(ParticleId),
    /// A wall, and which of the particle's contacts with it (0 for planes; the face for boxes;
    /// matched by normal direction for meshes).
    Wall(WallId, u8),
}

/// One active contact as seen in the last force evaluation. Forces act on particle `i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    /// The particle the forces act on (the smaller id for particle pairs).
    pub i: ParticleId,
    /// Its partner (receives the opposite force).
    pub j: Partner,
    /// Overlap δ, m.
    pub overlap: f64,
    /// Unit normal from j to i.
    pub normal: Vec3,
    /// Contact point x_c, m.
    pub point: Vec3,
    /// Forces and torques (at a wall, the j side holds the reaction of the rolling torque).
    pub forces: ContactForces,
    /// History after this evaluation.
    pub history: ContactHistory,
}

/// Geometry of a particle pair: (overlap, unit normal from j to i, contact point), or `None`
/// when they do not touch ([`contact::pair::geometry`]).
#[inline]
fn pair_geometry(xi: &Vec3, xj: &Vec3, ri: f64, rj: f64) -> Option<(f64, Vec3, Vec3)> {
    let (touching, overlap, n, point) = pair::geometry::<f64>(xi, xj, ri, rj, pair::distance::<f64>(xi, xj));
    touching.then_some((overlap, n, point))
}

/// A discrete element simulation of spheres.
///
/// Its fields are the state a checkpoint saves ([`Simulation::save`]); what a step computes
/// into and throws away is apart, in one workspace that is never saved.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Simulation {
    dt: f64,
    gravity: Vec3,
    time: f64,
    steps: u64,
    materials: MaterialSet,
    interactions: InteractionTable,
    particles: ParticleSet,
    walls: Vec<Wall>,
    /// Verlet list, pair slots and wall candidates.
    list: NeighborList,
    /// Particle-pair contacts of the last accepted evaluation.
    pair_contacts: PairContacts,
    /// Forces of the pair contacts of the latest evaluation: one buffer, aligned with
    /// `pair_contacts` once the evaluation is accepted (a failed step re-evaluates the accepted
    /// state, see [`Simulation::recover`]). Empty while `pair_forces_off`.
    pair_forces: Vec<PairForces>,
    /// Whether the force loop skips writing `pair_forces` (see [`Simulation::set_keep_pair_forces`]).
    pair_forces_off: bool,
    /// Wall contacts of the last accepted evaluation, in blocks of particles.
    wall_blocks: Vec<WallBlock>,
    ready: bool,
    rolling_kind: Option<RollingKind>,
    /// Whether the energy ledger is kept (see [`crate::energy`]).
    track_energy: bool,
    ledger: EnergyLedger,
    /// Largest overlap a new particle may have, as a fraction of the smaller radius.
    max_insert_overlap: Option<f64>,
    /// Steps between spatial re-orderings of the particles (0: never); see
    /// [`Simulation::set_sort_every`].
    sort_every: Option<u64>,
    /// The neighbour list's skin as a fraction of the smallest radius (None: [`SKIN`]); see
    /// [`Simulation::set_skin`].
    skin: Option<f64>,
    #[serde(skip)]
    work: Workspace,
}

/// Default of [`Simulation::set_skin`]: the skin is 0.2 of the smallest radius.
pub const SKIN: f64 = 0.2;

/// Default of [`Simulation::set_sort_every`] (LAMMPS' `atom_modify sort` default is 1000 steps too).
pub const SORT_EVERY: u64 = 1000;

/// Fewer particles than this are never re-ordered (they fit in the caches in any order).
const SORT_MIN_PARTICLES: usize = 2048;

/// Blocks of [`WALL_BLOCK`] particles per piece of the wall pass and of the sums' pass.
const BLOCKS_PER_PIECE: usize = 4;

/// Pieces the pair list is cut into for the parallel contact test and numbering.
const TEST_PIECES: usize = 64;

/// Pieces of the contact loop per thread, and at most (see [`ForceContext::evaluate_pairs`]).
/// One per thread: every boundary between pieces makes about a layer of particles' contacts
/// replays, pushed by the pair loop and added in the sums' pass (settled 10 000 bed, 2 threads,
/// 3000 steps, 3 rounds: one piece per thread 1.75–1.93 s, two 1.83–1.95 s, four 2.01–2.04 s;
/// the wall pieces that run behind the pair pieces do the balancing that more pieces would).
const PIECES_PER_THREAD: usize = 1;
const MAX_PIECES: usize = 64;

/// The most threads a simulation may run on: 4 × the cores (more only add switching; a typo such
/// as 10⁶ would start OS threads until the system refuses).
pub fn max_threads() -> usize {
    4 * std::thread::available_parallelism().map_or(1, |c| c.get())
}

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
fn overlap_limit(fraction: f64) -> Result<f64> {
    if fraction.is_nan() || fraction < 0.0 {
        return Err(DemError::param("max_overlap", fraction, "must be >= 0 (inf disables the check)"));
    }
    Ok(fraction)
}

fn finite3(name: &str, v: &Vec3) -> Result<()> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(DemError::param(name, format!("[{}, {}, {}]", v.x, v.y, v.z), "must be finite"))
    }
}

impl Simulation {
    /// A new, empty simulation with time step `dt` (s) and gravity (m/s²).
    pub fn new(dt: f64, gravity: Vec3) -> Result<Self> {
        positive("dt", dt)?;
        finite3("gravity", &gravity)?;
        Ok(Simulation { dt, gravity, ..Default::default() })
    }

    /// Runs the force loops on a pool of `threads` threads (`None`: rayon's global pool, all
    /// cores). Results are bit-identical for any thread count.
    pub fn set_threads(&mut self, threads: Option<usize>) -> Result<()> {
        self.work.pool = match threads {
            None => None,
            Some(0) => return Err(DemError::param("threads", 0, "must be >= 1 (or None for all cores)")),
            Some(n) if n > max_threads() => {
                let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
                return Err(DemError::param("threads", n, format!("must be at most {} (4 × the {cores} cores of this machine)", max_threads())));
            }
            Some(n) => Some(Arc::new(rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| DemError::param("threads", n, e.to_string()))?)),
        };
        Ok(())
    }

    /// Number of threads the force loops run on.
    pub fn threads(&self) -> usize {
        self.work.pool.as_ref().map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
    }

    /// Adds a material and returns its id.
    pub fn add_material(&mut self, m: Material) -> MaterialId {
        self.ready = false;
        self.materials.insert(m)
    }

    /// Sets the interaction of two materials (order does not matter).
    pub fn set_interaction(&mut self, a: MaterialId, b: MaterialId, p: InteractionParams) -> Result<()> {
        self.materials.get(a, "m1")?;
        self.materials.get(b, "m2")?;
        self.interactions.set(a, b, p);
        self.ready = false;
        Ok(())
    }

    /// The largest overlap a new particle may have with another particle or a wall, as a
    /// fraction of the smaller radius (default [`MAX_INSERT_OVERLAP`]; ∞ disables the check).
    /// A larger overlap would launch the particles apart when the run starts.
    pub fn set_max_insert_overlap(&mut self, fraction: f64) -> Result<()> {
        self.max_insert_overlap = Some(overlap_limit(fraction)?);
        Ok(())
    }

    /// Re-orders the particles in memory by their cell in space every `steps` steps (0: never;
    /// default [`SORT_EVERY`]; beds of fewer than 2048 particles are left as they are), so that
    /// neighbours in space are neighbours in memory: the force loop then reads the caches, not
    /// main memory. Ids stay the same and histories follow; array indices of
    /// [`Simulation::particles`] change (the Python accessors return rows in id order).
    pub fn set_sort_every(&mut self, steps: u64) {
        self.sort_every = Some(steps);
    }

    /// See [`Simulation::set_sort_every`].
    pub fn sort_every(&self) -> u64 {
        self.sort_every.unwrap_or(SORT_EVERY)
    }

    /// Sets the neighbour list's skin to `fraction` of the smallest particle radius (default
    /// [`SKIN`], the skin of the peers benchmark's decks). The list holds every pair closer than
    /// R_a + R_b + skin and is rebuilt once something has moved more than half the skin, so a
    /// larger skin means fewer rebuilds and more candidate pairs to test each step. Beds of a
    /// wide size range, where the smallest radius sets the skin for all, may gain from a larger
    /// one (see `benchmarks/polydisperse.py`). The physics does not depend on it: no contact
    /// starts unseen for any skin. Takes effect at the next step (the list is rebuilt).
    pub fn set_skin(&mut self, fraction: f64) -> Result<()> {
        if !(fraction.is_finite() && fraction > 0.0 && fraction <= 10.0) {
            return Err(DemError::param("skin", fraction, "must be a fraction of the smallest radius in (0, 10]"));
        }
        self.skin = Some(fraction);
        self.list.invalidate();
        Ok(())
    }

    /// See [`Simulation::set_skin`].
    pub fn skin(&self) -> f64 {
        self.skin.unwrap_or(SKIN)
    }

    /// Re-orders the particles by cell (see [`Simulation::set_sort_every`]) between steps: the
    /// particle arrays, the list's pairs and the accepted wall contacts are renumbered (the
    /// list is rebuilt at the next evaluation); the accepted pair contacts refer to list
    /// entries and need nothing. Returns whether the order changed.
    fn sort_particles(&mut self) -> bool {
        let p = &mut self.particles;
        let mut order = Vec::with_capacity(p.len());
        self.list.spatial_order(&p.state.position, &p.radius, &mut order);
        if order.iter().enumerate().all(|(k, &o)| k == o as usize) {
            return false;
        }
        let mut new_index = vec![0u32; order.len()];
        for (k, &o) in order.iter().enumerate() {
            new_index[o as usize] = k as u32;
        }
        p.permute(&order);
        self.list.renumber(&new_index);
        // Wall contacts are kept in blocks by particle, sorted: renumber, re-sort (stably, so a
        // particle's contacts keep their order), re-block.
        let mut records: Vec<WallRecord> = self.wall_blocks.iter_mut().flat_map(|b| b.records.drain(..)).collect();
        for r in &mut records {
            r.a = new_index[r.a as usize];
        }
        records.sort_by_key(|r| r.a);
        for b in &mut self.wall_blocks {
            b.records.clear();
        }
        for r in records {
            self.wall_blocks[r.a as usize / WALL_BLOCK].records.push(r);
        }
        true
    }

    /// See [`Simulation::set_max_insert_overlap`].
    pub fn max_insert_overlap(&self) -> f64 {
        self.max_insert_overlap.unwrap_or(MAX_INSERT_OVERLAP)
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
            for (w, wall) in self.walls.iter().enumerate() {
                scratch.clear();
                wall.contacts(&p.position, p.radius, &mut scratch);
                if let Some((_, c)) = scratch.iter().find(|(_, c)| c.overlap > limit * p.radius) {
                    return Err(refuse(k, format!("wall {w}"), c.overlap, p.radius));
                }
            }
        }
        // The overlapping pairs of old and new particles together (the broad phase's cell list),
        // of which those with a new particle count; the lowest new row is named.
        let old = &self.particles;
        let n_old = old.len();
        let pos: Vec<Vec3> = old.state.position.iter().copied().chain(new.iter().map(|p| p.position)).collect();
        let rad: Vec<f64> = old.radius.iter().copied().chain(new.iter().map(|p| p.radius)).collect();
        let mut pairs = Vec::new();
        crate::broad_phase::CellList::default().overlapping_pairs(&pos, &rad, &mut pairs)?;
        let worst = pairs
            .iter()
            .map(|&(a, b)| (a.max(b) as usize, a.min(b) as usize))
            .filter(|&(k, o)| k >= n_old && rad[k] + rad[o] - (pos[k] - pos[o]).norm() > limit * rad[k].min(rad[o]))
            .min();
        if let Some((k, o)) = worst {
            let what = if o < n_old { format!("particle {}", old.id[o].0) } else { format!("new row {}", o - n_old) };
            return Err(refuse(k - n_old, what, rad[k] + rad[o] - (pos[k] - pos[o]).norm(), rad[k].min(rad[o])));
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
        let mat = *self.materials.get(material, "material")?;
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
        check_size_ratio(self.particles.radius.iter().copied().chain(new.iter().map(|p| p.radius)))?;
        self.particles.try_reserve(new.len())?;
        self.check_insertion(new, max_overlap)?;
        self.list.invalidate();
        self.ready = false;
        Ok(new.iter().map(|p| self.particles.push(p, mat.density, material)).collect())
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
        self.materials.get(material, "material")?;
        let wall = Wall::new(shape, material, motion);
        self.check_wall_over_particles(&wall, max_overlap)?;
        self.walls.push(wall);
        self.ready = false;
        Ok(WallId(self.walls.len() as u32 - 1))
    }

    /// Refuses a new wall that overlaps a particle by more than `limit` of its radius, naming
    /// the particle of lowest id among those that do.
    fn check_wall_over_particles(&self, wall: &Wall, limit: f64) -> Result<()> {
        if !limit.is_finite() {
            return Ok(());
        }
        let p = &self.particles;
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
                format!("new {kind} {}", self.walls.len()),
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
        self.materials.get(material, "material")?;
        let (mesh, report) = MeshShape::new(vertices, triangles, what)?;
        Ok((self.add_wall_with_overlap(WallShape::Mesh(mesh), material, motion, max_overlap)?, report))
    }

    /// Replaces the prescribed motion of wall `w` (from the current time on; its pose is kept).
    pub fn set_wall_motion(&mut self, w: WallId, motion: Motion) -> Result<()> {
        self.wall(w)?;
        self.walls[w.0 as usize].motion = motion;
        Ok(())
    }

    /// Force the particles exert on wall `w` in the last evaluation, N.
    pub fn wall_force(&self, w: WallId) -> Result<Vec3> {
        Ok(self.wall(w)?.force)
    }

    /// Torque of those forces about `about`, N·m.
    pub fn wall_torque(&self, w: WallId, about: Vec3) -> Result<Vec3> {
        let wall = self.wall(w)?;
        Ok(wall.torque - about.cross(&wall.force))
    }

    /// The wall with this id, or a parameter error.
    pub fn wall(&self, w: WallId) -> Result<&Wall> {
        self.walls.get(w.0 as usize).ok_or_else(|| DemError::param("wall_id", w.0, format!("unknown wall (have {})", self.walls.len())))
    }

    /// Time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Gravity, m/s².
    pub fn gravity(&self) -> Vec3 {
        self.gravity
    }
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Steps completed.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// The particles and their state, in the engine's order: it changes when the particles are
    /// re-ordered in space (see [`Simulation::set_sort_every`]); find a particle by its `id`.
    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }
    /// The materials.
    pub fn materials(&self) -> &MaterialSet {
        &self.materials
    }
    /// The interaction table.
    pub fn interactions(&self) -> &InteractionTable {
        &self.interactions
    }
    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }
    /// Contacts of the last force evaluation: particle pairs in neighbour-list order, then wall
    /// contacts by particle and wall. Assembled on request (the force loop keeps a leaner form).
    pub fn contacts(&self) -> Vec<ContactRecord> {
        let (p, s) = (&self.particles, &self.particles.state);
        let c = &self.pair_contacts;
        let mut out = Vec::with_capacity(c.len());
        let nan = Vec3::repeat(f64::NAN);
        let unkept = PairForces { force: nan, torque_i: nan, torque_j: nan };
        for k in 0..c.len() {
            let (i, j) = self.list.pairs[c.pair[k] as usize];
            let (i, j) = (i as usize, j as usize);
            // Not kept (or not since they were turned back on): NaN.
            let f = if self.pair_forces.len() == c.len() { &self.pair_forces[k] } else { &unkept };
            // The positions are those the forces were evaluated at, so the geometry is the same.
            let (overlap, normal, point) =
                pair_geometry(&s.position[i], &s.position[j], p.radius[i], p.radius[j]).unwrap_or((0.0, Vec3::zeros(), s.position[i]));
            // The tangential force lies in the contact plane: the split along n recovers both parts.
            let fn_ = normal * f.force.dot(&normal);
            let ft = f.force - fn_;
            let forces = ContactForces {
                normal_force: fn_,
                tangential_force: ft,
                torque_i: f.torque_i,
                torque_j: f.torque_j,
                rolling_torque_i: f.torque_i - (point - s.position[i]).cross(&ft),
                rolling_torque_j: f.torque_j - (point - s.position[j]).cross(&(-ft)),
            };
            let (tangential, rolling) = c.history.get(k);
            let history = ContactHistory { tangential, rolling };
            out.push(ContactRecord { i: p.id[i], j: Partner::Particle(p.id[j]), overlap, normal, point, forces, history });
        }
        for r in self.wall_blocks.iter().flat_map(|b| &b.records) {
            out.push(ContactRecord {
                i: p.id[r.a as usize],
                j: Partner::Wall(WallId(r.w), r.sub),
                overlap: r.overlap,
                normal: r.normal,
                point: r.point,
                forces: r.forces.expand(&r.normal),
                history: r.history,
            });
        }
        out
    }

    /// Wall-clock time spent in each phase of the step so far (see [`Timings`]).
    pub fn timings(&self) -> Timings {
        self.work.timings
    }

    /// Restarts the phase clocks at zero.
    pub fn reset_timings(&mut self) {
        self.work.timings = Timings::default();
    }

    /// Number of active contacts (particle pairs and wall contacts) of the last evaluation.
    pub fn n_contacts(&self) -> usize {
        self.pair_contacts.len() + self.wall_blocks.iter().map(|b| b.records.len()).sum::<usize>()
    }

    /// Times the neighbour list has been built.
    pub fn neighbor_builds(&self) -> u64 {
        self.list.builds
    }

    /// Bytes the engine holds for particles, the neighbour list and contacts (buffer
    /// capacities; walls' meshes excluded).
    pub fn memory_bytes(&self) -> usize {
        self.memory_report().iter().map(|(_, b)| b).sum()
    }

    /// [`Simulation::memory_bytes`] by part: particle state (current and the step's next),
    /// particle properties, neighbour list (pairs, slots, per-particle tables, cell grid),
    /// pair contacts (indices and histories, accepted and next), pair forces, wall contacts.
    pub fn memory_report(&self) -> Vec<(&'static str, usize)> {
        let v3 = size_of::<Vec3>();
        let state =
            |s: &ParticleState| (s.position.capacity() + s.velocity.capacity() + s.angular_velocity.capacity() + s.force.capacity() + s.torque.capacity()) * v3;
        let p = &self.particles;
        let props =
            p.id.capacity() * 8 + (p.radius.capacity() + p.mass.capacity() + p.inertia.capacity()) * 8 + p.material.capacity() * size_of::<MaterialId>();
        let walls = |b: &[WallBlock]| b.iter().map(|b| b.records.capacity() * size_of::<WallRecord>() + b.scratch.capacity() * 64).sum::<usize>();
        vec![
            ("particle_state", state(&p.state) + state(&self.work.next)),
            ("particle_properties", props),
            ("neighbor_list", self.list.bytes()),
            ("pair_contacts", self.pair_contacts.bytes() + self.work.next_pair_contacts.bytes()),
            ("pair_forces", self.pair_forces.capacity() * size_of::<PairForces>()),
            ("wall_contacts", walls(&self.wall_blocks) + walls(&self.work.next_wall_blocks)),
        ]
    }
    /// Starts (or stops) the energy ledger of [`crate::energy`]: from now on every evaluation
    /// also books stored energy, wall work and dissipation (a few per cent more time per step).
    /// Starting resets the totals; the forces are re-evaluated before the next step, so the
    /// stored energies are those of the current state.
    pub fn set_energy_tracking(&mut self, on: bool) {
        self.track_energy = on;
        self.ledger = EnergyLedger::default();
        self.work.pending_energy = None;
        if on {
            self.ready = false;
        }
    }

    /// Keeps (the default) or stops keeping each particle-pair contact's forces.
    ///
    /// The force loop needs only each particle's sums; the forces of every pair contact are
    /// written out for [`Simulation::contacts`] alone, about 70 B per contact and step. A run that
    /// never reads pair forces (a draw-down test reads overlaps; a benchmark nothing) can skip
    /// them: [`Simulation::contacts`] then reports the pair contacts' geometry and histories with
    /// NaN forces and torques. Wall contacts keep their forces either way. Turning it back on
    /// takes effect from the next step.
    pub fn set_keep_pair_forces(&mut self, keep: bool) {
        self.pair_forces_off = !keep;
        if !keep {
            self.pair_forces = Vec::new();
        }
    }

    /// Whether each particle-pair contact's forces are kept (see [`Simulation::set_keep_pair_forces`]).
    pub fn keeps_pair_forces(&self) -> bool {
        !self.pair_forces_off
    }

    /// Whether the energy ledger is kept.
    pub fn energy_tracking(&self) -> bool {
        self.track_energy
    }

    /// Every term of the energy balance now (see [`crate::energy`]). Needs energy tracking on;
    /// evaluates the forces first if something changed since the last step.
    pub fn energy(&mut self) -> Result<Energy> {
        if !self.track_energy {
            return Err(DemError::param("track_energy", false, "energy tracking is off: call set_energy_tracking(true) before the run"));
        }
        self.prepare(&Team::default())?;
        let (kt, kr) = self.particles.kinetic_energy();
        let p = &self.particles;
        let g = self.gravity;
        let potential = p.state.position.iter().zip(&p.mass).map(|(x, m)| -m * g.dot(x)).sum();
        Ok(Energy { kinetic_translational: kt, kinetic_rotational: kr, potential_gravity: potential, ledger: self.ledger })
    }

    /// Warnings raised since the last call (e.g. an unsafe time step); drains them.
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.work.warnings)
    }

    /// Time-step criteria at an impact velocity `v_impact` (m/s).
    pub fn suggest_dt(&self, v_impact: f64) -> Result<DtSuggestion> {
        suggest_dt(self, v_impact)
    }
}
