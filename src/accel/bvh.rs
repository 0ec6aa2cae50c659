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
/// `count` primitive indices starting at `first` (a leaf). 32 bytes, two to a cache line.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct BvhNode {
    min: [f32; 3],
    pub(crate) first: u32,
    max: [f32; 3],
    count: u32,
}

impl BvhNode {
    #[inline(always)]
    fn bounds(&self) -> Aabb {
        Aabb { min: Vec3::from_array(self.min), max: Vec3::from_array(self.max) }
    }

    fn set_bounds(&mut self, b: &Aabb) {
        self.min = b.min.to_array();
        self.max = b.max.to_array();
    }

    /// A leaf over `count` primitive indices starting at `first`.
    pub(crate) fn leaf_node(b: &Aabb, first: u32, count: u32) -> Self {
        let mut n = BvhNode { first, count, ..Default::default() };
        n.set_bounds(b);
        n
    }

    /// An interior node whose children are nodes `first` and `first + 1`.
    pub(crate) fn interior(b: &Aabb, first: u32) -> Self {
        let mut n = BvhNode { first, count: 0, ..Default::default() };
        n.set_bounds(b);
        n
    }

    #[inline(always)]
    fn is_leaf(&self) -> bool {
        self.count > 0
    }
}

/// A built BVH: nodes (root first) and primitive indices in leaf order.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    pub(crate) nodes: Vec<BvhNode>,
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

/// Parameters: (key, default, help).
const PARAMS: &[ParamSpec] = &[
    ParamSpec { key: "bins", default: "16", help: "SAH bins per axis (2 to 256)" },
    ParamSpec { key: "max_leaf", default: "8", help: "largest leaf the SAH may choose (1 to 64)" },
    ParamSpec {
        key: "traversal_cost",
        default: "1",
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
            bins: params.get("bins", 16usize, 2, 256)?,
            max_leaf: params.get("max_leaf", 8usize, 1, 64)?,
            traversal_cost: params.get("traversal_cost", 1.0f32, 0.0, 1e6)?,
            intersection_cost: params.get("intersection_cost", 1.0f32, 1e-6, 1e6)?,
        };
        let bp = BuildPrims::new(prims);
        let mut ids: Vec<u32> = (0..prims.len() as u32).collect();
        let nodes = if ids.is_empty() { Vec::new() } else { build_sah(&bp, &mut ids, 0, &cfg, 0) };
        Ok(Bvh {
            nodes,
            prim_ids: ids,
            traversal_cost: cfg.traversal_cost,
            intersection_cost: cfg.intersection_cost,
            name: Self::NAME,
        })
    }
}

/// Builds the subtree over `ids` (which it reorders into leaf order; `offset` is their position in the whole
/// index array). Returns the subtree's nodes, its root first, child indices relative to that root.
fn build_sah(bp: &BuildPrims, ids: &mut [u32], offset: usize, cfg: &SahConfig, depth: usize) -> Vec<BvhNode> {
    if ids.len() > PARALLEL_THRESHOLD && depth + 1 < MAX_DEPTH {
        let bounds = range_bounds(bp, ids);
        if let Some(mid) = split_sah(bp, ids, cfg, &bounds) {
            let (left_ids, right_ids) = ids.split_at_mut(mid);
            let (left, right) = rayon::join(
                || build_sah(bp, left_ids, offset, cfg, depth + 1),
                || build_sah(bp, right_ids, offset + mid, cfg, depth + 1),
            );
            return join_subtrees(BvhNode::interior(&bounds, 1), left, right);
        }
    }
    build_serial(bp, ids, offset, cfg, depth)
}

/// Lays out `[root, left root, right root, rest of left, rest of right]`, renumbering child links, so the two
/// children of every node stay adjacent.
pub(crate) fn join_subtrees(root: BvhNode, left: Vec<BvhNode>, right: Vec<BvhNode>) -> Vec<BvhNode> {
    let (nl, nr) = (left.len() as u32, right.len() as u32);
    // Position of node k of the left subtree in the joined array, and of node k of the right one.
    let map_l = |k: u32| if k == 0 { 1 } else { k + 2 };
    let map_r = |k: u32| if k == 0 { 2 } else { nl + 1 + k };
    let fix = |mut n: BvhNode, map: &dyn Fn(u32) -> u32| {
        if !n.is_leaf() {
            n.first = map(n.first);
        }
        n
    };
    let mut out = Vec::with_capacity((1 + nl + nr) as usize);
    out.push(root);
    out.push(fix(left[0], &map_l));
    out.push(fix(right[0], &map_r));
    out.extend(left[1..].iter().map(|&n| fix(n, &map_l)));
    out.extend(right[1..].iter().map(|&n| fix(n, &map_r)));
    out
}

fn range_bounds(bp: &BuildPrims, ids: &[u32]) -> Aabb {
    ids.iter().fold(Aabb::EMPTY, |b, &i| b.union(&bp.bounds[i as usize]))
}

/// The serial builder: an explicit work stack, each interior node reserving two adjacent child slots.
fn build_serial(bp: &BuildPrims, ids: &mut [u32], offset: usize, cfg: &SahConfig, depth: usize) -> Vec<BvhNode> {
    let mut nodes = Vec::with_capacity(2 * ids.len().div_ceil(cfg.max_leaf.max(2)) + 1);
    nodes.push(BvhNode::default());
    let mut work = vec![(0usize, 0usize, ids.len(), depth)];
    while let Some((node, start, end, d)) = work.pop() {
        let range = &mut ids[start..end];
        let bounds = range_bounds(bp, range);
        let split = if d + 1 < MAX_DEPTH { split_sah(bp, range, cfg, &bounds) } else { None };
        match split {
            None => nodes[node] = BvhNode::leaf_node(&bounds, (offset + start) as u32, range.len() as u32),
            Some(mid) => {
                let child = nodes.len();
                nodes.push(BvhNode::default());
                nodes.push(BvhNode::default());
                nodes[node] = BvhNode::interior(&bounds, child as u32);
                work.push((child + 1, start + mid, end, d + 1));
                work.push((child, start, start + mid, d + 1));
            }
        }
    }
    nodes
}

#[derive(Clone, Copy)]
struct Bin {
    bounds: Aabb,
    count: u32,
}

/// Chooses and performs the binned-SAH split of `ids`, returning the size of the left part, or `None` when a
/// leaf is cheaper (and allowed). Ranges too large for a leaf whose centroids coincide are split at the middle.
fn split_sah(bp: &BuildPrims, ids: &mut [u32], cfg: &SahConfig, bounds: &Aabb) -> Option<usize> {
    let n = ids.len();
    if n <= 1 {
        return None;
    }
    let cb = ids.iter().fold(Aabb::EMPTY, |b, &i| b.grow(bp.centroids[i as usize]));
    let extent = cb.extent();
    let leaf_cost = cfg.intersection_cost * n as f32;
    let area = bounds.surface_area().max(f32::MIN_POSITIVE);
    let mut best: Option<(f32, usize, usize)> = None; // (cost, axis, bins on the left)
    let nb = cfg.bins.min(n.max(2) * 2);
    let mut bins = [Bin { bounds: Aabb::EMPTY, count: 0 }; 256];
    let mut right_area = [0f32; 256];
    let mut right_count = [0u32; 256];
    for axis in 0..3 {
        if extent[axis] <= 0.0 || !extent[axis].is_finite() {
            continue;
        }
        let scale = nb as f32 / extent[axis];
        let lo = cb.min[axis];
        let bins = &mut bins[..nb];
        bins.fill(Bin { bounds: Aabb::EMPTY, count: 0 });
        for &i in ids.iter() {
            let b = bin_index(bp.centroids[i as usize][axis], lo, scale, nb);
            bins[b].count += 1;
            bins[b].bounds = bins[b].bounds.union(&bp.bounds[i as usize]);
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
                best = Some((cost, axis, k));
            }
        }
    }
    match best {
        Some((cost, axis, k)) if cost < leaf_cost || n > cfg.max_leaf => {
            let scale = nb as f32 / extent[axis];
            let lo = cb.min[axis];
            let mid = partition(ids, |i| bin_index(bp.centroids[i as usize][axis], lo, scale, nb) < k);
            (mid > 0 && mid < n).then_some(mid).or(Some(n / 2))
        }
        None if n > cfg.max_leaf => Some(n / 2), // all centroids coincide: any split is as good
        _ => None,
    }
}

#[inline(always)]
fn bin_index(c: f32, lo: f32, scale: f32, nb: usize) -> usize {
    (((c - lo) * scale) as usize).min(nb - 1)
}

/// In-place partition; returns the number of elements for which `pred` holds (now at the front).
fn partition(ids: &mut [u32], pred: impl Fn(u32) -> bool) -> usize {
    let mut i = 0;
    for j in 0..ids.len() {
        if pred(ids[j]) {
            ids.swap(i, j);
            i += 1;
        }
    }
    i
}

impl Bvh {
    /// The one traversal loop. `ANY` selects the early-exit occlusion query. Children are visited nearer
    /// first; the farther one is pushed with its entry distance and skipped on pop if a closer hit was found.
    #[inline(always)]
    fn traverse<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        let root = self.nodes.first()?;
        root.bounds().intersect_ray(ray, t_min, t_max)?;
        let mut best: Option<Hit> = None;
        let mut t_best = t_max;
        let mut stack = [(0u32, 0f32); MAX_DEPTH];
        let mut sp = 0usize;
        let mut node = root;
        let (mut visited, mut tests) = (1u64, 0u64);
        loop {
            if node.is_leaf() {
                let first = node.first as usize;
                for &id in &self.prim_ids[first..first + node.count as usize] {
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
                let l = &self.nodes[node.first as usize];
                let r = &self.nodes[node.first as usize + 1];
                visited += 2;
                let hl = l.bounds().intersect_ray(ray, t_min, t_best);
                let hr = r.bounds().intersect_ray(ray, t_min, t_best);
                match (hl, hr) {
                    (Some((tl, _)), Some((tr, _))) => {
                        let (near, far, t_far) = if tl <= tr { (l, node.first + 1, tr) } else { (r, node.first, tl) };
                        stack[sp] = (far, t_far);
                        sp += 1;
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = r;
                        continue;
                    }
                    (None, None) => {}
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
                let (idx, t_enter) = stack[sp];
                if t_enter <= t_best {
                    node = &self.nodes[idx as usize];
                    break;
                }
            }
        }
    }

    /// Shape statistics of the tree: nodes, leaves, depth, bytes, references and SAH cost.
    pub(crate) fn tree_stats(&self) -> AccelStats {
        let mut s = AccelStats { nodes: self.nodes.len() as u64, ..Default::default() };
        s.bytes = (self.nodes.len() * size_of::<BvhNode>() + self.prim_ids.len() * 4) as u64;
        s.primitive_refs = self.prim_ids.len() as u64;
        let Some(root) = self.nodes.first() else {
            s.sah_cost = Some(0.0);
            return s;
        };
        let root_area = root.bounds().surface_area().max(f32::MIN_POSITIVE) as f64;
        let mut cost = 0.0f64;
        let mut stack = vec![(0usize, 0u32)];
        while let Some((i, d)) = stack.pop() {
            let n = &self.nodes[i];
            let rel = n.bounds().surface_area() as f64 / root_area;
            s.max_depth = s.max_depth.max(d);
            if n.is_leaf() {
                s.leaves += 1;
                cost += rel * self.intersection_cost as f64 * n.count as f64;
            } else {
                cost += rel * self.traversal_cost as f64;
                stack.push((n.first as usize, d + 1));
                stack.push((n.first as usize + 1, d + 1));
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
                let (first, count) = (node.first as usize, node.count as usize);
                let ids =
                    self.prim_ids.get(first..first + count).ok_or_else(|| format!("leaf {i} range out of bounds"))?;
                for &id in ids {
                    if !b.contains_box(&prims.bounds(id), 0.0) {
                        return Err(format!("leaf {i} does not cover primitive {id}"));
                    }
                }
                reached += count;
            } else {
                for c in [node.first as usize, node.first as usize + 1] {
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
        for id in &mut self.prim_ids {
            *id = new_id[*id as usize];
        }
    }
}
