//! `grid`: a uniform grid of cubic cells over the scene's bounds, each cell listing the primitives whose bounds
//! overlap it.
//!
//! **Resolution.** About `λ·N` cells for `N` primitives, shaped like the scene's bounds so that cells are
//! (nearly) cubes: with extents `e` and volume `V`, each axis gets `e_i · ∛(λN / V)` cells. This is the
//! heuristic of Cleary, Wyvill, Birtwistle and Vatti, "Multiprocessor ray tracing", Computer Graphics Forum
//! 5(1), 1986 (technical report 1983), analysed by Devillers, "The macro-regions: an efficient space
//! subdivision structure for ray tracing", Eurographics 1989 (report 1988). A flat axis (extent much smaller than
//! a cell) gets one cell and the cells are spread over the remaining axes instead.
//!
//! **Build.** In parallel and deterministic: one pass counts the references of every cell, an exclusive prefix
//! sum turns the counts into offsets (`cells + 1` of them), a second pass writes primitive ids into one flat
//! array, and each cell's ids are then sorted, so the result does not depend on the thread count. Primitives
//! that span many cells are tested slab by slab and row by row with [`PrimitiveSet::clipped_bounds`], so a large
//! triangle is only listed in the cells it really crosses (the diagonal of a floor, not its whole box).
//!
//! **Traversal.** The 3D-DDA of Amanatides and Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing",
//! Eurographics 1987: from the cell where the ray enters the grid, step into whichever neighbour the ray
//! reaches first. A primitive can span several cells, so a hit found in a cell may lie beyond it, where a nearer
//! primitive of a later cell could still be; a closest-hit query therefore stops only when its best hit lies
//! within the current cell's parametric interval. Shadow rays stop at the first hit. A small per-query mailbox
//! keeps a primitive spanning several cells from being tested once per cell. Most of the time goes into
//! stepping through empty cells, so the step is kept short: the three axes sit in SIMD lanes (no unpredictable
//! three-way branch), the next plane parameters advance by one add and are recomputed exactly in every
//! non-empty cell and every few steps, and a one-bit-per-cell occupancy map, small enough to stay in cache,
//! says which cells have a list at all.
//!
//! **Robustness.** Cell boundaries computed by the traversal and by the build round differently, so every
//! primitive is also listed in the cells within a small margin of its bounds; a hit at a boundary is then found
//! from either side. Primitives whose bounds are not finite (or are empty) are kept in a side list that every ray
//! tests, so the answer stays exact whatever the input.
//!
//! **Parameters.** `lambda` (cells per primitive, default 8, measured: see `DEFAULT_LAMBDA`), `max_cells`
//! (default 2²⁴) and `separate_large` (default 1). The grid's weakness is a small, detailed object in a large
//! scene box (the "teapot in a stadium"): the sphereflake's floor makes the flake fill under 1 % of the box.
//! `separate_large=1` keeps a few primitives spanning half the scene (the floor) out of the cells, in the side
//! list, and fits the grid to the rest; `separate_large=0` gives the textbook structure over the whole scene.

use super::{AccelError, AccelParams, AccelStats, Accelerator, Build, Hit, ParamSpec, PrimitiveSet, TraversalCounters};
use crate::geometry::{Aabb, Ray, Vec3};
use glam::Vec3Swizzles;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// Cells per primitive, chosen by measurement with the large primitives kept out of the cells (the default).
/// Render seconds, 640×480, 2 spp, 2 threads (`raylab render SCENE --accel grid --accel-param lambda=L`, one
/// run each on an otherwise idle machine, 2026-12-13; bvh for comparison):
///
/// | scene                          | λ = 4 | λ = 8 | λ = 16 | λ = 64 | λ = 64, whole scene | bvh   |
/// |--------------------------------|-------|-------|--------|--------|---------------------|-------|
/// | sphereflake level 5            | 0.622 | 0.655 | 0.682  | 0.920  | 1.124               | 0.381 |
/// | bunny, 35,947 spheres          | 0.177 | 0.176 | 0.173  | 0.189  | 0.477               | 0.120 |
/// | bunny, 69,451 triangles        | 0.257 | 0.248 | 0.210  | 0.241  | 0.778               | 0.124 |
///
/// Fitting the grid to the objects rather than to the floor is worth 1.7–3.2×; with it, the textbook λ of a
/// few cells per primitive is right again: 8 is within 6 % of the best on the sphere scenes and 18 % on the
/// triangles (where 16 is best), at a ninth of the cells of 64. (The whole-scene grid needed λ = 64 to reach 1.0–1.1 s on the sphereflake.)
const DEFAULT_LAMBDA: f64 = 8.0;
const DEFAULT_LAMBDA_TEXT: &str = "8";

/// Default cap on the cell count: 2²⁴ cells keep the offsets array at 64 MiB.
const DEFAULT_MAX_CELLS: u64 = 1 << 24;
const DEFAULT_MAX_CELLS_TEXT: &str = "16777216";
/// Largest accepted `max_cells` (a 512 MiB offsets array).
const MAX_MAX_CELLS: u64 = 1 << 27;

/// Most cells on one axis: plane indices are exact in `f32` up to 2²⁴.
const MAX_AXIS_CELLS: f64 = (1u32 << 24) as f64;

/// Reference budget: at most this many references per primitive on average (coincident or huge primitives would
/// otherwise each be listed in every cell: `N · λN` references), and never more than [`MAX_REFS`] in total
/// beyond one per primitive. The resolution is halved until the estimate fits.
const REFS_PER_PRIM: u64 = 64;
/// Absolute cap on references (256 MiB of ids).
const MAX_REFS: u64 = 1 << 26;

/// Primitives whose box covers more cells than this are refined with clipped bounds; below it the box is used
/// as is (refining costs more than a few extra references).
const REFINE_MIN_CELLS: u64 = 8;

/// Overlap margin as a fraction of a cell, and in units of the largest coordinate, absorbing the rounding of
/// the traversal's cell boundaries and of hit distances.
const MARGIN_CELL_FRACTION: f32 = 1e-3;
const MARGIN_COORD_ULPS: f32 = 8.0 * f32::EPSILON;

/// A uniform grid: a flat cell→primitive-list array traversed by a 3D-DDA.
#[derive(Clone, Debug)]
pub struct UniformGrid {
    /// The grid's box: the scene's bounds, slightly padded so that no axis has zero extent.
    bounds: Aabb,
    /// Cells per axis (each at least 1; all 1 for an empty grid).
    res: [u32; 3],
    /// `res` as floats, for the traversal.
    res_f: Vec3,
    /// Edge lengths of a cell.
    cell: Vec3,
    /// Reciprocals of `cell`.
    inv_cell: Vec3,
    /// Margin added around primitive bounds when listing them in cells.
    margin: Vec3,
    /// `offsets[c]..offsets[c + 1]` is cell `c`'s range in `refs`, for cell `c = x + nx·(y + ny·z)`.
    offsets: Vec<u32>,
    /// Primitive ids of all cells, each cell's ids ascending.
    refs: Vec<u32>,
    /// One bit per cell, set when the cell is not empty: 1/32 of the offsets' size, so that stepping through
    /// empty space (most of a grid) reads memory that stays in cache.
    occupied: Vec<u64>,
    /// Primitives no cell holds, tested by every ray: those with non-finite or empty bounds, and with
    /// `separate_large` the few large ones.
    side: Vec<u32>,
    /// Bounds of all primitives with finite bounds (the grid's box without `separate_large`).
    scene: Aabb,
    /// Whether large primitives were kept out of the cells.
    separate_large: bool,
    /// Primitive count of the set the grid was built over.
    count: u32,
    /// Non-empty cells.
    leaves: u64,
}

impl Build for UniformGrid {
    const NAME: &'static str = "grid";
    const SUMMARY: &'static str = "uniform grid, about lambda*N cubic cells, 3D-DDA traversal (Amanatides & Woo 1987)";
    const PARAMS: &'static [ParamSpec] = &[
        ParamSpec {
            key: "lambda",
            default: DEFAULT_LAMBDA_TEXT,
            help: "cells per primitive (Cleary/Devillers heuristic), 0.01 to 1024",
        },
        ParamSpec {
            key: "max_cells",
            default: DEFAULT_MAX_CELLS_TEXT,
            help: "largest number of cells (4 bytes each), 1 to 134217728",
        },
        ParamSpec {
            key: "separate_large",
            default: "1",
            help: "1: keep a few large primitives (spanning half the scene, e.g. a floor) out of the cells, tested by \
                   every ray, and fit the grid to the rest; 0: the grid covers the whole scene",
        },
    ];

    fn build<P: PrimitiveSet + ?Sized>(prims: &P, params: &AccelParams) -> Result<Self, AccelError> {
        let lambda = params.get("lambda", DEFAULT_LAMBDA, 0.01, 1024.0)?;
        let max_cells = params.get("max_cells", DEFAULT_MAX_CELLS, 1, MAX_MAX_CELLS)?;
        let separate_large = params.get("separate_large", 1u32, 0, 1)? == 1;
        Ok(Self::build_with(prims, lambda, max_cells, separate_large))
    }
}

/// With `separate_large`, a primitive is large when its box spans at least this fraction of the scene's
/// extent on all axes but one (of those with extent): a floor, a wall, a sky sphere.
const LARGE_FRACTION: f32 = 0.5;
/// Large primitives are separated only when there are at most `max(N / LARGE_SHARE, LARGE_MIN)` of them: a
/// scene made of large primitives is left to the grid.
const LARGE_SHARE: usize = 256;
/// See [`LARGE_SHARE`].
const LARGE_MIN: usize = 16;

/// Whether box `b` is large in a scene of bounds `scene` (see [`LARGE_FRACTION`]).
fn is_large(b: &Aabb, scene: &Aabb) -> bool {
    let (e, s) = (b.extent(), scene.extent());
    let axes = (0..3).filter(|&a| s[a] > 0.0).count();
    let wide = (0..3).filter(|&a| s[a] > 0.0 && e[a] >= LARGE_FRACTION * s[a]).count();
    wide >= 1 && wide + 1 >= axes
}

/// Whether a primitive box can be placed in cells: finite corners, finite extent, not empty.
fn placeable(b: &Aabb) -> bool {
    b.min.is_finite() && b.max.is_finite() && (b.max - b.min).is_finite() && !b.is_empty()
}

/// Cells per axis for about `target` cubic cells over a box of edge lengths `ext` (Cleary et al. 1983), at most
/// `max_cells` in total. Axes thinner than a cell get one cell and the others share the target.
fn resolution(ext: [f64; 3], target: f64, max_cells: u64) -> [u32; 3] {
    let target = target.clamp(1.0, max_cells as f64);
    let mut res = [1u32; 3];
    let mut active = [true; 3];
    // Each round either settles all remaining axes or retires at least one, so three rounds suffice.
    for _ in 0..3 {
        let d = active.iter().filter(|&&a| a).count();
        if d == 0 {
            break;
        }
        let vol: f64 = (0..3).filter(|&a| active[a]).map(|a| ext[a]).product();
        let side = (vol / target).powf(1.0 / d as f64);
        let mut retired = false;
        for a in 0..3 {
            if active[a] && ext[a] < side {
                active[a] = false;
                retired = true;
            }
        }
        if !retired {
            for a in 0..3 {
                if active[a] {
                    res[a] = (ext[a] / side).round().clamp(1.0, MAX_AXIS_CELLS) as u32;
                }
            }
            break;
        }
    }
    // Rounding may overshoot the cap: shave the longest axis until it fits (keeps the cells nearly cubic).
    while res.iter().map(|&r| u64::from(r)).product::<u64>() > max_cells {
        let a = (0..3).max_by_key(|&a| res[a]).unwrap_or(0);
        res[a] -= (res[a] / 16).max(1);
    }
    res
}

/// Exclusive prefix sum in place, in parallel (chunk sums, a scan of the chunk sums, then each chunk); returns
/// the total.
fn exclusive_scan(v: &mut [u32]) -> u64 {
    const CHUNK: usize = 1 << 15;
    let sums: Vec<u64> = v.par_chunks(CHUNK).map(|c| c.iter().map(|&x| u64::from(x)).sum()).collect();
    let mut bases = Vec::with_capacity(sums.len());
    let mut total = 0u64;
    for s in sums {
        bases.push(total);
        total += s;
    }
    v.par_chunks_mut(CHUNK).zip(bases).for_each(|(c, base)| {
        let mut acc = base;
        for x in c {
            let n = u64::from(*x);
            *x = acc as u32;
            acc += n;
        }
    });
    total
}

/// Splits `refs` into the id lists of consecutive blocks of cells, for parallel work on cells.
fn cell_blocks<'a>(offsets: &[u32], mut refs: &'a mut [u32], block: usize) -> Vec<(usize, &'a mut [u32])> {
    let cells = offsets.len().saturating_sub(1);
    let mut out = Vec::with_capacity(cells.div_ceil(block.max(1)));
    let mut c = 0;
    while c < cells {
        let end = (c + block).min(cells);
        let len = (offsets[end] - offsets[c]) as usize;
        let (head, tail) = refs.split_at_mut(len);
        out.push((c, head));
        refs = tail;
        c = end;
    }
    out
}

/// The occupancy bitmap of the cells described by `offsets`: bit `c % 64` of word `c / 64` is set when cell `c`
/// is not empty.
fn occupancy(offsets: &[u32]) -> Vec<u64> {
    let cells = offsets.len().saturating_sub(1);
    (0..cells.div_ceil(64).max(1))
        .into_par_iter()
        .map(|k| {
            let first = k * 64;
            (first..(first + 64).min(cells))
                .fold(0u64, |bits, c| bits | u64::from(offsets[c] != offsets[c + 1]) << (c - first))
        })
        .collect()
}

/// Sorts every cell's ids, in parallel, so that the grid is the same whatever order threads wrote them in.
fn sort_cells(offsets: &[u32], refs: &mut [u32]) {
    const BLOCK: usize = 1 << 12;
    cell_blocks(offsets, refs, BLOCK).into_par_iter().for_each(|(first, ids)| {
        let base = offsets[first];
        let end = (first + BLOCK).min(offsets.len() - 1);
        for c in first..end {
            let (lo, hi) = ((offsets[c] - base) as usize, (offsets[c + 1] - base) as usize);
            ids[lo..hi].sort_unstable();
        }
    });
}

impl UniformGrid {
    /// Builds the grid with about `lambda` cells per primitive and at most `max_cells` cells. With
    /// `separate_large`, a few primitives spanning half the scene (see `LARGE_FRACTION`) are kept out of the
    /// cells and tested by every ray, and the grid covers the remaining primitives only.
    pub fn build_with<P: PrimitiveSet + ?Sized>(prims: &P, lambda: f64, max_cells: u64, separate_large: bool) -> Self {
        let n = prims.len().min(u32::MAX as usize) as u32;
        let boxes: Vec<Aabb> = (0..n).into_par_iter().map(|i| prims.bounds(i)).collect();
        let union = |keep: &(dyn Fn(usize) -> bool + Sync)| {
            (0..boxes.len())
                .into_par_iter()
                .filter(|&i| keep(i))
                .fold(|| Aabb::EMPTY, |acc, i| acc.union(&boxes[i]))
                .reduce(|| Aabb::EMPTY, |a, b| a.union(&b))
        };
        let all = union(&|i| placeable(&boxes[i]));
        // Which primitives the cells hold; the others go to the side list that every ray tests.
        let mut gridded: Vec<bool> = boxes.par_iter().map(placeable).collect();
        if separate_large {
            let large: Vec<u32> =
                (0..n).into_par_iter().filter(|&i| gridded[i as usize] && is_large(&boxes[i as usize], &all)).collect();
            if large.len() <= (n as usize / LARGE_SHARE).max(LARGE_MIN) {
                for &i in &large {
                    gridded[i as usize] = false;
                }
            }
        }
        let side: Vec<u32> = (0..n).into_par_iter().filter(|&i| !gridded[i as usize]).collect();
        let scene = union(&|i| gridded[i]);

        let mut grid = Self {
            bounds: Aabb::EMPTY,
            res: [1; 3],
            res_f: Vec3::ONE,
            cell: Vec3::ONE,
            inv_cell: Vec3::ONE,
            margin: Vec3::ZERO,
            offsets: vec![0, 0],
            refs: Vec::new(),
            occupied: vec![0],
            side,
            scene: all,
            separate_large,
            count: n,
            leaves: 0,
        };
        if scene.is_empty() {
            return grid; // nothing for the cells: the walk returns at once
        }

        // Pad so that a flat or point-like scene still has a box of positive volume (and a ray in its plane
        // still enters it); the padding is far below any cell.
        let max_abs = scene.min.abs().max(scene.max.abs()).max_element();
        let pad = (scene.extent().max_element() * 1e-5).max(max_abs * MARGIN_COORD_ULPS).max(1e-20);
        let bounds = Aabb { min: scene.min - Vec3::splat(pad), max: scene.max + Vec3::splat(pad) };
        let ext = bounds.max - bounds.min;
        if !ext.is_finite() {
            // Coordinates near f32::MAX: the grid's arithmetic would overflow, so every primitive is tested.
            grid.side = (0..n).collect();
            return grid;
        }
        grid.bounds = bounds;
        let ext64 = [f64::from(ext.x), f64::from(ext.y), f64::from(ext.z)];
        let placed = u64::from(n) - grid.side.len() as u64;
        let grid_boxes = || (0..n).into_par_iter().filter(|&i| gridded[i as usize]).map(|i| &boxes[i as usize]);
        let budget = (REFS_PER_PRIM * placed).min(MAX_REFS).max(placed);

        // Cleary/Devillers resolution, then halved while the references would exceed the budget (estimated from
        // the boxes, an upper bound of the refined count).
        let mut target = lambda * placed as f64;
        loop {
            grid.set_resolution(resolution(ext64, target, max_cells));
            let estimate: u64 =
                grid_boxes().map(|b| grid.cell_range(b).map_or(0, |(lo, hi)| range_cells(lo, hi))).sum();
            if estimate <= budget || grid.cell_count() == 1 {
                break;
            }
            target = (grid.cell_count() as f64 / 2.0).min(target / 2.0);
        }

        // Counting pass and prefix sum.
        let cells = grid.cell_count();
        let counts: Vec<AtomicU32> = (0..=cells).into_par_iter().map(|_| AtomicU32::new(0)).collect();
        (0..n).into_par_iter().filter(|&i| gridded[i as usize]).for_each(|i| {
            grid.for_each_cell(prims, i, &boxes[i as usize], |c| {
                counts[c].fetch_add(1, Ordering::Relaxed);
            });
        });
        let mut offsets: Vec<u32> = counts.into_iter().map(AtomicU32::into_inner).collect();
        let total = exclusive_scan(&mut offsets) as usize;

        // Fill pass: each reference claims a slot of its cell, then each cell is sorted (determinism).
        let cursors: Vec<AtomicU32> = offsets[..cells].par_iter().map(|&o| AtomicU32::new(o)).collect();
        let slots: Vec<AtomicU32> = (0..total).into_par_iter().map(|_| AtomicU32::new(0)).collect();
        (0..n).into_par_iter().filter(|&i| gridded[i as usize]).for_each(|i| {
            grid.for_each_cell(prims, i, &boxes[i as usize], |c| {
                let at = cursors[c].fetch_add(1, Ordering::Relaxed);
                slots[at as usize].store(i, Ordering::Relaxed);
            });
        });
        drop(cursors);
        let mut refs: Vec<u32> = slots.into_iter().map(AtomicU32::into_inner).collect();
        sort_cells(&offsets, &mut refs);

        grid.occupied = occupancy(&offsets);
        grid.leaves = offsets.par_windows(2).filter(|w| w[0] != w[1]).count() as u64;
        grid.offsets = offsets;
        grid.refs = refs;
        grid
    }

    /// Sets the resolution and the derived cell size and margin.
    fn set_resolution(&mut self, res: [u32; 3]) {
        self.res = res;
        self.res_f = Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32);
        let ext = self.bounds.max - self.bounds.min;
        self.cell = ext / Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32);
        self.inv_cell = self.cell.recip();
        let max_abs = self.bounds.min.abs().max(self.bounds.max.abs()).max_element();
        self.margin = self.cell * MARGIN_CELL_FRACTION + Vec3::splat(max_abs * MARGIN_COORD_ULPS);
    }

    /// Number of cells.
    fn cell_count(&self) -> usize {
        self.res.iter().map(|&r| r as usize).product()
    }

    /// Index of cell `(x, y, z)`.
    #[inline]
    fn cell_index(&self, x: u32, y: u32, z: u32) -> usize {
        x as usize + self.res[0] as usize * (y as usize + self.res[1] as usize * z as usize)
    }

    /// The inclusive cell range a box (grown by the margin) overlaps, clamped to the grid, or `None` for an empty
    /// box.
    fn cell_range(&self, b: &Aabb) -> Option<([u32; 3], [u32; 3])> {
        if b.is_empty() {
            return None;
        }
        let lo = ((b.min - self.margin - self.bounds.min) * self.inv_cell).floor();
        let hi = ((b.max + self.margin - self.bounds.min) * self.inv_cell).floor();
        // `as u32` saturates and maps NaN to 0, so the clamp below keeps any input in range.
        let clamp = |v: f32, a: usize| (v.max(0.0) as u32).min(self.res[a] - 1);
        Some(([clamp(lo.x, 0), clamp(lo.y, 1), clamp(lo.z, 2)], [clamp(hi.x, 0), clamp(hi.y, 1), clamp(hi.z, 2)]))
    }

    /// The box of the cells `lo..=hi`, grown by the margin.
    fn cells_box(&self, lo: [u32; 3], hi: [u32; 3]) -> Aabb {
        let lo = Vec3::new(lo[0] as f32, lo[1] as f32, lo[2] as f32);
        let hi = Vec3::new(hi[0] as f32 + 1.0, hi[1] as f32 + 1.0, hi[2] as f32 + 1.0);
        Aabb {
            min: self.bounds.min + lo * self.cell - self.margin,
            max: self.bounds.min + hi * self.cell + self.margin,
        }
    }

    /// Calls `f` with every cell primitive `i` (of bounds `b`) is listed in. Primitives covering many cells are
    /// clipped to each slab of cells along z, then to each row along y, so only cells near the primitive itself
    /// are listed. Count and fill passes both use this, so they agree.
    fn for_each_cell<P: PrimitiveSet + ?Sized>(&self, prims: &P, i: u32, b: &Aabb, mut f: impl FnMut(usize)) {
        let Some((lo, hi)) = self.cell_range(b) else { return };
        let boxed = |lo: [u32; 3], hi: [u32; 3], f: &mut dyn FnMut(usize)| {
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        f(self.cell_index(x, y, z));
                    }
                }
            }
        };
        if range_cells(lo, hi) < REFINE_MIN_CELLS {
            boxed(lo, hi, &mut f);
            return;
        }
        for z in lo[2]..=hi[2] {
            let slab = prims.clipped_bounds(i, &self.cells_box([lo[0], lo[1], z], [hi[0], hi[1], z]));
            let Some((slo, shi)) = self.cell_range(&slab) else { continue };
            let (ylo, yhi) = (slo[1].max(lo[1]), shi[1].min(hi[1]));
            let (xlo, xhi) = (slo[0].max(lo[0]), shi[0].min(hi[0]));
            for y in ylo..=yhi {
                if xhi <= xlo + 1 {
                    boxed([xlo, y, z], [xhi, y, z], &mut f);
                    continue;
                }
                let row = prims.clipped_bounds(i, &self.cells_box([xlo, y, z], [xhi, y, z]));
                let Some((rlo, rhi)) = self.cell_range(&row) else { continue };
                boxed([rlo[0].max(xlo), y, z], [rhi[0].min(xhi), y, z], &mut f);
            }
        }
    }

    /// Walks the cells the ray crosses in `(t_min, t_max)`, nearest first (Amanatides and Woo 1987), calling
    /// `visit(ids, t_exit, counters)` for each non-empty cell with the parameter where the ray leaves it;
    /// `visit` returns `true` to stop. Every cell walked counts as a node visited.
    #[inline(always)]
    fn walk(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        c: &mut TraversalCounters,
        mut visit: impl FnMut(&[u32], f32, &mut TraversalCounters) -> bool,
    ) {
        if self.refs.is_empty() {
            return; // also keeps the empty box, which the slab test does not reject, from being walked
        }
        let Some((t_enter, t_end)) = self.bounds.intersect_ray(ray, t_min, t_max) else { return };
        // Positions relative to the grid's corner, so cell planes are simply `k · cell`, and parameters relative
        // to the entry point, so their rounding error scales with the distance travelled in the grid, not with
        // the distance from a far-away origin. The three axes are handled together in SIMD lanes: this avoids
        // the unpredictable three-way branch of the textbook loop.
        let entry = ray.origin - self.bounds.min + ray.dir * t_enter;
        let t_end = t_end - t_enter;
        let res = self.res_f;
        // Rounding at the entry face must not leave the grid, hence the clamp (which also maps NaN into range).
        let idx = (entry * self.inv_cell).floor().max(Vec3::ZERO).min(res - Vec3::ONE);
        let pos = ray.dir.cmpgt(Vec3::ZERO);
        let moving = pos | ray.dir.cmplt(Vec3::ZERO);
        let step = Vec3::select(pos, Vec3::ONE, Vec3::select(moving, Vec3::NEG_ONE, Vec3::ZERO));
        // Index of the next plane crossed on each axis; a zero direction component never crosses one, and its
        // `next` stays infinite (rather than the NaN or infinity `0 · inv_dir` would give).
        let mut plane = idx + Vec3::select(pos, Vec3::ONE, Vec3::ZERO);
        // `plane · slope + offset` is the parameter of that plane. Stepping adds `|slope|` to the axis stepped
        // (one add on the loop's critical path); the exact value is recomputed from the plane index in every
        // non-empty cell, where the exit parameter decides whether a hit is accepted, and every
        // `RESYNC_STEPS` steps in between, so the rounding error stays within a few ulps (far inside the
        // margin) however long the ray.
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
                if visit(&self.refs[lo..hi], t_enter + t_exit, c) {
                    break;
                }
                // Also stops on NaN, and on an infinite exit (a ray that stays in this cell forever).
                if !before(t_exit, t_end) {
                    break;
                }
            } else if visited % RESYNC_STEPS == 0 {
                // Empty cells need neither the exit parameter nor the end test on every step: stepping past
                // `t_end` through empty cells only costs steps, and the grid's faces stop the walk anyway.
                next = exact(plane);
                if !before(next.min_element(), t_end) {
                    break;
                }
            }
            // The axes whose plane comes first (several on a tie).
            let m = next.cmple(next.yzx()) & next.cmple(next.zxy());
            let axes = m.bitmask() as usize;
            // No axis is first only when a NaN (from a NaN or infinite origin) sits in `next`: such a ray hits
            // nothing, and stopping guarantees termination.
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
}

/// Mailboxing (Amanatides and Woo 1987; Kirk and Arvo 1991) without a per-primitive array: a small
/// direct-mapped cache, on the stack of each query, of the primitives the ray has already been tested against. A
/// primitive spanning several cells is then tested once per ray, not once per cell. Nothing is shared between
/// queries, so concurrent queries need no synchronisation; a collision merely evicts an id, which costs a
/// repeated test, never a wrong answer.
struct Mailbox {
    ids: [u32; MAILBOX_SLOTS],
}

/// Steps of the traversal between exact recomputations of the plane parameters.
const RESYNC_STEPS: u64 = 8;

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

/// `a < b`, false when either is NaN.
#[inline(always)]
fn before(a: f32, b: f32) -> bool {
    a < b
}

/// Number of cells in the inclusive range `lo..=hi`.
fn range_cells(lo: [u32; 3], hi: [u32; 3]) -> u64 {
    (0..3).map(|a| u64::from(hi[a] - lo[a]) + 1).product()
}

impl<P: PrimitiveSet + ?Sized> Accelerator<P> for UniformGrid {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn closest_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_best = t_max;
        for &i in &self.side {
            c.intersection_tests += 1;
            if let Some((t, u, v)) = prims.intersect(i, ray, t_min, t_best) {
                t_best = t;
                best = Some(Hit { t, prim: i, u, v });
            }
        }
        let mut mailbox = Mailbox::new();
        self.walk(ray, t_min, t_best, c, |ids, t_exit, c| {
            for &i in ids {
                // Already tested in an earlier cell: its answer is already in `best`, and with the bound only
                // shrinking since, a miss then is a miss now.
                if mailbox.seen(i) {
                    continue;
                }
                c.intersection_tests += 1;
                if let Some((t, u, v)) = prims.intersect(i, ray, t_min, t_best) {
                    t_best = t;
                    best = Some(Hit { t, prim: i, u, v });
                }
            }
            // A hit beyond this cell may be beaten by a primitive of a later cell; one inside it cannot.
            best.is_some() && t_best <= t_exit
        });
        best
    }

    fn any_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> bool {
        for &i in &self.side {
            c.intersection_tests += 1;
            if prims.intersect(i, ray, t_min, t_max).is_some() {
                return true;
            }
        }
        let mut hit = false;
        let mut mailbox = Mailbox::new();
        self.walk(ray, t_min, t_max, c, |ids, _, c| {
            for &i in ids {
                if mailbox.seen(i) {
                    continue; // missed in an earlier cell
                }
                c.intersection_tests += 1;
                if prims.intersect(i, ray, t_min, t_max).is_some() {
                    hit = true;
                    return true;
                }
            }
            false
        });
        hit
    }

    fn stats(&self) -> AccelStats {
        let refs = (self.refs.len() + self.side.len()) as u64;
        let bytes = std::mem::size_of::<Self>()
            + self.offsets.capacity() * 4
            + self.refs.capacity() * 4
            + self.side.capacity() * 4
            + self.occupied.capacity() * 8;
        let leaves = self.leaves;
        AccelStats {
            nodes: self.cell_count() as u64,
            leaves,
            max_depth: 0,
            bytes: bytes as u64,
            primitive_refs: refs,
            avg_prims_per_leaf: if leaves == 0 { 0.0 } else { self.refs.len() as f64 / leaves as f64 },
            sah_cost: None,
            ..Default::default()
        }
    }

    fn validate(&self, prims: &P) -> Result<(), String> {
        let n = prims.len();
        if self.count as usize != n {
            return Err(format!("built over {} primitives, the set has {n}", self.count));
        }
        let slots = self.cell_count();
        if self.offsets.len() != slots + 1 || self.occupied.len() != slots.div_ceil(64).max(1) {
            return Err(format!(
                "{} offsets, {} occupancy words for {slots} cells",
                self.offsets.len(),
                self.occupied.len()
            ));
        }
        if self.offsets[0] != 0 || self.offsets[slots] as usize != self.refs.len() {
            return Err(format!(
                "offsets run {}..{}, refs hold {}",
                self.offsets[0],
                self.offsets[slots],
                self.refs.len()
            ));
        }
        if let Some(c) = (0..slots).find(|&c| self.offsets[c] > self.offsets[c + 1]) {
            return Err(format!("offsets decrease at cell {c}"));
        }
        if let Some(c) = (0..slots)
            .find(|&c| (self.occupied[c / 64] >> (c % 64) & 1 != 0) != (self.offsets[c] != self.offsets[c + 1]))
        {
            return Err(format!("occupancy bit of cell {c} disagrees with its list"));
        }
        let mut seen = vec![false; n];
        for &i in &self.side {
            let Some(s) = seen.get_mut(i as usize) else {
                return Err(format!("side list holds primitive {i} of {n}"));
            };
            // (Finite bounds are allowed there for large primitives set apart, or when the whole grid fell back
            // to testing everything.)
            let b = prims.bounds(i);
            if placeable(&b) && !self.bounds.is_empty() && !(self.separate_large && is_large(&b, &self.scene)) {
                return Err(format!("primitive {i} has finite bounds but sits in the side list"));
            }
            *s = true;
        }
        // Each cell: ids in range, strictly ascending, and overlapping the cell (with twice the margin, for the
        // rounding of the cell box itself).
        let [nx, ny, _] = self.res.map(|r| r as usize);
        let bad_cell = (0..self.cell_count()).into_par_iter().find_map_first(|c| {
            let k = [(c % nx) as u32, (c / nx % ny) as u32, (c / (nx * ny)) as u32];
            let ids = &self.refs[self.offsets[c] as usize..self.offsets[c + 1] as usize];
            let cb = self.cells_box(k, k);
            let cb = Aabb { min: cb.min - self.margin, max: cb.max + self.margin };
            for (j, &i) in ids.iter().enumerate() {
                if i as usize >= n {
                    return Some(format!("cell {c} lists primitive {i} of {n}"));
                }
                if j > 0 && ids[j - 1] >= i {
                    return Some(format!("cell {c} ids not strictly ascending at {i}"));
                }
                if cb.intersection(&prims.bounds(i)).is_empty() {
                    return Some(format!("cell {c} lists primitive {i}, whose bounds do not overlap it"));
                }
            }
            None
        });
        if let Some(e) = bad_cell {
            return Err(e);
        }
        for &i in &self.refs {
            seen[i as usize] = true;
        }
        if let Some(i) = seen.iter().position(|&s| !s) {
            return Err(format!("primitive {i} is in no cell"));
        }
        // Completeness: every cell the primitive's (clipped) bounds reach lists it.
        let missing = (0..n as u32).into_par_iter().find_map_first(|i| {
            let b = prims.bounds(i);
            if self.side.binary_search(&i).is_ok() {
                return None; // in the side list
            }
            let mut bad = None;
            self.for_each_cell(prims, i, &b, |c| {
                let ids = &self.refs[self.offsets[c] as usize..self.offsets[c + 1] as usize];
                if bad.is_none() && ids.binary_search(&i).is_err() {
                    bad = Some(format!("primitive {i} overlaps cell {c}, which does not list it"));
                }
            });
            bad
        });
        missing.map_or(Ok(()), Err)
    }

    fn remap_primitives(&mut self, new_id: &[u32]) {
        let map = |i: &mut u32| *i = new_id.get(*i as usize).copied().unwrap_or(*i);
        self.refs.par_iter_mut().for_each(map);
        self.side.iter_mut().for_each(map);
        self.side.sort_unstable();
        sort_cells(&self.offsets, &mut self.refs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{self, BruteForce};
    use crate::geometry::{Sphere, Triangle};
    use crate::scene::{Defines, Geometry, builtin};

    /// SplitMix64: a small deterministic generator, so failures reproduce.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }
        fn f32(&mut self) -> f32 {
            (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
        }
        fn range(&mut self, lo: f32, hi: f32) -> f32 {
            lo + (hi - lo) * self.f32()
        }
        fn vec(&mut self, lo: f32, hi: f32) -> Vec3 {
            Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
        }
        fn dir(&mut self) -> Vec3 {
            loop {
                let v = self.vec(-1.0, 1.0);
                if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                    return v.normalize();
                }
            }
        }
        fn index(&mut self, n: usize) -> usize {
            (self.next_u64() % n as u64) as usize
        }
    }

    fn spheres(v: Vec<Sphere>) -> Geometry {
        Geometry { spheres: v, ..Default::default() }
    }

    fn random_spheres(rng: &mut Rng, n: usize, r_lo: f32, r_hi: f32) -> Vec<Sphere> {
        (0..n).map(|_| Sphere::new(rng.vec(-1.0, 1.0), rng.range(r_lo, r_hi))).collect()
    }

    fn random_triangles(rng: &mut Rng, n: usize, size: f32) -> Vec<Triangle> {
        (0..n)
            .map(|_| {
                let c = rng.vec(-1.0, 1.0);
                Triangle::new(c + rng.vec(-size, size), c + rng.vec(-size, size), c + rng.vec(-size, size))
            })
            .collect()
    }

    /// Rays of every kind the issue lists: from outside towards the scene, from inside the box, from inside
    /// primitives (sphere centres, triangle centroids), axis-parallel with one or two zero components, grazing
    /// spheres, and with finite `t_max` and positive `t_min`.
    fn rays(rng: &mut Rng, g: &Geometry, n: usize) -> Vec<(Ray, f32, f32)> {
        let b = if g.primitive_count() == 0 { Aabb::new(Vec3::splat(-1.0), Vec3::ONE) } else { g.bounds() };
        let (c, r) = (b.center(), (b.extent().length() * 0.5).max(1e-3));
        let inside = |rng: &mut Rng| b.min + (b.max - b.min) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let (origin, mut dir) = match k % 7 {
                0 => {
                    let o = c + rng.dir() * r * rng.range(1.2, 3.0);
                    (o, (inside(rng) - o).normalize_or(Vec3::X))
                }
                6 => {
                    // From far away (a hundred times the scene's size), as a distant camera.
                    let o = c + rng.dir() * r * 100.0;
                    (o, (inside(rng) - o).normalize_or(Vec3::X))
                }
                1 => (inside(rng), rng.dir()),
                2 if g.primitive_count() > 0 => {
                    let i = rng.index(g.primitive_count()) as u32;
                    (PrimitiveSet::centroid(g, i), rng.dir())
                }
                3 if !g.spheres.is_empty() => {
                    // Grazing: a ray passing at exactly one radius from a sphere's centre.
                    let s = g.spheres[rng.index(g.spheres.len())];
                    let d = rng.dir();
                    let side = d.any_orthonormal_vector();
                    (s.center + side * s.radius - d * (r * 2.0), d)
                }
                _ => (c + rng.vec(-1.5, 1.5) * r, rng.dir()),
            };
            if k % 5 == 0 {
                // Axis-parallel: zero one or two components.
                let keep = rng.index(3);
                for a in 0..3 {
                    if a != keep && (k % 10 == 0 || a == (keep + 1) % 3) {
                        dir[a] = 0.0;
                    }
                }
                if dir[keep] == 0.0 {
                    dir[keep] = 1.0;
                }
            }
            let (t_min, t_max) = match k % 7 {
                0 => (0.0, rng.range(0.0, 3.0) * r),
                1 => (rng.range(0.0, 1.0) * r, f32::INFINITY),
                _ => (0.0, f32::INFINITY),
            };
            out.push((Ray::new(origin, dir), t_min, t_max));
        }
        out
    }

    /// Builds grids over `g` with these settings, with and without `separate_large`, validates them and compares
    /// every query with brute force; returns the grid without `separate_large`.
    fn check_with(g: &Geometry, lambda: f64, max_cells: u64, seed: u64, n_rays: usize) -> UniformGrid {
        let separated = UniformGrid::build_with(g, lambda, max_cells, true);
        compare(g, &separated, seed, n_rays);
        let grid = UniformGrid::build_with(g, lambda, max_cells, false);
        compare(g, &grid, seed, n_rays);
        grid
    }

    /// Validates `grid` and compares its answers with brute force's, ray by ray.
    fn compare(g: &Geometry, grid: &UniformGrid, seed: u64, n_rays: usize) {
        Accelerator::<Geometry>::validate(grid, g).unwrap();
        let bf = BruteForce::build(g, &AccelParams::default()).unwrap();
        let mut rng = Rng(seed);
        let (mut cg, mut cb) = (TraversalCounters::default(), TraversalCounters::default());
        for (k, (ray, t_min, t_max)) in rays(&mut rng, g, n_rays).into_iter().enumerate() {
            let want = bf.closest_hit(g, &ray, t_min, t_max, &mut cb);
            let got = grid.closest_hit(g, &ray, t_min, t_max, &mut cg);
            match (want, got) {
                (None, None) => {}
                (Some(w), Some(h)) => {
                    let close = (h.t - w.t).abs() <= 1e-5 * w.t.abs().max(f32::MIN_POSITIVE);
                    assert!(close, "ray {k} {ray:?} ({t_min}, {t_max}): grid hit {h:?}, brute force {w:?}");
                    if h.prim != w.prim {
                        // A tie: the other primitive really is hit there.
                        let again = g.intersect(h.prim, &ray, t_min, t_max).map(|x| x.0);
                        assert_eq!(again, Some(h.t), "ray {k}: grid reports a hit its primitive does not have");
                    }
                }
                _ => panic!("ray {k} {ray:?} ({t_min}, {t_max}): grid {got:?}, brute force {want:?}"),
            }
            let want_any = bf.any_hit(g, &ray, t_min, t_max, &mut cb);
            let got_any = grid.any_hit(g, &ray, t_min, t_max, &mut cg);
            assert_eq!(got_any, want_any, "any-hit of ray {k} {ray:?} ({t_min}, {t_max})");
        }
    }

    fn check(g: &Geometry, seed: u64) -> UniformGrid {
        check_with(g, DEFAULT_LAMBDA, DEFAULT_MAX_CELLS, seed, 4000)
    }

    #[test]
    fn grid_uniform_spheres_match_brute_force() {
        let mut rng = Rng(1);
        let g = spheres(random_spheres(&mut rng, 400, 0.01, 0.15));
        let grid = check(&g, 2);
        let s = Accelerator::<Geometry>::stats(&grid);
        assert!(s.nodes > 1000 && s.leaves > 0 && s.primitive_refs >= 400, "{s:?}");
    }

    #[test]
    fn grid_clustered_and_mixed_sizes_match_brute_force() {
        let mut rng = Rng(3);
        let mut v = Vec::new();
        for c in [Vec3::new(-5.0, 0.0, 0.0), Vec3::new(4.0, 3.0, -2.0), Vec3::ZERO] {
            for _ in 0..150 {
                v.push(Sphere::new(c + rng.vec(-0.05, 0.05), rng.range(1e-3, 0.02)));
            }
        }
        v.push(Sphere::new(Vec3::new(0.0, 10.0, 0.0), 8.0)); // huge among tiny
        v.push(Sphere::new(Vec3::new(1.0, 1.0, 1.0), 1e-5));
        check(&spheres(v), 4);
    }

    #[test]
    fn grid_triangles_match_brute_force() {
        let mut rng = Rng(5);
        let g = Geometry { triangles: random_triangles(&mut rng, 400, 0.2), ..Default::default() };
        check(&g, 6);
        // Long thin and large triangles, which the clipped refinement lists row by row.
        let g = Geometry { triangles: random_triangles(&mut rng, 60, 1.5), ..Default::default() };
        check(&g, 7);
    }

    #[test]
    fn grid_spheres_and_triangles_match_brute_force() {
        let mut rng = Rng(8);
        let mut g = spheres(random_spheres(&mut rng, 300, 0.005, 0.1));
        g.triangles = random_triangles(&mut rng, 200, 0.3);
        // A large floor, as in the sphereflake (a "teapot in a stadium").
        let (s, z) = (20.0, -1.0);
        g.triangles.push(Triangle::new(Vec3::new(-s, -s, z), Vec3::new(s, -s, z), Vec3::new(s, s, z)));
        g.triangles.push(Triangle::new(Vec3::new(-s, -s, z), Vec3::new(s, s, z), Vec3::new(-s, s, z)));
        for (lambda, seed) in [(0.01, 9), (1.0, 10), (8.0, 11), (100.0, 12)] {
            check_with(&g, lambda, DEFAULT_MAX_CELLS, seed, 3000);
        }
        // With `separate_large` the floor leaves the cells, and the grid shrinks to the rest.
        let grid = UniformGrid::build_with(&g, 8.0, DEFAULT_MAX_CELLS, true);
        let floor = g.primitive_count() as u32 - 2;
        assert_eq!(grid.side, vec![floor, floor + 1]);
        assert!(grid.bounds.max.x < 2.0 && grid.bounds.min.z > -1.5, "{:?}", grid.bounds);
    }

    #[test]
    fn grid_sphereflake_matches_brute_force() {
        let scene = builtin::build("sphereflake", &Defines::parse(&["level=3"]).unwrap()).unwrap();
        let mut g = spheres(scene.spheres.iter().map(|s| s.sphere).collect());
        for m in &scene.meshes {
            g.triangles.extend((0..m.mesh.indices.len()).map(|f| m.mesh.triangle(f)));
        }
        check(&g, 13);
    }

    #[test]
    fn grid_degenerate_scenes_match_brute_force() {
        let mut rng = Rng(14);
        // None.
        let grid = check(&Geometry::default(), 15);
        let s = Accelerator::<Geometry>::stats(&grid);
        assert_eq!((s.leaves, s.primitive_refs), (0, 0));
        // One sphere, one triangle, one point-like sphere.
        check(&spheres(vec![Sphere::new(Vec3::new(0.3, -0.2, 0.1), 0.5)]), 16);
        check(&Geometry { triangles: random_triangles(&mut rng, 1, 0.5), ..Default::default() }, 17);
        check(&spheres(vec![Sphere::new(Vec3::new(2.0, 2.0, 2.0), 0.0)]), 18);
        // All coincident.
        check(&spheres(vec![Sphere::new(Vec3::new(1.0, 2.0, 3.0), 0.25); 60]), 19);
        let t = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
        check(&Geometry { triangles: vec![t; 40], ..Default::default() }, 20);
        // All in one plane (z = 0.5): a flat grid with one cell on z.
        let flat: Vec<Triangle> = (0..300)
            .map(|_| {
                let c = rng.vec(-1.0, 1.0) * Vec3::new(1.0, 1.0, 0.0) + Vec3::new(0.0, 0.0, 0.5);
                let p = |rng: &mut Rng| c + rng.vec(-0.1, 0.1) * Vec3::new(1.0, 1.0, 0.0);
                Triangle::new(p(&mut rng), p(&mut rng), p(&mut rng))
            })
            .collect();
        let grid = check(&Geometry { triangles: flat, ..Default::default() }, 21);
        assert_eq!(grid.res[2], 1, "flat axis gets one cell: {:?}", grid.res);
        // All on a line (two flat axes), and points.
        let line: Vec<Sphere> = (0..200).map(|i| Sphere::new(Vec3::new(i as f32 * 0.01, 0.0, 0.0), 0.0)).collect();
        check(&spheres(line), 22);
    }

    /// Compares one ray with brute force (closest and any hit).
    fn same_as_brute_force(g: &Geometry, grid: &UniformGrid, ray: &Ray, t_min: f32, t_max: f32) {
        let mut c = TraversalCounters::default();
        let bf = BruteForce::build(g, &AccelParams::default()).unwrap();
        let want = bf.closest_hit(g, ray, t_min, t_max, &mut c).map(|h| h.t);
        let got = grid.closest_hit(g, ray, t_min, t_max, &mut c).map(|h| h.t);
        let close = match (want, got) {
            (Some(w), Some(h)) => (h - w).abs() <= 1e-5 * w.abs(),
            (w, h) => w == h,
        };
        assert!(close, "{ray:?}: grid {got:?}, brute force {want:?}");
        assert_eq!(grid.any_hit(g, ray, t_min, t_max, &mut c), bf.any_hit(g, ray, t_min, t_max, &mut c), "{ray:?}");
    }

    #[test]
    fn grid_rays_along_cell_boundaries_match_brute_force() {
        // Unit spheres touching on a lattice, so that with one cell per sphere every sphere's bounds end on cell
        // planes; and squares lying in those planes. Rays run in the planes, along the edges and through the
        // corners where cells meet.
        let n = 6;
        let mut g = Geometry::default();
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    g.spheres.push(Sphere::new(Vec3::new(x as f32, y as f32, z as f32), 0.5));
                }
            }
        }
        let grid = check_with(&g, 1.0, DEFAULT_MAX_CELLS, 33, 2000);
        assert_eq!(grid.res, [n as u32; 3]);
        let mut with_squares = g.clone();
        for k in 0..=n {
            let z = k as f32 - 0.5;
            let (a, b) = (-0.5, n as f32 - 0.5);
            with_squares.triangles.push(Triangle::new(Vec3::new(a, a, z), Vec3::new(b, a, z), Vec3::new(b, b, z)));
            with_squares.triangles.push(Triangle::new(Vec3::new(a, a, z), Vec3::new(b, b, z), Vec3::new(a, b, z)));
        }
        let mut rng = Rng(34);
        for scene in [&g, &with_squares] {
            let grid = UniformGrid::build_with(scene, 1.0, DEFAULT_MAX_CELLS, false);
            Accelerator::<Geometry>::validate(&grid, scene).unwrap();
            let plane = |i: usize| i as f32 - 0.5;
            for i in 0..=n {
                for j in 0..=n {
                    // Along an edge where four cells meet, both ways, and on the faces between them.
                    for dir in [Vec3::X, -Vec3::X] {
                        let o = Vec3::new(if dir.x > 0.0 { -3.0 } else { n as f32 + 2.0 }, plane(i), plane(j));
                        same_as_brute_force(scene, &grid, &Ray::new(o, dir), 0.0, f32::INFINITY);
                        let o = Vec3::new(o.x, plane(i), j as f32);
                        same_as_brute_force(scene, &grid, &Ray::new(o, dir), 0.0, f32::INFINITY);
                    }
                    // In a face plane (x fixed), in a random direction.
                    let o = Vec3::new(plane(i), rng.range(-1.0, n as f32), rng.range(-1.0, n as f32));
                    let d = Vec3::new(0.0, rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                    if d != Vec3::ZERO {
                        same_as_brute_force(scene, &grid, &Ray::new(o, d), 0.0, f32::INFINITY);
                    }
                    // Through a corner where eight cells meet, diagonally.
                    let corner = Vec3::new(plane(i), plane(j), plane(rng.index(n + 1)));
                    let d = Vec3::new(1.0, if i % 2 == 0 { 1.0 } else { -1.0 }, if j % 2 == 0 { 1.0 } else { -1.0 });
                    same_as_brute_force(scene, &grid, &Ray::new(corner - d * 10.0, d), 0.0, f32::INFINITY);
                    same_as_brute_force(scene, &grid, &Ray::new(corner, d), 0.0, f32::INFINITY);
                }
            }
        }
    }

    #[test]
    fn grid_caps_cells_and_references() {
        let mut rng = Rng(23);
        let g = spheres(random_spheres(&mut rng, 500, 0.01, 0.1));
        for max_cells in [1, 2, 7, 1000] {
            let grid = check_with(&g, 64.0, max_cells, 24, 1000);
            assert!(grid.cell_count() as u64 <= max_cells, "{:?}", grid.res);
        }
        // Huge coincident spheres would each be listed in every cell: the budget lowers the resolution.
        let mut v = vec![Sphere::new(Vec3::ZERO, 10.0); 2000];
        v.extend(random_spheres(&mut rng, 2000, 0.001, 0.01));
        let g = spheres(v);
        let grid = check_with(&g, 1024.0, DEFAULT_MAX_CELLS, 25, 500);
        assert!(grid.refs.len() as u64 <= REFS_PER_PRIM * 4000, "{} refs", grid.refs.len());
    }

    #[test]
    fn grid_unplaceable_primitives_are_tested_by_every_ray() {
        let mut rng = Rng(26);
        let mut g = spheres(random_spheres(&mut rng, 100, 0.01, 0.1));
        // A sphere of NaN centre and one of infinite radius: no cell can hold them.
        g.spheres.push(Sphere::new(Vec3::new(f32::NAN, 0.0, 0.0), 1.0));
        g.spheres.push(Sphere::new(Vec3::ZERO, f32::INFINITY));
        let grid = check(&g, 27);
        assert_eq!(grid.side, vec![100, 101]);
        // Coordinates near the largest float: everything goes to the side list, answers stay exact.
        let g = spheres(vec![Sphere::new(Vec3::splat(-3e38), 1e37), Sphere::new(Vec3::splat(3e38), 1e37)]);
        check(&g, 28);
    }

    #[test]
    fn grid_queries_never_panic_on_odd_rays() {
        let mut rng = Rng(29);
        let g = spheres(random_spheres(&mut rng, 200, 0.01, 0.1));
        let grid = UniformGrid::build_with(&g, DEFAULT_LAMBDA, DEFAULT_MAX_CELLS, false);
        let mut c = TraversalCounters::default();
        let odd = [
            (Vec3::ZERO, Vec3::ZERO),
            (Vec3::splat(f32::NAN), Vec3::X),
            (Vec3::ZERO, Vec3::new(f32::NAN, 1.0, 0.0)),
            (Vec3::splat(f32::INFINITY), -Vec3::ONE),
            (Vec3::new(-1e30, 0.0, 0.0), Vec3::X),
            (Vec3::new(0.0, 0.0, 1e-30), Vec3::new(1e-30, 1.0, -1e-38)),
        ];
        for (o, d) in odd {
            let r = Ray::new(o, d);
            for (t0, t1) in [(0.0, f32::INFINITY), (f32::NAN, 1.0), (1.0, 0.0), (-f32::INFINITY, f32::INFINITY)] {
                let _ = grid.closest_hit(&g, &r, t0, t1, &mut c);
                let _ = grid.any_hit(&g, &r, t0, t1, &mut c);
            }
        }
    }

    #[test]
    fn grid_build_is_deterministic_across_thread_counts() {
        let mut rng = Rng(30);
        let mut g = spheres(random_spheres(&mut rng, 3000, 0.005, 0.08));
        g.triangles = random_triangles(&mut rng, 500, 0.5);
        let build = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| UniformGrid::build_with(&g, DEFAULT_LAMBDA, DEFAULT_MAX_CELLS, false))
        };
        let (a, b) = (build(1), build(4));
        assert_eq!((a.res, &a.offsets, &a.refs), (b.res, &b.offsets, &b.refs));
    }

    #[test]
    fn grid_remap_follows_a_permutation() {
        let mut rng = Rng(31);
        let g = spheres(random_spheres(&mut rng, 300, 0.01, 0.1));
        let mut grid = UniformGrid::build_with(&g, DEFAULT_LAMBDA, DEFAULT_MAX_CELLS, false);
        // Reverse the primitive order, as a caller following `leaf_order` would.
        let n = g.spheres.len() as u32;
        let new_id: Vec<u32> = (0..n).map(|i| n - 1 - i).collect();
        let reversed = spheres(g.spheres.iter().rev().copied().collect());
        Accelerator::<Geometry>::remap_primitives(&mut grid, &new_id);
        Accelerator::<Geometry>::validate(&grid, &reversed).unwrap();
    }

    #[test]
    fn grid_registry_and_parameters() {
        let mut rng = Rng(32);
        let g = spheres(random_spheres(&mut rng, 50, 0.01, 0.1));
        assert!(accel::NAMES.contains(&"grid"));
        let p = AccelParams::parse(&["lambda=2", "max_cells=5000"]).unwrap();
        let a = accel::build("grid", &g, &p).unwrap();
        assert_eq!(a.name(), "grid");
        assert!(a.stats().nodes <= 5000);
        a.validate(&g).unwrap();
        let p = AccelParams::parse(&["separate_large=1"]).unwrap();
        accel::build("grid", &g, &p).unwrap().validate(&g).unwrap();
        for bad in ["lambda=0", "lambda=nan", "lambda=x", "max_cells=0", "cells=3", "separate_large=2"] {
            assert!(accel::build("grid", &g, &AccelParams::parse(&[bad]).unwrap()).is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn grid_counts_cells_and_tests() {
        let g = spheres(vec![Sphere::new(Vec3::new(0.0, 0.0, 0.0), 0.1), Sphere::new(Vec3::new(5.0, 0.0, 0.0), 0.1)]);
        let grid = UniformGrid::build_with(&g, 1000.0, DEFAULT_MAX_CELLS, false);
        let mut c = TraversalCounters::default();
        let hit = grid.closest_hit(&g, &Ray::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::X), 0.0, f32::INFINITY, &mut c);
        assert_eq!(hit.map(|h| h.prim), Some(0));
        // It stopped in the first sphere's cells, long before the second one.
        assert!(c.nodes_visited >= 1 && c.nodes_visited < u64::from(grid.res[0]) / 2, "{c:?} {:?}", grid.res);
        assert_eq!(c.intersection_tests, 1);
    }
}
