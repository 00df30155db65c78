//! Prescribed wall motion: translations and rotations, each active in a time window,
//! composable. All motions act in the lab frame; a rotation turns about an axis through a
//! lab-fixed point. The velocity field of a wall at time t is
//! v(x) = Σ v_k + Σ ω_k × (x − p_k) over the motions active at t (start ≤ t < stop).

use crate::error::{DemError, Result};
use crate::math::Vec3;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion};

/// Translation at constant velocity during [start, stop).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Translate {
    /// Velocity, m/s.
    pub velocity: Vec3,
    /// Start time, s.
    pub start: f64,
    /// Stop time, s (may be ∞).
    pub stop: f64,
}

/// Rotation at constant angular speed about a lab-fixed axis during [start, stop).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rotate {
    /// A point on the axis, m.
    pub point: Vec3,
    /// Unit axis direction.
    pub axis: Vec3,
    /// Angular speed, rad/s (right-hand rule about `axis`).
    pub omega: f64,
    /// Start time, s.
    pub start: f64,
    /// Stop time, s (may be ∞).
    pub stop: f64,
}

fn window(start: f64, stop: f64) -> Result<()> {
    if !start.is_finite() || start < 0.0 {
        return Err(DemError::param("start", start, "must be finite and >= 0"));
    }
    if stop.is_nan() || stop < start {
        return Err(DemError::param("stop", stop, format!("must be >= start ({start})")));
    }
    Ok(())
}

fn finite(name: &str, v: &Vec3) -> Result<()> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(DemError::param(name, format!("[{}, {}, {}]", v.x, v.y, v.z), "must be finite"))
    }
}

impl Translate {
    /// A checked translation.
    pub fn new(velocity: Vec3, start: f64, stop: f64) -> Result<Self> {
        finite("velocity", &velocity)?;
        window(start, stop)?;
        Ok(Translate { velocity, start, stop })
    }
}

impl Rotate {
    /// A checked rotation; the axis is normalised and must be non-zero.
    pub fn new(point: Vec3, axis: Vec3, omega: f64, start: f64, stop: f64) -> Result<Self> {
        finite("axis_point", &point)?;
        finite("axis", &axis)?;
        let len = axis.norm();
        if len == 0.0 {
            return Err(DemError::param("axis", "[0, 0, 0]", "must be non-zero"));
        }
        if !omega.is_finite() {
            return Err(DemError::param("omega", omega, "must be finite"));
        }
        window(start, stop)?;
        Ok(Rotate { point, axis: axis / len, omega, start, stop })
    }
}

/// A composition of translations and rotations.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Motion {
    /// Translations.
    pub translations: Vec<Translate>,
    /// Rotations.
    pub rotations: Vec<Rotate>,
}

#[inline]
fn active(start: f64, stop: f64, t: f64) -> bool {
    start <= t && t < stop
}

impl Motion {
    /// Whether the wall never moves.
    pub fn is_static(&self) -> bool {
        self.translations.is_empty() && self.rotations.is_empty()
    }

    /// Velocity of the wall's material point at `x` at time `t`, m/s.
    #[inline]
    pub fn velocity_at(&self, x: &Vec3, t: f64) -> Vec3 {
        let mut v = Vec3::zeros();
        for m in self.translations.iter().filter(|m| active(m.start, m.stop, t)) {
            v += m.velocity;
        }
        for r in self.rotations.iter().filter(|r| active(r.start, r.stop, t)) {
            v += (r.axis * r.omega).cross(&(x - r.point));
        }
        v
    }

    /// Angular velocity at time `t`, rad/s.
    #[inline]
    pub fn angular_velocity(&self, t: f64) -> Vec3 {
        self.rotations.iter().filter(|r| active(r.start, r.stop, t)).map(|r| r.axis * r.omega).sum()
    }

    /// The pose after advancing `pose` from `t` by `dt` (activity judged at mid-step).
    pub fn advance(&self, pose: &Isometry3<f64>, t: f64, dt: f64) -> Isometry3<f64> {
        let tm = t + 0.5 * dt;
        let mut p = *pose;
        for r in self.rotations.iter().filter(|r| active(r.start, r.stop, tm)) {
            let q = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(r.axis), r.omega * dt);
            // Rotation about the axis through r.point: x ↦ c + q (x − c).
            let about = Translation3::from(r.point) * Isometry3::from_parts(Translation3::identity(), q) * Translation3::from(-r.point);
            p = about * p;
        }
        let shift: Vec3 = self.translations.iter().filter(|m| active(m.start, m.stop, tm)).map(|m| m.velocity * dt).sum();
        Translation3::from(shift) * p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_about_an_offset_axis_moves_points_on_circles() {
        let m = Motion { translations: vec![], rotations: vec![Rotate::new(Vec3::new(1.0, 0.0, 0.0), Vec3::z(), 1.0, 0.0, f64::INFINITY).unwrap()] };
        let mut pose = Isometry3::identity();
        let n = 1000;
        let dt = std::f64::consts::FRAC_PI_2 / n as f64;
        for k in 0..n {
            pose = m.advance(&pose, k as f64 * dt, dt);
        }
        // The origin turns a quarter about (1, 0, 0): ends at (1, −1, 0).
        let x = pose * nalgebra::Point3::origin();
        assert!((x.coords - Vec3::new(1.0, -1.0, 0.0)).norm() < 1e-12);
        assert!((m.velocity_at(&Vec3::zeros(), 0.0) - Vec3::new(0.0, -1.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn windows_and_bad_input() {
        let t = Translate::new(Vec3::x(), 0.5, 1.0).unwrap();
        let m = Motion { translations: vec![t], rotations: vec![] };
        assert_eq!(m.velocity_at(&Vec3::zeros(), 0.4), Vec3::zeros());
        assert_eq!(m.velocity_at(&Vec3::zeros(), 0.7), Vec3::x());
        assert_eq!(m.velocity_at(&Vec3::zeros(), 1.0), Vec3::zeros());
        assert!(matches!(Translate::new(Vec3::x(), 1.0, 0.5), Err(DemError::Parameter { name, .. }) if name == "stop"));
        assert!(matches!(Rotate::new(Vec3::zeros(), Vec3::zeros(), 1.0, 0.0, 1.0), Err(DemError::Parameter { name, .. }) if name == "axis"));
    }
}
