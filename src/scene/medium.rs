//! Participating media in Mitsuba 3's terms: the `homogeneous` medium and its phase function, and which media
//! a shape separates (its `interior` and `exterior`).

use crate::geometry::Vec3;

/// A `homogeneous` medium: the same extinction and albedo everywhere (Mitsuba's plugin; its `scale` is
/// folded into `sigma_t`).
#[derive(Clone, Debug, PartialEq)]
pub struct MediumDesc {
    /// Extinction coefficient per channel (per unit of distance), `sigma_t · scale`.
    pub sigma_t: Vec3,
    /// Single-scattering albedo per channel, `sigma_s / sigma_t`.
    pub albedo: Vec3,
    /// How light scatters at a collision.
    pub phase: PhaseDesc,
    /// Whether scattering events sample emitters (Mitsuba's `sample_emitters`, default true).
    pub sample_emitters: bool,
}

/// A phase function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PhaseDesc {
    /// `isotropic`: every direction alike, `1 / 4π`.
    Isotropic,
    /// `hg`: Henyey and Greenstein's, with mean cosine `g` in (−1, 1) (positive: forward scattering).
    HenyeyGreenstein {
        /// The mean cosine of the scattering angle.
        g: f32,
    },
}

/// The media on the two sides of a shape's surface (indices into [`crate::scene::Scene::media`]): `interior`
/// behind it (against its normal), `exterior` in front; `None` is vacuum. A ray crossing the surface enters the
/// medium on the side it goes to, as in Mitsuba (`SurfaceInteraction::target_medium`), which only looks at the
/// surface crossed: a ray leaving a shape nested inside another enters the inner shape's exterior.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ShapeMedia {
    /// The medium behind the surface.
    pub interior: Option<u32>,
    /// The medium in front of it.
    pub exterior: Option<u32>,
}

impl ShapeMedia {
    /// Whether crossing the surface changes the medium.
    #[inline]
    pub fn is_transition(&self) -> bool {
        self.interior != self.exterior
    }

    /// The medium a ray leaving the surface along `d` travels in, for the surface's geometric normal `n`.
    #[inline]
    pub fn target(&self, d: Vec3, n: Vec3) -> Option<u32> {
        if d.dot(n) > 0.0 { self.exterior } else { self.interior }
    }
}
