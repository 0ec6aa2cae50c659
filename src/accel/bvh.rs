//! `bvh`: a bounding volume hierarchy built top-down with the binned surface area heuristic.
//!
//! Build: Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies" (IEEE RT 2007): primitive
//! centroids are binned, the SAH (Goldsmith and Salmon 1987; MacDonald and Booth 1990) is evaluated at every
//! bin boundary, and a node becomes a leaf when no split is cheaper than intersecting its primitives. Subtrees
//! above a size threshold are built in parallel (rayon) and laid out once, so the result is the same whatever
//! the thread count. The builder produces a binary tree of 32-byte [`BvhNode`]s, the two children of a node
//! adjacent; leaves hold a range of one primitive-index array in leaf order, and the scene reorders its
//! primitives into that order (see [`Accelerator::leaf_order`]).
//!
//! Traversal: the binary tree is collapsed eight wide (`NodeArray`): each node's children, up to eight, are
//! stored together, transposed, still 32 bytes a child, and tested with two 4-wide SSE slab tests per step
//! (Dammertz et al. 2008; Ernst and Greiner 2008; Embree's BVH8). On sphereflake level 5 (640×480, 2 spp,
//! medians of 9 alternating runs) four wide rendered in 0.379 s against 0.441 s for the binary tree, 11
//! instead of 22 levels deep; eight wide then took 0.350 s against 0.377 s on two threads (0.656 s against
//! 0.726 s on one), 7 levels deep; sixteen wide was no faster than eight. Hit children are visited nearest
//! first from a fixed stack, in one loop shared by closest-hit and early-exit any-hit queries. The box test is the robust
//! slab test of `slab.rs` (exits and the best distance widened by `robust::T_SLACK`, NaN slab parameters ignored),
//! with a second instantiation for queries with a negative `t_min`; ties go to the lowest primitive index
//! ([`Nearest`]), so the answer is brute force's exactly. The LBVH (`lbvh.rs`) produces the same [`Bvh`] and so
//! shares this traversal: the two differ only in how they are built.

use super::slab::WideRay;
use super::{
    AccelError, AccelParams, AccelStats, Accelerator, Build, Hit, Nearest, ParamSpec, PrimitiveSet, TraversalCounters,
};
use crate::geometry::{Aabb, Ray, Vec3};
use rayon::prelude::*;

/// Deepest tree the traversal stack can hold; builders stop splitting below this depth.
pub(crate) const MAX_DEPTH: usize = 64;

/// A node of the binary tree the builders produce: bounds, and either the index of the first of two adjacent
/// children (`count == 0`) or a range of `count` primitive indices starting at `first` (a leaf). 32 bytes:
/// the box corner in x, y, z and an index in the fourth lane of each half (as tinybvh's layout).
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

    /// This node as a child of the wide tree, linking to `first` (a leaf keeps its own range).
    fn as_child(&self, first: u32) -> Child {
        Child { bounds: self.bounds(), first: if self.is_leaf() { self.first() } else { first }, count: self.count() }
    }
}

/// Width of the traversal tree: the binary tree the builders produce is collapsed so that every node has up to
/// this many children, tested together in `GROUPS` 4-wide operations per step.
pub(crate) const WIDTH: usize = 8;

/// Lanes of one SSE operation.
const LANES: usize = 4;
/// A wide node's children are tested in this many groups of `LANES`.
const GROUPS: usize = WIDTH / LANES;

// Whole groups, and one bit per child in the traversal's `u32` hit mask.
const _: () = assert!(WIDTH % LANES == 0 && WIDTH <= 32);

/// The children of one node of the wide tree, transposed so that each coordinate of four boxes is one vector:
/// `planes[g]` holds min x, min y, min z, max x, max y, max z of children `4g..4g + 4`, one lane per child.
/// Children fill the slots from the first. `first[k]` is, for an
/// interior child (`count[k] == 0`), the index of the `WideNode` holding its children, and for a leaf its first
/// primitive. An unused slot has an inverted box (min +∞, max −∞), which no ray enters. Each child takes 32
/// bytes (its box and link), as a node of the binary tree does, stored with its siblings as in Embree's BVH4
/// and BVH8 (Dammertz et al. 2008, "Shallow Bounding Volume Hierarchies for Fast SIMD Ray Tracing of
/// Incoherent Rays"; Ernst and Greiner 2008, "Multi Bounding Volume Hierarchies"): 256 bytes, four cache
/// lines.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct WideNode {
    planes: [[glam::Vec4; 6]; GROUPS],
    first: [u32; WIDTH],
    count: [u32; WIDTH],
}

const _: () = assert!(size_of::<WideNode>() == WIDTH * size_of::<BvhNode>());

impl WideNode {
    pub(crate) const EMPTY: WideNode = WideNode {
        planes: [[
            glam::Vec4::INFINITY,
            glam::Vec4::INFINITY,
            glam::Vec4::INFINITY,
            glam::Vec4::NEG_INFINITY,
            glam::Vec4::NEG_INFINITY,
            glam::Vec4::NEG_INFINITY,
        ]; GROUPS],
        first: [0; WIDTH],
        count: [0; WIDTH],
    };

    /// Stores `child` in slot `k`.
    pub(crate) fn set(&mut self, k: usize, child: &Child) {
        let (g, lane) = (k / LANES, k % LANES);
        for axis in 0..3 {
            self.planes[g][axis][lane] = child.bounds.min[axis];
            self.planes[g][axis + 3][lane] = child.bounds.max[axis];
        }
        (self.first[k], self.count[k]) = (child.first, child.count);
    }

    /// The node with its links to wide nodes moved by `base` (for appending it to a larger array).
    fn offset_links(mut self, base: u32) -> Self {
        for k in 0..WIDTH {
            if self.count[k] == 0 {
                self.first[k] += base;
            }
        }
        self
    }

    /// The used slots, as children.
    fn children(&self) -> impl Iterator<Item = Child> + '_ {
        let plane = |k: usize, i: usize| self.planes[k / LANES][i][k % LANES];
        (0..WIDTH).filter(move |&k| plane(k, 0) <= plane(k, 3)).map(move |k| Child {
            bounds: Aabb {
                min: Vec3::new(plane(k, 0), plane(k, 1), plane(k, 2)),
                max: Vec3::new(plane(k, 3), plane(k, 4), plane(k, 5)),
            },
            first: self.first[k],
            count: self.count[k],
        })
    }
}

/// A node of the wide tree as its parent sees it: bounds, and a wide-node index (`count == 0`) or a leaf's
/// primitive range.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Child {
    pub(crate) bounds: Aabb,
    pub(crate) first: u32,
    pub(crate) count: u32,
}

/// The traversal tree: the root, and the wide nodes in one contiguous, cache-line-aligned array in depth-first
/// order.
#[derive(Clone, Debug, Default)]
pub(crate) struct NodeArray {
    root: Option<Child>,
    wide: Vec<WideNode>,
}

impl NodeArray {
    /// Lays the binary `tree` out (each interior node's two children adjacent) and collapses it to the wide
    /// tree: each wide node takes a binary node's children and keeps replacing the interior child of largest
    /// surface area by its two children until it has `WIDTH`, the greedy rule of Embree's wide builders.
    pub(crate) fn from_subtree(tree: Subtree) -> Self {
        let mut binary = vec![BvhNode::default(); tree.len()];
        binary[0] = place(tree, &mut binary[1..], 1);
        let root = &binary[0];
        let wide = if root.is_leaf() { Vec::new() } else { collapse_parallel(&binary, 0, 0) };
        NodeArray { root: Some(root.as_child(0)), wide }
    }

    /// The tree with root `root` over `wide` (links relative to its start).
    pub(crate) fn from_wide(root: Child, wide: Vec<WideNode>) -> Self {
        NodeArray { root: Some(root), wide }
    }

    /// The root, absent for the tree of no primitives.
    pub(crate) fn root(&self) -> Option<Child> {
        self.root
    }

    /// The children of wide node `i`.
    pub(crate) fn children(&self, i: u32) -> Option<impl Iterator<Item = Child> + '_> {
        self.wide.get(i as usize).map(WideNode::children)
    }

    /// Number of wide nodes.
    pub(crate) fn wide_count(&self) -> usize {
        self.wide.len()
    }

    /// Bytes of node storage.
    fn bytes(&self) -> usize {
        size_of::<Self>() + self.wide.len() * size_of::<WideNode>()
    }
}

/// The binary nodes that become the children of the wide node for binary interior node `i`: its two children,
/// the interior one of largest surface area replaced by its own two until there are `WIDTH` (or only leaves), in
/// ascending order of area, so that any-hit queries, which visit the last hit child first, try the largest.
fn wide_children(binary: &[BvhNode], i: usize) -> ([usize; WIDTH], usize) {
    let area = |b: usize| binary[b].bounds().surface_area();
    let first = binary[i].first() as usize;
    let (mut kids, mut n) = ([0; WIDTH], 2);
    let mut areas = [0.0; WIDTH];
    (kids[0], kids[1]) = (first, first + 1);
    (areas[0], areas[1]) = (area(first), area(first + 1));
    while n < WIDTH {
        let open =
            (0..n).filter(|&k| !binary[kids[k]].is_leaf()).reduce(|a, b| if areas[b] > areas[a] { b } else { a });
        let Some(open) = open else { break };
        let c = binary[kids[open]].first() as usize;
        (kids[open], kids[n]) = (c, c + 1);
        (areas[open], areas[n]) = (area(c), area(c + 1));
        n += 1;
    }
    // Insertion sort by area.
    for k in 1..n {
        let mut j = k;
        while j > 0 && areas[j - 1] > areas[j] {
            areas.swap(j - 1, j);
            kids.swap(j - 1, j);
            j -= 1;
        }
    }
    (kids, n)
}

/// Appends the wide node for binary interior node `i` and, depth first, those below it; returns its index.
fn collapse(wide: &mut Vec<WideNode>, binary: &[BvhNode], i: usize) -> u32 {
    let (kids, n) = wide_children(binary, i);
    let slot = wide.len();
    wide.push(WideNode::EMPTY);
    for (k, &b) in kids[..n].iter().enumerate() {
        let node = &binary[b];
        let first = if node.is_leaf() { 0 } else { collapse(wide, binary, b) };
        wide[slot].set(k, &node.as_child(first));
    }
    slot as u32
}

/// Levels of the wide tree whose subtrees are collapsed as parallel tasks (up to 4 + 16 tasks).
const PARALLEL_COLLAPSE_LEVELS: usize = 2;

/// The wide nodes of the subtree under binary interior node `i`, its root first and links relative to it; the
/// first levels collapse their children's subtrees in parallel and append them in order, so the layout is the
/// serial one whatever the thread count.
fn collapse_parallel(binary: &[BvhNode], i: usize, level: usize) -> Vec<WideNode> {
    let mut out = Vec::new();
    if level >= PARALLEL_COLLAPSE_LEVELS {
        collapse(&mut out, binary, i);
        return out;
    }
    let (kids, n) = wide_children(binary, i);
    let below: Vec<(Child, Option<Vec<WideNode>>)> = kids[..n]
        .par_iter()
        .map(|&b| {
            let node = &binary[b];
            (node.as_child(0), (!node.is_leaf()).then(|| collapse_parallel(binary, b, level + 1)))
        })
        .collect();
    join_wide(below).1
}

/// Adds `child` (a leaf, or a wide subtree given as its nodes with links relative to their start) as one more
/// child of the root of the wide tree `root`/`wide`, if that root is a wide node with a free slot; gives the
/// child back if it is not. Joining two trees this way, instead of under a new root of two children
/// (`join_wide`), spares every ray a level.
pub(crate) fn add_root_child(
    root: &mut Child,
    wide: &mut Vec<WideNode>,
    (mut child, sub): (Child, Option<Vec<WideNode>>),
) -> Result<(), (Child, Option<Vec<WideNode>>)> {
    let used = if root.count == 0 && !wide.is_empty() { wide[0].children().count() } else { WIDTH };
    if used == WIDTH {
        return Err((child, sub));
    }
    if let Some(sub) = sub {
        let base = wide.len() as u32;
        child.first += base;
        wide.extend(sub.into_iter().map(|w| w.offset_links(base)));
    }
    wide[0].set(used, &child);
    root.bounds = root.bounds.union(&child.bounds);
    Ok(())
}

/// The wide tree whose root has `children`, each a leaf (`None`) or a wide subtree given as its nodes with links
/// relative to their start (the child's `first` being its root's index there, usually 0): the subtrees are
/// appended after the root, in order, their links moved. Returns the root as a child, and the nodes.
pub(crate) fn join_wide(children: Vec<(Child, Option<Vec<WideNode>>)>) -> (Child, Vec<WideNode>) {
    let mut out = Vec::with_capacity(1 + children.iter().filter_map(|c| c.1.as_ref()).map(Vec::len).sum::<usize>());
    out.push(WideNode::EMPTY);
    let mut bounds = Aabb::EMPTY;
    for (k, (mut child, sub)) in children.into_iter().enumerate() {
        if let Some(sub) = sub {
            let base = out.len() as u32;
            child.first += base;
            out.extend(sub.into_iter().map(|w| w.offset_links(base)));
        }
        bounds = bounds.union(&child.bounds);
        out[0].set(k, &child);
    }
    (Child { bounds, first: 0, count: 0 }, out)
}

/// A subtree as a builder returns it, before layout: nodes built serially (root first, child links relative
/// to that root), or two subtrees built in parallel under a root node. [`NodeArray::from_subtree`] lays the
/// whole tree out once; joining the arrays at every parallel level instead copied the lower levels again at
/// each.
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

/// Writes the nodes of `tree` other than its root into `rest`, whose first slot is node index `base`, and
/// returns the root (for the caller to store beside its sibling). The two subtrees of a join go to disjoint
/// ranges and are placed in parallel.
fn place(tree: Subtree, rest: &mut [BvhNode], base: usize) -> BvhNode {
    match tree {
        Subtree::Nodes(v) => {
            // Local index k > 0 goes to base + k − 1.
            let fix = |n: BvhNode| if n.is_leaf() { n } else { n.with_first(n.first() + base as u32 - 1) };
            for (slot, &n) in rest.iter_mut().zip(&v[1..]) {
                *slot = fix(n);
            }
            fix(v[0])
        }
        Subtree::Join { root, children, .. } => {
            let (left, right) = *children;
            let (roots, tail) = rest.split_at_mut(2);
            let (left_rest, right_rest) = tail.split_at_mut(left.len() - 1);
            let right_base = base + 2 + left_rest.len();
            let (l, r) = rayon::join(|| place(left, left_rest, base + 2), || place(right, right_rest, right_base));
            (roots[0], roots[1]) = (l, r);
            root.with_first(base as u32)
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

/// SAH cost of visiting an interior node of the binary tree relative to one primitive test: a step tests
/// child boxes and touches the stack, about twice the work of a sphere test. Measured on sphereflake level 5
/// (320×240, 2 spp, one thread, instruction counts by callgrind) with the binary traversal: 1 gives
/// 1-primitive leaves and 30.1 nodes + 1.4 tests per ray, 2 gives 2.5-primitive leaves and 26.5 + 2.4 per
/// ray, 8 % fewer instructions per ray. With the 4-wide traversal, 1, 2, 3 and 4 rendered within 2 % of each
/// other (640×480, 2 threads), and with the 8-wide one 1, 2, 3 and 4 within 0.5 % in two of three sweeps (one
/// thread; in the third, 4 was 4 % slower); 2 stays.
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

impl Bvh {
    /// The one traversal loop. `ANY` selects the early-exit occlusion query, `SIGNED` the box test for queries
    /// with a negative `t_min` (see `slab.rs`). The children of a wide node are tested together; the hit ones
    /// are visited nearest first (the others pushed, farthest deepest, with their entry distances, and skipped
    /// on pop if a closer hit was found). Shadow rays need any hit, not the nearest, and skip the sorting.
    #[inline(always)]
    fn traverse<P: PrimitiveSet + ?Sized, const ANY: bool, const SIGNED: bool>(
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
        let mut best = Nearest::new(t_max);
        // The interval's end as the boxes see it, and as popped entries are compared with: both widened, so that a
        // box holding a hit at exactly the best distance (a tie the rule may still prefer) is not culled.
        let mut t_hi = WideRay::limit::<SIGNED>(t_max);
        let mut t_pop = WideRay::pop_limit::<SIGNED>(t_max);
        // Left uninitialised: zeroing the stack per query cost about 4 % of the render (perf, sphereflake level 5).
        // Each level leaves at most WIDTH − 1 entries, and pushes WIDTH before popping one.
        let mut stack = [const { std::mem::MaybeUninit::<(u32, u32, f32)>::uninit() }; WIDTH * MAX_DEPTH];
        let mut sp = 0usize;
        // The node being visited: (wide node, 0) if interior, (first primitive, count) if a leaf.
        let (mut first, mut count) = (root.first, root.count);
        let slab = WideRay::new::<SIGNED>(ray);
        let t_lo = glam::Vec4::splat(t_min);
        let (mut visited, mut tests) = (u64::from(root.count > 0), 0u64);
        loop {
            if count > 0 {
                let start = first as usize;
                for &id in &self.prim_ids[start..start + count as usize] {
                    tests += 1;
                    if let Some(h) = prims.intersect(id, ray, t_min, best.limit()) {
                        if ANY {
                            c.nodes_visited += visited;
                            c.intersection_tests += tests;
                            return Some(Hit { t: h.0, prim: id, u: h.1, v: h.2 });
                        }
                        if best.offer(id, h) {
                            t_hi = WideRay::limit::<SIGNED>(best.t);
                            t_pop = WideRay::pop_limit::<SIGNED>(best.t);
                        }
                    }
                }
            } else {
                let n = &wide[first as usize];
                visited += WIDTH as u64;
                let mut mask = 0u32;
                let mut d = [0f32; WIDTH];
                for (g, p) in n.planes.iter().enumerate() {
                    let (enter, hit) = slab.test4::<SIGNED>(p, t_lo, t_hi);
                    mask |= hit << (g * LANES);
                    d[g * LANES..][..LANES].copy_from_slice(&enter.to_array());
                }
                if mask != 0 {
                    let k = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if mask == 0 {
                        (first, count) = (n.first[k], n.count[k]);
                        continue;
                    }
                    // Two or more children hit: push them all, nearest last, then pop it. A valid traversal never
                    // fills the stack (its depth bounds it); a ray with a NaN or infinite direction, outside the
                    // supported range, would (its NaN slab parameters are ignored, so even unused slots, linked to
                    // node 0, pass) and stops here instead. The check also spares the writes their bounds checks.
                    if sp + WIDTH > stack.len() {
                        c.nodes_visited += visited;
                        c.intersection_tests += tests;
                        return best.hit();
                    }
                    let base = sp;
                    stack[sp].write((n.first[k], n.count[k], d[k]));
                    sp += 1;
                    while mask != 0 {
                        let k = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        let entry = (n.first[k], n.count[k], d[k]);
                        // Insertion by distance, descending, among this node's entries (at most `WIDTH`).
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

    /// Shape statistics of the tree: nodes, leaves, depth, bytes, references and SAH cost.
    pub(crate) fn tree_stats(&self) -> AccelStats {
        let mut s = AccelStats {
            bytes: (self.nodes.bytes() + self.prim_ids.len() * 4) as u64,
            primitive_refs: self.prim_ids.len() as u64,
            ..Default::default()
        };
        let Some(root) = self.nodes.root() else {
            s.sah_cost = Some(0.0);
            return s;
        };
        let root_area = root.bounds.surface_area().max(f32::MIN_POSITIVE) as f64;
        let mut cost = 0.0f64;
        let mut stack = vec![(root, 0u32)];
        while let Some((n, d)) = stack.pop() {
            s.nodes += 1;
            let rel = n.bounds.surface_area() as f64 / root_area;
            s.max_depth = s.max_depth.max(d);
            if n.count > 0 {
                s.leaves += 1;
                cost += rel * self.intersection_cost as f64 * n.count as f64;
            } else if let Some(children) = self.nodes.children(n.first) {
                cost += rel * self.traversal_cost as f64;
                stack.extend(children.map(|c| (c, d + 1)));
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
        let Some(root) = self.nodes.root() else {
            return if n == 0 { Ok(()) } else { Err(format!("no nodes for {n} primitives")) };
        };
        let mut reached = 0usize;
        let mut visited_wide = 0usize;
        let mut stack = vec![(root, 0usize, None::<u32>)];
        while let Some((node, d, parent)) = stack.pop() {
            if d >= MAX_DEPTH {
                return Err(format!("node deeper than the traversal stack ({MAX_DEPTH})"));
            }
            if node.count > 0 {
                let (first, count) = (node.first as usize, node.count as usize);
                let ids = self
                    .prim_ids
                    .get(first..first + count)
                    .ok_or_else(|| format!("leaf range {first}+{count} out of bounds"))?;
                for &id in ids {
                    if !node.bounds.contains_box(&prims.bounds(id), 0.0) {
                        return Err(format!("leaf at {first} does not cover primitive {id}"));
                    }
                }
                reached += count;
                continue;
            }
            let i = node.first;
            if parent.is_some_and(|p| i <= p) {
                return Err(format!("wide node {} links backwards to {i}", parent.unwrap_or(0)));
            }
            let children = self.nodes.children(i).ok_or_else(|| format!("link to missing wide node {i}"))?;
            visited_wide += 1;
            let mut any = false;
            for child in children {
                any = true;
                if !node.bounds.contains_box(&child.bounds, 0.0) {
                    return Err(format!("a child of wide node {i} is not inside its parent"));
                }
                stack.push((child, d + 1, Some(i)));
            }
            if !any {
                return Err(format!("wide node {i} has no children"));
            }
        }
        if visited_wide != self.nodes.wide_count() {
            return Err(format!("{visited_wide} of {} wide nodes reachable", self.nodes.wide_count()));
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
        if t_min >= 0.0 {
            self.traverse::<P, false, false>(prims, ray, t_min, t_max, c)
        } else {
            self.traverse::<P, false, true>(prims, ray, t_min, t_max, c)
        }
    }

    fn any_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> bool {
        if t_min >= 0.0 {
            self.traverse::<P, true, false>(prims, ray, t_min, t_max, c).is_some()
        } else {
            self.traverse::<P, true, true>(prims, ray, t_min, t_max, c).is_some()
        }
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
