use super::{Aabb, Ray, Vec3, robust};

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

    /// Bounding box: the vertices' box grown by the absolute part of [`Triangle::intersect`]'s error (see
    /// [`robust::TRIANGLE_PAD_SIDE`]).
    #[inline]
    pub fn bounds(&self) -> Aabb {
        let b = Aabb { min: self.v[0].min(self.v[1]).min(self.v[2]), max: self.v[0].max(self.v[1]).max(self.v[2]) };
        let side = b.max - b.min;
        b.grown(side * robust::TRIANGLE_PAD_SIDE + Vec3::splat(side.max_element() * robust::TRIANGLE_PAD_LONGEST))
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
    ///
    /// The edge functions are first evaluated in single precision as a filter: rounding is monotone, so a
    /// strictly negative value means the exact one is negative too, and mixed strict signs reject exactly.
    /// The few rays that pass (those crossing the triangle's projection) get the edge functions again in double
    /// precision, where the products of two `f32` are exact and each difference rounds once, so their signs
    /// are exact (this replaces the paper's double-precision fallback for zeros), and the hit distance as the
    /// barycentric combination of the vertex depths. Single-precision barycentrics lose their accuracy
    /// where the triangle is seen edge-on, and the distance computed from them with it.
    ///
    /// Error (notation of [`robust`]): on axis `k` the sheared vertices are those of the exact triangle moved by
    /// at most `γ₂|vₖ − oₖ| + γ₅|vₖz − oₖz|·|dₖ/dₖz|` (`kz` the dominant axis, `|dₖ| ≤ |dₖz|`), and the ray the
    /// test sees runs along `d` within `γ₁` per component; the decision and the distance are exact for those, up
    /// to `2⁻⁵⁰` of the largest vertex depth, and the distance rounds once more to `f32`. With
    /// `|vₖ − oₖ| ≤ |dₖ||t| + sideₖ`, the hit point is within `γ₉|dₖ||t̂|` (relative: [`robust::PRIMITIVE_T_ERROR`])
    /// of the triangle's box grown by `γ₂·sideₖ + γ₅·longest side` (absolute: the box's padding), for every angle
    /// between the ray and the plane.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<TriangleHit> {
        let [kx, ky, kz] = ray.axes.map(usize::from);
        let [sx, sy, sz] = ray.shear;
        // As arrays: indexing a `Vec3A` by a run-time axis compiles to a chain of branches per access, an array
        // index to one load.
        let a = (self.v[0] - ray.origin).to_array();
        let b = (self.v[1] - ray.origin).to_array();
        let c = (self.v[2] - ray.origin).to_array();
        let ax = a[kx] - sx * a[kz];
        let ay = a[ky] - sy * a[kz];
        let bx = b[kx] - sx * b[kz];
        let by = b[ky] - sy * b[kz];
        let cx = c[kx] - sx * c[kz];
        let cy = c[ky] - sy * c[kz];
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        Self::finish([ax, ay, bx, by, cx, cy], [a[kz], b[kz], c[kz]], sz, t_min, t_max)
    }

    /// The exact part of [`Triangle::intersect`], for a ray that passed the single-precision filter: the edge
    /// functions again in double precision from the sheared vertices `s` (`[ax, ay, bx, by, cx, cy]`), the
    /// decision, and the distance from the vertices' offsets `z` from the origin along the dominant axis. The
    /// packed test (`geometry::packs`) calls it with the same `f32` values, so both answer alike.
    #[inline(always)]
    pub(crate) fn finish(s: [f32; 6], z: [f32; 3], sz: f32, t_min: f32, t_max: f32) -> Option<TriangleHit> {
        let [ax, ay, bx, by, cx, cy] = s.map(f64::from);
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let inv_det = 1.0 / det;
        let (b0, b1, b2) = (u * inv_det, v * inv_det, w * inv_det);
        let depth = |p: f32| f64::from(sz * p);
        let t = (b0 * depth(z[0]) + b1 * depth(z[1]) + b2 * depth(z[2])) as f32;
        if !(t > t_min && t < t_max) {
            return None;
        }
        Some(TriangleHit { t, u: b1 as f32, v: b2 as f32 })
    }
}
