//! Node layouts: the binary tree the builders produce and the eight-wide tree the traversal reads.

use crate::geometry::{Aabb, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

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

/// Which binary nodes become each wide node's children: of all ways of cutting the binary tree into wide nodes
/// of at most `WIDTH` children, the builder's leaves kept, the one whose wide nodes have the least total surface
/// area. That is the surface area heuristic's optimum, the leaves costing the same in every cut, found by a
/// dynamic programme bottom-up over the binary nodes (Ylitie, Karras and Laine, "Efficient Incoherent Ray
/// Traversal on GPUs Through Compressed Wide BVHs", HPG 2017, section 3.1, with the leaves fixed). Opening the
/// child of largest area until a node is full, the usual greedy collapse, leaves many nodes near the leaves with
/// two or three children; BENCHMARKS.md has the trees and times of both.
pub(crate) struct WideChoice {
    /// Per binary interior node, eight cut codes `k | r << 4` (`k` roots taken from the left child's subtree,
    /// `r` from the right's): byte 0 the cut of its subtree into the `WIDTH` slots of its own wide node, byte
    /// `i − 1` (for `i` ≥ 2) its cut into at most `i` roots, 0 there meaning the node itself as the one root.
    cuts: Vec<AtomicU64>,
    /// Per binary interior node, the number of wide nodes of its subtree when it is a wide node's root (its own
    /// and all below it), so that the collapse can give each parallel task its part of the node array.
    counts: Vec<AtomicU32>,
}

/// An atomic integer that [`zeroed`] can take from zeroed memory: it has the bit validity of its integer `Int`, so
/// all-zero bits are the value 0.
trait ZeroableAtomic: Default {
    /// The integer of the same bit validity.
    type Int: Copy + Default;
}

impl ZeroableAtomic for AtomicU64 {
    type Int = u64;
}

impl ZeroableAtomic for AtomicU32 {
    type Int = u32;
}

/// `n` atomics of zero, from zeroed memory where the atomic has its integer's layout (`AtomicU64` does not on
/// 32-bit x86, and is then written): `vec![0; n]` asks the allocator for zeroed memory, which it takes fresh from
/// the system without writing it, so its untouched parts are never faulted in.
fn zeroed<A: ZeroableAtomic>(n: usize) -> Vec<A> {
    if size_of::<A>() != size_of::<A::Int>() || align_of::<A>() != align_of::<A::Int>() {
        return std::iter::repeat_with(A::default).take(n).collect();
    }
    let mut v = std::mem::ManuallyDrop::new(vec![A::Int::default(); n]);
    // SAFETY: `A` has its integer's size and alignment (checked above), so the allocation is the one a `Vec<A>` of
    // the same capacity frees, and every element holds zero bits (the integers' default), which is a valid `A`
    // of value 0 (`ZeroableAtomic`).
    unsafe { Vec::from_raw_parts(v.as_mut_ptr().cast::<A>(), v.len(), v.capacity()) }
}

/// Where [`WideChoice::solve`] writes: the cut codes and the wide-node counts of the interior nodes.
type Out<'a> = (&'a [AtomicU64], &'a [AtomicU32]);

/// Levels of the binary tree whose two subtrees [`WideChoice::new`] solves in parallel.
const PARALLEL_CHOICE_LEVELS: usize = 6;

impl WideChoice {
    /// The choice for `binary` (root at 0, each interior node's children after it).
    pub(crate) fn new(binary: &BinaryTree) -> Self {
        // Zeroed, not written: the slots of binary nodes that no link reaches stay untouched (see `zeroed`).
        let (cuts, counts) = (zeroed::<AtomicU64>(binary.len()), zeroed::<AtomicU32>(binary.len()));
        Self::solve(binary, 0, (&cuts, &counts), 0);
        WideChoice { cuts, counts }
    }

    /// The number of wide nodes of binary interior node `n`'s subtree, `n`'s own included.
    pub(crate) fn wide_count(&self, n: usize) -> usize {
        self.counts[n].load(Ordering::Relaxed) as usize
    }

    /// The least total area of the wide nodes of binary node `n`'s subtree cut into at most `i` roots, for
    /// each `i` (index `i − 1`), and the number of wide nodes of that cut; the cut codes and the wide-node counts
    /// of the interior nodes go to `out`. A leaf, a root of no area of its own, is answered here, without a call.
    #[inline(always)]
    fn solve(binary: &BinaryTree, n: usize, out: Out, level: usize) -> ([f32; WIDTH], [u32; WIDTH]) {
        if binary[n].is_leaf() {
            return ([0.0; WIDTH], [0; WIDTH]);
        }
        Self::solve_interior(binary, n, out, level)
    }

    /// [`WideChoice::solve`] of an interior node.
    fn solve_interior(binary: &BinaryTree, n: usize, out: Out, level: usize) -> ([f32; WIDTH], [u32; WIDTH]) {
        let node = &binary[n];
        let own = node.bounds().surface_area();
        let l = node.first() as usize;
        let ((cl, nl), (cr, nr)) = if level < PARALLEL_CHOICE_LEVELS {
            rayon::join(|| Self::solve(binary, l, out, level + 1), || Self::solve(binary, l + 1, out, level + 1))
        } else {
            (Self::solve(binary, l, out, level + 1), Self::solve(binary, l + 1, out, level + 1))
        };
        // The best share of at most j roots between the children, k from the left.
        let share = |k: usize, j: usize| (k | (j - k) << 4) as u8;
        let mut dist = [(f32::INFINITY, 0u8); WIDTH + 1];
        // The wide nodes of each share (a leaf's count row is zeros).
        let mut dist_nodes = [0u32; WIDTH + 1];
        let (left_leaf, right_leaf) = (binary[l].is_leaf(), binary[l + 1].is_leaf());
        if left_leaf || right_leaf {
            // A leaf is one root whatever its share, and a row never rises with more roots: the other child
            // takes all the others.
            for (j, d) in dist.iter_mut().enumerate().skip(2) {
                *d = if left_leaf { (cl[0] + cr[j - 2], share(1, j)) } else { (cl[j - 2] + cr[0], share(j - 1, j)) };
                dist_nodes[j] = if left_leaf { nr[j - 2] } else { nl[j - 2] };
            }
        } else {
            for (j, d) in dist.iter_mut().enumerate().skip(2) {
                // Starting from a share of one root on the left keeps the code valid when no cost compares
                // (infinite or not-a-number areas of boxes at the edge of the range). Fixed loops, unrolled.
                let (mut best_c, mut best_k) = (f32::INFINITY, 1);
                for k in 1..j {
                    let c = cl[k - 1] + cr[j - k - 1];
                    if c < best_c {
                        (best_c, best_k) = (c, k);
                    }
                }
                *d = (best_c, share(best_k, j));
                // Masked so that the compiler knows the indices are in the rows' range (they are: 1 ≤ k < j).
                dist_nodes[j] = nl[(best_k - 1) & (WIDTH - 1)] + nr[(j - best_k - 1) & (WIDTH - 1)];
            }
        }
        let mut codes = [0u8; WIDTH];
        codes[0] = dist[WIDTH].1;
        let (mut row, mut nodes) = ([0f32; WIDTH], [0u32; WIDTH]);
        let mut best = (own + dist[WIDTH].0, 0u8);
        let mut best_nodes = 1 + dist_nodes[WIDTH];
        (row[0], nodes[0]) = (best.0, best_nodes);
        for i in 2..=WIDTH {
            if dist[i].0 < best.0 {
                (best, best_nodes) = (dist[i], dist_nodes[i]);
            }
            (row[i - 1], codes[i - 1], nodes[i - 1]) = (best.0, best.1, best_nodes);
        }
        out.0[n].store(u64::from_le_bytes(codes), Ordering::Relaxed);
        out.1[n].store(nodes[0], Ordering::Relaxed);
        (row, nodes)
    }

    /// Byte `byte` of binary interior node `n`'s cut codes.
    fn code(&self, n: usize, byte: usize) -> u8 {
        self.cuts[n].load(Ordering::Relaxed).to_le_bytes()[byte]
    }

    /// Appends to `out` the roots of binary node `n`'s subtree as cut by code `c`.
    fn roots(&self, binary: &BinaryTree, n: usize, c: u8, out: &mut [usize; WIDTH], len: &mut usize) {
        if c == 0 || binary[n].is_leaf() {
            out[*len] = n;
            *len += 1;
            return;
        }
        let (k, r) = ((c & 15) as usize, (c >> 4) as usize);
        let first = binary[n].first() as usize;
        let at = |b: usize, i: usize| if binary[b].is_leaf() { 0 } else { self.code(b, i - 1) };
        // A share of one root is the child itself.
        let (ck, cr) = (if k == 1 { 0 } else { at(first, k) }, if r == 1 { 0 } else { at(first + 1, r) });
        self.roots(binary, first, ck, out, len);
        self.roots(binary, first + 1, cr, out, len);
    }
}

/// The binary nodes that become the children of the wide node for binary interior node `i` ([`WideChoice`]),
/// in ascending order of area, so that any-hit queries, which visit the last hit child first, try the largest.
pub(crate) fn wide_children(binary: &BinaryTree, choice: &WideChoice, i: usize) -> ([usize; WIDTH], usize) {
    let (mut kids, mut n) = ([0; WIDTH], 0);
    choice.roots(binary, i, choice.code(i, 0), &mut kids, &mut n);
    let area = |b: usize| binary[b].bounds().surface_area();
    let mut areas = [0.0; WIDTH];
    for k in 0..n {
        areas[k] = area(kids[k]);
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

/// Writes the wide node for binary interior node `i` to `wide[*len]` and, depth first, those below it after it
/// (`wide` starts at index `at` of the whole array and holds [`WideNode::EMPTY`]s); returns its index. The
/// primitive indices of its leaves (read from `ids`) go to `out` from `*next` on, in grouped order: a node's leaf
/// children side by side in slot order, then its subtrees in slot order (as [`group_leaves`] orders them);
/// `out[0]` is index `base` of the whole array.
pub(crate) fn collapse(
    (wide, len, at): (&mut [WideNode], &mut usize, u32),
    binary: &BinaryTree,
    choice: &WideChoice,
    ids: &[u32],
    (out, base, next): (&mut [u32], u32, &mut usize),
    i: usize,
) -> u32 {
    let (kids, n) = wide_children(binary, choice, i);
    let slot = *len;
    *len += 1;
    *next += set_leaves(&mut wide[slot], binary, ids, &kids[..n], &mut out[*next..], base + *next as u32);
    for (k, &b) in kids[..n].iter().enumerate() {
        let node = &binary[b];
        if !node.is_leaf() {
            let first = collapse((&mut *wide, &mut *len, at), binary, choice, ids, (&mut *out, base, &mut *next), b);
            wide[slot].set(k, &node.as_child(first));
        }
    }
    at + slot as u32
}

/// Sets the leaf children among binary nodes `kids` (slot `k` for `kids[k]`) in `node`, their primitive
/// indices copied from `ids` to the start of `out` (index `base` of the whole array) in slot order; returns
/// how many.
fn set_leaves(
    node: &mut WideNode,
    binary: &BinaryTree,
    ids: &[u32],
    kids: &[usize],
    out: &mut [u32],
    base: u32,
) -> usize {
    let mut at = 0;
    for (k, &b) in kids.iter().enumerate() {
        let leaf = &binary[b];
        if leaf.is_leaf() {
            let (f, c) = (leaf.first() as usize, leaf.count() as usize);
            node.set(k, &Child { bounds: leaf.bounds(), first: base + at as u32, count: leaf.count() });
            out[at..at + c].copy_from_slice(&ids[f..f + c]);
            at += c;
        }
    }
    at
}

/// The number of primitives under binary node `b`: the builders give each subtree a contiguous range of the
/// index array, its leftmost leaf's first and its rightmost leaf's last.
fn primitives_under(binary: &BinaryTree, b: usize) -> usize {
    let (mut lo, mut hi) = (&binary[b], &binary[b]);
    while !lo.is_leaf() {
        lo = &binary[lo.first() as usize];
    }
    while !hi.is_leaf() {
        hi = &binary[hi.first() as usize + 1];
    }
    (hi.first() + hi.count() - lo.first()) as usize
}

/// Levels of the wide tree whose subtrees are collapsed as parallel tasks (up to 8 + 64 tasks).
pub(crate) const PARALLEL_COLLAPSE_LEVELS: usize = 2;

/// The wide nodes of the binary tree `binary` (its root, at 0, an interior node) as `choice` cuts it, the root
/// first, its leaves' primitive indices (read from `ids`) written to `out` as [`collapse`] orders them. The first
/// levels collapse their children's subtrees in parallel, each into its own parts of the node array and of
/// `out`, so the layout is the serial one whatever the thread count.
pub(crate) fn collapse_tree(binary: &BinaryTree, choice: &WideChoice, ids: &[u32], out: &mut [u32]) -> Vec<WideNode> {
    // One array, its empty nodes written in parallel, each parallel task then writing its nodes once into its
    // own part (sized by the choice's counts): touching fresh memory costs more than the writes themselves on a
    // virtual machine (BENCHMARKS.md, "The wide tree written once"), so no task has an array of its own to copy.
    let mut wide: Vec<WideNode> = (0..choice.wide_count(0)).into_par_iter().map(|_| WideNode::EMPTY).collect();
    collapse_parallel(binary, choice, ids, (out, 0), (&mut wide, 0), (0, 0));
    wide
}

/// [`collapse_tree`] of the subtree under binary interior node `i` at wide level `level`, into `wide` (starting
/// at index `at` of the whole array, as many nodes as the subtree has) and `out` (starting at index `base` of the
/// whole index array).
fn collapse_parallel(
    binary: &BinaryTree,
    choice: &WideChoice,
    ids: &[u32],
    (out, base): (&mut [u32], u32),
    (wide, at): (&mut [WideNode], u32),
    (i, level): (usize, usize),
) {
    if level >= PARALLEL_COLLAPSE_LEVELS {
        let mut len = 0;
        collapse((&mut *wide, &mut len, at), binary, choice, ids, (out, base, &mut 0), i);
        debug_assert_eq!(len, wide.len(), "the subtree's nodes fill its part");
        return;
    }
    let (kids, n) = wide_children(binary, choice, i);
    let (root, mut below) = wide.split_first_mut().expect("a subtree has its root");
    let leaves = set_leaves(root, binary, ids, &kids[..n], out, base);
    // Each interior child's parts of `out` and `wide`, in slot order after the leaves and the root.
    let mut rest = &mut out[leaves..];
    let mut parts = Vec::with_capacity(n);
    let (mut start, mut first) = (base + leaves as u32, at + 1);
    for (k, &b) in kids[..n].iter().enumerate() {
        if !binary[b].is_leaf() {
            let count = primitives_under(binary, b);
            let (part, tail) = std::mem::take(&mut rest).split_at_mut(count);
            let nodes = choice.wide_count(b);
            let (nodes_part, nodes_tail) = std::mem::take(&mut below).split_at_mut(nodes);
            root.set(k, &binary[b].as_child(first));
            parts.push((b, (part, start), (nodes_part, first)));
            (start, first, rest, below) = (start + count as u32, first + nodes as u32, tail, nodes_tail);
        }
    }
    debug_assert!(rest.is_empty() && below.is_empty(), "the subtrees' parts cover the node's");
    parts.into_par_iter().for_each(|(b, out, wide)| {
        collapse_parallel(binary, choice, ids, out, wide, (b, level + 1));
    });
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A random binary tree of `leaves` leaves laid out as the builders do (root at 0, each interior node's
    /// two children adjacent and after it); leaf boxes random, interior boxes their children's union.
    fn random_tree(leaves: usize, seed: u64) -> BinaryTree {
        BinaryTree::from_nodes(random_nodes(leaves, seed))
    }

    /// The nodes of [`random_tree`].
    fn random_nodes(leaves: usize, seed: u64) -> Vec<BvhNode> {
        let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        fn grow(nodes: &mut Vec<BvhNode>, at: usize, leaves: usize, next: &mut dyn FnMut() -> f32) -> Aabb {
            if leaves == 1 {
                let c = Vec3::new(next(), next(), next()) * 10.0;
                let b = Aabb { min: c, max: c + Vec3::new(next(), next(), next()) + Vec3::splat(0.01) };
                nodes[at] = BvhNode::leaf_node(&b, 0, 1 + (next() * 3.0) as u32);
                return b;
            }
            let first = nodes.len();
            nodes.extend([BvhNode::default(); 2]);
            let left = 1 + ((next() * (leaves - 1) as f32) as usize).min(leaves - 2);
            let b = grow(nodes, first, left, next).union(&grow(nodes, first + 1, leaves - left, next));
            nodes[at] = BvhNode::interior(&b, first as u32);
            b
        }
        let mut nodes = vec![BvhNode::default()];
        grow(&mut nodes, 0, leaves, &mut next);
        nodes
    }

    fn area(n: &BvhNode) -> f64 {
        f64::from(n.bounds().surface_area())
    }

    /// The least total area of the wide nodes of a wide tree rooted at interior node `n`, by trying every set of
    /// at most `WIDTH` nodes that cuts each wide node's subtree (independently of the dynamic programme's
    /// recurrence).
    fn brute_force(binary: &BinaryTree, n: usize) -> f64 {
        // Every cut of the subtree of `b` as (number of roots, the area of the wide nodes below), `b` itself
        // allowed.
        fn cuts(binary: &BinaryTree, b: usize, own: bool) -> Vec<(usize, f64)> {
            let node = &binary[b];
            if node.is_leaf() {
                return vec![(1, 0.0)];
            }
            let mut out = Vec::new();
            if own {
                out.push((1, brute_force(binary, b)));
            }
            let f = node.first() as usize;
            for (kl, cl) in cuts(binary, f, true) {
                for (kr, cr) in cuts(binary, f + 1, true) {
                    if kl + kr <= WIDTH {
                        out.push((kl + kr, cl + cr));
                    }
                }
            }
            out
        }
        let below = cuts(binary, n, false).into_iter().map(|(_, c)| c).fold(f64::INFINITY, f64::min);
        area(&binary[n]) + below
    }

    /// The total area of the wide nodes the choice makes at `n`, checking that each node's children cut its
    /// subtree.
    fn chosen_area(binary: &BinaryTree, choice: &WideChoice, n: usize) -> f64 {
        let (kids, k) = wide_children(binary, choice, n);
        assert!((1..=WIDTH).contains(&k));
        let leaves = |b: usize| {
            let mut stack = vec![b];
            let mut found = Vec::new();
            while let Some(x) = stack.pop() {
                match binary[x].is_leaf() {
                    true => found.push(x),
                    false => stack.extend([binary[x].first() as usize, binary[x].first() as usize + 1]),
                }
            }
            found.sort_unstable();
            found
        };
        let mut covered: Vec<usize> = kids[..k].iter().flat_map(|&b| leaves(b)).collect();
        covered.sort_unstable();
        assert_eq!(covered, leaves(n), "the children cut the subtree exactly");
        let below: f64 = kids[..k]
            .iter()
            .map(|&b| match binary[b].is_leaf() {
                true => 0.0,
                false => chosen_area(binary, choice, b),
            })
            .sum();
        area(&binary[n]) + below
    }

    /// The wide nodes of `n`'s subtree, counted through the cuts.
    fn counted(binary: &BinaryTree, choice: &WideChoice, n: usize) -> usize {
        let (kids, k) = wide_children(binary, choice, n);
        1 + kids[..k].iter().filter(|&&b| !binary[b].is_leaf()).map(|&b| counted(binary, choice, b)).sum::<usize>()
    }

    #[test]
    fn the_choice_counts_the_wide_nodes_of_every_subtree() {
        for seed in 0..40u64 {
            let nodes = random_nodes(2 + (seed as usize * 13) % 90, seed);
            let binary = BinaryTree::from_nodes(nodes.clone());
            assert!(!binary[0].is_leaf());
            let choice = WideChoice::new(&binary);
            for n in (0..binary.len()).filter(|&n| !binary[n].is_leaf()) {
                assert_eq!(choice.wide_count(n), counted(&binary, &choice, n), "seed {seed}, node {n}");
            }
            // The leaves given consecutive primitive ranges, left to right, as the builders give them.
            let mut nodes = nodes;
            let mut stack = vec![0];
            let mut prims = 0;
            while let Some(n) = stack.pop() {
                let node = nodes[n];
                if node.is_leaf() {
                    nodes[n] = BvhNode::leaf_node(&node.bounds(), prims, node.count());
                    prims += node.count();
                } else {
                    stack.extend([node.first() as usize + 1, node.first() as usize]);
                }
            }
            let ids: Vec<u32> = (0..prims).rev().collect();
            let mut out = vec![u32::MAX; prims as usize];
            let binary = BinaryTree::from_nodes(nodes);
            let wide = collapse_tree(&binary, &choice, &ids, &mut out);
            assert_eq!(wide.len(), counted(&binary, &choice, 0), "seed {seed}");
            out.sort_unstable();
            assert_eq!(out, (0..prims).collect::<Vec<_>>(), "seed {seed}: every primitive once");
        }
    }

    #[test]
    fn the_collapse_is_the_cut_of_least_area() {
        for seed in 0..60u64 {
            let leaves = 2 + (seed as usize * 7) % 15;
            let binary = random_tree(leaves, seed);
            let (best, got) = (brute_force(&binary, 0), chosen_area(&binary, &WideChoice::new(&binary), 0));
            assert!((got - best).abs() <= 1e-5 * best, "seed {seed}, {leaves} leaves: {got} against {best}");
        }
    }

    #[test]
    fn the_collapse_cuts_every_subtree_when_its_areas_overflow() {
        // Boxes near the largest float: their areas are infinite, and no sum of them compares.
        for seed in 0..10u64 {
            let mut nodes = random_nodes(13, seed);
            for n in &mut nodes {
                let b = n.bounds();
                let big = Aabb { min: b.min * 3e37, max: b.max * 3e37 };
                *n = if n.is_leaf() {
                    BvhNode::leaf_node(&big, 0, n.count())
                } else {
                    BvhNode::interior(&big, n.first())
                };
            }
            let binary = BinaryTree::from_nodes(nodes);
            assert!(chosen_area(&binary, &WideChoice::new(&binary), 0).is_infinite());
        }
    }
}
