//! Random numbers that depend only on (pixel, sample, seed), so an image is the same whatever the thread count
//! or tile order.

/// PCG32 (O'Neill 2014): small state, good statistical quality, cheap to seed per sample.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser (Steele, Lea and Flood 2014), to turn structured indices into well-mixed seeds.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// The stream for one sample of one pixel under `seed`.
    #[inline]
    pub fn for_sample(pixel: u64, sample: u32, seed: u64) -> Self {
        Self::for_sample_mixed(pixel, sample, Self::mix_seed(seed))
    }

    /// The part of [`Rng::for_sample`] that depends on the seed alone, for callers that start many streams
    /// under one seed.
    #[inline]
    fn mix_seed(seed: u64) -> u64 {
        mix64(seed.wrapping_add(0x9e37_79b9_7f4a_7c15))
    }

    /// [`Rng::for_sample`] with the seed already mixed by [`Rng::mix_seed`].
    #[inline]
    fn for_sample_mixed(pixel: u64, sample: u32, mixed_seed: u64) -> Self {
        let a = mix64(pixel ^ mixed_seed);
        let b = mix64(a ^ u64::from(sample).wrapping_mul(0xd6e8_feb8_6659_fd93));
        let mut r = Rng { state: 0, inc: (mix64(b ^ 0x5851_f42d_4c95_7f2d) << 1) | 1 };
        r.next_u32();
        r.state = r.state.wrapping_add(b);
        r.next_u32();
        r
    }

    /// Next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in `[0, 1)`.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        // 24 random mantissa bits: exactly representable, never 1.0.
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }
}

/// Position of sample `index` of `count` inside the pixel: stratified on a near-square grid of
/// `ceil(√count)` columns, jittered within its stratum by `(jx, jy)` in `[0, 1)²`.
#[inline]
pub fn stratified_offset(index: u32, count: u32, jx: f32, jy: f32) -> (f32, f32) {
    Strata::new(count).offset(index, jx, jy)
}

/// The stratum grid of [`stratified_offset`] for one sample count, computed once for many samples (the
/// square root and divisions are a visible part of a camera sample's cost otherwise).
#[derive(Clone, Copy, Debug)]
pub struct Strata {
    cols: u32,
    inv_cols: f32,
    inv_rows: f32,
}

impl Strata {
    /// The grid for `count` samples.
    pub fn new(count: u32) -> Self {
        let cols = (count as f32).sqrt().ceil().max(1.0) as u32;
        let rows = count.div_ceil(cols).max(1);
        Strata { cols, inv_cols: 1.0 / cols as f32, inv_rows: 1.0 / rows as f32 }
    }

    /// Position of sample `index` inside the pixel, jittered within its stratum by `(jx, jy)` in `[0, 1)²`.
    #[inline]
    pub fn offset(&self, index: u32, jx: f32, jy: f32) -> (f32, f32) {
        let cy = index / self.cols;
        let cx = index - cy * self.cols;
        ((cx as f32 + jx) * self.inv_cols, (cy as f32 + jy) * self.inv_rows)
    }
}

/// Kensler's hashed permutation ("Correlated Multi-Jittered Sampling", Pixar TM 13-01, 2013): element `i` of
/// a pseudo-random permutation of `0..n` chosen by `seed`, without storing the permutation (cycle-walking a
/// bijective hash over the next power of two).
#[inline]
pub fn permute(mut i: u32, n: u32, seed: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mut w = n - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    let p = seed;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170_893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            return (i.wrapping_add(p)) % n;
        }
    }
}

use crate::scene::SamplerKind;
use glam::Vec2;

/// The sample generator of the physically based integrators (Mitsuba's sampler plugins): a sequence of 1D
/// and 2D samples for one sample of one pixel, each dimension stratified over the pixel's samples as the
/// kind asks. Its values depend only on (pixel, sample index, seed), so images do not depend on threads.
#[derive(Clone, Debug)]
pub struct Sampler {
    kind: SamplerKind,
    /// Samples per pixel (a square for `stratified`; see [`Sampler::sample_count`]).
    count: u32,
    /// Side of the 2D stratum grid.
    resolution: u32,
    seed: u64,
    /// `Rng::mix_seed(seed)`, made once.
    mixed_seed: u64,
    rng: Rng,
    /// Seed of this pixel's permutations.
    pixel_seed: u32,
    /// The pixel's digital shifts of the low-discrepancy sequence, x and y.
    scramble: (u32, u32),
    sample: u32,
    dimension: u32,
}

impl Sampler {
    /// The sample count a `kind` sampler uses for a request of `spp`, as Mitsuba rounds it: `stratified` and
    /// `multijitter` up to a square (a grid of strata per 2D dimension), `ldsampler` to the square of a power of
    /// two (at least 4), `orthogonal` to the square of a prime.
    pub fn sample_count(kind: SamplerKind, spp: u32) -> u32 {
        match kind {
            SamplerKind::Independent => spp,
            SamplerKind::Stratified | SamplerKind::Multijitter => {
                let r = (spp as f64).sqrt().ceil() as u32;
                r.max(1) * r.max(1)
            }
            SamplerKind::LowDiscrepancy => {
                let mut r = 2u32;
                while r * r < spp {
                    r = (r + 1).next_power_of_two();
                }
                r * r
            }
            SamplerKind::Orthogonal => {
                let prime = |x: u32| x >= 2 && (2..).take_while(|d| d * d <= x).all(|d| !x.is_multiple_of(d));
                let mut r = 2u32;
                while r * r < spp || !prime(r) {
                    r += 1;
                }
                r * r
            }
        }
    }

    /// A sampler of `kind` for `spp` samples per pixel (rounded as [`Sampler::sample_count`] says).
    pub fn new(kind: SamplerKind, spp: u32, seed: u64) -> Self {
        let count = Self::sample_count(kind, spp);
        let resolution = (count as f64).sqrt().round() as u32;
        let mixed_seed = Rng::mix_seed(seed);
        let rng = Rng::for_sample_mixed(0, 0, mixed_seed);
        Self {
            kind,
            count,
            resolution,
            seed,
            mixed_seed,
            rng,
            pixel_seed: 0,
            scramble: (0, 0),
            sample: 0,
            dimension: 0,
        }
    }

    /// Starts sample `sample` of pixel `pixel`.
    #[inline]
    pub fn start(&mut self, pixel: u64, sample: u32) {
        self.rng = Rng::for_sample_mixed(pixel, sample, self.mixed_seed);
        // The permutations' seed (only the stratified kinds have permutations).
        if self.kind != SamplerKind::Independent {
            self.pixel_seed = mix64(pixel ^ self.seed.rotate_left(32) ^ 0x2545_f491_4f6c_dd1d) as u32;
        }
        if self.kind == SamplerKind::LowDiscrepancy {
            let s = mix64(u64::from(self.pixel_seed) ^ 0x98bc_51ab_48bc_48eb);
            self.scramble = (s as u32, (s >> 32) as u32);
        }
        self.sample = sample;
        self.dimension = 0;
    }

    /// The next uniform number in `[0, 1)`.
    #[inline(always)]
    pub fn next_1d(&mut self) -> f32 {
        match self.kind {
            SamplerKind::Independent => self.rng.next_f32(),
            SamplerKind::Stratified | SamplerKind::Multijitter | SamplerKind::Orthogonal => {
                let p = permute(self.sample, self.count, self.dimension_seed());
                let j = self.rng.next_f32();
                ((p as f32 + j) / self.count as f32).min(ONE_MINUS_EPSILON)
            }
            SamplerKind::LowDiscrepancy => {
                let i = permute(self.sample, self.count, self.dimension_seed());
                radical_inverse_2(i, self.scramble.0)
            }
        }
    }

    /// The next uniform point in `[0, 1)²`.
    #[inline(always)]
    pub fn next_2d(&mut self) -> Vec2 {
        match self.kind {
            SamplerKind::Independent => Vec2::new(self.rng.next_f32(), self.rng.next_f32()),
            SamplerKind::Stratified => {
                let p = permute(self.sample, self.count, self.dimension_seed());
                let (y, x) = (p / self.resolution, p % self.resolution);
                let (jx, jy) = (self.rng.next_f32(), self.rng.next_f32());
                let inv = 1.0 / self.resolution as f32;
                Vec2::new(
                    ((x as f32 + jx) * inv).min(ONE_MINUS_EPSILON),
                    ((y as f32 + jy) * inv).min(ONE_MINUS_EPSILON),
                )
            }
            SamplerKind::LowDiscrepancy => {
                // The sample's point of the (0, 2)-sequence: the van der Corput and Sobol' radical inverses of
                // its index, each digitally shifted (XOR) by the pixel's scramble, which keeps the (0, m, 2)-net
                // property of the pixel's points.
                let i = permute(self.sample, self.count, self.dimension_seed());
                Vec2::new(radical_inverse_2(i, self.scramble.0), sobol_2(i, self.scramble.1))
            }
            SamplerKind::Multijitter | SamplerKind::Orthogonal => {
                // Kensler's correlated multi-jittering: the sample's cell in an m × n grid, then its position
                // within the cell on the finer grid, both shuffled by hashed permutations.
                let seed = self.dimension_seed();
                let (m, n) = (self.resolution, self.resolution);
                let s = permute(self.sample, self.count, seed.wrapping_mul(0x51633e2d));
                let (sx, sy) = (s % m, s / m);
                let px = permute(sx, m, seed.wrapping_mul(0x68bc21eb));
                let py = permute(sy, n, seed.wrapping_mul(0x02e5be93));
                let (jx, jy) = (self.rng.next_f32(), self.rng.next_f32());
                let x = (sx as f32 + (py as f32 + jx) / n as f32) / m as f32;
                let y = (sy as f32 + (px as f32 + jy) / m as f32) / n as f32;
                Vec2::new(x.min(ONE_MINUS_EPSILON), y.min(ONE_MINUS_EPSILON))
            }
        }
    }

    #[inline]
    fn dimension_seed(&mut self) -> u32 {
        let d = self.dimension;
        self.dimension += 1;
        self.pixel_seed.wrapping_add(d.wrapping_mul(0x9e37_79b9))
    }

    /// The plain random stream of this sample (for the report's integrator, whose pattern is its own).
    #[inline]
    pub fn rng(&mut self) -> &mut Rng {
        &mut self.rng
    }
}

/// The base-2 radical inverse of `i` (its bits mirrored about the binary point), digitally shifted by
/// `scramble`: the van der Corput sequence.
#[inline]
fn radical_inverse_2(i: u32, scramble: u32) -> f32 {
    ((i.reverse_bits() ^ scramble) >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// The second dimension of the Sobol' sequence (Sobol' 1967; the generator matrix of the (0, 2)-sequence),
/// digitally shifted by `scramble`.
#[inline]
fn sobol_2(mut i: u32, mut scramble: u32) -> f32 {
    let mut v = 1u32 << 31;
    while i != 0 {
        if i & 1 != 0 {
            scramble ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    (scramble >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// The largest float below 1.
pub(crate) const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;
