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

/// The whole image being put together, one part at a time (so that only the whole image and one part need be in
/// memory): every pixel from the part that covers it. Parts may overlap where they agree bit for bit (windows of
/// one render do); every pixel must be covered.
pub struct Assembler {
    whole: Image,
    /// The first part each pixel came from, [`Assembler::NONE`] for none yet.
    source: Vec<u32>,
    /// Parts added so far.
    parts: u32,
}

impl Assembler {
    const NONE: u32 = u32::MAX;

    /// An empty whole image of the size `first` (the first part, not yet added) is a window of.
    pub fn for_part(first: &Image, placement: Option<Placement>) -> Self {
        let p = placement_of(first, placement);
        let whole = Image::new(p.full_width, p.full_height);
        Self { source: vec![Self::NONE; whole.pixels.len()], whole, parts: 0 }
    }

    /// The size of the whole image.
    pub fn size(&self) -> (u32, u32) {
        (self.whole.width, self.whole.height)
    }

    /// Pastes the next part (numbered from 0 in the errors) where its placement puts it.
    pub fn add(&mut self, image: &Image, placement: Option<Placement>) -> Result<(), AssembleError> {
        let (part, (w, h)) = (self.parts as usize, self.size());
        let p = placement_of(image, placement);
        if (p.full_width, p.full_height) != (w, h) {
            return Err(AssembleError::WholeSizes {
                part,
                width: p.full_width,
                height: p.full_height,
                first_width: w,
                first_height: h,
            });
        }
        let fits = |at: u32, len: u32, whole: u32| u64::from(at) + u64::from(len) <= u64::from(whole);
        if !(fits(p.x, image.width, w) && fits(p.y, image.height, h)) {
            return Err(AssembleError::Outside {
                part,
                x: p.x,
                y: p.y,
                width: image.width,
                height: image.height,
                full_width: w,
                full_height: h,
            });
        }
        let bits = |v: crate::geometry::Vec3| v.to_array().map(f32::to_bits);
        for y in 0..image.height {
            for x in 0..image.width {
                let (gx, gy) = (p.x + x, p.y + y);
                let i = gy as usize * w as usize + gx as usize;
                let value = image.get(x, y);
                if self.source[i] == Self::NONE {
                    self.whole.pixels[i] = value;
                    self.source[i] = self.parts;
                } else if bits(value) != bits(self.whole.pixels[i]) {
                    let first = self.source[i] as usize;
                    return Err(AssembleError::Disagree { first, second: part, x: gx, y: gy });
                }
            }
        }
        self.parts += 1;
        Ok(())
    }

    /// The whole image, once every pixel is covered.
    pub fn finish(self) -> Result<Image, AssembleError> {
        let (w, h) = self.size();
        if self.parts == 0 {
            return Err(AssembleError::NoParts);
        }
        if let Some(first) = self.source.iter().position(|&s| s == Self::NONE) {
            let missing = self.source.iter().filter(|&&s| s == Self::NONE).count() as u64;
            let (x, y) = ((first % w as usize) as u32, (first / w as usize) as u32);
            return Err(AssembleError::Uncovered { missing, width: w, height: h, x, y });
        }
        Ok(self.whole)
    }
}

/// The whole image from all its parts at once (see [`Assembler`]).
pub fn assemble(parts: &[(Image, Option<Placement>)]) -> Result<Image, AssembleError> {
    let Some((first, placement)) = parts.first() else { return Err(AssembleError::NoParts) };
    let mut whole = Assembler::for_part(first, *placement);
    for (image, placement) in parts {
        whole.add(image, *placement)?;
    }
    whole.finish()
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
