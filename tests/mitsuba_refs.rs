//! Mitsuba 3's own render regression test on its scenes: each scene whose features raylab covers is rendered
//! at Mitsuba's sample budget (2,000,000 samples over the image) and compared with Mitsuba's reference image
//! and per-sample variance by its z-test (`raylab::image::compare`), as `src/render/tests/test_renders.py` does.
//! Also the Cornell box of `mitsuba-data/scenes/cbox/cbox-rgb.xml`, the thin-lens scene of
//! `tests/references/thinlens_spheres.xml`, the mesh attributes of `tests/references/mesh_attributes.xml`, the
//! projector of `tests/references/projector.xml`, the media of `tests/references/media.xml` and
//! `media_grid.xml`, the signed distance grids of `sdf_grid.xml` and the curves of `linear_curves.xml`, against
//! references rendered with Mitsuba 3.9.1
//! (`tests/references/README.md` gives the command).

mod common;

use raylab::accel::AccelParams;
use raylab::image::compare::{mitsuba_spp, z_test};
use raylab::image::read_linear_image;
use raylab::render::{self, RenderOptions};
use raylab::scene::xml::{LoadOptions, load_scene};
use raylab::scene::{Defines, RenderScene};
use std::path::{Path, PathBuf};

/// The scenes of `mitsuba-data/tests/scenes/` raylab covers, with their reference's base name.
const COVERED: &[(&str, &str)] = &[
    ("bsdf_spheres/test_pointlight_path.xml", "bsdf_spheres/refs/test_pointlight"),
    ("bsdf_spheres/test_arealight_path.xml", "bsdf_spheres/refs/test_arealight"),
    ("bsdf_spheres/test_constant_path.xml", "bsdf_spheres/refs/test_constant"),
    ("bsdf_spheres/test_envmap_path.xml", "bsdf_spheres/refs/test_envmap"),
    ("bsdf_spheres/test_roughdielectric_path.xml", "bsdf_spheres/refs/test_roughdielectric"),
    ("bsdf_spheres/test_roughplastic_linear_path.xml", "bsdf_spheres/refs/test_roughplastic_linear"),
    ("bsdf_spheres/test_roughplastic_nonlinear_path.xml", "bsdf_spheres/refs/test_roughplastic_nonlinear"),
    ("bsdf_spheres/test_textured_diffuse_path.xml", "bsdf_spheres/refs/test_textured_diffuse"),
    ("bsdf_spheres/test_textured_roughconductor_path.xml", "bsdf_spheres/refs/test_textured_roughconductor"),
    ("spot_light/test_spot_direct.xml", "spot_light/refs/test_spot"),
    ("orthographic_sensor/test_orthographic_path.xml", "orthographic_sensor/refs/test_orthographic"),
    ("bsdf_spheres/test_normalmap_path.xml", "bsdf_spheres/refs/test_normalmap"),
    ("bsdf_spheres/test_normalmap_roughconductor_path.xml", "bsdf_spheres/refs/test_normalmap_roughconductor"),
    (
        "bsdf_spheres/test_normalmap_identity_roughconductor_path.xml",
        "bsdf_spheres/refs/test_normalmap_identity_roughconductor",
    ),
    ("bsdf_spheres/test_bumpmap_path.xml", "bsdf_spheres/refs/test_bumpmap"),
    ("bsdf_spheres/test_texturedprincipled1_path.xml", "bsdf_spheres/refs/test_texturedprincipled1"),
    ("bsdf_spheres/test_texturedprincipled2_path.xml", "bsdf_spheres/refs/test_texturedprincipled2"),
    ("bsdf_spheres/test_texturedprincipledthin_path.xml", "bsdf_spheres/refs/test_texturedprincipledthin"),
];

/// The scenes that need features of later work, and which.
pub const NOT_YET_COVERED: &[(&str, &str)] = &[];

/// Renders `scene` with its `-D` parameters `defines`, and `seed` instead of the file's when given.
fn render_with(scene: &Path, defines: &[String], seed: Option<u64>) -> Result<render::RenderOutput, String> {
    let o = LoadOptions { defines: Defines::parse(defines).map_err(|e| e.to_string())?, ..Default::default() };
    let loaded = load_scene(scene, &o).map_err(|e| e.to_string())?;
    let mut settings = loaded.scene.settings.clone();
    if let Some(seed) = seed {
        settings.seed = seed;
    }
    let rs = RenderScene::build(loaded.scene, "bvh", &AccelParams::default()).map_err(|e| e.to_string())?;
    let integrator = render::integrator::create(&rs.integrator, &settings);
    render::render(&rs, &settings, integrator.as_ref(), RenderOptions::default()).map_err(|e| e.to_string())
}

/// Renders `scene` with `spp` samples per pixel (its `$spp`) and returns the z-test's verdict as a message.
fn render_and_compare(scene: &Path, reference: &Path, spp: Option<u32>, size: Option<u32>) -> Result<String, String> {
    let mut defines = Vec::new();
    if let Some(s) = size {
        defines.push(format!("res={s}"));
    }
    let probe = {
        let o = LoadOptions { defines: Defines::parse(&defines).map_err(|e| e.to_string())?, ..Default::default() };
        load_scene(scene, &o).map_err(|e| e.to_string())?.scene
    };
    let pixels = u64::from(probe.settings.width) * u64::from(probe.settings.height);
    let spp = spp.unwrap_or_else(|| mitsuba_spp(pixels));
    defines.push(format!("spp={spp}"));
    let out = render_with(scene, &defines, None)?;
    let with = |suffix: &str| PathBuf::from(format!("{}{suffix}", reference.display()));
    let reference = read_linear_image(&with(".exr")).map_err(|e| e.to_string())?;
    let variance = read_linear_image(&with("_var.exr")).map_err(|e| e.to_string())?;
    let z = z_test(&out.image, &reference, &variance, out.samples_per_pixel).map_err(|e| e.to_string())?;
    let msg = format!(
        "{}: {:.1} of {} pixels pass (need {:.1}), worst z {:.2} at {:?}, {} spp",
        scene.display(),
        z.pixels_passing(),
        z.pixels(),
        z.pixels_required(),
        z.worst_z,
        z.worst_pixel,
        out.samples_per_pixel
    );
    if z.passed { Ok(msg) } else { Err(msg) }
}

#[test]
fn mitsuba_test_scenes_pass_its_z_test() {
    let Some(dir) = common::data_dir() else { return };
    let tests = dir.join("scenes/mitsuba-data/tests/scenes");
    let mut failures = Vec::new();
    for (scene, reference) in COVERED {
        let refname = format!("{reference}_ref_rgb");
        match render_and_compare(&tests.join(scene), &tests.join(refname), None, None) {
            Ok(m) => println!("{m}"),
            Err(m) => failures.push(m),
        }
    }
    for (scene, why) in NOT_YET_COVERED {
        println!("not yet covered: {scene} (needs {why})");
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn cbox_passes_the_z_test_against_mitsuba() {
    let Some(scene) = common::data_file("scenes/mitsuba-data/scenes/cbox/cbox-rgb.xml") else { return };
    let reference = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/references/cbox_rgb_64");
    let msg = render_and_compare(&scene, &PathBuf::from(format!("{}_ref", reference.display())), None, Some(64));
    match msg {
        Ok(m) => println!("{m}"),
        Err(m) => panic!("{m}"),
    }
}

/// Renders `tests/references/{name}.xml` at Mitsuba's budget and applies the z-test against
/// `tests/references/{name}_ref.exr` and its variance image.
fn reference_scene_passes(name: &str) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/references");
    let msg = render_and_compare(&dir.join(format!("{name}.xml")), &dir.join(format!("{name}_ref")), None, None);
    match msg {
        Ok(m) => println!("{m}"),
        Err(m) => panic!("{m}"),
    }
}

/// Mesh attributes (`tests/references/mesh_attributes.xml`): a blend weighted by a face attribute of a diffuse
/// coloured by the vertex colours and a rough conductor whose roughness is a one-value vertex attribute and
/// whose tint a face colour, all read by `mesh_attribute` textures from a PLY file's extra properties.
#[test]
fn mesh_attributes_pass_the_z_test_against_mitsuba() {
    reference_scene_passes("mesh_attributes");
}

/// A `projector` (`tests/references/projector.xml`): a checkerboard projected at an angle onto a floor and a
/// sphere, its field of view given along y, with a scale.
#[test]
fn projector_passes_the_z_test_against_mitsuba() {
    reference_scene_passes("projector");
}

/// Participating media under `volpath` (`tests/references/media.xml`): a chromatic medium with a Henyey–Greenstein
/// phase function in a `null` sphere and a grey one in a glass sphere.
#[test]
fn media_pass_the_z_test_against_mitsuba() {
    reference_scene_passes("media");
}

/// A heterogeneous medium (`tests/references/media_grid.xml`): extinction and albedo from grid volumes, rotated
/// and scaled, in a `null` cube.
#[test]
fn grid_media_pass_the_z_test_against_mitsuba() {
    reference_scene_passes("media_grid");
}

/// A rotated emitting sphere with a bitmap radiance (`tests/references/sphere_light_texture.xml`): the texture
/// seen directly, and through next-event estimation on the floor and a sphere.
#[test]
fn textured_sphere_light_passes_the_z_test_against_mitsuba() {
    reference_scene_passes("sphere_light_texture");
}

/// A homogeneous medium whose albedo is a grid volume repeated beyond its cube
/// (`tests/references/media_albedo_repeat.xml`): the albedo read at each collision, the grid's `wrap_mode`.
#[test]
fn repeated_albedo_grid_passes_the_z_test_against_mitsuba() {
    reference_scene_passes("media_albedo_repeat");
}

/// Signed distance grids (`tests/references/sdf_grid.xml`): Mitsuba's `sdfgrid` intersected voxel by voxel, with
/// smooth normals through an instance's rotation and analytic ones under an uneven scale.
#[test]
fn sdf_grids_pass_the_z_test_against_mitsuba() {
    reference_scene_passes("sdf_grid");
}

/// Linear curves (`tests/references/linear_curves.xml`): Mitsuba's `linearcurve`, tubes of constant and
/// tapering radius with a texture read at their coordinates.
#[test]
fn linear_curves_pass_the_z_test_against_mitsuba() {
    reference_scene_passes("linear_curves");
}

/// A `thinlens` sensor (`tests/references/thinlens_spheres.xml`).
#[test]
fn thinlens_passes_the_z_test_against_mitsuba() {
    reference_scene_passes("thinlens_spheres");
}

/// The filters with negative lobes (`mitchell`, `catmullrom`, `lanczos`) against Mitsuba's renders of
/// `tests/references/filters_spheres.xml`. Mitsuba's z-test does not apply to them: its variance image is the
/// weighted second moment less the squared weighted mean, which with negative weights is not a pixel's
/// variance, so Mitsuba's own renders fail it (`tests/references/README.md` gives the figures). So the variance
/// is measured instead: `RENDERS` renders with independent seeds give each pixel's mean and the variance of
/// one render, and the mean's distance from the reference over its standard error (the renders' and the
/// reference's, whose variance is that of one render times `SPP / REFERENCE_SPP`) is t-distributed with seven
/// degrees of freedom where the two agree: above 5 about once in 600 channels, so the test allows 1 in 100.
#[test]
fn negative_lobed_filters_agree_with_mitsuba() {
    const RENDERS: usize = 8;
    const SPP: u32 = 1250;
    const REFERENCE_SPP: f64 = 16384.0;
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/references");
    let scene = dir.join("filters_spheres.xml");
    let mut failures = Vec::new();
    for filter in ["mitchell", "catmullrom", "lanczos"] {
        let reference = read_linear_image(&dir.join(format!("filters_spheres_{filter}_ref.exr"))).unwrap();
        let defines = [format!("filter={filter}"), format!("spp={SPP}")];
        let renders: Vec<_> =
            (0..RENDERS).map(|k| render_with(&scene, &defines, Some(1000 + k as u64)).unwrap().image.pixels).collect();
        assert_eq!(renders[0].len(), reference.pixels.len(), "{filter}: the reference's size");
        let mut above = 0;
        for (i, r) in reference.pixels.iter().enumerate() {
            for c in 0..3 {
                let x: Vec<f64> = renders.iter().map(|p| f64::from(p[i][c])).collect();
                let mean = x.iter().sum::<f64>() / RENDERS as f64;
                let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (RENDERS - 1) as f64;
                let se = (var * (1.0 / RENDERS as f64 + f64::from(SPP) / REFERENCE_SPP)).sqrt().max(1e-5);
                above += usize::from((mean - f64::from(r[c])).abs() / se > 5.0);
            }
        }
        let channels = reference.pixels.len() * 3;
        let msg = format!("{filter}: {above} of {channels} channels more than 5 standard errors from Mitsuba's");
        println!("{msg}");
        if above * 100 > channels {
            failures.push(msg);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
