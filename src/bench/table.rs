//! The results as Markdown tables, one per suite, in the shape of the report's Table 2 (model, spheres,
//! sphere intersection tests, time) widened to every structure.

use super::cases::Suite;
use super::machine::Machine;
use super::runner::Row;
use super::timing::human_seconds;

/// A count with an SI suffix: `812`, `43.1 k`, `2.41 M`, `1.20 G`.
pub fn si(x: f64) -> String {
    let a = x.abs();
    if a < 1e3 {
        format!("{x:.0}")
    } else if a < 1e6 {
        format!("{:.1} k", x / 1e3)
    } else if a < 1e9 {
        format!("{:.2} M", x / 1e6)
    } else if a < 1e12 {
        format!("{:.2} G", x / 1e9)
    } else {
        format!("{:.2} T", x / 1e12)
    }
}

/// Bytes for people: `512 B`, `12.3 KiB`, `4.5 MiB`.
pub fn human_bytes(b: u64) -> String {
    let x = b as f64;
    if x < 1024.0 {
        format!("{b} B")
    } else if x < 1024.0 * 1024.0 {
        format!("{:.1} KiB", x / 1024.0)
    } else if x < 1024.0 * 1024.0 * 1024.0 {
        format!("{:.1} MiB", x / (1024.0 * 1024.0))
    } else {
        format!("{:.2} GiB", x / (1024.0 * 1024.0 * 1024.0))
    }
}

/// A timing cell: the median, then the spread (min–max) when there were several runs.
fn timing_cell(t: &super::timing::Timing, estimated: bool) -> String {
    let mark = if estimated { "~" } else { "" };
    if t.runs.len() > 1 {
        format!("{mark}{} ({}–{})", human_seconds(t.median), human_seconds(t.min), human_seconds(t.max))
    } else {
        format!("{mark}{}", human_seconds(t.median))
    }
}

/// The header lines printed before the tables: the machine and the settings.
pub fn preamble(machine: &Machine, runs: usize, warmup: usize) -> String {
    format!(
        "Machine: {}\n\nEach time is the median of {runs} run(s) after {warmup} warm-up run(s), with the fastest and \
         slowest in parentheses. `~` marks brute-force figures extrapolated from an evenly spread subset of the \
         pixels (see the note under each table).\n",
        machine.summary()
    )
}

/// One suite's rows as a Markdown table, with a heading and a note on estimates and image checks.
pub fn markdown(suite: Suite, rows: &[Row]) -> String {
    let mut s = String::new();
    let Some(first) = rows.first() else {
        return s;
    };
    s += &format!(
        "\n## {} ({}×{}, {} spp, {} threads)\n\n",
        suite.title(),
        first.width,
        first.height,
        first.spp,
        first.threads
    );
    s += "| scene | spheres | triangles | structure | build | render | total | tests | nodes | rays | Mrays/s \
          | memory | speed-up | image |\n";
    s += "|---|--:|--:|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|---|\n";
    for r in rows {
        let est = if r.estimated { "~" } else { "" };
        let speedup = match r.speedup_total {
            Some(x) if r.accel != "none" => format!("{x:.0}×"),
            Some(_) => "1×".to_string(),
            None => "-".to_string(),
        };
        let image = match r.check {
            Some(c) if c.passed() => "= none".to_string(),
            Some(c) => format!("**{} px differ**", c.differing),
            None => "-".to_string(),
        };
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {est}{} | {est}{} | {est}{} | {est}{} | {:.2} | {} | {} | {} |\n",
            r.case,
            r.spheres,
            r.triangles,
            r.accel,
            timing_cell(&r.build, false),
            timing_cell(&r.render, r.estimated),
            human_seconds(r.total_seconds),
            si(r.intersection_tests as f64),
            si(r.nodes_visited as f64),
            si(r.rays as f64),
            r.rays_per_second / 1e6,
            human_bytes(r.memory_bytes),
            speedup,
            image,
        );
    }
    let estimated: Vec<String> = rows
        .iter()
        .filter(|r| r.estimated)
        .map(|r| format!("{} ({:.2} % of the pixels)", r.case, r.pixel_fraction * 100.0))
        .collect();
    if !estimated.is_empty() {
        s += &format!(
            "\n`~` estimated: brute force rendered an evenly spread subset of the pixels, its time and counts scaled \
             to the whole image: {}.\n",
            estimated.join(", ")
        );
    }
    s += "\nSpeed-up: brute force's total time (build + render) over the structure's. Image: every pixel brute force \
          rendered, compared in 8-bit sRGB.\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units() {
        assert_eq!(si(812.0), "812");
        assert_eq!(si(43_100.0), "43.1 k");
        assert_eq!(si(2.41e9), "2.41 G");
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(3 << 20), "3.0 MiB");
    }
}
