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
    /// Particle-pair contacts of the evaluation in progress (accepted by a swap).
    pub(super) next_pair_contacts: PairContacts,
    /// Wall contacts of the evaluation in progress, likewise.
    pub(super) next_wall_blocks: Vec<WallBlock>,
    /// Messages for the caller (time-step warnings, a fast particle), taken by
    /// [`Simulation::take_warnings`].
    pub(super) warnings: Vec<String>,
    /// The threads of [`Simulation::set_threads`] (None: the shared default pool).
    pub(super) pool: Option<Arc<rayon::ThreadPool>>,
    /// Wall poses at the start of the step in progress (restored if it fails).
    pub(super) saved_poses: Vec<nalgebra::Isometry3<f64>>,
    /// Energy terms of each pair contact of the evaluation in progress, and their sum.
    pub(super) pair_energy: Vec<ContactEnergy>,
    pub(super) pending_energy: Option<ContactEnergy>,
    /// Whether a particle has been reported moving more than half its radius in one step.
    pub(super) fast_reported: bool,
    /// Time per phase of the step (see [`Timings`]).
    pub(super) timings: Timings,
    /// Per piece of the pair loop: its contacts' shares of particles whose force sums belong to
    /// an earlier piece; see [`ForceContext::evaluate_pairs`].
    pub(super) replays: Vec<Replays>,
    /// Where the pair loop's pieces are cut (see [`PieceBalance`]).
    pub(super) balance: PieceBalance,
}
