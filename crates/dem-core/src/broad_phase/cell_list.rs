//! A uniform cell grid built by counting sort.
//!
//! The cell edge is at least the largest diameter plus the search margin, so spheres closer than
//! that lie in the same or adjacent cells. The grid spans the particles' bounding box; if that would need far more cells
//! than particles (a few particles spread far apart), the edge is enlarged. Pairs come out
//! ordered by the lower array index, then the higher: deterministic for any thread count.

use crate::math::Vec3;
use rayon::prelude::*;

/// Placement of the grid: lower corner, inverse cell edge, cells per axis.
struct Grid {
    lo: Vec3,
    inv_h: f64,
    dims: [usize; 3],
}

impl Grid {
    #[inline(always)]
    fn coord(&self, x: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|k| (((x[k] - self.lo[k]) * self.inv_h).min(1e12) as usize).min(self.dims[k] - 1))
    }
}

/// Reusable buffers of the cell grid.
#[derive(Debug, Clone, Default)]
pub struct CellList {
    cell_of: Vec<u32>,
    start: Vec<u32>,
    sorted: Vec<u32>,
}

impl CellList {
    /// Bytes held (capacities), for memory reports.
    pub fn bytes(&self) -> usize {
        (self.cell_of.capacity() + self.start.capacity() + self.sorted.capacity()) * 4
    }

    /// Finds every pair (a, b), a < b, with |x_a − x_b| < R_a + R_b, appending to `out` (cleared).
    pub fn overlapping_pairs(&mut self, pos: &[Vec3], radius: &[f64], out: &mut Vec<(u32, u32)>) {
        self.pairs_within(pos, radius, 0.0, out)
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
        let g = Grid { lo, inv_h: 1.0 / h, dims };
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

    /// Finds every pair (a, b), a < b, with |x_a − x_b| < R_a + R_b + `margin` (a Verlet list
    /// with skin `margin`), appending to `out` (cleared).
    pub fn pairs_within(&mut self, pos: &[Vec3], radius: &[f64], margin: f64, out: &mut Vec<(u32, u32)>) {
        out.clear();
        let n = pos.len();
        if n < 2 {
            return;
        }
        let g = self.grid(pos, radius, margin);
        let (dims, coord) = (g.dims, |x: &Vec3| g.coord(x));
        let (start, sorted) = (&self.start, &self.sorted);
        // Chunks of particles in parallel, each into its own buffer, concatenated in order.
        const CHUNK: usize = 512;
        let chunks: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|chunk| {
                let mut found = Vec::new();
                for a in chunk * CHUNK..((chunk + 1) * CHUNK).min(n) {
                    let c = coord(&pos[a]);
                    let (xa, ra) = (pos[a], radius[a]);
                    for z in c[2].saturating_sub(1)..(c[2] + 2).min(dims[2]) {
                        for y in c[1].saturating_sub(1)..(c[1] + 2).min(dims[1]) {
                            let row = (z * dims[1] + y) * dims[0];
                            let x0 = c[0].saturating_sub(1);
                            let x1 = (c[0] + 2).min(dims[0]);
                            // Cells x0..x1 of a row are contiguous in the sorted array.
                            for &b in &sorted[start[row + x0] as usize..start[row + x1] as usize] {
                                let b = b as usize;
                                let rs = ra + radius[b] + margin;
                                // One branch, taken for the few pairs: the order test alone
                                // (half the candidates) would be mispredicted half the time.
                                if (b > a) & ((xa - pos[b]).norm_squared() < rs * rs) {
                                    found.push((a as u32, b as u32));
                                }
                            }
                        }
                    }
                }
                found
            })
            .collect();
        out.reserve_exact(chunks.iter().map(Vec::len).sum());
        for v in chunks {
            out.extend(v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force_on_a_polydisperse_cloud() {
        // A deterministic pseudo-random cloud, diameters 1–3 mm.
        let mut s: u64 = 12345;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 2000;
        let pos: Vec<Vec3> = (0..n).map(|_| Vec3::new(rnd(), rnd(), rnd()) * 0.05).collect();
        let rad: Vec<f64> = (0..n).map(|_| 0.0005 + 0.001 * rnd()).collect();
        let mut out = Vec::new();
        CellList::default().overlapping_pairs(&pos, &rad, &mut out);
        out.sort_unstable();
        let mut brute = Vec::new();
        for a in 0..n {
            for b in a + 1..n {
                if (pos[a] - pos[b]).norm() < rad[a] + rad[b] {
                    brute.push((a as u32, b as u32));
                }
            }
        }
        assert!(!brute.is_empty());
        assert_eq!(out, brute);
    }
}
