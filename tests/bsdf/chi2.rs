//! Pearson's χ² goodness-of-fit test of a sampling routine against its density, after Mitsuba 3's
//! `src/python/python/chi2.py` (`ChiSquareTest` with `SphericalDomain`), so that any BSDF, including the
//! material layer's composites (mask, blend, two-sided), can be checked the way Mitsuba checks its own.
//!
//! The sphere is parameterised by `(φ, cos θ)` (unit Jacobian), cut into `res/2 × res` cells; the sampler's
//! directions are counted per cell, and the expected counts come from integrating the density over each
//! cell with the trapezoid rule on `ires × ires` points. Cells are sorted by expected count, those under 5
//! pooled, and the statistic's p-value compared with the significance level after the Šidák correction
//! for the number of tests run.

#![allow(dead_code)]

use glam::Vec2;
use raylab::bsdf::{Bsdf, Lobes};
use raylab::geometry::Vec3;
use raylab::render::Rng;
use std::f64::consts::PI;

/// The test's settings (Mitsuba's defaults: `res = 101`, `ires = 4`, 10⁶ samples, seed 0).
#[derive(Clone, Copy, Debug)]
pub struct Chi2Config {
    /// Cells along `cos θ`; along `φ` there are `res / 2`.
    pub res: usize,
    /// Integration points per cell side (at least 2).
    pub ires: usize,
    /// Number of samples drawn.
    pub samples: usize,
    /// Seed of the random stream.
    pub seed: u64,
}

impl Default for Chi2Config {
    fn default() -> Self {
        Chi2Config { res: 101, ires: 4, samples: 1_000_000, seed: 0 }
    }
}

/// What a test found.
#[derive(Clone, Debug)]
pub struct Chi2Outcome {
    /// The statistic.
    pub chi2: f64,
    /// Its degrees of freedom (cells after pooling, less one).
    pub dof: usize,
    /// Probability of a statistic at least this large if the sampler follows the density.
    pub p_value: f64,
    /// Cells pooled, and the pooled cells they became.
    pub pooled: (usize, usize),
    /// Sum of sample weights over the number of samples (the fraction of samples counted).
    pub histogram_sum: f64,
    /// Integral of the density over the sphere.
    pub pdf_sum: f64,
    /// Reasons to reject regardless of the p-value.
    pub problems: Vec<String>,
}

impl Chi2Outcome {
    /// Accepts the null hypothesis at `significance` (already corrected for the number of tests).
    pub fn accepted(&self, significance: f64) -> bool {
        self.problems.is_empty() && self.p_value.is_finite() && self.p_value >= significance
    }
}

impl std::fmt::Display for Chi2Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "chi2 = {:.1}, dof = {}, p = {:.4}, pooled {} into {}, histogram sum {:.4}, pdf sum {:.4}",
            self.chi2, self.dof, self.p_value, self.pooled.0, self.pooled.1, self.histogram_sum, self.pdf_sum
        )?;
        for p in &self.problems {
            write!(f, "; {p}")?;
        }
        Ok(())
    }
}

/// The per-test level for `tests` independent tests at overall level `alpha` (Šidák).
pub fn sidak(alpha: f64, tests: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / tests as f64)
}

/// The cell grid: `(φ cells, cos θ cells)`.
fn grid(cfg: &Chi2Config) -> (usize, usize) {
    ((cfg.res / 2).max(1), cfg.res.max(1))
}

/// The cell of a direction, as Mitsuba's `map_backward`: `(atan2(y, x), −z)` normalised and clipped.
fn cell_of(v: Vec3, nx: usize, ny: usize) -> usize {
    let x = (f64::from(v.y).atan2(f64::from(v.x)) + PI) / (2.0 * PI);
    let y = (-f64::from(v.z) + 1.0) / 2.0;
    let cx = (x * nx as f64).clamp(0.0, (nx - 1) as f64) as usize;
    let cy = (y * ny as f64).clamp(0.0, (ny - 1) as f64) as usize;
    cx + cy * nx
}

/// The direction of a parameter point, as Mitsuba's `map_forward`.
fn direction(phi: f64, minus_cos: f64) -> Vec3 {
    let cos_theta = -minus_cos;
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let (s, c) = phi.sin_cos();
    Vec3::new((c * sin_theta) as f32, (s * sin_theta) as f32, cos_theta as f32)
}

/// Counts of `sample`'s directions per cell. `sample` gets `(u1, u2)` uniform in `[0, 1)` and returns the
/// direction, or `None` for a sample that does not count (lost, or drawn from a lobe without density).
fn histogram(cfg: &Chi2Config, mut sample: impl FnMut(f32, Vec2) -> Option<Vec3>) -> (Vec<f64>, Vec<String>) {
    let (nx, ny) = grid(cfg);
    let mut hist = vec![0.0; nx * ny];
    let mut problems = Vec::new();
    let mut rng = Rng::for_sample(0x6368_6932, 0, cfg.seed);
    let mut bad = 0usize;
    for _ in 0..cfg.samples {
        let u1 = rng.next_f32();
        let u2 = Vec2::new(rng.next_f32(), rng.next_f32());
        if let Some(v) = sample(u1, u2) {
            if !v.is_finite() || (v.length() - 1.0).abs() > 1e-3 {
                bad += 1;
                continue;
            }
            hist[cell_of(v, nx, ny)] += 1.0;
        }
    }
    if bad > 0 {
        problems.push(format!("{bad} samples were not unit directions"));
    }
    (hist, problems)
}

/// Expected counts per cell: the density integrated over each cell (trapezoid rule), times the sample
/// count, with Mitsuba's slight inset of the integration points from the cell borders.
fn expected(cfg: &Chi2Config, pdf: impl Fn(Vec3) -> f64) -> Vec<f64> {
    let (nx, ny) = grid(cfg);
    let n = cfg.ires.max(2);
    let cell = (2.0 * PI / nx as f64, 2.0 / ny as f64);
    let spacing = (cell.0 / (n - 1) as f64, cell.1 / (n - 1) as f64);
    let scale = spacing.0 * spacing.1 * cfg.samples as f64;
    let mut out = vec![0.0; nx * ny];
    for cy in 0..ny {
        for cx in 0..nx {
            let mut sum = 0.0;
            for sy in 0..n {
                for sx in 0..n {
                    let px = -PI + cx as f64 * cell.0 + (sx as f64 + 1e-4) * (1.0 - 2e-4) * spacing.0;
                    let py = -1.0 + cy as f64 * cell.1 + (sy as f64 + 1e-4) * (1.0 - 2e-4) * spacing.1;
                    let w =
                        if sx == 0 || sx == n - 1 { 0.5 } else { 1.0 } * if sy == 0 || sy == n - 1 { 0.5 } else { 1.0 };
                    sum += w * pdf(direction(px, py));
                }
            }
            out[cx + cy * nx] = sum * scale;
        }
    }
    out
}

/// Pearson's statistic with cells of expected count under `threshold` pooled in increasing order
/// (Mitsuba's `math::chi2`): `(statistic, dof, pooled in, pooled out)`.
fn pooled_chi2(observed: &[f64], expected: &[f64], threshold: f64) -> (f64, usize, usize, usize) {
    let mut order: Vec<usize> = (0..expected.len()).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let (mut chi2, mut pooled_obs, mut pooled_exp) = (0.0, 0.0, 0.0);
    let (mut dof, mut pooled_in, mut pooled_out) = (0usize, 0usize, 0usize);
    for &i in &order {
        let (o, e) = (observed[i], expected[i]);
        if e == 0.0 && o == 0.0 {
            continue;
        }
        if e < threshold {
            pooled_obs += o;
            pooled_exp += e;
            pooled_in += 1;
            if pooled_exp > threshold {
                chi2 += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
                pooled_obs = 0.0;
                pooled_exp = 0.0;
                pooled_out += 1;
                dof += 1;
            }
        } else {
            chi2 += (o - e) * (o - e) / e;
            dof += 1;
        }
    }
    (chi2, dof.saturating_sub(1), pooled_in, pooled_out)
}

/// The verdict on observed against expected counts over `samples` draws.
fn verdict(observed: &[f64], expected: &[f64], samples: usize, mut problems: Vec<String>) -> Chi2Outcome {
    let histogram_sum = observed.iter().sum::<f64>() / samples as f64;
    let pdf_sum = expected.iter().sum::<f64>() / samples as f64;
    if expected.iter().any(|e| !(e.is_finite() && *e >= 0.0)) {
        problems.push("the density is negative or not finite somewhere".into());
    }
    if pdf_sum > 1.1 {
        problems.push(format!("the density integrates to {pdf_sum:.4} > 1"));
    }
    if histogram_sum > 1.1 {
        problems.push(format!("the sample weights add up to {histogram_sum:.4} > 1"));
    }
    let zero_cells = observed.iter().zip(expected).filter(|&(o, e)| *e == 0.0 && *o != 0.0).count();
    if zero_cells > 0 {
        problems.push(format!("{zero_cells} cells of expected count 0 received samples"));
    }
    let (chi2, dof, pooled_in, pooled_out) = pooled_chi2(observed, expected, 5.0);
    if dof < 1 {
        problems.push("too few degrees of freedom".into());
    }
    let p_value = upper_regularized_gamma(dof as f64 / 2.0, chi2 / 2.0);
    Chi2Outcome { chi2, dof, p_value, pooled: (pooled_in, pooled_out), histogram_sum, pdf_sum, problems }
}

/// The test of a sampler of directions against a solid-angle density on the whole sphere.
pub fn sphere_test(
    cfg: &Chi2Config,
    sample: impl FnMut(f32, Vec2) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
) -> Chi2Outcome {
    let (observed, problems) = histogram(cfg, sample);
    let expected = expected(cfg, pdf);
    verdict(&observed, &expected, cfg.samples, problems)
}

/// [`sphere_test`] of a BSDF's `sample` against its `pdf` for the direction `wi`. Samples drawn from delta
/// lobes are not counted (they have no density), so the density integrates to the probability of the
/// smooth lobes and the test also checks that probability. Samples of zero weight are not counted either,
/// as in Mitsuba's `BSDFAdapter`.
pub fn bsdf_test(cfg: &Chi2Config, bsdf: &Bsdf, wi: Vec3) -> Chi2Outcome {
    sphere_test(
        cfg,
        |u1, u2| {
            let s = bsdf.sample(wi, u1, u2)?;
            (!s.lobe.intersects(Lobes::DELTA) && s.weight != Vec3::ZERO).then_some(s.wo)
        },
        |wo| f64::from(bsdf.pdf(wi, wo)),
    )
}

/// The test of a discrete choice: `observed[i]` draws of outcome `i` out of `samples` against the
/// probabilities `probs` (the lobe choice of delta BSDFs).
pub fn discrete_test(observed: &[u64], probs: &[f64], samples: usize) -> Chi2Outcome {
    let observed: Vec<f64> = observed.iter().map(|&o| o as f64).collect();
    let expected: Vec<f64> = probs.iter().map(|&p| p * samples as f64).collect();
    verdict(&observed, &expected, samples, Vec::new())
}

/// `ln Γ(x)` for `x > 0` (Lanczos' approximation, g = 7, nine terms; about 15 digits).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = G[0];
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised upper incomplete gamma function `Q(a, x) = 1 − P(a, x)`: the series for `P` when
/// `x < a + 1`, else Lentz's continued fraction for `Q` (Press et al., *Numerical Recipes*, 6.2).
pub fn upper_regularized_gamma(a: f64, x: f64) -> f64 {
    if a.is_nan() || a <= 0.0 || x.is_nan() || x < 0.0 || !x.is_finite() {
        return if x.is_infinite() { 0.0 } else { f64::NAN };
    }
    if x == 0.0 {
        return 1.0;
    }
    let log_prefix = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        let (mut ap, mut sum, mut del) = (a, 1.0 / a, 1.0 / a);
        for _ in 0..100_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * log_prefix.exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..100_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        log_prefix.exp() * h
    }
}
