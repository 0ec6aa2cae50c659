//! The scene loader (parse, resolve, build) on arbitrary text, strict and lenient. Files it names are looked
//! for in a folder that does not exist, so includes and meshes fail cleanly; the mesh readers have their own
//! targets.
#![no_main]

use libfuzzer_sys::fuzz_target;
use raylab::scene::xml::{LoadOptions, load_scene_str};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = std::path::Path::new("/nonexistent-raylab-fuzz/scene.xml");
    for lenient in [false, true] {
        let _ = load_scene_str(text, path, &LoadOptions { lenient, ..Default::default() });
    }
});
