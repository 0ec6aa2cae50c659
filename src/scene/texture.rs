//! Textures of a scene description, referenced by index from [`crate::scene::SpectrumParam`] and
//! [`crate::scene::FloatParam`].

use crate::geometry::Vec3;
use glam::Vec2;

/// A texture of the scene.
#[derive(Clone, Debug)]
pub enum TextureDesc {}

impl TextureDesc {
    /// Mean value over the texture's domain (what views without textures use).
    pub fn mean(&self) -> Vec3 {
        match *self {}
    }

    /// Linear RGB value at `uv`.
    pub fn eval_rgb(&self, _uv: Vec2) -> Vec3 {
        match *self {}
    }

    /// One-channel value at `uv` (Mitsuba's `eval_1`).
    pub fn eval_mono(&self, _uv: Vec2) -> f32 {
        match *self {}
    }

    /// The texels in linear RGB, row-major from the top row, with the width and height (for an environment
    /// map's sampling distribution).
    pub fn texels(&self) -> Option<(usize, usize, Vec<Vec3>)> {
        match *self {}
    }
}
