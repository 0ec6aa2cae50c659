//! The O(N log N) SAH build (Wald and Havran 2006): events, the sweep, perfect splits, the node output.

use super::*;
use std::cmp::Ordering;

/// The error for sets beyond the 30-bit indices of the node layout (more than a billion primitives or
/// references): the [`AccelError`] variants available are parameter errors, so it is reported as one.
pub(super) fn too_large(n: usize) -> AccelError {
    AccelError::Params(ParamsError::Value {
        key: "primitives".to_string(),
        value: n.to_string(),
        reason: format!("the kd-tree's 8-byte nodes hold at most {INDEX_LIMIT} primitives, references or nodes"),
    })
}

/// The box a primitive is indexed by: its bounds padded by [`PAD`] of its largest coordinate, with the padding;
/// `None` when the bounds are empty or not finite (the primitive then goes to the tested-by-every-ray list).
pub(super) fn padded_bounds(b: &Aabb) -> Option<(Aabb, f32)> {
    if !(b.min.is_finite() && b.max.is_finite()) || b.is_empty() {
        return None;
    }
    let pad = PAD * b.min.abs().max(b.max.abs()).max_element();
    let p = Vec3::splat(pad);
    let padded = Aabb { min: b.min - p, max: b.max + p };
    (padded.min.is_finite() && padded.max.is_finite()).then_some((padded, pad))
}

/// Surface area in double precision: the SAH divides areas, and single-precision areas of huge boxes overflow.
pub(super) fn area(b: &Aabb) -> f64 {
    let e = b.extent();
    let (x, y, z) = (f64::from(e.x), f64::from(e.y), f64::from(e.z));
    2.0 * (x * y + y * z + z * x)
}

/// A primitive reference in a node: the primitive and the part of its (padded) box inside the node's cell.
#[derive(Clone, Copy, Debug)]
pub(super) struct Ref {
    pub(super) bounds: Aabb,
    pub(super) prim: u32,
    /// The padding of the primitive's box, reapplied after each clip so clipping cannot undo it.
    pub(super) pad: f32,
}

/// A sweep event on one axis: a position and, packed, the node-local reference index (upper 30 bits) and the
/// kind (low 2 bits). Eight bytes, so the sorts and merges move little memory.
#[derive(Clone, Copy, Debug)]
pub(super) struct Event {
    pub(super) pos: f32,
    pub(super) code: u32,
}

impl Event {
    #[inline]
    pub(super) fn kind(self) -> u32 {
        self.code & 3
    }

    #[inline]
    pub(super) fn index(self) -> usize {
        (self.code >> 2) as usize
    }
}

/// Event order: by position, then end < planar < start (what the sweep's counting relies on), then by index so
/// the order is total and the build deterministic.
#[inline]
pub(super) fn event_order(a: &Event, b: &Event) -> Ordering {
    a.pos.total_cmp(&b.pos).then((a.code & 3).cmp(&(b.code & 3))).then(a.code.cmp(&b.code))
}

pub(super) fn sort_events(ev: &mut [Event]) {
    if ev.len() > 1 << 16 {
        use rayon::slice::ParallelSliceMut;
        ev.par_sort_unstable_by(event_order);
    } else {
        ev.sort_unstable_by(event_order);
    }
}

/// Appends the events of reference `j` with box `b` on `axis`. Adding 0.0 turns −0 into +0, so positions that
/// compare equal also sort together.
pub(super) fn push_events(ev: &mut Vec<Event>, axis: usize, j: u32, b: &Aabb) {
    let (lo, hi) = (b.min[axis] + 0.0, b.max[axis] + 0.0);
    if lo == hi {
        ev.push(Event { pos: lo, code: (j << 2) | PLANAR });
    } else {
        ev.push(Event { pos: lo, code: (j << 2) | START });
        ev.push(Event { pos: hi, code: (j << 2) | END });
    }
}

/// The chosen split of a node.
#[derive(Clone, Copy, Debug)]
pub(super) struct Split {
    pub(super) axis: usize,
    pub(super) pos: f32,
    /// Whether primitives lying in the plane go to the child below it.
    pub(super) planar_below: bool,
    /// References on each side, as counted by the sweep (before clipping).
    pub(super) below: usize,
    pub(super) above: usize,
}

/// Which child a reference goes to.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Side {
    Below,
    Above,
    Both,
}

/// The tree under construction (or a subtree built on another thread, appended afterwards).
#[derive(Default)]
pub(super) struct Out {
    pub(super) nodes: Vec<Node>,
    pub(super) prims: Vec<u32>,
}

impl Out {
    /// Appends a subtree built into its own arrays, shifting its child and primitive offsets. Wrapping: a tree
    /// beyond the 30-bit indices is refused after the build rather than panicking here.
    pub(super) fn append(&mut self, sub: Out) {
        let node_base = self.nodes.len() as u32;
        let prim_base = self.prims.len() as u32;
        self.nodes.extend(sub.nodes.into_iter().map(|mut n| {
            if !n.is_leaf() {
                n.flags = n.flags.wrapping_add(node_base << 2);
            } else if n.count() > 1 {
                n.data = n.data.wrapping_add(prim_base);
            }
            n
        }));
        self.prims.extend(sub.prims);
    }
}

pub(super) struct Builder<'a, P: ?Sized> {
    pub(super) prims: &'a P,
    pub(super) config: Config,
}

impl<P: PrimitiveSet + ?Sized> Builder<'_, P> {
    /// Builds the subtree for `cell` with references `refs` (their events sorted per axis in `events`) at
    /// `depth`, appending it to `out`. `budget` is the number of references the subtree may create.
    pub(super) fn node(
        &self,
        cell: Aabb,
        refs: Vec<Ref>,
        events: [Vec<Event>; 3],
        depth: u32,
        budget: f64,
        out: &mut Out,
    ) {
        let n = refs.len();
        let split = if n <= self.config.leaf_size || depth >= self.config.max_depth {
            None
        } else {
            self.find_split(&cell, &events, n).filter(|s| (s.below + s.above) as f64 <= budget)
        };
        let Some(split) = split else {
            self.leaf(&refs, out);
            return;
        };

        let (below_cell, above_cell) = split_cell(&cell, split.axis, split.pos);
        let (below, above) = self.partition(&split, &below_cell, &above_cell, refs, events);
        let (nb, na) = (below.0.len() as f64, above.0.len() as f64);
        let below_budget = budget * nb / (nb + na);
        let above_budget = budget - below_budget;

        let me = out.nodes.len();
        out.nodes.push(Node::default());
        let above_index;
        if n >= PARALLEL_MIN {
            let (_, sub) = rayon::join(
                || self.node(below_cell, below.0, below.1, depth + 1, below_budget, out),
                || {
                    let mut sub = Out::default();
                    self.node(above_cell, above.0, above.1, depth + 1, above_budget, &mut sub);
                    sub
                },
            );
            above_index = out.nodes.len();
            out.append(sub);
        } else {
            self.node(below_cell, below.0, below.1, depth + 1, below_budget, out);
            above_index = out.nodes.len();
            self.node(above_cell, above.0, above.1, depth + 1, above_budget, out);
        }
        out.nodes[me] = Node::interior(split.axis, split.pos, above_index as u32);
    }

    /// Emits a leaf. Its primitives are sorted so that, as in the brute-force loop, the lowest index wins an
    /// exact tie within a leaf.
    pub(super) fn leaf(&self, refs: &[Ref], out: &mut Out) {
        match refs {
            [] => out.nodes.push(Node::leaf(0, 0)),
            [r] => out.nodes.push(Node::leaf(1, r.prim)),
            _ => {
                let offset = out.prims.len() as u32;
                let start = out.prims.len();
                out.prims.extend(refs.iter().map(|r| r.prim));
                out.prims[start..].sort_unstable();
                out.nodes.push(Node::leaf(refs.len() as u32, offset));
            }
        }
    }

    /// The Wald–Havran sweep: the cheapest plane over the three axes, or `None` when none is cheaper than a leaf.
    pub(super) fn find_split(&self, cell: &Aabb, events: &[Vec<Event>; 3], n: usize) -> Option<Split> {
        let cell_area = area(cell);
        if !(cell_area > 0.0 && cell_area.is_finite()) {
            // A cell without area (a segment or a point) gives every child zero probability: splitting it is
            // meaningless, and its primitives stay together.
            return None;
        }
        let inv_area = 1.0 / cell_area;
        let Config { traversal_cost: kt, intersection_cost: ki, empty_bonus, .. } = self.config;
        let e = cell.extent();
        let mut best: Option<Split> = None;
        let mut best_cost = ki * n as f64;
        for (axis, ev) in events.iter().enumerate() {
            let (lo, hi) = (cell.min[axis], cell.max[axis]);
            if hi <= lo {
                // A flat axis: every plane is the cell itself on both sides.
                continue;
            }
            let (a, b) = (f64::from(e[(axis + 1) % 3]), f64::from(e[(axis + 2) % 3]));
            let (cross, perimeter) = (a * b, a + b);
            let (mut below, mut above) = (0usize, n);
            let mut i = 0;
            while i < ev.len() {
                // The events at one position, counted by kind (they are sorted end, planar, start).
                let p = ev[i].pos;
                let mut counts = [0usize; 3];
                while let Some(e) = ev.get(i).filter(|e| e.pos == p) {
                    counts[e.kind() as usize] += 1;
                    i += 1;
                }
                let [ends, planars, starts] = counts;
                above -= planars + ends;

                let (wb, wa) = (f64::from(p - lo), f64::from(hi - p));
                let pb = 2.0 * (cross + wb * perimeter) * inv_area;
                let pa = 2.0 * (cross + wa * perimeter) * inv_area;
                // Both placements of the primitives lying in the plane (Wald and Havran, section 4.2).
                for planar_below in [true, false] {
                    if !planar_below && planars == 0 {
                        break;
                    }
                    let (nb, na) = if planar_below { (below + planars, above) } else { (below, above + planars) };
                    // A child that is the whole cell again with all the references is no progress (this happens
                    // only for planes on the cell's boundary); refusing it rules out endless recursion.
                    if (p <= lo && na == n) || (p >= hi && nb == n) {
                        continue;
                    }
                    let mut cost = kt + ki * (pb * nb as f64 + pa * na as f64);
                    // The empty-space bonus only for a child with volume: cutting off a flat empty slab gains
                    // nothing and would let a boundary plane be chosen over and over.
                    if (nb == 0 && p > lo) || (na == 0 && p < hi) {
                        cost *= 1.0 - empty_bonus;
                    }
                    if cost < best_cost {
                        best_cost = cost;
                        best = Some(Split { axis, pos: p, planar_below, below: nb, above: na });
                    }
                }
                below += starts + planars;
            }
        }
        best
    }

    /// Distributes the references over the two children (Wald and Havran, section 4.3): a sweep over the split
    /// axis's events marks each reference below, above or both; references on one side keep their events, which
    /// a filter keeps in order, and straddling ones are clipped to each child cell, their new events sorted
    /// and merged in.
    #[allow(clippy::type_complexity)]
    pub(super) fn partition(
        &self,
        split: &Split,
        below_cell: &Aabb,
        above_cell: &Aabb,
        refs: Vec<Ref>,
        events: [Vec<Event>; 3],
    ) -> ((Vec<Ref>, [Vec<Event>; 3]), (Vec<Ref>, [Vec<Event>; 3])) {
        let (k, p) = (split.axis, split.pos);
        let mut side = vec![Side::Both; refs.len()];
        for e in &events[k] {
            let s = &mut side[e.index()];
            match e.kind() {
                END if e.pos <= p => *s = Side::Below,
                START if e.pos >= p => *s = Side::Above,
                PLANAR => *s = if e.pos < p || (e.pos == p && split.planar_below) { Side::Below } else { Side::Above },
                _ => {}
            }
        }

        // New node-local indices of the references that go to one child only (u32::MAX: not, or to both, whose
        // events are made afresh from their clipped boxes).
        let mut below_id = vec![u32::MAX; refs.len()];
        let mut above_id = vec![u32::MAX; refs.len()];
        let mut below_refs = Vec::with_capacity(split.below);
        let mut above_refs = Vec::with_capacity(split.above);
        let mut below_new: [Vec<Event>; 3] = Default::default();
        let mut above_new: [Vec<Event>; 3] = Default::default();
        for (j, r) in refs.iter().enumerate() {
            match side[j] {
                Side::Below => {
                    below_id[j] = below_refs.len() as u32;
                    below_refs.push(*r);
                }
                Side::Above => {
                    above_id[j] = above_refs.len() as u32;
                    above_refs.push(*r);
                }
                Side::Both => {
                    let mut bb = self.clip(r, below_cell);
                    let mut ba = self.clip(r, above_cell);
                    if bb.is_empty() && ba.is_empty() {
                        // Clipping in floating point lost a primitive that straddles the plane; keep it on both
                        // sides with its box rather than drop it.
                        bb = r.bounds.intersection(below_cell);
                        ba = r.bounds.intersection(above_cell);
                    }
                    for (b, child, new) in
                        [(bb, &mut below_refs, &mut below_new), (ba, &mut above_refs, &mut above_new)]
                    {
                        if !b.is_empty() {
                            let id = child.len() as u32;
                            child.push(Ref { bounds: b, ..*r });
                            for (axis, ev) in new.iter_mut().enumerate() {
                                push_events(ev, axis, id, &b);
                            }
                        }
                    }
                }
            }
        }
        let (below_only, above_only) =
            (below_id.iter().filter(|&&i| i != u32::MAX).count(), above_id.iter().filter(|&&i| i != u32::MAX).count());
        drop(refs);

        let mut below_events: [Vec<Event>; 3] = Default::default();
        let mut above_events: [Vec<Event>; 3] = Default::default();
        for (axis, ev) in events.into_iter().enumerate() {
            sort_events(&mut below_new[axis]);
            sort_events(&mut above_new[axis]);
            below_events[axis] = merge(&ev, &below_id, below_only, &below_new[axis]);
            above_events[axis] = merge(&ev, &above_id, above_only, &above_new[axis]);
        }
        ((below_refs, below_events), (above_refs, above_events))
    }

    /// The part of reference `r` inside `cell`: the primitive clipped exactly ([`PrimitiveSet::clipped_bounds`])
    /// against the cell grown by the padding, then padded again, so clipping keeps a primitive in every cell it
    /// comes within its padding of; never larger than the reference's box or the cell.
    pub(super) fn clip(&self, r: &Ref, cell: &Aabb) -> Aabb {
        let pad = Vec3::splat(r.pad);
        let grown = Aabb { min: cell.min - pad, max: cell.max + pad };
        let c = self.prims.clipped_bounds(r.prim, &grown);
        if c.min.is_nan() || c.max.is_nan() {
            // A misbehaving primitive set: fall back to the conservative box overlap.
            return r.bounds.intersection(cell);
        }
        if c.is_empty() {
            return Aabb::EMPTY;
        }
        Aabb { min: c.min - pad, max: c.max + pad }.intersection(&r.bounds).intersection(cell)
    }
}

/// The two child cells of `cell` split at `pos` on `axis`.
pub(super) fn split_cell(cell: &Aabb, axis: usize, pos: f32) -> (Aabb, Aabb) {
    let (mut below, mut above) = (*cell, *cell);
    below.max[axis] = pos;
    above.min[axis] = pos;
    (below, above)
}

/// The events of `ev` whose references have a new index in `ids` (renumbered, in order), merged with the sorted
/// `new` events.
/// `kept` references (each with one or two events) keep theirs.
pub(super) fn merge(ev: &[Event], ids: &[u32], kept: usize, new: &[Event]) -> Vec<Event> {
    let mut out = Vec::with_capacity(ev.len().min(2 * kept) + new.len());
    let mut j = 0;
    for e in ev {
        let id = ids[e.index()];
        if id == u32::MAX {
            continue;
        }
        let e = Event { pos: e.pos, code: (id << 2) | e.kind() };
        while j < new.len() && event_order(&new[j], &e) == Ordering::Less {
            out.push(new[j]);
            j += 1;
        }
        out.push(e);
    }
    out.extend_from_slice(&new[j..]);
    out
}
