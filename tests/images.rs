//! Whole-image tests: determinism across thread counts, agreement of every acceleration structure with brute
//! force, and the built-in scenes against checked-in references (compared with a tolerance, not a hash).
//!
//! Regenerate the references, after a deliberate change to the images, with
//! `RAYLAB_UPDATE_REFERENCES=1 cargo test --release --test images`.

use raylab::accel::{self, AccelParams};
use raylab::geometry::Vec3;
use raylab::render::integrator::TracedRay;
use raylab::render::{self, Image, Integrator, PhongIntegrator, RayCounters, RenderOptions, Sampler};
use raylab::scene::{Defines, RenderScene, builtin};
use std::path::PathBuf;

/// Renders a built-in scene at a small size.
fn render_builtin(
    name: &str,
    defines: &[&str],
    accel: &str,
    width: u32,
    height: u32,
    spp: u32,
    threads: usize,
) -> Image {
    let mut scene = builtin::build(name, &Defines::parse(defines).unwrap()).unwrap();
    let s = &mut scene.settings;
    (s.width, s.height, s.samples_per_pixel, s.threads) = (width, height, spp, threads);
    let settings = scene.settings.clone();
    let rs = RenderScene::build(scene, accel, &AccelParams::default()).unwrap();
    let integrator = PhongIntegrator { max_depth: settings.max_depth, light_samples: settings.light_samples };
    render::render(&rs, &settings, &integrator, RenderOptions::default()).unwrap().image
}

#[test]
fn one_and_two_threads_give_byte_identical_images() {
    for (scene, defines) in [("cornell", &[][..]), ("sphereflake", &["level=3"][..])] {
        let one = render_builtin(scene, defines, "bvh", 64, 48, 4, 1);
        let two = render_builtin(scene, defines, "bvh", 64, 48, 4, 2);
        assert!(one.pixels == two.pixels, "{scene}: images differ between 1 and 2 threads");
        assert_eq!(one.to_srgb8(), two.to_srgb8());
    }
}

#[test]
fn every_structure_renders_the_same_image_as_brute_force() {
    let (w, h) = (160, 120);
    for (scene, defines) in [("sphereflake", &["level=3"][..]), ("cornell", &[][..])] {
        let reference = render_builtin(scene, defines, "none", w, h, 1, 0).to_srgb8();
        for name in accel::NAMES.iter().filter(|n| **n != "none") {
            let img = render_builtin(scene, defines, name, w, h, 1, 0).to_srgb8();
            let differing = reference.chunks(3).zip(img.chunks(3)).filter(|(a, b)| a != b).count();
            // Only a tie in distance may let another, equally near primitive win: fewer than 0.01 % of pixels.
            let allowed = (w * h) as usize / 10_000;
            assert!(differing <= allowed, "{scene} with {name}: {differing} pixels differ from brute force");
        }
    }
}

/// The report's integrator with its samples shaded one at a time: [`Integrator::radiance_group`]'s default.
struct OneByOne(PhongIntegrator);

impl Integrator for OneByOne {
    fn radiance_traced(&self, scene: &RenderScene, camera: &TracedRay, s: &mut Sampler, c: &mut RayCounters) -> Vec3 {
        self.0.radiance_traced(scene, camera, s, c)
    }
    fn report_pattern(&self) -> bool {
        self.0.report_pattern()
    }
}

#[test]
fn shadow_rays_traced_by_group_give_the_same_image_bit_for_bit() {
    // The sphereflake has three point lights; the Cornell box has none (its light is a sphere), so it checks
    // that the grouped integrator's fallback to sample-by-sample shading is the same as well.
    for (name, defines) in [("sphereflake", &["level=3"][..]), ("cornell", &[][..])] {
        let mut scene = builtin::build(name, &Defines::parse(defines).unwrap()).unwrap();
        let s = &mut scene.settings;
        (s.width, s.height, s.samples_per_pixel, s.threads) = (96, 72, 3, 2);
        let settings = scene.settings.clone();
        let rs = RenderScene::build(scene, "bvh", &AccelParams::default()).unwrap();
        let grouped = PhongIntegrator { max_depth: settings.max_depth, light_samples: settings.light_samples };
        let single = OneByOne(grouped);
        let a = render::render(&rs, &settings, &grouped, RenderOptions::default()).unwrap();
        let b = render::render(&rs, &settings, &single, RenderOptions::default()).unwrap();
        let bits = |i: &Image| i.pixels.iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
        assert!(bits(&a.image) == bits(&b.image), "{name}: grouped shadow rays changed the image");
        assert_eq!(a.counters.shadow, b.counters.shadow, "{name}: the same shadow rays");
        assert!(a.counters.shadow > 0, "{name}: the scene has shadow rays");
    }
}

fn reference_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/references").join(format!("{name}.png"))
}

#[test]
fn builtin_scenes_match_their_references() {
    let update = std::env::var_os("RAYLAB_UPDATE_REFERENCES").is_some();
    for scene in builtin::BUILTIN_SCENES {
        let img = render_builtin(scene.name, &[], "bvh", 160, 120, 2, 0);
        let rgb = img.to_srgb8();
        let path = reference_path(scene.name);
        if update {
            render::write_rgb8(&path, img.width, img.height, &rgb).unwrap();
            eprintln!("updated {}", path.display());
            continue;
        }
        let reference = image::open(&path)
            .unwrap_or_else(|e| panic!("{}: {e}; regenerate with RAYLAB_UPDATE_REFERENCES=1", path.display()))
            .to_rgb8();
        assert_eq!((reference.width(), reference.height()), (img.width, img.height), "{}", scene.name);
        let diffs: Vec<u8> = reference.as_raw().iter().zip(&rgb).map(|(a, b)| a.abs_diff(*b)).collect();
        let mean = diffs.iter().map(|&d| d as f64).sum::<f64>() / diffs.len() as f64;
        let large = diffs.chunks(3).filter(|d| d.iter().any(|&x| x > 8)).count();
        // Floating-point order may change with compilers and CPUs; the picture must not.
        assert!(mean < 0.5, "{}: mean difference {mean:.3} of 255", scene.name);
        assert!(
            large * 500 <= (img.width * img.height) as usize,
            "{}: {large} pixels differ by more than 8/255",
            scene.name
        );
    }
}
