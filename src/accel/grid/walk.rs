//! The grid's traversal: the 3D-DDA of Amanatides and Woo (1987) from the cell where the ray enters the grid,
//! and, for rays from so far away that the rounding of the primitive tests exceeds the cells' margin, a thick
//! walk that visits every cell within that rounding of the ray.
//!
//! **Why the walk is exact.** A primitive hit at `t̂` lies, per axis `i`, within `PRIMITIVE_T_ERROR·|dᵢ||t̂|` of its
//! (padded) box ([`crate::geometry::robust`]), and every cell within `margin` of that box lists it. The walk's own
//! rounding is of the same two kinds: relative to the distance along the ray (the entry parameter and point, a
//! few `u·|dᵢ||t|`, from however far away the ray comes) and absolute, a few `u` of the grid's extent (plane
//! parameters relative to the entry point, resynchronised often). The absolute part is in the margin's
//! coordinate term. As long as the relative part, within `WALK_T_ERROR·|dᵢ|·max|t|` over the walk, fits in half the
//! margin's cell fraction, the cells the walk visits around parameter `t̂` list the primitive, and the walk may
//! stop in a cell once its best hit lies before the cell's exit. Rays from farther away (a thousand cells and
//! more) take the thick walk instead.

use super::UniformGrid;
use crate::accel::{Hit, Nearest, PrimitiveSet, TraversalCounters, test_primitive};
use crate::geometry::robust::{PRIMITIVE_T_ERROR, UNIT_ROUNDOFF, gamma};
use crate::geometry::{Ray, Vec3};
use glam::Vec3Swizzles;

/// Steps of the traversal between exact recomputations of the plane parameters.
const RESYNC_STEPS: u64 = 8;

/// The rounding of a walk relative to the distance along the ray: the primitive tests' `PRIMITIVE_T_ERROR`
/// (16u), the entry parameter's `γ₃` and the entry point's `2u` (`o − corner + d·t`, on each axis relative to
/// `|dᵢ||t|`), and `u` for adding the entry parameter back to a cell's exit: 22u, rounded up to 24u.
const WALK_T_ERROR: f32 = 24.0 * UNIT_ROUNDOFF;
const _: () = assert!(WALK_T_ERROR >= PRIMITIVE_T_ERROR + gamma(3) + 3.0 * UNIT_ROUNDOFF);

/// What the walk does in each non-empty cell, and when it may stop.
trait CellVisitor {
    /// Tests the primitives `ids` of one cell; returns [`CellVisitor::done`] for `t_next`.
    fn visit(&mut self, ids: &[u32], t_next: f32, c: &mut TraversalCounters) -> bool;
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
    fn visit(&mut self, ids: &[u32], t_next: f32, c: &mut TraversalCounters) -> bool {
        for &i in ids {
            // Already tested in an earlier cell: its answer is already in `best`, and with the bound only
            // shrinking since, a miss then is a miss now.
            if self.mailbox.seen(i) {
                continue;
            }
            c.intersection_tests += 1;
            test_primitive::<P, false>(self.prims, i, self.ray, self.t_min, &mut self.best);
        }
        self.done(t_next)
    }

    /// A hit before the next cells cannot be beaten by their primitives; one at or beyond their start may be
    /// (or tied by a lower index). Before any hit `best.t` is the interval's end.
    #[inline(always)]
    fn done(&self, t_next: f32) -> bool {
        self.best.t < t_next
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
    fn visit(&mut self, ids: &[u32], _: f32, c: &mut TraversalCounters) -> bool {
        for &i in ids {
            if self.mailbox.seen(i) {
                continue; // missed in an earlier cell
            }
            c.intersection_tests += 1;
            if self.prims.intersect(i, self.ray, self.t_min, self.t_max).is_some() {
                self.hit = true;
                return true;
            }
        }
        false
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
    /// Axes along which the ray moves by more than half the margin over the walk (the others keep their cell;
    /// a moving axis has a finite reciprocal within the supported range).
    moving: glam::BVec3A,
    /// The rounding relative to the distance along the ray, on each axis, as a distance: the primitive tests'
    /// and the walk's, within [`WALK_T_ERROR`] of `|dᵢ|` times the largest parameter of the walk.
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
            test_primitive::<P, false>(prims, i, ray, t_min, &mut best);
        }
        let t_walk = best.t;
        let mut v = Closest { prims, ray, t_min, best, mailbox: Mailbox::new() };
        self.walk(ray, t_min, t_walk, c, &mut v);
        v.best.hit()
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
        // Relative to the grid's corner, so cell planes are simply `k · cell`. The rounding of the entry point is
        // `u·|oᵢ − cornerᵢ| + u·|dᵢ t|` on axis `i`, which the relative allowance below covers: a far origin moves
        // it along the ray, not off it.
        let entry = ray.origin - self.bounds.min + ray.dir * t_enter;
        let span = t_end - t_enter;
        let adir = ray.dir.abs();
        let moving = (adir * span).cmpgt(self.half_margin_rel);
        let rho = adir * (WALK_T_ERROR * t_enter.abs().max(t_end.abs()));
        Some(Start { t_enter, span, entry, moving, rho })
    }

    /// Walks the cells the ray crosses in `(t_min, t_max)`, nearest first, calling the visitor in each non-empty
    /// cell. Every cell walked counts as a node visited.
    #[inline(always)]
    fn walk<V: CellVisitor>(&self, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters, v: &mut V) {
        let Some(Start { t_enter, span, entry, moving, rho }) = self.start(ray, t_min, t_max) else { return };
        if !rho.cmple(self.half_margin_rel).all() {
            return self.walk_thick(ray, &Start { t_enter, span, entry, moving, rho }, c, v);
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
        // `plane · slope + offset` is the parameter of that plane, relative to the entry: finite on moving axes,
        // whose reciprocal is finite (the other lanes, possibly `0 · ∞`, are discarded). Stepping adds `|slope|`
        // to the axis stepped (one add on the loop's critical path); the exact value is recomputed from the plane
        // index in every non-empty cell, where the exit parameter decides whether the walk stops, and every
        // `RESYNC_STEPS` steps in between, so the rounding stays within a few ulps of the distance travelled in
        // the grid.
        let slope = self.cell * ray.inv_dir;
        let offset = -entry * ray.inv_dir;
        let advance = Vec3::select(moving, slope.abs(), Vec3::ZERO);
        let exact = |plane: Vec3| Vec3::select(moving, plane * slope + offset, Vec3::INFINITY);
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
                if v.visit(&self.refs[lo..hi], t_enter + t_exit, c) {
                    break;
                }
                // Also stops on NaN, and on an infinite exit (a ray that stays in this cell forever).
                if !before(t_exit, span) {
                    break;
                }
            } else if visited.is_multiple_of(RESYNC_STEPS) {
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
            // nothing, and stopping guarantees termination. (When no axis moves, every `next` is infinite and the
            // exit tests above stop the walk within `RESYNC_STEPS` steps.)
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

    /// The thick walk, for rays along which the rounding relative to the distance (`rho`, a distance per axis)
    /// exceeds what the margin absorbs: the 3D-DDA of the ray, visiting with each cell
    /// every cell within `rho` of it (a block of `2k + 1` cells per axis, `k = ⌈rho / cell⌉`), each once: the
    /// block's new face layer at every step. A primitive the tests see the ray hit lies within `rho` of the ray, so within the block of the cell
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
                            // No stop inside a block: its other cells may hold nearer hits.
                            let ids = &self.refs[self.offsets[cu] as usize..self.offsets[cu + 1] as usize];
                            v.visit(ids, f32::NEG_INFINITY, c);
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
