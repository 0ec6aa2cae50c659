//! The grid's traversal: the 3D-DDA of Amanatides and Woo (1987) from the cell where the ray enters the grid,
//! and, for rays from so far away that the rounding of the primitive tests exceeds the cells' margin, a thick
//! walk that visits every cell within that rounding of the ray.
//!
//! **Why the walk is exact.** A primitive hit at `t̂` lies, per axis `i`, within `PRIMITIVE_T_ERROR·|dᵢ||t̂|` of its
//! (padded) box ([`crate::geometry::robust`]), and every cell within `margin` of that box lists it. The walk's own
//! rounding is absolute and small: positions are relative to the grid's corner, the entry point is computed in
//! double precision (one rounding, however far the origin), plane parameters relative to it. So as long as the
//! relative part, `T_SLACK·|dᵢ|·max|t|` over the walk, fits in the margin's cell fraction, the cells the walk
//! visits around parameter `t̂` list the primitive, and the walk may stop in a cell once its best hit lies before
//! the cell's exit. Rays farther away (a thousand cells and more) take the thick walk instead.

use super::UniformGrid;
use crate::accel::{Hit, Nearest, PrimitiveSet, TraversalCounters};
use crate::geometry::robust::T_SLACK;
use crate::geometry::{Ray, Vec3};
use glam::Vec3Swizzles;

/// Steps of the traversal between exact recomputations of the plane parameters.
const RESYNC_STEPS: u64 = 8;

/// What the walk does in each non-empty cell, and when it may stop.
trait CellVisitor {
    /// Tests the primitives `ids` of one cell.
    fn visit(&mut self, ids: &[u32], c: &mut TraversalCounters);
    /// Whether the walk may stop, every cell not visited yet being entered at `t_next` or later.
    fn done(&self, t_next: f32) -> bool;
}

/// Mailboxing (Amanatides and Woo 1987; Kirk and Arvo 1991) without a per-primitive array: a small
/// direct-mapped cache, on the stack of each query, of the primitives the ray has already been tested against. A
/// primitive spanning several cells is then tested once per ray, not once per cell. Nothing is shared between
/// queries, so concurrent queries need no synchronisation; a collision merely evicts an id, which costs a
/// repeated test, never a wrong answer.
struct Mailbox {
    ids: [u32; MAILBOX_SLOTS],
}

/// Slots of the mailbox (a power of two); neighbouring primitives often have consecutive ids, which the low-bit
/// hash spreads over distinct slots.
const MAILBOX_SLOTS: usize = 16;

impl Mailbox {
    #[inline(always)]
    fn new() -> Self {
        Self { ids: [u32::MAX; MAILBOX_SLOTS] }
    }

    /// True if `id` was seen (and not evicted) before; records it otherwise.
    #[inline(always)]
    fn seen(&mut self, id: u32) -> bool {
        let slot = &mut self.ids[id as usize & (MAILBOX_SLOTS - 1)];
        let hit = *slot == id;
        *slot = id;
        hit
    }
}

/// The closest-hit query's visitor.
struct Closest<'a, P: ?Sized> {
    prims: &'a P,
    ray: &'a Ray,
    t_min: f32,
    best: Nearest,
    mailbox: Mailbox,
}

impl<P: PrimitiveSet + ?Sized> CellVisitor for Closest<'_, P> {
    #[inline(always)]
    fn visit(&mut self, ids: &[u32], c: &mut TraversalCounters) {
        for &i in ids {
            // Already tested in an earlier cell: its answer is already in `best`, and with the bound only
            // shrinking since, a miss then is a miss now.
            if self.mailbox.seen(i) {
                continue;
            }
            c.intersection_tests += 1;
            if let Some(h) = self.prims.intersect(i, self.ray, self.t_min, self.best.limit()) {
                self.best.offer(i, h);
            }
        }
    }

    /// A hit before the next cells cannot be beaten by their primitives; one at or beyond their start may be
    /// (or tied by a lower index).
    #[inline(always)]
    fn done(&self, t_next: f32) -> bool {
        self.best.hit.is_some() && self.best.t < t_next
    }
}

/// The any-hit query's visitor.
struct Any<'a, P: ?Sized> {
    prims: &'a P,
    ray: &'a Ray,
    t_min: f32,
    t_max: f32,
    hit: bool,
    mailbox: Mailbox,
}

impl<P: PrimitiveSet + ?Sized> CellVisitor for Any<'_, P> {
    #[inline(always)]
    fn visit(&mut self, ids: &[u32], c: &mut TraversalCounters) {
        for &i in ids {
            if self.hit {
                return;
            }
            if self.mailbox.seen(i) {
                continue; // missed in an earlier cell
            }
            c.intersection_tests += 1;
            self.hit = self.prims.intersect(i, self.ray, self.t_min, self.t_max).is_some();
        }
    }

    #[inline(always)]
    fn done(&self, _: f32) -> bool {
        self.hit
    }
}

/// `a < b`, false when either is NaN.
#[inline(always)]
fn before(a: f32, b: f32) -> bool {
    a < b
}

/// The per-ray set-up shared by both walks.
struct Start {
    /// Parameter where the walk starts (the grid's entry, or `t_min`).
    t_enter: f32,
    /// Length of the walk's parameter interval.
    span: f32,
    /// Entry point relative to the grid's corner.
    entry: Vec3,
    /// Axes along which the ray moves by more than half the margin over the walk (the others keep their cell).
    moving: glam::BVec3A,
    /// Relative rounding of the primitive tests along the walk, per axis, as a distance.
    rho: Vec3,
}

impl UniformGrid {
    /// Nearest hit: the side list, then the cells.
    pub(super) fn closest<P: PrimitiveSet + ?Sized>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> Option<Hit> {
        let mut best = Nearest::new(t_max);
        for &i in &self.side {
            c.intersection_tests += 1;
            if let Some(h) = prims.intersect(i, ray, t_min, best.limit()) {
                best.offer(i, h);
            }
        }
        let t_walk = best.t;
        let mut v = Closest { prims, ray, t_min, best, mailbox: Mailbox::new() };
        self.walk(ray, t_min, t_walk, c, &mut v);
        v.best.hit
    }

    /// Any hit: the side list, then the cells, stopping at the first hit.
    pub(super) fn any<P: PrimitiveSet + ?Sized>(
        &self,
        prims: &P,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
    ) -> bool {
        for &i in &self.side {
            c.intersection_tests += 1;
            if prims.intersect(i, ray, t_min, t_max).is_some() {
                return true;
            }
        }
        let mut v = Any { prims, ray, t_min, t_max, hit: false, mailbox: Mailbox::new() };
        self.walk(ray, t_min, t_max, c, &mut v);
        v.hit
    }

    /// The walk's parameter interval and entry point, or `None` when the ray misses the grid.
    #[inline(always)]
    fn start(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<Start> {
        if self.refs.is_empty() {
            return None;
        }
        let (t_enter, t_end) = self.bounds.intersect_ray(ray, t_min, t_max)?;
        // `o − corner + d·t` in double precision: the difference of two floats and the product of two are exact
        // there, so only the final rounding is left, relative to the entry point's own size.
        let (o, corner, d) = (ray.origin.to_array(), self.bounds.min.to_array(), ray.dir.to_array());
        let entry = Vec3::from_array(
            [0, 1, 2].map(|a| ((f64::from(o[a]) - f64::from(corner[a])) + f64::from(d[a]) * f64::from(t_enter)) as f32),
        );
        let span = t_end - t_enter;
        let adir = ray.dir.abs();
        let moving = (adir * span).cmpgt(self.margin_rel * 0.5) & ray.inv_dir.is_finite_mask();
        let rho = adir * (T_SLACK * t_enter.abs().max(t_end.abs()));
        Some(Start { t_enter, span, entry, moving, rho })
    }

    /// Walks the cells the ray crosses in `(t_min, t_max)`, nearest first, calling the visitor in each non-empty
    /// cell. Every cell walked counts as a node visited.
    #[inline(always)]
    fn walk<V: CellVisitor>(&self, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters, v: &mut V) {
        let Some(Start { t_enter, span, entry, moving, rho }) = self.start(ray, t_min, t_max) else { return };
        if !rho.cmple(self.margin_rel * 0.5).all() {
            return self.walk_thick(ray, &Start { t_enter, span, entry, moving, rho }, c, v);
        }
        if !moving.any() {
            // A walk shorter than half the margin on every axis stays in its entry cell, as far as any list is
            // concerned.
            let idx = (entry * self.inv_cell).floor().max(Vec3::ZERO).min(self.res_f - Vec3::ONE);
            let cu = self.cell_index(idx.x as u32, idx.y as u32, idx.z as u32);
            c.nodes_visited += 1;
            v.visit(&self.refs[self.offsets[cu] as usize..self.offsets[cu + 1] as usize], c);
            return;
        }
        // The three axes are handled together in SIMD lanes: this avoids the unpredictable three-way branch of
        // the textbook loop.
        let res = self.res_f;
        // Rounding at the entry face must not leave the grid, hence the clamp (which also maps NaN into range).
        let idx = (entry * self.inv_cell).floor().max(Vec3::ZERO).min(res - Vec3::ONE);
        let pos = ray.dir.cmpgt(Vec3::ZERO) & moving;
        let neg = ray.dir.cmplt(Vec3::ZERO) & moving;
        let step = Vec3::select(pos, Vec3::ONE, Vec3::select(neg, Vec3::NEG_ONE, Vec3::ZERO));
        // Index of the next plane crossed on each axis; an axis that does not move never crosses one, and its
        // `next` stays infinite.
        let mut plane = idx + Vec3::select(pos, Vec3::ONE, Vec3::ZERO);
        // `(plane · cell − entry) / d` is the parameter of that plane, relative to the entry (finite on moving
        // axes, whose reciprocal is finite). Stepping adds `|cell / d|` to the axis stepped (one add on the
        // loop's critical path); the exact value is recomputed from the plane index in every non-empty cell,
        // where the exit parameter decides whether the walk stops, and every `RESYNC_STEPS` steps in between, so
        // the rounding stays within a few ulps of the distance travelled in the grid.
        let advance = Vec3::select(moving, (self.cell * ray.inv_dir).abs(), Vec3::ZERO);
        let exact = |plane: Vec3| Vec3::select(moving, (plane * self.cell - entry) * ray.inv_dir, Vec3::INFINITY);
        let mut next = exact(plane);
        // Cell-index change for each combination of axes stepped at once (ties step several).
        let (ny, nxy) = (self.res[0] as isize, self.res[0] as isize * self.res[1] as isize);
        let d = [step.x as isize, step.y as isize * ny, step.z as isize * nxy];
        let delta = [0, d[0], d[1], d[0] + d[1], d[2], d[0] + d[2], d[1] + d[2], d[0] + d[1] + d[2]];
        let mut cell = idx.x as isize + idx.y as isize * ny + idx.z as isize * nxy;
        let mut visited = 0u64;
        loop {
            visited += 1;
            let cu = cell as usize;
            if self.occupied[cu / 64] >> (cu % 64) & 1 != 0 {
                next = exact(plane);
                // The parameter where the ray leaves the cell: the nearest of the three next planes.
                let t_exit = next.min_element();
                let (lo, hi) = (self.offsets[cu] as usize, self.offsets[cu + 1] as usize);
                v.visit(&self.refs[lo..hi], c);
                if v.done(t_enter + t_exit) {
                    break;
                }
                // Also stops on NaN, and on an infinite exit (a ray that stays in this cell forever).
                if !before(t_exit, span) {
                    break;
                }
            } else if visited % RESYNC_STEPS == 0 {
                // Empty cells need neither the exit parameter nor the end test on every step: stepping past
                // the end through empty cells only costs steps, and the grid's faces stop the walk anyway.
                next = exact(plane);
                if !before(next.min_element(), span) {
                    break;
                }
            }
            // The axes whose plane comes first (several on a tie).
            let m = next.cmple(next.yzx()) & next.cmple(next.zxy());
            let axes = m.bitmask() as usize;
            // No axis is first only when a NaN (from a NaN or infinite origin) sits in `next`: such a ray hits
            // nothing, and stopping guarantees termination. (At least one axis moves, so an infinite minimum
            // still steps a moving axis and leaves the grid.)
            if axes == 0 {
                break;
            }
            plane += Vec3::select(m, step, Vec3::ZERO);
            // Leaving the grid: past the last plane (`res + 1`) going up, below plane 0 going down.
            if (plane.cmplt(Vec3::ZERO) | plane.cmpgt(res)).any() {
                break;
            }
            cell += delta[axes];
            next += Vec3::select(m, advance, Vec3::ZERO);
        }
        c.nodes_visited += visited;
    }

    /// The thick walk, for rays along which the primitive tests' relative rounding (`rho`, a distance per axis)
    /// exceeds what the margin absorbs: the 3D-DDA of the ray, visiting with each cell every cell within `rho` of
    /// it (a block of `2k + 1` cells per axis, `k = ⌈rho / cell⌉`), each once: the block's new face layer at every
    /// step. A primitive the tests see the ray hit lies within `rho` of the ray, so within the block of the cell
    /// the ray is in at that parameter; and no cell outside the blocks visited so far can be reached before the
    /// current cell's exit, so the walk still stops in the first cell whose exit follows the best hit.
    #[cold]
    #[inline(never)]
    fn walk_thick<V: CellVisitor>(&self, ray: &Ray, s: &Start, c: &mut TraversalCounters, v: &mut V) {
        let res = self.res.map(i64::from);
        let k: [i64; 3] = [0, 1, 2].map(|a| {
            let cells = (s.rho[a] + if s.moving.test(a) { 0.0 } else { ray.dir[a].abs() * s.span }) / self.cell[a];
            (cells.ceil() as i64).clamp(0, res[a])
        });
        let start = (s.entry * self.inv_cell).floor();
        let mut idx: [i64; 3] = [0, 1, 2].map(|a| (start[a] as i64).clamp(0, res[a] - 1));
        let step: [i64; 3] = [0, 1, 2].map(|a| {
            if !s.moving.test(a) {
                0
            } else if ray.dir[a] > 0.0 {
                1
            } else {
                -1
            }
        });
        let mut visited = 0u64;
        // Visits the occupied cells of the box `lo..=hi` (clamped to the grid).
        let mut visit_box = |lo: [i64; 3], hi: [i64; 3], v: &mut V, c: &mut TraversalCounters| {
            let lo = [0, 1, 2].map(|a| lo[a].max(0));
            let hi = [0, 1, 2].map(|a| hi[a].min(res[a] - 1));
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        visited += 1;
                        let cu = self.cell_index(x as u32, y as u32, z as u32);
                        if self.occupied[cu / 64] >> (cu % 64) & 1 != 0 {
                            v.visit(&self.refs[self.offsets[cu] as usize..self.offsets[cu + 1] as usize], c);
                        }
                    }
                }
            }
        };
        visit_box([0, 1, 2].map(|a| idx[a] - k[a]), [0, 1, 2].map(|a| idx[a] + k[a]), v, c);
        // Parameter (relative to the entry) of the next plane on each moving axis.
        let next_plane = |idx: &[i64; 3], a: usize| -> f32 {
            if step[a] == 0 {
                return f32::INFINITY;
            }
            let plane = (idx[a] + i64::from(step[a] > 0)) as f32;
            (plane * self.cell[a] - s.entry[a]) * ray.inv_dir[a]
        };
        loop {
            let next = [0, 1, 2].map(|a| next_plane(&idx, a));
            let a = (0..3).fold(0, |m, a| if next[a] < next[m] { a } else { m });
            let t_exit = next[a];
            if v.done(s.t_enter + t_exit) || !before(t_exit, s.span) {
                break;
            }
            idx[a] += step[a];
            if idx[a] < 0 || idx[a] >= res[a] {
                break;
            }
            // The block's new layer on axis `a`, across the others' current blocks.
            let layer = idx[a] + step[a] * k[a];
            let mut lo = [0, 1, 2].map(|b| idx[b] - k[b]);
            let mut hi = [0, 1, 2].map(|b| idx[b] + k[b]);
            (lo[a], hi[a]) = (layer, layer);
            visit_box(lo, hi, v, c);
        }
        c.nodes_visited += visited;
    }
}
