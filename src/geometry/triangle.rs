use super::{Aabb, Ray, Vec3};

/// A triangle with its three vertices in world space, the form the traversal tests (the mesh keeps the shared
/// vertex arrays, normals and indices).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// The three vertices, counter-clockwise seen from the front.
    pub v: [Vec3; 3],
}

/// Where a ray crosses a triangle: distance and the barycentric weights of `v[1]` and `v[2]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// Ray parameter.
    pub t: f32,
    /// Weight of `v[1]`.
    pub u: f32,
    /// Weight of `v[2]`.
    pub v: f32,
}

impl Triangle {
    /// A triangle from three vertices.
    pub fn new(a: Vec3, b: Vec3, c: Vec3) -> Self {
        Self { v: [a, b, c] }
    }

    /// Bounding box.
    #[inline]
    pub fn bounds(&self) -> Aabb {
        Aabb { min: self.v[0].min(self.v[1]).min(self.v[2]), max: self.v[0].max(self.v[1]).max(self.v[2]) }
    }

    /// Geometric normal (unit length, by the counter-clockwise winding); zero for a degenerate triangle.
    pub fn normal(&self) -> Vec3 {
        (self.v[1] - self.v[0]).cross(self.v[2] - self.v[0]).normalize_or_zero()
    }

    /// Watertight ray–triangle intersection of Woop, Benthin and Wald, "Watertight Ray/Triangle
    /// Intersection", JCGT 2(1), 2013. The ray is sheared so it runs along +z; the three 2D edge functions are
    /// then evaluated in a way that gives the same answer for an edge whichever triangle asks, so a ray through
    /// a shared edge or vertex hits at least one of the triangles. We chose it over Möller–Trumbore, which is
    /// slightly cheaper but lets rays slip through shared edges: with sphere-per-vertex scenes the triangle
    /// paths are secondary, and cracks in a Cornell box are visible.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<TriangleHit> {
        let [kx, ky, kz] = ray.axes.map(usize::from);
        let [sx, sy, sz] = ray.shear;
        let a = self.v[0] - ray.origin;
        let b = self.v[1] - ray.origin;
        let c = self.v[2] - ray.origin;
        let ax = a[kx] - sx * a[kz];
        let ay = a[ky] - sy * a[kz];
        let bx = b[kx] - sx * b[kz];
        let by = b[ky] - sy * b[kz];
        let cx = c[kx] - sx * c[kz];
        let cy = c[ky] - sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        // On an edge the single-precision products can cancel exactly; recompute in double precision so the
        // sign decision is exact there (section 3 of the paper).
        if u == 0.0 || v == 0.0 || w == 0.0 {
            let (ax, ay, bx, by, cx, cy) = (ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64);
            u = (cx * by - cy * bx) as f32;
            v = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let az = sz * a[kz];
        let bz = sz * b[kz];
        let cz = sz * c[kz];
        let t_scaled = u * az + v * bz + w * cz;
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        if !(t > t_min && t < t_max) {
            return None;
        }
        Some(TriangleHit { t, u: v * inv_det, v: w * inv_det })
    }
}
