//! Putting windows of a render back together: the parts of an image rendered apart (`raylab render --crop` or
//! `--part`, on other machines or array-job tasks), each an image with its [`Placement`], pasted into the whole.
//! A window's pixels are exactly the whole render's (see [`crate::settings::Crop`]), so the assembled image is
//! the whole render bit for bit when the parts cover it.

use super::Placement;
use crate::render::Image;

/// Why parts do not make a whole image.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum AssembleError {
    /// No parts at all.
    #[error("no parts to assemble")]
    NoParts,
    /// Parts of different whole images.
    #[error("part {part} is a window of a {width}x{height} image, part 0 of a {first_width}x{first_height} one")]
    WholeSizes {
        /// The part's number, from 0.
        part: usize,
        /// Its whole image's width.
        width: u32,
        /// And height.
        height: u32,
        /// The first part's whole width.
        first_width: u32,
        /// And height.
        first_height: u32,
    },
    /// A part that does not lie within its whole image.
    #[error("part {part} ({width}x{height} at ({x}, {y})) does not lie within its {full_width}x{full_height} image")]
    Outside {
        /// The part's number.
        part: usize,
        /// Its left column.
        x: u32,
        /// Its top row.
        y: u32,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// The whole image's width.
        full_width: u32,
        /// And height.
        full_height: u32,
    },
    /// Two parts that overlap with different values: not windows of one render.
    #[error("parts {first} and {second} overlap at pixel ({x}, {y}) with different values")]
    Disagree {
        /// The earlier part.
        first: usize,
        /// The later part.
        second: usize,
        /// Column.
        x: u32,
        /// Row.
        y: u32,
    },
    /// Pixels no part covers.
    #[error("{missing} pixels of the {width}x{height} image are in no part (the first at ({x}, {y}))")]
    Uncovered {
        /// How many.
        missing: u64,
        /// The whole image's width.
        width: u32,
        /// And height.
        height: u32,
        /// The first one's column.
        x: u32,
        /// And row.
        y: u32,
    },
}

/// Where `image` lies: its placement, or the whole image itself when it has none.
fn placement_of(image: &Image, placement: Option<Placement>) -> Placement {
    placement.unwrap_or(Placement { x: 0, y: 0, full_width: image.width, full_height: image.height })
}

/// The size of the whole image the parts are windows of, checked to be the same for every part, with each part
/// inside it (so the caller can bound the allocation before [`assemble`]).
pub fn whole_size(parts: &[(Image, Option<Placement>)]) -> Result<(u32, u32), AssembleError> {
    let (first, rest) = parts.split_first().ok_or(AssembleError::NoParts)?;
    let p0 = placement_of(&first.0, first.1);
    for (part, (image, placement)) in std::iter::once(first).chain(rest).enumerate() {
        let p = placement_of(image, *placement);
        if (p.full_width, p.full_height) != (p0.full_width, p0.full_height) {
            return Err(AssembleError::WholeSizes {
                part,
                width: p.full_width,
                height: p.full_height,
                first_width: p0.full_width,
                first_height: p0.full_height,
            });
        }
        let fits = |at: u32, len: u32, whole: u32| u64::from(at) + u64::from(len) <= u64::from(whole);
        if !(fits(p.x, image.width, p.full_width) && fits(p.y, image.height, p.full_height)) {
            return Err(AssembleError::Outside {
                part,
                x: p.x,
                y: p.y,
                width: image.width,
                height: image.height,
                full_width: p.full_width,
                full_height: p.full_height,
            });
        }
    }
    Ok((p0.full_width, p0.full_height))
}

/// The whole image from its parts: every pixel from the part that covers it. Parts may overlap where they agree
/// bit for bit (windows of one render do); every pixel must be covered.
pub fn assemble(parts: &[(Image, Option<Placement>)]) -> Result<Image, AssembleError> {
    let (w, h) = whole_size(parts)?;
    let mut whole = Image::new(w, h);
    // The part each pixel came from, `usize::MAX` for none yet.
    let mut source = vec![usize::MAX; whole.pixels.len()];
    for (k, (image, placement)) in parts.iter().enumerate() {
        let p = placement_of(image, *placement);
        for y in 0..image.height {
            for x in 0..image.width {
                let (gx, gy) = (p.x + x, p.y + y);
                let i = gy as usize * w as usize + gx as usize;
                let value = image.get(x, y);
                if source[i] != usize::MAX
                    && value.to_array().map(f32::to_bits) != whole.pixels[i].to_array().map(f32::to_bits)
                {
                    return Err(AssembleError::Disagree { first: source[i], second: k, x: gx, y: gy });
                }
                whole.pixels[i] = value;
                source[i] = source[i].min(k);
            }
        }
    }
    let missing = source.iter().filter(|&&s| s == usize::MAX).count() as u64;
    if let Some(first) = source.iter().position(|&s| s == usize::MAX) {
        let (x, y) = ((first % w as usize) as u32, (first / w as usize) as u32);
        return Err(AssembleError::Uncovered { missing, width: w, height: h, x, y });
    }
    Ok(whole)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec3;

    /// A `w × h` image whose pixel (x, y) of the whole `full` image holds (x, y, 1).
    fn window(x0: u32, y0: u32, w: u32, h: u32, full: (u32, u32)) -> (Image, Option<Placement>) {
        let mut image = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                image.pixels[(y * w + x) as usize] = Vec3::new((x0 + x) as f32, (y0 + y) as f32, 1.0);
            }
        }
        (image, Some(Placement { x: x0, y: y0, full_width: full.0, full_height: full.1 }))
    }

    #[test]
    fn overlapping_windows_that_agree_cover_the_image() {
        let full = (7, 5);
        let parts = [window(0, 0, 4, 5, full), window(3, 0, 4, 3, full), window(3, 3, 4, 2, full)];
        let whole = assemble(&parts).unwrap();
        assert_eq!((whole.width, whole.height), full);
        assert!(whole.pixels.iter().enumerate().all(|(i, p)| *p == Vec3::new((i % 7) as f32, (i / 7) as f32, 1.0)));
    }

    #[test]
    fn gaps_disagreements_and_strays_are_errors() {
        let full = (7, 5);
        let gap = assemble(&[window(0, 0, 4, 5, full), window(4, 0, 3, 4, full)]);
        assert_eq!(gap, Err(AssembleError::Uncovered { missing: 3, width: 7, height: 5, x: 4, y: 4 }));
        let mut other = window(3, 0, 4, 5, full);
        other.0.pixels[0].z = 2.0;
        let clash = assemble(&[window(0, 0, 4, 5, full), other]);
        assert_eq!(clash, Err(AssembleError::Disagree { first: 0, second: 1, x: 3, y: 0 }));
        let sizes = assemble(&[window(0, 0, 4, 5, full), window(4, 0, 3, 5, (8, 5))]);
        assert!(matches!(sizes, Err(AssembleError::WholeSizes { part: 1, .. })));
        let outside = assemble(&[window(5, 0, 4, 5, full)]);
        assert!(matches!(outside, Err(AssembleError::Outside { part: 0, .. })));
        assert_eq!(assemble(&[]), Err(AssembleError::NoParts));
    }
}
