//! `ptracer`: Mitsuba 3's particle tracer. Paths start on the lights and are joined to the camera at every
//! surface they reach (light tracing: Veach 1997, §10.2; Arvo and Kirk 1990), each join a splat onto the film
//! wherever the point lands in the image; the lights the camera sees directly are points drawn on them and
//! joined likewise, unless emitters are hidden.
//!
//! | parameter | default | meaning |
//! |---|---|---|
//! | `max_depth` | −1 | longest path in vertices as in `path`: 1 only the emitters seen directly, 2 direct light, −1 unbounded |
//! | `rr_depth` | 5 | depth after which Russian roulette may end a path |
//! | `hide_emitters` | false | do not show emitters seen directly |
//!
//! As Mitsuba's: `spp × width × height` light paths in all, each splat divided by `spp`; the lights chosen as
//! for next-event estimation (half by power, half uniformly here, uniformly in Mitsuba: a different noise, the
//! same image); the importance-transport BSDF is the radiance one transposed, with Veach's correction for
//! shading normals (§5.3); only the pinhole camera can be joined. Unlike camera-sample renders, a crop window is the whole
//! image's render cut to the window, and no per-pixel variance is given.

use super::shading::Frame;
use super::{Integrator, RayCounters, TracedRay};
use crate::bsdf::Lobes;
use crate::geometry::{Ray, Vec3};
use crate::light::{VisibleEmitter, off_surface};
use crate::render::film_tile::Filter;
use crate::render::renderer::{RenderOptions, RenderOutput, progress_bar, show_progress};
use crate::render::{Camera, Image, Sampler};
use crate::scene::{Interaction, RenderScene, SamplerKind};
use crate::settings::{Settings, TILE_BATCH_PIXELS};
use rayon::prelude::*;

/// Light paths traced per work item, each item splatting onto its own copy of the film (merged in order, so
/// that the image does not depend on the thread count).
const PATHS_PER_CHUNK: u64 = 1 << 16;

/// The particle tracer.
#[derive(Clone, Copy, Debug)]
pub struct ParticleTracer {
    /// Longest path in vertices (`u32::MAX` for unbounded).
    pub max_depth: u32,
    /// Depth after which Russian roulette applies.
    pub rr_depth: u32,
    /// Do not show emitters seen directly.
    pub hide_emitters: bool,
}

impl ParticleTracer {
    /// From Mitsuba's parameters (`max_depth` −1 for unbounded).
    pub fn new(max_depth: i32, rr_depth: u32, hide_emitters: bool) -> Self {
        Self { max_depth: super::depth_limit(max_depth), rr_depth, hide_emitters }
    }
}

impl Integrator for ParticleTracer {
    /// A camera ray alone has no estimate in a particle tracer: the renderer traces its paths from the lights
    /// instead ([`Integrator::particle_tracer`]), and never calls this.
    fn radiance_traced(&self, _: &RenderScene, _: &TracedRay, _: &mut Sampler, _: &mut RayCounters) -> Vec3 {
        Vec3::ZERO
    }

    fn particle_tracer(&self) -> Option<&ParticleTracer> {
        Some(self)
    }
}

/// The film of one work item: per-pixel sums of splats over the whole image.
struct Splats<'a> {
    width: usize,
    height: usize,
    filter: &'a Filter,
    sum: Vec<Vec3>,
    nonfinite: u64,
}

impl Splats<'_> {
    /// Adds `value` at image position `(px, py)` in pixels: to the pixel it lies in for the box filter, else
    /// over the filter's footprint with weights normalised to sum to one over the whole footprint, the part
    /// beyond the image's edge lost (Mitsuba's image block for splats).
    fn add(&mut self, px: f32, py: f32, value: Vec3) {
        if !value.is_finite() {
            self.nonfinite += 1;
            return;
        }
        if self.filter.is_box() {
            let (x, y) = (px.floor(), py.floor());
            if x >= 0.0 && y >= 0.0 && (x as usize) < self.width && (y as usize) < self.height {
                self.sum[y as usize * self.width + x as usize] += value;
            }
            return;
        }
        let (cx, cy, r) = (px - 0.5, py - 0.5, self.filter.radius());
        let (xa, xb) = ((cx - r).ceil() as i64, (cx + r).floor() as i64);
        let (ya, yb) = ((cy - r).ceil() as i64, (cy + r).floor() as i64);
        let f = |x: i64, c: f32| self.filter.eval(x as f32 - c);
        let total = (xa..=xb).map(|x| f(x, cx)).sum::<f32>() * (ya..=yb).map(|y| f(y, cy)).sum::<f32>();
        if total == 0.0 {
            return;
        }
        for y in ya.max(0)..=yb.min(self.height as i64 - 1) {
            for x in xa.max(0)..=xb.min(self.width as i64 - 1) {
                let w = f(x, cx) * f(y, cy) / total;
                self.sum[y as usize * self.width + x as usize] += value * w;
            }
        }
    }
}

/// What a light path needs besides its own state: the scene, the camera and the image size.
struct Tracer<'a> {
    scene: &'a RenderScene,
    camera: Camera,
    params: ParticleTracer,
    size: (f32, f32),
}

impl Tracer<'_> {
    /// Whether nothing lies between `origin` (on the surface `si`, or off a light's) and the camera: the
    /// shadow ray of a join.
    fn sees(&self, si: Option<&Interaction>, origin: Vec3, c: &mut RayCounters) -> bool {
        let eye = self.camera.position();
        c.shadow += 1;
        let ray = match si {
            Some(si) => {
                let from = si.spawn_origin(eye - origin);
                si.ray_from(from, eye - from)
            }
            None => Ray::new(origin, eye - origin),
        };
        !self.scene.accel.any_hit(&self.scene.geometry, &ray, 0.0, 1.0, &mut c.traversal)
    }

    /// The film position, in pixels, of image coordinates `st`.
    fn pixel(&self, st: glam::Vec2) -> (f32, f32) {
        (st.x * self.size.0, st.y * self.size.1)
    }

    /// Splats a light (an area light's point or a distant light's direction) the camera sees directly.
    fn visible_emitter(&self, e: VisibleEmitter, film: &mut Splats, c: &mut RayCounters) {
        let eye = self.camera.position();
        match e {
            VisibleEmitter::Surface { point, normal, weight } => {
                let cos = normal.dot((eye - point).normalize_or_zero());
                if cos <= 0.0 {
                    return;
                }
                let origin = off_surface(point, normal);
                if let Some((st, importance)) = self.camera.connect(origin)
                    && self.sees(None, origin, c)
                {
                    let (px, py) = self.pixel(st);
                    film.add(px, py, weight * (cos * importance));
                }
            }
            VisibleEmitter::Distant { dir, weight } => {
                let Some((st, importance)) = self.camera.connect_direction(dir) else { return };
                c.shadow += 1;
                if !self.scene.accel.any_hit(
                    &self.scene.geometry,
                    &Ray::new(eye, dir),
                    0.0,
                    f32::INFINITY,
                    &mut c.traversal,
                ) {
                    let (px, py) = self.pixel(st);
                    film.add(px, py, weight * importance);
                }
            }
        }
    }

    /// Traces one light path and splats its joins to the camera.
    fn path(&self, sampler: &mut Sampler, film: &mut Splats, c: &mut RayCounters) {
        let scene = self.scene;
        let max_depth = self.params.max_depth;
        if max_depth == 0 {
            return;
        }
        let (u, u2) = (sampler.next_1d(), sampler.next_2d());
        if !self.params.hide_emitters
            && let Some(e) = scene.lights.sample_visible(u, u2, self.camera.position(), &scene.textures)
        {
            self.visible_emitter(e, film, c);
        }
        let (u, u_pos, u_dir) = (sampler.next_1d(), sampler.next_2d(), sampler.next_2d());
        let Some(emission) = scene.lights.sample_emission(u, u_pos, u_dir, &scene.textures) else { return };
        c.light += 1;
        let mut ray = Ray::new(emission.origin, emission.dir);
        let mut throughput = emission.weight;
        let mut eta = 1.0f32;
        let mut depth = 1u32;
        while depth < max_depth {
            let Some(hit) = scene.accel.closest_hit(&scene.geometry, &ray, 0.0, f32::INFINITY, &mut c.traversal) else {
                break;
            };
            let si = scene.geometry.interaction(&ray, &hit);
            let frame = Frame::of(&si);
            let bsdf = scene.bsdfs[si.material as usize].at_surface(&si, &frame, &scene.textures);
            let to_light = -ray.dir;
            let wi = frame.to_local(to_light);
            // The join: the radiance BSDF with the camera's side as the viewer's, its cosine moved to the light's
            // side, and Veach's shading-normal factor; together |ng·to_camera| / |ng·to_light|.
            if bsdf.lobes().intersects(Lobes::SMOOTH)
                && let Some((st, importance)) = self.camera.connect(si.p)
            {
                let to_camera = (self.camera.position() - si.p).normalize();
                let wo = frame.to_local(to_camera);
                let (a, b) = (si.ng.dot(to_light), si.ng.dot(to_camera));
                if a * wi.z > 0.0 && b * wo.z > 0.0 {
                    let f = bsdf.eval(wo, wi) * (b / a).abs();
                    if f != Vec3::ZERO && self.sees(Some(&si), si.p, c) {
                        let (px, py) = self.pixel(st);
                        film.add(px, py, throughput * f * importance);
                    }
                }
            }
            let (u1, u2) = (sampler.next_1d(), sampler.next_2d());
            let Some(bs) = bsdf.sample(wi, u1, u2) else { break };
            let wo_world = frame.to_world(bs.wo);
            let (a, b) = (si.ng.dot(to_light), si.ng.dot(wo_world));
            if !(a * wi.z > 0.0 && b * bs.wo.z > 0.0) {
                break;
            }
            // Importance is not compressed across a refracting interface as radiance is: the radiance weight's
            // 1/η² undone.
            let mut weight = bs.weight;
            if bs.lobe.intersects(Lobes::TRANSMISSION) {
                weight *= bs.eta * bs.eta;
            }
            throughput *= weight * (wi.z * b / (bs.wo.z * a)).abs();
            eta *= bs.eta;
            let t_max_component = throughput.max_element();
            if t_max_component.is_nan() || t_max_component <= 0.0 {
                break;
            }
            depth += 1;
            if depth >= max_depth {
                break;
            }
            if depth > self.params.rr_depth {
                let q = (t_max_component * eta * eta).min(0.95);
                if sampler.next_1d() >= q {
                    break;
                }
                throughput /= q;
            }
            ray = si.spawn_ray(wo_world);
            c.bsdf += 1;
        }
    }
}

/// Renders `scene` with the particle tracer `params` (see the module documentation); the whole image is
/// rendered and the window of `settings` cut from it.
pub fn render(
    scene: &RenderScene,
    settings: &Settings,
    params: &ParticleTracer,
    options: RenderOptions,
) -> Result<RenderOutput, rayon::ThreadPoolBuildError> {
    let (w, h) = (settings.width as usize, settings.height as usize);
    let spp = Sampler::sample_count(scene.sampler, settings.samples_per_pixel);
    let total = spp as u64 * (w * h) as u64;
    let chunks = total.div_ceil(PATHS_PER_CHUNK);
    let filter = Filter::new(scene.filter);
    let tracer = Tracer {
        scene,
        camera: Camera::new(&scene.camera, settings.width, settings.height),
        params: *params,
        size: (w as f32, h as f32),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(settings.threads).build()?;
    let bar = progress_bar(options.progress, chunks);
    let t0 = std::time::Instant::now();
    let render_chunk = |chunk: u64| {
        let mut film = Splats { width: w, height: h, filter: &filter, sum: vec![Vec3::ZERO; w * h], nonfinite: 0 };
        let mut c = RayCounters::default();
        let mut sampler = Sampler::new(SamplerKind::Independent, 1, settings.seed);
        let paths = PATHS_PER_CHUNK.min(total - chunk * PATHS_PER_CHUNK);
        for k in 0..paths {
            sampler.start(chunk, k as u32);
            tracer.path(&mut sampler, &mut film, &mut c);
        }
        bar.inc(1);
        (film, c)
    };
    // Items in batches a multiple of the thread count, their films within the tiles' memory estimate
    // (Settings::framebuffer_bytes).
    let threads = settings.threads.max(1) as u64;
    let batch = ((TILE_BATCH_PIXELS / (w * h).max(1) as u64) / threads * threads).max(threads);
    let mut sum = vec![Vec3::ZERO; w * h];
    let (mut counters, mut nonfinite) = (RayCounters::default(), 0);
    pool.install(|| {
        let mut start = 0;
        while start < chunks {
            let end = (start + batch).min(chunks);
            let films: Vec<_> = (start..end).into_par_iter().map(render_chunk).collect();
            for (film, c) in &films {
                for (s, v) in sum.iter_mut().zip(&film.sum) {
                    *s += *v;
                }
                counters += *c;
                nonfinite += film.nonfinite;
            }
            start = end;
            show_progress(&bar, t0, options);
        }
    });
    bar.finish_and_clear();
    let window = settings.window();
    let scale = 1.0 / spp as f32;
    let pixels = (window.y as usize..(window.y + window.height) as usize)
        .flat_map(|y| (window.x as usize..(window.x + window.width) as usize).map(move |x| (x, y)))
        .map(|(x, y)| sum[y * w + x] * scale)
        .collect();
    Ok(RenderOutput {
        image: Image { width: window.width, height: window.height, pixels },
        variance: None,
        counters,
        nonfinite_samples: nonfinite,
        samples_per_pixel: spp,
    })
}
