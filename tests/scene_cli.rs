//! Scene files, meshes and models on the command line: exit status 0 on success, 1 for bad input files (with
//! file:line:column), 2 for bad options; `raylab info`.

mod common;

use std::path::{Path, PathBuf};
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

fn repo(rel: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel).to_string_lossy().into_owned()
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn renders_a_scene_file_with_overrides() {
    let d = tempfile::tempdir().unwrap();
    let cornell = repo("scenes/cornell.xml");
    let args = ["render", &cornell, "--width", "40", "--height", "30", "--spp", "1", "-D", "spp=2", "-o", "c.png"];
    let o = raylab(&args, d.path());
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("wrote c.png (40x30)") && out.contains("1 spp"), "{out}");
    let img = image::open(d.path().join("c.png")).unwrap();
    assert_eq!((img.width(), img.height()), (40, 30));
}

#[test]
fn bad_scene_files_exit_1_with_the_place() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("bad.xml"), "<scene version=\"3.0.0\">\n  <shape type=\"sphere\">\n</scene>\n")
        .unwrap();
    std::fs::write(
        d.path().join("prop.xml"),
        "<scene version=\"3.0.0\">\n  <shape type=\"sphere\">\n    <float name=\"radus\" value=\"1\"/>\n  </shape>\n</scene>\n",
    )
    .unwrap();
    std::fs::write(
        d.path().join("mesh.xml"),
        "<scene version=\"3.0.0\"><shape type=\"ply\"><string name=\"filename\" value=\"m.ply\"/></shape></scene>",
    )
    .unwrap();
    std::fs::write(
        d.path().join("m.ply"),
        "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nend_header\n",
    )
    .unwrap();
    for (file, want) in [
        ("bad.xml", "bad.xml:3:1: malformed XML"),
        ("prop.xml", "prop.xml:3:5: unsupported or unused property 'radus'"),
        ("mesh.xml", "m.ply:"),
    ] {
        let o = raylab(&["render", file, "-o", "x.png"], d.path());
        let (_, err) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{file}: {err}");
        assert!(err.contains(want) && err.lines().count() == 1, "{file}: {err}");
        assert!(!d.path().join("x.png").exists());
    }
    // --lenient: a warning, and the image.
    let o = raylab(&["render", "prop.xml", "--lenient", "--width", "8", "--height", "8", "-o", "x.png"], d.path());
    let (_, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("warning: ") && err.contains("prop.xml:3:5"), "{err}");
}

#[test]
fn bad_options_with_scene_files_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let cornell = repo("scenes/cornell.xml");
    for (args, want) in [
        (vec!["render", &cornell, "-D", "nonsense=1"], "no parameter 'nonsense'"),
        (vec!["render", &cornell, "-D", "oops"], "NAME=VALUE"),
        (vec!["render", &cornell, "--models", "no-such-dir"], "does not exist"),
        (vec!["render", &cornell, "--scene", "cornell"], "not both"),
        (vec!["render", "model.obj"], "not a scene file"),
        (vec!["info", &cornell, "-D", "x=1"], "no parameter 'x'"),
    ] {
        let o = raylab(&args, d.path());
        let (_, err) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

#[test]
fn missing_input_files_exit_1_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    for (args, want) in [
        (vec!["render", "missing.xml"], "scene file 'missing.xml' does not exist"),
        (vec!["info", "missing.ply"], "'missing.ply' does not exist"),
    ] {
        let o = raylab(&args, d.path());
        let (_, err) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(std::fs::read_dir(d.path()).unwrap().next().is_none(), "{args:?} left a file");
    }
}

#[test]
fn info_on_meshes_and_scenes() {
    let d = tempfile::tempdir().unwrap();
    let o = raylab(&["info", &repo("scenes/cornell.xml")], d.path());
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("spheres:   3 (1 emissive") && out.contains("10 triangles") && out.contains("materials: 6"),
        "{out}"
    );
    let Some(data) = common::data_dir() else { return };
    let igea = data.join("models/igea.ply");
    let o = raylab(&["info", igea.to_str().unwrap()], d.path());
    let (out, _) = text(&o);
    assert!(out.contains("vertices:  134345") && out.contains("triangles: 268686"), "{out}");
    assert!(out.contains("automatic sphere radius"), "{out}");
    let models = data.join("models");
    let o = raylab(&["info", &repo("scenes/bunny.xml"), "--models", models.to_str().unwrap()], d.path());
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("spheres:   35947"), "{out}");
    // Without a models folder the model is not found: a clear hint.
    let o = raylab(&["info", &repo("scenes/bunny.xml")], d.path());
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("bunny.xml:") && err.contains("raylab models fetch"), "{err}");
}
