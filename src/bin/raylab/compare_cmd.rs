//! `raylab compare IMAGE REFERENCE`: Mitsuba 3's statistical render test, or a plain difference summary.

use clap::Args;
use raylab::image::compare::{self, CompareError};
use raylab::image::{ImageError, read_linear_image};
use raylab::render::{OutputFormat, write_rgb8};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Options of `raylab compare`.
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct CompareArgs {
    /// The image under test (.exr, .pfm, .hdr, .png, ...; linear, 8-bit formats decoded from sRGB).
    pub image: PathBuf,

    /// The reference image, of the same size.
    pub reference: PathBuf,

    /// The reference's per-sample variance (e.g. Mitsuba's `*_ref_rgb_var.exr`): runs Mitsuba's z-test.
    /// Without it, only the relative MSE is checked.
    #[arg(long, value_name = "VAR")]
    pub variance: Option<PathBuf>,

    /// Samples per pixel of IMAGE [default: Mitsuba's test budget, 2,000,000 / pixels].
    #[arg(long, value_name = "N", requires = "variance")]
    pub spp: Option<u32>,

    /// Write a false-colour error image (.png or .ppm): per-pixel z over the critical z in viridis, failing
    /// pixels red; without --variance, the relative error (saturating at 100 %).
    #[arg(long, value_name = "FILE.png")]
    pub error: Option<PathBuf>,

    /// Without --variance: the largest relative MSE that passes.
    #[arg(long, value_name = "X", default_value_t = 1e-3, conflicts_with = "variance")]
    pub max_rel_mse: f64,
}

fn read(path: &Path) -> Result<raylab::render::Image, String> {
    read_linear_image(path).map_err(|e: ImageError| e.to_string())
}

fn compare_err(e: CompareError, args: &CompareArgs) -> String {
    match e {
        CompareError::SizeMismatch { what: "variance", .. } => {
            format!("'{}': {e}", args.variance.as_ref().unwrap_or(&args.image).display())
        }
        _ => format!("'{}': {e}", args.image.display()),
    }
}

/// The comparison: `Ok(passed)` or a usage error.
fn compare(args: &CompareArgs) -> Result<bool, String> {
    if let Some(e) = &args.error {
        OutputFormat::for_path(e).map_err(|e| e.to_string())?;
    }
    if args.spp == Some(0) {
        return Err("--spp must be at least 1".into());
    }
    if args.max_rel_mse.is_nan() || args.max_rel_mse < 0.0 {
        return Err(format!("--max-rel-mse must be a non-negative number, not {}", args.max_rel_mse));
    }
    let image = read(&args.image)?;
    let reference = read(&args.reference)?;
    let diff = compare::difference(&image, &reference).map_err(|e| compare_err(e, args))?;
    let (passed, line, rgb) = match &args.variance {
        Some(var_path) => {
            let variance = read(var_path)?;
            let spp = args.spp.unwrap_or_else(|| compare::mitsuba_spp(reference.pixels.len() as u64));
            let z = compare::z_test(&image, &reference, &variance, spp).map_err(|e| compare_err(e, args))?;
            let (x, y) = z.worst_pixel;
            let line = format!(
                "{}: {:.1} of {} pixels pass the z-test (need {:.1}); worst z {:.3} at ({x}, {y}), min p {:.3e}, \
                 alpha {:.3e}, spp {}; relative MSE {:.4e}",
                if z.passed { "PASS" } else { "FAIL" },
                z.pixels_passing(),
                z.pixels(),
                z.pixels_required(),
                z.worst_z,
                z.min_p,
                z.alpha,
                z.spp,
                diff.rel_mse
            );
            (z.passed, line, args.error.as_ref().map(|_| z.error_rgb8()))
        }
        None => {
            let passed = diff.rel_mse <= args.max_rel_mse;
            let (x, y) = diff.max_abs_pixel;
            let line = format!(
                "{}: relative MSE {:.4e} (limit {:.1e}); RMSE {:.4e}, mean |diff| {:.4e}, max |diff| {:.4e} at ({x}, {y}), \
                 {} pixels{}",
                if passed { "PASS" } else { "FAIL" },
                diff.rel_mse,
                args.max_rel_mse,
                diff.rmse,
                diff.mean_abs,
                diff.max_abs,
                reference.pixels.len(),
                if diff.nonfinite > 0 { format!(", {} non-finite values", diff.nonfinite) } else { String::new() }
            );
            (passed, line, args.error.as_ref().map(|_| diff.error_rgb8()))
        }
    };
    if let (Some(path), Some(rgb)) = (&args.error, rgb) {
        write_rgb8(path, reference.width, reference.height, &rgb).map_err(|e| e.to_string())?;
    }
    // A closed pipe (`| head`) is not an error of the comparison.
    let _ = writeln!(std::io::stdout(), "{line}");
    Ok(passed)
}

/// Runs `raylab compare`: exit 0 on pass, 1 on fail, 2 on bad input (a missing or unreadable file, sizes that
/// differ, a bad option).
pub fn run(args: &CompareArgs) -> ExitCode {
    match compare(args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("raylab: error: {e}");
            ExitCode::from(2)
        }
    }
}
