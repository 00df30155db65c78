//! Velocity Verlet for translation and rotation of spheres.
//!
//! Half kick with the old forces, drift, forces at the new positions (computed by the world with
//! the half-step velocities), half kick with the new forces. The new state is written into a
//! second buffer so the old one survives a failed step untouched.

use crate::particles::{ParticleSet, ParticleState};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

/// v_{n+½} = v_n + F_n Δt/(2m), ω likewise, x_{n+1} = x_n + v_{n+½} Δt, into `next`. Returns
/// whether some particle moved more than half its radius.
pub fn first_half(p: &ParticleSet, next: &mut ParticleState, dt: f64) -> bool {
    let cur = &p.state;
    let n = p.len();
    for buf in [&mut next.position, &mut next.velocity, &mut next.angular_velocity, &mut next.force, &mut next.torque] {
        buf.resize(n, Default::default());
    }
    let h = 0.5 * dt;
    let fast = AtomicBool::new(false);
    (next.velocity.par_iter_mut(), next.angular_velocity.par_iter_mut(), next.position.par_iter_mut()).into_par_iter().enumerate().with_min_len(4096).for_each(
        |(k, (v, w, x))| {
            *v = cur.velocity[k] + cur.force[k] * (h / p.mass[k]);
            *w = cur.angular_velocity[k] + cur.torque[k] * (h / p.inertia[k]);
            let dx = *v * dt;
            *x = cur.position[k] + dx;
            if dx.norm_squared() > 0.25 * p.radius[k] * p.radius[k] {
                fast.store(true, Ordering::Relaxed);
            }
        },
    );
    fast.into_inner()
}

/// v_{n+1} = v_{n+½} + F_{n+1} Δt/(2m), ω likewise, in place.
pub fn second_half(p: &ParticleSet, next: &mut ParticleState, dt: f64) {
    let h = 0.5 * dt;
    let (f, t) = (&next.force, &next.torque);
    (next.velocity.par_iter_mut(), next.angular_velocity.par_iter_mut()).into_par_iter().enumerate().with_min_len(4096).for_each(|(k, (v, w))| {
        *v += f[k] * (h / p.mass[k]);
        *w += t[k] * (h / p.inertia[k]);
    });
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
