//! Light sources that are not shapes, in Mitsuba 3's terms and units (area lights are the
//! [`crate::scene::Material::emission`] of a shape).

use crate::geometry::Vec3;
use glam::Mat4;

/// A light source of the scene description.
#[derive(Clone, Debug, PartialEq)]
pub enum EmitterDesc {
    /// `point`: an isotropic point light of radiant intensity `intensity` (W/sr): irradiance `I / d²`.
    Point {
        /// Position.
        position: Vec3,
        /// Radiant intensity per channel.
        intensity: Vec3,
    },
    /// `spot`: a point light in a cone along `to_world`'s +z, full intensity within `beam_width` degrees of
    /// the axis, falling off smoothly to zero at `cutoff_angle` (Mitsuba's spot).
    Spot {
        /// Light-to-world transform (position and axis).
        to_world: Mat4,
        /// Radiant intensity on the axis (W/sr).
        intensity: Vec3,
        /// Half-angle of the cone, degrees (default 20).
        cutoff_angle: f32,
        /// Half-angle of full intensity, degrees (default 3/4 of the cutoff).
        beam_width: f32,
        /// A texture projected over the cone (index into the scene's textures).
        texture: Option<u32>,
    },
    /// `directional`: light arriving from infinitely far along `direction` (of travel), irradiance
    /// `irradiance` (W/m²) on a surface facing it.
    Directional {
        /// Direction the light travels in (unit length).
        direction: Vec3,
        /// Irradiance per channel.
        irradiance: Vec3,
    },
    /// `constant`: uniform radiance from every direction (an environment).
    Constant {
        /// Radiance per channel.
        radiance: Vec3,
    },
    /// `envmap`: radiance from a latitude–longitude image (Mitsuba's convention: +y up).
    Envmap {
        /// Index of its bitmap in the scene's textures.
        texture: u32,
        /// Factor on the image's values.
        scale: f32,
        /// Environment-to-world rotation.
        to_world: Mat4,
    },
    /// `projector`: a pinhole projecting `irradiance` (a colour or an image) along `to_world`'s +z, the
    /// reciprocal of the perspective camera (Mitsuba's projector): the value at image coordinates `uv` is the
    /// irradiance, times π and `scale`, on a plane facing the projector at distance 1.
    Projector {
        /// Projector-to-world transform (position and axis).
        to_world: Mat4,
        /// A colour, or a texture looked up at the image coordinates.
        irradiance: crate::scene::SpectrumParam,
        /// Factor on the irradiance.
        scale: f32,
        /// Tangent of half the horizontal field of view.
        tan_half_fov_x: f32,
        /// Width over height of the projected image (the texture's, 1 for a colour).
        aspect: f32,
    },
}

impl EmitterDesc {
    /// The report's point light of intensity `I` (its eq. 1: a diffuse surface of albedo ρ shades to
    /// `ρ I cos θ / (4π d²)`, without Lambert's 1/π): the Mitsuba point light that gives a diffuse surface the
    /// same radiance, `ρ/π · (I/4) cos θ / d²`, so `intensity = I / 4`. The Phong view multiplies by 4 again,
    /// exactly (a power of two).
    pub fn report_point(position: Vec3, report_intensity: Vec3) -> Self {
        EmitterDesc::Point { position, intensity: report_intensity * 0.25 }
    }
}
