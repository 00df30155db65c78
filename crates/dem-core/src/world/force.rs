//! What the force passes of a step read: the state being evaluated, the coefficients, the walls.

use super::*;

/// Read-only view the parallel force loop works on.
pub(super) struct ForceContext<'a> {
    pub(super) parts: &'a ParticleSet,
    pub(super) state: Kinematics<'a>,
    pub(super) params: &'a CompiledInteractions,
    /// The accepted wall contacts, in blocks of particles (sorted by particle within a block).
    pub(super) prev_walls: &'a [WallBlock],
    pub(super) walls: &'a [Wall],
    pub(super) dt: f64,
    /// Time of the state being evaluated, s (for wall velocities).
    pub(super) time: f64,
    /// Walls tested only against their candidates (see [`NeighborList::masked_walls`]).
    pub(super) masked: u64,
    /// Whether to write the energy terms of each contact.
    pub(super) track_energy: bool,
    /// Whether to write the forces of each pair contact (see
    /// [`Simulation::set_keep_pair_forces`]).
    pub(super) keep_forces: bool,
    /// The threads the passes run on.
    pub(super) team: &'a Team,
    /// The periodic boundaries, when some axis is periodic (pairs then meet through their
    /// nearest images).
    pub(super) periodic: Option<Periodic>,
}

impl ForceContext<'_> {
    pub(super) fn params(&self, a: MaterialId, b: MaterialId) -> &PairParams {
        // `prepare` has checked every pair in use.
        self.params.get(a, b).expect("interaction checked in prepare")
    }

    /// The periodic boundaries in a loop compiled with (`P`) or without them: without, `None`
    /// whatever the scene, so the image code is not in that loop at all.
    #[inline(always)]
    pub(super) fn periodic_if<const P: bool>(&self) -> Option<&Periodic> {
        if P {
            self.periodic.as_ref()
        } else {
            None
        }
    }
}
