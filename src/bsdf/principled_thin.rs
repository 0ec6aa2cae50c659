//! `principledthin`: the thin-sheet variant of Disney's principled BSDF (Burley 2015, §3 "thin surfaces") in
//! Mitsuba 3's formulation (`src/bsdfs/principledthin.cpp`), for a surface without interior (a leaf, a sheet of
//! paper): both sides alike, light reflected or passed through without refraction.
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `base_color` | spectrum or texture | 0.5 | colour of the diffuse and transmitted light |
//! | `roughness` | float or texture | 0.5 | GGX roughness `α = max(0.001, roughness²)` of the specular lobes |
//! | `anisotropic` | float or texture | 0 | as `principled`'s |
//! | `spec_trans` | float or texture | 0 | weight of the specular lobes (reflection and transmission through the sheet) |
//! | `diff_trans` | float or texture | 0 | diffuse transmission, 0 to 2 (halved, as in Mitsuba) |
//! | `eta` | float or texture | 1.5 | index of refraction of the sheet |
//! | `spec_tint`, `sheen`, `sheen_tint`, `flatness` | float or texture | 0 | as `principled`'s |
//! | `specular_reflectance_sampling_rate`, `specular_transmittance_sampling_rate`, `diffuse_reflectance_sampling_rate`, `diffuse_transmittance_sampling_rate` | float | 1 | the lobes' relative sampling weights |
//!
//! With `wi` and `wo` mirrored to `wi`'s side being the upper one and `h` the half vector of `wi` and `wo`
//! mirrored above: specular reflection `spec_trans F_thin D G / (4 cos θi)` (the dielectric Fresnel term blended
//! with a tinted Schlick term by `spec_tint`); transmission `spec_trans base (1 − F) D' G' / (4 cos θi)` with
//! the GGX lobe of roughness `(0.65 η − 0.35) roughness` (the direction is the reflected one mirrored through the
//! sheet); Burley's diffuse lobe with retro-reflection, flatness and sheen times `(1 − spec_trans)(1 −
//! diff_trans)`; and diffuse transmission `(1 − spec_trans) diff_trans base/π |cos θo|`. Sampling chooses a lobe
//! with probabilities fixed by the weights and rates (so its density is exactly `pdf`), visible GGX normals for
//! the specular lobes and cosine-weighted directions for the diffuse ones.

use super::fresnel::{fresnel_dielectric, reflect_about};
use super::microfacet::Microfacet;
use super::principled::{
    burley_diffuse, compatible, disney_ggx, hue, mulsign, schlick, schlick_r0, schlick_weight, sheen_color,
};
use super::{BsdfSample, Lobes, square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use crate::geometry::Vec3;
use glam::Vec2;
use std::f32::consts::FRAC_1_PI;

/// The thin principled BSDF at one surface point, its textures evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrincipledThin {
    /// Base colour.
    pub base_color: Vec3,
    /// Roughness (before squaring).
    pub roughness: f32,
    /// Anisotropy.
    pub anisotropic: f32,
    /// Weight of the specular lobes.
    pub spec_trans: f32,
    /// Whether the material has `spec_trans` at all (Mitsuba's `has_spec_trans`: without it there are no
    /// specular lobes).
    pub has_spec_trans: bool,
    /// Diffuse transmission, already halved (0 to 1).
    pub diff_trans: f32,
    /// Whether the material has `diff_trans` at all.
    pub has_diff_trans: bool,
    /// Index of refraction of the sheet.
    pub eta: f32,
    /// Tint of the specular reflection.
    pub spec_tint: f32,
    /// Sheen.
    pub sheen: f32,
    /// Tint of the sheen.
    pub sheen_tint: f32,
    /// Flatness of the diffuse lobe.
    pub flatness: f32,
    /// Sampling rates: specular reflection, specular transmission, diffuse reflection, diffuse transmission.
    pub rates: [f32; 4],
}

impl PrincipledThin {
    /// The lobes it has.
    pub fn lobes(&self) -> Lobes {
        let mut l = Lobes::DIFFUSE_REFLECTION | Lobes::DIFFUSE_TRANSMISSION | Lobes::GLOSSY_REFLECTION;
        if self.has_spec_trans {
            l = l | Lobes::GLOSSY_TRANSMISSION;
        }
        l
    }

    fn distribution(&self, roughness: f32) -> Microfacet {
        disney_ggx(roughness, self.anisotropic)
    }

    /// The specular transmission's lobe, rougher for denser sheets.
    fn transmission_distribution(&self) -> Microfacet {
        self.distribution((0.65 * self.eta - 0.35) * self.roughness)
    }

    /// The lobe probabilities: specular reflection, specular transmission, diffuse reflection, diffuse
    /// transmission, normalised.
    fn probabilities(&self) -> [f32; 4] {
        let (st, dt) = (self.spec_trans, self.diff_trans);
        let spec = if self.has_spec_trans { st } else { 0.0 };
        let p = [
            spec * self.rates[0] / 2.0,
            spec * self.rates[1] / 2.0,
            self.rates[2] * (1.0 - st) * (1.0 - dt),
            if self.has_diff_trans { self.rates[3] * (1.0 - st) * dt } else { 0.0 },
        ];
        let rcp = 1.0 / (p[0] + p[1] + p[2] + p[3]);
        p.map(|x| x * rcp)
    }

    /// `wi` mirrored to the upper side, `wo` with it, and the half vector of `wi` and `wo` mirrored above.
    fn frame(&self, wi: Vec3, wo: Vec3) -> (Vec3, Vec3, Vec3) {
        let (wi, wo) = (mulsign(wi, wi.z), mulsign(wo, wi.z));
        let h = (wi + Vec3::new(wo.x, wo.y, wo.z.abs())).normalize();
        (wi, wo, h)
    }

    /// BSDF value times `|cos θo|`.
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if wi.z == 0.0 {
            return Vec3::ZERO;
        }
        let (wi, wo, h) = self.frame(wi, wo);
        let (ci, co) = (wi.z, wo.z);
        let (reflect, refract) = (co > 0.0, co < 0.0);
        let (st, dt, base) = (self.spec_trans, self.diff_trans, self.base_color);
        let mut value = Vec3::ZERO;
        if self.has_spec_trans && st > 0.0 {
            let f = fresnel_dielectric(wi.dot(h), self.eta).r;
            if reflect && compatible(h, wi, wo, ci, true) {
                let mut f_thin = Vec3::splat(f);
                if self.spec_tint != 0.0 {
                    let s = schlick(hue(base) * schlick_r0(self.eta), wi.dot(h), self.eta);
                    f_thin = Vec3::splat(f) + (s - Vec3::splat(f)) * self.spec_tint;
                }
                let dist = self.distribution(self.roughness);
                value += f_thin * (st * dist.d(h) * dist.g(wi, wo, h) / (4.0 * ci));
            }
            if refract && compatible(h, wi, wo, ci, false) {
                let dist = self.transmission_distribution();
                value += base * (st * (1.0 - f) * dist.d(h) * dist.g(wi, wo, h) / (4.0 * ci));
            }
        }
        if reflect && st < 1.0 && dt < 1.0 {
            let cos_d = h.dot(wo);
            let lobe = burley_diffuse(self.roughness, self.flatness, co, ci, cos_d);
            value += base * ((1.0 - st) * co * FRAC_1_PI * (1.0 - dt) * lobe);
            if self.sheen > 0.0 {
                let fd = schlick_weight(cos_d.abs());
                value += sheen_color(base, self.sheen_tint) * (self.sheen * (1.0 - st) * fd * (1.0 - dt) * co.abs());
            }
        }
        if self.has_diff_trans && refract && st < 1.0 && dt > 0.0 {
            value += base * ((1.0 - st) * dt * FRAC_1_PI * co.abs());
        }
        value
    }

    /// Solid-angle density of [`PrincipledThin::sample`].
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        if wi.z == 0.0 {
            return 0.0;
        }
        let (wi, wo, h) = self.frame(wi, wo);
        let (reflect, refract) = (wo.z > 0.0, wo.z < 0.0);
        let p = self.probabilities();
        let mut pdf = 0.0;
        if self.has_spec_trans {
            let jacobian = (1.0 / (4.0 * Vec3::new(wo.x, wo.y, wo.z.abs()).dot(h))).abs();
            if reflect && compatible(h, wi, wo, wi.z, true) {
                pdf += p[0] * self.distribution(self.roughness).pdf(wi, h) * jacobian;
            }
            if refract && compatible(h, wi, wo, wi.z, false) {
                pdf += p[1] * self.transmission_distribution().pdf(wi, h) * jacobian;
            }
        }
        if reflect {
            pdf += p[2] * square_to_cosine_hemisphere_pdf(wo);
        }
        if self.has_diff_trans && refract {
            pdf += p[3] * square_to_cosine_hemisphere_pdf(-wo);
        }
        pdf
    }

    /// [`PrincipledThin::eval`] and [`PrincipledThin::pdf`].
    pub fn eval_pdf(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        (self.eval(wi, wo), self.pdf(wi, wo))
    }

    /// Draws `wo`: a lobe by `u1`, a direction by `u2`.
    pub fn sample(&self, wi: Vec3, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        let ci = wi.z;
        if ci == 0.0 {
            return None;
        }
        let up = mulsign(wi, ci);
        let p = self.probabilities();
        let (wo, lobe) = if self.has_spec_trans && u1 < p[0] {
            let (m, _) = self.distribution(self.roughness).sample(up, u2);
            let wo = reflect_about(up, m);
            if !(wo.z > 0.0 && compatible(m, up, wo, up.z, true)) {
                return None;
            }
            (wo, Lobes::GLOSSY_REFLECTION)
        } else if self.has_spec_trans && u1 < p[0] + p[1] {
            let (m, _) = self.transmission_distribution().sample(up, u2);
            let r = reflect_about(up, m);
            let wo = Vec3::new(r.x, r.y, -r.z);
            if !(wo.z < 0.0 && compatible(m, up, wo, up.z, false)) {
                return None;
            }
            (wo, Lobes::GLOSSY_TRANSMISSION)
        } else if u1 < p[0] + p[1] + p[2] {
            (square_to_cosine_hemisphere(u2), Lobes::DIFFUSE_REFLECTION)
        } else if self.has_diff_trans {
            (-square_to_cosine_hemisphere(u2), Lobes::DIFFUSE_TRANSMISSION)
        } else {
            return None;
        };
        let wo = mulsign(wo, ci);
        let pdf = self.pdf(wi, wo);
        if pdf.is_nan() || pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample { wo, pdf, eta: 1.0, lobe, weight: self.eval(wi, wo) / pdf })
    }
}
