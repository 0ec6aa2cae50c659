//! Discrete and piecewise-constant distributions for importance sampling (pbrt-v4's `PiecewiseConstant1D`
//! and `PiecewiseConstant2D`): lights by power, triangles by area, environment texels by luminance.

use glam::Vec2;

/// A discrete distribution over `n` items with given non-negative weights (a cumulative table searched by
/// bisection). All-zero or empty weights give the uniform distribution.
#[derive(Clone, Debug, Default)]
pub struct Discrete {
    /// `cdf[i]` = sum of the weights of items `0..i`, normalised so the last entry is 1; `n + 1` entries.
    cdf: Vec<f32>,
    /// Sum of the weights before normalisation.
    total: f64,
}

impl Discrete {
    /// The distribution of `weights` (negative and non-finite weights count as zero).
    pub fn new(weights: &[f32]) -> Self {
        let clean = |w: f32| if w.is_finite() && w > 0.0 { f64::from(w) } else { 0.0 };
        let total: f64 = weights.iter().map(|&w| clean(w)).sum();
        let n = weights.len();
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0);
        let mut acc = 0.0f64;
        for (i, &w) in weights.iter().enumerate() {
            acc += if total > 0.0 { clean(w) } else { 1.0 };
            let denom = if total > 0.0 { total } else { n as f64 };
            cdf.push(if i + 1 == n { 1.0 } else { (acc / denom) as f32 });
        }
        Self { cdf, total }
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.cdf.len().saturating_sub(1)
    }

    /// True when there are no items.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sum of the weights given.
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability of item `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.cdf[i + 1] - self.cdf[i]
    }

    /// Draws an item from `u` in `[0, 1)`: its index, its probability, and `u` rescaled to `[0, 1)` within the
    /// item's interval (so one number serves twice, as Mitsuba's `sample_reuse`).
    #[inline]
    pub fn sample(&self, u: f32) -> (usize, f32, f32) {
        let n = self.len();
        if n == 1 {
            return (0, 1.0, u);
        }
        // The last i with cdf[i] <= u, skipping zero-probability items.
        let mut i = self.cdf.partition_point(|&c| c <= u).saturating_sub(1).min(n - 1);
        while self.pmf(i) == 0.0 && i + 1 < n {
            i += 1;
        }
        while self.pmf(i) == 0.0 && i > 0 {
            i -= 1;
        }
        let p = self.pmf(i);
        let r = if p > 0.0 { ((u - self.cdf[i]) / p).clamp(0.0, ONE_MINUS_EPSILON) } else { 0.0 };
        (i, p, r)
    }
}

/// The largest float below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// A piecewise-constant density over `[0, 1)²` on a `width × height` grid of cells (a marginal distribution
/// over rows and a conditional one per row).
#[derive(Clone, Debug, Default)]
pub struct PiecewiseConstant2D {
    width: usize,
    height: usize,
    rows: Vec<Discrete>,
    marginal: Discrete,
}

impl PiecewiseConstant2D {
    /// The density proportional to `weights` (row-major, `width × height`).
    pub fn new(weights: &[f32], width: usize, height: usize) -> Self {
        let rows: Vec<Discrete> = weights.chunks(width).take(height).map(Discrete::new).collect();
        let marginal = Discrete::new(&rows.iter().map(|r| r.total() as f32).collect::<Vec<_>>());
        Self { width, height, rows, marginal }
    }

    /// A point of `[0, 1)²` drawn from `u`, with its density.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (y, py, ry) = self.marginal.sample(u.y);
        let (x, px, rx) = self.rows[y].sample(u.x);
        let p = px * py * (self.width * self.height) as f32;
        let uv = Vec2::new((x as f32 + rx) / self.width as f32, (y as f32 + ry) / self.height as f32);
        (uv.min(Vec2::splat(ONE_MINUS_EPSILON)), p)
    }

    /// The density at `uv`.
    #[inline]
    pub fn pdf(&self, uv: Vec2) -> f32 {
        let x = ((uv.x * self.width as f32) as usize).min(self.width - 1);
        let y = ((uv.y * self.height as f32) as usize).min(self.height - 1);
        self.marginal.pmf(y) * self.rows[y].pmf(x) * (self.width * self.height) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_follows_weights() {
        let d = Discrete::new(&[1.0, 0.0, 3.0]);
        assert_eq!(d.pmf(0), 0.25);
        assert_eq!(d.pmf(1), 0.0);
        assert_eq!(d.pmf(2), 0.75);
        assert_eq!(d.sample(0.1).0, 0);
        assert_eq!(d.sample(0.25).0, 2, "the empty item is never drawn");
        let (i, p, r) = d.sample(0.625);
        assert_eq!((i, p), (2, 0.75));
        assert!((r - 0.5).abs() < 1e-6);
        let u = Discrete::new(&[0.0, 0.0]);
        assert_eq!((u.pmf(0), u.pmf(1)), (0.5, 0.5), "all-zero weights: uniform");
    }

    #[test]
    fn piecewise_2d_density_integrates_to_one() {
        let w: Vec<f32> = (0..12).map(|i| (i % 5) as f32).collect();
        let d = PiecewiseConstant2D::new(&w, 4, 3);
        let mut sum = 0.0;
        for y in 0..3 {
            for x in 0..4 {
                sum += d.pdf(Vec2::new((x as f32 + 0.5) / 4.0, (y as f32 + 0.5) / 3.0)) / 12.0;
            }
        }
        assert!((sum - 1.0).abs() < 1e-5, "{sum}");
        let (uv, p) = d.sample(Vec2::new(0.3, 0.7));
        assert!((p - d.pdf(uv)).abs() < 1e-4 * p);
    }
}
