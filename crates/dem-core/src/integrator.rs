//! Velocity Verlet for translation and rotation of spheres.
//!
//! Half kick with the old forces, drift, forces at the new positions (computed by the world with
//! the half-step velocities), half kick with the new forces. The new state is written into a
//! second buffer so the old one survives a failed step untouched.

use crate::particles::{ParticleSet, ParticleState};

/// v_{n+½} = v_n + F_n Δt/(2m), ω likewise, x_{n+1} = x_n + v_{n+½} Δt, into `next`.
pub fn first_half(p: &ParticleSet, next: &mut ParticleState, dt: f64) {
    let cur = &p.state;
    let n = p.len();
    for buf in [&mut next.position, &mut next.velocity, &mut next.angular_velocity, &mut next.force, &mut next.torque] {
        buf.resize(n, Default::default());
    }
    let h = 0.5 * dt;
    for k in 0..n {
        let v = cur.velocity[k] + cur.force[k] * (h / p.mass[k]);
        next.velocity[k] = v;
        next.angular_velocity[k] = cur.angular_velocity[k] + cur.torque[k] * (h / p.inertia[k]);
        next.position[k] = cur.position[k] + v * dt;
    }
}

/// v_{n+1} = v_{n+½} + F_{n+1} Δt/(2m), ω likewise, in place.
pub fn second_half(p: &ParticleSet, next: &mut ParticleState, dt: f64) {
    let h = 0.5 * dt;
    for k in 0..p.len() {
        next.velocity[k] += next.force[k] * (h / p.mass[k]);
        next.angular_velocity[k] += next.torque[k] * (h / p.inertia[k]);
    }
}

/// The first particle (array index) whose state is not finite, and which quantity.
pub fn first_non_finite(s: &ParticleState) -> Option<(usize, &'static str)> {
    let fin = |v: &crate::Vec3| v.iter().all(|c| c.is_finite());
    (0..s.len()).find_map(|k| {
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
