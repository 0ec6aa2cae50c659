use super::{Aabb, Ray, Vec3, robust};

/// A sphere: the report's primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: Vec3,
    /// Radius (positive).
    pub radius: f32,
}

impl Sphere {
    /// A sphere from centre and radius.
    pub fn new(center: Vec3, radius: f32) -> Self {
        Self { center, radius }
    }

    /// Bounding box: the exact box of the sphere grown by [`robust::SPHERE_BOUNDS_PAD`] of the radius, rounded
    /// outward. Rounding `c ± r` to nearest could leave the box inside the sphere, and a ray starting inside
    /// would then find the sphere outside its box; the padding is the absolute part of [`Sphere::intersect`]'s
    /// error. The corners are `c ∓ q` with `q = |r|·(1 + PAD + 5u) + 4u·|c| + 2⁻⁷⁰`: computing `q` and `c ∓ q`
    /// rounds by at most `u` of each operand, which the extra `5u·|r|` and `4u·|c|` more than cover (as in
    /// [`Aabb::grown`]). The `2⁻⁷⁰` is for spheres far smaller than their coordinates, down to radius zero: their
    /// test reports a hit wherever `|l|²` underflows to zero (`|l|` below about `2⁻⁷⁴`), around the centre.
    #[inline]
    pub fn bounds(&self) -> Aabb {
        const U: f32 = robust::UNIT_ROUNDOFF;
        const FLOOR: f32 = 1.0 / 1_180_591_620_717_411_303_424.0; // 2^-70
        let q = Vec3::splat(self.radius.abs() * (1.0 + robust::SPHERE_BOUNDS_PAD + 5.0 * U) + FLOOR)
            + self.center.abs() * (4.0 * U);
        Aabb { min: self.center - q, max: self.center + q }
    }

    /// Nearest intersection distance in `(t_min, t_max)`, or `None`. (A negative radius acts as its magnitude.)
    ///
    /// The quadratic `a t² + 2 b' t + c = 0` solved in the numerically robust form of Haines, Günther and
    /// Akenine-Möller, "Precision Improvements for Ray/Sphere Intersection", Ray Tracing Gems (2019), ch. 7:
    /// the discriminant is computed as `r² − |f − (b'/a) d|²` (no cancellation of two large squares, so a
    /// small sphere far away is still hit), and the two roots as `q/a` and `c/q` with
    /// `q = −(b' + sign(b') |d| √Δ)` (no cancellation between `−b'` and the root; `|d|·√Δ` rather than
    /// `√(a·Δ)`, which overflows for long directions and underflows for short ones).
    ///
    /// Error (notation of [`robust`]): `f = o − c` rounds with `u·|oᵢ − cᵢ| ≤ u(|dᵢ||t| + r)` per axis; from
    /// there `b'` and `b'/a` carry `γ₅`, and the perpendicular offset `l` per axis `u|fᵢ| + γ₆|dᵢ||b'/a|`, whose
    /// component along `d` changes `|l|²` only to second order: so the discriminant is that of a sphere moved
    /// by `γ₇(|dᵢ||t| + r)` per axis, with `γ₃·r` more from rounding `r² − |l|²`. The root adds no cancellation
    /// (`q`, `γ₃`); `c = |f|² − r²` cancels only when the origin is near the surface, by `γ₄(|f|² + r²)`,
    /// an error of `γ₄·r` in the radius. Per axis the hit point is therefore within `γ₈|dᵢ||t̂|` of the
    /// sphere's box grown by about `9u·r`: [`robust::PRIMITIVE_T_ERROR`] and [`robust::SPHERE_BOUNDS_PAD`].
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<f32> {
        let f = ray.origin - self.center;
        let b = f.dot(ray.dir); // b' = b / 2
        let r2 = self.radius * self.radius;
        let l = f - ray.dir * (b * ray.inv_len2);
        let disc = r2 - l.length_squared(); // Δ / (4a)
        if disc < 0.0 {
            return None;
        }
        let c = f.length_squared() - r2;
        let q = -(b + (ray.len * disc.sqrt()).copysign(b));
        let (t0, t1) = if q == 0.0 {
            (0.0, 0.0)
        } else {
            let (x, y) = (c / q, q * ray.inv_len2);
            if x < y { (x, y) } else { (y, x) }
        };
        if t0 > t_min && t0 < t_max {
            Some(t0)
        } else if t1 > t_min && t1 < t_max {
            Some(t1)
        } else {
            None
        }
    }

    /// Outward unit normal at a point on the surface.
    #[inline]
    pub fn normal_at(&self, p: Vec3) -> Vec3 {
        (p - self.center) / self.radius
    }
}
