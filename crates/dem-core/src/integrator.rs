//! Velocity Verlet for translation and rotation of spheres.
//!
//! Half kick with the old forces, drift, forces at the new positions (computed by the world with
//! the half-step velocities), half kick with the new forces. The new state is written into a
//! second buffer so the old one survives a failed step untouched.

use crate::particles::{ParticleSet, ParticleState};
use crate::team::{Disjoint, Team};
use crate::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU8, Ordering::Relaxed};

/// What a half step saw, for the checks that follow it (found in the same pass, so a step reads
/// the state once per half).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HalfStep {
    /// Some particle moved more than half its radius.
    pub fast: bool,
    /// Some position, velocity or angular velocity is not finite (find it with [`first_non_finite`]).
    pub non_finite: bool,
    /// Some particle is farther than the limit from its reference position (see
    /// [`HalfStepOptions::moved_from`]; false without one).
    pub moved: bool,
}

/// Work that [`first_half`] does in the same pass over the particles, for what the step does
/// next (each would otherwise read the arrays again).
#[derive(Debug, Clone, Copy, Default)]
pub struct HalfStepOptions<'a> {
    /// Gravity g: each force read is replaced by the particle's weight m g and each torque by
    /// zero, the start of the next force sums.
    pub weights: Option<Vec3>,
    /// Reference positions and each particle's squared distance limit: [`HalfStep::moved`]
    /// tells whether some new position is farther than its limit from its reference (the Verlet
    /// list's staleness test).
    pub moved_from: Option<(&'a [Vec3], &'a [f64])>,
}

#[inline(always)]
fn finite(v: &Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

/// v_{n+½} = v_n + F_n Δt/(2m), ω likewise, x_{n+1} = x_n + v_{n+½} Δt, into `next`. The forces
/// and torques F_n are read from `next.force`/`next.torque` (the caller hands the current ones
/// over, so they are kept once), and replaced as `opts` says.
pub fn first_half(p: &ParticleSet, next: &mut ParticleState, dt: f64, opts: HalfStepOptions<'_>) -> HalfStep {
    first_half_on(&Team::default(), p, next, dt, opts)
}

/// [`first_half`] with its pieces run by `team`.
pub(crate) fn first_half_on(team: &Team, p: &ParticleSet, next: &mut ParticleState, dt: f64, opts: HalfStepOptions<'_>) -> HalfStep {
    let cur = &p.state;
    let n = p.len();
    for buf in [&mut next.position, &mut next.velocity, &mut next.angular_velocity] {
        buf.resize(n, Default::default());
    }
    assert!(next.force.len() == n && next.torque.len() == n, "first_half: {} forces and {} torques for {n} particles", next.force.len(), next.torque.len());
    let reference = opts.moved_from.filter(|(x0, limit)| x0.len() == n && limit.len() == n);
    let h = 0.5 * dt;
    let ParticleState { position, velocity, angular_velocity, force, torque } = next;
    let [vs, ws, xs, fs, ts] = [velocity, angular_velocity, position, force, torque].map(|v| Disjoint::new(v));
    // What some piece saw, as bits of `HalfStep` (an OR needs no order).
    let seen = AtomicU8::new(0);
    // By blocks, each a plain loop (a closure per particle is not always inlined).
    const BLOCK: usize = 2048;
    team.run_ranges(n, BLOCK, &|r| {
        // SAFETY: each piece touches its own block of particles only.
        let (vs, ws, xs, fs, ts) = unsafe { (vs.slice(r.clone()), ws.slice(r.clone()), xs.slice(r.clone()), fs.slice(r.clone()), ts.slice(r.clone())) };
        let (v0, w0, x0) = (&cur.velocity[r.clone()], &cur.angular_velocity[r.clone()], &cur.position[r.clone()]);
        let (mass, inertia, radius) = (&p.mass[r.clone()], &p.inertia[r.clone()], &p.radius[r.clone()]);
        let built = reference.map(|(x, limit)| (&x[r.clone()], &limit[r.clone()]));
        let mut acc = HalfStep::default();
        for k in 0..vs.len() {
            let (v, w, x) = (&mut vs[k], &mut ws[k], &mut xs[k]);
            *v = v0[k] + fs[k] * (h / mass[k]);
            *w = w0[k] + ts[k] * (h / inertia[k]);
            if let Some(g) = opts.weights {
                fs[k] = g * mass[k];
                ts[k] = Vec3::zeros();
            }
            let dx = *v * dt;
            *x = x0[k] + dx;
            let r = radius[k];
            let moved = built.is_some_and(|(b, limit)| (*x - b[k]).norm_squared() > limit[k]);
            // A NaN fails both comparisons, so it is caught by the finiteness test alone.
            acc.fast |= dx.norm_squared() > 0.25 * r * r;
            acc.non_finite |= !(finite(x) && finite(v) && finite(w));
            acc.moved |= moved;
        }
        seen.fetch_or(acc.fast as u8 | (acc.non_finite as u8) << 1 | (acc.moved as u8) << 2, Relaxed);
    });
    let seen = seen.into_inner();
    HalfStep { fast: seen & 1 != 0, non_finite: seen & 2 != 0, moved: seen & 4 != 0 }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MaterialId;
    use crate::particles::NewParticle;

    /// Free flight over one first half: x = x0 + (v0 + F Δt/2m) Δt exactly as written, the
    /// weights replace the forces read, and `moved` is set exactly when a particle passes the
    /// limit from its reference (here 1 mm, passed by the second sphere only).
    #[test]
    fn first_half_kicks_drifts_and_does_the_fused_work() {
        let mut p = ParticleSet::default();
        for (x, v) in [(Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0)), (Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 30.0, 0.0))] {
            p.push(&NewParticle { position: x, radius: 0.01, velocity: v, angular_velocity: Vec3::zeros() }, 1000.0, MaterialId(0));
        }
        let dt = 1e-4;
        let mut next = ParticleState {
            force: vec![Vec3::new(0.0, 0.0, 2.0), Vec3::new(-1.0, 0.0, 0.0)],
            torque: vec![Vec3::new(0.0, 1e-6, 0.0), Vec3::zeros()],
            ..Default::default()
        };
        let (f0, t0) = (next.force.clone(), next.torque.clone());
        let reference = p.state.position.clone();
        let g = Vec3::new(0.0, 0.0, -9.81);
        let limits = [1e-3 * 1e-3; 2];
        let opts = HalfStepOptions { weights: Some(g), moved_from: Some((&reference, &limits)) };
        let half = first_half(&p, &mut next, dt, opts);
        assert_eq!(half, HalfStep { fast: false, non_finite: false, moved: true });
        for k in 0..2 {
            let v = p.state.velocity[k] + f0[k] * (0.5 * dt / p.mass[k]);
            assert_eq!(next.velocity[k], v);
            assert_eq!(next.position[k], p.state.position[k] + v * dt);
            assert_eq!(next.angular_velocity[k], t0[k] * (0.5 * dt / p.inertia[k]));
            assert_eq!(next.force[k], g * p.mass[k]);
            assert_eq!(next.torque[k], Vec3::zeros());
        }
        // 0.1 mm of drift against a 1 mm limit: not moved; no weights asked, the forces stay.
        let mut again = ParticleState { force: f0.clone(), torque: t0.clone(), ..Default::default() };
        let slow = HalfStepOptions { weights: None, moved_from: Some((&reference[..1], &limits[..1])) };
        let mut one = ParticleSet::default();
        one.push(
            &NewParticle { position: Vec3::zeros(), radius: 0.01, velocity: Vec3::new(1.0, 0.0, 0.0), angular_velocity: Vec3::zeros() },
            1000.0,
            MaterialId(0),
        );
        again.force.truncate(1);
        again.torque.truncate(1);
        assert!(!first_half(&one, &mut again, dt, slow).moved);
        assert_eq!(again.force[0], f0[0]);
    }
}
