//! Mitsuba 3's `bitmap` and `checkerboard` textures (`raylab::texture`): values at uv points equal Mitsuba's,
//! for both filters and every wrap mode, plus the storage rules (sRGB decoding, padding, half precision) and the
//! uv orientation; and its `mesh_attribute` texture's lookups.

mod common;

use glam::{Mat3, Mat4, Vec2};
use raylab::geometry::{Mesh, MeshAttribute, Vec3};
use raylab::image::{SampleFormat, read_image, srgb_to_linear};
use raylab::texture::{
    BitmapCache, BitmapData, BitmapParams, BitmapTexture, Checkerboard, FilterType, MeshAttributeTexture, MeshPoint,
    StorageFormat, TexPoint, Texture, WrapMode, to_uv_from_4x4,
};
use std::sync::Arc;

const TEXTURES: &str = "scenes/mitsuba-data/common/textures";

/// `to_uv` of the "to_uv" case, as the row-major 4×4 given to Mitsuba.
const TO_UV_ROWS: [[f32; 4]; 4] =
    [[0.8, 0.6, 0.0, 0.3], [-0.6, 0.8, 0.0, -0.2], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];

fn texture_for(case: &str, cache: &mut BitmapCache) -> Option<Texture> {
    let rgb = |r, g, b| Texture::Rgb(Vec3::new(r, g, b));
    match case {
        "checkerboard" => {
            let to_uv = to_uv_from_4x4(Mat4::from_scale(glam::Vec3::new(4.0, 3.0, 1.0)));
            return Some(Texture::Checkerboard(Box::new(Checkerboard {
                color0: rgb(0.9, 0.5, 0.1),
                color1: rgb(0.05, 0.2, 0.7),
                to_uv,
            })));
        }
        "checkerboard default" => return Some(Texture::Checkerboard(Box::default())),
        _ => {}
    }
    let mut words = case.split(' ');
    let file = words.next().unwrap();
    let mut params = BitmapParams::new(common::data_file(&format!("{TEXTURES}/{file}"))?);
    match (words.next(), words.next()) {
        (Some("to_uv"), None) => params.to_uv = to_uv_from_4x4(Mat4::from_cols_array_2d(&TO_UV_ROWS).transpose()),
        (Some("raw"), None) => params.raw = true,
        (Some(filter), Some(wrap)) => {
            params.filter_type = FilterType::from_name(filter).unwrap();
            params.wrap_mode = WrapMode::from_name(wrap).unwrap();
        }
        _ => {}
    }
    Some(Texture::Bitmap(cache.texture(&params).unwrap()))
}

/// Every case at every uv point within a few ulps of Mitsuba's value (`eval` and `eval_1`).
///
/// wood.jpg: the `image` crate's JPEG decoder (zune-jpeg) and Mitsuba's (libjpeg-turbo) round the inverse DCT
/// differently, so about 0.9 % of this file's 8-bit samples differ by 1 to 3 levels; the uv points here were
/// checked to fall on texels both decoders agree on, and the mean is compared to 1e-3 for that reason.
#[test]
fn textures_equal_mitsubas_values() {
    if common::data_file(TEXTURES).is_none() {
        return;
    }
    // Each file is decoded once (per `raw`) and shared by the cases' textures.
    let mut cache = BitmapCache::new();
    for (case, mean, points) in MITSUBA {
        let tex = texture_for(case, &mut cache).unwrap();
        let tol_mean = if case.starts_with("wood.jpg") { 1e-3 } else { 1e-5 };
        // Linear data: within 2 ulps (Dr.Jit fuses the bilinear sums, raylab does not). sRGB-decoded data: the
        // curve is evaluated exactly here and by a rational approximation in Dr.Jit, within 24 ulps.
        let linear = case.contains("raw") || case.contains(".exr") || case.starts_with("checkerboard");
        let max_ulps = if linear { 2 } else { 24 };
        assert!((tex.mean() - mean).abs() <= tol_mean * mean, "{case}: mean {} vs Mitsuba's {mean}", tex.mean());
        for &(u, v, rgb, mono) in points.iter() {
            let uv = Vec2::new(u, v);
            let (c, m) = (tex.eval_rgb(uv.into()), tex.eval_mono(uv.into()));
            let ulps = |a: f32, b: f32| (i64::from(a.to_bits() as i32) - i64::from(b.to_bits() as i32)).abs();
            let worst =
                [ulps(c.x, rgb[0]), ulps(c.y, rgb[1]), ulps(c.z, rgb[2]), ulps(m, mono)].into_iter().max().unwrap();
            assert!(
                worst <= max_ulps,
                "{case} at ({u}, {v}): {worst} ulps apart: ours {c:?} / {m}, Mitsuba's {rgb:?} / {mono}"
            );
        }
    }
}

fn write_png(
    dir: &std::path::Path,
    name: &str,
    w: u32,
    h: u32,
    color: image::ColorType,
    bytes: &[u8],
) -> std::path::PathBuf {
    let p = dir.join(name);
    image::save_buffer(&p, bytes, w, h, color).unwrap();
    p
}

/// uv (0, 0) is the top-left of the image as stored (its first row); v grows downwards.
#[test]
fn uv_orientation_and_padding() {
    let dir = tempfile::tempdir().unwrap();
    // 2×2: top row red, green; bottom row blue, white.
    let p =
        write_png(dir.path(), "q.png", 2, 2, image::ColorType::Rgb8, &[255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255]);
    let mut params = BitmapParams::new(&p);
    params.filter_type = FilterType::Nearest;
    params.raw = true;
    let t = BitmapTexture::load(&params).unwrap();
    assert_eq!(t.eval_rgb(Vec2::new(0.25, 0.25)), Vec3::X);
    assert_eq!(t.eval_rgb(Vec2::new(0.75, 0.25)), Vec3::Y);
    assert_eq!(t.eval_rgb(Vec2::new(0.25, 0.75)), Vec3::Z);
    assert_eq!(t.data().texel(0, 1), Vec3::Z);
    // Bilinear at a texel centre is that texel; between the four it is their mean.
    params.filter_type = FilterType::Bilinear;
    let t = BitmapTexture::load(&params).unwrap();
    assert_eq!(t.eval_rgb(Vec2::new(0.75, 0.75)), Vec3::ONE);
    assert_eq!(t.eval_rgb(Vec2::new(0.5, 0.5)), Vec3::new(0.5, 0.5, 0.5));
    // Non-finite uv gives NaN (as in Mitsuba), never a panic; huge uv still finds a texel.
    for uv in [Vec2::NAN, Vec2::splat(f32::INFINITY), Vec2::new(f32::NEG_INFINITY, 0.5)] {
        let _ = (t.eval_rgb(uv), t.eval_mono(uv));
    }
    assert!(t.eval_rgb(Vec2::splat(-1e30)).is_finite() && t.eval_rgb(Vec2::splat(7e9)).is_finite());
    // A 1×1 image is padded to 2×2 by repetition (as Mitsuba does).
    let p = write_png(dir.path(), "one.png", 1, 1, image::ColorType::L8, &[128]);
    let t = BitmapTexture::load(&BitmapParams::new(&p)).unwrap();
    assert_eq!((t.data().width(), t.data().height(), t.data().channels()), (2, 2, 1));
    let v = srgb_to_linear(128.0 * (1.0 / 255.0));
    assert_eq!(t.eval_mono(Vec2::new(0.3, 0.9)), v);
    assert_eq!(t.eval_rgb(Vec2::new(0.3, 0.9)), Vec3::splat(v));
    assert_eq!(t.mean(), v);
}

/// 16-bit sources are decoded from sRGB and rounded to half precision; `variant` keeps single precision.
#[test]
fn storage_formats() {
    use image::ImageEncoder as _;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("g16.png");
    let raw: Vec<u8> = [1000u16, 40000, 65535, 7].iter().flat_map(|v| v.to_ne_bytes()).collect();
    image::codecs::png::PngEncoder::new(std::fs::File::create(&p).unwrap())
        .write_image(&raw, 2, 2, image::ExtendedColorType::L16)
        .unwrap();
    let img = read_image(&p).unwrap();
    assert_eq!(img.sample, SampleFormat::U16);
    let lin = srgb_to_linear(40000.0 * (1.0 / 65535.0));
    let auto = BitmapData::from_read_image(&img, false, StorageFormat::Auto, "g16");
    assert_eq!(auto.texel_mono(1, 0), half::f16::from_f32(lin).to_f32());
    assert_ne!(auto.texel_mono(1, 0), lin);
    let full = BitmapData::from_read_image(&img, false, StorageFormat::Variant, "g16");
    assert_eq!(full.texel_mono(1, 0), lin);
    let raw = BitmapData::from_read_image(&img, true, StorageFormat::Variant, "g16");
    assert_eq!(raw.texel_mono(1, 0), 40000.0 * (1.0 / 65535.0));
    let bytes = BitmapData::from_read_image(&img, false, StorageFormat::UInt8, "g16");
    assert_eq!(bytes.texel_mono(1, 0), srgb_to_linear(156.0 * (1.0 / 255.0)));
}

/// One file is read once per cache; textures with their own filters share its texels.
#[test]
fn cache_shares_texels() {
    let Some(path) = common::data_file(&format!("{TEXTURES}/leaf_mask.png")) else { return };
    let mut cache = BitmapCache::new();
    let mut a = BitmapParams::new(&path);
    a.wrap_mode = WrapMode::Clamp;
    let mut b = BitmapParams::new(&path);
    b.filter_type = FilterType::Nearest;
    let (ta, tb) = (cache.texture(&a).unwrap(), cache.texture(&b).unwrap());
    assert!(Arc::ptr_eq(ta.data(), tb.data()));
    b.raw = true;
    let tc = cache.texture(&b).unwrap();
    assert!(!Arc::ptr_eq(ta.data(), tc.data()));
    assert_eq!(cache.len(), 2);
    let e = cache.texture(&BitmapParams::new(path.with_file_name("no_such.png"))).unwrap_err();
    assert!(e.to_string().contains("no_such.png"), "{e}");
    assert_eq!((ta.data().width(), ta.data().height(), ta.data().channels()), (239, 241, 1));
}

#[test]
fn constants_and_names() {
    let c = Texture::Rgb(Vec3::new(0.3, 0.6, 0.9));
    assert_eq!(c.eval_rgb(Vec2::ZERO.into()), Vec3::new(0.3, 0.6, 0.9));
    assert!((c.eval_mono(Vec2::ZERO.into()) - 0.6).abs() < 1e-7 && (c.mean() - 0.6).abs() < 1e-7);
    assert_eq!(Texture::Uniform(0.25).eval_mono(Vec2::ONE.into()), 0.25);
    assert!(!c.is_spatially_varying());
    assert_eq!(FilterType::from_name("trilinear"), None);
    assert_eq!(WrapMode::from_name("mirror"), Some(WrapMode::Mirror));
    assert_eq!(StorageFormat::from_name("fp16"), Some(StorageFormat::Float16));
    // Mirror wrapping repeats the edge texel: ..., 1, 0 | 0, 1, 2, 3 | 3, 2, ...
    let m: Vec<usize> = (-3..7).map(|i| WrapMode::Mirror.wrap(i, 4)).collect();
    assert_eq!(m, [2, 1, 0, 0, 1, 2, 3, 3, 2, 1]);
    let r: Vec<usize> = (-3..7).map(|i| WrapMode::Repeat.wrap(i, 4)).collect();
    assert_eq!(r, [1, 2, 3, 0, 1, 2, 3, 0, 1, 2]);
    assert_eq!(to_uv_from_4x4(Mat4::IDENTITY), Mat3::IDENTITY);
}

/// Values from Mitsuba 3.9.1, `scalar_rgb`: for each case `mi.load_dict({'type': 'bitmap', 'filename': ...,
/// 'filter_type': ..., 'wrap_mode': ...})` (or `'to_uv': mi.ScalarTransform4f(TO_UV_ROWS)`, `'raw': True`, or the
/// checkerboards with `'color0': {'type': 'rgb', 'value': [0.9, 0.5, 0.1]}`, `'color1': ... [0.05, 0.2, 0.7]`,
/// `'to_uv': mi.ScalarTransform4f().scale([4, 3, 1])`), then `t.mean()` and, for each point,
/// `si = dr.zeros(mi.SurfaceInteraction3f); si.uv = mi.Point2f(u, v)`, `t.eval(si)` and `t.eval_1(si)`,
/// printed as `str(np.float32(x))`.
#[allow(clippy::type_complexity)]
const MITSUBA: &[(&str, f32, &[(f32, f32, [f32; 3], f32)])] = &[
    (
        "wood.jpg bilinear repeat",
        0.2792827,
        &[
            (0.5, 0.5, [0.15239577, 0.10869372, 0.0947876], 0.11698429),
            (0.1234, 0.8765, [0.2685235, 0.21922362, 0.1902258], 0.22761554),
            (0.0, 0.0, [0.14805023, 0.10756811, 0.096378505], 0.11536994),
            (0.999, 0.001, [0.18886451, 0.13339652, 0.11984592], 0.14421502),
            (1.3, -0.25, [0.28368664, 0.2254819, 0.20186964], 0.2361563),
            (-0.6, 2.7, [0.3510853, 0.2939258, 0.25516817], 0.30328488),
            (0.0011, 0.5003, [0.19430521, 0.15343152, 0.1461463], 0.16159841),
            (-1.02, -0.01, [0.2869021, 0.24187997, 0.2359004], 0.25102332),
            (3.49, 1.51, [0.2840224, 0.26301757, 0.24696274], 0.266326),
        ],
    ),
    (
        "wood.jpg bilinear mirror",
        0.2792827,
        &[
            (0.5, 0.5, [0.15239577, 0.10869372, 0.0947876], 0.11698429),
            (0.1234, 0.8765, [0.2685235, 0.21922362, 0.1902258], 0.22761554),
            (0.0, 0.0, [0.119538516, 0.07818747, 0.07421361], 0.08669485),
            (0.999, 0.001, [0.18886451, 0.13339652, 0.11984592], 0.14421502),
            (1.3, -0.25, [0.31662813, 0.24958865, 0.222323], 0.26187828),
            (-0.6, 2.7, [0.2828249, 0.23685922, 0.21350427], 0.2449493),
            (0.0011, 0.5003, [0.19430521, 0.15343152, 0.1461463], 0.16159841),
            (-1.02, -0.01, [0.35483035, 0.2578753, 0.21600534], 0.2754731),
            (3.49, 1.51, [0.23862569, 0.18159293, 0.15980133], 0.19214948),
        ],
    ),
    (
        "wood.jpg bilinear clamp",
        0.2792827,
        &[
            (0.5, 0.5, [0.15239577, 0.10869372, 0.0947876], 0.11698429),
            (0.1234, 0.8765, [0.2685235, 0.21922362, 0.1902258], 0.22761554),
            (0.0, 0.0, [0.119538516, 0.07818747, 0.07421361], 0.08669485),
            (0.999, 0.001, [0.18886451, 0.13339652, 0.11984592], 0.14421502),
            (1.3, -0.25, [0.18116423, 0.14702731, 0.1356334], 0.15346496),
            (-0.6, 2.7, [0.107023194, 0.06662596, 0.05612848], 0.07445969),
            (0.0011, 0.5003, [0.19430521, 0.15343152, 0.1461463], 0.16159841),
            (-1.02, -0.01, [0.119538516, 0.07818747, 0.07421361], 0.08669485),
            (3.49, 1.51, [0.18447497, 0.13843167, 0.11953851], 0.14686024),
        ],
    ),
    (
        "wood.jpg nearest repeat",
        0.2792827,
        &[
            (0.5, 0.5, [0.11697078, 0.07036013, 0.06480329], 0.07987183),
            (0.1234, 0.8765, [0.28314865, 0.24228103, 0.20863682], 0.24854432),
            (0.0, 0.0, [0.119538516, 0.07818747, 0.07421361], 0.08669485),
            (0.999, 0.001, [0.19120167, 0.12743777, 0.114435464], 0.14006014),
            (1.3, -0.25, [0.28314865, 0.22322789, 0.19806927], 0.23415563),
            (-0.6, 2.7, [0.35640013, 0.29613817, 0.25818273], 0.30621496),
            (0.0011, 0.5003, [0.19120167, 0.15292619, 0.15292619], 0.16106628),
            (-1.02, -0.01, [0.29177058, 0.2501582, 0.24228103], 0.25843945),
            (3.49, 1.51, [0.28314865, 0.26225057, 0.24620122], 0.26553673),
        ],
    ),
    (
        "wood.jpg nearest mirror",
        0.2792827,
        &[
            (0.5, 0.5, [0.11697078, 0.07036013, 0.06480329], 0.07987183),
            (0.1234, 0.8765, [0.28314865, 0.24228103, 0.20863682], 0.24854432),
            (0.0, 0.0, [0.119538516, 0.07818747, 0.07421361], 0.08669485),
            (0.999, 0.001, [0.19120167, 0.12743777, 0.114435464], 0.14006014),
            (1.3, -0.25, [0.31854674, 0.24620122, 0.21952614], 0.2596619),
            (-0.6, 2.7, [0.2788942, 0.2269658, 0.20507869], 0.23642989),
            (0.0011, 0.5003, [0.19120167, 0.15292619, 0.15292619], 0.16106628),
            (-1.02, -0.01, [0.35640013, 0.2501582, 0.2122307], 0.2700156),
            (3.49, 1.51, [0.24228103, 0.18116423, 0.15896088], 0.1925596),
        ],
    ),
    (
        "wood.jpg nearest clamp",
        0.2792827,
        &[
            (0.5, 0.5, [0.11697078, 0.07036013, 0.06480329], 0.07987183),
            (0.1234, 0.8765, [0.28314865, 0.24228103, 0.20863682], 0.24854432),
            (0.0, 0.0, [0.119538516, 0.07818747, 0.07421361], 0.08669485),
            (0.999, 0.001, [0.19120167, 0.12743777, 0.114435464], 0.14006014),
            (1.3, -0.25, [0.18116423, 0.14702731, 0.1356334], 0.15346496),
            (-0.6, 2.7, [0.107023194, 0.06662596, 0.05612848], 0.07445969),
            (0.0011, 0.5003, [0.19120167, 0.15292619, 0.15292619], 0.16106628),
            (-1.02, -0.01, [0.119538516, 0.07818747, 0.07421361], 0.08669485),
            (3.49, 1.51, [0.18447497, 0.13843168, 0.119538516], 0.14686024),
        ],
    ),
    (
        "leaf_mask.png bilinear repeat",
        0.44393453,
        &[
            (0.5, 0.5, [1.0, 1.0, 1.0], 1.0),
            (0.1234, 0.8765, [0.0, 0.0, 0.0], 0.0),
            (0.0, 0.0, [0.0, 0.0, 0.0], 0.0),
            (0.999, 0.001, [0.0, 0.0, 0.0], 0.0),
            (1.3, -0.25, [1.0, 1.0, 1.0], 1.0),
            (-0.6, 2.7, [1.0, 1.0, 1.0], 1.0),
            (0.0011, 0.5003, [0.7629, 0.7629, 0.7629], 0.7629),
            (-1.02, -0.01, [0.0, 0.0, 0.0], 0.0),
            (3.49, 1.51, [1.0, 1.0, 1.0], 1.0),
        ],
    ),
    (
        "leaf_mask.png bilinear mirror",
        0.44393453,
        &[
            (0.5, 0.5, [1.0, 1.0, 1.0], 1.0),
            (0.1234, 0.8765, [0.0, 0.0, 0.0], 0.0),
            (0.0, 0.0, [0.0, 0.0, 0.0], 0.0),
            (0.999, 0.001, [0.0, 0.0, 0.0], 0.0),
            (1.3, -0.25, [0.0, 0.0, 0.0], 0.0),
            (-0.6, 2.7, [0.0, 0.0, 0.0], 0.0),
            (0.0011, 0.5003, [1.0, 1.0, 1.0], 1.0),
            (-1.02, -0.01, [0.0, 0.0, 0.0], 0.0),
            (3.49, 1.51, [1.0, 1.0, 1.0], 1.0),
        ],
    ),
    (
        "leaf_mask.png bilinear clamp",
        0.44393453,
        &[
            (0.5, 0.5, [1.0, 1.0, 1.0], 1.0),
            (0.1234, 0.8765, [0.0, 0.0, 0.0], 0.0),
            (0.0, 0.0, [0.0, 0.0, 0.0], 0.0),
            (0.999, 0.001, [0.0, 0.0, 0.0], 0.0),
            (1.3, -0.25, [0.0, 0.0, 0.0], 0.0),
            (-0.6, 2.7, [0.0, 0.0, 0.0], 0.0),
            (0.0011, 0.5003, [1.0, 1.0, 1.0], 1.0),
            (-1.02, -0.01, [0.0, 0.0, 0.0], 0.0),
            (3.49, 1.51, [0.0, 0.0, 0.0], 0.0),
        ],
    ),
    (
        "leaf_mask.png nearest repeat",
        0.44393453,
        &[
            (0.5, 0.5, [1.0, 1.0, 1.0], 1.0),
            (0.1234, 0.8765, [0.0, 0.0, 0.0], 0.0),
            (0.0, 0.0, [0.0, 0.0, 0.0], 0.0),
            (0.999, 0.001, [0.0, 0.0, 0.0], 0.0),
            (1.3, -0.25, [1.0, 1.0, 1.0], 1.0),
            (-0.6, 2.7, [1.0, 1.0, 1.0], 1.0),
            (0.0011, 0.5003, [1.0, 1.0, 1.0], 1.0),
            (-1.02, -0.01, [0.0, 0.0, 0.0], 0.0),
            (3.49, 1.51, [1.0, 1.0, 1.0], 1.0),
        ],
    ),
    (
        "leaf_mask.png nearest mirror",
        0.44393453,
        &[
            (0.5, 0.5, [1.0, 1.0, 1.0], 1.0),
            (0.1234, 0.8765, [0.0, 0.0, 0.0], 0.0),
            (0.0, 0.0, [0.0, 0.0, 0.0], 0.0),
            (0.999, 0.001, [0.0, 0.0, 0.0], 0.0),
            (1.3, -0.25, [0.0, 0.0, 0.0], 0.0),
            (-0.6, 2.7, [0.0, 0.0, 0.0], 0.0),
            (0.0011, 0.5003, [1.0, 1.0, 1.0], 1.0),
            (-1.02, -0.01, [0.0, 0.0, 0.0], 0.0),
            (3.49, 1.51, [1.0, 1.0, 1.0], 1.0),
        ],
    ),
    (
        "leaf_mask.png nearest clamp",
        0.44393453,
        &[
            (0.5, 0.5, [1.0, 1.0, 1.0], 1.0),
            (0.1234, 0.8765, [0.0, 0.0, 0.0], 0.0),
            (0.0, 0.0, [0.0, 0.0, 0.0], 0.0),
            (0.999, 0.001, [0.0, 0.0, 0.0], 0.0),
            (1.3, -0.25, [0.0, 0.0, 0.0], 0.0),
            (-0.6, 2.7, [0.0, 0.0, 0.0], 0.0),
            (0.0011, 0.5003, [1.0, 1.0, 1.0], 1.0),
            (-1.02, -0.01, [0.0, 0.0, 0.0], 0.0),
            (3.49, 1.51, [0.0, 0.0, 0.0], 0.0),
        ],
    ),
    (
        "wood.jpg to_uv",
        0.2792827,
        &[
            (0.5, 0.5, [0.23027723, 0.17083812, 0.17730203], 0.1839456),
            (0.1234, 0.8765, [0.34943768, 0.31077084, 0.2898755], 0.31748617),
            (0.0, 0.0, [0.32542711, 0.29908535, 0.28697565], 0.30381352),
            (0.999, 0.001, [0.29019254, 0.23660764, 0.20344092], 0.24561),
            (1.3, -0.25, [0.32105243, 0.2924444, 0.27809912], 0.29749322),
            (-0.6, 2.7, [0.31917444, 0.25546527, 0.23890789], 0.26781943),
            (0.0011, 0.5003, [0.24705452, 0.20028615, 0.17906776], 0.20870112),
            (-1.02, -0.01, [0.374712, 0.34718704, 0.3090962], 0.35029182),
            (3.49, 1.51, [0.31502756, 0.28723297, 0.2265129], 0.28876194),
        ],
    ),
    (
        "wood.jpg raw",
        0.56289315,
        &[
            (0.5, 0.5, [0.42352945, 0.35686278, 0.33529413], 0.36948428),
            (0.1234, 0.8765, [0.5548251, 0.5050168, 0.47294024], 0.51329464),
            (0.0, 0.0, [0.4176471, 0.35588238, 0.33725494], 0.3676736),
            (0.999, 0.001, [0.47177315, 0.40061295, 0.3807267], 0.4143115),
            (1.3, -0.25, [0.56911814, 0.51215726, 0.4865699], 0.5224246),
            (-0.6, 2.7, [0.6270568, 0.5783501, 0.5421149], 0.58609354),
            (0.0011, 0.5003, [0.4768519, 0.4270659, 0.4171865], 0.43694097),
            (-1.02, -0.01, [0.571973, 0.52883697, 0.52288836], 0.5375815),
            (3.49, 1.51, [0.5694179, 0.5497417, 0.53407824], 0.5527958),
        ],
    ),
    (
        "carrot.png",
        0.5635554,
        &[
            (0.5, 0.5, [1.0, 0.31854674, 0.0], 0.44048288),
            (0.1234, 0.8765, [0.5449595, 0.2390954, 0.09611861], 0.29382533),
            (0.0, 0.0, [0.9301107, 0.9301107, 0.9301107], 0.9301107),
            (0.999, 0.001, [0.9301107, 0.9301107, 0.9301107], 0.9301107),
            (1.3, -0.25, [0.875, 0.2787284, 0.0], 0.38542253),
            (-0.6, 2.7, [0.9000006, 0.28669226, 0.0], 0.39643487),
            (0.0011, 0.5003, [0.93011075, 0.93011075, 0.93011075], 0.93011075),
            (-1.02, -0.01, [0.9301107, 0.9301107, 0.9301107], 0.9301107),
            (3.49, 1.51, [1.0, 0.31854674, 0.0], 0.44048288),
        ],
    ),
    (
        "flower.bmp",
        0.2659768,
        &[
            (0.5, 0.5, [0.95606536, 0.56338847, 0.30747688], 0.62843055),
            (0.1234, 0.8765, [0.09943656, 0.15366653, 0.028752532], 0.13311847),
            (0.0, 0.0, [0.19808832, 0.2523157, 0.094576284], 0.22939922),
            (0.999, 0.001, [0.18859243, 0.2379039, 0.0891895], 0.21668422),
            (1.3, -0.25, [0.5249989, 0.56472665, 0.12743714], 0.52471894),
            (-0.6, 2.7, [0.093078844, 0.13898551, 0.027990934], 0.12121213),
            (0.0011, 0.5003, [0.25537288, 0.34353572, 0.100464046], 0.30724382),
            (-1.02, -0.01, [0.690267, 0.39602575, 0.44023532], 0.4617929),
            (3.49, 1.51, [0.9854341, 0.6828311, 0.23072267], 0.71455777),
        ],
    ),
    (
        "museum.exr",
        0.33065107,
        &[
            (0.5, 0.5, [0.30133057, 0.11854553, 0.0542984], 0.15278196),
            (0.1234, 0.8765, [0.102112904, 0.040188007, 0.021692917], 0.052022863),
            (0.0, 0.0, [0.13345873, 0.07700586, 0.037665963], 0.08617263),
            (0.999, 0.001, [0.20162788, 0.11632887, 0.056880996], 0.13017921),
            (1.3, -0.25, [0.12564066, 0.044653244, 0.02023846], 0.060114928),
            (-0.6, 2.7, [0.09427601, 0.033070955, 0.015510486], 0.044820175),
            (0.0011, 0.5003, [0.23774156, 0.12761189, 0.07611845], 0.14731704),
            (-1.02, -0.01, [0.00031590462, 0.00020313263, 0.00013661385], 0.00022231537),
            (3.49, 1.51, [0.19318762, 0.08622388, 0.045614757], 0.106041245),
        ],
    ),
    (
        "checkerboard",
        0.40833333,
        &[
            (0.5, 0.5, [0.9, 0.5, 0.1], 0.31666666),
            (0.1234, 0.8765, [0.05, 0.2, 0.7], 0.5),
            (0.0, 0.0, [0.9, 0.5, 0.1], 0.31666666),
            (0.999, 0.001, [0.05, 0.2, 0.7], 0.5),
            (1.3, -0.25, [0.9, 0.5, 0.1], 0.31666666),
            (-0.6, 2.7, [0.05, 0.2, 0.7], 0.5),
            (0.0011, 0.5003, [0.05, 0.2, 0.7], 0.5),
            (-1.02, -0.01, [0.9, 0.5, 0.1], 0.31666666),
            (3.49, 1.51, [0.9, 0.5, 0.1], 0.31666666),
        ],
    ),
    (
        "checkerboard default",
        0.3,
        &[
            (0.5, 0.5, [0.4, 0.4, 0.4], 0.2),
            (0.1234, 0.8765, [0.2, 0.2, 0.2], 0.4),
            (0.0, 0.0, [0.4, 0.4, 0.4], 0.2),
            (0.999, 0.001, [0.2, 0.2, 0.2], 0.4),
            (1.3, -0.25, [0.2, 0.2, 0.2], 0.4),
            (-0.6, 2.7, [0.2, 0.2, 0.2], 0.4),
            (0.0011, 0.5003, [0.2, 0.2, 0.2], 0.4),
            (-1.02, -0.01, [0.4, 0.4, 0.4], 0.2),
            (3.49, 1.51, [0.2, 0.2, 0.2], 0.4),
        ],
    ),
];

/// `eval_1_grad` is the derivative of the bilinear lookup in `(u, v)`, for every wrap mode, of the value (grey)
/// or the luminance (RGB), and zero for the nearest filter (central differences inside a texel cell, where
/// the lookup is a quadratic along any line, are exact up to rounding). Through a uv transform it is
/// Mitsuba's: the texel-space partials taken back through the transform's 2×2 part and then scaled by the
/// resolution, which is the derivative for square textures (and for transforms that do not mix the axes).
#[test]
fn gradients_are_the_derivatives_of_the_lookup() {
    use image::ImageEncoder as _;
    let dir = tempfile::tempdir().unwrap();
    let mut next = uniform(0x2545_f491_4f6c_dd1d);
    let mut write = |name: &str, w: u32, h: u32, channels: u32| {
        let bytes: Vec<u8> = (0..w * h * channels).map(|_| (next() * 255.0) as u8).collect();
        let color = if channels == 1 { image::ExtendedColorType::L8 } else { image::ExtendedColorType::Rgb8 };
        let p = dir.path().join(name);
        image::codecs::png::PngEncoder::new(std::fs::File::create(&p).unwrap())
            .write_image(&bytes, w, h, color)
            .unwrap();
        (p, Vec2::new(w as f32, h as f32))
    };
    let to_uv = to_uv_from_4x4(Mat4::from_cols_array_2d(&TO_UV_ROWS).transpose());
    let files = [
        (write("grey.png", 5, 4, 1), vec![Mat3::IDENTITY]),
        (write("rgb.png", 3, 6, 3), vec![Mat3::IDENTITY]),
        (write("square.png", 4, 4, 3), vec![Mat3::IDENTITY, to_uv]),
    ];
    let mut checked = 0;
    let mut next = uniform(0x9e37_79b9_7f4a_7c15);
    for ((path, res), transforms) in &files {
        for wrap in [WrapMode::Repeat, WrapMode::Mirror, WrapMode::Clamp] {
            for &m in transforms {
                let mut params = BitmapParams::new(path);
                (params.raw, params.wrap_mode, params.to_uv) = (true, wrap, m);
                let t = BitmapTexture::load(&params).unwrap();
                for _ in 0..200 {
                    let uv = Vec2::new(next() * 1.5 + 0.25, next() * 1.5 + 0.25) * 2.0 - 1.0;
                    // Skip points near a cell edge, where the central difference would straddle two cells.
                    let q = apply(m, uv) * *res - 0.5;
                    let f = q - q.floor();
                    if f.min_element() < 0.01 || f.max_element() > 0.99 {
                        continue;
                    }
                    let e = 1e-4;
                    let du = (t.eval_mono(uv + Vec2::X * e) - t.eval_mono(uv - Vec2::X * e)) / (2.0 * e);
                    let dv = (t.eval_mono(uv + Vec2::Y * e) - t.eval_mono(uv - Vec2::Y * e)) / (2.0 * e);
                    let g = t.eval_1_grad(uv);
                    let tol = 0.02 * (1.0 + g.abs().max_element());
                    assert!(
                        (g.x - du).abs() < tol && (g.y - dv).abs() < tol,
                        "{path:?} {wrap:?} at {uv}: {g} against ({du}, {dv})"
                    );
                    checked += 1;
                }
            }
        }
        let mut params = BitmapParams::new(path);
        params.filter_type = FilterType::Nearest;
        assert_eq!(BitmapTexture::load(&params).unwrap().eval_1_grad(Vec2::new(0.3, 0.6)), Vec2::ZERO);
    }
    assert!(checked > 2000, "only {checked} points checked");
    assert_eq!(Texture::Rgb(Vec3::ONE).eval_1_grad(Vec2::new(0.3, 0.6)), Vec2::ZERO);
}

/// Uniform numbers in [0, 1) from a xorshift generator.
fn uniform(seed: u64) -> impl FnMut() -> f32 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// `(M · (u, v, 1)).xy`.
fn apply(m: Mat3, uv: Vec2) -> Vec2 {
    (m * glam::Vec3::new(uv.x, uv.y, 1.0)).truncate()
}

/// Two triangles sharing an edge, with a colour per vertex, a weight per vertex and a value per face.
fn attributed_mesh() -> Mesh {
    let attribute =
        |name: &str, dim: usize, values: &[f32]| MeshAttribute { name: name.into(), dim, values: values.into() };
    Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::ONE, Vec3::Y],
        indices: vec![[0, 1, 2], [0, 2, 3]],
        attributes: vec![
            attribute("vertex_color", 3, &[1., 0., 0., 0., 1., 0., 0., 0., 1., 0.5, 0.5, 0.5]),
            attribute("vertex_weight", 1, &[0.0, 1.0, 0.5, 0.25]),
            attribute("face_value", 1, &[0.2, 0.8]),
            attribute("face_pair", 2, &[1.0, 2.0, 3.0, 4.0]),
        ],
        ..Default::default()
    }
}

/// At `(mesh, face, bary)`.
fn at(mesh: u32, face: u32, b1: f32, b2: f32) -> TexPoint {
    TexPoint { uv: Vec2::ZERO, on: MeshPoint { mesh, face, bary: Vec2::new(b1, b2) } }
}

#[test]
fn mesh_attributes_are_interpolated_per_vertex_and_constant_per_face() {
    let mesh = attributed_mesh();
    let bound = |name: &str, scale: f32| {
        let mut t = MeshAttributeTexture::new(name.into(), scale);
        // Mesh 1 of the scene has the attributes; mesh 0 does not.
        t.bind(&[&Mesh::default(), &mesh]);
        Texture::MeshAttribute(Box::new(t))
    };
    let color = bound("vertex_color", 1.0);
    // Triangle 1 is vertices 0, 2, 3: at its corners their colours, inside the blend.
    assert_eq!(color.eval_rgb(at(1, 1, 1.0, 0.0)), Vec3::new(0., 0., 1.));
    assert_eq!(color.eval_rgb(at(1, 1, 0.0, 1.0)), Vec3::splat(0.5));
    assert_eq!(color.eval_rgb(at(1, 0, 0.25, 0.5)), Vec3::new(0.25, 0.25, 0.5));
    // A three-value attribute has no one-channel value (Mitsuba's eval_1 gives 0); off the mesh, zero.
    assert_eq!(color.eval_mono(at(1, 0, 0.25, 0.5)), 0.0);
    assert_eq!(color.eval_rgb(at(0, 0, 0.25, 0.5)), Vec3::ZERO);
    assert_eq!(color.eval_rgb(TexPoint::from(Vec2::ZERO)), Vec3::ZERO);
    let weight = bound("vertex_weight", 2.0);
    assert_eq!(weight.eval_mono(at(1, 0, 0.5, 0.5)), 1.5);
    assert_eq!(weight.eval_rgb(at(1, 0, 0.5, 0.5)), Vec3::splat(1.5));
    let value = bound("face_value", 1.0);
    assert_eq!(value.eval_mono(at(1, 1, 0.9, 0.05)), 0.8);
    assert_eq!(value.eval_mono(at(1, 0, 0.0, 0.0)), 0.2);
    assert!((value.mean() - 0.5).abs() < 1e-6);
    assert!(value.is_spatially_varying());
    // Widths other than 1 and 3 read zero, as in Mitsuba.
    let pair = bound("face_pair", 1.0);
    assert_eq!((pair.eval_rgb(at(1, 0, 0.0, 0.0)), pair.eval_mono(at(1, 0, 0.0, 0.0))), (Vec3::ZERO, 0.0));
}
