//! Statistics of structures and of their traversals: what the user came to compare.

use serde::Serialize;

/// The shape and cost of a built structure.
#[derive(Clone, Debug, Default, Serialize)]
pub struct AccelStats {
    /// Seconds spent building (filled in by the caller that timed the build).
    pub build_seconds: f64,
    /// Interior plus leaf nodes (cells for a grid).
    pub nodes: u64,
    /// Leaf nodes (non-empty cells for a grid).
    pub leaves: u64,
    /// Depth of the deepest leaf (0 for a flat structure).
    pub max_depth: u32,
    /// Memory of the structure itself, in bytes (not counting the primitives).
    pub bytes: u64,
    /// Primitive references stored in leaves (above the primitive count when primitives are duplicated).
    pub primitive_refs: u64,
    /// Mean primitives per non-empty leaf.
    pub avg_prims_per_leaf: f64,
    /// Surface-area-heuristic cost of the tree (Goldsmith and Salmon 1987; MacDonald and Booth 1990), for trees.
    pub sah_cost: Option<f64>,
}

/// Work done by queries, counted per thread and merged at the end.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct TraversalCounters {
    /// Nodes (or cells) visited: for the BVHs, child boxes tested (eight per wide node, including its unused
    /// slots; the root's own box is tested only when the root is a leaf), a packet's test of a node counting its
    /// eight boxes once for all the packet's rays, and its leaf boxes once per ray tested against them; for the
    /// kd-tree, nodes entered; for the grid, cells stepped through.
    pub nodes_visited: u64,
    /// Primitive intersection tests the structure asked for (including the test of the primitive a ray
    /// leaves, [`crate::geometry::Ray::leaves_prim`], which the primitive set answers without computing).
    pub intersection_tests: u64,
}

impl std::ops::AddAssign for TraversalCounters {
    fn add_assign(&mut self, o: Self) {
        self.nodes_visited += o.nodes_visited;
        self.intersection_tests += o.intersection_tests;
    }
}
