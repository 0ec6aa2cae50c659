//! `raylab bench --quick` (the smoke run of the benchmark, with every output) and `raylab render --heatmap`,
//! through the binary: the files exist and are well-formed, every structure's image equals brute force's, and
//! bad options exit 2 leaving nothing behind.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn raylab(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raylab")).args(args).current_dir(dir).output().expect("run raylab")
}

fn check_svg(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.contains("<svg") && text.trim_end().ends_with("</svg>"), "{} is not an SVG", path.display());
    assert!(text.contains("<text"), "{} has no text", path.display());
}

fn check_png(path: &Path) -> (u32, u32) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    assert!(img.width() > 100 && img.height() > 100, "{}: {}x{}", path.display(), img.width(), img.height());
    // Not a blank canvas: a chart has ink on it.
    assert!(img.pixels().any(|p| p.0 != [255, 255, 255]), "{} is blank", path.display());
    (img.width(), img.height())
}

#[test]
fn quick_bench_writes_every_output_and_checks_every_image() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "bench",
        "--quick",
        "--no-models",
        "--scaling",
        "--scene",
        "sphereflake",
        "-D",
        "level=2",
        "--csv",
        "r.csv",
        "--json",
        "r.json",
        "--charts",
        "charts",
    ];
    let out = raylab(&args, dir.path());
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "status {:?}\n{stdout}\n{stderr}", out.status);
    let names: Vec<String> = {
        let out = raylab(&["accels"], dir.path());
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter(|l| !l.starts_with(' '))
            .filter_map(|l| l.split(':').next().map(str::to_string))
            .collect()
    };
    assert!(names.contains(&"none".to_string()) && names.len() >= 3, "{names:?}");

    // Markdown on stdout: the machine, a table per suite, a row per structure.
    assert!(stdout.contains("Machine:") && stdout.contains("logical CPUs"), "{stdout}");
    for title in ["Scaling: sphereflake levels", "Scaling: random spheres", "Built-in scene"] {
        assert!(stdout.contains(title), "no table {title}: {stdout}");
    }
    assert!(stdout.contains("| scene | spheres |"), "{stdout}");

    // CSV: the header and one line per case and structure, all of the same width.
    let csv = std::fs::read_to_string(dir.path().join("r.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..3], ["suite", "case", "scene"]);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let cases = 3 + 4 + 1; // sphereflake levels 1-3, random N = 100..3162, the scene
    assert_eq!(rows.len(), cases * names.len(), "{csv}");
    assert!(rows.iter().all(|r| r.len() == header.len()), "ragged CSV: {csv}");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for r in &rows {
        assert!(r[col("render_s_median")].parse::<f64>().unwrap() > 0.0, "{r:?}");
        assert!(r[col("rays")].parse::<u64>().unwrap() > 0, "{r:?}");
    }

    // JSON: machine, configuration and the same rows; every structure's image equals brute force's.
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("r.json")).unwrap()).unwrap();
    assert!(json["machine"]["cpu"].is_string() && json["machine"]["logical_cpus"].as_u64().unwrap() >= 1);
    assert_eq!(json["config"]["runs"], 1);
    let jrows = json["rows"].as_array().unwrap();
    assert_eq!(jrows.len(), rows.len());
    for r in jrows {
        for key in ["build", "render"] {
            let t = &r[key];
            assert!(t["min"].as_f64().unwrap() <= t["median"].as_f64().unwrap(), "{r}");
            assert!(t["median"].as_f64().unwrap() <= t["max"].as_f64().unwrap(), "{r}");
        }
        if r["accel"] == "none" {
            assert!(r["check"].is_null());
        } else {
            let c = &r["check"];
            assert!(c["compared"].as_u64().unwrap() > 0, "{r}");
            assert_eq!(c["differing"], 0, "{} / {}: image differs from brute force", r["case"], r["accel"]);
            assert!(r["speedup_total"].as_f64().unwrap() > 0.0);
        }
    }
    // Brute force is measured on a subset, and marked so, for the larger random scenes.
    assert!(jrows.iter().any(|r| r["accel"] == "none" && r["estimated"] == true), "no estimated row");

    // Charts: SVG and PNG of each.
    for stem in ["scaling-render-time", "scaling-build-time", "scene"] {
        check_svg(&dir.path().join("charts").join(format!("{stem}.svg")));
        check_png(&dir.path().join("charts").join(format!("{stem}.png")));
    }
    // Atomic writes leave no temporary files.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path().join("charts"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".part"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn quick_bench_on_the_report_models_as_spheres_and_triangles() {
    let Some(data) = common::data_dir() else { return };
    let dir = tempfile::tempdir().unwrap();
    let models = data.join("models");
    let args = ["bench", "--quick", "--primitives", "both", "--models", models.to_str().unwrap(), "--json", "r.json"];
    let out = raylab(&args, dir.path());
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "status {:?}\n{stdout}\n{stderr}", out.status);
    assert!(!stdout.contains("Skipped"), "{stdout}");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("r.json")).unwrap()).unwrap();
    let rows = json["rows"].as_array().unwrap();
    // The report's counts: one sphere per vertex, or the meshes' triangles (plus the floor's two triangles).
    for (suite, model, spheres, triangles) in [
        ("models-spheres", "bunny", 35_947, 2),
        ("models-spheres", "armadillo", 49_990, 2),
        ("models-spheres", "igea", 134_345, 2),
        ("models-triangles", "bunny", 0, 69_451 + 2),
        ("models-triangles", "armadillo", 0, 99_976 + 2),
        ("models-triangles", "igea", 0, 268_686 + 2),
    ] {
        let mine: Vec<_> = rows.iter().filter(|r| r["suite"] == suite && r["case"] == model).collect();
        assert!(!mine.is_empty(), "no rows for {suite} {model}");
        for r in mine {
            assert_eq!((r["spheres"].as_u64(), r["triangles"].as_u64()), (Some(spheres), Some(triangles)), "{r}");
            if r["accel"] == "none" {
                assert_eq!(r["estimated"], true, "brute force on {model} should be measured on a subset");
            } else {
                assert_eq!(r["check"]["differing"], 0, "{suite} {model} {}: differs from brute force", r["accel"]);
            }
        }
    }
}

#[test]
fn bad_bench_options_exit_2_and_write_nothing() {
    let cases: &[(&[&str], &str)] = &[
        (&["bench", "--runs", "0"], "--runs"),
        (&["bench", "--accel", "octree"], "unknown acceleration structure"),
        (&["bench", "--csv", "missing/r.csv"], "does not exist"),
        (&["bench", "--json", "missing/r.json"], "does not exist"),
        (&["bench", "--charts", "missing/charts"], "does not exist"),
        (&["bench", "--no-models"], "nothing to benchmark"),
        (&["bench", "--scene", "nope"], "unknown scene"),
        (&["bench", "--scene", "sphereflake", "-D", "level=99"], "level"),
        (&["bench", "-D", "level=2"], "--scene"),
        (&["bench", "--full", "--none-stride", "4"], "cannot be used"),
        (&["bench", "--none-stride", "0"], "--none-stride"),
        (&["bench", "--width", "0"], "width"),
        (&["bench", "--primitives", "cubes"], "invalid value"),
        (&["bench", "--models", "missing-folder"], "does not exist"),
    ];
    for (args, needle) in cases {
        let dir = tempfile::tempdir().unwrap();
        let out = raylab(args, dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: status {:?}, stderr {stderr}", out.status);
        assert!(stderr.to_lowercase().contains(&needle.to_lowercase()), "{args:?}: stderr {stderr:?} lacks {needle:?}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "{args:?} left files");
    }
}

#[test]
fn heatmap_has_the_image_and_a_legend_for_every_structure() {
    let dir = tempfile::tempdir().unwrap();
    let out = raylab(&["accels"], dir.path());
    let names: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.starts_with(' '))
        .filter_map(|l| l.split(':').next().map(str::to_string))
        .collect();
    for name in &names {
        let file = format!("heat-{name}.png");
        let args =
            ["render", "--heatmap", "-D", "level=2", "--width", "80", "--height", "60", "--accel", name, "-o", &file];
        let out = raylab(&args, dir.path());
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(stdout.contains("heat map") && stdout.contains("mean"), "{stdout}");
        let (w, h) = check_png(&dir.path().join(&file));
        // The map (80 wide) plus the legend panel; at least the legend's height.
        assert!(w > 80 && h >= 60, "{w}x{h}");
    }
    // A fixed scale is accepted; a scale without --heatmap is a usage error.
    let out = raylab(&["render", "--heatmap", "--heatmap-max", "50", "--width", "40", "--height", "30"], dir.path());
    assert!(out.status.success());
    let out = raylab(&["render", "--heatmap-max", "50"], dir.path());
    assert_eq!(out.status.code(), Some(2));
}
