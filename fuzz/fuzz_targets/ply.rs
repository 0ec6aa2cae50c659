//! The PLY reader (ASCII and both binary encodings) on arbitrary bytes: a mesh or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = raylab::scene::mesh_io::parse_ply(data, std::path::Path::new("fuzz.ply"));
});
