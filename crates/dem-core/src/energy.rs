//! Energy accounting: what is stored, what the walls put in, and what each mechanism dissipates.
//!
//! The ledger is kept only when asked for ([`crate::world::Simulation::set_energy_tracking`]):
//! the force loop then writes one [`ContactEnergy`] per contact, summed in a fixed order (the
//! same bits for any thread count).
//!
//! Balance. With K the kinetic (translational and rotational), V = −Σ m g·x the gravitational
//! potential, U the elastic energy in the contacts (normal, tangential and rolling springs),
//! W the work done by moving walls on the particles and D the energy dissipated,
//! K + V + U + D − W is constant in a closed system (no insertion or removal), up to the
//! time-integration error. How each term is counted:
//!
//! - Elastic energies are state functions of the contacts after an evaluation: normal
//!   (2/5) F_el δ (Hertz) or (1/2) F_el δ (linear); tangential ½ S_t |ξ|²; rolling as each
//!   model's springs hold it ([`crate::contact::RollingModel::stored_energy`]). Velocity Verlet
//!   conserves K + U of such springs to O(Δt²); a power-based count (F·v Δt) would not.
//! - Dashpots (normal and tangential) dissipate −F_d·v Δt with the velocity the force was
//!   evaluated with, as the integrator applies them.
//! - Sliding friction: in a step where a contact slides, the capped force does −F_t·v_t Δt on
//!   the bodies, of which the spring keeps Δ(½ S_t |ξ|²) and the rest is dissipated (the
//!   dashpot is part of the cap then); plus what a spring holds when its contact ends (and the change
//!   of ½ S_t |ξ|² as S_t follows the overlap, which the incremental Mindlin spring does not
//!   conserve; it is small and is booked here).
//! - Rolling resistance dissipates the work its torques take from the bodies,
//!   −(M_i·ω_i + M_j·ω_j) Δt, less what its springs keep.
//! - Adhesion: the SJKR and JKR forces are conservative, their energy part of the normal
//!   spring's ([`crate::contact::cohesion`]); a JKR contact loses −U(δ = 0) when it forms, the
//!   hysteresis of its snap-in, booked as dissipated.
//! - Walls put in F·v_wall(x_c) Δt per contact (F on the particle), less their share of rolling
//!   torque power.

use crate::contact::{ContactDetail, ContactForces};
use crate::math::Vec3;

/// Energy terms of one contact in one evaluation, J.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactEnergy {
    /// Dissipated by the normal dashpot.
    pub normal_damping: f64,
    /// Dissipated by the tangential dashpot.
    pub tangential_damping: f64,
    /// Dissipated by the Coulomb slider (in steps where the contact slides).
    pub slip: f64,
    /// Work of the rolling torques on both bodies (negative when they resist).
    pub rolling_work: f64,
    /// Stored in the normal spring.
    pub normal: f64,
    /// Stored in the tangential spring after the update.
    pub tangential: f64,
    /// ½ S_t |ξ|² of the history carried in (at this evaluation's stiffness).
    pub tangential_before: f64,
    /// Stored in the rolling springs.
    pub rolling: f64,
    /// Work done by a wall on the particle.
    pub wall_work: f64,
    /// Lost when a JKR contact forms (its hysteresis, see [`crate::contact::cohesion`]).
    pub adhesion: f64,
}

impl ContactEnergy {
    /// The terms of a contact evaluated with `detail`, advancing by `dt`. `omega_i`, `omega_j`
    /// are the bodies' angular velocities (the wall's for a wall), `wall_velocity` the wall's
    /// velocity at the contact point (`None` for a particle pair).
    #[inline(always)]
    pub fn of(d: &ContactDetail, f: &ContactForces, omega_i: &Vec3, omega_j: &Vec3, wall_velocity: Option<&Vec3>, dt: f64) -> Self {
        let half_st = 0.5 * d.tangential_stiffness;
        let (tangential_damping, slip) = if d.slipped {
            // Sliding: the capped force does −F_t·v_t Δt on the bodies, less what the spring
            // kept; the dashpot is part of the cap.
            (0.0, -f.tangential_force.dot(&d.tangential_velocity) * dt - half_st * (d.spring_final_sq - d.spring_loaded_sq))
        } else {
            (d.tangential_damping * d.tangential_velocity.norm_squared() * dt, 0.0)
        };
        let rolling_power_j = f.rolling_torque_j.dot(omega_j);
        let wall_work = match wall_velocity {
            Some(v) => (f.force().dot(v) - rolling_power_j) * dt,
            None => 0.0,
        };
        ContactEnergy {
            normal_damping: -(d.normal_total - d.normal_elastic) * d.normal_velocity * dt,
            tangential_damping,
            slip,
            rolling_work: (f.rolling_torque_i.dot(omega_i) + rolling_power_j) * dt,
            normal: d.normal_energy,
            tangential: half_st * d.spring_final_sq,
            tangential_before: half_st * d.spring_loaded_sq,
            rolling: d.rolling_energy,
            wall_work,
            adhesion: 0.0,
        }
    }

    /// Adds another contact's terms.
    #[inline]
    pub fn add(&mut self, o: &ContactEnergy) {
        self.normal_damping += o.normal_damping;
        self.tangential_damping += o.tangential_damping;
        self.slip += o.slip;
        self.rolling_work += o.rolling_work;
        self.normal += o.normal;
        self.tangential += o.tangential;
        self.tangential_before += o.tangential_before;
        self.rolling += o.rolling;
        self.wall_work += o.wall_work;
        self.adhesion += o.adhesion;
    }
}

/// The running ledger: energy stored in the contacts now, and totals since tracking began, J.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnergyLedger {
    /// Stored in normal springs (last accepted evaluation).
    pub elastic_normal: f64,
    /// Stored in tangential springs.
    pub elastic_tangential: f64,
    /// Stored in rolling springs.
    pub elastic_rolling: f64,
    /// Work done by moving walls on the particles.
    pub wall_work: f64,
    /// Dissipated by the normal dashpots.
    pub normal_damping: f64,
    /// Dissipated by the tangential dashpots.
    pub tangential_damping: f64,
    /// Dissipated by sliding friction.
    pub friction: f64,
    /// Dissipated by rolling resistance.
    pub rolling: f64,
    /// Lost by adhesion hysteresis (JKR contacts forming).
    pub adhesion: f64,
    /// Work done on the particles by the external forces and torques
    /// ([`crate::Simulation::set_external`]).
    pub external_work: f64,
}

impl EnergyLedger {
    /// Whether every term is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.elastic_normal,
            self.elastic_tangential,
            self.elastic_rolling,
            self.wall_work,
            self.normal_damping,
            self.tangential_damping,
            self.friction,
            self.rolling,
            self.adhesion,
            self.external_work,
        ]
        .iter()
        .all(|x| x.is_finite())
    }

    /// Books the sums of an accepted evaluation.
    pub fn commit(&mut self, s: &ContactEnergy) {
        self.normal_damping += s.normal_damping;
        self.tangential_damping += s.tangential_damping;
        self.friction += s.slip + (self.elastic_tangential - s.tangential_before);
        self.rolling += -s.rolling_work - (s.rolling - self.elastic_rolling);
        self.wall_work += s.wall_work;
        self.adhesion += s.adhesion;
        self.elastic_normal = s.normal;
        self.elastic_tangential = s.tangential;
        self.elastic_rolling = s.rolling;
    }
}

/// Every term of the energy balance at one moment, J.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Energy {
    /// Σ ½ m v².
    pub kinetic_translational: f64,
    /// Σ ½ I ω².
    pub kinetic_rotational: f64,
    /// −Σ m g·x (zero at the origin).
    pub potential_gravity: f64,
    /// The ledger (stored elastic energy, wall work, dissipation since tracking began).
    pub ledger: EnergyLedger,
}

impl Energy {
    /// Energy dissipated since tracking began, J.
    pub fn dissipated(&self) -> f64 {
        let l = &self.ledger;
        l.normal_damping + l.tangential_damping + l.friction + l.rolling + l.adhesion
    }

    /// Elastic energy stored in the contacts, J.
    pub fn elastic(&self) -> f64 {
        let l = &self.ledger;
        l.elastic_normal + l.elastic_tangential + l.elastic_rolling
    }

    /// K + V + U + D − W: constant in a closed system, J (W: the work of the walls and of the
    /// external forces).
    pub fn total(&self) -> f64 {
        self.kinetic_translational + self.kinetic_rotational + self.potential_gravity + self.elastic() + self.dissipated()
            - self.ledger.wall_work
            - self.ledger.external_work
    }
}
