//! Node layouts: the binary tree the builders produce and the eight-wide tree the traversal reads.

use super::collapse::{WideChoice, collapse_tree};
use crate::geometry::{Aabb, Vec3};

/// Deepest tree the traversal stack can hold; builders stop splitting below this depth.
pub(crate) const MAX_DEPTH: usize = 64;

/// A node of the binary tree the builders produce: bounds, and either the index of the first of two adjacent
/// children (`count == 0`) or a range of `count` primitive indices starting at `first` (a leaf). 32 bytes:
/// the box corner in x, y, z and an index in the fourth lane of each half (as tinybvh's layout).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct BvhNode {
    /// Smallest corner; lane w holds the bits of `first`.
    pub(crate) lo: glam::Vec4,
    /// Largest corner; lane w holds the bits of `count`.
    pub(crate) hi: glam::Vec4,
}

#[cfg(test)]
impl Default for BvhNode {
    fn default() -> Self {
        Self::leaf_node(&Aabb::EMPTY, 0, 0)
    }
}

impl BvhNode {
    #[inline(always)]
    pub(crate) fn bounds(&self) -> Aabb {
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

    /// A leaf over `count` primitive indices starting at `first`.
    pub(crate) fn leaf_node(b: &Aabb, first: u32, count: u32) -> Self {
        Self { lo: b.min.extend(f32::from_bits(first)), hi: b.max.extend(f32::from_bits(count)) }
    }

    /// An interior node whose children are nodes `first` and `first + 1`.
    pub(crate) fn interior(b: &Aabb, first: u32) -> Self {
        Self::leaf_node(b, first, 0)
    }

    #[inline(always)]
    pub(crate) fn is_leaf(&self) -> bool {
        self.count() > 0
    }

    /// This node as a child of the wide tree, linking to `first` (a leaf keeps its own range).
    pub(crate) fn as_child(&self, first: u32) -> Child {
        Child { bounds: self.bounds(), first: if self.is_leaf() { self.first() } else { first }, count: self.count() }
    }
}

/// Width of the traversal tree: the binary tree the builders produce is collapsed so that every node has up to
/// this many children, tested together in `GROUPS` 4-wide operations per step.
pub(crate) const WIDTH: usize = 8;

/// Lanes of one SSE operation.
pub(crate) const LANES: usize = 4;
/// A wide node's children are tested in this many groups of `LANES`.
pub(crate) const GROUPS: usize = WIDTH / LANES;

// Whole groups, and one bit per child in the traversal's `u32` hit mask.
const _: () = assert!(WIDTH.is_multiple_of(LANES) && WIDTH <= 32);

/// One coordinate of the eight children's boxes, one lane per child: two SSE vectors (children `0..4` and
/// `4..8`), or, being 32-byte aligned, one AVX vector.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub(crate) struct Plane8(pub(crate) [glam::Vec4; GROUPS]);

/// The children of one node of the wide tree, transposed so that each coordinate of the eight boxes is one
/// [`Plane8`]: `planes` holds min x, min y, min z, max x, max y, max z, one lane per child.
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
    pub(crate) planes: [Plane8; 6],
    pub(crate) first: [u32; WIDTH],
    pub(crate) count: [u32; WIDTH],
}

const _: () = assert!(size_of::<WideNode>() == WIDTH * size_of::<BvhNode>());

impl WideNode {
    pub(crate) const EMPTY: WideNode = WideNode {
        planes: [
            Plane8([glam::Vec4::INFINITY; GROUPS]),
            Plane8([glam::Vec4::INFINITY; GROUPS]),
            Plane8([glam::Vec4::INFINITY; GROUPS]),
            Plane8([glam::Vec4::NEG_INFINITY; GROUPS]),
            Plane8([glam::Vec4::NEG_INFINITY; GROUPS]),
            Plane8([glam::Vec4::NEG_INFINITY; GROUPS]),
        ],
        first: [0; WIDTH],
        count: [0; WIDTH],
    };

    /// Stores `child` in slot `k`.
    pub(crate) fn set(&mut self, k: usize, child: &Child) {
        let (g, lane) = (k / LANES, k % LANES);
        for axis in 0..3 {
            self.planes[axis].0[g][lane] = child.bounds.min[axis];
            self.planes[axis + 3].0[g][lane] = child.bounds.max[axis];
        }
        (self.first[k], self.count[k]) = (child.first, child.count);
    }

    /// The node with its links to wide nodes moved by `base` (for appending it to a larger array).
    pub(crate) fn offset_links(mut self, base: u32) -> Self {
        for k in 0..WIDTH {
            if self.count[k] == 0 {
                self.first[k] += base;
            }
        }
        self
    }

    /// The used slots, as children.
    pub(crate) fn children(&self) -> impl Iterator<Item = Child> + '_ {
        let plane = |k: usize, i: usize| self.planes[i].0[k / LANES][k % LANES];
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

/// The binary tree a builder writes: root at 0, each interior node's two children adjacent and after it. Slots
/// that no child link reaches may never have been written: the SAH builder gives each part it builds in parallel
/// room for the most nodes its primitives can make and leaves the rest ([`super::build::build_sah`]), so that no
/// part is copied and the unused room is never touched. Its invariant, which [`BinaryTree::with_slots`]' caller
/// upholds: slot 0 and every slot a written interior node links to are written before the tree is read. Reads
/// outside the tests go through child links from the root, so they read written slots only.
pub(crate) struct BinaryTree {
    nodes: Vec<std::mem::MaybeUninit<BvhNode>>,
}

impl BinaryTree {
    /// `n` slots, none written.
    ///
    /// # Safety
    /// Before the tree is read (indexed, or passed to [`NodeArray::from_binary`]), the caller must write slot 0 and,
    /// for every interior node written, both slots it links to, each a node of this tree.
    pub(crate) unsafe fn with_slots(n: usize) -> Self {
        let mut nodes = Vec::with_capacity(n);
        // SAFETY: `MaybeUninit` needs no initialisation, and the capacity is `n`.
        unsafe { nodes.set_len(n) };
        BinaryTree { nodes }
    }

    /// The tree of `nodes`, every slot written.
    #[cfg(test)]
    pub(crate) fn from_nodes(nodes: Vec<BvhNode>) -> Self {
        BinaryTree { nodes: nodes.into_iter().map(std::mem::MaybeUninit::new).collect() }
    }

    /// The slots, for the builder to write.
    pub(crate) fn slots_mut(&mut self) -> &mut [std::mem::MaybeUninit<BvhNode>] {
        &mut self.nodes
    }

    /// Number of slots.
    pub(crate) fn len(&self) -> usize {
        self.nodes.len()
    }
}

impl std::ops::Index<usize> for BinaryTree {
    type Output = BvhNode;

    /// Node `i`, a slot reached by child links from the root.
    #[inline(always)]
    fn index(&self, i: usize) -> &BvhNode {
        // SAFETY: the readers reach slots only through child links from the root, and the root and every node it
        // links to were written before the tree is read ([`BinaryTree::with_slots`]' contract).
        unsafe { self.nodes[i].assume_init_ref() }
    }
}

/// The traversal tree: the root, and the wide nodes in one contiguous, cache-line-aligned array in depth-first
/// order.
#[derive(Clone, Debug, Default)]
pub(crate) struct NodeArray {
    pub(crate) root: Option<Child>,
    pub(crate) wide: Vec<WideNode>,
}

impl NodeArray {
    /// Collapses the binary tree `binary` to the wide tree of least surface area ([`WideChoice`]). `ids` are the
    /// primitive indices the binary leaves point into; returns the tree and the indices regrouped so that the leaf
    /// children of every wide node hold adjacent ranges in slot order (see [`group_leaves`], which this does in
    /// the same pass).
    pub(crate) fn from_binary(binary: BinaryTree, ids: Vec<u32>) -> (Self, Vec<u32>) {
        let root = binary[0];
        if root.is_leaf() {
            return (NodeArray { root: Some(root.as_child(0)), wide: Vec::new() }, ids);
        }
        let mut grouped = vec![0; ids.len()];
        let choice = WideChoice::new(&binary);
        let wide = collapse_tree(&binary, &choice, &ids, &mut grouped);
        (NodeArray { root: Some(root.as_child(0)), wide }, grouped)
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
    pub(crate) fn bytes(&self) -> usize {
        size_of::<Self>() + self.wide.len() * size_of::<WideNode>()
    }
}

/// Adds `child` (a leaf, or a wide subtree given as its nodes with links relative to their start) as one more
/// child of the root of the wide tree `root`/`wide`, if that root is a wide node with a free slot; gives the
/// child back if it is not. Joining two trees this way, instead of under a new root of two children
/// (`lbvh::join`), spares every ray a level.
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

/// Renumbers the leaves of the wide tree `nodes` over `ids` (the primitive indices in leaf order) so that the
/// leaf children of every wide node hold adjacent ranges, in slot order: depth first, a node's leaves before its
/// subtrees. The traversal then hands all the hit leaves of a node to the primitive set as one range, which it
/// tests a pack at a time (`geometry::packs`). One serial pass: it reads each node once and copies each id once.
/// For trees joined from parts whose leaves were grouped on their own (the LBVH's, when it joins its large
/// primitives under the root); the collapse of a binary tree and the LBVH's emit order the leaves so as they
/// create the nodes ([`collapse`]).
pub(crate) fn group_leaves(nodes: &mut NodeArray, ids: &mut Vec<u32>) {
    let Some(root) = nodes.root else { return };
    if root.count > 0 || nodes.wide.is_empty() {
        return;
    }
    let mut out = Vec::with_capacity(ids.len());
    let mut stack = vec![root.first];
    while let Some(i) = stack.pop() {
        let n = &mut nodes.wide[i as usize];
        let used = |n: &WideNode, k: usize| n.planes[0].0[k / LANES][k % LANES] <= n.planes[3].0[k / LANES][k % LANES];
        for k in 0..WIDTH {
            if used(n, k) && n.count[k] > 0 {
                let (f, c) = (n.first[k] as usize, n.count[k] as usize);
                n.first[k] = out.len() as u32;
                out.extend_from_slice(&ids[f..f + c]);
            }
        }
        // Pushed last to first, so the subtrees are laid out in slot order.
        stack.extend((0..WIDTH).rev().filter(|&k| used(n, k) && n.count[k] == 0).map(|k| n.first[k]));
    }
    debug_assert_eq!(out.len(), ids.len());
    *ids = out;
}
