//! The box test of a whole packet of rays at once, for the BVH's packet traversal (`bvh/packet.rs`): interval
//! arithmetic over the packet's origins and reciprocal directions (Boulos et al., "Geometric and Arithmetic
//! Culling Methods for Entire Ray Packets", 2006; Wald et al., "Ray Tracing Deformable Scenes Using Dynamic
//! Bounding Volume Hierarchies", ACM TOG 2007), one test per node for every ray of the packet.
//!
//! The test is conservative in floating point, not just in exact arithmetic: it culls a box only if the
//! single-ray test of `slab.rs` culls it for every ray of the packet. That single-ray test computes each slab
//! parameter as `fl(fl(q − o) · r)` (plane `q`, origin `o`, reciprocal `r`), and rounding to nearest is monotone
//! in each operand, so the bound over the packet is the same expression at the corners of the intervals:
//! - entering a slab, `min(fl(d · r_lo), fl(d · r_hi))` with `d = fl(q − o)` at the origin that makes `d` least
//!   (for a positive direction) or, for a negative one, greatest: a lower bound of every ray's entry;
//! - leaving it, `max(...)` of the same form at the opposite origin, with the reciprocals the single-ray test
//!   leaves with (scaled by `1 + T_SLACK`, each rounded as it rounds them): an upper bound of every ray's exit.
//!
//! `max` and `min` are monotone too, so the packet's entry is at most each ray's and its exit at least each
//! ray's: a box one ray enters, the packet enters. This needs every reciprocal finite and normal, and finite
//! once scaled for the far planes, and of one sign per axis across the packet (no NaN slab parameters, no
//! interval straddling zero), and non-negative `t_min` (the single-ray test's unsigned form);
//! [`PacketSlab::new`] refuses other packets, which are traced ray by ray.

use crate::accel::RayQuery;
use crate::accel::bvh::{GROUPS, LANES, Plane8};
use crate::accel::lanes::Lanes;
use crate::accel::slab::WideRay;
use crate::geometry::robust::T_SLACK;
use crate::geometry::{Ray, Vec3};
use glam::Vec4;

/// Most rays in a packet (at most 32: the packet traversal keeps its rays as `u32` masks).
pub(crate) const PACKET: usize = 16;
const _: () = assert!(PACKET <= 32 && PACKET.is_multiple_of(8));

/// One float per ray of a packet, aligned for the widest lanes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct PerRay(pub(crate) [f32; PACKET]);

/// The rays of a packet side by side, one lane per ray, for the single-ray test of `slab.rs` on one box and
/// every ray at once: the same operations in the same order on each lane, so each ray's answer and entry
/// distance are bit for bit those of its own test (the packet's rays have no NaN slab parameters, see
/// [`PacketSlab`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct PacketRays {
    near: [usize; 3],
    far: [usize; 3],
    o: [PerRay; 3],
    inv: [PerRay; 3],
    inv_far: [PerRay; 3],
    t_lo: PerRay,
    /// Each ray's interval end as the boxes see it (`WideRay::limit` of its best distance); −∞ for rays that
    /// take no more part (and lanes beyond the packet), which then enter nothing.
    pub(crate) t_hi: PerRay,
}

impl PacketRays {
    /// The rays of `qs` (at most [`PACKET`], one [`PacketSlab`] accepts).
    #[inline(always)]
    pub(crate) fn new(qs: &[RayQuery]) -> Self {
        let first = &qs[0].ray;
        let neg = first.inv_dir.cmplt(Vec3::ZERO);
        let far_scale = 1.0 + T_SLACK;
        let mut r = PacketRays {
            near: [0, 1, 2].map(|a| if neg.test(a) { a + 3 } else { a }),
            far: [0, 1, 2].map(|a| if neg.test(a) { a } else { a + 3 }),
            o: [PerRay([0.0; PACKET]); 3],
            inv: [PerRay([1.0; PACKET]); 3],
            inv_far: [PerRay([1.0; PACKET]); 3],
            t_lo: PerRay([0.0; PACKET]),
            t_hi: PerRay([f32::NEG_INFINITY; PACKET]),
        };
        for (i, q) in qs.iter().take(PACKET).enumerate() {
            let (o, inv) = (q.ray.origin.to_array(), q.ray.inv_dir.to_array());
            let inv_far = (q.ray.inv_dir * far_scale).to_array();
            for a in 0..3 {
                r.o[a].0[i] = o[a];
                r.inv[a].0[i] = inv[a];
                r.inv_far[a].0[i] = inv_far[a];
            }
            r.t_lo.0[i] = q.t_min;
            r.t_hi.0[i] = WideRay::limit::<false>(q.t_max).x;
        }
        r
    }

    /// The rays (bit `i` for ray `i`) that enter child `k` of the planes `p`, their entry distances stored into
    /// `enter`.
    ///
    /// # Safety
    /// The processor must support the instruction set of `L`.
    #[inline(always)]
    pub(crate) unsafe fn test<L: Lanes>(&self, p: &[Plane8; 6], k: usize, enter: &mut PerRay) -> u32 {
        let (g, lane) = (k / LANES % GROUPS, k % LANES);
        // Indexed directly rather than through `array::map`, whose closure the compiler may leave out of line,
        // compiled without the caller's instruction set.
        let (mut n, mut f) = ([0.0; 3], [0.0; 3]);
        for a in 0..3 {
            (n[a], f[a]) = (p[self.near[a]].0[g][lane], p[self.far[a]].0[g][lane]);
        }
        let mut mask = 0u32;
        for at in (0..PACKET).step_by(L::N) {
            // SAFETY: the caller's (the instruction set); each `PerRay` holds PACKET floats aligned to 64 bytes,
            // and `at` is a multiple of `L::N`, which divides PACKET.
            unsafe {
                // The single-ray test's operations in its order (`slab.rs`).
                let e = slab::<L>(n[1], &self.o[1], &self.inv[1], at)
                    .max(slab::<L>(n[2], &self.o[2], &self.inv[2], at))
                    .max(slab::<L>(n[0], &self.o[0], &self.inv[0], at).max(L::load(self.t_lo.0.as_ptr().add(at))));
                let x = slab::<L>(f[1], &self.o[1], &self.inv_far[1], at)
                    .min(slab::<L>(f[2], &self.o[2], &self.inv_far[2], at))
                    .min(slab::<L>(f[0], &self.o[0], &self.inv_far[0], at).min(L::load(self.t_hi.0.as_ptr().add(at))));
                mask |= e.le(x).bits() << at;
                e.store(&mut enter.0[at..]);
            }
        }
        mask
    }
}

/// `(q − o) · r` for the rays `at..at + L::N`, `q` one plane of one box.
///
/// # Safety
/// As [`PacketRays::test`], and `at + L::N <= PACKET`.
#[inline(always)]
unsafe fn slab<L: Lanes>(q: f32, o: &PerRay, r: &PerRay, at: usize) -> L {
    // SAFETY: the caller's.
    unsafe { L::splat(q).sub(L::load(o.0.as_ptr().add(at))).mul(L::load(r.0.as_ptr().add(at))) }
}

/// How close together a packet's rays must be for [`PacketSlab::new`] to take them. The interval bound is exact
/// for rays of one origin and one direction and loosens with their spread: a packet of rays that share their
/// direction signs but point up to ninety degrees apart, or start across the scene, enters many times the
/// boxes its rays do, and traced ray by ray it runs several times faster (BENCHMARKS.md, "Packets of
/// incoherent rays"). Rays of one origin are not limited in direction: their bound is exact in the origin,
/// and the samples of an area light from one shading point, which spread widely, pay as a packet.
/// The default takes packets of one origin only (a spread of zero): the limits of a tree that has not set its
/// own (`Bvh::limit_packets`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Coherence {
    /// Least cosine of the angle between the first ray's direction and any other's, for rays of several
    /// origins.
    pub(crate) min_cos: f32,
    /// Largest extent of the origins' bounding box on any axis.
    pub(crate) max_spread: f32,
}

impl Default for Coherence {
    fn default() -> Self {
        Coherence { min_cos: 1.0, max_spread: 0.0 }
    }
}

#[cfg(test)]
impl Coherence {
    /// No limit (the interval test is conservative for any spread), for the tests of the bound itself.
    pub(crate) const ANY: Coherence = Coherence { min_cos: f32::NEG_INFINITY, max_spread: f32::INFINITY };
}

/// Interval constants of a packet of rays for the four-box test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PacketSlab {
    /// Plane (0–5) a slab is entered at, per axis, as in the single-ray test (the packet shares the signs).
    near: [usize; 3],
    /// Plane a slab is left at.
    far: [usize; 3],
    /// The origin coordinate giving the least entry, per axis, splat.
    o_near: [Vec4; 3],
    /// The origin coordinate giving the greatest exit.
    o_far: [Vec4; 3],
    /// Least and greatest reciprocal direction, per axis.
    inv: [[Vec4; 2]; 3],
    /// Least and greatest reciprocal for the far planes (each ray's scaled by `1 + T_SLACK`).
    inv_far: [[Vec4; 2]; 3],
}

impl PacketSlab {
    /// The constants of the packet `rays` (each with a non-negative `t_min`), or `None` when it is empty, does
    /// not share the direction signs with finite, normal reciprocals, finite once scaled for the far planes (see
    /// the module's documentation), or spreads further than `limits`. (Inlined, so that it is compiled with its
    /// caller's instruction set.)
    #[inline(always)]
    pub(crate) fn new<'a, I>(rays: I, limits: Coherence) -> Option<Self>
    where
        I: IntoIterator<Item = &'a Ray>,
        I::IntoIter: Clone,
    {
        let mut rays = rays.into_iter();
        let all = rays.clone();
        let first = rays.next()?;
        let signs = first.inv_dir.cmplt(Vec3::ZERO).bitmask();
        let (mut o_lo, mut o_hi) = (first.origin, first.origin);
        let (mut inv_lo, mut inv_hi) = (first.inv_dir, first.inv_dir);
        let mut usable = true;
        for r in std::iter::once(first).chain(rays) {
            // Incoherent rays differ in sign within a ray or two: they leave at once.
            if r.inv_dir.cmplt(Vec3::ZERO).bitmask() != signs {
                return None;
            }
            // Finite and normal: |r| in [MIN_POSITIVE, ∞), which also rules out NaN.
            let a = r.inv_dir.abs();
            usable &= (a.cmpge(Vec3::splat(f32::MIN_POSITIVE)) & a.cmplt(Vec3::INFINITY)).all();
            (o_lo, o_hi) = (o_lo.min(r.origin), o_hi.max(r.origin));
            (inv_lo, inv_hi) = (inv_lo.min(r.inv_dir), inv_hi.max(r.inv_dir));
        }
        if (o_hi - o_lo).max_element() > limits.max_spread {
            return None;
        }
        // The direction limit, for rays of several origins only: a second pass, which packets of one origin
        // (camera rays, most packets) skip.
        let min_dot = limits.min_cos * first.len;
        if o_lo != o_hi && !all.into_iter().all(|r| r.dir.dot(first.dir) >= min_dot * r.len) {
            return None;
        }
        // Rounding is monotone, so the scaled reciprocals' extremes are the extremes' scaled. A reciprocal within
        // `T_SLACK` of the largest float scales to infinity, where an origin on a far plane would give the
        // single-ray test a NaN exit: such packets go ray by ray too.
        let far_scale = 1.0 + T_SLACK;
        let (far_lo, far_hi) = (inv_lo * far_scale, inv_hi * far_scale);
        if !(usable && far_lo.is_finite() && far_hi.is_finite()) {
            return None;
        }
        // Plain loops rather than `array::map`, whose closures the compiler may leave out of line, compiled
        // without the caller's instruction set.
        let mut p = PacketSlab {
            near: [0; 3],
            far: [0; 3],
            o_near: [Vec4::ZERO; 3],
            o_far: [Vec4::ZERO; 3],
            inv: [[Vec4::ZERO; 2]; 3],
            inv_far: [[Vec4::ZERO; 2]; 3],
        };
        for a in 0..3 {
            let neg = signs & 1 << a != 0;
            (p.near[a], p.far[a]) = if neg { (a + 3, a) } else { (a, a + 3) };
            let (lo, hi) = (Vec4::splat(o_lo[a]), Vec4::splat(o_hi[a]));
            // The origin that makes `q − o` least enters first: the greatest origin for a positive direction, the
            // least for a negative one.
            (p.o_near[a], p.o_far[a]) = if neg { (lo, hi) } else { (hi, lo) };
            p.inv[a] = [Vec4::splat(inv_lo[a]), Vec4::splat(inv_hi[a])];
            p.inv_far[a] = [Vec4::splat(far_lo[a]), Vec4::splat(far_hi[a])];
        }
        Some(p)
    }

    /// Tests boxes `4g..4g + 4` of `p` against the interval from `t_lo` (the packet's least `t_min`, splat) to
    /// `t_hi` (`WideRay::limit` of the packet's greatest best distance): lower bounds of the rays' entry
    /// distances, and a mask with bit `k` set unless every ray misses box `4g + k`.
    #[inline(always)]
    pub(crate) fn test4(&self, p: &[Plane8; 6], g: usize, t_lo: Vec4, t_hi: Vec4) -> (Vec4, u32) {
        let q = |i: usize| p[i].0[g];
        let enter = |a: usize| {
            let d = q(self.near[a]) - self.o_near[a];
            (d * self.inv[a][0]).min(d * self.inv[a][1])
        };
        let exit = |a: usize| {
            let d = q(self.far[a]) - self.o_far[a];
            (d * self.inv_far[a][0]).max(d * self.inv_far[a][1])
        };
        // Two levels of `max` and `min` (the reciprocals are finite, so no slab parameter is NaN).
        let enter = enter(1).max(enter(2)).max(enter(0).max(t_lo));
        let exit = exit(1).min(exit(2)).min(exit(0).min(t_hi));
        (enter, enter.cmple(exit).bitmask())
    }
}

/// The same test on eight boxes at once in AVX registers, for the AVX2 and AVX-512 paths.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx {
    use super::*;
    use std::arch::x86_64::*;

    /// Four lanes twice.
    ///
    /// # Safety
    /// The processor must support AVX.
    #[inline(always)]
    unsafe fn wide(x: Vec4) -> __m256 {
        // SAFETY: the caller's.
        unsafe { _mm256_set_m128(x.into(), x.into()) }
    }

    /// Interval constants of a packet for the eight-box test.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct PacketSlab8 {
        near: [usize; 3],
        far: [usize; 3],
        o_near: [__m256; 3],
        o_far: [__m256; 3],
        inv: [[__m256; 2]; 3],
        inv_far: [[__m256; 2]; 3],
    }

    impl PacketSlab8 {
        /// The constants of `s` in AVX registers.
        ///
        /// # Safety
        /// The processor must support AVX; inlined into the AVX entry points, it must only be called from them.
        #[inline(always)]
        pub(crate) unsafe fn new(s: &PacketSlab) -> Self {
            let mut w = PacketSlab8 {
                near: s.near,
                far: s.far,
                // SAFETY: the caller's (AVX is available).
                o_near: [unsafe { _mm256_setzero_ps() }; 3],
                o_far: [unsafe { _mm256_setzero_ps() }; 3],
                inv: [[unsafe { _mm256_setzero_ps() }; 2]; 3],
                inv_far: [[unsafe { _mm256_setzero_ps() }; 2]; 3],
            };
            for a in 0..3 {
                // SAFETY: as above.
                unsafe {
                    w.o_near[a] = wide(s.o_near[a]);
                    w.o_far[a] = wide(s.o_far[a]);
                    for j in 0..2 {
                        w.inv[a][j] = wide(s.inv[a][j]);
                        w.inv_far[a][j] = wide(s.inv_far[a][j]);
                    }
                }
            }
            w
        }

        /// Tests the eight boxes of `p` (see [`PacketSlab::test4`]).
        ///
        /// # Safety
        /// The processor must support AVX; inlined into the AVX entry points, it must only be called from them.
        #[inline(always)]
        pub(crate) unsafe fn test8(&self, p: &[Plane8; 6], t_lo: __m256, t_hi: __m256) -> (__m256, u32) {
            // SAFETY: the caller's (AVX is available). No closures here: they would not inherit the callers'
            // target features, and the intrinsics in them would become calls.
            unsafe {
                let e0 = self.enter(p, 0);
                let e1 = self.enter(p, 1);
                let e2 = self.enter(p, 2);
                let x0 = self.exit(p, 0);
                let x1 = self.exit(p, 1);
                let x2 = self.exit(p, 2);
                let enter = _mm256_max_ps(_mm256_max_ps(e1, e2), _mm256_max_ps(e0, t_lo));
                let exit = _mm256_min_ps(_mm256_min_ps(x1, x2), _mm256_min_ps(x0, t_hi));
                (enter, _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(enter, exit)) as u32)
            }
        }

        /// The lower bound of the entries into the slabs of axis `a`.
        ///
        /// # Safety
        /// As [`PacketSlab8::test8`].
        #[inline(always)]
        unsafe fn enter(&self, p: &[Plane8; 6], a: usize) -> __m256 {
            // SAFETY: the caller's; a `Plane8` is 32 bytes, 32-byte aligned.
            unsafe {
                let d = _mm256_sub_ps(_mm256_load_ps(p[self.near[a]].0.as_ptr().cast::<f32>()), self.o_near[a]);
                _mm256_min_ps(_mm256_mul_ps(d, self.inv[a][0]), _mm256_mul_ps(d, self.inv[a][1]))
            }
        }

        /// The upper bound of the exits from the slabs of axis `a`.
        ///
        /// # Safety
        /// As [`PacketSlab8::test8`].
        #[inline(always)]
        unsafe fn exit(&self, p: &[Plane8; 6], a: usize) -> __m256 {
            // SAFETY: as in `enter`.
            unsafe {
                let d = _mm256_sub_ps(_mm256_load_ps(p[self.far[a]].0.as_ptr().cast::<f32>()), self.o_far[a]);
                _mm256_max_ps(_mm256_mul_ps(d, self.inv_far[a][0]), _mm256_mul_ps(d, self.inv_far[a][1]))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::slab::WideRay;

    fn planes(boxes: &[(Vec3, Vec3); 4]) -> [Plane8; 6] {
        let mut p = [Plane8([Vec4::ZERO; 2]); 6];
        for (k, (lo, hi)) in boxes.iter().enumerate() {
            for a in 0..3 {
                p[a].0[0][k] = lo[a];
                p[a + 3].0[0][k] = hi[a];
            }
        }
        p
    }

    /// A small deterministic generator, so the test needs no seed plumbing.
    fn next(state: &mut u64) -> f32 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    #[test]
    fn the_packet_enters_every_box_one_of_its_rays_enters_and_bounds_its_entry() {
        let mut s = 7u64;
        let mut checked = 0;
        for _ in 0..4000 {
            // A packet from nearby origins in nearby directions, and boxes around where it goes; some boxes
            // thin or flat so that rays graze them.
            let o = Vec3::new(next(&mut s), next(&mut s), next(&mut s)) * 4.0 - 2.0;
            let d = Vec3::new(next(&mut s) - 0.5, next(&mut s) - 0.5, next(&mut s) - 0.5).normalize_or(Vec3::X);
            let spread = [1e-6, 1e-3, 0.1][(next(&mut s) * 3.0) as usize % 3];
            let rays: Vec<Ray> = (0..16)
                .map(|_| {
                    let jitter = |s: &mut u64| Vec3::new(next(s) - 0.5, next(s) - 0.5, next(s) - 0.5) * spread;
                    Ray::new(o + jitter(&mut s), d + jitter(&mut s))
                })
                .collect();
            let Some(packet) = PacketSlab::new(&rays, Coherence::ANY) else { continue };
            let boxes: [(Vec3, Vec3); 4] = std::array::from_fn(|_| {
                let c = o + d * (next(&mut s) * 6.0) + Vec3::new(next(&mut s), next(&mut s), next(&mut s)) - 0.5;
                let h = Vec3::new(next(&mut s), next(&mut s), next(&mut s)) * [0.0, 1e-4, 0.3][checked % 3];
                (c - h, c + h)
            });
            let p = planes(&boxes);
            let t_lo = next(&mut s) * 2.0;
            let t_hi = if next(&mut s) < 0.5 { f32::INFINITY } else { t_lo + next(&mut s) * 4.0 };
            let (enter, mask) = packet.test4(&p, 0, Vec4::splat(t_lo), WideRay::limit::<false>(t_hi));
            for ray in &rays {
                let w = WideRay::new::<false>(ray);
                let (e, m) = w.test4::<false>(&p, 0, Vec4::splat(t_lo), WideRay::limit::<false>(t_hi));
                assert_eq!(m & !mask, 0, "a ray enters a box the packet does not");
                for k in 0..4 {
                    if m & 1 << k != 0 {
                        assert!(enter[k] <= e[k], "packet entry {} after a ray's {}", enter[k], e[k]);
                    }
                }
            }
            checked += 1;
        }
        assert!(checked > 3000, "only {checked} packets usable");
    }

    #[test]
    fn packets_with_mixed_signs_or_zero_components_are_refused() {
        let o = Vec3::ZERO;
        assert!(
            PacketSlab::new(
                &[Ray::new(o, Vec3::new(1.0, 1.0, 1.0)), Ray::new(o, Vec3::new(-1.0, 1.0, 1.0))],
                Coherence::ANY
            )
            .is_none()
        );
        assert!(PacketSlab::new(&[Ray::new(o, Vec3::new(1.0, 0.0, 1.0))], Coherence::ANY).is_none());
        assert!(PacketSlab::new(&[Ray::new(o, Vec3::new(1.0, -0.0, 1.0))], Coherence::ANY).is_none());
        assert!(PacketSlab::new(&[] as &[Ray], Coherence::ANY).is_none());
        assert!(
            PacketSlab::new(
                &[Ray::new(o, Vec3::new(1.0, -1.0, 1.0)), Ray::new(o, Vec3::new(2.0, -1.0, 3.0))],
                Coherence::ANY
            )
            .is_some()
        );
    }

    #[test]
    fn packets_spread_wide_in_direction_or_origin_are_refused() {
        // Origins within 0.5 of each other on every axis, directions within about six degrees.
        let limits = Coherence { min_cos: 0.995, max_spread: 0.5 };
        let o = Vec3::ZERO;
        let tight = [Ray::new(o, Vec3::new(1.0, 0.5, 0.25)), Ray::new(Vec3::splat(0.1), Vec3::new(3.0, 1.56, 0.75))];
        assert!(PacketSlab::new(&tight, limits).is_some());
        // The same signs, 25 degrees apart.
        let wide = [Ray::new(o, Vec3::new(1.0, 0.1, 0.1)), Ray::new(Vec3::splat(0.1), Vec3::new(1.0, 0.6, 0.1))];
        assert!(PacketSlab::new(&wide, limits).is_none());
        assert!(PacketSlab::new(&wide, Coherence::ANY).is_some());
        // From one origin, any spread of directions.
        let one_origin = [wide[0], Ray::new(o, wide[1].dir)];
        assert!(PacketSlab::new(&one_origin, limits).is_some());
        // Parallel, a fifth of the extent apart.
        let apart = [Ray::new(o, Vec3::ONE), Ray::new(Vec3::new(0.0, 2.0, 0.0), Vec3::ONE)];
        assert!(PacketSlab::new(&apart, limits).is_none());
        assert!(PacketSlab::new(&apart, Coherence::ANY).is_some());
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx_test_agrees_with_the_sse_test() {
        if !crate::accel::simd::SimdPath::Avx2.is_available() {
            return;
        }
        use std::arch::x86_64::*;
        let rays =
            [Ray::new(Vec3::ZERO, Vec3::new(1.0, -0.5, 0.25)), Ray::new(Vec3::splat(0.01), Vec3::new(1.0, -0.4, 0.3))];
        let packet = PacketSlab::new(&rays, Coherence::ANY).unwrap();
        let boxes = [
            (Vec3::new(1.0, -1.0, 0.0), Vec3::new(2.0, 0.0, 1.0)),
            (Vec3::new(-2.0, -1.0, -1.0), Vec3::new(-1.0, 1.0, 1.0)),
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            (Vec3::new(3.0, -2.0, 0.5), Vec3::new(3.0, -1.0, 1.5)),
        ];
        let mut p = planes(&boxes);
        for plane in &mut p {
            plane.0[1] = plane.0[0];
        }
        let (e4, m4) = packet.test4(&p, 0, Vec4::ZERO, Vec4::splat(f32::INFINITY));
        // SAFETY: AVX is available.
        let (e8, m8) = unsafe {
            let p8 = avx::PacketSlab8::new(&packet);
            p8.test8(&p, _mm256_setzero_ps(), _mm256_set1_ps(f32::INFINITY))
        };
        let mut e = [0f32; 8];
        // SAFETY: `e` holds eight floats.
        unsafe { _mm256_storeu_ps(e.as_mut_ptr(), e8) };
        assert_eq!(m8, m4 | m4 << 4);
        assert_eq!(m4, 0b1001);
        for k in 0..4 {
            assert_eq!(e[k].to_bits(), e4[k].to_bits());
        }
    }
}
