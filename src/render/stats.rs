//! The statistics of a render: the report's phases and counters, as a summary and as JSON.

use super::RayCounters;
use crate::accel::{AccelStats, TraversalCounters};
use serde::Serialize;

/// Seconds per phase.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Phases {
    /// Creating (or loading) the scene.
    pub scene: f64,
    /// Building the acceleration structure.
    pub build: f64,
    /// Rendering (ray casting and shading).
    pub render: f64,
    /// Writing the image.
    pub write: f64,
}

/// Rays by kind, as written to JSON.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct RayTotals {
    /// Camera rays.
    pub camera: u64,
    /// Shadow rays.
    pub shadow: u64,
    /// Reflection rays.
    pub reflection: u64,
    /// Refraction rays.
    pub refraction: u64,
    /// Rays continuing paths in BSDF-sampled directions.
    pub bsdf: u64,
    /// Rays leaving the lights (the particle tracer's).
    pub light: u64,
    /// All rays.
    pub total: u64,
}

/// Rays per second of the render phase, by kind.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct RayRates {
    /// Camera rays per second.
    pub camera: f64,
    /// Shadow rays per second.
    pub shadow: f64,
    /// Reflection and refraction rays (the report's integrator) per second.
    pub specular: f64,
    /// BSDF-sampled rays per second.
    pub bsdf: f64,
    /// Rays leaving the lights per second.
    pub light: f64,
}

/// The acceleration structure's statistics with the traversal work of this render.
#[derive(Clone, Debug, Default, Serialize)]
pub struct AccelReport {
    /// Build-time figures.
    #[serde(flatten)]
    pub build: AccelStats,
    /// Nodes or cells visited by all rays.
    pub nodes_visited: u64,
    /// Primitive tests by all rays.
    pub intersection_tests: u64,
    /// Nodes visited per ray.
    pub nodes_visited_per_ray: f64,
    /// Primitive tests per ray.
    pub intersection_tests_per_ray: f64,
}

/// Everything measured about one render.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RenderStats {
    /// Scene name.
    pub scene: String,
    /// Primitives (spheres plus triangles).
    pub primitives: u64,
    /// Spheres.
    pub spheres: u64,
    /// Triangles.
    pub triangles: u64,
    /// Acceleration structure name.
    pub accel: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The window rendered, `[x, y, width, height]` in pixels of the whole `width × height` image (`--crop`,
    /// `--part`), or none for the whole image.
    pub crop: Option<[u32; 4]>,
    /// Samples per pixel.
    pub spp: u32,
    /// Worker threads used.
    pub threads: usize,
    /// The integrator.
    pub integrator: String,
    /// Samples whose value was NaN or infinite (counted, and dropped from their pixels).
    pub nonfinite_samples: u64,
    /// Seconds per phase.
    pub phases: Phases,
    /// Rays by kind.
    pub rays: RayTotals,
    /// Rays per second of render phase.
    pub rays_per_second: f64,
    /// Rays per second of render phase, by kind.
    pub rays_per_second_by_kind: RayRates,
    /// Primitive intersection tests.
    pub intersection_tests: u64,
    /// The structure's statistics.
    pub accel_stats: AccelReport,
}

impl RenderStats {
    /// Fills the ray and traversal figures from the render's counters.
    pub fn set_counters(&mut self, c: &RayCounters) {
        self.rays = RayTotals {
            camera: c.camera,
            shadow: c.shadow,
            reflection: c.reflection,
            refraction: c.refraction,
            bsdf: c.bsdf,
            light: c.light,
            total: c.total(),
        };
        let TraversalCounters { nodes_visited, intersection_tests } = c.traversal;
        self.intersection_tests = intersection_tests;
        let per_ray = |x: u64| {
            if c.total() == 0 { 0.0 } else { x as f64 / c.total() as f64 }
        };
        self.accel_stats.nodes_visited = nodes_visited;
        self.accel_stats.intersection_tests = intersection_tests;
        self.accel_stats.nodes_visited_per_ray = per_ray(nodes_visited);
        self.accel_stats.intersection_tests_per_ray = per_ray(intersection_tests);
        let rate = |n: u64| if self.phases.render > 0.0 { n as f64 / self.phases.render } else { 0.0 };
        self.rays_per_second = rate(c.total());
        self.rays_per_second_by_kind = RayRates {
            camera: rate(c.camera),
            shadow: rate(c.shadow),
            specular: rate(c.reflection + c.refraction),
            bsdf: rate(c.bsdf),
            light: rate(c.light),
        };
    }

    /// A short human-readable summary.
    pub fn summary(&self) -> String {
        let p = &self.phases;
        let a = &self.accel_stats;
        let mut s = format!(
            "scene      {} ({} primitives: {} spheres, {} triangles)\n\
             image      {}x{}, {} spp, {} threads, integrator {}\n\
             phases     scene {:.3} s, build {:.3} s, render {:.3} s, write {:.3} s\n\
             rays       {} total: {} camera, {} shadow, {} reflection, {} refraction, {} bsdf, {} light ({:.2} M rays/s)\n\
             accel      {}: {} nodes, {} leaves, depth {}, {:.1} KiB, {:.1} prims/leaf",
            self.scene,
            self.primitives,
            self.spheres,
            self.triangles,
            self.width,
            self.height,
            self.spp,
            self.threads,
            self.integrator,
            p.scene,
            p.build,
            p.render,
            p.write,
            self.rays.total,
            self.rays.camera,
            self.rays.shadow,
            self.rays.reflection,
            self.rays.refraction,
            self.rays.bsdf,
            self.rays.light,
            self.rays_per_second / 1e6,
            self.accel,
            a.build.nodes,
            a.build.leaves,
            a.build.max_depth,
            a.build.bytes as f64 / 1024.0,
            a.build.avg_prims_per_leaf,
        );
        if let Some(sah) = a.build.sah_cost {
            s += &format!(", SAH cost {sah:.2}");
        }
        s += &format!(
            "\ntraversal  {} nodes visited ({:.1}/ray), {} intersection tests ({:.1}/ray)",
            a.nodes_visited, a.nodes_visited_per_ray, a.intersection_tests, a.intersection_tests_per_ray
        );
        s
    }
}
