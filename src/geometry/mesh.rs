use super::{Aabb, Triangle, Vec3};

/// A triangle mesh with shared vertex arrays, as loaded from a file or built by a scene.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Optional per-vertex normals (same length as `positions`), for smooth shading.
    pub normals: Option<Vec<Vec3>>,
    /// Triangles as indices into `positions`.
    pub indices: Vec<[u32; 3]>,
    /// Optional per-vertex texture coordinates (same length as `positions`).
    pub uvs: Option<Vec<glam::Vec2>>,
    /// Named values per vertex or per triangle, as a PLY file's extra properties give them (Mitsuba's mesh
    /// attributes, which its `mesh_attribute` texture reads).
    pub attributes: Vec<MeshAttribute>,
}

/// A mesh attribute, Mitsuba's convention: its name starts with `vertex_` (one value per vertex,
/// interpolated over a triangle with its barycentrics) or `face_` (one value per triangle).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshAttribute {
    /// `vertex_…` or `face_…`.
    pub name: String,
    /// Values per vertex or triangle, 1 to 4.
    pub dim: usize,
    /// `dim` values per vertex (in `positions` order) or per triangle (in `indices` order).
    pub values: Vec<f32>,
}

impl MeshAttribute {
    /// Whether it holds a value per vertex (else per triangle).
    pub fn per_vertex(&self) -> bool {
        self.name.starts_with("vertex_")
    }
}

impl Mesh {
    /// The `i`-th triangle with its vertices looked up.
    #[inline]
    pub fn triangle(&self, i: usize) -> Triangle {
        let [a, b, c] = self.indices[i];
        Triangle::new(self.positions[a as usize], self.positions[b as usize], self.positions[c as usize])
    }

    /// Bounds of all vertices.
    pub fn bounds(&self) -> Aabb {
        self.positions.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))
    }

    /// Appends a planar quad `a b c d` (counter-clockwise seen from the front) as two triangles.
    pub fn push_quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3) {
        let base = self.positions.len() as u32;
        self.positions.extend([a, b, c, d]);
        self.indices.push([base, base + 1, base + 2]);
        self.indices.push([base, base + 2, base + 3]);
    }

    /// Interpolated shading normal at barycentrics `(u, v)` (weights of the second and third vertex), or
    /// `None` when the mesh has no normals.
    pub fn shading_normal(&self, i: usize, u: f32, v: f32) -> Option<Vec3> {
        let normals = self.normals.as_ref()?;
        let [a, b, c] = self.indices[i];
        let n = normals[a as usize] * (1.0 - u - v) + normals[b as usize] * u + normals[c as usize] * v;
        let n = n.normalize_or_zero();
        (n != Vec3::ZERO).then_some(n)
    }
}
