//! Mitsuba 3's `checkerboard` texture.
//!
//! | parameter | type                | default  | meaning |
//! |-----------|---------------------|----------|---------|
//! | `color0`  | spectrum or texture | 0.4      | the colour of one set of squares |
//! | `color1`  | spectrum or texture | 0.2      | the colour of the other |
//! | `to_uv`   | transform           | identity | affine 3×3 uv transform (a 4×4 is reduced by [`super::to_uv_from_4x4`]) |
//!
//! With `(s, t) = to_uv · uv`, a point is in a `color0` square when `frac(s) > 0.5` and `frac(t) > 0.5` agree
//! (both or neither), else in a `color1` square; the nested textures are evaluated at the untransformed uv.
//! Mitsuba's one-channel evaluation (`eval_1`) uses the opposite assignment — `color0` where they *differ* —
//! and [`Checkerboard::eval_mono`] reproduces that as it is. `mean()` is the average of the two means.

use super::{TexPoint, Texture, apply_to_uv};
use crate::geometry::Vec3;
use glam::{Mat3, Vec2};

/// A checkerboard of two textures.
#[derive(Clone, Debug)]
pub struct Checkerboard {
    /// `color0`.
    pub color0: Texture,
    /// `color1`.
    pub color1: Texture,
    /// `to_uv`.
    pub to_uv: Mat3,
}

impl Default for Checkerboard {
    /// Mitsuba's defaults: 0.4 and 0.2, no transform.
    fn default() -> Self {
        Self { color0: Texture::Uniform(0.4), color1: Texture::Uniform(0.2), to_uv: Mat3::IDENTITY }
    }
}

impl Checkerboard {
    /// Whether both fractional parts are above one half, or both are not.
    #[inline]
    fn same_halves(&self, uv: Vec2) -> bool {
        let p = apply_to_uv(&self.to_uv, uv);
        (p.x - p.x.floor() > 0.5) == (p.y - p.y.floor() > 0.5)
    }

    /// Linear RGB at `p`, as Mitsuba's `eval`.
    #[inline]
    pub fn eval_rgb(&self, p: TexPoint) -> Vec3 {
        if self.same_halves(p.uv) { self.color0.eval_rgb(p) } else { self.color1.eval_rgb(p) }
    }

    /// One channel at `p`, as Mitsuba's `eval_1` (with its swapped squares).
    #[inline]
    pub fn eval_mono(&self, p: TexPoint) -> f32 {
        if self.same_halves(p.uv) { self.color1.eval_mono(p) } else { self.color0.eval_mono(p) }
    }

    /// `0.5 · (mean(color0) + mean(color1))`.
    pub fn mean(&self) -> f32 {
        0.5 * (self.color0.mean() + self.color1.mean())
    }
}
