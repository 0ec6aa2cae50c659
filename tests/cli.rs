//! The command line: bad options exit with status 2, print one clear line and leave no output file; good
//! ones write the image and the statistics.

use std::path::Path;
use std::process::{Command, Output};

fn raylab(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raylab")).args(args).current_dir(dir).output().expect("run raylab")
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    v.sort();
    v
}

#[test]
fn bad_options_exit_2_with_a_message_and_no_output() {
    let cases: &[(&[&str], &str)] = &[
        (&["render", "--width", "0"], "width"),
        (&["render", "--height", "0"], "height"),
        (&["render", "--width", "abc"], "invalid value"),
        (&["render", "--spp", "-2"], "spp"),
        (&["render", "--spp", "0"], "samples"),
        (&["render", "--width", "2000000", "--height", "10"], "width"),
        (&["render", "--width", "100000", "--height", "100000"], "memory limit"),
        (&["render", "--width", "2000", "--height", "2000", "--memory-limit", "1MiB"], "memory limit"),
        (&["render", "--scene", "nope"], "unknown scene"),
        (&["render", "--accel", "octree"], "unknown acceleration structure"),
        (&["render", "--accel-param", "bins"], "KEY=VALUE"),
        (&["render", "--accel-param", "nonsense=3"], "unknown parameter"),
        (&["render", "--accel-param", "bins=x"], "bad value"),
        (&["render", "-D", "level=99"], "level"),
        (&["render", "-D", "colour=3"], "no parameter"),
        (&["render", "-o", "missing-folder/out.png"], "does not exist"),
        (&["render", "-o", "out.jpg"], "unknown output format"),
        (&["render", "--stats-json", "missing-folder/s.json"], "does not exist"),
        (&["render", "--max-depth", "0"], "depth"),
        (&["render", "--background", "1,2"], "colour"),
        (&["render", "--memory-limit", "lots"], "memory limit"),
        (&["render", "--frobnicate"], "unexpected argument"),
    ];
    for (args, needle) in cases {
        let dir = tempfile::tempdir().unwrap();
        let out = raylab(args, dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: status {:?}, stderr {stderr}", out.status);
        assert!(stderr.to_lowercase().contains(&needle.to_lowercase()), "{args:?}: stderr {stderr:?} lacks {needle:?}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(files_in(dir.path()).is_empty(), "{args:?} left files: {:?}", files_in(dir.path()));
    }
}

#[test]
fn render_writes_png_ppm_and_stats() {
    let dir = tempfile::tempdir().unwrap();
    let out = raylab(
        &[
            "render",
            "--scene",
            "cornell",
            "--width",
            "40",
            "--height",
            "30",
            "--spp",
            "1",
            "-o",
            "a.ppm",
            "--stats-json",
            "s.json",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("a.ppm") && stdout.contains("render"), "{stdout}");
    let ppm = std::fs::read(dir.path().join("a.ppm")).unwrap();
    assert!(ppm.starts_with(b"P6"));
    assert_eq!(ppm.len(), "P6\n40 30\n255\n".len() + 40 * 30 * 3);
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
    for key in ["primitives", "spheres", "triangles", "accel", "width", "height", "spp", "intersection_tests"] {
        assert!(stats.get(key).is_some(), "missing {key}: {stats}");
    }
    for key in ["scene", "build", "render", "write"] {
        assert!(stats["phases"][key].as_f64().is_some(), "missing phase {key}");
    }
    for key in ["camera", "shadow", "reflection", "refraction", "total"] {
        assert!(stats["rays"][key].as_u64().is_some(), "missing ray kind {key}");
    }
    for key in
        ["build_seconds", "nodes", "leaves", "max_depth", "bytes", "sah_cost", "nodes_visited", "intersection_tests"]
    {
        assert!(stats["accel_stats"].get(key).is_some(), "missing accel_stats.{key}");
    }
    assert_eq!(stats["rays"]["camera"], 40 * 30);
    assert_eq!(stats["width"], 40);
    assert_eq!(stats["accel"], "bvh");
    // Quiet: nothing on stdout; a PNG by extension; no temporary files left behind.
    let out = raylab(&["render", "-q", "--width", "32", "--height", "24", "--spp", "1", "-o", "b.png"], dir.path());
    assert!(out.status.success() && out.stdout.is_empty());
    assert!(std::fs::read(dir.path().join("b.png")).unwrap().starts_with(b"\x89PNG"));
    assert_eq!(files_in(dir.path()), ["a.ppm", "b.png", "s.json"]);
}

#[test]
fn listing_commands_and_help() {
    let dir = tempfile::tempdir().unwrap();
    let out = raylab(&["scenes"], dir.path());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && s.contains("sphereflake") && s.contains("cornell") && s.contains("level"), "{s}");
    let out = raylab(&["accels"], dir.path());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && s.contains("none") && s.contains("bvh"), "{s}");
    let out = raylab(&["render", "--help"], dir.path());
    let s = String::from_utf8_lossy(&out.stdout);
    for opt in [
        "--scene",
        "--width",
        "--height",
        "--spp",
        "--max-depth",
        "--accel",
        "--threads",
        "--seed",
        "--output",
        "--quiet",
        "--stats-json",
        "-D",
    ] {
        assert!(s.contains(opt), "--help lacks {opt}");
    }
}
