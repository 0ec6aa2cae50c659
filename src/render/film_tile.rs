//! Accumulating samples into pixels: reconstruction filters and film tiles (pbr's `Film` and Mitsuba's
//! `ImageBlock`). A tile holds, per pixel, the filter-weighted sum of sample values, the sum of weights and,
//! when asked, the weighted sums of the samples' CIE XYZ values and of their squares (Mitsuba's `moment`
//! integrator), so that a render can also give each pixel's per-sample variance. Tiles are merged in a fixed
//! order, so the image does not depend on the thread count.

use super::Image;
use crate::geometry::Vec3;
use crate::scene::FilterDesc;
use crate::settings::Crop;

/// A separable reconstruction filter, `w(dx, dy) = f(dx) f(dy)` for offsets in pixels from a pixel's centre.
/// Evaluated exactly, as Mitsuba's vectorised variants do (its scalar ones read a table of the filter).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filter {
    desc: FilterDesc,
    radius: f32,
    /// Gaussian: `−1 / (2σ²)` and the value at the radius, subtracted so the filter reaches zero there.
    alpha: f32,
    bias: f32,
    /// Mitchell–Netravali cubics: the coefficients on `|x| < 1` (of x³, x², 1) and on `1 ≤ |x| < 2` (of x³, x²,
    /// x, 1), divided by 6.
    inner: [f32; 3],
    outer: [f32; 4],
}

/// The largest radius, in pixels: the XML loader refuses larger ones, and [`Filter::new`] cuts others to it.
pub const MAX_FILTER_RADIUS: f32 = 16.0;

/// The widest footprint of a filter, in pixels per axis.
const MAX_TAPS: usize = 2 * MAX_FILTER_RADIUS as usize + 1;

impl Filter {
    /// The filter a scene describes (its radius at most [`MAX_FILTER_RADIUS`]).
    pub fn new(desc: FilterDesc) -> Self {
        let plain = |radius: f32| Self {
            desc,
            radius: radius.min(MAX_FILTER_RADIUS),
            alpha: 0.0,
            bias: 0.0,
            inner: [0.0; 3],
            outer: [0.0; 4],
        };
        match desc {
            FilterDesc::Box => plain(0.5),
            FilterDesc::Tent { radius } => plain(radius),
            FilterDesc::Gaussian { stddev } => {
                let radius = 4.0 * stddev;
                let alpha = -1.0 / (2.0 * stddev * stddev);
                Self { alpha, bias: (alpha * radius * radius).exp(), ..plain(radius) }
            }
            FilterDesc::Mitchell { b, c } => Self::cubic(desc, b, c),
            FilterDesc::CatmullRom => Self::cubic(desc, 0.0, 0.5),
            FilterDesc::Lanczos { lobes } => plain(lobes as f32),
        }
    }

    /// Mitchell and Netravali's cubic with parameters `b` and `c`, radius 2 (their equation 8).
    fn cubic(desc: FilterDesc, b: f32, c: f32) -> Self {
        let sixth = 1.0 / 6.0;
        let inner = [12.0 - 9.0 * b - 6.0 * c, -18.0 + 12.0 * b + 6.0 * c, 6.0 - 2.0 * b].map(|k| k * sixth);
        let outer = [-b - 6.0 * c, 6.0 * b + 30.0 * c, -12.0 * b - 48.0 * c, 8.0 * b + 24.0 * c].map(|k| k * sixth);
        Self { desc, radius: 2.0, alpha: 0.0, bias: 0.0, inner, outer }
    }

    /// Radius in pixels.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// True for the box filter: a sample counts for exactly the pixel it lies in.
    pub fn is_box(&self) -> bool {
        matches!(self.desc, FilterDesc::Box)
    }

    /// How many pixels beyond its own a sample can reach.
    pub fn border(&self) -> usize {
        if self.is_box() { 0 } else { (self.radius - 0.5).max(0.0).ceil() as usize }
    }

    /// The filter's value at offset `x` (pixels). Negative on the outer lobes of the Mitchell–Netravali
    /// cubics and of the Lanczos sinc.
    #[inline]
    pub fn eval(&self, x: f32) -> f32 {
        match self.desc {
            FilterDesc::Box => {
                if x.abs() <= 0.5 {
                    1.0
                } else {
                    0.0
                }
            }
            FilterDesc::Tent { radius } => (1.0 - (x / radius).abs()).max(0.0),
            FilterDesc::Gaussian { .. } => ((self.alpha * x * x).exp() - self.bias).max(0.0),
            FilterDesc::Mitchell { .. } | FilterDesc::CatmullRom => {
                let x = x.abs();
                let (x2, x3) = (x * x, x * x * x);
                if x < 1.0 {
                    let [a3, a2, a0] = self.inner;
                    a3 * x3 + a2 * x2 + a0
                } else if x < 2.0 {
                    let [b3, b2, b1, b0] = self.outer;
                    b3 * x3 + b2 * x2 + b1 * x + b0
                } else {
                    0.0
                }
            }
            FilterDesc::Lanczos { .. } => {
                let x = x.abs();
                if x < f32::EPSILON / 2.0 {
                    return 1.0;
                }
                if x > self.radius {
                    return 0.0;
                }
                let x1 = std::f32::consts::PI * x;
                let x2 = x1 / self.radius;
                (x1.sin() * x2.sin()) / (x1 * x2)
            }
        }
    }
}

/// Linear sRGB (Rec. 709 primaries, D65) to CIE XYZ, the matrix Mitsuba's `srgb_to_xyz` uses.
#[inline]
pub fn srgb_to_xyz(c: Vec3) -> Vec3 {
    Vec3::new(
        0.412453 * c.x + 0.357580 * c.y + 0.180423 * c.z,
        0.212671 * c.x + 0.715160 * c.y + 0.072169 * c.z,
        0.019334 * c.x + 0.119193 * c.y + 0.950227 * c.z,
    )
}

/// CIE XYZ to linear sRGB, the inverse of [`srgb_to_xyz`] (Mitsuba's `xyz_to_srgb`).
#[inline]
pub fn xyz_to_srgb(c: Vec3) -> Vec3 {
    Vec3::new(
        3.240479 * c.x - 1.53715 * c.y - 0.498535 * c.z,
        -0.969256 * c.x + 1.875991 * c.y + 0.041556 * c.z,
        0.055648 * c.x - 0.204043 * c.y + 1.057311 * c.z,
    )
}

/// A rectangle of accumulated pixels: rows `y0 ..` and columns `x0 ..` of the image, possibly reaching beyond
/// it by the filter's border (those pixels are dropped when merged).
#[derive(Clone, Debug)]
pub struct FilmTile {
    x0: i64,
    y0: i64,
    width: usize,
    height: usize,
    sum: Vec<Vec3>,
    weight: Vec<f32>,
    /// Weighted sums of XYZ and of XYZ², when moments are kept.
    moments: Option<(Vec<Vec3>, Vec<Vec3>)>,
}

impl FilmTile {
    /// An empty tile of `width × height` pixels whose top-left pixel is `(x0, y0)`.
    pub fn new(x0: i64, y0: i64, width: usize, height: usize, moments: bool) -> Self {
        let n = width * height;
        Self {
            x0,
            y0,
            width,
            height,
            sum: vec![Vec3::ZERO; n],
            weight: vec![0.0; n],
            moments: moments.then(|| (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n])),
        }
    }

    #[inline]
    fn add(&mut self, i: usize, value: Vec3, w: f32) {
        self.sum[i] += value * w;
        self.weight[i] += w;
        if let Some((m1, m2)) = &mut self.moments {
            let xyz = srgb_to_xyz(value);
            m1[i] += xyz * w;
            m2[i] += xyz * xyz * w;
        }
    }

    /// Adds a sample of `value` at image position `(px, py)` (pixel `(i, j)` spans `[i, i + 1) × [j, j + 1)`),
    /// spread over the pixels the filter reaches.
    #[inline]
    pub fn splat(&mut self, filter: &Filter, px: f32, py: f32, value: Vec3) {
        if filter.is_box() {
            let (x, y) = (floor_i64(px) - self.x0, floor_i64(py) - self.y0);
            if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
                self.add(y as usize * self.width + x as usize, value, 1.0);
            }
            return;
        }
        // Pixel centres at integer + 1/2, as Mitsuba's image block.
        let (cx, cy) = (px - 0.5, py - 0.5);
        let r = filter.radius();
        let (xa, xb) = ((cx - r).ceil() as i64, (cx + r).floor() as i64);
        let (ya, yb) = ((cy - r).ceil() as i64, (cy + r).floor() as i64);
        let (xa, xb) = (xa.max(self.x0), xb.min(self.x0 + self.width as i64 - 1));
        let (ya, yb) = (ya.max(self.y0), yb.min(self.y0 + self.height as i64 - 1));
        if xa > xb || ya > yb {
            return;
        }
        // The column weights once per sample, as Mitsuba's image block, not once per row.
        let mut wx = [0f32; MAX_TAPS];
        let columns = ((xb - xa + 1) as usize).min(MAX_TAPS);
        for (k, w) in wx[..columns].iter_mut().enumerate() {
            *w = filter.eval((xa + k as i64) as f32 - cx);
        }
        for y in ya..=yb {
            let wy = filter.eval(y as f32 - cy);
            if wy == 0.0 {
                continue;
            }
            let row = (y - self.y0) as usize * self.width + (xa - self.x0) as usize;
            for (k, &w) in wx[..columns].iter().enumerate() {
                let w = wy * w;
                if w != 0.0 {
                    self.add(row + k, value, w);
                }
            }
        }
    }
}

/// The whole film: tiles merged into per-pixel sums, then developed into an image (and a variance image).
#[derive(Clone, Debug)]
pub struct Film {
    tile: FilmTile,
}

impl Film {
    /// An empty film over `window` of the image (all of it, or a crop).
    pub fn new(window: Crop, moments: bool) -> Self {
        let (x, y) = (i64::from(window.x), i64::from(window.y));
        Self { tile: FilmTile::new(x, y, window.width as usize, window.height as usize, moments) }
    }

    /// Adds a tile's pixels that lie on the film.
    pub fn merge(&mut self, t: &FilmTile) {
        let f = &mut self.tile;
        for ty in 0..t.height {
            let y = t.y0 + ty as i64 - f.y0;
            if y < 0 || y >= f.height as i64 {
                continue;
            }
            for tx in 0..t.width {
                let x = t.x0 + tx as i64 - f.x0;
                if x < 0 || x >= f.width as i64 {
                    continue;
                }
                let (i, j) = (y as usize * f.width + x as usize, ty * t.width + tx);
                f.sum[i] += t.sum[j];
                f.weight[i] += t.weight[j];
                if let (Some((m1, m2)), Some((n1, n2))) = (&mut f.moments, &t.moments) {
                    m1[i] += n1[j];
                    m2[i] += n2[j];
                }
            }
        }
    }

    /// The image: each pixel's weighted mean (black where the weights sum to zero; with a filter's negative
    /// lobes the sum may be negative, and the mean is still taken, as in Mitsuba's `hdrfilm`).
    pub fn image(&self) -> Image {
        let f = &self.tile;
        let pixels =
            f.sum.iter().zip(&f.weight).map(|(s, &w)| if w != 0.0 { *s * (1.0 / w) } else { Vec3::ZERO }).collect();
        Image { width: f.width as u32, height: f.height as u32, pixels }
    }

    /// The per-sample variance of each pixel, `E[x²] − E[x]²` of the samples' XYZ values converted back to
    /// RGB by the linear matrix (the form of Mitsuba's reference variance images, which its render test
    /// converts to XYZ again); `None` unless moments were kept.
    pub fn variance(&self) -> Option<Image> {
        let f = &self.tile;
        let (m1, m2) = f.moments.as_ref()?;
        let pixels = (0..m1.len())
            .map(|i| {
                let w = f.weight[i];
                if w == 0.0 {
                    return Vec3::ZERO;
                }
                let mean = m1[i] / w;
                xyz_to_srgb(m2[i] / w - mean * mean)
            })
            .collect();
        Some(Image { width: f.width as u32, height: f.height as u32, pixels })
    }
}

/// `x.floor() as i64` without a library call (`floor` is one on the x86-64 baseline, which has no rounding
/// instruction): truncation, one less where it rounded up (negative non-integers). Equal for every float,
/// saturating as the cast does.
#[inline(always)]
fn floor_i64(x: f32) -> i64 {
    let t = x as i64;
    t.saturating_sub(i64::from((t as f32) > x))
}

#[cfg(test)]
mod tests {
    use super::{FilmTile, Filter};
    use crate::geometry::Vec3;
    use crate::scene::FilterDesc;

    /// Values of Mitsuba 3.9.1's filters (`mi.load_dict({'type': ...}).eval(x)`, `scalar_rgb`) at offsets 0, 0.3,
    /// 0.75, 1, 1.4, 1.9 and 2.5 pixels.
    #[test]
    fn filters_have_mitsubas_values() {
        let cases = [
            (
                FilterDesc::Mitchell { b: 1.0 / 3.0, c: 1.0 / 3.0 },
                [0.888889, 0.740389, 0.2560764, 0.05555562, -0.0359999, -0.002944246, 0.0],
            ),
            (
                FilterDesc::Mitchell { b: 0.2, c: 0.4 },
                [0.9333333, 0.7704333, 0.2442707, 0.03333318, -0.0504004, -0.003566985, 0.0],
            ),
            (FilterDesc::CatmullRom, [1.0, 0.8155, 0.2265625, 0.0, -0.07200003, -0.00450023, 0.0]),
            (
                FilterDesc::Lanczos { lobes: 3 },
                [1.0, 0.8443431, 0.2701898, -2.301318e-08, -0.1466851, -0.02376987, 0.02431707],
            ),
            (
                FilterDesc::Lanczos { lobes: 2 },
                [1.0, 0.8269746, 0.2353467, -1.771556e-08, -0.07954963, -0.002713549, 0.0],
            ),
        ];
        for (desc, want) in cases {
            let f = Filter::new(desc);
            for (x, w) in [0.0, 0.3, 0.75, 1.0, 1.4, 1.9, 2.5].into_iter().zip(want) {
                for x in [x, -x] {
                    assert!((f.eval(x) - w).abs() < 2e-6, "{desc:?} at {x}: {} against {w}", f.eval(x));
                }
            }
            assert_eq!(f.eval(f.radius() + 0.01), 0.0, "{desc:?}");
        }
        assert_eq!(Filter::new(FilterDesc::Lanczos { lobes: 3 }).radius(), 3.0);
        assert_eq!(Filter::new(FilterDesc::CatmullRom).border(), 2);
    }

    /// A sample's weight in each pixel is the product of the filter's values at the pixel centre's offsets,
    /// negative lobes included, and the weights that land on the tile are all kept.
    #[test]
    fn a_splat_spreads_the_filters_weights() {
        let f = Filter::new(FilterDesc::Lanczos { lobes: 3 });
        let mut t = FilmTile::new(0, 0, 9, 9, false);
        let (px, py) = (4.3, 5.8);
        t.splat(&f, px, py, Vec3::ONE);
        for y in 0..9 {
            for x in 0..9 {
                let w = f.eval(x as f32 - (px - 0.5)) * f.eval(y as f32 - (py - 0.5));
                let i = y * 9 + x;
                assert_eq!(t.weight[i], w, "({x}, {y})");
                assert_eq!(t.sum[i], Vec3::splat(w), "({x}, {y})");
            }
        }
        assert!(t.weight.iter().any(|&w| w < 0.0), "the sinc's negative lobes reach the tile");
    }

    #[test]
    fn floor_i64_is_the_floor_cast() {
        let mut x = 0x1234_5678u32;
        let mut cases = vec![0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 639.99994, -1e-40, 8388607.5, -8388607.5, 1e30, -1e30];
        cases.extend([f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MAX, f32::MIN, -9.3e18, 9.3e18]);
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            cases.push(f32::from_bits(x));
        }
        for v in cases {
            assert_eq!(super::floor_i64(v), v.floor() as i64, "{v:e}");
        }
    }
}
