//! `lbvh`: a linear BVH, built by sorting primitives along a Morton curve and emitting the hierarchy from the
//! sorted codes, with no surface area heuristic.
//!
//! Lauterbach et al., "Fast BVH Construction on GPUs" (Eurographics 2009) introduced the method. The hierarchy
//! is Karras' binary radix tree over the sorted 63-bit codes (21 bits per axis; "Maximizing Parallelism in the
//! Construction of BVHs, Octrees, and k-d Trees", HPG 2012): a node over keys `[first, last]` splits where the
//! highest bit in which its first and last codes differ changes, and equal codes are told apart by their index,
//! as Karras proposes. Karras finds every internal node's range and split independently, which suits a GPU's
//! thousands of threads; on two cores the same tree is emitted faster top-down, each node's split found by a
//! binary search for that bit in its known range (the `findSplit` of Karras' "Thinking Parallel, Part III",
//! 2012), large subtrees in parallel. That skips the nodes inside subtrees small enough to become one leaf, and
//! computes bounds and the layout in the same pass: the nodes are emitted directly in the wide form the
//! traversal uses (a radix-tree node opened up to `WIDTH` children, see `Emit::wide_spans`). Codes are sorted by a
//! parallel radix sort. The LBVH shares the BVH's node format and traversal exactly: the two differ only in how
//! they are built. How each of these choices measured is in BENCHMARKS.md.

use super::bvh::{Bvh, Child, DEFAULT_TRAVERSAL_COST, MAX_DEPTH, NodeArray, WIDTH, WideNode, add_root_child};
use super::{
    AccelError, AccelParams, AccelStats, Accelerator, Build, Hit, ParamSpec, PrimitiveSet, RayQuery, TraversalCounters,
};
use crate::geometry::{Aabb, Ray, Vec3};
use rayon::prelude::*;

/// A BVH built from Morton codes.
#[derive(Clone, Debug)]
pub struct Lbvh {
    bvh: Bvh,
}

const PARAMS: &[ParamSpec] = &[ParamSpec {
    key: "max_leaf",
    default: "4",
    help: "subtrees of at most this many primitives become one leaf (1 to 64)",
}];

/// Subtrees larger than this are laid out as parallel tasks.
const PARALLEL_THRESHOLD: usize = 8 * 1024;

impl Build for Lbvh {
    const NAME: &'static str = "lbvh";
    const SUMMARY: &'static str = "linear BVH: 63-bit Morton codes, parallel radix sort, Karras (2012) hierarchy";
    const PARAMS: &'static [ParamSpec] = PARAMS;

    fn build<P: PrimitiveSet + ?Sized>(prims: &P, params: &AccelParams) -> Result<Self, AccelError> {
        let max_leaf: usize = params.get("max_leaf", 4, 1, 64)?;
        let n = prims.len();
        // The SAH figure in the statistics uses the BVH's cost constants, so the two trees compare directly.
        let mut bvh = Bvh {
            traversal_cost: DEFAULT_TRAVERSAL_COST,
            intersection_cost: 1.0,
            name: Self::NAME,
            ..Default::default()
        };
        if n == 0 {
            return Ok(Self { bvh });
        }
        // Primitives much larger than the scene (a floor under a model) would stretch every box on the path
        // from the root to their leaf: the Morton order knows nothing of size. They get a subtree of their own
        // beside the rest, joined under the root (in the spirit of two-level BVHs); the rest, Morton-coded over
        // its own centroid bounds, keeps full code resolution.
        // Centroids are asked of the primitive set where needed rather than stored (for spheres they cost less to
        // recompute than to read back from a table); bounds are stored once, in key order, for the emit. The pass
        // over the scene's bounds also finds the longest primitive, so that a scene without large primitives
        // (most) needs no second pass to look for them.
        let (scene, longest) = (0..n as u32)
            .into_par_iter()
            .fold(
                || (Aabb::EMPTY, 0f32),
                |(b, l), i| {
                    let p = prims.bounds(i);
                    (b.union(&p), l.max(p.extent().max_element()))
                },
            )
            .reduce(|| (Aabb::EMPTY, 0.0), |a, b| (a.0.union(&b.0), a.1.max(b.1)));
        let limit = LARGE_FRACTION * scene.extent().max_element();
        let is_large = |i: &u32| n > 1 && prims.bounds(*i).extent().max_element() > limit;
        // Large primitives are few: gather them in parallel (in index order) and the rest with one serial
        // sweep, far cheaper than partitioning into two vectors in parallel.
        let large: Vec<u32> =
            if longest > limit { (0..n as u32).into_par_iter().filter(is_large).collect() } else { Vec::new() };
        let small: Vec<u32> = if large.is_empty() {
            (0..n as u32).collect()
        } else {
            let mut next_large = large.iter().copied().peekable();
            (0..n as u32).filter(|&i| next_large.next_if_eq(&i).is_none()).collect()
        };
        let mut parts = Vec::new();
        let parts_joined = !small.is_empty() && !large.is_empty();
        for ids in [small, large] {
            if !ids.is_empty() {
                let base = bvh.prim_ids.len() as u32;
                let (root, wide, sorted) = karras_tree(prims, &ids, base, max_leaf, usize::from(n > ids.len()));
                bvh.prim_ids.extend(sorted);
                parts.push((root, (root.count == 0).then_some(wide)));
            }
        }
        bvh.nodes = match parts.len() {
            1 => {
                let (root, wide) = parts.remove(0);
                NodeArray::from_wide(root, wide.unwrap_or_default())
            }
            _ => {
                // The large primitives go into the slot the rest's root kept free (`Emit::root_width`): a root
                // of two children costs every ray a level (BENCHMARKS.md, the sphereflake's table).
                let large = parts.pop().expect("two parts");
                let (mut root, rest) = parts.pop().expect("two parts");
                let mut wide = rest.unwrap_or_default();
                match add_root_child(&mut root, &mut wide, large) {
                    Ok(()) => NodeArray::from_wide(root, wide),
                    Err((large, large_nodes)) => {
                        let rest = (root, (root.count == 0).then(|| Parts::whole(wide)));
                        let (root, joined) = join([rest, (large, large_nodes.map(Parts::whole))].into_iter());
                        NodeArray::from_wide(root, assemble(joined))
                    }
                }
            }
        };
        if parts_joined {
            // Each part's leaves are grouped already (`Emit::wide`); the root that joined them is not.
            super::bvh::group_leaves(&mut bvh.nodes, &mut bvh.prim_ids);
        }
        bvh.limit_packets(super::bvh::DEFAULT_PACKET_COS, super::bvh::DEFAULT_PACKET_SPREAD);
        Ok(Self { bvh })
    }
}

/// A primitive whose bounds are longer than this fraction of the scene's longest extent is "large".
const LARGE_FRACTION: f32 = 0.25;

/// The tree over primitives `ids`: Morton codes over their own centroid bounds, sorted, the hierarchy emitted
/// top-down. Returns its root, its wide nodes (leaf ranges offset by `base`) and the ids in leaf order, each
/// wide node's leaf children side by side (the order `group_leaves` gives).
fn karras_tree<P: PrimitiveSet + ?Sized>(
    prims: &P,
    ids: &[u32],
    base: u32,
    max_leaf: usize,
    depth: usize,
) -> (Child, Vec<WideNode>, Vec<u32>) {
    let cb = ids
        .par_iter()
        .fold(|| Aabb::EMPTY, |b, &i| b.grow(prims.centroid(i)))
        .reduce(|| Aabb::EMPTY, |a, b| a.union(&b));
    let scale = Vec3::from_array(cb.extent().to_array().map(|e| if e > 0.0 { (1u32 << 21) as f32 / e } else { 0.0 }));
    let mut keys: Vec<Key> = ids
        .par_iter()
        .map(|&i| {
            // Quantised in the vector and converted through i32 (a float-to-u64 conversion is a branchy
            // instruction sequence on x86-64).
            let q = ((prims.centroid(i) - cb.min) * scale).clamp(Vec3::ZERO, Vec3::splat(((1 << 21) - 1) as f32));
            let [x, y, z] = q.to_array().map(|v| v as i32 as u64);
            ((expand_bits(x) << 2) | (expand_bits(y) << 1) | expand_bits(z), i)
        })
        .collect();
    radix_sort(&mut keys);
    let codes: Vec<u64> = keys.par_iter().map(|k| k.0).collect();
    let sorted: Vec<u32> = keys.par_iter().map(|k| k.1).collect();
    // The bounds in key order, gathered in one parallel pass of independent loads whose cache misses the
    // processor overlaps, so that the emit reads them in order instead of missing once per primitive.
    let bounds: Vec<Aabb> = sorted.par_iter().map(|&i| prims.bounds(i)).collect();
    let root_width = if depth > 0 { WIDTH - 1 } else { WIDTH };
    let ctx = Emit { bounds: &bounds, codes: &codes, ids: &sorted, base, max_leaf, root_width };
    let root = (0, sorted.len() - 1, depth);
    let mut grouped = vec![0u32; sorted.len()];
    let (root, wide) = if ctx.is_leaf(root) {
        (ctx.leaf(root, &mut grouped, 0), Vec::new())
    } else {
        let (root, parts) = ctx.wide_parallel(root, &mut grouped, 0);
        (root, assemble(parts))
    };
    (root, wide, grouped)
}

/// A wide subtree emitted by parallel tasks: its nodes are the parts' nodes in order (`len` in all), each part
/// with its offset (where it starts in the subtree) and links relative to its own start, so that the parts are
/// copied into one array once, at the end, however many parallel levels joined them.
struct Parts {
    parts: Vec<(u32, Vec<WideNode>)>,
    len: usize,
}

impl Parts {
    /// A subtree of one part.
    fn whole(nodes: Vec<WideNode>) -> Self {
        Parts { len: nodes.len(), parts: vec![(0, nodes)] }
    }
}

/// The wide subtree whose root has `children`, each a leaf (`None`) or a subtree as [`Parts`] (the child's `first`
/// being its root's index there, usually 0): the subtrees follow the root in order, each part's offset moved by
/// where its subtree starts. Returns the root as a child, and the parts.
fn join(children: impl Iterator<Item = (Child, Option<Parts>)>) -> (Child, Parts) {
    let (mut root, mut bounds) = (WideNode::EMPTY, Aabb::EMPTY);
    let mut joined = Parts { len: 1, parts: Vec::new() };
    for (k, (mut child, sub)) in children.enumerate() {
        if let Some(sub) = sub {
            let start = joined.len as u32;
            child.first += start;
            joined.parts.extend(sub.parts.into_iter().map(|(offset, nodes)| (offset + start, nodes)));
            joined.len += sub.len;
        }
        bounds = bounds.union(&child.bounds);
        root.set(k, &child);
    }
    joined.parts.insert(0, (0, vec![root]));
    (Child { bounds, first: 0, count: 0 }, joined)
}

/// The nodes of `parts` in one array, links relative to its start.
fn assemble(parts: Parts) -> Vec<WideNode> {
    let mut wide = Vec::with_capacity(parts.len);
    for (offset, nodes) in parts.parts {
        wide.extend(nodes.into_iter().map(|w| w.offset_links(offset)));
    }
    wide
}

/// Spreads the low 21 bits of `v` to every third bit of a 63-bit word.
fn expand_bits(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x1f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// A Morton code and the primitive it belongs to.
type Key = (u64, u32);

/// Sorts `(code, index)` pairs by code, equal codes by index (the order the keys were made in): one
/// most-significant-digit pass on the top 11 of the 63 bits scatters into 2,048 buckets, which are then sorted
/// in parallel, each by recursive MSD passes of 8 bits ([`msd_sort`]).
fn radix_sort(keys: &mut Vec<Key>) {
    const TOP_SHIFT: u32 = 52;
    const BUCKETS: usize = 1 << 11;
    let chunk = keys.len().div_ceil(rayon::current_num_threads().max(1) * 4).max(4096);
    let counts = keys
        .par_chunks(chunk)
        .map(|c| {
            let mut h = vec![0usize; BUCKETS];
            for k in c {
                h[(k.0 >> TOP_SHIFT) as usize] += 1;
            }
            h
        })
        .reduce(
            || vec![0usize; BUCKETS],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                a
            },
        );
    let mut next = Vec::with_capacity(BUCKETS);
    let mut sum = 0;
    for c in &counts {
        next.push(sum);
        sum += c;
    }
    let mut sorted = vec![(0u64, 0u32); keys.len()];
    for &k in keys.iter() {
        let b = (k.0 >> TOP_SHIFT) as usize;
        sorted[next[b]] = k;
        next[b] += 1;
    }
    let mut buckets = Vec::with_capacity(BUCKETS);
    let mut rest = sorted.as_mut_slice();
    for &c in &counts {
        let (b, r) = rest.split_at_mut(c);
        buckets.push(b);
        rest = r;
    }
    // The first pass's input is free now: it is the scratch space of the bucket sorts.
    let mut scratch = std::mem::take(keys);
    let mut parts = Vec::with_capacity(BUCKETS);
    let mut rest = scratch.as_mut_slice();
    for b in &buckets {
        let (part, r) = rest.split_at_mut(b.len());
        parts.push(part);
        rest = r;
    }
    buckets.into_par_iter().zip(parts).for_each(|(b, s)| msd_sort(b, s, TOP_SHIFT));
    *keys = sorted;
}

/// Sorts keys that agree above bit `bits` by the bits below, 8 at a time from the top (a stable counting
/// scatter through `scratch`, then each bucket in turn), finishing buckets of fewer than 64 keys with a
/// comparison sort. A digit shared by every key costs one counting pass. Each key is moved once per level its
/// bucket still needs, where least-significant-digit passes would move every key once per digit of the remaining
/// 52 bits and clear and sum their counters for every bucket.
fn msd_sort(keys: &mut [Key], scratch: &mut [Key], bits: u32) {
    if keys.len() < 64 || bits == 0 {
        keys.sort_unstable();
        return;
    }
    let digit = bits.min(8);
    let shift = bits - digit;
    let mask = (1u64 << digit) - 1;
    let mut counts = [0usize; 256];
    for k in keys.iter() {
        counts[((k.0 >> shift) & mask) as usize] += 1;
    }
    if !counts.contains(&keys.len()) {
        let mut next = [0usize; 256];
        let mut sum = 0;
        for (n, &c) in next.iter_mut().zip(&counts) {
            *n = sum;
            sum += c;
        }
        for &k in keys.iter() {
            let d = ((k.0 >> shift) & mask) as usize;
            scratch[next[d]] = k;
            next[d] += 1;
        }
        keys.copy_from_slice(scratch);
    }
    let mut start = 0;
    for &c in counts.iter().filter(|&&c| c > 0) {
        let end = start + c;
        msd_sort(&mut keys[start..end], &mut scratch[start..end], shift);
        start = end;
    }
}

/// The last key of the left child of the node over keys `[first, last]` (`first < last`). All its codes share
/// the bits above the highest one in which the first and last differ; the left child holds the keys with that
/// bit clear, found by binary search. A run of equal codes splits by index the same way, as if the index were
/// appended to the code.
fn find_split(codes: &[u64], first: usize, last: usize) -> usize {
    let (a, b) = (codes[first], codes[last]);
    if a != b {
        let bit = 1u64 << (63 - (a ^ b).leading_zeros());
        first + codes[first..=last].partition_point(|&c| c & bit == 0) - 1
    } else {
        // The first index with the highest differing index bit set.
        let bit = 1usize << (usize::BITS - 1 - (first ^ last).leading_zeros());
        (last & !(bit - 1)) - 1
    }
}

/// A range `[first, last]` of sorted keys and its depth in the radix tree.
type Span = (usize, usize, usize);

/// Emits the radix tree directly as the wide tree the traversal uses, computing bounds bottom-up and
/// collapsing small subtrees into leaves. The primitive indices are written out in leaf order as it goes: the
/// keys of a span are the positions of its subtree's indices, and within them a node's leaf children come
/// first, side by side in slot order, then its subtrees in slot order.
struct Emit<'a> {
    /// The primitives' bounds, in key order.
    bounds: &'a [Aabb],
    codes: &'a [u64],
    ids: &'a [u32],
    /// Position of `ids[0]` in the whole primitive-index array.
    base: u32,
    max_leaf: usize,
    /// Children the root may take: one fewer than `WIDTH` when a slot is kept for the large primitives.
    root_width: usize,
}

impl Emit<'_> {
    fn is_leaf(&self, (first, last, depth): Span) -> bool {
        last - first < self.max_leaf || depth + 1 >= MAX_DEPTH
    }

    /// The leaf over span `s`, its indices copied to the start of `out`, whose first slot is position `pos` of
    /// the part's index array.
    fn leaf(&self, (first, last, _): Span, out: &mut [u32], pos: usize) -> Child {
        let bounds = self.bounds[first..=last].iter().fold(Aabb::EMPTY, |b, c| b.union(c));
        out[..=last - first].copy_from_slice(&self.ids[first..=last]);
        Child { bounds, first: self.base + pos as u32, count: (last - first + 1) as u32 }
    }

    /// The children of the wide node over interior span `s`: its two radix-tree children, the interior one with
    /// more keys split again until there are `WIDTH` (the greedy collapse, as Embree's wide builders open the
    /// child of largest area; here bounds are not known yet, and the key count stands in for it). Emitting wide
    /// nodes directly skips the binary tree and its collapse.
    fn wide_spans(&self, s: Span) -> ([Span; WIDTH], usize) {
        let split = |(first, last, depth): Span| {
            let m = find_split(self.codes, first, last);
            ((first, m, depth + 1), (m + 1, last, depth + 1))
        };
        let (l, r) = split(s);
        let (mut spans, mut n) = ([l; WIDTH], 2);
        spans[1] = r;
        let width = if s.0 == 0 && s.1 == self.codes.len() - 1 { self.root_width } else { WIDTH };
        while n < width {
            let open = (0..n).filter(|&k| !self.is_leaf(spans[k])).max_by_key(|&k| spans[k].1 - spans[k].0);
            let Some(open) = open else { break };
            (spans[open], spans[n]) = split(spans[open]);
            n += 1;
        }
        (spans, n)
    }

    /// The leaf children among `spans` (slot `k` for `spans[k]`), their indices copied to the start of `out`
    /// (from position `pos`) in slot order, and how many indices that took.
    fn leaves(&self, spans: &[Span], out: &mut [u32], pos: usize) -> ([Option<Child>; WIDTH], usize) {
        let (mut leaves, mut at) = ([None; WIDTH], 0);
        for (leaf, &c) in leaves.iter_mut().zip(spans).filter(|(_, c)| self.is_leaf(**c)) {
            let child = self.leaf(c, &mut out[at..], pos + at);
            at += child.count as usize;
            *leaf = Some(child);
        }
        (leaves, at)
    }

    /// Appends the wide node over interior span `s` and, depth first, those below it; returns it as a child.
    /// The span's indices go to `out` (as many slots as the span has keys, from position `pos`): the node's
    /// leaves first, then its subtrees, each in slot order.
    fn wide(&self, s: Span, nodes: &mut Vec<WideNode>, out: &mut [u32], pos: usize) -> Child {
        let (spans, n) = self.wide_spans(s);
        let slot = nodes.len();
        nodes.push(WideNode::EMPTY);
        let (leaves, mut at) = self.leaves(&spans[..n], out, pos);
        let mut bounds = Aabb::EMPTY;
        for (k, (&c, leaf)) in spans[..n].iter().zip(leaves).enumerate() {
            let child = leaf.unwrap_or_else(|| {
                let len = c.1 - c.0 + 1;
                let child = self.wide(c, nodes, &mut out[at..at + len], pos + at);
                at += len;
                child
            });
            bounds = bounds.union(&child.bounds);
            nodes[slot].set(k, &child);
        }
        Child { bounds, first: slot as u32, count: 0 }
    }

    /// The wide subtree over interior span `s` as [`Parts`], its root first and links relative to it, its
    /// indices written to `out` from position `pos` as [`Emit::wide`] orders them; spans of more than
    /// [`PARALLEL_THRESHOLD`] keys emit their subtrees as parallel tasks, in order, so the layout is the serial
    /// one whatever the thread count.
    fn wide_parallel(&self, s: Span, out: &mut [u32], pos: usize) -> (Child, Parts) {
        if s.1 - s.0 < PARALLEL_THRESHOLD {
            let mut nodes = Vec::new();
            let root = self.wide(s, &mut nodes, out, pos);
            return (root, Parts::whole(nodes));
        }
        let (spans, n) = self.wide_spans(s);
        let (leaves, at) = self.leaves(&spans[..n], out, pos);
        // Each interior child's part of `out`, in slot order after the leaves.
        let (mut rest, mut pos) = (&mut out[at..], pos + at);
        let mut tasks = Vec::with_capacity(n);
        for (&c, _) in spans[..n].iter().zip(leaves).filter(|(_, leaf)| leaf.is_none()) {
            let (part, tail) = std::mem::take(&mut rest).split_at_mut(c.1 - c.0 + 1);
            tasks.push((c, part, pos));
            pos += c.1 - c.0 + 1;
            rest = tail;
        }
        let below: Vec<_> = tasks.into_par_iter().map(|(c, part, pos)| self.wide_parallel(c, part, pos)).collect();
        let mut below = below.into_iter();
        let children = leaves[..n].iter().map(|leaf| match leaf {
            Some(child) => (*child, None),
            None => {
                let (child, sub) = below.next().expect("one subtree per interior child");
                (child, Some(sub))
            }
        });
        join(children)
    }
}

impl<P: PrimitiveSet + ?Sized> Accelerator<P> for Lbvh {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn closest_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> Option<Hit> {
        self.bvh.closest_hit(prims, ray, t_min, t_max, c)
    }

    fn any_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> bool {
        self.bvh.any_hit(prims, ray, t_min, t_max, c)
    }

    fn closest_hits(&self, prims: &P, queries: &[RayQuery], out: &mut [Option<Hit>], c: &mut TraversalCounters) {
        self.bvh.closest_hits(prims, queries, out, c)
    }

    fn any_hits(&self, prims: &P, queries: &[RayQuery], out: &mut [bool], c: &mut TraversalCounters) {
        self.bvh.any_hits(prims, queries, out, c)
    }

    fn stats(&self) -> AccelStats {
        self.bvh.tree_stats()
    }

    fn validate(&self, prims: &P) -> Result<(), String> {
        self.bvh.check(prims)
    }

    fn leaf_order(&self) -> Option<Vec<u32>> {
        Accelerator::<P>::leaf_order(&self.bvh)
    }

    fn remap_primitives(&mut self, new_id: &[u32]) {
        Accelerator::<P>::remap_primitives(&mut self.bvh, new_id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible stream of codes with many repeats (a small linear congruential generator).
    fn codes(n: usize, distinct: u64) -> Vec<u64> {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        (0..n)
            .map(|_| {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((x >> 1) % distinct).wrapping_mul(0x0123_4567_89ab) & ((1 << 63) - 1)
            })
            .collect()
    }

    #[test]
    fn radix_sort_orders_by_code_then_index() {
        for (n, distinct) in [(0, 1), (1, 1), (100, 3), (5000, 50), (70_000, 1 << 40), (70_000, 7)] {
            let mut keys: Vec<Key> = codes(n, distinct).into_iter().zip(0u32..).collect();
            let mut expected = keys.clone();
            expected.sort_unstable();
            radix_sort(&mut keys);
            assert_eq!(keys, expected, "n = {n}, distinct = {distinct}");
        }
    }

    /// The split of every range is the radix tree's: both sides non-empty, and the augmented keys (code, then
    /// position) of the left side all have the range's highest differing bit clear, those of the right set.
    #[test]
    fn find_split_is_the_highest_differing_bit() {
        let mut c = codes(3000, 40);
        c.sort_unstable();
        let key = |i: usize| (u128::from(c[i]) << 64) | i as u128;
        for first in (0..c.len()).step_by(37) {
            for last in (first + 1..c.len()).step_by(53) {
                let split = find_split(&c, first, last);
                assert!(first <= split && split < last, "[{first}, {last}] split at {split}");
                let bit = 1u128 << (127 - (key(first) ^ key(last)).leading_zeros());
                assert!((first..=split).all(|i| key(i) & bit == 0));
                assert!((split + 1..=last).all(|i| key(i) & bit != 0));
            }
        }
    }
}
