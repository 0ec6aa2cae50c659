//! Floating-point error bounds shared by the primitive tests and the acceleration structures, so that a box,
//! cell or split-plane test can never cull a primitive that brute force reports.
//!
//! Notation of Higham, *Accuracy and Stability of Numerical Algorithms* (2002), §3.1, as used by pbrt-v4
//! (Pharr, Jakob and Humphreys, *Physically Based Rendering*, 4th ed., §6.8): `u = 2⁻²⁴` is the unit roundoff of
//! `f32`, and a chain of `n` roundings has relative error at most `γₙ = n·u / (1 − n·u)`.
//!
//! **What the primitive tests guarantee.** For a hit reported at `t̂` by [`crate::geometry::Sphere::intersect`]
//! or [`crate::geometry::Triangle::intersect`], the point `P = o + t̂·d` (exact, not computed) lies, in every axis
//! `i`, within `PRIMITIVE_T_ERROR·|dᵢ|·|t̂| + e` of the primitive's exact bounds, where `e` is the absolute part
//! the primitive's own [`bounds`](crate::geometry::Sphere::bounds) are already padded by. Both parts come from
//! the rounding of `vertex − origin` (or `centre − origin`): its error in axis `i` is `u·|vᵢ − oᵢ|`, and
//! `|vᵢ − oᵢ| ≤ |dᵢ|·|t| + extentᵢ` because the hit lies on the primitive. The first part is relative to `t`
//! and scales with the ray's direction component, the second is a fraction of the primitive's size; the
//! derivations are with each test.
//!
//! **What a box test must allow.** A slab parameter `(b − o)·(1/d)` is three roundings from the exact one: its
//! relative error is at most `γ₃` (Ize, "Robust BVH Ray Traversal", JCGT 2(2), 2013; pbrt-v4's
//! `Bounds3::IntersectP`). A primitive hit at `t̂` lies in the exact slab of its (padded) box widened by
//! `PRIMITIVE_T_ERROR·|t̂|`, so widening the computed exit, and the interval's end, by
//! `PRIMITIVE_T_ERROR + γ₃ + u` (the last `u` for rounding the widened value) keeps the box; Ize's own
//! condition, that a ray entering a box is seen to enter it, needs `2γ₃`. [`T_SLACK`] covers both. Structures
//! apply it as `t + |t|·T_SLACK` ([`widen_up`]), so negative parameters widen the right way.

use super::{Aabb, Sphere, Triangle, Vec3};

/// Unit roundoff of `f32`: half the distance from 1 to the next float.
pub const UNIT_ROUNDOFF: f32 = f32::EPSILON * 0.5;

/// Higham's `γₙ = n·u / (1 − n·u)`: the relative error bound of `n` successive roundings.
pub const fn gamma(n: u32) -> f32 {
    let nu = n as f32 * UNIT_ROUNDOFF;
    nu / (1.0 - nu)
}

/// Relative part of the error of a reported hit distance, per axis (see the module documentation): the sphere
/// test's bound is `γ₈`, the triangle test's `γ₉` (derived with each), rounded up to a power of two.
pub const PRIMITIVE_T_ERROR: f32 = 16.0 * UNIT_ROUNDOFF;

/// Padding of a sphere's box, relative to its radius: the absolute part of the sphere test's error (`γ₈·r`,
/// see [`crate::geometry::Sphere::intersect`]), doubled.
pub const SPHERE_BOUNDS_PAD: f32 = 16.0 * UNIT_ROUNDOFF;

/// Padding of a triangle's box on each axis, relative to the box's side on that axis and to its longest side:
/// the absolute part of the triangle test's error on axis `i`, `γ₂·sideᵢ + γ₅·longest` (see
/// [`crate::geometry::Triangle::intersect`]), rounded up. A flat box (a floor, a wall) thus grows by less than the
/// distance shading moves a ray's origin off the surface (`16u` of the largest coordinate), so the rays it spawns
/// do not start inside the box of the triangle they leave.
pub const TRIANGLE_PAD_SIDE: f32 = 4.0 * UNIT_ROUNDOFF;
/// See [`TRIANGLE_PAD_SIDE`].
pub const TRIANGLE_PAD_LONGEST: f32 = 6.0 * UNIT_ROUNDOFF;

/// Relative widening of every computed exit parameter (box, cell, split interval) and of the best distance a
/// box is compared with: `PRIMITIVE_T_ERROR + γ₃ + u` (20 u) for boxes that contain a reported hit, and Ize's
/// `2γ₃` for boxes a ray enters, rounded up to a power of two (32 u = 2⁻¹⁹). It is a few millionths of the
/// distance: the boxes a ray visits because of it are the few it passes within that distance of.
pub const T_SLACK: f32 = 32.0 * UNIT_ROUNDOFF;

const _: () = assert!(T_SLACK >= PRIMITIVE_T_ERROR + gamma(3) + UNIT_ROUNDOFF && T_SLACK >= 2.0 * gamma(3));

/// `t + |t|·T_SLACK`: `t` moved up by [`T_SLACK`] of its magnitude (never smaller). `+∞` stays; `−∞` becomes NaN,
/// which every comparison rejects, as it should: an exit of `−∞` means the box is missed.
#[inline(always)]
pub fn widen_up(t: f32) -> f32 {
    t + t.abs() * T_SLACK
}

/// `t − |t|·T_SLACK`: `t` moved down by [`T_SLACK`] of its magnitude (never larger). `−∞` stays; `+∞` becomes NaN.
#[inline(always)]
pub fn widen_down(t: f32) -> f32 {
    t - t.abs() * T_SLACK
}

/// The next float above `x` (`x` itself for `+∞` and NaN). Written out because `f32::next_up` is newer than
/// the crate's minimum Rust version; [`next_up_finite`] is the branch-free form for finite `x`.
#[inline]
pub fn next_up(x: f32) -> f32 {
    if x.is_nan() || x == f32::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f32::from_bits(1);
    }
    let b = x.to_bits();
    f32::from_bits(if x > 0.0 { b + 1 } else { b - 1 })
}

/// The next float above a finite `x`, without branches: `+0` is added first so that `−0` steps up from `+0`.
#[inline(always)]
pub fn next_up_finite(x: f32) -> f32 {
    let b = (x + 0.0).to_bits();
    f32::from_bits(if x >= 0.0 { b + 1 } else { b - 1 })
}

/// The next float below `x` (`x` itself for `−∞` and NaN).
#[inline]
pub fn next_down(x: f32) -> f32 {
    -next_up(-x)
}

/// The range of scenes whose ray queries every structure answers exactly as brute force does, and in which a
/// ray aimed at a sphere's centre or a triangle's centroid hits it: from an origin at most 2²⁰ radii from the
/// sphere, or 2¹⁶ inradii from the triangle and at least 2⁻⁴ rad from its plane. (Farther or flatter, the
/// rounding of the direction alone can move the ray off a small primitive: no `f32` ray is aimed better.)
///
/// Within it no square or product in the primitive and box tests overflows or loses precision to subnormal
/// numbers, so the error bounds above hold:
/// - every coordinate (sphere centres and radii, vertices; the camera and the lights) has magnitude at most
///   [`SupportedRange::MAX_COORD`] = 2⁶⁰ ≈ 1.2·10¹⁸;
/// - the scene's extent (the longest side of its bounds) is at least [`SupportedRange::MIN_EXTENT`] = 2⁻⁶⁰ ≈
///   8.7·10⁻¹⁹, and so is every sphere radius other than zero (the sphere test squares it);
/// - rays start within `4·MAX_COORD` of the origin, and the largest component of their direction lies in
///   `[2⁻⁶⁰, 2⁶⁰]` (other components may be zero, tiny or subnormal); `t_min` and `t_max` are not NaN.
///
/// `RenderScene::build` checks every scene with [`SupportedRange::check`] and rejects those outside the range.
#[derive(Clone, Copy, Debug)]
pub struct SupportedRange;

impl SupportedRange {
    /// Largest supported coordinate magnitude (2⁶⁰).
    pub const MAX_COORD: f32 = 1_152_921_504_606_846_976.0;
    /// Smallest supported scene extent and non-zero sphere radius (2⁻⁶⁰).
    pub const MIN_EXTENT: f32 = 1.0 / 1_152_921_504_606_846_976.0;

    /// Checks a scene: its spheres, its triangles and the points rays start from (camera, lights). `Ok` inside
    /// the range, otherwise a message saying which limit is exceeded and by what value. A scene without
    /// primitives is only checked for its points.
    pub fn check(spheres: &[Sphere], triangles: &[Triangle], points: &[Vec3]) -> Result<(), String> {
        use rayon::prelude::*;
        // Bounds of the primitives (exact, not padded: this is about magnitudes), the smallest radius, and
        // whether any value is NaN, in one parallel pass over each kind.
        let merge =
            |(a, ra, na): (Aabb, f32, bool), (b, rb, nb): (Aabb, f32, bool)| (a.union(&b), ra.min(rb), na || nb);
        let empty = || (Aabb::EMPTY, f32::INFINITY, false);
        let (sb, smallest, s_nan) = spheres
            .par_iter()
            .fold(empty, |acc, s| {
                let r = Vec3::splat(s.radius.abs());
                merge(
                    acc,
                    (Aabb { min: s.center - r, max: s.center + r }, s.radius, s.center.is_nan() || s.radius.is_nan()),
                )
            })
            .reduce(empty, merge);
        let (tb, _, t_nan) = triangles
            .par_iter()
            .fold(empty, |acc, t| {
                let b = Aabb { min: t.v[0].min(t.v[1]).min(t.v[2]), max: t.v[0].max(t.v[1]).max(t.v[2]) };
                merge(acc, (b, f32::INFINITY, t.v.iter().any(|v| v.is_nan())))
            })
            .reduce(empty, merge);
        if s_nan || t_nan {
            return Err("a primitive has a coordinate or radius that is not a number".to_string());
        }
        Self::check_bounds(&sb.union(&tb), smallest, points)
    }

    /// [`SupportedRange::check`] given the bounds of the primitives, the smallest sphere radius
    /// (`f32::INFINITY` without spheres) and the points rays start from.
    pub fn check_bounds(geometry: &Aabb, smallest_radius: f32, points: &[Vec3]) -> Result<(), String> {
        let coordinate = |what: &str, p: Vec3| -> Result<(), String> {
            for (axis, name) in AXES.iter().enumerate() {
                let x = p[axis];
                if !x.is_finite() {
                    return Err(format!("{what} has a coordinate that is not finite ({x}) on the {name} axis"));
                }
                if x.abs() > Self::MAX_COORD {
                    return Err(format!(
                        "{what} has a {name} coordinate of {x:e}, beyond the supported ±{:e} (2^60); scale the \
                         scene down",
                        Self::MAX_COORD
                    ));
                }
            }
            Ok(())
        };
        for &p in points {
            coordinate("the camera or a light", p)?;
        }
        if geometry.is_empty() {
            return Ok(());
        }
        coordinate("a primitive", geometry.min)?;
        coordinate("a primitive", geometry.max)?;
        let extent = geometry.extent().max_element();
        if extent < Self::MIN_EXTENT {
            return Err(format!(
                "the scene's extent of {extent:e} is below the supported minimum of {:e} (2^-60); scale the scene \
                 up",
                Self::MIN_EXTENT
            ));
        }
        if !(smallest_radius == 0.0 || smallest_radius >= Self::MIN_EXTENT) {
            return Err(format!(
                "a sphere has radius {smallest_radius:e}: radii must be zero or at least {:e} (2^-60)",
                Self::MIN_EXTENT
            ));
        }
        Ok(())
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_up_and_down_step_one_float() {
        for x in [0.0f32, -0.0, 1.0, -1.0, 1e-40, -1e-40, f32::MAX, -f32::MAX, 3.5e7, f32::MIN_POSITIVE] {
            let (up, down) = (next_up(x), next_down(x));
            assert!(up > x && down < x, "{x}: {up} {down}");
            assert!(f64::from(up) > f64::from(x) && f64::from(down) < f64::from(x));
            // Nothing in between.
            assert_eq!(next_down(up), if x == 0.0 { 0.0 } else { x });
            if x.is_finite() && x != f32::MAX {
                assert_eq!(next_up_finite(x).to_bits(), up.to_bits(), "{x}");
            }
        }
        assert_eq!(next_up(f32::INFINITY), f32::INFINITY);
        assert_eq!(next_up(-f32::MAX), -next_down(f32::MAX));
        assert!(next_up(f32::NAN).is_nan());
    }

    #[test]
    fn widening_moves_outward_for_every_sign() {
        for t in [1.0f32, -1.0, 1e30, -1e30, 0.0, 1e-40, -1e-40] {
            assert!(widen_up(t) >= t && widen_down(t) <= t, "{t}");
        }
        assert!(widen_up(2.0) > 2.0 && widen_up(-2.0) > -2.0 && widen_down(-2.0) < -2.0);
        assert_eq!((widen_up(f32::INFINITY), widen_down(f32::NEG_INFINITY)), (f32::INFINITY, f32::NEG_INFINITY));
        assert!(widen_up(f32::NEG_INFINITY).is_nan() && widen_down(f32::INFINITY).is_nan());
    }

    /// The box tests ignore a NaN slab parameter (a zero direction component on a slab plane) by putting it first
    /// in `max`/`min`, which return their second operand then: SSE's `maxps`/`minps`, and `f32::max`/`min`.
    #[test]
    fn simd_min_max_return_the_second_operand_for_a_nan_first() {
        let nan = glam::Vec4::splat(f32::NAN);
        assert_eq!(nan.max(glam::Vec4::ONE), glam::Vec4::ONE);
        assert_eq!(nan.min(glam::Vec4::ONE), glam::Vec4::ONE);
        assert_eq!(f32::NAN.max(1.0), 1.0);
    }

    #[test]
    fn supported_range_accepts_ordinary_scenes_and_names_the_limit_it_rejects() {
        let ok = |b: Aabb| SupportedRange::check_bounds(&b, 1.0, &[Vec3::ZERO]);
        assert_eq!(SupportedRange::check_bounds(&Aabb::EMPTY, f32::INFINITY, &[Vec3::splat(1e3)]), Ok(()));
        assert_eq!(ok(Aabb::new(Vec3::splat(-1e18), Vec3::splat(1e18))), Ok(()));
        assert_eq!(ok(Aabb::new(Vec3::ZERO, Vec3::splat(1e-18))), Ok(()));
        let big = ok(Aabb::new(Vec3::ZERO, Vec3::new(1.0, 2e18, 1.0))).unwrap_err();
        assert!(big.contains("y coordinate") && big.contains("2e18"), "{big}");
        let small = ok(Aabb::new(Vec3::ONE, Vec3::splat(1.0 + 1e-19))).unwrap_err();
        assert!(small.contains("extent"), "{small}");
        let inf = ok(Aabb::new(Vec3::ZERO, Vec3::new(f32::INFINITY, 1.0, 1.0))).unwrap_err();
        assert!(inf.contains("not finite"), "{inf}");
        let unit = Aabb::new(Vec3::ZERO, Vec3::ONE);
        assert_eq!(SupportedRange::check_bounds(&unit, 0.0, &[]), Ok(()));
        let radius = SupportedRange::check_bounds(&unit, 1e-20, &[]).unwrap_err();
        assert!(radius.contains("radius 1e-20"), "{radius}");
        assert!(SupportedRange::check_bounds(&unit, -1.0, &[]).is_err());
        let camera = SupportedRange::check_bounds(&unit, 1.0, &[Vec3::new(0.0, 0.0, -3e18)]).unwrap_err();
        assert!(camera.contains("camera") && camera.contains("z coordinate"), "{camera}");
        // From the primitives themselves.
        let s = [Sphere::new(Vec3::ONE, 0.5), Sphere::new(Vec3::ZERO, 1e-30)];
        assert!(SupportedRange::check(&s, &[], &[]).unwrap_err().contains("radius 1e-30"));
        let t = [Triangle::new(Vec3::ZERO, Vec3::X, Vec3::new(0.0, f32::NAN, 0.0))];
        assert!(SupportedRange::check(&s[..1], &t, &[]).unwrap_err().contains("not a number"));
        let far = [Triangle::new(Vec3::ZERO, Vec3::X, Vec3::new(0.0, 0.0, 5e18))];
        assert!(SupportedRange::check(&[], &far, &[]).unwrap_err().contains("z coordinate of 5e18"));
        assert_eq!(SupportedRange::check(&s[..1], &far[..0], &[Vec3::ZERO]), Ok(()));
    }
}
