//! The top-down binned SAH builder (Wald 2007).

use super::*;
use crate::geometry::{Aabb, Vec3};
use rayon::prelude::*;
use std::mem::MaybeUninit;

/// Builds the tree over `prims`: the nodes, and the primitive indices in leaf order, the leaves of each wide
/// node adjacent (see [`group_leaves`]).
pub(crate) fn build_tree<P: PrimitiveSet + ?Sized>(prims: &P, cfg: &SahConfig) -> (NodeArray, Vec<u32>) {
    let mut refs: Vec<BuildRef> = (0..prims.len() as u32)
        .into_par_iter()
        .map(|i| {
            let b = prims.bounds(i);
            BuildRef::new(&b, i)
        })
        .collect();
    if refs.is_empty() {
        return (NodeArray::default(), Vec::new());
    }
    let root = Range::over(&refs, 0, refs.len());
    // Room for the most nodes a tree over n primitives can have, 2n − 1 (every leaf holds at least one), so
    // that each parallel task writes its subtree straight into its own part (see `build_sah`); the parts' unused
    // ends are never written, and their pages never touched. Links are `u32`s.
    let slots = 2 * refs.len() - 1;
    assert!(u32::try_from(slots).is_ok(), "{} primitives are more than a tree's u32 links can number", refs.len());
    // SAFETY: the root is written below, and `build_sah` writes both children of every interior node it makes
    // (the slots it links to), before the tree is read.
    let mut binary = unsafe { BinaryTree::with_slots(slots) };
    let (root_slot, rest) = binary.slots_mut().split_first_mut().expect("a tree over primitives has a root");
    root_slot.write(build_sah(&mut refs, 0, root, cfg, 0, (rest, 1)));
    NodeArray::from_binary(binary, refs.par_iter().map(BuildRef::id).collect())
}

/// Cost model and limits of the SAH builder.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SahConfig {
    pub(crate) bins: usize,
    pub(crate) max_leaf: usize,
    pub(crate) traversal_cost: f32,
    pub(crate) intersection_cost: f32,
}

/// A primitive as the SAH builder sees it: its bounds, with its index in the fourth lane of the lower corner.
/// The builder partitions an array of these in place, so every pass reads memory sequentially instead of
/// chasing indices (at a million primitives the indirect reads were most of the build time). The centroid used
/// for binning is the centre of the bounds, as in pbrt.
///
/// The vector operations of binning and partitioning run on all four lanes, the index's too, so the index is
/// stored offset by [`ID_BIAS`]: its bits then read as a normal float (1.0 and up), where the raw bits of a
/// small integer are a subnormal, which x86 cores add and multiply through a slow microcode assist on every
/// step.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(crate) struct BuildRef {
    pub(crate) lo: glam::Vec4,
    pub(crate) hi: glam::Vec4,
}

/// Offset of the index bits in [`BuildRef`]'s fourth lane: the bits of 1.0, so the index reads as a normal
/// float for every index below 2^30 (an array of more references, past 32 GiB, would only build slower).
const ID_BIAS: u32 = 0x3f80_0000;

impl BuildRef {
    #[inline(always)]
    pub(crate) fn new(b: &Aabb, id: u32) -> Self {
        BuildRef { lo: b.min.extend(f32::from_bits(id.wrapping_add(ID_BIAS))), hi: b.max.extend(0.0) }
    }

    #[inline(always)]
    pub(crate) fn bounds(&self) -> Aabb {
        Aabb { min: Vec3::from_vec4(self.lo), max: Vec3::from_vec4(self.hi) }
    }

    #[inline(always)]
    pub(crate) fn centroid(&self) -> Vec3 {
        (Vec3::from_vec4(self.lo) + Vec3::from_vec4(self.hi)) * 0.5
    }

    pub(crate) fn id(&self) -> u32 {
        self.lo.w.to_bits().wrapping_sub(ID_BIAS)
    }
}

/// A range of the reference array to build a subtree over, with its bounds and the bounds of its centroids,
/// which the parent's partition pass computed (so no node needs a pass of its own to find them).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Range {
    pub(crate) start: usize,
    pub(crate) end: usize,
    pub(crate) bounds: Aabb,
    pub(crate) centroids: Aabb,
}

impl Range {
    pub(crate) fn over(refs: &[BuildRef], start: usize, end: usize) -> Self {
        let (bounds, centroids) = refs[start..end]
            .iter()
            .fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), r| (b.union(&r.bounds()), c.grow(r.centroid())));
        Range { start, end, bounds, centroids }
    }

    pub(crate) fn len(&self) -> usize {
        self.end - self.start
    }
}

/// Builds the subtree over `refs` (which it reorders into leaf order; `offset` is their position in the whole
/// array) and returns its root; its other nodes go to `slots`, whose first is node `base` of the whole array.
/// A range of n primitives is given 2n − 2 slots, the most its root's descendants can take: two subtrees
/// built in parallel take their two roots' pair first, then the left's part, then the right's, so every part's
/// place is known before it is built (as a serial build places each node's two children after it).
pub(crate) fn build_sah(
    refs: &mut [BuildRef],
    offset: usize,
    r: Range,
    cfg: &SahConfig,
    depth: usize,
    (slots, base): (&mut [MaybeUninit<BvhNode>], usize),
) -> BvhNode {
    debug_assert_eq!(slots.len(), 2 * r.len() - 2);
    if r.len() > PARALLEL_THRESHOLD
        && let Some((left, right)) = split_sah(refs, r, cfg, depth, &mut Scratch::new())
    {
        let mid = left.len();
        let (left_refs, right_refs) = refs.split_at_mut(mid);
        let right = Range { start: right.start - mid, end: right.end - mid, ..right };
        let (pair, rest) = slots.split_at_mut(2);
        let (left_slots, right_slots) = rest.split_at_mut(2 * mid - 2);
        let right_base = base + 2 + left_slots.len();
        let (l, rt) = rayon::join(
            || build_sah(left_refs, offset, left, cfg, depth + 1, (left_slots, base + 2)),
            || build_sah(right_refs, offset + mid, right, cfg, depth + 1, (right_slots, right_base)),
        );
        pair[0].write(l);
        pair[1].write(rt);
        return BvhNode::interior(&r.bounds, base as u32);
    }
    let mut used = 0;
    build_node(refs, (offset, r, depth), cfg, (slots, base, &mut used), &mut Scratch::new())
}

/// Builds the subtree over range `r` (of the array starting at `offset`, at depth `d`) and returns its root;
/// each interior node's two children go to the next two free slots (`slots[*used]` on, node `base + *used`), the
/// left subtree built before the right (the depth is bounded by [`MAX_DEPTH`]).
fn build_node(
    refs: &mut [BuildRef],
    (offset, r, d): (usize, Range, usize),
    cfg: &SahConfig,
    (slots, base, used): (&mut [MaybeUninit<BvhNode>], usize, &mut usize),
    scratch: &mut Scratch,
) -> BvhNode {
    let n = r.len();
    match split_sah(refs, r, cfg, d, scratch) {
        None => {
            // A leaf of no primitives would read as an interior node linking to slots never written.
            assert!(n > 0, "the splits leave a primitive on each side");
            BvhNode::leaf_node(&r.bounds, (offset + r.start) as u32, n as u32)
        }
        Some((left, right)) => {
            let child = *used;
            *used += 2;
            let l = build_node(refs, (offset, left, d + 1), cfg, (&mut *slots, base, &mut *used), scratch);
            slots[child].write(l);
            let rt = build_node(refs, (offset, right, d + 1), cfg, (&mut *slots, base, &mut *used), scratch);
            slots[child + 1].write(rt);
            BvhNode::interior(&r.bounds, (base + child) as u32)
        }
    }
}

/// Whether a range of `n` primitives stays a leaf without trying a split: a split costs at least the
/// traversal cost, so a leaf that costs no more than that is never beaten (with the default costs, single
/// primitives, and up to three packed triangles).
#[inline(always)]
fn stays_leaf(n: usize, cfg: &SahConfig) -> bool {
    n <= 1 || (n <= cfg.max_leaf && cfg.intersection_cost * n as f32 <= cfg.traversal_cost)
}

/// A bin: the bounds of its primitives and of their centroids, and their number. Keeping the centroid bounds
/// gives each child's centroid bounds from the bins, so the partition pass need not compute them.
#[derive(Clone, Copy)]
pub(crate) struct Bin {
    pub(crate) bounds: Aabb,
    pub(crate) centroids: Aabb,
    pub(crate) count: u32,
}

pub(crate) const EMPTY_BIN: Bin = Bin { bounds: Aabb::EMPTY, centroids: Aabb::EMPTY, count: 0 };

impl Bin {
    #[inline(always)]
    pub(crate) fn add(&mut self, p: &BuildRef, c: Vec3) {
        self.count += 1;
        self.bounds = self.bounds.union(&p.bounds());
        self.centroids = self.centroids.grow(c);
    }

    /// Adds the contents of `other` to `bins`, bin by bin.
    pub(crate) fn merge_into(bins: &mut [Bin], other: &[Bin]) {
        for (b, o) in bins.iter_mut().zip(other) {
            b.count += o.count;
            b.bounds = b.bounds.union(&o.bounds);
            b.centroids = b.centroids.union(&o.centroids);
        }
    }

    pub(crate) fn merge(bins: &[Bin]) -> (Aabb, Aabb) {
        bins.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), bin| (b.union(&bin.bounds), c.union(&bin.centroids)))
    }
}

/// Nodes shallower than this are binned along all three axes, deeper ones along their longest centroid axis.
pub(crate) const ALL_AXES_ABOVE_DEPTH: usize = 3;

/// Largest number of bins per axis.
pub(crate) const MAX_BINS: usize = 64;

/// Bins and sweep arrays, allocated once per serial subtree rather than per node.
pub(crate) struct Scratch {
    pub(crate) bins: [[Bin; MAX_BINS]; 3],
    /// The second set of bins (see `bin_prims`).
    pub(crate) odd: [[Bin; MAX_BINS]; 3],
    pub(crate) right_area: [f32; MAX_BINS],
    pub(crate) right_count: [u32; MAX_BINS],
}

impl Scratch {
    pub(crate) fn new() -> Box<Self> {
        Box::new(Scratch {
            bins: [[EMPTY_BIN; MAX_BINS]; 3],
            odd: [[EMPTY_BIN; MAX_BINS]; 3],
            right_area: [0.0; MAX_BINS],
            right_count: [0; MAX_BINS],
        })
    }
}

/// Largest range split by a full sweep instead of binning ([`split_small`]).
const SWEEP_MAX: usize = 8;

/// The SAH split of a small range (`n ≤ SWEEP_MAX`) by a full sweep: its primitives sorted by centroid along
/// the longest centroid axis, and every one of the n − 1 boundaries evaluated (Goldsmith and Salmon 1987;
/// MacDonald and Booth 1990), as Wald's binned builder does for small nodes (Wald 2007, §4). With a handful of
/// primitives, binning's fixed costs (clearing and sweeping the bins) dominate a call, and the sweep finds
/// every split binning could.
fn split_small(range: &mut [BuildRef], r: Range, cfg: &SahConfig, axis: usize) -> Option<(Range, Range)> {
    let n = range.len();
    // Insertion sort on the keys, computed once, the references moved with them: n is at most SWEEP_MAX, and
    // equal keys keep their order (the result is deterministic).
    let mut keys = [0f32; SWEEP_MAX];
    for (key, p) in keys.iter_mut().zip(range.iter()) {
        *key = p.centroid()[axis];
    }
    for i in 1..n {
        let mut j = i;
        while j > 0 && keys[j] < keys[j - 1] {
            keys.swap(j, j - 1);
            range.swap(j, j - 1);
            j -= 1;
        }
    }
    // The suffixes' areas, then a sweep of the prefixes; the chosen right side's bounds are gathered after.
    let mut right_area = [0f32; SWEEP_MAX];
    let mut acc = Aabb::EMPTY;
    for i in (1..n).rev() {
        acc = acc.union(&range[i].bounds());
        right_area[i] = acc.surface_area();
    }
    let area = r.bounds.surface_area().max(f32::MIN_POSITIVE);
    let (mut left, mut left_c) = (Aabb::EMPTY, Aabb::EMPTY);
    let mut best: Option<(f32, usize, Aabb, Aabb)> = None;
    for k in 1..n {
        left = left.union(&range[k - 1].bounds());
        left_c = left_c.grow(range[k - 1].centroid());
        let cost = cfg.traversal_cost
            + cfg.intersection_cost * (left.surface_area() * k as f32 + right_area[k] * (n - k) as f32) / area;
        if best.is_none_or(|(c, ..)| cost < c) {
            best = Some((cost, k, left, left_c));
        }
    }
    let (cost, k, lb, lc) = best?;
    if !(cost < cfg.intersection_cost * n as f32 || n > cfg.max_leaf) {
        return None;
    }
    let (rb, rc) =
        range[k..].iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), p| (b.union(&p.bounds()), c.grow(p.centroid())));
    let (s, e) = (r.start, r.end);
    Some((
        Range { start: s, end: s + k, bounds: lb, centroids: lc },
        Range { start: s + k, end: e, bounds: rb, centroids: rc },
    ))
}

/// Smallest range binned into two sets of bins (see [`bin_prims`]).
const TWO_SETS_FROM: usize = 64;

/// Fills `scratch.bins` along `axes` (all three, or one) with the primitives of `range` (`bin_of` gives a
/// centroid's bin on every axis). Neighbouring primitives of a mesh mostly fall into the same bin, so each bin
/// update would wait for the previous one to be stored: in ranges of at least [`TWO_SETS_FROM`] primitives,
/// alternate primitives go to two sets of bins, merged at the end (in smaller ones, clearing and merging the
/// second set costs more than it saves).
fn bin_prims(
    range: &[BuildRef],
    axes: std::ops::Range<usize>,
    nb: usize,
    bin_of: &impl Fn(Vec3) -> [u32; 3],
    scratch: &mut Scratch,
) {
    // Most calls bin one axis: each axis its own loop, the axis a constant, so that a centroid's bin on it is
    // taken from its register rather than stored and read back by a run-time index.
    if axes.len() == 1 {
        return match axes.start {
            0 => bin_axis::<0>(range, nb, bin_of, scratch),
            1 => bin_axis::<1>(range, nb, bin_of, scratch),
            _ => bin_axis::<2>(range, nb, bin_of, scratch),
        };
    }
    debug_assert_eq!(axes, 0..3);
    let (bins, odd) = (&mut scratch.bins, &mut scratch.odd);
    let two_sets = range.len() >= TWO_SETS_FROM;
    for (axis_bins, axis_odd) in bins.iter_mut().zip(odd.iter_mut()) {
        axis_bins[..nb].fill(EMPTY_BIN);
        if two_sets {
            axis_odd[..nb].fill(EMPTY_BIN);
        }
    }
    let add = |bins: &mut [[Bin; MAX_BINS]; 3], p: &BuildRef, c: Vec3| {
        let k = bin_of(c);
        for a in 0..3 {
            bins[a][k[a] as usize].add(p, c);
        }
    };
    add_alternately(range, bins, odd, add);
    if two_sets {
        for (axis_bins, axis_odd) in bins.iter_mut().zip(odd.iter()) {
            Bin::merge_into(&mut axis_bins[..nb], &axis_odd[..nb]);
        }
    }
}

/// [`bin_prims`] along axis `A` alone.
#[inline(always)]
fn bin_axis<const A: usize>(range: &[BuildRef], nb: usize, bin_of: &impl Fn(Vec3) -> [u32; 3], scratch: &mut Scratch) {
    // Whole arrays, not `..nb` slices: their indices are checked against a constant.
    let (bins, odd) = (&mut scratch.bins[A], &mut scratch.odd[A]);
    let two_sets = range.len() >= TWO_SETS_FROM;
    bins[..nb].fill(EMPTY_BIN);
    if two_sets {
        odd[..nb].fill(EMPTY_BIN);
    }
    add_alternately(range, bins, odd, |bins: &mut [Bin; MAX_BINS], p, c| bins[bin_of(c)[A] as usize].add(p, c));
    if two_sets {
        Bin::merge_into(&mut bins[..nb], &odd[..nb]);
    }
}

/// Adds every primitive of `range`, with its centroid, to `bins` by `add`; from [`TWO_SETS_FROM`] primitives,
/// alternate ones to `bins` and `odd` (see [`bin_prims`]).
#[inline(always)]
fn add_alternately<B>(range: &[BuildRef], bins: &mut B, odd: &mut B, add: impl Fn(&mut B, &BuildRef, Vec3)) {
    if range.len() < TWO_SETS_FROM {
        for p in range {
            add(bins, p, p.centroid());
        }
        return;
    }
    let mut pairs = range.chunks_exact(2);
    for pair in &mut pairs {
        add(bins, &pair[0], pair[0].centroid());
        add(odd, &pair[1], pair[1].centroid());
    }
    if let [p] = pairs.remainder() {
        add(bins, p, p.centroid());
    }
}

/// Ranges from this size are binned in parallel ([`bin_parallel`]): the root and the first levels, whose binning
/// would otherwise run on one thread while the others wait.
const PARALLEL_BINNING_FROM: usize = 1 << 16;

/// Primitives per parallel binning task.
const BINNING_CHUNK: usize = 1 << 14;

/// [`bin_prims`] over chunks of `range` in parallel, each into bins of its own, merged bin by bin into
/// `scratch.bins`: box unions and counts do not depend on the grouping, so the bins, and the tree, are those of
/// the serial pass whatever the thread count.
fn bin_parallel(
    range: &[BuildRef],
    axes: std::ops::Range<usize>,
    nb: usize,
    bin_of: &(impl Fn(Vec3) -> [u32; 3] + Sync),
    scratch: &mut Scratch,
) {
    let parts: Vec<Box<Scratch>> = range
        .par_chunks(BINNING_CHUNK)
        .map(|chunk| {
            let mut part = Scratch::new();
            bin_prims(chunk, axes.clone(), nb, bin_of, &mut part);
            part
        })
        .collect();
    for a in axes {
        scratch.bins[a][..nb].fill(EMPTY_BIN);
        for part in &parts {
            Bin::merge_into(&mut scratch.bins[a][..nb], &part.bins[a][..nb]);
        }
    }
}

/// Chooses and performs the SAH split of range `r` at depth `depth`, returning the two child ranges, or `None`
/// for a leaf: at the deepest level the traversal's stack holds, where no split can beat the leaf
/// ([`stays_leaf`]), or where the split found costs more than the leaf (and the leaf is allowed). Small ranges
/// take the full sweep ([`split_small`]), others the binned split ([`split_binned`]).
#[inline(always)]
pub(crate) fn split_sah(
    refs: &mut [BuildRef],
    r: Range,
    cfg: &SahConfig,
    depth: usize,
    scratch: &mut Scratch,
) -> Option<(Range, Range)> {
    let n = r.len();
    if depth + 1 >= MAX_DEPTH || stays_leaf(n, cfg) {
        None
    } else if n <= SWEEP_MAX {
        split_small(&mut refs[r.start..r.end], r, cfg, r.centroids.largest_axis())
    } else {
        split_binned(refs, r, cfg, depth, scratch)
    }
}

/// The binned-SAH split of range `r` (more than [`SWEEP_MAX`] primitives). One pass over the primitives fills
/// the bins of the axes tried; the partition pass computes the children's bounds and centroid bounds. Ranges too
/// large for a leaf whose centroids coincide are split at the middle.
fn split_binned(
    refs: &mut [BuildRef],
    r: Range,
    cfg: &SahConfig,
    depth: usize,
    scratch: &mut Scratch,
) -> Option<(Range, Range)> {
    let n = r.len();
    let cb = r.centroids;
    let extent = cb.extent();
    let nb = cfg.bins.min(n.max(4));
    let nbf = nb as f32;
    // Below the first levels, nodes are binned along their longest centroid axis only, as in Wald (2007); the
    // first levels try all three, where a large primitive (a floor) is best cut off along another axis.
    // Trying all three axes deeper down finds trees of nearly the same SAH cost and builds markedly slower (the
    // per-node sweeps of small nodes dominate; figures in BENCHMARKS.md).
    let longest = cb.largest_axis();
    let all_axes = depth < ALL_AXES_ABOVE_DEPTH;
    let usable = |axis: usize, e: f32| e > 0.0 && e.is_finite() && (all_axes || axis == longest);
    let scale = Vec3::from_array([0, 1, 2].map(|a| if usable(a, extent[a]) { nbf / extent[a] } else { 0.0 }));
    // Bin of a centroid on every axis: clamped into [0, nb − 1] in floating point, then converted by adding
    // 2²³, which leaves the rounded integer in the low mantissa bits (cheaper than three checked casts; the
    // 0.5 shift turns rounding into flooring, and binning and partitioning use the same function).
    let top = Vec3::splat(nbf - 1.0);
    // Both closures own copies of the constants they use, so that the loops keep them in registers (through
    // references, any bin update might, for all the compiler knows, change them, and they would be reloaded).
    let bin_pos =
        move |c: Vec3| ((c - cb.min) * scale - Vec3::splat(0.5)).clamp(Vec3::ZERO, top) + Vec3::splat(8_388_608.0);
    let bin_of = move |c: Vec3| bin_pos(c).to_array().map(|f| f.to_bits() & 0x7f_ffff);
    let range = &mut refs[r.start..r.end];
    let axes = if all_axes { 0..3 } else { longest..longest + 1 };
    if range.len() >= PARALLEL_BINNING_FROM {
        bin_parallel(range, axes, nb, &bin_of, scratch);
    } else {
        bin_prims(range, axes, nb, &bin_of, scratch);
    }
    let bins = &scratch.bins;
    let leaf_cost = cfg.intersection_cost * n as f32;
    let area = r.bounds.surface_area().max(f32::MIN_POSITIVE);
    let mut best: Option<(f32, usize, u32)> = None; // (cost, axis, bins on the left)
    let (right_area, right_count) = (&mut scratch.right_area, &mut scratch.right_count);
    for (axis, bins) in bins.iter().enumerate() {
        if scale[axis] == 0.0 {
            continue;
        }
        // Sweep from the right, then from the left, evaluating the cost at each of the nb−1 boundaries.
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0u32);
        for k in (1..nb).rev() {
            acc = acc.union(&bins[k].bounds);
            cnt += bins[k].count;
            right_area[k] = acc.surface_area();
            right_count[k] = cnt;
        }
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0u32);
        for k in 1..nb {
            acc = acc.union(&bins[k - 1].bounds);
            cnt += bins[k - 1].count;
            if cnt == 0 || right_count[k] == 0 {
                continue;
            }
            let cost = cfg.traversal_cost
                + cfg.intersection_cost * (acc.surface_area() * cnt as f32 + right_area[k] * right_count[k] as f32)
                    / area;
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, k as u32));
            }
        }
    }
    let mid = match best {
        Some((cost, axis, k)) if cost < leaf_cost || n > cfg.max_leaf => {
            // Partition in place without branches (Lomuto's scheme, swapping unconditionally and advancing
            // the boundary by the comparison): which side a primitive goes to is a coin toss the branch
            // predictor loses, and Hoare's branching loop was a fifth of the build. The children's bounds come
            // from the bins. The side is a comparison of bin positions as floats (2²³ + bin, in the order of the
            // bins' integers), its lane read from the comparison's mask, so that nothing goes through memory to be
            // read back by the run-time axis.
            let edge = Vec3::splat(k as f32 + 8_388_608.0);
            let mut store = 0usize;
            for i in 0..n {
                let p = range[i];
                let left = bin_pos(p.centroid()).cmplt(edge).bitmask() >> axis & 1;
                range[i] = range[store];
                range[store] = p;
                store += left as usize;
            }
            if store > 0 && store < n {
                let axis_bins = &scratch.bins[axis][..nb];
                let ((lb, lc), (rb, rc)) = (Bin::merge(&axis_bins[..k as usize]), Bin::merge(&axis_bins[k as usize..]));
                let (s, e) = (r.start, r.end);
                return Some((
                    Range { start: s, end: s + store, bounds: lb, centroids: lc },
                    Range { start: s + store, end: e, bounds: rb, centroids: rc },
                ));
            }
            n / 2
        }
        None if n > cfg.max_leaf => n / 2, // all centroids coincide: any split is as good
        _ => return None,
    };
    Some((Range::over(refs, r.start, r.start + mid), Range::over(refs, r.start + mid, r.end)))
}
