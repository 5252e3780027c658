//! Gains: stiffness (scalar, diagonal, matrix, unilateral) and damping (scalar,
//! diagonal, matrix, ratio).

use super::{finite_all, Ctx};
use crate::scenario::error::Res;
use crate::scenario::file::GainFile;
use nalgebra::{DMatrix, DVector};
use strata_control::{Damping, Stiffness};

/// A symmetric positive definite `dim × dim` matrix, row by row.
pub(super) fn square(cx: &Ctx, at: &str, rows: &[Vec<f64>], dim: usize) -> Res<DMatrix<f64>> {
    if rows.len() != dim || rows.iter().any(|r| r.len() != dim) {
        return cx.err(
            at,
            format!("must be a {dim}×{dim} matrix (the level/task has dimension {dim})"),
        );
    }
    let m = DMatrix::from_fn(dim, dim, |i, j| rows[i][j]);
    if !finite_all(m.as_slice()) {
        return cx.err(at, "must be finite");
    }
    if (&m - m.transpose()).abs().max() > 1e-12 * m.abs().max().max(1.0) {
        return cx.err(at, "must be symmetric");
    }
    if m.clone().cholesky().is_none() {
        return cx.err(at, "must be positive definite");
    }
    Ok(m)
}

/// A diagonal matrix of `dim` positive entries.
pub(super) fn positive_diag(cx: &Ctx, at: &str, d: &[f64], dim: usize) -> Res<DMatrix<f64>> {
    if d.len() != dim {
        return cx.err(
            at,
            format!("has {} entries, the dimension is {dim}", d.len()),
        );
    }
    if let Some(x) = d.iter().find(|x| !(**x > 0.0 && x.is_finite())) {
        return cx.err(at, format!("entries must be positive (got {x})"));
    }
    Ok(DMatrix::from_diagonal(&DVector::from_column_slice(d)))
}

/// A positive finite number.
pub(super) fn positive(cx: &Ctx, at: &str, x: f64) -> Res<f64> {
    if !(x > 0.0 && x.is_finite()) {
        return cx.err(at, format!("must be positive (got {x})"));
    }
    Ok(x)
}

/// A task's stiffness for a task of dimension `dim` (`rotation`: an orientation,
/// which takes a scalar only).
pub(super) fn stiffness_of(
    cx: &Ctx,
    at: &str,
    g: &GainFile,
    dim: usize,
    rotation: bool,
) -> Res<Stiffness> {
    Ok(match g {
        GainFile::Scalar(k) => Stiffness::Scalar(positive(cx, at, *k)?),
        _ if rotation => return cx.err(at, "an orientation takes a scalar stiffness"),
        GainFile::Diagonal(d) => Stiffness::Matrix(positive_diag(cx, at, d, dim)?),
        GainFile::Matrix(rows) => Stiffness::Matrix(square(cx, at, rows, dim)?),
        GainFile::Ratio(_) => return cx.err(at, "a damping ratio is not a stiffness"),
        GainFile::Unilateral(u) => {
            if dim != 1 {
                return cx.err(
                    at,
                    format!("a unilateral spring needs a 1-D task (this one has {dim})"),
                );
            }
            let active_below = match u.active.as_str() {
                "below" => true,
                "above" => false,
                other => {
                    return cx.err(
                        format!("{at}.active"),
                        format!("must be \"below\" or \"above\" (got '{other}')"),
                    )
                }
            };
            if !u.bound.is_finite() {
                return cx.err(format!("{at}.bound"), "must be finite");
            }
            Stiffness::Unilateral {
                k: positive(cx, &format!("{at}.k"), u.k)?,
                bound: u.bound,
                active_below,
            }
        }
    })
}

/// A level's damping: `d·I`, a diagonal, a matrix or `{ ratio = ζ }`.
pub(super) fn damping_of(cx: &Ctx, dat: &str, g: &GainFile, dim: usize) -> Res<Damping> {
    Ok(match g {
        GainFile::Scalar(d) => {
            Damping::Matrix(DMatrix::identity(dim, dim) * positive(cx, dat, *d)?)
        }
        GainFile::Diagonal(d) => Damping::Matrix(positive_diag(cx, dat, d, dim)?),
        GainFile::Matrix(rows) => Damping::Matrix(square(cx, dat, rows, dim)?),
        GainFile::Ratio(r) => Damping::Ratio(positive(cx, &format!("{dat}.ratio"), r.ratio)?),
        GainFile::Unilateral(_) => {
            return cx.err(
                dat,
                "damping is a number, a diagonal, a matrix or { ratio = ζ }",
            )
        }
    })
}
