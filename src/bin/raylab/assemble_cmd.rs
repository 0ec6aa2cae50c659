//! `raylab assemble PART... -o IMAGE`: the whole image from windows of one render (`raylab render --crop` or
//! `--part`, rendered apart), bit for bit.

use crate::render_cmd::CmdError;
use clap::Args;
use raylab::image::assemble::{AssembleError, Assembler};
use raylab::image::{ReadLimits, read_image_with};
use raylab::render::{OutputFormat, write_image};
use std::path::PathBuf;

/// Options of `raylab assemble`.
#[derive(Args, Debug)]
pub struct AssembleArgs {
    /// The parts: .exr files written by `raylab render --crop` or `--part` (each records where it lies in the
    /// whole image); they must cover it, and may overlap where they agree.
    #[arg(required = true, value_name = "PART")]
    pub parts: Vec<PathBuf>,

    /// The whole image: .exr or .pfm (linear float), .png or .ppm (8-bit sRGB).
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,

    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Reads the parts, puts them together and writes the whole image.
pub fn run(args: &AssembleArgs) -> Result<(), CmdError> {
    let usage = CmdError::Usage;
    OutputFormat::for_path(&args.output).map_err(|e| usage(e.to_string()))?;
    let inputs: Vec<&std::path::Path> = args.parts.iter().map(PathBuf::as_path).collect();
    crate::outputs::check_outputs(&[("-o", args.output.as_path())], &inputs).map_err(usage)?;
    // The reader refuses a display window past these limits too, so the whole image is bounded by them; the
    // parts are read one at a time.
    let limits = ReadLimits::default();
    let name = |k: usize| raylab::text::quote(&args.parts[k].display().to_string());
    let explain = |e: AssembleError| {
        CmdError::Runtime(match e {
            AssembleError::WholeSizes { part, width, height, first_width, first_height } => format!(
                "{} is a window of a {width}x{height} image, {} of a {first_width}x{first_height} one: not parts \
                 of one render",
                name(part),
                name(0)
            ),
            AssembleError::Outside { part, .. } => format!("{}: {e}", name(part)),
            AssembleError::Disagree { first, second, x, y } => format!(
                "{} and {} overlap at pixel ({x}, {y}) with different values: not windows of one render",
                name(first),
                name(second)
            ),
            AssembleError::Uncovered { .. } => format!("{e}: a part is missing"),
            AssembleError::NoParts => e.to_string(),
        })
    };
    let mut whole: Option<Assembler> = None;
    for path in &args.parts {
        let read = read_image_with(path, &limits).map_err(|e| CmdError::Runtime(e.to_string()))?;
        let placement = read.placement;
        let image = read.into_linear();
        let assembler = whole.get_or_insert_with(|| Assembler::for_part(&image, placement));
        assembler.add(&image, placement).map_err(explain)?;
    }
    let whole = whole.ok_or(AssembleError::NoParts).and_then(Assembler::finish).map_err(explain)?;
    let (w, h) = (whole.width, whole.height);
    write_image(&args.output, &whole).map_err(|e| CmdError::Runtime(e.to_string()))?;
    if !args.quiet {
        println!("wrote {} ({w}x{h}) from {} parts", args.output.display(), args.parts.len());
    }
    Ok(())
}
