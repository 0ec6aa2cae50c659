//! The image and its output: PNG or binary PPM (P6), chosen by extension, written atomically
//! ([`crate::atomic::write_atomic`]).

use crate::atomic::write_atomic;
use crate::geometry::Vec3;
use crate::image::Placement;
use std::path::{Path, PathBuf};

/// A linear-RGB image.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixels, top row first.
    pub pixels: Vec<Vec3>,
}

/// Output file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    /// PNG, 8-bit sRGB.
    Png,
    /// Binary PPM (P6), 8-bit sRGB: the report's format.
    Ppm,
    /// OpenEXR, 32-bit float linear RGB.
    Exr,
    /// Portable float map, 32-bit float linear RGB.
    Pfm,
}

/// Why an image could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Extension not `.png`, `.ppm`, `.exr` or `.pfm`.
    #[error("unknown output format for '{0}': use a .png, .ppm, .exr or .pfm file name")]
    UnknownExtension(PathBuf),
    /// The folder to write into does not exist.
    #[error("output folder '{0}' does not exist")]
    NoFolder(PathBuf),
    /// I/O error.
    #[error("cannot write '{path}': {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// An 8-bit image asked for in a float format (or the reverse).
    #[error("cannot write {what} as '{path}': use a .png or .ppm file name")]
    Float {
        /// The file.
        path: PathBuf,
        /// What was to be written.
        what: &'static str,
    },
    /// A float image could not be written.
    #[error(transparent)]
    FloatImage(#[from] crate::image::ImageError),
    /// Encoder error.
    #[error("cannot encode '{path}': {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: image::ImageError,
    },
}

impl OutputFormat {
    /// The format of a path by its extension; also checks that its folder exists, so a render can fail
    /// before it starts rather than after.
    pub fn for_path(path: &Path) -> Result<Self, OutputError> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let format = match ext.as_deref() {
            Some("png") => Self::Png,
            Some("ppm") => Self::Ppm,
            Some("exr") => Self::Exr,
            Some("pfm") => Self::Pfm,
            _ => return Err(OutputError::UnknownExtension(path.to_path_buf())),
        };
        let dir = output_dir(path);
        if !dir.is_dir() {
            return Err(OutputError::NoFolder(dir.to_path_buf()));
        }
        Ok(format)
    }
}

/// The folder an output file goes into (`.` for a bare file name).
pub fn output_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// sRGB transfer function (IEC 61966-2-1) of a linear value clamped to `[0, 1]`, to 8 bits.
#[inline]
pub fn linear_to_srgb8(x: f32) -> u8 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    let s = if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self { width, height, pixels: vec![Vec3::ZERO; width as usize * height as usize] }
    }

    /// 8-bit sRGB bytes, row-major RGB.
    pub fn to_srgb8(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| [p.x, p.y, p.z].map(linear_to_srgb8)).collect()
    }

    /// Pixel at `(x, y)`.
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }
}

/// Writes 8-bit sRGB bytes of a `width × height` RGB image to `path` in the format its extension names,
/// atomically (see [`write_atomic`]).
pub fn write_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), OutputError> {
    use image::ImageEncoder as _;
    use image::codecs::pnm::{PnmEncoder, PnmSubtype, SampleEncoding};
    let format = OutputFormat::for_path(path)?;
    let encode = |source| OutputError::Encode { path: path.to_path_buf(), source };
    let mut bytes = Vec::with_capacity(rgb.len() + 64);
    let color = image::ExtendedColorType::Rgb8;
    match format {
        OutputFormat::Exr | OutputFormat::Pfm => {
            return Err(OutputError::Float { path: path.to_path_buf(), what: "an 8-bit image" });
        }
        OutputFormat::Png => image::codecs::png::PngEncoder::new(&mut bytes).write_image(rgb, width, height, color),
        OutputFormat::Ppm => PnmEncoder::new(&mut bytes)
            .with_subtype(PnmSubtype::Pixmap(SampleEncoding::Binary))
            .write_image(rgb, width, height, color),
    }
    .map_err(encode)?;
    write_atomic(path, &bytes).map_err(|source| OutputError::Io { path: path.to_path_buf(), source })
}

/// Writes an image to `path`, atomically: 8-bit sRGB for `.png` and `.ppm`, 32-bit float linear RGB for `.exr`
/// and `.pfm`.
pub fn write_image(path: &Path, image: &Image) -> Result<(), OutputError> {
    write_image_at(path, image, None)
}

/// [`write_image`] of a window of a larger image at `placement` (a crop of a render): `.exr` files record where
/// it lies (their data window in a display window of the whole image's size), so `raylab assemble` can put
/// parts together; the other formats hold the window alone.
pub fn write_image_at(path: &Path, image: &Image, placement: Option<Placement>) -> Result<(), OutputError> {
    match OutputFormat::for_path(path)? {
        OutputFormat::Exr | OutputFormat::Pfm => Ok(crate::image::write_float_image_at(path, image, placement)?),
        OutputFormat::Png | OutputFormat::Ppm => write_rgb8(path, image.width, image.height, &image.to_srgb8()),
    }
}
