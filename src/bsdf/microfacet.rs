//! Microfacet normal distributions (Beckmann and GGX), their sampling and Smith's shadowing, in Mitsuba 3's
//! formulation (`include/mitsuba/render/microfacet.h`).
//!
//! References: B. Walter, S. Marschner, H. Li and K. Torrance, "Microfacet Models for Refraction through
//! Rough Surfaces", EGSR 2007 (the distributions, Smith's G, the half-vector Jacobians); E. Heitz and
//! E. d'Eon, "Importance Sampling Microfacet-Based BSDFs using the Distribution of Visible Normals", EGSR 2014
//! (visible-normal sampling by stretching to the unit roughness); E. Heitz, "Sampling the GGX Distribution of
//! Visible Normals", JCGT 2018 (the exact GGX routine); W. Jakob, "An Improved Visible Normal Sampling
//! Routine for the Beckmann Distribution" (2014, the Newton inversion used for Beckmann).
//!
//! `alpha_u` is the roughness along the local `x` axis, `alpha_v` along `y`; both are clamped below at
//! `1e-4`, as Mitsuba does. The Beckmann Smith term uses Mitsuba's rational approximation (under 0.35%
//! relative error), not the exact `erf` expression, so that values agree with Mitsuba's. A consequence,
//! shared with Mitsuba: the visible-normal density `D G1(wi) |wi·m| / cos θi` reported for Beckmann is the
//! density of the exact visible-normal sampler only up to the factor `G1_exact(wi) / G1_approx(wi)`, so
//! it integrates to within 0.35% of 1 (1 at normal incidence, the largest difference at grazing). Keeping
//! Mitsuba's approximation keeps estimates equal in expectation to Mitsuba's; GGX has no such difference.

use super::fresnel::{fresnel_dielectric, reflect_about, refract_about};
use crate::geometry::Vec3;
use glam::Vec2;
use std::f32::consts::PI;

/// The microfacet normal distribution (Mitsuba's `distribution` parameter).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum MicrofacetType {
    /// Beckmann's distribution of Gaussian random surfaces (Mitsuba's default).
    #[default]
    Beckmann,
    /// GGX / Trowbridge–Reitz, with longer tails.
    Ggx,
}

impl MicrofacetType {
    /// From Mitsuba's name (`"beckmann"` or `"ggx"`, any case).
    pub fn from_name(name: &str) -> Option<MicrofacetType> {
        if name.eq_ignore_ascii_case("beckmann") {
            Some(MicrofacetType::Beckmann)
        } else if name.eq_ignore_ascii_case("ggx") {
            Some(MicrofacetType::Ggx)
        } else {
            None
        }
    }
}

/// The smallest roughness Mitsuba allows (it clamps smaller values up to this).
pub const MIN_ALPHA: f32 = 1e-4;

/// A microfacet distribution at one surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Microfacet {
    /// Beckmann or GGX.
    pub kind: MicrofacetType,
    /// Roughness along the local `x` axis (`>= 1e-4`).
    pub alpha_u: f32,
    /// Roughness along the local `y` axis (`>= 1e-4`).
    pub alpha_v: f32,
    /// Whether [`Microfacet::sample`] draws visible normals (Heitz and d'Eon) or the whole distribution
    /// `D(m) cos θm`.
    pub sample_visible: bool,
}

/// `x` with the sign of `y` (Mitsuba's `mulsign`: `y`'s sign bit decides).
#[inline]
fn mulsign(x: f32, y: f32) -> f32 {
    if y.is_sign_negative() { -x } else { x }
}

impl Microfacet {
    /// The distribution with roughness `alpha_u`, `alpha_v`, each clamped below at [`MIN_ALPHA`] (a
    /// non-number becomes the minimum too).
    #[inline]
    pub fn new(kind: MicrofacetType, alpha_u: f32, alpha_v: f32, sample_visible: bool) -> Self {
        Microfacet { kind, alpha_u: alpha_u.max(MIN_ALPHA), alpha_v: alpha_v.max(MIN_ALPHA), sample_visible }
    }

    /// Whether both roughnesses are equal.
    #[inline]
    pub fn is_isotropic(&self) -> bool {
        self.alpha_u == self.alpha_v
    }

    /// Scales both roughnesses by `s` (Walter et al.'s widening of the sampling lobe).
    #[inline]
    pub fn scaled(self, s: f32) -> Self {
        Microfacet { alpha_u: self.alpha_u * s, alpha_v: self.alpha_v * s, ..self }
    }

    /// The distribution of normals `D(m)` (per unit projected area, so `∫ D(m) cos θm dm = 1`); zero where
    /// `D(m) cos θm <= 1e-20`, as Mitsuba, which includes the lower hemisphere.
    #[inline]
    pub fn d(&self, m: Vec3) -> f32 {
        let alpha_uv = self.alpha_u * self.alpha_v;
        let cos2 = m.z * m.z;
        let (sx, sy) = (m.x / self.alpha_u, m.y / self.alpha_v);
        let result = match self.kind {
            MicrofacetType::Beckmann => (-(sx * sx + sy * sy) / cos2).exp() / (PI * alpha_uv * cos2 * cos2),
            MicrofacetType::Ggx => {
                let t = sx * sx + sy * sy + cos2;
                1.0 / (PI * alpha_uv * t * t)
            }
        };
        // Comparisons with a non-number are false, so a degenerate `m` also yields zero.
        if result * m.z > 1e-20 && result.is_finite() { result } else { 0.0 }
    }

    /// Density of the normal `m` drawn by [`Microfacet::sample`] for the direction `wi` (upper hemisphere):
    /// `D(m) G1(wi, m) |wi·m| / cos θi` for visible normals, else `D(m) cos θm`.
    #[inline]
    pub fn pdf(&self, wi: Vec3, m: Vec3) -> f32 {
        let d = self.d(m);
        if self.sample_visible {
            if d == 0.0 || wi.z == 0.0 {
                return 0.0;
            }
            d * self.smith_g1(wi, m) * wi.dot(m).abs() / wi.z
        } else {
            d * m.z
        }
    }

    /// Smith's shadowing–masking for one direction `v` and normal `m`; zero when `v` sees the back of the
    /// facet (`(v·m) cos θv <= 0`).
    #[inline]
    pub fn smith_g1(&self, v: Vec3, m: Vec3) -> f32 {
        if v.dot(m) * v.z <= 0.0 || v.z == 0.0 {
            return 0.0;
        }
        let (ax, ay) = (self.alpha_u * v.x, self.alpha_v * v.y);
        let xy_alpha_2 = ax * ax + ay * ay;
        if xy_alpha_2 == 0.0 {
            return 1.0;
        }
        let tan_theta_alpha_2 = xy_alpha_2 / (v.z * v.z);
        match self.kind {
            MicrofacetType::Beckmann => {
                let a = 1.0 / tan_theta_alpha_2.sqrt();
                if a >= 1.6 { 1.0 } else { (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a) }
            }
            MicrofacetType::Ggx => 2.0 / (1.0 + (1.0 + tan_theta_alpha_2).sqrt()),
        }
    }

    /// Smith's separable shadowing–masking `G1(wi, m) G1(wo, m)`.
    #[inline]
    pub fn g(&self, wi: Vec3, wo: Vec3, m: Vec3) -> f32 {
        self.smith_g1(wi, m) * self.smith_g1(wo, m)
    }

    /// Draws a microfacet normal for the direction `wi` (which must be in the upper hemisphere) from `u` in
    /// `[0, 1)²`, with its density [`Microfacet::pdf`]. The density is zero (or the normal not finite) when
    /// the draw failed; callers reject such samples.
    #[inline]
    pub fn sample(&self, wi: Vec3, u: Vec2) -> (Vec3, f32) {
        if self.sample_visible { self.sample_visible_normal(wi, u) } else { self.sample_all(u) }
    }

    /// Sampling of `D(m) cos θm` by inverting its azimuth and elevation distributions.
    fn sample_all(&self, u: Vec2) -> (Vec3, f32) {
        let (sin_phi, cos_phi, alpha_2) = if self.is_isotropic() {
            let (s, c) = (2.0 * PI * u.y).sin_cos();
            (s, c, self.alpha_u * self.alpha_u)
        } else {
            // The azimuth of an elliptic lobe: tan φ = (αv/αu) tan(2π u), quadrant kept from u.
            let ratio = self.alpha_v / self.alpha_u;
            let tmp = ratio * (2.0 * PI * u.y).tan();
            let cos_phi = mulsign(1.0 / (tmp * tmp + 1.0).sqrt(), (u.y - 0.5).abs() - 0.25);
            let sin_phi = cos_phi * tmp;
            let (cu, sv) = (cos_phi / self.alpha_u, sin_phi / self.alpha_v);
            (sin_phi, cos_phi, 1.0 / (cu * cu + sv * sv))
        };
        let au_av = self.alpha_u * self.alpha_v;
        let (cos_theta, pdf) = match self.kind {
            MicrofacetType::Beckmann => {
                let cos_theta = 1.0 / (1.0 - alpha_2 * (1.0 - u.x).ln()).sqrt();
                let cos3 = (cos_theta * cos_theta * cos_theta).max(1e-20);
                (cos_theta, (1.0 - u.x) / (PI * au_av * cos3))
            }
            MicrofacetType::Ggx => {
                let tan_2 = alpha_2 * u.x / (1.0 - u.x);
                let cos_theta = 1.0 / (1.0 + tan_2).sqrt();
                let temp = 1.0 + tan_2 / alpha_2;
                let cos3 = (cos_theta * cos_theta * cos_theta).max(1e-20);
                (cos_theta, 1.0 / (PI * au_av * cos3 * temp * temp))
            }
        };
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let m = Vec3::new(cos_phi * sin_theta, sin_phi * sin_theta, cos_theta);
        if m.is_finite() && pdf.is_finite() { (m, pdf) } else { (Vec3::Z, 0.0) }
    }

    /// Heitz and d'Eon's visible-normal sampling: stretch `wi` to unit roughness, sample the slopes there,
    /// rotate and unstretch.
    fn sample_visible_normal(&self, wi: Vec3, u: Vec2) -> (Vec3, f32) {
        let wi_p = Vec3::new(self.alpha_u * wi.x, self.alpha_v * wi.y, wi.z).normalize_or_zero();
        let (sin_phi, cos_phi) = sincos_phi(wi_p);
        let slope = self.sample_visible_11(wi_p.z, u);
        let sx = (cos_phi * slope.x - sin_phi * slope.y) * self.alpha_u;
        let sy = (sin_phi * slope.x + cos_phi * slope.y) * self.alpha_v;
        let m = Vec3::new(-sx, -sy, 1.0).normalize_or_zero();
        if m == Vec3::ZERO || !m.is_finite() {
            return (Vec3::Z, 0.0);
        }
        let pdf = self.pdf(wi, m);
        if pdf.is_finite() { (m, pdf) } else { (m, 0.0) }
    }

    /// Slopes of a visible normal of the unit-roughness distribution for incidence cosine `cos_theta_i`,
    /// with the incident direction in the `xz` plane.
    fn sample_visible_11(&self, cos_theta_i: f32, u: Vec2) -> Vec2 {
        match self.kind {
            MicrofacetType::Beckmann => beckmann_visible_slopes(cos_theta_i, u),
            MicrofacetType::Ggx => ggx_visible_slopes(cos_theta_i, u),
        }
    }
}

/// Sine and cosine of the azimuth of `v` (Mitsuba's `Frame3f::sincos_phi`: (0, 1) along the pole).
#[inline]
fn sincos_phi(v: Vec3) -> (f32, f32) {
    let sin_theta_2 = v.x * v.x + v.y * v.y;
    if sin_theta_2 <= 4.0 * (f32::EPSILON * 0.5) {
        return (0.0, 1.0);
    }
    let inv = 1.0 / sin_theta_2.sqrt();
    ((v.y * inv).clamp(-1.0, 1.0), (v.x * inv).clamp(-1.0, 1.0))
}

/// Heitz (2018): a point on the disk, its `y` squeezed towards the visible half by `(1 + cos θi)/2`, lifted
/// onto the hemisphere seen along `wi` and turned into slopes.
fn ggx_visible_slopes(cos_theta_i: f32, u: Vec2) -> Vec2 {
    let p = super::square_to_uniform_disk_concentric(u);
    let s = 0.5 * (1.0 + cos_theta_i);
    let top = (1.0 - p.x * p.x).max(0.0).sqrt();
    let y = top + (p.y - top) * s;
    let x = p.x;
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    let sin_theta_i = (1.0 - cos_theta_i * cos_theta_i).max(0.0).sqrt();
    let norm = 1.0 / (sin_theta_i * y + cos_theta_i * z);
    Vec2::new((cos_theta_i * y - sin_theta_i * z) * norm, x * norm)
}

/// Jakob (2014): the visible slope along the incidence plane by three Newton steps on its CDF in the `erf`
/// domain (continuous in `u`, unlike the original inversion), the other slope from a Gaussian.
fn beckmann_visible_slopes(cos_theta_i: f32, u: Vec2) -> Vec2 {
    const INV_SQRT_PI: f32 = 0.564_189_6;
    let tan_theta_i = (1.0 - cos_theta_i * cos_theta_i).max(0.0).sqrt() / cos_theta_i;
    let cot_theta_i = 1.0 / tan_theta_i;
    let maxval = erf(cot_theta_i);

    let u = u.clamp(Vec2::splat(1e-6), Vec2::splat(1.0 - 1e-6));
    // The analytic solution at grazing incidence, the most non-linear case, as the starting point.
    let mut x = maxval - (maxval + 1.0) * erf((-u.x.ln()).sqrt());
    // Normalisation of the CDF.
    let target = u.x * (1.0 + maxval + INV_SQRT_PI * tan_theta_i * (-cot_theta_i * cot_theta_i).exp());
    for _ in 0..3 {
        let slope = erfinv(x);
        let value = 1.0 + x + INV_SQRT_PI * tan_theta_i * (-slope * slope).exp() - target;
        let derivative = 1.0 - slope * tan_theta_i;
        x -= value / derivative;
    }
    Vec2::new(erfinv(x), erfinv(2.0 * u.y - 1.0))
}

/// The error function to within a few `f32` ulps: its Taylor series near zero, elsewhere the
/// Chebyshev-fitted `erfc` of Press et al. (*Numerical Recipes*, 6.2; relative error under 1.2e-7).
pub fn erf(x: f32) -> f32 {
    let a = x.abs();
    if a < 0.5 {
        // erf(x) = 2/√π Σ (-1)^n x^(2n+1) / (n! (2n+1)), to n = 6 (the next term is under 1e-9).
        let x2 = x * x;
        let s = 1.0
            + x2 * (-1.0 / 3.0
                + x2 * (0.1 + x2 * (-1.0 / 42.0 + x2 * (1.0 / 216.0 + x2 * (-1.0 / 1320.0 + x2 / 9360.0)))));
        return x * s * std::f32::consts::FRAC_2_SQRT_PI;
    }
    if a.is_nan() {
        return x;
    }
    let t = 1.0 / (1.0 + 0.5 * a);
    let poly = -a * a - 1.265_512_2
        + t * (1.000_023_7
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_204 + t * (1.488_515_9 + t * (-0.822_152_2 + t * 0.170_872_77))))))));
    let erfc = t * poly.exp();
    mulsign(1.0 - erfc, x)
}

/// The inverse error function on `(-1, 1)` (±infinity at ±1): Giles' single-precision approximation
/// ("Approximating the erfinv function", GPU Computing Gems, 2011; relative error a few `f32` ulps), the
/// one Mitsuba's Dr.Jit uses.
pub fn erfinv(y: f32) -> f32 {
    if y.is_nan() || y.abs() >= 1.0 {
        return if y.is_nan() { y } else { mulsign(f32::INFINITY, y) };
    }
    let mut w = -((1.0 - y) * (1.0 + y)).ln();
    let p = if w < 5.0 {
        w -= 2.5;
        let mut p = 2.810_226_4e-8;
        p = 3.432_739_4e-7 + p * w;
        p = -3.523_387_7e-6 + p * w;
        p = -4.391_506_5e-6 + p * w;
        p = 0.000_218_580_87 + p * w;
        p = -0.001_253_725 + p * w;
        p = -0.004_177_681_6 + p * w;
        p = 0.246_640_73 + p * w;
        1.501_409_4 + p * w
    } else {
        w = w.sqrt() - 3.0;
        let mut p = -0.000_200_214_26;
        p = 0.000_100_950_56 + p * w;
        p = 0.001_349_343_2 + p * w;
        p = -0.003_673_428_4 + p * w;
        p = 0.005_739_507_7 + p * w;
        p = -0.007_622_461 + p * w;
        p = 0.009_438_870_5 + p * w;
        p = 1.001_674 + p * w;
        2.832_976_8 + p * w
    };
    p * y
}

/// Gauss–Legendre nodes and weights on `[-1, 1]` for `N` points, in `f64` (Newton's method on the Legendre
/// polynomial from Chebyshev starting points, as Mitsuba's `quad::gauss_legendre`).
fn gauss_legendre<const N: usize>() -> ([f64; N], [f64; N]) {
    let mut nodes = [0.0; N];
    let mut weights = [0.0; N];
    // (P_n(x), P_n'(x)) by the three-term recurrence.
    let legendre = |x: f64| {
        let (mut p0, mut p1) = (1.0, x);
        for k in 2..=N {
            let k = k as f64;
            let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
            (p0, p1) = (p1, p2);
        }
        let n = N as f64;
        (p1, n * (x * p1 - p0) / (x * x - 1.0))
    };
    for i in 0..N.div_ceil(2) {
        let mut x = -((2 * i + 1) as f64 / (2 * N) as f64 * std::f64::consts::PI).cos();
        for _ in 0..100 {
            let (p, dp) = legendre(x);
            let step = p / dp;
            x -= step;
            if step.abs() <= 4.0 * x.abs() * f64::EPSILON {
                break;
            }
        }
        let (_, dp) = legendre(x);
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        (nodes[i], nodes[N - 1 - i]) = (x, -x);
        (weights[i], weights[N - 1 - i]) = (w, w);
    }
    (nodes, weights)
}

/// Sum of `f(u)` over the tensor Gauss–Legendre rule of `N × N` points on the unit square, times its
/// weights (Mitsuba's node layout: `u = (x + 1)/2` for each axis, weight `w_x w_y / 4`).
fn integrate_unit_square<const N: usize>(f: impl Fn(Vec2) -> f32) -> f64 {
    let (nodes, weights) = gauss_legendre::<N>();
    let mut sum = 0.0;
    for (&yn, &yw) in nodes.iter().zip(&weights) {
        for (&xn, &xw) in nodes.iter().zip(&weights) {
            let u = Vec2::new((xn * 0.5 + 0.5) as f32, (yn * 0.5 + 0.5) as f32);
            sum += f64::from(f(u)) * (xw * yw * 0.25);
        }
    }
    sum
}

impl Microfacet {
    /// Directional albedo of single-scattering microfacet reflection off a dielectric of relative index
    /// `eta` (no Fresnel colour, no multiple scattering), for `wi`: the mean of `F G1(wo)` over visible
    /// normals, by the Gauss–Legendre rule Mitsuba uses (`eval_reflectance`: 32² points when `eta > 1`,
    /// else 128²). The distribution's own `sample_visible` is ignored: this always integrates over visible
    /// normals.
    pub fn dielectric_reflectance(&self, wi: Vec3, eta: f32) -> f32 {
        let distr = Microfacet { sample_visible: true, ..*self };
        let f = |u: Vec2| {
            let (m, _) = distr.sample(wi, u);
            let wo = reflect_about(wi, m);
            if wo.z <= 0.0 || wi.z <= 0.0 {
                return 0.0;
            }
            let fr = fresnel_dielectric(wi.dot(m), eta).r;
            distr.smith_g1(wo, m) * fr
        };
        (if eta > 1.0 { integrate_unit_square::<32>(f) } else { integrate_unit_square::<128>(f) }) as f32
    }

    /// Directional transmittance through a rough dielectric interface of relative index `eta` for `wi`: the
    /// mean of `(1 − F) G1(wo)` over visible normals (Mitsuba's `eval_transmittance`, same rule as
    /// [`Microfacet::dielectric_reflectance`]).
    pub fn dielectric_transmittance(&self, wi: Vec3, eta: f32) -> f32 {
        let distr = Microfacet { sample_visible: true, ..*self };
        let f = |u: Vec2| {
            let (m, _) = distr.sample(wi, u);
            let fr = fresnel_dielectric(wi.dot(m), eta);
            let wo = refract_about(wi, m, fr.cos_theta_t, fr.eta_ti);
            if wo.z * wi.z >= 0.0 {
                return 0.0;
            }
            distr.smith_g1(wo, m) * (1.0 - fr.r)
        };
        (if eta > 1.0 { integrate_unit_square::<32>(f) } else { integrate_unit_square::<128>(f) }) as f32
    }
}
