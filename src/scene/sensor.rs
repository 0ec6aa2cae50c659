//! The sensor, its film and its sampler, as a scene describes them (Mitsuba's `perspective`, `hdrfilm` with
//! its `rfilter`, and the sampler plugins). The film's size and the sample count live in
//! [`crate::Settings`], which the command line overrides.

use crate::geometry::Vec3;

/// A pinhole perspective camera.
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
}

impl CameraDesc {
    /// A camera at `position` looking at `look_at` with the report's unclipped pinhole.
    pub fn looking_at(position: Vec3, look_at: Vec3, up: Vec3, vfov_degrees: f32) -> Self {
        Self { position, look_at, up, vfov_degrees, near_clip: 0.0, far_clip: f32::INFINITY, mirrored: false }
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
}
