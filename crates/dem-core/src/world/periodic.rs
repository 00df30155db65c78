//! Periodic boundaries of a simulation (see [`crate::periodic`]): setting them, and bringing
//! particles back into the span after each step and when they are placed.

use super::*;

impl Simulation {
    /// Makes `axis` (0, 1, 2 for x, y, z) periodic over [lo, hi) (`None`: no longer periodic).
    /// The particles must lie in the span, and no two may overlap through the new boundary by
    /// more than the insertion limit ([`Simulation::max_insert_overlap`]); otherwise the call is
    /// refused and nothing changes. Walls on the other axes are allowed; a wall must be uniform
    /// along a periodic axis (see [`crate::periodic`]). Takes effect at the next step (the
    /// neighbour list is rebuilt; contacts carry on).
    pub fn set_periodic(&mut self, axis: usize, span: Option<(f64, f64)>) -> Result<()> {
        let mut periodic = self.state.periodic;
        periodic.set(axis, span)?;
        let p = &self.state.particles;
        if let Some((lo, hi)) = span {
            let outside = |k: &usize| !(p.state.position[*k][axis] >= lo && p.state.position[*k][axis] < hi);
            let count = (0..p.len()).filter(outside).count();
            if let Some(k) = (0..p.len()).find(outside) {
                return Err(DemError::param(
                    "periodic",
                    format!("{} in [{lo}, {hi})", crate::periodic::AXES[axis]),
                    format!(
                        "{count} particles lie outside it (first: particle {} at {} = {}): the span must hold every particle",
                        p.id[k].0,
                        crate::periodic::AXES[axis],
                        p.state.position[k][axis]
                    ),
                ));
            }
            // Pairs that would overlap through the new boundary.
            let limit = self.max_insert_overlap();
            if limit.is_finite() && p.len() > 1 {
                let mut pairs = Vec::new();
                crate::broad_phase::CellList::default().overlapping_pairs_periodic(&p.state.position, &p.radius, &periodic, &mut pairs)?;
                let x = &p.state.position;
                let deep = pairs.iter().map(|&(a, b)| (a as usize, b as usize)).find(|&(a, b)| {
                    let across = p.radius[a] + p.radius[b] - (periodic.image(&x[a], &x[b]) - x[a]).norm();
                    let direct = p.radius[a] + p.radius[b] - (x[b] - x[a]).norm();
                    across > direct && across > limit * p.radius[a].min(p.radius[b])
                });
                if let Some((a, b)) = deep {
                    return Err(DemError::param(
                        "periodic",
                        format!("{} in [{lo}, {hi})", crate::periodic::AXES[axis]),
                        format!(
                            "particles {} and {} would overlap through the boundary by more than max_overlap = {:.1} % of the smaller radius: \
                             move the span or the particles",
                            p.id[a].0,
                            p.id[b].0,
                            100.0 * limit
                        ),
                    ));
                }
            }
        }
        let n = self.state.particles.len();
        let image = &mut self.state.particles.image;
        match (periodic.active(), image.as_mut()) {
            (false, _) => *image = None,
            (true, None) => *image = Some(vec![[0; 3]; n]),
            (true, Some(img)) => img.iter_mut().for_each(|i| i[axis] = 0),
        }
        self.state.periodic = periodic;
        self.state.list.invalidate();
        self.state.ready = false;
        Ok(())
    }

    /// The periodic boundaries (none by default).
    pub fn periodic(&self) -> &Periodic {
        &self.state.periodic
    }

    /// Each particle's position unwrapped across the periodic boundaries (`position + image · L`,
    /// see [`ParticleSet::image`]), in the engine's order; the positions themselves when no axis is
    /// periodic.
    pub fn unwrapped_positions(&self) -> Vec<Vec3> {
        let p = &self.state.particles;
        let l = self.state.periodic.lengths();
        match &p.image {
            Some(img) => p.state.position.iter().zip(img).map(|(x, i)| x + Vec3::from_fn(|a, _| i[a] as f64 * l[a])).collect(),
            None => p.state.position.clone(),
        }
    }

    /// Brings every particle that left the span of a periodic axis back into it, counting the
    /// crossing in its image flags; its position at the neighbour list's build moves with it
    /// (the list stays valid: the pairs meet through their nearest images). After each step.
    pub(super) fn wrap_periodic(&mut self) {
        let State { periodic, particles, list, .. } = &mut self.state;
        let Some(image) = particles.image.as_mut() else { return };
        for (k, (x, img)) in particles.state.position.iter_mut().zip(image.iter_mut()).enumerate() {
            let before = *x;
            if periodic.wrap(x, img) {
                list.shift_built(k, &(*x - before));
            }
        }
    }

    /// `x` brought into the span of the periodic axes, with the periods crossed.
    pub(super) fn wrapped(&self, x: &Vec3) -> (Vec3, [i32; 3]) {
        let (mut x, mut img) = (*x, [0; 3]);
        self.state.periodic.wrap(&mut x, &mut img);
        (x, img)
    }
}
