//! Rendering a window of the image (`Settings::crop`, `--crop`, the film's `crop_*` parameters): the window's
//! pixels are exactly the whole render's, whatever the filter, the thread count or the integrator, so parts
//! rendered apart put together make the whole image bit for bit.

use raylab::accel::AccelParams;
use raylab::geometry::{Mesh, Sphere, Vec3};
use raylab::render::{self, Image, RenderOptions, RenderOutput};
use raylab::scene::{
    CameraDesc, EmitterDesc, FilterDesc, IntegratorDesc, Material, MeshObject, RenderScene, Scene, SphereObject,
};
use raylab::settings::{Crop, SettingsError};
use std::process::Command;

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// A floor, a glossy sphere on it, a small lamp and a dim sky: edges, soft shadows and noise in every part of a
/// 37×29 image (odd sizes, so that windows cut across bands of rows and blocks of columns unevenly).
fn scene(filter: FilterDesc, integrator: IntegratorDesc) -> Scene {
    let mut s = Scene::new("crop");
    let floor = s.add_material(Material::diffuse(Vec3::splat(0.5)));
    let mut mesh = Mesh::default();
    let e = 10.0;
    mesh.push_quad(v(-e, 0.0, e), v(e, 0.0, e), v(e, 0.0, -e), v(-e, 0.0, -e));
    s.meshes.push(MeshObject { mesh, material: floor });
    let ball = s.add_material(Material::diffuse(v(0.7, 0.3, 0.2)));
    s.spheres.push(SphereObject::new(Sphere::new(v(0.3, 0.5, 0.0), 0.5), ball));
    let lamp = s.add_material(Material::emissive(Vec3::splat(30.0)));
    s.spheres.push(SphereObject::new(Sphere::new(v(-1.0, 2.0, 0.5), 0.2), lamp));
    s.emitters.push(EmitterDesc::Constant { radiance: Vec3::splat(0.2) });
    s.camera = CameraDesc::looking_at(v(0.0, 1.5, 3.0), v(0.0, 0.4, 0.0), Vec3::Y, 50.0);
    (s.settings.width, s.settings.height, s.settings.samples_per_pixel) = (37, 29, 6);
    s.filter = filter;
    s.integrator = integrator;
    s
}

fn render_window(s: &Scene, crop: Option<Crop>, threads: usize) -> RenderOutput {
    let mut s = s.clone();
    s.settings.crop = crop;
    s.settings.threads = threads;
    s.settings.validate().unwrap();
    let settings = s.settings.clone();
    let rs = RenderScene::build(s, "bvh", &AccelParams::default()).unwrap();
    let i = render::integrator::create(&rs.integrator, &settings);
    render::render(&rs, &settings, i.as_ref(), RenderOptions { variance: true, ..Default::default() }).unwrap()
}

/// The bits of the window `c` of `whole`.
fn window_bits(whole: &Image, c: Crop) -> Vec<[u32; 3]> {
    let mut out = Vec::new();
    for y in c.y..c.y + c.height {
        for x in c.x..c.x + c.width {
            out.push(whole.get(x, y).to_array().map(f32::to_bits));
        }
    }
    out
}

fn bits(image: &Image) -> Vec<[u32; 3]> {
    image.pixels.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
}

fn crop(x: u32, y: u32, width: u32, height: u32) -> Crop {
    Crop { x, y, width, height }
}

#[test]
fn a_window_is_the_whole_renders_pixels_bit_for_bit() {
    let path = IntegratorDesc::Path { max_depth: 4, rr_depth: 5, hide_emitters: false };
    for filter in [FilterDesc::Box, FilterDesc::Tent { radius: 1.5 }, FilterDesc::Gaussian { stddev: 0.5 }] {
        let s = scene(filter, path);
        let whole = render_window(&s, None, 2);
        // Windows at the corners, across band and block boundaries, one pixel, one row, one column.
        let windows = [
            crop(0, 0, 5, 3),
            crop(13, 7, 17, 12),
            crop(30, 20, 7, 9),
            crop(16, 8, 1, 1),
            crop(0, 14, 37, 1),
            crop(20, 0, 1, 29),
        ];
        for (k, &c) in windows.iter().enumerate() {
            let part = render_window(&s, Some(c), 1 + k % 2);
            assert_eq!((part.image.width, part.image.height), (c.width, c.height));
            assert!(bits(&part.image) == window_bits(&whole.image, c), "{filter:?}, window {c:?}");
            let (pv, wv) = (part.variance.as_ref().unwrap(), whole.variance.as_ref().unwrap());
            assert!(bits(pv) == window_bits(wv, c), "{filter:?}, the variance of window {c:?}");
        }
    }
}

#[test]
fn parts_put_together_make_the_whole_image() {
    let s = scene(
        FilterDesc::Gaussian { stddev: 0.5 },
        IntegratorDesc::Direct { emitter_samples: 2, bsdf_samples: 1, hide_emitters: false },
    );
    let whole = render_window(&s, None, 2);
    let mut assembled = vec![[0u32; 3]; 37 * 29];
    for (x, w) in [(0, 20), (20, 17)] {
        for (y, h) in [(0, 11), (11, 18)] {
            let part = render_window(&s, Some(crop(x, y, w, h)), 2);
            for (i, p) in bits(&part.image).into_iter().enumerate() {
                let (px, py) = (x + i as u32 % w, y + i as u32 / w);
                assembled[(py * 37 + px) as usize] = p;
            }
        }
    }
    assert!(assembled == bits(&whole.image));
}

#[test]
fn the_report_renderer_renders_windows_too() {
    let s = scene(FilterDesc::Box, IntegratorDesc::Phong);
    let whole = render_window(&s, None, 2);
    let c = crop(9, 5, 20, 17);
    assert!(bits(&render_window(&s, Some(c), 2).image) == window_bits(&whole.image, c));
}

#[test]
fn a_window_outside_the_image_is_refused() {
    let mut s = scene(FilterDesc::Box, IntegratorDesc::Phong).settings;
    for c in [crop(30, 0, 8, 5), crop(0, 29, 1, 1), crop(0, 0, 0, 5), crop(u32::MAX, 0, 2, 2)] {
        s.crop = Some(c);
        assert!(matches!(s.validate(), Err(SettingsError::CropOutside { .. })), "{c:?}");
    }
    s.crop = Some(crop(36, 28, 1, 1));
    assert_eq!(s.validate(), Ok(()));
    assert_eq!(s.output_size(), (1, 1));
}

#[test]
fn crop_parses_four_whole_numbers() {
    assert_eq!(Crop::parse("1, 2,3,4"), Ok(crop(1, 2, 3, 4)));
    for bad in ["1,2,3", "1,2,3,4,5", "a,2,3,4", "1,2,0,4", "-1,2,3,4", "1.5,2,3,4", ""] {
        assert!(Crop::parse(bad).is_err(), "{bad:?}");
    }
    assert_eq!(crop(0, 0, 37, 29).unless_whole(37, 29), None);
    assert_eq!(crop(0, 0, 36, 29).unless_whole(37, 29), Some(crop(0, 0, 36, 29)));
}

fn raylab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_raylab"))
}

/// A Mitsuba scene whose film has the crop parameters given.
fn film_scene(dir: &std::path::Path, crop: &str) -> std::path::PathBuf {
    let path = dir.join("scene.xml");
    let xml = format!(
        r#"<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 1, 4" target="0, 0.5, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="24"/>
            <integer name="height" value="18"/>
            {crop}
        </film>
    </sensor>
    <shape type="sphere"><point name="center" x="0" y="0.5" z="0"/><float name="radius" value="0.5"/></shape>
    <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
</scene>"#
    );
    std::fs::write(&path, xml).unwrap();
    path
}

fn pfm(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let data = std::fs::read(path).unwrap();
    let text = String::from_utf8_lossy(&data[..data.len().min(64)]).to_string();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("PF"));
    let size: Vec<u32> = lines.next().unwrap().split_whitespace().map(|t| t.parse().unwrap()).collect();
    let (w, h) = (size[0], size[1]);
    (w, h, data[data.len() - (w * h * 12) as usize..].to_vec())
}

/// Row `y` (from the top) of a PFM's raster (stored bottom row first), `x0..x0 + n`.
fn pfm_row(img: &(u32, u32, Vec<u8>), y: u32, x0: u32, n: u32) -> Vec<u8> {
    let (w, h, data) = img;
    let start = (((h - 1 - y) * w + x0) * 12) as usize;
    data[start..start + (n * 12) as usize].to_vec()
}

#[test]
fn the_films_crop_parameters_and_the_option_render_the_same_window() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.pfm");
    let scene = film_scene(dir.path(), "");
    assert!(raylab().arg("render").arg(&scene).args(["-q", "-o"]).arg(&whole).status().unwrap().success());
    let from_option = dir.path().join("option.pfm");
    let mut cmd = raylab();
    cmd.arg("render").arg(&scene).args(["-q", "--crop", "5,3,11,9", "-o"]).arg(&from_option);
    assert!(cmd.status().unwrap().success());
    let cropped = film_scene(
        dir.path(),
        r#"<integer name="crop_offset_x" value="5"/><integer name="crop_offset_y" value="3"/>
           <integer name="crop_width" value="11"/><integer name="crop_height" value="9"/>"#,
    );
    let from_file = dir.path().join("file.pfm");
    assert!(raylab().arg("render").arg(&cropped).args(["-q", "-o"]).arg(&from_file).status().unwrap().success());
    let (whole, option, file) = (pfm(&whole), pfm(&from_option), pfm(&from_file));
    assert_eq!((option.0, option.1), (11, 9));
    assert_eq!(option.2, file.2, "the option and the film's parameters give the same window");
    for y in 0..9 {
        assert_eq!(pfm_row(&option, y, 0, 11), pfm_row(&whole, y + 3, 5, 11), "row {y}");
    }
    // A size given on the command line drops the file's window.
    let resized = dir.path().join("resized.pfm");
    let args = ["-q", "--width", "12", "--height", "9", "-o"];
    assert!(raylab().arg("render").arg(&cropped).args(args).arg(&resized).status().unwrap().success());
    assert_eq!(pfm(&resized).0, 12);
}

#[test]
fn bad_windows_are_errors_naming_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let scene = film_scene(dir.path(), "");
    let out = dir.path().join("x.pfm");
    for (crop, says) in [("20,0,8,4", "does not fit"), ("1,2,3", "X,Y,WIDTH,HEIGHT"), ("0,0,0,4", "between 1")] {
        let o = raylab().arg("render").arg(&scene).args(["-q", "--crop", crop, "-o"]).arg(&out).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "--crop {crop}: {err}");
        assert!(err.contains(says), "--crop {crop}: {err}");
    }
    let mut cmd = raylab();
    cmd.arg("render").arg(&scene).args(["-q", "--heatmap", "--crop", "0,0,4,4", "-o"]).arg(dir.path().join("h.png"));
    let o = cmd.output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let bad = film_scene(dir.path(), r#"<integer name="crop_width" value="30"/>"#);
    let o = raylab().arg("render").arg(&bad).args(["-q", "-o"]).arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("scene.xml:") && err.contains("crop_width 30"), "{err}");
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn parts_of_an_array_job_assemble_into_the_whole_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = film_scene(dir.path(), "");
    let render = |extra: &[&str], out: &std::path::Path| {
        let mut cmd = raylab();
        cmd.arg("render").arg(&scene).args(["-q", "--threads", "1"]).args(extra).arg("-o").arg(out);
        assert!(cmd.status().unwrap().success(), "{extra:?}");
    };
    let whole = dir.path().join("whole.exr");
    render(&[], &whole);
    let parts: Vec<_> = (0..4).map(|k| dir.path().join(format!("part{k}.exr"))).collect();
    for (k, p) in parts.iter().enumerate() {
        render(&["--part", &format!("{k}/4")], p);
    }
    // The statistics name the window.
    let stats = dir.path().join("stats.json");
    render(&["--part", "1/4", "--stats-json", stats.to_str().unwrap()], &dir.path().join("again.exr"));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert_eq!(json["crop"], serde_json::json!([0, 4, 24, 5]));
    assert_eq!((json["width"].as_u64(), json["height"].as_u64()), (Some(24), Some(18)));
    // The parts record where they lie, and are read back with it.
    let read = raylab::image::read_image(&parts[1]).unwrap();
    assert_eq!(read.placement, Some(raylab::image::Placement { x: 0, y: 4, full_width: 24, full_height: 18 }));
    assert_eq!((read.image.width, read.image.height), (24, 5));
    let joined = dir.path().join("joined.exr");
    let mut cmd = raylab();
    cmd.arg("assemble").args(parts.iter().rev()).arg("-q").arg("-o").arg(&joined);
    assert!(cmd.status().unwrap().success());
    assert_eq!(std::fs::read(&joined).unwrap(), std::fs::read(&whole).unwrap(), "the same file, byte for byte");

    // A missing part, parts of another image size, a part that is not a window of this render.
    let missing = raylab().arg("assemble").args(&parts[..3]).arg("-o").arg(dir.path().join("m.exr")).output();
    let missing = missing.unwrap();
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("in no part"));
    let other = dir.path().join("other.exr");
    let mut cmd = raylab();
    cmd.arg("render").arg(&scene).args(["-q", "--width", "30", "--part", "0/2", "-o"]).arg(&other);
    assert!(cmd.status().unwrap().success());
    let o = raylab().arg("assemble").arg(&parts[0]).arg(&other).arg("-o").arg(dir.path().join("x.exr")).output();
    let err = String::from_utf8_lossy(&o.as_ref().unwrap().stderr).to_string();
    assert!(err.contains("other.exr") && err.contains("30x18"), "{err}");
    let seeded = dir.path().join("seeded.exr");
    let mut cmd = raylab();
    cmd.arg("render").arg(&scene).args(["-q", "--seed", "7", "--crop", "0,0,24,6", "-o"]).arg(&seeded);
    assert!(cmd.status().unwrap().success());
    let o = raylab().arg("assemble").args(&parts).arg(&seeded).arg("-o").arg(dir.path().join("y.exr")).output();
    let err = String::from_utf8_lossy(&o.as_ref().unwrap().stderr).to_string();
    assert!(err.contains("overlap at pixel") && err.contains("seeded.exr"), "{err}");
    assert!(!dir.path().join("y.exr").exists());
}
