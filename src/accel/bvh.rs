//! `bvh`: a bounding volume hierarchy built top-down with the binned surface area heuristic.
//!
//! Build: Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies" (IEEE RT 2007): primitive
//! centroids are binned along each axis, the SAH (Goldsmith and Salmon 1987; MacDonald and Booth 1990) is
//! evaluated at every bin boundary, and a node becomes a leaf when no split is cheaper than intersecting its
//! primitives. Subtrees above a size threshold are built in parallel (rayon) and joined, so the result is the
//! same whatever the thread count.
//!
//! Layout: 32-byte nodes in one array, the two children of an interior node adjacent (as tinybvh), leaves
//! holding a range of one primitive-index array in leaf order; the scene reorders its primitives into that order
//! (see [`Accelerator::leaf_order`]). Traversal is ordered (nearer child first) with a fixed stack, in one loop
//! shared by closest-hit and early-exit any-hit queries. The LBVH (`lbvh.rs`) produces the same [`Bvh`] and so
//! shares this traversal: the two differ only in how they are built.

use super::{AccelError, AccelParams, AccelStats, Accelerator, Build, Hit, ParamSpec, PrimitiveSet, TraversalCounters};
use crate::geometry::{Aabb, Ray, Vec3};
use rayon::prelude::*;

/// Deepest tree the traversal stack can hold; builders stop splitting below this depth.
pub(crate) const MAX_DEPTH: usize = 64;

/// A node: bounds, and either the index of the first of two adjacent children (`count == 0`) or a range of
/// `count` primitive indices starting at `first` (a leaf). 32 bytes, two to a cache line: each half is one
/// aligned 16-byte load, the box corner in x, y, z and an index in the fourth lane (as tinybvh's layout).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct BvhNode {
    /// Smallest corner; lane w holds the bits of `first`.
    lo: glam::Vec4,
    /// Largest corner; lane w holds the bits of `count`.
    hi: glam::Vec4,
}

impl Default for BvhNode {
    fn default() -> Self {
        Self::leaf_node(&Aabb::EMPTY, 0, 0)
    }
}

impl BvhNode {
    #[inline(always)]
    fn bounds(&self) -> Aabb {
        Aabb { min: Vec3::from_vec4(self.lo), max: Vec3::from_vec4(self.hi) }
    }

    /// First child (interior) or first primitive index (leaf).
    #[inline(always)]
    pub(crate) fn first(&self) -> u32 {
        self.lo.w.to_bits()
    }

    /// Number of primitives; 0 for an interior node.
    #[inline(always)]
    pub(crate) fn count(&self) -> u32 {
        self.hi.w.to_bits()
    }

    fn with_first(mut self, first: u32) -> Self {
        self.lo.w = f32::from_bits(first);
        self
    }

    /// A leaf over `count` primitive indices starting at `first`.
    pub(crate) fn leaf_node(b: &Aabb, first: u32, count: u32) -> Self {
        Self { lo: b.min.extend(f32::from_bits(first)), hi: b.max.extend(f32::from_bits(count)) }
    }

    /// An interior node whose children are nodes `first` and `first + 1`.
    pub(crate) fn interior(b: &Aabb, first: u32) -> Self {
        Self::leaf_node(b, first, 0)
    }

    #[inline(always)]
    fn is_leaf(&self) -> bool {
        self.count() > 0
    }
}

/// The two children of an interior node on one 64-byte cache line, transposed so that one 4-wide operation
/// works on both boxes: `x` holds `[left min, right min, left max, right max]` of the x coordinates, likewise
/// `y` and `z`; `links` holds `[left first, left count, right first, right count]`, where `first` is, for an
/// interior child (count 0), the index of the pair holding *its* children, and for a leaf its first primitive.
/// Each node still takes 32 bytes (its box and link), stored with its sibling as in tinybvh's and Embree's
/// wide layouts; the lane count is what a 4- or 8-wide BVH would widen.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct NodePair {
    x: glam::Vec4,
    y: glam::Vec4,
    z: glam::Vec4,
    links: [u32; 4],
}

const _: () = assert!(size_of::<NodePair>() == 2 * size_of::<BvhNode>());

impl NodePair {
    const EMPTY: NodePair = NodePair { x: glam::Vec4::ZERO, y: glam::Vec4::ZERO, z: glam::Vec4::ZERO, links: [0; 4] };

    /// Stores `n` as child `side` (0 left, 1 right); `n` links by node index, as the builders produce.
    fn set(&mut self, side: usize, n: &BvhNode) {
        let b = n.bounds();
        self.x[side] = b.min.x;
        self.x[side + 2] = b.max.x;
        self.y[side] = b.min.y;
        self.y[side + 2] = b.max.y;
        self.z[side] = b.min.z;
        self.z[side + 2] = b.max.z;
        // Children of an interior node sit at node indices 2k + 1 and 2k + 2, which is pair k.
        self.links[2 * side] = if n.is_leaf() { n.first() } else { (n.first() - 1) / 2 };
        self.links[2 * side + 1] = n.count();
    }

    /// Child `side` as a node linking by node index (the inverse of [`NodePair::set`]).
    fn get(&self, side: usize) -> BvhNode {
        let min = Vec3::new(self.x[side], self.y[side], self.z[side]);
        let max = Vec3::new(self.x[side + 2], self.y[side + 2], self.z[side + 2]);
        let (first, count) = (self.links[2 * side], self.links[2 * side + 1]);
        let first = if count > 0 { first } else { 2 * first + 1 };
        BvhNode::leaf_node(&Aabb { min, max }, first, count)
    }
}

/// The nodes of a tree: the root, and the children of every interior node as a [`NodePair`] in one
/// contiguous, cache-line-aligned array. Node `i > 0` (in the builders' numbering, siblings at `2k + 1` and
/// `2k + 2`) is side `(i − 1) % 2` of pair `(i − 1) / 2`.
#[derive(Clone, Debug, Default)]
pub(crate) struct NodeArray {
    root: BvhNode,
    pairs: Vec<NodePair>,
    len: usize,
}

impl NodeArray {
    /// Lays `tree` out, copying each node once: root first, then recursively `[left root, right root, rest of
    /// left, rest of right]`, so the two children of every node are adjacent and start at an odd index.
    pub(crate) fn from_subtree(tree: Subtree) -> Self {
        let len = tree.len();
        let mut nodes = NodeArray { root: BvhNode::default(), pairs: vec![NodePair::EMPTY; len / 2], len };
        place(tree, &mut nodes, 0, 1);
        nodes
    }

    /// Number of nodes.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// True for the tree of no primitives.
    pub(crate) fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Node `i`, linking by node index.
    pub(crate) fn get(&self, i: usize) -> Option<BvhNode> {
        match i {
            _ if i >= self.len => None,
            0 => Some(self.root),
            _ => Some(self.pairs[(i - 1) / 2].get((i - 1) % 2)),
        }
    }

    fn put(&mut self, i: usize, n: BvhNode) {
        if i == 0 {
            self.root = n;
        } else {
            self.pairs[(i - 1) / 2].set((i - 1) % 2, &n);
        }
    }

    /// Bytes of node storage.
    fn bytes(&self) -> usize {
        size_of::<BvhNode>() + self.pairs.len() * size_of::<NodePair>()
    }
}

/// A subtree as a builder returns it, before layout: nodes built serially (root first, child links relative
/// to that root), or two subtrees built in parallel under a root node. [`NodeArray::from_subtree`] lays the
/// whole tree out once; joining the arrays at every parallel level instead copied the lower levels again at
/// each (7 % of the LBVH's build on sphereflake level 5).
#[derive(Debug)]
pub(crate) enum Subtree {
    /// Serially built nodes.
    Nodes(Vec<BvhNode>),
    /// A root (its child link is set at layout) over two subtrees; `len` counts all their nodes.
    Join { root: BvhNode, children: Box<(Subtree, Subtree)>, len: usize },
}

impl Subtree {
    /// The subtree with root `root` (an interior node) over `left` and `right`.
    pub(crate) fn join(root: BvhNode, left: Subtree, right: Subtree) -> Self {
        let len = 1 + left.len() + right.len();
        Subtree::Join { root, children: Box::new((left, right)), len }
    }

    fn len(&self) -> usize {
        match self {
            Subtree::Nodes(v) => v.len(),
            Subtree::Join { len, .. } => *len,
        }
    }
}

/// Writes `tree` into `out`, its root at node index `root` and its other nodes from `rest` on.
fn place(tree: Subtree, out: &mut NodeArray, root: usize, rest: usize) {
    match tree {
        Subtree::Nodes(v) => {
            // Local index k > 0 goes to rest + k − 1.
            let fix = |n: BvhNode| if n.is_leaf() { n } else { n.with_first(n.first() + rest as u32 - 1) };
            for (k, &n) in v.iter().enumerate() {
                out.put(if k == 0 { root } else { rest + k - 1 }, fix(n));
            }
        }
        Subtree::Join { root: node, children, .. } => {
            let (left, right) = *children;
            out.put(root, node.with_first(rest as u32));
            let right_rest = rest + 2 + left.len() - 1;
            place(left, out, rest, rest + 2);
            place(right, out, rest + 1, right_rest);
        }
    }
}

/// A built BVH: nodes (root first) and primitive indices in leaf order.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    pub(crate) nodes: NodeArray,
    pub(crate) prim_ids: Vec<u32>,
    /// Cost constants the SAH figure of [`Bvh::stats`] is computed with.
    pub(crate) traversal_cost: f32,
    pub(crate) intersection_cost: f32,
    pub(crate) name: &'static str,
}

/// Cost model and limits of the SAH builder.
#[derive(Clone, Copy, Debug)]
struct SahConfig {
    bins: usize,
    max_leaf: usize,
    traversal_cost: f32,
    intersection_cost: f32,
}

/// Per-primitive data the builders need: bounds and centroids, computed once, in parallel.
pub(crate) struct BuildPrims {
    pub(crate) bounds: Vec<Aabb>,
    pub(crate) centroids: Vec<Vec3>,
}

impl BuildPrims {
    pub(crate) fn new<P: PrimitiveSet + ?Sized>(prims: &P) -> Self {
        let n = prims.len() as u32;
        let bounds: Vec<Aabb> = (0..n).into_par_iter().map(|i| prims.bounds(i)).collect();
        let centroids = (0..n).into_par_iter().map(|i| prims.centroid(i)).collect();
        Self { bounds, centroids }
    }
}

/// SAH cost of visiting an interior node relative to one primitive test. A visit tests two child boxes and
/// touches the stack, about twice the work of a sphere test; measured on sphereflake level 5 (320×240, 2 spp,
/// one thread, instruction counts by callgrind): 1 gives 1-primitive leaves and 30.1 nodes + 1.4 tests per ray,
/// 2 gives 2.5-primitive leaves and 26.5 + 2.4 per ray, 8 % fewer instructions per ray.
pub(crate) const DEFAULT_TRAVERSAL_COST: f32 = 2.0;

/// Parameters: (key, default, help).
const PARAMS: &[ParamSpec] = &[
    ParamSpec { key: "bins", default: "16", help: "SAH bins per axis (2 to 64)" },
    ParamSpec { key: "max_leaf", default: "8", help: "largest leaf the SAH may choose (1 to 64)" },
    ParamSpec {
        key: "traversal_cost",
        default: "2",
        help: "SAH cost of visiting a node, relative to a primitive test",
    },
    ParamSpec { key: "intersection_cost", default: "1", help: "SAH cost of one primitive test" },
];

/// Subtrees with more primitives than this are built as two parallel tasks.
const PARALLEL_THRESHOLD: usize = 8 * 1024;

impl Build for Bvh {
    const NAME: &'static str = "bvh";
    const SUMMARY: &'static str = "bounding volume hierarchy, top-down binned SAH build (Wald 2007)";
    const PARAMS: &'static [ParamSpec] = PARAMS;

    fn build<P: PrimitiveSet + ?Sized>(prims: &P, params: &AccelParams) -> Result<Self, AccelError> {
        let cfg = SahConfig {
            bins: params.get("bins", 16usize, 2, MAX_BINS)?,
            max_leaf: params.get("max_leaf", 8usize, 1, 64)?,
            traversal_cost: params.get("traversal_cost", DEFAULT_TRAVERSAL_COST, 0.0, 1e6)?,
            intersection_cost: params.get("intersection_cost", 1.0f32, 1e-6, 1e6)?,
        };
        let mut refs: Vec<BuildRef> = (0..prims.len() as u32)
            .into_par_iter()
            .map(|i| {
                let b = prims.bounds(i);
                BuildRef { lo: b.min.extend(f32::from_bits(i)), hi: b.max.extend(0.0) }
            })
            .collect();
        let nodes = if refs.is_empty() {
            NodeArray::default()
        } else {
            let root = Range::over(&refs, 0, refs.len());
            NodeArray::from_subtree(build_sah(&mut refs, 0, root, &cfg, 0))
        };
        Ok(Bvh {
            nodes,
            prim_ids: refs.par_iter().map(BuildRef::id).collect(),
            traversal_cost: cfg.traversal_cost,
            intersection_cost: cfg.intersection_cost,
            name: Self::NAME,
        })
    }
}

/// A primitive as the SAH builder sees it: its bounds, with its index in the fourth lane of the lower corner.
/// The builder partitions an array of these in place, so every pass reads memory sequentially instead of
/// chasing indices (at a million primitives the indirect reads were most of the build time). The centroid used
/// for binning is the centre of the bounds, as in pbrt.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
struct BuildRef {
    lo: glam::Vec4,
    hi: glam::Vec4,
}

impl BuildRef {
    #[inline(always)]
    fn bounds(&self) -> Aabb {
        Aabb { min: Vec3::from_vec4(self.lo), max: Vec3::from_vec4(self.hi) }
    }

    #[inline(always)]
    fn centroid(&self) -> Vec3 {
        (Vec3::from_vec4(self.lo) + Vec3::from_vec4(self.hi)) * 0.5
    }

    fn id(&self) -> u32 {
        self.lo.w.to_bits()
    }
}

/// A range of the reference array to build a subtree over, with its bounds and the bounds of its centroids,
/// which the parent's partition pass computed (so no node needs a pass of its own to find them).
#[derive(Clone, Copy, Debug)]
struct Range {
    start: usize,
    end: usize,
    bounds: Aabb,
    centroids: Aabb,
}

impl Range {
    fn over(refs: &[BuildRef], start: usize, end: usize) -> Self {
        let (bounds, centroids) = refs[start..end]
            .iter()
            .fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), r| (b.union(&r.bounds()), c.grow(r.centroid())));
        Range { start, end, bounds, centroids }
    }

    fn len(&self) -> usize {
        self.end - self.start
    }
}

/// Builds the subtree over `refs` (which it reorders into leaf order; `offset` is their position in the whole
/// array).
fn build_sah(refs: &mut [BuildRef], offset: usize, r: Range, cfg: &SahConfig, depth: usize) -> Subtree {
    if r.len() > PARALLEL_THRESHOLD && depth + 1 < MAX_DEPTH {
        if let Some((left, right)) = split_sah(refs, r, cfg, depth, &mut Scratch::new()) {
            let mid = left.len();
            let (left_refs, right_refs) = refs.split_at_mut(mid);
            let right = Range { start: right.start - mid, end: right.end - mid, ..right };
            let (l, rt) = rayon::join(
                || build_sah(left_refs, offset, left, cfg, depth + 1),
                || build_sah(right_refs, offset + mid, right, cfg, depth + 1),
            );
            return Subtree::join(BvhNode::interior(&r.bounds, 0), l, rt);
        }
    }
    Subtree::Nodes(build_serial(refs, offset, r, cfg, depth))
}

/// The serial builder: an explicit work stack, each interior node reserving two adjacent child slots.
fn build_serial(refs: &mut [BuildRef], offset: usize, r: Range, cfg: &SahConfig, depth: usize) -> Vec<BvhNode> {
    let mut nodes = Vec::with_capacity(r.len() + 1);
    nodes.push(BvhNode::default());
    let mut work = vec![(0usize, r, depth)];
    let mut scratch = Scratch::new();
    while let Some((node, r, d)) = work.pop() {
        let split = if d + 1 < MAX_DEPTH { split_sah(refs, r, cfg, d, &mut scratch) } else { None };
        match split {
            None => nodes[node] = BvhNode::leaf_node(&r.bounds, (offset + r.start) as u32, r.len() as u32),
            Some((left, right)) => {
                let child = nodes.len();
                nodes.push(BvhNode::default());
                nodes.push(BvhNode::default());
                nodes[node] = BvhNode::interior(&r.bounds, child as u32);
                work.push((child + 1, right, d + 1));
                work.push((child, left, d + 1));
            }
        }
    }
    nodes
}

/// A bin: the bounds of its primitives and of their centroids, and their number. Keeping the centroid bounds
/// gives each child's centroid bounds from the bins, so the partition pass need not compute them.
#[derive(Clone, Copy)]
struct Bin {
    bounds: Aabb,
    centroids: Aabb,
    count: u32,
}

const EMPTY_BIN: Bin = Bin { bounds: Aabb::EMPTY, centroids: Aabb::EMPTY, count: 0 };

impl Bin {
    #[inline(always)]
    fn add(&mut self, p: &BuildRef, c: Vec3) {
        self.count += 1;
        self.bounds = self.bounds.union(&p.bounds());
        self.centroids = self.centroids.grow(c);
    }

    fn merge(bins: &[Bin]) -> (Aabb, Aabb) {
        bins.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), bin| (b.union(&bin.bounds), c.union(&bin.centroids)))
    }
}

/// Nodes shallower than this are binned along all three axes, deeper ones along their longest centroid axis.
const ALL_AXES_ABOVE_DEPTH: usize = 3;

/// Largest number of bins per axis.
const MAX_BINS: usize = 64;

/// Bins and sweep arrays, allocated once per serial subtree rather than per node.
struct Scratch {
    bins: [[Bin; MAX_BINS]; 3],
    right_area: [f32; MAX_BINS],
    right_count: [u32; MAX_BINS],
}

impl Scratch {
    fn new() -> Box<Self> {
        Box::new(Scratch { bins: [[EMPTY_BIN; MAX_BINS]; 3], right_area: [0.0; MAX_BINS], right_count: [0; MAX_BINS] })
    }
}

/// Chooses and performs the binned-SAH split of range `r`, returning the two child ranges, or `None` when a
/// leaf is cheaper (and allowed). One pass over the primitives fills the bins of all three axes; the
/// partition pass computes the children's bounds and centroid bounds. Ranges too large for a leaf whose
/// centroids coincide are split at the middle.
fn split_sah(
    refs: &mut [BuildRef],
    r: Range,
    cfg: &SahConfig,
    depth: usize,
    scratch: &mut Scratch,
) -> Option<(Range, Range)> {
    let n = r.len();
    // A split costs at least the traversal cost, so a range whose leaf costs no more than that stays a leaf
    // without binning (with the default costs: every range of one or two primitives, most calls).
    if n <= 1 || (n <= cfg.max_leaf && cfg.intersection_cost * n as f32 <= cfg.traversal_cost) {
        return None;
    }
    let cb = r.centroids;
    let extent = cb.extent();
    let nb = cfg.bins.min(n.max(4));
    let nbf = nb as f32;
    // Below the first levels, nodes are binned along their longest centroid axis only, as in Wald (2007); the
    // first levels try all three, where a large primitive (a floor) is best cut off along another axis.
    // Binning every node of up to 4,096 primitives on all three axes as well found trees within 1 % of the
    // same SAH cost and traversal work (sphereflake level 5: 4.47 against 4.49; the bunny's and Igea's
    // triangles: 7.17 and 7.40 against 7.22 and 7.46), but took 30–55 % longer to build (the per-node sweeps of
    // small nodes dominate): 1,000,000 random spheres in 590 ms against 425 ms of SAH build.
    let longest = cb.largest_axis();
    let all_axes = depth < ALL_AXES_ABOVE_DEPTH;
    let usable = |axis: usize, e: f32| e > 0.0 && e.is_finite() && (all_axes || axis == longest);
    let scale = Vec3::from_array([0, 1, 2].map(|a| if usable(a, extent[a]) { nbf / extent[a] } else { 0.0 }));
    // Bin of a centroid on every axis: clamped into [0, nb − 1] in floating point, then converted by adding
    // 2²³, which leaves the rounded integer in the low mantissa bits (cheaper than three checked casts; the
    // 0.5 shift turns rounding into flooring, and binning and partitioning use the same function).
    let top = Vec3::splat(nbf - 1.0);
    let bin_of = |c: Vec3| {
        let x = ((c - cb.min) * scale - Vec3::splat(0.5)).clamp(Vec3::ZERO, top) + Vec3::splat(8_388_608.0);
        x.to_array().map(|f| f.to_bits() & 0x7f_ffff)
    };
    let range = &mut refs[r.start..r.end];
    let bins = &mut scratch.bins;
    for axis_bins in bins.iter_mut() {
        axis_bins[..nb].fill(EMPTY_BIN);
    }
    if all_axes {
        for p in range.iter() {
            let c = p.centroid();
            let k = bin_of(c);
            for (axis, axis_bins) in bins.iter_mut().enumerate() {
                axis_bins[k[axis] as usize].add(p, c);
            }
        }
    } else {
        let axis_bins = &mut bins[longest];
        for p in range.iter() {
            let c = p.centroid();
            axis_bins[bin_of(c)[longest] as usize].add(p, c);
        }
    }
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
            // from the bins.
            let mut store = 0usize;
            for i in 0..n {
                let left = bin_of(range[i].centroid())[axis] < k;
                range.swap(i, store);
                store += usize::from(left);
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

/// `[a2, a3, a0, a1]`: the far planes' distances beside the near planes' (see [`NodePair`]).
#[inline(always)]
fn swap_halves(v: glam::Vec4) -> glam::Vec4 {
    glam::Vec4Swizzles::zwxy(v)
}

impl Bvh {
    /// The one traversal loop. `ANY` selects the early-exit occlusion query. Both children of a node are tested
    /// at once (see [`NodePair`]) and visited nearer first; the farther one is pushed with its entry distance
    /// and skipped on pop if a closer hit was found.
    #[inline(always)]
    fn traverse<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        let root = self.nodes.get(0)?;
        root.bounds().intersect_ray(ray, t_min, t_max)?;
        let mut best: Option<Hit> = None;
        let mut t_best = t_max;
        // Left uninitialised: zeroing the stack per query cost about 4 % of the render (perf, sphereflake level 5).
        let mut stack = [const { std::mem::MaybeUninit::<(u32, u32, f32)>::uninit() }; MAX_DEPTH];
        let mut sp = 0usize;
        // The node being visited: (pair of its children, 0) if interior, (first primitive, count) if a leaf.
        let (mut first, mut count) = (root.first(), root.count());
        if count == 0 {
            first = (first - 1) / 2;
        }
        let (o, inv) = (ray.origin, ray.inv_dir);
        let (ox, oy, oz) = (glam::Vec4::splat(o.x), glam::Vec4::splat(o.y), glam::Vec4::splat(o.z));
        let (ix, iy, iz) = (glam::Vec4::splat(inv.x), glam::Vec4::splat(inv.y), glam::Vec4::splat(inv.z));
        let t_lo = glam::Vec4::splat(t_min);
        let (mut visited, mut tests) = (1u64, 0u64);
        loop {
            if count > 0 {
                let start = first as usize;
                for &id in &self.prim_ids[start..start + count as usize] {
                    tests += 1;
                    if let Some((t, u, v)) = prims.intersect(id, ray, t_min, t_best) {
                        t_best = t;
                        best = Some(Hit { t, prim: id, u, v });
                        if ANY {
                            c.nodes_visited += visited;
                            c.intersection_tests += tests;
                            return best;
                        }
                    }
                }
            } else {
                let p = &self.nodes.pairs[first as usize];
                visited += 2;
                // The slab test of `Aabb::intersect_ray` on both boxes: lanes 0 and 1 are the left and right
                // child. Per axis, the distances to both planes of both boxes, then each box's near and far
                // distance by swapping halves; operands that can be NaN (0 · ∞ on a slab plane) come first, so
                // `minps`/`maxps` return the other, exactly as the single-box test does.
                let (tx, ty, tz) = ((p.x - ox) * ix, (p.y - oy) * iy, (p.z - oz) * iz);
                let (sx, sy, sz) = (swap_halves(tx), swap_halves(ty), swap_halves(tz));
                let enter = tz.min(sz).max(ty.min(sy).max(tx.min(sx).max(t_lo)));
                let exit = tz.max(sz).min(ty.max(sy).min(tx.max(sx).min(glam::Vec4::splat(t_best))));
                let hit = enter.cmple(exit * (1.0 + 2.0 * f32::EPSILON)).bitmask() & 0b11;
                let l = &p.links;
                // Branches rather than a branch-free select: a predicted branch lets the processor fetch the
                // next pair before this test completes; a select made every step wait for it (8 % slower).
                if hit == 0b11 {
                    // Shadow rays need any hit, not the nearest: they take the left child first, which saves
                    // the hard-to-predict ordering branch.
                    if ANY || enter.x <= enter.y {
                        stack[sp].write((l[2], l[3], enter.y));
                        (first, count) = (l[0], l[1]);
                    } else {
                        stack[sp].write((l[0], l[1], enter.x));
                        (first, count) = (l[2], l[3]);
                    }
                    sp += 1;
                    continue;
                } else if hit == 0b01 {
                    (first, count) = (l[0], l[1]);
                    continue;
                } else if hit == 0b10 {
                    (first, count) = (l[2], l[3]);
                    continue;
                }
            }
            // Pop the next node that can still hold a closer hit.
            loop {
                if sp == 0 {
                    c.nodes_visited += visited;
                    c.intersection_tests += tests;
                    return best;
                }
                sp -= 1;
                // SAFETY: entries below `sp` were written by the push above before `sp` was raised past them.
                let (f, n, t_enter) = unsafe { stack[sp].assume_init() };
                if t_enter <= t_best {
                    (first, count) = (f, n);
                    break;
                }
            }
        }
    }

    /// Shape statistics of the tree: nodes, leaves, depth, bytes, references and SAH cost.
    pub(crate) fn tree_stats(&self) -> AccelStats {
        let mut s = AccelStats { nodes: self.nodes.len() as u64, ..Default::default() };
        s.bytes = (self.nodes.bytes() + self.prim_ids.len() * 4) as u64;
        s.primitive_refs = self.prim_ids.len() as u64;
        let Some(root) = self.nodes.get(0) else {
            s.sah_cost = Some(0.0);
            return s;
        };
        let root_area = root.bounds().surface_area().max(f32::MIN_POSITIVE) as f64;
        let mut cost = 0.0f64;
        let mut stack = vec![(0usize, 0u32)];
        while let Some((i, d)) = stack.pop() {
            let Some(n) = self.nodes.get(i) else { continue };
            let rel = n.bounds().surface_area() as f64 / root_area;
            s.max_depth = s.max_depth.max(d);
            if n.is_leaf() {
                s.leaves += 1;
                cost += rel * self.intersection_cost as f64 * n.count() as f64;
            } else {
                cost += rel * self.traversal_cost as f64;
                stack.push((n.first() as usize, d + 1));
                stack.push((n.first() as usize + 1, d + 1));
            }
        }
        s.sah_cost = Some(cost);
        s.avg_prims_per_leaf = if s.leaves == 0 { 0.0 } else { s.primitive_refs as f64 / s.leaves as f64 };
        s
    }

    /// Checks links, bounds and the primitive permutation.
    pub(crate) fn check<P: PrimitiveSet + ?Sized>(&self, prims: &P) -> Result<(), String> {
        let n = prims.len();
        if self.prim_ids.len() != n {
            return Err(format!("{} primitive references for {n} primitives", self.prim_ids.len()));
        }
        let mut seen = vec![false; n];
        for &id in &self.prim_ids {
            let Some(s) = seen.get_mut(id as usize) else { return Err(format!("primitive index {id} out of range")) };
            if std::mem::replace(s, true) {
                return Err(format!("primitive {id} referenced twice"));
            }
        }
        if n == 0 {
            return if self.nodes.is_empty() { Ok(()) } else { Err("nodes without primitives".into()) };
        }
        let mut reached = 0usize;
        let mut stack = vec![(0usize, 0usize)];
        while let Some((i, d)) = stack.pop() {
            if d >= MAX_DEPTH {
                return Err(format!("node {i} deeper than the traversal stack ({MAX_DEPTH})"));
            }
            let node = self.nodes.get(i).ok_or_else(|| format!("link to missing node {i}"))?;
            let b = node.bounds();
            if node.is_leaf() {
                let (first, count) = (node.first() as usize, node.count() as usize);
                let ids =
                    self.prim_ids.get(first..first + count).ok_or_else(|| format!("leaf {i} range out of bounds"))?;
                for &id in ids {
                    if !b.contains_box(&prims.bounds(id), 0.0) {
                        return Err(format!("leaf {i} does not cover primitive {id}"));
                    }
                }
                reached += count;
            } else {
                for c in [node.first() as usize, node.first() as usize + 1] {
                    let child = self.nodes.get(c).ok_or_else(|| format!("node {i} links to missing node {c}"))?;
                    if c <= i {
                        return Err(format!("node {i} links backwards to {c}"));
                    }
                    if !b.contains_box(&child.bounds(), 0.0) {
                        return Err(format!("child {c} not inside parent {i}"));
                    }
                    stack.push((c, d + 1));
                }
            }
        }
        if reached != n {
            return Err(format!("{reached} of {n} primitives reachable"));
        }
        Ok(())
    }
}

impl<P: PrimitiveSet + ?Sized> Accelerator<P> for Bvh {
    fn name(&self) -> &'static str {
        self.name
    }

    fn closest_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> Option<Hit> {
        self.traverse::<P, false>(prims, ray, t_min, t_max, c)
    }

    fn any_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> bool {
        self.traverse::<P, true>(prims, ray, t_min, t_max, c).is_some()
    }

    fn stats(&self) -> AccelStats {
        self.tree_stats()
    }

    fn validate(&self, prims: &P) -> Result<(), String> {
        self.check(prims)
    }

    fn leaf_order(&self) -> Option<Vec<u32>> {
        Some(self.prim_ids.clone())
    }

    fn remap_primitives(&mut self, new_id: &[u32]) {
        self.prim_ids.par_iter_mut().for_each(|id| *id = new_id[*id as usize]);
    }
}
