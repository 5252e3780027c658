//! Hierarchies from the Python package's plain descriptions (`Hierarchy.to_spec()`: a
//! list of level dicts of task dicts, numbers and arrays) into the controller's
//! [`LevelSpec`]s. Names of frames and joints, dimensions, gains and tanks are validated
//! here or by the controller's constructor, with the library's messages.

use crate::arrays::{read_any_vector, read_matrix};
use crate::errors::{err, strata};
use nalgebra::{DMatrix, DMatrixViewMut, DVector};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use strata_control::{Damping, LevelSpec, Stiffness, TankParams, Task, TaskSpec};
use strata_dynamics::{self as dynamics, Data, Model};
use strata_sim::scenario::TaskKind;

/// The value of `key` in `d`, `None` if missing or `None`.
fn get<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    Ok(d.get_item(key)?.filter(|v| !v.is_none()))
}

fn need<'py>(d: &Bound<'py, PyDict>, key: &str, at: &str) -> PyResult<Bound<'py, PyAny>> {
    get(d, key)?.ok_or_else(|| strata(format!("{at}: missing '{key}'")))
}

fn number(v: &Bound<'_, PyAny>, what: &str) -> PyResult<f64> {
    let x: f64 = v
        .extract()
        .map_err(|_| strata(format!("{what}: expected a number")))?;
    if !x.is_finite() {
        return Err(strata(format!("{what}: non-finite value {x}")));
    }
    Ok(x)
}

/// A gain: a number (times identity), a 1-D array (diagonal) or a 2-D array.
enum Gain {
    Scalar(f64),
    Matrix(DMatrix<f64>),
}

fn gain(v: &Bound<'_, PyAny>, what: &str) -> PyResult<Gain> {
    if let Ok(x) = v.extract::<f64>() {
        if !x.is_finite() {
            return Err(strata(format!("{what}: non-finite value {x}")));
        }
        return Ok(Gain::Scalar(x));
    }
    let ndim: usize = v
        .getattr("ndim")
        .and_then(|n| n.extract())
        .unwrap_or_else(|_| {
            let nested = v
                .cast::<PyList>()
                .ok()
                .and_then(|l| l.get_item(0).ok())
                .is_some_and(|x| x.extract::<f64>().is_err());
            if nested {
                2
            } else {
                1
            }
        });
    if ndim == 1 {
        let d = read_any_vector(v, what)?;
        Ok(Gain::Matrix(DMatrix::from_diagonal(&DVector::from_vec(d))))
    } else {
        Ok(Gain::Matrix(read_matrix(v, what)?))
    }
}

/// A stiffness: a number, a 1-D (diagonal) or 2-D array, or a unilateral spring dict.
pub fn stiffness(v: &Bound<'_, PyAny>, what: &str) -> PyResult<Stiffness> {
    if let Ok(d) = v.cast::<PyDict>() {
        let k = number(&need(d, "k", what)?, &format!("{what}.k"))?;
        let bound = number(&need(d, "bound", what)?, &format!("{what}.bound"))?;
        let active_below: bool = need(d, "active_below", what)?.extract()?;
        return Ok(Stiffness::Unilateral {
            k,
            bound,
            active_below,
        });
    }
    Ok(match gain(v, what)? {
        Gain::Scalar(k) => Stiffness::Scalar(k),
        Gain::Matrix(m) => Stiffness::Matrix(m),
    })
}

fn damping(d: &Bound<'_, PyDict>, what: &str, dim: usize) -> PyResult<Damping> {
    let ratio = match get(d, "damping_ratio")? {
        Some(z) => Some(number(&z, &format!("{what} ratio"))?),
        None => None,
    };
    damping_of(get(d, "damping")?.as_ref(), ratio, dim, what)
}

/// A damping: a matrix (number times identity, diagonal, matrix) or a ratio.
pub fn damping_of(
    damping: Option<&Bound<'_, PyAny>>,
    ratio: Option<f64>,
    dim: usize,
    what: &str,
) -> PyResult<Damping> {
    match (damping.filter(|d| !d.is_none()), ratio) {
        (Some(v), None) => Ok(Damping::Matrix(match gain(v, what)? {
            Gain::Scalar(x) => DMatrix::identity(dim, dim) * x,
            Gain::Matrix(m) => m,
        })),
        (None, Some(z)) => Ok(Damping::Ratio(z)),
        _ => Err(strata(format!(
            "{what}: give exactly one of damping and damping_ratio"
        ))),
    }
}

fn tank(v: &Bound<'_, PyAny>, what: &str) -> PyResult<TankParams> {
    let v = &if v.hasattr("to_spec")? {
        v.call_method0("to_spec")?
    } else {
        v.clone()
    };
    let d = v
        .cast::<PyDict>()
        .map_err(|_| strata(format!("{what}: expected a Tank")))?;
    let max = number(&need(d, "max", what)?, &format!("{what}.max"))?;
    let min = number(&need(d, "min", what)?, &format!("{what}.min"))?;
    let initial = match get(d, "initial")? {
        Some(x) => number(&x, &format!("{what}.initial"))?,
        None => max,
    };
    Ok(TankParams { initial, max, min })
}

/// A tank from its Python description (`Tank.to_spec()`), or `None`.
pub fn optional_tank(v: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<TankParams>> {
    v.filter(|x| !x.is_none())
        .map(|x| tank(x, what))
        .transpose()
}

fn names(v: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<String>> {
    v.extract()
        .map_err(|_| strata(format!("{what}: expected a list of names")))
}

fn indices(v: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<usize>> {
    v.extract()
        .map_err(|_| strata(format!("{what}: expected a list of indices")))
}

/// The task kind of a task dict.
fn task_kind(model: &Model, d: &Bound<'_, PyDict>, at: &str) -> PyResult<TaskKind> {
    let kind: String = need(d, "kind", at)?.extract()?;
    let frame = || -> PyResult<String> { need(d, "frame", at)?.extract() };
    Ok(match kind.as_str() {
        "position" => TaskKind::Position {
            frame: frame()?,
            axes: indices(&need(d, "axes", at)?, &format!("{at}.axes"))?,
        },
        "orientation" => TaskKind::Orientation { frame: frame()? },
        "joints" => {
            let j = need(d, "joints", at)?;
            if j.extract::<String>().is_ok_and(|s| s == "all") {
                TaskKind::Joints(model.joint_names().map(str::to_owned).collect())
            } else {
                TaskKind::Joints(names(&j, &format!("{at}.joints"))?)
            }
        }
        "joint_sum" => TaskKind::JointSum(names(&need(d, "joints", at)?, &format!("{at}.joints"))?),
        "manipulability" => TaskKind::Manipulability {
            frame: frame()?,
            rows: indices(&need(d, "rows", at)?, &format!("{at}.rows"))?,
        },
        other => return Err(strata(format!("{at}: unknown task kind '{other}'"))),
    })
}

/// The coordinates of `task` at the state of `data` (kinematics updated).
fn task_value(model: &Model, data: &Data, task: &mut dyn Task) -> PyResult<Vec<f64>> {
    let (m, n) = (task.dim(), model.nv());
    let mut x = vec![0.0; task.coord_len()];
    let (mut j, mut jd) = (DMatrix::zeros(m, n), DMatrix::zeros(m, n));
    task.evaluate(
        model,
        data,
        &mut x,
        DMatrixViewMut::from(&mut j),
        DMatrixViewMut::from(&mut jd),
    )
    .map_err(err)?;
    Ok(x)
}

/// Checks a rotation target: 9 numbers (row-major) of a proper rotation.
fn check_rotation(x: &[f64], at: &str) -> PyResult<()> {
    let r = nalgebra::Matrix3::from_row_slice(x);
    let off = (r.transpose() * r - nalgebra::Matrix3::identity())
        .abs()
        .max();
    if off > 1e-9 || r.determinant() <= 0.0 {
        return Err(strata(format!(
            "{at}: not a rotation matrix (|RᵀR − I| = {off:.2e}, det = {:.6})",
            r.determinant()
        )));
    }
    Ok(())
}

/// One task.
fn task_spec(
    model: &Model,
    q0: Option<&Data>,
    d: &Bound<'_, PyDict>,
    at: &str,
) -> PyResult<TaskSpec> {
    let kind = task_kind(model, d, at)?;
    let mut task = kind.build(model).map_err(err)?;
    let stiffness = stiffness(&need(d, "stiffness", at)?, &format!("{at}.stiffness"))?;
    let target = match (&stiffness, get(d, "target")?) {
        (Stiffness::Unilateral { bound, .. }, None) => vec![*bound],
        (Stiffness::Unilateral { .. }, Some(_)) => {
            return Err(strata(format!(
                "{at}.target: a unilateral task has no target (its bound is the threshold)"
            )))
        }
        (_, Some(t)) => {
            let v = if task.coord_len() == 9 {
                let m = read_matrix(&t, &format!("{at}.target"))
                    .or_else(|_| read_any_vector(&t, &format!("{at}.target")).map(|v| DMatrix::from_row_slice(1, v.len(), &v)))?;
                m.transpose().iter().copied().collect::<Vec<f64>>()
            } else {
                read_any_vector(&t, &format!("{at}.target"))?
            };
            if v.len() != task.coord_len() {
                return Err(strata(format!(
                    "{at}.target: expected {} numbers, got {}",
                    task.coord_len(),
                    v.len()
                )));
            }
            v
        }
        (_, None) => match q0 {
            Some(data) => task_value(model, data, task.as_mut())?,
            None => {
                return Err(strata(format!(
                    "{at}: no target: give target=..., or q0=... to the Controller to hold the task's value there"
                )))
            }
        },
    };
    if task.coord_len() == 9 {
        check_rotation(&target, &format!("{at}.target"))?;
    }
    Ok(TaskSpec {
        task,
        stiffness,
        target,
    })
}

/// The levels of a hierarchy description; tasks without a target take their value at
/// `q0`.
pub fn levels(
    model: &Model,
    spec: &Bound<'_, PyAny>,
    q0: Option<&DVector<f64>>,
) -> PyResult<Vec<LevelSpec>> {
    let data = match q0 {
        Some(q) => {
            let mut data = Data::new(model);
            dynamics::update_kinematics(model, &mut data, q, &DVector::zeros(model.nv()))
                .map_err(err)?;
            Some(data)
        }
        None => None,
    };
    let list = spec
        .cast::<PyList>()
        .map_err(|_| strata("hierarchy: expected a list of levels"))?;
    let mut out = Vec::with_capacity(list.len());
    for (li, lv) in list.iter().enumerate() {
        let at = format!("level {}", li + 1);
        let d = lv
            .cast::<PyDict>()
            .map_err(|_| strata(format!("{at}: expected a Level")))?;
        let tl = need(d, "tasks", &at)?;
        let tl = tl
            .cast::<PyList>()
            .map_err(|_| strata(format!("{at}: tasks: expected a list")))?;
        let mut tasks = Vec::with_capacity(tl.len());
        for (ti, t) in tl.iter().enumerate() {
            let tat = format!("{at} task {}", ti + 1);
            let td = t
                .cast::<PyDict>()
                .map_err(|_| strata(format!("{tat}: expected a task")))?;
            tasks.push(task_spec(model, data.as_ref(), td, &tat)?);
        }
        let dim = tasks.iter().map(|t| t.task.dim()).sum();
        let name = match get(d, "name")? {
            Some(n) => n.extract()?,
            None => format!("level{}", li + 1),
        };
        let drift_gain = match get(d, "drift_gain")? {
            Some(x) => number(&x, &format!("{at} drift gain"))?,
            None => 0.0,
        };
        let tank = optional_tank(get(d, "tank")?.as_ref(), &format!("{at} tank"))?;
        out.push(LevelSpec {
            name,
            damping: damping(d, &format!("{at} damping"), dim)?,
            tasks,
            drift_gain,
            tank,
        });
    }
    Ok(out)
}
