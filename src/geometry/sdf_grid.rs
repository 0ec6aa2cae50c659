//! Mitsuba's `sdfgrid` shape: a signed distance function sampled at the corners of a regular grid spanning the
//! unit cube of the shape's local frame, its surface the zero set of the trilinear interpolant (negative
//! inside). Each voxel the surface passes through is a primitive of its own for the acceleration structures.
//!
//! A ray meets a voxel's surface where a cubic in the ray parameter vanishes (Hansson-Söderlund, Evans and
//! Akenine-Möller, "Ray Tracing of Signed Distance Function Grids", JCGT 11(3), 2022); the first root in the
//! voxel is isolated between the cubic's turning points and refined by bracketing (Marmitt, Kleer, Wald and
//! Friedrich, "Fast and Accurate Ray-Voxel Intersection Techniques for Iso-Surface Ray Tracing", VMV 2004), as
//! Mitsuba's `sdfgrid` does. Normals are the interpolant's gradient (`analytic`), or by default the gradients
//! of the eight voxels around the hit blended trilinearly, which is continuous across voxels (`smooth`, the
//! same paper's section 5).
//!
//! Mitsuba pairs the grid's axes with its tensor's (z, y, x) order when it sizes voxels, which is the same
//! for the cubic grids it is used with; here every axis has its own resolution.

use super::{Aabb, Ray, ShapeKind, ShapePrimitive, Vec3};
use glam::{Affine3A, Mat3A};
use std::sync::Arc;

/// A signed distance grid placed in the world.
#[derive(Clone, Debug)]
pub struct SdfGrid {
    /// Samples along x, y and z (at least 2 each): the corners of `res − 1` voxels per axis.
    res: [u32; 3],
    /// The samples, x fastest, then y, then z.
    values: Arc<[f32]>,
    /// Local frame (the grid spans the unit cube) to world.
    to_world: Affine3A,
    /// The grid's own coordinates, in which voxel `(i, j, k)` is the cube `[i, i+1] × [j, j+1] × [k, k+1]`, to
    /// world.
    grid_to_world: Affine3A,
    /// Its inverse.
    to_grid: Affine3A,
    /// The longest edge of a voxel in the world.
    voxel_extent: f32,
    /// Takes a gradient in the grid's coordinates to a world normal (the inverse transpose of the linear
    /// part of grid-to-world).
    normal_to_world: Mat3A,
    /// Shading normals blended across voxels (`smooth`) rather than the voxel's own gradient (`analytic`).
    smooth: bool,
}

/// Most refinement steps of a root.
const MAX_STEPS: u32 = 50;

/// The root's bracket is refined until it is this narrow in voxel units.
const BRACKET: f32 = 1e-6;

impl SdfGrid {
    /// A grid of `res` samples (x fastest) under `to_world`, or why not.
    pub fn new(res: [usize; 3], values: Arc<[f32]>, to_world: Affine3A, smooth: bool) -> Result<Self, String> {
        if res.iter().any(|&r| r < 2) {
            return Err(format!(
                "an SDF grid needs at least 2 samples per axis, not {} × {} × {}",
                res[0], res[1], res[2]
            ));
        }
        let count = res[0].checked_mul(res[1]).and_then(|n| n.checked_mul(res[2]));
        if res.iter().any(|&r| r > u32::MAX as usize / 4) || count != Some(values.len()) {
            return Err("the SDF grid's values do not match its resolution".into());
        }
        let det = to_world.matrix3.determinant();
        if !(det.is_finite() && det.abs() > 1e-30) {
            return Err("the SDF grid's to_world is not invertible".into());
        }
        let cells = Vec3::new((res[0] - 1) as f32, (res[1] - 1) as f32, (res[2] - 1) as f32);
        let grid_to_world = to_world * Affine3A::from_scale((Vec3::ONE / cells).into());
        let m = grid_to_world.matrix3;
        Ok(SdfGrid {
            res: [res[0] as u32, res[1] as u32, res[2] as u32],
            values,
            to_world,
            grid_to_world,
            to_grid: grid_to_world.inverse(),
            voxel_extent: m.x_axis.length().max(m.y_axis.length()).max(m.z_axis.length()),
            normal_to_world: grid_to_world.matrix3.inverse().transpose(),
            smooth,
        })
    }

    /// Sample `(x, y, z)`.
    #[inline]
    fn sample(&self, x: u32, y: u32, z: u32) -> f32 {
        let [rx, ry, _] = self.res;
        self.values[((z as usize * ry as usize) + y as usize) * rx as usize + x as usize]
    }

    /// The eight samples of voxel `c`, corner `i` at offset `(i & 1, (i >> 1) & 1, i >> 2)`.
    fn corners(&self, c: [u32; 3]) -> [f32; 8] {
        std::array::from_fn(|i| {
            self.sample(c[0] + (i as u32 & 1), c[1] + ((i as u32 >> 1) & 1), c[2] + (i as u32 >> 2))
        })
    }

    /// Whether the surface passes through voxel `c` (its eight samples are not all of one sign).
    fn occupied(&self, c: [u32; 3]) -> bool {
        let f = self.corners(c);
        !(f.iter().all(|&v| v > 0.0) || f.iter().all(|&v| v < 0.0))
    }

    /// Every voxel's lowest corner, x fastest.
    fn cells(&self) -> impl Iterator<Item = [u32; 3]> {
        let [rx, ry, rz] = self.res;
        (0..rz - 1).flat_map(move |z| (0..ry - 1).flat_map(move |y| (0..rx - 1).map(move |x| [x, y, z])))
    }

    /// The index of voxel `c` among all of the grid's voxels, x fastest.
    pub fn cell_index(&self, c: [u32; 3]) -> u32 {
        let [rx, ry, _] = self.res;
        c[0] + (rx - 1) * (c[1] + (ry - 1) * c[2])
    }

    /// How many voxels the surface passes through (the length of [`SdfGrid::voxels`]).
    pub fn voxel_count(&self) -> usize {
        self.cells().filter(|&c| self.occupied(c)).count()
    }

    /// The voxels the surface passes through (not all eight samples of one sign), with their world bounds:
    /// the voxel's cube taken to the world and padded for rounding, since a hit lies within its voxel.
    pub fn voxels(&self, grid: u32) -> Vec<ShapePrimitive> {
        self.cells()
            .filter(|&c| self.occupied(c))
            .map(|cell| ShapePrimitive { bounds: self.cell_bounds(cell), kind: ShapeKind::Voxel { grid, cell } })
            .collect()
    }

    /// World bounds of the whole grid.
    pub fn bounds(&self) -> Aabb {
        let to_world = self.to_world;
        (0..8).fold(Aabb::EMPTY, |b, i| {
            let corner = Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32);
            b.grow(to_world.transform_point3a(corner))
        })
    }

    /// World bounds of voxel `c`.
    fn cell_bounds(&self, c: [u32; 3]) -> Aabb {
        let grid_to_world = self.grid_to_world;
        let lo = Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
        let b = (0..8).fold(Aabb::EMPTY, |b, i| {
            let corner = lo + Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32);
            b.grow(grid_to_world.transform_point3a(corner))
        });
        // The transforms and the root round by a few ulps of the coordinates; a hundred-thousandth of the
        // voxel more than covers it.
        let pad = b.extent() * 1e-5 + b.min.abs().max(b.max.abs()) * (16.0 * f32::EPSILON);
        b.grown(pad)
    }

    /// The first hit of `ray` with the surface in voxel `c` with `t` in `(t_min, t_max)`. The root is searched
    /// from where the ray enters the voxel (or from `t_min`, if later) to where it leaves, so the `t` found
    /// does not depend on `t_max`.
    pub fn intersect(&self, c: [u32; 3], ray: &Ray, t_min: f32, t_max: f32) -> Option<f32> {
        let lo = Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
        // The ray in the voxel's coordinates (its cube [0, 1]³), with the same parameter t.
        let o = self.to_grid.transform_point3a(ray.origin) - lo;
        let d = self.to_grid.transform_vector3a(ray.dir);
        // Axis by axis, so that a ray in a face's plane (a zero component) neither makes a NaN nor leaves it.
        let (mut near, mut far) = (f32::NEG_INFINITY, f32::INFINITY);
        for k in 0..3 {
            if d[k] == 0.0 {
                if !(0.0..=1.0).contains(&o[k]) {
                    return None;
                }
                continue;
            }
            let (a, b) = (-o[k] / d[k], (1.0 - o[k]) / d[k]);
            near = near.max(a.min(b));
            far = far.min(a.max(b));
        }
        let t0 = near.max(t_min);
        if t0 >= far {
            return None;
        }
        let f = self.corners(c);
        let poly = Cubic::along(&f, o + d * t0, d);
        let s = poly.first_root(far - t0, d.length())?;
        let t = t0 + s;
        (t > t_min && t < t_max).then_some(t)
    }

    /// The grid's value at grid coordinates `g` (trilinear, clamped to the grid as Mitsuba's texture lookup).
    fn value(&self, g: Vec3) -> f32 {
        let hi = Vec3::new((self.res[0] - 1) as f32, (self.res[1] - 1) as f32, (self.res[2] - 1) as f32);
        let g = g.clamp(Vec3::ZERO, hi);
        let base = g.floor().min(hi - Vec3::ONE);
        let w = g - base;
        let f = self.corners([base.x as u32, base.y as u32, base.z as u32]);
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let plane = |k: usize| lerp(lerp(f[k], f[k + 1], w.x), lerp(f[k + 2], f[k + 3], w.x), w.y);
        lerp(plane(0), plane(4), w.z)
    }

    /// The gradient at grid point `g` of voxel `v`'s interpolant (its differences across the voxel, at `g`'s
    /// other two coordinates), in grid coordinates.
    fn voxel_gradient(&self, g: Vec3, v: Vec3) -> Vec3 {
        let along = |axis: usize| {
            let (mut a, mut b) = (g, g);
            a[axis] = v[axis] + 1.0;
            b[axis] = v[axis];
            self.value(a) - self.value(b)
        };
        Vec3::new(along(0), along(1), along(2))
    }

    /// The geometric normal and the shading normal, unit length, at world point `p` on the surface.
    pub fn normals(&self, p: Vec3) -> (Vec3, Vec3) {
        let g = self.to_grid.transform_point3a(p);
        let hi = Vec3::new((self.res[0] - 2) as f32, (self.res[1] - 2) as f32, (self.res[2] - 2) as f32);
        let voxel = g.floor().clamp(Vec3::ZERO, hi);
        let ng = self.world_normal(self.voxel_gradient(g, voxel));
        let ns = if self.smooth { self.world_normal(self.smooth_gradient(g)) } else { ng };
        (ng, if ns == Vec3::ZERO { ng } else { ns })
    }

    /// A gradient in grid coordinates as a unit world normal (zero if it is zero).
    fn world_normal(&self, grad: Vec3) -> Vec3 {
        (self.normal_to_world * grad).normalize_or_zero()
    }

    /// The unit gradients of the eight voxels sharing the sample nearest `g`, blended trilinearly by `g`'s
    /// position between their centres; voxels beyond the grid's low faces are left out, as Mitsuba does.
    fn smooth_gradient(&self, g: Vec3) -> Vec3 {
        let nearest = g.round();
        let first = nearest - Vec3::ONE;
        let mut w = g - nearest + Vec3::splat(0.5);
        let valid = |i: usize| {
            let v = first + Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32);
            v.min_element() >= 0.0
        };
        let ok: [bool; 8] = std::array::from_fn(valid);
        // An axis whose lower (upper) four voxels are all outside takes its weight from the other side.
        for axis in 0..3 {
            let bit = 1 << axis;
            if (0..8).filter(|i| i & bit == 0).all(|i| !ok[i]) {
                w[axis] = 1.0;
            }
            if (0..8).filter(|i| i & bit != 0).all(|i| !ok[i]) {
                w[axis] = 0.0;
            }
        }
        (0..8).fold(Vec3::ZERO, |n, i| {
            if !ok[i] {
                return n;
            }
            let v = first + Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32);
            let pick = |axis: usize, bit: usize| if i & bit != 0 { w[axis] } else { 1.0 - w[axis] };
            n + self.voxel_gradient(g, v).normalize_or_zero() * (pick(0, 1) * pick(1, 2) * pick(2, 4))
        })
    }

    /// The size of a voxel in the world (its longest edge), for the hit point's error.
    pub fn voxel_extent(&self) -> f32 {
        self.voxel_extent
    }
}

/// The trilinear interpolant along a ray in a voxel, `c0 + c1 s + c2 s² + c3 s³`.
struct Cubic {
    c: [f32; 4],
}

impl Cubic {
    /// The interpolant of corner values `f` (see [`SdfGrid::corners`]) along `o + s·d`, in voxel coordinates.
    fn along(f: &[f32; 8], o: Vec3, d: Vec3) -> Self {
        // f(x, y, z) = a + b x + c y + e z + g xy + h xz + k yz + m xyz.
        let a = f[0];
        let b = f[1] - f[0];
        let c = f[2] - f[0];
        let e = f[4] - f[0];
        let g = f[3] - f[1] - f[2] + f[0];
        let h = f[5] - f[1] - f[4] + f[0];
        let k = f[6] - f[2] - f[4] + f[0];
        let m = f[7] - f[3] - f[5] - f[6] + f[1] + f[2] + f[4] - f[0];
        let c0 = a + b * o.x + c * o.y + e * o.z + g * o.x * o.y + h * o.x * o.z + k * o.y * o.z + m * o.x * o.y * o.z;
        let c1 = b * d.x
            + c * d.y
            + e * d.z
            + g * (o.x * d.y + o.y * d.x)
            + h * (o.x * d.z + o.z * d.x)
            + k * (o.y * d.z + o.z * d.y)
            + m * (d.x * o.y * o.z + o.x * d.y * o.z + o.x * o.y * d.z);
        let c2 =
            g * d.x * d.y + h * d.x * d.z + k * d.y * d.z + m * (d.x * d.y * o.z + d.x * o.y * d.z + o.x * d.y * d.z);
        let c3 = m * d.x * d.y * d.z;
        Cubic { c: [c0, c1, c2, c3] }
    }

    #[inline]
    fn at(&self, s: f32) -> f32 {
        let [c0, c1, c2, c3] = self.c;
        ((c3 * s + c2) * s + c1) * s + c0
    }

    /// The first root in `[0, end]`: the interval is cut at the cubic's turning points, and the first piece
    /// whose ends differ in sign is refined (`speed` is the ray's length per unit of `s` in voxel units, to
    /// stop the refinement at [`BRACKET`]).
    fn first_root(&self, end: f32, speed: f32) -> Option<f32> {
        let [_, c1, c2, c3] = self.c;
        let mut cuts = [end; 2];
        let mut n = 0;
        for r in quadratic_roots(3.0 * c3, 2.0 * c2, c1).into_iter().flatten() {
            if r > 0.0 && r < end {
                cuts[n] = r;
                n += 1;
            }
        }
        let mut a = 0.0;
        for b in cuts[..n].iter().copied().chain(std::iter::once(end)) {
            let (fa, fb) = (self.at(a), self.at(b));
            if fa * fb <= 0.0 {
                return Some(self.refine(a, b, fa, fb, speed));
            }
            a = b;
        }
        None
    }

    /// A root in `[a, b]`, where the cubic changes sign, by the Illinois variant of regula falsi.
    fn refine(&self, mut a: f32, mut b: f32, mut fa: f32, mut fb: f32, speed: f32) -> f32 {
        if fa == 0.0 {
            return a;
        }
        let mut side = 0i8;
        let mut s = a;
        for _ in 0..MAX_STEPS {
            if fb == 0.0 {
                return b;
            }
            s = (a * fb - b * fa) / (fb - fa);
            if !(s >= a.min(b) && s <= a.max(b)) {
                s = 0.5 * (a + b);
            }
            let fs = self.at(s);
            if fs * fa > 0.0 {
                a = s;
                fa = fs;
                if side == -1 {
                    fb *= 0.5;
                }
                side = -1;
            } else {
                b = s;
                fb = fs;
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            }
            if (b - a).abs() * speed < BRACKET || fs == 0.0 {
                break;
            }
        }
        s
    }
}

/// The real roots of `a x² + b x + c` (one for a linear equation), in ascending order.
fn quadratic_roots(a: f32, b: f32, c: f32) -> [Option<f32>; 2] {
    if a == 0.0 {
        return [(b != 0.0).then(|| -c / b), None];
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [None, None];
    }
    // The form without cancellation (Press et al., Numerical Recipes, section 5.6).
    let q = -0.5 * (b + disc.sqrt().copysign(b));
    let (r0, r1) = (q / a, if q != 0.0 { c / q } else { -q / a });
    [Some(r0.min(r1)), Some(r0.max(r1))]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sphere of radius `r` about the unit cube's centre, sampled on `n³` points.
    fn sphere_grid(n: usize, r: f32, to_world: Affine3A, smooth: bool) -> SdfGrid {
        let mut v = Vec::with_capacity(n * n * n);
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let p = Vec3::new(x as f32, y as f32, z as f32) / (n - 1) as f32 - Vec3::splat(0.5);
                    v.push(p.length() - r);
                }
            }
        }
        SdfGrid::new([n, n, n], v.into(), to_world, smooth).unwrap()
    }

    fn cell(v: &ShapePrimitive) -> [u32; 3] {
        match v.kind {
            ShapeKind::Voxel { cell, .. } => cell,
            ShapeKind::Segment { .. } => unreachable!("a grid's primitives are voxels"),
        }
    }

    fn first_hit(g: &SdfGrid, ray: &Ray) -> Option<f32> {
        g.voxels(0).iter().filter_map(|v| g.intersect(cell(v), ray, 0.0, f32::INFINITY)).reduce(f32::min)
    }

    #[test]
    fn a_sampled_sphere_is_hit_where_the_sphere_is() {
        let to_world =
            Affine3A::from_translation(glam::Vec3::new(1.0, 2.0, 3.0)) * Affine3A::from_scale(glam::Vec3::splat(4.0));
        let g = sphere_grid(33, 0.3, to_world, true);
        let centre = Vec3::new(3.0, 4.0, 5.0);
        let mut next = crate::geometry::test_uniform(7);
        for _ in 0..200 {
            let dir = Vec3::new(next(), next(), next()).normalize();
            let aim = centre + Vec3::new(next(), next(), next()) * 0.5;
            let ray = Ray::new(aim - dir * 10.0, dir);
            let t = first_hit(&g, &ray).expect("the ray passes within 0.9 of the centre of a sphere of radius 1.2");
            let p = ray.at(t);
            // The interpolant of a distance function is within a fraction of a voxel (1/8 here) of it.
            assert!(((p - centre).length() - 1.2).abs() < 0.01, "hit at distance {}", (p - centre).length());
            let (ng, ns) = g.normals(p);
            let radial = (p - centre).normalize();
            assert!(ng.dot(radial) > 0.99 && ns.dot(radial) > 0.99, "{ng} {ns} against {radial}");
            // The root is where the interpolant vanishes.
            assert!(g.value(g.to_grid.transform_point3a(p)).abs() < 1e-4);
        }
    }

    #[test]
    fn rays_that_miss_or_stop_short_find_nothing() {
        let g = sphere_grid(9, 0.25, Affine3A::IDENTITY, false);
        let away = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::new(0.0, 0.0, -1.0));
        assert_eq!(first_hit(&g, &away), None);
        let past = Ray::new(Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 1.0));
        assert_eq!(first_hit(&g, &past), None);
        let toward = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::new(0.0, 0.0, 1.0));
        let t = first_hit(&g, &toward).unwrap();
        assert!((t - 1.25).abs() < 0.01, "{t}");
        let short = g.voxels(0).iter().filter_map(|v| g.intersect(cell(v), &toward, 0.0, t)).count();
        assert_eq!(short, 0, "t_max excludes the hit");
        // From inside, the ray meets the far side.
        let inside = Ray::new(Vec3::splat(0.5), Vec3::new(0.0, 0.0, 1.0));
        assert!((first_hit(&g, &inside).unwrap() - 0.25).abs() < 0.01);
    }

    #[test]
    fn every_voxel_the_surface_crosses_is_a_primitive_and_bounds_its_hits() {
        let rot = Affine3A::from_rotation_z(0.7) * Affine3A::from_scale(glam::Vec3::new(2.0, 1.0, 3.0));
        let g = sphere_grid(12, 0.35, rot, true);
        let voxels = g.voxels(0);
        assert!(!voxels.is_empty() && voxels.len() < 11 * 11 * 11);
        let mut next = crate::geometry::test_uniform(3);
        let mut hits = 0;
        for _ in 0..500 {
            let o = Vec3::new(next(), next(), next()) * 4.0;
            let aim = rot.transform_point3a(Vec3::new(next(), next(), next()) * 0.5 + Vec3::splat(0.5));
            let ray = Ray::new(o, aim - o);
            for v in &voxels {
                if let Some(t) = g.intersect(cell(v), &ray, 0.0, f32::INFINITY) {
                    hits += 1;
                    assert!(v.bounds.contains_point(ray.at(t)));
                }
            }
        }
        assert!(hits > 50, "{hits} hits");
    }

    #[test]
    fn quadratic_roots_are_sorted_and_linear_equations_have_one() {
        assert_eq!(quadratic_roots(1.0, -3.0, 2.0), [Some(1.0), Some(2.0)]);
        assert_eq!(quadratic_roots(0.0, 2.0, -1.0), [Some(0.5), None]);
        assert_eq!(quadratic_roots(1.0, 0.0, 1.0), [None, None]);
        assert_eq!(quadratic_roots(0.0, 0.0, 1.0), [None, None]);
    }

    #[test]
    fn bad_grids_are_refused() {
        assert!(SdfGrid::new([1, 2, 2], vec![0.0; 4].into(), Affine3A::IDENTITY, true).is_err());
        assert!(SdfGrid::new([2, 2, 2], vec![0.0; 7].into(), Affine3A::IDENTITY, true).is_err());
        assert!(SdfGrid::new([2, 2, 2], vec![0.0; 8].into(), Affine3A::from_scale(glam::Vec3::ZERO), true).is_err());
    }
}
