//! The wall contacts of a step, by block of particles: planes, boxes and meshes, histories
//! matched to the previous step's (a mesh contact follows a sphere across triangles).

use super::*;

/// How many particles ahead the wall loop fetches a particle's state.
pub(super) const WALL_LOOKAHEAD: usize = 4;

impl ForceContext<'_> {
    /// The wall contacts of the current state with rolling model `R`, into `blocks` by particle
    /// and wall.
    ///
    /// Their pieces are handed to `pass(pieces, work)`, which runs them (with the pair loop's:
    /// see [`ForceContext::evaluate_pairs`]); its result is returned.
    pub(super) fn evaluate_walls<R: RollingModel, T>(
        &self,
        mask: &[u64],
        blocks: &mut Vec<WallBlock>,
        pass: impl FnOnce(usize, &(dyn Fn(usize) + Sync)) -> T,
    ) -> T {
        let n = self.parts.len();
        blocks.resize_with(n.div_ceil(WALL_BLOCK), WallBlock::default);
        if self.walls.is_empty() {
            blocks.iter_mut().for_each(|b| {
                b.records.clear();
                b.energy.clear();
                b.load.clear();
            });
            return pass(0, &|_| {});
        }
        // Particles whose every wall is masked and not a candidate are skipped on one test
        // (most of a bed; `walls_of` is kept out of line so nothing of it runs for them).
        let every = if self.walls.len() >= 64 { u64::MAX } else { (1u64 << self.walls.len()) - 1 };
        let all_masked = self.walls.len() <= 64 && self.masked & every == every;
        let nb = blocks.len();
        let all = Disjoint::new(blocks);
        // Energy tracking and adhesion are chosen here, once per step: the loop of a scene
        // without them carries none of their code.
        macro_rules! run {
            ($e:literal, $c:literal) => {
                pass(nb.div_ceil(BLOCKS_PER_PIECE), &|piece| {
                    for b in piece_range(piece, BLOCKS_PER_PIECE, nb) {
                        // SAFETY: each piece alone touches its blocks.
                        self.wall_block::<R, $e, $c>(b, unsafe { all.at(b) }, mask, all_masked);
                    }
                })
            };
        }
        match (self.track_energy, self.params.cohesive()) {
            (false, false) => run!(false, false),
            (false, true) => run!(false, true),
            (true, false) => run!(true, false),
            (true, true) => run!(true, true),
        }
    }

    /// The wall contacts of the particles of block `b` (see [`ForceContext::evaluate_walls`]),
    /// with their energy terms if `E`, with adhesion if `C`.
    pub(super) fn wall_block<R: RollingModel, const E: bool, const C: bool>(&self, b: usize, block: &mut WallBlock, mask: &[u64], all_masked: bool) {
        let n = self.parts.len();
        block.records.clear();
        block.energy.clear();
        // The accepted records of the block are in particle order: a cursor finds each
        // particle's.
        let prev: &[WallRecord] = self.prev_walls.get(b).map_or(&[], |bl| &bl.records);
        let mut cursor = 0;
        // The particles to test (under masks, the few near a wall, scattered through
        // memory the pair loop has moved past): their data is fetched a few ahead.
        let mut todo = [0u32; WALL_BLOCK];
        let mut m = 0;
        let particles = piece_range(b, WALL_BLOCK, n);
        for (o, &bits) in mask[particles.clone()].iter().enumerate() {
            todo[m] = (particles.start + o) as u32;
            m += (!all_masked || bits != 0) as usize;
        }
        for t in 0..m {
            if let Some(&ahead) = todo[..m].get(t + WALL_LOOKAHEAD) {
                self.prefetch(ahead as usize);
            }
            let a = todo[t] as usize;
            while prev.get(cursor).is_some_and(|r| (r.a as usize) < a) {
                cursor += 1;
            }
            let mine = prev[cursor..].iter().take_while(|r| r.a as usize == a).count();
            self.walls_of::<R, E, C>(a, mask[a], &prev[cursor..cursor + mine], block);
        }
        block.sum_loads();
        // A block keeps its buffer between steps, but not the peak of a past flow through it.
        let len = block.records.len();
        if block.records.capacity() > len + len / 2 + 16 {
            block.records.shrink_to(len + len / 4 + 8);
        }
    }

    /// Asks the processor to start loading the state of particle `a` (a hint: no effect on
    /// results).
    #[inline(always)]
    pub(super) fn prefetch(&self, a: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let (p, s) = (self.parts, self.state);
            let at = |v: &[Vec3]| v.as_ptr().wrapping_add(a) as *const i8;
            for x in [at(s.position), at(s.velocity), at(s.angular_velocity)] {
                // SAFETY: a prefetch never faults; `a` is in range anyway. A Vec3 may straddle
                // two lines.
                unsafe {
                    _mm_prefetch::<_MM_HINT_T0>(x);
                    _mm_prefetch::<_MM_HINT_T0>(x.wrapping_add(size_of::<Vec3>() - 1));
                }
            }
            for v in [&p.radius, &p.mass, &p.inertia] {
                // SAFETY: as above.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(v.as_ptr().wrapping_add(a) as *const i8) };
            }
        }
    }

    /// History of a wall contact among the particle's accepted ones (`prev`): planes and boxes
    /// by their sub-contact id; meshes by matching the normal to its previous contacts with wall `w`, so the history follows a
    /// sphere from one triangle to its neighbour.
    #[inline(always)]
    /// Also says whether the contact was among them.
    pub(super) fn wall_history(prev: &[WallRecord], w: u32, sub: u8, normal: &Vec3, mesh: bool, taken: &mut [bool; 8]) -> (u8, ContactHistory, bool) {
        if !mesh {
            let found = prev.iter().filter(|r| r.w == w).find(|r| r.sub == sub).map(|r| r.history);
            return (sub, found.unwrap_or_default(), found.is_some());
        }
        let mut best: Option<(f64, u8, ContactHistory)> = None;
        for r in prev.iter().filter(|r| r.w == w) {
            if taken[r.sub as usize] {
                continue;
            }
            let d = r.normal.dot(normal);
            if d > 0.5 && best.is_none_or(|b| d > b.0) {
                best = Some((d, r.sub, r.history));
            }
        }
        let found = best.is_some();
        let (s, h) = match best {
            Some((_, s, h)) => (s, h),
            None => {
                let used = |s: u8| prev.iter().filter(|r| r.w == w).any(|r| r.sub == s);
                let free = (0..crate::walls::MAX_MESH_CONTACTS as u8)
                    .find(|&s| !taken[s as usize] && !used(s))
                    .or_else(|| (0..crate::walls::MAX_MESH_CONTACTS as u8).find(|&s| !taken[s as usize]))
                    .unwrap_or(0);
                (free, ContactHistory::default())
            }
        };
        taken[s as usize] = true;
        (s, h, found)
    }

    /// A mesh contact seen from the side the sphere came from. A mesh face has two sides: a sphere
    /// pressed into one so far that its centre crosses the face (soft particles hit hard: an
    /// overlap of a radius takes 2.9 m/s for the seed's 10 mm pellets) would find itself touching
    /// the other side and be pushed on through. If the previous step had a contact with wall `w`
    /// whose normal is opposite this one's and the two are close enough for the centre to have
    /// crossed between them (their distances to the face, r − overlap each, add up to less than
    /// half a radius), the contact keeps the previous side: the normal is turned back and the
    /// overlap measured from that side, r + distance. The contact then matches its history and
    /// pushes the sphere back, as a plane would.
    #[inline(always)]
    pub(super) fn through(prev: &[WallRecord], w: u32, wc: crate::walls::WallContact, r: f64) -> crate::walls::WallContact {
        let crossed = prev.iter().filter(|q| q.w == w).any(|q| q.normal.dot(&wc.normal) < -0.5 && 2.0 * r - q.overlap - wc.overlap < 0.5 * r);
        if crossed {
            crate::walls::WallContact { normal: -wc.normal, overlap: 2.0 * r - wc.overlap }
        } else {
            wc
        }
    }

    /// How far past touching a JKR contact of particle `a` with `wall` holds (0 without JKR).
    #[inline(never)]
    fn wall_reach(&self, a: usize, wall: &Wall) -> f64 {
        let q = self.params(self.parts.material[a], wall.material);
        q.cohesion.reach(self.parts.radius[a], q.moduli.youngs)
    }

    /// Contacts of particle `a` with the walls, appended to `block.records` (`prev`: its accepted
    /// wall contacts), with their energy terms if `E`, with adhesion if `C` (see
    /// [`ForceContext::evaluate_walls`]). Masked walls are tested only if their bit is set in
    /// `candidates`.
    #[inline(never)]
    pub(super) fn walls_of<R: RollingModel, const E: bool, const C: bool>(&self, a: usize, candidates: u64, prev: &[WallRecord], block: &mut WallBlock) {
        let (p, s) = (self.parts, self.state);
        let x = s.position[a];
        let r = p.radius[a];
        let skip = self.masked & !candidates;
        for (w, wall) in self.walls.iter().enumerate() {
            if w < 64 && skip & (1 << w) != 0 {
                continue;
            }
            block.scratch.clear();
            // A JKR contact holds while stretched less than its reach δ_c: the wall is searched
            // that much further, and a contact not touching kept only if it was accepted.
            let sticky = C && self.params.sticky();
            let reach = if sticky { self.wall_reach(a, wall) } else { 0.0 };
            wall.contacts(&x, if sticky { r + reach } else { r }, &mut block.scratch);
            let mut taken = [false; 8];
            for &(sub, wc) in &block.scratch {
                let wc = if sticky { crate::walls::WallContact { overlap: wc.overlap - reach, ..wc } } else { wc };
                let wc = if wall.is_mesh() { Self::through(prev, w as u32, wc, r) } else { wc };
                let n = wc.normal;
                let point = x - n * (r - 0.5 * wc.overlap);
                let lever_i = point - x;
                let wall_velocity = wall.velocity_at(&point, self.time);
                let wall_omega = wall.angular_velocity(self.time);
                let velocity = s.velocity[a] + s.angular_velocity[a].cross(&lever_i) - wall_velocity;
                let input = ContactInput {
                    normal: n,
                    overlap: wc.overlap,
                    lever_i,
                    lever_j: Vec3::zeros(),
                    velocity,
                    radius: r,
                    mass: p.mass[a],
                    bodies: Bodies {
                        omega_i: s.angular_velocity[a],
                        omega_j: wall_omega,
                        radius_i: r,
                        radius_j: f64::INFINITY,
                        mass_i: p.mass[a],
                        mass_j: f64::INFINITY,
                        inertia_i: p.inertia[a],
                        inertia_j: f64::INFINITY,
                        wall: true,
                    },
                };
                let (sub, mut history, found) = Self::wall_history(prev, w as u32, sub, &n, wall.is_mesh(), &mut taken);
                if sticky && wc.overlap <= 0.0 && !found {
                    taken[sub as usize] = false;
                    continue;
                }
                let params = self.params(p.material[a], wall.material);
                let forces = if E {
                    let (forces, detail) = contact::resolve_history_in::<R, true, C>(params, &input, &mut history, self.dt);
                    let mut e = ContactEnergy::of(&detail, &forces, &s.angular_velocity[a], &wall_omega, Some(&wall_velocity), self.dt);
                    if !found {
                        e.adhesion = params.cohesion.formation_loss(r, params.moduli.youngs);
                    }
                    block.energy.push(e);
                    forces
                } else {
                    contact::resolve_history_in::<R, false, C>(params, &input, &mut history, self.dt).0
                };
                block.records.push(WallRecord {
                    a: a as u32,
                    w: w as u32,
                    sub,
                    overlap: wc.overlap,
                    normal: n,
                    point,
                    forces: WallForces::from_forces(&forces),
                    history,
                });
            }
        }
    }
}
