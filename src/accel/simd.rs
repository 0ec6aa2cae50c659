//! Which SIMD instruction set the traversal kernels run with, chosen at run time.
//!
//! raylab is compiled for baseline x86-64 (SSE2), so that one binary runs everywhere; the hot kernels are
//! compiled a second and third time inside `#[target_feature]` entry points (AVX2 + FMA, and AVX-512 F/VL on
//! top), and each query takes the path chosen here. The paths compute the same floating-point operations in the
//! same order (no fused multiply-adds: Rust never contracts `a * b + c`, and the kernels call no `mul_add`), so
//! they answer every query identically; only their speed differs.
//!
//! `RAYLAB_SIMD=baseline|avx2|avx512` forces a path; unset, empty or `auto`, the best the processor supports is
//! taken. The variable is read once, at the first query. A path the processor lacks, or an unknown value, is
//! not an error (a render should not stop for it): a warning goes to standard error and the best supported path
//! at or below the one asked for is used. Tests switch paths with [`force`].

use std::sync::atomic::{AtomicU8, Ordering};

/// A SIMD path of the traversal kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SimdPath {
    /// SSE2 only: four boxes per operation.
    Baseline = 1,
    /// AVX2 and FMA: eight boxes per operation.
    Avx2 = 2,
    /// AVX-512 F and VL: the AVX2 kernels with the AVX-512 encodings and mask registers available.
    Avx512 = 3,
}

impl SimdPath {
    /// Every path, slowest first.
    pub const ALL: [SimdPath; 3] = [SimdPath::Baseline, SimdPath::Avx2, SimdPath::Avx512];

    /// The name `RAYLAB_SIMD` takes.
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Baseline => "baseline",
            SimdPath::Avx2 => "avx2",
            SimdPath::Avx512 => "avx512",
        }
    }

    /// The path called `name`, if there is one.
    pub fn parse(name: &str) -> Option<SimdPath> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Whether this processor can run the path.
    pub fn is_available(self) -> bool {
        match self {
            SimdPath::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => {
                is_x86_feature_detected!("avx2")
                    && is_x86_feature_detected!("fma")
                    && is_x86_feature_detected!("bmi1")
                    && is_x86_feature_detected!("bmi2")
                    && is_x86_feature_detected!("lzcnt")
            }
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => {
                SimdPath::Avx2.is_available()
                    && is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    fn from_u8(v: u8) -> SimdPath {
        match v {
            2 => SimdPath::Avx2,
            3 => SimdPath::Avx512,
            _ => SimdPath::Baseline,
        }
    }
}

/// The paths this processor can run, slowest first.
pub fn available() -> Vec<SimdPath> {
    SimdPath::ALL.into_iter().filter(|p| p.is_available()).collect()
}

/// The fastest available path at or below `want`.
fn best_up_to(want: SimdPath) -> SimdPath {
    SimdPath::ALL.into_iter().rev().find(|p| *p <= want && p.is_available()).unwrap_or(SimdPath::Baseline)
}

/// The path `RAYLAB_SIMD` asks for (see the module documentation), with the warning to print if any.
fn from_env(value: Option<&str>) -> (SimdPath, Option<String>) {
    let best = best_up_to(SimdPath::Avx512);
    match value.map(str::trim) {
        None | Some("") | Some("auto") => (best, None),
        Some(v) => match SimdPath::parse(v) {
            Some(p) if p.is_available() => (p, None),
            Some(p) => {
                let got = best_up_to(p);
                (got, Some(format!("RAYLAB_SIMD={v}: not supported by this processor, using {}", got.name())))
            }
            None => (
                best,
                Some(format!("RAYLAB_SIMD={v}: unknown (valid: auto, baseline, avx2, avx512), using {}", best.name())),
            ),
        },
    }
}

/// The chosen path; 0 until the first query reads `RAYLAB_SIMD`.
static ACTIVE: AtomicU8 = AtomicU8::new(0);

/// The path queries run with now.
#[inline(always)]
pub fn active() -> SimdPath {
    match ACTIVE.load(Ordering::Relaxed) {
        0 => init(),
        v => SimdPath::from_u8(v),
    }
}

#[cold]
fn init() -> SimdPath {
    let (path, warning) = from_env(std::env::var("RAYLAB_SIMD").ok().as_deref());
    // Only the first thread to get here prints and stores; the others take its answer.
    match ACTIVE.compare_exchange(0, path as u8, Ordering::Relaxed, Ordering::Relaxed) {
        Ok(_) => {
            if let Some(w) = warning {
                eprintln!("warning: {w}");
            }
            path
        }
        Err(v) => SimdPath::from_u8(v),
    }
}

/// Makes every following query, on every thread, run with `path` (for tests and measurements); an error if the
/// processor cannot run it.
pub fn force(path: SimdPath) -> Result<(), String> {
    if !path.is_available() {
        return Err(format!("SIMD path {} is not supported by this processor", path.name()));
    }
    ACTIVE.store(path as u8, Ordering::Relaxed);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_variable_chooses_an_available_path_and_warns_otherwise() {
        let best = best_up_to(SimdPath::Avx512);
        assert_eq!(from_env(None), (best, None));
        assert_eq!(from_env(Some("auto")), (best, None));
        assert_eq!(from_env(Some("baseline")), (SimdPath::Baseline, None));
        let (p, w) = from_env(Some("sse9"));
        assert_eq!(p, best);
        assert!(w.unwrap().contains("unknown"));
        for want in SimdPath::ALL {
            let (p, w) = from_env(Some(want.name()));
            assert!(p <= want && p.is_available());
            assert_eq!(w.is_some(), !want.is_available());
        }
        assert!(available().contains(&SimdPath::Baseline));
    }
}
