use super::{Ray, Vec3, robust};

/// An axis-aligned bounding box. The empty box has `min = +inf`, `max = -inf`, so growing it by anything
/// gives that thing's bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The empty box, identity of [`Aabb::union`].
    pub const EMPTY: Aabb = Aabb { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };

    /// A box from two corners (in any order).
    pub fn new(a: Vec3, b: Vec3) -> Self {
        Self { min: a.min(b), max: a.max(b) }
    }

    /// The box holding a single point.
    pub fn from_point(p: Vec3) -> Self {
        Self { min: p, max: p }
    }

    /// True when the box holds no point.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// The smallest box holding both.
    #[inline]
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    /// The smallest box holding this box and a point.
    #[inline]
    pub fn grow(&self, p: Vec3) -> Aabb {
        Aabb { min: self.min.min(p), max: self.max.max(p) }
    }

    /// The overlap of two boxes (possibly empty).
    #[inline]
    pub fn intersection(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.max(other.min), max: self.max.min(other.max) }
    }

    /// Edge lengths (zero for an empty box).
    #[inline]
    pub fn extent(&self) -> Vec3 {
        (self.max - self.min).max(Vec3::ZERO)
    }

    /// Centre point.
    #[inline]
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Surface area, the probability measure of the surface area heuristic (zero for an empty box).
    #[inline]
    pub fn surface_area(&self) -> f32 {
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Index (0, 1, 2) of the longest axis.
    pub fn largest_axis(&self) -> usize {
        let e = self.extent();
        if e.x >= e.y && e.x >= e.z {
            0
        } else if e.y >= e.z {
            1
        } else {
            2
        }
    }

    /// A box containing this one grown by `pad` (per axis) on every side in exact arithmetic: the subtraction
    /// and addition round, so each corner moves by a further `4u` of its magnitude (which also covers the
    /// rounding of the pad). Infinite corners stay infinite and NaN stays NaN.
    #[inline]
    pub fn grown(&self, pad: Vec3) -> Aabb {
        const U4: f32 = 4.0 * robust::UNIT_ROUNDOFF;
        let q = pad * (1.0 + U4);
        let ulps = |p: Vec3| p.abs().min(Vec3::splat(f32::MAX)) * U4;
        Aabb { min: self.min - (q + ulps(self.min)), max: self.max + (q + ulps(self.max)) }
    }

    /// True when `other` lies inside this box, allowing `slack` on every side.
    pub fn contains_box(&self, other: &Aabb, slack: f32) -> bool {
        other.is_empty()
            || (other.min.cmpge(self.min - Vec3::splat(slack)).all()
                && other.max.cmple(self.max + Vec3::splat(slack)).all())
    }

    /// True when the point lies inside or on the box.
    pub fn contains_point(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Robust slab test (Kay and Kajiya 1986; Williams et al. 2005; Ize 2013): `(t_enter, t_exit)`, the part of
    /// `[t_min, t_max]` where the ray may be inside the box, or `None`. `t_exit` (and the `t_max` it is clipped
    /// to) is widened by [`robust::T_SLACK`] of its magnitude, so that no primitive hit the box contains is
    /// culled by rounding, whatever the sign of the parameters (see [`robust`]); `t_enter` is the computed entry.
    ///
    /// Each slab is entered at the plane facing the ray, chosen by the sign of the reciprocal direction (so a
    /// `-0` component counts as negative). A zero component with the origin on that slab's plane gives
    /// `0 · ∞ = NaN`, which must leave the slab unconstrained (the ray lies in the plane, which the closed box
    /// contains): the possibly-NaN operand comes first in `max`/`min`, which then return the other one (SSE's
    /// `maxps`/`minps`, and `f32::max`/`min` on other targets).
    #[inline(always)]
    pub fn intersect_ray(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        let neg = ray.inv_dir.cmplt(Vec3::ZERO);
        let near = Vec3::select(neg, self.max, self.min);
        let far = Vec3::select(neg, self.min, self.max);
        let t0 = ((near - ray.origin) * ray.inv_dir).max(Vec3::splat(t_min)).max_element();
        let t1 = robust::widen_up(((far - ray.origin) * ray.inv_dir).min(Vec3::splat(t_max)).min_element());
        (t0 <= t1).then_some((t0, t1))
    }
}
