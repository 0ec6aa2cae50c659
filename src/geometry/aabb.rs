use super::{Ray, Vec3};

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

    /// Slab test (Kay and Kajiya 1986, in the branch-free form of Williams et al. 2005): the parametric
    /// interval `[t_enter, t_exit]` where the ray is inside the box, clipped to `[t_min, t_max]`, or `None`.
    /// Zero direction components give infinite reciprocals, which the min/max ordering handles; the NaN
    /// from `0 * inf` on a slab boundary is discarded by `max`/`min` keeping the other operand.
    #[inline(always)]
    pub fn intersect_ray(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        let t0 = (self.min - ray.origin) * ray.inv_dir;
        let t1 = (self.max - ray.origin) * ray.inv_dir;
        // Clamping against [t_min, t_max] in the vector (one `maxps`/`minps` each) rather than with `f32::max`,
        // whose NaN rules cost several instructions: this test is most of the traversal's work.
        let t_enter = t0.min(t1).max(Vec3::splat(t_min)).max_element();
        // Robust BVH traversal (Ize 2013): scaling the exit distance up by 2 ulps keeps rays that graze a box
        // edge from slipping between boxes through rounding.
        let t_exit = t0.max(t1).min(Vec3::splat(t_max)).min_element() * (1.0 + 2.0 * f32::EPSILON);
        (t_enter <= t_exit).then_some((t_enter, t_exit))
    }
}
