//! The command line against hostile or careless use: outputs checked before any work (exit 2, nothing
//! written, no input overwritten), limits that hold for the heat map, one-line messages with capped input,
//! repeated definitions refused, and stale temporary files of killed runs swept.

use std::path::Path;
use std::process::{Command, Output};

fn raylab(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raylab"))
        .args(args)
        .current_dir(dir)
        .env_remove("RAYLAB_MODELS")
        .env("RAYLAB_CACHE", dir.join("no-cache"))
        .output()
        .expect("run raylab")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    v.sort();
    v
}

/// A small scene file naming a mesh, in `dir`.
fn scene_with_mesh(dir: &Path) {
    std::fs::write(dir.join("m.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    std::fs::write(
        dir.join("s.xml"),
        r#"<scene version="3.0.0"><shape type="obj"><string name="filename" value="m.obj"/></shape>
           <emitter type="point"><point name="position" x="0" y="0" z="3"/></emitter></scene>"#,
    )
    .unwrap();
}

#[test]
fn outputs_are_checked_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    scene_with_mesh(p);
    std::fs::write(p.join("a-file"), "x").unwrap();
    let small = ["--width", "8", "--height", "6", "--spp", "1"];
    let cases: &[(&[&str], &str)] = &[
        // The scene file, the image, and a mesh the scene reads: never overwritten by the statistics.
        (&["render", "s.xml", "-o", "o.png", "--stats-json", "s.xml"], "input"),
        (&["render", "s.xml", "-o", "o.png", "--stats-json", "o.png"], "also the output of -o"),
        (&["render", "s.xml", "-o", "o.png", "--stats-json", "./o.png"], "also the output of -o"),
        (&["render", "s.xml", "-o", "o.png", "--stats-json", "m.obj"], "input"),
        (&["render", "s.xml", "-o", "m.obj.png", "--stats-json", "sub/../m.obj"], "folder"),
        // Folders that cannot take the file: a file, missing, /proc.
        (&["render", "-o", "a-file/o.png"], "not a folder"),
        (&["render", "-o", "missing/o.png"], "does not exist"),
        (&["render", "-o", "/proc/o.png"], "kernel file system"),
        (&["render", "--stats-json", "/proc/self/s.json"], "kernel file system"),
        (&["render", "--stats-json", "/sys/s.json"], "kernel file system"),
        (&["render", "-o", "o.png", "--stats-json", "missing/s.json"], "does not exist"),
        (&["render", "-o", "/dev/null.png", "--stats-json", "/dev/null"], "regular file"),
        (&["bench", "--no-models", "--scaling", "--quick", "--csv", "a-file/x.csv"], "not a folder"),
        (&["bench", "--no-models", "--scaling", "--quick", "--csv", "r.csv", "--json", "r.csv"], "also the output"),
        (&["bench", "--no-models", "--scaling", "--quick", "--charts", "a-file"], "not a folder"),
        (&["bench", "--no-models", "--scaling", "--quick", "--charts", "/proc/charts"], "kernel file system"),
    ];
    for (args, needle) in cases {
        let mut full: Vec<&str> = args.to_vec();
        if args[0] == "render" {
            full.extend(small);
        }
        let before = std::fs::read(p.join("s.xml")).unwrap();
        let out = raylab(&full, p);
        let e = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{full:?}: {e}");
        assert!(e.contains(needle), "{full:?}: {e:?} lacks {needle:?}");
        assert_eq!(e.lines().count(), 1, "{full:?}: {e}");
        assert_eq!(std::fs::read(p.join("s.xml")).unwrap(), before);
        assert_eq!(files_in(p), ["a-file", "m.obj", "s.xml"], "{full:?} left files");
    }
    // A bench output naming a model file it reads is refused too.
    let models = tempfile::tempdir().unwrap();
    std::fs::write(models.path().join("bunny.obj"), "v 0 0 0\n").unwrap();
    let csv = models.path().join("bunny.obj");
    let out =
        raylab(&["bench", "--quick", "--models", models.path().to_str().unwrap(), "--csv", csv.to_str().unwrap()], p);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("input"), "{}", stderr(&out));
    assert_eq!(std::fs::read(&csv).unwrap(), b"v 0 0 0\n");
}

#[test]
fn the_heat_map_respects_the_memory_limit() {
    let d = tempfile::tempdir().unwrap();
    // 20,000 × 1 pixels: about 1.1 MB as an image, but the heat map's legend makes it 20,150 × 180.
    let args = ["render", "--heatmap", "--width", "20000", "--height", "1", "--memory-limit", "2MiB", "-o", "h.png"];
    let out = raylab(&args, d.path());
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(e.contains("heat map with its legend") && e.contains("memory limit"), "{e}");
    assert!(files_in(d.path()).is_empty());
    // The image of the same size fits.
    let out =
        raylab(&["render", "--width", "20000", "--height", "1", "--memory-limit", "2MiB", "--spp", "1"], d.path());
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn messages_are_one_line_with_capped_input() {
    let d = tempfile::tempdir().unwrap();
    let huge = "9".repeat(100_000);
    let big_define = format!("level={huge}");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["render", "--frobnicate"], "unexpected argument"),
        (vec!["render", "--wdth", "3"], "similar argument exists: '--width'"),
        (vec!["render", "--width", &huge], "invalid value"),
        (vec!["render", "--heatmap-max", "3"], "--heatmap"),
        (vec!["info"], "<FILE>"),
        (vec!["models", "fetch", "teapot"], "possible values"),
        (vec!["nosuch"], "unrecognized subcommand"),
        (vec!["render", "-D", &big_define], "bad value"),
        (vec!["render", "-D", "level=-1"], "must be between 0 and"),
        (vec!["render", "-D", "level=2.5"], "whole number"),
        (vec!["render", "-D", "level=x"], "not a number"),
        (vec!["render", "-D", "level=2", "-D", "level=3"], "given twice"),
        (vec!["render", "--models", "Cargo.toml", "x.xml"], "not a folder"),
        (vec!["models", "fetch", "--idle-timeout", "0"], "more than 0"),
    ];
    std::fs::write(d.path().join("Cargo.toml"), "").unwrap();
    for (args, needle) in cases {
        let out = raylab(&args, d.path());
        let e = stderr(&out);
        let shown: Vec<&str> = args.iter().map(|a| &a[..a.len().min(40)]).collect();
        assert_eq!(out.status.code(), Some(2), "{shown:?}: {e}");
        assert!(e.contains(needle), "{shown:?}: {e:?} lacks {needle:?}");
        assert_eq!(e.lines().count(), 1, "{shown:?}: {e}");
        assert!(e.len() < 400, "{shown:?}: {} bytes: {}", e.len(), &e[..300]);
    }
    // A 10 MB token in a scene file, a PLY whose header is not PLY, a count: short, clear, no debug dumps.
    std::fs::write(
        d.path().join("big.xml"),
        format!(r#"<scene version="3.0.0"><rgb name="raylab_background" value="{}"/></scene>"#, "x".repeat(10 << 20)),
    )
    .unwrap();
    let out = raylab(&["render", "big.xml"], d.path());
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{}", &e[..e.len().min(300)]);
    assert!(e.len() < 400 && e.contains("bytes)"), "{}", &e[..e.len().min(300)]);
    std::fs::write(d.path().join("bad.ply"), "ply\nformat ascii 1.0\nelement vertex 3 3\nend_header\n").unwrap();
    let out = raylab(&["info", "bad.ply"], d.path());
    let e = stderr(&out);
    assert!(
        !out.status.success() && !e.contains("ParseError") && !e.contains("LineCol") && e.lines().count() == 1,
        "{e}"
    );
    std::fs::write(d.path().join("one.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    let e = stderr(&raylab(&["info", "one.obj"], d.path()));
    assert!(e.contains("(1 vertex defined so far)"), "{e}");
}

#[test]
fn ascii_ply_lines_with_extra_values_are_refused() {
    let header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
                  element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    for (data, line, what) in [
        ("0 0 0 9\n1 0 0\n0 1 0\n3 0 1 2\n", 10, "1 extra value after the 3 properties"),
        ("0 0 0\n1 0 0\n0 1 0\n3 0 1 2 7 7\n", 13, "2 extra values after the 1 property"),
        ("0 0\n1 0 0\n0 1 0\n3 0 1 2\n", 10, "the line ends before a value"),
        ("0 0 0\n1 0 0\n0 1 0\n3 0 1\n", 13, "the line ends before the list's values"),
        ("0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n", 13, "out of range for type uchar"),
    ] {
        let bytes = format!("{header}{data}");
        let e = raylab::scene::mesh_io::parse_ply(bytes.as_bytes(), Path::new("t.ply")).unwrap_err().to_string();
        assert!(e.starts_with(&format!("t.ply:{line}: ")) && e.contains(what), "{data:?}: {e}");
    }
}

#[test]
fn stale_temporary_files_of_killed_runs_are_swept() {
    let d = tempfile::tempdir().unwrap();
    // A process that has ended, as SIGKILL would leave its temporary file.
    let mut child = Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let stale = format!(".raylab-{dead}-Ab12Cd.part");
    let foreign = "notes.part".to_string();
    let live = format!(".raylab-{}-Ab12Cd.part", std::process::id());
    for f in [&stale, &foreign, &live] {
        std::fs::write(d.path().join(f), "partial").unwrap();
    }
    let out = raylab(&["render", "--width", "8", "--height", "6", "--spp", "1", "-o", "o.png"], d.path());
    assert!(out.status.success(), "{}", stderr(&out));
    // Ours of a dead process: gone; anything else, and the file of a live process: kept.
    let mut expect = vec![foreign, live, "o.png".to_string()];
    expect.sort();
    assert_eq!(files_in(d.path()), expect);
}

#[test]
fn a_closed_stdout_ends_the_run_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let d = tempfile::tempdir().unwrap();
    for args in [&["accels"][..], &["scenes"], &["render", "--width", "8", "--height", "6", "--spp", "1"]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_raylab"))
            .args(args)
            .current_dir(d.path())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let e = stderr(&out);
        assert!(!e.contains("panicked"), "{args:?}: {e}");
        assert!(out.status.success() || out.status.signal() == Some(libc::SIGPIPE), "{args:?}: {:?}", out.status);
    }
}
