//! `plastic`: a smooth dielectric coating over a diffuse base (Mitsuba 3's `plastic` plugin; the model of
//! Weidlich and Wilkie, "Arbitrarily Layered Micro-Facet Surfaces", GRAPHITE 2007, with the internal
//! scattering of the base summed as in Mitsuba).
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `int_ior` | float or name | `"polypropylene"` (1.49) | index of refraction of the coating |
//! | `ext_ior` | float or name | `"air"` (1.000277) | index of refraction outside |
//! | `diffuse_reflectance` | spectrum or texture | 0.5 | albedo ρ of the base |
//! | `specular_reflectance` | spectrum or texture | 1 | factor on the coating's reflection (not physical) |
//! | `nonlinear` | bool | false | account for the colour shift of repeated internal bounces |
//!
//! Two lobes, front side only (`wi.z > 0`):
//!
//! - the coating's mirror reflection, weight `F(cos θi) · specular_reflectance`;
//! - the base seen through the coating, `f = ρ' (1 − F(cos θi)) (1 − F(cos θo)) / (π η²)` where
//!   `ρ' = ρ / (1 − Fdr)` (or `ρ / (1 − ρ Fdr)` when `nonlinear`), `Fdr` = [`fresnel_diffuse_reflectance`]`(1/η)`
//!   the fraction of diffuse light the coating reflects back down.
//!
//! Sampling picks the mirror with probability `F s / (F s + (1 − F)(1 − s))` where `s` is the
//! specular sampling weight `mean(specular_reflectance) / (mean(diffuse_reflectance) + mean(specular_reflectance))`
//! (means over the whole texture, as Mitsuba's `Texture::mean`), else a cosine-weighted direction.
//!
//! What depends only on the material (`η`, `Fdr`, `s`) is precomputed once in [`PlasticParams`], which the
//! caller keeps and each [`Plastic`] borrows. Mitsuba yields a non-number when both texture means are zero;
//! here `s` is then 1/2.

use super::fresnel::{DEFAULT_PLASTIC_ETA, fresnel_dielectric, fresnel_diffuse_reflectance, reflect};
use super::{BsdfSample, Lobes, square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use crate::geometry::Vec3;
use glam::Vec2;

/// Mitsuba's specular sampling weight `s / (d + s)` from the means of the specular and diffuse
/// reflectance textures (1/2 when both are zero or the result is not a number).
pub fn specular_sampling_weight(diffuse_mean: f32, specular_mean: f32) -> f32 {
    let w = specular_mean / (diffuse_mean + specular_mean);
    if w.is_finite() { w.clamp(0.0, 1.0) } else { 0.5 }
}

/// The base albedo after the internal bounces under a coating that reflects `fdr` of the diffuse light back
/// down: `ρ / (1 − fdr)` or, `nonlinear`, `ρ / (1 − ρ fdr)` (zero if that is not finite).
#[inline]
pub(super) fn internal_scattering(rho: Vec3, fdr: f32, nonlinear: bool) -> Vec3 {
    let denom = if nonlinear { Vec3::ONE - rho * fdr } else { Vec3::splat(1.0 - fdr) };
    let out = rho / denom;
    if out.is_finite() { out } else { Vec3::ZERO }
}

/// What a `plastic` material precomputes once: the coating's index and its diffuse Fresnel reflectances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlasticParams {
    /// Relative index of refraction of the coating `int_ior / ext_ior`.
    pub eta: f32,
    /// `1 / η²`.
    pub inv_eta_2: f32,
    /// `Fdr(1/η)`: diffuse light reflected back down at the coating from inside.
    pub fdr_int: f32,
    /// `Fdr(η)`: diffuse light reflected at the coating from outside (kept for completeness, as Mitsuba; the
    /// model does not use it).
    pub fdr_ext: f32,
    /// Probability weight of the specular lobe, [`specular_sampling_weight`].
    pub specular_sampling_weight: f32,
    /// Use `ρ / (1 − ρ Fdr)` for the base's internal bounces.
    pub nonlinear: bool,
}

impl Default for PlasticParams {
    /// Mitsuba's defaults: polypropylene in air, linear, textures of mean 0.5 (diffuse) and 1 (specular).
    fn default() -> Self {
        PlasticParams::new(DEFAULT_PLASTIC_ETA, false)
    }
}

impl PlasticParams {
    /// The coating of relative index `eta` (positive), with the sampling weight of Mitsuba's default
    /// textures (diffuse 0.5, specular 1); see [`PlasticParams::with_texture_means`].
    pub fn new(eta: f32, nonlinear: bool) -> Self {
        PlasticParams {
            eta,
            inv_eta_2: 1.0 / (eta * eta),
            fdr_int: fresnel_diffuse_reflectance(1.0 / eta),
            fdr_ext: fresnel_diffuse_reflectance(eta),
            specular_sampling_weight: specular_sampling_weight(0.5, 1.0),
            nonlinear,
        }
    }

    /// The sampling weight from the means of the material's `diffuse_reflectance` and
    /// `specular_reflectance` textures (over texels and channels; 1 for an absent specular texture).
    pub fn with_texture_means(self, diffuse_mean: f32, specular_mean: f32) -> Self {
        PlasticParams { specular_sampling_weight: specular_sampling_weight(diffuse_mean, specular_mean), ..self }
    }
}

/// A smooth plastic at one surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plastic<'a> {
    /// The material's precomputed coating.
    pub params: &'a PlasticParams,
    /// Albedo ρ of the base, per channel.
    pub diffuse_reflectance: Vec3,
    /// Factor on the coating's reflection.
    pub specular_reflectance: Vec3,
}

impl<'a> Plastic<'a> {
    /// The plastic with these evaluated textures.
    pub fn new(params: &'a PlasticParams, diffuse_reflectance: Vec3, specular_reflectance: Vec3) -> Self {
        Plastic { params, diffuse_reflectance, specular_reflectance }
    }

    /// The coating's mirror and the diffuse base.
    pub fn lobes(&self) -> Lobes {
        Lobes::DELTA_REFLECTION | Lobes::DIFFUSE_REFLECTION
    }

    /// Probability of sampling the mirror for the coating reflectance `f_i`.
    #[inline]
    fn prob_specular(&self, f_i: f32) -> f32 {
        let s = self.params.specular_sampling_weight;
        let ps = f_i * s;
        let pd = (1.0 - f_i) * (1.0 - s);
        let p = ps / (ps + pd);
        if p.is_finite() { p } else { 0.5 }
    }

    /// The diffuse lobe without its cosine density: `ρ' (1 − F_i)(1 − F_o) / η²`.
    #[inline]
    fn diffuse(&self, f_i: f32, cos_o: f32) -> Vec3 {
        let f_o = fresnel_dielectric(cos_o, self.params.eta).r;
        internal_scattering(self.diffuse_reflectance, self.params.fdr_int, self.params.nonlinear)
            * (self.params.inv_eta_2 * (1.0 - f_i) * (1.0 - f_o))
    }

    /// The diffuse lobe times `cos θo` (the mirror has no density).
    #[inline]
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.eval_pdf(wi, wo).0
    }

    /// The diffuse lobe's cosine density times its probability.
    #[inline]
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        self.eval_pdf(wi, wo).1
    }

    /// Both at once.
    pub fn eval_pdf(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let f_i = fresnel_dielectric(wi.z, self.params.eta).r;
        let hemi = square_to_cosine_hemisphere_pdf(wo);
        (self.diffuse(f_i, wo.z) * hemi, hemi * (1.0 - self.prob_specular(f_i)))
    }

    /// The mirror with its probability, else a cosine-weighted direction.
    pub fn sample(&self, wi: Vec3, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let f_i = fresnel_dielectric(wi.z, self.params.eta).r;
        let prob_specular = self.prob_specular(f_i);
        if u1 < prob_specular {
            return Some(BsdfSample {
                wo: reflect(wi),
                pdf: prob_specular,
                eta: 1.0,
                lobe: Lobes::DELTA_REFLECTION,
                weight: self.specular_reflectance * (f_i / prob_specular),
            });
        }
        let prob_diffuse = 1.0 - prob_specular;
        let wo = square_to_cosine_hemisphere(u2);
        let pdf = prob_diffuse * square_to_cosine_hemisphere_pdf(wo);
        if pdf <= 0.0 {
            return None;
        }
        let weight = self.diffuse(f_i, wo.z) / prob_diffuse;
        Some(BsdfSample { wo, pdf, eta: 1.0, lobe: Lobes::DIFFUSE_REFLECTION, weight })
    }
}
