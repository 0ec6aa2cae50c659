//! Every Mitsuba scene beside the project (`../shared/scenes`) loads, or fails with an error naming the file,
//! line and column of what raylab does not support; the list of failures is pinned here so that one more (or
//! one fewer) is noticed. `cargo test --release --test scene_survey -- --ignored --nocapture` with
//! `RAYLAB_SURVEY=DIR` lists the same for any folder of scenes (e.g. a checkout of mitsuba-data).

mod common;

use raylab::scene::xml::{LoadOptions, load_scene};
use std::path::{Path, PathBuf};

/// The scene files under `dir`, without the fragments that are only meant to be included.
fn scene_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if p.is_dir() {
                if !matches!(name.as_str(), "fragments" | "include" | ".ipynb_checkpoints") {
                    stack.push(p);
                }
            } else if name.ends_with(".xml") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// `None` when the scene loads, else the error.
fn try_load(path: &Path) -> Option<String> {
    load_scene(path, &LoadOptions::default()).err().map(|e| e.to_string())
}

/// The scenes of `../shared/scenes` raylab refuses, each with what its error says.
const EXPECTED_FAILURES: &[(&str, &str)] = &[];

#[test]
fn shared_scenes_load_or_fail_clearly() {
    let Some(data) = common::data_dir() else { return };
    let files = scene_files(&data.join("scenes"));
    assert!(files.len() >= 20, "only {} scenes found", files.len());
    let mut unexpected = Vec::new();
    let mut failed = 0;
    for f in &files {
        let shown = f.strip_prefix(&data).unwrap_or(f).display().to_string();
        let expected = EXPECTED_FAILURES.iter().find(|(p, _)| shown.ends_with(p));
        match (try_load(f), expected) {
            (None, None) => {}
            (Some(e), Some((_, why))) if e.contains(why) => {
                failed += 1;
                // The error points into the scene file, at the unsupported element.
                assert!(e.contains(".xml:") && e.split(".xml:").nth(1).is_some_and(|r| r.contains(':')), "{e}");
            }
            (Some(e), _) => unexpected.push(format!("{shown}: {e}")),
            (None, Some(_)) => unexpected.push(format!("{shown}: loads now; remove it from EXPECTED_FAILURES")),
        }
    }
    assert!(unexpected.is_empty(), "{}", unexpected.join("\n"));
    assert_eq!(failed, EXPECTED_FAILURES.len());
}

#[test]
#[ignore = "a listing for any folder: RAYLAB_SURVEY=DIR"]
fn survey() {
    let dir = std::env::var_os("RAYLAB_SURVEY")
        .map(PathBuf::from)
        .or_else(|| common::data_dir().map(|d| d.join("scenes")))
        .expect("set RAYLAB_SURVEY to a folder of scenes");
    let files = scene_files(&dir);
    let mut ok = 0;
    for f in &files {
        let shown = f.strip_prefix(&dir).unwrap_or(f).display();
        match try_load(f) {
            None => {
                ok += 1;
                println!("OK   {shown}");
            }
            Some(e) => println!("FAIL {shown}: {}", e.replace(&format!("{}/", dir.display()), "")),
        }
    }
    println!("{ok} of {} scenes load", files.len());
}
