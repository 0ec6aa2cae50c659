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
//! - a query with `t_min ≥ 0` whose reciprocals, the far planes' widened ones included, are all finite (no
//!   `0 · ∞`, so no NaN: [`WideRay::fast_applies`]) takes the maxima and minima on the parameters' bits as
//!   signed integers, a one-cycle operation where the floating-point one takes four, on the path from one node
//!   to the next (the trick of Embree's `maxi`/`mini`). For non-negative floats the order of the bits is the order of the numbers, and every
//!   negative float is below every non-negative one; so the entry, a maximum that includes `t_min ≥ +0`, is
//!   exactly the floating-point maximum, and the exit, a minimum, is exact whenever it is non-negative and
//!   negative whenever the true minimum is (the comparison of entry and exit, in floating point, then culls
//!   as before). Where the two differ they only widen the interval, which is conservative: an exit of `−0`
//!   where the true minimum is below zero, and a `t_min` of `−0` (the least bits of all) with every entry
//!   negative. Every other query (a negative `t_min`, a zero direction component, or one so small that its
//!   widened reciprocal overflows) takes the signed test below;
//! - every exit, and the end of the interval, is widened by [`T_SLACK`] of its magnitude. For queries with
//!   `t_min ≥ 0` a negative exit culls the box whatever its widening, so the widening is a plain factor
//!   `1 + T_SLACK`, folded into the reciprocals used for the far planes (no multiplication on the path from one
//!   node to the next). Queries with a negative `t_min` widen `t + |t|·T_SLACK` after the minimum instead.

use crate::accel::bvh::Plane8;
use crate::geometry::Ray;
use crate::geometry::robust::{T_SLACK, widen_up};
use glam::Vec4;

/// The planes (0–5: min x, y, z, max x, y, z) each slab is entered and left at, by octant: bit `a` of the index
/// set when the reciprocal direction is negative on axis `a`, which enters that slab at its max plane.
const PLANES: [([usize; 3], [usize; 3]); 8] = {
    let mut t = [([0; 3], [0; 3]); 8];
    let mut octant = 0;
    while octant < 8 {
        let mut a = 0;
        while a < 3 {
            let negative = octant >> a & 1 == 1;
            t[octant].0[a] = if negative { a + 3 } else { a };
            t[octant].1[a] = if negative { a } else { a + 3 };
            a += 1;
        }
        octant += 1;
    }
    t
};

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
        // Written out rather than with `array::map` and closures, which the compiler may keep out of line in the
        // traversals (this runs at the start of every query).
        // The planes from a table by the octant: a few loads at the start of every query instead of a select
        // from the three signs for each of the six.
        let (near, far) = PLANES[ray.inv_dir.cmplt(crate::geometry::Vec3::ZERO).bitmask() as usize & 7];
        let far_scale = if SIGNED { 1.0 } else { 1.0 + T_SLACK };
        let (o, inv, inv_far) = (ray.origin, ray.inv_dir, ray.inv_dir * far_scale);
        macro_rules! splat {
            ($v:expr) => {
                [Vec4::splat($v.x), Vec4::splat($v.y), Vec4::splat($v.z)]
            };
        }
        WideRay { near, far, o: splat!(o), inv: splat!(inv), inv_far: splat!(inv_far) }
    }

    /// Whether a query from `t_min` along `ray` takes the fast test (see the module's rules): `t_min ≥ 0` and every
    /// reciprocal the test multiplies by finite, the far planes' `inv · (1 + T_SLACK)` included (it overflows for
    /// a few subnormal direction components whose `inv` does not), so that no slab parameter is `0 · ∞`.
    #[inline(always)]
    pub(crate) fn fast_applies(ray: &Ray, t_min: f32) -> bool {
        t_min >= 0.0 && (ray.inv_dir * (1.0 + T_SLACK)).is_finite()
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
        let (n0, n1, n2) = ((q(near[0]) - o[0]) * inv[0], (q(near[1]) - o[1]) * inv[1], (q(near[2]) - o[2]) * inv[2]);
        let (f0, f1, f2) =
            ((q(far[0]) - o[0]) * inv_far[0], (q(far[1]) - o[1]) * inv_far[1], (q(far[2]) - o[2]) * inv_far[2]);
        if !SIGNED {
            let enter = bits::max(bits::max(n1, n2), bits::max(n0, t_lo));
            let exit = bits::min(bits::min(f1, f2), bits::min(f0, t_hi));
            return (enter, enter.cmple(exit).bitmask());
        }
        let enter = n1.max(n2).max(n0.max(t_lo));
        let mut exit = f1.min(f2).min(f0.min(t_hi));
        // t + |t|·T_SLACK; an exit of −∞ (an unused slot) becomes NaN and, compared below, culls as it should.
        exit += exit.abs() * T_SLACK;
        (enter, enter.cmple(exit).bitmask())
    }
}

/// Maxima and minima of four floats taken on their bits as signed integers (see the module's rules for when
/// that is the floating-point answer). SSE2 has no 32-bit integer maximum, so it is a comparison and a select.
mod bits {
    use glam::Vec4;

    /// The lanes of `a` and `b` whose bits, as `i32`, are larger.
    #[inline(always)]
    pub(super) fn max(a: Vec4, b: Vec4) -> Vec4 {
        select(a, b, true)
    }

    /// The lanes of `a` and `b` whose bits, as `i32`, are smaller.
    #[inline(always)]
    pub(super) fn min(a: Vec4, b: Vec4) -> Vec4 {
        select(a, b, false)
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn select(a: Vec4, b: Vec4, larger: bool) -> Vec4 {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86-64.
        unsafe {
            let (a, b) = (_mm_castps_si128(a.into()), _mm_castps_si128(b.into()));
            let a_wins = if larger { _mm_cmpgt_epi32(a, b) } else { _mm_cmplt_epi32(a, b) };
            _mm_castsi128_ps(_mm_or_si128(_mm_and_si128(a_wins, a), _mm_andnot_si128(a_wins, b))).into()
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    #[inline(always)]
    fn select(a: Vec4, b: Vec4, larger: bool) -> Vec4 {
        let pick = |x: f32, y: f32| {
            let x_wins = if larger {
                x.to_bits() as i32 > y.to_bits() as i32
            } else {
                (x.to_bits() as i32) < y.to_bits() as i32
            };
            if x_wins { x } else { y }
        };
        Vec4::new(pick(a.x, b.x), pick(a.y, b.y), pick(a.z, b.z), pick(a.w, b.w))
    }
}

/// The same test on eight boxes at once in AVX registers (256 bits), for the AVX2 and AVX-512 paths: the
/// operations of [`WideRay::test4`] in the same order on twice the lanes, so the two agree bit for bit.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx {
    use super::*;
    use std::arch::x86_64::*;

    /// Per-ray constants of the eight-box slab test.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct WideRay8 {
        near: [usize; 3],
        far: [usize; 3],
        o: [__m256; 3],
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
            // A macro, not a closure (see `test8`).
            macro_rules! wide {
                ($v:expr) => {
                    // SAFETY: the caller's (AVX is available).
                    unsafe {
                        [
                            _mm256_set_m128($v[0].into(), $v[0].into()),
                            _mm256_set_m128($v[1].into(), $v[1].into()),
                            _mm256_set_m128($v[2].into(), $v[2].into()),
                        ]
                    }
                };
            }
            WideRay8 { near: w.near, far: w.far, o: wide!(w.o), inv: wide!(w.inv), inv_far: wide!(w.inv_far) }
        }

        /// Tests the eight boxes of `p` against the interval from `t_lo` to `t_hi` (both splat; `t_hi` from
        /// [`WideRay::limit`]): the entry distances, and a mask with bit `k` set when box `k` is hit, compared into
        /// an AVX-512 mask register with `MASKS`.
        ///
        /// # Safety
        /// The processor must support AVX2 (the integer extrema), and AVX-512 F and VL with `MASKS`. Not itself
        /// compiled with those
        /// features (it is inlined into the callers that are: a call to it would pass its vectors through memory),
        /// it must only be called from them.
        #[inline(always)]
        pub(crate) unsafe fn test8<const SIGNED: bool, const MASKS: bool>(
            &self,
            p: &[Plane8; 6],
            t_lo: __m256,
            t_hi: __m256,
        ) -> (__m256, u32) {
            // SAFETY: the caller's (AVX is available); a `Plane8` is 32 bytes, 32-byte aligned.
            unsafe {
                let (near, far, o, inv, inv_far) = (&self.near, &self.far, &self.o, &self.inv, &self.inv_far);
                // A macro, not a closure: a closure is compiled without the caller's target features, so out of
                // line it would call each intrinsic as a function.
                macro_rules! slab {
                    ($i:expr, $a:expr, $r:expr) => {
                        _mm256_mul_ps(_mm256_sub_ps(_mm256_load_ps(p[$i].0.as_ptr().cast::<f32>()), o[$a]), $r[$a])
                    };
                }
                let (enter, exit) = if SIGNED {
                    // The operands in `test4`'s order: `vmaxps`/`vminps` return the second when either is NaN.
                    let enter = _mm256_max_ps(
                        _mm256_max_ps(slab!(near[1], 1, inv), slab!(near[2], 2, inv)),
                        _mm256_max_ps(slab!(near[0], 0, inv), t_lo),
                    );
                    let exit = _mm256_min_ps(
                        _mm256_min_ps(slab!(far[1], 1, inv_far), slab!(far[2], 2, inv_far)),
                        _mm256_min_ps(slab!(far[0], 0, inv_far), t_hi),
                    );
                    let abs = _mm256_andnot_ps(_mm256_set1_ps(-0.0), exit);
                    (enter, _mm256_add_ps(exit, _mm256_mul_ps(abs, _mm256_set1_ps(T_SLACK))))
                } else {
                    // The integer maxima and minima of `test4`'s fast test, in its order.
                    use _mm256_castps_si256 as int;
                    let enter = _mm256_max_epi32(
                        _mm256_max_epi32(int(slab!(near[1], 1, inv)), int(slab!(near[2], 2, inv))),
                        _mm256_max_epi32(int(slab!(near[0], 0, inv)), int(t_lo)),
                    );
                    let exit = _mm256_min_epi32(
                        _mm256_min_epi32(int(slab!(far[1], 1, inv_far)), int(slab!(far[2], 2, inv_far))),
                        _mm256_min_epi32(int(slab!(far[0], 0, inv_far)), int(t_hi)),
                    );
                    (_mm256_castsi256_ps(enter), _mm256_castsi256_ps(exit))
                };
                if MASKS {
                    return (enter, u32::from(_mm256_cmp_ps_mask::<_CMP_LE_OQ>(enter, exit)));
                }
                (enter, _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(enter, exit)) as u32)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec3;

    /// Planes of eight copies of one box.
    fn planes(min: Vec3, max: Vec3) -> [Plane8; 6] {
        [min.x, min.y, min.z, max.x, max.y, max.z].map(|x| Plane8([Vec4::splat(x); 2]))
    }

    /// Whether the SSE test hits the box, after checking that the AVX test (where available) agrees.
    fn hit<const SIGNED: bool>(ray: &Ray, min: Vec3, max: Vec3, t_min: f32, t_max: f32) -> bool {
        let w = WideRay::new::<SIGNED>(ray);
        let p = planes(min, max);
        let (enter, mask) = w.test4::<SIGNED>(&p, 1, Vec4::splat(t_min), WideRay::limit::<SIGNED>(t_max));
        #[cfg(target_arch = "x86_64")]
        if crate::accel::simd::SimdPath::Avx2.is_available() {
            use std::arch::x86_64::*;
            // SAFETY: AVX2 is available.
            let (w8, t_lo, t_hi) = unsafe {
                let limit = WideRay::limit::<SIGNED>(t_max).into();
                (avx::WideRay8::new::<SIGNED>(ray), _mm256_set1_ps(t_min), _mm256_set_m128(limit, limit))
            };
            // SAFETY: as above.
            let (e8, m8) = unsafe { w8.test8::<SIGNED, false>(&p, t_lo, t_hi) };
            let mut e = [0f32; 8];
            // SAFETY: `e` holds eight floats.
            unsafe { _mm256_storeu_ps(e.as_mut_ptr(), e8) };
            assert_eq!(m8, mask | mask << 4);
            assert!(e.iter().all(|x| x.to_bits() == enter.x.to_bits()));
            if crate::accel::simd::SimdPath::Avx512.is_available() {
                // SAFETY: AVX-512 F and VL are available. (Called from a function compiled without them, unlike
                // the traversal, so not inlined: slower, with the same answer, which is all a test needs.)
                let (_, k8) = unsafe { w8.test8::<SIGNED, true>(&p, t_lo, t_hi) };
                assert_eq!(k8, m8);
            }
        }
        mask == 0b1111
    }

    /// [`hit`] with the test the traversal takes for this query ([`WideRay::fast_applies`]).
    fn hit_query(ray: &Ray, min: Vec3, max: Vec3, t_min: f32, t_max: f32) -> bool {
        if WideRay::fast_applies(ray, t_min) {
            hit::<false>(ray, min, max, t_min, t_max)
        } else {
            hit::<true>(ray, min, max, t_min, t_max)
        }
    }

    /// The fast test's entries are the floating-point test's, bit for bit, and it keeps every box that test
    /// keeps; it keeps more only where its exit is −0.
    #[test]
    fn the_integer_extrema_agree_with_the_floating_point_test() {
        let mut next = crate::geometry::test_uniform(0x9e37_79b9_7f4a_7c15);
        let mut kept = 0;
        for _ in 0..100_000 {
            let o = Vec3::new(next(), next(), next()) * 4.0;
            let c = Vec3::new(next(), next(), next()) * 3.0;
            let h = Vec3::new(next(), next(), next()).abs();
            // Aimed near the box, so that about half the rays enter it.
            let d = c + Vec3::new(next(), next(), next()) * h * 2.0 - o;
            let (ray, t_min, t_max) = (Ray::new(o, d), next().abs() * 2.0, 1.0 + next().abs() * 8.0);
            if !WideRay::fast_applies(&ray, t_min) {
                continue;
            }
            let w = WideRay::new::<false>(&ray);
            let p = planes(c - h, c + h);
            let (enter, mask) = w.test4::<false>(&p, 0, Vec4::splat(t_min), WideRay::limit::<false>(t_max));
            let q = |i: usize| p[i].0[0];
            let slab = |i: usize, a: usize, r: &[Vec4; 3]| (q(i) - w.o[a]) * r[a];
            let float_enter = slab(w.near[1], 1, &w.inv)
                .max(slab(w.near[2], 2, &w.inv))
                .max(slab(w.near[0], 0, &w.inv).max(Vec4::splat(t_min)));
            let exits = [slab(w.far[1], 1, &w.inv_far), slab(w.far[2], 2, &w.inv_far), slab(w.far[0], 0, &w.inv_far)];
            let t_hi = WideRay::limit::<false>(t_max);
            let float_exit = exits[0].min(exits[1]).min(exits[2].min(t_hi));
            let int_exit = bits::min(bits::min(exits[0], exits[1]), bits::min(exits[2], t_hi));
            let float_mask = float_enter.cmple(float_exit).bitmask();
            assert_eq!(enter.x.to_bits(), float_enter.x.to_bits(), "{ray:?}");
            assert_eq!(mask & float_mask, float_mask, "{ray:?}");
            assert!(mask == float_mask || int_exit.x.to_bits() == (-0.0f32).to_bits(), "{ray:?}");
            kept += usize::from(mask != 0);
        }
        assert!(kept > 10_000, "the cases hit boxes: {kept}");
    }

    #[test]
    fn the_fast_test_keeps_its_corner_cases() {
        let (min, max) = (Vec3::ZERO, Vec3::ONE);
        // Origins on a far plane, leaving through it: an exit of +0 or −0, a touch at t = 0 the box must keep.
        for axis in 0..3 {
            for (face, sign) in [(1.0f32, 1.0f32), (0.0, -1.0)] {
                let mut o = Vec3::splat(0.5);
                o[axis] = face;
                let mut d = Vec3::new(0.3, -0.2, 0.1);
                d[axis] = sign;
                let ray = Ray::new(o, d);
                assert!(WideRay::fast_applies(&ray, 0.0));
                assert!(hit::<false>(&ray, min, max, 0.0, f32::INFINITY), "axis {axis}, face {face}");
            }
        }
        // A box wholly behind the origin, from a `t_min` of −0: the signed test culls it; the fast one may keep
        // it (its entry is then negative), never the other way round.
        let ray = Ray::new(Vec3::new(0.5, 0.5, 2.0), Vec3::new(0.1, 0.2, 1.0));
        assert!(!hit::<true>(&ray, min, max, -0.0, f32::INFINITY));
        assert!(!hit_query(&ray, min, max, 0.0, f32::INFINITY));
        // A direction component whose reciprocal is finite but whose far planes' widened one overflows: with the
        // origin on a far plane that would be `0 · ∞`, so the query takes the signed test, which keeps the box.
        let tiny = f32::from_bits(0x0020_0001);
        let ray = Ray::new(Vec3::new(1.0, 0.5, 0.5), Vec3::new(tiny, 0.3, 1.0));
        assert!(ray.inv_dir.is_finite() && !WideRay::fast_applies(&ray, 0.0));
        assert!(hit_query(&ray, min, max, 0.0, f32::INFINITY));
    }

    #[test]
    fn rays_in_a_face_plane_enter_the_box_for_either_sign_of_zero() {
        let (min, max) = (Vec3::ZERO, Vec3::ONE);
        for zero in [0.0f32, -0.0] {
            for x in [0.0f32, 1.0] {
                let ray = Ray::new(Vec3::new(x, 0.5, -1.0), Vec3::new(zero, 0.0, 1.0));
                assert!(hit_query(&ray, min, max, 0.0, f32::INFINITY), "x = {x}, zero = {zero}");
                assert!(hit::<true>(&ray, min, max, -5.0, f32::INFINITY), "x = {x}, zero = {zero}");
            }
            let outside = Ray::new(Vec3::new(1.5, 0.5, -1.0), Vec3::new(zero, 0.0, 1.0));
            assert!(!hit_query(&outside, min, max, 0.0, f32::INFINITY));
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
                    assert!(hit_query(&ray, min, max, 0.0, f32::INFINITY), "axis {axis}, face {face}, {zero}");
                    assert!(hit::<true>(&ray, min, max, -5.0, f32::INFINITY), "axis {axis}, face {face}, {zero}");
                }
            }
        }
    }

    #[test]
    fn boxes_behind_the_origin_are_found_by_signed_queries_only() {
        let (min, max) = (Vec3::new(-1.0, -1.0, -3.0), Vec3::new(1.0, 1.0, -2.0));
        let ray = Ray::new(Vec3::ZERO, Vec3::Z);
        assert!(!hit_query(&ray, min, max, 0.0, f32::INFINITY));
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
            assert!(!hit_query(&ray, min, max, 0.0, f32::INFINITY), "{d}");
            assert!(!hit::<true>(&ray, min, max, f32::NEG_INFINITY, f32::INFINITY), "{d}");
        }
    }
}
