//! External loads on the plant: joint torques, frame wrenches and spring–damper walls,
//! with their time profiles, and the joint torque `τ_ext` they exert at a state.

use nalgebra::{DVector, Matrix6xX, Vector3};
use strata_dynamics::{Data, Model};

/// What an external load acts on.
#[derive(Clone, Debug)]
pub enum LoadKind {
    /// Joint torques (n).
    Joints(DVector<f64>),
    /// A wrench `[f; m]` at the origin of a frame, world axes: `τ_ext = Jᵀ w` with the
    /// local-world-aligned Jacobian.
    Frame {
        /// Frame index.
        frame: usize,
        /// Frame name.
        name: String,
        /// Wrench (force, moment).
        wrench: [f64; 6],
    },
    /// A spring–damper wall acting on a frame origin (`[[external]] wall` in `docs/scenario-format.md`): the half-space
    /// `(p − point)·n ≥ 0` is free; at penetration `δ = (point − p)·n > 0` it pushes
    /// with `f = n · max(0, k δ − d (v·n))`.
    Wall {
        /// Frame index.
        frame: usize,
        /// Frame name.
        name: String,
        /// Point on the surface.
        point: Vector3<f64>,
        /// Unit normal into the free side.
        normal: Vector3<f64>,
        /// Stiffness (N/m).
        stiffness: f64,
        /// Damping (Ns/m).
        damping: f64,
    },
}

/// An external load with its time profile.
#[derive(Clone, Debug)]
pub struct ExternalLoad {
    /// Start (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
    /// Ramp time (s).
    pub ramp: f64,
    /// What.
    pub kind: LoadKind,
}

impl ExternalLoad {
    /// Profile factor in [0, 1] at time `t` (on over `[start, end)`).
    pub fn factor(&self, t: f64) -> f64 {
        self.factor_at(t, false)
    }

    /// The profile factor at `t`, or with `left` its limit from below (on over
    /// `(start, end]`): the last stage of an integration step ending at `t` belongs to the
    /// step, so a load that ends (or starts) exactly there is still on (still off).
    pub fn factor_at(&self, t: f64, left: bool) -> f64 {
        // Step times are sums of steps: within a nanosecond of an edge is at the edge.
        const AT: f64 = 1e-9;
        let off = if left {
            t <= self.start + AT || t > self.end + AT
        } else {
            t < self.start - AT || t >= self.end - AT
        };
        if off {
            return 0.0;
        }
        if self.ramp <= 0.0 {
            return 1.0;
        }
        ((t - self.start) / self.ramp)
            .min((self.end - t) / self.ramp)
            .clamp(0.0, 1.0)
    }
}
/// `τ_ext` of all loads at time `t` (with `left`, their limits from below:
/// [`ExternalLoad::factor_at`]) into `out`, for the kinematics in `data` (frame loads use
/// the local-world-aligned Jacobian, written into `jac`).
pub fn external_torque(
    loads: &[ExternalLoad],
    model: &Model,
    data: &Data,
    (t, left): (f64, bool),
    jac: &mut Matrix6xX<f64>,
    out: &mut DVector<f64>,
) -> strata_dynamics::Result<()> {
    out.fill(0.0);
    for l in loads {
        let s = l.factor_at(t, left);
        if s == 0.0 {
            continue;
        }
        match &l.kind {
            LoadKind::Joints(v) => out.axpy(s, v, 1.0),
            LoadKind::Frame { frame, wrench, .. } => {
                add_wrench(model, data, *frame, wrench.as_slice(), s, jac, out)?;
            }
            LoadKind::Wall {
                frame,
                point,
                normal,
                stiffness,
                damping,
                ..
            } => {
                let p = strata_dynamics::frame_placement(model, data, *frame).translation;
                let depth = (point - p).dot(normal);
                if depth <= 0.0 {
                    continue;
                }
                let v = strata_dynamics::frame_velocity(model, data, *frame);
                let vn = v[0] * normal[0] + v[1] * normal[1] + v[2] * normal[2];
                let f = (stiffness * depth - damping * vn).max(0.0);
                if f == 0.0 {
                    continue;
                }
                add_wrench(model, data, *frame, normal.as_slice(), s * f, jac, out)?;
            }
        }
    }
    Ok(())
}

/// `out += scale · J_wᵀ w` for a wrench `w` at `frame` (world-aligned; its first
/// `w.len()` components, force before moment), with `J` written into `jac`.
fn add_wrench(
    model: &Model,
    data: &Data,
    frame: usize,
    w: &[f64],
    scale: f64,
    jac: &mut Matrix6xX<f64>,
    out: &mut DVector<f64>,
) -> strata_dynamics::Result<()> {
    strata_dynamics::frame_jacobian(
        model,
        data,
        frame,
        strata_dynamics::ReferenceFrame::LocalWorldAligned,
        jac,
    )?;
    for j in 0..model.nv() {
        let mut acc = 0.0;
        for (r, w) in w.iter().enumerate() {
            acc += jac[(r, j)] * w;
        }
        out[j] += scale * acc;
    }
    Ok(())
}
