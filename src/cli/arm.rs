//! `gnomon arm`: the arm as URDF and MJCF (`gnomon::robot`), for Pinocchio, Drake, RViz and
//! MuJoCo.

use clap::Args;
use gnomon::error::InputError;
use gnomon::io::AtomicFile;
use gnomon::{Arm, GnomonError, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub(super) struct ArmArgs {
    /// The arm: a job file (its `arm`) or a JSON arm object; the default arm when not given.
    #[arg(long)]
    arm: Option<PathBuf>,
    /// Write the URDF here.
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Write the MJCF (MuJoCo) here.
    #[arg(long)]
    mjcf: Option<PathBuf>,
}

fn bad(message: String) -> GnomonError {
    InputError::BadOption {
        option: "arm",
        message,
    }
    .into()
}

fn read_arm(path: &Path) -> Result<Arm> {
    let text = std::fs::read_to_string(path).map_err(|e| GnomonError::io(path, e))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    let object = match value.get("sets") {
        Some(_) => value.get("arm").cloned().unwrap_or(serde_json::json!({})),
        None => value,
    };
    let arm: Arm =
        serde_json::from_value(object).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    arm.validate()?;
    Ok(arm)
}

pub(super) fn run(a: ArmArgs) -> Result<()> {
    if a.urdf.is_none() && a.mjcf.is_none() {
        return Err(bad(
            "nothing to write: give --urdf FILE and/or --mjcf FILE".into()
        ));
    }
    gnomon::io::refuse_same_paths(&[
        ("--arm", a.arm.as_ref()),
        ("--urdf", a.urdf.as_ref()),
        ("--mjcf", a.mjcf.as_ref()),
    ])?;
    let arm = match &a.arm {
        Some(p) => read_arm(p)?,
        None => Arm::default(),
    };
    let mut files = vec![];
    for (path, text) in [
        (&a.urdf, gnomon::robot::urdf as fn(&Arm) -> String),
        (&a.mjcf, gnomon::robot::mjcf),
    ] {
        if let Some(p) = path {
            let mut f = AtomicFile::create(p)?;
            f.write_all(text(&arm).as_bytes())
                .map_err(|e| GnomonError::io(p, e))?;
            files.push(f);
        }
    }
    for f in files {
        f.commit()?;
    }
    Ok(())
}
