//! Compiles the start-up CPU check (`src/cpu.c`, see `src/cpu.rs`) for the x86-64 baseline,
//! with one check for each extension the Rust code is compiled to use.

use std::fmt::Write;

/// Rust's name of an extension and GCC's (`__builtin_cpu_supports`), for those of the x86-64
/// levels v2 to v4 and a few more that `-C target-cpu` names often turn on.
const NAMES: [(&str, &str); 24] = [
    ("cmpxchg16b", "cmpxchg16b"),
    ("popcnt", "popcnt"),
    ("sse3", "sse3"),
    ("ssse3", "ssse3"),
    ("sse4.1", "sse4.1"),
    ("sse4.2", "sse4.2"),
    ("avx", "avx"),
    ("avx2", "avx2"),
    ("fma", "fma"),
    ("f16c", "f16c"),
    ("bmi1", "bmi"),
    ("bmi2", "bmi2"),
    ("lzcnt", "lzcnt"),
    ("movbe", "movbe"),
    ("xsave", "xsave"),
    ("avx512f", "avx512f"),
    ("avx512bw", "avx512bw"),
    ("avx512cd", "avx512cd"),
    ("avx512dq", "avx512dq"),
    ("avx512vl", "avx512vl"),
    ("aes", "aes"),
    ("pclmulqdq", "pclmul"),
    ("sha", "sha"),
    ("adx", "adx"),
];

/// Every x86-64 CPU has these: nothing to check.
const BASELINE: [&str; 4] = ["fxsr", "sse", "sse2", "x87"];

fn main() {
    println!("cargo:rerun-if-changed=src/cpu.c");
    println!("cargo:rerun-if-changed=build.rs");
    let x86_64 = std::env::var("CARGO_CFG_TARGET_ARCH").as_deref() == Ok("x86_64");
    let features = std::env::var("CARGO_CFG_TARGET_FEATURE").unwrap_or_default();
    let mut checks = String::new();
    let mut checked = Vec::new();
    let mut unknown = Vec::new();
    for feature in features.split(',').filter(|f| x86_64 && !f.is_empty()) {
        match NAMES.iter().find(|(rust, _)| *rust == feature) {
            Some((rust, gcc)) => {
                writeln!(checks, "X(\"{rust}\", \"{gcc}\")").unwrap();
                checked.push(feature);
            }
            None if BASELINE.contains(&feature) => {}
            None => unknown.push(feature),
        }
    }
    // `gnomon::cpu::EXTENSIONS` (and `gnomon info`, and the Python module's CPU_EXTENSIONS).
    println!(
        "cargo:rustc-env=GNOMON_CPU_EXTENSIONS={}",
        checked.join(",")
    );
    // The check is for GCC or clang on a Unix (`__builtin_cpu_supports`, `write`, `_exit`);
    // elsewhere `gnomon::cpu` checks nothing.
    if !x86_64 || std::env::var("CARGO_CFG_TARGET_FAMILY").as_deref() != Ok("unix") {
        return;
    }
    if !unknown.is_empty() {
        println!(
            "cargo:warning=the start-up CPU check does not know, and so does not check: {}",
            unknown.join(", ")
        );
    }
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap());
    std::fs::write(out.join("gnomon_cpu_checks.h"), checks).unwrap();
    cc::Build::new()
        .file("src/cpu.c")
        .include(&out)
        // The baseline, not rustc's `-C target-cpu`, which cc would otherwise pass on.
        .inherit_rustflags(false)
        .flag("-march=x86-64")
        .flag("-mtune=generic")
        .warnings(true)
        .compile("gnomon_cpu");
}
