//! Float images on disk: reading OpenEXR, PFM, Radiance HDR and 8/16-bit PNG, JPEG, BMP and TGA into a
//! [`crate::render::Image`], writing `.exr` and `.pfm`, and ([`compare`]) Mitsuba 3's statistical render test.
//!
//! Reading follows Mitsuba 3's `Bitmap` loader where it matters to a renderer:
//! - the format is recognised by the file's first bytes (TGA, which has none, by its `.tga` extension);
//! - float formats (EXR, PFM, HDR) are linear; 8- and 16-bit formats are sRGB-encoded and come back
//!   *encoded*, values in `[0, 1]`, with [`Encoding::Srgb`], for the texture layer to linearise
//!   ([`srgb_to_linear`], [`ReadImage::into_linear`]);
//! - alpha is read but dropped (Mitsuba's textures drop it too); a grey image is stored as `(y, y, y)` with
//!   [`ChannelLayout::Mono`];
//! - EXR channels are classified by the name after the last `.`, case-insensitively: exactly R, G, B (and A) or
//!   exactly Y (and A); any other set of channels is an [`ImageError::ChannelLayout`]. EXR `uint` samples are
//!   converted by value, as Mitsuba does, not normalised. Chromaticities attributes are not applied: every
//!   image is taken to be linear Rec. 709 / sRGB primaries;
//! - PFM rows are stored bottom to top and are flipped; the header's scale is applied by its absolute value
//!   (as Mitsuba does) and its sign gives the byte order.
//!
//! Every error names the file and what was wrong; no input makes the reader panic, and the header's width ×
//! height is checked against [`ReadLimits`] before any pixel buffer is allocated.

pub mod assemble;
pub mod compare;
mod exr_io;
mod ldr;
mod pfm;
mod write;

pub use write::{FloatFormat, write_exr_channels, write_float_image, write_float_image_at};

use crate::geometry::Vec3;
use crate::render::Image;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Why an image could not be read or written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The file does not exist.
    #[error("image file '{0}' does not exist")]
    Missing(PathBuf),
    /// The path is a directory.
    #[error("'{0}' is a directory, not an image file")]
    Directory(PathBuf),
    /// The path is a device, socket or pipe rather than a regular file.
    #[error("'{0}' is not a regular file")]
    NotAFile(PathBuf),
    /// An I/O error while reading.
    #[error("cannot read '{path}': {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The file ends before the data its header announces.
    #[error("'{path}' is truncated: {detail}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// What was missing.
        detail: String,
    },
    /// The file is not in any image format this reader knows.
    #[error("'{path}' is not an image: {detail}")]
    NotAnImage {
        /// The file.
        path: PathBuf,
        /// What was found instead.
        detail: String,
    },
    /// The file starts as an image of a known format but its contents are invalid.
    #[error("'{path}' is not a valid {format} file: {detail}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The format it claims to be.
        format: FileFormat,
        /// What is wrong.
        detail: String,
    },
    /// A valid file using a feature this reader does not support.
    #[error("'{path}': unsupported {format} file: {detail}")]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// Its format.
        format: FileFormat,
        /// The feature.
        detail: String,
    },
    /// The image's channels are not RGB, RGBA, Y or YA.
    #[error("'{path}' has the channels {channels}: expected R, G, B (and A) or Y (and A)")]
    ChannelLayout {
        /// The file.
        path: PathBuf,
        /// The channel names found.
        channels: String,
    },
    /// The header announces more pixels than the limit.
    #[error("'{path}' is {width} x {height} pixels, more than the limit of {limit} pixels")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Width from the header.
        width: u64,
        /// Height from the header.
        height: u64,
        /// The limit in force.
        limit: u64,
    },
    /// The output file name's extension is not `.exr` or `.pfm`.
    #[error("unknown float image format for '{0}': use a .exr or .pfm file name")]
    UnknownExtension(PathBuf),
    /// The output folder does not exist.
    #[error("output folder '{0}' does not exist")]
    NoFolder(PathBuf),
    /// The image to write is inconsistent (pixel count differs from width × height) or empty.
    #[error("cannot write '{path}': {detail}")]
    InvalidImage {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// Encoding or writing failed.
    #[error("cannot write '{path}': {detail}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Cause.
        detail: String,
    },
}

impl ImageError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Self::Missing(p)
            | Self::Directory(p)
            | Self::NotAFile(p)
            | Self::UnknownExtension(p)
            | Self::NoFolder(p) => p,
            Self::Io { path, .. }
            | Self::Truncated { path, .. }
            | Self::NotAnImage { path, .. }
            | Self::Corrupt { path, .. }
            | Self::Unsupported { path, .. }
            | Self::ChannelLayout { path, .. }
            | Self::TooLarge { path, .. }
            | Self::InvalidImage { path, .. }
            | Self::Write { path, .. } => path,
        }
    }
}

/// Image file formats the reader knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileFormat {
    /// OpenEXR.
    Exr,
    /// Portable float map.
    Pfm,
    /// Radiance RGBE (`.hdr`).
    Hdr,
    /// PNG.
    Png,
    /// JPEG.
    Jpeg,
    /// Windows bitmap.
    Bmp,
    /// Truevision TGA.
    Tga,
}

impl std::fmt::Display for FileFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Exr => "OpenEXR",
            Self::Pfm => "PFM",
            Self::Hdr => "Radiance HDR",
            Self::Png => "PNG",
            Self::Jpeg => "JPEG",
            Self::Bmp => "BMP",
            Self::Tga => "TGA",
        })
    }
}

/// How the stored values encode light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Linear values (EXR, PFM, HDR).
    Linear,
    /// sRGB-encoded values in `[0, 1]` (8- and 16-bit formats): decode with [`srgb_to_linear`].
    Srgb,
}

/// The colour channels of the source file (alpha not counted).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChannelLayout {
    /// One grey channel (`Y`); the [`Image`] holds `(y, y, y)`.
    Mono,
    /// Red, green and blue.
    Rgb,
}

/// The sample type stored in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleFormat {
    /// 8-bit unsigned integer, normalised by 255.
    U8,
    /// 16-bit unsigned integer, normalised by 65535.
    U16,
    /// IEEE half float.
    F16,
    /// IEEE single float (also RGBE, which decodes to it).
    F32,
    /// 32-bit unsigned integer, converted by value.
    U32,
}

/// Where an image lies in a larger one: a window of a render (`--crop`), as an OpenEXR file records it (its data
/// window inside its display window).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placement {
    /// Column of the image's left edge in the larger one.
    pub x: u32,
    /// Row of its top edge.
    pub y: u32,
    /// Width of the larger image.
    pub full_width: u32,
    /// Height of the larger image.
    pub full_height: u32,
}

/// An image as read from a file, with what the texture layer needs to know about its encoding.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadImage {
    /// The pixels as stored: linear for [`Encoding::Linear`], sRGB-encoded in `[0, 1]` for
    /// [`Encoding::Srgb`]. Row-major, top row first.
    pub image: Image,
    /// The file's colour channels.
    pub channels: ChannelLayout,
    /// Whether the file had an alpha channel (which is dropped).
    pub has_alpha: bool,
    /// Whether the values are linear or sRGB-encoded.
    pub encoding: Encoding,
    /// The file's sample type.
    pub sample: SampleFormat,
    /// The file's format.
    pub format: FileFormat,
    /// Where the image lies in a larger one, for an OpenEXR file whose data window is not its whole display
    /// window; `None` otherwise.
    pub placement: Option<Placement>,
}

impl ReadImage {
    /// The image in linear RGB: sRGB-encoded values decoded with [`srgb_to_linear`], linear ones unchanged.
    pub fn into_linear(self) -> Image {
        let mut image = self.image;
        if self.encoding == Encoding::Srgb {
            for p in &mut image.pixels {
                *p = Vec3::new(srgb_to_linear(p.x), srgb_to_linear(p.y), srgb_to_linear(p.z));
            }
        }
        image
    }
}

/// The inverse of the sRGB transfer function (IEC 61966-2-1), in double precision and rounded once to
/// `f32` (Mitsuba's textures use Dr.Jit's rational fit of it, which is within about 2·10⁻⁶ relative).
#[inline]
pub fn srgb_to_linear(x: f32) -> f32 {
    let x = f64::from(x);
    let y = if x <= 0.04045 { x / 12.92 } else { ((x + 0.055) / 1.055).powf(2.4) };
    y as f32
}

/// Limits on what the reader will decode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadLimits {
    /// Largest width × height accepted; larger headers are refused before decoding.
    pub max_pixels: u64,
}

impl ReadLimits {
    /// 2²⁸ pixels (a 16384² image): 4 GiB as an [`Image`] (16 bytes a pixel).
    pub const DEFAULT_MAX_PIXELS: u64 = 1 << 28;

    /// The limit that keeps the decoded [`Image`] (16 bytes a pixel) within `bytes`.
    pub fn from_byte_budget(bytes: u64) -> Self {
        Self { max_pixels: bytes / std::mem::size_of::<Vec3>() as u64 }
    }

    fn check(&self, path: &Path, width: u64, height: u64, format: FileFormat) -> Result<(), ImageError> {
        if width == 0 || height == 0 {
            return Err(ImageError::Corrupt {
                path: path.to_path_buf(),
                format,
                detail: format!("the header gives an empty size {width} x {height}"),
            });
        }
        if width.saturating_mul(height) > self.max_pixels {
            return Err(ImageError::TooLarge { path: path.to_path_buf(), width, height, limit: self.max_pixels });
        }
        Ok(())
    }
}

impl Default for ReadLimits {
    fn default() -> Self {
        Self { max_pixels: Self::DEFAULT_MAX_PIXELS }
    }
}

/// Reads an image with the default [`ReadLimits`].
pub fn read_image(path: &Path) -> Result<ReadImage, ImageError> {
    read_image_with(path, &ReadLimits::default())
}

/// Reads an image and returns it in linear RGB (sRGB-encoded formats decoded), default limits.
pub fn read_linear_image(path: &Path) -> Result<Image, ImageError> {
    read_image(path).map(ReadImage::into_linear)
}

/// Reads an image of any supported format, refusing headers over `limits`.
pub fn read_image_with(path: &Path, limits: &ReadLimits) -> Result<ReadImage, ImageError> {
    let io = |source| ImageError::Io { path: path.to_path_buf(), source };
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(ImageError::Missing(path.to_path_buf())),
        Err(e) => return Err(io(e)),
    };
    if meta.is_dir() {
        return Err(ImageError::Directory(path.to_path_buf()));
    }
    if !meta.is_file() {
        return Err(ImageError::NotAFile(path.to_path_buf()));
    }
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut magic = [0u8; 16];
    let n = read_up_to(&mut file, &mut magic).map_err(io)?;
    let format = sniff(&magic[..n], path).ok_or_else(|| ImageError::NotAnImage {
        path: path.to_path_buf(),
        detail: if n == 0 {
            "the file is empty".into()
        } else {
            format!(
                "unrecognised first bytes {} (expected EXR, PFM, HDR, PNG, JPEG, BMP or TGA)",
                hex(&magic[..n.min(8)])
            )
        },
    })?;
    drop(file);
    match format {
        FileFormat::Exr => exr_io::read(path, limits),
        FileFormat::Pfm => pfm::read(path, meta.len(), limits),
        _ => ldr::read(path, format, limits),
    }
}

fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect::<Vec<_>>().join(" ")
}

/// The format from the first bytes (TGA, which has no signature, from the extension).
fn sniff(head: &[u8], path: &Path) -> Option<FileFormat> {
    if head.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        Some(FileFormat::Exr)
    } else if head.len() >= 3
        && head[0] == b'P'
        && (head[1] == b'F' || head[1] == b'f')
        && head[2].is_ascii_whitespace()
    {
        Some(FileFormat::Pfm)
    } else if head.starts_with(b"#?RADIANCE") || head.starts_with(b"#?RGBE") {
        Some(FileFormat::Hdr)
    } else if head.starts_with(&[0x89, b'P', b'N', b'G']) {
        Some(FileFormat::Png)
    } else if head.starts_with(&[0xff, 0xd8, 0xff]) {
        Some(FileFormat::Jpeg)
    } else if head.starts_with(b"BM") {
        Some(FileFormat::Bmp)
    } else if !head.is_empty() && path.extension().is_some_and(|e| e.eq_ignore_ascii_case("tga")) {
        Some(FileFormat::Tga)
    } else {
        None
    }
}
