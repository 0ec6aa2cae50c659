//! Mitsuba 3's `projector` emitter, prepared for sampling.

use super::{LightSample, luminance};
use crate::geometry::Vec3;
use crate::scene::{EmitterDesc, SpectrumParam, Texture};
use glam::Vec2;
use std::f32::consts::PI;

/// A projector (Mitsuba's `projector`): the reciprocal of a pinhole camera. A point at `local` (in the
/// projector's frame, looking along +z) lies at image coordinates
/// `(0.5 − 0.5 · cot · x/z, 0.5 − 0.5 · aspect · cot · y/z)` (Mitsuba's perspective projection, `cot` the
/// cotangent of half the horizontal field of view) and receives `π · scale · irradiance(uv) / (z² · cos α)`
/// (α from the axis), so that a plane facing the projector at distance 1 receives `π · scale · irradiance`.
#[derive(Clone, Debug)]
pub struct Projector {
    /// Position.
    pub position: Vec3,
    /// World-to-projector transform.
    to_local: glam::Mat4,
    /// Projector-to-world, its inverse.
    to_world: glam::Mat4,
    /// The projector's +z in the world (not normalised: Mitsuba's cosine is with it as it is).
    axis: Vec3,
    /// The irradiance where there is no texture.
    irradiance: Vec3,
    /// The projected texture, if any.
    pub texture: Option<u32>,
    /// π times the scale.
    pi_scale: f32,
    cot: f32,
    aspect: f32,
    /// The power, for choosing among lights.
    pub(super) power: f32,
}

impl Projector {
    /// The light of a `projector` description; `textures` are the scene's.
    pub(super) fn new(desc: &EmitterDesc, textures: &[Texture]) -> Option<Self> {
        let EmitterDesc::Projector { to_world, irradiance, scale, tan_half_fov_x, aspect } = desc else { return None };
        let (irradiance, texture, mean) = match irradiance {
            SpectrumParam::Constant(c) => (*c, None, luminance(*c)),
            SpectrumParam::Texture(t) => (Vec3::ONE, Some(*t), textures.get(*t as usize).map_or(0.0, Texture::mean)),
        };
        // The image's area on the plane at distance 1 is 4 tan² / aspect.
        let area = 4.0 * tan_half_fov_x * tan_half_fov_x / aspect;
        Some(Projector {
            position: to_world.transform_point3(glam::Vec3::ZERO).into(),
            to_local: to_world.inverse(),
            to_world: *to_world,
            axis: to_world.transform_vector3(glam::Vec3::Z).into(),
            irradiance,
            texture,
            pi_scale: PI * scale,
            cot: 1.0 / tan_half_fov_x,
            aspect: *aspect,
            power: PI * scale * area * mean,
        })
    }

    /// A direction of the light leaving the projector, through image coordinates `u` drawn uniformly, and the
    /// flux it carries over its density: `π · scale · irradiance(uv)` times the image's area on the plane at
    /// distance 1 (where the density of `uv` is one).
    pub(super) fn sample_emission(&self, u: Vec2, textures: &[Texture]) -> Option<(Vec3, Vec3)> {
        let local = glam::Vec3::new((1.0 - 2.0 * u.x) / self.cot, (1.0 - 2.0 * u.y) / (self.aspect * self.cot), 1.0);
        let dir: Vec3 = self.to_world.transform_vector3(local).normalize_or_zero().into();
        if dir == Vec3::ZERO {
            return None;
        }
        let value = match self.texture.and_then(|t| textures.get(t as usize)) {
            Some(t) => t.eval_rgb(u.into()),
            None => self.irradiance,
        };
        let area = 4.0 / (self.cot * self.cot * self.aspect);
        Some((dir, value * (self.pi_scale * area)))
    }

    /// The light arriving at `p` (irradiance on a surface facing it, over the unit density), with the
    /// direction towards the projector.
    #[inline]
    pub(super) fn sample(&self, p: Vec3, textures: &[Texture]) -> Option<LightSample> {
        let local = self.to_local.transform_point3(p.into());
        let uv =
            Vec2::new(0.5 - 0.5 * self.cot * local.x / local.z, 0.5 - 0.5 * self.aspect * self.cot * local.y / local.z);
        if !(local.z > 0.0 && (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)) {
            return None;
        }
        let d = self.position - p;
        let dist = d.length();
        let wi = d / dist;
        // Not positive, or NaN (a point at the projector): no light.
        let cos = -self.axis.dot(wi);
        if cos.is_nan() || cos <= 0.0 {
            return None;
        }
        let value = match self.texture.and_then(|t| textures.get(t as usize)) {
            Some(t) => t.eval_rgb(uv.into()),
            None => self.irradiance,
        };
        let weight = value * (self.pi_scale / (local.z * local.z * cos));
        Some(LightSample { wi, point: Some(self.position), normal: Vec3::ZERO, weight, pdf: 1.0, delta: true })
    }
}
