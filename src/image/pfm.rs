//! Portable float map: `PF` (RGB) or `Pf` (grey), width, height and a scale whose sign gives the byte order
//! (negative: little-endian), each separated by white space, one white-space byte, then 32-bit floats with the
//! rows stored bottom to top.

use super::{ChannelLayout, Encoding, FileFormat, ImageError, ReadImage, ReadLimits, SampleFormat};
use crate::geometry::Vec3;
use crate::render::Image;
use std::io::{BufReader, Read};
use std::path::Path;

/// The header is a few short tokens; anything longer is not a PFM header.
const MAX_TOKEN: usize = 32;

fn corrupt(path: &Path, detail: impl Into<String>) -> ImageError {
    ImageError::Corrupt { path: path.to_path_buf(), format: FileFormat::Pfm, detail: detail.into() }
}

/// Reads one white-space-delimited token and the single white-space byte that ends it.
fn token(r: &mut impl Read, path: &Path, what: &str) -> Result<String, ImageError> {
    let mut out = Vec::new();
    let mut byte = [0u8];
    loop {
        let n = r.read(&mut byte).map_err(|source| ImageError::Io { path: path.to_path_buf(), source })?;
        if n == 0 {
            return Err(ImageError::Truncated {
                path: path.to_path_buf(),
                detail: format!("the header ends before its {what}"),
            });
        }
        if byte[0].is_ascii_whitespace() {
            if out.is_empty() {
                continue;
            }
            break;
        }
        out.push(byte[0]);
        if out.len() > MAX_TOKEN {
            return Err(corrupt(path, format!("the {what} is not a number")));
        }
    }
    String::from_utf8(out).map_err(|_| corrupt(path, format!("the {what} is not a number")))
}

pub(super) fn read(path: &Path, file_len: u64, limits: &ReadLimits) -> Result<ReadImage, ImageError> {
    let io = |source| ImageError::Io { path: path.to_path_buf(), source };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut counted = CountingReader { inner: BufReader::new(file), count: 0 };
    let r = &mut counted;
    let magic = token(r, path, "signature")?;
    let mono = match magic.as_str() {
        "PF" => false,
        "Pf" => true,
        _ => return Err(corrupt(path, format!("signature '{magic}' is neither PF nor Pf"))),
    };
    let dim = |s: String, what: &str| {
        s.parse::<u64>().map_err(|_| corrupt(path, format!("{what} '{s}' is not a whole number")))
    };
    let width = dim(token(r, path, "width")?, "width")?;
    let height = dim(token(r, path, "height")?, "height")?;
    let scale_text = token(r, path, "scale")?;
    let scale: f32 = scale_text.parse().map_err(|_| corrupt(path, format!("scale '{scale_text}' is not a number")))?;
    if !scale.is_finite() || scale == 0.0 {
        return Err(corrupt(path, format!("scale '{scale_text}' must be a finite non-zero number")));
    }
    limits.check(path, width, height, FileFormat::Pfm)?;
    let channels = if mono { 1 } else { 3 };
    let data_len = width * height * channels * 4;
    let available = file_len.saturating_sub(counted.count);
    if available < data_len {
        return Err(ImageError::Truncated {
            path: path.to_path_buf(),
            detail: format!("{width} x {height} pixels need {data_len} bytes of data, the file has {available}"),
        });
    }
    let mut bytes = vec![0u8; data_len as usize];
    counted.read_exact(&mut bytes).map_err(|e| match e.kind() {
        std::io::ErrorKind::UnexpectedEof => ImageError::Truncated {
            path: path.to_path_buf(),
            detail: format!("{width} x {height} pixels need {data_len} bytes of data"),
        },
        _ => io(e),
    })?;
    let little = scale < 0.0;
    let s = scale.abs();
    let value = |i: usize| {
        let b = [bytes[4 * i], bytes[4 * i + 1], bytes[4 * i + 2], bytes[4 * i + 3]];
        let v = if little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) };
        if s == 1.0 { v } else { v * s }
    };
    let (w, h) = (width as usize, height as usize);
    let mut pixels = Vec::with_capacity(w * h);
    for y in 0..h {
        // File rows run bottom to top.
        let row = (h - 1 - y) * w;
        for x in 0..w {
            let i = (row + x) * channels as usize;
            pixels.push(if mono { Vec3::splat(value(i)) } else { Vec3::new(value(i), value(i + 1), value(i + 2)) });
        }
    }
    Ok(ReadImage {
        image: Image { width: width as u32, height: height as u32, pixels },
        channels: if mono { ChannelLayout::Mono } else { ChannelLayout::Rgb },
        has_alpha: false,
        encoding: Encoding::Linear,
        sample: SampleFormat::F32,
        format: FileFormat::Pfm,
        placement: None,
    })
}

struct CountingReader<R> {
    inner: R,
    count: u64,
}

impl<R: Read> Read for CountingReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.count += n as u64;
        Ok(n)
    }
}

/// The image as the bytes of a little-endian RGB PFM file.
pub(super) fn encode(image: &Image) -> Vec<u8> {
    let header = format!("PF\n{} {}\n-1\n", image.width, image.height);
    let mut bytes = Vec::with_capacity(header.len() + image.pixels.len() * 12);
    bytes.extend_from_slice(header.as_bytes());
    let w = image.width as usize;
    for row in image.pixels.chunks_exact(w.max(1)).rev() {
        for p in row {
            for v in [p.x, p.y, p.z] {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    bytes
}
