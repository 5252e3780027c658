//! Loading a [`RobotDescription`] from URDF (via `urdf-rs`).
//!
//! What real files need and this loader does: links without `<inertial>` are massless;
//! mesh, material and texture elements are ignored (empty `<texture/>` tags, which
//! `urdf-rs` rejects, are removed before parsing); `<mimic>` is read (multiplier 1 and
//! offset 0 by default); joint types `floating`, `planar` and `spherical` are reported as
//! unsupported.

use crate::description::{
    JointDescription, JointKind, JointLimits, LinkDescription, LinkInertial, Mimic,
    RobotDescription,
};
use crate::error::{DynamicsError, Result};
use crate::spatial::Transform;
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

fn urdf_err(file: &str, element: impl Into<String>, reason: impl Into<String>) -> DynamicsError {
    DynamicsError::Urdf {
        file: file.to_owned(),
        element: element.into(),
        reason: reason.into(),
    }
}

/// Removes every `<texture …/>` and `<texture …>…</texture>` element: textures are
/// irrelevant to dynamics, and `urdf-rs` rejects the empty ones some real files contain.
fn strip_textures(xml: &str) -> String {
    let mut out = String::with_capacity(xml.len());
    let mut rest = xml;
    while let Some(start) = rest.find("<texture") {
        let after = &rest[start + "<texture".len()..];
        // Make sure it is the `texture` tag and not e.g. `<textures>`.
        let boundary = after
            .chars()
            .next()
            .is_none_or(|c| c.is_whitespace() || c == '/' || c == '>');
        if !boundary {
            out.push_str(&rest[..start + "<texture".len()]);
            rest = after;
            continue;
        }
        out.push_str(&rest[..start]);
        let Some(gt) = after.find('>') else {
            rest = "";
            break;
        };
        if after[..gt].ends_with('/') {
            rest = &after[gt + 1..];
        } else if let Some(close) = after.find("</texture>") {
            rest = &after[close + "</texture>".len()..];
        } else {
            rest = &after[gt + 1..];
        }
    }
    out.push_str(rest);
    out
}

fn pose(p: &urdf_rs::Pose) -> Transform {
    Transform::from_xyz_rpy(p.xyz.0, p.rpy.0)
}

/// Parses URDF text; `file` names the source in error messages. Text that is not
/// well-formed XML, wherever the fault is, is an error giving its line and column.
pub fn description_from_urdf_str(xml: &str, file: &str) -> Result<RobotDescription> {
    if let Err(f) = crate::xml_check::check_well_formed(xml) {
        return Err(urdf_err(
            file,
            format!("line {}, column {}", f.line, f.column),
            format!("not well-formed XML: {}", f.message),
        ));
    }
    let cleaned = strip_textures(xml);
    let robot = urdf_rs::read_from_string(&cleaned)
        .map_err(|e| urdf_err(file, "<robot>", format!("cannot parse URDF: {e}")))?;
    let mut desc = RobotDescription {
        name: robot.name.clone(),
        ..Default::default()
    };
    // urdf-rs gives a default (zero) inertial to links without one; such links are
    // massless, exactly as in the URDF convention.
    for link in &robot.links {
        let i = &link.inertial;
        let inertia = Matrix3::new(
            i.inertia.ixx,
            i.inertia.ixy,
            i.inertia.ixz,
            i.inertia.ixy,
            i.inertia.iyy,
            i.inertia.iyz,
            i.inertia.ixz,
            i.inertia.iyz,
            i.inertia.izz,
        );
        let origin = pose(&i.origin);
        let values_finite = i.mass.value.is_finite()
            && inertia.iter().all(|x| x.is_finite())
            && origin.translation.iter().all(|x| x.is_finite())
            && origin.rotation.iter().all(|x| x.is_finite());
        if !values_finite {
            return Err(urdf_err(
                file,
                format!("link '{}' <inertial>", link.name),
                "non-finite value (NaN or inf)",
            ));
        }
        let massless = i.mass.value == 0.0 && inertia.iter().all(|&x| x == 0.0);
        let inertial = (!massless).then(|| LinkInertial {
            mass: i.mass.value,
            com: origin.translation,
            inertia: origin.rotation * inertia * origin.rotation.transpose(),
        });
        if let Some(inertial) = &inertial {
            crate::model::check_inertial(&link.name, inertial).map_err(|e| match e {
                DynamicsError::InvalidModel { element, reason } => urdf_err(file, element, reason),
                other => other,
            })?;
        }
        desc.links.push(LinkDescription {
            name: link.name.clone(),
            inertial,
        });
    }
    for j in &robot.joints {
        let el = format!("joint '{}'", j.name);
        let axis = Vector3::from(j.axis.xyz.0);
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute { axis },
            urdf_rs::JointType::Continuous => JointKind::Continuous { axis },
            urdf_rs::JointType::Prismatic => JointKind::Prismatic { axis },
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                return Err(urdf_err(
                    file,
                    el,
                    format!("joint type {other:?} is not supported yet (revolute, continuous, prismatic and fixed are)"),
                ))
            }
        };
        let origin = pose(&j.origin);
        if !origin
            .translation
            .iter()
            .chain(origin.rotation.iter())
            .all(|x| x.is_finite())
        {
            return Err(urdf_err(file, el, "non-finite <origin>"));
        }
        if !matches!(kind, JointKind::Fixed)
            && (!axis.iter().all(|x| x.is_finite()) || axis.norm() < 1e-12)
        {
            return Err(urdf_err(file, el, "<axis> is zero or non-finite"));
        }
        let l = &j.limit;
        desc.joints.push(JointDescription {
            name: j.name.clone(),
            kind,
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            origin,
            limits: JointLimits {
                lower: l.lower,
                upper: l.upper,
                velocity: l.velocity.abs(),
                effort: l.effort.abs(),
            },
            mimic: j.mimic.as_ref().map(|m| Mimic {
                joint: m.joint.clone(),
                multiplier: m.multiplier.unwrap_or(1.0),
                offset: m.offset.unwrap_or(0.0),
            }),
        });
    }
    Ok(desc)
}

/// Reads and parses a URDF file.
pub fn description_from_urdf_file(path: impl AsRef<Path>) -> Result<RobotDescription> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let xml = std::fs::read_to_string(path)
        .map_err(|e| urdf_err(&name, "file", format!("cannot read: {e}")))?;
    description_from_urdf_str(&xml, &name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_texture_elements() {
        let s = r#"<a><texture/><texture filename="x"/><textures/><texture>y</texture>b</a>"#;
        assert_eq!(strip_textures(s), "<a><textures/>b</a>");
    }
}
