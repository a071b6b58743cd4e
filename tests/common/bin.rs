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
