//! Textures as Mitsuba 3 defines them: [`bitmap`] (an image looked up in uv space), [`checkerboard`],
//! [`mesh_attribute`] (a mesh's own per-vertex or per-face values) and constant values, evaluated at a
//! [`TexPoint`] (texture coordinates, and the point on its mesh) as linear RGB ([`Texture::eval_rgb`],
//! Mitsuba's `eval` in its RGB variants) or as one channel ([`Texture::eval_mono`], Mitsuba's `eval_1`, which a
//! `mask` BSDF's opacity or a roughness reads).
//!
//! # uv conventions (what a shape or mesh loader must follow)
//! - A bitmap maps `u` to columns and `v` to rows **counted from the first row stored in the file**, which is
//!   the top of the image as viewed: `(0, 0)` is the top-left corner, `v = 1` the bottom edge. The bitmap
//!   itself never flips `v`. Texel `(i, j)` has its centre at `((i + 0.5) / W, (j + 0.5) / H)`.
//! - Mitsuba's OBJ loader flips `v` while parsing (`flip_tex_coords`, default **true**: `v ← 1 − v` for every
//!   `vt`), so that the OBJ convention (`v = 0` at the bottom of the image) lands on the bottom row. Its PLY
//!   loader has the same option with default **false**. A mesh loader must apply the flip to match Mitsuba.
//! - Mitsuba's sphere has `uv = (φ / 2π, θ / π)` in object space; its rectangle `uv = ((x + 1) / 2, (y + 1) / 2)`.
//! - `to_uv` (a 3×3 affine matrix, see [`to_uv_from_4x4`]) is applied to the surface's uv before the lookup.
//!
//! # One channel
//! For a one-channel (grey) bitmap `eval_mono` is its value and `eval_rgb` the value in all three channels; for
//! an RGB bitmap `eval_mono` is the luminance of the interpolated colour, `0.212671 r + 0.715160 g + 0.072169 b`.
//! A constant RGB colour's `eval_mono` is the plain mean `(r + g + b) / 3` (Mitsuba's `srgb` spectrum), a
//! constant float's its value (`uniform`).

pub mod bitmap;
pub mod checkerboard;
pub mod mesh_attribute;

pub use bitmap::{BitmapCache, BitmapData, BitmapParams, BitmapTexture, FilterType, StorageFormat, WrapMode};
pub use checkerboard::Checkerboard;
pub use mesh_attribute::MeshAttributeTexture;

use crate::geometry::Vec3;
use glam::{Mat3, Mat4, Vec2};

/// Where on a mesh a surface point lies, for textures that read the mesh's own values
/// ([`MeshAttributeTexture`]): the mesh (its index among the scene's meshes), the triangle and the barycentrics
/// of the triangle's second and third corners. [`MeshPoint::NONE`] off meshes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshPoint {
    /// The mesh, or `u32::MAX` for none.
    pub mesh: u32,
    /// The triangle within the mesh.
    pub face: u32,
    /// Barycentrics of the second and third corners.
    pub bary: Vec2,
}

impl MeshPoint {
    /// Not on a mesh.
    pub const NONE: MeshPoint = MeshPoint { mesh: u32::MAX, face: 0, bary: Vec2::ZERO };
}

/// Where a texture is evaluated: texture coordinates, and the point on its mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexPoint {
    /// Texture coordinates.
    pub uv: Vec2,
    /// The point on its mesh ([`MeshPoint::NONE`] where there is none).
    pub on: MeshPoint,
}

impl From<Vec2> for TexPoint {
    /// A point known by its texture coordinates only.
    fn from(uv: Vec2) -> Self {
        TexPoint { uv, on: MeshPoint::NONE }
    }
}

/// A texture: a value that varies (or not) over a surface. Cheap to clone (bitmap data and mesh attributes are
/// shared); evaluation allocates nothing.
#[derive(Clone, Debug)]
pub enum Texture {
    /// A constant colour (Mitsuba's `srgb` / `<rgb>` value in RGB variants).
    Rgb(Vec3),
    /// A constant number (Mitsuba's `uniform` / `<float>` value).
    Uniform(f32),
    /// An image.
    Bitmap(BitmapTexture),
    /// Two alternating textures.
    Checkerboard(Box<Checkerboard>),
    /// A mesh's own values.
    MeshAttribute(Box<MeshAttributeTexture>),
}

impl Texture {
    /// The linear RGB value at `p`.
    #[inline]
    pub fn eval_rgb(&self, p: TexPoint) -> Vec3 {
        match self {
            Self::Rgb(c) => *c,
            Self::Uniform(v) => Vec3::splat(*v),
            Self::Bitmap(b) => b.eval_rgb(p.uv),
            Self::Checkerboard(c) => c.eval_rgb(p),
            Self::MeshAttribute(m) => m.eval_rgb(&p.on),
        }
    }

    /// One channel at `p`, as Mitsuba's `eval_1`.
    #[inline]
    pub fn eval_mono(&self, p: TexPoint) -> f32 {
        match self {
            Self::Rgb(c) => rgb_mean(*c),
            Self::Uniform(v) => *v,
            Self::Bitmap(b) => b.eval_mono(p.uv),
            Self::Checkerboard(c) => c.eval_mono(p),
            Self::MeshAttribute(m) => m.eval_mono(&p.on),
        }
    }

    /// The gradient of [`Texture::eval_mono`] with respect to `(u, v)`, as Mitsuba's `eval_1_grad`: a bitmap's
    /// (see [`BitmapTexture::eval_1_grad`]); zero for constants, and for a checkerboard, whose value is
    /// constant almost everywhere, and for mesh attributes (Mitsuba defines the gradient for bitmaps only).
    pub fn eval_1_grad(&self, uv: Vec2) -> Vec2 {
        match self {
            Self::Bitmap(b) => b.eval_1_grad(uv),
            Self::Rgb(_) | Self::Uniform(_) | Self::Checkerboard(_) | Self::MeshAttribute(_) => Vec2::ZERO,
        }
    }

    /// The texture's mean over the unit uv square, as Mitsuba's `mean()`: luminance for RGB bitmaps, the
    /// channel mean for constant colours.
    pub fn mean(&self) -> f32 {
        match self {
            Self::Rgb(c) => rgb_mean(*c),
            Self::Uniform(v) => *v,
            Self::Bitmap(b) => b.mean(),
            Self::Checkerboard(c) => c.mean(),
            Self::MeshAttribute(m) => m.mean(),
        }
    }

    /// Whether the value varies over a surface.
    pub fn is_spatially_varying(&self) -> bool {
        matches!(self, Self::Bitmap(_) | Self::Checkerboard(_) | Self::MeshAttribute(_))
    }

    /// Binds every mesh-attribute texture in it (nested ones too) to the scene's meshes (see
    /// [`MeshAttributeTexture::bind`]).
    pub fn bind_meshes(&mut self, meshes: &[&crate::geometry::Mesh]) {
        match self {
            Self::MeshAttribute(m) => m.bind(meshes),
            Self::Checkerboard(c) => {
                c.color0.bind_meshes(meshes);
                c.color1.bind_meshes(meshes);
            }
            Self::Rgb(_) | Self::Uniform(_) | Self::Bitmap(_) => {}
        }
    }

    /// The names of the mesh attributes it reads (nested textures' too).
    pub fn mesh_attributes(&self) -> Vec<&str> {
        match self {
            Self::MeshAttribute(m) => vec![m.name.as_str()],
            Self::Checkerboard(c) => [c.color0.mesh_attributes(), c.color1.mesh_attributes()].concat(),
            Self::Rgb(_) | Self::Uniform(_) | Self::Bitmap(_) => Vec::new(),
        }
    }
}

#[inline]
fn rgb_mean(c: Vec3) -> f32 {
    (c.x + c.y + c.z) / 3.0
}

/// Luminance of linear sRGB / Rec. 709 primaries, with Mitsuba's coefficients, summed left to right.
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    c.x * 0.212671 + c.y * 0.715160 + c.z * 0.072169
}

/// Mitsuba's reduction of a 4×4 `to_uv` transform to the 3×3 affine uv transform: the upper-left 2×2 block and
/// the translation column's first two entries; the z row and column are dropped.
pub fn to_uv_from_4x4(m: Mat4) -> Mat3 {
    Mat3::from_cols(
        glam::Vec3::new(m.x_axis.x, m.x_axis.y, 0.0),
        glam::Vec3::new(m.y_axis.x, m.y_axis.y, 0.0),
        glam::Vec3::new(m.w_axis.x, m.w_axis.y, 1.0),
    )
}

/// Applies an affine uv transform: `(M · (u, v, 1)).xy`.
#[inline]
pub fn apply_to_uv(m: &Mat3, uv: Vec2) -> Vec2 {
    // Mitsuba's order: the translation, then each column fused in.
    let x = m.y_axis.x.mul_add(uv.y, m.x_axis.x.mul_add(uv.x, m.z_axis.x));
    let y = m.y_axis.y.mul_add(uv.y, m.x_axis.y.mul_add(uv.x, m.z_axis.y));
    Vec2::new(x, y)
}
