//! Velocity Verlet for translation and rotation of spheres.
//!
//! Half kick with the old forces, drift, forces at the new positions (computed by the world with
//! the half-step velocities), half kick with the new forces. The new state is written into a
//! second buffer so the old one survives a failed step untouched.

use crate::particles::{ParticleSet, ParticleState};
use crate::Vec3;
use rayon::prelude::*;

/// What a half step saw, for the checks that follow it (found in the same pass, so a step reads
/// the state once per half).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HalfStep {
    /// Some particle moved more than half its radius.
    pub fast: bool,
    /// Some position, velocity or angular velocity is not finite (find it with [`first_non_finite`]).
    pub non_finite: bool,
}

impl HalfStep {
    fn or(self, o: HalfStep) -> HalfStep {
        HalfStep { fast: self.fast || o.fast, non_finite: self.non_finite || o.non_finite }
    }
}

#[inline(always)]
fn finite(v: &Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

/// v_{n+½} = v_n + F_n Δt/(2m), ω likewise, x_{n+1} = x_n + v_{n+½} Δt, into `next` (its
/// forces and torques are left alone: the world hands the current ones over to be overwritten).
pub fn first_half(p: &ParticleSet, next: &mut ParticleState, dt: f64) -> HalfStep {
    let cur = &p.state;
    let n = p.len();
    for buf in [&mut next.position, &mut next.velocity, &mut next.angular_velocity] {
        buf.resize(n, Default::default());
    }
    let h = 0.5 * dt;
    (next.velocity.par_iter_mut(), next.angular_velocity.par_iter_mut(), next.position.par_iter_mut())
        .into_par_iter()
        .enumerate()
        .with_min_len(4096)
        .fold(HalfStep::default, |acc, (k, (v, w, x))| {
            *v = cur.velocity[k] + cur.force[k] * (h / p.mass[k]);
            *w = cur.angular_velocity[k] + cur.torque[k] * (h / p.inertia[k]);
            let dx = *v * dt;
            *x = cur.position[k] + dx;
            let r = p.radius[k];
            // A NaN fails both comparisons, so it is caught by the finiteness test alone.
            HalfStep { fast: acc.fast || dx.norm_squared() > 0.25 * r * r, non_finite: acc.non_finite || !(finite(x) && finite(v) && finite(w)) }
        })
        .reduce(HalfStep::default, HalfStep::or)
}

/// v_{n+1} = v_{n+½} + F_{n+1} Δt/(2m), ω likewise, in place, for one particle; whether the
/// new velocities are finite (the positions are those checked after [`first_half`]). The world
/// applies it in the same pass that sums the particle's forces, so the state is read once.
#[inline(always)]
pub fn second_half_kick(v: &mut Vec3, w: &mut Vec3, f: &Vec3, t: &Vec3, mass: f64, inertia: f64, dt: f64) -> bool {
    let h = 0.5 * dt;
    *v += f * (h / mass);
    *w += t * (h / inertia);
    finite(v) && finite(w)
}

/// The first particle (array index) whose state is not finite, and which quantity.
pub fn first_non_finite(s: &ParticleState) -> Option<(usize, &'static str)> {
    let fin = |v: &crate::Vec3| v.iter().all(|c| c.is_finite());
    let ok = |k: usize| fin(&s.position[k]) && fin(&s.velocity[k]) && fin(&s.angular_velocity[k]);
    // The lowest bad index, found in parallel (deterministic), then named.
    let k = (0..s.len()).into_par_iter().with_min_len(4096).position_first(|k| !ok(k))?;
    (k..=k).find_map(|k| {
        if !fin(&s.position[k]) {
            Some((k, "position"))
        } else if !fin(&s.velocity[k]) {
            Some((k, "velocity"))
        } else if !fin(&s.angular_velocity[k]) {
            Some((k, "angular velocity"))
        } else {
            None
        }
    })
}
