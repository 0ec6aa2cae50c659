//! Mitsuba 3's render regression test (`src/render/tests/test_renders.py`, `z_test` and `test_render`), and a
//! plain difference summary for when there is no variance image.
//!
//! The z-test, step by step as Mitsuba does it, in the same single-precision arithmetic (its arrays are
//! `float32` and NumPy keeps them so):
//! 1. image, reference and variance are converted from linear RGB to XYZ with the matrix of Mitsuba's
//!    `Bitmap::convert` ([`rgb_to_xyz`]); the variance goes through the same matrix, as in Mitsuba. (Mitsuba
//!    computed its reference variance in XYZ and stored it converted to RGB, whose matrix has negative entries:
//!    the `*_var.exr` files hold negative RGB values, and only back in XYZ is the variance non-negative, up to
//!    round-off of the second moment minus the squared mean, which the floor below absorbs.)
//! 2. per pixel and XYZ channel, `z = |img − ref| · sqrt(spp / max(var, 1e-4))`;
//! 3. `p = 2 · (1 − Φ(z))` with `Φ(z) = (1 − erf(−z / √2)) / 2` ([`p_value`]);
//! 4. with the Šidák correction for one test per pixel, `α = 1 − (1 − 0.01)^(1 / pixels)`; a channel passes when
//!    `p > α` (compared in single precision, as NumPy compares a `float32` array with a Python float);
//! 5. the image passes when (passing channels) / 3 ≥ 0.9975 · pixels.
//!
//! `spp` is the sample count of the image under test; Mitsuba's test renders `2,000,000 / pixels` (integer
//! division, [`mitsuba_spp`]). The reference's own variance is the per-sample variance of Mitsuba's `moment`
//! integrator, so `var / spp` is the variance of the image's mean.
//!
//! Without a variance image, [`difference`] gives the relative MSE, `mean((img − ref)² / (ref² + 0.01))` over
//! pixels and RGB channels (the ε of Rousselle, Knaus and Zwicker 2011, "Adaptive sampling and reconstruction
//! using greedy error minimization"), and the plain absolute differences.

use crate::geometry::Vec3;
use crate::render::{Image, viridis};

/// Mitsuba's significance level.
pub const SIGNIFICANCE: f64 = 0.01;
/// Fraction of pixels that must pass.
pub const PASS_FRACTION: f64 = 0.9975;
/// Floor on the variance, keeping `z` finite where the reference has (nearly) no noise.
pub const VARIANCE_FLOOR: f32 = 1e-4;
/// Mitsuba's sample budget per image: a test image gets `2,000,000 / pixels` samples per pixel.
pub const SAMPLE_BUDGET: u64 = 2_000_000;
/// The ε in the relative MSE's denominator.
pub const REL_MSE_EPSILON: f64 = 1e-2;

/// Why two images cannot be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// Two images differ in size.
    #[error("the {what} is {found_w} x {found_h} pixels but the reference is {ref_w} x {ref_h}")]
    SizeMismatch {
        /// Which image: "image" or "variance".
        what: &'static str,
        /// Its width.
        found_w: u32,
        /// Its height.
        found_h: u32,
        /// The reference's width.
        ref_w: u32,
        /// The reference's height.
        ref_h: u32,
    },
    /// The reference is empty or its pixel count disagrees with its size.
    #[error("the reference image is empty or inconsistent ({w} x {h}, {n} pixels)")]
    BadReference {
        /// Width.
        w: u32,
        /// Height.
        h: u32,
        /// Pixel count.
        n: usize,
    },
    /// The sample count is zero.
    #[error("the sample count must be at least 1")]
    ZeroSpp,
}

fn check_sizes(image: &Image, reference: &Image, what: &'static str) -> Result<(), CompareError> {
    let n = reference.pixels.len();
    if reference.width == 0
        || reference.height == 0
        || n as u64 != u64::from(reference.width) * u64::from(reference.height)
    {
        return Err(CompareError::BadReference { w: reference.width, h: reference.height, n });
    }
    if image.width != reference.width || image.height != reference.height || image.pixels.len() != n {
        return Err(CompareError::SizeMismatch {
            what,
            found_w: image.width,
            found_h: image.height,
            ref_w: reference.width,
            ref_h: reference.height,
        });
    }
    Ok(())
}

/// Linear RGB to CIE XYZ with the coefficients of Mitsuba's `Bitmap::convert`, summed left to right in single
/// precision (bit-identical to Mitsuba's conversion).
#[inline]
pub fn rgb_to_xyz(c: Vec3) -> [f32; 3] {
    [
        0.412453 * c.x + 0.357580 * c.y + 0.180423 * c.z,
        0.212671 * c.x + 0.715160 * c.y + 0.072169 * c.z,
        0.019334 * c.x + 0.119193 * c.y + 0.950227 * c.z,
    ]
}

/// The sample count Mitsuba's test renders an image of `pixels` pixels with: `2,000,000 / pixels`, at least 1.
pub fn mitsuba_spp(pixels: u64) -> u32 {
    (SAMPLE_BUDGET / pixels.max(1)).clamp(1, u64::from(u32::MAX)) as u32
}

/// The Šidák-corrected significance level for one test per pixel: `1 − (1 − 0.01)^(1 / pixels)`.
pub fn sidak_alpha(pixels: u64) -> f64 {
    1.0 - (1.0 - SIGNIFICANCE).powf(1.0 / pixels.max(1) as f64)
}

/// The z statistic of one channel, in single precision as NumPy computes it.
#[inline]
pub fn z_statistic(value: f32, reference: f32, variance: f32, spp: f32) -> f32 {
    (value - reference).abs() * (spp / variance.max(VARIANCE_FLOOR)).sqrt()
}

/// The two-sided p-value `2 (1 − Φ(z))`, computed as Mitsuba does in single precision:
/// `Φ(z) = (1 − erf(−z / √2)) · 0.5`. erf is evaluated in double precision and rounded to single (Dr.Jit's
/// single-precision erf agrees with it except within a few ulps, which changes no p-value below 10⁻⁵).
#[inline]
pub fn p_value(z: f32) -> f32 {
    let x = -z / std::f32::consts::SQRT_2;
    let erf = libm::erf(f64::from(x)) as f32;
    let cdf = (1.0 - erf) * 0.5;
    2.0 * (1.0 - cdf)
}

/// The smallest `z` whose p-value is at or below `alpha` (the critical value), by bisection on [`p_value`].
pub fn critical_z(alpha: f32) -> f32 {
    let (mut lo, mut hi) = (0.0f32, 64.0f32);
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if p_value(mid) > alpha { lo = mid } else { hi = mid }
    }
    hi
}

/// The result of [`z_test`].
#[derive(Clone, Debug)]
pub struct ZTest {
    /// Width of the images.
    pub width: u32,
    /// Height of the images.
    pub height: u32,
    /// Samples per pixel of the image under test.
    pub spp: u32,
    /// The Šidák-corrected significance level (as a double; compared in single precision).
    pub alpha: f64,
    /// Channels (three per pixel) whose p-value exceeds `alpha`.
    pub channels_passing: u64,
    /// Whether `channels_passing / 3 ≥ 0.9975 · pixels`.
    pub passed: bool,
    /// The smallest p-value (NaN when some channel's is NaN).
    pub min_p: f32,
    /// The largest z statistic (infinite when some channel's is NaN).
    pub worst_z: f32,
    /// The pixel `(x, y)` with the largest z.
    pub worst_pixel: (u32, u32),
    /// Per pixel, the largest z of its three channels (NaN counted as infinite).
    pub pixel_z: Vec<f32>,
    /// Per pixel, whether any of its channels fails (`p ≤ α`, or NaN).
    pub pixel_fails: Vec<bool>,
}

impl ZTest {
    /// Number of pixels.
    pub fn pixels(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }

    /// Passing channels over three: the "pixels passing" Mitsuba's criterion counts.
    pub fn pixels_passing(&self) -> f64 {
        self.channels_passing as f64 / 3.0
    }

    /// The number of pixels that must pass: `0.9975 · pixels`.
    pub fn pixels_required(&self) -> f64 {
        PASS_FRACTION * self.pixels() as f64
    }

    /// A false-colour error image as 8-bit sRGB bytes (row-major RGB): each passing pixel coloured by
    /// [`viridis`] of its largest z over the critical z (so the colour scale spans exactly the passing range),
    /// each failing pixel pure red, a colour viridis never takes.
    pub fn error_rgb8(&self) -> Vec<u8> {
        let zc = critical_z(self.alpha as f32);
        self.pixel_z
            .iter()
            .zip(&self.pixel_fails)
            .flat_map(|(&z, &fails)| if fails { [255, 0, 0] } else { viridis(z / zc) })
            .collect()
    }
}

/// Mitsuba's z-test of `image` (rendered with `spp` samples per pixel) against `reference` and its per-sample
/// `variance`, all linear RGB of one size.
pub fn z_test(image: &Image, reference: &Image, variance: &Image, spp: u32) -> Result<ZTest, CompareError> {
    check_sizes(reference, reference, "reference")?;
    check_sizes(image, reference, "image")?;
    check_sizes(variance, reference, "variance")?;
    if spp == 0 {
        return Err(CompareError::ZeroSpp);
    }
    let pixels = reference.pixels.len() as u64;
    let alpha = sidak_alpha(pixels);
    let alpha32 = alpha as f32;
    let spp32 = spp as f32;
    let (mut channels_passing, mut min_p, mut worst_z, mut worst_i) = (0u64, f32::INFINITY, -1.0f32, 0usize);
    let mut pixel_z = Vec::with_capacity(reference.pixels.len());
    let mut pixel_fails = Vec::with_capacity(reference.pixels.len());
    for (i, ((&a, &r), &v)) in image.pixels.iter().zip(&reference.pixels).zip(&variance.pixels).enumerate() {
        let (a, r, v) = (rgb_to_xyz(a), rgb_to_xyz(r), rgb_to_xyz(v));
        let (mut zmax, mut fails) = (0.0f32, false);
        for k in 0..3 {
            let z = z_statistic(a[k], r[k], v[k], spp32);
            let p = p_value(z);
            if p > alpha32 {
                channels_passing += 1;
            } else {
                fails = true;
            }
            min_p = if p.is_nan() || min_p.is_nan() { f32::NAN } else { min_p.min(p) };
            zmax = zmax.max(if z.is_nan() { f32::INFINITY } else { z });
        }
        if zmax > worst_z {
            (worst_z, worst_i) = (zmax, i);
        }
        pixel_z.push(zmax);
        pixel_fails.push(fails);
    }
    let passed = channels_passing as f64 / 3.0 >= PASS_FRACTION * pixels as f64;
    let w = reference.width as usize;
    Ok(ZTest {
        width: reference.width,
        height: reference.height,
        spp,
        alpha,
        channels_passing,
        passed,
        min_p,
        worst_z,
        worst_pixel: ((worst_i % w) as u32, (worst_i / w) as u32),
        pixel_z,
        pixel_fails,
    })
}

/// The result of [`difference`].
#[derive(Clone, Debug)]
pub struct Difference {
    /// Width of the images.
    pub width: u32,
    /// Height of the images.
    pub height: u32,
    /// `mean((img − ref)² / (ref² + 0.01))` over pixels and RGB channels.
    pub rel_mse: f64,
    /// Root of the mean squared difference.
    pub rmse: f64,
    /// Mean absolute difference.
    pub mean_abs: f64,
    /// Largest absolute difference of any channel (infinite for a NaN).
    pub max_abs: f64,
    /// The pixel `(x, y)` with the largest absolute difference.
    pub max_abs_pixel: (u32, u32),
    /// Channels that are NaN or infinite in the image but finite in the reference.
    pub nonfinite: u64,
    /// Per pixel, the largest relative error `|img − ref| / (|ref| + 0.01)` of its channels.
    pub pixel_rel: Vec<f32>,
}

impl Difference {
    /// A false-colour error image as 8-bit sRGB bytes (row-major RGB): [`viridis`] of each pixel's relative
    /// error, saturating at 1 (a 100 % error).
    pub fn error_rgb8(&self) -> Vec<u8> {
        self.pixel_rel.iter().flat_map(|&e| viridis(e)).collect()
    }
}

/// The relative MSE and plain differences of `image` against `reference` (linear RGB, one size).
pub fn difference(image: &Image, reference: &Image) -> Result<Difference, CompareError> {
    check_sizes(reference, reference, "reference")?;
    check_sizes(image, reference, "image")?;
    let (mut rel, mut sq, mut abs, mut max_abs, mut max_i, mut nonfinite) =
        (0.0f64, 0.0f64, 0.0f64, -1.0f64, 0usize, 0u64);
    let mut pixel_rel = Vec::with_capacity(reference.pixels.len());
    for (i, (&a, &r)) in image.pixels.iter().zip(&reference.pixels).enumerate() {
        let mut worst = 0.0f32;
        for (x, y) in [(a.x, r.x), (a.y, r.y), (a.z, r.z)] {
            let (x, y) = (f64::from(x), f64::from(y));
            let d = x - y;
            if !x.is_finite() && y.is_finite() {
                nonfinite += 1;
            }
            rel += d * d / (y * y + REL_MSE_EPSILON);
            sq += d * d;
            abs += d.abs();
            let ad = if d.is_nan() { f64::INFINITY } else { d.abs() };
            if ad > max_abs {
                (max_abs, max_i) = (ad, i);
            }
            let e = if d.is_nan() { f32::INFINITY } else { (d.abs() / (y.abs() + REL_MSE_EPSILON)) as f32 };
            worst = worst.max(e);
        }
        pixel_rel.push(worst);
    }
    let n = 3.0 * reference.pixels.len() as f64;
    let w = reference.width as usize;
    Ok(Difference {
        width: reference.width,
        height: reference.height,
        rel_mse: rel / n,
        rmse: (sq / n).sqrt(),
        mean_abs: abs / n,
        max_abs,
        max_abs_pixel: ((max_i % w) as u32, (max_i / w) as u32),
        nonfinite,
        pixel_rel,
    })
}
