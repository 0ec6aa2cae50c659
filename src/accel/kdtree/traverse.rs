//! Queries: pbrt's front-to-back walk with a fixed stack.

use super::*;
use crate::accel::test_primitive;

impl KdTree {
    /// The split planes of the interior nodes, as `(axis, position)`: where rays lying in a plane or grazing one
    /// test the traversal hardest (the shared test suite puts rays there).
    pub fn split_planes(&self) -> Vec<(usize, f32)> {
        self.nodes.iter().filter(|n| !n.is_leaf()).map(|n| (n.axis(), n.split())).collect()
    }

    /// The shared traversal: nearest hit, or (with `ANY`) the first hit found.
    #[inline(always)]
    pub(super) fn traverse<P: PrimitiveSet + ?Sized, const ANY: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counters: &mut TraversalCounters,
    ) -> Option<Hit> {
        let mut best = Nearest::new(t_max);
        let mut tests = 0u64;
        let mut visited = 0u64;
        for &i in &self.unbounded {
            tests += 1;
            if test_primitive::<P, ANY>(prims, i, ray, t_min, &mut best) && ANY {
                counters.intersection_tests += tests;
                return best.hit();
            }
        }
        // The best distance as cells are compared with it: widened, so that rounding in the split distances cannot
        // skip a cell holding a hit as near as the best (the tie rule may still prefer it).
        let mut t_pop = widen_up(best.t);
        let root = if self.bounds.is_empty() { None } else { self.bounds.intersect_ray(ray, t_min, best.t) };
        if let Some((mut t0, mut t1)) = root {
            // The interval widened by `T_SLACK` of its magnitude (the primitive tests' error and the split
            // distance's, see `robust`), kept up to date next to it so the widening is off the per-node critical
            // path: a ray passing a split plane within the slack visits both children. (`t1` is never −∞ and `t0`
            // only +∞ for a child the ray never reaches, whose NaN widening then just visits both sides.)
            let mut t1w = widen_up(t1);
            let mut t0w = widen_down(t0);
            // Per-axis ray constants as arrays: indexing a SIMD vector by a run-time axis goes through memory.
            let org = ray.origin.to_array();
            let inv = ray.inv_dir.to_array();
            // Far children with their intervals. Left uninitialised: zeroing the stack on every ray is a visible
            // share of a render, and only entries below `sp`, all written before, are ever read.
            let mut stack = [MaybeUninit::<(u32, f32, f32)>::uninit(); STACK];
            let mut sp = 0usize;
            let mut node = 0usize;
            let mut mailbox = [u32::MAX; MAILBOX];
            loop {
                let n = self.nodes[node];
                visited += 1;
                if !n.is_leaf() {
                    let axis = n.axis();
                    let t_plane = (n.split() - org[axis]) * inv[axis];
                    // The child the ray is in before it crosses the plane. The sign of the reciprocal rather
                    // than of the direction, so that a zero component (±0 → ±∞) still picks the origin's side:
                    // `t_plane` is then ±∞ and only that side is visited. A ray lying in the plane gives
                    // `0 · ∞ = NaN`, every comparison below fails and both children get the whole interval.
                    let (below, above) = (node + 1, n.above());
                    let (first, second) = if inv[axis].is_sign_positive() { (below, above) } else { (above, below) };
                    // Compare against the widened interval, so that rounding in `t_plane` cannot make the ray
                    // skip a cell it passes through near a corner. `a < b ? a : b` keeps the other operand when
                    // `t_plane` is NaN.
                    if t_plane > t1w {
                        node = first;
                    } else if t_plane < t0w {
                        node = second;
                    } else {
                        let t_split = if t_plane > t0 { t_plane } else { t0 };
                        // Half the leaves are empty (cut-off empty space). A glance at the two children, the
                        // below one in the same cache line and the other needed soon anyway, spares a stack
                        // round trip and a loop iteration for an empty one.
                        if self.nodes[second].flags == LEAF {
                            node = first;
                            if t_plane < t1 {
                                t1 = t_plane;
                                t1w = widen_up(t1);
                            }
                        } else if self.nodes[first].flags == LEAF {
                            node = second;
                            t0 = t_split;
                            t0w = widen_down(t0);
                        } else {
                            stack[sp] = MaybeUninit::new((second as u32, t_split, t1));
                            sp += 1;
                            node = first;
                            if t_plane < t1 {
                                t1 = t_plane;
                                t1w = widen_up(t1);
                            }
                        }
                    }
                    continue;
                }

                let count = n.count();
                let list: &[u32] = if count == 1 {
                    std::slice::from_ref(&self.nodes[node].data)
                } else {
                    let off = n.data as usize;
                    &self.prim_indices[off..off + count]
                };
                for &i in list {
                    // Mailbox (Amanatides and Woo 1987; here a ring of the last few primitives, on the stack):
                    // a primitive referenced by several leaves along the ray is tested once. Exact, because the
                    // best distance only shrinks: a primitive that missed before misses the shorter interval,
                    // and one that hit before cannot beat the hit that is now at least as near.
                    if mailbox.contains(&i) {
                        continue;
                    }
                    mailbox[tests as usize % MAILBOX] = i;
                    tests += 1;
                    if test_primitive::<P, ANY>(prims, i, ray, t_min, &mut best) {
                        if ANY {
                            counters.intersection_tests += tests;
                            counters.nodes_visited += visited;
                            return best.hit();
                        }
                        t_pop = widen_up(best.t);
                    }
                }

                // Next cell: skip those that begin beyond the best hit (early termination). The stack is emptied
                // rather than abandoned at the first such cell, which stays exact where widened intervals overlap.
                loop {
                    if sp == 0 {
                        counters.intersection_tests += tests;
                        counters.nodes_visited += visited;
                        return best.hit();
                    }
                    sp -= 1;
                    // SAFETY: entries `0..sp` were all written by the push above before `sp` passed them.
                    let (nd, a, b) = unsafe { stack[sp].assume_init() };
                    if a <= t_pop {
                        // Nothing beyond the best hit matters: clipping the interval there turns the planes past
                        // it into one-sided steps instead of pushes that would only be popped and skipped.
                        (node, t0, t1) = (nd as usize, a, if b < t_pop { b } else { t_pop });
                        t1w = widen_up(t1);
                        t0w = widen_down(t0);
                        break;
                    }
                }
            }
        }
        counters.intersection_tests += tests;
        counters.nodes_visited += visited;
        best.hit()
    }

    /// Walks the tree from the root with each node's cell and depth, checking the structure (child indices in
    /// range, the below child next to its parent, every node reached exactly once, split planes inside their
    /// cells, depth within the cap). Calls `interior` for every interior node with its cell, and `leaf` for every
    /// leaf with its primitives, its cell, its depth and the offset of its list in `prim_indices` (if it has one).
    pub(super) fn walk(
        &self,
        mut interior: impl FnMut(&Aabb),
        mut leaf: impl FnMut(&[u32], &Aabb, u32, Option<usize>) -> Result<(), String>,
    ) -> Result<(), String> {
        if self.nodes.is_empty() {
            return Err("no root node".to_string());
        }
        let mut reached = vec![false; self.nodes.len()];
        let mut stack = vec![(0usize, self.bounds, 0u32)];
        while let Some((i, cell, depth)) = stack.pop() {
            let Some(n) = self.nodes.get(i).copied() else {
                return Err(format!("child index {i} out of range ({} nodes)", self.nodes.len()));
            };
            if std::mem::replace(&mut reached[i], true) {
                return Err(format!("node {i} is reached twice"));
            }
            if depth > self.config.max_depth {
                return Err(format!("node {i} at depth {depth} beyond the cap {}", self.config.max_depth));
            }
            if n.is_leaf() {
                let count = n.count();
                let (list, offset): (&[u32], _) = if count == 1 {
                    (std::slice::from_ref(&self.nodes[i].data), None)
                } else {
                    let off = n.data as usize;
                    let list = self
                        .prim_indices
                        .get(off..off + count)
                        .ok_or_else(|| format!("leaf {i}: primitives {off}..{} out of range", off + count))?;
                    (list, (count > 0).then_some(off))
                };
                leaf(list, &cell, depth, offset).map_err(|e| format!("leaf {i}: {e}"))?;
            } else {
                let (axis, split) = (n.axis(), n.split());
                if !(split >= cell.min[axis] && split <= cell.max[axis]) {
                    return Err(format!(
                        "node {i}: split {split} on axis {axis} outside its cell [{}, {}]",
                        cell.min[axis], cell.max[axis]
                    ));
                }
                if n.above() <= i + 1 {
                    return Err(format!("node {i}: above child {} not after the below child", n.above()));
                }
                interior(&cell);
                let (below, above) = split_cell(&cell, axis, split);
                stack.push((n.above(), above, depth + 1));
                stack.push((i + 1, below, depth + 1));
            }
        }
        if let Some(i) = reached.iter().position(|r| !r) {
            return Err(format!("node {i} is not reachable from the root"));
        }
        Ok(())
    }
}
