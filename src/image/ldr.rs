//! PNG, JPEG, BMP and TGA (8 or 16 bits a sample, sRGB-encoded) and Radiance HDR (linear; signature `#?RADIANCE`
//! or Mitsuba's `#?RGBE`, decoded as `m · 2^(e − 136)` like Mitsuba) through the `image` crate. The decoder's header is read first and its size checked before any pixel is decoded.

use super::{ChannelLayout, Encoding, FileFormat, ImageError, ReadImage, ReadLimits, SampleFormat};
use crate::geometry::Vec3;
use crate::render::Image;
use ::image::codecs::hdr::HdrDecoder;
use ::image::{DynamicImage, ImageDecoder, ImageFormat};
use std::io::{BufRead as _, BufReader, Read as _};
use std::path::Path;

/// Bytes a pixel may take in the decoder's own buffer (RGBA, 32-bit float), for its allocation limit.
const DECODER_BYTES_PER_PIXEL: u64 = 16;

fn image_error(path: &Path, format: FileFormat, e: ::image::ImageError) -> ImageError {
    let path = path.to_path_buf();
    match e {
        ::image::ImageError::IoError(source) if source.kind() == std::io::ErrorKind::UnexpectedEof => {
            ImageError::Truncated { path, detail: "the file ends before the image data does".into() }
        }
        ::image::ImageError::IoError(source) => ImageError::Io { path, source },
        ::image::ImageError::Unsupported(u) => ImageError::Unsupported { path, format, detail: u.to_string() },
        ::image::ImageError::Limits(l) => ImageError::Unsupported { path, format, detail: l.to_string() },
        other => {
            let detail = other.to_string();
            let lower = detail.to_ascii_lowercase();
            // Decoders report a short file in their own words.
            if ["eof", "end of file", "unexpected end", "truncated", "not enough data", "no more data"]
                .iter()
                .any(|k| lower.contains(k))
            {
                ImageError::Truncated { path, detail }
            } else {
                ImageError::Corrupt { path, format, detail }
            }
        }
    }
}

pub(super) fn read(path: &Path, format: FileFormat, limits: &ReadLimits) -> Result<ReadImage, ImageError> {
    let io = |source| ImageError::Io { path: path.to_path_buf(), source };
    let mut file = BufReader::new(std::fs::File::open(path).map_err(io)?);
    let mut lim = ::image::Limits::no_limits();
    lim.max_alloc = Some(limits.max_pixels.saturating_mul(DECODER_BYTES_PER_PIXEL).saturating_add(1 << 20));
    let err = |e| image_error(path, format, e);
    if format == FileFormat::Hdr {
        // Mitsuba writes the signature `#?RGBE`, which the decoder does not accept; both name the same format.
        let mut first = Vec::new();
        file.by_ref().take(64).read_until(b'\n', &mut first).map_err(io)?;
        let head: Vec<u8> = if first.starts_with(b"#?RGBE") { b"#?RADIANCE\n".to_vec() } else { first };
        let reader = BufReader::new(std::io::Cursor::new(head).chain(file));
        let mut decoder = HdrDecoder::new(reader).map_err(err)?;
        decoder.set_limits(lim).map_err(err)?;
        return decode(decoder, path, format, limits);
    }
    let mut reader = ::image::ImageReader::new(file);
    reader.set_format(match format {
        FileFormat::Png => ImageFormat::Png,
        FileFormat::Jpeg => ImageFormat::Jpeg,
        FileFormat::Bmp => ImageFormat::Bmp,
        FileFormat::Tga => ImageFormat::Tga,
        FileFormat::Hdr | FileFormat::Exr | FileFormat::Pfm => unreachable!("read elsewhere"),
    });
    reader.limits(lim);
    decode(reader.into_decoder().map_err(err)?, path, format, limits)
}

/// Checks the size the decoder read from the header, then decodes.
fn decode(
    decoder: impl ImageDecoder,
    path: &Path,
    format: FileFormat,
    limits: &ReadLimits,
) -> Result<ReadImage, ImageError> {
    let (w, h) = decoder.dimensions();
    limits.check(path, u64::from(w), u64::from(h), format)?;
    let decoded = DynamicImage::from_decoder(decoder).map_err(|e| image_error(path, format, e))?;
    convert(decoded, format).ok_or_else(|| ImageError::Unsupported {
        path: path.to_path_buf(),
        format,
        detail: "unknown colour type".into(),
    })
}

fn convert(img: DynamicImage, format: FileFormat) -> Option<ReadImage> {
    let (width, height) = (img.width(), img.height());
    let n8 = |v: u8| f32::from(v) * (1.0 / 255.0);
    let n16 = |v: u16| f32::from(v) * (1.0 / 65535.0);
    let (pixels, channels, has_alpha, sample): (Vec<Vec3>, _, _, _) = match img {
        DynamicImage::ImageLuma8(b) => {
            (b.pixels().map(|p| Vec3::splat(n8(p[0]))).collect(), ChannelLayout::Mono, false, SampleFormat::U8)
        }
        DynamicImage::ImageLumaA8(b) => {
            (b.pixels().map(|p| Vec3::splat(n8(p[0]))).collect(), ChannelLayout::Mono, true, SampleFormat::U8)
        }
        DynamicImage::ImageRgb8(b) => (
            b.pixels().map(|p| Vec3::new(n8(p[0]), n8(p[1]), n8(p[2]))).collect(),
            ChannelLayout::Rgb,
            false,
            SampleFormat::U8,
        ),
        DynamicImage::ImageRgba8(b) => (
            b.pixels().map(|p| Vec3::new(n8(p[0]), n8(p[1]), n8(p[2]))).collect(),
            ChannelLayout::Rgb,
            true,
            SampleFormat::U8,
        ),
        DynamicImage::ImageLuma16(b) => {
            (b.pixels().map(|p| Vec3::splat(n16(p[0]))).collect(), ChannelLayout::Mono, false, SampleFormat::U16)
        }
        DynamicImage::ImageLumaA16(b) => {
            (b.pixels().map(|p| Vec3::splat(n16(p[0]))).collect(), ChannelLayout::Mono, true, SampleFormat::U16)
        }
        DynamicImage::ImageRgb16(b) => (
            b.pixels().map(|p| Vec3::new(n16(p[0]), n16(p[1]), n16(p[2]))).collect(),
            ChannelLayout::Rgb,
            false,
            SampleFormat::U16,
        ),
        DynamicImage::ImageRgba16(b) => (
            b.pixels().map(|p| Vec3::new(n16(p[0]), n16(p[1]), n16(p[2]))).collect(),
            ChannelLayout::Rgb,
            true,
            SampleFormat::U16,
        ),
        DynamicImage::ImageRgb32F(b) => {
            (b.pixels().map(|p| Vec3::new(p[0], p[1], p[2])).collect(), ChannelLayout::Rgb, false, SampleFormat::F32)
        }
        DynamicImage::ImageRgba32F(b) => {
            (b.pixels().map(|p| Vec3::new(p[0], p[1], p[2])).collect(), ChannelLayout::Rgb, true, SampleFormat::F32)
        }
        _ => return None,
    };
    let encoding = if sample == SampleFormat::F32 { Encoding::Linear } else { Encoding::Srgb };
    let image = Image { width, height, pixels };
    Some(ReadImage { image, channels, has_alpha, encoding, sample, format, placement: None })
}
