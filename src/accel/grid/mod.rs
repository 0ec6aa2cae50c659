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
//! **Robustness.** Cell boundaries computed by the traversal and by the build round differently, and the primitive
//! tests round too, so every primitive is also listed in the cells within a small margin of its bounds; a hit at
//! a boundary is then found from either side. Rays from so far away that the rounding relative to the distance
//! along them (the primitive tests' and the entry point's) exceeds the margin take a thick walk (see
//! `walk.rs`). Axes along which the ray moves by less than half the margin (zero, tiny or subnormal direction
//! components) keep their cell, so no plane parameter is ever `0 · ∞`. Primitives whose bounds are not finite (or are empty) are kept in a side list
//! that every ray tests, so the answer stays exact whatever the input.
//!
//! **Parameters.** `lambda` (cells per primitive, default 8, measured: see `DEFAULT_LAMBDA`), `max_cells`
//! (default 2²⁴) and `separate_large` (default 1). The grid's weakness is a small, detailed object in a large
//! scene box (the "teapot in a stadium"): the sphereflake's floor makes the flake fill under 1 % of the box.
//! `separate_large=1` keeps a few primitives spanning half the scene (the floor) out of the cells, in the side
//! list, and fits the grid to the rest; `separate_large=0` gives the textbook structure over the whole scene.

use super::{AccelError, AccelParams, AccelStats, Accelerator, Build, Hit, ParamSpec, PrimitiveSet, TraversalCounters};
use crate::geometry::{Aabb, Ray, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// Cells per primitive: the textbook few (the heuristic above), which suit a grid fitted to the objects with the
/// large primitives kept out of the cells (the default); 8 by measurement (BENCHMARKS.md, "The grid's cells per
/// primitive").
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

/// Overlap margin: every primitive is listed in the cells within this distance of its bounds. The part in units
/// of the largest coordinate absorbs the absolute rounding of the traversal's cell boundaries (a few `u` of the
/// grid's extent) and of the primitive tests (the `16u` of their boxes' padding, see `robust`); the part that is
/// a fraction of a cell absorbs the primitive tests' rounding relative to the distance along the ray (`walk.rs`),
/// which for rays starting within a thousand cells of the grid it covers.
const MARGIN_CELL_FRACTION: f32 = 1e-3;
const MARGIN_COORD_ULPS: f32 = 64.0 * crate::geometry::robust::UNIT_ROUNDOFF;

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
    /// Half the part of `margin` that is a fraction of the cell: the rounding relative to the distance along a
    /// ray that a walk may have (see `walk.rs`), and the drift below which an axis counts as not moving.
    half_margin_rel: Vec3,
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
            half_margin_rel: Vec3::ZERO,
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
        self.half_margin_rel = self.cell * (0.5 * MARGIN_CELL_FRACTION);
        self.margin = self.cell * MARGIN_CELL_FRACTION + Vec3::splat(max_abs * MARGIN_COORD_ULPS);
    }

    /// The cell planes on each axis, `min + k · cell` for `k = 0..=res` in world coordinates (empty for a grid
    /// without cells): where rays lying in a plane or crossing a cell corner test the walk hardest (the shared
    /// test suite puts rays there).
    pub fn cell_planes(&self) -> [Vec<f32>; 3] {
        if self.refs.is_empty() {
            return [vec![], vec![], vec![]];
        }
        [0, 1, 2].map(|a| (0..=self.res[a]).map(|k| self.bounds.min[a] + k as f32 * self.cell[a]).collect())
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
        self.closest(prims, ray, t_min, t_max, c)
    }

    fn any_hit(&self, prims: &P, ray: &Ray, t_min: f32, t_max: f32, c: &mut TraversalCounters) -> bool {
        self.any(prims, ray, t_min, t_max, c)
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

mod walk;

#[cfg(test)]
mod tests;
