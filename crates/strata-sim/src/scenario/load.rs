//! Loading a scenario: by embedded name or file, TOML text, variants.

use super::embedded::{embedded_base, EMBEDDED};
use super::error::{Res, ScenarioError};
use super::extends::{resolve_variant, EXTENDS};
use super::file::ScenarioFile;
use super::types::Scenario;
use super::validate;
use std::path::Path;

impl Scenario {
    /// Loads `arg`: a file path if it exists, else an embedded scenario name.
    pub fn load(arg: &str) -> Res<Scenario> {
        let p = Path::new(arg);
        if p.is_file() {
            return Self::from_file(p);
        }
        Self::embedded(arg).unwrap_or_else(|| {
            // The nearest embedded name, if it is a few edits away.
            let near = EMBEDDED
                .iter()
                .map(|(n, _)| (strsim::levenshtein(arg, n), *n))
                .min()
                .filter(|(d, _)| *d <= 3);
            Err(ScenarioError::NotFound {
                name: arg.to_owned(),
                hint: near.map_or(String::new(), |(_, n)| format!("; did you mean '{n}'?")),
            })
        })
    }

    /// An embedded scenario by name.
    pub fn embedded(name: &str) -> Option<Res<Scenario>> {
        EMBEDDED.iter().find(|(n, _)| *n == name).map(|(n, text)| {
            let base = embedded_base();
            let mut s = Self::from_toml_str(text, n, base.as_deref());
            if let (Ok(sc), Some(b)) = (&mut s, &base) {
                // Name the robot by its repository-relative path.
                if let Ok(rel) = Path::new(&sc.robot).strip_prefix(b) {
                    sc.robot = rel.display().to_string();
                }
            }
            s
        })
    }

    /// Reads and validates a scenario file (URDF paths are relative to its directory).
    pub fn from_file(path: &Path) -> Res<Scenario> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        let mut s = Self::from_toml_str(&text, &path.display().to_string(), path.parent())?;
        if s.name.is_empty() {
            s.name = path
                .file_stem()
                .map(|x| x.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into());
        }
        Ok(s)
    }

    /// Parses and validates TOML text; `origin` names it in errors; `base` resolves
    /// relative URDF paths.
    ///
    /// A file with a top-level `extends = "<embedded name or path>"` is a *variant*: the
    /// scenario it names (a path is relative to `base`) is read first, then every key of
    /// the variant replaces the base's, tables (`[rates]`, `[robot]`, …) merged key by key,
    /// arrays (`levels`, `setpoints`, `external`) replaced whole. Relative URDF paths
    /// resolve where the robot was given.
    pub fn from_toml_str(text: &str, origin: &str, base: Option<&Path>) -> Res<Scenario> {
        let parse_err = |e: &dyn std::fmt::Display| ScenarioError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        };
        let table: toml::Table = text.parse().map_err(|e| parse_err(&e))?;
        if !table.contains_key(EXTENDS) {
            // Straight from the text, so schema errors keep their line and column.
            let file: ScenarioFile = toml::from_str(text).map_err(|e| parse_err(&e))?;
            return Self::from_parsed(file, origin, base);
        }
        let (merged, robot_base) = resolve_variant(table, origin, base, 0)?;
        let file: ScenarioFile = toml::Value::Table(merged)
            .try_into()
            .map_err(|e| parse_err(&e))?;
        Self::from_parsed(file, origin, robot_base.as_deref())
    }

    /// Validates a parsed file.
    pub fn from_parsed(f: ScenarioFile, origin: &str, base: Option<&Path>) -> Res<Scenario> {
        validate::scenario(f, origin, base)
    }
}
