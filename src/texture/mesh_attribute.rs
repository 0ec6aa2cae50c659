//! Mitsuba 3's `mesh_attribute` texture: a mesh's own per-vertex or per-face values (a PLY file's colours or
//! weights, [`crate::geometry::MeshAttribute`]) read where a ray meets the mesh.
//!
//! | parameter | type   | default | meaning |
//! |-----------|--------|---------|---------|
//! | `name`    | string | —       | the attribute, `vertex_…` (interpolated with the barycentrics) or `face_…` |
//! | `scale`   | float  | 1       | a factor on the value |
//!
//! As Mitsuba's mesh evaluates it: a one-value attribute gives that value in every channel of
//! [`MeshAttributeTexture::eval_rgb`], a three-value one its three values, any other width zero; the one-channel
//! evaluation ([`MeshAttributeTexture::eval_mono`], a blend weight or a roughness) reads one-value attributes
//! only (zero for the others). A vertex attribute is blended `v0·b0 + (v1·b1 + v2·b2)` with `b0 = 1 − b1 − b2`,
//! in that order. A shape without the attribute (another mesh, a sphere) reads zero; Mitsuba stops the render
//! there, raylab's loader refuses a texture whose attribute no mesh of the scene has.
//!
//! Mitsuba defines no mean for this texture (a `plastic` weighting its lobes by it fails there); raylab takes
//! the mean of the colour's channels at the triangles' centres, over every mesh that has the attribute, each
//! triangle weighted alike.

use super::MeshPoint;
use crate::geometry::{Mesh, Vec3};
use std::sync::Arc;

/// One mesh's values of the attribute, ready for lookups by triangle.
#[derive(Debug)]
struct Table {
    /// Values per entry (1 to 4).
    dim: usize,
    /// `dim` values per corner of each triangle (three corners a triangle, a vertex attribute) or per triangle.
    values: Vec<f32>,
    /// Whether `values` holds three corners a triangle.
    per_corner: bool,
}

/// A `mesh_attribute` texture.
#[derive(Clone, Debug)]
pub struct MeshAttributeTexture {
    /// The attribute's name.
    pub name: String,
    /// The factor on its values.
    pub scale: f32,
    /// Each mesh's table by the mesh's index in the scene; made by [`MeshAttributeTexture::bind`].
    tables: Arc<[Option<Table>]>,
    mean: f32,
}

impl MeshAttributeTexture {
    /// The texture of attribute `name`, not yet bound to any mesh (it reads zero until
    /// [`MeshAttributeTexture::bind`]).
    pub fn new(name: String, scale: f32) -> Self {
        Self { name, scale, tables: Arc::from(Vec::new()), mean: 0.0 }
    }

    /// Looks the attribute up on `meshes` (the scene's meshes, whose indices [`MeshPoint::mesh`] gives), laying
    /// each mesh's values out by triangle.
    pub fn bind(&mut self, meshes: &[&Mesh]) {
        let (mut sum, mut count) = (0.0f64, 0usize);
        let tables: Vec<Option<Table>> = meshes
            .iter()
            .map(|mesh| {
                let a = mesh.attributes.iter().find(|a| a.name == self.name)?;
                let (dim, per_corner) = (a.dim, a.per_vertex());
                let values: Vec<f32> = if per_corner {
                    let vertex = |i: u32| &a.values[i as usize * dim..][..dim];
                    mesh.indices.iter().flat_map(|t| t.iter().flat_map(|&i| vertex(i).iter().copied())).collect()
                } else {
                    a.values.clone()
                };
                let table = Table { dim, values, per_corner };
                let centre = glam::Vec2::splat(1.0 / 3.0);
                for face in 0..mesh.indices.len() {
                    let c = table.rgb(face, centre);
                    sum += f64::from((c.x + c.y + c.z) / 3.0);
                    count += 1;
                }
                Some(table)
            })
            .collect();
        self.tables = Arc::from(tables);
        self.mean = if count > 0 { (sum / count as f64) as f32 * self.scale } else { 0.0 };
    }

    fn table(&self, p: &MeshPoint) -> Option<&Table> {
        self.tables.get(p.mesh as usize)?.as_ref()
    }

    /// The value as a colour, as Mitsuba's `eval`.
    #[inline]
    pub fn eval_rgb(&self, p: &MeshPoint) -> Vec3 {
        self.table(p).map_or(Vec3::ZERO, |t| t.rgb(p.face as usize, p.bary)) * self.scale
    }

    /// The value of a one-value attribute, as Mitsuba's `eval_1`.
    #[inline]
    pub fn eval_mono(&self, p: &MeshPoint) -> f32 {
        self.table(p).map_or(0.0, |t| if t.dim == 1 { t.mono(p.face as usize, p.bary) } else { 0.0 }) * self.scale
    }

    /// The mean (see the module's notes).
    pub fn mean(&self) -> f32 {
        self.mean
    }
}

impl Table {
    /// Channel `c` of triangle `face` at barycentrics `bary` (of its second and third corners).
    #[inline]
    fn channel(&self, face: usize, bary: glam::Vec2, c: usize) -> f32 {
        let d = self.dim;
        if !self.per_corner {
            return self.values.get(face * d + c).copied().unwrap_or(0.0);
        }
        let Some(v) = self.values.get(3 * face * d..3 * (face + 1) * d) else { return 0.0 };
        let b0 = 1.0 - bary.x - bary.y;
        v[c].mul_add(b0, v[d + c].mul_add(bary.x, v[2 * d + c] * bary.y))
    }

    fn mono(&self, face: usize, bary: glam::Vec2) -> f32 {
        self.channel(face, bary, 0)
    }

    fn rgb(&self, face: usize, bary: glam::Vec2) -> Vec3 {
        match self.dim {
            1 => Vec3::splat(self.mono(face, bary)),
            3 => Vec3::new(self.channel(face, bary, 0), self.channel(face, bary, 1), self.channel(face, bary, 2)),
            _ => Vec3::ZERO,
        }
    }
}
