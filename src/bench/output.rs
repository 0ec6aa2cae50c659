//! The results as CSV (one line per structure and case, for spreadsheets and plotting scripts) and as JSON
//! (everything, with the machine and the configuration), both written atomically.

use super::runner::Row;
use super::{BenchError, Report};
use crate::render::write_atomic;
use std::path::Path;

/// The CSV columns, in order.
pub const CSV_COLUMNS: &[&str] = &[
    "suite",
    "case",
    "scene",
    "spheres",
    "triangles",
    "primitives",
    "accel",
    "width",
    "height",
    "spp",
    "threads",
    "build_s_median",
    "build_s_min",
    "build_s_max",
    "render_s_median",
    "render_s_min",
    "render_s_max",
    "total_s",
    "rays",
    "camera_rays",
    "shadow_rays",
    "secondary_rays",
    "intersection_tests",
    "nodes_visited",
    "rays_per_second",
    "memory_bytes",
    "nodes",
    "max_depth",
    "sah_cost",
    "estimated",
    "pixel_fraction",
    "speedup_total",
    "speedup_render",
    "pixels_compared",
    "pixels_differing",
];

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180).
pub(crate) fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

fn opt<T: ToString>(x: Option<T>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// The rows as CSV with a header line.
pub fn to_csv(rows: &[Row]) -> String {
    let mut out = CSV_COLUMNS.join(",") + "\n";
    for r in rows {
        let cells: Vec<String> = vec![
            field(r.suite),
            field(&r.case),
            field(&r.scene),
            r.spheres.to_string(),
            r.triangles.to_string(),
            r.primitives.to_string(),
            field(&r.accel),
            r.width.to_string(),
            r.height.to_string(),
            r.spp.to_string(),
            r.threads.to_string(),
            r.build.median.to_string(),
            r.build.min.to_string(),
            r.build.max.to_string(),
            r.render.median.to_string(),
            r.render.min.to_string(),
            r.render.max.to_string(),
            r.total_seconds.to_string(),
            r.rays.to_string(),
            r.camera_rays.to_string(),
            r.shadow_rays.to_string(),
            r.secondary_rays.to_string(),
            r.intersection_tests.to_string(),
            r.nodes_visited.to_string(),
            r.rays_per_second.to_string(),
            r.memory_bytes.to_string(),
            r.nodes.to_string(),
            r.max_depth.to_string(),
            opt(r.sah_cost),
            r.estimated.to_string(),
            r.pixel_fraction.to_string(),
            opt(r.speedup_total),
            opt(r.speedup_render),
            opt(r.check.map(|c| c.compared)),
            opt(r.check.map(|c| c.differing)),
        ];
        debug_assert_eq!(cells.len(), CSV_COLUMNS.len());
        out += &cells.join(",");
        out.push('\n');
    }
    out
}

/// The whole report as pretty-printed JSON.
pub fn to_json(report: &Report) -> Result<String, BenchError> {
    serde_json::to_string_pretty(report).map_err(|e| BenchError::Output(format!("cannot encode JSON: {e}")))
}

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), BenchError> {
    write_atomic(path, text.as_bytes())
        .map_err(|e| BenchError::Output(format!("cannot write '{}': {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_quoting() {
        assert_eq!(field("plain"), "plain");
        assert_eq!(field("a,b"), "\"a,b\"");
        assert_eq!(field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(to_csv(&[]).lines().count(), 1);
    }
}
