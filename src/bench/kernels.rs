//! The ray-kernel laboratory behind `raylab trace` and `raylab bench --kernels`: a structure's queries timed on
//! a fixed list of rays, with nothing else in the loop (no camera, no shading), the way Embree's and tinybvh's
//! kernels are measured.
//!
//! A pass traces every ray once on the current rayon pool, in chunks of [`CHUNK`] consecutive rays (the
//! chunking of the Embree kit's harness), and stores each ray's result, so the work cannot be optimised away
//! and two structures can be compared ray by ray. [`build_timed`] times builds (from a copy of the primitives
//! in their original order, the copy made outside the timed region, the leaf-order layout inside it as in
//! [`crate::scene::RenderScene::build`]); [`time_passes`] times passes after untimed warm-up passes and checks
//! that every pass found the same number of hits.

use super::rayfile::RayRecord;
use super::raysets::View;
use super::timing::Timing;
use crate::accel::{AccelError, AccelParams, AccelStats, Accelerator, RayQuery, TraversalCounters};
use crate::geometry::{Aabb, Ray};
use crate::scene::mesh_io::LoadedMesh;
use crate::scene::vertex_spheres::{auto_radius, vertex_spheres};
use crate::scene::xml::FieldOfView;
use crate::scene::{EmitterDesc, Geometry, Scene, build_accel};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Consecutive rays a worker takes at a time.
pub const CHUNK: usize = 1024;

/// The query a pass makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Query {
    /// The nearest hit ([`Accelerator::closest_hit`]).
    Closest,
    /// Whether anything is hit, stopping at the first hit found ([`Accelerator::any_hit`]).
    Any,
}

impl Query {
    /// `"closest"` or `"any"`.
    pub fn name(self) -> &'static str {
        match self {
            Query::Closest => "closest",
            Query::Any => "any",
        }
    }
}

/// What the primitives of a traced scene are.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum Shapes {
    /// One sphere per vertex of a mesh file.
    Spheres {
        /// Their radius, in the mesh's units.
        radius: f32,
    },
    /// The triangles of a mesh file.
    Triangles,
    /// A scene's spheres and triangles.
    Scene,
}

/// A scene ready for the laboratory: the primitives and the view their standard ray sets come from.
pub struct TraceScene {
    /// The primitives, in their original order.
    pub geometry: Geometry,
    /// What they are.
    pub shapes: Shapes,
    /// Camera, size and light of the ray sets.
    pub view: View,
    /// A scene file's field of view, for another image size.
    pub fov: Option<FieldOfView>,
}

impl TraceScene {
    /// A mesh file as triangles, or with `spheres` as one sphere per vertex (every vertex of the file) of
    /// `radius`, or of the automatic radius ([`auto_radius`]) when `None`. The view is the kit's, framing all
    /// the file's vertices.
    pub fn from_mesh(loaded: LoadedMesh, spheres: bool, radius: Option<f32>) -> Result<Self, String> {
        let points = loaded.vertices();
        let bounds = points.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p));
        if points.is_empty() {
            return Err("the mesh has no vertices".into());
        }
        let mut geometry = Geometry::default();
        let shapes = if spheres {
            let r = match radius {
                Some(r) => r,
                None => auto_radius(&loaded.mesh, points)
                    .ok_or("no automatic sphere radius (fewer than two distinct vertices); give --radius")?
                    .radius(),
            };
            if !(r.is_finite() && r > 0.0) {
                return Err(format!("the sphere radius must be a positive number, got {r}"));
            }
            geometry.spheres = vertex_spheres(points, r);
            geometry.sphere_materials = vec![0; points.len()];
            Shapes::Spheres { radius: r }
        } else {
            if loaded.mesh.indices.is_empty() {
                return Err("the mesh has no triangles (a point cloud): trace it with --spheres".into());
            }
            geometry.push_mesh(loaded.mesh, 0);
            Shapes::Triangles
        };
        Ok(TraceScene { geometry, shapes, view: View::kit(bounds), fov: None })
    }

    /// A scene's shapes, viewed from its camera at its image size, its first point light the light of the
    /// shadow rays; `fov` is the scene file's field of view, if it has one.
    pub fn from_scene(scene: Scene, fov: Option<FieldOfView>) -> Self {
        let mut geometry = Geometry {
            spheres: scene.spheres.iter().map(|s| s.sphere).collect(),
            sphere_materials: scene.spheres.iter().map(|s| s.material).collect(),
            ..Default::default()
        };
        let light = scene.emitters.iter().find_map(|e| match e {
            EmitterDesc::Point { position, .. } => Some(*position),
            _ => None,
        });
        let bounds = scene.bounds();
        let mut camera = scene.camera;
        let (width, height) = (scene.settings.width, scene.settings.height);
        if let Some(f) = fov {
            camera.vfov_degrees = f.vertical(width, height);
        }
        for m in scene.meshes {
            geometry.push_mesh(m.mesh, m.material);
        }
        for o in scene.sdf_grids {
            geometry.push_sdf_grid(o.grid, o.material);
        }
        for o in scene.curves {
            geometry.push_curves(o.curves, o.material);
        }
        let view = View { width, height, camera: super::raysets::ViewCamera::Scene(camera), light, bounds, seed: 1 };
        TraceScene { geometry, shapes: Shapes::Scene, view, fov }
    }

    /// Sets the image size of the ray sets (a scene's field of view follows it).
    pub fn set_size(&mut self, width: u32, height: u32) {
        (self.view.width, self.view.height) = (width, height);
        if let (Some(f), super::raysets::ViewCamera::Scene(c)) = (self.fov, &mut self.view.camera) {
            c.vfov_degrees = f.vertical(width, height);
        }
    }

    /// Primitive count.
    pub fn primitives(&self) -> usize {
        self.geometry.primitive_count()
    }
}

/// One pass's result.
#[derive(Clone, Copy, Debug, Default)]
pub struct Pass {
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Rays that hit.
    pub hits: u64,
    /// Traversal work.
    pub counters: TraversalCounters,
}

/// A hit's distance for the closest-hit query; `0` marks an any-hit query's hit (its distance is unknown).
const ANY_HIT: f32 = 0.0;

/// Traces every ray of `rays` once with `query` on the current rayon pool, storing into `out[i]` ray `i`'s hit
/// distance (closest hit), or `ANY_HIT`'s 0 for a hit of the any-hit query, and `+inf` for a miss. With
/// `grouped`, the rays go to the structure [`GROUP`] at a time ([`Accelerator::closest_hits`], which the BVHs
/// trace as packets where the rays are coherent), else one at a time.
pub fn trace_pass(
    accel: &dyn Accelerator<Geometry>,
    g: &Geometry,
    rays: &[RayRecord],
    query: Query,
    grouped: bool,
    out: &mut [f32],
) -> Pass {
    assert_eq!(rays.len(), out.len(), "one result per ray");
    let start = Instant::now();
    let (hits, counters) = rays
        .par_chunks(CHUNK)
        .zip(out.par_chunks_mut(CHUNK))
        .map(|(rs, ts)| {
            let mut c = TraversalCounters::default();
            if grouped {
                trace_grouped(accel, g, rs, query, ts, &mut c);
            } else {
                for (r, t) in rs.iter().zip(ts.iter_mut()) {
                    let ray = Ray::new(r.origin.into(), r.dir.into());
                    *t = match query {
                        Query::Closest => {
                            accel.closest_hit(g, &ray, r.t_min, r.t_max, &mut c).map_or(f32::INFINITY, |h| h.t)
                        }
                        Query::Any => {
                            if accel.any_hit(g, &ray, r.t_min, r.t_max, &mut c) {
                                ANY_HIT
                            } else {
                                f32::INFINITY
                            }
                        }
                    };
                }
            }
            (ts.iter().filter(|t| **t != f32::INFINITY).count() as u64, c)
        })
        .reduce(
            || (0, TraversalCounters::default()),
            |(h1, mut c1), (h2, c2)| {
                c1 += c2;
                (h1 + h2, c1)
            },
        );
    Pass { seconds: start.elapsed().as_secs_f64(), hits, counters }
}

/// Rays handed to a structure at a time by a grouped pass: one packet's worth, built on the stack (larger groups
/// measured slower: BENCHMARKS.md, "Packets").
pub const GROUP: usize = 16;

/// The rays `rs` through the group queries, [`GROUP`] at a time (see [`trace_pass`]).
fn trace_grouped(
    accel: &dyn Accelerator<Geometry>,
    g: &Geometry,
    rs: &[RayRecord],
    query: Query,
    ts: &mut [f32],
    c: &mut TraversalCounters,
) {
    let blank =
        RayQuery { ray: Ray::new(crate::geometry::Vec3::ZERO, crate::geometry::Vec3::X), t_min: 0.0, t_max: 0.0 };
    let mut queries = [blank; GROUP];
    let mut closest = [None; GROUP];
    let mut any = [false; GROUP];
    for (rs, ts) in rs.chunks(GROUP).zip(ts.chunks_mut(GROUP)) {
        let n = rs.len();
        for (q, r) in queries.iter_mut().zip(rs) {
            *q = RayQuery { ray: Ray::new(r.origin.into(), r.dir.into()), t_min: r.t_min, t_max: r.t_max };
        }
        match query {
            Query::Closest => {
                accel.closest_hits(g, &queries[..n], &mut closest[..n], c);
                for (t, h) in ts.iter_mut().zip(&closest) {
                    *t = h.map_or(f32::INFINITY, |h| h.t);
                }
            }
            Query::Any => {
                accel.any_hits(g, &queries[..n], &mut any[..n], c);
                for (t, &h) in ts.iter_mut().zip(&any) {
                    *t = if h { ANY_HIT } else { f32::INFINITY };
                }
            }
        }
    }
}

/// Replaces the any-hit marks of `out` (from [`trace_pass`] with [`Query::Any`]) by the closest hit's distance,
/// which is the distance of a hit; fails on a ray where the two queries disagree (a defect of the structure).
pub fn any_hit_distances(
    accel: &dyn Accelerator<Geometry>,
    g: &Geometry,
    rays: &[RayRecord],
    out: &mut [f32],
) -> Result<(), String> {
    let bad = rays.par_iter().zip(out.par_iter_mut()).enumerate().filter_map(|(i, (r, t))| {
        let ray = Ray::new(r.origin.into(), r.dir.into());
        let mut c = TraversalCounters::default();
        let closest = accel.closest_hit(g, &ray, r.t_min, r.t_max, &mut c).map(|h| h.t);
        let any = *t != f32::INFINITY;
        *t = closest.unwrap_or(f32::INFINITY);
        (any != closest.is_some()).then_some((i, any))
    });
    match bad.min_by_key(|&(i, _)| i) {
        None => Ok(()),
        Some((i, any)) => Err(format!(
            "{}: ray {i}: the any-hit query {} but the closest-hit query {}",
            accel.name(),
            if any { "found a hit" } else { "found none" },
            if any { "found none" } else { "found one" }
        )),
    }
}

/// How a structure is measured.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct KernelConfig {
    /// Timed builds (at least one).
    pub builds: usize,
    /// Untimed passes before the timed ones.
    pub warmup: usize,
    /// Timed passes (at least one).
    pub runs: usize,
    /// Hand the rays to the structure in groups (see [`trace_pass`]) rather than one at a time.
    pub grouped: bool,
}

/// A structure built and timed, over its own copy of the primitives (in the structure's leaf order).
pub struct Built {
    /// The structure.
    pub accel: Box<dyn Accelerator<Geometry>>,
    /// The primitives, reordered for it.
    pub geometry: Geometry,
    /// Its statistics.
    pub stats: AccelStats,
    /// Seconds of each build.
    pub build: Timing,
}

/// Builds `name` over a copy of `base` `builds` times (at least once) on the current rayon pool, each time from
/// the primitives in their original order, and keeps the last build.
pub fn build_timed(base: &Geometry, name: &str, params: &AccelParams, builds: usize) -> Result<Built, AccelError> {
    // Queries are exact only within the supported range, as for a render (see `RenderScene::build`).
    crate::geometry::SupportedRange::check(&base.spheres, &base.triangles, &[]).map_err(AccelError::OutOfRange)?;
    let mut runs = Vec::new();
    let mut last = None;
    for _ in 0..builds.max(1) {
        drop(last.take());
        let mut g = base.clone();
        let (accel, stats) = build_accel(&mut g, name, params)?;
        runs.push(stats.build_seconds);
        last = Some((accel, stats, g));
    }
    let (accel, stats, geometry) = last.expect("at least one build");
    Ok(Built { accel, geometry, stats, build: Timing::from_runs(runs) })
}

/// One structure's passes over one list of rays.
#[derive(Clone, Debug)]
pub struct Measurement {
    /// The structure.
    pub accel: String,
    /// Pass seconds.
    pub pass: Timing,
    /// Rays per pass.
    pub rays: usize,
    /// Rays that hit (the same in every pass).
    pub hits: u64,
    /// Traversal work of one pass.
    pub counters: TraversalCounters,
    /// Each ray's result: hit distance (any-hit: 0 for a hit), `+inf` for a miss.
    pub t: Vec<f32>,
}

impl Measurement {
    /// Millions of rays per second: (median, min, max), the min from the slowest pass, the max from the fastest.
    pub fn mrays_per_s(&self) -> (f64, f64, f64) {
        let rate = |s: f64| if s > 0.0 { self.rays as f64 / s / 1e6 } else { 0.0 };
        (rate(self.pass.median), rate(self.pass.max), rate(self.pass.min))
    }

    /// Fraction of the rays that hit.
    pub fn hit_fraction(&self) -> f64 {
        self.hits as f64 / self.rays.max(1) as f64
    }

    /// Nodes visited and primitives tested per ray.
    pub fn per_ray(&self) -> (f64, f64) {
        let n = self.rays.max(1) as f64;
        (self.counters.nodes_visited as f64 / n, self.counters.intersection_tests as f64 / n)
    }
}

/// Traces `rays` with `query` through `built`, `cfg.warmup` untimed passes then `cfg.runs` timed ones, on the
/// current rayon pool. A pass finding a different number of hits than the first is an error.
pub fn time_passes(
    built: &Built,
    rays: &[RayRecord],
    query: Query,
    cfg: KernelConfig,
) -> Result<Measurement, AccelError> {
    let name = built.accel.name();
    let mut t = vec![0f32; rays.len()];
    let mut first: Option<Pass> = None;
    let mut runs = Vec::new();
    for i in 0..cfg.warmup + cfg.runs.max(1) {
        let p = trace_pass(built.accel.as_ref(), &built.geometry, rays, query, cfg.grouped, &mut t);
        let f = *first.get_or_insert(p);
        if p.hits != f.hits {
            return Err(AccelError::Invalid {
                name: name.to_string(),
                reason: format!(
                    "pass {i} found {} hits, pass 0 found {} (tracing is not deterministic)",
                    p.hits, f.hits
                ),
            });
        }
        if i >= cfg.warmup {
            runs.push(p.seconds);
        }
    }
    let f = first.expect("at least one pass");
    Ok(Measurement {
        accel: name.to_string(),
        pass: Timing::from_runs(runs),
        rays: rays.len(),
        hits: f.hits,
        counters: f.counters,
        t: std::hint::black_box(t),
    })
}

/// How two structures' results agree, ray by ray.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Agreement {
    /// Rays compared.
    pub rays: u64,
    /// Rays where one hits and the other misses.
    pub hit_mismatches: u64,
    /// Rays where both hit but the distances differ by more than the tolerance (closest hit only).
    pub t_mismatches: u64,
    /// The first ray that disagrees.
    pub first_mismatch: Option<u64>,
}

impl Agreement {
    /// Fraction of the rays where hit and miss agree.
    pub fn hit_agree(&self) -> f64 {
        1.0 - self.hit_mismatches as f64 / self.rays.max(1) as f64
    }

    /// Fraction of the rays that agree in hit and distance.
    pub fn t_agree(&self) -> f64 {
        1.0 - (self.hit_mismatches + self.t_mismatches) as f64 / self.rays.max(1) as f64
    }

    /// Passes when at most one ray in 10,000 (and at least one ray) disagrees, the allowance of the benchmark's
    /// image check: exactly tied primitives may resolve differently, and a ray grazing a silhouette may be
    /// decided differently by two exact-to-rounding tests.
    pub fn passed(&self) -> bool {
        self.hit_mismatches + self.t_mismatches <= (self.rays / 10_000).max(1)
    }
}

/// Compares results `a` and `b` (distances, `+inf` for a miss) ray by ray; distances agree within
/// `rel_tol × |a|` (pass `None` to compare hits and misses only, as for the any-hit query).
pub fn agreement(a: &[f32], b: &[f32], rel_tol: Option<f32>) -> Agreement {
    let mut ag =
        Agreement { rays: a.len().min(b.len()) as u64, hit_mismatches: 0, t_mismatches: 0, first_mismatch: None };
    for (i, (&x, &y)) in a.iter().zip(b).enumerate() {
        let (hx, hy) = (x.is_finite(), y.is_finite());
        let bad = if hx != hy {
            ag.hit_mismatches += 1;
            true
        } else if let (true, Some(tol)) = (hx, rel_tol) {
            let far = (x - y).abs() > tol * x.abs();
            ag.t_mismatches += u64::from(far);
            far
        } else {
            false
        };
        if bad && ag.first_mismatch.is_none() {
            ag.first_mismatch = Some(i as u64);
        }
    }
    ag
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agreement_counts() {
        let inf = f32::INFINITY;
        let a = [1.0, inf, 2.0, 3.0, inf];
        let b = [1.0, 5.0, 2.0001, 3.1, inf];
        let ag = agreement(&a, &b, Some(1e-3));
        assert_eq!((ag.rays, ag.hit_mismatches, ag.t_mismatches, ag.first_mismatch), (5, 1, 1, Some(1)));
        assert!((ag.hit_agree() - 0.8).abs() < 1e-12 && (ag.t_agree() - 0.6).abs() < 1e-12);
        assert_eq!(agreement(&a, &b, None).t_mismatches, 0);
        assert!(agreement(&a, &a, Some(0.0)).passed());
    }
}
