//! Hostile scene files: reference cycles through any kind of element, expansion bombs (`<default>`s doubling
//! one another, includes fanning out, deep nesting) and inputs that used to load in quadratic time. Each is a
//! clear error naming the limit (or loads), never a crash, a hang or gigabytes.

use raylab::scene::xml::parse::{MAX_DEPTH, MAX_XML_NODES};
use raylab::scene::xml::resolve::{MAX_EXPANDED_BYTES, MAX_INCLUDE_DEPTH, MAX_INCLUDES, MAX_PATHS, MAX_VALUE_BYTES};
use raylab::scene::xml::{LoadOptions, LoadedScene, load_scene, load_scene_str};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

fn load(text: &str) -> Result<LoadedScene, String> {
    load_in(Path::new("/nonexistent-dir"), text)
}

fn load_in(dir: &Path, text: &str) -> Result<LoadedScene, String> {
    load_scene_str(text, &dir.join("t.xml"), &LoadOptions::default()).map_err(|e| e.to_string())
}

fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">{body}</scene>")
}

fn expect_err(text: &str, needles: &[&str]) -> String {
    let e = match load(text) {
        Ok(_) => panic!("loaded: {}", &text[..text.len().min(300)]),
        Err(e) => e,
    };
    for n in needles {
        assert!(e.contains(n), "{e:?} lacks {n:?}");
    }
    assert!(e.len() < 600, "message too long: {e}");
    e
}

#[test]
fn the_self_referencing_integrator_is_an_error_not_a_stack_overflow() {
    // The 90-byte file that crashed raylab (exit 134), through the command line.
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("cycle.xml");
    std::fs::write(&f, r#"<scene version="3.0.0"><integrator type="moment" id="i"><ref id="i"/></integrator></scene>"#)
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_raylab"))
        .args(["render", f.to_str().unwrap(), "-o", d.path().join("o.png").to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("reference cycle") && stderr.contains("cycle.xml:1:"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}

#[test]
fn reference_cycles_through_any_element_kind_are_errors() {
    let kinds = [
        "integrator",
        "sensor",
        "film",
        "sampler",
        "rfilter",
        "shape",
        "bsdf",
        "emitter",
        "texture",
        "medium",
        "phase",
        "volume",
    ];
    for a in kinds {
        // An object containing a reference to itself.
        let text = scene(&format!(r#"<{a} type="x" id="s"><ref id="s"/></{a}>"#));
        expect_err(&text, &["reference cycle", "'s'"]);
        for b in kinds {
            // Two objects referring to each other, one nested a level down, declared in either order.
            let text = scene(&format!(
                r#"<{a} type="x" id="p"><{b} type="y"><ref id="q"/></{b}></{a}><{b} type="z" id="q"><ref id="p"/></{b}>"#
            ));
            expect_err(&text, &["reference cycle"]);
        }
    }
    // A longer cycle names its ids in order.
    let e = expect_err(
        &scene(
            r#"<bsdf type="twosided" id="a"><ref id="b"/></bsdf><bsdf type="twosided" id="b"><ref id="c"/></bsdf>
               <bsdf type="twosided" id="c"><ref id="a"/></bsdf>"#,
        ),
        &["reference cycle", "→"],
    );
    assert!(e.contains("t.xml:"), "{e}");
    // The same under --lenient: a cycle is never something to skip.
    let o = LoadOptions { lenient: true, ..Default::default() };
    let text = scene(r#"<integrator type="moment" id="i"><ref id="i"/></integrator>"#);
    assert!(load_scene_str(&text, Path::new("t.xml"), &o).unwrap_err().to_string().contains("reference cycle"));
}

#[test]
fn long_chains_of_references_are_bounded_in_depth() {
    // 10,000 integrators each wrapping a reference to the next: acyclic, but the builder would recurse 10,000
    // deep.
    let mut body = String::new();
    for i in 0..10_000 {
        write!(body, r#"<integrator type="moment" id="i{i}"><ref id="i{}"/></integrator>"#, i + 1).unwrap();
    }
    body.push_str(r#"<integrator type="path" id="i10000"/>"#);
    expect_err(&scene(&body), &[&format!("more than {MAX_DEPTH} levels deep")]);
}

#[test]
fn references_cannot_unfold_exponentially() {
    // Each texture refers to the next twice: 2^40 elements once unfolded.
    let mut body = String::new();
    for i in 0..40 {
        write!(body, r#"<texture type="t" id="t{i}"><ref id="t{0}"/><ref name="b" id="t{0}"/></texture>"#, i + 1)
            .unwrap();
    }
    body.push_str(r#"<texture type="t" id="t40"/>"#);
    expect_err(&scene(&body), &["unfold", "elements"]);
}

#[test]
fn doubling_defaults_are_stopped_at_the_value_limit() {
    // 788 bytes that expanded to gigabytes: each default doubles the previous one.
    let mut body = String::from(r#"<default name="a0" value="xxxxxxxxxxxxxxxx"/>"#);
    for i in 1..40 {
        write!(body, r#"<default name="a{i}" value="$a{0}$a{0}"/>"#, i - 1).unwrap();
    }
    body.push_str(r#"<float name="raylab_x" value="$a39"/>"#);
    expect_err(&scene(&body), &[&format!("{MAX_VALUE_BYTES} bytes")]);
}

#[test]
fn substitution_is_bounded_over_the_whole_scene() {
    // Values just under the per-value limit, used often enough to pass the scene's total.
    let big = "1".repeat(MAX_VALUE_BYTES / 2);
    let mut body = format!(r#"<default name="big" value="{big}"/><default name="x" value="$big$big"/>"#);
    for i in 0..(MAX_EXPANDED_BYTES / MAX_VALUE_BYTES + 2) {
        write!(body, r#"<float name="f{i}" value="$x"/>"#).unwrap();
    }
    expect_err(&scene(&body), &[&format!("more than {MAX_EXPANDED_BYTES} bytes")]);
}

#[test]
fn includes_that_fan_out_are_bounded() {
    let d = tempfile::tempdir().unwrap();
    // Level k includes level k+1 ten times: 10^6 includes from six tiny files.
    for k in 0..6 {
        let inner = if k == 5 {
            String::new()
        } else {
            (0..10).map(|_| format!(r#"<include filename="l{}.xml"/>"#, k + 1)).collect()
        };
        std::fs::write(d.path().join(format!("l{k}.xml")), scene(&inner)).unwrap();
    }
    let e = load_scene(&d.path().join("l0.xml"), &LoadOptions::default()).unwrap_err().to_string();
    assert!(e.contains(&format!("more than {MAX_INCLUDES} includes")), "{e}");
    // A chain deeper than the include limit.
    for k in 0..MAX_INCLUDE_DEPTH + 4 {
        let body = format!(r#"<include filename="c{}.xml"/>"#, k + 1);
        std::fs::write(d.path().join(format!("c{k}.xml")), scene(&body)).unwrap();
    }
    std::fs::write(d.path().join(format!("c{}.xml", MAX_INCLUDE_DEPTH + 4)), scene("")).unwrap();
    let e = load_scene(&d.path().join("c0.xml"), &LoadOptions::default()).unwrap_err().to_string();
    assert!(e.contains(&format!("nested more than {MAX_INCLUDE_DEPTH} deep")), "{e}");
    // An include of something that is not a file is refused, not read forever.
    let e = load_in(d.path(), &scene(r#"<include filename="/dev/zero"/>"#)).unwrap_err();
    assert!(e.contains("not found") || e.contains("not a regular file"), "{e}");
}

#[test]
fn deep_nesting_and_many_nodes_are_errors() {
    let depth = 100_000;
    let text = format!("<scene version=\"3.0.0\">{}{}</scene>", "<shape>".repeat(depth), "</shape>".repeat(depth));
    expect_err(&text, &[&format!("nested more than {MAX_DEPTH} deep")]);
    // More XML nodes than a file may hold.
    let many = scene(&"<a/>".repeat(MAX_XML_NODES as usize + 10));
    expect_err(&many, &[&format!("more than {MAX_XML_NODES} XML nodes")]);
    let mut paths = String::new();
    for _ in 0..=MAX_PATHS {
        paths.push_str(r#"<path value="."/>"#);
    }
    let d = tempfile::tempdir().unwrap();
    let e = load_in(d.path(), &scene(&paths)).unwrap_err();
    assert!(e.contains(&format!("more than {MAX_PATHS} <path>")), "{e}");
}

#[test]
fn forty_thousand_spheres_load() {
    // Took 44 s when every node's position was found by scanning the file from its start; a few hundred
    // milliseconds now (the timed comparison is in tests/loading_scaling.rs).
    let mut body = String::from(r#"<bsdf type="diffuse" id="m"/>"#);
    for i in 0..40_000 {
        write!(
            body,
            "\n<shape type=\"sphere\"><point name=\"center\" x=\"{}\" y=\"{}\" z=\"0\"/><float name=\"radius\" \
             value=\"0.1\"/><ref id=\"m\"/></shape>",
            i % 200,
            i / 200
        )
        .unwrap();
    }
    let l = load(&scene(&body)).unwrap();
    assert_eq!(l.scene.spheres.len(), 40_000);
    // Errors far down the file still point at the right line and column.
    let bad = scene(&body.replace(r#"x="0" y="150""#, r#"x="oops" y="150""#));
    let e = load(&bad).unwrap_err();
    assert!(e.contains("t.xml:30002:") && e.contains("'oops'"), "{e}");
}

#[test]
fn many_properties_on_one_element_load_in_linear_time() {
    // Duplicate detection was a scan of the names so far: quadratic in the properties of one element.
    let mut body = String::new();
    for i in 0..50_000 {
        write!(body, r#"<float name="p{i}" value="1"/>"#).unwrap();
    }
    let o = LoadOptions { lenient: true, ..Default::default() };
    let l = load_scene_str(&scene(&body), Path::new("t.xml"), &o).unwrap();
    assert_eq!(l.warnings.iter().filter(|w| w.message.contains("unused property")).count(), 50_000);
    let dup = scene(r#"<float name="raylab_x" value="1"/><float name="raylab_x" value="2"/>"#);
    expect_err(&dup, &["'raylab_x' is given twice"]);
}
