//! The Verlet neighbour list, the particle-pair contacts aligned with it, and the wall
//! candidates.
//!
//! The list holds every pair closer than R_a + R_b + skin when it was built (by the cell grid of
//! [`crate::broad_phase`]; skin = 0.2 of the smallest radius by default, see
//! [`crate::Simulation::set_skin`]). It is rebuilt once a particle, or a
//! translating wall, has moved more than half the skin since, so no contact can start unseen.
//!
//! With a skin that follows speed ([`crate::Simulation::set_skin_steps`]) each particle has its
//! own share s_k of the skin instead of half of it: at least the half skin, and as much as it
//! would travel in a given number of steps at its speed at the build (up to its radius). A pair
//! is listed when closer than R_a + s_a + R_b + s_b, and the list is stale once a particle has
//! moved more than its own s_k: a pair not listed cannot have closed the gap, as before. A fast
//! stream then no longer forces a rebuild every few steps, and a resting bed keeps its list.
//! A translating wall's share follows its speed likewise (|v| times the same time, at least half
//! the skin): its particles' candidate masks reach that much farther, and a sliding flap no
//! longer rebuilds the list every few steps either.
//!
//! Each evaluation compacts the touching pairs, in list order, into a [`PairContacts`]. The
//! accepted evaluation's contacts are in list order too, so a contact finds its history by
//! walking them alongside, with no hashing and nothing written per listed pair: a pair that is
//! not touching costs nothing but its distance test. Histories follow the particle ids (the
//! smaller id is `i`), so they survive a rebuild of the list: the rebuild finds each new pair's
//! old contact among the few old contacts of its particle and notes its slot by the new pair
//! ([`NeighborList::prev_slot`]), which is how the evaluations find histories until one is
//! accepted.
//!
//! Each particle's force sum adds its contacts in list order, whichever thread computes them:
//! the same bits for any thread count (see `ForceContext::evaluate_pairs` in the world; the list
//! keeps each particle's first pair for it).
//!
//! Walls are tested only for particles that were within the skin of them when the list was
//! built (a bit mask per particle, walls 0–63), unless the wall has rotated since: a rotating
//! wall is tested against every particle.

use crate::broad_phase::cell_list::Reach;
use crate::broad_phase::CellList;
use crate::contact::rolling::PairHistories;
use crate::contact::{ContactForces, ContactHistory};
use crate::error::try_room;
use crate::math::Vec3;
use crate::particles::{ParticleSet, ParticleState};
use crate::periodic::Periodic;
use crate::walls::{Wall, WallContact};
use nalgebra::Isometry3;
use rayon::prelude::*;
use std::sync::atomic::AtomicU32;
use std::sync::atomic::Ordering::Relaxed;

/// "No slot": the pair is not touching.
pub(crate) const NONE: u32 = u32::MAX;

/// `v` as atomics, for scatters in parallel to distinct entries.
fn as_atomic(v: &mut [u32]) -> &[AtomicU32] {
    // SAFETY: `AtomicU32` has the size and alignment of `u32`, and the exclusive borrow keeps
    // every other access out while the atomic view lives.
    unsafe { &*(v as *mut [u32] as *const [AtomicU32]) }
}

/// Walls beyond this index are tested against every particle.
const MASK_WALLS: usize = 64;

/// Forces of one particle pair, as the contact law returned them (on i; j gets −force). The
/// normal and tangential parts are summed (what the per-particle sums need); the split is
/// recovered along the normal for reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct PairForces {
    pub force: Vec3,
    pub torque_i: Vec3,
    pub torque_j: Vec3,
}

impl PairForces {
    #[inline(always)]
    pub(crate) fn from_forces(f: &ContactForces) -> Self {
        PairForces { force: f.normal_force + f.tangential_force, torque_i: f.torque_i, torque_j: f.torque_j }
    }

    /// Adds this contact's share to a particle's force and torque sums: i's, or j's (`j_side`:
    /// the opposite force and j's torque).
    #[inline(always)]
    pub(crate) fn add_to(&self, j_side: bool, force: &mut Vec3, torque: &mut Vec3) {
        if j_side {
            *force -= self.force;
            *torque += self.torque_j;
        } else {
            *force += self.force;
            *torque += self.torque_i;
        }
    }
}

/// The touching pairs of one evaluation, compacted in list order, with their histories (their
/// forces are kept once, by the world, for the latest evaluation only).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct PairContacts {
    /// Index into [`NeighborList::pairs`] ([`NONE`]: the pair left the list at a rebuild).
    pub pair: Vec<u32>,
    /// Histories, typed by the rolling model in use (see [`PairHistories`]).
    pub history: PairHistories,
}

impl PairContacts {
    pub(crate) fn len(&self) -> usize {
        self.pair.len()
    }

    pub(crate) fn bytes(&self) -> usize {
        self.pair.capacity() * 4 + self.history.bytes()
    }
}

/// Room for `m` elements in `v`, with 5 % headroom when it must grow (not doubling: contact
/// buffers are most of the memory; 5 % absorbs the step-to-step change of a settled bed's
/// contacts); a [`crate::DemError::Memory`] naming `what` if it cannot be had.
pub(crate) fn reserve_headroom<T>(v: &mut Vec<T>, m: usize, what: &str) -> crate::Result<()> {
    if v.capacity() < m {
        let want = m + m / 20;
        let more = want - v.len();
        if v.try_reserve_exact(more).is_err() {
            return try_room(v, m - v.len(), || format!("{what} ({m} contacts)"));
        }
    }
    Ok(())
}

/// One particle–wall contact of an evaluation.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub(crate) struct WallRecord {
    /// Particle index.
    pub a: u32,
    /// Wall index.
    pub w: u32,
    /// Sub-contact id (face of a box, matched feature of a mesh).
    pub sub: u8,
    pub overlap: f64,
    pub normal: Vec3,
    pub point: Vec3,
    pub forces: WallForces,
    pub history: ContactHistory,
}

/// What a wall contact exerts on its particle (the wall takes the opposite force at the point).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct WallForces {
    /// Normal + tangential force, N.
    pub force: Vec3,
    /// Torque on the particle, N·m.
    pub torque: Vec3,
    /// The rolling-resistance part of `torque`, N·m.
    pub rolling_torque: Vec3,
}

impl WallForces {
    #[inline(always)]
    pub(crate) fn from_forces(f: &ContactForces) -> Self {
        WallForces { force: f.force(), torque: f.torque_i, rolling_torque: f.rolling_torque_i }
    }

    /// The full record along the contact normal `n` (the tangential force lies in the contact
    /// plane); the wall's side is the reaction: −rolling torque, no lever.
    pub(crate) fn expand(&self, n: &Vec3) -> ContactForces {
        let normal_force = n * self.force.dot(n);
        ContactForces {
            normal_force,
            tangential_force: self.force - normal_force,
            torque_i: self.torque,
            torque_j: -self.rolling_torque,
            rolling_torque_i: self.rolling_torque,
            rolling_torque_j: -self.rolling_torque,
        }
    }
}

/// Wall contacts of a block of particles, with a scratch buffer for the wall queries; kept
/// between steps so nothing is allocated in steady state.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct WallBlock {
    pub records: Vec<WallRecord>,
    #[serde(skip)]
    pub scratch: Vec<(u8, WallContact)>,
    /// Energy terms aligned with `records` (filled only while energy is tracked).
    #[serde(skip)]
    pub energy: Vec<crate::energy::ContactEnergy>,
    /// The records' loads on their walls, summed in record order: (wall, force, torque about
    /// the origin) for each wall the block touches, in order of first touch.
    #[serde(skip)]
    pub load: Vec<(u32, Vec3, Vec3)>,
}

impl WallBlock {
    /// Sums the records' loads into `load` (see there).
    pub(crate) fn sum_loads(&mut self) {
        self.load.clear();
        for r in &self.records {
            let f = -r.forces.force;
            let at = match self.load.iter().position(|l| l.0 == r.w) {
                Some(at) => at,
                None => {
                    self.load.push((r.w, Vec3::zeros(), Vec3::zeros()));
                    self.load.len() - 1
                }
            };
            let l = &mut self.load[at];
            l.1 += f;
            l.2 += r.point.cross(&f);
        }
    }
}

/// Particles per block of wall contacts.
pub(crate) const WALL_BLOCK: usize = 256;

/// How a build sizes the skin and each particle's share of it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SkinRule {
    /// The skin, as a fraction of the smallest radius.
    pub fraction: f64,
    /// (A time T, the magnitude of gravity g), when each particle's share follows its speed:
    /// what it covers in T at its speed, |v| T + g T²/2, between half the skin and its radius
    /// (see the module documentation); a translating wall's is |v| T, at least half the skin.
    /// None: every share is half the skin.
    pub ahead: Option<(f64, f64)>,
    /// The time of the build (the walls' speeds are read at it), s.
    pub time: f64,
}

/// The Verlet list and what hangs off it. See the module documentation.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct NeighborList {
    /// (i, j) particle indices; i has the smaller id.
    pub pairs: Vec<(u32, u32)>,
    /// Per particle: the lowest index of its pairs in `pairs` ([`NONE`] if it has none). The
    /// force loop's pieces use it to tell which piece owns the particle's force sum.
    pub first_pair: Vec<u32>,
    /// Per pair: its slot in the last accepted [`PairContacts`], or [`NONE`]; written by a
    /// rebuild and read while [`NeighborList::carried`] holds (otherwise the accepted contacts
    /// are in list order and found alongside).
    #[serde(skip)]
    pub prev_slot: Vec<u32>,
    /// Whether the list was rebuilt since the last accepted evaluation: its contacts are then
    /// found through `prev_slot` (their order is the old list's). Checkpoints are taken between
    /// steps, when it is false.
    #[serde(skip)]
    pub carried: bool,
    /// Per particle: bit w set when wall w was within the skin at the build.
    pub wall_mask: Vec<u64>,
    /// Positions at the build.
    built_at: Vec<Vec3>,
    /// Per particle: the square of how far it may move from `built_at` before the list is
    /// stale (its share of the skin).
    limit2: Vec<f64>,
    /// Scratch of a build: each particle's share of the skin.
    #[serde(skip)]
    share: Vec<f64>,
    /// Wall poses at the build.
    wall_pose: Vec<Isometry3<f64>>,
    /// Per wall: the square of how far it may translate from `wall_pose` before the list is
    /// stale (its share of the skin).
    wall_limit2: Vec<f64>,
    skin: f64,
    #[serde(skip)]
    cells: CellList,
    /// The accepted contacts' (lower, higher) indices, read off the old list at a rebuild
    /// (kept between builds, so a build faults in no fresh pages).
    #[serde(skip)]
    carry: Vec<(u32, u32)>,
    /// Builds so far.
    pub builds: u64,
}

impl NeighborList {
    /// Forces a rebuild at the next evaluation (particles were added).
    pub(crate) fn invalidate(&mut self) {
        self.built_at.clear();
        self.limit2.clear();
    }

    /// The positions at the build and each particle's squared displacement past which the list
    /// is stale, for the integrator to test in its pass (see
    /// [`crate::integrator::HalfStepOptions::moved_from`]); `None` before the first build.
    pub(crate) fn moved_from(&self) -> Option<(&[Vec3], &[f64])> {
        (!self.built_at.is_empty()).then_some((&self.built_at[..], &self.limit2[..]))
    }

    /// Particle `k` was wrapped across a periodic boundary by `shift`: its position at the build
    /// moves with it, so the distance it has travelled since is unchanged.
    #[inline]
    pub(crate) fn shift_built(&mut self, k: usize, shift: &Vec3) {
        if let Some(x) = self.built_at.get_mut(k) {
            *x += shift;
        }
    }

    /// Whether the list must be rebuilt for positions `pos` and `walls`. `moved`, when known,
    /// says whether some particle is farther than half the skin from where it was at the build
    /// (the test of [`NeighborList::moved_from`], done by the integrator): this pass is then
    /// skipped.
    pub(crate) fn is_stale(&self, pos: &[Vec3], walls: &[Wall], moved: Option<bool>) -> bool {
        if self.built_at.len() != pos.len() || self.wall_pose.len() != walls.len() {
            return true;
        }
        let wall_moved = walls
            .iter()
            .zip(self.wall_pose.iter().zip(&self.wall_limit2))
            .any(|(w, (p0, &limit))| w.pose.rotation == p0.rotation && (w.pose.translation.vector - p0.translation.vector).norm_squared() > limit);
        wall_moved
            || moved.unwrap_or_else(|| {
                pos.par_iter()
                    .zip(self.built_at.par_iter())
                    .zip(self.limit2.par_iter())
                    .with_min_len(4096)
                    .any(|((x, x0), &limit)| (x - x0).norm_squared() > limit)
            })
    }

    /// Walls whose candidate masks hold now: index < 64 and not rotated since the build.
    pub(crate) fn masked_walls(&self, walls: &[Wall]) -> u64 {
        let mut m = 0u64;
        for (w, (wall, p0)) in walls.iter().zip(&self.wall_pose).enumerate().take(MASK_WALLS) {
            if wall.pose.rotation == p0.rotation {
                m |= 1 << w;
            }
        }
        m
    }

    /// Rebuilds the list for the positions of `kin`, carrying the slots of the contacts in `cur`
    /// over to the new one; `cur.pair` is re-indexed into the new list (so it stays valid if the
    /// step that rebuilt is not accepted). The skin and each particle's share of it follow
    /// `rule` (the speeds are `kin`'s); with periodic axes pairs are found through their nearest
    /// images. If memory for the new list cannot be had, a [`crate::DemError::Memory`] with the
    /// list and `cur` as they were (the room is made before anything changes).
    pub(crate) fn rebuild(
        &mut self,
        parts: &ParticleSet,
        kin: &ParticleState,
        walls: &[Wall],
        cur: &mut PairContacts,
        rule: SkinRule,
        periodic: &Periodic,
    ) -> crate::Result<()> {
        let (pos, vel) = (&kin.position[..], &kin.velocity[..]);
        let n = pos.len();
        let rmin = parts.radius.iter().copied().fold(f64::INFINITY, f64::min);
        let skin = if rmin.is_finite() { rule.fraction * rmin } else { 0.0 };
        let half = 0.5 * skin;
        let ahead = rule.ahead;
        let what = || format!("the neighbour list ({n} particles)");
        let (more_share, more_limit) = (n.saturating_sub(self.share.len()), n.saturating_sub(self.limit2.len()));
        try_room(&mut self.share, more_share, what)?;
        try_room(&mut self.limit2, more_limit, what)?;
        self.share.clear();
        if let Some((t, g)) = ahead {
            let fall = 0.5 * g * t * t;
            self.share.par_extend(vel.par_iter().zip(parts.radius.par_iter()).with_min_len(4096).map(|(v, &r)| (v.norm() * t + fall).min(r).max(half)));
        }
        let each = ahead.is_some();
        // The walls' shares: a translating wall's follows its speed likewise (its particles'
        // candidate masks reach that much farther; the pairs are not affected).
        let wall_share: Vec<f64> = walls
            .iter()
            .map(|w| match ahead {
                Some((t, _)) => (w.velocity_at(&w.pose.translation.vector, rule.time).norm() * t).max(half),
                None => half,
            })
            .collect();
        let more = cur.pair.len().saturating_sub(self.carry.len());
        try_room(&mut self.carry, more, || format!("the contacts' carry-over ({} contacts)", cur.pair.len()))?;
        // Carry the accepted contacts' slots over. Both lists are in the current particle
        // indices, so a pair is keyed by its (lower, higher) index: each old contact's key is
        // read off the old list before the new one takes its place, then looked up among the
        // few new pairs of its lower particle (the new list comes grouped by lower index), in
        // parallel, with no hashing.
        let key = |(a, b): (u32, u32)| if a < b { (a, b) } else { (b, a) };
        let old = &self.pairs;
        cur.pair.par_iter().map(|&p| if p == NONE { (NONE, NONE) } else { key(old[p as usize]) }).with_min_len(8192).collect_into_vec(&mut self.carry);
        // The new list, in the old one's memory.
        // (With each particle's first pair, which the force loop's pieces use to tell which
        // piece owns the particle's force sum.) What goes with the pairs gets its room first.
        let (prev_slot, wall_mask) = (&mut self.prev_slot, &mut self.wall_mask);
        let mut room = |m: usize| -> crate::Result<()> {
            let what = || format!("the neighbour list ({m} pairs)");
            try_room(prev_slot, m.saturating_sub(prev_slot.len()), what)?;
            try_room(wall_mask, n.saturating_sub(wall_mask.len()), what)
        };
        let reach = if each { Reach::Each(&self.share) } else { Reach::Margin(skin) };
        self.cells.pairs_within_first(pos, &parts.radius, reach, periodic, &mut self.pairs, Some(&mut self.first_pair), &mut room)?;
        self.builds += 1;
        self.skin = skin;
        // Each pair as (smaller id, larger id); no old slot yet.
        let id = &parts.id;
        self.prev_slot.resize(self.pairs.len(), NONE);
        self.pairs.par_iter_mut().zip(self.prev_slot.par_iter_mut()).with_min_len(4096).for_each(|(p, slot)| {
            if id[p.1 as usize] < id[p.0 as usize] {
                *p = (p.1, p.0);
            }
            *slot = NONE;
        });
        // Each accepted contact finds its new pair (or none: it left the list), which takes its
        // slot: a scatter to distinct pairs.
        let (pairs, cells) = (&self.pairs, &self.cells);
        let prev_slot = as_atomic(&mut self.prev_slot);
        cur.pair.par_iter_mut().zip(self.carry.par_iter()).enumerate().with_min_len(4096).for_each(|(s, (c, &(lo, hi)))| {
            *c = NONE;
            // (A list of fewer than two particles has no pairs, and no grouping to look in.)
            if lo != NONE && !pairs.is_empty() {
                let found = cells.lower_group(lo as usize).find(|&k| key(pairs[k]) == (lo, hi));
                if let Some(k) = found {
                    *c = k as u32;
                    prev_slot[k].store(s as u32, Relaxed);
                }
            }
        });
        self.carried = true;
        // Little slack: these live until the next build.
        self.prev_slot.shrink_to(self.prev_slot.len() + self.prev_slot.len() / 20);
        self.pairs.shrink_to(self.pairs.len() + self.pairs.len() / 20);
        // Wall candidates: within the skin now (the particle's share and the wall's half).
        let skin = self.skin;
        let share = &self.share;
        self.wall_mask.clear();
        self.wall_mask.resize(n, 0);
        self.wall_mask.par_iter_mut().enumerate().with_min_len(256).for_each_init(Vec::new, |found, (k, mask)| {
            for (w, wall) in walls.iter().enumerate().take(MASK_WALLS) {
                let within = if each { parts.radius[k] + share[k] + wall_share[w] } else { parts.radius[k] + skin };
                found.clear();
                wall.contacts(&pos[k], within, found);
                if !found.is_empty() {
                    *mask |= 1 << w;
                }
            }
        });
        self.wall_pose.clear();
        self.wall_pose.extend(walls.iter().map(|w| w.pose));
        self.wall_limit2.clear();
        if each {
            self.wall_limit2.extend(wall_share.iter().map(|s| s * s));
        } else {
            self.wall_limit2.resize(walls.len(), 0.25 * skin * skin);
        }
        self.built_at.clear();
        self.built_at.extend_from_slice(pos);
        self.limit2.clear();
        if each {
            self.limit2.extend(self.share.iter().map(|s| s * s));
        } else {
            self.limit2.resize(n, 0.25 * skin * skin);
        }
        Ok(())
    }

    /// What a loaded list must satisfy for `n` particles and `walls` walls (see
    /// [`crate::world::Simulation::load`]): every index in range, lengths that agree, a finite
    /// skin. The first violation is described.
    pub(crate) fn check(&self, n: usize, walls: usize) -> std::result::Result<(), String> {
        if let Some((k, &(i, j))) = self.pairs.iter().enumerate().find(|(_, &(i, j))| i as usize >= n || j as usize >= n || i == j) {
            return Err(format!("neighbour pair {k} = ({i}, {j}) with {n} particles"));
        }
        if !(self.first_pair.is_empty() || self.first_pair.len() == n) {
            return Err(format!("{} first-pair entries for {n} particles", self.first_pair.len()));
        }
        if let Some(k) = self.first_pair.iter().position(|&f| f != NONE && f as usize >= self.pairs.len()) {
            return Err(format!("first pair of particle {k} is {} of {} pairs", self.first_pair[k], self.pairs.len()));
        }
        if !(self.wall_mask.is_empty() || self.wall_mask.len() == n)
            || !(self.built_at.is_empty() || self.built_at.len() == n)
            || self.limit2.len() != self.built_at.len()
        {
            return Err(format!(
                "{} wall masks, {} build positions and {} skin shares for {n} particles",
                self.wall_mask.len(),
                self.built_at.len(),
                self.limit2.len()
            ));
        }
        if !self.limit2.iter().all(|l| l.is_finite() && *l >= 0.0) {
            return Err("a negative or non-finite skin share".into());
        }
        if self.wall_pose.len() > walls || self.wall_limit2.len() != self.wall_pose.len() {
            return Err(format!("{} wall poses and {} wall skin shares for {walls} walls", self.wall_pose.len(), self.wall_limit2.len()));
        }
        if !self.wall_limit2.iter().all(|l| l.is_finite() && *l >= 0.0) {
            return Err("a negative or non-finite wall skin share".into());
        }
        if !self.built_at.iter().all(|x| x.iter().all(|c| c.is_finite())) || !self.wall_pose.iter().all(crate::math::finite_pose) {
            return Err("non-finite build positions or wall poses".into());
        }
        if !(self.skin.is_finite() && self.skin >= 0.0) {
            return Err(format!("skin {}", self.skin));
        }
        Ok(())
    }

    /// The particles in the cell grid's order (see [`CellList::spatial_order`]).
    pub(crate) fn spatial_order(&mut self, pos: &[Vec3], radius: &[f64], out: &mut Vec<u32>) {
        self.cells.spatial_order(pos, radius, out);
    }

    /// The particles were renumbered (`new_index[old]`): the pairs follow, and the list is
    /// rebuilt at the next evaluation (which carries the histories over by ids, as always).
    pub(crate) fn renumber(&mut self, new_index: &[u32]) {
        for p in &mut self.pairs {
            *p = (new_index[p.0 as usize], new_index[p.1 as usize]);
        }
        self.invalidate();
    }

    /// Gives back unused capacity (after a checkpoint is read: serde grows vectors by doubling).
    pub(crate) fn shrink_to_fit(&mut self) {
        self.pairs.shrink_to_fit();
        for v in [&mut self.first_pair, &mut self.prev_slot] {
            v.shrink_to_fit();
        }
        self.wall_mask.shrink_to_fit();
        self.built_at.shrink_to_fit();
        self.limit2.shrink_to_fit();
    }

    /// Bytes held by the list (capacities), for the memory report.
    pub(crate) fn bytes(&self) -> usize {
        self.pairs.capacity() * 8
            + self.carry.capacity() * 8
            + (self.first_pair.capacity() + self.prev_slot.capacity()) * 4
            + self.wall_mask.capacity() * 8
            + self.built_at.capacity() * size_of::<Vec3>()
            + (self.limit2.capacity() + self.share.capacity()) * 8
            + self.cells.bytes()
    }
}
