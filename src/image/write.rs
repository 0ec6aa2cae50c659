//! Writing linear float images: `.exr` (32-bit float RGB, PIZ) or `.pfm` (little-endian RGB), chosen by
//! extension and written atomically.

use super::{ImageError, Placement, exr_io, pfm};
use crate::render::{Image, output_dir, write_atomic};
use std::path::Path;

/// Float output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FloatFormat {
    /// OpenEXR, 32-bit float R, G, B, PIZ compression.
    Exr,
    /// Portable float map, RGB, little-endian.
    Pfm,
}

impl FloatFormat {
    /// The format of a path by its extension (`.exr`, `.pfm`, any case); also checks that its folder exists,
    /// so that a render can fail before it starts rather than after.
    pub fn for_path(path: &Path) -> Result<Self, ImageError> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let format = match ext.as_deref() {
            Some("exr") => Self::Exr,
            Some("pfm") => Self::Pfm,
            _ => return Err(ImageError::UnknownExtension(path.to_path_buf())),
        };
        let dir = output_dir(path);
        if !dir.is_dir() {
            return Err(ImageError::NoFolder(dir.to_path_buf()));
        }
        Ok(format)
    }
}

/// Writes a linear RGB image to `path` as `.exr` or `.pfm` (by extension), atomically: a reader never sees a
/// half-written file, and an existing file is replaced only by a complete one.
pub fn write_float_image(path: &Path, image: &Image) -> Result<(), ImageError> {
    write_float_image_at(path, image, None)
}

/// Writes a linear RGB image with more channels beside it (`extra`: a name and one value per pixel, such as
/// output variables) to `path`, an `.exr` file, atomically; `placement` as in [`write_float_image_at`].
pub fn write_exr_channels(
    path: &Path,
    image: &Image,
    extra: &[(String, Vec<f32>)],
    placement: Option<Placement>,
) -> Result<(), ImageError> {
    if FloatFormat::for_path(path)? != FloatFormat::Exr {
        return Err(ImageError::InvalidImage {
            path: path.to_path_buf(),
            detail: "channels beside RGB are written to .exr files only".into(),
        });
    }
    let bytes = exr_io::encode_channels(image, extra, placement)
        .map_err(|detail| ImageError::Write { path: path.to_path_buf(), detail })?;
    write_atomic(path, &bytes).map_err(|e| ImageError::Write { path: path.to_path_buf(), detail: e.to_string() })
}

/// [`write_float_image`] of an image that is a window of a larger one at `placement`: an `.exr` file records
/// it (its data window inside a display window of the larger image's size), a `.pfm` file cannot and holds the
/// window alone.
pub fn write_float_image_at(path: &Path, image: &Image, placement: Option<Placement>) -> Result<(), ImageError> {
    let format = FloatFormat::for_path(path)?;
    let invalid = |detail: String| ImageError::InvalidImage { path: path.to_path_buf(), detail };
    if image.width == 0 || image.height == 0 {
        return Err(invalid(format!("the image is empty ({} x {})", image.width, image.height)));
    }
    if image.pixels.len() as u64 != u64::from(image.width) * u64::from(image.height) {
        return Err(invalid(format!("{} pixels for a {} x {} image", image.pixels.len(), image.width, image.height)));
    }
    let bytes = match format {
        FloatFormat::Exr => {
            exr_io::encode(image, placement).map_err(|detail| ImageError::Write { path: path.to_path_buf(), detail })?
        }
        FloatFormat::Pfm => pfm::encode(image),
    };
    write_atomic(path, &bytes).map_err(|e| ImageError::Write { path: path.to_path_buf(), detail: e.to_string() })
}
