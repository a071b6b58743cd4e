//! Which instructions this CPU gives the f64 kernels, and the extensions the build itself uses.
//!
//! # The kernel's path, chosen at run time
//! The build targets the x86-64 baseline, so the binary and the Python wheel run on any x86-64
//! CPU. The f64 kernels are compiled twice, for AVX2 and FMA and for the baseline (SSE2): the
//! constant-rate kernel (`eval/uniform.rs`, the sweep's hot path) and the jet kernel of the
//! other time laws (`eval/mod.rs`) over their lane type (`crate::lanes`), the gradients'
//! forward pass (`grad::forward`) as it is (its arrays of directions become 256-bit lanes). The
//! first call to [`Path::current`] asks the CPU which it has (std's `is_x86_feature_detected!`,
//! which reads CPUID and, for AVX, whether the operating system saves the registers) and keeps
//! the answer. `GNOMON_CPU=avx2|baseline` forces a path, for tests and benchmarks; forcing one
//! the CPU lacks is refused ([`Path::check`]: the command line and the Python module say so at
//! start, and the kernel never takes a path the CPU lacks).
//!
//! # The start-up check, for a build that uses extensions
//! A build for a CPU model (`RUSTFLAGS="-C target-cpu=native"`, say) may use its extensions
//! anywhere, and on a CPU without them would die of an illegal instruction in its first steps
//! (in the argument parser, seen under `qemu-x86_64 -cpu Westmere`). The command line
//! ([`exit_if_unsupported`]) and the Python module (through ctypes, before the module is
//! initialised) ask first and say what is missing. For the baseline build, the default, there
//! is nothing to check ([`EXTENSIONS`] is empty).
//!
//! The check is C (`src/cpu.c`), compiled by `build.rs` for the x86-64 baseline:
//! - Rust code compiled for extensions may use them anywhere, even in the check (a first
//!   version in Rust, bit operations on CPUID's words, died on a `vmovd`: its loop over an
//!   array of bits had been vectorised). Rust can enable an extension for a function, not
//!   disable one.
//! - std's `is_x86_feature_detected!` answers `true`, without asking, for an extension the
//!   build enables; GCC's `__builtin_cpu_supports` asks CPUID, and XCR0 for the AVX register
//!   state that the operating system must save.
//!
//! It is built for x86-64 Unix targets (GCC or clang); elsewhere nothing is checked.
//! `tests/cpu_guard.rs` runs the binary, and `python/tests` the Python module, under qemu's
//! user-mode emulator on CPU models with and without the extensions.

use std::sync::OnceLock;

/// The instructions the f64 kernels run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Path {
    /// Four f64 lanes in one AVX register, fused multiply-adds (x86-64 CPUs from 2013 on:
    /// Haswell, Zen).
    Avx2Fma,
    /// Four f64 lanes in two SSE2 registers, a multiply and an add where the other path fuses
    /// them (any x86-64 CPU; the only path elsewhere).
    Baseline,
}

/// `GNOMON_CPU` named a path that does not exist, or one this CPU lacks.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PathError {
    /// Not a path's name.
    #[error("GNOMON_CPU={value:?} is not a CPU path: give one of avx2, baseline (or leave it unset to detect)")]
    Unknown {
        /// The variable's value.
        value: String,
    },
    /// A path whose instructions this CPU does not have.
    #[error("GNOMON_CPU={name} asks for the {name} path, but this CPU lacks {lacks}; leave GNOMON_CPU unset (this CPU's best path is {best})", name = .path.name(), best = .best.name())]
    Unavailable {
        /// The path asked for.
        path: Path,
        /// What the CPU lacks, as `target_feature` names.
        lacks: String,
        /// The path detection would take.
        best: Path,
    },
}

impl Path {
    /// Every path, the best first.
    pub const ALL: [Path; 2] = [Path::Avx2Fma, Path::Baseline];

    /// The name `GNOMON_CPU` and `gnomon info` use.
    pub fn name(self) -> &'static str {
        match self {
            Path::Avx2Fma => "avx2",
            Path::Baseline => "baseline",
        }
    }

    /// Whether this CPU has the path's instructions (asked once per call; cheap after the
    /// first, std caches CPUID's answer).
    pub fn available(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            Path::Avx2Fma => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            Path::Avx2Fma => false,
            Path::Baseline => true,
        }
    }

    /// The extensions of the path this CPU does not have (`target_feature` names).
    fn lacks(self) -> Vec<&'static str> {
        match self {
            #[cfg(target_arch = "x86_64")]
            Path::Avx2Fma => [
                ("avx2", std::arch::is_x86_feature_detected!("avx2")),
                ("fma", std::arch::is_x86_feature_detected!("fma")),
            ]
            .into_iter()
            .filter(|&(_, has)| !has)
            .map(|(name, _)| name)
            .collect(),
            #[cfg(not(target_arch = "x86_64"))]
            Path::Avx2Fma => vec!["avx2", "fma"],
            Path::Baseline => vec![],
        }
    }

    /// The best path this CPU has.
    pub fn detected() -> Path {
        Path::ALL
            .into_iter()
            .find(|p| p.available())
            .unwrap_or(Path::Baseline)
    }

    /// The path the kernels take: `GNOMON_CPU`'s, or where it is unset the best this CPU has;
    /// where `GNOMON_CPU` is wrong ([`Path::check`] says how), the best this CPU has.
    pub fn current() -> Path {
        chosen().unwrap_or_else(|_| Path::detected())
    }

    /// The path the kernels take, or why `GNOMON_CPU` cannot be followed.
    pub fn check() -> Result<Path, PathError> {
        chosen()
    }
}

impl std::fmt::Display for Path {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `GNOMON_CPU` read and checked once.
fn chosen() -> Result<Path, PathError> {
    static CHOSEN: OnceLock<Result<Path, PathError>> = OnceLock::new();
    CHOSEN
        .get_or_init(|| parse(std::env::var("GNOMON_CPU").ok().as_deref()))
        .clone()
}

/// The path `GNOMON_CPU=value` asks for (`None` or empty: detect).
fn parse(value: Option<&str>) -> Result<Path, PathError> {
    let value = value.map(str::trim).unwrap_or("");
    if value.is_empty() {
        return Ok(Path::detected());
    }
    let path = Path::ALL
        .into_iter()
        .find(|p| p.name().eq_ignore_ascii_case(value))
        .ok_or_else(|| PathError::Unknown {
            value: value.to_owned(),
        })?;
    if path.available() {
        Ok(path)
    } else {
        Err(PathError::Unavailable {
            path,
            lacks: path.lacks().join(", "),
            best: Path::detected(),
        })
    }
}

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
     this CPU (without -C target-cpu in RUSTFLAGS or .cargo/config.toml: the default build runs on \
     any x86-64 CPU)",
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
        assert!(text.contains("any x86-64 CPU"), "{text}");
    }

    /// Names parse in any case, an empty value detects, anything else is refused by name;
    /// a path the CPU lacks is refused naming what it lacks.
    #[test]
    fn gnomon_cpu_values() {
        assert_eq!(parse(None), Ok(Path::detected()));
        assert_eq!(parse(Some(" ")), Ok(Path::detected()));
        assert_eq!(parse(Some("BASELINE")), Ok(Path::Baseline));
        let e = parse(Some("avx512")).unwrap_err();
        assert!(
            e.to_string().contains("\"avx512\" is not a CPU path"),
            "{e}"
        );
        match parse(Some("avx2")) {
            Ok(p) => assert!(p == Path::Avx2Fma && p.available()),
            Err(e) => {
                // (Westmere under qemu, where both are missing: tests/cpu_guard.rs.)
                let lacks = Path::Avx2Fma.lacks();
                assert!(!Path::Avx2Fma.available() && !lacks.is_empty());
                assert!(
                    e.to_string()
                        .contains(&format!("lacks {}", lacks.join(", "))),
                    "{e}"
                );
            }
        }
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
