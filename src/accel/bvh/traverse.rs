//! The one traversal loop, shared by closest-hit and any-hit queries, and its SIMD paths.

use super::*;
use crate::accel::Nearest;
use crate::accel::simd::{self, SimdPath};
use crate::accel::slab::WideRay;
use crate::geometry::Ray;

/// How a wide node's eight child boxes are tested: two SSE operations, or one AVX operation. Both compute the
/// same operations in the same order (`slab.rs`), so the traversal visits the same nodes on every path.
pub(super) trait NodeTest {
    /// Per-ray constants.
    type Ray: Copy;
    /// An interval end, splat.
    type Splat: Copy;
    /// The constants of `ray`.
    fn ray<const SIGNED: bool>(ray: &Ray) -> Self::Ray;
    /// The interval end `t` as the boxes see it (see [`WideRay::limit`]), or `t` itself when `widen` is false.
    fn splat<const SIGNED: bool>(t: f32, widen: bool) -> Self::Splat;
    /// The hit mask (bit `k` for child `k`) and the children's entry distances.
    fn test<const SIGNED: bool>(
        r: &Self::Ray,
        n: &WideNode,
        t_lo: Self::Splat,
        t_hi: Self::Splat,
    ) -> (u32, [f32; WIDTH]);
}

/// The baseline path: SSE2, four boxes per operation.
pub(super) struct Sse;

impl NodeTest for Sse {
    type Ray = WideRay;
    type Splat = glam::Vec4;

    #[inline(always)]
    fn ray<const SIGNED: bool>(ray: &Ray) -> WideRay {
        WideRay::new::<SIGNED>(ray)
    }

    #[inline(always)]
    fn splat<const SIGNED: bool>(t: f32, widen: bool) -> glam::Vec4 {
        if widen { WideRay::limit::<SIGNED>(t) } else { glam::Vec4::splat(t) }
    }

    #[inline(always)]
    fn test<const SIGNED: bool>(r: &WideRay, n: &WideNode, t_lo: glam::Vec4, t_hi: glam::Vec4) -> (u32, [f32; WIDTH]) {
        let mut mask = 0u32;
        let mut d = [0f32; WIDTH];
        for g in 0..GROUPS {
            let (enter, hit) = r.test4::<SIGNED>(&n.planes, g, t_lo, t_hi);
            mask |= hit << (g * LANES);
            d[g * LANES..][..LANES].copy_from_slice(&enter.to_array());
        }
        (mask, d)
    }
}

/// The AVX2 and AVX-512 paths: eight boxes per operation. Only the entry points compiled with those features
/// (`query_avx2`, `query_avx512`) instantiate the traversal with it, and they run only where the processor has
/// them ([`simd::active`]).
#[cfg(target_arch = "x86_64")]
pub(super) struct Avx;

#[cfg(target_arch = "x86_64")]
impl NodeTest for Avx {
    type Ray = crate::accel::slab::avx::WideRay8;
    type Splat = std::arch::x86_64::__m256;

    #[inline(always)]
    fn ray<const SIGNED: bool>(ray: &Ray) -> Self::Ray {
        // SAFETY: reached only from the AVX entry points (see the type's documentation).
        unsafe { Self::Ray::new::<SIGNED>(ray) }
    }

    #[inline(always)]
    fn splat<const SIGNED: bool>(t: f32, widen: bool) -> Self::Splat {
        let t = if widen { WideRay::limit::<SIGNED>(t).x } else { t };
        // SAFETY: as above.
        unsafe { std::arch::x86_64::_mm256_set1_ps(t) }
    }

    #[inline(always)]
    fn test<const SIGNED: bool>(
        r: &Self::Ray,
        n: &WideNode,
        t_lo: Self::Splat,
        t_hi: Self::Splat,
    ) -> (u32, [f32; WIDTH]) {
        let mut d = [0f32; WIDTH];
        // SAFETY: as above; `d` holds eight floats.
        let mask = unsafe {
            let (enter, mask) = r.test8::<SIGNED>(&n.planes, t_lo, t_hi);
            std::arch::x86_64::_mm256_storeu_ps(d.as_mut_ptr(), enter);
            mask
        };
        (mask, d)
    }
}

impl Bvh {
    /// A query (`ANY`: any hit, else the closest) on the SIMD path [`simd::active`] chooses.
    #[inline(always)]
    pub(super) fn query<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        match simd::active() {
            // SAFETY: `simd::active` returns only paths the processor supports.
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => unsafe { self.query_avx2::<P, ANY>(prims, ray, t_min, t_max, c) },
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => unsafe { self.query_avx512::<P, ANY>(prims, ray, t_min, t_max, c) },
            _ => self.query_baseline::<P, ANY>(prims, ray, t_min, t_max, c),
        }
    }

    /// The baseline entry point. Kept out of line like the others, so that the dispatch above stays a few
    /// instructions (inlined, the traversal's stack made every query probe its pages).
    #[inline(never)]
    fn query_baseline<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        self.query_with::<Sse, P, ANY>(prims, ray, t_min, t_max, c)
    }

    /// The AVX2 entry point: the whole traversal, primitive tests included, compiled with AVX2 and FMA (no
    /// operation is fused: see [`simd`]).
    ///
    /// # Safety
    /// The processor must support [`SimdPath::Avx2`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt")]
    unsafe fn query_avx2<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        self.query_with::<Avx, P, ANY>(prims, ray, t_min, t_max, c)
    }

    /// The AVX-512 entry point: the AVX2 kernels compiled with AVX-512 F and VL as well.
    ///
    /// # Safety
    /// The processor must support [`SimdPath::Avx512`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,avx512f,avx512vl")]
    unsafe fn query_avx512<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        self.query_with::<Avx, P, ANY>(prims, ray, t_min, t_max, c)
    }

    /// The query with node test `K`, with the box test for a non-negative or a negative `t_min`.
    #[inline(always)]
    fn query_with<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        if t_min >= 0.0 {
            self.traverse::<K, P, ANY, false>(prims, ray, t_min, t_max, c)
        } else {
            self.traverse::<K, P, ANY, true>(prims, ray, t_min, t_max, c)
        }
    }

    /// The one traversal loop. `ANY` selects the early-exit occlusion query, `SIGNED` the box test for queries
    /// with a negative `t_min` (see `slab.rs`). The children of a wide node are tested together; the hit ones
    /// are visited nearest first (the others pushed, farthest deepest, with their entry distances, and skipped
    /// on pop if a closer hit was found). Shadow rays need any hit, not the nearest, and skip the sorting.
    #[inline(always)]
    fn traverse<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool, const SIGNED: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        let root = self.nodes.root?;
        // A wide root's own box is not tested: its children's tests reject a ray that misses it as well.
        if root.count > 0 {
            root.bounds.intersect_ray(ray, t_min, t_max)?;
        }
        let wide = &self.nodes.wide[..];
        let identity = self.identity_ids;
        let mut best = Nearest::new(t_max);
        // The interval's end as the boxes see it, and as popped entries are compared with: both widened, so that a
        // box holding a hit at exactly the best distance (a tie the rule may still prefer) is not culled.
        let mut t_hi = K::splat::<SIGNED>(t_max, true);
        let mut t_pop = WideRay::pop_limit::<SIGNED>(t_max);
        // Left uninitialised: zeroing the stack on every query is a visible share of a render.
        // Each level leaves at most WIDTH − 1 entries.
        let mut stack = [const { std::mem::MaybeUninit::<(u32, u32, f32)>::uninit() }; WIDTH * MAX_DEPTH];
        let mut sp = 0usize;
        // The node being visited: (wide node, 0) if interior, (first primitive, count) if a leaf.
        let (mut first, mut count) = (root.first, root.count);
        let slab = K::ray::<SIGNED>(ray);
        let t_lo = K::splat::<SIGNED>(t_min, false);
        let (mut visited, mut tests) = (u64::from(root.count > 0), 0u64);
        loop {
            if count > 0 {
                for i in 0..count {
                    let id = if identity { first + i } else { self.prim_ids[(first + i) as usize] };
                    tests += 1;
                    if let Some(h) = prims.intersect(id, ray, t_min, best.limit()) {
                        if ANY {
                            c.nodes_visited += visited;
                            c.intersection_tests += tests;
                            return Some(Hit { t: h.0, prim: id, u: h.1, v: h.2 });
                        }
                        if best.offer(id, h) {
                            t_hi = K::splat::<SIGNED>(best.t, true);
                            t_pop = WideRay::pop_limit::<SIGNED>(best.t);
                        }
                    }
                }
            } else {
                let n = &wide[first as usize];
                visited += WIDTH as u64;
                let (mut mask, d) = K::test::<SIGNED>(&slab, n, t_lo, t_hi);
                if mask != 0 {
                    let k = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    // The child visited next, kept in registers: only the others are pushed.
                    let mut near = (n.first[k], n.count[k], d[k]);
                    if mask != 0 {
                        // Two or more children hit: the nearest is visited next, the others pushed, farthest
                        // deepest. A valid traversal never fills the stack (its depth bounds it); a ray with a NaN
                        // or infinite direction, outside the supported range, would (its NaN slab parameters are
                        // ignored, so even unused slots, linked to node 0, pass) and stops here instead. The check
                        // also spares the writes their bounds checks.
                        if sp + WIDTH > stack.len() {
                            c.nodes_visited += visited;
                            c.intersection_tests += tests;
                            return best.hit();
                        }
                        let base = sp;
                        while mask != 0 {
                            let k = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            let mut entry = (n.first[k], n.count[k], d[k]);
                            // Any-hit queries visit the last hit child (the largest) first, in slot order.
                            if ANY || entry.2 <= near.2 {
                                std::mem::swap(&mut entry, &mut near);
                            }
                            // Insertion by distance, descending, among this node's entries (at most `WIDTH` − 1).
                            let mut j = sp;
                            if !ANY {
                                // SAFETY: entries base..sp were written above.
                                while j > base && unsafe { stack[j - 1].assume_init().2 } < entry.2 {
                                    stack[j] = stack[j - 1];
                                    j -= 1;
                                }
                            }
                            stack[j].write(entry);
                            sp += 1;
                        }
                    }
                    (first, count) = (near.0, near.1);
                    continue;
                }
            }
            // Pop the next node that can still hold a hit as near as the best.
            loop {
                if sp == 0 {
                    c.nodes_visited += visited;
                    c.intersection_tests += tests;
                    return best.hit();
                }
                sp -= 1;
                // SAFETY: entries below `sp` were written by the pushes above before `sp` was raised past them.
                let (f, n, t_enter) = unsafe { stack[sp].assume_init() };
                if t_enter <= t_pop {
                    (first, count) = (f, n);
                    break;
                }
            }
        }
    }
}
