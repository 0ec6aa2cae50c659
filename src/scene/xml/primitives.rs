//! Mitsuba's analytic `disk` and `cylinder`, tessellated into triangles in object space (the shape's
//! `to_world` is applied afterwards, like any mesh's).
//!
//! raylab intersects only spheres and triangles, so these two become triangle fans and strips of
//! [`SEGMENTS`] pieces around the axis. With 256 pieces the polygon's silhouette lies within
//! 1 − cos(π/256) ≈ 7.5·10⁻⁵ of the radius of the true circle — a twentieth of a pixel for a disk a thousand
//! pixels wide — and its vertex normals interpolate the cylinder's exact ones, so shading has no facets. The
//! polygon's radius is enlarged a little (by 1.0001) so that its area equals the exact shape's: an emitting disk
//! or cylinder, sampled by the area of its triangles, sends out exactly the power Mitsuba's analytic one does.
//! Texture coordinates follow Mitsuba's parameterisations: (r, φ/2π) on the disk, (φ/2π, z) on the cylinder,
//! with a seam of duplicated vertices (at the same positions, so there is no crack) where φ wraps around.

use crate::geometry::{Mesh, Vec3};
use glam::Vec2;
use std::f32::consts::PI;

/// Pieces around the axis of a tessellated disk or cylinder.
pub const SEGMENTS: u32 = 256;

/// The unit vectors at angle `2π·i/n` around the axis, exactly repeating the first at `i = n`.
fn ring(n: u32) -> Vec<(f32, f32)> {
    (0..=n)
        .map(|i| {
            let phi = 2.0 * PI * (i % n) as f32 / n as f32;
            (phi.cos(), phi.sin())
        })
        .collect()
}

/// Mitsuba's disk: the unit disk in the z = 0 plane, facing +z, as a fan of [`SEGMENTS`] triangles.
pub fn disk() -> Mesh {
    let n = SEGMENTS;
    // Area of the regular n-gon of circumradius r: (n/2)·r²·sin(2π/n); equal to π when r is this.
    let r = (2.0 * PI / (n as f32 * (2.0 * PI / n as f32).sin())).sqrt();
    let rim = ring(n);
    let mut positions = Vec::with_capacity(2 * n as usize + 1);
    let mut uvs = Vec::with_capacity(positions.capacity());
    for (i, &(c, s)) in rim.iter().enumerate() {
        positions.push(Vec3::new(r * c, r * s, 0.0));
        uvs.push(Vec2::new(1.0, i as f32 / n as f32));
    }
    // One centre vertex per wedge, at the wedge's mean angle, so that (r, φ) interpolates without a jump.
    let mut indices = Vec::with_capacity(n as usize);
    for i in 0..n {
        let centre = positions.len() as u32;
        positions.push(Vec3::ZERO);
        uvs.push(Vec2::new(0.0, (i as f32 + 0.5) / n as f32));
        indices.push([centre, i, i + 1]);
    }
    Mesh { positions, normals: None, indices, uvs: Some(uvs), attributes: Vec::new() }
}

/// Mitsuba's `coordinate_system`: two unit vectors completing the unit `n` to a right-handed orthonormal basis
/// (Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 2017).
fn basis(n: glam::Vec3) -> (glam::Vec3, glam::Vec3) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let s = glam::Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let t = glam::Vec3::new(b, sign + n.y * n.y * a, -n.y);
    (s, t)
}

/// Mitsuba's cylinder: the open tube of `radius` around the segment `p0`–`p1` (no end caps), normals pointing
/// out, as a strip of 2·[`SEGMENTS`] triangles with smooth vertex normals. `None` when `p0 = p1` or the
/// radius is not positive.
pub fn cylinder(p0: Vec3, p1: Vec3, radius: f32) -> Option<Mesh> {
    let (p0, p1) = (glam::Vec3::from(p0), glam::Vec3::from(p1));
    let axis = p1 - p0;
    let len = axis.length();
    if !(len > 0.0 && len.is_finite() && radius > 0.0 && radius.is_finite()) {
        return None;
    }
    let (s, t) = basis(axis / len);
    let n = SEGMENTS;
    // Lateral area of the n-sided prism of circumradius r: 2n·r·sin(π/n)·len; equal to 2π·radius·len.
    let r = radius * PI / (n as f32 * (PI / n as f32).sin());
    let mut positions = Vec::with_capacity(2 * (n as usize + 1));
    let mut normals = Vec::with_capacity(positions.capacity());
    let mut uvs = Vec::with_capacity(positions.capacity());
    for (i, &(c, sn)) in ring(n).iter().enumerate() {
        let dir = s * c + t * sn;
        let u = i as f32 / n as f32;
        for (z, base) in [(0.0, p0), (1.0, p1)] {
            positions.push(Vec3::from(base + dir * r));
            normals.push(Vec3::from(dir));
            uvs.push(Vec2::new(u, z));
        }
    }
    let mut indices = Vec::with_capacity(2 * n as usize);
    for i in 0..n {
        let (a, b, c, d) = (2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1);
        // Counter-clockwise seen from outside: around the axis (s to t), then along it.
        indices.push([a, b, c]);
        indices.push([a, c, d]);
    }
    Some(Mesh { positions, normals: Some(normals), indices, uvs: Some(uvs), attributes: Vec::new() })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(m: &Mesh) -> f32 {
        (0..m.indices.len())
            .map(|i| m.triangle(i))
            .map(|t| 0.5 * (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).length())
            .sum()
    }

    #[test]
    fn disk_has_the_exact_area_and_faces_plus_z() {
        let m = disk();
        assert!((area(&m) - PI).abs() < 1e-4, "{}", area(&m));
        for i in 0..m.indices.len() {
            assert!(m.triangle(i).normal().z > 0.999, "triangle {i}");
        }
        let r = m.positions.iter().map(|p| p.length()).fold(0f32, f32::max);
        assert!(r > 1.0 && r < 1.0002, "{r}");
    }

    #[test]
    fn cylinder_has_the_exact_area_and_faces_out() {
        let (p0, p1) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.5, 4.0));
        let m = cylinder(p0, p1, 0.3).unwrap();
        let len = (p1 - p0).length();
        assert!((area(&m) - 2.0 * PI * 0.3 * len).abs() < 1e-4 * area(&m));
        let (a, d) = (glam::Vec3::from(p0), glam::Vec3::from(p1 - p0) / len);
        for i in 0..m.indices.len() {
            let tri = m.triangle(i);
            let c = glam::Vec3::from((tri.v[0] + tri.v[1] + tri.v[2]) / 3.0) - a;
            let radial = c - d * c.dot(d);
            assert!(glam::Vec3::from(tri.normal()).dot(radial.normalize()) > 0.999, "triangle {i}");
        }
        assert!(cylinder(p0, p0, 1.0).is_none());
        assert!(cylinder(p0, p1, 0.0).is_none());
    }

    #[test]
    fn basis_is_orthonormal() {
        for n in [glam::Vec3::Z, -glam::Vec3::Z, glam::Vec3::X, glam::Vec3::new(0.3, -0.5, 0.8).normalize()] {
            let (s, t) = basis(n);
            assert!(s.dot(t).abs() < 1e-6 && s.dot(n).abs() < 1e-6 && t.dot(n).abs() < 1e-6);
            assert!((s.cross(t) - n).length() < 1e-5, "{n}");
        }
    }
}
