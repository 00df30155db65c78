//! Sources: particles inserted into a region during the run at a mass or count rate, with radii
//! drawn from a size distribution and an initial velocity, overlap-free, like LIGGGHTS'
//! `fix insert/rate/region`. Every `every` steps a source inserts what its rate has made due
//! since its start, each sphere placed at a random point of the region where it overlaps
//! neither a wall nor a particle (a few hundred tries each; what does not fit waits for the next
//! insertion, so a full region throttles the rate and the log shows it). The draws come from the
//! source's own seeded generator, kept in checkpoints: the same inputs give the same particles.

use super::*;

/// A size distribution by number: radius `r[k]` with weight `w[k]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SizeDistribution {
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Number weights (any positive scale).
    pub weight: Vec<f64>,
}

/// How fast a source inserts.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Rate {
    /// Particles per second.
    Count(f64),
    /// Kilograms per second.
    Mass(f64),
}

/// A source: where, what, how fast, and what it has inserted.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Source {
    /// Where the centres are placed (boxes and cylinders; the sphere lies inside too).
    pub region: Region,
    /// The radii.
    pub sizes: SizeDistribution,
    /// Material of the new particles.
    pub material: MaterialId,
    /// The rate.
    pub rate: Rate,
    /// Initial velocity, m/s.
    pub velocity: Vec3,
    /// Inserts every this many steps.
    pub every: u64,
    /// Start and stop times, s.
    pub start: f64,
    /// See `start`.
    pub stop: f64,
    /// Inserted so far: count and mass (kg).
    pub inserted: (u64, f64),
    /// The generator's state.
    rng: u64,
    /// The radius of the next sphere (drawn ahead, so a mass rate knows what is due).
    next_radius: f64,
}

/// One step of SplitMix64: a new state and a uniform number in [0, 1).
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

impl SizeDistribution {
    /// A radius drawn by number weight.
    fn draw(&self, rng: &mut u64) -> f64 {
        let total: f64 = self.weight.iter().sum();
        let mut u = uniform(rng) * total;
        for (r, w) in self.radius.iter().zip(&self.weight) {
            if u < *w {
                return *r;
            }
            u -= w;
        }
        *self.radius.last().expect("checked: not empty")
    }
}

/// A point of `region` where a sphere of radius `r` lies wholly inside (boxes and cylinders).
fn point_in(region: &Region, r: f64, rng: &mut u64) -> Option<Vec3> {
    match *region {
        Region::Box { lo, hi } => {
            let (a, b) = (lo + Vec3::repeat(r), hi - Vec3::repeat(r));
            if !(a.x <= b.x && a.y <= b.y && a.z <= b.z) {
                return None;
            }
            Some(Vec3::new(a.x + (b.x - a.x) * uniform(rng), a.y + (b.y - a.y) * uniform(rng), a.z + (b.z - a.z) * uniform(rng)))
        }
        Region::Cylinder { base, axis, radius, length } => {
            if radius <= r || length <= 2.0 * r {
                return None;
            }
            // Two unit vectors across the axis.
            let t = if axis.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
            let (e1, e2) = (axis.cross(&t).normalize(), axis.cross(&axis.cross(&t).normalize()));
            let (rho, phi) = ((radius - r) * uniform(rng).sqrt(), 2.0 * std::f64::consts::PI * uniform(rng));
            let along = r + (length - 2.0 * r) * uniform(rng);
            Some(base + axis * along + e1 * (rho * phi.cos()) + e2 * (rho * phi.sin()))
        }
        Region::Beyond { .. } => None,
    }
}

/// Tries per sphere before it waits for the next insertion.
const TRIES: usize = 200;

impl Simulation {
    /// Adds a source (see the module documentation) inserting into `region` (a box or a
    /// cylinder) spheres of material `material` with radii from `sizes`, at `rate`, with
    /// velocity `velocity`, every `every` steps from `start` to `stop` (s); `seed` picks its
    /// draws. Returns its index.
    #[allow(clippy::too_many_arguments)]
    pub fn add_source(
        &mut self,
        region: Region,
        sizes: SizeDistribution,
        material: MaterialId,
        rate: Rate,
        velocity: Vec3,
        every: u64,
        (start, stop): (f64, f64),
        seed: u64,
    ) -> Result<usize> {
        let region = region.checked()?;
        if matches!(region, Region::Beyond { .. }) {
            return Err(DemError::param("region", "beyond", "a source needs a box or a cylinder"));
        }
        let mat = *self.state.materials.get(material, "material")?;
        if mat.is_rigid() {
            return Err(DemError::param("material", material.0, "is rigid (youngs_modulus = inf); rigid materials are for walls only"));
        }
        if sizes.radius.is_empty() || sizes.radius.len() != sizes.weight.len() {
            return Err(DemError::param(
                "sizes",
                format!("{} radii, {} weights", sizes.radius.len(), sizes.weight.len()),
                "needs one weight per radius, at least one",
            ));
        }
        for &r in &sizes.radius {
            positive("radius", r)?;
        }
        if !sizes.weight.iter().all(|w| w.is_finite() && *w >= 0.0) || sizes.weight.iter().sum::<f64>() <= 0.0 {
            return Err(DemError::param("weights", format!("{:?}", sizes.weight), "must be finite, >= 0 and not all zero"));
        }
        let (Rate::Count(q) | Rate::Mass(q)) = rate;
        positive("rate", q)?;
        if !crate::math::finite(&velocity) {
            return Err(DemError::param("velocity", format!("{velocity:?}"), "must be finite"));
        }
        if every == 0 {
            return Err(DemError::param("every", 0, "must be at least 1 step"));
        }
        if !(start.is_finite() && start >= 0.0 && stop > start) {
            return Err(DemError::param("stop", stop, format!("must exceed start = {start} s (start finite and >= 0)")));
        }
        let rmax = sizes.radius.iter().copied().fold(0.0, f64::max);
        if point_in(&region, rmax, &mut 0).is_none() {
            return Err(DemError::param("region", format!("{region:?}"), format!("is too small for a sphere of radius {rmax} m")));
        }
        let mut rng = seed ^ 0x5851_f42d_4c95_7f2d;
        let next_radius = sizes.draw(&mut rng);
        self.state.sources.push(Source { region, sizes, material, rate, velocity, every, start, stop, inserted: (0, 0.0), rng, next_radius });
        Ok(self.state.sources.len() - 1)
    }

    /// Source `k`.
    pub fn source(&self, k: usize) -> Result<&Source> {
        self.state.sources.get(k).ok_or_else(|| DemError::param("source", k, format!("unknown source (have {})", self.state.sources.len())))
    }

    /// The sources' insertions due after the step just taken.
    pub(super) fn apply_sources(&mut self) -> Result<()> {
        let (steps, time) = (self.state.steps, self.state.time);
        for k in 0..self.state.sources.len() {
            let s = &self.state.sources[k];
            if steps % s.every != 0 || time < s.start {
                continue;
            }
            let density = self.state.materials.get(s.material, "material")?.density;
            let mass_of = |r: f64| density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            let elapsed = time.min(s.stop) - s.start;
            let mut src = s.clone();
            // The neighbours a new sphere could touch: the particles near the region, and the
            // new ones.
            let reach = 2.0 * src.sizes.radius.iter().copied().fold(0.0, f64::max);
            let (lo, hi) = bounds(&src.region, reach);
            let p = &self.state.particles;
            // (Along a periodic axis every particle is near: one may touch across the boundary.)
            let periodic = self.state.periodic;
            let near_along = |x: &Vec3, c: usize| periodic.span(c).is_some() || (x[c] >= lo[c] && x[c] <= hi[c]);
            let mut near: Vec<(Vec3, f64)> =
                p.state.position.iter().zip(&p.radius).filter(|(x, _)| (0..3).all(|c| near_along(x, c))).map(|(x, &r)| (*x, r)).collect();
            let mut new = Vec::new();
            let mut scratch = Vec::new();
            loop {
                let due = match src.rate {
                    Rate::Count(q) => src.inserted.0 < (q * elapsed).floor() as u64,
                    Rate::Mass(q) => src.inserted.1 + mass_of(src.next_radius) <= q * elapsed,
                };
                if !due {
                    break;
                }
                let r = src.next_radius;
                let mut placed = None;
                for _ in 0..TRIES {
                    let Some(x) = point_in(&src.region, r, &mut src.rng) else { break };
                    let x = self.wrapped(&x).0;
                    let clear = near.iter().all(|(y, ry)| (x - periodic.image(&x, y)).norm_squared() >= (r + ry) * (r + ry))
                        && self.state.walls.iter().all(|w| {
                            scratch.clear();
                            w.contacts(&x, r, &mut scratch);
                            scratch.is_empty()
                        });
                    if clear {
                        placed = Some(x);
                        break;
                    }
                }
                let Some(x) = placed else { break };
                near.push((x, r));
                new.push(NewParticle { position: x, radius: r, velocity: src.velocity, angular_velocity: Vec3::zeros() });
                src.inserted.0 += 1;
                src.inserted.1 += mass_of(r);
                src.next_radius = src.sizes.draw(&mut src.rng);
            }
            if !new.is_empty() {
                self.add_particles_with_overlap(&new, src.material, f64::INFINITY)?;
            }
            self.state.sources[k] = src;
        }
        Ok(())
    }
}

/// The box around `region` grown by `margin` on every side.
fn bounds(region: &Region, margin: f64) -> (Vec3, Vec3) {
    let m = Vec3::repeat(margin);
    match *region {
        Region::Box { lo, hi } => (lo - m, hi + m),
        Region::Cylinder { base, axis, radius, length } => {
            let end = base + axis * length;
            let r = Vec3::repeat(radius);
            (base.inf(&end) - r - m, base.sup(&end) + r + m)
        }
        Region::Beyond { .. } => (Vec3::repeat(f64::NEG_INFINITY), Vec3::repeat(f64::INFINITY)),
    }
}
