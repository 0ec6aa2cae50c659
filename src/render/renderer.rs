//! The tile-parallel render driver: bands of rows rendered in parallel, each into its own film tile, the
//! tiles merged in band order.

use super::film_tile::{Film, FilmTile, Filter};
use super::integrator::SampleGroup;
use super::{Camera, Image, Integrator, RayCounters, Sampler, Strata};
use crate::accel::{Hit, RayQuery, TraversalCounters};
use crate::geometry::{Ray, Vec3};
use crate::scene::{FilterDesc, RenderScene};
use crate::settings::Settings;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Rows per work item. Bands are traversed in 16-pixel wide blocks so neighbouring rays are traced together
/// (coherent memory access in the structure).
const BAND_ROWS: usize = 8;
const BLOCK_COLS: usize = 16;

/// Renders shorter than this show no progress bar.
const PROGRESS_DELAY: Duration = Duration::from_secs(1);

/// How to run a render.
#[derive(Clone, Copy, Debug, Default)]
pub struct RenderOptions {
    /// Show a progress bar on stderr (once the render has taken a second).
    pub progress: bool,
    /// Render only every `pixel_stride`-th pixel of every `pixel_stride`-th row (the pixels for which
    /// [`RenderOptions::renders_pixel`] holds), leaving the others black: an evenly spread subset for measuring
    /// slow structures and extrapolating. 0 and 1 render every pixel. The rendered pixels are exactly those of
    /// a full render, since samples depend only on pixel, sample index and seed.
    pub pixel_stride: u32,
    /// Also accumulate each pixel's second moments, for [`RenderOutput::variance`].
    pub variance: bool,
}

impl RenderOptions {
    /// Whether pixel `(x, y)` belongs to the rendered subset: the centre of each `stride × stride` block.
    #[inline]
    pub fn renders_pixel(&self, x: u32, y: u32) -> bool {
        let s = self.pixel_stride;
        // Full renders skip the two divisions.
        s <= 1 || (x % s == s / 2 && y % s == s / 2)
    }

    /// Number of pixels of a `width × height` image that are rendered.
    pub fn rendered_pixels(&self, width: u32, height: u32) -> u64 {
        let s = u64::from(self.pixel_stride.max(1));
        // Pixels with coordinate ≡ s/2 (mod s) in 0..n.
        let along = |n: u32| (u64::from(n) + s - 1 - s / 2) / s;
        along(width) * along(height)
    }
}

/// A finished render.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// The image, linear RGB.
    pub image: Image,
    /// The per-sample variance of each pixel (see [`Film::variance`]), when asked for.
    pub variance: Option<Image>,
    /// Rays traced and the traversal work, over all threads.
    pub counters: RayCounters,
    /// Samples whose value was not finite (NaN or infinite): counted (and reported) and dropped, so that they
    /// do not poison their pixels; a pixel's value is the weighted mean of its finite samples.
    pub nonfinite_samples: u64,
    /// Samples per pixel actually taken (a sampler may round the request up, as Mitsuba's do).
    pub samples_per_pixel: u32,
}

/// The scene's output variables ([`RenderScene::aovs`]), each rendered from the same camera samples as the
/// image (the same seed and sample counts, so the same rays and filter weights), as named channels: the AOV's
/// name, a dot and Mitsuba's suffix for each of its channels (`nn.X`, `nn.Y`, `nn.Z`), one value per pixel.
pub fn render_aovs(
    scene: &RenderScene,
    settings: &Settings,
) -> Result<Vec<(String, Vec<f32>)>, rayon::ThreadPoolBuildError> {
    use super::integrator::{Aov, AovIntegrator};
    let mut channels = Vec::new();
    for a in &scene.aovs {
        let integrator = AovIntegrator { aov: Aov::Raw(a.kind) };
        let out = render(scene, settings, &integrator, RenderOptions::default())?;
        for (k, suffix) in a.kind.channels().iter().enumerate() {
            let values = out.image.pixels.iter().map(|p| p[k]).collect();
            channels.push((format!("{}.{suffix}", a.name), values));
        }
    }
    Ok(channels)
}

/// Renders `scene` with `integrator` on `settings.threads` threads. Every sample's random numbers depend only on
/// its pixel, its index and the seed, and the tiles are merged in a fixed order, so the image is byte-identical
/// whatever the thread count.
pub fn render(
    scene: &RenderScene,
    settings: &Settings,
    integrator: &dyn Integrator,
    options: RenderOptions,
) -> Result<RenderOutput, rayon::ThreadPoolBuildError> {
    if let Some(tracer) = integrator.particle_tracer() {
        return super::integrator::ptracer::render(scene, settings, tracer, options);
    }
    let (w, h) = (settings.width as usize, settings.height as usize);
    let camera = Camera::new(&scene.camera, settings.width, settings.height);
    // The report's integrator keeps the report's film and sample pattern: each pixel the mean of its samples
    // (a box filter), at stratified positions drawn from the sample's random stream (which its area lights then
    // continue), through an unclipped pinhole.
    let report = integrator.report_pattern();
    let filter = Filter::new(if report { FilterDesc::Box } else { scene.filter });
    let border = filter.border();
    let spp = if report {
        settings.samples_per_pixel
    } else {
        Sampler::sample_count(scene.sampler, settings.samples_per_pixel)
    };
    let strata = Strata::new(spp);
    let seed = settings.seed;
    // The window rendered, and the pixels sampled for it: the window and the pixels around it within the
    // filter's reach (inside the image), in the whole render's bands and blocks, so that every pixel of the
    // window gets the same samples, added in the same order, as in the whole render.
    let window = settings.window();
    let reach = |at: u32, len: u32, whole: usize| {
        (at as usize).saturating_sub(border)..(at as usize + len as usize + border).min(whole)
    };
    let (cols, rows) = (reach(window.x, window.width, w), reach(window.y, window.height, h));
    let bands = rows.start / BAND_ROWS..rows.end.div_ceil(BAND_ROWS);
    let bar = progress_bar(options.progress, bands.len() as u64);
    let start = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(settings.threads).build()?;
    let (inv_w, inv_h) = (1.0 / w as f32, 1.0 / h as f32);
    let mut film = Film::new(window, options.variance);
    let mut counters = RayCounters::default();
    let mut nonfinite = 0u64;
    // A sample's position on the film and its camera ray, from the sample's own random stream (started here, and
    // left where the integrator goes on).
    let camera_sample = |sampler: &mut Sampler, pixel: u64, s: u32, x: usize, y: usize| {
        sampler.start(pixel, s);
        let (ox, oy) = if report {
            let rng = sampler.rng();
            strata.offset(s, rng.next_f32(), rng.next_f32())
        } else {
            let u = sampler.next_2d();
            (u.x, u.y)
        };
        let (px, py) = (x as f32 + ox, y as f32 + oy);
        let (ray, t_max) = if camera.has_lens() {
            // The lens sample follows the film's, as in Mitsuba.
            let lens = if report {
                let rng = sampler.rng();
                glam::Vec2::new(rng.next_f32(), rng.next_f32())
            } else {
                sampler.next_2d()
            };
            camera.lens_ray(px * inv_w, py * inv_h, lens)
        } else if report {
            (camera.ray(px * inv_w, py * inv_h), f32::INFINITY)
        } else {
            camera.clipped_ray(px * inv_w, py * inv_h)
        };
        (px, py, ray, t_max)
    };
    let render_band = |band: usize| {
        let mut c = RayCounters::default();
        let mut bad = 0u64;
        let y0 = band * BAND_ROWS;
        let band_rows = y0.max(rows.start)..(y0 + BAND_ROWS).min(rows.end);
        let b = border as i64;
        let (tile_x, tile_y) = (cols.start as i64 - b, band_rows.start as i64 - b);
        let (tile_w, tile_h) = (cols.len() + 2 * border, band_rows.len() + 2 * border);
        let mut tile = FilmTile::new(tile_x, tile_y, tile_w, tile_h, options.variance);
        let mut group = CameraGroup::new(&Sampler::new(scene.sampler, spp, seed));
        // Traces the group's camera rays together, then shades each sample, with its random stream where the
        // camera left it.
        let flush = |group: &mut CameraGroup, c: &mut RayCounters, tile: &mut FilmTile| {
            let mut bad = 0u64;
            let n = group.trace(scene, &mut c.traversal);
            let mut values = [Vec3::ZERO; CAMERA_GROUP];
            let samples = SampleGroup {
                cameras: &group.queries[..n],
                hits: &group.hits[..n],
                samplers: &mut group.samplers[..n],
                out: &mut values[..n],
            };
            integrator.radiance_group(scene, samples, c);
            for (&(px, py), &value) in group.positions[..n].iter().zip(&values[..n]) {
                if !value.is_finite() {
                    bad += 1;
                    continue;
                }
                tile.splat(&filter, px, py, value);
            }
            group.len = 0;
            bad
        };
        // The whole image's blocks, those that meet the sampled columns.
        for x0 in (cols.start / BLOCK_COLS * BLOCK_COLS..cols.end).step_by(BLOCK_COLS) {
            for y in band_rows.clone() {
                for x in x0.max(cols.start)..(x0 + BLOCK_COLS).min(cols.end) {
                    if !options.renders_pixel(x as u32, y as u32) {
                        continue;
                    }
                    let pixel = (y * w + x) as u64;
                    for s in 0..spp {
                        let (px, py, ray, t_max) = camera_sample(group.next_sampler(), pixel, s, x, y);
                        c.camera += 1;
                        if group.push((px, py), ray, t_max) {
                            bad += flush(&mut group, &mut c, &mut tile);
                        }
                    }
                }
            }
        }
        bad += flush(&mut group, &mut c, &mut tile);
        show_progress(&bar, start, options);
        bar.inc(1);
        (tile, c, bad)
    };
    // Bands are rendered in batches of at most TILE_BATCH_PIXELS pixels, so that the tiles held before they
    // are merged stay within the memory estimate (Settings::framebuffer_bytes).
    let bands_per_batch = (crate::settings::TILE_BATCH_PIXELS as usize / (cols.len() * BAND_ROWS).max(1)).max(1);
    pool.install(|| {
        for batch in bands.collect::<Vec<_>>().chunks(bands_per_batch) {
            let tiles: Vec<_> = batch.par_iter().map(|&band| render_band(band)).collect();
            for (tile, c, bad) in &tiles {
                film.merge(tile);
                counters += *c;
                nonfinite += bad;
            }
        }
    });
    bar.finish_and_clear();
    Ok(RenderOutput {
        image: film.image(),
        variance: film.variance(),
        counters,
        nonfinite_samples: nonfinite,
        samples_per_pixel: spp,
    })
}

/// Camera samples whose rays are traced together: enough for one packet of the BVHs.
pub(crate) const CAMERA_GROUP: usize = 16;

/// Camera samples gathered in render order (neighbouring pixels, a pixel's samples in turn), their rays traced
/// together ([`Accelerator::closest_hits`]): each sample's film position, camera ray and random stream as the
/// camera left it.
struct CameraGroup {
    positions: [(f32, f32); CAMERA_GROUP],
    samplers: [Sampler; CAMERA_GROUP],
    queries: [RayQuery; CAMERA_GROUP],
    hits: [Option<Hit>; CAMERA_GROUP],
    len: usize,
}

impl CameraGroup {
    /// An empty group, for samples drawn by samplers like `sampler`.
    fn new(sampler: &Sampler) -> Self {
        let ray = Ray::new(Vec3::ZERO, Vec3::Z);
        CameraGroup {
            positions: [(0.0, 0.0); CAMERA_GROUP],
            samplers: std::array::from_fn(|_| sampler.clone()),
            queries: [RayQuery { ray, t_min: 0.0, t_max: 0.0 }; CAMERA_GROUP],
            hits: [None; CAMERA_GROUP],
            len: 0,
        }
    }

    /// The sampler of the next sample, to start and draw its camera ray from.
    fn next_sampler(&mut self) -> &mut Sampler {
        &mut self.samplers[self.len]
    }

    /// Adds the next sample (its sampler drawn from, see [`CameraGroup::next_sampler`]), at film position `at`,
    /// with its camera ray; true when the group is full.
    fn push(&mut self, at: (f32, f32), ray: Ray, t_max: f32) -> bool {
        self.positions[self.len] = at;
        self.queries[self.len] = RayQuery { ray, t_min: 0.0, t_max };
        self.len += 1;
        self.len == CAMERA_GROUP
    }

    /// Traces the rays; returns how many there are.
    fn trace(&mut self, scene: &RenderScene, c: &mut TraversalCounters) -> usize {
        let n = self.len;
        scene.accel.closest_hits(&scene.geometry, &self.queries[..n], &mut self.hits[..n], c);
        n
    }
}

/// Draws `bar` on stderr once the render begun at `start` has run for [`PROGRESS_DELAY`], if progress is wanted.
pub(crate) fn show_progress(bar: &ProgressBar, start: Instant, options: RenderOptions) {
    if start.elapsed() >= PROGRESS_DELAY && bar.is_hidden() && options.progress {
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
}

/// A bar that stays hidden until the render has run for [`PROGRESS_DELAY`] (then drawn on stderr), or always
/// hidden when progress is not wanted.
pub(crate) fn progress_bar(progress: bool, bands: u64) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(bands), ProgressDrawTarget::hidden());
    if progress && let Ok(style) = ProgressStyle::with_template("{bar:40} {percent:>3}% {elapsed_precise} eta {eta}") {
        bar.set_style(style);
    }
    bar
}
