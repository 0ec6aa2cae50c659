//! The sensor, its film and its sampler, as a scene describes them (Mitsuba's `perspective` and `thinlens`,
//! `hdrfilm` with its `rfilter`, and the sampler plugins). The film's size and the sample count live in
//! [`crate::Settings`], which the command line overrides.

use crate::geometry::Vec3;

/// A perspective camera: a pinhole, or a thin lens (Mitsuba's `thinlens`) when `aperture_radius` is above 0.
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
