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
use crate::neighbors::{reserve_headroom, NeighborList, PairContacts, PairForces, SkinRule, WallBlock, WallForces, WallRecord, NONE, WALL_BLOCK};
use crate::particles::{NewParticle, ParticleId, ParticleSet, ParticleState};
use crate::periodic::Periodic;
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

pub use edit::Removed;
pub use sinks::{Region, Sink, SinkEvent};
pub use sources::{Rate, SizeDistribution, Source};
use timings::Lap;
pub use timings::Timings;
use workspace::{PairWork, Workspace};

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
mod edit;
mod evaluate;
mod force;
mod insert;
mod pairs;
mod periodic;
mod sinks;
mod sources;
mod step;
mod validate;
mod walls;

use balance::PieceBalance;
use force::ForceContext;
use insert::overlap_limit;
pub use insert::{MAX_INSERT_OVERLAP, MAX_SIZE_RATIO, MIN_RADIUS};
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

/// Geometry of a particle pair in contact: (overlap, unit normal from j to i, contact point),
/// or `None` for coincident centres ([`contact::pair::geometry`]). The overlap is negative for
/// a stretched JKR contact.
#[inline]
fn pair_geometry(xi: &Vec3, xj: &Vec3, ri: f64, rj: f64) -> Option<(f64, Vec3, Vec3)> {
    let dist = pair::distance::<f64>(xi, xj);
    let (_, overlap, n, point) = pair::geometry::<f64>(xi, xj, ri, rj, dist);
    (dist != 0.0).then_some((overlap, n, point))
}

/// A discrete element simulation of spheres: the state a checkpoint saves
/// ([`Simulation::save`]), and apart from it the one workspace a step computes into and throws
/// away, which is never saved.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Simulation {
    state: State,
    #[serde(skip)]
    work: Workspace,
}

/// What a simulation is: its settings, particles, walls and contacts, everything a checkpoint
/// saves (in this order: the checkpoint's payload is these fields, encoded one after another).
/// A step reads it (`&State`) and evaluates into the [`Workspace`]; only accepting the step
/// writes it.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct State {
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
    /// Forces of the accepted pair contacts, aligned with `pair_contacts` (an evaluation writes
    /// the workspace's, and accepting it swaps the two). Empty while `pair_forces_off`.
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
    /// Steps of travel at its speed that each particle's share of the skin covers (None: every
    /// share is half the skin); see [`Simulation::set_skin_steps`].
    skin_steps: Option<u32>,
    /// Particles removed so far ([`Simulation::remove_particles`]).
    removed: RemovedTotal,
    /// Regions that remove the particles entering them ([`Simulation::add_sink`]).
    sinks: Vec<Sink>,
    /// Regions particles are inserted into during the run ([`Simulation::add_source`]).
    sources: Vec<Source>,
    /// Periodic boundaries ([`Simulation::set_periodic`]).
    periodic: Periodic,
}

/// How many particles were removed, and their mass (kg).
#[derive(Debug, Default, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct RemovedTotal {
    count: u64,
    mass: f64,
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
        Ok(Simulation { state: State { dt, gravity, ..Default::default() }, work: Workspace::default() })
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
        self.state.ready = false;
        self.state.materials.insert(m)
    }

    /// Sets the interaction of two materials (order does not matter).
    pub fn set_interaction(&mut self, a: MaterialId, b: MaterialId, p: InteractionParams) -> Result<()> {
        self.state.materials.get(a, "m1")?;
        self.state.materials.get(b, "m2")?;
        self.state.interactions.set(a, b, p);
        self.state.ready = false;
        Ok(())
    }

    /// Re-orders the particles in memory by their cell in space every `steps` steps (0: never;
    /// default [`SORT_EVERY`]; beds of fewer than 2048 particles are left as they are), so that
    /// neighbours in space are neighbours in memory: the force loop then reads the caches, not
    /// main memory. Ids stay the same and histories follow; array indices of
    /// [`Simulation::particles`] change (the Python accessors return rows in id order).
    pub fn set_sort_every(&mut self, steps: u64) {
        self.state.sort_every = Some(steps);
    }

    /// See [`Simulation::set_sort_every`].
    pub fn sort_every(&self) -> u64 {
        self.state.sort_every.unwrap_or(SORT_EVERY)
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
        self.state.skin = Some(fraction);
        self.state.list.invalidate();
        Ok(())
    }

    /// Lets each particle's share of the skin follow its speed: at each rebuild of the
    /// neighbour list a particle may move as far as it would travel in `steps` steps at its
    /// speed then (|v| k Δt + g (k Δt)²/2), between half the skin and its own radius, before the
    /// list is stale; `None` (the default) gives every particle half the skin. A fast stream (a
    /// discharge, a pour) then no longer forces a rebuild every few steps, at the cost of more
    /// candidate pairs for the fast particles; a resting bed is not changed. The physics does
    /// not depend on it (no contact starts unseen), but the order in which contacts are listed
    /// does, so results differ from the default in the last bits. Takes effect at the next step.
    pub fn set_skin_steps(&mut self, steps: Option<u32>) -> Result<()> {
        if let Some(k) = steps {
            if !(1..=10_000).contains(&k) {
                return Err(DemError::param("skin_steps", k as f64, "must be a number of steps in 1..=10000, or None"));
            }
        }
        self.state.skin_steps = steps;
        self.state.list.invalidate();
        Ok(())
    }

    /// See [`Simulation::set_skin_steps`].
    pub fn skin_steps(&self) -> Option<u32> {
        self.state.skin_steps
    }

    /// See [`Simulation::set_skin`].
    pub fn skin(&self) -> f64 {
        self.state.skin.unwrap_or(SKIN)
    }

    /// Re-orders the particles by cell (see [`Simulation::set_sort_every`]) between steps: the
    /// particle arrays, the list's pairs and the accepted wall contacts are renumbered (the
    /// list is rebuilt at the next evaluation); the accepted pair contacts refer to list
    /// entries and need nothing. Returns whether the order changed.
    fn sort_particles(&mut self) -> bool {
        let p = &mut self.state.particles;
        let mut order = Vec::with_capacity(p.len());
        self.state.list.spatial_order(&p.state.position, &p.radius, &mut order);
        if order.iter().enumerate().all(|(k, &o)| k == o as usize) {
            return false;
        }
        let mut new_index = vec![0u32; order.len()];
        for (k, &o) in order.iter().enumerate() {
            new_index[o as usize] = k as u32;
        }
        p.permute(&order);
        self.state.list.renumber(&new_index);
        // Wall contacts are kept in blocks by particle, sorted: renumber, re-sort (stably, so a
        // particle's contacts keep their order), re-block.
        let mut records: Vec<WallRecord> = self.state.wall_blocks.iter_mut().flat_map(|b| b.records.drain(..)).collect();
        for r in &mut records {
            r.a = new_index[r.a as usize];
        }
        records.sort_by_key(|r| r.a);
        for b in &mut self.state.wall_blocks {
            b.records.clear();
        }
        for r in records {
            self.state.wall_blocks[r.a as usize / WALL_BLOCK].records.push(r);
        }
        true
    }

    /// Replaces the prescribed motion of wall `w` (from the current time on; its pose is kept).
    pub fn set_wall_motion(&mut self, w: WallId, motion: Motion) -> Result<()> {
        self.wall(w)?;
        self.state.walls[w.0 as usize].motion = motion;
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
        self.state.walls.get(w.0 as usize).ok_or_else(|| DemError::param("wall_id", w.0, format!("unknown wall (have {})", self.state.walls.len())))
    }

    /// Time step, s.
    pub fn dt(&self) -> f64 {
        self.state.dt
    }
    /// Gravity, m/s².
    pub fn gravity(&self) -> Vec3 {
        self.state.gravity
    }
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.state.time
    }
    /// Steps completed.
    pub fn steps(&self) -> u64 {
        self.state.steps
    }
    /// The particles and their state, in the engine's order: it changes when the particles are
    /// re-ordered in space (see [`Simulation::set_sort_every`]); find a particle by its `id`.
    pub fn particles(&self) -> &ParticleSet {
        &self.state.particles
    }
    /// The materials.
    pub fn materials(&self) -> &MaterialSet {
        &self.state.materials
    }
    /// The interaction table.
    pub fn interactions(&self) -> &InteractionTable {
        &self.state.interactions
    }
    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.state.walls
    }
    /// Contacts of the last force evaluation: particle pairs in neighbour-list order, then wall
    /// contacts by particle and wall. Assembled on request (the force loop keeps a leaner form).
    pub fn contacts(&self) -> Vec<ContactRecord> {
        let (p, s) = (&self.state.particles, &self.state.particles.state);
        let c = &self.state.pair_contacts;
        let mut out = Vec::with_capacity(c.len());
        let nan = Vec3::repeat(f64::NAN);
        let unkept = PairForces { force: nan, torque_i: nan, torque_j: nan };
        for k in 0..c.len() {
            let (i, j) = self.state.list.pairs[c.pair[k] as usize];
            let (i, j) = (i as usize, j as usize);
            // (After a removal that could not be evaluated yet, a contact may name a removed
            // particle until the next evaluation: it is not reported.)
            if i >= p.len() || j >= p.len() {
                continue;
            }
            // Not kept (or not since they were turned back on): NaN.
            let f = if self.state.pair_forces.len() == c.len() { &self.state.pair_forces[k] } else { &unkept };
            // The positions are those the forces were evaluated at, so the geometry is the same.
            let xj = self.state.periodic.image(&s.position[i], &s.position[j]);
            let (overlap, normal, point) = pair_geometry(&s.position[i], &xj, p.radius[i], p.radius[j]).unwrap_or((0.0, Vec3::zeros(), s.position[i]));
            // The tangential force lies in the contact plane: the split along n recovers both parts.
            let fn_ = normal * f.force.dot(&normal);
            let ft = f.force - fn_;
            let forces = ContactForces {
                normal_force: fn_,
                tangential_force: ft,
                torque_i: f.torque_i,
                torque_j: f.torque_j,
                rolling_torque_i: f.torque_i - (point - s.position[i]).cross(&ft),
                rolling_torque_j: f.torque_j - (point - xj).cross(&(-ft)),
            };
            let (tangential, rolling) = c.history.get(k);
            let history = ContactHistory { tangential, rolling };
            out.push(ContactRecord { i: p.id[i], j: Partner::Particle(p.id[j]), overlap, normal, point, forces, history });
        }
        for r in self.state.wall_blocks.iter().flat_map(|b| &b.records) {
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
        self.state.pair_contacts.len() + self.state.wall_blocks.iter().map(|b| b.records.len()).sum::<usize>()
    }

    /// Times the neighbour list has been built.
    pub fn neighbor_builds(&self) -> u64 {
        self.state.list.builds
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
        let p = &self.state.particles;
        let props =
            p.id.capacity() * 8 + (p.radius.capacity() + p.mass.capacity() + p.inertia.capacity()) * 8 + p.material.capacity() * size_of::<MaterialId>();
        let walls = |b: &[WallBlock]| b.iter().map(|b| b.records.capacity() * size_of::<WallRecord>() + b.scratch.capacity() * 64).sum::<usize>();
        vec![
            ("particle_state", state(&p.state) + state(&self.work.next)),
            ("particle_properties", props),
            ("neighbor_list", self.state.list.bytes() + self.work.pair.dist.capacity() * 8 + self.work.pair.ids.capacity() * 4),
            ("pair_contacts", self.state.pair_contacts.bytes() + self.work.pair.next.bytes() + self.work.pair.energy.capacity() * size_of::<ContactEnergy>()),
            ("pair_forces", (self.state.pair_forces.capacity() + self.work.pair.forces.capacity()) * size_of::<PairForces>()),
            ("wall_contacts", walls(&self.state.wall_blocks) + walls(&self.work.next_wall_blocks)),
        ]
    }
    /// Starts (or stops) the energy ledger of [`crate::energy`]: from now on every evaluation
    /// also books stored energy, wall work and dissipation (a few per cent more time per step).
    /// Starting resets the totals; the forces are re-evaluated before the next step, so the
    /// stored energies are those of the current state.
    pub fn set_energy_tracking(&mut self, on: bool) {
        self.state.track_energy = on;
        self.state.ledger = EnergyLedger::default();
        self.work.pending_energy = None;
        if on {
            self.state.ready = false;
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
        self.state.pair_forces_off = !keep;
        if !keep {
            self.state.pair_forces = Vec::new();
            self.work.pair.forces = Vec::new();
        }
    }

    /// Whether each particle-pair contact's forces are kept (see [`Simulation::set_keep_pair_forces`]).
    pub fn keeps_pair_forces(&self) -> bool {
        !self.state.pair_forces_off
    }

    /// Whether the energy ledger is kept.
    pub fn energy_tracking(&self) -> bool {
        self.state.track_energy
    }

    /// Every term of the energy balance now (see [`crate::energy`]). Needs energy tracking on;
    /// evaluates the forces first if something changed since the last step.
    pub fn energy(&mut self) -> Result<Energy> {
        if !self.state.track_energy {
            return Err(DemError::param("track_energy", false, "energy tracking is off: call set_energy_tracking(true) before the run"));
        }
        self.prepare(&Team::default())?;
        let (kt, kr) = self.state.particles.kinetic_energy();
        let p = &self.state.particles;
        let g = self.state.gravity;
        // (With periodic axes, at the unwrapped positions: a particle that fell through a
        // periodic floor keeps losing potential energy.)
        let potential = self.unwrapped_positions().iter().zip(&p.mass).map(|(x, m)| -m * g.dot(x)).sum();
        Ok(Energy { kinetic_translational: kt, kinetic_rotational: kr, potential_gravity: potential, ledger: self.state.ledger })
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
