//! Variants: a file with a top-level `extends` starts from the scenario it names.

use super::embedded::{embedded_base, EMBEDDED};
use super::error::{Res, ScenarioError};
use std::path::{Path, PathBuf};

/// Top-level key of a variant scenario naming the scenario it modifies.
pub const EXTENDS: &str = "extends";

/// Longest chain of `extends` followed (deeper is taken for a cycle).
const MAX_EXTENDS_DEPTH: usize = 8;

/// The merged table of a variant and the directory its robot path resolves from.
pub(super) fn resolve_variant(
    mut table: toml::Table,
    origin: &str,
    base: Option<&Path>,
    depth: usize,
) -> Res<(toml::Table, Option<PathBuf>)> {
    let invalid = |reason: String| ScenarioError::Invalid {
        origin: origin.to_owned(),
        at: EXTENDS.into(),
        reason,
    };
    let Some(ext) = table.remove(EXTENDS) else {
        return Ok((table, base.map(Path::to_path_buf)));
    };
    let name = ext
        .as_str()
        .ok_or_else(|| invalid("must be an embedded scenario name or a file path".into()))?
        .to_owned();
    if depth >= MAX_EXTENDS_DEPTH {
        return Err(invalid(format!(
            "more than {MAX_EXTENDS_DEPTH} nested `extends` (a cycle?)"
        )));
    }
    let (text, borigin, bbase) = match EMBEDDED.iter().find(|(n, _)| *n == name) {
        Some((n, t)) => ((*t).to_owned(), (*n).to_owned(), embedded_base()),
        None => {
            let p = base.map_or_else(|| PathBuf::from(&name), |b| b.join(&name));
            let t = std::fs::read_to_string(&p).map_err(|_| {
                invalid(format!(
                    "'{name}' is neither an embedded scenario nor a readable file"
                ))
            })?;
            (
                t,
                p.display().to_string(),
                p.parent().map(Path::to_path_buf),
            )
        }
    };
    let btable: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ScenarioError::Parse {
            origin: borigin.clone(),
            message: e.to_string(),
        })?;
    let (mut merged, merged_base) = resolve_variant(btable, &borigin, bbase.as_deref(), depth + 1)?;
    let own_robot = table.contains_key("robot");
    merge_tables(&mut merged, table);
    let robot_base = if own_robot {
        base.map(Path::to_path_buf)
    } else {
        merged_base
    };
    Ok((merged, robot_base))
}

/// `dst ← src`, key by key; tables present in both are merged recursively.
fn merge_tables(dst: &mut toml::Table, src: toml::Table) {
    for (k, v) in src {
        match (dst.get_mut(&k), v) {
            (Some(toml::Value::Table(d)), toml::Value::Table(s)) => merge_tables(d, s),
            (_, v) => {
                dst.insert(k, v);
            }
        }
    }
}
