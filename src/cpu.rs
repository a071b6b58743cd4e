//! The CPU extensions this build was compiled to use, against the CPU it runs on.
//!
//! `.cargo/config.toml` compiles for x86-64-v3 (AVX2, FMA, BMI1/2, ...), so that the f64
//! kernel's four lanes are single instructions. Such a binary on a CPU without them would die
//! of an illegal instruction in its first steps (in the argument parser, seen under
//! `qemu-x86_64 -cpu Westmere`). The command line ([`exit_if_unsupported`]) and the Python
//! module (through ctypes, before the module is initialised) ask first and say what is missing.
//!
//! The check is C (`src/cpu.c`), compiled by `build.rs` for the x86-64 baseline:
//! - Rust code here is compiled for x86-64-v3, and the compiler may use AVX anywhere, even in
//!   the check (a first version in Rust, bit operations on CPUID's words, died on a `vmovd`:
//!   its loop over an array of bits had been vectorised). Rust can enable an extension for a
//!   function, not disable one.
//! - std's `is_x86_feature_detected!` answers `true`, without asking, for an extension the
//!   build enables; GCC's `__builtin_cpu_supports` asks CPUID, and XCR0 for the AVX register
//!   state that the operating system must save.
//!
//! It is built for x86-64 Unix targets (GCC or clang); elsewhere nothing is checked.
//! `tests/cpu_guard.rs` runs the binary, and `python/tests` the Python module, under qemu's
//! user-mode emulator on CPU models with and without the extensions.

/// The extensions beyond the x86-64 baseline that this build uses (and, on x86-64 Unix,
/// checks for at start), by their `target_feature` names, comma-separated; empty on other
/// architectures and for a baseline build.
pub const EXTENSIONS: &str = env!("GNOMON_CPU_EXTENSIONS");

#[cfg(all(target_arch = "x86_64", unix))]
extern "C" {
    fn gnomon_cpu_missing_c() -> *const std::ffi::c_char;
    fn gnomon_cpu_exit_if_unsupported_c();
}

/// Extensions this build uses that this CPU (or its operating system) does not offer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "this build of gnomon uses the CPU extensions {missing}, which this CPU lacks; rebuild it for \
     this CPU (without -C target-cpu=x86-64-v3: delete .cargo/config.toml)",
    missing = .missing.join(", ")
)]
pub struct UnsupportedCpu {
    /// The extensions missing, by their `target_feature` names.
    pub missing: Vec<String>,
}

/// The extensions this build uses that this CPU lacks, by their `target_feature` names, each
/// after a space (`" avx avx2 fma"`); null if none. Only C runs to answer, so this is safe to
/// call from a CPU that lacks them, through C's calling convention (the Python module exports
/// it for ctypes).
#[inline]
pub fn missing_raw() -> *const std::ffi::c_char {
    #[cfg(all(target_arch = "x86_64", unix))]
    // SAFETY: the C function takes nothing and returns null or a pointer to its static,
    // NUL-terminated buffer.
    return unsafe { gnomon_cpu_missing_c() };
    #[cfg(not(all(target_arch = "x86_64", unix)))]
    return std::ptr::null();
}

/// `Ok` when this CPU runs every extension the build uses. On a CPU that lacks some, the
/// `Err` is built by code compiled for this build's extensions; what runs before any Rust code
/// calls [`missing_raw`] or [`exit_if_unsupported`] instead.
pub fn check() -> Result<(), UnsupportedCpu> {
    let raw = missing_raw();
    if raw.is_null() {
        return Ok(());
    }
    // SAFETY: not null, so a NUL-terminated string in the C file's static buffer.
    let text = unsafe { std::ffi::CStr::from_ptr(raw) }.to_string_lossy();
    Err(UnsupportedCpu {
        missing: text.split_whitespace().map(str::to_owned).collect(),
    })
}

/// On a CPU that lacks an extension the build uses: says which on standard error, and exits
/// with status 2, with only C code run. Otherwise returns.
pub fn exit_if_unsupported() {
    #[cfg(all(target_arch = "x86_64", unix))]
    // SAFETY: the C function takes nothing; it returns, or writes to fd 2 and calls _exit.
    unsafe {
        gnomon_cpu_exit_if_unsupported_c();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_message_names_every_missing_extension_and_the_remedy() {
        let e = UnsupportedCpu {
            missing: vec!["avx2".into(), "fma".into()],
        };
        let text = e.to_string();
        assert!(text.contains("avx2, fma, which this CPU lacks"), "{text}");
        assert!(text.contains(".cargo/config.toml"), "{text}");
    }

    /// The tests run, so this CPU runs what the build uses: the check must let it (that it
    /// refuses a CPU without them is `tests/cpu_guard.rs`, under qemu).
    #[cfg(all(target_arch = "x86_64", unix))]
    #[test]
    fn this_cpu_runs_this_build() {
        assert_eq!(check(), Ok(()));
        assert!(missing_raw().is_null());
        exit_if_unsupported();
    }
}
