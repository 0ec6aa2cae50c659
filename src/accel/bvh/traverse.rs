//! The one traversal loop, shared by closest-hit and any-hit queries.

use super::*;
use crate::accel::Nearest;
use crate::accel::slab::WideRay;
use crate::geometry::Ray;

impl Bvh {
    /// The one traversal loop. `ANY` selects the early-exit occlusion query, `SIGNED` the box test for queries
    /// with a negative `t_min` (see `slab.rs`). The children of a wide node are tested together; the hit ones
    /// are visited nearest first (the others pushed, farthest deepest, with their entry distances, and skipped
    /// on pop if a closer hit was found). Shadow rays need any hit, not the nearest, and skip the sorting.
    #[inline(always)]
    pub(super) fn traverse<P: PrimitiveSet + ?Sized, const ANY: bool, const SIGNED: bool>(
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
}
