//! `bvh`: a bounding volume hierarchy built top-down with the binned surface area heuristic.
//!
//! Build: Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies" (IEEE RT 2007): primitive
//! centroids are binned, the SAH (Goldsmith and Salmon 1987; MacDonald and Booth 1990) is evaluated at every
//! bin boundary, and a node becomes a leaf when no split is cheaper than intersecting its primitives. Subtrees
//! above a size threshold are built in parallel (rayon), each into its own part of one node array, so the
//! result is the same whatever the thread count. The builder produces a binary tree of 32-byte `BvhNode`s, the
//! two children of a node adjacent; leaves hold a range of one primitive-index array in leaf order, and the
//! scene reorders its primitives into that order (see [`Accelerator::leaf_order`]).
//!
//! Traversal: the binary tree is collapsed eight wide (`NodeArray`): each node's children, up to eight, are
//! stored together, transposed, still 32 bytes a child, and tested with two 4-wide SSE slab tests per step, or one
//! 8-wide AVX test on the AVX2 and AVX-512 paths chosen at run time (`accel::simd`; Dammertz et al. 2008; Ernst and
//! Greiner 2008; Embree's BVH8). Eight wide halves the depth of the binary
//! tree and was the fastest width (BENCHMARKS.md, "Sphereflake level 5"). Hit children are visited nearest
//! first from a fixed stack, in one loop shared by closest-hit and early-exit any-hit queries. A primitive
//! set that tests several primitives at once (triangles in packs of eight, `geometry::packs`) gets the hit
//! leaves of a node in one call instead ([`PrimitiveSet::batches_leaves`]); for it the leaves of every wide node
//! are laid out side by side in slot order (`group_leaves`) and the SAH's leaf cost is the set's own
//! ([`PrimitiveSet::relative_test_cost`]). The box test is the robust
//! slab test of `slab.rs` (exits and the best distance widened by `robust::T_SLACK`, NaN slab parameters ignored),
//! with a second instantiation for queries with a negative `t_min`; ties go to the lowest primitive index
//! ([`Nearest`](crate::accel::Nearest)), so the answer is brute force's exactly. The LBVH (`lbvh.rs`) produces
//! the same [`Bvh`] and so shares this traversal: the two differ only in how they are built.

mod build;
mod check;
mod collapse;
mod layout;
mod packet;
mod traverse;

pub(crate) use build::SahConfig;
pub(crate) use layout::*;
pub(crate) use packet::{DEFAULT_PACKET_COS, DEFAULT_PACKET_SPREAD};

use super::{
    AccelError, AccelParams, AccelStats, Accelerator, Build, Hit, ParamSpec, PrimitiveSet, RayQuery, TraversalCounters,
};
use crate::geometry::Ray;
use rayon::prelude::*;

/// A built BVH: nodes (root first) and primitive indices in leaf order.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    pub(crate) nodes: NodeArray,
    pub(crate) prim_ids: Vec<u32>,
    /// Whether `prim_ids[i] == i` for every `i` (as after the primitives are laid out in leaf order, see
    /// [`Accelerator::remap_primitives`]): leaves then test their range directly, without the indirection.
    pub(crate) identity_ids: bool,
    /// Cost constants the SAH figure of [`Bvh::stats`] is computed with.
    pub(crate) traversal_cost: f32,
    pub(crate) intersection_cost: f32,
    /// Which groups of rays of several origins are traced as packets (see [`Bvh::limit_packets`]).
    pub(crate) packets: crate::accel::packet_slab::Coherence,
    pub(crate) name: &'static str,
}

/// SAH cost of visiting an interior node of the binary tree relative to one primitive test. The binary tree
/// is collapsed eight wide, so a binary node the SAH pays for is mostly not a traversal step of its own: 1
/// rather than the step's nominal cost. Scenes of a few large triangles (a Cornell box) are where this
/// matters: a higher cost stops splitting early and leaves several large triangles in each leaf, tested by
/// most rays (the sweep over costs is in BENCHMARKS.md, "Path tracer against Mitsuba 3").
pub(crate) const DEFAULT_TRAVERSAL_COST: f32 = 1.0;

/// Parameters: (key, default, help).
const PARAMS: &[ParamSpec] = &[
    ParamSpec { key: "bins", default: "16", help: "SAH bins per axis (2 to 64)" },
    ParamSpec { key: "max_leaf", default: "8", help: "largest leaf the SAH may choose (1 to 64)" },
    ParamSpec {
        key: "traversal_cost",
        default: "1",
        help: "SAH cost of visiting a node, relative to a primitive test",
    },
    ParamSpec {
        key: "intersection_cost",
        default: "auto",
        help: "SAH cost of one primitive test (auto: the primitives' own, 1, or 0.3 for triangles tested in packs)",
    },
    ParamSpec {
        key: "packet_cos",
        default: "0.995",
        help: "rays of several origins go as one packet only within this cosine of the first ray's direction (-1 to 1)",
    },
    ParamSpec {
        key: "packet_spread",
        default: "0.02",
        help: "rays of several origins go as one packet only with origins within this fraction of the tree's largest extent (0 to 1e30)",
    },
];

/// Subtrees with more primitives than this are built as two parallel tasks.
const PARALLEL_THRESHOLD: usize = 8 * 1024;

impl Build for Bvh {
    const NAME: &'static str = "bvh";
    const SUMMARY: &'static str = "bounding volume hierarchy, top-down binned SAH build (Wald 2007)";
    const PARAMS: &'static [ParamSpec] = PARAMS;

    fn build<P: PrimitiveSet + ?Sized>(prims: &P, params: &AccelParams) -> Result<Self, AccelError> {
        let cfg = SahConfig {
            bins: params.get("bins", 16usize, 2, build::MAX_BINS)?,
            max_leaf: params.get("max_leaf", 8usize, 1, 64)?,
            traversal_cost: params.get("traversal_cost", DEFAULT_TRAVERSAL_COST, 0.0, 1e6)?,
            intersection_cost: params.get("intersection_cost", prims.relative_test_cost(), 1e-6, 1e6)?,
        };
        let (nodes, prim_ids) = build::build_tree(prims, &cfg);
        let min_cos = params.get("packet_cos", DEFAULT_PACKET_COS, -1.0, 1.0)?;
        let spread = params.get("packet_spread", DEFAULT_PACKET_SPREAD, 0.0, 1e30)?;
        let mut bvh = Bvh {
            nodes,
            prim_ids,
            identity_ids: false,
            traversal_cost: cfg.traversal_cost,
            intersection_cost: cfg.intersection_cost,
            packets: Default::default(),
            name: Self::NAME,
        };
        bvh.limit_packets(min_cos, spread);
        Ok(bvh)
    }
}

impl<P: PrimitiveSet + ?Sized> Accelerator<P> for Bvh {
    fn name(&self) -> &'static str {
        self.name
    }

    fn closest_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> Option<Hit> {
        self.query::<P, false>(prims, ray, t_min, t_max, c)
    }

    fn any_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> bool {
        self.query::<P, true>(prims, ray, t_min, t_max, c).is_some()
    }

    fn closest_hits(&self, prims: &P, queries: &[RayQuery], out: &mut [Option<Hit>], c: &mut TraversalCounters) {
        self.packets::<P, false>(prims, queries, out, c);
    }

    fn any_hits(&self, prims: &P, queries: &[RayQuery], out: &mut [bool], c: &mut TraversalCounters) {
        let mut hits = [None; packet::PACKET];
        for (qs, os) in queries.chunks(packet::PACKET).zip(out.chunks_mut(packet::PACKET)) {
            self.packets::<P, true>(prims, qs, &mut hits[..qs.len()], c);
            for (o, h) in os.iter_mut().zip(&hits) {
                *o = h.is_some();
            }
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
        self.identity_ids = self.prim_ids.par_iter().enumerate().all(|(i, &id)| id as usize == i);
    }
}
