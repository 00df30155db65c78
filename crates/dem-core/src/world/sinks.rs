//! Sinks: regions that take the particles whose centres enter them out of the run, every few
//! steps, and log each removal (time, count, mass), so the mass flow out of a scene (an outlet,
//! the orifice of a hopper) can be read. LIGGGHTS' `fix remove` and LAMMPS' `fix evaporate`
//! play this part. Checked only when a sink exists; a removal rebuilds the neighbour list at the
//! next step, so `every` trades the timing of the log against rebuilds.

use super::*;

/// A region of space.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Region {
    /// The axis-aligned box `lo`–`hi`.
    Box {
        /// Lower corner, m.
        lo: Vec3,
        /// Upper corner, m.
        hi: Vec3,
    },
    /// The cylinder of `radius` around the segment from `base` along the unit `axis` for
    /// `length`.
    Cylinder {
        /// Centre of one end, m.
        base: Vec3,
        /// Unit axis.
        axis: Vec3,
        /// Radius, m.
        radius: f64,
        /// Length, m.
        length: f64,
    },
    /// The half-space beyond a plane: the side its unit `normal` points to.
    Beyond {
        /// A point of the plane, m.
        point: Vec3,
        /// Unit normal, pointing into the region.
        normal: Vec3,
    },
}

impl Region {
    /// The region, checked (finite, a box with lo < hi, a positive radius and length, a normal
    /// or axis that is not zero, made unit).
    pub fn checked(self) -> Result<Self> {
        let finite = |name: &str, v: &Vec3| if crate::math::finite(v) { Ok(()) } else { Err(DemError::param(name, format!("{v:?}"), "must be finite")) };
        let unit = |name: &str, v: Vec3| {
            finite(name, &v)?;
            let n = v.norm();
            if n > 0.0 {
                Ok(v / n)
            } else {
                Err(DemError::param(name, format!("{v:?}"), "must not be zero"))
            }
        };
        Ok(match self {
            Region::Box { lo, hi } => {
                finite("lo", &lo)?;
                finite("hi", &hi)?;
                if !(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z) {
                    return Err(DemError::param("hi", format!("{hi:?}"), format!("must exceed lo = {lo:?} in x, y and z")));
                }
                self
            }
            Region::Cylinder { base, axis, radius, length } => {
                finite("base", &base)?;
                positive("radius", radius)?;
                positive("length", length)?;
                Region::Cylinder { base, axis: unit("axis", axis)?, radius, length }
            }
            Region::Beyond { point, normal } => {
                finite("point", &point)?;
                Region::Beyond { point, normal: unit("normal", normal)? }
            }
        })
    }

    /// Whether `x` lies in the region.
    #[inline]
    pub fn contains(&self, x: &Vec3) -> bool {
        match *self {
            Region::Box { lo, hi } => (0..3).all(|k| x[k] >= lo[k] && x[k] <= hi[k]),
            Region::Cylinder { base, axis, radius, length } => {
                let d = x - base;
                let along = d.dot(&axis);
                along >= 0.0 && along <= length && (d - axis * along).norm_squared() <= radius * radius
            }
            Region::Beyond { point, normal } => (x - point).dot(&normal) > 0.0,
        }
    }
}

/// One removal by a sink.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SinkEvent {
    /// Time of the removal, s.
    pub time: f64,
    /// Particles removed.
    pub count: u64,
    /// Their mass, kg.
    pub mass: f64,
}

/// A sink: its region, how often it is checked, and what it took.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sink {
    /// Where particles are taken out.
    pub region: Region,
    /// Checked every this many steps.
    pub every: u64,
    /// Each removal, in time order.
    pub log: Vec<SinkEvent>,
}

impl Simulation {
    /// Adds a sink: every `every` steps (≥ 1) the particles whose centres lie in `region` are
    /// removed ([`Simulation::remove_particles`]) and logged ([`Simulation::sink_log`]).
    /// Returns its index.
    pub fn add_sink(&mut self, region: Region, every: u64) -> Result<usize> {
        let region = region.checked()?;
        if every == 0 {
            return Err(DemError::param("every", 0, "must be at least 1 step"));
        }
        self.state.sinks.push(Sink { region, every, log: Vec::new() });
        Ok(self.state.sinks.len() - 1)
    }

    /// What sink `k` has removed so far.
    pub fn sink_log(&self, k: usize) -> Result<&[SinkEvent]> {
        match self.state.sinks.get(k) {
            Some(s) => Ok(&s.log),
            None => Err(DemError::param("sink", k, format!("unknown sink (have {})", self.state.sinks.len()))),
        }
    }

    /// The sinks' removals due after the step just taken (see [`Simulation::add_sink`]).
    pub(super) fn apply_sinks(&mut self) -> Result<()> {
        let steps = self.state.steps;
        for k in 0..self.state.sinks.len() {
            let s = &self.state.sinks[k];
            if steps % s.every != 0 {
                continue;
            }
            let p = &self.state.particles;
            let inside: Vec<ParticleId> = p.state.position.iter().zip(&p.id).filter(|(x, _)| s.region.contains(x)).map(|(_, &id)| id).collect();
            if inside.is_empty() {
                continue;
            }
            let removed = self.remove_particles(&inside)?;
            let time = self.state.time;
            self.state.sinks[k].log.push(SinkEvent { time, count: removed.count as u64, mass: removed.mass });
        }
        Ok(())
    }
}
