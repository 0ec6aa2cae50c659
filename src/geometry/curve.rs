//! Mitsuba's `linearcurve` shape: polylines of control points, each with a radius, drawn as round tubes. A tube
//! is the volume swept by a sphere moving along the polyline while its radius changes linearly, segment by
//! segment: the convex hulls of consecutive spheres, each a cone tangent to its two spheres, meeting in
//! spherical joints. Each segment is a primitive of its own for the acceleration structures, made of its cone
//! and its second sphere (and its first one at the start of a curve), so that a joint belongs to the segment
//! it ends, as in Embree's round linear curves, through which Mitsuba traces them (a joint's hits report the
//! earlier segment at `v` = 1 there).
//!
//! As there, a segment is hit only where a ray enters it: a ray starting inside a tube does not see its wall.
//! The hit's curve parameter `v` is that of the sphere touching the surface there (its centre on the axis at
//! `v`), so that the normal is the direction from that centre to the hit.

use super::{Aabb, Ray, ShapeKind, ShapePrimitive, Vec3};

/// A set of linear curves in the world.
#[derive(Clone, Debug, Default)]
pub struct LinearCurves {
    /// Control points: position (world space) and radius.
    points: Vec<[f32; 4]>,
    /// Each segment's first control point (the second is the next one).
    segments: Vec<u32>,
}

/// What a hit on a segment looks like to shading.
#[derive(Clone, Copy, Debug)]
pub struct CurvePoint {
    /// Outward unit normal.
    pub normal: Vec3,
    /// Mitsuba's texture coordinates: the angle about the axis over 2π, and the position along all of the
    /// shape's segments (segment index plus the curve parameter, over the segment count).
    pub uv: glam::Vec2,
    /// Derivative of the position along `u`.
    pub dpdu: Vec3,
    /// Derivative of the position along `v`.
    pub dpdv: Vec3,
}

impl LinearCurves {
    /// Curves from their control points (position and radius), each curve at least two points long; `curves`
    /// gives each curve's first point, in increasing order.
    pub fn new(points: Vec<[f32; 4]>, curves: &[usize]) -> Result<Self, String> {
        if let Some(p) = points.iter().position(|p| !p.iter().all(|v| v.is_finite()) || p[3] < 0.0) {
            return Err(format!("control point {} is not finite or has a negative radius", p + 1));
        }
        let mut segments = Vec::new();
        for (k, &first) in curves.iter().enumerate() {
            let end = curves.get(k + 1).copied().unwrap_or(points.len());
            if end < first + 2 {
                return Err(format!("curve {} has fewer than two control points", k + 1));
            }
            segments.extend((first..end - 1).map(|i| i as u32));
        }
        if segments.is_empty() {
            return Err("no curves".into());
        }
        Ok(LinearCurves { points, segments })
    }

    /// Bounds of all of the curves.
    pub fn all_bounds(&self) -> Aabb {
        (0..self.segments.len() as u32).fold(Aabb::EMPTY, |b, s| b.union(&self.bounds(s)))
    }

    /// Number of segments.
    pub fn segment_count(&self) -> usize {
        self.segments.len()
    }

    /// The two control points of segment `s`, as centres (f64) and radii.
    fn ends(&self, s: u32) -> ([f64; 3], f64, [f64; 3], f64) {
        let i = self.segments[s as usize] as usize;
        let (a, b) = (self.points[i], self.points[i + 1]);
        let v = |p: [f32; 4]| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
        (v(a), f64::from(a[3]), v(b), f64::from(b[3]))
    }

    /// The segments as primitives of curve set `curves`.
    pub fn primitives(&self, curves: u32) -> Vec<ShapePrimitive> {
        (0..self.segments.len() as u32)
            .map(|segment| ShapePrimitive {
                bounds: self.bounds(segment),
                kind: ShapeKind::Segment { curves, segment },
            })
            .collect()
    }

    /// Whether segment `s` is the first of its curve (so that its first sphere is its own).
    fn starts_curve(&self, s: u32) -> bool {
        let i = self.segments[s as usize];
        s == 0 || self.segments[s as usize - 1] + 1 != i
    }

    /// Bounds of segment `s`: the boxes of its two end spheres, padded for rounding.
    pub fn bounds(&self, s: u32) -> Aabb {
        let i = self.segments[s as usize] as usize;
        let sphere = |p: [f32; 4]| {
            let c = Vec3::new(p[0], p[1], p[2]);
            Aabb { min: c - Vec3::splat(p[3]), max: c + Vec3::splat(p[3]) }
        };
        let b = sphere(self.points[i]).union(&sphere(self.points[i + 1]));
        b.grown(b.extent() * 1e-5 + b.min.abs().max(b.max.abs()) * (16.0 * f32::EPSILON))
    }

    /// Where `ray` enters segment `s`, as `(t, v)` with `t` in `(t_min, t_max)` and `v` the curve parameter
    /// of the touching sphere; `None` when it does not, or enters at or before `t_min` (starts inside). The
    /// entry is the nearest of the entries into the segment's spheres and into its cone: the segment is
    /// convex (the hull of its two spheres, cut where its cone meets the first one, which belongs to the
    /// segment before), and each of its pieces lies within it.
    pub fn intersect(&self, s: u32, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        let (a, ra, b, rb) = self.ends(s);
        let o = [f64::from(ray.origin.x), f64::from(ray.origin.y), f64::from(ray.origin.z)];
        let d = [f64::from(ray.dir.x), f64::from(ray.dir.y), f64::from(ray.dir.z)];
        let (t, v) = enter_round_cone(o, d, a, ra, b, rb, self.starts_curve(s))?;
        let t = t as f32;
        (t > t_min && t < t_max).then_some((t, v as f32))
    }

    /// The surface at a hit of segment `s` at world point `p` with curve parameter `v`.
    pub fn surface(&self, s: u32, p: Vec3, v: f32) -> CurvePoint {
        let i = self.segments[s as usize] as usize;
        let (c0, c1) = (self.points[i], self.points[i + 1]);
        let (p0, p1) = (Vec3::new(c0[0], c0[1], c0[2]), Vec3::new(c1[0], c1[1], c1[2]));
        let axis = (p1 - p0).normalize_or(Vec3::Z);
        // Mitsuba's frame about the axis: the rotation axis the part of +z across it (y where the axis is z).
        let guide = Vec3::Z;
        let rot =
            if guide.dot(axis).abs() == 1.0 { Vec3::Y } else { (guide - axis * axis.dot(guide)).normalize_or(Vec3::Y) };
        let rad = rot.cross(axis);
        let centre = p0 * (1.0 - v) + p1 * v;
        let normal = (p - centre).normalize_or(rad);
        let mut u = rot.dot(normal).atan2(rad.dot(normal));
        if u < 0.0 {
            u += std::f32::consts::TAU;
        }
        let segments = self.segments.len() as f32;
        CurvePoint {
            normal,
            uv: glam::Vec2::new(u / std::f32::consts::TAU, (v + s as f32) / segments),
            dpdu: axis.cross(p - centre) * std::f32::consts::TAU,
            dpdv: ((p1 - p0) + normal * (c1[3] - c0[3])) * segments,
        }
    }

    /// The largest coordinate or radius of segment `s`'s control points, for the hit point's error bound.
    pub fn magnitude(&self, s: u32) -> f32 {
        let i = self.segments[s as usize] as usize;
        let m = |p: [f32; 4]| p.iter().fold(0f32, |m, v| m.max(v.abs()));
        m(self.points[i]).max(m(self.points[i + 1]))
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Where the line `o + t d` enters the sphere of centre `c` and radius `r`.
fn enter_sphere(o: [f64; 3], d: [f64; 3], c: [f64; 3], r: f64) -> Option<f64> {
    let f = sub(o, c);
    let (a, b) = (dot(d, d), dot(f, d));
    // The discriminant from the offset perpendicular to the line, without cancelling two large squares
    // (Haines, Günther and Akenine-Möller, Ray Tracing Gems, ch. 7).
    let l = sub(f, [d[0] * b / a, d[1] * b / a, d[2] * b / a]);
    let disc = r * r - dot(l, l);
    (disc >= 0.0).then(|| (-b - (a * disc).sqrt()) / a)
}

/// Where the line `o + t d` enters the convex hull of the spheres `(a, ra)` and `(b, rb)`, with the curve
/// parameter of the sphere touching the surface there; the first sphere counts only when `with_start` (else
/// the hull is cut where the cone meets it).
fn enter_round_cone(
    o: [f64; 3],
    d: [f64; 3],
    a: [f64; 3],
    ra: f64,
    b: [f64; 3],
    rb: f64,
    with_start: bool,
) -> Option<(f64, f64)> {
    let w = sub(b, a);
    let len = dot(w, w).sqrt();
    let start = if with_start { enter_sphere(o, d, a, ra).map(|t| (t, 0.0)) } else { None };
    let caps = [start, enter_sphere(o, d, b, rb).map(|t| (t, 1.0))];
    let mut best: Option<(f64, f64)> = None;
    for h in caps.into_iter().flatten() {
        if best.is_none_or(|b| h.0 < b.0) {
            best = Some(h);
        }
    }
    // One sphere inside the other: the hull is the larger sphere (if it is the segment's).
    if len <= (ra - rb).abs() {
        return if ra >= rb { caps[0] } else { caps[1] };
    }
    // The cone in the plane through the axis: points (x along the axis from a, ρ from it) with
    // x·k + ρ·c = ra, k = sin φ = (ra − rb)/len and c = cos φ; its part between the circles where it touches
    // the spheres, x in [ra·k, len + rb·k].
    let axis = [w[0] / len, w[1] / len, w[2] / len];
    let (k, c2) = ((ra - rb) / len, 1.0 - ((ra - rb) / len).powi(2));
    let f = sub(o, a);
    let (x0, x1) = (dot(f, axis), dot(d, axis));
    // ρ² = |f + t d|² − x², and c²·ρ² = (ra − k x)², a quadratic A t² + 2 B t + C = 0.
    let (ff, fd, dd) = (dot(f, f), dot(f, d), dot(d, d));
    let qa = c2 * (dd - x1 * x1) - k * k * x1 * x1;
    let qb = c2 * (fd - x0 * x1) + k * x1 * (ra - k * x0);
    let qc = c2 * (ff - x0 * x0) - (ra - k * x0).powi(2);
    let disc = qb * qb - qa * qc;
    if qa != 0.0 && disc >= 0.0 {
        let root = disc.sqrt();
        for t in [(-qb - root) / qa, (-qb + root) / qa] {
            let x = x0 + t * x1;
            // On the cone's nappe that touches the spheres, between the circles, and entering it (the
            // direction against the normal, whose axial part is k and radial part c).
            if ra - k * x < 0.0 || x < ra * k || x > len + rb * k {
                continue;
            }
            let p = [f[0] + t * d[0], f[1] + t * d[1], f[2] + t * d[2]];
            let radial = sub(p, [axis[0] * x, axis[1] * x, axis[2] * x]);
            let rho = dot(radial, radial).sqrt();
            if rho == 0.0 {
                continue;
            }
            let inward = k * x1 + c2.sqrt() * dot(radial, d) / rho;
            if inward >= 0.0 {
                continue;
            }
            let v = (x - ra * k) / (len * c2);
            if best.is_none_or(|b| t < b.0) {
                best = Some((t, v.clamp(0.0, 1.0)));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(points: &[[f32; 4]]) -> LinearCurves {
        LinearCurves::new(points.to_vec(), &[0]).unwrap()
    }

    #[test]
    fn a_tube_of_constant_radius_is_a_capsule() {
        let c = curve(&[[0.0, 0.0, 0.0, 0.5], [4.0, 0.0, 0.0, 0.5]]);
        // Across the middle: the wall at radius 0.5, v = 0.5, normal up.
        let ray = Ray::new(Vec3::new(2.0, 3.0, 0.0), Vec3::NEG_Y);
        let (t, v) = c.intersect(0, &ray, 0.0, f32::INFINITY).unwrap();
        assert!((t - 2.5).abs() < 1e-5 && (v - 0.5).abs() < 1e-5, "{t} {v}");
        let s = c.surface(0, ray.at(t), v);
        assert!(s.normal.abs_diff_eq(Vec3::Y, 1e-5), "{}", s.normal);
        // Along the axis: the cap at −0.5.
        let ray = Ray::new(Vec3::new(-3.0, 0.0, 0.0), Vec3::X);
        let (t, v) = c.intersect(0, &ray, 0.0, f32::INFINITY).unwrap();
        assert!((t - 2.5).abs() < 1e-5 && v == 0.0, "{t} {v}");
        // From inside: nothing (the wall is seen only from outside).
        let ray = Ray::new(Vec3::new(1.0, 0.0, 0.0), Vec3::Y);
        assert_eq!(c.intersect(0, &ray, 0.0, f32::INFINITY), None);
        // Beside it, and stopping short of it.
        assert_eq!(c.intersect(0, &Ray::new(Vec3::new(2.0, 3.0, 0.6), Vec3::NEG_Y), 0.0, f32::INFINITY), None);
        assert_eq!(c.intersect(0, &Ray::new(Vec3::new(2.0, 3.0, 0.0), Vec3::NEG_Y), 0.0, 2.4), None);
    }

    #[test]
    fn a_tapered_tube_is_the_hull_of_its_end_spheres() {
        // Radius 1 at the origin to 0.25 at x = 3: every hit lies on the hull of the two spheres, at the
        // distance from the touching sphere's centre equal to its radius, and the normal points from it.
        let (ra, rb) = (1.0f32, 0.25f32);
        let c = curve(&[[0.0, 0.0, 0.0, ra], [3.0, 0.0, 0.0, rb]]);
        let mut next = crate::geometry::test_uniform(5);
        let mut hits = 0;
        for _ in 0..2000 {
            let o = Vec3::new(next() * 6.0, next() * 6.0, next() * 6.0);
            let aim = Vec3::new(1.5 + next() * 2.0, next(), next());
            let ray = Ray::new(o, aim - o);
            let Some((t, v)) = c.intersect(0, &ray, 0.0, f32::INFINITY) else { continue };
            hits += 1;
            let p = ray.at(t);
            let centre = Vec3::new(3.0 * v, 0.0, 0.0);
            let r = ra + (rb - ra) * v;
            assert!(((p - centre).length() - r).abs() < 1e-4, "off the touching sphere at v {v}");
            let n = c.surface(0, p, v).normal;
            assert!(n.dot(ray.dir) < 0.0, "entering");
            // Nothing of the hull lies outside the tangent plane there.
            for q in [Vec3::new(-ra, 0.0, 0.0), Vec3::new(3.0 + rb, 0.0, 0.0), Vec3::new(0.0, ra, 0.0)] {
                assert!(n.dot(q - p) < 1e-4, "a point of the hull beyond the tangent plane");
            }
        }
        assert!(hits > 500, "{hits}");
    }

    #[test]
    fn curves_are_read_into_segments_and_bad_ones_refused() {
        let pts = vec![
            [0.0, 0.0, 0.0, 0.1],
            [1.0, 0.0, 0.0, 0.1],
            [2.0, 0.0, 0.0, 0.1],
            [0.0, 5.0, 0.0, 0.2],
            [1.0, 5.0, 0.0, 0.2],
        ];
        let c = LinearCurves::new(pts.clone(), &[0, 3]).unwrap();
        assert_eq!(c.segment_count(), 3);
        assert!(c.bounds(2).contains_point(Vec3::new(0.5, 5.2, 0.0)));
        assert!(LinearCurves::new(pts.clone(), &[0, 4]).unwrap_err().contains("fewer than two"));
        let mut bad = pts;
        bad[1][3] = -1.0;
        assert!(LinearCurves::new(bad, &[0]).unwrap_err().contains("negative radius"));
    }
}
