//! The SIMD kernels are fast only if every intrinsic they call is compiled into them: an intrinsic is a
//! function with its own target features, and a caller without those features (a closure the compiler keeps
//! out of line inside an AVX entry point, an `array::map` callback) cannot inline it, so each vector operation
//! becomes a call through memory. Nothing else notices: the answers stay right and only the speed falls (a
//! slab-test closure left out of line made the bunny path-tracer render take 37 % longer). This test lists the
//! symbols of the optimised `raylab` binary and fails on any out-of-line `core::arch` x86 intrinsic.

use std::process::Command;

#[test]
fn no_simd_intrinsic_is_compiled_out_of_line() {
    if cfg!(debug_assertions) {
        eprintln!("skipped: an unoptimised build inlines nothing (run with --release)");
        return;
    }
    let exe = env!("CARGO_BIN_EXE_raylab");
    let out = match Command::new("nm").arg("-C").arg(exe).output() {
        Ok(out) if out.status.success() => out,
        _ => {
            eprintln!("skipped: `nm` (binutils) is not available to list the binary's symbols");
            return;
        }
    };
    let symbols = String::from_utf8_lossy(&out.stdout);
    // `_xgetbv` is the feature detection's own (std_detect), called once per process.
    let outlined: Vec<&str> =
        symbols.lines().filter(|l| l.contains("core_arch::x86") && !l.contains("_xgetbv")).collect();
    assert!(outlined.is_empty(), "intrinsics compiled out of line (a caller lost its target features):\n{}", {
        outlined.join("\n")
    });
}
