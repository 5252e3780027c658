//! Mimic joints (URDF `<mimic>`): a follower's position is `m · q_source + o`, so it is
//! not a coordinate of `q`. This module resolves chains of mimics to their independent
//! source joint and turns the user's locks into the locks of every joint (a locked
//! source locks its followers).

use crate::description::{JointKind, RobotDescription};
use crate::error::{DynamicsError, Result};
use crate::model::invalid;
use std::collections::HashMap;

/// A follower resolved to its independent source joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Follows {
    /// Index (in the description's joints) of the independent source joint.
    pub source: usize,
    /// `q_follower = multiplier · q_source + offset`.
    pub multiplier: f64,
    /// See `multiplier`.
    pub offset: f64,
}

/// For every joint of `desc`, the independent joint it follows (`None` for independent
/// and fixed joints; a `<mimic>` on a fixed joint is ignored, as in Pinocchio). Chains
/// (a follower of a follower) are composed; unknown or fixed sources, non-finite
/// coefficients and cycles are errors.
pub(crate) fn resolve(
    desc: &RobotDescription,
    joint_names: &HashMap<&str, usize>,
) -> Result<Vec<Option<Follows>>> {
    let direct = |j: usize| -> Result<Option<(usize, f64, f64)>> {
        let jd = &desc.joints[j];
        let Some(m) = jd
            .mimic
            .as_ref()
            .filter(|_| !matches!(jd.kind, JointKind::Fixed))
        else {
            return Ok(None);
        };
        let el = || format!("joint '{}' <mimic>", jd.name);
        let &s = joint_names
            .get(m.joint.as_str())
            .ok_or_else(|| invalid(el(), format!("mimics unknown joint '{}'", m.joint)))?;
        if matches!(desc.joints[s].kind, JointKind::Fixed) {
            return Err(invalid(
                el(),
                format!("mimics '{}', a fixed joint", m.joint),
            ));
        }
        if !m.multiplier.is_finite() || !m.offset.is_finite() {
            return Err(invalid(el(), "non-finite multiplier or offset"));
        }
        Ok(Some((s, m.multiplier, m.offset)))
    };
    let mut out = Vec::with_capacity(desc.joints.len());
    for j in 0..desc.joints.len() {
        let Some((mut s, mut mult, mut off)) = direct(j)? else {
            out.push(None);
            continue;
        };
        // Follow the chain: q_j = mult · q_s + off, and q_s = m' · q_s' + o'.
        let mut steps = 0;
        while let Some((s2, m2, o2)) = direct(s)? {
            steps += 1;
            if s2 == j || steps > desc.joints.len() {
                return Err(invalid(
                    format!("joint '{}' <mimic>", desc.joints[j].name),
                    "the mimic joints form a cycle",
                ));
            }
            off += mult * o2;
            mult *= m2;
            s = s2;
        }
        out.push(Some(Follows {
            source: s,
            multiplier: mult,
            offset: off,
        }));
    }
    Ok(out)
}

/// The lock position of every joint to be locked: the user's locks of independent
/// joints, and for each follower of a locked source `m · value + o`. Locking a follower
/// whose source is free is a [`DynamicsError::LockedFollower`]; a follower locked
/// together with its source must be locked where the source puts it.
pub(crate) fn effective_locks<'a>(
    desc: &'a RobotDescription,
    follows: &[Option<Follows>],
    user: &HashMap<&str, f64>,
) -> Result<HashMap<&'a str, f64>> {
    let mut locks: HashMap<&str, f64> = HashMap::new();
    for (j, jd) in desc.joints.iter().enumerate() {
        let given = user.get(jd.name.as_str()).copied();
        match follows[j] {
            None => {
                if let Some(v) = given {
                    locks.insert(jd.name.as_str(), v);
                }
            }
            Some(f) => {
                let source = &desc.joints[f.source].name;
                match (user.get(source.as_str()), given) {
                    (None, None) => {}
                    (None, Some(_)) => {
                        return Err(DynamicsError::LockedFollower {
                            joint: jd.name.clone(),
                            source_joint: source.clone(),
                        })
                    }
                    (Some(&v), given) => {
                        let at = f.multiplier * v + f.offset;
                        if let Some(g) = given {
                            if (g - at).abs() > 1e-12 * (1.0 + at.abs()) {
                                return Err(invalid(
                                    format!("joint '{}'", jd.name),
                                    format!(
                                        "locked at {g}, but it mimics '{source}', whose lock at \
                                         {v} puts it at {at}: lock '{source}' alone"
                                    ),
                                ));
                            }
                        }
                        locks.insert(jd.name.as_str(), at);
                    }
                }
            }
        }
    }
    Ok(locks)
}
