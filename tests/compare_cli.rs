//! `raylab compare`: one summary line, the error image, and exit status 0 (pass), 1 (fail) or 2 (bad input).

mod common;

use raylab::geometry::Vec3;
use raylab::image::write_float_image;
use raylab::render::Image;
use std::path::Path;
use std::process::{Command, Output};

fn raylab(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raylab")).args(args).current_dir(dir).output().expect("run raylab")
}

fn image(w: u32, h: u32, f: impl Fn(u32) -> Vec3) -> Image {
    Image { width: w, height: h, pixels: (0..w * h).map(f).collect() }
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn pass_fail_and_error_image() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let reference = image(40, 30, |i| Vec3::splat(0.1 + (i % 17) as f32 * 0.05));
    let variance = image(40, 30, |i| Vec3::splat(0.01 + (i % 5) as f32 * 0.01));
    let biased = image(40, 30, |i| reference.pixels[i as usize] + Vec3::splat(0.05));
    write_float_image(&d.join("ref.exr"), &reference).unwrap();
    write_float_image(&d.join("var.exr"), &variance).unwrap();
    write_float_image(&d.join("same.pfm"), &reference).unwrap();
    write_float_image(&d.join("biased.exr"), &biased).unwrap();

    let o = raylab(&["compare", "same.pfm", "ref.exr", "--variance", "var.exr", "--error", "e.png"], d);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    let out = stdout(&o);
    assert_eq!(out.lines().count(), 1, "{out}");
    assert!(out.starts_with("PASS: 1200.0 of 1200 pixels pass the z-test") && out.contains("spp 1666"), "{out}");
    let e = image::open(d.join("e.png")).unwrap();
    assert_eq!((e.width(), e.height()), (40, 30));

    let o =
        raylab(&["compare", "biased.exr", "ref.exr", "--variance", "var.exr", "--spp", "100", "--error", "e.png"], d);
    assert_eq!(o.status.code(), Some(1), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).starts_with("FAIL: ") && stdout(&o).contains("spp 100"), "{}", stdout(&o));
    let e = image::open(d.join("e.png")).unwrap().to_rgb8();
    assert_eq!(e.get_pixel(0, 0).0, [255, 0, 0], "failing pixels are red");

    // Without a variance: the relative MSE against --max-rel-mse.
    let o = raylab(&["compare", "same.pfm", "ref.exr"], d);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).starts_with("PASS: relative MSE 0.0000e0"), "{}", stdout(&o));
    let o = raylab(&["compare", "biased.exr", "ref.exr"], d);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let o = raylab(&["compare", "biased.exr", "ref.exr", "--max-rel-mse", "0.1"], d);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_float_image(&d.join("a.exr"), &Image::new(8, 8)).unwrap();
    write_float_image(&d.join("small.exr"), &Image::new(8, 7)).unwrap();
    std::fs::write(d.join("junk.exr"), b"not an image").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["compare", "missing.exr", "a.exr"], "missing.exr"),
        (&["compare", "a.exr", "missing.exr"], "missing.exr"),
        (&["compare", "a.exr", "a.exr", "--variance", "missing.exr"], "missing.exr"),
        (&["compare", "small.exr", "a.exr"], "8 x 7"),
        (&["compare", "a.exr", "a.exr", "--variance", "small.exr"], "small.exr"),
        (&["compare", "junk.exr", "a.exr"], "not an image"),
        (&["compare", "a.exr", "a.exr", "--error", "e.jpg"], "unknown output format"),
        (&["compare", "a.exr", "a.exr", "--error", "no/e.png"], "does not exist"),
        (&["compare", "a.exr", "a.exr", "--variance", "a.exr", "--spp", "0"], "spp"),
        (&["compare", "a.exr", "a.exr", "--max-rel-mse", "-1"], "max-rel-mse"),
        (&["compare", "a.exr"], "REFERENCE"),
    ];
    for (args, needle) in cases {
        let o = raylab(args, d);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}{}", stdout(&o), stderr(&o));
        let err = stderr(&o);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(stdout(&o).is_empty(), "{args:?}: {}", stdout(&o));
    }
    let o = raylab(&["compare", "a.exr", "a.exr", "--error", "no/e.png"], d);
    assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
}

/// Mitsuba's reference against itself passes at Mitsuba's sample count.
#[test]
fn mitsuba_reference_passes_against_itself() {
    let dir = "scenes/mitsuba-data/tests/scenes/spot_light/refs";
    let (Some(r), Some(v)) = (
        common::data_file(&format!("{dir}/test_spot_ref_rgb.exr")),
        common::data_file(&format!("{dir}/test_spot_ref_rgb_var.exr")),
    ) else {
        return;
    };
    let (r, v) = (r.to_str().unwrap(), v.to_str().unwrap());
    let o = raylab(&["compare", r, r, "--variance", v], Path::new("."));
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("of 2304 pixels pass") && stdout(&o).contains("spp 868"), "{}", stdout(&o));
}
