//! Shadow rays must not hit the surface they leave, even where the hit point's coordinates are far smaller
//! than the surface's (Mitsuba's Cornell box has a wall in the plane x = 0 with vertices 550 units away):
//! the spawn offset follows the primitive's rounding error, not the point's. Rendered with the report's
//! integrator, whose point light makes every pixel of the wall's lit part lit (the path tracer's furnace test
//! checks its own shadow rays).

mod common;

use std::process::Command;

#[test]
fn cornell_box_green_wall_has_no_self_shadowed_speckles() {
    let Some(scene) = common::data_file("scenes/mitsuba-data/scenes/cbox/cbox-rgb.xml") else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cbox.ppm");
    let status = Command::new(env!("CARGO_BIN_EXE_raylab"))
        .args(["render", "-q", "--integrator", "phong", "--width", "128", "--height", "128", "--spp", "1", "-o"])
        .arg(&out)
        .arg(&scene)
        .status()
        .unwrap();
    assert!(status.success());
    let ppm = std::fs::read(&out).unwrap();
    let header = b"P6\n128 128\n255\n";
    let pixels = if ppm.starts_with(header) { &ppm[header.len()..] } else { &ppm[ppm.len() - 128 * 128 * 3..] };
    // The lit part of the green wall, right of the tall box and above the floor: every pixel is lit.
    let mut dark = 0;
    for y in 30..100 {
        for x in 108..122 {
            let g = pixels[(y * 128 + x) * 3 + 1];
            if g < 40 {
                dark += 1;
            }
        }
    }
    assert_eq!(dark, 0, "{dark} self-shadowed pixels on the green wall");
}
