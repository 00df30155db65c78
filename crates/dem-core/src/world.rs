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

use timings::Lap;
pub use timings::Timings;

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
/// Serialised whole (less scratch buffers and the thread pool) by [`Simulation::save`].
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Simulation {
    dt: f64,
    gravity: Vec3,
    time: f64,
    steps: u64,
    materials: MaterialSet,
    interactions: InteractionTable,
    #[serde(skip)]
    compiled: CompiledInteractions,
    particles: ParticleSet,
    #[serde(skip)]
    next: ParticleState,
    walls: Vec<Wall>,
    /// Verlet list, pair slots and wall candidates.
    list: NeighborList,
    /// Particle-pair contacts of the last accepted evaluation, and of the one in progress.
    pair_contacts: PairContacts,
    #[serde(skip)]
    next_pair_contacts: PairContacts,
    /// Forces of the pair contacts of the latest evaluation: one buffer, aligned with
    /// `pair_contacts` once the evaluation is accepted (a failed step re-evaluates the accepted
    /// state, see [`Simulation::recover`]). Empty while `pair_forces_off`.
    pair_forces: Vec<PairForces>,
    /// Whether the force loop skips writing `pair_forces` (see [`Simulation::set_keep_pair_forces`]).
    pair_forces_off: bool,
    /// Wall contacts, in blocks of particles, likewise.
    wall_blocks: Vec<WallBlock>,
    #[serde(skip)]
    next_wall_blocks: Vec<WallBlock>,
    ready: bool,
    rolling_kind: Option<RollingKind>,
    #[serde(skip)]
    warnings: Vec<String>,
    #[serde(skip)]
    pool: Option<Arc<rayon::ThreadPool>>,
    /// Wall poses at the start of the step in progress (restored if it fails).
    #[serde(skip)]
    saved_poses: Vec<nalgebra::Isometry3<f64>>,
    /// Whether the energy ledger is kept (see [`crate::energy`]).
    track_energy: bool,
    ledger: EnergyLedger,
    /// Energy terms of each pair contact of the evaluation in progress, and their sum.
    #[serde(skip)]
    pair_energy: Vec<ContactEnergy>,
    #[serde(skip)]
    pending_energy: Option<ContactEnergy>,
    /// Largest overlap a new particle may have, as a fraction of the smaller radius.
    max_insert_overlap: Option<f64>,
    /// Whether a particle has been reported moving more than half its radius in one step.
    #[serde(skip)]
    fast_reported: bool,
    /// Time per phase of the step (see [`Timings`]).
    #[serde(skip)]
    timings: Timings,
    /// Steps between spatial re-orderings of the particles (0: never); see
    /// [`Simulation::set_sort_every`].
    sort_every: Option<u64>,
    /// The neighbour list's skin as a fraction of the smallest radius (None: [`SKIN`]); see
    /// [`Simulation::set_skin`].
    skin: Option<f64>,
    /// Per piece of the pair loop: its contacts' shares of particles whose force sums belong to
    /// an earlier piece; see [`ForceContext::evaluate_pairs`].
    #[serde(skip)]
    replays: Vec<Replays>,
    /// Where the pair loop's pieces are cut (see [`PieceBalance`]).
    #[serde(skip)]
    balance: PieceBalance,
}

/// Where the pair loop's pieces are cut, as fractions of the contacts, moved after each
/// evaluation toward equal time per piece (measured): contacts differ in cost (a sliding one
/// takes a root and divisions more), so equal counts leave one thread waiting for the other.
/// The cuts decide only who evaluates which contact, never a result (every particle's sum is
/// taken in list order for any cut; see [`ForceContext::evaluate_pairs`]), so timing noise
/// cannot change a bit.
#[derive(Debug, Default, Clone)]
struct PieceBalance {
    /// Fractions 0 = c_0 < c_1 < … < c_p = 1 (empty until the first evaluation).
    cuts: Vec<f64>,
}

impl PieceBalance {
    /// The smallest share a piece may get, as a fraction of an equal share.
    const MIN_SHARE: f64 = 0.25;
    /// How far the cuts move toward the balanced ones per evaluation (damps timing noise).
    const GAIN: f64 = 0.3;

    /// The first contact of each piece (and `m` last) for `pieces` pieces of `m` contacts.
    fn bounds(&mut self, pieces: usize, m: usize, out: &mut [usize]) {
        if self.cuts.len() != pieces + 1 {
            self.cuts.clear();
            self.cuts.extend((0..=pieces).map(|c| c as f64 / pieces as f64));
        }
        out[0] = 0;
        for c in 1..pieces {
            out[c] = ((self.cuts[c] * m as f64) as usize).clamp(out[c - 1], m);
        }
        out[pieces] = m;
    }

    /// Moves the cuts toward those that would have given each piece the same time, taking the
    /// cost per contact as uniform within each piece.
    fn update(&mut self, times: &[f64]) {
        let p = times.len();
        let total: f64 = times.iter().sum();
        if p < 2 || self.cuts.len() != p + 1 || !(total > 0.0 && total.is_finite()) {
            return;
        }
        let mut balanced = [0.0; MAX_PIECES + 1];
        let (mut c, mut before) = (0, 0.0);
        for (k, b) in balanced.iter_mut().enumerate().take(p).skip(1) {
            let target = total * k as f64 / p as f64;
            while c + 1 < p && before + times[c] < target {
                before += times[c];
                c += 1;
            }
            let within = if times[c] > 0.0 { ((target - before) / times[c]).clamp(0.0, 1.0) } else { 0.5 };
            *b = self.cuts[c] + within * (self.cuts[c + 1] - self.cuts[c]);
        }
        let least = Self::MIN_SHARE / p as f64;
        for (k, &b) in balanced.iter().enumerate().take(p).skip(1) {
            let moved = self.cuts[k] + Self::GAIN * (b - self.cuts[k]);
            // (The lower bound can pass the upper by a rounding when the pieces before are
            // squeezed to their least: the upper one wins.)
            let hi = 1.0 - (p - k) as f64 * least;
            self.cuts[k] = moved.clamp((self.cuts[k - 1] + least).min(hi), hi);
        }
    }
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

/// Default of [`Simulation::set_max_insert_overlap`].
pub const MAX_INSERT_OVERLAP: f64 = 0.05;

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
        self.pool = match threads {
            None => None,
            Some(0) => return Err(DemError::param("threads", 0, "must be >= 1 (or None for all cores)")),
            Some(n) => Some(Arc::new(rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| DemError::param("threads", n, e.to_string()))?)),
        };
        Ok(())
    }

    /// Number of threads the force loops run on.
    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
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
        crate::broad_phase::CellList::default().overlapping_pairs(&pos, &rad, &mut pairs);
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
        for p in new {
            positive("radius", p.radius)?;
            finite3("positions", &p.position)?;
            finite3("velocities", &p.velocity)?;
            finite3("angular_velocities", &p.angular_velocity)?;
        }
        self.check_insertion(new, max_overlap)?;
        self.list.invalidate();
        self.ready = false;
        Ok(new.iter().map(|p| self.particles.push(p, mat.density, material)).collect())
    }

    /// Adds a wall of any shape with a prescribed motion.
    pub fn add_wall(&mut self, shape: WallShape, material: MaterialId, motion: Motion) -> Result<WallId> {
        self.materials.get(material, "material")?;
        self.walls.push(Wall::new(shape, material, motion));
        self.ready = false;
        Ok(WallId(self.walls.len() as u32 - 1))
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
        self.materials.get(material, "material")?;
        let (mesh, report) = MeshShape::new(vertices, triangles, what)?;
        Ok((self.add_wall(WallShape::Mesh(mesh), material, motion)?, report))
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
        self.timings
    }

    /// Restarts the phase clocks at zero.
    pub fn reset_timings(&mut self) {
        self.timings = Timings::default();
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
            ("particle_state", state(&p.state) + state(&self.next)),
            ("particle_properties", props),
            ("neighbor_list", self.list.bytes()),
            ("pair_contacts", self.pair_contacts.bytes() + self.next_pair_contacts.bytes()),
            ("pair_forces", self.pair_forces.capacity() * size_of::<PairForces>()),
            ("wall_contacts", walls(&self.wall_blocks) + walls(&self.next_wall_blocks)),
        ]
    }
    /// Starts (or stops) the energy ledger of [`crate::energy`]: from now on every evaluation
    /// also books stored energy, wall work and dissipation (a few per cent more time per step).
    /// Starting resets the totals; the forces are re-evaluated before the next step, so the
    /// stored energies are those of the current state.
    pub fn set_energy_tracking(&mut self, on: bool) {
        self.track_energy = on;
        self.ledger = EnergyLedger::default();
        self.pending_energy = None;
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
        std::mem::take(&mut self.warnings)
    }

    /// Time-step criteria at an impact velocity `v_impact` (m/s).
    pub fn suggest_dt(&self, v_impact: f64) -> Result<DtSuggestion> {
        suggest_dt(self, v_impact)
    }

    /// Checks that every material pair that can meet has an interaction, compiles the table,
    /// warns about the step, and evaluates the forces of the current state.
    fn prepare(&mut self, team: &Team) -> Result<()> {
        if self.ready {
            return Ok(());
        }
        let mut used: Vec<MaterialId> = self.particles.material.clone();
        used.sort_unstable();
        used.dedup();
        let mut wall_mats: Vec<MaterialId> = self.walls.iter().map(|w| w.material).collect();
        wall_mats.sort_unstable();
        wall_mats.dedup();
        self.compiled = self.interactions.compile(&self.materials);
        // A pair of particles of one material can only meet if there are two of them.
        let count = |m: MaterialId| self.particles.material.iter().filter(|&&x| x == m).count();
        let mut kind: Option<RollingKind> = None;
        for (k, &a) in used.iter().enumerate() {
            let self_pair = (count(a) > 1).then_some(&a);
            for &b in self_pair.into_iter().chain(&used[k + 1..]).chain(&wall_mats) {
                let Some(p) = self.compiled.get(a, b) else {
                    return Err(DemError::param("interaction", format!("({}, {})", a.0, b.0), "no interaction set for these materials: call set_interaction"));
                };
                kind = match kind {
                    None => Some(p.rolling.kind()),
                    Some(k) if k == p.rolling.kind() => Some(k),
                    Some(_) => Some(RollingKind::Mixed),
                };
            }
        }
        self.rolling_kind = kind;
        if !self.particles.is_empty() {
            let vmax = self.particles.state.velocity.iter().map(|v| v.norm()).fold(0.0, f64::max);
            if let Ok(s) = suggest_dt(self, (2.0 * vmax).clamp(1.0, f64::MAX)) {
                self.warnings.extend(s.warning(self.dt));
            }
        }
        let mut state = std::mem::take(&mut self.particles.state);
        let result = self.evaluate_forces(&mut state, 0.0, None, None, team);
        self.particles.state = state;
        result?;
        self.commit_contacts();
        self.ready = true;
        Ok(())
    }

    /// Makes the evaluation just done the accepted one: contacts, slots, wall histories and loads.
    fn commit_contacts(&mut self) {
        std::mem::swap(&mut self.pair_contacts, &mut self.next_pair_contacts);
        std::mem::swap(&mut self.wall_blocks, &mut self.next_wall_blocks);
        // The accepted contacts are now in the list's order (see `crate::neighbors`).
        self.list.carried = false;
        if let Some(e) = self.pending_energy.take() {
            self.ledger.commit(&e);
        }
        for w in &mut self.walls {
            w.force = Vec3::zeros();
            w.torque = Vec3::zeros();
        }
        // Block by block, each block's sums taken in its pass (in record order).
        for &(w, f, t) in self.wall_blocks.iter().flat_map(|b| &b.load) {
            let wall = &mut self.walls[w as usize];
            wall.force += f;
            wall.torque += t;
        }
    }

    /// Computes the contacts and total forces of `state`, advancing the springs by `spring_dt`.
    /// Writes `state.force`/`torque`, the next pair contacts and wall blocks; the accepted
    /// contacts and histories are read only. With `kick = Some(dt)` the second half kick of
    /// velocity Verlet is applied in the same pass as each particle's force sum (see
    /// [`integrator::second_half_kick`]), and the result says whether every new velocity is
    /// finite. `half` is what the step's first half did in its pass, when it did
    /// ([`Simulation::step_in_pool`]): the weights are then in `state.force` already, and it
    /// tested the list's staleness.
    fn evaluate_forces(&mut self, state: &mut ParticleState, spring_dt: f64, kick: Option<f64>, half: Option<HalfStep>, team: &Team) -> Result<bool> {
        let time = self.time + spring_dt;
        let Simulation {
            list,
            particles,
            compiled,
            pair_contacts,
            next_pair_contacts,
            pair_forces,
            pair_forces_off,
            wall_blocks,
            next_wall_blocks,
            walls,
            rolling_kind,
            gravity,
            track_energy,
            pair_energy,
            pending_energy,
            timings,
            replays,
            balance,
            skin,
            ..
        } = self;
        let mut lap = Lap::start();
        {
            if list.is_stale(&state.position, walls, half.map(|h| h.moved)) {
                list.rebuild(particles, &state.position, walls, pair_contacts, skin.unwrap_or(SKIN));
            }
            lap.mark(&mut timings.neighbor);
            let (g, mass, inertia) = (*gravity, &particles.mass, &particles.inertia);
            let ParticleState { position, velocity, angular_velocity, force, torque } = state;
            // Every particle's sum starts from its weight (the pairs then add in list order),
            // set here unless the first half of the step did it.
            if half.is_none() {
                force.par_iter_mut().zip(torque.par_iter_mut()).zip(mass.par_iter()).with_min_len(4096).for_each(|((f, t), &m)| {
                    *f = g * m;
                    *t = Vec3::zeros();
                });
            }
            let ctx = ForceContext {
                parts: particles,
                state: Kinematics { position, velocity, angular_velocity },
                params: compiled,
                prev_walls: wall_blocks,
                walls,
                dt: spring_dt,
                time,
                masked: list.masked_walls(walls),
                track_energy: *track_energy,
                team,
            };
            // The rolling model is picked here, once; the loops below are generic over it.
            let (next, blocks) = (&mut *next_pair_contacts, &mut *next_wall_blocks);
            let energy = track_energy.then_some(&mut *pair_energy);
            let kind = rolling_kind.unwrap_or(RollingKind::None);
            relayout(pair_contacts, kind);
            let cur = &*pair_contacts;
            with_model!(kind, R => {
                let forces = if *pair_forces_off { None } else { Some(&mut *pair_forces) };
                // The wall contacts' pieces run in the pair loop's pass (see `Team::run_both`).
                // (The candidate masks are lent to the walls for it, out of the list that the
                // pair loop writes to.)
                let mask = std::mem::take(&mut list.wall_mask);
                let walls_time = ctx.evaluate_walls::<R, _>(&mask, blocks, |pieces, work| {
                    ctx.evaluate_pairs::<R>(list, cur, next, forces, energy, (force, torque), replays, balance, (pieces, work))
                });
                list.wall_mask = mask;
                lap.mark(&mut timings.pairs);
                timings.pairs -= walls_time;
                timings.walls += walls_time;
            });
            // Energy sums in a fixed order: pairs in list order, then wall contacts by block.
            *pending_energy = track_energy.then(|| {
                let mut sum = ContactEnergy::default();
                pair_energy.iter().chain(next_wall_blocks.iter().flat_map(|b| &b.energy)).for_each(|e| sum.add(e));
                sum
            });
            // Block by block: the contacts whose particle's sum belongs to another piece of the
            // pair loop, in piece order (each particle's sum stays in list order), then the
            // walls (the wall records of a block are in particle order), then the kick.
            let replays = &*replays;
            let blocks = &*next_wall_blocks;
            let n = force.len();
            let (fs, ts, vs, ws) = (Disjoint::new(force), Disjoint::new(torque), Disjoint::new(velocity), Disjoint::new(angular_velocity));
            let all_finite = std::sync::atomic::AtomicBool::new(true);
            team.run_ranges(n.div_ceil(WALL_BLOCK), BLOCKS_PER_PIECE, &|piece| {
                let mut finite = true;
                for b in piece {
                    let r = piece_range(b, WALL_BLOCK, n);
                    // SAFETY: each piece alone touches the particles of its blocks.
                    let (fs, ts, vs, ws) = unsafe { (fs.slice(r.clone()), ts.slice(r.clone()), vs.slice(r.clone()), ws.slice(r.clone())) };
                    for rep in replays.iter().filter_map(|p| p.block.get(b)).flatten() {
                        let k = rep.particle as usize - r.start;
                        rep.forces.add_to(rep.j_side, &mut fs[k], &mut ts[k]);
                    }
                    let recs: &[WallRecord] = blocks.get(b).map_or(&[], |bl| &bl.records);
                    let mut cursor = 0;
                    for (o, (((fk, tk), vk), wk)) in fs.iter_mut().zip(ts.iter_mut()).zip(vs.iter_mut()).zip(ws.iter_mut()).enumerate() {
                        let k = r.start + o;
                        let (mut f, mut t) = (*fk, *tk);
                        while let Some(r) = recs.get(cursor).filter(|r| r.a as usize == k) {
                            f += r.forces.force;
                            t += r.forces.torque;
                            cursor += 1;
                        }
                        *fk = f;
                        *tk = t;
                        if let Some(dt) = kick {
                            finite &= integrator::second_half_kick(vk, wk, &f, &t, mass[k], inertia[k], dt);
                        }
                    }
                }
                if !finite {
                    all_finite.store(false, std::sync::atomic::Ordering::Relaxed);
                }
            });
            let finite = all_finite.into_inner();
            lap.mark(&mut timings.reduce);
            Ok(finite)
        }
    }

    /// Advances one step of velocity Verlet. On divergence the state, histories and contacts
    /// stay those of the start of the step.
    pub fn step(&mut self) -> Result<()> {
        self.step_n(1)
    }

    /// The pool the loops run on: the one set by [`Simulation::set_threads`], or one shared
    /// default pool with a thread per core.
    fn pool(&self) -> Arc<rayon::ThreadPool> {
        static DEFAULT: OnceLock<Arc<rayon::ThreadPool>> = OnceLock::new();
        self.pool
            .clone()
            .unwrap_or_else(|| DEFAULT.get_or_init(|| Arc::new(rayon::ThreadPoolBuilder::new().build().expect("rayon's default thread pool"))).clone())
    }

    /// One step; runs on a worker of the pool (see [`Simulation::step_n`]).
    fn step_in_pool(&mut self, team: &Team) -> Result<()> {
        self.prepare(team)?;
        let every = self.sort_every();
        if every > 0 && self.steps > 0 && self.steps % every == 0 && self.particles.len() >= SORT_MIN_PARTICLES {
            let mut lap = Lap::start();
            self.sort_particles();
            lap.mark(&mut self.timings.other);
        }
        let mut lap = Lap::start();
        let dt = self.dt;
        let mut next = std::mem::take(&mut self.next);
        // The forces are kept once: the current ones go to `next`, where the first half reads
        // them and puts the weights in their place, the start of the new evaluation's sums (a
        // failed step re-derives the old ones in `recover`).
        next.swap_forces(&mut self.particles.state);
        let opts = HalfStepOptions { weights: Some(self.gravity), moved_from: self.list.moved_from() };
        let half = integrator::first_half_on(team, &self.particles, &mut next, dt, opts);
        if half.fast && !self.fast_reported {
            self.report_fast_particle(&next);
        }
        // Walls move to their poses at t + dt; kept to restore if the step fails.
        self.saved_poses.clear();
        self.saved_poses.extend(self.walls.iter().map(|w| w.pose));
        for w in self.walls.iter_mut().filter(|w| !w.motion.is_static()) {
            w.pose = w.motion.advance(&w.pose, self.time, dt);
        }
        // Positions are checked before the neighbour search sees them, velocities after the kick
        // (each half step reports; the culprit is looked up only then).
        let mut bad = half.non_finite;
        let mut evaluated = None;
        if !bad {
            lap.mark(&mut self.timings.integrate);
            // The second half kick is applied in the force evaluation's per-particle pass.
            evaluated = Some(self.evaluate_forces(&mut next, dt, Some(dt), Some(half), team));
            lap = Lap::start();
            bad = !matches!(evaluated, Some(Ok(true)));
        }
        // A failed step gives the force buffers back (`recover` re-derives their contents).
        if bad {
            next.swap_forces(&mut self.particles.state);
        }
        if let Some(Err(e)) = evaluated {
            self.next = next;
            self.recover(team);
            return Err(e);
        }
        lap.mark(&mut self.timings.integrate);
        if let Some((k, quantity)) = bad.then(|| integrator::first_non_finite(&next)).flatten() {
            self.next = next;
            self.recover(team);
            return Err(DemError::Diverged { step: self.steps, time: self.time, particle: self.particles.id[k].0, quantity: quantity.into() });
        }
        std::mem::swap(&mut self.particles.state, &mut next);
        self.next = next;
        self.commit_contacts();
        self.steps += 1;
        self.time += dt;
        self.timings.steps += 1;
        lap.mark(&mut self.timings.other);
        Ok(())
    }

    /// After a failed step: puts the walls back, evaluates the forces of the last good state again, with the springs
    /// not advanced, and accepts that, so the contacts, their forces, the particles' forces and
    /// the wall loads describe that state (positions and velocities are kept bit for bit; forces
    /// and histories are re-derived from them, which differs from the step's own evaluation by
    /// the half-step velocity the dashpots saw there). Nothing is booked in the energy ledger.
    fn recover(&mut self, team: &Team) {
        for (w, p) in self.walls.iter_mut().zip(&self.saved_poses) {
            w.pose = *p;
        }
        let mut state = std::mem::take(&mut self.particles.state);
        let ok = self.evaluate_forces(&mut state, 0.0, None, None, team).is_ok();
        self.particles.state = state;
        self.pending_energy = None;
        if ok {
            self.commit_contacts();
        }
    }

    /// Warns (once per simulation) about the first particle that moves more than half its
    /// radius in one step: contacts with thin walls can then be missed and overlaps explode.
    fn report_fast_particle(&mut self, next: &ParticleState) {
        let (p, dt) = (&self.particles, self.dt);
        let Some(k) = (0..p.len()).find(|&k| (next.position[k] - p.state.position[k]).norm() > 0.5 * p.radius[k]) else {
            return;
        };
        self.fast_reported = true;
        let (v, r) = (next.velocity[k].norm(), p.radius[k]);
        self.warnings.push(format!(
            "particle {} moves {:.3e} m in one step at t = {:.6} s, {:.2} of its radius (speed {:.3} m/s): more than half a radius per step \
             can carry it through a thin wall and makes overlaps explode. Something launched it, or dt is too large for this speed: \
             dt <= {:.3e} s keeps it under half a radius. (Reported once per simulation.)",
            p.id[k].0,
            v * dt,
            self.time,
            v * dt / r,
            v,
            0.5 * r / v
        ));
    }

    /// Runs `n` steps, stopping at the first error. The whole loop runs on one worker of the
    /// pool, so the parallel loops of each step are started from inside it, with no hand-over
    /// from the caller's thread per step.
    pub fn step_n(&mut self, n: u64) -> Result<()> {
        let pool = self.pool();
        pool.install(|| {
            // The pool's other threads stay on hand for the whole call (see `crate::team`).
            Team::with_helpers(rayon::current_num_threads(), |team| {
                for _ in 0..n {
                    self.step_in_pool(team)?;
                }
                Ok(())
            })
        })
    }

    /// Number of steps that `duration` (s) takes, rounded to the nearest step.
    pub fn steps_for(&self, duration: f64) -> Result<u64> {
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(DemError::param("duration", duration, "must be finite and >= 0"));
        }
        Ok((duration / self.dt).round() as u64)
    }

    /// Runs for `duration` seconds (rounded to whole steps).
    pub fn run(&mut self, duration: f64) -> Result<()> {
        let n = self.steps_for(duration)?;
        self.step_n(n)
    }
}

/// Positions and velocities of the state being evaluated (its forces are written apart).
#[derive(Clone, Copy)]
struct Kinematics<'a> {
    position: &'a [Vec3],
    velocity: &'a [Vec3],
    angular_velocity: &'a [Vec3],
}

/// A contact's share of a particle's sums, left by a piece of the pair loop to the piece that
/// owns the particle, added after the loop (see [`ForceContext::evaluate_pairs`]).
#[derive(Debug, Clone, Copy)]
struct Replay {
    particle: u32,
    j_side: bool,
    forces: PairForces,
}

/// One piece's replays, by block of [`WALL_BLOCK`] particles, in list order within a block:
/// the sums' pass adds a block's, in parallel with the others'.
#[derive(Debug, Default)]
struct Replays {
    block: Vec<Vec<Replay>>,
}

impl Replays {
    /// Empties the blocks (keeping their room), for `blocks` blocks.
    fn reset(&mut self, blocks: usize) {
        self.block.resize_with(blocks, Vec::new);
        self.block.truncate(blocks);
        self.block.iter_mut().for_each(Vec::clear);
    }

    #[inline(always)]
    fn push(&mut self, r: Replay) {
        self.block[r.particle as usize / WALL_BLOCK].push(r);
    }
}

/// How the pair loop finds a contact's slot in the accepted evaluation (see `crate::neighbors`).
#[derive(Clone, Copy)]
enum Accepted<'a> {
    /// The accepted contacts' list indices, ascending: found alongside.
    InOrder(&'a [u32]),
    /// Per listed pair, after a rebuild: its slot or [`NONE`].
    BySlot(&'a [u32]),
}

/// Where a piece of the pair loop is in the inputs it walks in list order: the run of the
/// contact test holding the contact, and the accepted contacts.
struct Cursor {
    run: usize,
    accepted: usize,
}

/// What every piece of the pair loop reads.
struct PieceInput<'a, H> {
    pairs: &'a [(u32, u32)],
    /// The contacts' distances, the contact test's runs in place: run c starts at `c * piece`
    /// and holds contacts `runs[c]..runs[c + 1]`.
    dist: &'a [f64],
    runs: &'a [usize; TEST_PIECES + 1],
    piece: usize,
    /// The contacts' list indices, in the runs like `dist`.
    ids: &'a [u32],
    accepted: Accepted<'a>,
    prev_hist: &'a [H],
    first_pair: &'a [u32],
    force: Disjoint<Vec3>,
    torque: Disjoint<Vec3>,
}

impl<H> PieceInput<'_, H> {
    /// The run holding contact `o`.
    fn run_of(&self, o: usize) -> usize {
        self.runs.partition_point(|&s| s <= o).saturating_sub(1)
    }

    /// The list index of contact `o` (< the number of contacts).
    fn id(&self, o: usize) -> u32 {
        let run = self.run_of(o);
        self.ids[run * self.piece + o - self.runs[run]]
    }

    /// Writes the list indices of contacts `start..start + out.len()` to `out`, run by run.
    fn copy_ids(&self, start: usize, out: &mut [MaybeUninit<u32>]) {
        let (mut o, mut run) = (start, self.run_of(start));
        let mut rest = out;
        while !rest.is_empty() {
            let take = (self.runs[run + 1] - o).min(rest.len());
            let from = run * self.piece + o - self.runs[run];
            let (now, later) = rest.split_at_mut(take);
            for (d, &k) in now.iter_mut().zip(&self.ids[from..from + take]) {
                d.write(k);
            }
            (rest, o, run) = (later, o + take, run + 1);
        }
    }

    /// The cursor of a piece whose first contact is `start`, of list index `first` (none for
    /// an empty piece).
    fn cursor(&self, start: usize, first: Option<u32>) -> Cursor {
        let run = self.run_of(start);
        let accepted = match (self.accepted, first) {
            (Accepted::InOrder(prev), Some(k)) => prev.partition_point(|&p| p < k),
            _ => 0,
        };
        Cursor { run, accepted }
    }

    /// The distance of contact `o` (at or after the cursor's).
    #[inline(always)]
    fn dist(&self, at: &mut Cursor, o: usize) -> f64 {
        while o >= self.runs[at.run + 1] {
            at.run += 1;
        }
        self.dist[at.run * self.piece + o - self.runs[at.run]]
    }

    /// The slot in the accepted evaluation of the contact of listed pair `k` (at or after the
    /// cursor's), or [`NONE`] for a new contact.
    #[inline(always)]
    fn accepted_slot(&self, at: &mut Cursor, k: u32) -> u32 {
        match self.accepted {
            Accepted::BySlot(slots) => slots[k as usize],
            Accepted::InOrder(prev) => {
                while prev.get(at.accepted).is_some_and(|&p| p < k) {
                    at.accepted += 1;
                }
                if prev.get(at.accepted) == Some(&k) {
                    at.accepted += 1;
                    at.accepted as u32 - 1
                } else {
                    NONE
                }
            }
        }
    }

    /// [`PieceInput::accepted_slot`] of `N` contacts in list order, `ks`; at once when they
    /// are the next `N` accepted ones (most groups, in a bed that has settled).
    #[inline(always)]
    fn accepted_slots<const N: usize>(&self, at: &mut Cursor, ks: &[usize; N]) -> [u32; N] {
        if let Accepted::InOrder(prev) = self.accepted {
            let a = at.accepted;
            if prev.get(a..a + N).is_some_and(|p| (0..N).all(|l| p[l] as usize == ks[l])) {
                at.accepted += N;
                return std::array::from_fn(|l| (a + l) as u32);
            }
        }
        std::array::from_fn(|l| self.accepted_slot(at, ks[l] as u32))
    }

    /// [`PieceInput::dist`] of contacts `o..o + N`; at once when they are in one run.
    #[inline(always)]
    fn dists<const N: usize>(&self, at: &mut Cursor, o: usize) -> [f64; N] {
        let (first, end) = (self.runs[at.run], self.runs[at.run + 1]);
        if o >= first && o + N <= end {
            let base = at.run * self.piece + o - first;
            return std::array::from_fn(|l| self.dist[base + l]);
        }
        std::array::from_fn(|l| self.dist(at, o + l))
    }

    /// Adds the forces `pf` of the contact of particles `(i, j)` to their sums, in the piece
    /// whose first list index is `first_list`, or leaves them to the replay `rep`.
    #[inline(always)]
    fn add(&self, (i, j): (u32, u32), pf: &PairForces, first_list: u32, rep: &mut Replays) {
        for (k, j_side) in [(i, false), (j, true)] {
            // SAFETY: a particle's sum is written only by the piece that owns it: the piece
            // holding its first listed pair; the others leave it to the replay.
            if self.first_pair[k as usize] >= first_list {
                unsafe { pf.add_to(j_side, self.force.at(k as usize), self.torque.at(k as usize)) };
            } else {
                rep.push(Replay { particle: k, j_side, forces: *pf });
            }
        }
    }
}

/// One piece of the contact test (see [`ForceContext::evaluate_pairs`]): the listed pairs
/// `pairs`, whose list indices start at `first`, and where their results go.
struct TestPiece<'a> {
    pairs: &'a [(u32, u32)],
    first: u32,
    /// The contacts' distances between the centres, packed from the start (room for every pair).
    dists: &'a mut [f64],
    /// The contacts' list indices, likewise.
    out: &'a mut [u32],
}

/// The contact test of `t`, `N` pairs side by side (then one by one): the same operations as
/// `pair_geometry`'s, so the same bits and every pair kept a contact. Returns the number of
/// contacts.
#[inline(always)]
fn test_piece<const N: usize>(position: &[Vec3], radius: &[f64], t: TestPiece<'_>) -> u32
where
    W<N>: Simd<N>,
{
    let mut n = 0u32;
    // Written whether touching or not (branch-free), kept only if touching; `n <= k`, in range.
    #[inline(always)]
    fn record(t: &mut TestPiece<'_>, n: &mut u32, k: usize, dist: f64, touching: bool) {
        t.dists[*n as usize] = dist;
        t.out[*n as usize] = t.first + k as u32;
        *n += touching as u32;
    }
    let mut t = t;
    let whole = t.pairs.len() / N * N;
    for k in (0..whole).step_by(N) {
        let i: [usize; N] = std::array::from_fn(|l| t.pairs[k + l].0 as usize);
        let j: [usize; N] = std::array::from_fn(|l| t.pairs[k + l].1 as usize);
        let xi = F::<N>::gather(std::array::from_fn(|l| &position[i[l]]));
        let xj = F::<N>::gather(std::array::from_fn(|l| &position[j[l]]));
        let dist = pair::distance::<F<N>>(&xi, &xj);
        let (touching, _) = pair::touch(F::from_fn(|l| radius[i[l]]), F::from_fn(|l| radius[j[l]]), dist);
        for l in 0..N {
            record(&mut t, &mut n, k + l, dist.lane(l), touching.lane(l));
        }
    }
    for k in whole..t.pairs.len() {
        let (i, j) = (t.pairs[k].0 as usize, t.pairs[k].1 as usize);
        let dist = pair::distance::<f64>(&position[i], &position[j]);
        record(&mut t, &mut n, k, dist, pair::touch(radius[i], radius[j], dist).0);
    }
    n
}

/// [`test_piece`] with the widest lanes the processor has (see [`SIMD_DISPATCH`]).
fn test_contacts(position: &[Vec3], radius: &[f64], t: TestPiece<'_>) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if SIMD_DISPATCH.load(std::sync::atomic::Ordering::Relaxed) && std::arch::is_x86_feature_detected!("avx") {
        #[target_feature(enable = "avx")]
        unsafe fn avx(position: &[Vec3], radius: &[f64], t: TestPiece<'_>) -> u32 {
            test_piece::<4>(position, radius, t)
        }
        // SAFETY: the processor has AVX (checked just above).
        return unsafe { avx(position, radius, t) };
    }
    test_piece::<2>(position, radius, t)
}

/// A method `$name` that is [`ForceContext::pair_piece`] compiled with the target features
/// `$features` (the caller checks that the processor has them).
macro_rules! pair_piece_with {
    ($name:ident, $features:literal, $lanes:literal, $doc:literal) => {
        #[doc = $doc]
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $name<R: RollingModel, const E: bool, const K: bool>(
            &self,
            input: &PieceInput<'_, (TangentialHistory, R::History)>,
            start: usize,
            ks: &[u32],
            first_list: u32,
            fs: &mut [PairForces],
            hs: &mut [(TangentialHistory, R::History)],
            es: &mut [ContactEnergy],
            rep: &mut Replays,
        ) {
            self.pair_piece::<R, E, K, $lanes>(input, start, ks, first_list, fs, hs, es, rep)
        }
    };
}

/// How many particles ahead the wall loop fetches a particle's state.
const WALL_LOOKAHEAD: usize = 4;

/// Whether the pair loop runs the copy of itself compiled for the processor's widest vector
/// extension (AVX-512 or AVX; on by default). Every copy does the same IEEE operations in the
/// same order (no fused multiply-adds are formed), so the bits do not depend on it; a test
/// turns it off to check exactly that.
#[doc(hidden)]
pub static SIMD_DISPATCH: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(true);

/// Read-only view the parallel force loop works on.
struct ForceContext<'a> {
    parts: &'a ParticleSet,
    state: Kinematics<'a>,
    params: &'a CompiledInteractions,
    /// The accepted wall contacts, in blocks of particles (sorted by particle within a block).
    prev_walls: &'a [WallBlock],
    walls: &'a [Wall],
    dt: f64,
    /// Time of the state being evaluated, s (for wall velocities).
    time: f64,
    /// Walls tested only against their candidates (see [`NeighborList::masked_walls`]).
    masked: u64,
    /// Whether to write the energy terms of each contact.
    track_energy: bool,
    /// The threads the passes run on.
    team: &'a Team,
}

impl ForceContext<'_> {
    /// The particle-pair contacts of the current state with rolling model `R`: the touching
    /// pairs of the list, compacted into `next` in list order,
    /// their forces into `forces` (if kept) and added to the particles' (`sums`, which hold the
    /// weights).
    ///
    /// The contacts are cut into pieces, one per thread, each run by a thread of the team (see
    /// `crate::team`); the cuts follow the measured time per piece ([`PieceBalance`]). A
    /// particle's sum belongs to the piece holding its first listed pair: that piece adds to it
    /// directly, in list order; a later piece leaves its contacts with the particle in
    /// `replays`, by block of particles, which the caller's sums' pass adds, block by block in
    /// parallel, piece by piece within a block. Every particle's sum is thus taken in list order
    /// whatever the number of pieces: the same bits for any thread count, and no pass that
    /// gathers the forces back per particle.
    ///
    /// `walls` is an independent pass's `wall_pieces` pieces (the wall contacts'), run in the
    /// same pass behind the pair pieces ([`Team::run_both`]): a thread whose pair piece ends
    /// early takes wall pieces, which balances the pass better than the measured cuts can
    /// (a piece's time varies from step to step). Returns the part of the pass's time that the
    /// wall pieces took, in proportion to their pieces' times.
    #[allow(clippy::too_many_arguments)]
    fn evaluate_pairs<R: RollingModel>(
        &self,
        list: &mut NeighborList,
        cur: &PairContacts,
        next: &mut PairContacts,
        forces: Option<&mut Vec<PairForces>>,
        energy: Option<&mut Vec<ContactEnergy>>,
        sums: (&mut [Vec3], &mut [Vec3]),
        replays: &mut Vec<Replays>,
        balance: &mut PieceBalance,
        (wall_pieces, walls): (usize, &(dyn Fn(usize) + Sync)),
    ) -> f64 {
        let (p, s) = (self.parts, self.state);
        let pairs = &list.pairs;
        // Which pairs touch (a distance test), in list order: the list is cut into a fixed
        // number of pieces (the same for any thread count). Each piece, in parallel, tests its
        // pairs and writes its contacts' list indices and distances, packed, from the piece's
        // own start in `list.ids` and `list.dist` (which have room for the whole list): runs
        // that `PieceInput` reads through. Each piece of the pair loop then copies its
        // contacts' list indices, in order, to their place in `next.pair`. Nothing is written
        // per listed pair but its test's result.
        let piece = pairs.len().div_ceil(TEST_PIECES).max(1);
        let mut counts = [0u32; TEST_PIECES];
        list.dist.resize(pairs.len(), 0.0);
        list.ids.resize(pairs.len(), 0);
        {
            let (dists, outs, cs) = (Disjoint::new(&mut list.dist), Disjoint::new(&mut list.ids), Disjoint::new(&mut counts));
            self.team.run_ranges(pairs.len(), piece, &|r| {
                // SAFETY: each piece alone touches the results of its pairs `r` and its count.
                let (dists, out, count) = unsafe { (dists.slice(r.clone()), outs.slice(r.clone()), cs.at(r.start / piece)) };
                *count = test_contacts(s.position, &p.radius, TestPiece { pairs: &pairs[r.clone()], first: r.start as u32, dists, out });
            });
        }
        let mut runs = [0usize; TEST_PIECES + 1];
        for c in 0..TEST_PIECES {
            runs[c + 1] = runs[c] + counts[c] as usize;
        }
        let m = runs[TEST_PIECES];
        // `next.pair` gets no zeros: the pieces of the pair loop write its `m` entries.
        next.pair.clear();
        reserve_headroom(&mut next.pair, m);
        let hist = <R::History as Stored>::get_mut(&mut next.history);
        reserve_headroom(hist, m);
        hist.resize(m, Default::default());
        let prev_hist = <R::History as Stored>::get(&cur.history).map_or(&[][..], |v| v.as_slice());
        let pieces = (PIECES_PER_THREAD * rayon::current_num_threads()).clamp(1, MAX_PIECES).min(m.max(1));
        let mut bounds = [0usize; MAX_PIECES + 1];
        balance.bounds(pieces, m, &mut bounds);
        let bounds = &bounds[..=pieces];
        if replays.len() < pieces {
            replays.resize_with(pieces, Replays::default);
        }
        replays.truncate(pieces);
        let blocks = p.len().div_ceil(WALL_BLOCK);
        replays.iter_mut().for_each(|r| r.reset(blocks));
        let (force, torque) = sums;
        let input = PieceInput {
            pairs: &list.pairs,
            dist: &list.dist,
            runs: &runs,
            piece,
            ids: &list.ids,
            accepted: if list.carried { Accepted::BySlot(&list.prev_slot) } else { Accepted::InOrder(&cur.pair) },
            prev_hist,
            first_pair: &list.first_pair,
            force: Disjoint::new(force),
            torque: Disjoint::new(torque),
        };
        // The first list index of each piece (0 for the first: it owns every particle it meets).
        let first_list: [u32; MAX_PIECES] = std::array::from_fn(|c| if c == 0 || c >= pieces { 0 } else { input.id(bounds[c]) });
        let ids_out = Disjoint::new(&mut next.pair.spare_capacity_mut()[..m]);
        let keep = forces.is_some();
        // (Empty vectors stand for the outputs not asked for: no allocation.)
        let (mut no_forces, mut no_energy) = (Vec::new(), Vec::new());
        let fs = Disjoint::new(match forces {
            Some(f) => {
                reserve_headroom(f, m);
                f.resize(m, PairForces::default());
                f
            }
            None => &mut no_forces,
        });
        let track = energy.is_some();
        let es = Disjoint::new(match energy {
            Some(e) => {
                e.clear();
                e.resize(m, ContactEnergy::default());
                e
            }
            None => &mut no_energy,
        });
        let hs = Disjoint::new(hist);
        // Each piece's time, for the next evaluation's cuts.
        let mut times = [0.0f64; MAX_PIECES];
        let (reps, ts) = (Disjoint::new(replays), Disjoint::new(&mut times));
        let walls_ns = std::sync::atomic::AtomicU64::new(0);
        let pass_start = std::time::Instant::now();
        macro_rules! pass {
            ($e:literal, $k:literal) => {
                self.team.run_both(pieces, wall_pieces, &|c| {
                    if c >= pieces {
                        let start = std::time::Instant::now();
                        walls(c - pieces);
                        walls_ns.fetch_add(start.elapsed().as_nanos() as u64, std::sync::atomic::Ordering::Relaxed);
                        return;
                    }
                    let r = bounds[c]..bounds[c + 1];
                    // SAFETY: piece c alone touches contacts `r`, replay c and time c.
                    let (fs, hs, es, rep, t) = unsafe {
                        (fs.slice(if $k { r.clone() } else { 0..0 }), hs.slice(r.clone()), es.slice(if $e { r.clone() } else { 0..0 }), reps.at(c), ts.at(c))
                    };
                    let start = std::time::Instant::now();
                    // SAFETY: as above, for the list indices of contacts `r`, all written here.
                    let ks = unsafe { ids_out.slice(r.clone()) };
                    input.copy_ids(r.start, ks);
                    let ks = unsafe { std::slice::from_raw_parts(ks.as_ptr() as *const u32, ks.len()) };
                    self.run_piece::<R, $e, $k>(&input, r.start, ks, first_list[c], fs, hs, es, rep);
                    *t = start.elapsed().as_secs_f64();
                })
            };
        }
        match (track, keep) {
            (false, true) => pass!(false, true),
            (false, false) => pass!(false, false),
            (true, true) => pass!(true, true),
            (true, false) => pass!(true, false),
        }
        // SAFETY: the pieces cover contacts 0..m (`bounds` runs from 0 to m) and each wrote
        // its contacts' list indices.
        unsafe { next.pair.set_len(m) };
        balance.update(&times[..pieces]);
        // The pass's time, shared between the pairs and the walls as their pieces' times are.
        let (pair_time, walls_time) = (times[..pieces].iter().sum::<f64>(), walls_ns.into_inner() as f64 * 1e-9);
        let shared = pass_start.elapsed().as_secs_f64();
        if pair_time + walls_time > 0.0 {
            shared * walls_time / (pair_time + walls_time)
        } else {
            0.0
        }
    }

    /// [`ForceContext::pair_piece`], compiled for the widest vector extension the processor
    /// has (see [`SIMD_DISPATCH`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn run_piece<R: RollingModel, const E: bool, const K: bool>(
        &self,
        input: &PieceInput<'_, (TangentialHistory, R::History)>,
        start: usize,
        ks: &[u32],
        first_list: u32,
        fs: &mut [PairForces],
        hs: &mut [(TangentialHistory, R::History)],
        es: &mut [ContactEnergy],
        rep: &mut Replays,
    ) {
        #[cfg(target_arch = "x86_64")]
        if SIMD_DISPATCH.load(std::sync::atomic::Ordering::Relaxed) {
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512vl") {
                // SAFETY: the processor has these extensions (checked just above).
                unsafe { self.pair_piece_avx512::<R, E, K>(input, start, ks, first_list, fs, hs, es, rep) };
                return;
            }
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: as above.
                unsafe { self.pair_piece_avx::<R, E, K>(input, start, ks, first_list, fs, hs, es, rep) };
                return;
            }
        }
        self.pair_piece::<R, E, K, 2>(input, start, ks, first_list, fs, hs, es, rep)
    }

    pair_piece_with!(pair_piece_avx, "avx", 4, "[`ForceContext::pair_piece`] with AVX: four contacts per 256-bit register.");
    pair_piece_with!(
        pair_piece_avx512,
        "avx,avx2,avx512f,avx512vl",
        4,
        "[`ForceContext::pair_piece`] with AVX-512 on 256-bit registers: 32 of them, so the four lanes' chains spill less."
    );

    /// One piece of the pair loop: contacts `start..start + hs.len()`, whose list indices are
    /// `>= first_list`, their forces written to `fs` when `K`, `LANES` contacts side by side
    /// where they can be (4 only in a copy compiled for AVX); see
    /// [`ForceContext::evaluate_pairs`].
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn pair_piece<R: RollingModel, const E: bool, const K: bool, const LANES: usize>(
        &self,
        input: &PieceInput<'_, (TangentialHistory, R::History)>,
        start: usize,
        ks: &[u32],
        first_list: u32,
        fs: &mut [PairForces],
        hs: &mut [(TangentialHistory, R::History)],
        es: &mut [ContactEnergy],
        rep: &mut Replays,
    ) {
        let mut o = 0;
        let mut at = input.cursor(start, ks.first().copied());
        // Contacts side by side where their laws can share the lanes (the same bits): `N` of them
        // into `fs` and the sums, or false.
        macro_rules! side_by_side {
            ($n:literal) => {
                if let Some(pfs) = self.pair_lanes::<R, $n>(input, start + o, &ks[o..o + $n], &mut at, &mut hs[o..o + $n]) {
                    for (l, pf) in pfs.iter().enumerate() {
                        if K {
                            fs[o + l] = *pf;
                        }
                        input.add(input.pairs[ks[o + l] as usize], pf, first_list, rep);
                    }
                    o += $n;
                    true
                } else {
                    false
                }
            };
        }
        while o < hs.len() {
            if !E && R::HAS_LANES {
                if LANES == 4 && o + 4 <= hs.len() && side_by_side!(4) {
                    continue;
                }
                if o + 2 <= hs.len() && side_by_side!(2) {
                    continue;
                }
            }
            let k = ks[o] as usize;
            // A contact's histories from the accepted evaluation (fresh for a new contact).
            let slot = input.accepted_slot(&mut at, k as u32);
            let h = &mut hs[o];
            *h = if slot == NONE { Default::default() } else { input.prev_hist[slot as usize] };
            let (i, j) = input.pairs[k];
            let (pf, e) = self.pair::<R, E>(i as usize, j as usize, input.dist(&mut at, start + o), &mut h.0, &mut h.1);
            if K {
                fs[o] = pf;
            }
            if E {
                es[o] = e;
            }
            input.add((i, j), &pf, first_list, rep);
            o += 1;
        }
    }

    /// The contacts `c..c + N` side by side ([`pair::resolve`]), their histories into `hs`;
    /// `None` (touching nothing) if their laws cannot share the lanes ([`pair::lane_coefs`]).
    #[inline(always)]
    fn pair_lanes<R: RollingModel, const N: usize>(
        &self,
        input: &PieceInput<'_, (TangentialHistory, R::History)>,
        c: usize,
        ids: &[u32],
        at: &mut Cursor,
        hs: &mut [(TangentialHistory, R::History)],
    ) -> Option<[PairForces; N]>
    where
        W<N>: Simd<N>,
    {
        let (p, s) = (self.parts, self.state);
        let ks: [usize; N] = std::array::from_fn(|l| ids[l] as usize);
        // (`from_fn` here, not `map`: `map` is not always inlined, and this runs per group.)
        let a: [usize; N] = std::array::from_fn(|l| input.pairs[ks[l]].0 as usize);
        let b: [usize; N] = std::array::from_fn(|l| input.pairs[ks[l]].1 as usize);
        let params = Coef::<F<N>, PairParams>::new(std::array::from_fn(|l| self.params(p.material[a[l]], p.material[b[l]])));
        let rp = pair::lane_coefs::<F<N>, R>(&params)?;
        // The accepted histories are read where they are and the new ones written in place:
        // nothing is copied through the stack.
        let fresh = <(TangentialHistory, R::History)>::default();
        // (The cursor moves only once the group is sure to be taken.)
        let slots = input.accepted_slots(at, &ks);
        let prev: [&(TangentialHistory, R::History); N] = std::array::from_fn(|l| match slots[l] {
            NONE => &fresh,
            slot => &input.prev_hist[slot as usize],
        });
        let next: &mut [_; N] = hs.try_into().expect("N histories");
        // (Functions, not closures: a closure called this often is not always inlined.)
        #[inline(always)]
        fn vec<const N: usize>(v: &[Vec3], ends: &[usize; N]) -> <F<N> as Real>::V
        where
            W<N>: Simd<N>,
        {
            F::<N>::gather(std::array::from_fn(|l| &v[ends[l]]))
        }
        #[inline(always)]
        fn num<const N: usize>(v: &[f64], ends: &[usize; N]) -> F<N>
        where
            W<N>: Simd<N>,
        {
            F::from_fn(|l| v[ends[l]])
        }
        let bodies = PairBodies {
            position: [vec(s.position, &a), vec(s.position, &b)],
            dist: {
                let d = input.dists::<N>(at, c);
                F::from_fn(|l| d[l])
            },
            velocity: [vec(s.velocity, &a), vec(s.velocity, &b)],
            angular_velocity: [vec(s.angular_velocity, &a), vec(s.angular_velocity, &b)],
            radius: [num(&p.radius, &a), num(&p.radius, &b)],
            mass: [num(&p.mass, &a), num(&p.mass, &b)],
            inertia: [num(&p.inertia, &a), num(&p.inertia, &b)],
        };
        let out = pair::resolve::<F<N>, R>(&params, &rp, &bodies, prev, &mut next.each_mut(), self.dt);
        Some(std::array::from_fn(|l| PairForces { force: out.force.lane(l), torque_i: out.torque_i.lane(l), torque_j: out.torque_j.lane(l) }))
    }

    /// The wall contacts of the current state with rolling model `R`, into `blocks` by particle
    /// and wall.
    ///
    /// Their pieces are handed to `pass(pieces, work)`, which runs them (with the pair loop's:
    /// see [`ForceContext::evaluate_pairs`]); its result is returned.
    fn evaluate_walls<R: RollingModel, T>(&self, mask: &[u64], blocks: &mut Vec<WallBlock>, pass: impl FnOnce(usize, &(dyn Fn(usize) + Sync)) -> T) -> T {
        let n = self.parts.len();
        blocks.resize_with(n.div_ceil(WALL_BLOCK), WallBlock::default);
        if self.walls.is_empty() {
            blocks.iter_mut().for_each(|b| {
                b.records.clear();
                b.energy.clear();
                b.load.clear();
            });
            return pass(0, &|_| {});
        }
        // Particles whose every wall is masked and not a candidate are skipped on one test
        // (most of a bed; `walls_of` is kept out of line so nothing of it runs for them).
        let every = if self.walls.len() >= 64 { u64::MAX } else { (1u64 << self.walls.len()) - 1 };
        let all_masked = self.walls.len() <= 64 && self.masked & every == every;
        let nb = blocks.len();
        let all = Disjoint::new(blocks);
        pass(nb.div_ceil(BLOCKS_PER_PIECE), &|piece| {
            for b in piece_range(piece, BLOCKS_PER_PIECE, nb) {
                // SAFETY: each piece alone touches its blocks.
                self.wall_block::<R>(b, unsafe { all.at(b) }, mask, all_masked);
            }
        })
    }

    /// The wall contacts of the particles of block `b` (see [`ForceContext::evaluate_walls`]).
    fn wall_block<R: RollingModel>(&self, b: usize, block: &mut WallBlock, mask: &[u64], all_masked: bool) {
        let n = self.parts.len();
        block.records.clear();
        block.energy.clear();
        // The accepted records of the block are in particle order: a cursor finds each
        // particle's.
        let prev: &[WallRecord] = self.prev_walls.get(b).map_or(&[], |bl| &bl.records);
        let mut cursor = 0;
        // The particles to test (under masks, the few near a wall, scattered through
        // memory the pair loop has moved past): their data is fetched a few ahead.
        let mut todo = [0u32; WALL_BLOCK];
        let mut m = 0;
        let particles = piece_range(b, WALL_BLOCK, n);
        for (o, &bits) in mask[particles.clone()].iter().enumerate() {
            todo[m] = (particles.start + o) as u32;
            m += (!all_masked || bits != 0) as usize;
        }
        for t in 0..m {
            if let Some(&ahead) = todo[..m].get(t + WALL_LOOKAHEAD) {
                self.prefetch(ahead as usize);
            }
            let a = todo[t] as usize;
            while prev.get(cursor).is_some_and(|r| (r.a as usize) < a) {
                cursor += 1;
            }
            let mine = prev[cursor..].iter().take_while(|r| r.a as usize == a).count();
            self.walls_of::<R>(a, mask[a], &prev[cursor..cursor + mine], block);
        }
        block.sum_loads();
        // A block keeps its buffer between steps, but not the peak of a past flow through it.
        let len = block.records.len();
        if block.records.capacity() > len + len / 2 + 16 {
            block.records.shrink_to(len + len / 4 + 8);
        }
    }

    /// Asks the processor to start loading the state of particle `a` (a hint: no effect on
    /// results).
    #[inline(always)]
    fn prefetch(&self, a: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let (p, s) = (self.parts, self.state);
            let at = |v: &[Vec3]| v.as_ptr().wrapping_add(a) as *const i8;
            for x in [at(s.position), at(s.velocity), at(s.angular_velocity)] {
                // SAFETY: a prefetch never faults; `a` is in range anyway. A Vec3 may straddle
                // two lines.
                unsafe {
                    _mm_prefetch::<_MM_HINT_T0>(x);
                    _mm_prefetch::<_MM_HINT_T0>(x.wrapping_add(size_of::<Vec3>() - 1));
                }
            }
            for v in [&p.radius, &p.mass, &p.inertia] {
                // SAFETY: as above.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(v.as_ptr().wrapping_add(a) as *const i8) };
            }
        }
    }

    fn params(&self, a: MaterialId, b: MaterialId) -> &PairParams {
        // `prepare` has checked every pair in use.
        self.params.get(a, b).expect("interaction checked in prepare")
    }

    /// Contact of the touching particles at indices i, j (id i < id j), `dist` apart, updating
    /// `history`; and its energy terms when `E` (else zeros, computing nothing extra).
    #[inline(always)]
    fn pair<R: RollingModel, const E: bool>(
        &self,
        i: usize,
        j: usize,
        dist: f64,
        tangential: &mut TangentialHistory,
        rolling: &mut R::History,
    ) -> (PairForces, ContactEnergy) {
        let (p, s) = (self.parts, self.state);
        let bodies = PairBodies::<f64> {
            position: [s.position[i], s.position[j]],
            dist,
            velocity: [s.velocity[i], s.velocity[j]],
            angular_velocity: [s.angular_velocity[i], s.angular_velocity[j]],
            radius: [p.radius[i], p.radius[j]],
            mass: [p.mass[i], p.mass[j]],
            inertia: [p.inertia[i], p.inertia[j]],
        };
        let (touching, input) = pair::contact(&bodies);
        if !touching {
            *tangential = TangentialHistory::default();
            *rolling = R::History::default();
            return Default::default();
        }
        let (forces, detail) = contact::resolve_detailed::<R, E>(self.params(p.material[i], p.material[j]), &input, tangential, rolling, self.dt);
        let energy =
            if E { ContactEnergy::of(&detail, &forces, &s.angular_velocity[i], &s.angular_velocity[j], None, self.dt) } else { ContactEnergy::default() };
        (PairForces::from_forces(&forces), energy)
    }

    /// History of a wall contact among the particle's accepted ones (`prev`): planes and boxes
    /// by their sub-contact id; meshes by matching the normal to its previous contacts with wall `w`, so the history follows a
    /// sphere from one triangle to its neighbour.
    #[inline(always)]
    fn wall_history(prev: &[WallRecord], w: u32, sub: u8, normal: &Vec3, mesh: bool, taken: &mut [bool; 8]) -> (u8, ContactHistory) {
        if !mesh {
            return (sub, prev.iter().filter(|r| r.w == w).find(|r| r.sub == sub).map(|r| r.history).unwrap_or_default());
        }
        let mut best: Option<(f64, u8, ContactHistory)> = None;
        for r in prev.iter().filter(|r| r.w == w) {
            if taken[r.sub as usize] {
                continue;
            }
            let d = r.normal.dot(normal);
            if d > 0.5 && best.is_none_or(|b| d > b.0) {
                best = Some((d, r.sub, r.history));
            }
        }
        let (s, h) = match best {
            Some((_, s, h)) => (s, h),
            None => {
                let used = |s: u8| prev.iter().filter(|r| r.w == w).any(|r| r.sub == s);
                let free = (0..crate::walls::MAX_MESH_CONTACTS as u8)
                    .find(|&s| !taken[s as usize] && !used(s))
                    .or_else(|| (0..crate::walls::MAX_MESH_CONTACTS as u8).find(|&s| !taken[s as usize]))
                    .unwrap_or(0);
                (free, ContactHistory::default())
            }
        };
        taken[s as usize] = true;
        (s, h)
    }

    /// Contacts of particle `a` with the walls, appended to `block.records` (`prev`: its accepted
    /// wall contacts). Masked walls are tested only if their bit is set in `candidates`.
    #[inline(never)]
    fn walls_of<R: RollingModel>(&self, a: usize, candidates: u64, prev: &[WallRecord], block: &mut WallBlock) {
        let (p, s) = (self.parts, self.state);
        let x = s.position[a];
        let r = p.radius[a];
        let skip = self.masked & !candidates;
        for (w, wall) in self.walls.iter().enumerate() {
            if w < 64 && skip & (1 << w) != 0 {
                continue;
            }
            block.scratch.clear();
            wall.contacts(&x, r, &mut block.scratch);
            let mut taken = [false; 8];
            for &(sub, wc) in &block.scratch {
                let n = wc.normal;
                let point = x - n * (r - 0.5 * wc.overlap);
                let lever_i = point - x;
                let wall_velocity = wall.velocity_at(&point, self.time);
                let wall_omega = wall.angular_velocity(self.time);
                let velocity = s.velocity[a] + s.angular_velocity[a].cross(&lever_i) - wall_velocity;
                let input = ContactInput {
                    normal: n,
                    overlap: wc.overlap,
                    lever_i,
                    lever_j: Vec3::zeros(),
                    velocity,
                    radius: r,
                    mass: p.mass[a],
                    bodies: Bodies {
                        omega_i: s.angular_velocity[a],
                        omega_j: wall_omega,
                        radius_i: r,
                        radius_j: f64::INFINITY,
                        mass_i: p.mass[a],
                        mass_j: f64::INFINITY,
                        inertia_i: p.inertia[a],
                        inertia_j: f64::INFINITY,
                        wall: true,
                    },
                };
                let (sub, mut history) = Self::wall_history(prev, w as u32, sub, &n, wall.is_mesh(), &mut taken);
                let params = self.params(p.material[a], wall.material);
                let forces = if self.track_energy {
                    let (forces, detail) = contact::resolve_history::<R, true>(params, &input, &mut history, self.dt);
                    block.energy.push(ContactEnergy::of(&detail, &forces, &s.angular_velocity[a], &wall_omega, Some(&wall_velocity), self.dt));
                    forces
                } else {
                    contact::resolve::<R>(params, &input, &mut history, self.dt)
                };
                block.records.push(WallRecord {
                    a: a as u32,
                    w: w as u32,
                    sub,
                    overlap: wc.overlap,
                    normal: n,
                    point,
                    forces: WallForces::from_forces(&forces),
                    history,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::PieceBalance;

    /// Times of the pieces cut at `cuts` when a contact at fraction x of the list costs
    /// `cost(x)` (integrated numerically).
    fn times(cuts: &[f64], cost: impl Fn(f64) -> f64) -> Vec<f64> {
        cuts.windows(2)
            .map(|w| {
                let n = 2000;
                (0..n).map(|k| cost(w[0] + (k as f64 + 0.5) / n as f64 * (w[1] - w[0]))).sum::<f64>() * (w[1] - w[0]) / n as f64
            })
            .collect()
    }

    #[test]
    fn piece_cuts_converge_to_equal_times() {
        // Contacts of the first half cost three times those of the second (a sliding half), then
        // a cost rising linearly, on 2 and on 5 pieces: within 40 evaluations every piece's time
        // is within 1 % of the mean.
        let step = |x: f64| if x < 0.5 { 3.0 } else { 1.0 };
        let ramp = |x: f64| 1.0 + 4.0 * x;
        for (pieces, cost) in [(2, &step as &dyn Fn(f64) -> f64), (5, &step), (2, &ramp), (5, &ramp)] {
            let mut b = PieceBalance::default();
            let mut bounds = [0usize; super::MAX_PIECES + 1];
            b.bounds(pieces, 1_000_000, &mut bounds);
            for _ in 0..40 {
                let t = times(&b.cuts, cost);
                b.update(&t);
            }
            let t = times(&b.cuts, cost);
            let mean = t.iter().sum::<f64>() / pieces as f64;
            assert!(t.iter().all(|x| (x / mean - 1.0).abs() < 0.01), "{pieces} pieces: times {t:?}");
            // The bounds follow the cuts, in order, and cover the contacts.
            b.bounds(pieces, 1_000_000, &mut bounds);
            assert!(bounds[..=pieces].windows(2).all(|w| w[0] <= w[1]) && bounds[pieces] == 1_000_000);
        }
        // Equal costs leave equal cuts; no times (nothing measured) leave the cuts alone.
        let mut b = PieceBalance::default();
        let mut bounds = [0usize; super::MAX_PIECES + 1];
        b.bounds(4, 100, &mut bounds);
        b.update(&[1.0; 4]);
        assert!(b.cuts.iter().enumerate().all(|(k, c)| (c - k as f64 / 4.0).abs() < 1e-12), "{:?}", b.cuts);
        b.update(&[0.0; 4]);
        assert_eq!(&bounds[..5], &[0, 25, 50, 75, 100]);
        // Times that squeeze the first pieces to their least share, again and again (a thread
        // descheduled for long, three threads on two cores): the cuts stay ordered and in range.
        for pieces in [2, 3, 5] {
            let mut b = PieceBalance::default();
            b.bounds(pieces, 1000, &mut bounds);
            let mut t = vec![1e-6; pieces];
            t[pieces - 1] = 10.0;
            for _ in 0..200 {
                b.update(&t);
            }
            assert!(b.cuts.windows(2).all(|w| w[0] <= w[1]) && b.cuts[0] == 0.0 && b.cuts[pieces] == 1.0, "{:?}", b.cuts);
        }
    }
}
