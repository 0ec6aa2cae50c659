//! The robust slab test of several boxes at once, for the wide BVH traversal (`bvh.rs`): per-ray constants
//! computed once, then one test per group of four child boxes stored transposed (min x, min y, min z, max x,
//! max y, max z, one lane per box). Wider SIMD paths use the same constants and the same rules.
//!
//! The rules (Williams et al. 2005; Ize, "Robust BVH Ray Traversal", JCGT 2013; the bounds in
//! [`crate::geometry::robust`]):
//! - each slab is entered at the plane facing the ray, chosen once per ray by the sign of the reciprocal
//!   direction, so no per-box min/max is needed;
//! - a zero direction component with the origin on a slab plane gives `0 · ∞ = NaN`, which must not cull the
//!   box: the interval is `max(max(y, z), max(x, t_min))` (and `min` likewise for the exits), two levels instead
//!   of a chain of three on the path from one node to the next, with a possibly-NaN operand first in every
//!   `max`/`min` (SSE's `maxps`/`minps` then return the other operand). A NaN `x` or `y` is ignored; a NaN `z`
//!   drops `y` with it, which only widens the interval: the test stays conservative, and a ray lying in a box
//!   face still enters the box;
//! - every exit, and the end of the interval, is widened by [`T_SLACK`] of its magnitude. For queries with
//!   `t_min ≥ 0` a negative exit culls the box whatever its widening, so the widening is a plain factor
//!   `1 + T_SLACK`, folded into the reciprocals used for the far planes (no multiplication on the path from one
//!   node to the next). Queries with a negative `t_min` widen `t + |t|·T_SLACK` after the minimum instead;
//! - on the AVX paths, non-negative queries compute each parameter with one fused multiply-add,
//!   `fma(q, inv, −c)`, with `c` the product `o · inv` moved one ulp or more outwards (up for near planes, down
//!   for far ones): since rounding is monotonic, the result is at or below the exact `(q − o) · inv` for a near
//!   plane and at or above it for a far one, the bounds the proof of the unfused form rests on, so the test
//!   stays conservative; the subtraction leaves the path from one node to the next. Rays whose constants are
//!   not finite (a zero direction component) take the signed test instead ([`avx::WideRay8::fusable`]).

use crate::accel::bvh::Plane8;
use crate::geometry::robust::{T_SLACK, widen_up};
use crate::geometry::{Ray, Vec3};
use glam::Vec4;

/// Per-ray constants of the four-box slab test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WideRay {
    /// Plane (0–5) a slab is entered at, per axis: min for a positive direction, max for a negative one.
    near: [usize; 3],
    /// Plane a slab is left at.
    far: [usize; 3],
    /// Origin, one splat per axis.
    o: [Vec4; 3],
    /// Reciprocal direction, one splat per axis.
    inv: [Vec4; 3],
    /// Reciprocal direction for the far planes: scaled by `1 + T_SLACK` for non-negative queries.
    inv_far: [Vec4; 3],
}

impl WideRay {
    /// The constants of `ray`, for queries with a non-negative `t_min` (`SIGNED == false`) or any `t_min`.
    #[inline(always)]
    pub(crate) fn new<const SIGNED: bool>(ray: &Ray) -> Self {
        let neg = ray.inv_dir.cmplt(crate::geometry::Vec3::ZERO);
        let near = [0, 1, 2].map(|a| if neg.test(a) { a + 3 } else { a });
        let far = [0, 1, 2].map(|a| if neg.test(a) { a } else { a + 3 });
        let far_scale = if SIGNED { 1.0 } else { 1.0 + T_SLACK };
        WideRay {
            near,
            far,
            o: ray.origin.to_array().map(Vec4::splat),
            inv: ray.inv_dir.to_array().map(Vec4::splat),
            inv_far: (ray.inv_dir * far_scale).to_array().map(Vec4::splat),
        }
    }

    /// The end of the interval boxes are compared with, for the best distance `t_best`: widened here for
    /// non-negative queries (a plain factor: a negative end leaves no interval), after the minimum in
    /// [`WideRay::test4`] for signed ones.
    #[inline(always)]
    pub(crate) fn limit<const SIGNED: bool>(t_best: f32) -> Vec4 {
        Vec4::splat(if SIGNED { t_best } else { t_best * (1.0 + T_SLACK) })
    }

    /// The best distance popped entries are compared with: widened like [`WideRay::limit`].
    #[inline(always)]
    pub(crate) fn pop_limit<const SIGNED: bool>(t_best: f32) -> f32 {
        if SIGNED { widen_up(t_best) } else { t_best * (1.0 + T_SLACK) }
    }

    /// Tests boxes `4g..4g + 4` of `p` against the interval from `t_lo` (the query's `t_min`, splat) to `t_hi`
    /// (from [`WideRay::limit`]): the entry distances, and a mask with bit `k` set when box `4g + k` is hit.
    #[inline(always)]
    pub(crate) fn test4<const SIGNED: bool>(&self, p: &[Plane8; 6], g: usize, t_lo: Vec4, t_hi: Vec4) -> (Vec4, u32) {
        let (near, far, o, inv, inv_far) = (&self.near, &self.far, &self.o, &self.inv, &self.inv_far);
        let q = |i: usize| p[i].0[g];
        let enter = ((q(near[1]) - o[1]) * inv[1])
            .max((q(near[2]) - o[2]) * inv[2])
            .max(((q(near[0]) - o[0]) * inv[0]).max(t_lo));
        let mut exit = ((q(far[1]) - o[1]) * inv_far[1])
            .min((q(far[2]) - o[2]) * inv_far[2])
            .min(((q(far[0]) - o[0]) * inv_far[0]).min(t_hi));
        if SIGNED {
            // t + |t|·T_SLACK; an exit of −∞ (an unused slot) becomes NaN and, compared below, culls as it should.
            exit += exit.abs() * T_SLACK;
        }
        (enter, enter.cmple(exit).bitmask())
    }
}

/// The same test on eight boxes at once in AVX registers (256 bits), for the AVX2 and AVX-512 paths: for
/// signed queries the operations of [`WideRay::test4`] in the same order on twice the lanes, so the two agree
/// bit for bit; for non-negative ones the fused form (see the module's rules).
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx {
    use super::*;
    use std::arch::x86_64::*;

    /// Per-ray constants of the eight-box slab test.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct WideRay8 {
        near: [usize; 3],
        far: [usize; 3],
        /// Signed queries: the origin. Non-negative ones: `−c` with `c` at or above the exact `o · inv`, so that
        /// `fma(q, inv, −c)` is at or below the exact `(q − o) · inv` (see [`WideRay8::fusable`]).
        o: [__m256; 3],
        /// Non-negative queries: `−c` with `c` at or below the exact `o · inv_far`, for the far planes.
        o_far: [__m256; 3],
        inv: [__m256; 3],
        inv_far: [__m256; 3],
    }

    impl WideRay8 {
        /// The constants of `ray` (see [`WideRay::new`]).
        ///
        /// # Safety
        /// The processor must support AVX. Not itself compiled with AVX enabled (it is inlined into the callers that
        /// are: a call to it would pass its vectors through memory), it must only be called from them.
        #[inline(always)]
        pub(crate) unsafe fn new<const SIGNED: bool>(ray: &Ray) -> Self {
            let w = WideRay::new::<SIGNED>(ray);
            // SAFETY: the caller's (AVX is available).
            let wide = |v: [Vec4; 3]| v.map(|x| unsafe { _mm256_set_m128(x.into(), x.into()) });
            let (o, o_far) = if SIGNED {
                (wide(w.o), wide(w.o))
            } else {
                let (near, far) = Self::fused_constants(ray);
                (wide(near.to_array().map(Vec4::splat)), wide(far.to_array().map(Vec4::splat)))
            };
            WideRay8 { near: w.near, far: w.far, o, o_far, inv: wide(w.inv), inv_far: wide(w.inv_far) }
        }

        /// The negated products `o · inv` and `o · inv_far` of the fused test, each moved outwards (up for the
        /// near planes, down for the far ones) by at least an ulp of the rounded product (`|p|·2⁻²³`, or `2⁻¹²⁶`
        /// where `p` is subnormal), so that it bounds the exact product from the conservative side.
        #[inline(always)]
        fn fused_constants(ray: &Ray) -> (Vec3, Vec3) {
            let ulp = |p: Vec3| p.abs() * f32::EPSILON + Vec3::splat(f32::MIN_POSITIVE);
            let near = ray.origin * ray.inv_dir;
            let far = ray.origin * (ray.inv_dir * (1.0 + T_SLACK));
            (-(near + ulp(near)), ulp(far) - far)
        }

        /// Whether the fused test of non-negative queries applies to `ray`: every reciprocal and constant
        /// finite. Then each slab parameter is one rounding of `q · inv − c`, at or below the exact
        /// `(q − o) · inv` for a near plane and at or above it for a far plane (rounding is monotonic), so it
        /// keeps the bounds the unfused `(q − o) · inv` is proved with and the test stays conservative. A zero
        /// direction component (infinite reciprocal) leaves no finite constant: such rays take the signed
        /// test, which handles it.
        #[inline(always)]
        pub(crate) fn fusable(ray: &Ray) -> bool {
            let (near, far) = Self::fused_constants(ray);
            (ray.inv_dir * (1.0 + T_SLACK)).is_finite() && near.is_finite() && far.is_finite()
        }

        /// Tests the eight boxes of `p` against the interval from `t_lo` to `t_hi` (both splat; `t_hi` from
        /// [`WideRay::limit`]): the entry distances, and a mask with bit `k` set when box `k` is hit.
        ///
        /// # Safety
        /// The processor must support AVX. Not itself compiled with AVX enabled (it is inlined into the callers that
        /// are: a call to it would pass its vectors through memory), it must only be called from them.
        #[inline(always)]
        pub(crate) unsafe fn test8<const SIGNED: bool>(
            &self,
            p: &[Plane8; 6],
            t_lo: __m256,
            t_hi: __m256,
        ) -> (__m256, u32) {
            // SAFETY: the caller's (AVX is available); a `Plane8` is 32 bytes, 32-byte aligned.
            unsafe {
                let (near, far, inv, inv_far) = (&self.near, &self.far, &self.inv, &self.inv_far);
                let (o, o_far) = (&self.o, &self.o_far);
                let q = |i: usize| _mm256_load_ps(p[i].0.as_ptr().cast::<f32>());
                // Non-negative queries: one fused multiply-add a plane, off the path from one node to the next
                // by the subtraction's latency; signed ones as `test4`.
                let slab = |i: usize, a: usize, r: &[__m256; 3], c: &[__m256; 3]| {
                    if SIGNED {
                        _mm256_mul_ps(_mm256_sub_ps(q(i), c[a]), r[a])
                    } else {
                        _mm256_fmadd_ps(q(i), r[a], c[a])
                    }
                };
                // The operands in `test4`'s order: `vmaxps`/`vminps` return the second when either is NaN.
                let enter = _mm256_max_ps(
                    _mm256_max_ps(slab(near[1], 1, inv, o), slab(near[2], 2, inv, o)),
                    _mm256_max_ps(slab(near[0], 0, inv, o), t_lo),
                );
                let mut exit = _mm256_min_ps(
                    _mm256_min_ps(slab(far[1], 1, inv_far, o_far), slab(far[2], 2, inv_far, o_far)),
                    _mm256_min_ps(slab(far[0], 0, inv_far, o_far), t_hi),
                );
                if SIGNED {
                    let abs = _mm256_andnot_ps(_mm256_set1_ps(-0.0), exit);
                    exit = _mm256_add_ps(exit, _mm256_mul_ps(abs, _mm256_set1_ps(T_SLACK)));
                }
                (enter, _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(enter, exit)) as u32)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Planes of eight copies of one box.
    fn planes(min: Vec3, max: Vec3) -> [Plane8; 6] {
        [min.x, min.y, min.z, max.x, max.y, max.z].map(|x| Plane8([Vec4::splat(x); 2]))
    }

    /// Whether the SSE test hits the box, after checking that the AVX test (where available) agrees.
    fn hit<const SIGNED: bool>(ray: &Ray, min: Vec3, max: Vec3, t_min: f32, t_max: f32) -> bool {
        let w = WideRay::new::<SIGNED>(ray);
        let p = planes(min, max);
        let (enter, mask) = w.test4::<SIGNED>(&p, 1, Vec4::splat(t_min), WideRay::limit::<SIGNED>(t_max));
        // The AVX paths: the same test for signed queries; the fused one for non-negative queries where it
        // applies (the traversal gives the other rays the signed test).
        #[cfg(target_arch = "x86_64")]
        if crate::accel::simd::SimdPath::Avx2.is_available() && (SIGNED || avx::WideRay8::fusable(ray)) {
            let (e, m8) = hit8::<SIGNED>(ray, &p, t_min, t_max);
            assert_eq!(m8, mask | mask << 4);
            if SIGNED {
                assert!(e.iter().all(|x| x.to_bits() == enter.x.to_bits()));
            }
        }
        mask == 0b1111
    }

    /// The AVX test's entries and mask (the processor must have AVX2 and FMA).
    #[cfg(target_arch = "x86_64")]
    fn hit8<const SIGNED: bool>(ray: &Ray, p: &[Plane8; 6], t_min: f32, t_max: f32) -> ([f32; 8], u32) {
        use std::arch::x86_64::*;
        #[target_feature(enable = "avx2,fma")]
        unsafe fn run<const SIGNED: bool>(ray: &Ray, p: &[Plane8; 6], t_min: f32, t_max: f32) -> ([f32; 8], u32) {
            // SAFETY: the caller's (AVX2 and FMA are available); `e` holds eight floats.
            unsafe {
                let w8 = avx::WideRay8::new::<SIGNED>(ray);
                let limit = WideRay::limit::<SIGNED>(t_max).into();
                let (e8, m8) = w8.test8::<SIGNED>(p, _mm256_set1_ps(t_min), _mm256_set_m128(limit, limit));
                let mut e = [0f32; 8];
                _mm256_storeu_ps(e.as_mut_ptr(), e8);
                (e, m8)
            }
        }
        assert!(crate::accel::simd::SimdPath::Avx2.is_available());
        // SAFETY: checked above.
        unsafe { run::<SIGNED>(ray, p, t_min, t_max) }
    }

    /// A generator of reproducible floats in `[0, 1)` (xorshift).
    fn uniform(state: &mut u64) -> f32 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_fused_test_enters_boxes_the_ray_only_touches() {
        // Boxes flat on one axis, at the plane the ray crosses at t = s: entry and exit coincide exactly, the
        // tightest case there is, with origins far from the box (products o·inv much larger than the
        // parameters, where a fused test without its outward constants loses the touch), direction components
        // down to 1e-6 and planes at arbitrary floats.
        if !crate::accel::simd::SimdPath::Avx2.is_available() {
            return;
        }
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let (mut tested, mut entered) = (0, 0);
        for case in 0..200_000 {
            let mut u = || uniform(&mut state) * 2.0 - 1.0;
            let scale = [1.0f32, 1e2, 1e4, 1e5][case % 4];
            let o = Vec3::new(u(), u(), u()) * scale;
            let mut d = Vec3::new(u(), u(), u());
            let axis = case % 3;
            d[axis] *= [1.0f32, 1e-3, 1e-6][(case / 3) % 3];
            if d[axis] == 0.0 {
                continue;
            }
            let ray = Ray::new(o, d);
            if !avx::WideRay8::fusable(&ray) {
                continue;
            }
            // The plane at a float near the ray's point at t = s, and the box's other axes wide around it.
            let s = (u() + 1.0) * scale;
            let at = o + d * s;
            let x = at[axis];
            let t = f64::from(x - o[axis]) / f64::from(d[axis]);
            if !(t > 0.0 && t < 1e30) {
                continue;
            }
            let point = |k: usize| f64::from(o[k]) + t * f64::from(d[k]);
            let (mut min, mut max) = (Vec3::ZERO, Vec3::ZERO);
            for k in 0..3 {
                if k == axis {
                    (min[k], max[k]) = (x, x);
                } else {
                    let c = point(k) as f32;
                    let margin = 1e-3 * (c.abs() + scale);
                    (min[k], max[k]) = (c - margin, c + margin);
                }
            }
            let p = planes(min, max);
            let (_, m8) = hit8::<false>(&ray, &p, 0.0, WideRay::limit::<false>(f32::INFINITY).x);
            tested += 1;
            entered += usize::from(m8 == 0xff);
            assert_eq!(m8, 0xff, "ray {o} + t {d} touching the plane {axis} = {x} at t = {t}");
        }
        assert!(tested > 100_000 && entered == tested, "{tested} tested");
    }

    #[test]
    fn rays_in_a_face_plane_enter_the_box_for_either_sign_of_zero() {
        let (min, max) = (Vec3::ZERO, Vec3::ONE);
        for zero in [0.0f32, -0.0] {
            for x in [0.0f32, 1.0] {
                let ray = Ray::new(Vec3::new(x, 0.5, -1.0), Vec3::new(zero, 0.0, 1.0));
                assert!(hit::<false>(&ray, min, max, 0.0, f32::INFINITY), "x = {x}, zero = {zero}");
                assert!(hit::<true>(&ray, min, max, -5.0, f32::INFINITY), "x = {x}, zero = {zero}");
            }
            let outside = Ray::new(Vec3::new(1.5, 0.5, -1.0), Vec3::new(zero, 0.0, 1.0));
            assert!(!hit::<false>(&outside, min, max, 0.0, f32::INFINITY));
        }
    }

    #[test]
    fn rays_in_a_face_plane_of_any_axis_enter_the_box() {
        // Origin on a face plane of `axis`, direction along the next axis with a (signed) zero on `axis`: the
        // slab of `axis` gives NaN, whichever position it takes in the test's two levels of max and min.
        let (min, max) = (Vec3::ZERO, Vec3::ONE);
        for axis in 0..3 {
            let along = (axis + 1) % 3;
            for zero in [0.0f32, -0.0] {
                for face in [0.0f32, 1.0] {
                    let mut o = Vec3::splat(0.5);
                    (o[axis], o[along]) = (face, -1.0);
                    let mut d = Vec3::ZERO;
                    (d[axis], d[along]) = (zero, 1.0);
                    let ray = Ray::new(o, d);
                    assert!(hit::<false>(&ray, min, max, 0.0, f32::INFINITY), "axis {axis}, face {face}, {zero}");
                    assert!(hit::<true>(&ray, min, max, -5.0, f32::INFINITY), "axis {axis}, face {face}, {zero}");
                }
            }
        }
    }

    #[test]
    fn boxes_behind_the_origin_are_found_by_signed_queries_only() {
        let (min, max) = (Vec3::new(-1.0, -1.0, -3.0), Vec3::new(1.0, 1.0, -2.0));
        let ray = Ray::new(Vec3::ZERO, Vec3::Z);
        assert!(!hit::<false>(&ray, min, max, 0.0, f32::INFINITY));
        assert!(hit::<true>(&ray, min, max, -10.0, f32::INFINITY));
        assert!(!hit::<true>(&ray, min, max, -1.0, f32::INFINITY));
        // The exit at t = -2 is widened towards the origin, so an interval starting just after it keeps the box.
        assert!(hit::<true>(&ray, min, max, -2.0 * (1.0 - 0.5 * T_SLACK), f32::INFINITY));
    }

    #[test]
    fn unused_slots_are_never_hit() {
        let (min, max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for d in [Vec3::ONE, -Vec3::ONE, Vec3::X, Vec3::new(-0.0, 1.0, 0.0)] {
            let ray = Ray::new(Vec3::ZERO, d);
            assert!(!hit::<false>(&ray, min, max, 0.0, f32::INFINITY), "{d}");
            assert!(!hit::<true>(&ray, min, max, f32::NEG_INFINITY, f32::INFINITY), "{d}");
        }
    }
}
