//! The OBJ reader on arbitrary bytes: it must return a mesh or an error, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = raylab::scene::mesh_io::parse_obj(data, std::path::Path::new("fuzz.obj"));
});
