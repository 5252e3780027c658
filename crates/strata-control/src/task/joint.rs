//! Joint-space tasks: linear combinations of joint positions.

use super::Task;
use crate::error::{invalid, Result};
use nalgebra::{DMatrix, DMatrixViewMut};
use strata_dynamics::{Data, Model};

/// Linear combinations of joint positions, `x = W q` (constant `W`, so `J̇ = 0`):
/// joint impedance of a joint subset (rows of the identity) or the planar orientation
/// `Σ q_i` of a chain of revolute joints.
#[derive(Debug)]
pub struct JointCombination {
    name: String,
    weights: DMatrix<f64>,
}

impl JointCombination {
    /// The positions of the named joints, one coordinate each.
    pub fn joints(model: &Model, joints: &[&str]) -> Result<Self> {
        let mut w = DMatrix::zeros(joints.len(), model.nv());
        for (r, name) in joints.iter().enumerate() {
            let i = model
                .joint_index(name)
                .map_err(|e| invalid("joint task", e.to_string()))?;
            w[(r, i)] = 1.0;
        }
        Self::new(&format!("joints[{}]", joints.join(",")), w)
    }

    /// All joints of the model.
    pub fn all_joints(model: &Model) -> Self {
        Self {
            name: "joints[all]".into(),
            weights: DMatrix::identity(model.nv(), model.nv()),
        }
    }

    /// One coordinate: the sum of the named joint positions (planar orientation).
    pub fn sum(model: &Model, joints: &[&str]) -> Result<Self> {
        let mut w = DMatrix::zeros(1, model.nv());
        for name in joints {
            let i = model
                .joint_index(name)
                .map_err(|e| invalid("joint-sum task", e.to_string()))?;
            w[(0, i)] += 1.0;
        }
        Self::new(&format!("sum[{}]", joints.join(",")), w)
    }

    /// General constant weights (`m × n`, full row rank expected).
    pub fn new(name: &str, weights: DMatrix<f64>) -> Result<Self> {
        if weights.nrows() == 0 || !weights.iter().all(|x| x.is_finite()) {
            return Err(invalid(
                format!("task '{name}'"),
                "weights must be finite and non-empty",
            ));
        }
        Ok(Self {
            name: name.to_owned(),
            weights,
        })
    }
}

impl Task for JointCombination {
    fn name(&self) -> &str {
        &self.name
    }
    fn dim(&self) -> usize {
        self.weights.nrows()
    }
    fn constant_jacobian(&self) -> bool {
        true
    }
    fn coordinates(&mut self, _model: &Model, data: &Data, x: &mut [f64]) -> Result<()> {
        // x = W q, column by column of W (contiguous).
        let q = data.q();
        let m = self.weights.nrows();
        if m == 1 {
            x[0] = strata_linalg::strided::dot(self.weights.as_slice(), q.as_slice());
            return Ok(());
        }
        x[..m].fill(0.0);
        for (wc, &qc) in self.weights.as_slice().chunks(m.max(1)).zip(q.as_slice()) {
            for (xr, w) in x[..m].iter_mut().zip(wc) {
                *xr += w * qc;
            }
        }
        Ok(())
    }
    fn evaluate(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        mut j: DMatrixViewMut<'_, f64>,
        mut jd: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        // J = W, J̇ = 0.
        self.coordinates(model, data, x)?;
        let m = self.weights.nrows();
        // Column by column as slices: nalgebra's strided view iterators cost several
        // times the copy itself at these sizes.
        for (c, wc) in self.weights.as_slice().chunks_exact(m.max(1)).enumerate() {
            j.column_mut(c).as_mut_slice().copy_from_slice(wc);
            jd.column_mut(c).as_mut_slice().fill(0.0);
        }
        Ok(())
    }
}
