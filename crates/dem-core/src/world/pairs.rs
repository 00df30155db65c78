//! The particle-pair contacts of a step: the contact test, then the contact law over the
//! neighbour list cut into pieces, side by side in vector lanes where the laws can share them;
//! each particle's sum taken in list order whatever the cut (the same bits on any thread count).

use super::*;

/// Positions and velocities of the state being evaluated (its forces are written apart).
#[derive(Clone, Copy)]
pub(super) struct Kinematics<'a> {
    pub(super) position: &'a [Vec3],
    pub(super) velocity: &'a [Vec3],
    pub(super) angular_velocity: &'a [Vec3],
}

/// A contact's share of a particle's sums, left by a piece of the pair loop to the piece that
/// owns the particle, added after the loop (see [`ForceContext::evaluate_pairs`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Replay {
    pub(super) particle: u32,
    pub(super) j_side: bool,
    pub(super) forces: PairForces,
}

/// One piece's replays, by block of [`WALL_BLOCK`] particles, in list order within a block:
/// the sums' pass adds a block's, in parallel with the others'.
#[derive(Debug, Default)]
pub(super) struct Replays {
    pub(super) block: Vec<Vec<Replay>>,
}

impl Replays {
    /// Empties the blocks (keeping their room), for `blocks` blocks.
    pub(super) fn reset(&mut self, blocks: usize) {
        self.block.resize_with(blocks, Vec::new);
        self.block.truncate(blocks);
        self.block.iter_mut().for_each(Vec::clear);
    }

    #[inline(always)]
    pub(super) fn push(&mut self, r: Replay) {
        self.block[r.particle as usize / WALL_BLOCK].push(r);
    }
}

/// How the pair loop finds a contact's slot in the accepted evaluation (see `crate::neighbors`).
#[derive(Clone, Copy)]
pub(super) enum Accepted<'a> {
    /// The accepted contacts' list indices, ascending: found alongside.
    InOrder(&'a [u32]),
    /// Per listed pair, after a rebuild: its slot or [`NONE`].
    BySlot(&'a [u32]),
}

/// Where a piece of the pair loop is in the inputs it walks in list order: the run of the
/// contact test holding the contact, and the accepted contacts.
pub(super) struct Cursor {
    pub(super) run: usize,
    pub(super) accepted: usize,
}

/// What every piece of the pair loop reads.
pub(super) struct PieceInput<'a, H> {
    pub(super) pairs: &'a [(u32, u32)],
    /// The contacts' distances, the contact test's runs in place: run c starts at `c * piece`
    /// and holds contacts `runs[c]..runs[c + 1]`.
    pub(super) dist: &'a [f64],
    pub(super) runs: &'a [usize; TEST_PIECES + 1],
    pub(super) piece: usize,
    /// The contacts' list indices, in the runs like `dist`.
    pub(super) ids: &'a [u32],
    pub(super) accepted: Accepted<'a>,
    pub(super) prev_hist: &'a [H],
    pub(super) first_pair: &'a [u32],
    pub(super) force: Disjoint<Vec3>,
    pub(super) torque: Disjoint<Vec3>,
}

impl<H> PieceInput<'_, H> {
    /// The run holding contact `o`.
    pub(super) fn run_of(&self, o: usize) -> usize {
        self.runs.partition_point(|&s| s <= o).saturating_sub(1)
    }

    /// The list index of contact `o` (< the number of contacts).
    pub(super) fn id(&self, o: usize) -> u32 {
        let run = self.run_of(o);
        self.ids[run * self.piece + o - self.runs[run]]
    }

    /// Writes the list indices of contacts `start..start + out.len()` to `out`, run by run.
    pub(super) fn copy_ids(&self, start: usize, out: &mut [MaybeUninit<u32>]) {
        let (mut o, mut run) = (start, self.run_of(start));
        let mut rest = out;
        while !rest.is_empty() {
            let take = (self.runs[run + 1] - o).min(rest.len());
            let from = run * self.piece + o - self.runs[run];
            let (now, later) = rest.split_at_mut(take);
            for (d, &k) in now.iter_mut().zip(&self.ids[from..from + take]) {
                d.write(k);
            }
            (rest, o, run) = (later, o + take, run + 1);
        }
    }

    /// The cursor of a piece whose first contact is `start`, of list index `first` (none for
    /// an empty piece).
    pub(super) fn cursor(&self, start: usize, first: Option<u32>) -> Cursor {
        let run = self.run_of(start);
        let accepted = match (self.accepted, first) {
            (Accepted::InOrder(prev), Some(k)) => prev.partition_point(|&p| p < k),
            _ => 0,
        };
        Cursor { run, accepted }
    }

    /// The distance of contact `o` (at or after the cursor's).
    #[inline(always)]
    pub(super) fn dist(&self, at: &mut Cursor, o: usize) -> f64 {
        while o >= self.runs[at.run + 1] {
            at.run += 1;
        }
        self.dist[at.run * self.piece + o - self.runs[at.run]]
    }

    /// The slot in the accepted evaluation of the contact of listed pair `k` (at or after the
    /// cursor's), or [`NONE`] for a new contact.
    #[inline(always)]
    pub(super) fn accepted_slot(&self, at: &mut Cursor, k: u32) -> u32 {
        match self.accepted {
            Accepted::BySlot(slots) => slots[k as usize],
            Accepted::InOrder(prev) => {
                while prev.get(at.accepted).is_some_and(|&p| p < k) {
                    at.accepted += 1;
                }
                if prev.get(at.accepted) == Some(&k) {
                    at.accepted += 1;
                    at.accepted as u32 - 1
                } else {
                    NONE
                }
            }
        }
    }

    /// [`PieceInput::accepted_slot`] of `N` contacts in list order, `ks`; at once when they
    /// are the next `N` accepted ones (most groups, in a bed that has settled).
    #[inline(always)]
    pub(super) fn accepted_slots<const N: usize>(&self, at: &mut Cursor, ks: &[usize; N]) -> [u32; N] {
        if let Accepted::InOrder(prev) = self.accepted {
            let a = at.accepted;
            if prev.get(a..a + N).is_some_and(|p| (0..N).all(|l| p[l] as usize == ks[l])) {
                at.accepted += N;
                return std::array::from_fn(|l| (a + l) as u32);
            }
        }
        std::array::from_fn(|l| self.accepted_slot(at, ks[l] as u32))
    }

    /// [`PieceInput::dist`] of contacts `o..o + N`; at once when they are in one run.
    #[inline(always)]
    pub(super) fn dists<const N: usize>(&self, at: &mut Cursor, o: usize) -> [f64; N] {
        let (first, end) = (self.runs[at.run], self.runs[at.run + 1]);
        if o >= first && o + N <= end {
            let base = at.run * self.piece + o - first;
            return std::array::from_fn(|l| self.dist[base + l]);
        }
        std::array::from_fn(|l| self.dist(at, o + l))
    }

    /// Adds the forces `pf` of the contact of particles `(i, j)` to their sums, in the piece
    /// whose first list index is `first_list`, or leaves them to the replay `rep`.
    #[inline(always)]
    pub(super) fn add(&self, (i, j): (u32, u32), pf: &PairForces, first_list: u32, rep: &mut Replays) {
        for (k, j_side) in [(i, false), (j, true)] {
            // SAFETY: a particle's sum is written only by the piece that owns it: the piece
            // holding its first listed pair; the others leave it to the replay.
            if self.first_pair[k as usize] >= first_list {
                unsafe { pf.add_to(j_side, self.force.at(k as usize), self.torque.at(k as usize)) };
            } else {
                rep.push(Replay { particle: k, j_side, forces: *pf });
            }
        }
    }
}

/// One piece of the contact test (see [`ForceContext::evaluate_pairs`]): the listed pairs
/// `pairs`, whose list indices start at `first`, and where their results go.
pub(super) struct TestPiece<'a> {
    pub(super) pairs: &'a [(u32, u32)],
    pub(super) first: u32,
    /// The contacts' distances between the centres, packed from the start (room for every pair).
    pub(super) dists: &'a mut [f64],
    /// The contacts' list indices, likewise.
    pub(super) out: &'a mut [u32],
}

/// The contact test of `t`, `N` pairs side by side (then one by one): the same operations as
/// `pair_geometry`'s, so the same bits and every pair kept a contact. Returns the number of
/// contacts. With periodic axes each pair is tested at its nearest image; the choice is made
/// here, once, so the loop without them is the one it always was.
#[inline(always)]
pub(super) fn test_piece<const N: usize>(position: &[Vec3], radius: &[f64], periodic: Option<&Periodic>, t: TestPiece<'_>) -> u32
where
    W<N>: Simd<N>,
{
    match periodic {
        None => test_piece_in::<N, false>(position, radius, &Periodic::default(), t),
        Some(p) => test_piece_in::<N, true>(position, radius, p, t),
    }
}

/// [`test_piece`] with (`P`) or without periodic images.
#[inline(always)]
fn test_piece_in<const N: usize, const P: bool>(position: &[Vec3], radius: &[f64], periodic: &Periodic, t: TestPiece<'_>) -> u32
where
    W<N>: Simd<N>,
{
    let periodic = P.then_some(periodic);
    let mut n = 0u32;
    // Written whether touching or not (branch-free), kept only if touching; `n <= k`, in range.
    #[inline(always)]
    pub(super) fn record(t: &mut TestPiece<'_>, n: &mut u32, k: usize, dist: f64, touching: bool) {
        t.dists[*n as usize] = dist;
        t.out[*n as usize] = t.first + k as u32;
        *n += touching as u32;
    }
    let mut t = t;
    let whole = t.pairs.len() / N * N;
    for k in (0..whole).step_by(N) {
        let i: [usize; N] = std::array::from_fn(|l| t.pairs[k + l].0 as usize);
        let j: [usize; N] = std::array::from_fn(|l| t.pairs[k + l].1 as usize);
        let xi = F::<N>::gather(std::array::from_fn(|l| &position[i[l]]));
        let xj = partners::<N>(position, &i, &j, periodic);
        let dist = pair::distance::<F<N>>(&xi, &xj);
        let (touching, _) = pair::touch(F::from_fn(|l| radius[i[l]]), F::from_fn(|l| radius[j[l]]), dist);
        for l in 0..N {
            record(&mut t, &mut n, k + l, dist.lane(l), touching.lane(l));
        }
    }
    for k in whole..t.pairs.len() {
        let (i, j) = (t.pairs[k].0 as usize, t.pairs[k].1 as usize);
        let dist = pair::distance::<f64>(&position[i], &partner(position, i, j, periodic));
        record(&mut t, &mut n, k, dist, pair::touch(radius[i], radius[j], dist).0);
    }
    n
}

/// The positions of the pairs' j particles, `N` side by side: with periodic axes, each one's
/// image nearest its i (see [`crate::periodic`]).
#[inline(always)]
pub(super) fn partners<const N: usize>(position: &[Vec3], i: &[usize; N], j: &[usize; N], periodic: Option<&Periodic>) -> <F<N> as Real>::V
where
    W<N>: Simd<N>,
{
    match periodic {
        None => F::<N>::gather(std::array::from_fn(|l| &position[j[l]])),
        Some(p) => {
            let image: [Vec3; N] = std::array::from_fn(|l| p.image(&position[i[l]], &position[j[l]]));
            F::<N>::gather(std::array::from_fn(|l| &image[l]))
        }
    }
}

/// The position of a pair's j particle: with periodic axes, its image nearest i.
#[inline(always)]
pub(super) fn partner(position: &[Vec3], i: usize, j: usize, periodic: Option<&Periodic>) -> Vec3 {
    match periodic {
        None => position[j],
        Some(p) => p.image(&position[i], &position[j]),
    }
}

impl ForceContext<'_> {
    /// The contact test of `t` when some pair's contacts hold beyond touching (JKR, see
    /// [`crate::contact::cohesion`]): a pair is a contact when its spheres touch, as in
    /// [`test_piece`] (the same bits), or when it was an accepted contact (`accepted`) and is
    /// stretched less than its reach δ_c. One by one; returns the number of contacts.
    pub(super) fn sticky_contacts(&self, accepted: Accepted<'_>, t: TestPiece<'_>) -> u32 {
        let (p, position) = (self.parts, self.state.position);
        let mut cursor = match accepted {
            Accepted::InOrder(prev) => prev.partition_point(|&q| q < t.first),
            Accepted::BySlot(_) => 0,
        };
        let mut n = 0u32;
        for (k, &(i, j)) in t.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let dist = pair::distance::<f64>(&position[i], &partner(position, i, j, self.periodic.as_ref()));
            let (mut keep, overlap) = pair::touch(ri, rj, dist);
            let id = t.first + k as u32;
            if !keep && dist != 0.0 {
                let q = self.params(p.material[i], p.material[j]);
                if q.cohesion.holds(overlap, ri * rj / (ri + rj), q.moduli.youngs) {
                    keep = match accepted {
                        Accepted::BySlot(slots) => slots[id as usize] != NONE,
                        Accepted::InOrder(prev) => {
                            while prev.get(cursor).is_some_and(|&q| q < id) {
                                cursor += 1;
                            }
                            prev.get(cursor) == Some(&id)
                        }
                    };
                }
            }
            t.dists[n as usize] = dist;
            t.out[n as usize] = id;
            n += keep as u32;
        }
        n
    }
}

/// [`test_piece`] with the widest lanes the processor has (see [`SIMD_DISPATCH`]).
pub(super) fn test_contacts(position: &[Vec3], radius: &[f64], periodic: Option<&Periodic>, t: TestPiece<'_>) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if SIMD_DISPATCH.load(std::sync::atomic::Ordering::Relaxed) && std::arch::is_x86_feature_detected!("avx") {
        #[target_feature(enable = "avx")]
        unsafe fn avx(position: &[Vec3], radius: &[f64], periodic: Option<&Periodic>, t: TestPiece<'_>) -> u32 {
            test_piece::<4>(position, radius, periodic, t)
        }
        // SAFETY: the processor has AVX (checked just above).
        return unsafe { avx(position, radius, periodic, t) };
    }
    test_piece::<2>(position, radius, periodic, t)
}

/// One piece of the pair loop's work: its contacts `start..start + hs.len()` (list indices `ks`,
/// all `>= first_list`) and where their results go: forces `fs` (when kept), histories `hs`,
/// energy terms `es` (when tracked), and the shares of force sums other pieces own (`rep`).
pub(super) struct Piece<'p, H> {
    pub(super) start: usize,
    pub(super) ks: &'p [u32],
    pub(super) first_list: u32,
    pub(super) fs: &'p mut [PairForces],
    pub(super) hs: &'p mut [H],
    pub(super) es: &'p mut [ContactEnergy],
    pub(super) rep: &'p mut Replays,
}

/// A method `$name` that is [`ForceContext::pair_piece`] compiled with the target features
/// `$features` (the caller checks that the processor has them).
macro_rules! pair_piece_with {
    ($name:ident, $features:literal, $lanes:literal, $doc:literal) => {
        #[doc = $doc]
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $name<R: RollingModel, const E: bool, const K: bool, const P: bool>(
            &self,
            input: &PieceInput<'_, (TangentialHistory, R::History)>,
            piece: Piece<'_, (TangentialHistory, R::History)>,
        ) {
            self.pair_piece::<R, E, K, P, $lanes>(input, piece)
        }
    };
}

/// Whether the pair loop runs the copy of itself compiled for the processor's widest vector
/// extension (AVX-512 or AVX; on by default). Every copy does the same IEEE operations in the
/// same order (no fused multiply-adds are formed), so the bits do not depend on it; a test
/// turns it off to check exactly that.
#[doc(hidden)]
pub static SIMD_DISPATCH: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(true);

impl ForceContext<'_> {
    pair_piece_with!(pair_piece_avx, "avx", 4, "[`ForceContext::pair_piece`] with AVX: four contacts per 256-bit register.");
    pair_piece_with!(
        pair_piece_avx512,
        "avx,avx2,avx512f,avx512vl",
        4,
        "[`ForceContext::pair_piece`] with AVX-512 on 256-bit registers: 32 of them, so the four lanes' chains spill less."
    );

    /// The particle-pair contacts of the current state with rolling model `R`: the touching
    /// pairs of the list, compacted into `next` in list order,
    /// their forces into `forces` (if kept) and added to the particles' (`sums`, which hold the
    /// weights).
    ///
    /// The contacts are cut into pieces, one per thread, each run by a thread of the team (see
    /// `crate::team`); the cuts follow the measured time per piece ([`PieceBalance`]). A
    /// particle's sum belongs to the piece holding its first listed pair: that piece adds to it
    /// directly, in list order; a later piece leaves its contacts with the particle in
    /// `replays`, by block of particles, which the caller's sums' pass adds, block by block in
    /// parallel, piece by piece within a block. Every particle's sum is thus taken in list order
    /// whatever the number of pieces: the same bits for any thread count, and no pass that
    /// gathers the forces back per particle.
    ///
    /// `walls` is an independent pass's `wall_pieces` pieces (the wall contacts'), run in the
    /// same pass behind the pair pieces ([`Team::run_both`]): a thread whose pair piece ends
    /// early takes wall pieces, which balances the pass better than the measured cuts can
    /// (a piece's time varies from step to step). Returns the part of the pass's time that the
    /// wall pieces took, in proportion to their pieces' times.
    pub(super) fn evaluate_pairs<R: RollingModel>(
        &self,
        list: &NeighborList,
        cur: &PairContacts,
        out: &mut PairWork,
        sums: (&mut [Vec3], &mut [Vec3]),
        (wall_pieces, walls): (usize, &(dyn Fn(usize) + Sync)),
    ) -> Result<f64> {
        let (p, s) = (self.parts, self.state);
        let pairs = &list.pairs;
        let PairWork { next, forces, energy, replays, balance, dist, ids } = out;
        // Which pairs touch (a distance test), in list order: the list is cut into a fixed
        // number of pieces (the same for any thread count). Each piece, in parallel, tests its
        // pairs and writes its contacts' list indices and distances, packed, from the piece's
        // own start in `ids` and `dist` (which have room for the whole list): runs that
        // `PieceInput` reads through. Each piece of the pair loop then copies its contacts'
        // list indices, in order, to their place in `next.pair`. Nothing is written per listed
        // pair but its test's result. (Room is made first: a failure is a `DemError::Memory`
        // and the step is not taken.)
        reserve_headroom(dist, pairs.len(), "the contact test's distances")?;
        reserve_headroom(ids, pairs.len(), "the contact test's indices")?;
        let piece = pairs.len().div_ceil(TEST_PIECES).max(1);
        let mut counts = [0u32; TEST_PIECES];
        let accepted = if list.carried { Accepted::BySlot(&list.prev_slot) } else { Accepted::InOrder(&cur.pair) };
        let sticky = self.params.sticky();
        dist.resize(pairs.len(), 0.0);
        ids.resize(pairs.len(), 0);
        {
            let (dists, outs, cs) = (Disjoint::new(&mut dist[..]), Disjoint::new(&mut ids[..]), Disjoint::new(&mut counts));
            self.team.run_ranges(pairs.len(), piece, &|r| {
                // SAFETY: each piece alone touches the results of its pairs `r` and its count.
                let (dists, out, count) = unsafe { (dists.slice(r.clone()), outs.slice(r.clone()), cs.at(r.start / piece)) };
                let t = TestPiece { pairs: &pairs[r.clone()], first: r.start as u32, dists, out };
                *count = if sticky { self.sticky_contacts(accepted, t) } else { test_contacts(s.position, &p.radius, self.periodic.as_ref(), t) };
            });
        }
        let mut runs = [0usize; TEST_PIECES + 1];
        for c in 0..TEST_PIECES {
            runs[c + 1] = runs[c] + counts[c] as usize;
        }
        let m = runs[TEST_PIECES];
        // `next.pair` gets no zeros: the pieces of the pair loop write its `m` entries.
        next.pair.clear();
        // Room for the evaluation's contacts first (it changes no state: a failure is a
        // `DemError::Memory` and the step is not taken).
        reserve_headroom(&mut next.pair, m, "the contacts")?;
        let hist = <R::History as Stored>::get_mut(&mut next.history);
        reserve_headroom(hist, m, "the contact histories")?;
        hist.resize(m, Default::default());
        let prev_hist = <R::History as Stored>::get(&cur.history).map_or(&[][..], |v| v.as_slice());
        let pieces = (PIECES_PER_THREAD * rayon::current_num_threads()).clamp(1, MAX_PIECES).min(m.max(1));
        let mut bounds = [0usize; MAX_PIECES + 1];
        balance.bounds(pieces, m, &mut bounds);
        let bounds = &bounds[..=pieces];
        if replays.len() < pieces {
            replays.resize_with(pieces, Replays::default);
        }
        replays.truncate(pieces);
        let blocks = p.len().div_ceil(WALL_BLOCK);
        replays.iter_mut().for_each(|r| r.reset(blocks));
        let (force, torque) = sums;
        let input = PieceInput {
            pairs: &list.pairs,
            dist,
            runs: &runs,
            piece,
            ids,
            accepted,
            prev_hist,
            first_pair: &list.first_pair,
            force: Disjoint::new(force),
            torque: Disjoint::new(torque),
        };
        // The first list index of each piece (0 for the first: it owns every particle it meets).
        let first_list: [u32; MAX_PIECES] = std::array::from_fn(|c| if c == 0 || c >= pieces { 0 } else { input.id(bounds[c]) });
        let ids_out = Disjoint::new(&mut next.pair.spare_capacity_mut()[..m]);
        // The outputs not asked for are left empty (no allocation).
        let (keep, track) = (self.keep_forces, self.track_energy);
        if keep {
            reserve_headroom(forces, m, "the contact forces")?;
            forces.resize(m, PairForces::default());
        } else {
            forces.clear();
        }
        energy.clear();
        if track {
            reserve_headroom(energy, m, "the contact energies")?;
            energy.resize(m, ContactEnergy::default());
        }
        let fs = Disjoint::new(&mut forces[..]);
        let es = Disjoint::new(&mut energy[..]);
        let hs = Disjoint::new(hist);
        // Each piece's time, for the next evaluation's cuts.
        let mut times = [0.0f64; MAX_PIECES];
        let (reps, ts) = (Disjoint::new(replays), Disjoint::new(&mut times));
        let walls_ns = std::sync::atomic::AtomicU64::new(0);
        let pass_start = std::time::Instant::now();
        macro_rules! pass {
            ($e:literal, $k:literal) => {
                self.team.run_both(pieces, wall_pieces, &|c| {
                    if c >= pieces {
                        let start = std::time::Instant::now();
                        walls(c - pieces);
                        walls_ns.fetch_add(start.elapsed().as_nanos() as u64, std::sync::atomic::Ordering::Relaxed);
                        return;
                    }
                    let r = bounds[c]..bounds[c + 1];
                    // SAFETY: piece c alone touches contacts `r`, replay c and time c.
                    let (fs, hs, es, rep, t) = unsafe {
                        (fs.slice(if $k { r.clone() } else { 0..0 }), hs.slice(r.clone()), es.slice(if $e { r.clone() } else { 0..0 }), reps.at(c), ts.at(c))
                    };
                    let start = std::time::Instant::now();
                    // SAFETY: as above, for the list indices of contacts `r`, all written here.
                    let ks = unsafe { ids_out.slice(r.clone()) };
                    input.copy_ids(r.start, ks);
                    let ks = unsafe { std::slice::from_raw_parts(ks.as_ptr() as *const u32, ks.len()) };
                    self.run_piece::<R, $e, $k>(&input, Piece { start: r.start, ks, first_list: first_list[c], fs, hs, es, rep });
                    *t = start.elapsed().as_secs_f64();
                })
            };
        }
        match (track, keep) {
            (false, true) => pass!(false, true),
            (false, false) => pass!(false, false),
            (true, true) => pass!(true, true),
            (true, false) => pass!(true, false),
        }
        // SAFETY: the pieces cover contacts 0..m (`bounds` runs from 0 to m) and each wrote
        // its contacts' list indices.
        unsafe { next.pair.set_len(m) };
        balance.update(&times[..pieces]);
        // The pass's time, shared between the pairs and the walls as their pieces' times are.
        let (pair_time, walls_time) = (times[..pieces].iter().sum::<f64>(), walls_ns.into_inner() as f64 * 1e-9);
        let shared = pass_start.elapsed().as_secs_f64();
        Ok(if pair_time + walls_time > 0.0 { shared * walls_time / (pair_time + walls_time) } else { 0.0 })
    }

    /// [`ForceContext::pair_piece`], compiled for the widest vector extension the processor
    /// has (see [`SIMD_DISPATCH`]), with or without periodic images: chosen here, once per
    /// piece, so a scene without periodic axes runs a loop that has none of their code (inlined,
    /// the image test cost the peers' benchmark scene about 2 % of its pair loop).
    #[inline(always)]
    pub(super) fn run_piece<R: RollingModel, const E: bool, const K: bool>(
        &self,
        input: &PieceInput<'_, (TangentialHistory, R::History)>,
        piece: Piece<'_, (TangentialHistory, R::History)>,
    ) {
        if self.periodic.is_some() {
            self.run_piece_in::<R, E, K, true>(input, piece)
        } else {
            self.run_piece_in::<R, E, K, false>(input, piece)
        }
    }

    /// [`ForceContext::run_piece`] with (`P`) or without periodic images.
    #[inline(always)]
    fn run_piece_in<R: RollingModel, const E: bool, const K: bool, const P: bool>(
        &self,
        input: &PieceInput<'_, (TangentialHistory, R::History)>,
        piece: Piece<'_, (TangentialHistory, R::History)>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if SIMD_DISPATCH.load(std::sync::atomic::Ordering::Relaxed) {
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512vl") {
                // SAFETY: the processor has these extensions (checked just above).
                unsafe { self.pair_piece_avx512::<R, E, K, P>(input, piece) };
                return;
            }
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: as above.
                unsafe { self.pair_piece_avx::<R, E, K, P>(input, piece) };
                return;
            }
        }
        self.pair_piece::<R, E, K, P, 2>(input, piece)
    }

    /// One piece of the pair loop: contacts `start..start + hs.len()`, whose list indices are
    /// `>= first_list`, their forces written to `fs` when `K`, `LANES` contacts side by side
    /// where they can be (4 only in a copy compiled for AVX); see
    /// [`ForceContext::evaluate_pairs`].
    #[inline(always)]
    pub(super) fn pair_piece<R: RollingModel, const E: bool, const K: bool, const P: bool, const LANES: usize>(
        &self,
        input: &PieceInput<'_, (TangentialHistory, R::History)>,
        piece: Piece<'_, (TangentialHistory, R::History)>,
    ) {
        let Piece { start, ks, first_list, fs, hs, es, rep } = piece;
        let mut o = 0;
        let mut at = input.cursor(start, ks.first().copied());
        // Contacts side by side where their laws can share the lanes (the same bits): `N` of them
        // into `fs` and the sums, or false.
        macro_rules! side_by_side {
            ($n:literal) => {
                if let Some(pfs) = self.pair_lanes::<R, P, $n>(input, start + o, &ks[o..o + $n], &mut at, &mut hs[o..o + $n]) {
                    for (l, pf) in pfs.iter().enumerate() {
                        if K {
                            fs[o + l] = *pf;
                        }
                        input.add(input.pairs[ks[o + l] as usize], pf, first_list, rep);
                    }
                    o += $n;
                    true
                } else {
                    false
                }
            };
        }
        while o < hs.len() {
            if !E && R::HAS_LANES {
                if LANES == 4 && o + 4 <= hs.len() && side_by_side!(4) {
                    continue;
                }
                if o + 2 <= hs.len() && side_by_side!(2) {
                    continue;
                }
            }
            let k = ks[o] as usize;
            // A contact's histories from the accepted evaluation (fresh for a new contact).
            let slot = input.accepted_slot(&mut at, k as u32);
            let h = &mut hs[o];
            *h = if slot == NONE { Default::default() } else { input.prev_hist[slot as usize] };
            let (i, j) = input.pairs[k];
            let (pf, e) = self.pair::<R, E, P>(i as usize, j as usize, input.dist(&mut at, start + o), &mut h.0, &mut h.1, slot == NONE);
            if K {
                fs[o] = pf;
            }
            if E {
                es[o] = e;
            }
            input.add((i, j), &pf, first_list, rep);
            o += 1;
        }
    }

    /// The contacts `c..c + N` side by side ([`pair::resolve`]), their histories into `hs`;
    /// `None` (touching nothing) if their laws cannot share the lanes ([`pair::lane_coefs`]). `P`:
    /// compiled with periodic images ([`ForceContext::periodic_if`]).
    #[inline(always)]
    pub(super) fn pair_lanes<R: RollingModel, const P: bool, const N: usize>(
        &self,
        input: &PieceInput<'_, (TangentialHistory, R::History)>,
        c: usize,
        ids: &[u32],
        at: &mut Cursor,
        hs: &mut [(TangentialHistory, R::History)],
    ) -> Option<[PairForces; N]>
    where
        W<N>: Simd<N>,
    {
        let (p, s) = (self.parts, self.state);
        let ks: [usize; N] = std::array::from_fn(|l| ids[l] as usize);
        // (`from_fn` here, not `map`: `map` is not always inlined, and this runs per group.)
        let a: [usize; N] = std::array::from_fn(|l| input.pairs[ks[l]].0 as usize);
        let b: [usize; N] = std::array::from_fn(|l| input.pairs[ks[l]].1 as usize);
        let params = Coef::<F<N>, PairParams>::new(std::array::from_fn(|l| self.params(p.material[a[l]], p.material[b[l]])));
        let rp = pair::lane_coefs::<F<N>, R>(&params)?;
        // The accepted histories are read where they are and the new ones written in place:
        // nothing is copied through the stack.
        let fresh = <(TangentialHistory, R::History)>::default();
        // (The cursor moves only once the group is sure to be taken.)
        let slots = input.accepted_slots(at, &ks);
        let prev: [&(TangentialHistory, R::History); N] = std::array::from_fn(|l| match slots[l] {
            NONE => &fresh,
            slot => &input.prev_hist[slot as usize],
        });
        let next: &mut [_; N] = hs.try_into().expect("N histories");
        // (Functions, not closures: a closure called this often is not always inlined.)
        #[inline(always)]
        fn vec<const N: usize>(v: &[Vec3], ends: &[usize; N]) -> <F<N> as Real>::V
        where
            W<N>: Simd<N>,
        {
            F::<N>::gather(std::array::from_fn(|l| &v[ends[l]]))
        }
        #[inline(always)]
        fn num<const N: usize>(v: &[f64], ends: &[usize; N]) -> F<N>
        where
            W<N>: Simd<N>,
        {
            F::from_fn(|l| v[ends[l]])
        }
        let bodies = PairBodies {
            position: [vec(s.position, &a), partners::<N>(s.position, &a, &b, self.periodic_if::<P>())],
            dist: {
                let d = input.dists::<N>(at, c);
                F::from_fn(|l| d[l])
            },
            velocity: [vec(s.velocity, &a), vec(s.velocity, &b)],
            angular_velocity: [vec(s.angular_velocity, &a), vec(s.angular_velocity, &b)],
            radius: [num(&p.radius, &a), num(&p.radius, &b)],
            mass: [num(&p.mass, &a), num(&p.mass, &b)],
            inertia: [num(&p.inertia, &a), num(&p.inertia, &b)],
        };
        let out = pair::resolve::<F<N>, R>(&params, &rp, &bodies, prev, &mut next.each_mut(), self.dt);
        Some(std::array::from_fn(|l| PairForces { force: out.force.lane(l), torque_i: out.torque_i.lane(l), torque_j: out.torque_j.lane(l) }))
    }

    /// Contact of the touching particles at indices i, j (id i < id j), `dist` apart, updating
    /// `history` (`fresh`: a contact new in this evaluation); and its energy terms when `E`
    /// (else zeros, computing nothing extra).
    #[inline(always)]
    pub(super) fn pair<R: RollingModel, const E: bool, const P: bool>(
        &self,
        i: usize,
        j: usize,
        dist: f64,
        tangential: &mut TangentialHistory,
        rolling: &mut R::History,
        fresh: bool,
    ) -> (PairForces, ContactEnergy) {
        let (p, s) = (self.parts, self.state);
        let bodies = PairBodies::<f64> {
            position: [s.position[i], partner(s.position, i, j, self.periodic_if::<P>())],
            dist,
            velocity: [s.velocity[i], s.velocity[j]],
            angular_velocity: [s.angular_velocity[i], s.angular_velocity[j]],
            radius: [p.radius[i], p.radius[j]],
            mass: [p.mass[i], p.mass[j]],
            inertia: [p.inertia[i], p.inertia[j]],
        };
        let (touching, input) = pair::contact(&bodies);
        let params = self.params(p.material[i], p.material[j]);
        // (A JKR contact the contact test kept holds while stretched: see `sticky_contacts`.)
        if !(touching || (params.cohesion.is_jkr() && dist != 0.0)) {
            *tangential = TangentialHistory::default();
            *rolling = R::History::default();
            return Default::default();
        }
        let (forces, detail) = contact::resolve_detailed::<R, E>(params, &input, tangential, rolling, self.dt);
        let energy = if E {
            let mut e = ContactEnergy::of(&detail, &forces, &s.angular_velocity[i], &s.angular_velocity[j], None, self.dt);
            if fresh {
                e.adhesion = params.cohesion.formation_loss(input.radius, params.moduli.youngs);
            }
            e
        } else {
            ContactEnergy::default()
        };
        (PairForces::from_forces(&forces), energy)
    }
}
