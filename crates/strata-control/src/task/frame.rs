//! Tasks on a frame's placement: its position (any subset of the world axes) and its
//! orientation on SO(3).

use super::{frame, lin, Geometry, Task};
use crate::error::{invalid, Result};
use nalgebra::{DMatrixViewMut, Matrix6xX};
use strata_dynamics::{
    frame_jacobian, frame_jacobian_dot, frame_placement, frame_velocity, point_jacobian_column,
    point_jacobian_column_dot, Data, Model, ReferenceFrame,
};

/// Position of a frame origin in world coordinates, any subset of the axes.
#[derive(Debug)]
pub struct FramePosition {
    name: String,
    frame: usize,
    axes: Vec<usize>,
}

impl FramePosition {
    /// Position of `frame` along the world axes `axes` (0 = x, 1 = y, 2 = z).
    pub fn new(model: &Model, frame_name: &str, axes: &[usize]) -> Result<Self> {
        if axes.is_empty() || axes.iter().any(|&a| a > 2) {
            return Err(invalid(
                format!("position task of '{frame_name}'"),
                "axes must be a non-empty subset of 0 (x), 1 (y), 2 (z)",
            ));
        }
        Ok(Self {
            name: format!("{frame_name}.position"),
            frame: frame(model, frame_name)?,
            axes: axes.to_vec(),
        })
    }
}

impl Task for FramePosition {
    fn name(&self) -> &str {
        &self.name
    }
    fn dim(&self) -> usize {
        self.axes.len()
    }
    fn evaluate(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        mut j: DMatrixViewMut<'_, f64>,
        mut jd: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        let f = self.frame;
        let p = frame_placement(model, data, f).translation;
        let p_dot = lin(&frame_velocity(model, data, f));
        for (r, &a) in self.axes.iter().enumerate() {
            x[r] = p[a];
        }
        // Rows of the local-world-aligned Jacobian: only the joints supporting the
        // frame have non-zero columns, the linear part of their twists shifted to `p`
        // (and its time derivative), written straight into the rows.
        for c in 0..j.ncols() {
            j.column_mut(c).as_mut_slice().fill(0.0);
            jd.column_mut(c).as_mut_slice().fill(0.0);
        }
        let support = match model.frames()[f].body {
            Some(body) => model.support(body),
            None => &[],
        };
        for &k in support {
            let col = point_jacobian_column(data, k, &p);
            let col_dot = point_jacobian_column_dot(data, k, &p, &p_dot);
            for (r, &a) in self.axes.iter().enumerate() {
                j[(r, k)] = col[a];
                jd[(r, k)] = col_dot[a];
            }
        }
        Ok(())
    }
}

/// Orientation of a frame in world coordinates (SO(3)); velocity = angular velocity.
#[derive(Debug)]
pub struct FrameOrientation {
    name: String,
    frame: usize,
    jac: Matrix6xX<f64>,
}

impl FrameOrientation {
    /// Orientation of `frame`.
    pub fn new(model: &Model, frame_name: &str) -> Result<Self> {
        Ok(Self {
            name: format!("{frame_name}.orientation"),
            frame: frame(model, frame_name)?,
            jac: Matrix6xX::zeros(model.nv()),
        })
    }
}

impl Task for FrameOrientation {
    fn name(&self) -> &str {
        &self.name
    }
    fn dim(&self) -> usize {
        3
    }
    fn geometry(&self) -> Geometry {
        Geometry::Rotation
    }
    fn evaluate(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        mut j: DMatrixViewMut<'_, f64>,
        mut jd: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        let r = frame_placement(model, data, self.frame).rotation;
        for a in 0..3 {
            for b in 0..3 {
                x[3 * a + b] = r[(a, b)];
            }
        }
        frame_jacobian(
            model,
            data,
            self.frame,
            ReferenceFrame::LocalWorldAligned,
            &mut self.jac,
        )?;
        j.copy_from(&self.jac.fixed_rows::<3>(3));
        frame_jacobian_dot(
            model,
            data,
            self.frame,
            ReferenceFrame::LocalWorldAligned,
            &mut self.jac,
        )?;
        jd.copy_from(&self.jac.fixed_rows::<3>(3));
        Ok(())
    }
}
