//! `Robot`: a model (from URDF with locked joints, or the paper's planar robot) and its
//! dynamics at a state, as NumPy arrays.

use crate::arrays::{mat_out, read_vector, vec_out};
use crate::errors::{err, strata};
use nalgebra::{DMatrix, DVector, Matrix6xX, Vector3};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use std::collections::BTreeMap;
use strata_dynamics::{self as dynamics, builtin, Data, Model, ReferenceFrame};

/// A robot model with fixed base, and a workspace to evaluate its dynamics.
#[pyclass(module = "strata_control")]
pub struct Robot {
    pub(crate) model: Model,
    data: Data,
}

impl Robot {
    pub(crate) fn new(model: Model) -> Self {
        let data = Data::new(&model);
        Self { model, data }
    }

    fn q(&self, q: &Bound<'_, PyAny>) -> PyResult<DVector<f64>> {
        read_vector(q, "q", self.model.nv())
    }

    fn qd(&self, qd: &Bound<'_, PyAny>) -> PyResult<DVector<f64>> {
        read_vector(qd, "qd", self.model.nv())
    }

    /// Kinematics at `(q, q̇)` (q̇ = 0 if `None`).
    fn at(&mut self, q: &Bound<'_, PyAny>, qd: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let q = self.q(q)?;
        let qd = match qd {
            Some(v) => self.qd(v)?,
            None => DVector::zeros(self.model.nv()),
        };
        dynamics::update_kinematics(&self.model, &mut self.data, &q, &qd).map_err(err)
    }

    /// Index of a frame, with the list of frames in the error.
    pub(crate) fn frame(&self, name: &str) -> PyResult<usize> {
        self.model.frame_index(name).map_err(|e| {
            let mut names: Vec<&str> = self
                .model
                .frames()
                .iter()
                .map(|f| f.name.as_str())
                .collect();
            names.sort_unstable();
            names.dedup();
            strata(format!("{e} (frames: {})", names.join(", ")))
        })
    }

    fn jacobian<'py>(
        &mut self,
        py: Python<'py>,
        frame: &str,
        reference: &str,
        dot: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame(frame)?;
        let r = parse_reference(reference)?;
        let mut j = Matrix6xX::zeros(self.model.nv());
        if dot {
            dynamics::frame_jacobian_dot(&self.model, &self.data, f, r, &mut j)
        } else {
            dynamics::frame_jacobian(&self.model, &self.data, f, r, &mut j)
        }
        .map_err(err)?;
        let m = DMatrix::from_column_slice(6, j.ncols(), j.as_slice());
        Ok(mat_out(py, &m))
    }
}

fn parse_reference(s: &str) -> PyResult<ReferenceFrame> {
    match s {
        "local_world_aligned" | "LOCAL_WORLD_ALIGNED" => Ok(ReferenceFrame::LocalWorldAligned),
        "local" | "LOCAL" => Ok(ReferenceFrame::Local),
        "world" | "WORLD" => Ok(ReferenceFrame::World),
        _ => Err(strata(format!(
            "reference: expected 'local_world_aligned', 'local' or 'world', got '{s}'"
        ))),
    }
}

fn gravity_vector(g: &Bound<'_, PyAny>) -> PyResult<Vector3<f64>> {
    let v = read_vector(g, "gravity", 3)?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

#[pymethods]
impl Robot {
    /// Loads a URDF file; `locks` maps joint names to the positions they are locked at;
    /// `gravity` (3 numbers, m/s²) replaces the default (0, 0, −9.81).
    #[staticmethod]
    #[pyo3(signature = (path, locks=None, gravity=None))]
    fn from_urdf(
        path: std::path::PathBuf,
        locks: Option<BTreeMap<String, f64>>,
        gravity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let locks: Vec<(String, f64)> = locks.unwrap_or_default().into_iter().collect();
        if let Some((j, v)) = locks.iter().find(|(_, v)| !v.is_finite()) {
            return Err(strata(format!(
                "locks: non-finite position {v} for joint '{j}'"
            )));
        }
        let mut model = Model::from_urdf_file_with_locks(&path, &locks).map_err(|e| match e {
            dynamics::DynamicsError::LockedFollower {
                ref source_joint, ..
            } => strata(format!(
                "{}: {e} (locks={{'{source_joint}': ...}})",
                path.display()
            )),
            e => strata(e.to_string()),
        })?;
        if let Some(g) = gravity {
            model.set_gravity(gravity_vector(g)?).map_err(err)?;
        }
        Ok(Self::new(model))
    }

    /// The paper's planar 6-DOF robot (joint 1 prismatic, joints 2–6 revolute, no
    /// gravity; frame `tcp`). Its initial configuration is `PLANAR6_Q0`.
    #[staticmethod]
    fn planar6() -> Self {
        Self::new(builtin::paper_planar6())
    }

    /// The same robot with another gravity vector.
    fn with_gravity(&self, gravity: &Bound<'_, PyAny>) -> PyResult<Self> {
        let model = self
            .model
            .clone()
            .with_gravity(gravity_vector(gravity)?)
            .map_err(err)?;
        Ok(Self::new(model))
    }

    /// Robot name.
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_owned()
    }

    /// Number of degrees of freedom (length of q, q̇, τ).
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv()
    }

    /// Joint names in the order of q.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joint_names().map(str::to_owned).collect()
    }

    /// Frame names (every link and every joint).
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frames().iter().map(|f| f.name.clone()).collect()
    }

    /// Mimic joints: `(name, source, multiplier, offset)`.
    #[getter]
    fn mimic_joints(&self) -> Vec<(String, String, f64, f64)> {
        self.model
            .mimic_joints()
            .map(|(a, b, m, o)| (a.to_owned(), b.to_owned(), m, o))
            .collect()
    }

    /// Gravity acceleration in world coordinates (m/s²).
    #[getter]
    fn gravity_vector<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.model.gravity().as_slice())
    }

    /// Index in q of a joint.
    fn joint_index(&self, name: &str) -> PyResult<usize> {
        self.model.joint_index(name).map_err(err)
    }

    /// Mass matrix M(q) (n × n).
    fn mass_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.at(q, None)?;
        dynamics::crba(&self.model, &mut self.data);
        Ok(mat_out(py, &self.data.mass_matrix))
    }

    /// Coriolis matrix C(q, q̇) with Ṁ = C + Cᵀ (n × n).
    fn coriolis_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.at(q, Some(qd))?;
        dynamics::crba(&self.model, &mut self.data);
        dynamics::coriolis_matrix(&self.model, &mut self.data);
        Ok(mat_out(py, &self.data.coriolis_matrix))
    }

    /// Ṁ(q, q̇) = C + Cᵀ (n × n).
    fn mass_matrix_dot<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.at(q, Some(qd))?;
        dynamics::crba(&self.model, &mut self.data);
        dynamics::mass_matrix_derivative(&self.model, &mut self.data);
        Ok(mat_out(py, &self.data.mass_matrix_dot))
    }

    /// Generalized gravity g(q) (n).
    fn gravity<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.at(q, None)?;
        dynamics::crba(&self.model, &mut self.data);
        dynamics::gravity_torque(&self.model, &mut self.data);
        Ok(vec_out(py, self.data.gravity_torque.as_slice()))
    }

    /// Inverse dynamics τ = M q̈ + C q̇ + g (n).
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        qdd: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.at(q, Some(qd))?;
        let a = read_vector(qdd, "qdd", self.model.nv())?;
        dynamics::rnea(&self.model, &mut self.data, &a).map_err(err)?;
        Ok(vec_out(py, self.data.tau.as_slice()))
    }

    /// Forward dynamics q̈ = M⁻¹ (τ − C q̇ − g) (n).
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.at(q, Some(qd))?;
        let t = read_vector(tau, "tau", self.model.nv())?;
        dynamics::forward_dynamics(&self.model, &mut self.data, &t).map_err(err)?;
        Ok(vec_out(py, self.data.qdd.as_slice()))
    }

    /// World placement of a frame at q, a 4 × 4 homogeneous matrix.
    fn frame_placement<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame(frame)?;
        self.at(q, None)?;
        let h = dynamics::frame_placement(&self.model, &self.data, f).homogeneous();
        let m = DMatrix::from_fn(4, 4, |i, j| h[i][j]);
        Ok(mat_out(py, &m))
    }

    /// Frame Jacobian (6 × n, linear rows first) at q; `reference` is
    /// `"local_world_aligned"` (default), `"local"` or `"world"` (as in Pinocchio).
    #[pyo3(signature = (q, frame, reference="local_world_aligned"))]
    fn frame_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        frame: &str,
        reference: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.frame(frame)?;
        self.at(q, None)?;
        self.jacobian(py, frame, reference, false)
    }

    /// Time derivative J̇(q, q̇) of the frame Jacobian (6 × n), same reference frames.
    #[pyo3(signature = (q, qd, frame, reference="local_world_aligned"))]
    fn frame_jacobian_dot<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        frame: &str,
        reference: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.frame(frame)?;
        self.at(q, Some(qd))?;
        self.jacobian(py, frame, reference, true)
    }

    /// Kinetic energy ½ q̇ᵀ M q̇ (J).
    fn kinetic_energy(&mut self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<f64> {
        self.at(q, Some(qd))?;
        Ok(dynamics::kinetic_energy(&self.model, &self.data))
    }

    /// Potential energy of gravity −Σ mᵢ gᵀcᵢ (J, zero at the world origin).
    fn potential_energy(&mut self, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        self.at(q, None)?;
        Ok(dynamics::potential_energy(&self.model, &self.data))
    }

    fn __repr__(&self) -> String {
        format!("Robot('{}', nv={})", self.model.name(), self.model.nv())
    }
}
