//! Charts of the results, drawn with plotters as SVG and PNG, and the heat map's colour-scale legend.
//!
//! No system font library is involved: plotters lays text out with ab_glyph from Noto Sans Regular embedded in
//! the binary (the `ttf-noto-sans` crate, Apache-2.0), so charts look the same on every machine, including CI
//! without fonts installed. SVGs name the family `sans-serif`, which any viewer has.

use super::BenchError;
use super::cases::Suite;
use super::runner::Row;
use super::timing::human_seconds;
use crate::render::{HeatMap, viridis, write_atomic, write_rgb8};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Font family every chart uses.
const FONT: &str = "sans-serif";

/// Colours per structure (Okabe and Ito 2008, distinguishable by colour-blind readers), by registry position.
const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 0, 0),
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
];

/// The colour of a structure: fixed by its place in the registry, so it is the same in every chart.
fn colour(accel: &str) -> RGBColor {
    let i = crate::accel::NAMES.iter().position(|n| *n == accel).unwrap_or(COLOURS.len() - 1);
    COLOURS[i % COLOURS.len()]
}

/// Registers the embedded font with plotters, once per process.
fn register_font() -> Result<(), BenchError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, ttf_noto_sans::REGULAR).is_ok());
    if ok { Ok(()) } else { Err(BenchError::Output("the embedded chart font is invalid".into())) }
}

fn err<E: std::fmt::Debug>(e: E) -> BenchError {
    BenchError::Output(format!("cannot draw chart: {e:?}"))
}

/// Draws one figure into an SVG string and an RGB buffer, and writes `<stem>.svg` and `<stem>.png` in `dir`
/// atomically; returns the paths written.
fn figure(dir: &Path, stem: &str, size: (u32, u32), plot: &Plot) -> Result<Vec<PathBuf>, BenchError> {
    register_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        plot.draw(&root)?;
        root.present().map_err(err)?;
    }
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        plot.draw(&root)?;
        root.present().map_err(err)?;
    }
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    write_atomic(&svg_path, svg.as_bytes())
        .map_err(|e| BenchError::Output(format!("cannot write '{}': {e}", svg_path.display())))?;
    write_rgb8(&png_path, size.0, size.1, &rgb).map_err(|e| BenchError::Output(e.to_string()))?;
    Ok(vec![svg_path, png_path])
}

/// What a scaling chart plots.
#[derive(Clone, Copy)]
enum Metric {
    Render,
    Build,
}

/// One figure, drawn the same way on either backend.
enum Plot<'a> {
    /// Time against N, one panel per scaling family.
    Scaling(&'a [(&'a str, Vec<&'a Row>)], Metric),
    /// Total time per case and structure.
    Bars(&'a str, &'a [&'a Row]),
}

impl Plot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), BenchError> {
        match self {
            Plot::Scaling(families, metric) => scaling_chart(root, families, *metric),
            Plot::Bars(title, rows) => bar_chart(root, title, rows),
        }
    }
}

/// Writes every chart the rows allow into `dir`: render and build time against N for the scaling suites
/// (log–log, one panel per family), and a bar chart of total time per case for each other suite. Returns the
/// files written.
pub fn write_charts(dir: &Path, rows: &[Row]) -> Result<Vec<PathBuf>, BenchError> {
    let mut written = Vec::new();
    let families: Vec<(&str, Vec<&Row>)> = [Suite::ScalingSphereflake, Suite::ScalingRandom]
        .iter()
        .map(|s| (s.title(), rows.iter().filter(|r| r.suite == s.id()).collect::<Vec<_>>()))
        .filter(|(_, r)| !r.is_empty())
        .collect();
    if !families.is_empty() {
        for (metric, stem) in [(Metric::Render, "scaling-render-time"), (Metric::Build, "scaling-build-time")] {
            let size = (560 * families.len() as u32, 460);
            written.extend(figure(dir, stem, size, &Plot::Scaling(&families, metric))?);
        }
    }
    for suite in [Suite::Models(super::Primitives::Spheres), Suite::Models(super::Primitives::Triangles), Suite::Scene]
    {
        let r: Vec<&Row> = rows.iter().filter(|r| r.suite == suite.id()).collect();
        if !r.is_empty() {
            written.extend(figure(dir, suite.id(), (900, 480), &Plot::Bars(suite.title(), &r))?);
        }
    }
    Ok(written)
}

/// Every file [`write_charts`] may write into its folder (which of them it does depends on the rows).
pub fn file_names() -> Vec<String> {
    let stems = ["scaling-render-time", "scaling-build-time"].into_iter().map(String::from).chain(
        [Suite::Models(super::Primitives::Spheres), Suite::Models(super::Primitives::Triangles), Suite::Scene]
            .iter()
            .map(|s| s.id().to_string()),
    );
    stems.flat_map(|s| [format!("{s}.svg"), format!("{s}.png")]).collect()
}

/// The structures in `rows`, in order of first appearance.
fn accels_of<'a>(rows: &[&'a Row]) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for r in rows {
        if !out.contains(&r.accel.as_str()) {
            out.push(&r.accel);
        }
    }
    out
}

/// Power-of-ten bounds around the positive values (log axes need positive ranges).
fn log_bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| *v > 0.0 && v.is_finite()).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return (1e-3, 1.0);
    }
    // A little room below the smallest value, so its bar or point does not sit on the axis.
    let floor = (lo.log10() - 0.3).floor();
    (10f64.powf(floor), 10f64.powf(hi.log10().ceil()).max(10f64.powf(floor + 1.0)))
}

fn scaling_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    families: &[(&str, Vec<&Row>)],
    metric: Metric,
) -> Result<(), BenchError> {
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((1, families.len()));
    for (panel, (title, rows)) in panels.iter().zip(families) {
        let value = |r: &Row| match metric {
            Metric::Render => r.render.median,
            Metric::Build => r.build.median,
        };
        // Brute force builds nothing: its "build" is a few microseconds of noise, left out of the build chart.
        let shown: Vec<&Row> = rows
            .iter()
            .copied()
            .filter(|r| value(r) > 0.0 && !(matches!(metric, Metric::Build) && r.accel == "none"))
            .collect();
        let (x0, x1) = log_bounds(shown.iter().map(|r| r.primitives as f64));
        let (y0, y1) = log_bounds(shown.iter().map(|r| value(r)));
        let what = match metric {
            Metric::Render => "render time",
            Metric::Build => "build time",
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("{title}: {what}"), (FONT, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("primitives (N)")
            .y_desc(format!("{what} (s)"))
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .x_label_formatter(&|v| crate::bench::table::si(*v))
            .y_label_formatter(&|v| human_seconds(*v))
            .draw()
            .map_err(err)?;
        for accel in accels_of(&shown) {
            let c = colour(accel);
            let pts: Vec<(f64, f64)> =
                shown.iter().filter(|r| r.accel == accel).map(|r| (r.primitives as f64, value(r))).collect();
            let estimated = shown.iter().any(|r| r.accel == accel && r.estimated);
            let label = if estimated { format!("{accel} (~ estimated)") } else { accel.to_string() };
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 12))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

fn bar_chart<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, rows: &[&Row]) -> Result<(), BenchError> {
    root.fill(&WHITE).map_err(err)?;
    let mut cases: Vec<&str> = Vec::new();
    for r in rows {
        if !cases.contains(&r.case.as_str()) {
            cases.push(&r.case);
        }
    }
    let accels = accels_of(rows);
    let group = accels.len() as i32 + 1; // one empty slot between cases
    let (y0, y1) = log_bounds(rows.iter().map(|r| r.total_seconds));
    let mut chart = ChartBuilder::on(root)
        .caption(format!("{title}: total time (build + render)"), (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0..group * cases.len() as i32, (y0..y1).log_scale())
        .map_err(err)?;
    let names = cases.clone();
    let accel_count = accels.len() as i32;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels((group * cases.len() as i32) as usize + 1)
        .x_label_formatter(&|x| {
            // The case's name under the middle of its group of bars.
            let (g, k) = (x / group, x % group);
            if k == accel_count / 2 {
                names.get(g as usize).map(|s| s.to_string()).unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc("total time (s)")
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 13))
        .y_label_formatter(&|v| human_seconds(*v))
        .draw()
        .map_err(err)?;
    for (j, accel) in accels.iter().enumerate() {
        let c = colour(accel);
        let estimated = rows.iter().any(|r| r.accel == *accel && r.estimated);
        let label = if estimated { format!("{accel} (~ estimated)") } else { accel.to_string() };
        let bars: Vec<Rectangle<(i32, f64)>> = rows
            .iter()
            .filter(|r| r.accel == *accel && r.total_seconds > 0.0)
            .filter_map(|r| {
                let g = cases.iter().position(|c| *c == r.case)? as i32;
                let x = g * group + j as i32;
                let mut bar = Rectangle::new([(x, y0), (x + 1, r.total_seconds)], c.filled());
                bar.set_margin(0, 0, 2, 2);
                Some(bar)
            })
            .collect();
        chart
            .draw_series(bars)
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// The heat map with a colour-scale legend to its right (the scale from 0 to `scale_max`, in nodes visited
/// plus primitives tested per camera ray), as 8-bit RGB: `(width, height, bytes)`.
pub fn heatmap_with_legend(map: &HeatMap, scale_max: u64, accel: &str) -> Result<(u32, u32, Vec<u8>), BenchError> {
    register_font()?;
    let (w, h) = crate::render::legend_canvas(map.width, map.height);
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    // The map is copied in directly; plotters then draws the legend over the white panel beside it.
    let pixels = map.to_rgb8(scale_max);
    for y in 0..map.height as usize {
        let src = &pixels[y * map.width as usize * 3..(y + 1) * map.width as usize * 3];
        rgb[y * w as usize * 3..y * w as usize * 3 + src.len()].copy_from_slice(src);
    }
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        let x0 = map.width as i32 + 14;
        let (top, bottom) = (54i32, h as i32 - 16);
        let style = (FONT, 12).into_font().color(&BLACK);
        root.draw(&Text::new(format!("{accel}: cost per"), (x0, 6), style.clone())).map_err(err)?;
        root.draw(&Text::new("camera ray (nodes", (x0, 19), style.clone())).map_err(err)?;
        root.draw(&Text::new("+ primitive tests)", (x0, 32), style.clone())).map_err(err)?;
        let bar_w = 18;
        let span = (bottom - top).max(1);
        for y in top..bottom {
            let t = 1.0 - (y - top) as f32 / span as f32;
            let [r, g, b] = viridis(t);
            root.draw(&Rectangle::new([(x0, y), (x0 + bar_w, y + 1)], RGBColor(r, g, b).filled())).map_err(err)?;
        }
        root.draw(&Rectangle::new([(x0, top), (x0 + bar_w, bottom)], BLACK.stroke_width(1))).map_err(err)?;
        let ticks = 5;
        for i in 0..=ticks {
            let value = scale_max as f64 * i as f64 / ticks as f64;
            let y = bottom - (span as f64 * i as f64 / ticks as f64).round() as i32;
            root.draw(&PathElement::new(vec![(x0 + bar_w, y), (x0 + bar_w + 4, y)], BLACK.stroke_width(1)))
                .map_err(err)?;
            let text = if i == ticks { format!("≥ {value:.0}") } else { format!("{value:.0}") };
            root.draw(&Text::new(text, (x0 + bar_w + 7, y - 6), style.clone())).map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok((w, h, rgb))
}
