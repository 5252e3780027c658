//! The scenarios shipped with the crate.

use std::path::{Path, PathBuf};

/// Embedded scenarios: `(name, TOML text)`.
pub const EMBEDDED: &[(&str, &str)] = &[
    ("paper-sim", include_str!("../../scenarios/paper-sim.toml")),
    (
        "paper-experiment",
        include_str!("../../scenarios/paper-experiment.toml"),
    ),
    (
        "paper-experiment-push",
        include_str!("../../scenarios/paper-experiment-push.toml"),
    ),
    (
        "paper-experiment-wall",
        include_str!("../../scenarios/paper-experiment-wall.toml"),
    ),
];

/// Where embedded scenarios resolve relative URDF paths: the repository root as it was
/// at build time (`CARGO_MANIFEST_DIR/../..`), if it still exists; else the working
/// directory.
pub fn embedded_base() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    if root.join("robots").is_dir() {
        Some(root.canonicalize().unwrap_or(root))
    } else {
        None
    }
}
