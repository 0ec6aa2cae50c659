//! The ray kinds of the adversarial suite: a ray is a few numbers (a kind, a primitive and feature to build it
//! around, free parameters) turned into a ray of the scene at hand.

use super::scenes::v;
use proptest::prelude::*;
use raylab::geometry::{Aabb, Ray, SupportedRange, Vec3};
use raylab::scene::Geometry;

/// A ray as drawn: its kind, the primitive and feature it is built around, three free parameters, which
/// direction components to zero (and with which sign), and the power of two its direction is scaled by.
#[derive(Clone, Copy, Debug)]
pub struct RaySpec {
    pub kind: u8,
    pub prim: u16,
    pub feature: u8,
    pub a: f32,
    pub b: f32,
    pub c: f32,
    pub zero: u8,
    pub dir_exp: i8,
}

pub const RAY_KINDS: u8 = 11;

pub fn ray_spec() -> impl Strategy<Value = RaySpec> {
    (0..RAY_KINDS, any::<u16>(), any::<u8>(), -1f32..1.0, -1f32..1.0, -1f32..1.0, any::<u8>(), -20i8..=20).prop_map(
        |(kind, prim, feature, a, b, c, zero, dir_exp)| RaySpec { kind, prim, feature, a, b, c, zero, dir_exp },
    )
}

/// A unit vector from three parameters in `[-1, 1]` (the x axis when they are all near zero).
pub fn unit(a: f32, b: f32, c: f32) -> Vec3 {
    v(a, b + 0.31 * a, c - 0.17 * b).normalize_or(Vec3::X)
}

/// A point on primitive `i`: a vertex (or a sphere's extreme point), a point on an edge (or the silhouette seen
/// along `view`), the centroid (or centre), a point inside, or a corner of the primitive's box.
pub fn feature_point(g: &Geometry, i: usize, feature: u8, a: f32, b: f32, view: Vec3) -> Vec3 {
    let ns = g.spheres.len();
    if i < ns {
        let s = g.spheres[i];
        let k = usize::from(feature / 5) % 3;
        match feature % 5 {
            0 => {
                let mut e = Vec3::ZERO;
                e[k] = if a < 0.0 { -1.0 } else { 1.0 };
                s.center + e * s.radius
            }
            1 => {
                let side = view.any_orthonormal_vector();
                let side = (side * a.cos() + view.cross(side) * a.sin()).normalize_or(side);
                s.center + side * (s.radius * (1.0 + b * 1e-6))
            }
            2 => s.center,
            3 => s.center + unit(a, b, a * b) * (s.radius * b.abs()),
            _ => {
                let bb = s.bounds();
                v(if a < 0.0 { bb.min.x } else { bb.max.x }, if b < 0.0 { bb.min.y } else { bb.max.y }, bb.center().z)
            }
        }
    } else {
        let t = g.triangles[i - ns];
        let k = usize::from(feature / 5) % 3;
        match feature % 5 {
            0 => t.v[k],
            1 => t.v[k] + (t.v[(k + 1) % 3] - t.v[k]) * a.abs(),
            2 => (t.v[0] + t.v[1] + t.v[2]) * (1.0 / 3.0),
            3 => {
                let (u, w) = (a.abs(), b.abs());
                let (u, w) = if u + w > 1.0 { (1.0 - u, 1.0 - w) } else { (u, w) };
                t.v[0] + (t.v[1] - t.v[0]) * u + (t.v[2] - t.v[0]) * w
            }
            _ => {
                let bb = t.bounds();
                v(if a < 0.0 { bb.min.x } else { bb.max.x }, bb.center().y, if b < 0.0 { bb.min.z } else { bb.max.z })
            }
        }
    }
}

/// Tiny and subnormal magnitudes for direction components.
pub const TINY: [f32; 6] = [1e-30, 1e-38, 1e-40, 9.8e-45, 1.4e-45, 2.9e-39];

/// The ray a spec describes in scene `g` (bounds `bb`), with `planes` the kd-tree's and grid's planes; `None`
/// when it degenerates (a zero direction) or leaves the supported range.
pub fn make_ray(g: &Geometry, bb: &Aabb, planes: &[(usize, f32)], s: &RaySpec) -> Option<Ray> {
    let n = g.primitive_count();
    let diag = bb.extent().length().max(f32::MIN_POSITIVE);
    let centre = bb.center();
    let i = usize::from(s.prim) % n.max(1);
    let u = unit(s.a, s.b, s.c);
    let (o, mut d) = match s.kind {
        // Random.
        0 => (centre + v(s.a, s.b, s.c) * diag, unit(s.b, s.c, s.a)),
        // Aimed at a feature from nearby.
        1 => {
            let p = feature_point(g, i, s.feature, s.a, s.b, u);
            let o = p + u * (diag * (0.05 + 2.0 * s.c.abs()));
            (o, p - o)
        }
        // Axis-aligned, at coordinates of a primitive's bounds or vertices.
        2 => {
            let axis = usize::from(s.feature) % 3;
            let p = feature_point(g, i, s.feature / 3, s.a, s.b, u);
            let mut o = p;
            o[axis] = if s.c < 0.0 { bb.min[axis] - diag } else { bb.max[axis] + diag };
            let mut d = Vec3::ZERO;
            d[axis] = if s.c < 0.0 { 1.0 } else { -1.0 };
            (o, d)
        }
        // Lying in a split or cell plane.
        3 => {
            let (axis, pos) = *planes.get(usize::from(s.prim) % planes.len().max(1))?;
            let mut o = centre + v(s.a, s.b, s.c) * diag;
            o[axis] = pos;
            let mut d = unit(s.c, s.a, s.b);
            d[axis] = 0.0;
            (o, d)
        }
        // Starting on a surface (at a vertex, on an edge, at the centroid, inside a face; or at a corner of a
        // primitive's box), either way.
        4 => (feature_point(g, i, s.feature, s.a, s.b, u), unit(s.c, s.b, s.a)),
        // Starting inside a sphere (at its centre or off it).
        5 => {
            let sp = *g.spheres.get(i % g.spheres.len().max(1))?;
            let o =
                if s.feature.is_multiple_of(2) { sp.center } else { sp.center + u * (sp.radius * 0.999 * s.a.abs()) };
            (o, unit(s.b, s.c, s.a))
        }
        // Tiny and subnormal direction components.
        6 => {
            let p = feature_point(g, i, s.feature, s.a, s.b, u);
            let o = p + u * diag;
            let mut d = p - o;
            let k = usize::from(s.feature) % 3;
            let tiny = TINY[usize::from(s.zero) % TINY.len()];
            d[k] = if s.zero & 0x40 != 0 { -tiny } else { tiny } * d.abs().max_element();
            if s.zero & 0x80 != 0 {
                d[(k + 1) % 3] = -d[k];
            }
            (o, d)
        }
        // From far away (a thousand to ten million times the scene's size), aimed at a feature.
        7 => {
            let p = feature_point(g, i, s.feature, s.a, s.b, u);
            let far = 10f32.powf(3.0 + 4.0 * s.c.abs()).min(2f32.powi(61) / diag.max(1.0));
            let o = p - u * (diag * far);
            (o, p - o)
        }
        // Grazing: a sphere's silhouette, or a triangle's edge at a small angle to its plane.
        8 => {
            let p = feature_point(g, i, 1, s.a, s.b, u);
            if i < g.spheres.len() {
                (p - u * diag, u)
            } else {
                let t = g.triangles[i - g.spheres.len()];
                let along = (t.v[1] - t.v[0]).normalize_or(Vec3::X);
                let d = along + t.normal() * (s.c * 1e-3);
                (p - d * diag, d)
            }
        }
        // Along an edge's line (in the plane of the triangles sharing it), or through a sphere's centre along a
        // lattice axis.
        9 => {
            if i < g.spheres.len() {
                let sp = g.spheres[i];
                let mut d = Vec3::ZERO;
                d[usize::from(s.feature) % 3] = 1.0;
                (sp.center - d * diag, d)
            } else {
                let t = g.triangles[i - g.spheres.len()];
                let k = usize::from(s.feature) % 3;
                let e = t.v[(k + 1) % 3] - t.v[k];
                (t.v[k] - e * (1.0 + 3.0 * s.a.abs()), e)
            }
        }
        // Across the whole scene through a feature, for long peeling sequences.
        _ => {
            let p = feature_point(g, i, s.feature, s.a, s.b, u);
            let o = p + u * (diag * 1.5);
            (o, p - o)
        }
    };
    // Zero some components (kinds 2 and 3 set their own), with either sign.
    if s.kind != 2 && s.kind != 3 && s.kind != 6 && s.zero >> 6 == 0 {
        for k in 0..3 {
            if s.zero & (1 << k) != 0 && d.cmpne(Vec3::ZERO).bitmask().count_ones() > 1 {
                d[k] = if s.zero & (8 << k) != 0 { -0.0 } else { 0.0 };
            }
        }
    }
    if s.kind == 2 || s.kind == 3 {
        for k in 0..3 {
            if d[k] == 0.0 && s.zero & (8 << k) != 0 {
                d[k] = -0.0;
            }
        }
    }
    // Scale the direction by a power of two (exact): its largest component to `2^dir_exp`.
    let m = d.abs().max_element();
    if !(m >= SupportedRange::MIN_EXTENT && m.is_finite() && o.is_finite()) {
        return None;
    }
    let e = i32::from(s.dir_exp) - m.log2().floor() as i32;
    d = d * 2f32.powi(e / 2) * 2f32.powi(e - e / 2);
    if o.abs().max_element() > 4.0 * SupportedRange::MAX_COORD {
        return None;
    }
    Some(Ray::new(o, d))
}
