//! The one traversal loop, shared by closest-hit and any-hit queries, and its SIMD paths.

use super::*;
use crate::accel::packet_slab::PacketSlab;
use crate::accel::simd::{self, SimdPath};
use crate::accel::slab::WideRay;
use crate::accel::{Nearest, test_primitive};
use crate::geometry::Ray;

/// How a wide node's eight child boxes are tested: two SSE operations, or one AVX operation. Both compute the
/// same operations in the same order (`slab.rs`), so the traversal visits the same nodes on every path.
pub(super) trait NodeTest {
    /// Per-ray constants.
    type Ray: Copy;
    /// An interval end, splat.
    type Splat: Copy;
    /// The lanes the primitive packs are tested with on this path.
    type Lanes: crate::accel::lanes::Lanes;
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
    /// Interval constants of a packet of rays (see `packet_slab.rs`).
    type Packet: Copy;
    /// The packet constants of `s`.
    fn packet(s: &PacketSlab) -> Self::Packet;
    /// The packet's hit mask (bit `k` unless every ray misses child `k`) and lower bounds of the rays' entry
    /// distances.
    fn test_packet(p: &Self::Packet, n: &WideNode, t_lo: Self::Splat, t_hi: Self::Splat) -> (u32, [f32; WIDTH]);
    /// The mask of `n`'s leaf children (bit `k` for slot `k`).
    #[inline(always)]
    fn leaves(n: &WideNode) -> u32 {
        n.count.iter().enumerate().fold(0, |m, (k, &c)| m | u32::from(c != 0) << k)
    }
}

/// The baseline path: SSE2, four boxes per operation.
pub(super) struct Sse;

impl NodeTest for Sse {
    type Ray = WideRay;
    type Splat = glam::Vec4;
    type Lanes = glam::Vec4;
    type Packet = PacketSlab;

    #[inline(always)]
    fn ray<const SIGNED: bool>(ray: &Ray) -> WideRay {
        WideRay::new::<SIGNED>(ray)
    }

    #[inline(always)]
    fn packet(s: &PacketSlab) -> PacketSlab {
        *s
    }

    #[inline(always)]
    fn test_packet(p: &PacketSlab, n: &WideNode, t_lo: glam::Vec4, t_hi: glam::Vec4) -> (u32, [f32; WIDTH]) {
        let mut mask = 0u32;
        let mut d = [0f32; WIDTH];
        for g in 0..GROUPS {
            let (enter, hit) = p.test4(&n.planes, g, t_lo, t_hi);
            mask |= hit << (g * LANES);
            d[g * LANES..][..LANES].copy_from_slice(&enter.to_array());
        }
        (mask, d)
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
/// (`query_avx2`, `query_avx512`, and the packet traversal's `packets_avx2`, `packets_avx512`) instantiate the
/// traversals with it, and they run only where the processor has them ([`simd::active`]). `MASKS`, for
/// `query_avx512` only, compares the boxes' entries and exits straight into an AVX-512 mask register: one step
/// fewer than a comparison and a `movemask` on the path from one node to the next.
#[cfg(target_arch = "x86_64")]
pub(super) struct Avx<const MASKS: bool = false>;

#[cfg(target_arch = "x86_64")]
impl<const MASKS: bool> NodeTest for Avx<MASKS> {
    type Ray = crate::accel::slab::avx::WideRay8;
    type Splat = std::arch::x86_64::__m256;
    type Lanes = crate::accel::lanes::Avx8;
    type Packet = crate::accel::packet_slab::avx::PacketSlab8;

    #[inline(always)]
    fn ray<const SIGNED: bool>(ray: &Ray) -> Self::Ray {
        // SAFETY: reached only from the AVX entry points (see the type's documentation).
        unsafe { Self::Ray::new::<SIGNED>(ray) }
    }

    #[inline(always)]
    fn packet(s: &PacketSlab) -> Self::Packet {
        // SAFETY: as above.
        unsafe { Self::Packet::new(s) }
    }

    #[inline(always)]
    fn test_packet(p: &Self::Packet, n: &WideNode, t_lo: Self::Splat, t_hi: Self::Splat) -> (u32, [f32; WIDTH]) {
        let mut d = [0f32; WIDTH];
        // SAFETY: as above; `d` holds eight floats.
        let mask = unsafe {
            let (enter, mask) = p.test8(&n.planes, t_lo, t_hi);
            std::arch::x86_64::_mm256_storeu_ps(d.as_mut_ptr(), enter);
            mask
        };
        (mask, d)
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
            let (enter, mask) = r.test8::<SIGNED, MASKS>(&n.planes, t_lo, t_hi);
            std::arch::x86_64::_mm256_storeu_ps(d.as_mut_ptr(), enter);
            mask
        };
        (mask, d)
    }

    #[inline(always)]
    fn leaves(n: &WideNode) -> u32 {
        use std::arch::x86_64::*;
        // SAFETY: as above; `count` is eight `u32`.
        unsafe {
            let c = _mm256_loadu_si256(n.count.as_ptr().cast());
            let interior = _mm256_cmpeq_epi32(c, _mm256_setzero_si256());
            !(_mm256_movemask_ps(_mm256_castsi256_ps(interior)) as u32) & 0xff
        }
    }
}

/// The lowest slot set in a non-empty child mask, as an index the compiler knows is below `WIDTH` (so the reads
/// of the node's arrays it indexes need no bounds checks).
#[inline(always)]
pub(super) fn slot(mask: u32) -> usize {
    const _: () = assert!(WIDTH.is_power_of_two());
    mask.trailing_zeros() as usize & (WIDTH - 1)
}

/// The children of `mask` entered at `d` no later than `t`.
#[inline(always)]
pub(super) fn entered_by(mask: u32, d: &[f32; WIDTH], t: f32) -> u32 {
    let mut kept = mask;
    let mut m = mask;
    while m != 0 {
        let k = slot(m);
        m &= m - 1;
        if d[k] > t {
            kept &= !(1 << k);
        }
    }
    kept
}

/// Of the hit children `mask` (not empty) of a node, as entries made by `entry`, returns the one to visit next
/// and pushes the others on `stack` above `sp`: the nearest by `key` is visited next and the others pushed
/// farthest deepest, so they pop nearest first; any-hit queries, which need no order, visit the last and push
/// the others in slot order. Returns `None`, pushing nothing, when the stack has no room for a node's children.
#[inline(always)]
pub(super) fn push_hit_children<E: Copy, const ANY: bool>(
    stack: &mut [std::mem::MaybeUninit<E>],
    sp: &mut usize,
    mut mask: u32,
    entry: impl Fn(usize) -> E,
    key: impl Fn(&E) -> f32,
) -> Option<E> {
    let k = slot(mask);
    mask &= mask - 1;
    // The child visited next, kept in registers: only the others are pushed.
    let mut near = entry(k);
    if mask == 0 {
        return Some(near);
    }
    // The check also spares the writes below their bounds checks.
    if *sp + WIDTH > stack.len() {
        return None;
    }
    let base = *sp;
    while mask != 0 {
        let k = slot(mask);
        mask &= mask - 1;
        let mut e = entry(k);
        if ANY || key(&e) <= key(&near) {
            std::mem::swap(&mut e, &mut near);
        }
        // Insertion by distance, descending, among this node's entries (at most `WIDTH` − 1).
        let mut j = *sp;
        if !ANY {
            // SAFETY: entries base..sp were written above.
            while j > base && key(unsafe { stack[j - 1].assume_init_ref() }) < key(&e) {
                stack[j] = stack[j - 1];
                j -= 1;
            }
        }
        stack[j].write(e);
        *sp += 1;
    }
    Some(near)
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
        self.query_with::<Avx<true>, P, ANY>(prims, ray, t_min, t_max, c)
    }

    /// The query with node test `K`, with the box test for a non-negative or a negative `t_min`, and leaves
    /// tested in batches where the primitive set asks for it ([`PrimitiveSet::batches_leaves`]).
    #[inline(always)]
    pub(super) fn query_with<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        // The fast box test needs `t_min ≥ 0` and no `0 · ∞` (see `slab.rs`); other queries take the signed one.
        match (WideRay::fast_applies(ray, t_min), self.identity_ids && prims.batches_leaves()) {
            (true, true) => self.traverse::<K, P, ANY, false, true>(prims, ray, t_min, t_max, c),
            (true, false) => self.traverse::<K, P, ANY, false, false>(prims, ray, t_min, t_max, c),
            (false, true) => self.traverse::<K, P, ANY, true, true>(prims, ray, t_min, t_max, c),
            (false, false) => self.traverse::<K, P, ANY, true, false>(prims, ray, t_min, t_max, c),
        }
    }

    /// The one traversal loop. `ANY` selects the early-exit occlusion query, `SIGNED` the box test for the queries
    /// the fast one does not take ([`WideRay::fast_applies`]: a negative `t_min`, or a reciprocal direction that is
    /// not finite). The children of a wide node are tested together; the hit ones are visited nearest first (the
    /// others pushed, farthest deepest, with their entry distances, and skipped on pop if a closer hit was
    /// found). Shadow rays need any hit, not the nearest, and skip the sorting.
    ///
    /// With `BATCH`, the leaves among a node's hit children are not pushed but tested there and then, their
    /// primitives together (they are adjacent, see `group_leaves`), so a primitive set that tests several at
    /// once (triangle packs) gets them in one call. Without it every leaf goes through the stack like a node,
    /// which culls the leaves behind a hit found in a nearer one: the better order for primitives tested one
    /// at a time, and for overlapping ones (spheres).
    #[inline(always)]
    fn traverse<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool, const SIGNED: bool, const BATCH: bool>(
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
        let mut best = Nearest::new(t_max);
        if BATCH && root.count > 0 {
            // A root that is a leaf. Otherwise a batching traversal visits interior nodes only (it tests their leaf
            // children there), so its loop has no leaf case: less code, and one value fewer live in it.
            self.test_range::<K, P, ANY>(prims, root.first, root.count, ray, t_min, &mut best);
            c.nodes_visited += 1;
            c.intersection_tests += u64::from(root.count);
            return best.hit();
        }
        let wide = &self.nodes.wide[..];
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
        'visit: loop {
            if !BATCH && count > 0 {
                tests += u64::from(count);
                if self.test_each::<P, ANY>(prims, first, count, ray, t_min, &mut best) {
                    if ANY {
                        break;
                    }
                    t_hi = K::splat::<SIGNED>(best.t, true);
                    t_pop = WideRay::pop_limit::<SIGNED>(best.t);
                }
            } else {
                let n = &wide[first as usize];
                visited += WIDTH as u64;
                let (mut mask, d) = K::test::<SIGNED>(&slab, n, t_lo, t_hi);
                if BATCH {
                    let leaves = mask & K::leaves(n);
                    if leaves != 0 {
                        mask &= !leaves;
                        let (count, taken) = self.test_leaves::<K, P, ANY>(prims, n, leaves, ray, t_min, &mut best);
                        tests += count;
                        if taken {
                            if ANY {
                                break;
                            }
                            t_hi = K::splat::<SIGNED>(best.t, true);
                            t_pop = WideRay::pop_limit::<SIGNED>(best.t);
                            // Children entered beyond the new best are not visited.
                            mask = entered_by(mask, &d, t_pop);
                        }
                    }
                }
                if mask != 0 {
                    // A valid traversal never fills the stack (its depth bounds it); a ray with a NaN or infinite
                    // direction, outside the supported range, would (its NaN slab parameters are ignored, so even
                    // unused slots, linked to node 0, pass) and stops here instead.
                    let entry = |k: usize| (n.first[k], n.count[k], d[k]);
                    let Some(near) = push_hit_children::<_, ANY>(&mut stack, &mut sp, mask, entry, |e| e.2) else {
                        break;
                    };
                    (first, count) = (near.0, near.1);
                    continue;
                }
            }
            // Pop the next node that can still hold a hit as near as the best.
            while sp > 0 {
                sp -= 1;
                // SAFETY: entries below `sp` were written by the pushes above before `sp` was raised past them.
                let (f, n, t_enter) = unsafe { stack[sp].assume_init() };
                if t_enter <= t_pop {
                    (first, count) = (f, n);
                    continue 'visit;
                }
            }
            break;
        }
        c.nodes_visited += visited;
        c.intersection_tests += tests;
        best.hit()
    }

    /// Tests the primitives at leaf positions `first..first + count` one at a time; returns whether a hit was
    /// taken.
    #[inline(always)]
    pub(super) fn test_each<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        first: u32,
        count: u32,
        ray: &Ray,
        t_min: f32,
        best: &mut Nearest,
    ) -> bool {
        let mut taken = false;
        for i in first..first + count {
            let id = if self.identity_ids { i } else { self.prim_ids[i as usize] };
            taken |= test_primitive::<P, ANY>(prims, id, ray, t_min, best);
            if ANY && taken {
                return true;
            }
        }
        taken
    }

    /// Tests the primitives of the leaf children of `n` in `leaves`; returns the number of primitive tests and
    /// whether a hit was taken. A wide node's leaves hold adjacent ranges in slot order, so their primitives go
    /// to the primitive set together, as one mask over 64 positions from a multiple of 8 (leaves beyond that
    /// start another mask).
    #[inline(always)]
    pub(super) fn test_leaves<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        n: &WideNode,
        mut leaves: u32,
        ray: &Ray,
        t_min: f32,
        best: &mut Nearest,
    ) -> (u64, bool) {
        let (mut tests, mut taken) = (0u64, false);
        let mut base = n.first[slot(leaves)] & !7;
        let mut bits = 0u64;
        while leaves != 0 {
            let k = slot(leaves);
            leaves &= leaves - 1;
            let (first, count) = (n.first[k], n.count[k]);
            tests += u64::from(count);
            let mut offset = first.wrapping_sub(base);
            if offset >= 64 || offset + count > 64 {
                if bits != 0 {
                    taken |= self.test_mask::<K, P, ANY>(prims, base, bits, ray, t_min, best);
                    if ANY && taken {
                        return (tests, taken);
                    }
                }
                (base, bits) = (first & !7, 0);
                offset = first - base;
                if offset + count > 64 {
                    // A leaf of more than 56 primitives (only with a large `max_leaf`): on its own.
                    taken |= self.test_range::<K, P, ANY>(prims, first, count, ray, t_min, best);
                    if ANY && taken {
                        return (tests, taken);
                    }
                    continue;
                }
            }
            bits |= (u64::MAX >> (64 - count)) << offset;
        }
        if bits != 0 {
            taken |= self.test_mask::<K, P, ANY>(prims, base, bits, ray, t_min, best);
        }
        (tests, taken)
    }

    /// Tests the primitives at leaf positions `first..first + count`; returns whether a hit was taken.
    #[inline(always)]
    fn test_range<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        first: u32,
        count: u32,
        ray: &Ray,
        t_min: f32,
        best: &mut Nearest,
    ) -> bool {
        let (end, mut taken) = (first + count, false);
        let mut start = first & !7;
        while start < end {
            // Positions max(first, start)..min(end, start + 64), as bits from `start`.
            let lo = first.saturating_sub(start);
            let hi = (end - start).min(64);
            let bits = (u64::MAX >> (64 - (hi - lo))) << lo;
            taken |= self.test_mask::<K, P, ANY>(prims, start, bits, ray, t_min, best);
            if ANY && taken {
                break;
            }
            start += 64;
        }
        taken
    }

    /// Tests the primitives at leaf positions `first + j` for the bits `j` of `bits`: through the primitive set's
    /// packed tests when the leaf order is the primitives' own, one by one through the index array otherwise.
    #[inline(always)]
    fn test_mask<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        first: u32,
        mut bits: u64,
        ray: &Ray,
        t_min: f32,
        best: &mut Nearest,
    ) -> bool {
        if self.identity_ids {
            // SAFETY: `K::Lanes` is the lanes type of the SIMD path whose entry point runs this traversal, and
            // `simd::active` chose that path only where the processor has it.
            return unsafe { prims.intersect_masked::<K::Lanes, ANY>(first, bits, ray, t_min, best) };
        }
        let mut taken = false;
        while bits != 0 {
            let id = self.prim_ids[(first + bits.trailing_zeros()) as usize];
            bits &= bits - 1;
            taken |= test_primitive::<P, ANY>(prims, id, ray, t_min, best);
            if ANY && taken {
                return true;
            }
        }
        taken
    }
}
