//! `principled`: Disney's principled BSDF (B. Burley, "Physically Based Shading at Disney", SIGGRAPH 2012
//! course; "Extending the Disney BRDF to a BSDF with Integrated Subsurface Scattering", SIGGRAPH 2015 course) in
//! Mitsuba 3's formulation (`src/bsdfs/principled.cpp`, `principledhelpers.h`), lobe by lobe and with its
//! sampling weights, so that renders match Mitsuba's.
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `base_color` | spectrum or texture | 0.5 | colour of the diffuse, metallic and transmitted light |
//! | `roughness` | float or texture | 0.5 | GGX roughness `α = max(0.001, roughness²)` of the specular lobes |
//! | `anisotropic` | float or texture | 0 | `α_u = α / aspect`, `α_v = α · aspect`, `aspect = √(1 − 0.9 · anisotropic)` |
//! | `metallic` | float or texture | 0 | blend towards a Schlick-Fresnel metal tinted by `base_color` |
//! | `spec_trans` | float or texture | 0 | weight of rough dielectric transmission |
//! | `eta` or `specular` | float | `specular` 0.5 | index of refraction, or `specular` with `η = 2 / (1 − √(0.08 · specular)) − 1` (not both) |
//! | `spec_tint` | float or texture | 0 | tint of the dielectric specular towards `base_color` |
//! | `sheen`, `sheen_tint` | float or texture | 0 | retro-reflective sheen, and its tint |
//! | `flatness` | float or texture | 0 | blend of the diffuse lobe towards Hanrahan–Krueger's flat look |
//! | `clearcoat`, `clearcoat_gloss` | float or texture | 0 | a GTR1 coat (`α` from 0.1 to 0.001 with the gloss) |
//! | `main_specular_sampling_rate`, `clearcoat_sampling_rate`, `diffuse_reflectance_sampling_rate` | float | 1 | the lobes' relative sampling weights |
//!
//! With `w_brdf = (1 − metallic)(1 − spec_trans)` and `w_bsdf = (1 − metallic) spec_trans`, the value (times
//! `|cos θo|`) is the sum of: specular reflection `F D G / (4 |cos θi|)` with Mitsuba's blended Fresnel
//! (dielectric, Schlick metal, tinted Schlick; on the back side `w_bsdf` times the dielectric one); rough
//! transmission `√base · w_bsdf · |(1 − F) D G η² (wi·h)(wo·h) / (cos θi (wi·h + η wo·h)²)| / η²`; the clear
//! coat `clearcoat/4 · F_schlick(0.04) D_GTR1 G_GGX(0.25) |cos θo|`; the diffuse lobe `w_brdf base/π |cos θo|`
//! times Burley's `(1 − F_i/2)(1 − F_o/2)` plus retro-reflection (flattened by `flatness`), and the sheen
//! inside it. Sampling chooses a lobe with probabilities proportional to the rates and weights (the specular
//! ones split by the dielectric Fresnel of the sampled microfacet), draws GGX visible normals for the specular
//! lobes, GTR1 normals for the coat and a cosine-weighted direction for the diffuse lobe, and takes the weight
//! as `eval / pdf` of the combined density. Radiance transport only, as the other BSDFs here.
//!
//! A property of Mitsuba's procedure, kept so that renders match: the lobe is chosen with the dielectric
//! Fresnel term of the microfacet drawn for the specular lobes, also when the diffuse lobe or the coat is then
//! drawn, while `pdf` takes the term at the half vector of `wi` and `wo`. Where the choice depends on that
//! term (a transmission weight beside a diffuse or coat lobe) the density of the samples is therefore not
//! exactly `pdf`, and the estimates are Mitsuba's rather than unbiased ones; without transmission, or with
//! transmission alone, the two agree (`tests/principled.rs` checks those by χ²).

use super::fresnel::{fresnel_dielectric, reflect_about, refract_about};
use super::microfacet::{Microfacet, MicrofacetType};
use super::{BsdfSample, Lobes, square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use crate::geometry::Vec3;
use glam::Vec2;
use std::f32::consts::{FRAC_1_PI, PI};

/// The principled BSDF at one surface point, its textures evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Principled {
    /// Base colour.
    pub base_color: Vec3,
    /// Roughness (before squaring).
    pub roughness: f32,
    /// Anisotropy.
    pub anisotropic: f32,
    /// Weight of transmission.
    pub spec_trans: f32,
    /// Whether the material has a transmission parameter at all (Mitsuba's `has_spec_trans`: its sampling
    /// inside the surface splits by the Fresnel term then, whatever the weight at the point).
    pub has_spec_trans: bool,
    /// Sheen.
    pub sheen: f32,
    /// Tint of the sheen.
    pub sheen_tint: f32,
    /// Flatness of the diffuse lobe.
    pub flatness: f32,
    /// Tint of the dielectric specular.
    pub spec_tint: f32,
    /// Metallic blend.
    pub metallic: f32,
    /// Clear coat weight.
    pub clearcoat: f32,
    /// Clear coat gloss.
    pub clearcoat_gloss: f32,
    /// Relative index of refraction (not 1).
    pub eta: f32,
    /// Sampling rate of the specular lobes.
    pub specular_rate: f32,
    /// Sampling rate of the clear coat.
    pub clearcoat_rate: f32,
    /// Sampling rate of the diffuse lobe.
    pub diffuse_rate: f32,
}

/// `a + (b − a) t`.
#[inline]
pub(super) fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

/// `(1 − cos)⁵`, the cosine clamped to [0, 1].
#[inline]
pub(super) fn schlick_weight(cos: f32) -> f32 {
    let m = (1.0 - cos).clamp(0.0, 1.0);
    (m * m) * (m * m) * m
}

/// Mitsuba's `calc_schlick`: Schlick's Fresnel `R0 + (1 − R0)(1 − cos)⁵`, with the cosine of the transmitted
/// direction when light passes into the optically thinner side.
#[inline]
pub(super) fn schlick(r0: Vec3, cos_theta_i: f32, eta: f32) -> Vec3 {
    let outside = cos_theta_i >= 0.0;
    let (eta_it, eta_ti) = if outside { (eta, 1.0 / eta) } else { (1.0 / eta, eta) };
    let cos_t_sqr = 1.0 - (1.0 - cos_theta_i * cos_theta_i) * (eta_ti * eta_ti);
    let w = if eta_it > 1.0 { schlick_weight(cos_theta_i.abs()) } else { schlick_weight(cos_t_sqr.max(0.0).sqrt()) };
    Vec3::splat(w) + (Vec3::ONE - Vec3::splat(w)) * r0
}

/// `((η − 1)/(η + 1))²`, the reflectance at normal incidence.
#[inline]
pub(super) fn schlick_r0(eta: f32) -> f32 {
    let r = (eta - 1.0) / (eta + 1.0);
    r * r
}

/// Mitsuba's `mac_mic_compatibility`: `wi` and `wo` on the sides of the microfacet normal `m` (oriented with
/// the incident side) that reflection (or refraction) needs.
#[inline]
pub(super) fn compatible(m: Vec3, wi: Vec3, wo: Vec3, cos_theta_i: f32, reflection: bool) -> bool {
    let m = if cos_theta_i.is_sign_negative() { -m } else { m };
    wi.dot(m) > 0.0 && if reflection { wo.dot(m) > 0.0 } else { wo.dot(-m) > 0.0 }
}

/// `v` with the sign of `s` (Mitsuba's `mulsign`).
#[inline]
pub(super) fn mulsign(v: Vec3, s: f32) -> Vec3 {
    if s.is_sign_negative() { -v } else { v }
}

/// Luminance with Mitsuba's coefficients.
#[inline]
pub(super) fn luminance(c: Vec3) -> f32 {
    crate::texture::luminance(c)
}

/// Mitsuba's `calc_dist_params`: the GGX lobe (visible-normal sampling) of `α = max(0.001, roughness²)`,
/// stretched along x and squeezed along y by the aspect `√(1 − 0.9 · anisotropic)`.
pub(super) fn disney_ggx(roughness: f32, anisotropic: f32) -> Microfacet {
    let r2 = roughness * roughness;
    let aspect = (1.0 - 0.9 * anisotropic).sqrt();
    Microfacet::new(MicrofacetType::Ggx, (r2 / aspect).max(0.001), (r2 * aspect).max(0.001), true)
}

/// The hue of `base`, the colour the tints blend towards: `base` at luminance 1 (white for black).
#[inline]
pub(super) fn hue(base: Vec3) -> Vec3 {
    let lum = luminance(base);
    if lum > 0.0 { base / lum } else { Vec3::ONE }
}

/// The sheen's colour: white, tinted towards the hue of `base` by `tint`.
#[inline]
pub(super) fn sheen_color(base: Vec3, tint: f32) -> Vec3 {
    if tint == 0.0 { Vec3::ONE } else { Vec3::ONE + (hue(base) - Vec3::ONE) * tint }
}

/// Burley's diffuse factor for the cosines `co`, `ci` of `wo` and `wi` (absolute) and `cos_d = h · wo`: the
/// Fresnel-shaped `(1 − F_i/2)(1 − F_o/2)` plus retro-reflection, blended by `flatness` towards Hanrahan and
/// Krueger's subsurface approximation (with Burley's `Fss90`). Its value times `base/π |cos θo|` is the lobe.
#[inline]
pub(super) fn burley_diffuse(roughness: f32, flatness: f32, co: f32, ci: f32, cos_d: f32) -> f32 {
    let (fo, fi) = (schlick_weight(co), schlick_weight(ci));
    let f_diff = (1.0 - 0.5 * fi) * (1.0 - 0.5 * fo);
    let rr = 2.0 * roughness * cos_d * cos_d;
    let lobe = f_diff + rr * (fo + fi + fo * fi * (rr - 1.0));
    if flatness == 0.0 {
        return lobe;
    }
    let fss90 = rr / 2.0;
    let fss = lerp(1.0, fss90, fo) * lerp(1.0, fss90, fi);
    let f_ss = 1.25 * (fss * (1.0 / (co + ci) - 0.5) + 0.5);
    lerp(lobe, f_ss, flatness)
}

/// Burley's GTR1 distribution ("generalised Trowbridge–Reitz", γ = 1) of the clear coat, as Mitsuba's
/// `GTR1Isotropic`.
#[derive(Clone, Copy, Debug)]
struct Gtr1 {
    alpha: f32,
}

impl Gtr1 {
    fn eval(&self, m: Vec3) -> f32 {
        let (c2, a2) = (m.z * m.z, self.alpha * self.alpha);
        let r = (a2 - 1.0) / (PI * a2.ln() * (1.0 + (a2 - 1.0) * c2));
        if r * m.z > 1e-20 { r } else { 0.0 }
    }

    fn pdf(&self, m: Vec3) -> f32 {
        if m.z < 0.0 { 0.0 } else { m.z * self.eval(m) }
    }

    fn sample(&self, u: Vec2) -> Vec3 {
        let (sin_phi, cos_phi) = (2.0 * PI * u.x).sin_cos();
        let a2 = self.alpha * self.alpha;
        let c2 = (1.0 - a2.powf(1.0 - u.y)) / (1.0 - a2);
        let (sin_t, cos_t) = ((1.0 - c2).max(0.0).sqrt(), c2.max(0.0).sqrt());
        Vec3::new(cos_phi * sin_t, sin_phi * sin_t, cos_t)
    }
}

/// Smith's GGX masking of one direction with roughness `alpha`, as Mitsuba's `smith_ggx1` (the clear coat's).
#[inline]
fn smith_ggx1(v: Vec3, m: Vec3, alpha: f32) -> f32 {
    if v.dot(m) * v.z <= 0.0 {
        return 0.0;
    }
    if v.z == 1.0 {
        return 1.0;
    }
    let c2 = v.z * v.z;
    let tan2 = (1.0 - c2) / c2;
    2.0 / (1.0 + (1.0 + alpha * alpha * tan2).sqrt())
}

/// The lobe probabilities `(specular reflection, transmission, clear coat, diffuse)`, normalised, for the
/// dielectric Fresnel reflectance `f` of the microfacet.
struct Choice {
    spec_reflect: f32,
    spec_trans: f32,
    clearcoat: f32,
    diffuse: f32,
}

impl Principled {
    /// The lobes it has.
    pub fn lobes(&self) -> Lobes {
        let l = Lobes::DIFFUSE_REFLECTION | Lobes::GLOSSY_REFLECTION;
        if self.has_spec_trans { l | Lobes::GLOSSY_TRANSMISSION } else { l }
    }

    fn weights(&self) -> (f32, f32) {
        let brdf = (1.0 - self.metallic) * (1.0 - self.spec_trans);
        let bsdf = if self.has_spec_trans { (1.0 - self.metallic) * self.spec_trans } else { 0.0 };
        (brdf, bsdf)
    }

    fn specular(&self) -> Microfacet {
        disney_ggx(self.roughness, self.anisotropic)
    }

    fn coat(&self) -> Gtr1 {
        Gtr1 { alpha: lerp(0.1, 0.001, self.clearcoat_gloss) }
    }

    fn choice(&self, f: f32, front: bool) -> Choice {
        let (brdf, bsdf) = self.weights();
        let spec_reflect = if front { self.specular_rate * (1.0 - bsdf * (1.0 - f)) } else { f };
        let spec_trans = match (self.has_spec_trans, front) {
            (false, _) => 0.0,
            (true, true) => self.specular_rate * bsdf * (1.0 - f),
            (true, false) => 1.0 - f,
        };
        let clearcoat = if front { 0.25 * self.clearcoat * self.clearcoat_rate } else { 0.0 };
        let diffuse = if front { brdf * self.diffuse_rate } else { 0.0 };
        let rcp = 1.0 / (spec_reflect + spec_trans + clearcoat + diffuse);
        Choice {
            spec_reflect: spec_reflect * rcp,
            spec_trans: spec_trans * rcp,
            clearcoat: clearcoat * rcp,
            diffuse: diffuse * rcp,
        }
    }

    /// The generalised half vector of `wi` and `wo` (upper hemisphere) and the relative index along the path.
    fn half_vector(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32, bool) {
        let eta_path = if wi.z > 0.0 { self.eta } else { 1.0 / self.eta };
        let reflect = wi.z * wo.z > 0.0;
        let h = (wi + wo * if reflect { 1.0 } else { eta_path }).normalize();
        (mulsign(h, h.z), eta_path, reflect)
    }

    /// Mitsuba's `principled_fresnel`: the dielectric Fresnel `f` blended with Schlick's metal and tint on the
    /// front side; on the back, `w_bsdf` times the dielectric one.
    fn fresnel(&self, f: f32, cos_theta_i: f32, front: bool, bsdf: f32) -> Vec3 {
        if !front {
            return Vec3::splat(bsdf * f);
        }
        let eta_it = if cos_theta_i >= 0.0 { self.eta } else { 1.0 / self.eta };
        let mut schlick_part = Vec3::ZERO;
        if self.metallic != 0.0 {
            schlick_part += self.metallic * schlick(self.base_color, cos_theta_i, self.eta);
        }
        if self.spec_tint != 0.0 {
            let f0 = hue(self.base_color) * schlick_r0(eta_it);
            schlick_part += (1.0 - self.metallic) * self.spec_tint * schlick(f0, cos_theta_i, self.eta);
        }
        Vec3::splat((1.0 - self.metallic) * (1.0 - self.spec_tint) * f) + schlick_part
    }

    /// BSDF value times `|cos θo|`.
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        let (ci, co) = (wi.z, wo.z);
        if ci == 0.0 {
            return Vec3::ZERO;
        }
        let (brdf, bsdf) = self.weights();
        let (reflect, refract, front) = (ci * co > 0.0, ci * co < 0.0, ci > 0.0);
        let (h, eta_path, _) = self.half_vector(wi, wo);
        let f = fresnel_dielectric(wi.dot(h), self.eta).r;
        let dist = self.specular();
        let (d, g) = (dist.d(h), dist.g(wi, wo, h));
        let mut value = Vec3::ZERO;
        let reflection_ok = compatible(h, wi, wo, ci, true);
        if reflect && reflection_ok && f > 0.0 {
            value += self.fresnel(f, wi.dot(h), front, bsdf) * (d * g / (4.0 * ci.abs()));
        }
        if bsdf > 0.0 && refract && compatible(h, wi, wo, ci, false) && f < 1.0 {
            let scale = 1.0 / (eta_path * eta_path);
            let (ih, oh) = (wi.dot(h), wo.dot(h));
            let denom = ih + eta_path * oh;
            let t = (scale * (1.0 - f) * d * g * eta_path * eta_path * ih * oh / (ci * denom * denom)).abs();
            value +=
                Vec3::new(self.base_color.x.sqrt(), self.base_color.y.sqrt(), self.base_color.z.sqrt()) * (bsdf * t);
        }
        if self.clearcoat > 0.0 && reflect && reflection_ok && front {
            let fcc = schlick(Vec3::splat(0.04), wi.dot(h), self.eta).x;
            let gcc = smith_ggx1(wi, h, 0.25) * smith_ggx1(wo, h, 0.25);
            value += Vec3::splat(self.clearcoat * 0.25 * fcc * self.coat().eval(h) * gcc * co.abs());
        }
        if brdf > 0.0 && reflect && front {
            let cos_d = h.dot(wo);
            let lobe = burley_diffuse(self.roughness, self.flatness, co.abs(), ci.abs(), cos_d);
            value += self.base_color * (brdf * co.abs() * FRAC_1_PI * lobe);
            if self.sheen > 0.0 && 1.0 - self.metallic > 0.0 {
                let fd = schlick_weight(cos_d.abs());
                value += sheen_color(self.base_color, self.sheen_tint)
                    * (self.sheen * (1.0 - self.metallic) * fd * co.abs());
            }
        }
        value
    }

    /// Solid-angle density of [`Principled::sample`].
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        let ci = wi.z;
        if ci == 0.0 {
            return 0.0;
        }
        let (h, eta_path, reflect) = self.half_vector(wi, wo);
        let refract = ci * wo.z < 0.0;
        let f = fresnel_dielectric(wi.dot(h), self.eta).r;
        let p = self.choice(f, ci > 0.0);
        let oh = wo.dot(h);
        let jacobian = if reflect || !self.has_spec_trans {
            (1.0 / (4.0 * oh)).abs()
        } else {
            let denom = wi.dot(h) + eta_path * oh;
            (eta_path * eta_path * oh / (denom * denom)).abs()
        };
        let dist = self.specular();
        let upper = mulsign(wi, ci);
        let mut pdf = 0.0;
        let reflection_ok = reflect && compatible(h, wi, wo, ci, true);
        if reflection_ok {
            pdf += p.spec_reflect * dist.pdf(upper, h) * jacobian;
        }
        if reflect {
            pdf += p.diffuse * square_to_cosine_hemisphere_pdf(wo);
        }
        if self.has_spec_trans && refract && compatible(h, wi, wo, ci, false) {
            pdf += p.spec_trans * dist.pdf(upper, h) * jacobian;
        }
        if reflection_ok && p.clearcoat > 0.0 {
            pdf += p.clearcoat * self.coat().pdf(h) * jacobian;
        }
        pdf
    }

    /// [`Principled::eval`] and [`Principled::pdf`].
    pub fn eval_pdf(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        (self.eval(wi, wo), self.pdf(wi, wo))
    }

    /// Draws `wo`: a lobe by `u1`, a direction by `u2`.
    pub fn sample(&self, wi: Vec3, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        let ci = wi.z;
        if ci == 0.0 {
            return None;
        }
        let (_, bsdf) = self.weights();
        let front = ci > 0.0;
        if !(front || bsdf > 0.0) {
            return None;
        }
        let (m, _) = self.specular().sample(mulsign(wi, ci), u2);
        let fr = fresnel_dielectric(wi.dot(m), self.eta);
        let p = self.choice(fr.r, front);
        let (wo, lobe, eta) = if u1 < p.diffuse {
            (square_to_cosine_hemisphere(u2), Lobes::DIFFUSE_REFLECTION, 1.0)
        } else if u1 < p.diffuse + p.clearcoat {
            let mc = self.coat().sample(u2);
            let wo = reflect_about(wi, mc);
            if !compatible(mc, wi, wo, ci, true) {
                return None;
            }
            (wo, Lobes::GLOSSY_REFLECTION, 1.0)
        } else if self.has_spec_trans && u1 < p.diffuse + p.clearcoat + p.spec_trans {
            let wo = refract_about(wi, m, fr.cos_theta_t, fr.eta_ti);
            if !(compatible(m, wi, wo, ci, false) && ci * wo.z < 0.0) {
                return None;
            }
            (wo, Lobes::GLOSSY_TRANSMISSION, fr.eta_it)
        } else {
            let wo = reflect_about(wi, m);
            if !compatible(m, wi, wo, ci, true) {
                return None;
            }
            (wo, Lobes::GLOSSY_REFLECTION, 1.0)
        };
        if lobe != Lobes::GLOSSY_TRANSMISSION && ci * wo.z <= 0.0 {
            return None;
        }
        let pdf = self.pdf(wi, wo);
        if pdf.is_nan() || pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample { wo, pdf, eta, lobe, weight: self.eval(wi, wo) / pdf })
    }
}
