//! Wall-clock time spent in each phase of the step, like the breakdown LAMMPS prints after a
//! run ("Pair", "Neigh", "Modify"...): where a scene's time goes, at the cost of a clock read
//! per phase.

use std::time::Instant;

/// Seconds spent in each phase since the simulation was made (or [`Timings::default`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// Steps timed.
    pub steps: u64,
    /// Verlet list: the staleness test and the rebuilds (cell grid, pair search, history carry-over).
    pub neighbor: f64,
    /// Particle pairs: the distance test of every listed pair and the contact law of the touching ones.
    pub pairs: f64,
    /// Wall contacts (queries and contact law).
    pub walls: f64,
    /// Per-particle sums of the contact forces, with the second half kick of velocity Verlet
    /// applied in the same pass.
    pub reduce: f64,
    /// Velocity Verlet's first half (kick, drift, finiteness checks) and wall motion.
    pub integrate: f64,
    /// The rest: committing contacts and wall loads, energy sums, re-ordering of particles.
    pub other: f64,
}

impl Timings {
    /// Total of the phases, s.
    pub fn total(&self) -> f64 {
        self.neighbor + self.pairs + self.walls + self.reduce + self.integrate + self.other
    }
}

/// A running clock that books the time since its last mark to a phase.
pub(crate) struct Lap(Instant);

impl Lap {
    pub(crate) fn start() -> Self {
        Lap(Instant::now())
    }

    /// Adds the time since the last mark to `phase`.
    pub(crate) fn mark(&mut self, phase: &mut f64) {
        let now = Instant::now();
        *phase += (now - self.0).as_secs_f64();
        self.0 = now;
    }
}
