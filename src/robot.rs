//! The arm as a robot description for other tools: URDF (Pinocchio, Drake, RViz) and MJCF
//! (MuJoCo), with gnomon's joints, masses, centres of mass and inertias exactly (docs/model.md
//! §1, §7), so their rigid-body engines give gnomon's forces (python/tests/test_robot.py holds
//! them to it).
//!
//! | link | frame | joint to its parent |
//! | --- | --- | --- |
//! | `base` | frame (0) | - |
//! | `column` | turns with theta about z0 | `theta`: revolute about z at the origin, +-1e4 rad (unwrapped) |
//! | `guide` | `(x, y, z) = (e_phi, e_theta, e_r)` | `phi`: revolute about y at the pivot O2 = (0, 0, l1); 0 = up |
//! | `slider` | the guide's, at distance l along e_r (its origin is the tip P) | `l`: prismatic along z; its value is the distance O2-P |
//! | `tip` | P | fixed; the payload's point mass |
//!
//! Inertias are the bodies' central ones in the body frames: the guide's centre of mass at
//! `l2 / 2` along e_r, the slider's at `l - l3 / 2` (its frame origin less `l3 / 2`), the
//! payload at P. Only the column's `izz` enters the dynamics; its mass (not part of gnomon's
//! model, which never moves it) is written as gnomon's default 2 kg on the axis so that the
//! files are complete.

use crate::arm::{Arm, Body};
use quick_xml::events::{BytesDecl, Event};
use quick_xml::Writer;
use std::io;

/// A number as the files write it: the shortest text that reads back to the same f64.
fn num(x: f64) -> String {
    let mut b = ryu::Buffer::new();
    b.format(x).to_string()
}

fn vec3(v: [f64; 3]) -> String {
    format!("{} {} {}", num(v[0]), num(v[1]), num(v[2]))
}

/// A cylinder's radius from its inertia about its axis (`izz = m r^2 / 2`), for the visuals.
fn radius(b: &Body) -> f64 {
    if b.mass > 0.0 {
        (2.0 * b.izz / b.mass).sqrt()
    } else {
        0.01
    }
}

/// theta's range in the files: unwrapped, so wide.
const THETA_RANGE: f64 = 1e4;

fn limit(x: Option<f64>) -> f64 {
    // URDF requires an effort and a velocity limit on revolute and prismatic joints.
    x.unwrap_or(1e9)
}

/// The URDF of `arm`.
pub fn urdf(arm: &Arm) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    let (v, f) = (arm.limits.velocity, arm.limits.force);
    let written: io::Result<()> = (|| {
        w.write_event(Event::Decl(BytesDecl::new("1.0", None, None)))?;
        w.create_element("robot")
            .with_attribute(("name", "gnomon_rrp"))
            .write_inner_content(|w| {
                w.create_element("link")
                    .with_attribute(("name", "base"))
                    .write_empty()?;
                urdf_link(
                    w,
                    "column",
                    COLUMN_MASS,
                    [0.0, 0.0, arm.l1 / 2.0],
                    [arm.column.izz; 3],
                    Some((radius_column(arm), arm.l1, arm.l1 / 2.0)),
                )?;
                urdf_link(
                    w,
                    "guide",
                    arm.guide.mass,
                    [0.0, 0.0, arm.l2 / 2.0],
                    [arm.guide.ixx, arm.guide.iyy, arm.guide.izz],
                    Some((radius(&arm.guide), arm.l2, arm.l2 / 2.0)),
                )?;
                urdf_link(
                    w,
                    "slider",
                    arm.slider.mass,
                    [0.0, 0.0, -arm.l3 / 2.0],
                    [arm.slider.ixx, arm.slider.iyy, arm.slider.izz],
                    Some((radius(&arm.slider), arm.l3, -arm.l3 / 2.0)),
                )?;
                urdf_link(w, "tip", arm.payload, [0.0; 3], [0.0; 3], None)?;
                // Revolute rather than continuous: a continuous joint is (cos, sin) in some
                // engines' configurations (Pinocchio's), theta is one unwrapped angle here.
                urdf_joint(
                    w,
                    "theta",
                    "revolute",
                    "base",
                    "column",
                    [0.0; 3],
                    [0.0, 0.0, 1.0],
                    Some((-THETA_RANGE, THETA_RANGE, limit(f[0]), limit(v[0]))),
                )?;
                urdf_joint(
                    w,
                    "phi",
                    "revolute",
                    "column",
                    "guide",
                    [0.0, 0.0, arm.l1],
                    [0.0, 1.0, 0.0],
                    Some((0.0, std::f64::consts::FRAC_PI_2, limit(f[1]), limit(v[1]))),
                )?;
                let (lo, hi) = arm.reach();
                urdf_joint(
                    w,
                    "l",
                    "prismatic",
                    "guide",
                    "slider",
                    [0.0; 3],
                    [0.0, 0.0, 1.0],
                    Some((lo, hi, limit(f[2]), limit(v[2]))),
                )?;
                urdf_joint(
                    w,
                    "tip",
                    "fixed",
                    "slider",
                    "tip",
                    [0.0; 3],
                    [0.0, 0.0, 1.0],
                    None,
                )
            })?;
        Ok(())
    })();
    written.expect("writing into memory cannot fail");
    String::from_utf8(w.into_inner()).expect("the writer writes UTF-8")
}

/// The column's mass in the files (gnomon's default; the model never moves it).
const COLUMN_MASS: f64 = crate::arm::DEFAULT_MASSES[0];

fn radius_column(arm: &Arm) -> f64 {
    (2.0 * arm.column.izz / COLUMN_MASS).sqrt()
}

/// A link: its inertial (mass, centre of mass, diagonal inertia) and a cylinder along z of
/// `(radius, length, centre)` for visual and collision.
fn urdf_link(
    w: &mut Writer<Vec<u8>>,
    name: &str,
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 3],
    cylinder: Option<(f64, f64, f64)>,
) -> io::Result<()> {
    w.create_element("link")
        .with_attribute(("name", name))
        .write_inner_content(|w| {
            w.create_element("inertial").write_inner_content(|w| {
                w.create_element("origin")
                    .with_attribute(("xyz", vec3(com).as_str()))
                    .with_attribute(("rpy", "0 0 0"))
                    .write_empty()?;
                w.create_element("mass")
                    .with_attribute(("value", num(mass).as_str()))
                    .write_empty()?;
                let [ixx, iyy, izz] = inertia.map(num);
                w.create_element("inertia")
                    .with_attributes([
                        ("ixx", ixx.as_str()),
                        ("ixy", "0"),
                        ("ixz", "0"),
                        ("iyy", iyy.as_str()),
                        ("iyz", "0"),
                        ("izz", izz.as_str()),
                    ])
                    .write_empty()?;
                Ok(())
            })?;
            if let Some((r, length, centre)) = cylinder {
                for part in ["visual", "collision"] {
                    w.create_element(part).write_inner_content(|w| {
                        w.create_element("origin")
                            .with_attribute(("xyz", vec3([0.0, 0.0, centre]).as_str()))
                            .write_empty()?;
                        w.create_element("geometry").write_inner_content(|w| {
                            w.create_element("cylinder")
                                .with_attribute(("radius", num(r).as_str()))
                                .with_attribute(("length", num(length).as_str()))
                                .write_empty()?;
                            Ok(())
                        })?;
                        Ok(())
                    })?;
                }
            }
            Ok(())
        })?;
    Ok(())
}

/// A joint; `limits`: (lower, upper, effort, velocity).
#[allow(clippy::too_many_arguments)]
fn urdf_joint(
    w: &mut Writer<Vec<u8>>,
    name: &str,
    kind: &str,
    parent: &str,
    child: &str,
    origin: [f64; 3],
    axis: [f64; 3],
    limits: Option<(f64, f64, f64, f64)>,
) -> io::Result<()> {
    w.create_element("joint")
        .with_attribute(("name", name))
        .with_attribute(("type", kind))
        .write_inner_content(|w| {
            w.create_element("parent")
                .with_attribute(("link", parent))
                .write_empty()?;
            w.create_element("child")
                .with_attribute(("link", child))
                .write_empty()?;
            w.create_element("origin")
                .with_attribute(("xyz", vec3(origin).as_str()))
                .with_attribute(("rpy", "0 0 0"))
                .write_empty()?;
            if kind != "fixed" {
                w.create_element("axis")
                    .with_attribute(("xyz", vec3(axis).as_str()))
                    .write_empty()?;
            }
            if let Some((lo, hi, effort, velocity)) = limits {
                w.create_element("limit")
                    .with_attributes([
                        ("lower", num(lo).as_str()),
                        ("upper", num(hi).as_str()),
                        ("effort", num(effort).as_str()),
                        ("velocity", num(velocity).as_str()),
                    ])
                    .write_empty()?;
            }
            Ok(())
        })?;
    Ok(())
}

/// The MJCF (MuJoCo) of `arm`: the same tree as the URDF, inertias given (not from the geoms),
/// gravity `-g z0`, no contacts.
pub fn mjcf(arm: &Arm) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    let written: io::Result<()> = (|| {
        w.create_element("mujoco")
            .with_attribute(("model", "gnomon_rrp"))
            .write_inner_content(|w| {
                w.create_element("compiler")
                    .with_attributes([("angle", "radian"), ("inertiafromgeom", "false")])
                    .write_empty()?;
                w.create_element("option")
                    .with_attribute(("gravity", vec3([0.0, 0.0, -arm.gravity]).as_str()))
                    .write_empty()?;
                w.create_element("default").write_inner_content(|w| {
                    w.create_element("geom")
                        .with_attributes([("contype", "0"), ("conaffinity", "0")])
                        .write_empty()?;
                    Ok(())
                })?;
                w.create_element("worldbody").write_inner_content(|w| {
                    mj_body(
                        w,
                        "column",
                        [0.0; 3],
                        COLUMN_MASS,
                        [0.0, 0.0, arm.l1 / 2.0],
                        [arm.column.izz; 3],
                        |w| {
                            mj_joint(w, "theta", "hinge", [0.0, 0.0, 1.0], None)?;
                            mj_geom(w, radius_column(arm), arm.l1, arm.l1 / 2.0)?;
                            mj_body(
                                w,
                                "guide",
                                [0.0, 0.0, arm.l1],
                                arm.guide.mass,
                                [0.0, 0.0, arm.l2 / 2.0],
                                [arm.guide.ixx, arm.guide.iyy, arm.guide.izz],
                                |w| {
                                    mj_joint(
                                        w,
                                        "phi",
                                        "hinge",
                                        [0.0, 1.0, 0.0],
                                        Some((0.0, std::f64::consts::FRAC_PI_2)),
                                    )?;
                                    mj_geom(w, radius(&arm.guide), arm.l2, arm.l2 / 2.0)?;
                                    mj_body(
                                        w,
                                        "slider",
                                        [0.0; 3],
                                        arm.slider.mass,
                                        [0.0, 0.0, -arm.l3 / 2.0],
                                        [arm.slider.ixx, arm.slider.iyy, arm.slider.izz],
                                        |w| {
                                            mj_joint(
                                                w,
                                                "l",
                                                "slide",
                                                [0.0, 0.0, 1.0],
                                                Some(arm.reach()),
                                            )?;
                                            mj_geom(w, radius(&arm.slider), arm.l3, -arm.l3 / 2.0)?;
                                            // The tip: the payload's point mass (MuJoCo needs a body
                                            // mass > 0; a zero payload leaves the body out).
                                            if arm.payload > 0.0 {
                                                mj_body(
                                                    w,
                                                    "tip",
                                                    [0.0; 3],
                                                    arm.payload,
                                                    [0.0; 3],
                                                    [0.0; 3],
                                                    |w| {
                                                        w.create_element("site")
                                                            .with_attributes([
                                                                ("name", "P"),
                                                                ("pos", "0 0 0"),
                                                            ])
                                                            .write_empty()?;
                                                        Ok(())
                                                    },
                                                )?;
                                            } else {
                                                w.create_element("site")
                                                    .with_attributes([
                                                        ("name", "P"),
                                                        ("pos", "0 0 0"),
                                                    ])
                                                    .write_empty()?;
                                            }
                                            Ok(())
                                        },
                                    )
                                },
                            )
                        },
                    )
                })?;
                Ok(())
            })?;
        Ok(())
    })();
    written.expect("writing into memory cannot fail");
    String::from_utf8(w.into_inner()).expect("the writer writes UTF-8")
}

fn mj_body(
    w: &mut Writer<Vec<u8>>,
    name: &str,
    pos: [f64; 3],
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 3],
    inside: impl FnOnce(&mut Writer<Vec<u8>>) -> io::Result<()>,
) -> io::Result<()> {
    w.create_element("body")
        .with_attribute(("name", name))
        .with_attribute(("pos", vec3(pos).as_str()))
        .write_inner_content(|w| {
            w.create_element("inertial")
                .with_attribute(("pos", vec3(com).as_str()))
                .with_attribute(("mass", num(mass).as_str()))
                .with_attribute(("diaginertia", vec3(inertia).as_str()))
                .write_empty()?;
            inside(w)
        })?;
    Ok(())
}

fn mj_joint(
    w: &mut Writer<Vec<u8>>,
    name: &str,
    kind: &str,
    axis: [f64; 3],
    range: Option<(f64, f64)>,
) -> io::Result<()> {
    let mut e = w
        .create_element("joint")
        .with_attribute(("name", name))
        .with_attribute(("type", kind))
        .with_attribute(("axis", vec3(axis).as_str()));
    let text;
    if let Some((lo, hi)) = range {
        text = format!("{} {}", num(lo), num(hi));
        e = e.with_attribute(("range", text.as_str()));
    }
    e.write_empty()?;
    Ok(())
}

fn mj_geom(w: &mut Writer<Vec<u8>>, radius: f64, length: f64, centre: f64) -> io::Result<()> {
    // fromto: the cylinder along z between its ends.
    let ends = format!(
        "0 0 {} 0 0 {}",
        num(centre - length / 2.0),
        num(centre + length / 2.0)
    );
    w.create_element("geom")
        .with_attributes([("type", "cylinder"), ("fromto", ends.as_str())])
        .with_attribute(("size", num(radius).as_str()))
        .write_empty()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use quick_xml::events::Event;
    use quick_xml::Reader;

    /// Every element's name and attributes, in document order (and the text is well formed).
    fn elements(xml: &str) -> Vec<(String, Vec<(String, String)>)> {
        let mut reader = Reader::from_str(xml);
        let mut out = vec![];
        loop {
            match reader.read_event().expect("well-formed XML") {
                Event::Start(e) | Event::Empty(e) => out.push((
                    e.name().0.to_string(),
                    e.attributes()
                        .map(|a| {
                            let a = a.unwrap();
                            // (No value here holds an escape.)
                            (a.key.0.to_string(), a.value.to_string())
                        })
                        .collect(),
                )),
                Event::Eof => break,
                _ => {}
            }
        }
        out
    }

    fn attr<'a>(e: &'a (String, Vec<(String, String)>), key: &str) -> &'a str {
        &e.1.iter().find(|(k, _)| k == key).unwrap().1
    }

    #[test]
    fn the_files_hold_the_arms_masses_exactly_and_parse() {
        let arm = Arm {
            payload: 0.37,
            ..Arm::default()
        };
        let u = elements(&urdf(&arm));
        let masses: Vec<f64> = u
            .iter()
            .filter(|e| e.0 == "mass")
            .map(|e| attr(e, "value").parse().unwrap())
            .collect();
        assert_eq!(
            masses,
            vec![COLUMN_MASS, arm.guide.mass, arm.slider.mass, 0.37]
        );
        let joints: Vec<&str> = u
            .iter()
            .filter(|e| e.0 == "joint")
            .map(|e| attr(e, "name"))
            .collect();
        assert_eq!(joints, ["theta", "phi", "l", "tip"]);
        let m = elements(&mjcf(&arm));
        let bodies: Vec<&str> = m
            .iter()
            .filter(|e| e.0 == "body")
            .map(|e| attr(e, "name"))
            .collect();
        assert_eq!(bodies, ["column", "guide", "slider", "tip"]);
        let inertia: Vec<f64> = attr(
            m.iter().filter(|e| e.0 == "inertial").nth(1).unwrap(),
            "diaginertia",
        )
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
        assert_eq!(inertia, vec![arm.guide.ixx, arm.guide.iyy, arm.guide.izz]);
        // No payload: MuJoCo's tip is a site on the slider, not a massless body.
        let none = elements(&mjcf(&Arm::default()));
        assert!(!none
            .iter()
            .any(|e| e.0 == "body" && attr(e, "name") == "tip"));
        assert!(none.iter().any(|e| e.0 == "site" && attr(e, "name") == "P"));
    }
}
