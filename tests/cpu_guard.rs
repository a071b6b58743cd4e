//! The start-up CPU check (`gnomon::cpu`): the binary, run under qemu's user-mode emulator on
//! CPU models without the extensions this build uses, says which are missing and exits 2
//! (instead of dying of an illegal instruction); on a model with them it runs.
//!
//! What each model lacks is Intel's documentation of those CPUs, not the check's answer:
//! Westmere (2010) has SSE4.2, POPCNT and CMPXCHG16B but no AVX; Sandy Bridge (2011) adds AVX
//! and XSAVE, but not AVX2, FMA, BMI1/2, LZCNT, MOVBE or F16C; Haswell (2013) has all of
//! x86-64-v3. The expectations are that list met with what the build uses
//! (`gnomon::cpu::EXTENSIONS`), so a baseline build is expected to run on all three.
#![cfg(all(target_arch = "x86_64", target_os = "linux"))]

mod common;

use std::process::{Command, Output};

const WESTMERE_LACKS: [&str; 9] = [
    "avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "lzcnt", "movbe", "xsave",
];
const SANDY_BRIDGE_LACKS: [&str; 7] = ["avx2", "bmi1", "bmi2", "f16c", "fma", "lzcnt", "movbe"];

/// `gnomon ARGS` under `qemu-x86_64 -cpu MODEL`; `None` (a skip) where qemu is not installed,
/// which under `CI` is a failure (.ci/run installs qemu-user).
fn under(model: &str, args: &[&str]) -> Option<Output> {
    let run = Command::new("qemu-x86_64")
        .args(["-cpu", model, env!("CARGO_BIN_EXE_gnomon")])
        .args(args)
        .output();
    match run {
        Ok(o) => Some(o),
        Err(e) if std::env::var_os("CI").is_some() => {
            panic!("CI is set and qemu-x86_64 does not run ({e}): apt-get install qemu-user")
        }
        Err(e) => {
            eprintln!("skipping: qemu-x86_64 does not run ({e}); with CI=1 this is a failure");
            None
        }
    }
}

/// The extensions of `lacks` that the build uses, in the build's order.
fn expected_missing(lacks: &[&str]) -> Vec<&'static str> {
    gnomon::cpu::EXTENSIONS
        .split(',')
        .filter(|e| lacks.contains(e))
        .collect()
}

/// The names after "extensions" and before ", which this CPU lacks" in the message.
fn named(stderr: &str) -> Vec<String> {
    let start = stderr
        .find("the CPU extensions")
        .expect("the message names extensions");
    let rest = &stderr[start + "the CPU extensions".len()..];
    let end = rest
        .find(", which this CPU lacks")
        .expect("the message ends its list");
    rest[..end].split_whitespace().map(str::to_owned).collect()
}

fn refuses_or_runs(model: &str, lacks: &[&str]) {
    let Some(o) = under(model, &["--version"]) else {
        return;
    };
    let stderr = common::bin::stderr(&o);
    let missing = expected_missing(lacks);
    if missing.is_empty() {
        assert!(o.status.success(), "{model}: {stderr}");
        return;
    }
    assert_eq!(o.status.code(), Some(2), "{model}: {:?} {stderr}", o.status);
    assert_eq!(named(&stderr), missing, "{model}: {stderr}");
    assert!(stderr.contains(".cargo/config.toml"), "{stderr}");
    assert!(o.stdout.is_empty(), "{model}: nothing else ran");
}

#[test]
fn a_cpu_without_avx_is_told_what_it_lacks_and_nothing_runs() {
    refuses_or_runs("Westmere", &WESTMERE_LACKS);
}

#[test]
fn a_cpu_with_avx_but_not_avx2_is_told_what_it_lacks() {
    refuses_or_runs("SandyBridge", &SANDY_BRIDGE_LACKS);
}

#[test]
fn a_cpu_with_every_extension_runs_the_tool() {
    let Some(o) = under("Haswell-noTSX", &["--version"]) else {
        return;
    };
    assert!(o.status.success(), "{}", common::bin::stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        stdout.trim(),
        format!("gnomon {}", env!("CARGO_PKG_VERSION"))
    );
}

#[test]
fn info_lists_the_extensions_the_build_uses() {
    let o = common::bin::gnomon(&["info"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    if gnomon::cpu::EXTENSIONS.is_empty() {
        assert!(!stdout.contains("CPU extensions"), "{stdout}");
    } else {
        // The repository builds for x86-64-v3 (.cargo/config.toml): AVX2 and FMA among them.
        let line = stdout
            .lines()
            .find(|l| l.starts_with("CPU extensions this build uses"))
            .unwrap_or_else(|| panic!("no extensions line: {stdout}"));
        // What rustc says it compiles for, against what build.rs listed.
        let compiled = [
            ("avx", cfg!(target_feature = "avx")),
            ("avx2", cfg!(target_feature = "avx2")),
            ("fma", cfg!(target_feature = "fma")),
            ("bmi2", cfg!(target_feature = "bmi2")),
            ("sse4.2", cfg!(target_feature = "sse4.2")),
        ];
        for (e, built) in compiled {
            let listed = line.split([' ', ',', ':']).any(|w| w == e);
            assert_eq!(listed, built, "{e} in {line}");
        }
    }
}
