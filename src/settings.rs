//! The render settings: the report's `Settings` struct, plus what a parallel, reproducible renderer needs.

use crate::geometry::Vec3;

/// Everything that controls a render apart from the scene itself. A scene supplies its own defaults; the
/// command line overrides them field by field.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Colour returned by rays that hit nothing (linear RGB).
    pub background: Vec3,
    /// Maximum recursion depth of reflection and refraction (1 = camera rays only, no secondary bounces).
    pub max_depth: u32,
    /// Anti-aliasing samples per pixel.
    pub samples_per_pixel: u32,
    /// Shadow rays per emissive sphere at each shading point (soft shadows).
    pub light_samples: u32,
    /// Name of the acceleration structure (see [`crate::accel::NAMES`]).
    pub accel: String,
    /// Worker threads; 0 means one per core.
    pub threads: usize,
    /// Seed of the random sequence; the image depends only on it, the scene and the settings.
    pub seed: u64,
    /// Largest framebuffer, in bytes, that a render may allocate.
    pub memory_limit: u64,
}

/// Parses `value` as a number of type `T` and checks that it lies in `[min, max]` (NaN is refused); the error
/// says what is wrong. Shared by `-D` scene parameters and `--accel-param` structure parameters.
pub fn parse_in_range<T>(value: &str, min: T, max: T) -> Result<T, String>
where
    T: std::str::FromStr + PartialOrd + Copy + std::fmt::Display,
{
    let t = value.trim();
    let Ok(x) = t.parse::<T>() else {
        // Say why: a number the type cannot hold (negative, fractional or huge for an integer) is not
        // "not a number".
        return Err(match t.parse::<f64>() {
            Ok(f) if f.is_finite() && f.fract() != 0.0 => format!("must be a whole number between {min} and {max}"),
            Ok(f) if f.is_finite() => format!("must be between {min} and {max}"),
            _ => format!("not a number (expected a number between {min} and {max})"),
        });
    };
    // `!(x >= min && x <= max)` rather than `x < min || x > max`, so that NaN is refused too.
    if !(x >= min && x <= max) {
        return Err(format!("must be between {min} and {max}"));
    }
    Ok(x)
}

/// Default memory limit for the framebuffer: 1 GiB.
pub const DEFAULT_MEMORY_LIMIT: u64 = 1 << 30;

/// Bytes a render holds per pixel at its peak, when the film is developed into the image: the film's
/// weighted sum (a 16-byte SIMD [`Vec3`]) and weight (4 bytes) beside the linear-RGB image (16 bytes). Writing
/// comes after the film is freed and takes less: the image, its 8-bit sRGB copy (3 bytes) and the encoder's
/// (PNG: a filtered copy of the rows, then the compressed file; 6 bytes). Measured against the allocations of
/// a render and its write in tests/loader_memory.rs.
pub const BYTES_PER_PIXEL: u64 = 2 * std::mem::size_of::<Vec3>() as u64 + 4;

/// Bytes per pixel of the film tiles rendered at once before they are merged into the film (their sums and
/// weights), for at most [`TILE_BATCH_PIXELS`] pixels.
pub const TILE_BYTES_PER_PIXEL: u64 = std::mem::size_of::<Vec3>() as u64 + 4;

/// The most pixels whose film tiles are held at once (bands are rendered in batches of this size).
pub const TILE_BATCH_PIXELS: u64 = 1 << 20;

/// Extra bytes per pixel of a render that also gives the variance (`--variance`): the film's and tiles'
/// weighted sums of XYZ and XYZ² (4 × 16 bytes) and the variance image (16 bytes).
pub const VARIANCE_BYTES_PER_PIXEL: u64 = 5 * std::mem::size_of::<Vec3>() as u64;

/// Bytes a heat map holds per pixel of the image: its cost (`u64`) and its colours (3 bytes).
pub const HEATMAP_BYTES_PER_PIXEL: u64 = 8 + 3;

/// Bytes a heat map holds per pixel of the written canvas (the map with its legend, see
/// [`crate::render::legend_canvas`]): the canvas's colours and the encoder's, as for [`BYTES_PER_PIXEL`].
pub const HEATMAP_BYTES_PER_CANVAS_PIXEL: u64 = 3 + 6;

/// What a render produces, for its memory estimate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Framebuffer {
    /// The image.
    Image,
    /// The image and its per-pixel variance.
    ImageWithVariance,
    /// A traversal-cost heat map with its legend (`--heatmap`), taller than the image for small heights.
    HeatMap,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            background: Vec3::ZERO,
            max_depth: 5,
            samples_per_pixel: 2,
            light_samples: 16,
            accel: "bvh".to_string(),
            threads: 0,
            seed: 0,
            memory_limit: DEFAULT_MEMORY_LIMIT,
        }
    }
}

/// Why settings cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SettingsError {
    /// A value outside its allowed range.
    #[error("{name} must be between {min} and {max}, got {value}")]
    OutOfRange {
        /// The setting.
        name: &'static str,
        /// Given value.
        value: u64,
        /// Smallest allowed.
        min: u64,
        /// Largest allowed.
        max: u64,
    },
    /// The framebuffer would be larger than the memory limit.
    #[error(
        "a {width}x{height} {what} needs {needed} bytes of framebuffer, over the memory limit of {limit} bytes \
         (raise it with --memory-limit)"
    )]
    TooLarge {
        /// "image" or "heat map with its legend".
        what: &'static str,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// Bytes needed.
        needed: u64,
        /// The limit.
        limit: u64,
    },
}

impl Settings {
    /// The most memory the framebuffer of a render producing `kind` takes (see [`BYTES_PER_PIXEL`] and the
    /// heat map's constants).
    pub fn framebuffer_bytes(&self, kind: Framebuffer) -> u64 {
        let pixels = u64::from(self.width) * u64::from(self.height);
        match kind {
            Framebuffer::Image => pixels * BYTES_PER_PIXEL + pixels.min(TILE_BATCH_PIXELS) * TILE_BYTES_PER_PIXEL,
            Framebuffer::ImageWithVariance => {
                pixels * (BYTES_PER_PIXEL + VARIANCE_BYTES_PER_PIXEL)
                    + pixels.min(TILE_BATCH_PIXELS) * TILE_BYTES_PER_PIXEL
            }
            Framebuffer::HeatMap => {
                let (w, h) = crate::render::legend_canvas(self.width, self.height);
                pixels * HEATMAP_BYTES_PER_PIXEL + u64::from(w) * u64::from(h) * HEATMAP_BYTES_PER_CANVAS_PIXEL
            }
        }
    }

    /// Checks ranges and the memory limit of a render producing the image, before anything is allocated.
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.validate_for(Framebuffer::Image)
    }

    /// Checks ranges and the memory limit of a render producing `kind`, before anything is allocated.
    pub fn validate_for(&self, kind: Framebuffer) -> Result<(), SettingsError> {
        let range = |name, value: u64, min, max| {
            if value < min || value > max { Err(SettingsError::OutOfRange { name, value, min, max }) } else { Ok(()) }
        };
        range("width", u64::from(self.width), 1, 1 << 20)?;
        range("height", u64::from(self.height), 1, 1 << 20)?;
        range("samples per pixel", u64::from(self.samples_per_pixel), 1, 1 << 16)?;
        range("max depth", u64::from(self.max_depth), 1, 1000)?;
        range("light samples", u64::from(self.light_samples), 1, 1 << 12)?;
        range("threads", self.threads as u64, 0, 1024)?;
        let needed = self.framebuffer_bytes(kind);
        if needed > self.memory_limit {
            return Err(SettingsError::TooLarge {
                what: match kind {
                    Framebuffer::Image => "image",
                    Framebuffer::ImageWithVariance => "image with its variance",
                    Framebuffer::HeatMap => "heat map with its legend",
                },
                width: self.width,
                height: self.height,
                needed,
                limit: self.memory_limit,
            });
        }
        Ok(())
    }
}
