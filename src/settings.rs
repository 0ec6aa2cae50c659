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
    /// The window of the image to render, or `None` for all of it (see [`Crop`]).
    pub crop: Option<Crop>,
}

/// A window of the image, in pixels of the whole `width × height` image (Mitsuba's film `crop_offset_x`,
/// `crop_offset_y`, `crop_width`, `crop_height`). A render of a window is the image of the window's size whose
/// pixels are exactly those of the whole render at the same places: the camera is the whole image's, the samples
/// of each pixel depend only on the pixel, its sample index and the seed, and the samples around the window that
/// the reconstruction filter spreads into it are taken too, accumulated in the same order. So an image can be
/// rendered in parts, on different machines, and put together bit for bit. (Mitsuba's crop renders draw other
/// samples than its whole render, so there the two agree only statistically.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crop {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Crop {
    /// Parses `X,Y,W,H`.
    pub fn parse(s: &str) -> Result<Crop, String> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let [x, y, w, h] = parts[..] else {
            return Err(format!("expected X,Y,WIDTH,HEIGHT (four whole numbers), got {s:?}"));
        };
        let num = |v: &str, min: u32| parse_in_range::<u32>(v, min, 1 << 20);
        Ok(Crop { x: num(x, 0)?, y: num(y, 0)?, width: num(w, 1)?, height: num(h, 1)? })
    }

    /// Part `k` of `n` of a `width × height` image, from `K/N`: the `k`-th of `n` strips of whole rows, rows
    /// `⌊k·height/n⌋ .. ⌊(k+1)·height/n⌋`.
    pub fn part(s: &str, width: u32, height: u32) -> Result<Crop, String> {
        let Some((k, n)) = s.split_once('/') else {
            return Err(format!("expected K/N (part K of N, K from 0), got {s:?}"));
        };
        let n = parse_in_range::<u32>(n, 1, height).map_err(|e| format!("N {e} (the image's rows)"))?;
        let k = parse_in_range::<u32>(k, 0, n - 1).map_err(|e| format!("K {e}"))?;
        let row = |i: u32| (u64::from(i) * u64::from(height) / u64::from(n)) as u32;
        Ok(Crop { x: 0, y: row(k), width, height: row(k + 1) - row(k) })
    }

    /// The window, unless it is all of a `width × height` image.
    pub fn unless_whole(self, width: u32, height: u32) -> Option<Crop> {
        (self != Crop { x: 0, y: 0, width, height }).then_some(self)
    }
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
            crop: None,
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
    /// A crop window that does not lie within the image.
    #[error("the crop window {width}x{height} at ({x}, {y}) does not fit in the {image_width}x{image_height} image")]
    CropOutside {
        /// Left column.
        x: u32,
        /// Top row.
        y: u32,
        /// Window width.
        width: u32,
        /// Window height.
        height: u32,
        /// Image width.
        image_width: u32,
        /// Image height.
        image_height: u32,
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
        let (w, h) = self.output_size();
        let pixels = u64::from(w) * u64::from(h);
        match kind {
            Framebuffer::Image => pixels * BYTES_PER_PIXEL + pixels.min(TILE_BATCH_PIXELS) * TILE_BYTES_PER_PIXEL,
            Framebuffer::ImageWithVariance => {
                pixels * (BYTES_PER_PIXEL + VARIANCE_BYTES_PER_PIXEL)
                    + pixels.min(TILE_BATCH_PIXELS) * TILE_BYTES_PER_PIXEL
            }
            Framebuffer::HeatMap => {
                let (w, h) = crate::render::legend_canvas(w, h);
                pixels * HEATMAP_BYTES_PER_PIXEL + u64::from(w) * u64::from(h) * HEATMAP_BYTES_PER_CANVAS_PIXEL
            }
        }
    }

    /// The size of the image a render produces: the crop window's, else the whole image's.
    pub fn output_size(&self) -> (u32, u32) {
        self.crop.map_or((self.width, self.height), |c| (c.width, c.height))
    }

    /// The window a render produces, the whole image when there is no crop.
    pub fn window(&self) -> Crop {
        self.crop.unwrap_or(Crop { x: 0, y: 0, width: self.width, height: self.height })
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
        if let Some(c) = self.crop {
            let fits = |at: u32, len: u32, whole: u32| len >= 1 && u64::from(at) + u64::from(len) <= u64::from(whole);
            if !(fits(c.x, c.width, self.width) && fits(c.y, c.height, self.height)) {
                return Err(SettingsError::CropOutside {
                    x: c.x,
                    y: c.y,
                    width: c.width,
                    height: c.height,
                    image_width: self.width,
                    image_height: self.height,
                });
            }
        }
        let needed = self.framebuffer_bytes(kind);
        if needed > self.memory_limit {
            return Err(SettingsError::TooLarge {
                what: match kind {
                    Framebuffer::Image => "image",
                    Framebuffer::ImageWithVariance => "image with its variance",
                    Framebuffer::HeatMap => "heat map with its legend",
                },
                width: self.output_size().0,
                height: self.output_size().1,
                needed,
                limit: self.memory_limit,
            });
        }
        Ok(())
    }
}
