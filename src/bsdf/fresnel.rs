//! Fresnel equations and the mirror/refraction directions in the local shading frame, in Mitsuba 3's
//! conventions (`include/mitsuba/render/fresnel.h`).
//!
//! `eta` is always the relative index `int_ior / ext_ior`: the medium below the surface (`z < 0`) over the one
//! above. A cosine of incidence below zero means light arrives from inside, and the functions flip the
//! relative index for it.
//!
//! References: M. Born and E. Wolf, *Principles of Optics* (the dielectric amplitudes); K. D. Möller,
//! *Optics* (1988) for the conductor reflectance in terms of a complex index `η + iκ`; the diffuse Fresnel
//! reflectance fits of Egan and Hilgeman (1973) and d'Eon and Irving (2011).

use crate::geometry::Vec3;

/// The result of [`fresnel_dielectric`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DielectricFresnel {
    /// Unpolarised reflectance `F` in `[0, 1]` (1 under total internal reflection).
    pub r: f32,
    /// Signed cosine of the transmitted direction: opposite in sign to the incidence cosine, 0 under total
    /// internal reflection.
    pub cos_theta_t: f32,
    /// Relative index in the direction of travel (`eta` from outside, `1/eta` from inside).
    pub eta_it: f32,
    /// Its reciprocal, which is also the factor on the tangential part of the refracted direction.
    pub eta_ti: f32,
}

/// Unpolarised Fresnel reflectance of a smooth dielectric interface of relative index `eta > 0`, for light
/// arriving with incidence cosine `cos_theta_i` (negative from inside). As Mitsuba's `fresnel()`: `F = 0`
/// when `eta == 1`, `F = 1` at exactly grazing incidence and past the critical angle.
#[inline]
pub fn fresnel_dielectric(cos_theta_i: f32, eta: f32) -> DielectricFresnel {
    let outside = cos_theta_i >= 0.0;
    let rcp_eta = 1.0 / eta;
    let (eta_it, eta_ti) = if outside { (eta, rcp_eta) } else { (rcp_eta, eta) };

    // Snell's law for the squared cosine of the transmitted direction; negative means total reflection.
    let cos_t_sqr = 1.0 - (1.0 - cos_theta_i * cos_theta_i) * (eta_ti * eta_ti);
    let cos_i = cos_theta_i.abs();
    let cos_t = cos_t_sqr.max(0.0).sqrt();

    let r = if eta == 1.0 {
        0.0
    } else if cos_i == 0.0 {
        1.0
    } else {
        let a_s = (cos_i - eta_it * cos_t) / (cos_i + eta_it * cos_t);
        let a_p = (cos_t - eta_it * cos_i) / (cos_t + eta_it * cos_i);
        let r = 0.5 * (a_s * a_s + a_p * a_p);
        // Only a degenerate `eta` (zero or infinite) reaches here with a non-number.
        if r.is_finite() { r.min(1.0) } else { 1.0 }
    };
    let cos_theta_t = if cos_theta_i.is_sign_negative() { cos_t } else { -cos_t };
    DielectricFresnel { r, cos_theta_t, eta_it, eta_ti }
}

/// Unpolarised Fresnel reflectance of a conductor of complex relative index `eta + i·k`, one colour channel,
/// for light arriving from outside (`cos_theta_i >= 0`), as Mitsuba's `fresnel_conductor` (after Möller).
/// With `eta = 0, k = 1` it is exactly 1 (Mitsuba's `material = "none"`).
#[inline]
pub fn fresnel_conductor_1(cos_theta_i: f32, eta: f32, k: f32) -> f32 {
    let c2 = cos_theta_i * cos_theta_i;
    let s2 = 1.0 - c2;
    let s4 = s2 * s2;

    let temp_1 = eta * eta - k * k - s2;
    let a2_pb2 = (temp_1 * temp_1 + 4.0 * k * k * eta * eta).max(0.0).sqrt();
    let a = (0.5 * (a2_pb2 + temp_1)).max(0.0).sqrt();

    let term_1 = a2_pb2 + c2;
    let term_2 = 2.0 * cos_theta_i * a;
    let r_s = (term_1 - term_2) / (term_1 + term_2);

    let term_3 = a2_pb2 * c2 + s4;
    let term_4 = term_2 * s2;
    let r_p = r_s * (term_3 - term_4) / (term_3 + term_4);

    let f = 0.5 * (r_s + r_p);
    // 0/0 only for a vanishing index at grazing incidence, where every conductor reflects fully.
    if f.is_finite() { f } else { 1.0 }
}

/// [`fresnel_conductor_1`] for the three colour channels.
#[inline]
pub fn fresnel_conductor(cos_theta_i: f32, eta: Vec3, k: Vec3) -> Vec3 {
    Vec3::new(
        fresnel_conductor_1(cos_theta_i, eta.x, k.x),
        fresnel_conductor_1(cos_theta_i, eta.y, k.y),
        fresnel_conductor_1(cos_theta_i, eta.z, k.z),
    )
}

/// Mitsuba's fit of the diffuse Fresnel reflectance `Fdr(eta)`: the fraction of uniformly diffuse light
/// that a smooth interface of relative index `eta` reflects (Egan and Hilgeman 1973 below 1, d'Eon and
/// Irving 2011 above).
#[inline]
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    let inv = 1.0 / eta;
    if eta < 1.0 {
        0.0636 * inv + (eta * (eta * -1.4399 + 0.7099) + 0.6681)
    } else {
        0.919317 + inv * (-3.4793 + inv * (6.75335 + inv * (-7.80989 + inv * (4.98554 + inv * -1.36881))))
    }
}

/// Mirror direction of `wi` about the shading normal `z`.
#[inline]
pub fn reflect(wi: Vec3) -> Vec3 {
    Vec3::new(-wi.x, -wi.y, wi.z)
}

/// Mirror direction of `wi` about the unit normal `m`.
#[inline]
pub fn reflect_about(wi: Vec3, m: Vec3) -> Vec3 {
    m * (2.0 * wi.dot(m)) - wi
}

/// Refracted direction of `wi` through the shading normal, from [`fresnel_dielectric`]'s `cos_theta_t` and
/// `eta_ti`.
#[inline]
pub fn refract(wi: Vec3, cos_theta_t: f32, eta_ti: f32) -> Vec3 {
    Vec3::new(-eta_ti * wi.x, -eta_ti * wi.y, cos_theta_t)
}

/// Refracted direction of `wi` through the unit microfacet normal `m`, from [`fresnel_dielectric`] evaluated
/// at `wi · m`.
#[inline]
pub fn refract_about(wi: Vec3, m: Vec3, cos_theta_t: f32, eta_ti: f32) -> Vec3 {
    m * (wi.dot(m) * eta_ti + cos_theta_t) - wi * eta_ti
}

/// Mitsuba's named indices of refraction (`include/mitsuba/render/ior.h`: Hecht, *Optics*, at about 589 nm).
pub const DIELECTRIC_IOR: [(&str, f32); 23] = [
    ("vacuum", 1.0),
    ("helium", 1.000036),
    ("hydrogen", 1.000132),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

/// The index of one of Mitsuba's named dielectrics ([`DIELECTRIC_IOR`]), for `int_ior` / `ext_ior` given by
/// name; the name is matched without regard to case.
pub fn dielectric_ior(name: &str) -> Option<f32> {
    DIELECTRIC_IOR.iter().find(|(n, _)| n.eq_ignore_ascii_case(name)).map(|&(_, v)| v)
}

/// Mitsuba's default relative index of the glass plugins (`dielectric`, `thindielectric`,
/// `roughdielectric`): BK7 glass in air.
pub const DEFAULT_GLASS_ETA: f32 = 1.5046 / 1.000277;

/// Mitsuba's default relative index of the plastic plugins (`plastic`, `roughplastic`): polypropylene in
/// air.
pub const DEFAULT_PLASTIC_ETA: f32 = 1.49 / 1.000277;
