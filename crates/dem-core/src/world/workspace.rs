//! What a step computes into and throws away: the evaluation in progress, caches derived from
//! the saved state, the thread pool and the run's diagnostics. A checkpoint holds none of it;
//! a loaded simulation rebuilds it as it steps (the bits do not depend on it).

use super::*;

/// The step's scratch and caches, apart from the saved state of [`Simulation`].
#[derive(Debug, Default)]
pub(crate) struct Workspace {
    /// The interaction table compiled for the force loop (from the materials and interactions).
    pub(super) compiled: CompiledInteractions,
    /// The particle state at the end of the step in progress.
    pub(super) next: ParticleState,
    /// What the pair loop of the evaluation in progress writes (see [`PairWork`]).
    pub(super) pair: PairWork,
    /// Wall contacts of the evaluation in progress, likewise.
    pub(super) next_wall_blocks: Vec<WallBlock>,
    /// Messages for the caller (time-step warnings, a fast particle), taken by
    /// [`Simulation::take_warnings`].
    pub(super) warnings: Vec<String>,
    /// The threads of [`Simulation::set_threads`] (None: the shared default pool).
    pub(super) pool: Option<Arc<rayon::ThreadPool>>,
    /// Wall poses at the start of the step in progress (restored if it fails).
    pub(super) saved_poses: Vec<nalgebra::Isometry3<f64>>,
    /// The sum of the energy terms of the evaluation in progress (booked when it is accepted).
    pub(super) pending_energy: Option<ContactEnergy>,
    /// Whether a particle has been reported moving more than half its radius in one step.
    pub(super) fast_reported: bool,
    /// The step and the recommended largest step of the last time-step warning (a fill that
    /// adds particles batch by batch checks the step at each batch: it is warned about again
    /// only for another step or a recommendation 10 % lower).
    pub(super) dt_reported: Option<(f64, f64)>,
    /// Time per phase of the step (see [`Timings`]).
    pub(super) timings: Timings,
}

/// What the pair loop of an evaluation writes ([`ForceContext::evaluate_pairs`]): its contacts,
/// their forces and energies, the replays, and its scratch; the contacts and forces become the
/// simulation's by a swap when the evaluation is accepted.
#[derive(Debug, Default)]
pub(crate) struct PairWork {
    /// The touching pairs, in list order, with their histories.
    pub(super) next: PairContacts,
    /// Their forces (empty unless pair forces are kept).
    pub(super) forces: Vec<PairForces>,
    /// Their energy terms (empty unless energy is tracked).
    pub(super) energy: Vec<ContactEnergy>,
    /// Per piece of the loop: its contacts' shares of particles whose force sums belong to an
    /// earlier piece.
    pub(super) replays: Vec<Replays>,
    /// Where the loop's pieces are cut (see [`PieceBalance`]).
    pub(super) balance: PieceBalance,
    /// The centre distances and list indices of the touching pairs, from the contact test,
    /// packed per piece of the test (room for one per listed pair; see
    /// [`ForceContext::evaluate_pairs`]).
    pub(super) dist: Vec<f64>,
    pub(super) ids: Vec<u32>,
}
