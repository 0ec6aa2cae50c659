//! `lbvh`: a linear BVH, built by sorting primitives along a Morton curve and emitting the hierarchy from the
//! sorted codes, with no surface area heuristic.
//!
//! Lauterbach et al., "Fast BVH Construction on GPUs" (Eurographics 2009) introduced the method; the hierarchy
//! here is emitted as in Karras, "Maximizing Parallelism in the Construction of BVHs, Octrees, and k-d Trees"
//! (HPG 2012): every internal node finds its own key range and split independently from the sorted 63-bit codes
//! (21 bits per axis), so all of them are computed in parallel. Equal codes are told apart by their index, as
//! Karras proposes. Codes are sorted by a parallel radix sort. Node bounds are then computed bottom-up while
//! the tree is laid out in the [`Bvh`] node format, so the LBVH shares the BVH's traversal exactly: the two differ
//! only in how they are built.

use super::bvh::{BuildPrims, Bvh, BvhNode, DEFAULT_TRAVERSAL_COST, MAX_DEPTH, join_subtrees};
use super::{AccelError, AccelParams, AccelStats, Accelerator, Build, Hit, ParamSpec, PrimitiveSet, TraversalCounters};
use crate::geometry::{Aabb, Ray};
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
        let bp = BuildPrims::new(prims);
        let n = bp.centroids.len();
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
        let scene = bp.bounds.par_iter().cloned().reduce(|| Aabb::EMPTY, |a, b| a.union(&b));
        let limit = LARGE_FRACTION * scene.extent().max_element();
        let (large, small): (Vec<u32>, Vec<u32>) =
            (0..n as u32).partition(|&i| bp.bounds[i as usize].extent().max_element() > limit && n > 1);
        let mut parts = Vec::new();
        for ids in [small, large] {
            if !ids.is_empty() {
                let base = bvh.prim_ids.len() as u32;
                let (bounds, nodes, sorted) = karras_tree(&bp, &ids, base, max_leaf, if n > ids.len() { 1 } else { 0 });
                bvh.prim_ids.extend(sorted);
                parts.push((bounds, nodes));
            }
        }
        bvh.nodes = match parts.len() {
            2 => {
                let (large, small) = (parts.pop().unwrap_or_default(), parts.pop().unwrap_or_default());
                join_subtrees(BvhNode::interior(&small.0.union(&large.0), 1), small.1, large.1)
            }
            _ => parts.pop().map(|p| p.1).unwrap_or_default(),
        };
        Ok(Self { bvh })
    }
}

/// A primitive whose bounds are longer than this fraction of the scene's longest extent is "large".
const LARGE_FRACTION: f32 = 0.25;

/// The Karras tree over primitives `ids`: Morton codes over their own centroid bounds, sorted, the hierarchy
/// emitted in parallel. Returns its bounds, its nodes (leaf ranges offset by `base`) and the ids in leaf order.
fn karras_tree(
    bp: &BuildPrims,
    ids: &[u32],
    base: u32,
    max_leaf: usize,
    depth: usize,
) -> (Aabb, Vec<BvhNode>, Vec<u32>) {
    let cb = ids
        .par_iter()
        .fold(|| Aabb::EMPTY, |b, &i| b.grow(bp.centroids[i as usize]))
        .reduce(|| Aabb::EMPTY, |a, b| a.union(&b));
    let scale = cb.extent().to_array().map(|e| if e > 0.0 { (1u32 << 21) as f32 / e } else { 0.0 });
    let mut keys: Vec<Key> = ids
        .par_iter()
        .map(|&i| {
            let c = bp.centroids[i as usize];
            let q = |axis: usize| {
                let v = (c[axis] - cb.min[axis]) * scale[axis];
                (v.max(0.0) as u64).min((1 << 21) - 1)
            };
            ((expand_bits(q(0)) << 2) | (expand_bits(q(1)) << 1) | expand_bits(q(2)), i)
        })
        .collect();
    radix_sort(&mut keys);
    let codes: Vec<u64> = keys.iter().map(|k| k.0).collect();
    let sorted: Vec<u32> = keys.iter().map(|k| k.1).collect();
    let n = sorted.len();
    let internal: Vec<Internal> = (0..n.saturating_sub(1)).into_par_iter().map(|i| karras_node(&codes, i)).collect();
    let ctx = Emit { bp, ids: &sorted, base, internal: &internal, max_leaf };
    let root = if n == 1 { Child::Leaf(0) } else { Child::Internal(0) };
    let (bounds, nodes) = ctx.emit(root, depth);
    (bounds, nodes, sorted)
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

/// Sorts `(code, index)` pairs by code (stable, so equal codes keep index order): one most-significant-digit
/// pass on the top 11 of the 63 bits scatters into 2,048 buckets, which are then sorted in parallel by
/// least-significant-digit radix passes over the remaining 52 bits.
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
    buckets.into_par_iter().for_each(|b| lsd_sort(b, TOP_SHIFT));
    *keys = sorted;
}

/// Stable LSD radix sort on the low `bits` bits, 13 bits per pass; small buckets use a comparison sort.
fn lsd_sort(keys: &mut [Key], bits: u32) {
    if keys.len() < 256 {
        keys.sort_unstable();
        return;
    }
    const DIGIT: u32 = 13;
    let mut buf = vec![(0u64, 0u32); keys.len()];
    let mut counts = vec![0usize; 1 << DIGIT];
    let mut shift = 0;
    let mut in_keys = true;
    while shift < bits {
        let (src, dst): (&[Key], &mut [Key]) = if in_keys { (&*keys, &mut buf[..]) } else { (&buf[..], &mut *keys) };
        counts.fill(0);
        let mask = (1u64 << DIGIT) - 1;
        for k in src {
            counts[((k.0 >> shift) & mask) as usize] += 1;
        }
        let mut sum = 0;
        for c in counts.iter_mut() {
            let n = *c;
            *c = sum;
            sum += n;
        }
        for &k in src {
            let d = ((k.0 >> shift) & mask) as usize;
            dst[counts[d]] = k;
            counts[d] += 1;
        }
        in_keys = !in_keys;
        shift += DIGIT;
    }
    if !in_keys {
        keys.copy_from_slice(&buf);
    }
}

#[derive(Clone, Copy, Debug)]
enum Child {
    Leaf(u32),
    Internal(u32),
}

/// An internal node of Karras' tree: its children and the range `[first, last]` of sorted keys it covers.
#[derive(Clone, Copy, Debug)]
struct Internal {
    left: Child,
    right: Child,
    first: u32,
    last: u32,
}

/// Length of the common prefix of keys `i` and `j`, or −1 when `j` is outside the array. Equal codes compare
/// by index, as if the index were appended to the code.
#[inline]
fn delta(codes: &[u64], i: usize, j: i64) -> i32 {
    if j < 0 || j as usize >= codes.len() {
        return -1;
    }
    let (a, b) = (codes[i], codes[j as usize]);
    if a == b { 64 + ((i as u64) ^ (j as u64)).leading_zeros() as i32 } else { (a ^ b).leading_zeros() as i32 }
}

/// Karras (2012), figure 4: the range and split of internal node `i`, found from the sorted codes alone.
fn karras_node(codes: &[u64], i: usize) -> Internal {
    let ii = i as i64;
    let d: i64 = if delta(codes, i, ii + 1) > delta(codes, i, ii - 1) { 1 } else { -1 };
    let d_min = delta(codes, i, ii - d);
    let mut l_max: i64 = 2;
    while delta(codes, i, ii + l_max * d) > d_min {
        l_max *= 2;
    }
    let mut l: i64 = 0;
    let mut t = l_max / 2;
    while t >= 1 {
        if delta(codes, i, ii + (l + t) * d) > d_min {
            l += t;
        }
        t /= 2;
    }
    let j = ii + l * d;
    let d_node = delta(codes, i, j);
    let mut s: i64 = 0;
    let mut div: i64 = 2;
    loop {
        let t = (l + div - 1) / div;
        if delta(codes, i, ii + (s + t) * d) > d_node {
            s += t;
        }
        if t <= 1 {
            break;
        }
        div *= 2;
    }
    let gamma = ii + s * d + d.min(0);
    let (first, last) = (ii.min(j), ii.max(j));
    let left = if first == gamma { Child::Leaf(gamma as u32) } else { Child::Internal(gamma as u32) };
    let right = if last == gamma + 1 { Child::Leaf(gamma as u32 + 1) } else { Child::Internal(gamma as u32 + 1) };
    Internal { left, right, first: first as u32, last: last as u32 }
}

/// Lays Karras' tree out as [`BvhNode`]s, computing bounds bottom-up and collapsing small subtrees into leaves.
struct Emit<'a> {
    bp: &'a BuildPrims,
    ids: &'a [u32],
    /// Position of `ids[0]` in the whole primitive-index array.
    base: u32,
    internal: &'a [Internal],
    max_leaf: usize,
}

impl Emit<'_> {
    fn range(&self, c: Child) -> (u32, u32) {
        match c {
            Child::Leaf(k) => (k, k),
            Child::Internal(i) => (self.internal[i as usize].first, self.internal[i as usize].last),
        }
    }

    fn leaf(&self, first: u32, last: u32) -> (Aabb, BvhNode) {
        let b = self.ids[first as usize..=last as usize]
            .iter()
            .fold(Aabb::EMPTY, |b, &id| b.union(&self.bp.bounds[id as usize]));
        (b, BvhNode::leaf_node(&b, self.base + first, last - first + 1))
    }

    /// The subtree under `c` as nodes with its root first; parallel above the threshold.
    fn emit(&self, c: Child, depth: usize) -> (Aabb, Vec<BvhNode>) {
        let (first, last) = self.range(c);
        let size = (last - first + 1) as usize;
        if let Child::Internal(i) = c {
            if size > PARALLEL_THRESHOLD && depth + 1 < MAX_DEPTH {
                let node = self.internal[i as usize];
                let ((bl, l), (br, r)) =
                    rayon::join(|| self.emit(node.left, depth + 1), || self.emit(node.right, depth + 1));
                let b = bl.union(&br);
                return (b, join_subtrees(BvhNode::interior(&b, 1), l, r));
            }
        }
        let mut out = vec![BvhNode::default()];
        let b = self.emit_serial(c, depth, &mut out, 0);
        (b, out)
    }

    /// Serial layout into `out`, the node for `c` going to `slot`, its children to two adjacent new slots.
    fn emit_serial(&self, c: Child, depth: usize, out: &mut Vec<BvhNode>, slot: usize) -> Aabb {
        let (first, last) = self.range(c);
        let collapse = (last - first + 1) as usize <= self.max_leaf || depth + 1 >= MAX_DEPTH;
        match c {
            Child::Internal(i) if !collapse => {
                let node = self.internal[i as usize];
                let child = out.len();
                out.push(BvhNode::default());
                out.push(BvhNode::default());
                let bl = self.emit_serial(node.left, depth + 1, out, child);
                let br = self.emit_serial(node.right, depth + 1, out, child + 1);
                let b = bl.union(&br);
                out[slot] = BvhNode::interior(&b, child as u32);
                b
            }
            _ => {
                let (b, n) = self.leaf(first, last);
                out[slot] = n;
                b
            }
        }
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
