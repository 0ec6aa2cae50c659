//! Reading and writing float images (`raylab::image`): round trips, Mitsuba's reference EXRs, every reader on
//! small generated files, and hostile inputs (errors, never panics or huge allocations).

mod common;

use raylab::geometry::Vec3;
use raylab::image::compare::rgb_to_xyz;
use raylab::image::{
    ChannelLayout, Encoding, FileFormat, ImageError, ReadLimits, SampleFormat, read_image, read_image_with,
    read_linear_image, srgb_to_linear, write_float_image,
};
use raylab::render::Image;
use std::path::{Path, PathBuf};

/// A test image with awkward values: negative, tiny, huge, and a gradient.
fn awkward(w: u32, h: u32) -> Image {
    let pixels = (0..w * h)
        .map(|i| {
            let t = i as f32 / (w * h) as f32;
            match i % 7 {
                0 => Vec3::new(-1.5, 1e-30, 3.0e38),
                1 => Vec3::new(f32::MIN_POSITIVE, 0.0, -0.0),
                _ => Vec3::new(t, 1.0 - t, t * t * 1000.0),
            }
        })
        .collect();
    Image { width: w, height: h, pixels }
}

fn bits(img: &Image) -> Vec<[u32; 3]> {
    img.pixels.iter().map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect()
}

#[test]
fn exr_and_pfm_round_trips_are_exact() {
    let dir = tempfile::tempdir().unwrap();
    let img = awkward(37, 23);
    for name in ["a.exr", "a.pfm", "UPPER.EXR"] {
        let path = dir.path().join(name);
        write_float_image(&path, &img).unwrap();
        let back = read_image(&path).unwrap();
        assert_eq!((back.image.width, back.image.height), (37, 23), "{name}");
        assert_eq!(bits(&back.image), bits(&img), "{name}: values must survive bit for bit");
        assert_eq!(back.encoding, Encoding::Linear);
        assert_eq!(back.channels, ChannelLayout::Rgb);
        assert_eq!(back.sample, SampleFormat::F32);
        assert!(!back.has_alpha);
    }
    // Overwriting replaces the file whole.
    let path = dir.path().join("a.exr");
    write_float_image(&path, &Image::new(2, 2)).unwrap();
    assert_eq!(read_linear_image(&path).unwrap(), Image::new(2, 2));
}

#[test]
fn write_errors_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let img = Image::new(4, 4);
    let e = write_float_image(&dir.path().join("x.png"), &img).unwrap_err();
    assert!(matches!(e, ImageError::UnknownExtension(_)) && e.to_string().contains("x.png"), "{e}");
    let e = write_float_image(&dir.path().join("no/such/x.exr"), &img).unwrap_err();
    assert!(matches!(e, ImageError::NoFolder(_)), "{e}");
    let bad = Image { width: 4, height: 4, pixels: vec![Vec3::ZERO; 3] };
    let e = write_float_image(&dir.path().join("x.pfm"), &bad).unwrap_err();
    assert!(matches!(e, ImageError::InvalidImage { .. }), "{e}");
    assert!(!dir.path().join("x.pfm").exists());
}

/// A PFM written by hand: greyscale, big-endian (positive scale 2, applied), rows bottom to top.
#[test]
fn pfm_greyscale_big_endian_with_scale() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("g.pfm");
    let mut bytes = b"Pf\n2 3\n2.0\n".to_vec();
    for v in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    std::fs::write(&path, bytes).unwrap();
    let r = read_image(&path).unwrap();
    assert_eq!(r.channels, ChannelLayout::Mono);
    assert_eq!((r.image.width, r.image.height), (2, 3));
    // The file's first row is the bottom one; the scale's magnitude multiplies.
    let firsts: Vec<f32> = r.image.pixels.iter().map(|p| p.x).collect();
    assert_eq!(firsts, [10.0, 12.0, 6.0, 8.0, 2.0, 4.0]);
    assert!(r.image.pixels.iter().all(|p| p.x == p.y && p.y == p.z));
}

fn write_exr(
    path: &Path,
    channels: exr::prelude::AnyChannels<exr::prelude::FlatSamples>,
    compression: exr::prelude::Compression,
) {
    use exr::prelude::*;
    let encoding = Encoding { compression, blocks: Blocks::ScanLines, line_order: LineOrder::Increasing };
    let layer = Layer::new((5, 3), LayerAttributes::default(), encoding, channels);
    Image::from_layer(layer).write().to_file(path).unwrap();
}

fn chan(name: &str, samples: exr::prelude::FlatSamples) -> exr::prelude::AnyChannel<exr::prelude::FlatSamples> {
    exr::prelude::AnyChannel::new(name, samples)
}

/// EXR files of every channel layout and sample type the reader accepts, in every lossless compression.
#[test]
fn exr_layouts_sample_types_and_compressions() {
    use exr::prelude::{AnyChannels, Compression, FlatSamples};
    use half::f16;
    let dir = tempfile::tempdir().unwrap();
    let vals: Vec<f32> = (0..15).map(|i| i as f32 * 0.25).collect();
    let halfs: Vec<f16> = vals.iter().map(|&v| f16::from_f32(v)).collect();
    for compression in
        [Compression::Uncompressed, Compression::RLE, Compression::ZIP1, Compression::ZIP16, Compression::PIZ]
    {
        // RGBA half, channel names in a layer ("diffuse.R"), as Mitsuba's classification allows.
        let p = dir.path().join("rgba.exr");
        let rgba = AnyChannels::sort(
            ["diffuse.R", "diffuse.G", "diffuse.B", "diffuse.A"]
                .iter()
                .enumerate()
                .map(|(k, n)| {
                    chan(n, FlatSamples::F16(halfs.iter().map(|v| *v * f16::from_f32(k as f32 + 1.0)).collect()))
                })
                .collect(),
        );
        write_exr(&p, rgba, compression);
        let r = read_image(&p).unwrap();
        assert_eq!(
            (r.sample, r.channels, r.has_alpha),
            (SampleFormat::F16, ChannelLayout::Rgb, true),
            "{compression:?}"
        );
        assert_eq!(r.image.pixels[7], Vec3::new(1.75, 3.5, 5.25), "{compression:?}");
        // Y only, 32-bit float.
        let p = dir.path().join("y.exr");
        write_exr(&p, AnyChannels::sort(vec![chan("Y", FlatSamples::F32(vals.clone()))].into()), compression);
        let r = read_image(&p).unwrap();
        assert_eq!((r.sample, r.channels, r.has_alpha), (SampleFormat::F32, ChannelLayout::Mono, false));
        assert_eq!(r.image.pixels[14], Vec3::splat(3.5));
        // YA, uint (converted by value).
        let p = dir.path().join("ya.exr");
        let ya = vec![chan("y", FlatSamples::U32((0..15).collect())), chan("a", FlatSamples::U32(vec![1; 15]))];
        write_exr(&p, AnyChannels::sort(ya.into()), compression);
        let r = read_image(&p).unwrap();
        assert_eq!((r.sample, r.channels, r.has_alpha), (SampleFormat::U32, ChannelLayout::Mono, true));
        assert_eq!(r.image.pixels[9], Vec3::splat(9.0));
    }
    // Lossy compressions of half data decode (smooth values approximately preserved).
    let smooth: Vec<f32> = (0..15).map(|i| 0.5 + i as f32 * 0.01).collect();
    for compression in [Compression::PXR24, Compression::B44, Compression::B44A] {
        let p = dir.path().join("lossy.exr");
        let rgb = ["R", "G", "B"]
            .iter()
            .map(|n| chan(n, FlatSamples::F16(smooth.iter().map(|&v| f16::from_f32(v)).collect())))
            .collect();
        write_exr(&p, AnyChannels::sort(rgb), compression);
        let r = read_image(&p).unwrap();
        for (i, px) in r.image.pixels.iter().enumerate() {
            assert!((px.x - smooth[i]).abs() <= 0.02, "{compression:?} pixel {i}: {px:?}");
        }
    }
    // Channel sets Mitsuba would not treat as a colour image are refused, naming the channels.
    for names in [&["Z"][..], &["R", "G"], &["R", "G", "B", "Y"], &["depth"]] {
        let p = dir.path().join("bad.exr");
        let chans = names.iter().map(|n| chan(n, FlatSamples::F32(vals.clone()))).collect();
        write_exr(&p, AnyChannels::sort(chans), Compression::ZIP16);
        let e = read_image(&p).unwrap_err();
        assert!(matches!(e, ImageError::ChannelLayout { .. }), "{names:?}: {e}");
        assert!(e.to_string().contains("bad.exr") && e.to_string().contains(names[0]), "{e}");
    }
}

/// 8- and 16-bit formats come back sRGB-encoded with the flag; HDR comes back linear.
#[test]
fn ldr_formats_and_hdr() {
    use image::{ImageEncoder as _, ImageFormat};
    let dir = tempfile::tempdir().unwrap();
    let rgb8: Vec<u8> = (0..4 * 3 * 3).map(|i| (i * 7) as u8).collect();
    for (name, format) in [("a.png", ImageFormat::Png), ("a.bmp", ImageFormat::Bmp), ("a.tga", ImageFormat::Tga)] {
        let path = dir.path().join(name);
        image::save_buffer_with_format(&path, &rgb8, 4, 3, image::ColorType::Rgb8, format).unwrap();
        let r = read_image(&path).unwrap();
        assert_eq!(
            (r.encoding, r.sample, r.channels),
            (Encoding::Srgb, SampleFormat::U8, ChannelLayout::Rgb),
            "{name}"
        );
        // Normalised as Dr.Jit's textures do: times the single-precision 1/255.
        let n8 = |v: f32| v * (1.0 / 255.0);
        assert_eq!(r.image.pixels[5], Vec3::new(n8(105.0), n8(112.0), n8(119.0)), "{name}");
        let lin = read_linear_image(&path).unwrap();
        assert_eq!(lin.pixels[5].x, srgb_to_linear(n8(105.0)), "{name}");
    }
    // 16-bit grey with alpha.
    let path = dir.path().join("g16.png");
    let la16: Vec<u8> = [0u16, 65535, 32768, 65535].iter().flat_map(|v| v.to_ne_bytes()).collect();
    image::codecs::png::PngEncoder::new(std::fs::File::create(&path).unwrap())
        .write_image(&la16, 2, 1, image::ExtendedColorType::La16)
        .unwrap();
    let r = read_image(&path).unwrap();
    assert_eq!((r.sample, r.channels, r.has_alpha), (SampleFormat::U16, ChannelLayout::Mono, true));
    assert_eq!(r.image.pixels[1], Vec3::splat(32768.0 * (1.0 / 65535.0)));
    // Radiance HDR: RGBE keeps about 1 % of precision.
    let path = dir.path().join("a.hdr");
    let hdr: Vec<image::Rgb<f32>> = (0..6).map(|i| image::Rgb([i as f32 * 0.5, 10.0, 0.01])).collect();
    image::codecs::hdr::HdrEncoder::new(std::fs::File::create(&path).unwrap()).encode(&hdr, 3, 2).unwrap();
    let r = read_image(&path).unwrap();
    assert_eq!((r.format, r.encoding, r.sample), (FileFormat::Hdr, Encoding::Linear, SampleFormat::F32));
    assert!(
        (r.image.pixels[5].x - 2.5).abs() < 0.03 && (r.image.pixels[5].y - 10.0).abs() < 0.1,
        "{:?}",
        r.image.pixels[5]
    );
    // Mitsuba writes the signature `#?RGBE`.
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.starts_with(b"#?RADIANCE\n"));
    let mitsuba_style = [&b"#?RGBE\n"[..], &bytes[11..]].concat();
    let p2 = dir.path().join("mitsuba.hdr");
    std::fs::write(&p2, mitsuba_style).unwrap();
    assert_eq!(read_image(&p2).unwrap().image, r.image);
}

/// Mitsuba's reference images: 32-bit float RGB, PIZ; every one reads with sane values, and one matches the
/// values Mitsuba 3.9.1 reads (`np.array(mi.Bitmap(path))`).
#[test]
fn mitsuba_reference_exrs() {
    let Some(scenes) = common::data_file("scenes/mitsuba-data/tests/scenes") else { return };
    let mut files: Vec<PathBuf> = Vec::new();
    for scene in std::fs::read_dir(&scenes).unwrap() {
        let refs = scene.unwrap().path().join("refs");
        if let Ok(rd) = std::fs::read_dir(&refs) {
            files.extend(rd.map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "exr")));
        }
    }
    assert!(files.len() >= 30, "expected Mitsuba's reference images, found {}", files.len());
    for f in &files {
        let r = read_image(f).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (r.format, r.sample, r.channels, r.encoding),
            (FileFormat::Exr, SampleFormat::F32, ChannelLayout::Rgb, Encoding::Linear)
        );
        let img = r.image;
        assert!(
            matches!((img.width, img.height), (48, 48) | (200, 120)),
            "{}: {}x{}",
            f.display(),
            img.width,
            img.height
        );
        assert!(img.pixels.iter().all(|p| p.is_finite()), "{}", f.display());
        if f.to_string_lossy().ends_with("_var.exr") {
            // Mitsuba stores the XYZ variance converted to RGB, which can be negative; back in XYZ it is not
            // (beyond the round-off of the second moment minus the squared mean).
            let xyz_min = img.pixels.iter().flat_map(|&p| rgb_to_xyz(p)).fold(f32::INFINITY, f32::min);
            assert!(xyz_min >= -1e-3, "{}: XYZ variance {xyz_min}", f.display());
        } else {
            assert!(img.pixels.iter().all(|p| p.min_element() >= 0.0), "{}", f.display());
        }
        assert!(img.pixels.iter().any(|p| p.max_element() > 0.0), "{} is black", f.display());
    }
    let dir = scenes.join("bsdf_spheres/refs");
    let img = read_linear_image(&dir.join("test_arealight_ref_rgb.exr")).unwrap();
    assert_eq!(img.get(16, 24), Vec3::new(0.051_113_654, 0.072_331_28, 0.024_620_932));
    let mean: f64 =
        img.pixels.iter().map(|p| f64::from(p.x) + f64::from(p.y) + f64::from(p.z)).sum::<f64>() / (3.0 * 2304.0);
    assert!((mean - 0.021_324_754_605_604_165).abs() < 1e-12, "{mean}");
    let var = read_linear_image(&dir.join("test_arealight_ref_rgb_var.exr")).unwrap();
    assert_eq!(var.get(16, 24), Vec3::new(0.000_627_081_14, 0.002_005_873_5, 0.000_172_800_33));
}

/// Crc32 (ISO-HDLC) of PNG chunks, so a hand-made header is otherwise valid.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

fn png_claiming(width: u32, height: u32) -> Vec<u8> {
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    let mut png = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a, 0, 0, 0, 13];
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
    // A short IDAT and IEND: the decoder reads up to the first IDAT before it reports the size.
    for chunk in [&b"IDAT\x78\x9c\x03\x00\x00\x00\x00\x01"[..], b"IEND"] {
        png.extend_from_slice(&(chunk.len() as u32 - 4).to_be_bytes());
        png.extend_from_slice(chunk);
        png.extend_from_slice(&crc32(chunk).to_be_bytes());
    }
    png
}

/// A 24-bit BMP header (BITMAPINFOHEADER) with no pixel data.
fn bmp_claiming(width: i32, height: i32) -> Vec<u8> {
    let mut b = b"BM".to_vec();
    b.extend_from_slice(&(54u32 + 16).to_le_bytes());
    b.extend_from_slice(&[0; 4]);
    b.extend_from_slice(&54u32.to_le_bytes());
    b.extend_from_slice(&40u32.to_le_bytes());
    b.extend_from_slice(&width.to_le_bytes());
    b.extend_from_slice(&height.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&24u16.to_le_bytes());
    b.extend_from_slice(&[0; 24]);
    b.extend_from_slice(&[0; 16]);
    b
}

/// Replaces the EXR header's data and display windows (box2i: min x, min y, max x, max y).
fn exr_claiming(valid: &[u8], max_x: i32, max_y: i32) -> Vec<u8> {
    let mut bytes = valid.to_vec();
    for name in [&b"dataWindow\0box2i\0"[..], b"displayWindow\0box2i\0"] {
        let at = bytes.windows(name.len()).position(|w| w == name).expect("window attribute") + name.len() + 4;
        bytes[at + 8..at + 12].copy_from_slice(&max_x.to_le_bytes());
        bytes[at + 12..at + 16].copy_from_slice(&max_y.to_le_bytes());
    }
    bytes
}

#[test]
fn hostile_inputs_give_errors() {
    let dir = tempfile::tempdir().unwrap();
    let put = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let msg = |p: &Path| {
        let e = read_image(p).unwrap_err();
        assert!(e.to_string().contains(&*p.to_string_lossy()), "the error must name the file: {e}");
        e
    };
    assert!(matches!(msg(&dir.path().join("missing.exr")), ImageError::Missing(_)));
    assert!(matches!(msg(dir.path()), ImageError::Directory(_)));
    assert!(matches!(msg(Path::new("/dev/zero")), ImageError::NotAFile(_)));
    assert!(matches!(msg(&put("empty.png", b"")), ImageError::NotAnImage { .. }));
    assert!(matches!(msg(&put("text.png", b"hello, world\n")), ImageError::NotAnImage { .. }));

    // Headers claiming 10⁹ pixels are refused before decoding.
    for (name, bytes) in [
        ("huge.pfm", b"PF\n40000 25000\n-1\n".to_vec()),
        ("huge.png", png_claiming(40_000, 25_000)),
        ("huge2.pfm", b"Pf\n18446744073709551615 18446744073709551615\n-1\n".to_vec()),
        ("huge.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 25000 +X 40000\n\x02\x02".to_vec()),
        ("huge.bmp", bmp_claiming(40_000, 25_000)),
    ] {
        let e = msg(&put(name, &bytes));
        assert!(matches!(e, ImageError::TooLarge { .. }), "{name}: {e}");
    }
    let valid = {
        let p = dir.path().join("valid.exr");
        write_float_image(&p, &awkward(8, 8)).unwrap();
        std::fs::read(&p).unwrap()
    };
    let e = msg(&put("huge.exr", &exr_claiming(&valid, 39_999, 24_999)));
    assert!(matches!(e, ImageError::TooLarge { width: 40_000, height: 25_000, .. }), "{e}");
    // A caller-given budget.
    let p = put("small.exr", &valid);
    let e = read_image_with(&p, &ReadLimits { max_pixels: 63 }).unwrap_err();
    assert!(matches!(e, ImageError::TooLarge { .. }), "{e}");
    assert!(read_image_with(&p, &ReadLimits::from_byte_budget(64 * 16)).is_ok());

    // Truncated files: every prefix is an error, none panics.
    let png = {
        let p = dir.path().join("valid.png");
        image::save_buffer(&p, &[200u8; 16 * 16 * 3], 16, 16, image::ColorType::Rgb8).unwrap();
        std::fs::read(&p).unwrap()
    };
    let pfm = {
        let p = dir.path().join("valid.pfm");
        write_float_image(&p, &awkward(8, 8)).unwrap();
        std::fs::read(&p).unwrap()
    };
    for (name, bytes) in [("cut.exr", &valid), ("cut.png", &png), ("cut.pfm", &pfm)] {
        for len in (1..bytes.len()).step_by(7) {
            let e = msg(&put(name, &bytes[..len]));
            assert!(
                matches!(e, ImageError::Truncated { .. } | ImageError::Corrupt { .. } | ImageError::NotAnImage { .. }),
                "{name} cut at {len}: {e}"
            );
        }
    }
    let e = msg(&put("cut.exr", &valid[..valid.len() - 10]));
    assert!(matches!(e, ImageError::Truncated { .. }), "{e}");
    let e = msg(&put("cut.pfm", &pfm[..pfm.len() - 1]));
    assert!(matches!(e, ImageError::Truncated { .. }), "{e}");

    // Garbage after a valid signature.
    let mut junk = valid[..8].to_vec();
    junk.extend((0..2000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8));
    assert!(read_image(&put("junk.exr", &junk)).is_err());
    let mut junk = png[..8].to_vec();
    junk.extend((0..2000u32).map(|i| (i.wrapping_mul(2_246_822_519) >> 24) as u8));
    assert!(read_image(&put("junk.png", &junk)).is_err());
    for bad in [&b"PF\n-3 4\n-1\n"[..], b"PF\n3 4\n0\n", b"PF\n3 4\nnan\n", b"PF\n0 4\n-1\n", b"PF\n3 x\n-1\n"] {
        let e = msg(&put("bad.pfm", bad));
        assert!(matches!(e, ImageError::Corrupt { .. }), "{e}");
    }
}
