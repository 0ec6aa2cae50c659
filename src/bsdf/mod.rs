//! Scattering functions (BSDFs) in Mitsuba 3's conventions, evaluated at one surface point.
//!
//! Everything here works in the local shading frame: `z` is the shading normal, `wi` points from the surface
//! towards where the light goes (the viewer, for radiance transport) and `wo` towards where it comes from.
//! As in Mitsuba 3 (`include/mitsuba/render/bsdf.h`), [`Bsdf::eval`] returns the BSDF *times the cosine
//! foreshortening* `|cos θo|`, [`Bsdf::pdf`] the solid-angle density of `wo` that [`Bsdf::sample`] draws from,
//! and a sample's `weight` is `eval / pdf` (for delta lobes, the lobe's value divided by the probability of
//! choosing it). One-sided lobes return zero when `wi.z <= 0`; two-sided surfaces are the caller's business
//! (the material layer mirrors `wi` and `wo` onto the front side).
//!
//! The structs are plain values: textures are evaluated by the material before a `Bsdf` is made, so a `Bsdf`
//! is built on the stack for each hit. Precomputed tables (plastic's diffuse Fresnel integrals, rough
//! plastic's transmittance tables) live in the material and are borrowed.
//!
//! | Mitsuba plugin | struct | made once per material |
//! |---|---|---|
//! | `diffuse` | [`Diffuse`] | — |
//! | `conductor` | [`Conductor`] | `eta`, `k` from [`conductor_ior`] for a named `material` |
//! | `roughconductor` | [`RoughConductor`] | as `conductor` |
//! | `dielectric` | [`Dielectric`] | `eta = int_ior / ext_ior` ([`dielectric_ior`] for names) |
//! | `thindielectric` | [`ThinDielectric`] | as `dielectric` |
//! | `roughdielectric` | [`RoughDielectric`] | as `dielectric` |
//! | `plastic` | [`Plastic`] | [`PlasticParams`] (borrowed) |
//! | `roughplastic` | [`RoughPlastic`] | [`RoughPlasticParams`] (borrowed; its tables take milliseconds) |
//! | `principled` | [`Principled`] | `eta` (from `eta` or `specular`) |
//! | `principledthin` | [`PrincipledThin`] | — |
//!
//! Radiance transport only: refraction scales radiance by `1/η²` as Mitsuba's `TransportMode::Radiance`.
//! Where these differ from Mitsuba 3 the file of the BSDF says so and why.

mod conductor;
mod conductor_ior;
mod dielectric;
mod diffuse;
pub mod fresnel;
pub mod microfacet;
mod plastic;
mod principled;
mod principled_thin;
mod roughconductor;
mod roughdielectric;
mod roughplastic;
mod thindielectric;

pub use conductor::Conductor;
pub use conductor_ior::{conductor_ior, conductor_names};
pub use dielectric::Dielectric;
pub use diffuse::Diffuse;
pub use fresnel::{DEFAULT_GLASS_ETA, DEFAULT_PLASTIC_ETA, dielectric_ior};
pub use microfacet::{Microfacet, MicrofacetType};
pub use plastic::{Plastic, PlasticParams, specular_sampling_weight};
pub use principled::Principled;
pub use principled_thin::PrincipledThin;
pub use roughconductor::RoughConductor;
pub use roughdielectric::RoughDielectric;
pub use roughplastic::{RoughPlastic, RoughPlasticParams, TRANSMITTANCE_RES};
pub use thindielectric::ThinDielectric;

use crate::geometry::Vec3;
use glam::Vec2;

/// The kinds of lobe a BSDF has or a sample was drawn from (Mitsuba's `BSDFFlags`, the lobe types only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Lobes(pub u16);

impl Lobes {
    /// No lobe.
    pub const EMPTY: Lobes = Lobes(0);
    /// Passing straight through (a mask's transparent part): `wo = -wi`, no change of medium.
    pub const NULL: Lobes = Lobes(1);
    /// Ideal diffuse reflection.
    pub const DIFFUSE_REFLECTION: Lobes = Lobes(1 << 1);
    /// Ideal diffuse transmission.
    pub const DIFFUSE_TRANSMISSION: Lobes = Lobes(1 << 2);
    /// Glossy reflection (a 2D set of directions, not diffuse).
    pub const GLOSSY_REFLECTION: Lobes = Lobes(1 << 3);
    /// Glossy transmission.
    pub const GLOSSY_TRANSMISSION: Lobes = Lobes(1 << 4);
    /// Reflection into a discrete set of directions (a mirror).
    pub const DELTA_REFLECTION: Lobes = Lobes(1 << 5);
    /// Transmission into a discrete set of directions (smooth glass).
    pub const DELTA_TRANSMISSION: Lobes = Lobes(1 << 6);
    /// Any diffuse lobe.
    pub const DIFFUSE: Lobes = Lobes(Self::DIFFUSE_REFLECTION.0 | Self::DIFFUSE_TRANSMISSION.0);
    /// Any glossy lobe.
    pub const GLOSSY: Lobes = Lobes(Self::GLOSSY_REFLECTION.0 | Self::GLOSSY_TRANSMISSION.0);
    /// Lobes with a density over directions, which emitter sampling can hit (Mitsuba's `Smooth`).
    pub const SMOOTH: Lobes = Lobes(Self::DIFFUSE.0 | Self::GLOSSY.0);
    /// Lobes without a density (Mitsuba's `Delta`, which includes `Null`).
    pub const DELTA: Lobes = Lobes(Self::NULL.0 | Self::DELTA_REFLECTION.0 | Self::DELTA_TRANSMISSION.0);
    /// Any transmission, including `Null`.
    pub const TRANSMISSION: Lobes =
        Lobes(Self::NULL.0 | Self::DIFFUSE_TRANSMISSION.0 | Self::GLOSSY_TRANSMISSION.0 | Self::DELTA_TRANSMISSION.0);

    /// True when some lobe of `other` is in `self`.
    #[inline]
    pub fn intersects(self, other: Lobes) -> bool {
        self.0 & other.0 != 0
    }

    /// True when every lobe is a delta lobe (and there is at least one).
    #[inline]
    pub fn is_delta_only(self) -> bool {
        self.0 != 0 && self.0 & !Self::DELTA.0 == 0
    }
}

impl std::ops::BitOr for Lobes {
    type Output = Lobes;
    fn bitor(self, o: Lobes) -> Lobes {
        Lobes(self.0 | o.0)
    }
}

/// A direction drawn by [`Bsdf::sample`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// The sampled direction, local frame, unit length.
    pub wo: Vec3,
    /// Its density: solid angle for smooth lobes; for a delta lobe, the probability of having chosen it.
    pub pdf: f32,
    /// Relative index of refraction along the sampled path (1 for reflection; `eta` or `1/eta` for
    /// refraction), for Russian roulette's radiance scaling.
    pub eta: f32,
    /// The lobe the direction came from (one bit).
    pub lobe: Lobes,
    /// `eval(wi, wo) / pdf` (with the cosine), or for a delta lobe its throughput divided by its probability.
    pub weight: Vec3,
}

/// A BSDF at one surface point, its textures already evaluated. The plastics borrow their material's
/// precomputed tables for `'a`.
#[derive(Clone, Copy, Debug)]
pub enum Bsdf<'a> {
    /// Lambertian reflection.
    Diffuse(Diffuse),
    /// A smooth metal.
    Conductor(Conductor),
    /// A rough metal.
    RoughConductor(RoughConductor),
    /// A smooth dielectric interface.
    Dielectric(Dielectric),
    /// A thin dielectric slab.
    ThinDielectric(ThinDielectric),
    /// A rough dielectric interface.
    RoughDielectric(RoughDielectric),
    /// A smooth coating over a diffuse base.
    Plastic(Plastic<'a>),
    /// A rough coating over a diffuse base.
    RoughPlastic(RoughPlastic<'a>),
    /// Disney's principled BSDF.
    Principled(Principled),
    /// Its thin-sheet variant.
    PrincipledThin(PrincipledThin),
}

/// Calls `$call` on whichever BSDF `$self` holds.
macro_rules! dispatch {
    ($self:expr, $b:ident => $call:expr) => {
        match $self {
            Bsdf::Diffuse($b) => $call,
            Bsdf::Conductor($b) => $call,
            Bsdf::RoughConductor($b) => $call,
            Bsdf::Dielectric($b) => $call,
            Bsdf::ThinDielectric($b) => $call,
            Bsdf::RoughDielectric($b) => $call,
            Bsdf::Plastic($b) => $call,
            Bsdf::RoughPlastic($b) => $call,
            Bsdf::Principled($b) => $call,
            Bsdf::PrincipledThin($b) => $call,
        }
    };
}

impl Bsdf<'_> {
    /// The lobes this BSDF has.
    #[inline]
    pub fn lobes(&self) -> Lobes {
        dispatch!(self, b => b.lobes())
    }

    /// The diffuse reflectance seen from `wi` (Mitsuba's `eval_diffuse_reflectance`, the `albedo` output
    /// variable): the base's reflectance for the BSDFs that have one, else π times the value towards the
    /// normal.
    pub fn diffuse_reflectance(&self, wi: Vec3) -> Vec3 {
        match self {
            Bsdf::Diffuse(b) => b.reflectance,
            Bsdf::Plastic(b) => b.diffuse_reflectance,
            Bsdf::RoughPlastic(b) => b.diffuse_reflectance,
            Bsdf::Principled(b) => b.base_color,
            _ => self.eval(wi, Vec3::Z) * std::f32::consts::PI,
        }
    }

    /// BSDF value times `|cos θo|`, for the pair of local directions (zero where the BSDF has no density,
    /// including every delta lobe).
    #[inline]
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        dispatch!(self, b => b.eval(wi, wo))
    }

    /// Solid-angle density with which [`Bsdf::sample`] returns `wo` given `wi` (zero for delta lobes).
    #[inline]
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        dispatch!(self, b => b.pdf(wi, wo))
    }

    /// [`Bsdf::eval`] and [`Bsdf::pdf`] together (they share most of their work).
    #[inline]
    pub fn eval_pdf(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        dispatch!(self, b => b.eval_pdf(wi, wo))
    }

    /// Draws an outgoing direction for `wi` from the uniform numbers `u1` (lobe choice) and `u2`
    /// (direction), or `None` when `wi` is on a side the BSDF does not scatter from (or the sample is lost).
    #[inline]
    pub fn sample(&self, wi: Vec3, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        dispatch!(self, b => b.sample(wi, u1, u2))
    }

    /// The fraction of light that passes straight through (`wo = -wi`) along the `Null` lobe, which only
    /// the thin dielectric has (Mitsuba's `eval_null_transmission`); zero for the others.
    #[inline]
    pub fn eval_null_transmission(&self, wi: Vec3) -> Vec3 {
        match self {
            Bsdf::ThinDielectric(b) => b.eval_null_transmission(wi),
            _ => Vec3::ZERO,
        }
    }
}

/// Cosine-weighted direction on the upper hemisphere from `u` in `[0, 1)²` (Malley's method through the
/// concentric disk map of Shirley and Chiu 1997, as Mitsuba's `square_to_cosine_hemisphere`).
#[inline]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = square_to_uniform_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Density of [`square_to_cosine_hemisphere`]: `cos θ / π` above the horizon, else 0.
#[inline]
pub fn square_to_cosine_hemisphere_pdf(v: Vec3) -> f32 {
    if v.z > 0.0 { v.z * std::f32::consts::FRAC_1_PI } else { 0.0 }
}

/// Shirley and Chiu's (1997) concentric map of the square onto the unit disk.
#[inline]
pub fn square_to_uniform_disk_concentric(u: Vec2) -> Vec2 {
    let (x, y) = (2.0 * u.x - 1.0, 2.0 * u.y - 1.0);
    if x == 0.0 && y == 0.0 {
        return Vec2::ZERO;
    }
    // φ = π/4 · y/x, or π/2 − π/4 · x/y (whose sine and cosine are the cosine and sine of π/4 · x/y): either way
    // one angle within ±π/4, where short polynomials are exact to a few ulps.
    let (r, s, c) = if x.abs() > y.abs() {
        let (s, c) = sin_cos_octant(std::f32::consts::FRAC_PI_4 * (y / x));
        (x, s, c)
    } else {
        let (s, c) = sin_cos_octant(std::f32::consts::FRAC_PI_4 * (x / y));
        (y, c, s)
    };
    Vec2::new(r * c, r * s)
}

/// `(sin a, cos a)` for `|a| ≤ π/4` by their Taylor polynomials to degree 9 and 10 (truncation error below
/// 3e-9 there, so the result is as accurate as `f32::sin_cos` to rounding), without the range reduction and
/// library call of the general functions.
#[inline]
fn sin_cos_octant(a: f32) -> (f32, f32) {
    let a2 = a * a;
    let s = a * (1.0 + a2 * (-1.0 / 6.0 + a2 * (1.0 / 120.0 + a2 * (-1.0 / 5040.0 + a2 * (1.0 / 362_880.0)))));
    let c =
        1.0 + a2 * (-0.5 + a2 * (1.0 / 24.0 + a2 * (-1.0 / 720.0 + a2 * (1.0 / 40_320.0 + a2 * (-1.0 / 3_628_800.0)))));
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn octant_sine_and_cosine_match_the_library_within_a_few_ulps() {
        for i in -1000..=1000 {
            let a = std::f32::consts::FRAC_PI_4 * i as f32 / 1000.0;
            let (s, c) = sin_cos_octant(a);
            let (es, ec) = (f64::from(a).sin(), f64::from(a).cos());
            assert!((f64::from(s) - es).abs() <= 2.0 * f64::from(f32::EPSILON) * es.abs().max(1e-30), "sin {a}");
            assert!((f64::from(c) - ec).abs() <= 2.0 * f64::from(f32::EPSILON), "cos {a}");
        }
    }

    #[test]
    fn the_concentric_map_stays_on_the_unit_disk_and_keeps_its_quadrant() {
        for i in 0..=64 {
            for j in 0..=64 {
                let u = Vec2::new(i as f32 / 64.0, j as f32 / 64.0);
                let d = square_to_uniform_disk_concentric(u);
                let (x, y) = (2.0 * u.x - 1.0, 2.0 * u.y - 1.0);
                // The radius is the larger of |x| and |y|, the signs those of (x, y).
                assert!((d.length() - x.abs().max(y.abs())).abs() <= 1e-6, "{u}");
                assert!(d.x * x >= -1e-7 && d.y * y >= -1e-7, "{u}: {d}");
            }
        }
    }
}
