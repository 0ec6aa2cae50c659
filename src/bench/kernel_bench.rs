//! `raylab bench --kernels`: every structure's ray kernels on a scene's three standard ray sets (primary,
//! shadow, diffuse; see [`super::raysets`]), in the manner of tinybvh's speed test: one build, then each set
//! traced alone, Mrays/s per set.
//!
//! The sets are made once per case (primary hits found with `bvh`) and traced by every structure. Brute force
//! (`none`), when measured, traces an evenly spread subset of each set that keeps a pass within a budget of
//! ray–primitive tests, and every other structure's results are checked against its results on that subset
//! (hits and distances); without brute force they are checked against the first structure's.

use super::BenchError;
use super::kernels::{self, Agreement, KernelConfig, Measurement, Query, TraceScene};
use super::rayfile::RayRecord;
use super::raysets::RayKind;
use super::timing::Timing;
use crate::accel::AccelParams;
use serde::Serialize;

/// Ray–primitive tests brute force may make per pass before it traces a subset of the rays instead.
pub const NONE_BUDGET: f64 = 2e8;

/// Relative tolerance of hit distances between two structures.
pub const T_TOLERANCE: f32 = 1e-4;

/// One structure on one ray set of one case.
#[derive(Clone, Debug, Serialize)]
pub struct KindResult {
    /// The set.
    pub kind: RayKind,
    /// Rays traced per pass (fewer than the set's for brute force on a subset).
    pub rays: u64,
    /// Millions of rays per second at the median pass.
    pub mrays_per_s: f64,
    /// The same at the slowest pass.
    pub mrays_per_s_min: f64,
    /// The same at the fastest pass.
    pub mrays_per_s_max: f64,
    /// Fraction of the rays that hit.
    pub hit_fraction: f64,
    /// Nodes visited per ray.
    pub nodes_per_ray: f64,
    /// Primitives tested per ray.
    pub tests_per_ray: f64,
    /// Agreement with the reference structure, on the rays both traced.
    pub agreement: Option<Agreement>,
}

/// One structure on one case: the row of the table.
#[derive(Clone, Debug, Serialize)]
pub struct KernelRow {
    /// Case label (`bunny`, `sphereflake`).
    pub case: String,
    /// Spheres.
    pub spheres: u64,
    /// Triangles.
    pub triangles: u64,
    /// Image size of the sets.
    pub width: u32,
    /// Image height of the sets.
    pub height: u32,
    /// Threads.
    pub threads: usize,
    /// The structure.
    pub accel: String,
    /// Build seconds.
    pub build: Timing,
    /// Memory of the structure, bytes.
    pub memory_bytes: u64,
    /// Whether this structure traced a subset of the rays (brute force).
    pub subset: bool,
    /// Primary, shadow and diffuse, in that order.
    pub kinds: Vec<KindResult>,
}

/// The three standard sets of `scene`, primary hits found with `bvh` (built once, untimed).
pub fn ray_sets(scene: &TraceScene) -> Result<Vec<(RayKind, Vec<RayRecord>)>, BenchError> {
    let primary = scene.view.primary_rays();
    let built = kernels::build_timed(&scene.geometry, "bvh", &AccelParams::default(), 1)?;
    let once = KernelConfig { builds: 1, warmup: 0, runs: 1, grouped: true };
    let m = kernels::time_passes(&built, &primary, Query::Closest, once)?;
    let n = scene.view.pixels();
    let mut sets = vec![];
    for kind in [RayKind::Shadow, RayKind::Diffuse] {
        let rays = scene.view.secondary_rays(kind, &primary, &m.t, n).ok_or_else(|| {
            BenchError::Output(format!(
                "no primary ray of the {}x{} view hits the scene",
                scene.view.width, scene.view.height
            ))
        })?;
        sets.push((kind, rays));
    }
    sets.insert(0, (RayKind::Primary, primary));
    Ok(sets)
}

/// The stride at which brute force traces a set of `rays` over `primitives`: every `stride`-th ray, keeping
/// `rays × primitives / stride` within `budget`.
fn none_stride(rays: usize, primitives: usize, budget: f64) -> usize {
    ((rays as f64 * primitives.max(1) as f64 / budget).ceil() as usize).clamp(1, rays.max(1))
}

/// Runs every structure of `accels` on the sets of `scene` (on the current rayon pool); `log` gets a line per
/// structure. Brute force goes first when present.
pub fn run_kernels(
    label: &str,
    scene: &TraceScene,
    accels: &[String],
    cfg: KernelConfig,
    none_budget: f64,
    threads: usize,
    log: &mut dyn FnMut(&str),
) -> Result<Vec<KernelRow>, BenchError> {
    let sets = ray_sets(scene)?;
    let mut order: Vec<&String> = accels.iter().filter(|a| *a == "none").collect();
    order.extend(accels.iter().filter(|a| *a != "none"));
    let n = scene.primitives();
    // The sets brute force traces, and its results: the reference of the others.
    let strides: Vec<usize> = sets.iter().map(|(_, r)| none_stride(r.len(), n, none_budget)).collect();
    let none_sets: Vec<Vec<RayRecord>> =
        sets.iter().zip(&strides).map(|((_, r), &k)| r.iter().step_by(k).copied().collect()).collect();
    let mut reference: Option<(bool, Vec<Measurement>)> = None;
    let mut rows = Vec::new();
    for name in order {
        let is_none = name == "none";
        let built = kernels::build_timed(&scene.geometry, name, &AccelParams::default(), cfg.builds)?;
        let mut results = Vec::new();
        let mut measured = Vec::new();
        for (i, (kind, rays)) in sets.iter().enumerate() {
            let query = if kind.any_hit() { Query::Any } else { Query::Closest };
            let traced = if is_none { &none_sets[i] } else { rays };
            let m = kernels::time_passes(&built, traced, query, cfg)?;
            let agreement = reference.as_ref().map(|(ref_is_subset, r)| {
                let tol = (query == Query::Closest).then_some(T_TOLERANCE);
                // Brute force traced every stride-th ray: compare the same rays.
                let mine: Vec<f32> =
                    if *ref_is_subset { m.t.iter().step_by(strides[i]).copied().collect() } else { m.t.clone() };
                kernels::agreement(&r[i].t, &mine, tol)
            });
            let (med, min, max) = m.mrays_per_s();
            let (nodes, tests) = m.per_ray();
            results.push(KindResult {
                kind: *kind,
                rays: m.rays as u64,
                mrays_per_s: med,
                mrays_per_s_min: min,
                mrays_per_s_max: max,
                hit_fraction: m.hit_fraction(),
                nodes_per_ray: nodes,
                tests_per_ray: tests,
                agreement,
            });
            measured.push(m);
        }
        log(&format!(
            "{label} / {name}: build {:.1} ms; Mrays/s {}",
            built.build.median * 1e3,
            results.iter().map(|r| format!("{} {:.2}", r.kind.name(), r.mrays_per_s)).collect::<Vec<_>>().join(", ")
        ));
        if reference.is_none() {
            reference = Some((is_none, measured));
        }
        rows.push(KernelRow {
            case: label.to_string(),
            spheres: scene.geometry.spheres.len() as u64,
            triangles: scene.geometry.triangles.len() as u64,
            width: scene.view.width,
            height: scene.view.height,
            threads,
            accel: name.clone(),
            build: built.build,
            memory_bytes: built.stats.bytes,
            subset: is_none && strides.iter().any(|&k| k > 1),
            kinds: results,
        });
    }
    Ok(rows)
}

/// A rate with three significant digits (at least two decimals).
fn rate(x: f64) -> String {
    let digits = if x > 0.0 && x < 1.0 { (2.0 - x.log10().floor()) as usize } else { 2 };
    format!("{x:.digits$}")
}

/// A Mrays/s cell: the median, and the range over the passes when they differ.
fn rate_cell(k: &KindResult, subset: bool) -> String {
    let mark = if subset { "~" } else { "" };
    if k.mrays_per_s_min == k.mrays_per_s_max {
        format!("{mark}{}", rate(k.mrays_per_s))
    } else {
        format!("{mark}{} ({}–{})", rate(k.mrays_per_s), rate(k.mrays_per_s_min), rate(k.mrays_per_s_max))
    }
}

/// "7381 spheres, 2 triangles", leaving out a kind there is none of.
fn primitives(spheres: u64, triangles: u64) -> String {
    let parts: Vec<String> = [(spheres, "sphere", "spheres"), (triangles, "triangle", "triangles")]
        .iter()
        .filter(|(n, _, _)| *n > 0)
        .map(|&(n, one, many)| crate::text::plural(n, one, many))
        .collect();
    if parts.is_empty() { "empty".into() } else { parts.join(", ") }
}

/// One case's rows as a Markdown table with a heading.
pub fn markdown(rows: &[KernelRow]) -> String {
    let Some(first) = rows.first() else { return String::new() };
    let mut s = format!(
        "\n### {} ({}), {}×{}: {} rays per set, {} thread(s)\n\n",
        first.case,
        primitives(first.spheres, first.triangles),
        first.width,
        first.height,
        u64::from(first.width) * u64::from(first.height),
        first.threads
    );
    let reference = if rows.iter().any(|r| r.accel == "none") { "none" } else { first.accel.as_str() };
    s += "| structure | build | primary Mrays/s | shadow (any hit) Mrays/s | diffuse Mrays/s | ";
    s += &format!("nodes / tests per ray (p, s, d) | agrees with {reference} |\n");
    s += "|---|--:|--:|--:|--:|--:|--:|\n";
    for r in rows {
        let cells: Vec<String> = r.kinds.iter().map(|k| rate_cell(k, r.subset)).collect();
        let work: Vec<String> =
            r.kinds.iter().map(|k| format!("{:.0}/{:.1}", k.nodes_per_ray, k.tests_per_ray)).collect();
        let agree = match r.kinds.iter().filter_map(|k| k.agreement).map(|a| a.t_agree()).reduce(f64::min) {
            Some(a) => format!("{:.3}%", 100.0 * a),
            None => "—".into(),
        };
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {agree} |\n",
            r.accel,
            super::timing::human_seconds(r.build.median),
            cells[0],
            cells[1],
            cells[2],
            work.join(", ")
        );
    }
    if rows.iter().any(|r| r.subset) {
        s += "\n`~`: brute force traced an evenly spread subset of each set (the agreement is on those rays).\n";
    }
    s
}

/// The rows as CSV, one line per structure and set.
pub fn to_csv(rows: &[KernelRow]) -> String {
    let mut s = String::from("case,spheres,triangles,width,height,threads,accel,build_s,kind,rays,");
    s += "mrays_per_s,mrays_per_s_min,mrays_per_s_max,hit_fraction,nodes_per_ray,tests_per_ray,hit_agree,t_agree\n";
    for r in rows {
        for k in &r.kinds {
            let (ha, ta) = k
                .agreement
                .map_or((String::new(), String::new()), |a| (a.hit_agree().to_string(), a.t_agree().to_string()));
            s += &format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{ha},{ta}\n",
                super::output::field(&r.case),
                r.spheres,
                r.triangles,
                r.width,
                r.height,
                r.threads,
                r.accel,
                r.build.median,
                k.kind.name(),
                k.rays,
                k.mrays_per_s,
                k.mrays_per_s_min,
                k.mrays_per_s_max,
                k.hit_fraction,
                k.nodes_per_ray,
                k.tests_per_ray
            );
        }
    }
    s
}
