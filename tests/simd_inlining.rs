//! The SIMD kernels are fast only if every intrinsic they call is compiled into them: an intrinsic is a
//! function with its own target features, and a caller compiled without those features cannot inline it, so
//! each vector operation becomes a call through memory. That happens to code that only reaches the kernels
//! by inlining: a closure defined in an `#[inline(always)]` helper without the features, which the compiler
//! then keeps out of line, or an `array::map` callback. Nothing else notices: the answers stay right and only
//! the speed falls, by as much as a third of a render (BENCHMARKS.md, "The fused slab test"). This test lists
//! the symbols of the optimised `raylab` binary and fails on any out-of-line `core::arch` x86 function.
#![cfg(target_arch = "x86_64")]

use std::process::Command;

#[test]
fn no_simd_intrinsic_is_compiled_out_of_line() {
    if cfg!(debug_assertions) {
        println!("skipped: an unoptimised build inlines nothing (run with --release)");
        return;
    }
    let exe = env!("CARGO_BIN_EXE_raylab");
    let out = match Command::new("nm").arg("-C").arg(exe).output() {
        Ok(out) => out,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            println!("skipped: `nm` (binutils) is not installed to list the binary's symbols");
            return;
        }
        Err(e) => panic!("nm {exe}: {e}"),
    };
    assert!(out.status.success(), "nm {exe} failed: {}", String::from_utf8_lossy(&out.stderr));
    let symbols = String::from_utf8_lossy(&out.stdout);
    // A stripped binary, or names nm cannot demangle, would make the check below vacuous.
    assert!(symbols.contains("raylab::accel::"), "nm listed none of raylab's own functions in {exe}");
    // Lines are `address type name`; functions are of type t or T. `_xgetbv` is the feature detection's own
    // (std_detect), called once per process. Trait impls on the vector types (`<core::core_arch::x86::__m256 as
    // Debug>::fmt`) start with `<` and are not intrinsics.
    let outlined: Vec<&str> = symbols
        .lines()
        .filter(|line| {
            let mut fields = line.splitn(3, ' ');
            let (_, kind, name) = (fields.next(), fields.next(), fields.next().unwrap_or(""));
            matches!(kind, Some("t" | "T")) && name.starts_with("core::core_arch::x86") && !name.contains("_xgetbv")
        })
        .collect();
    assert!(outlined.is_empty(), "intrinsics compiled out of line (a caller lost its target features):\n{}", {
        outlined.join("\n")
    });
}
