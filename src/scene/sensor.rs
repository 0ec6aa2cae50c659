//! The sensor, its film and its sampler, as a scene describes them (Mitsuba's `perspective`, `thinlens` and
//! `orthographic`, `hdrfilm` with its `rfilter`, and the sampler plugins). The film's size and the sample count
//! live in [`crate::Settings`], which the command line overrides.

use crate::geometry::Vec3;

/// How a camera projects the scene onto its image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// `perspective` and `thinlens`: rays from the eye (or a point of the lens) through the image plane, seen
    /// under [`CameraDesc::vfov_degrees`].
    Perspective,
    /// `orthographic`: parallel rays along `z`, from the near plane, over the rectangle that Mitsuba's camera space
    /// gives the image (`x` from 1 at its left edge to −1 at its right, `y` from `1 / aspect` at the top to
    /// `−1 / aspect` at the bottom) mapped by the sensor's `to_world`: `x`, `y`, `z` are that transform's columns,
    /// its scale (the size of the view) included.
    Orthographic {
        /// Camera space's x axis in the world.
        x: Vec3,
        /// Camera space's y axis in the world.
        y: Vec3,
        /// Camera space's z axis (the view direction) in the world.
        z: Vec3,
    },
}

/// A camera: a pinhole, a thin lens (Mitsuba's `thinlens`) when `aperture_radius` is above 0, or an orthographic
/// projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraDesc {
    /// Eye position.
    pub position: Vec3,
    /// Point looked at.
    pub look_at: Vec3,
    /// Up direction (need not be perpendicular to the view direction).
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub vfov_degrees: f32,
    /// Distance along the view axis below which nothing is seen (Mitsuba's `near_clip`; 0 for the report's
    /// camera).
    pub near_clip: f32,
    /// Distance along the view axis beyond which nothing is seen (`far_clip`; infinite for the report's).
    pub far_clip: f32,
    /// Mirror the image left to right (a sensor `to_world` with a negative determinant).
    pub mirrored: bool,
    /// Radius of the lens's aperture in scene units (`aperture_radius`); 0 for a pinhole.
    pub aperture_radius: f32,
    /// Distance along the view axis of the plane in focus (`focus_distance`; unused by a pinhole).
    pub focus_distance: f32,
    /// Perspective or orthographic.
    pub projection: Projection,
}

impl CameraDesc {
    /// A camera at `position` looking at `look_at` with the report's unclipped pinhole.
    pub fn looking_at(position: Vec3, look_at: Vec3, up: Vec3, vfov_degrees: f32) -> Self {
        Self {
            position,
            look_at,
            up,
            vfov_degrees,
            near_clip: 0.0,
            far_clip: f32::INFINITY,
            mirrored: false,
            aperture_radius: 0.0,
            focus_distance: f32::INFINITY,
            projection: Projection::Perspective,
        }
    }

    /// Points whose box holds every camera ray's origin for an image of aspect ratio `aspect` (width over
    /// height): the eye, the lens's box, or the corners of an orthographic view's near rectangle.
    pub fn origin_extremes(&self, aspect: f32) -> Vec<Vec3> {
        match self.projection {
            Projection::Orthographic { x, y, z } => {
                let near = self.position + z * self.near_clip;
                let y = y / aspect;
                vec![near + x + y, near + x - y, near - x + y, near - x - y]
            }
            Projection::Perspective if self.aperture_radius > 0.0 => {
                let r = Vec3::splat(self.aperture_radius);
                vec![self.position - r, self.position + r]
            }
            Projection::Perspective => vec![self.position],
        }
    }
}

/// Reconstruction filters of the film (Mitsuba's `rfilter` plugins).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FilterDesc {
    /// `box`: each sample counts for the pixel it falls in (radius 1/2).
    Box,
    /// `tent`: `max(0, 1 − |x| / radius)` per axis (default radius 1).
    Tent {
        /// Radius in pixels.
        radius: f32,
    },
    /// `gaussian` (Mitsuba's default): `exp(−x² / (2σ²))` per axis, cut off at 4σ.
    Gaussian {
        /// Standard deviation σ in pixels (default 0.5).
        stddev: f32,
    },
    /// `mitchell`: the cubic of Mitchell and Netravali, "Reconstruction Filters in Computer Graphics" (SIGGRAPH
    /// 1988), radius 2, with its two parameters (Mitsuba's `B` and `C`, default 1/3 each). Negative lobes.
    Mitchell {
        /// `B` (blur).
        b: f32,
        /// `C` (ringing).
        c: f32,
    },
    /// `catmullrom`: the Mitchell–Netravali cubic with `B` = 0 and `C` = 1/2, radius 2 (interpolating: 1 at the
    /// centre, 0 at every other integer).
    CatmullRom,
    /// `lanczos`: the windowed sinc `sinc(x) sinc(x / lobes)`, radius `lobes` (default 3).
    Lanczos {
        /// Lobes of the sinc kept, which is also the radius in pixels.
        lobes: u32,
    },
}

/// Sample generators (Mitsuba's sampler plugins), for the physically based integrators. The report's Phong
/// integrator keeps its own stratified pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplerKind {
    /// `independent`: uniform random numbers.
    Independent,
    /// `stratified`: each 1D and 2D dimension stratified over the pixel's samples, strata shuffled per
    /// dimension.
    Stratified,
    /// `multijitter`: correlated multi-jittered samples (Kensler 2013).
    Multijitter,
    /// `ldsampler`: a scrambled (0, 2)-sequence in base 2 (Kollig and Keller 2002), its points shuffled per
    /// dimension, as Mitsuba's low-discrepancy sampler.
    LowDiscrepancy,
    /// `orthogonal`: Mitsuba's orthogonal-array sampler of strength 2 (Jarosz et al. 2019) for a sample count
    /// that is the square of a prime; the points are the correlated multi-jittered pattern on that grid, whose
    /// 1D and 2D projections are stratified alike (not Mitsuba's Bose arrays themselves).
    Orthogonal,
}
