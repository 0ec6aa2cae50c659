//! Running one case with every structure: warm-up, timed builds and renders, brute force on a subset of
//! pixels with extrapolation, and the check of every image against brute force's.

use super::BenchError;
use super::cases::Case;
use super::timing::Timing;
use crate::accel::{AccelParams, TraversalCounters};
use crate::render::{self, PhongIntegrator, RenderOptions};
use crate::scene::RenderScene;
use serde::Serialize;
use std::time::{Duration, Instant};

/// Time that warm-up builds fill at least (when `--warmup` is not 0), whatever their count.
const BUILD_WARMUP: Duration = Duration::from_millis(250);

/// Most warm-up builds made to fill [`BUILD_WARMUP`].
const MAX_BUILD_WARMUPS: usize = 50;

/// Camera samples × primitives that brute force may cost per run before it is measured on a subset of the
/// pixels: about a billion ray–primitive tests, a few seconds on two cores.
pub const NONE_BUDGET: f64 = 1e9;

/// The same budget for `--quick`, so the smoke run takes seconds.
pub const QUICK_NONE_BUDGET: f64 = 2e7;

/// Which pixels brute force renders.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NonePixels {
    /// Every pixel (`--full`).
    Full,
    /// Every `n`-th pixel of every `n`-th row (`--none-stride N`).
    Stride(u32),
    /// The finest stride whose work stays within this many camera-sample × primitive tests.
    Budget(f64),
}

/// How to run the benchmark.
#[derive(Clone, Debug, Serialize)]
pub struct BenchConfig {
    /// Image width, or the scene's own.
    pub width: Option<u32>,
    /// Image height, or the scene's own.
    pub height: Option<u32>,
    /// Samples per pixel, or the scene's own.
    pub spp: Option<u32>,
    /// Worker threads for builds and renders; 0 = one per core.
    pub threads: usize,
    /// Seed of the samples, or the scene's own.
    pub seed: Option<u64>,
    /// Untimed runs before the timed ones (build and render each); when not 0, warm-up builds continue until
    /// `BUILD_WARMUP` has passed (at most `MAX_BUILD_WARMUPS`).
    pub warmup: usize,
    /// Timed runs (at least one is made); the median is reported with the spread.
    pub runs: usize,
    /// Structures to measure, in order (`none` is measured first when present: the others are checked
    /// against its image and their speed-up is over it).
    pub accels: Vec<String>,
    /// Pixels brute force renders.
    pub none_pixels: NonePixels,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            width: None,
            height: None,
            spp: None,
            threads: 0,
            seed: None,
            warmup: 1,
            runs: 3,
            accels: crate::accel::NAMES.iter().map(|s| s.to_string()).collect(),
            none_pixels: NonePixels::Budget(NONE_BUDGET),
        }
    }
}

/// How a structure's image compares with brute force's, on the pixels brute force rendered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ImageCheck {
    /// Pixels compared.
    pub compared: u64,
    /// Pixels whose 8-bit colour differs.
    pub differing: u64,
}

impl ImageCheck {
    /// Passes when no pixel differs beyond what exact ties in distance allow (a different but equally near
    /// primitive may win): at most one pixel in 10,000, and at least one, as the image tests allow.
    pub fn passed(&self) -> bool {
        self.differing <= (self.compared / 10_000).max(1)
    }
}

/// One structure on one case: the row of the tables, CSV and JSON.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Suite identifier (`models-spheres`, `scaling-random`, ...).
    pub suite: &'static str,
    /// Case label (`bunny`, `level 3`, `N = 1000`).
    pub case: String,
    /// The scene's own name.
    pub scene: String,
    /// Spheres.
    pub spheres: u64,
    /// Triangles.
    pub triangles: u64,
    /// Spheres plus triangles: the N of the scaling study.
    pub primitives: u64,
    /// Structure.
    pub accel: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Threads.
    pub threads: usize,
    /// Build seconds.
    pub build: Timing,
    /// Render seconds, extrapolated to the whole image when `estimated`.
    pub render: Timing,
    /// Median build plus median render.
    pub total_seconds: f64,
    /// Rays of all kinds (extrapolated when `estimated`).
    pub rays: u64,
    /// Camera rays.
    pub camera_rays: u64,
    /// Shadow rays.
    pub shadow_rays: u64,
    /// Reflection and refraction rays.
    pub secondary_rays: u64,
    /// Primitive intersection tests (the report's sphere-test column for sphere scenes).
    pub intersection_tests: u64,
    /// Nodes or cells visited.
    pub nodes_visited: u64,
    /// Rays per second of the median render.
    pub rays_per_second: f64,
    /// The structure's memory in bytes.
    pub memory_bytes: u64,
    /// The structure's nodes (cells for a grid).
    pub nodes: u64,
    /// Depth of its deepest leaf.
    pub max_depth: u32,
    /// Its SAH cost, for trees.
    pub sah_cost: Option<f64>,
    /// Whether the render figures are extrapolated from a subset of the pixels.
    pub estimated: bool,
    /// Fraction of the pixels rendered (1 for a full render).
    pub pixel_fraction: f64,
    /// Brute force's median total time over this one's (total, build included).
    pub speedup_total: Option<f64>,
    /// Brute force's median render time over this one's.
    pub speedup_render: Option<f64>,
    /// The image against brute force's, when brute force was measured.
    pub check: Option<ImageCheck>,
}

/// The stride at which brute force renders `pixels × spp` samples over `primitives` primitives.
pub fn none_stride(mode: NonePixels, width: u32, height: u32, spp: u32, primitives: u64) -> u32 {
    let stride = match mode {
        NonePixels::Full => 1,
        NonePixels::Stride(s) => s.max(1),
        NonePixels::Budget(budget) => {
            let work = f64::from(width) * f64::from(height) * f64::from(spp) * primitives.max(1) as f64;
            (work / budget).sqrt().ceil().max(1.0) as u32
        }
    };
    // At least one pixel must be rendered.
    stride.min(width.min(height).max(1))
}

/// Runs `case` with every structure of `cfg`; `log` receives one line per structure as it finishes.
pub fn run_case(case: &Case, cfg: &BenchConfig, log: &mut dyn FnMut(&str)) -> Result<Vec<Row>, BenchError> {
    let scene = configured_scene(case, cfg)?;
    let settings = &scene.settings;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(cfg.threads).build()?;
    let integrator = PhongIntegrator { max_depth: settings.max_depth, light_samples: settings.light_samples };
    let primitives = (scene.spheres.len() + scene.triangle_count()) as u64;

    // Brute force first: the others are checked against its pixels.
    let mut order: Vec<&String> = cfg.accels.iter().filter(|a| *a == "none").collect();
    order.extend(cfg.accels.iter().filter(|a| *a != "none"));

    let mut rows: Vec<Row> = Vec::new();
    let mut reference: Option<(RenderOptions, Vec<u8>)> = None;
    for accel in order {
        let stride = if accel == "none" {
            none_stride(cfg.none_pixels, settings.width, settings.height, settings.samples_per_pixel, primitives)
        } else {
            1
        };
        let options = RenderOptions { pixel_stride: stride, ..Default::default() };
        let (rs, build) = timed_builds(&scene, accel, cfg, &pool)?;
        // Warm-up renders fault in the structure and start the threads; for brute force, whose runs take
        // seconds to minutes, a quarter of its pixels does that as well as all of them.
        let warm = if accel == "none" { RenderOptions { pixel_stride: stride * 2, ..options } } else { options };
        let (out, render) = timed_renders((&rs, settings), &integrator, (warm, options), cfg.warmup, cfg.runs)?;

        let rgb = out.image.to_srgb8();
        let check = reference.as_ref().map(|(o, r)| compare(&rgb, r, o, settings.width));
        if accel == "none" {
            reference = Some((options, rgb));
        }
        let measured = Measured { accel, options, build, render, out: &out, stats: &rs.accel_stats, check };
        let row = measured.row(case, &scene, pool.current_num_threads());
        log(&measured.line(case, &row));
        rows.push(row);
    }
    if let Some(none) = rows.iter().find(|r| r.accel == "none").map(|r| (r.total_seconds, r.render.median)) {
        for r in &mut rows {
            r.speedup_total = (r.total_seconds > 0.0).then(|| none.0 / r.total_seconds);
            r.speedup_render = (r.render.median > 0.0).then(|| none.1 / r.render.median);
        }
    }
    Ok(rows)
}

/// The scene of `case` with `cfg`'s image size, samples, seed and threads, checked.
fn configured_scene(case: &Case, cfg: &BenchConfig) -> Result<crate::scene::Scene, BenchError> {
    let (mut scene, fov) = case.scene()?;
    let s = &mut scene.settings;
    if let Some(v) = cfg.width {
        s.width = v;
    }
    if let Some(v) = cfg.height {
        s.height = v;
    }
    if let Some(v) = cfg.spp {
        s.samples_per_pixel = v;
    }
    if let Some(v) = cfg.seed {
        s.seed = v;
    }
    s.threads = cfg.threads;
    s.validate()?;
    // A scene file's field of view may be horizontal: the camera's vertical angle follows the image size.
    if let Some(f) = fov {
        scene.camera.vfov_degrees = f.vertical(scene.settings.width, scene.settings.height);
    }
    Ok(scene)
}

/// Builds `accel` over `scene` on `pool`: the warm-up builds, then `cfg.runs` timed ones (at least one); returns
/// the last build and their times.
fn timed_builds(
    scene: &crate::scene::Scene,
    accel: &str,
    cfg: &BenchConfig,
    pool: &rayon::ThreadPool,
) -> Result<(RenderScene, Timing), BenchError> {
    // The scene is cloned outside the timed region; RenderScene times the build itself.
    let build_once = || {
        let copy = scene.clone();
        pool.install(|| RenderScene::build(copy, accel, &AccelParams::default()))
    };
    // Warm-up builds: `--warmup` of them and, for builds of a few milliseconds, as many more as fill
    // BUILD_WARMUP: the first short builds after another structure's renders run slower than the ones after
    // them, the idle core waking rather than the build (BENCHMARKS.md, "Sphereflake level 5").
    let warm_start = Instant::now();
    let mut warm = 0;
    while warm < cfg.warmup || (cfg.warmup > 0 && warm < MAX_BUILD_WARMUPS && warm_start.elapsed() < BUILD_WARMUP) {
        build_once()?;
        warm += 1;
    }
    let mut rs = build_once()?;
    let mut runs = vec![rs.accel_stats.build_seconds];
    for _ in 1..cfg.runs {
        rs = build_once()?;
        runs.push(rs.accel_stats.build_seconds);
    }
    Ok((rs, Timing::from_runs(runs)))
}

/// Renders `rs` at `settings` with `integrator`: `warmup` untimed renders with the first options, then `runs`
/// timed ones (at least one) with the second; returns the last render and the times.
fn timed_renders(
    (rs, settings): (&RenderScene, &crate::settings::Settings),
    integrator: &PhongIntegrator,
    (warm, options): (RenderOptions, RenderOptions),
    warmup: usize,
    runs: usize,
) -> Result<(render::RenderOutput, Timing), BenchError> {
    for _ in 0..warmup {
        render::render(rs, settings, integrator, warm)?;
    }
    let render_once = || -> Result<_, BenchError> {
        let start = Instant::now();
        let out = render::render(rs, settings, integrator, options)?;
        Ok((out, start.elapsed().as_secs_f64()))
    };
    let (mut out, seconds) = render_once()?;
    let mut times = vec![seconds];
    for _ in 1..runs {
        let (o, seconds) = render_once()?;
        out = o;
        times.push(seconds);
    }
    Ok((out, Timing::from_runs(times)))
}

/// What one structure measured on one case, before it becomes a [`Row`].
struct Measured<'a> {
    accel: &'a str,
    options: RenderOptions,
    build: Timing,
    /// Over the rendered pixels only.
    render: Timing,
    out: &'a render::RenderOutput,
    stats: &'a crate::accel::AccelStats,
    check: Option<ImageCheck>,
}

impl Measured<'_> {
    /// The table row, the render's figures extrapolated to the whole image when only a subset was rendered.
    fn row(&self, case: &Case, scene: &crate::scene::Scene, threads: usize) -> Row {
        let settings = &scene.settings;
        let all_pixels = u64::from(settings.width) * u64::from(settings.height);
        let rendered = self.options.rendered_pixels(settings.width, settings.height);
        let scale = all_pixels as f64 / rendered.max(1) as f64;
        let c = &self.out.counters;
        let extrapolate = |x: u64| (x as f64 * scale).round() as u64;
        let render = self.render.scaled(scale);
        let TraversalCounters { nodes_visited, intersection_tests } = c.traversal;
        let rays = extrapolate(c.total());
        let (spheres, triangles) = (scene.spheres.len() as u64, scene.triangle_count() as u64);
        Row {
            suite: case.suite.id(),
            case: case.label.clone(),
            scene: scene.name.clone(),
            spheres,
            triangles,
            primitives: spheres + triangles,
            accel: self.accel.to_string(),
            width: settings.width,
            height: settings.height,
            spp: settings.samples_per_pixel,
            threads,
            total_seconds: self.build.median + render.median,
            rays,
            camera_rays: extrapolate(c.camera),
            shadow_rays: extrapolate(c.shadow),
            secondary_rays: extrapolate(c.reflection + c.refraction),
            intersection_tests: extrapolate(intersection_tests),
            nodes_visited: extrapolate(nodes_visited),
            rays_per_second: if render.median > 0.0 { rays as f64 / render.median } else { 0.0 },
            memory_bytes: self.stats.bytes,
            nodes: self.stats.nodes,
            max_depth: self.stats.max_depth,
            sah_cost: self.stats.sah_cost,
            estimated: rendered < all_pixels,
            pixel_fraction: rendered as f64 / all_pixels.max(1) as f64,
            speedup_total: None,
            speedup_render: None,
            check: self.check,
            build: self.build.clone(),
            render,
        }
    }

    /// The progress line of `row`.
    fn line(&self, case: &Case, row: &Row) -> String {
        let all_pixels = u64::from(row.width) * u64::from(row.height);
        let rendered = self.options.rendered_pixels(row.width, row.height);
        format!(
            "{} / {}: build {:.4} s, render {:.4} s{}{}",
            case.label,
            self.accel,
            row.build.median,
            row.render.median,
            if row.estimated { format!(" (estimated from {rendered} of {all_pixels} pixels)") } else { String::new() },
            match row.check {
                Some(c) if !c.passed() => format!(", IMAGE DIFFERS from brute force in {} pixels", c.differing),
                _ => String::new(),
            }
        )
    }
}

/// Compares two sRGB images on the pixels `subset` renders.
fn compare(rgb: &[u8], reference: &[u8], subset: &RenderOptions, width: u32) -> ImageCheck {
    let (mut compared, mut differing) = (0, 0);
    for (i, (a, b)) in rgb.chunks_exact(3).zip(reference.chunks_exact(3)).enumerate() {
        let (x, y) = ((i as u64 % u64::from(width)) as u32, (i as u64 / u64::from(width)) as u32);
        if subset.renders_pixel(x, y) {
            compared += 1;
            differing += u64::from(a != b);
        }
    }
    ImageCheck { compared, differing }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strides_cover_evenly_and_stay_in_budget() {
        assert_eq!(none_stride(NonePixels::Full, 640, 480, 2, 1_000_000), 1);
        assert_eq!(none_stride(NonePixels::Stride(10), 640, 480, 2, 1), 10);
        assert_eq!(none_stride(NonePixels::Budget(1e9), 640, 480, 2, 10), 1);
        // 640·480·2·134,345 / 1e9 ≈ 82.5, √ ≈ 9.1 → stride 10 (1 % of the pixels).
        assert_eq!(none_stride(NonePixels::Budget(1e9), 640, 480, 2, 134_345), 10);
        assert_eq!(none_stride(NonePixels::Stride(1000), 64, 48, 1, 1), 48);
        for (w, h, s) in [(640, 480, 13), (64, 48, 48), (7, 5, 3), (10, 10, 1)] {
            let o = RenderOptions { pixel_stride: s, ..Default::default() };
            let n = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).filter(|&(x, y)| o.renders_pixel(x, y)).count();
            assert_eq!(n as u64, o.rendered_pixels(w, h), "{w}x{h} stride {s}");
            assert!(n > 0);
        }
    }

    #[test]
    fn image_check_allows_only_ties() {
        assert!(ImageCheck { compared: 100, differing: 1 }.passed());
        assert!(!ImageCheck { compared: 100, differing: 2 }.passed());
        assert!(ImageCheck { compared: 50_000, differing: 5 }.passed());
    }
}
