//! A uniform cell grid built by counting sort.
//!
//! The cell edge is at least the largest diameter plus the search margin, so spheres closer than
//! that lie in the same or adjacent cells. The grid spans the particles' bounding box; if that would need far more cells
//! than particles (a few particles spread far apart), the edge is enlarged.
//!
//! The pair search visits each pair of cells once (a half stencil: a cell and the 13 of its 26
//! neighbours that come after it in the grid's order), cell by cell, so a cell's neighbour spans
//! are found once for all its members; it reads the candidates' positions and radii from a copy
//! in cell order, so each span's candidates are contiguous in memory, and tests them without a
//! branch. Pairs come out grouped by their lower index, in index order: deterministic for any
//! thread count.
//!
//! Each particle may also have its own reach ([`Reach::Each`]: a fast particle's skin is larger
//! than a resting one's). The cells are then sized by the smallest reach, and the few particles
//! whose reach goes past the adjacent cells ("wide" ones) search the cells beyond them in a
//! second pass, so a few fast particles do not make every cell larger.

use crate::error::try_room;
use crate::math::Vec3;
use crate::periodic::Periodic;
use rayon::prelude::*;

/// Placement of the grid: lower corner, cell edge and its inverse, cells per axis.
struct Grid {
    lo: Vec3,
    h: f64,
    inv_h: f64,
    dims: [usize; 3],
}

/// How far past its radius each particle reaches in a pair search: a pair is listed when its
/// centres are closer than the sum of the two particles' radii and reaches.
#[derive(Debug, Clone, Copy)]
pub enum Reach<'a> {
    /// The same for every pair: R_a + R_b + margin (a Verlet list of skin `margin`).
    Margin(f64),
    /// Each particle's own, ≥ 0: R_a + s_a + R_b + s_b.
    Each(&'a [f64]),
}

impl Grid {
    #[inline(always)]
    fn coord(&self, x: &Vec3) -> [usize; 3] {
        // (`from_fn`, not `map`: `map` is not always inlined, and this runs per particle.)
        std::array::from_fn(|k| (((x[k] - self.lo[k]) * self.inv_h).min(1e12) as usize).min(self.dims[k] - 1))
    }
}

/// Reusable buffers of the cell grid.
#[derive(Debug, Clone, Default)]
pub struct CellList {
    cell_of: Vec<u32>,
    start: Vec<u32>,
    sorted: Vec<u32>,
    /// Position and radius of `sorted[s]` at `s`: the cells' contents, contiguous.
    sorted_xr: Vec<[f64; 4]>,
    /// Counting-sort offsets of the pairs by their lower index.
    group: Vec<u32>,
    /// The pair search's buffers, one per run of rows (kept between builds: growing fresh
    /// ones each build faulted in new pages).
    chunks: Vec<Vec<(u32, u32)>>,
    /// The second pass's buffers: pairs of a wide particle beyond the adjacent cells.
    far: Vec<Vec<(u32, u32)>>,
    /// The slots (in cell order) of the wide particles.
    wide: Vec<u32>,
    /// With periodic axes: the particles and their shifted copies that the search runs on.
    images: Images,
}

/// The points a search with periodic axes runs on: the particles (first, as given), then a
/// shifted copy of each one within reach of a boundary, for each shift it needs (see
/// [`Periodic::shifts`]), with the particle it copies.
#[derive(Debug, Clone, Default)]
struct Images {
    pos: Vec<Vec3>,
    radius: Vec<f64>,
    /// Each point's own reach, with [`Reach::Each`].
    share: Vec<f64>,
    /// Per copy (point n + c): the particle it copies.
    owner: Vec<u32>,
}

impl Images {
    /// The particles `pos`, `radius` (and `each` reach) and their copies across the boundaries
    /// of `periodic`: every particle within the longest pair reach of a boundary, plus how far
    /// any particle lies outside the span along that axis. Refused if a period is no more than
    /// twice that (see [`Periodic::check_reach`]).
    fn build(&mut self, periodic: &Periodic, pos: &[Vec3], radius: &[f64], margin: f64, each: Option<&[f64]>) -> crate::Result<()> {
        let reach = match each {
            None => 2.0 * radius.iter().copied().fold(0.0, f64::max) + margin,
            Some(s) => 2.0 * radius.iter().zip(s).map(|(r, s)| r + s).fold(0.0, f64::max),
        };
        let mut cut = Vec3::repeat(reach);
        for k in 0..3 {
            if let Some((lo, hi)) = periodic.span(k) {
                cut[k] += pos.iter().map(|x| (lo - x[k]).max(x[k] - hi)).fold(0.0, f64::max);
            }
        }
        periodic.check_reach(&cut)?;
        let n = pos.len();
        let what = || format!("the periodic images of {n} particles");
        for v in [&mut self.radius, &mut self.share] {
            v.clear();
            try_room(v, n, what)?;
        }
        self.pos.clear();
        try_room(&mut self.pos, n, what)?;
        self.owner.clear();
        self.pos.extend_from_slice(pos);
        self.radius.extend_from_slice(radius);
        if let Some(s) = each {
            self.share.extend_from_slice(s);
        }
        let mut shifts = Vec::with_capacity(8);
        for (k, x) in pos.iter().enumerate() {
            periodic.shifts(x, &cut, &mut shifts);
            for s in &shifts {
                if self.pos.try_reserve(1).is_err()
                    || self.radius.try_reserve(1).is_err()
                    || self.owner.try_reserve(1).is_err()
                    || self.share.try_reserve(1).is_err()
                {
                    return Err(crate::DemError::Memory { what: what(), bytes: 64 * self.pos.len() });
                }
                self.pos.push(x + s);
                self.radius.push(radius[k]);
                self.owner.push(k as u32);
                if let Some(e) = each {
                    self.share.push(e[k]);
                }
            }
        }
        Ok(())
    }

    /// The pair of particles a pair of points `(lo, hi)` (lo < hi) of a search over `n`
    /// particles and their copies stands for, or `None` if another point pair lists it: a pair
    /// of copies, or a particle and a copy of a lower index (the pair is listed once, from the
    /// copy of its higher index next to its lower one).
    #[inline(always)]
    fn pair(&self, n: usize, (lo, hi): (u32, u32)) -> Option<(u32, u32)> {
        if (hi as usize) < n {
            Some((lo, hi))
        } else if lo as usize >= n {
            None
        } else {
            let b = self.owner[hi as usize - n];
            (lo < b).then_some((lo, b))
        }
    }
}

impl CellList {
    /// Bytes held (capacities), for memory reports.
    pub fn bytes(&self) -> usize {
        (self.cell_of.capacity() + self.start.capacity() + self.sorted.capacity()) * 4
            + self.sorted_xr.capacity() * 32
            + self.group.capacity() * 4
            + self.chunks.iter().chain(&self.far).map(|c| c.capacity() * 8).sum::<usize>()
            + self.wide.capacity() * 4
    }

    /// Finds every pair (a, b), a < b, with |x_a − x_b| < R_a + R_b, appending to `out` (cleared).
    /// A [`crate::DemError::Memory`] if `out` cannot grow (then `out` is unchanged).
    pub fn overlapping_pairs(&mut self, pos: &[Vec3], radius: &[f64], out: &mut Vec<(u32, u32)>) -> crate::Result<()> {
        self.pairs_within(pos, radius, 0.0, out)
    }

    /// [`CellList::overlapping_pairs`] with periodic boundaries: pairs that overlap through
    /// their nearest images count too (each pair once). A [`crate::DemError::Parameter`] if a
    /// period is no more than twice the largest diameter plus how far a particle lies outside it.
    pub fn overlapping_pairs_periodic(&mut self, pos: &[Vec3], radius: &[f64], periodic: &Periodic, out: &mut Vec<(u32, u32)>) -> crate::Result<()> {
        self.pairs_within_first(pos, radius, Reach::Margin(0.0), periodic, out, None, &mut |_| Ok(()))
    }

    /// The particle indices in cell order (cells of the pair search's size, x fastest, then y,
    /// then z; by index within a cell): an order in which particles near in space are near in
    /// memory. Written to `out` (cleared).
    pub fn spatial_order(&mut self, pos: &[Vec3], radius: &[f64], out: &mut Vec<u32>) {
        out.clear();
        if pos.len() < 2 {
            out.extend(0..pos.len() as u32);
            return;
        }
        self.grid(pos, radius, 0.0);
        out.extend_from_slice(&self.sorted);
    }

    /// Sorts the particles into cells of edge ≥ 2 R_max + `margin` (counting sort, stable).
    fn grid(&mut self, pos: &[Vec3], radius: &[f64], margin: f64) -> Grid {
        let n = pos.len();
        let (lo, hi, rmax) = pos
            .par_iter()
            .zip(radius.par_iter())
            .with_min_len(8192)
            .fold(|| (pos[0], pos[0], 0.0f64), |(lo, hi, rmax), (x, &r)| (lo.inf(x), hi.sup(x), rmax.max(r)))
            .reduce(|| (pos[0], pos[0], 0.0f64), |a, b| (a.0.inf(&b.0), a.1.sup(&b.1), a.2.max(b.2)));
        let extent = hi - lo;
        // Non-finite extents (the world checks positions first) fall back to one cell.
        let mut h = if extent.iter().all(|e| e.is_finite()) { (2.0 * rmax + margin).max(f64::MIN_POSITIVE) } else { f64::INFINITY };
        let max_cells = 8 * n + 64;
        let dims = loop {
            let d = [0, 1, 2].map(|k| (extent[k] / h).floor().min(1e12) as usize + 1);
            if d[0].saturating_mul(d[1]).saturating_mul(d[2]) <= max_cells {
                break d;
            }
            h *= 2.0;
        };
        let g = Grid { lo, h, inv_h: 1.0 / h, dims };
        let ncell = dims[0] * dims[1] * dims[2];
        self.cell_of.clear();
        self.cell_of.resize(n, 0);
        self.cell_of.par_iter_mut().zip(pos.par_iter()).with_min_len(8192).for_each(|(cell, x)| {
            let c = g.coord(x);
            *cell = ((c[2] * dims[1] + c[1]) * dims[0] + c[0]) as u32;
        });
        self.start.clear();
        // A grid far smaller than the last one (a bed that has settled) gives the memory back.
        if self.start.capacity() > 2 * (ncell + 1) + 1024 {
            self.start.shrink_to(ncell + 1);
        }
        self.start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.sorted.clear();
        self.sorted.resize(n, 0);
        // Fill pointers: the starts, shifted by one as they advance (no second array).
        for (i, &c) in self.cell_of.iter().enumerate() {
            let f = &mut self.start[c as usize];
            self.sorted[*f as usize] = i as u32;
            *f += 1;
        }
        // Each start now holds the next cell's start: shift back.
        for c in (1..=ncell).rev() {
            self.start[c] = self.start[c - 1];
        }
        self.start[0] = 0;
        g
    }

    /// The indices in the last [`CellList::pairs_within`] output of the pairs whose lower
    /// index is `k` (they are grouped by it).
    pub(crate) fn lower_group(&self, k: usize) -> std::ops::Range<usize> {
        // After the counting sort's fill, `group[k]` is where k's group ends.
        let end = self.group[k] as usize;
        let start = if k == 0 { 0 } else { self.group[k - 1] as usize };
        start..end
    }

    /// Finds every pair (a, b), a < b, with |x_a − x_b| < R_a + R_b + `margin` (a Verlet list
    /// with skin `margin`), appending to `out` (cleared). A [`crate::DemError::Memory`] if
    /// `out` cannot grow (then `out` is unchanged).
    pub fn pairs_within(&mut self, pos: &[Vec3], radius: &[f64], margin: f64, out: &mut Vec<(u32, u32)>) -> crate::Result<()> {
        self.pairs_within_first(pos, radius, Reach::Margin(margin), &Periodic::default(), out, None, &mut |_| Ok(()))
    }

    /// [`CellList::pairs_within`] with a [`Reach`], also writing each particle's lowest index in
    /// `out` (or `u32::MAX`) to `first`, when given, in the same pass. `reserve(pairs)` is called with
    /// the number of pairs found before `out` or `first` is touched, with the room `out` and
    /// `first` need already had: a caller makes room for what goes with the pairs there, so
    /// that a failed allocation changes nothing. With periodic axes (`periodic`), pairs closer
    /// through their nearest images are found too, by a search over the particles and their
    /// copies across the boundaries (see [`Images`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn pairs_within_first(
        &mut self,
        pos: &[Vec3],
        radius: &[f64],
        reach: Reach<'_>,
        periodic: &Periodic,
        out: &mut Vec<(u32, u32)>,
        first: Option<&mut Vec<u32>>,
        reserve: &mut dyn FnMut(usize) -> crate::Result<()>,
    ) -> crate::Result<()> {
        let mut first = first;
        let n = pos.len();
        // A uniform margin is added to each pair's radii; each particle's own reach is added to
        // its radius (the cells are then sized by the smallest reach).
        let (margin, each) = match reach {
            Reach::Margin(m) => (m, None),
            Reach::Each(s) => {
                assert_eq!(s.len(), n, "pairs_within_first: {} reaches for {n} particles", s.len());
                (0.0, Some(s))
            }
        };
        // With periodic axes the search runs over the particles and their copies; the copies'
        // pairs are mapped back to the particles when the list is assembled. (A period too
        // short is refused even for one particle: it would meet its own image.)
        let mut images = std::mem::take(&mut self.images);
        let with_images = periodic.active() && n > 0;
        if with_images {
            if let Err(e) = images.build(periodic, pos, radius, margin, each) {
                self.images = images;
                return Err(e);
            }
        }
        if n < 2 {
            self.images = images;
            out.clear();
            if let Some(f) = first.as_deref_mut() {
                f.clear();
                f.resize(n, u32::MAX);
            }
            return reserve(0);
        }
        let n_real = n;
        let (pos, radius, each, n) =
            if with_images { (&images.pos[..], &images.radius[..], each.map(|_| &images.share[..]), images.pos.len()) } else { (pos, radius, each, n) };
        let sizing = each.map_or(margin, |s| 2.0 * s.par_iter().copied().with_min_len(8192).reduce(|| f64::INFINITY, f64::min));
        let g = self.grid(pos, radius, sizing);
        let (start, sorted) = (&self.start, &self.sorted);
        self.sorted_xr.clear();
        self.sorted_xr.resize(n, [0.0; 4]);
        self.sorted_xr.par_iter_mut().zip(sorted.par_iter()).with_min_len(8192).for_each(|(xr, &a)| {
            let (x, a) = (&pos[a as usize], a as usize);
            *xr = [x.x, x.y, x.z, each.map_or(radius[a], |s| radius[a] + s[a])];
        });
        let xr = &self.sorted_xr;
        let [nx, ny, nz] = g.dims;
        // Rows of cells (fixed y and z) in grid order, cut into runs of about CHUNK particles
        // (a partition of the grid alone: the same for any thread count), each scanned into its
        // own buffer, in parallel. A cell's neighbour spans are found once for all its members.
        const CHUNK: usize = 512;
        let rows = ny * nz;
        let rows_per_chunk = (CHUNK * rows).div_ceil(n).max(1);
        let nchunks = rows.div_ceil(rows_per_chunk);
        self.chunks.resize_with(nchunks, Vec::new);
        self.chunks.truncate(nchunks);
        // A chunk whose buffer cannot grow stops and says how much it asked for.
        let refused = std::sync::atomic::AtomicUsize::new(0);
        self.chunks.par_iter_mut().enumerate().for_each(|(chunk, found)| {
            found.clear();
            'rows: for r in chunk * rows_per_chunk..((chunk + 1) * rows_per_chunk).min(rows) {
                let (cy, cz) = (r % ny, r / ny);
                let row = r * nx;
                // Cells x−1..=x+1 of a row are contiguous in cell order: their members are
                // the span from cell `lo` to cell `hi` (exclusive) of that row.
                let span = |row: usize, lo: usize, hi: usize| start[row + lo] as usize..start[row + hi] as usize;
                for cx in 0..nx {
                    let members = span(row, cx, cx + 1);
                    if members.is_empty() {
                        continue;
                    }
                    let (x0, x1) = (cx.saturating_sub(1), (cx + 2).min(nx));
                    // The next row in y, then the three rows of the next layer in z (empty
                    // spans at the grid's edges).
                    let mut later = [0..0, 0..0, 0..0, 0..0];
                    if cy + 1 < ny {
                        later[0] = span(row + nx, x0, x1);
                    }
                    if cz + 1 < nz {
                        for (k, y) in (cy.saturating_sub(1)..(cy + 2).min(ny)).enumerate() {
                            later[1 + k] = span(((cz + 1) * ny + y) * nx, x0, x1);
                        }
                    }
                    // The same row: the rest of a's cell and the next cell.
                    let same_end = start[row + x1] as usize;
                    for s in members {
                        let a = sorted[s];
                        let p = xr[s];
                        let mut ok = scan(&xr[s + 1..same_end], &sorted[s + 1..same_end], &p, a, margin, found);
                        for t in &later {
                            ok &= scan(&xr[t.clone()], &sorted[t.clone()], &p, a, margin, found);
                        }
                        if !ok {
                            refused.store(8 * (found.len() + xr.len()), std::sync::atomic::Ordering::Relaxed);
                            break 'rows;
                        }
                    }
                }
            }
            // A buffer keeps its capacity between builds, but not the peak of a past one.
            if found.capacity() > 2 * found.len() + 1024 {
                found.shrink_to(found.len() + found.len() / 4);
            }
        });
        // The wide particles (reach past half a cell: a pair of cells that are not adjacent lies
        // more than a cell edge apart) search the cells beyond the adjacent ones.
        if each.is_some() {
            self.far_pairs(&g, &refused);
        } else {
            self.far.clear();
        }
        let refused = refused.into_inner();
        if refused > 0 {
            self.images = images;
            return Err(crate::DemError::Memory { what: format!("the neighbour search of {n} particles"), bytes: refused });
        }
        let chunks = &self.chunks;
        // The pairs of the points searched, as pairs of particles (with periodic axes: each
        // pair once, see `Images::pair`).
        let images_ref = &images;
        let listed = move |&p: &(u32, u32)| if with_images { images_ref.pair(n_real, p) } else { Some(p) };
        let n = n_real;
        // A pair is found from whichever of its particles comes first in the cell order; list
        // it under its lower index (a stable counting sort), the grouping the full stencil gave:
        // the force loop then meets each particle's pairs where its data is in memory order.
        let group = &mut self.group;
        group.clear();
        group.resize(n + 1, 0);
        let far = &self.far;
        for (lo, _) in chunks.iter().chain(far).flatten().filter_map(listed) {
            group[lo as usize + 1] += 1;
        }
        for k in 0..n {
            group[k + 1] += group[k];
        }
        let total = group[n] as usize;
        let room = try_room(out, total.saturating_sub(out.len()), || format!("the neighbour list ({total} pairs)"))
            .and_then(|_| match first.as_deref_mut() {
                Some(f) => try_room(f, n.saturating_sub(f.len()), || format!("the neighbour list ({n} particles)")),
                None => Ok(()),
            })
            .and_then(|_| reserve(total));
        if let Err(e) = room {
            self.images = images;
            return Err(e);
        }
        // Nothing below allocates: `out` and `first` are changed only now.
        out.clear();
        if let Some(f) = first.as_deref_mut() {
            f.clear();
            f.resize(n, u32::MAX);
        }
        let dst = out.spare_capacity_mut();
        for (lo, hi) in chunks.iter().chain(far).flatten().filter_map(listed) {
            let at = &mut group[lo as usize];
            dst[*at as usize].write((lo, hi));
            if let Some(first) = first.as_deref_mut() {
                for k in [lo, hi] {
                    let f = &mut first[k as usize];
                    *f = (*f).min(*at);
                }
            }
            *at += 1;
        }
        self.images = images;
        // SAFETY: the loop above wrote each of the `total` slots once (the counts sum to it).
        unsafe { out.set_len(total) };
        Ok(())
    }
}

impl CellList {
    /// The second pass of a search with each particle's own reach (see [`Reach::Each`]): the
    /// pairs of a wide particle (reach beyond half a cell edge) with particles in cells that are
    /// not adjacent to its own, into `self.far`; the adjacent cells were searched by the first
    /// pass. Two wide particles list their pair from the lower index. On a buffer that cannot
    /// grow, `refused` is set to the bytes asked for.
    fn far_pairs(&mut self, g: &Grid, refused: &std::sync::atomic::AtomicUsize) {
        let (xr, sorted, start, cell_of) = (&self.sorted_xr, &self.sorted, &self.start, &self.cell_of);
        let half = 0.5 * g.h;
        self.wide.clear();
        self.wide.extend((0..xr.len() as u32).filter(|&s| xr[s as usize][3] > half));
        // (The cell order is the grid's alone: the same for any thread count, as the runs.)
        const RUN: usize = 64;
        let nruns = self.wide.len().div_ceil(RUN);
        self.far.resize_with(nruns, Vec::new);
        self.far.truncate(nruns);
        if nruns == 0 {
            return;
        }
        let reach_max = self.wide.iter().map(|&s| xr[s as usize][3]).fold(0.0, f64::max);
        let [nx, ny, nz] = g.dims;
        let wide = &self.wide;
        self.far.par_iter_mut().enumerate().for_each(|(run, found)| {
            found.clear();
            for &s in &wide[run * RUN..((run + 1) * RUN).min(wide.len())] {
                let (s, p) = (s as usize, xr[s as usize]);
                let a = sorted[s];
                let c = cell_of[a as usize] as usize;
                let (cx, cy, cz) = (c % nx, (c / nx) % ny, c / (nx * ny));
                // Cells k apart are more than (k − 1) edges apart.
                let k = ((1.0 + (p[3] + reach_max) / g.h).floor() as usize).min(nx.max(ny).max(nz));
                let range = |c: usize, n: usize| c.saturating_sub(k)..(c + k + 1).min(n);
                for z in range(cz, nz) {
                    for y in range(cy, ny) {
                        let row = (z * ny + y) * nx;
                        let xs = range(cx, nx);
                        // In the rows next to a's, skip the three cells the first pass searched.
                        let near = z.abs_diff(cz) <= 1 && y.abs_diff(cy) <= 1;
                        let (gap_lo, gap_hi) = if near { (cx.saturating_sub(1), (cx + 2).min(nx)) } else { (xs.start, xs.start) };
                        for cells in [xs.start..gap_lo, gap_hi..xs.end] {
                            let span = start[row + cells.start] as usize..start[row + cells.end] as usize;
                            if span.is_empty() {
                                continue;
                            }
                            if found.try_reserve(span.len()).is_err() {
                                refused.store(8 * (found.len() + span.len()), std::sync::atomic::Ordering::Relaxed);
                                return;
                            }
                            for t in span {
                                let (q, b) = (xr[t], sorted[t]);
                                // Two wide particles: the lower index lists the pair.
                                if q[3] > half && b < a {
                                    continue;
                                }
                                let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                                let rs = p[3] + q[3];
                                if dx * dx + dy * dy + dz * dz < rs * rs {
                                    found.push((a.min(b), a.max(b)));
                                }
                            }
                        }
                    }
                }
            }
        });
    }
}

/// Appends `(min(a, b), max(a, b))` for each candidate b (positions and radii `xr`, indices
/// `ids`) closer to `p` than the two radii plus `margin`. Branch-free: every candidate is
/// written, and the length advances only for a hit. False (nothing written) if `found` cannot
/// grow to hold them.
#[inline(always)]
fn scan(xr: &[[f64; 4]], ids: &[u32], p: &[f64; 4], a: u32, margin: f64, found: &mut Vec<(u32, u32)>) -> bool {
    if found.try_reserve(xr.len()).is_err() {
        return false;
    }
    let mut len = found.len();
    let out = found.spare_capacity_mut().as_mut_ptr();
    let base = len;
    for (b, &id) in xr.iter().zip(ids) {
        let (dx, dy, dz) = (p[0] - b[0], p[1] - b[1], p[2] - b[2]);
        let rs = p[3] + b[3] + margin;
        let hit = dx * dx + dy * dy + dz * dz < rs * rs;
        // SAFETY: at most `xr.len()` writes past the length, all within the reserved capacity.
        unsafe { (*out.add(len - base)).write((a.min(id), a.max(id))) };
        len += hit as usize;
    }
    // SAFETY: the first `len` elements are written (the old ones and the hits).
    unsafe { found.set_len(len) };
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random number generator on [0, 1).
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The list of `pos`/`rad` within `margin` (or within each particle's reach, `each`) equals
    /// the brute-force one, each pair once, as (lower, higher), grouped by the lower index in
    /// index order (what the force loop's order relies on). Returns how many pairs it has.
    fn check_against_brute_force(what: &str, pos: &[Vec3], rad: &[f64], margin: f64) -> usize {
        check_reach(what, pos, rad, Reach::Margin(margin))
    }

    fn check_reach(what: &str, pos: &[Vec3], rad: &[f64], reach: Reach<'_>) -> usize {
        check_periodic(what, pos, rad, reach, &Periodic::default())
    }

    /// [`check_reach`] with periodic axes: the brute-force pairs by nearest image.
    fn check_periodic(what: &str, pos: &[Vec3], rad: &[f64], reach: Reach<'_>, periodic: &Periodic) -> usize {
        let (mut out, mut first) = (Vec::new(), Vec::new());
        CellList::default().pairs_within_first(pos, rad, reach, periodic, &mut out, Some(&mut first), &mut |_| Ok(())).unwrap();
        let what = format!("{what}, {reach:?}").chars().take(80).collect::<String>();
        // Each particle's first pair, as the force loop's ownership needs it.
        let lowest: Vec<u32> = (0..pos.len() as u32).map(|k| out.iter().position(|&(a, b)| a == k || b == k).map_or(u32::MAX, |p| p as u32)).collect();
        assert_eq!(first, lowest, "{what}: first pairs");
        let listed = out.len();
        assert!(out.iter().all(|&(a, b)| a < b), "{what}: a pair not as (lower, higher)");
        assert!(out.windows(2).all(|w| w[0].0 <= w[1].0), "{what}: pairs not grouped by their lower index");
        out.sort_unstable();
        out.dedup();
        assert_eq!(out.len(), listed, "{what}: a pair listed twice");
        let mut brute = Vec::new();
        for a in 0..pos.len() {
            for b in a + 1..pos.len() {
                let within = match reach {
                    Reach::Margin(m) => rad[a] + rad[b] + m,
                    Reach::Each(s) => (rad[a] + s[a]) + (rad[b] + s[b]),
                };
                if (periodic.image(&pos[a], &pos[b]) - pos[a]).norm_squared() < within * within {
                    brute.push((a as u32, b as u32));
                }
            }
        }
        assert_eq!(out, brute, "{what}");
        listed
    }

    #[test]
    fn each_particles_own_reach_matches_brute_force() {
        // Most particles reach 0.4 mm past their radius; one in ten up to 12 mm (several cells
        // of a grid sized by the smallest reach), so the wide ones' second pass is exercised,
        // pairs of two wide particles included; and a cloud where every particle is wide.
        let mut rnd = uniform(4242);
        let n = 1500;
        let pos: Vec<Vec3> = (0..n).map(|_| Vec3::new(rnd(), rnd(), rnd()) * 0.05).collect();
        let rad: Vec<f64> = (0..n).map(|_| 0.0005 + 0.001 * rnd()).collect();
        let few: Vec<f64> = (0..n).map(|_| if rnd() < 0.1 { 0.012 * rnd() } else { 0.0004 }).collect();
        let all: Vec<f64> = (0..n).map(|_| 0.002 + 0.004 * rnd()).collect();
        let uniform_half = vec![0.0004; n];
        let wide_pairs = check_reach("a few wide", &pos, &rad, Reach::Each(&few));
        assert!(wide_pairs > check_reach("none wide", &pos, &rad, Reach::Each(&uniform_half)));
        assert!(check_reach("all wide", &pos, &rad, Reach::Each(&all)) > 0);
        // A row of particles (one cell thick) with wide ones, at the grid's edges.
        let row: Vec<Vec3> = (0..n).map(|_| Vec3::new(rnd() * 0.5, 0.001 * rnd(), 0.0)).collect();
        assert!(check_reach("row", &row, &rad, Reach::Each(&few)) > 0);
    }

    #[test]
    fn periodic_pairs_match_brute_force_by_nearest_image() {
        // A 5 cm cube periodic in x and y (corners included), then in all three axes; some
        // particles a little outside the span (they moved since they were wrapped).
        let mut rnd = uniform(99);
        let n = 1500;
        let pos: Vec<Vec3> = (0..n).map(|_| Vec3::new(rnd() * 0.05 - 0.0003, rnd() * 0.05, rnd() * 0.05 + 0.0002)).collect();
        let rad: Vec<f64> = (0..n).map(|_| 0.0005 + 0.001 * rnd()).collect();
        let few: Vec<f64> = (0..n).map(|_| if rnd() < 0.1 { 0.004 * rnd() } else { 0.0004 }).collect();
        let mut p = Periodic::default();
        p.set(0, Some((0.0, 0.05))).unwrap();
        p.set(1, Some((0.0, 0.05))).unwrap();
        let plain = check_reach("plain", &pos, &rad, Reach::Margin(0.0008));
        let xy = check_periodic("x, y", &pos, &rad, Reach::Margin(0.0008), &p);
        assert!(xy > plain, "no pair across the boundaries: {xy} vs {plain}");
        check_periodic("x, y, each", &pos, &rad, Reach::Each(&few), &p);
        p.set(2, Some((0.0, 0.05))).unwrap();
        assert!(check_periodic("x, y, z", &pos, &rad, Reach::Margin(0.0), &p) > 0);
        // A period too short for the reach is refused, naming the axis.
        let mut thin = Periodic::default();
        thin.set(1, Some((0.0, 0.005))).unwrap();
        let err = CellList::default().overlapping_pairs_periodic(&pos, &rad, &thin, &mut Vec::new()).unwrap_err();
        assert!(err.to_string().contains("periodic = y"), "{err}");
    }

    #[test]
    fn matches_brute_force_on_a_polydisperse_cloud() {
        // Diameters 1–3 mm in a 5 cm cube. Touching pairs, then a Verlet list with a skin (the
        // half stencil must find each pair once, from whichever of its cells comes first).
        let mut rnd = uniform(12345);
        let n = 2000;
        let pos: Vec<Vec3> = (0..n).map(|_| Vec3::new(rnd(), rnd(), rnd()) * 0.05).collect();
        let rad: Vec<f64> = (0..n).map(|_| 0.0005 + 0.001 * rnd()).collect();
        for margin in [0.0, 0.0008] {
            assert!(check_against_brute_force("cube", &pos, &rad, margin) > 0);
        }
    }

    #[test]
    fn matches_brute_force_on_grids_one_cell_thick_and_sparse() {
        let mut rnd = uniform(777);
        let rad: Vec<f64> = (0..1500).map(|_| 0.0005 + 0.001 * rnd()).collect();
        // A layer (one cell in z), a row (one cell in y and z), a column (one cell in x and y).
        let layer: Vec<Vec3> = (0..1500).map(|_| Vec3::new(rnd() * 0.08, rnd() * 0.05, 0.01)).collect();
        let row: Vec<Vec3> = (0..1500).map(|_| Vec3::new(rnd() * 1.5, 0.002 * rnd(), -0.3)).collect();
        let column: Vec<Vec3> = (0..1500).map(|_| Vec3::new(0.001 * rnd(), 0.0, rnd())).collect();
        // A few clusters kilometres apart: the grid would need far more cells than particles,
        // so its edge is enlarged until it does not.
        let sparse: Vec<Vec3> = (0..1500).map(|k| Vec3::new((k % 3) as f64 * 2000.0, 0.0, 0.0) + Vec3::new(rnd(), rnd(), rnd()) * 0.02).collect();
        for (what, pos) in [("layer", &layer), ("row", &row), ("column", &column), ("sparse", &sparse)] {
            for margin in [0.0, 0.0008] {
                assert!(check_against_brute_force(what, pos, &rad, margin) > 0, "{what}: no pairs to check");
            }
        }
    }
}
