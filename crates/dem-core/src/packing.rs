//! Geometric packings: particles placed without running any dynamics.
//!
//! [`deposit`] is sequential deposition with rolling (after Visscher & Bolsterli 1972, the way
//! DEM users pre-pack a bed before a short settle): each sphere in turn is dropped vertically at
//! each of its candidate positions, rolls down over the spheres already placed into a pocket (on
//! the floor, against a wall, or resting on others), and stays at the candidate where it comes to
//! rest lowest. Rolling is found by small moves down, each followed by pushing the sphere out of
//! whatever it overlaps along the contact normals (floor and walls included), until a move down
//! no longer lowers it: a move of δ on a surface inclined by α lowers the sphere by δ sin²α and
//! carries it δ sin α cos α downhill, so it slides down every surface it rests on as a ball
//! under gravity would roll, and comes to rest in a pocket. The bed starts at rest with overlaps below [`OVERLAP`] of a radius, so it holds
//! almost no elastic energy; a short settle lets it take its load.

use crate::error::{DemError, Result};

/// The largest overlap a placed sphere keeps with another or a wall, as a share of its radius.
pub const OVERLAP: f64 = 1e-3;

/// Spheres placed in a vertical column grid of square cells; each column keeps its spheres by
/// height layer, so a drop looks only at the layers that can be touched from above.
struct Columns {
    cell: f64,
    origin: [f64; 2],
    n: [usize; 2],
    floor: f64,
    /// `layers[c][l]`: the spheres of column `c` whose centre is in height layer `l`.
    layers: Vec<Vec<Vec<u32>>>,
}

impl Columns {
    fn column(&self, x: f64, y: f64) -> [usize; 2] {
        let f = |v: f64, o: f64, n: usize| (((v - o) / self.cell).floor().max(0.0) as usize).min(n - 1);
        [f(x, self.origin[0], self.n[0]), f(y, self.origin[1], self.n[1])]
    }

    fn layer(&self, z: f64) -> usize {
        ((z - self.floor) / self.cell).floor().max(0.0) as usize
    }

    fn insert(&mut self, i: u32, p: [f64; 3]) {
        let [cx, cy] = self.column(p[0], p[1]);
        let l = self.layer(p[2]);
        let col = &mut self.layers[cx * self.n[1] + cy];
        if col.len() <= l {
            col.resize_with(l + 1, Vec::new);
        }
        col[l].push(i);
    }

    /// The columns within `reach` of (x, y), as flat indices.
    fn around(&self, x: f64, y: f64, reach: f64) -> impl Iterator<Item = usize> + '_ {
        let [cx, cy] = self.column(x, y);
        let span = (reach / self.cell).ceil() as usize;
        let (n0, n1) = (self.n[0], self.n[1]);
        (cx.saturating_sub(span)..=(cx + span).min(n0 - 1)).flat_map(move |a| (cy.saturating_sub(span)..=(cy + span).min(n1 - 1)).map(move |b| a * n1 + b))
    }
}

/// The container: centres are kept a radius inside `lo`–`hi` in x and y and above `lo[2]`.
#[derive(Clone, Copy)]
struct Container {
    lo: [f64; 3],
    hi: [f64; 2],
}

impl Container {
    fn confine(&self, p: &mut [f64; 3], r: f64) {
        for (a, v) in p.iter_mut().take(2).enumerate() {
            *v = v.clamp(self.lo[a] + r, self.hi[a] - r);
        }
        p[2] = p[2].max(self.lo[2] + r);
    }
}

/// The spheres placed so far (resting ones first), their radii and column grid, the largest
/// radius and the container: what each drop and roll looks at.
struct Bed {
    cols: Columns,
    placed: Vec<[f64; 3]>,
    radii: Vec<f64>,
    r_max: f64,
    box_: Container,
}

impl Bed {
    /// The rest height of a sphere of radius `r` dropped at (x, y): on the floor, or on the highest
    /// sphere it meets on the way down.
    fn drop_height(&self, r: f64, x: f64, y: f64) -> f64 {
        let Bed { cols, placed, radii, r_max, .. } = self;
        let mut z = cols.floor + r;
        let reach = r + r_max;
        let top = cols.around(x, y, reach).map(|c| cols.layers[c].len()).max().unwrap_or(0);
        // From the top layer down; a sphere in layer l is below (l + 1) cell + floor, so it cannot
        // lift the drop above that height plus `reach`.
        for l in (0..top).rev() {
            if cols.floor + (l + 1) as f64 * cols.cell + reach <= z {
                break;
            }
            for c in cols.around(x, y, reach) {
                let Some(layer) = cols.layers[c].get(l) else { continue };
                for &j in layer {
                    let q = placed[j as usize];
                    let (dx, dy) = (x - q[0], y - q[1]);
                    let touch = r + radii[j as usize];
                    let h2 = touch * touch - dx * dx - dy * dy;
                    if h2 > 0.0 {
                        z = z.max(q[2] + h2.sqrt());
                    }
                }
            }
        }
        z
    }

    /// The placed spheres (centre, radius) that a sphere of radius `r` near `p` could touch while it
    /// rolls up to `travel` from there.
    fn nearby(&self, r: f64, p: [f64; 3], travel: f64, out: &mut Vec<([f64; 3], f64)>) {
        let Bed { cols, placed, radii, r_max, .. } = self;
        out.clear();
        let reach = r + r_max + travel;
        let (l0, l1) = (cols.layer(p[2] - reach), cols.layer(p[2] + reach));
        for c in cols.around(p[0], p[1], reach) {
            let col = &cols.layers[c];
            for layer in col.iter().take(l1 + 1).skip(l0) {
                for &j in layer {
                    let q = placed[j as usize];
                    let d2 = (0..3).map(|a| (p[a] - q[a]).powi(2)).sum::<f64>();
                    if d2 < reach * reach {
                        out.push((q, radii[j as usize]));
                    }
                }
            }
        }
    }
}

/// The deepest overlap of a sphere of radius `r` at `p` with its neighbours (m).
fn deepest(p: [f64; 3], r: f64, near: &[([f64; 3], f64)]) -> f64 {
    near.iter().map(|&(q, rq)| r + rq - ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()).fold(0.0, f64::max)
}

/// Pushes a sphere out of every neighbour it overlaps, along the contact normal, and back into
/// the container, sweep after sweep; returns the deepest overlap left (m).
fn push_out(p: &mut [f64; 3], r: f64, near: &[([f64; 3], f64)], box_: Container) -> f64 {
    box_.confine(p, r);
    let mut worst = deepest(*p, r, near);
    for _ in 0..64 {
        if worst <= 0.1 * OVERLAP * r {
            break;
        }
        for &(q, rq) in near {
            let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
            let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let overlap = r + rq - dist;
            if overlap > 0.0 && dist > 0.0 {
                for a in 0..3 {
                    p[a] += d[a] / dist * overlap;
                }
            }
        }
        box_.confine(p, r);
        worst = deepest(*p, r, near);
    }
    worst
}

/// Rolls a sphere of radius `r` from `p` down into the pocket below it; returns where it rests.
fn roll(bed: &Bed, r: f64, mut p: [f64; 3], near: &mut Vec<([f64; 3], f64)>) -> [f64; 3] {
    let box_ = bed.box_;
    let travel = 2.0 * r;
    let mut origin = p;
    bed.nearby(r, p, travel, near);
    let mut step = 0.2 * r;
    for _ in 0..1000 {
        if (0..3).map(|a| (p[a] - origin[a]).powi(2)).sum::<f64>() > (0.5 * travel).powi(2) {
            origin = p;
            bed.nearby(r, p, travel, near);
        }
        let mut q = p;
        q[2] -= step;
        let left = push_out(&mut q, r, near, box_);
        if left <= OVERLAP * r && q[2] < p[2] - 1e-9 * r {
            p = q;
        } else {
            step *= 0.5;
            if step < OVERLAP * r {
                break;
            }
        }
    }
    p
}

/// Sequential deposition with rolling of spheres of `radii` (in that order) into the container
/// whose floor is z = `lo[2]` and whose walls are x = `lo[0]`, `hi[0]` and y = `lo[1]`, `hi[1]`.
///
/// `candidates` holds `k` drop positions (x, y) per sphere, sphere after sphere (`radii.len() ×
/// k` rows); each sphere is dropped and rolled from each of its candidates and placed where it
/// rests lowest (the first such on a tie), so the packing's randomness and its seed stay with the
/// caller. Returns the centres. Fails on a non-positive or non-finite radius, a non-finite
/// candidate or bound, a container narrower than a sphere, or a candidate count that is not
/// `radii.len() × k` with `k ≥ 1`.
pub fn deposit(radii: &[f64], candidates: &[[f64; 2]], k: usize, lo: [f64; 3], hi: [f64; 2]) -> Result<Vec<[f64; 3]>> {
    deposit_onto(radii, candidates, k, lo, hi, &[])
}

/// [`deposit`] onto spheres already in place (`resting`: centre and radius each), which the new
/// ones roll over and never overlap; those outside the container are ignored.
pub fn deposit_onto(radii: &[f64], candidates: &[[f64; 2]], k: usize, lo: [f64; 3], hi: [f64; 2], resting: &[([f64; 3], f64)]) -> Result<Vec<[f64; 3]>> {
    if k == 0 || candidates.len() != radii.len() * k {
        return Err(DemError::param("candidates", candidates.len(), format!("must hold k = {k} >= 1 positions for each of the {} radii", radii.len())));
    }
    if !(lo.iter().chain(&hi).all(|v| v.is_finite())) {
        return Err(DemError::param("container", format!("{lo:?}–{hi:?}"), "must be finite (m)"));
    }
    if let Some(r) = radii.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
        return Err(DemError::param("radii", r, "must be finite and > 0 (m)"));
    }
    if let Some(c) = candidates.iter().find(|c| !(c[0].is_finite() && c[1].is_finite())) {
        return Err(DemError::param("candidates", format!("{c:?}"), "must be finite (m)"));
    }
    if let Some(b) = resting.iter().find(|(p, r)| !(p.iter().all(|v| v.is_finite()) && r.is_finite() && *r > 0.0)) {
        return Err(DemError::param("resting", format!("{b:?}"), "centres must be finite and radii finite and > 0 (m)"));
    }
    if radii.is_empty() {
        return Ok(Vec::new());
    }
    // The resting spheres inside the container's columns (and above its floor) go first.
    let inside: Vec<([f64; 3], f64)> =
        resting.iter().copied().filter(|(p, r)| (0..2).all(|a| p[a] + r > lo[a] && p[a] - r < hi[a]) && p[2] + r > lo[2]).collect();
    let r_max = radii.iter().chain(inside.iter().map(|(_, r)| r)).copied().fold(0.0, f64::max);
    if (0..2).any(|a| hi[a] - lo[a] < 2.0 * r_max) {
        return Err(DemError::param("container", format!("{lo:?}–{hi:?}"), format!("narrower than a sphere of {:.4} m", 2.0 * r_max)));
    }
    let box_ = Container { lo, hi };
    let cell = 2.0 * r_max;
    let n = [0, 1].map(|a| (((hi[a] - lo[a]) / cell).floor() as usize + 1).min(1 << 16));
    let cols = Columns { cell, origin: [lo[0], lo[1]], n, floor: lo[2], layers: vec![Vec::new(); n[0] * n[1]] };
    let mut bed = Bed { cols, placed: Vec::with_capacity(inside.len() + radii.len()), radii: Vec::with_capacity(inside.len() + radii.len()), r_max, box_ };
    for (i, &(p, r)) in inside.iter().enumerate() {
        bed.cols.insert(i as u32, p);
        bed.placed.push(p);
        bed.radii.push(r);
    }
    bed.radii.extend_from_slice(radii);
    let first = inside.len();
    let mut near = Vec::new();
    for (i, &r) in radii.iter().enumerate() {
        let mut best = [0.0, 0.0, f64::INFINITY];
        for c in &candidates[i * k..(i + 1) * k] {
            let mut start = [c[0], c[1], 0.0];
            box_.confine(&mut start, r);
            start[2] = bed.drop_height(r, start[0], start[1]);
            let p = roll(&bed, r, start, &mut near);
            if p[2] < best[2] {
                best = p;
            }
        }
        bed.cols.insert((first + i) as u32, best);
        bed.placed.push(best);
    }
    Ok(bed.placed.split_off(first))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pseudo-random numbers in [0, 1) (a fixed LCG; the tests need no distribution quality).
    fn uniform(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect()
    }

    const LO: [f64; 3] = [-1.0, -1.0, 0.0];
    const HI: [f64; 2] = [1.0, 1.0];

    fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    #[test]
    fn a_sphere_dropped_beside_another_rolls_off_to_the_floor() {
        let r = 0.005;
        let p = deposit(&[r, r], &[[0.0, 0.0], [0.003, 0.001]], 1, LO, HI).unwrap();
        assert_eq!(p[0], [0.0, 0.0, r]);
        // On the floor, clear of the first, within the last roll's step (a fifth of a radius).
        assert!((p[1][2] - r).abs() < 1e-12, "{:?}", p[1]);
        let d = distance(p[0], p[1]);
        assert!(d >= 2.0 * r * (1.0 - OVERLAP) && d < 2.2 * r, "rests beside the first: {d}");
    }

    /// Three equal spheres touching on the floor; a fourth dropped near their centre rests in
    /// the pocket, at the apex of a regular tetrahedron: r + 2r sqrt(2/3) above the floor.
    #[test]
    fn a_sphere_rests_in_the_pocket_of_three() {
        let r = 0.005;
        let s3 = 3f64.sqrt();
        let cand = [[0.0, 0.0], [2.0 * r, 0.0], [r, r * s3], [r + 0.0007, r / s3 - 0.0004]];
        let p = deposit(&[r; 4], &cand, 1, LO, HI).unwrap();
        let apex = r + 2.0 * r * (2.0f64 / 3.0).sqrt();
        // To 1 % of a radius: it stops once within a touch (2 OVERLAP r) of all three.
        assert!((p[3][2] - apex).abs() < 0.01 * r, "{} against {apex}", p[3][2]);
        assert!((p[3][0] - r).abs() < 0.01 * r && (p[3][1] - r / s3).abs() < 0.01 * r, "{:?}", p[3]);
    }

    #[test]
    fn lowest_candidate_wins_and_walls_hold() {
        // Exactly above the first the second is perched (an unstable rest); beside it, it rolls
        // to the floor, which is lower, so it goes there. A third sphere dropped at a wall slides
        // down it.
        let r = 0.005;
        let p = deposit(&[r, r, r], &[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.5, 0.0], [-2.0, 0.0], [-2.0, 0.0]], 2, LO, HI).unwrap();
        assert_eq!(p[1], [0.5, 0.0, r]);
        assert_eq!(p[2], [-1.0 + r, 0.0, r]);
    }

    /// A thousand spheres of 2–5 mm over a 60 × 60 mm floor: no two overlap by more than
    /// [`OVERLAP`] of the later one's radius (checked against all pairs), none is below the floor, and the bed's solid
    /// fraction is a random packing's: 0.5–0.64 (random loose to random close; sequential deposition
    /// gives about 0.58 for equal spheres, Visscher & Bolsterli 1972).
    #[test]
    fn a_bed_without_overlaps() {
        let n = 1000;
        let k = 8;
        let u = uniform(n + 2 * n * k, 7);
        let radii: Vec<f64> = u[..n].iter().map(|v| 0.002 + 0.003 * v).collect();
        let w = 0.06;
        let cand: Vec<[f64; 2]> = (0..n * k)
            .map(|c| {
                let r = radii[c / k];
                [r + (w - 2.0 * r) * u[n + 2 * c], r + (w - 2.0 * r) * u[n + 2 * c + 1]]
            })
            .collect();
        let p = deposit(&radii, &cand, k, [0.0, 0.0, 0.0], [w, w]).unwrap();
        let mut worst: f64 = 0.0;
        for i in 0..n {
            assert!(p[i][2] >= radii[i] - 1e-15);
            for j in 0..i {
                let d = ((p[i][0] - p[j][0]).powi(2) + (p[i][1] - p[j][1]).powi(2) + (p[i][2] - p[j][2]).powi(2)).sqrt();
                let o = (radii[i] + radii[j] - d) / radii[i];
                worst = worst.max(o);
            }
        }
        assert!(worst <= OVERLAP, "overlap {worst} of a radius");
        // Solid fraction below the height of the 20 % highest tops (the surface is rough).
        let mut tops: Vec<f64> = (0..n).map(|i| p[i][2] + radii[i]).collect();
        tops.sort_by(f64::total_cmp);
        let h = tops[n * 4 / 5];
        let solid: f64 = (0..n).filter(|&i| p[i][2] < h).map(|i| 4.0 / 3.0 * std::f64::consts::PI * radii[i].powi(3)).sum();
        let phi = solid / (w * w * h);
        assert!((0.5..0.64).contains(&phi), "solid fraction {phi}");
    }

    #[test]
    fn deposited_onto_resting_spheres_in_two_goes_as_in_one() {
        // The second half deposited onto the first (given as resting spheres) lands where one
        // deposit of all of them puts it.
        let n = 200;
        let u = uniform(3 * n, 3);
        let radii: Vec<f64> = u[..n].iter().map(|v| 0.002 + 0.002 * v).collect();
        let cand: Vec<[f64; 2]> = (0..n).map(|i| [0.005 + 0.03 * u[n + i], 0.005 + 0.03 * u[2 * n + i]]).collect();
        let (lo, hi) = ([0.0, 0.0, 0.0], [0.04, 0.04]);
        let all = deposit(&radii, &cand, 1, lo, hi).unwrap();
        let h = n / 2;
        let resting: Vec<([f64; 3], f64)> = all[..h].iter().copied().zip(radii[..h].iter().copied()).collect();
        let second = deposit_onto(&radii[h..], &cand[h..], 1, lo, hi, &resting).unwrap();
        assert_eq!(second.len(), n - h);
        assert_eq!(&all[h..], &second[..]);
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(deposit(&[0.005], &[[0.0, 0.0]], 2, LO, HI).is_err());
        assert!(deposit(&[-0.005], &[[0.0, 0.0]], 1, LO, HI).is_err());
        assert!(deposit(&[0.005], &[[f64::NAN, 0.0]], 1, LO, HI).is_err());
        assert!(deposit(&[0.005], &[[0.0, 0.0]], 1, [0.0, 0.0, f64::INFINITY], HI).is_err());
        assert!(deposit(&[0.005], &[[0.0, 0.0]], 1, [0.0, 0.0, 0.0], [0.008, 1.0]).is_err());
        assert!(deposit(&[], &[], 1, LO, HI).unwrap().is_empty());
    }
}
