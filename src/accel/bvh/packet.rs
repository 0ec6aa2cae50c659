//! Packet traversal: up to [`PACKET`] coherent rays (camera rays of neighbouring pixels, shadow rays towards
//! one light) through the tree together. Interior nodes are tested once for the whole packet, with the
//! conservative interval test of `packet_slab.rs` (Boulos et al. 2006); each leaf box the packet enters is
//! tested against every ray with the single-ray slab test (all rays at once, one lane each), and each ray then
//! tests the primitives of the leaves it enters itself, as the single-ray traversal would. The packet's
//! interval ends at the farthest of its rays' best distances.
//!
//! The answers are the single-ray traversal's exactly: the packet test never culls a box one of its rays would
//! enter, every ray tests the leaves it enters itself, and ties are settled by [`Nearest`]'s rule whatever the
//! order. Packets the interval test cannot bound (direction signs differing within the packet, a zero or
//! non-normal reciprocal, a negative `t_min`), packets whose rays spread too far in direction or origin for
//! the bound to pay ([`Coherence`]), and trees whose root is a leaf are traced ray by ray.

use super::traverse::{NodeTest, Sse, entered_by, push_hit_children, slot};
use super::*;
pub(crate) use crate::accel::packet_slab::PACKET;
use crate::accel::packet_slab::{Coherence, PacketRays, PacketSlab, PerRay};
use crate::accel::simd::{self, SimdPath};
use crate::accel::slab::WideRay;
use crate::accel::{Nearest, RayQuery};
use std::mem::MaybeUninit;

/// Default least cosine for packets of several origins: directions within about 6 degrees of the first ray's
/// (a 16-pixel row of camera rays at a 40-degree field of view spans about 1.3 degrees).
pub(crate) const DEFAULT_PACKET_COS: f32 = 0.995;
/// Default origin spread, as a fraction of the tree's largest extent: a fiftieth (shadow rays of neighbouring
/// hit points, but not of a row that runs off a silhouette onto what lies behind; small, because a floor under
/// a model makes that extent several times the model's). Both chosen by measurement: BENCHMARKS.md, "Packets of
/// incoherent rays" and "The packets' origin spread".
pub(crate) const DEFAULT_PACKET_SPREAD: f32 = 0.02;

impl Bvh {
    /// Sets which packets of several origins this tree traces together (its parameters `packet_cos` and
    /// `packet_spread`): rays within an angle of the first ray's direction (the least cosine `min_cos`) and with
    /// origins within `spread` of the tree's largest extent on every axis ([`Coherence`]). Called by the
    /// builders once the tree is complete.
    pub(crate) fn limit_packets(&mut self, min_cos: f32, spread: f32) {
        let extent = self.nodes.root.filter(|r| r.count == 0).map_or(0.0, |r| r.bounds.extent().max_element());
        self.packets = Coherence { min_cos, max_spread: spread * extent };
    }

    /// The queries `queries` (`ANY`: any hit, else the closest) in packets of [`PACKET`], on the SIMD path
    /// [`simd::active`] chooses; `out[i]` is the answer to `queries[i]` (for any-hit queries, `Some` when there
    /// is a hit).
    pub(super) fn packets<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        queries: &[RayQuery],
        out: &mut [Option<Hit>],
        c: &mut TraversalCounters,
    ) {
        match simd::active() {
            // SAFETY: `simd::active` returns only paths the processor supports.
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => unsafe { self.packets_avx2::<P, ANY>(prims, queries, out, c) },
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => unsafe { self.packets_avx512::<P, ANY>(prims, queries, out, c) },
            _ => self.packets_baseline::<P, ANY>(prims, queries, out, c),
        }
    }

    /// The baseline entry point (SSE2), out of line like the single-ray ones.
    #[inline(never)]
    fn packets_baseline<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        queries: &[RayQuery],
        out: &mut [Option<Hit>],
        c: &mut TraversalCounters,
    ) {
        self.packets_with::<Sse, P, ANY>(prims, queries, out, c);
    }

    /// The AVX2 entry point: the packet traversal, primitive tests included, compiled with AVX2 and FMA.
    ///
    /// # Safety
    /// The processor must support [`SimdPath::Avx2`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt")]
    unsafe fn packets_avx2<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        queries: &[RayQuery],
        out: &mut [Option<Hit>],
        c: &mut TraversalCounters,
    ) {
        self.packets_with::<super::traverse::Avx, P, ANY>(prims, queries, out, c);
    }

    /// The AVX-512 entry point: the AVX2 kernels compiled with AVX-512 F and VL as well.
    ///
    /// # Safety
    /// The processor must support [`SimdPath::Avx512`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,avx512f,avx512vl")]
    unsafe fn packets_avx512<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        queries: &[RayQuery],
        out: &mut [Option<Hit>],
        c: &mut TraversalCounters,
    ) {
        self.packets_with::<super::traverse::Avx, P, ANY>(prims, queries, out, c);
    }

    /// Each packet through [`Bvh::traverse_packet`] when the interval test can bound it, else ray by ray.
    #[inline(always)]
    fn packets_with<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        queries: &[RayQuery],
        out: &mut [Option<Hit>],
        c: &mut TraversalCounters,
    ) {
        let batch = self.identity_ids && prims.batches_leaves();
        let root = self.nodes.root.filter(|r| r.count == 0);
        for (qs, os) in queries.chunks(PACKET).zip(out.chunks_mut(PACKET)) {
            let slab = match root {
                Some(_) if qs.len() > 1 && qs.iter().all(|q| q.t_min >= 0.0) => {
                    PacketSlab::new(qs.iter().map(|q| &q.ray), self.packets)
                }
                _ => None,
            };
            match (root, slab) {
                (Some(root), Some(slab)) => {
                    let packet = K::packet(&slab);
                    if batch {
                        self.traverse_packet::<K, P, ANY, true>(prims, root.first, qs, &packet, os, c);
                    } else {
                        self.traverse_packet::<K, P, ANY, false>(prims, root.first, qs, &packet, os, c);
                    }
                }
                _ => {
                    for (q, o) in qs.iter().zip(os.iter_mut()) {
                        *o = self.query::<P, ANY>(prims, &q.ray, q.t_min, q.t_max, c);
                    }
                }
            }
        }
    }

    /// The packet loop (`2..=PACKET` queries with non-negative `t_min`, from the wide node `root`): the hit
    /// interior children of a node are visited nearest first by their entry bound (the others pushed, skipped on
    /// pop once every ray's best is nearer), and each leaf child the packet enters takes the exact box test of
    /// every active ray at once (`PacketRays`); then each ray tests the primitives of the leaves it enters, in
    /// one batch with `BATCH` (see `traverse.rs`), else nearest first. Any-hit queries retire a ray at its first
    /// hit, and the packet when all are retired.
    #[inline(always)]
    fn traverse_packet<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool, const BATCH: bool>(
        &self,
        prims: &P,
        root: u32,
        qs: &[RayQuery],
        packet: &K::Packet,
        out: &mut [Option<Hit>],
        c: &mut TraversalCounters,
    ) {
        let wide = &self.nodes.wide[..];
        let n = qs.len().min(PACKET);
        let mut best = [Nearest::new(f32::INFINITY); PACKET];
        let mut rays = PacketRays::new(qs);
        let mut active = u32::MAX >> (32 - n);
        let (mut t_far, mut t_near) = (f32::NEG_INFINITY, f32::INFINITY);
        for (b, q) in best.iter_mut().zip(&qs[..n]) {
            *b = Nearest::new(q.t_max);
            t_far = t_far.max(q.t_max);
            t_near = t_near.min(q.t_min);
        }
        let t_lo = K::splat::<false>(t_near, false);
        let mut t_hi = K::splat::<false>(t_far, true);
        let mut t_pop = WideRay::pop_limit::<false>(t_far);
        let mut stack = [const { MaybeUninit::<(u32, f32)>::uninit() }; WIDTH * MAX_DEPTH];
        let mut sp = 0usize;
        let mut node = root;
        let (mut visited, mut tests) = (0u64, 0u64);
        'visit: loop {
            let nd = &wide[node as usize];
            visited += WIDTH as u64;
            let (mut mask, d) = K::test_packet(packet, nd, t_lo, t_hi);
            let leaves = mask & K::leaves(nd);
            if leaves != 0 {
                mask &= !leaves;
                let (v, t, taken) =
                    self.packet_leaves::<K, P, ANY, BATCH>(prims, nd, leaves, qs, &mut best, &mut rays, &mut active);
                (visited, tests) = (visited + v, tests + t);
                if ANY && active == 0 {
                    break;
                }
                // The packet's interval can only have shrunk if a ray took a hit.
                let far = if taken { farthest(&best, active) } else { t_far };
                if far < t_far {
                    t_far = far;
                    t_hi = K::splat::<false>(t_far, true);
                    t_pop = WideRay::pop_limit::<false>(t_far);
                    // Children entered beyond every ray's new best are not visited.
                    mask = entered_by(mask, &d, t_pop);
                }
            }
            if mask != 0 {
                prefetch_children(wide, nd, mask);
                // The rays are finite with normal reciprocals, so the tree's depth bounds the stack.
                let entry = |k: usize| (nd.first[k], d[k]);
                let Some(near) = push_hit_children::<_, ANY>(&mut stack, &mut sp, mask, entry, |e| e.1) else {
                    break;
                };
                node = near.0;
                continue;
            }
            while sp > 0 {
                sp -= 1;
                // SAFETY: entries below `sp` were written by the pushes above before `sp` was raised past them.
                let (f, t_enter) = unsafe { stack[sp].assume_init() };
                if t_enter <= t_pop {
                    node = f;
                    continue 'visit;
                }
            }
            break;
        }
        c.nodes_visited += visited;
        c.intersection_tests += tests;
        for (o, b) in out.iter_mut().zip(&best[..n]) {
            *o = b.hit();
        }
    }

    /// The leaf children `leaves` of `nd`, for the packet's rays in `active`: each leaf's box against every active
    /// ray at once, then each ray's primitives in the leaves it enters (in one batch with `BATCH`, else nearest
    /// first), its best, interval end and (any-hit queries retiring at their first hit) activity updated.
    /// Returns the boxes and primitives tested, and whether any ray took a hit.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn packet_leaves<K: NodeTest, P: PrimitiveSet + ?Sized, const ANY: bool, const BATCH: bool>(
        &self,
        prims: &P,
        nd: &WideNode,
        leaves: u32,
        qs: &[RayQuery],
        best: &mut [Nearest; PACKET],
        rays: &mut PacketRays,
        active: &mut u32,
    ) -> (u64, u64, bool) {
        // Per leaf slot, the rays entering it and their entry distances.
        let mut entered = [0u32; WIDTH];
        let mut enter = [PerRay([0.0; PACKET]); WIDTH];
        let (mut visited, mut tests, mut any_taken) = (0u64, 0u64, false);
        let mut union = 0u32;
        let mut m = leaves;
        while m != 0 {
            let k = slot(m);
            m &= m - 1;
            // SAFETY: `K::Lanes` is the lanes type of the SIMD path whose entry point runs this traversal, chosen
            // only where the processor has it.
            entered[k] = unsafe { rays.test::<K::Lanes>(&nd.planes, k, &mut enter[k]) } & *active;
            union |= entered[k];
            visited += u64::from(active.count_ones());
        }
        while union != 0 {
            let i = union.trailing_zeros() as usize % PACKET;
            union &= union - 1;
            // The leaves ray `i` enters, and its entry distances.
            let (mut mine, mut di) = (0u32, [0f32; WIDTH]);
            let mut m = leaves;
            while m != 0 {
                let k = slot(m);
                m &= m - 1;
                mine |= (entered[k] >> i & 1) << k;
                if !BATCH {
                    di[k] = enter[k].0[i];
                }
            }
            let q = &qs[i];
            let taken = if BATCH {
                let (count, taken) = self.test_leaves::<K, P, ANY>(prims, nd, mine, &q.ray, q.t_min, &mut best[i]);
                tests += count;
                taken
            } else {
                self.test_nearest::<P, ANY>(prims, nd, mine, &di, q, &mut best[i], &mut tests)
            };
            any_taken |= taken;
            if taken {
                if ANY {
                    *active &= !(1 << i);
                    rays.t_hi.0[i] = f32::NEG_INFINITY;
                } else {
                    rays.t_hi.0[i] = WideRay::limit::<false>(best[i].t).x;
                }
            }
        }
        (visited, tests, any_taken)
    }

    /// Tests the leaf children of `n` in `leaves` for one ray, nearest first by its entry distances `d`,
    /// stopping at the first leaf entered beyond its best distance; returns whether a hit was taken.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn test_nearest<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        n: &WideNode,
        mut leaves: u32,
        d: &[f32; WIDTH],
        q: &RayQuery,
        best: &mut Nearest,
        tests: &mut u64,
    ) -> bool {
        let mut taken = false;
        while leaves != 0 {
            let mut k = slot(leaves);
            let mut rest = leaves & (leaves - 1);
            while rest != 0 {
                let j = slot(rest);
                rest &= rest - 1;
                if d[j] < d[k] {
                    k = j;
                }
            }
            leaves &= !(1 << k);
            if d[k] > WideRay::pop_limit::<false>(best.t) {
                break;
            }
            *tests += u64::from(n.count[k]);
            taken |= self.test_each::<P, ANY>(prims, n.first[k], n.count[k], &q.ray, q.t_min, best);
            if ANY && taken {
                return true;
            }
        }
        taken
    }
}

/// Starts loading the interior children `mask` of `nd`, which the packet visits next or pops later: on trees
/// larger than the caches (Igea's spheres), a packet's step from one node to the next otherwise waits on memory,
/// and the children's addresses are known a whole subtree before they are used (as Embree's `NodeRef::prefetch`).
#[inline(always)]
fn prefetch_children(wide: &[WideNode], nd: &WideNode, mut mask: u32) {
    while mask != 0 {
        let k = slot(mask);
        mask &= mask - 1;
        #[cfg(target_arch = "x86_64")]
        if let Some(child) = wide.get(nd.first[k] as usize) {
            let base = (child as *const WideNode).cast::<i8>();
            for line in (0..size_of::<WideNode>()).step_by(64) {
                // SAFETY: a prefetch never faults and does not change memory; the address lies within `child`.
                unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(base.add(line)) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (wide, nd, k);
    }
}

/// The farthest best distance among the rays in `active`.
#[inline(always)]
fn farthest(best: &[Nearest; PACKET], mut active: u32) -> f32 {
    let mut far = f32::NEG_INFINITY;
    while active != 0 {
        far = far.max(best[active.trailing_zeros() as usize % PACKET].t);
        active &= active - 1;
    }
    far
}
