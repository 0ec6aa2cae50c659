//! Shared test helpers: where the data beside the project is.
#![allow(dead_code)]

use std::path::PathBuf;

/// The data folder beside the project: `$RAYLAB_DATA`, else `../shared` from the crate root. `None` (with a
/// printed reason) when it is absent, so the test can skip; under `CI=true` absence is a failure.
pub fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("RAYLAB_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    if dir.join("models").is_dir() {
        return Some(dir);
    }
    let msg = format!("test data not found at {} (set RAYLAB_DATA to the shared data folder)", dir.display());
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{msg}; CI=true requires it");
    }
    eprintln!("SKIPPED: {msg}");
    None
}

/// A file in the data folder, or `None` (skip) as [`data_dir`].
pub fn data_file(rel: &str) -> Option<PathBuf> {
    let p = data_dir()?.join(rel);
    if p.exists() {
        return Some(p);
    }
    let msg = format!("test data file {} is missing", p.display());
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{msg}; CI=true requires it");
    }
    eprintln!("SKIPPED: {msg}");
    None
}

/// A Mitsuba `.vol` file (version 3, 32-bit floats) of `res` voxels of `channels` channels, `values` channels
/// innermost then x fastest, its bounding box the unit cube.
pub fn vol_file(res: [usize; 3], channels: usize, values: &[f32]) -> Vec<u8> {
    let mut b = b"VOL".to_vec();
    b.push(3);
    for v in [1, res[0] as i32, res[1] as i32, res[2] as i32, channels as i32] {
        b.extend(v.to_le_bytes());
    }
    for v in [0f32, 0.0, 0.0, 1.0, 1.0, 1.0].iter().chain(values) {
        b.extend(v.to_le_bytes());
    }
    b
}
