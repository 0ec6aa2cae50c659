//! The collapse of the binary tree the builders produce into the eight-wide tree the traversal reads: the cut of
//! least surface area ([`WideChoice`]) and the parallel pass that writes the wide nodes ([`collapse_tree`]).

use super::layout::{BinaryTree, Child, WIDTH, WideNode};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::bvh::layout::BvhNode;
    use crate::geometry::{Aabb, Vec3};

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
