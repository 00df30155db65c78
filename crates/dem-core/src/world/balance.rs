//! The pair loop's load balance: where its pieces are cut.

use super::*;

/// Where the pair loop's pieces are cut, as fractions of the contacts, moved after each
/// evaluation toward equal time per piece (measured): contacts differ in cost (a sliding one
/// takes a root and divisions more), so equal counts leave one thread waiting for the other.
/// The cuts decide only who evaluates which contact, never a result (every particle's sum is
/// taken in list order for any cut; see [`ForceContext::evaluate_pairs`]), so timing noise
/// cannot change a bit.
#[derive(Debug, Default, Clone)]
pub(super) struct PieceBalance {
    /// Fractions 0 = c_0 < c_1 < … < c_p = 1 (empty until the first evaluation).
    pub(super) cuts: Vec<f64>,
}

impl PieceBalance {
    /// The smallest share a piece may get, as a fraction of an equal share.
    const MIN_SHARE: f64 = 0.25;
    /// How far the cuts move toward the balanced ones per evaluation (damps timing noise).
    const GAIN: f64 = 0.3;

    /// The first contact of each piece (and `m` last) for `pieces` pieces of `m` contacts.
    pub(super) fn bounds(&mut self, pieces: usize, m: usize, out: &mut [usize]) {
        if self.cuts.len() != pieces + 1 {
            self.cuts.clear();
            self.cuts.extend((0..=pieces).map(|c| c as f64 / pieces as f64));
        }
        out[0] = 0;
        for c in 1..pieces {
            out[c] = ((self.cuts[c] * m as f64) as usize).clamp(out[c - 1], m);
        }
        out[pieces] = m;
    }

    /// Moves the cuts toward those that would have given each piece the same time, taking the
    /// cost per contact as uniform within each piece.
    pub(super) fn update(&mut self, times: &[f64]) {
        let p = times.len();
        let total: f64 = times.iter().sum();
        if p < 2 || self.cuts.len() != p + 1 || !(total > 0.0 && total.is_finite()) {
            return;
        }
        let mut balanced = [0.0; MAX_PIECES + 1];
        let (mut c, mut before) = (0, 0.0);
        for (k, b) in balanced.iter_mut().enumerate().take(p).skip(1) {
            let target = total * k as f64 / p as f64;
            while c + 1 < p && before + times[c] < target {
                before += times[c];
                c += 1;
            }
            let within = if times[c] > 0.0 { ((target - before) / times[c]).clamp(0.0, 1.0) } else { 0.5 };
            *b = self.cuts[c] + within * (self.cuts[c + 1] - self.cuts[c]);
        }
        let least = Self::MIN_SHARE / p as f64;
        for (k, &b) in balanced.iter().enumerate().take(p).skip(1) {
            let moved = self.cuts[k] + Self::GAIN * (b - self.cuts[k]);
            // (The lower bound can pass the upper by a rounding when the pieces before are
            // squeezed to their least: the upper one wins.)
            let hi = 1.0 - (p - k) as f64 * least;
            self.cuts[k] = moved.clamp((self.cuts[k - 1] + least).min(hi), hi);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::PieceBalance;

    /// Times of the pieces cut at `cuts` when a contact at fraction x of the list costs
    /// `cost(x)` (integrated numerically).
    fn times(cuts: &[f64], cost: impl Fn(f64) -> f64) -> Vec<f64> {
        cuts.windows(2)
            .map(|w| {
                let n = 2000;
                (0..n).map(|k| cost(w[0] + (k as f64 + 0.5) / n as f64 * (w[1] - w[0]))).sum::<f64>() * (w[1] - w[0]) / n as f64
            })
            .collect()
    }

    #[test]
    fn piece_cuts_converge_to_equal_times() {
        // Contacts of the first half cost three times those of the second (a sliding half), then
        // a cost rising linearly, on 2 and on 5 pieces: within 40 evaluations every piece's time
        // is within 1 % of the mean.
        let step = |x: f64| if x < 0.5 { 3.0 } else { 1.0 };
        let ramp = |x: f64| 1.0 + 4.0 * x;
        for (pieces, cost) in [(2, &step as &dyn Fn(f64) -> f64), (5, &step), (2, &ramp), (5, &ramp)] {
            let mut b = PieceBalance::default();
            let mut bounds = [0usize; super::MAX_PIECES + 1];
            b.bounds(pieces, 1_000_000, &mut bounds);
            for _ in 0..40 {
                let t = times(&b.cuts, cost);
                b.update(&t);
            }
            let t = times(&b.cuts, cost);
            let mean = t.iter().sum::<f64>() / pieces as f64;
            assert!(t.iter().all(|x| (x / mean - 1.0).abs() < 0.01), "{pieces} pieces: times {t:?}");
            // The bounds follow the cuts, in order, and cover the contacts.
            b.bounds(pieces, 1_000_000, &mut bounds);
            assert!(bounds[..=pieces].windows(2).all(|w| w[0] <= w[1]) && bounds[pieces] == 1_000_000);
        }
        // Equal costs leave equal cuts; no times (nothing measured) leave the cuts alone.
        let mut b = PieceBalance::default();
        let mut bounds = [0usize; super::MAX_PIECES + 1];
        b.bounds(4, 100, &mut bounds);
        b.update(&[1.0; 4]);
        assert!(b.cuts.iter().enumerate().all(|(k, c)| (c - k as f64 / 4.0).abs() < 1e-12), "{:?}", b.cuts);
        b.update(&[0.0; 4]);
        assert_eq!(&bounds[..5], &[0, 25, 50, 75, 100]);
        // Times that squeeze the first pieces to their least share, again and again (a thread
        // descheduled for long, three threads on two cores): the cuts stay ordered and in range.
        for pieces in [2, 3, 5] {
            let mut b = PieceBalance::default();
            b.bounds(pieces, 1000, &mut bounds);
            let mut t = vec![1e-6; pieces];
            t[pieces - 1] = 10.0;
            for _ in 0..200 {
                b.update(&t);
            }
            assert!(b.cuts.windows(2).all(|w| w[0] <= w[1]) && b.cuts[0] == 0.0 && b.cuts[pieces] == 1.0, "{:?}", b.cuts);
        }
    }
}
