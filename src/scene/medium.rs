//! Participating media in Mitsuba 3's terms: the `homogeneous` and `heterogeneous` media and their phase
//! function, and which media a shape separates (its `interior` and `exterior`).

use crate::geometry::Vec3;
use crate::medium::VolumeGrid;
use crate::texture::WrapMode;
use std::sync::Arc;

/// A medium: `homogeneous` (the same extinction and albedo everywhere; Mitsuba's `scale` folded into
/// `sigma_t`) or, with `heterogeneous`, Mitsuba's `heterogeneous` medium, whose coefficients vary over space.
#[derive(Clone, Debug, PartialEq)]
pub struct MediumDesc {
    /// Extinction coefficient per channel (per unit of distance), `sigma_t · scale` (homogeneous).
    pub sigma_t: Vec3,
    /// Single-scattering albedo per channel, `sigma_s / sigma_t` (homogeneous).
    pub albedo: Vec3,
    /// The coefficients of a heterogeneous medium, which replace the two above.
    pub heterogeneous: Option<Arc<HeterogeneousDesc>>,
    /// How light scatters at a collision.
    pub phase: PhaseDesc,
    /// Whether scattering events sample emitters (Mitsuba's `sample_emitters`, default true).
    pub sample_emitters: bool,
}

/// A heterogeneous medium's coefficients: `scale · sigma_t(p)` and `albedo(p)`.
#[derive(Clone, Debug, PartialEq)]
pub struct HeterogeneousDesc {
    /// Extinction before the scale.
    pub sigma_t: VolumeDesc,
    /// Single-scattering albedo.
    pub albedo: VolumeDesc,
    /// Factor on the extinction.
    pub scale: f32,
    /// Fills all of space (a homogeneous medium whose albedo varies), not just the box around its
    /// extinction volume's cube.
    pub everywhere: bool,
}

/// A quantity over space (Mitsuba's volume plugins): `constvolume` or `gridvolume`, with the transform
/// `to_local` taking world points to its unit cube (a grid spans it). A heterogeneous medium fills the
/// world-space axis-aligned box around its extinction volume's cube, as Mitsuba's (`Volume::bbox`): where the
/// volume is rotated, the box's corners outside the cube read the grid's edge values (its lookups clamp).
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeDesc {
    /// The values.
    pub values: VolumeValues,
    /// World to the volume's unit cube.
    pub to_local: glam::Mat4,
}

/// A volume's values.
#[derive(Clone, Debug, PartialEq)]
pub enum VolumeValues {
    /// The same value everywhere.
    Constant(Vec3),
    /// A grid, looked up trilinearly or (`nearest`) at the nearest voxel, with its wrap mode.
    Grid(Arc<VolumeGrid>, bool, WrapMode),
}

impl VolumeDesc {
    /// The value at world point `p`.
    #[inline]
    pub fn eval(&self, p: Vec3) -> Vec3 {
        match &self.values {
            VolumeValues::Constant(c) => *c,
            VolumeValues::Grid(grid, nearest, wrap) => {
                grid.eval(self.to_local.transform_point3(p.into()).into(), *nearest, *wrap)
            }
        }
    }

    /// The largest value of any channel.
    pub fn max(&self) -> f32 {
        match &self.values {
            VolumeValues::Constant(c) => c.max_element(),
            VolumeValues::Grid(grid, ..) => grid.max,
        }
    }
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
