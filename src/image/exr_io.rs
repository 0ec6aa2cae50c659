//! OpenEXR through the `exr` crate: the first layer's RGB[A] or Y[A] channels, any sample type and any
//! compression the crate decodes (none, RLE, ZIP, ZIPS, PIZ, PXR24, B44, B44A, DWAA, DWAB); written as 32-bit
//! float R, G, B with PIZ compression (lossless), as Mitsuba's reference images are.

use super::{ChannelLayout, Encoding, FileFormat, ImageError, Placement, ReadImage, ReadLimits, SampleFormat};
use crate::geometry::Vec3;
use crate::render::Image;
use exr::prelude::{self as x, ReadChannels as _, ReadLayers as _, WritableImage as _};
use std::io::{BufReader, Seek, SeekFrom};
use std::path::Path;

/// Mitsuba's channel classes: the name after the last `.`, lower-cased.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Class {
    R,
    G,
    B,
    Y,
    A,
    Other,
}

fn class_of(name: &str) -> Class {
    let suffix = name.rsplit('.').next().unwrap_or(name);
    match suffix.to_ascii_lowercase().as_str() {
        "r" => Class::R,
        "g" => Class::G,
        "b" => Class::B,
        "y" => Class::Y,
        "a" => Class::A,
        _ => Class::Other,
    }
}

fn exr_error(path: &Path, e: exr::error::Error) -> ImageError {
    let path = path.to_path_buf();
    match e {
        exr::error::Error::NotSupported(m) => {
            ImageError::Unsupported { path, format: FileFormat::Exr, detail: m.into() }
        }
        // The crate reports every unexpected end of input as this message.
        exr::error::Error::Invalid(m) if m.contains("missing bytes") => {
            ImageError::Truncated { path, detail: format!("{m} (the file ends early)") }
        }
        exr::error::Error::Invalid(m) => ImageError::Corrupt { path, format: FileFormat::Exr, detail: m.into() },
        exr::error::Error::Io(source) => ImageError::Io { path, source },
        exr::error::Error::Aborted => {
            ImageError::Corrupt { path, format: FileFormat::Exr, detail: "reading aborted".into() }
        }
    }
}

/// Indices of the colour channels (R, G, B or Y) and whether there is an alpha channel. A file with channels
/// named exactly `R`, `G` and `B` (and perhaps `A`) beside channels of named layers (`nn.X`: output variables,
/// as Mitsuba's `aov` integrator and raylab write them) is read as those three.
fn layout(path: &Path, names: &[String]) -> Result<(Vec<usize>, ChannelLayout, bool), ImageError> {
    let exact = |c: &str| names.iter().position(|n| n == c);
    let layered = |n: &String| ["R", "G", "B", "A"].contains(&n.as_str()) || n.contains('.');
    if let (Some(r), Some(g), Some(b)) = (exact("R"), exact("G"), exact("B"))
        && names.iter().all(layered)
        && names.iter().any(|n| n.contains('.'))
    {
        return Ok((vec![r, g, b], ChannelLayout::Rgb, exact("A").is_some()));
    }
    let classes: Vec<Class> = names.iter().map(|n| class_of(n)).collect();
    let find = |c: Class| classes.iter().position(|&k| k == c);
    let count = |c: Class| classes.iter().filter(|&&k| k == c).count();
    let has_alpha = count(Class::A) == 1;
    let extra = usize::from(has_alpha);
    let rgb = [Class::R, Class::G, Class::B].iter().all(|&c| count(c) == 1);
    if rgb && names.len() == 3 + extra {
        let idx = [Class::R, Class::G, Class::B].iter().filter_map(|&c| find(c)).collect();
        return Ok((idx, ChannelLayout::Rgb, has_alpha));
    }
    if count(Class::Y) == 1 && names.len() == 1 + extra {
        return Ok((find(Class::Y).into_iter().collect(), ChannelLayout::Mono, has_alpha));
    }
    Err(ImageError::ChannelLayout { path: path.to_path_buf(), channels: names.join(", ") })
}

pub(super) fn read(path: &Path, limits: &ReadLimits) -> Result<ReadImage, ImageError> {
    let io = |source| ImageError::Io { path: path.to_path_buf(), source };
    let mut reader = BufReader::new(std::fs::File::open(path).map_err(io)?);
    // The headers first, so that a huge size is refused before any pixel is allocated.
    let meta = exr::meta::MetaData::read_from_buffered(&mut reader, false).map_err(|e| exr_error(path, e))?;
    let Some(header) = meta.headers.iter().find(|h| !h.deep) else {
        return Err(ImageError::Unsupported {
            path: path.to_path_buf(),
            format: FileFormat::Exr,
            detail: "only deep-data layers".into(),
        });
    };
    for h in &meta.headers {
        limits.check(path, h.layer_size.0 as u64, h.layer_size.1 as u64, FileFormat::Exr)?;
    }
    let placement = placement(path, header, limits)?;
    let names: Vec<String> = header.channels.list.iter().map(|c| c.name.to_string()).collect();
    let (colour, channels, has_alpha) = layout(path, &names)?;
    if let Some(c) = header.channels.list.iter().find(|c| c.sampling != x::Vec2(1, 1)) {
        return Err(ImageError::Unsupported {
            path: path.to_path_buf(),
            format: FileFormat::Exr,
            detail: format!("channel '{}' is subsampled", c.name),
        });
    }
    reader.seek(SeekFrom::Start(0)).map_err(io)?;
    let image = x::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(reader)
        .map_err(|e| exr_error(path, e))?;
    let layer = image.layer_data;
    let (w, h) = (layer.size.0, layer.size.1);
    let list = &layer.channel_data.list;
    // The crate sorts channels by name; find ours again by name.
    let pick = |i: usize| list.iter().find(|c| c.name.to_string() == names[i]);
    let chans: Vec<&x::AnyChannel<x::FlatSamples>> = colour.iter().filter_map(|&i| pick(i)).collect();
    if chans.len() != colour.len() || chans.iter().any(|c| c.sample_data.len() != w * h) {
        return Err(ImageError::Corrupt {
            path: path.to_path_buf(),
            format: FileFormat::Exr,
            detail: "the decoded channels do not match the header".into(),
        });
    }
    let sample = match &chans[0].sample_data {
        x::FlatSamples::F16(_) => SampleFormat::F16,
        x::FlatSamples::F32(_) => SampleFormat::F32,
        x::FlatSamples::U32(_) => SampleFormat::U32,
    };
    let value = |c: &x::AnyChannel<x::FlatSamples>, i: usize| match &c.sample_data {
        x::FlatSamples::F16(v) => v[i].to_f32(),
        x::FlatSamples::F32(v) => v[i],
        x::FlatSamples::U32(v) => v[i] as f32,
    };
    let pixels = (0..w * h)
        .map(|i| match chans.as_slice() {
            [y] => Vec3::splat(value(y, i)),
            [r, g, b] => Vec3::new(value(r, i), value(g, i), value(b, i)),
            _ => Vec3::ZERO,
        })
        .collect();
    let image = Image { width: w as u32, height: h as u32, pixels };
    Ok(ReadImage { image, channels, has_alpha, encoding: Encoding::Linear, sample, format: FileFormat::Exr, placement })
}

/// The layer's data window within the display window, unless it is all of it: `None` for a whole image, an error
/// for a data window that does not lie within the display window, or a display window past the limits.
fn placement(path: &Path, h: &exr::meta::header::Header, limits: &ReadLimits) -> Result<Option<Placement>, ImageError> {
    let display = h.shared_attributes.display_window;
    let at = h.own_attributes.layer_position;
    let (size, full) = (h.layer_size, display.size);
    if at == display.position && size == full {
        return Ok(None);
    }
    limits.check(path, full.0 as u64, full.1 as u64, FileFormat::Exr)?;
    let (dx, dy) = (i64::from(at.0) - i64::from(display.position.0), i64::from(at.1) - i64::from(display.position.1));
    let inside = |d: i64, len: usize, whole: usize| d >= 0 && d as u64 + len as u64 <= whole as u64;
    if !(inside(dx, size.0, full.0) && inside(dy, size.1, full.1)) {
        return Err(ImageError::Corrupt {
            path: path.to_path_buf(),
            format: FileFormat::Exr,
            detail: format!(
                "the data window {}x{} at ({}, {}) is not inside the display window {}x{} at ({}, {})",
                size.0, size.1, at.0, at.1, full.0, full.1, display.position.0, display.position.1
            ),
        });
    }
    Ok(Some(Placement { x: dx as u32, y: dy as u32, full_width: full.0 as u32, full_height: full.1 as u32 }))
}

/// The image as the bytes of a 32-bit float RGB EXR file (PIZ-compressed scan lines); with `placement`, its data
/// window lies there in a display window of the larger image's size.
pub(super) fn encode(image: &Image, placement: Option<Placement>) -> Result<Vec<u8>, String> {
    encode_channels(image, &[], placement)
}

/// [`encode`] with more channels: R, G and B from `image`, then each of `extra` (a name and one value per
/// pixel), all 32-bit float.
pub(super) fn encode_channels(
    image: &Image,
    extra: &[(String, Vec<f32>)],
    placement: Option<Placement>,
) -> Result<Vec<u8>, String> {
    let (w, h) = (image.width as usize, image.height as usize);
    let plane = |f: fn(&Vec3) -> f32| x::FlatSamples::F32(image.pixels.iter().map(f).collect());
    let mut list: Vec<x::AnyChannel<x::FlatSamples>> = vec![
        x::AnyChannel::new("R", plane(|c| c.x)),
        x::AnyChannel::new("G", plane(|c| c.y)),
        x::AnyChannel::new("B", plane(|c| c.z)),
    ];
    for (name, values) in extra {
        if values.len() != w * h {
            return Err(format!("channel {name} has {} values for {w} x {h} pixels", values.len()));
        }
        list.push(x::AnyChannel::new(name.as_str(), x::FlatSamples::F32(values.clone())));
    }
    let channels = x::AnyChannels::sort(x::SmallVec::from_vec(list));
    let encoding = x::Encoding {
        compression: x::Compression::PIZ,
        blocks: x::Blocks::ScanLines,
        line_order: x::LineOrder::Increasing,
    };
    let mut layer = x::Layer::new((w, h), x::LayerAttributes::default(), encoding, channels);
    let display = match placement {
        Some(p) => {
            layer.attributes.layer_position = x::Vec2(to_i32(p.x)?, to_i32(p.y)?);
            x::IntegerBounds::new((0, 0), (p.full_width as usize, p.full_height as usize))
        }
        None => x::IntegerBounds::new((0, 0), (w, h)),
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    x::Image::new(x::ImageAttributes::new(display), layer)
        .write()
        .to_buffered(&mut bytes)
        .map_err(|e| e.to_string())?;
    Ok(bytes.into_inner())
}

fn to_i32(v: u32) -> Result<i32, String> {
    i32::try_from(v).map_err(|_| format!("position {v} is past OpenEXR's range"))
}
