//! `roughdielectric`: a rough interface between two dielectrics, microfacet reflection and refraction
//! (Mitsuba 3's `roughdielectric` plugin, after Walter et al. 2007).
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `int_ior` | float or name | `"bk7"` (1.5046) | index of refraction inside (below the surface) |
//! | `ext_ior` | float or name | `"air"` (1.000277) | index of refraction outside; must differ from `int_ior` |
//! | `distribution` | string | `"beckmann"` | `"beckmann"` or `"ggx"` |
//! | `alpha` | float or texture | 0.1 | isotropic roughness; clamped to `>= 1e-4` |
//! | `alpha_u`, `alpha_v` | float or texture | — | anisotropic roughness along the local `x` and `y` axes (instead of `alpha`) |
//! | `sample_visible` | bool | true | sample visible normals (Heitz and d'Eon 2014) |
//! | `specular_reflectance` | spectrum or texture | 1 | factor on reflection (not physical) |
//! | `specular_transmittance` | spectrum or texture | 1 | factor on transmission (not physical) |
//!
//! The struct holds `eta = int_ior / ext_ior`; both sides scatter (`wi.z < 0` is inside, where the relative
//! index is `1/eta`). With `h` the generalised half vector (`wi + wo` for reflection, `wi + η wo` for
//! refraction, turned to the upper side):
//!
//! - reflection `F D G / (4 |cos θi|)` (times `cos θo`, as everywhere here);
//! - refraction `|(1 − F) D G η² (wi·h)(wo·h) / (cos θi (wi·h + η wo·h)²)| / η²`, the final `1/η²` being the
//!   radiance scaling across the interface (Mitsuba's radiance transport; importance transport is not
//!   provided).
//!
//! Sampling draws `h` for `wi` mirrored into the upper hemisphere, picks reflection with probability
//! `F(wi·h)`, else refraction, and converts densities with the Jacobians `1/(4 wo·h)` and
//! `η² |wo·h| / (wi·h + η wo·h)²`. Without visible-normal sampling the sampling roughness is widened by
//! `1.2 − 0.2 √|cos θi|` (Walter et al.'s trick), in `pdf` as in `sample`.
//!
//! Deviation from Mitsuba 3: with `sample_visible = false`, Mitsuba's `sample` returns the weight
//! `G (wi·h) / (cos θi cos θh)` (times the tint and radiance scaling), which is `eval / pdf` only for the
//! unwidened distribution; it omits the ratio `D(h) / D_s(h)` of the true to the widened distribution, so
//! its estimates are biased (the directional albedo exceeds 1 by several per cent at grazing incidence).
//! Here the weight includes that ratio and is exactly `eval / pdf`; `eval`, `pdf` and the sampled
//! directions are Mitsuba's. With the default `sample_visible = true` everything is as in Mitsuba.

use super::fresnel::{DEFAULT_GLASS_ETA, fresnel_dielectric, reflect_about, refract_about};
use super::microfacet::{Microfacet, MicrofacetType};
use super::{BsdfSample, Lobes};
use crate::geometry::Vec3;
use glam::Vec2;

/// A rough dielectric interface at one surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughDielectric {
    /// The microfacet distribution.
    pub distribution: MicrofacetType,
    /// Roughness along the local `x` axis (`alpha` for an isotropic surface).
    pub alpha_u: f32,
    /// Roughness along the local `y` axis (`alpha` for an isotropic surface).
    pub alpha_v: f32,
    /// Sample visible normals.
    pub sample_visible: bool,
    /// Relative index of refraction `int_ior / ext_ior` (positive, not 1).
    pub eta: f32,
    /// Factor on the reflected light.
    pub specular_reflectance: Vec3,
    /// Factor on the transmitted light.
    pub specular_transmittance: Vec3,
}

impl Default for RoughDielectric {
    /// Mitsuba's defaults: BK7 glass in air, Beckmann, `alpha = 0.1`, visible normals, no tint.
    fn default() -> Self {
        RoughDielectric {
            distribution: MicrofacetType::Beckmann,
            alpha_u: 0.1,
            alpha_v: 0.1,
            sample_visible: true,
            eta: DEFAULT_GLASS_ETA,
            specular_reflectance: Vec3::ONE,
            specular_transmittance: Vec3::ONE,
        }
    }
}

/// `v` with every component's sign flipped when `s` is negative (Mitsuba's `mulsign` on a vector).
#[inline]
fn mulsign(v: Vec3, s: f32) -> Vec3 {
    if s.is_sign_negative() { -v } else { v }
}

impl RoughDielectric {
    /// Glossy reflection and glossy transmission.
    pub fn lobes(&self) -> Lobes {
        Lobes::GLOSSY_REFLECTION | Lobes::GLOSSY_TRANSMISSION
    }

    #[inline]
    fn microfacet(&self) -> Microfacet {
        Microfacet::new(self.distribution, self.alpha_u, self.alpha_v, self.sample_visible)
    }

    /// The distribution sampling draws from: widened when not sampling visible normals.
    #[inline]
    fn sampling_microfacet(&self, distr: Microfacet, cos_theta_i: f32) -> Microfacet {
        if self.sample_visible { distr } else { distr.scaled(1.2 - 0.2 * cos_theta_i.abs().sqrt()) }
    }

    /// BSDF times `|cos θo|`.
    #[inline]
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.eval_pdf(wi, wo).0
    }

    /// Density of [`RoughDielectric::sample`].
    #[inline]
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        self.eval_pdf(wi, wo).1
    }

    /// Both at once.
    pub fn eval_pdf(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        const NONE: (Vec3, f32) = (Vec3::ZERO, 0.0);
        let (cos_i, cos_o) = (wi.z, wo.z);
        if cos_i == 0.0 {
            return NONE;
        }
        let reflect = cos_i * cos_o > 0.0;
        let (eta, inv_eta) = if cos_i > 0.0 { (self.eta, 1.0 / self.eta) } else { (1.0 / self.eta, self.eta) };

        let m = (wi + wo * if reflect { 1.0 } else { eta }).normalize_or_zero();
        if m == Vec3::ZERO {
            return NONE;
        }
        let m = mulsign(m, m.z);
        let (wi_m, wo_m) = (wi.dot(m), wo.dot(m));
        // The micro- and macro-surface must agree on the side of each direction (for the value, Smith's G
        // enforces the same).
        if wi_m * cos_i <= 0.0 || wo_m * cos_o <= 0.0 {
            return NONE;
        }

        let distr = self.microfacet();
        let d = distr.d(m);
        let f = fresnel_dielectric(wi_m, self.eta).r;
        let g = distr.g(wi, wo, m);

        let sample_distr = self.sampling_microfacet(distr, cos_i);
        let pdf_m = sample_distr.pdf(mulsign(wi, cos_i), m);

        if reflect {
            let value = self.specular_reflectance * (f * d * g / (4.0 * cos_i.abs()));
            (value, pdf_m * f / (4.0 * wo_m).abs())
        } else {
            let denom = wi_m + eta * wo_m;
            let denom2 = denom * denom;
            let t = inv_eta * inv_eta * (1.0 - f) * d * g * eta * eta * wi_m * wo_m / (cos_i * denom2);
            let value = self.specular_transmittance * t.abs();
            let dwh_dwo = eta * eta * wo_m / denom2;
            (value, pdf_m * (1.0 - f) * dwh_dwo.abs())
        }
    }

    /// A microfacet normal for `wi` (mirrored to the upper side), then reflection about it with probability
    /// `F`, else refraction through it.
    pub fn sample(&self, wi: Vec3, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        let cos_i = wi.z;
        if cos_i == 0.0 {
            return None;
        }
        let distr = self.microfacet();
        let sample_distr = self.sampling_microfacet(distr, cos_i);
        let (m, pdf_m) = sample_distr.sample(mulsign(wi, cos_i), u2);
        if pdf_m <= 0.0 {
            return None;
        }
        let wi_m = wi.dot(m);
        let fr = fresnel_dielectric(wi_m, self.eta);
        let f = fr.r;

        let (wo, choice, eta, lobe, factor, dwh_dwo) = if u1 <= f && f > 0.0 {
            let wo = reflect_about(wi, m);
            (wo, f, 1.0, Lobes::GLOSSY_REFLECTION, self.specular_reflectance, 1.0 / (4.0 * wo.dot(m)))
        } else {
            if f >= 1.0 {
                return None;
            }
            let wo = refract_about(wi, m, fr.cos_theta_t, fr.eta_ti);
            let wo_m = wo.dot(m);
            let denom = wi_m + fr.eta_it * wo_m;
            let factor = self.specular_transmittance * (fr.eta_ti * fr.eta_ti);
            let dwh_dwo = fr.eta_it * fr.eta_it * wo_m / (denom * denom);
            (wo, 1.0 - f, fr.eta_it, Lobes::GLOSSY_TRANSMISSION, factor, dwh_dwo)
        };

        let g = if self.sample_visible {
            distr.smith_g1(wo, m)
        } else {
            // `D / D_s` accounts for the widened sampling distribution; Mitsuba 3 omits it (see the module
            // documentation).
            distr.g(wi, wo, m) * wi_m / (cos_i * m.z) * (distr.d(m) / sample_distr.d(m))
        };
        let pdf = pdf_m * choice * dwh_dwo.abs();
        // A zero shadowing term also means `wo` fell on the side the other lobe covers.
        if g <= 0.0 || !(pdf.is_finite() && g.is_finite()) || pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample { wo, pdf, eta, lobe, weight: factor * g })
    }
}
