//! Running the `gnomon` binary the tests were built with.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary, ready for arguments.
pub fn command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gnomon"))
}

/// Runs `gnomon ARGS...` to completion.
pub fn gnomon(args: &[&str]) -> Output {
    command()
        .args(args)
        .output()
        .expect("the gnomon binary runs")
}

/// Its stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Writes `text` to `dir/name`; returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("a test file is written");
    p
}

/// `gnomon eval --job JOB [--out OUT] [--summary SUMMARY] EXTRA...`.
#[allow(dead_code)] // not every test binary runs eval
pub fn eval_files(
    job: &Path,
    out: Option<&Path>,
    summary: Option<&Path>,
    extra: &[&str],
) -> Output {
    let mut args = vec!["eval", "--job", job.to_str().unwrap()];
    for (flag, path) in [("--out", out), ("--summary", summary)] {
        if let Some(p) = path {
            args.extend([flag, p.to_str().unwrap()]);
        }
    }
    args.extend(extra);
    gnomon(&args)
}
