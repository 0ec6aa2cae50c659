//! `roughplastic`: a rough dielectric coating over a diffuse base (Mitsuba 3's `roughplastic` plugin; after
//! Weidlich and Wilkie 2007, with Mitsuba's precomputed rough-interface transmittance).
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `int_ior` | float or name | `"polypropylene"` (1.49) | index of refraction of the coating |
//! | `ext_ior` | float or name | `"air"` (1.000277) | index of refraction outside; must differ from `int_ior` |
//! | `distribution` | string | `"beckmann"` | `"beckmann"` or `"ggx"` |
//! | `alpha` | float | 0.1 | isotropic roughness of the coating (not a texture; no anisotropy), clamped to `>= 1e-4` |
//! | `sample_visible` | bool | true | sample visible normals for the coating's lobe |
//! | `diffuse_reflectance` | spectrum or texture | 0.5 | albedo ρ of the base |
//! | `specular_reflectance` | spectrum or texture | 1 | factor on the coating's reflection (not physical) |
//! | `nonlinear` | bool | false | account for the colour shift of repeated internal bounces |
//!
//! Front side only. The value is the coating's microfacet reflection `F D G / (4 cos θi)` (Walter et al.
//! 2007) plus the base seen through it, `ρ' T(cos θi) T(cos θo) cos θo / (π η²)`, where `T(μ)` is the
//! directional transmittance of the rough interface from outside and `ρ' = ρ / (1 − R)` (or
//! `ρ / (1 − ρ R)` when `nonlinear`) with `R` the hemispherical internal reflectance.
//!
//! Both are what Mitsuba precomputes when the material is made, and computed the same way here
//! ([`RoughPlasticParams::new`]): `T` at 64 cosines `μ_j = max(j/63, 1e-6)` with
//! [`Microfacet::dielectric_transmittance`] (a 32² or 128² Gauss–Legendre rule over visible normals),
//! looked up by linear interpolation; `R = 2 · mean_j(R_int(μ_j) μ_j)` over the same 64 cosines with
//! [`Microfacet::dielectric_reflectance`] at `1/η`. The table always uses visible normals, whatever
//! `sample_visible` says.
//!
//! Sampling picks the coating's lobe with probability `(1 − T_i) s / ((1 − T_i) s + T_i (1 − s))` (`s` the
//! specular sampling weight, as in [`super::plastic`]), else a cosine-weighted direction; the density is
//! the mixture of both, and the weight `eval / pdf`.

use super::fresnel::{DEFAULT_PLASTIC_ETA, fresnel_dielectric, reflect_about};
use super::microfacet::{Microfacet, MicrofacetType};
use super::plastic::{internal_scattering, specular_sampling_weight};
use super::{BsdfSample, Lobes, square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use crate::geometry::Vec3;
use glam::Vec2;
use rayon::prelude::*;
use std::f32::consts::FRAC_1_PI;

/// Number of cosines in the external transmittance table (Mitsuba's `MI_ROUGH_TRANSMITTANCE_RES`).
pub const TRANSMITTANCE_RES: usize = 64;

/// What a `roughplastic` material precomputes once (about 10⁶ microfacet samples, a few tens of
/// milliseconds): the coating's parameters, its transmittance table and internal reflectance.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughPlasticParams {
    distribution: MicrofacetType,
    alpha: f32,
    eta: f32,
    inv_eta_2: f32,
    sample_visible: bool,
    nonlinear: bool,
    specular_sampling_weight: f32,
    external_transmittance: [f32; TRANSMITTANCE_RES],
    internal_reflectance: f32,
}

impl Default for RoughPlasticParams {
    /// Mitsuba's defaults: polypropylene in air, Beckmann, `alpha = 0.1`, visible normals, linear.
    fn default() -> Self {
        RoughPlasticParams::new(MicrofacetType::Beckmann, 0.1, DEFAULT_PLASTIC_ETA, true, false)
    }
}

impl RoughPlasticParams {
    /// The coating (relative index `eta`, positive and not 1) and its tables, with the sampling weight of
    /// Mitsuba's default textures (diffuse 0.5, specular 1); see [`RoughPlasticParams::with_texture_means`].
    pub fn new(distribution: MicrofacetType, alpha: f32, eta: f32, sample_visible: bool, nonlinear: bool) -> Self {
        let distr = Microfacet::new(distribution, alpha, alpha, true);
        let step = 1.0 / (TRANSMITTANCE_RES - 1) as f32;
        let inv_eta = 1.0 / eta;
        // (T(μ_j), R_int(μ_j) μ_j) for each cosine, the cosines in parallel (about 10⁶ microfacet samples).
        let mut rows = [(0.0f32, 0.0f32); TRANSMITTANCE_RES];
        rows.par_iter_mut().enumerate().for_each(|(j, row)| {
            let mu = (j as f32 * step).max(1e-6);
            let wi = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
            *row = (distr.dielectric_transmittance(wi, eta), distr.dielectric_reflectance(wi, inv_eta) * mu);
        });
        let external_transmittance = rows.map(|(t, _)| t);
        let reflectance_sum: f64 = rows.iter().map(|&(_, r)| f64::from(r)).sum();
        let internal_reflectance = (reflectance_sum / TRANSMITTANCE_RES as f64 * 2.0) as f32;
        RoughPlasticParams {
            distribution,
            alpha: distr.alpha_u,
            eta,
            inv_eta_2: 1.0 / (eta * eta),
            sample_visible,
            nonlinear,
            specular_sampling_weight: specular_sampling_weight(0.5, 1.0),
            external_transmittance,
            internal_reflectance,
        }
    }

    /// The sampling weight from the means of the material's `diffuse_reflectance` and
    /// `specular_reflectance` textures (over texels and channels; 1 for an absent specular texture).
    pub fn with_texture_means(self, diffuse_mean: f32, specular_mean: f32) -> Self {
        RoughPlasticParams { specular_sampling_weight: specular_sampling_weight(diffuse_mean, specular_mean), ..self }
    }

    /// The microfacet distribution.
    pub fn distribution(&self) -> MicrofacetType {
        self.distribution
    }

    /// The roughness, after Mitsuba's clamp to `>= 1e-4`.
    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// The relative index of refraction.
    pub fn eta(&self) -> f32 {
        self.eta
    }

    /// Whether the coating's lobe samples visible normals.
    pub fn sample_visible(&self) -> bool {
        self.sample_visible
    }

    /// Whether the internal bounces use `ρ / (1 − ρ R)`.
    pub fn nonlinear(&self) -> bool {
        self.nonlinear
    }

    /// The specular sampling weight `s`.
    pub fn specular_sampling_weight(&self) -> f32 {
        self.specular_sampling_weight
    }

    /// The hemispherical internal reflectance `R` of the coating.
    pub fn internal_reflectance(&self) -> f32 {
        self.internal_reflectance
    }

    /// The table of external transmittances at the cosines `max(j/63, 1e-6)`.
    pub fn external_transmittance_table(&self) -> &[f32; TRANSMITTANCE_RES] {
        &self.external_transmittance
    }

    /// The external transmittance at the cosine `mu` in `[0, 1]`, interpolated linearly in the table.
    #[inline]
    pub fn external_transmittance(&self, mu: f32) -> f32 {
        let x = mu.clamp(0.0, 1.0) * (TRANSMITTANCE_RES - 1) as f32;
        let i = (x as usize).min(TRANSMITTANCE_RES - 2);
        let (v0, v1) = (self.external_transmittance[i], self.external_transmittance[i + 1]);
        v0 + (v1 - v0) * (x - i as f32)
    }

    #[inline]
    fn microfacet(&self) -> Microfacet {
        Microfacet::new(self.distribution, self.alpha, self.alpha, self.sample_visible)
    }
}

/// A rough plastic at one surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughPlastic<'a> {
    /// The material's precomputed coating.
    pub params: &'a RoughPlasticParams,
    /// Albedo ρ of the base, per channel.
    pub diffuse_reflectance: Vec3,
    /// Factor on the coating's reflection.
    pub specular_reflectance: Vec3,
}

impl<'a> RoughPlastic<'a> {
    /// The rough plastic with these evaluated textures.
    pub fn new(params: &'a RoughPlasticParams, diffuse_reflectance: Vec3, specular_reflectance: Vec3) -> Self {
        RoughPlastic { params, diffuse_reflectance, specular_reflectance }
    }

    /// The coating's glossy lobe and the diffuse base.
    pub fn lobes(&self) -> Lobes {
        Lobes::GLOSSY_REFLECTION | Lobes::DIFFUSE_REFLECTION
    }

    /// Probability of sampling the coating's lobe for the transmittance `t_i` into the coating.
    #[inline]
    fn prob_specular(&self, t_i: f32) -> f32 {
        let s = self.params.specular_sampling_weight;
        let ps = (1.0 - t_i) * s;
        let pd = t_i * (1.0 - s);
        let p = ps / (ps + pd);
        if p.is_finite() { p } else { 0.5 }
    }

    /// BSDF times `cos θo`.
    #[inline]
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.eval_pdf(wi, wo).0
    }

    /// Density of [`RoughPlastic::sample`]: the mixture of the coating's lobe and the cosine density.
    #[inline]
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        self.eval_pdf(wi, wo).1
    }

    /// Both at once.
    pub fn eval_pdf(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        let (cos_i, cos_o) = (wi.z, wo.z);
        if cos_i <= 0.0 || cos_o <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let p = self.params;
        let distr = p.microfacet();
        let h = (wo + wi).normalize_or_zero();
        let d = distr.d(h);
        let g1_wi = distr.smith_g1(wi, h);
        let f = fresnel_dielectric(wi.dot(h), p.eta).r;
        let g = g1_wi * distr.smith_g1(wo, h);
        let specular = self.specular_reflectance * (f * d * g / (4.0 * cos_i));

        let t_i = p.external_transmittance(cos_i);
        let t_o = p.external_transmittance(cos_o);
        let diffuse = internal_scattering(self.diffuse_reflectance, p.internal_reflectance, p.nonlinear)
            * (FRAC_1_PI * p.inv_eta_2 * cos_o * t_i * t_o);

        let prob_specular = self.prob_specular(t_i);
        let specular_pdf = if p.sample_visible {
            d * g1_wi / (4.0 * cos_i)
        } else {
            let wo_h = wo.dot(h);
            if wo_h > 0.0 { distr.pdf(wi, h) / (4.0 * wo_h) } else { 0.0 }
        };
        let pdf = specular_pdf * prob_specular + (1.0 - prob_specular) * square_to_cosine_hemisphere_pdf(wo);
        (specular + diffuse, pdf)
    }

    /// The coating's lobe or the base, then the weight `eval / pdf` of the mixture.
    pub fn sample(&self, wi: Vec3, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let prob_specular = self.prob_specular(self.params.external_transmittance(wi.z));
        let (wo, lobe) = if u1 < prob_specular {
            let (m, _) = self.params.microfacet().sample(wi, u2);
            (reflect_about(wi, m), Lobes::GLOSSY_REFLECTION)
        } else {
            (square_to_cosine_hemisphere(u2), Lobes::DIFFUSE_REFLECTION)
        };
        let (value, pdf) = self.eval_pdf(wi, wo);
        if pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        let weight = value / pdf;
        weight.is_finite().then_some(BsdfSample { wo, pdf, eta: 1.0, lobe, weight })
    }
}
