//! Mitsuba 3's `bitmap` texture.
//!
//! | parameter     | type      | default      | meaning |
//! |---------------|-----------|--------------|---------|
//! | `filename`    | string    | (required)   | image file: EXR, HDR, PFM, PNG, JPEG, BMP, TGA |
//! | `filter_type` | string    | `bilinear`   | `bilinear` (interpolation, no filtering) or `nearest` |
//! | `wrap_mode`   | string    | `repeat`     | outside `[0, 1]`: `repeat`, `mirror` or `clamp` |
//! | `raw`         | boolean   | `false`      | `true`: use the stored values as they are, without sRGB decoding |
//! | `to_uv`       | transform | identity     | affine 3×3 uv transform applied before the lookup (a 4×4 is reduced by [`super::to_uv_from_4x4`]) |
//! | `format`      | string    | `auto`       | storage precision: `auto`, `variant`, `float16` (`fp16`), `uint8` |
//!
//! Mitsuba's `bitmap`, `data` and `accel` parameters concern its Python and GPU interfaces and have no
//! counterpart here.
//!
//! What the texture holds, as Mitsuba builds it:
//! - Alpha is dropped; a grey image (Y, YA) stays one channel, anything else is RGB.
//! - 8-bit images are stored as their bytes (format `auto`); unless `raw`, each texel is decoded from sRGB to
//!   linear *before* interpolation (`v / 255`, then the sRGB curve). Here the decoded texels are precomputed.
//! - 16-bit images are decoded from sRGB (unless `raw`) and rounded to half precision (format `auto`); half EXR
//!   data stays half; 32-bit float data is used as it is. `float16` rounds any source to half, `variant`
//!   keeps single precision, `uint8` rounds the (still encoded) values to 8 bits first.
//! - Images narrower or lower than 2 texels are padded to 2 by repeating the last column or row.
//! - `mean()` is the mean of the texels' luminance (RGB) or values (grey), accumulated here in double precision
//!   (Mitsuba sums in single precision, so its mean can differ in the fourth or fifth digit on large images).
//!
//! Lookups follow Dr.Jit's texture: bilinear takes `p = uv · (W, H) − 0.5`, the four texels around
//! `floor(p)`, each index wrapped separately, weighted by the fractional part; nearest takes the texel
//! `floor(uv · (W, H))` wrapped. Wrapping: `repeat` is the Euclidean modulo, `clamp` clamps to the edge texel,
//! `mirror` reflects every other period (…, 1, 0, 0, 1, …, W−1, W−1, …). `p` and the uv transform are fused
//! multiply-adds as in Mitsuba (they decide which texels and weights are used); the four weighted texels are
//! summed unfused, which keeps a lookup about twice as fast (without hardware FMA in the build) and stays within
//! 2 ulps of Mitsuba's result. The sRGB curve is evaluated exactly, where Dr.Jit uses a rational fit: 8-bit
//! texels agree to within about 2·10⁻⁶ relative.

use super::{apply_to_uv, luminance};
use crate::geometry::Vec3;
use crate::image::{ChannelLayout, Encoding, ImageError, ReadImage, SampleFormat, read_image, srgb_to_linear};
use glam::{Mat3, Vec2};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How texel values are interpolated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FilterType {
    /// Bilinear interpolation between the four nearest texel centres (Mitsuba's default).
    #[default]
    Bilinear,
    /// The texel containing the point.
    Nearest,
}

impl FilterType {
    /// The filter of Mitsuba's `filter_type` name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "bilinear" => Some(Self::Bilinear),
            "nearest" => Some(Self::Nearest),
            _ => None,
        }
    }
}

/// What lookups outside `[0, 1]` do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum WrapMode {
    /// Tile the image (Mitsuba's default).
    #[default]
    Repeat,
    /// Tile it, mirroring every other copy.
    Mirror,
    /// Extend the edge texels.
    Clamp,
}

impl WrapMode {
    /// The mode of Mitsuba's `wrap_mode` name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "repeat" => Some(Self::Repeat),
            "mirror" => Some(Self::Mirror),
            "clamp" => Some(Self::Clamp),
            _ => None,
        }
    }

    /// Wraps the integer texel coordinate `i` into `[0, n)` (`n ≥ 1`).
    #[inline]
    pub fn wrap(self, i: i64, n: i64) -> usize {
        let w = match self {
            Self::Clamp => i.clamp(0, n - 1),
            Self::Repeat => i.rem_euclid(n),
            Self::Mirror => {
                let (period, m) = (i.div_euclid(n), i.rem_euclid(n));
                if period & 1 == 0 { m } else { n - 1 - m }
            }
        };
        w as usize
    }
}

/// Mitsuba's `format`: the precision the texels are stored at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum StorageFormat {
    /// 8-bit sources as bytes, 16-bit and half sources as half floats, others as single floats.
    #[default]
    Auto,
    /// Single precision.
    Variant,
    /// Half precision.
    Float16,
    /// 8 bits a channel.
    UInt8,
}

impl StorageFormat {
    /// The format of Mitsuba's `format` name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "auto" => Some(Self::Auto),
            "variant" => Some(Self::Variant),
            "float16" | "fp16" => Some(Self::Float16),
            "uint8" => Some(Self::UInt8),
            _ => None,
        }
    }
}

/// The parameters of a `bitmap` texture, with Mitsuba's defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct BitmapParams {
    /// The image file (already resolved against the scene's folder).
    pub filename: PathBuf,
    /// `filter_type`.
    pub filter_type: FilterType,
    /// `wrap_mode`.
    pub wrap_mode: WrapMode,
    /// `raw`: no sRGB decoding.
    pub raw: bool,
    /// `to_uv`.
    pub to_uv: Mat3,
    /// `format`.
    pub format: StorageFormat,
}

impl BitmapParams {
    /// The defaults for `filename`.
    pub fn new(filename: impl Into<PathBuf>) -> Self {
        Self {
            filename: filename.into(),
            filter_type: FilterType::default(),
            wrap_mode: WrapMode::default(),
            raw: false,
            to_uv: Mat3::IDENTITY,
            format: StorageFormat::default(),
        }
    }
}

/// The texels of a bitmap in linear values, shared between the textures that use one file.
#[derive(Clone, Debug, PartialEq)]
pub struct BitmapData {
    width: usize,
    height: usize,
    channels: usize,
    texels: Vec<f32>,
    mean: f32,
    name: String,
}

impl BitmapData {
    /// Builds the texels from an image as read, the way Mitsuba's texture stores them (see the module doc).
    pub fn from_read_image(img: &ReadImage, raw: bool, format: StorageFormat, name: impl Into<String>) -> Self {
        let channels = if img.channels == ChannelLayout::Mono { 1 } else { 3 };
        let srgb = img.encoding == Encoding::Srgb && !raw;
        let storage = match format {
            StorageFormat::Auto => match img.sample {
                SampleFormat::U8 => StorageFormat::UInt8,
                SampleFormat::U16 | SampleFormat::F16 => StorageFormat::Float16,
                SampleFormat::F32 | SampleFormat::U32 => StorageFormat::Variant,
            },
            f => f,
        };
        let decode = |v: f32| -> f32 {
            match storage {
                StorageFormat::UInt8 => {
                    // Bytes stay encoded; the lookup divides by 255 and decodes.
                    let q = (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                    let f = f32::from(q) * (1.0 / 255.0);
                    if srgb { srgb_to_linear(f) } else { f }
                }
                StorageFormat::Float16 => half::f16::from_f32(if srgb { srgb_to_linear(v) } else { v }).to_f32(),
                _ => {
                    if srgb {
                        srgb_to_linear(v)
                    } else {
                        v
                    }
                }
            }
        };
        let (w, h) = (img.image.width as usize, img.image.height as usize);
        let mut texels = Vec::with_capacity(w * h * channels);
        for p in &img.image.pixels {
            if channels == 1 {
                texels.push(decode(p.x));
            } else {
                texels.extend([decode(p.x), decode(p.y), decode(p.z)]);
            }
        }
        let (texels, width, height) = pad_to_2(texels, w, h, channels);
        let mut data = Self { width, height, channels, texels, mean: 0.0, name: name.into() };
        data.mean = data.compute_mean();
        data
    }

    /// Reads a file and builds its texels.
    pub fn load(path: &Path, raw: bool, format: StorageFormat) -> Result<Self, ImageError> {
        let img = read_image(path)?;
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        Ok(Self::from_read_image(&img, raw, format, name))
    }

    fn compute_mean(&self) -> f32 {
        let n = self.width * self.height;
        let sum: f64 = (0..n).map(|i| f64::from(self.texel_mono_at(i))).sum();
        (sum / n as f64) as f32
    }

    /// Width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Colour channels stored: 1 (grey) or 3 (RGB).
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// The file name the texels came from (for messages).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The mean of the texels' luminance (RGB) or values (grey).
    pub fn mean(&self) -> f32 {
        self.mean
    }

    #[inline]
    fn rgb_at(&self, i: usize) -> Vec3 {
        if self.channels == 1 {
            Vec3::splat(self.texels[i])
        } else {
            let t = &self.texels[3 * i..3 * i + 3];
            Vec3::new(t[0], t[1], t[2])
        }
    }

    #[inline]
    fn texel_mono_at(&self, i: usize) -> f32 {
        if self.channels == 1 { self.texels[i] } else { luminance(self.rgb_at(i)) }
    }

    /// The linear RGB texel in column `x`, row `y` (row 0 first in the file, the top); grey texels in all three
    /// channels. Panics when out of range.
    #[inline]
    pub fn texel(&self, x: usize, y: usize) -> Vec3 {
        assert!(x < self.width && y < self.height, "texel ({x}, {y}) outside {} x {}", self.width, self.height);
        self.rgb_at(y * self.width + x)
    }

    /// The one-channel texel (luminance of an RGB texel), as the environment emitter's sampling weights use.
    #[inline]
    pub fn texel_mono(&self, x: usize, y: usize) -> f32 {
        assert!(x < self.width && y < self.height, "texel ({x}, {y}) outside {} x {}", self.width, self.height);
        self.texel_mono_at(y * self.width + x)
    }

    /// The raw texel slice: `width × height × channels` linear values, row-major, top row first.
    pub fn texels(&self) -> &[f32] {
        &self.texels
    }
}

/// Mitsuba pads images smaller than 2×2 by repeating the last column, then the last row.
fn pad_to_2(texels: Vec<f32>, w: usize, h: usize, ch: usize) -> (Vec<f32>, usize, usize) {
    if w >= 2 && h >= 2 {
        return (texels, w, h);
    }
    let (nw, nh) = (w.max(2), h.max(2));
    let mut out = Vec::with_capacity(nw * nh * ch);
    for y in 0..nh {
        let sy = y.min(h - 1);
        for x in 0..nw {
            let sx = x.min(w - 1);
            out.extend_from_slice(&texels[(sy * w + sx) * ch..(sy * w + sx + 1) * ch]);
        }
    }
    (out, nw, nh)
}

/// The texels (indices, in the order (0, 0), (1, 0), (0, 1), (1, 1)) and weights of a bilinear lookup.
struct Corners {
    texels: [usize; 4],
    wx: [f32; 2],
    wy: [f32; 2],
}

/// One `bitmap` texture: shared texels with its own filter, wrap mode and uv transform.
#[derive(Clone, Debug)]
pub struct BitmapTexture {
    data: Arc<BitmapData>,
    filter: FilterType,
    wrap: WrapMode,
    to_uv: Option<Mat3>,
}

impl BitmapTexture {
    /// A texture over shared texels.
    pub fn new(data: Arc<BitmapData>, filter: FilterType, wrap: WrapMode, to_uv: Mat3) -> Self {
        let to_uv = (to_uv != Mat3::IDENTITY).then_some(to_uv);
        Self { data, filter, wrap, to_uv }
    }

    /// Loads the texture's file (not shared with other textures; see [`BitmapCache`]).
    pub fn load(params: &BitmapParams) -> Result<Self, ImageError> {
        let data = BitmapData::load(&params.filename, params.raw, params.format)?;
        Ok(Self::new(Arc::new(data), params.filter_type, params.wrap_mode, params.to_uv))
    }

    /// The shared texels.
    pub fn data(&self) -> &Arc<BitmapData> {
        &self.data
    }

    /// The filter.
    pub fn filter(&self) -> FilterType {
        self.filter
    }

    /// The wrap mode.
    pub fn wrap_mode(&self) -> WrapMode {
        self.wrap
    }

    /// The uv transform (identity when none).
    pub fn to_uv(&self) -> Mat3 {
        self.to_uv.unwrap_or(Mat3::IDENTITY)
    }

    /// Mean luminance (RGB) or value (grey) of the texels.
    pub fn mean(&self) -> f32 {
        self.data.mean
    }

    /// Linear RGB at `uv` (a grey image's value in all three channels), as Mitsuba's `eval`.
    #[inline]
    pub fn eval_rgb(&self, uv: Vec2) -> Vec3 {
        let uv = match &self.to_uv {
            Some(m) => apply_to_uv(m, uv),
            None => uv,
        };
        match self.filter {
            FilterType::Nearest => self.nearest(uv),
            FilterType::Bilinear => self.bilinear(uv),
        }
    }

    /// One channel at `uv` as Mitsuba's `eval_1`: a grey image's value, an RGB image's luminance.
    #[inline]
    pub fn eval_mono(&self, uv: Vec2) -> f32 {
        let c = self.eval_rgb(uv);
        if self.data.channels == 1 { c.x } else { luminance(c) }
    }

    /// The gradient of [`BitmapTexture::eval_mono`] with respect to `(u, v)`, as Mitsuba's `eval_1_grad`: the
    /// derivative of the bilinear interpolation at `uv` (zero almost everywhere for `nearest`), taken through
    /// the uv transform (its 2×2 part, transposed) and then scaled by the resolution to uv units. That order is
    /// Mitsuba's; it is the exact derivative for square textures and for transforms that do not mix the axes,
    /// and is kept as it is elsewhere so that bump-mapped renders match Mitsuba's.
    pub fn eval_1_grad(&self, uv: Vec2) -> Vec2 {
        if self.filter == FilterType::Nearest {
            return Vec2::ZERO;
        }
        let m = self.to_uv();
        let uv = apply_to_uv(&m, uv);
        let d = &*self.data;
        let c = self.corners(uv);
        let value = |i: usize| {
            let t = d.rgb_at(c.texels[i]);
            if d.channels == 1 { t.x } else { luminance(t) }
        };
        let (f00, f10, f01, f11) = (value(0), value(1), value(2), value(3));
        let ([wx0, wx1], [wy0, wy1]) = (c.wx, c.wy);
        // Partials with respect to the texel coordinates, then to u and v (Mitsuba's order of operations).
        let dx = wy0.mul_add(f10 - f00, wy1 * (f11 - f01));
        let dy = wx0.mul_add(f01 - f00, wx1 * (f11 - f10));
        let du = m.x_axis.x * dx + m.x_axis.y * dy;
        let dv = m.y_axis.x * dx + m.y_axis.y * dy;
        Vec2::new(d.width as f32 * du, d.height as f32 * dv)
    }

    #[inline]
    fn nearest(&self, uv: Vec2) -> Vec3 {
        let d = &*self.data;
        let (w, h) = (d.width as i64, d.height as i64);
        let x = self.wrap.wrap((uv.x * d.width as f32).floor() as i64, w);
        let y = self.wrap.wrap((uv.y * d.height as f32).floor() as i64, h);
        d.rgb_at(y * d.width + x)
    }

    #[inline]
    fn bilinear(&self, uv: Vec2) -> Vec3 {
        let d = &*self.data;
        let c = self.corners(uv);
        let ([wx0, wx1], [wy0, wy1]) = (c.wx, c.wy);
        // Dr.Jit's order: corners (0,0), (1,0), (0,1), (1,1), each weight wx·wy.
        let mut out = Vec3::ZERO;
        for (i, wgt) in [wx0 * wy0, wx1 * wy0, wx0 * wy1, wx1 * wy1].into_iter().enumerate() {
            out += d.rgb_at(c.texels[i]) * wgt;
        }
        out
    }

    /// The four texels a bilinear lookup at `uv` (already transformed) blends, as Dr.Jit's texture finds them:
    /// `p = uv · (W, H) − 0.5`, the corners around `floor(p)` wrapped, and the weights of the fractional part.
    #[inline]
    fn corners(&self, uv: Vec2) -> Corners {
        let d = &*self.data;
        let (w, h) = (d.width as i64, d.height as i64);
        let px = uv.x.mul_add(d.width as f32, -0.5);
        let py = uv.y.mul_add(d.height as f32, -0.5);
        let (fx, fy) = (px.floor(), py.floor());
        let (ix, iy) = (fx as i64, fy as i64);
        let (wx1, wy1) = (px - fx, py - fy);
        let (x0, x1) = (self.wrap.wrap(ix, w), self.wrap.wrap(ix.saturating_add(1), w));
        let (y0, y1) = (self.wrap.wrap(iy, h), self.wrap.wrap(iy.saturating_add(1), h));
        Corners {
            texels: [y0 * d.width + x0, y0 * d.width + x1, y1 * d.width + x0, y1 * d.width + x1],
            wx: [1.0 - wx1, wx1],
            wy: [1.0 - wy1, wy1],
        }
    }
}

/// Loads each image file once per scene: textures naming the same file (with the same `raw` and `format`)
/// share its texels.
#[derive(Debug, Default)]
pub struct BitmapCache {
    entries: HashMap<(PathBuf, bool, StorageFormat), Arc<BitmapData>>,
}

impl BitmapCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The shared texels of a file, read on first use.
    pub fn data(&mut self, path: &Path, raw: bool, format: StorageFormat) -> Result<Arc<BitmapData>, ImageError> {
        let key_path = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        let key = (key_path, raw, format);
        if let Some(d) = self.entries.get(&key) {
            return Ok(Arc::clone(d));
        }
        let d = Arc::new(BitmapData::load(path, raw, format)?);
        self.entries.insert(key, Arc::clone(&d));
        Ok(d)
    }

    /// A texture for `params`, its texels shared with earlier textures of the same file.
    pub fn texture(&mut self, params: &BitmapParams) -> Result<BitmapTexture, ImageError> {
        let data = self.data(&params.filename, params.raw, params.format)?;
        Ok(BitmapTexture::new(data, params.filter_type, params.wrap_mode, params.to_uv))
    }

    /// Number of distinct files loaded.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether nothing has been loaded.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}
