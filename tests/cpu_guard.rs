//! The start-up CPU check (`gnomon::cpu`): the binary, run under qemu's user-mode emulator on
//! CPU models without the extensions this build uses, says which are missing and exits 2
//! (instead of dying of an illegal instruction); on a model with them it runs.
//!
//! What each model lacks is Intel's documentation of those CPUs, not the check's answer:
//! Westmere (2010) has SSE4.2, POPCNT and CMPXCHG16B but no AVX; Sandy Bridge (2011) adds AVX
//! and XSAVE, but not AVX2, FMA, BMI1/2, LZCNT, MOVBE or F16C; Haswell (2013) has all of
//! x86-64-v3. The expectations are that list met with what the build uses
//! (`gnomon::cpu::EXTENSIONS`), so a baseline build (the default) is expected to run on all three.
//!
//! The same models check the kernel's run-time path (`gnomon::cpu::Path`): Westmere gets the
//! baseline path, Haswell the AVX2 one, whatever the host has, and a sweep's figures on the two
//! agree to rounding; forcing the AVX2 path on Westmere is refused by name.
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
    under_with(model, args, &[])
}

/// [`under`] with environment variables `env` set.
fn under_with(model: &str, args: &[&str], env: &[(&str, &str)]) -> Option<Output> {
    let run = Command::new("qemu-x86_64")
        .args(["-cpu", model, env!("CARGO_BIN_EXE_gnomon")])
        .args(args)
        .envs(env.iter().copied())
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
    assert!(stderr.contains("any x86-64 CPU"), "{stderr}");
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
        // A build with `-C target-cpu` in RUSTFLAGS: its extensions are listed.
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

/// `gnomon info`'s line naming the kernel's path, under `model`. No Vulkan driver is offered
/// (the GPU part of `info` would run lavapipe's shader compiler under the emulator).
fn path_line(model: &str) -> Option<String> {
    let no_gpu = [
        ("WGPU_BACKEND", "vulkan"),
        ("VK_ICD_FILENAMES", "/nonexistent.json"),
    ];
    let o = under_with(model, &["info"], &no_gpu)?;
    assert!(o.status.success(), "{model}: {}", common::bin::stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let line = stdout
        .lines()
        .find(|l| l.starts_with("CPU path of the f64 kernels"))
        .unwrap_or_else(|| panic!("no path line: {stdout}"));
    Some(line.to_owned())
}

#[test]
fn each_cpu_model_gets_the_path_its_instructions_allow() {
    let (Some(old), Some(new)) = (path_line("Westmere"), path_line("Haswell-noTSX")) else {
        return;
    };
    assert!(old.contains(": baseline (detected"), "{old}");
    assert!(new.contains(": avx2 (detected"), "{new}");
}

#[test]
fn forcing_the_avx2_path_on_a_cpu_without_it_is_refused_by_name() {
    let Some(o) = under_with("Westmere", &["paper"], &[("GNOMON_CPU", "avx2")]) else {
        return;
    };
    let stderr = common::bin::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("GNOMON_CPU=avx2 asks for the avx2 path, but this CPU lacks avx2, fma"),
        "{stderr}"
    );
    assert!(
        o.stdout.is_empty(),
        "nothing ran: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    // A name that is no path is refused on any CPU.
    let o = common::bin::command()
        .args(["info"])
        .env("GNOMON_CPU", "avx512")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(common::bin::stderr(&o).contains("\"avx512\" is not a CPU path"));
}

/// A sweep's summary table (CSV, every float in full) under `model`, with `extra` flags.
fn sweep_under(model: &str, dir: &std::path::Path, extra: &[&str]) -> Option<Vec<Vec<String>>> {
    let out = dir.join(format!("{model}{}.csv", extra.join("")));
    let mut args = vec!["sweep", "--sets", "60", "--seed", "11", "--samples", "333"];
    args.extend(["--backend", "cpu", "--out", out.to_str().unwrap()]);
    args.extend(extra);
    let o = under(model, &args)?;
    assert!(o.status.success(), "{model}: {}", common::bin::stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    Some(
        text.lines()
            .map(|l| l.split(',').map(str::to_owned).collect())
            .collect(),
    )
}

/// The constant-rate kernel (`eval/uniform.rs`) and the jet kernel of the other time laws
/// (`eval/mod.rs`) each run on both paths.
#[test]
fn a_sweep_on_the_baseline_path_gives_the_avx2_paths_figures() {
    sweeps_agree(&[]);
}

#[test]
fn a_rest_to_rest_sweep_on_the_baseline_path_gives_the_avx2_paths_figures() {
    sweeps_agree(&["--duration", "6"]);
}

fn sweeps_agree(extra: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let (Some(old), Some(new)) = (
        sweep_under("Westmere", dir.path(), extra),
        sweep_under("Haswell-noTSX", dir.path(), extra),
    ) else {
        return;
    };
    assert_eq!(old[0], new[0], "one header");
    assert_eq!(old.len(), new.len());
    assert!(old.len() > 60, "a row per set");
    let mut compared = 0;
    let mut differ = 0;
    for col in 0..old[0].len() {
        let parse = |rows: &[Vec<String>]| -> Option<Vec<f64>> {
            rows[1..]
                .iter()
                .map(|r| r[col].parse::<f64>().ok())
                .collect()
        };
        let (Some(a), Some(b)) = (parse(&old), parse(&new)) else {
            // Not a number column (names, messages): equal as text.
            for (ra, rb) in old.iter().zip(&new) {
                assert_eq!(ra[col], rb[col], "{}", old[0][col]);
            }
            continue;
        };
        let scale = b
            .iter()
            .filter(|v| v.is_finite())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        for (x, y) in a.iter().zip(&b) {
            assert!(
                x == y || (x - y).abs() <= 1e-13 * scale.max(1e-300),
                "{}: baseline {x}, avx2 {y}",
                old[0][col]
            );
            differ += usize::from(x != y);
        }
        compared += a.len();
    }
    assert!(compared > 60 * 10, "the figures are compared");
    // The paths are different code (fused multiply-adds on one): some figures differ in
    // their last bits, so this is a comparison of two computations, not of one with itself.
    assert!(
        differ > 0,
        "every figure bit-equal: was the same path run twice?"
    );
}
