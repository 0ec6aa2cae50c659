//! The tile-parallel render driver.

use super::{Camera, Image, Integrator, RayCounters, Rng, Strata};
use crate::geometry::Vec3;
use crate::scene::RenderScene;
use crate::settings::Settings;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

/// Rows per work item. Each item is a band of the image written in place; bands are traversed in 16-pixel
/// wide blocks so neighbouring rays are traced together (coherent memory access in the structure).
const BAND_ROWS: usize = 8;
const BLOCK_COLS: usize = 16;

/// How to run a render.
#[derive(Clone, Copy, Debug, Default)]
pub struct RenderOptions {
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Render only every `pixel_stride`-th pixel of every `pixel_stride`-th row (the pixels for which
    /// [`RenderOptions::renders_pixel`] holds), leaving the others black: an evenly spread subset for measuring
    /// slow structures and extrapolating. 0 and 1 render every pixel. The rendered pixels are exactly those of
    /// a full render, since samples depend only on pixel, sample index and seed.
    pub pixel_stride: u32,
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
    /// Rays traced and the traversal work, over all threads.
    pub counters: RayCounters,
}

/// Renders `scene` with `integrator` on `settings.threads` threads. Every sample's random numbers depend only on
/// its pixel, its index and the seed, and every pixel is written by exactly one work item, so the image is
/// byte-identical whatever the thread count.
pub fn render(
    scene: &RenderScene,
    settings: &Settings,
    integrator: &dyn Integrator,
    options: RenderOptions,
) -> Result<RenderOutput, rayon::ThreadPoolBuildError> {
    let (w, h) = (settings.width as usize, settings.height as usize);
    let camera = Camera::new(&scene.camera, settings.width, settings.height);
    let spp = settings.samples_per_pixel;
    let seed = settings.seed;
    let mut image = Image::new(settings.width, settings.height);
    let bands = h.div_ceil(BAND_ROWS);
    let bar = if options.progress {
        let bar = ProgressBar::new(bands as u64);
        if let Ok(style) = ProgressStyle::with_template("{bar:40} {percent:>3}% {elapsed_precise} eta {eta}") {
            bar.set_style(style);
        }
        bar
    } else {
        ProgressBar::hidden()
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(settings.threads).build()?;
    let inv_spp = 1.0 / spp as f32;
    let strata = Strata::new(spp);
    let (inv_w, inv_h) = (1.0 / w as f32, 1.0 / h as f32);
    let counters = pool.install(|| {
        image
            .pixels
            .par_chunks_mut(w * BAND_ROWS)
            .enumerate()
            .map(|(band, rows)| {
                let mut c = RayCounters::default();
                let y0 = band * BAND_ROWS;
                let band_h = rows.len() / w;
                for x0 in (0..w).step_by(BLOCK_COLS) {
                    for dy in 0..band_h {
                        for x in x0..(x0 + BLOCK_COLS).min(w) {
                            let y = y0 + dy;
                            if !options.renders_pixel(x as u32, y as u32) {
                                continue;
                            }
                            let pixel = (y * w + x) as u64;
                            let mut sum = Vec3::ZERO;
                            for s in 0..spp {
                                let mut rng = Rng::for_sample(pixel, s, seed);
                                let (ox, oy) = strata.offset(s, rng.next_f32(), rng.next_f32());
                                let ray = camera.ray((x as f32 + ox) * inv_w, (y as f32 + oy) * inv_h);
                                c.camera += 1;
                                sum += integrator.radiance(scene, &ray, &mut rng, &mut c);
                            }
                            // Box filter: the mean of the pixel's samples.
                            rows[dy * w + x] = sum * inv_spp;
                        }
                    }
                }
                bar.inc(1);
                c
            })
            .reduce(RayCounters::default, |mut a, b| {
                a += b;
                a
            })
    });
    bar.finish_and_clear();
    Ok(RenderOutput { image, counters })
}
