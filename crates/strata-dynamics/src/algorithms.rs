//! The dynamics algorithms. Each takes the immutable [`Model`] and writes into the
//! preallocated [`Data`]; none allocates. Quantities are propagated in world
//! coordinates (see [`spatial`](crate::spatial)).
//!
//! Typical use per control cycle:
//! ```
//! use strata_dynamics::{builtin, Data, update_kinematics, crba, coriolis_matrix, gravity_torque};
//! use nalgebra::DVector;
//! let model = builtin::paper_planar6();
//! let mut data = Data::new(&model);
//! let q = DVector::from_vec(builtin::PAPER_PLANAR6_Q0.to_vec());
//! let qd = DVector::from_element(6, 0.1);
//! update_kinematics(&model, &mut data, &q, &qd).unwrap();
//! crba(&model, &mut data);
//! coriolis_matrix(&model, &mut data);
//! gravity_torque(&model, &mut data);
//! assert!(data.mass_matrix[(0, 0)] > 0.0);
//! ```

use crate::data::Data;
use crate::error::{DynamicsError, Result};
use crate::model::{DofKind, Model};
use crate::spatial::{
    ang, cross_force, cross_motion, lin, spatial, CoriolisFactor, SpatialInertia, Transform,
};
use nalgebra::{Dyn, Matrix, StorageMut, Vector3, Vector6, U6};
use strata_linalg::strided::{self, MatMut, MatRef};

/// Frame in which a frame Jacobian is expressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// Spatial velocity at the world origin, world axes (Pinocchio `WORLD`).
    World,
    /// Velocity of the frame origin and angular velocity, in the frame's own axes
    /// (Pinocchio `LOCAL`).
    Local,
    /// Velocity of the frame origin and angular velocity, in world axes (Pinocchio
    /// `LOCAL_WORLD_ALIGNED`). This is what task-space controllers use.
    LocalWorldAligned,
}

fn check_vec(what: &'static str, v: &nalgebra::DVector<f64>, n: usize) -> Result<()> {
    if v.len() != n {
        return Err(DynamicsError::Dimension {
            what,
            expected: n,
            got: v.len(),
        });
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(DynamicsError::NonFinite { what });
    }
    Ok(())
}

/// Forward kinematics and velocities: body placements, world motion subspaces `S_i`,
/// their derivatives `Ṡ_i`, body velocities and world inertias. Every other algorithm
/// reads these, so call this first for each new `(q, q̇)`.
pub fn update_kinematics(
    model: &Model,
    data: &mut Data,
    q: &nalgebra::DVector<f64>,
    qd: &nalgebra::DVector<f64>,
) -> Result<()> {
    let n = model.nv();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    data.q.copy_from(q);
    data.qd.copy_from(qd);
    for (i, body) in model.bodies().iter().enumerate() {
        let p = &body.placement;
        let axis = body.axis.as_ref();
        let local = match body.kind {
            DofKind::Revolute => {
                let (s, c) = q[i].sin_cos();
                let [pa, paa] = model.rodrigues(i);
                Transform {
                    rotation: p.rotation + pa * s + paa * (1.0 - c),
                    translation: p.translation,
                }
            }
            DofKind::Prismatic => Transform {
                rotation: p.rotation,
                translation: p.translation + p.rotation * (axis * q[i]),
            },
        };
        let (placement, v_parent) = match body.parent {
            Some(pi) => (data.body_placement[pi].compose(&local), data.velocity[pi]),
            None => (local, Vector6::zeros()),
        };
        let w = placement.rotation * axis;
        let s = match body.kind {
            DofKind::Revolute => spatial(&placement.translation.cross(&w), &w),
            DofKind::Prismatic => spatial(&w, &Vector3::zeros()),
        };
        let v = v_parent + s * qd[i];
        data.motion_subspace[i] = s;
        data.motion_subspace_dot[i] = cross_motion(&v, &s);
        data.velocity[i] = v;
        data.inertia_world[i] = body.inertia.transformed(&placement);
        data.body_placement[i] = placement;
    }
    Ok(())
}

fn composite_inertias(model: &Model, data: &mut Data) {
    data.composite.copy_from_slice(&data.inertia_world);
    for i in (0..model.nv()).rev() {
        if let Some(p) = model.bodies()[i].parent {
            let c = data.composite[i];
            data.composite[p].add_assign(&c);
        }
    }
}

/// Composite Coriolis factors `Bcrb_i` of the subtrees, into `data.composite_factor`.
fn composite_factors(model: &Model, data: &mut Data) {
    let n = model.nv();
    for i in 0..n {
        data.composite_factor[i] = CoriolisFactor::new(&data.inertia_world[i], &data.velocity[i]);
    }
    for i in (0..n).rev() {
        if let Some(p) = model.bodies()[i].parent {
            let b = data.composite_factor[i];
            data.composite_factor[p].add_assign(&b);
        }
    }
}

/// Mass matrix `M(q)` by the composite rigid body algorithm, into `data.mass_matrix`.
pub fn crba(model: &Model, data: &mut Data) {
    composite_inertias(model, data);
    let n = model.nv();
    let m = data.mass_matrix.as_mut_slice();
    m.fill(0.0);
    for i in 0..n {
        let f = data.composite[i].mul_motion(&data.motion_subspace[i]);
        for &j in model.support(i) {
            let mij = data.motion_subspace[j].dot(&f);
            m[i + j * n] = mij;
            m[j + i * n] = mij;
        }
    }
}

/// Coriolis matrix `C(q, q̇)` into `data.coriolis_matrix`: the factorisation of
/// Pinocchio's `computeCoriolisMatrix` (Echeandia & Wensing's `B`), for which
/// `Ṁ = C + Cᵀ` and `C q̇` is the Coriolis/centrifugal vector:
/// `C = Σ_b J_bᵀ (Y_b J̇_b + B_b J_b)` over bodies `b` with body Jacobians `J_b`.
pub fn coriolis_matrix(model: &Model, data: &mut Data) {
    composite_inertias(model, data);
    composite_factors(model, data);
    let n = model.nv();
    let c = data.coriolis_matrix.as_mut_slice();
    c.fill(0.0);
    for k in 0..n {
        let s_k = &data.motion_subspace[k];
        let ycrb = &data.composite[k];
        let bcrb = &data.composite_factor[k];
        let support = model.support(k);
        // Column k, rows k and its ancestors: S_iᵀ (Ycrb_k Ṡ_k + Bcrb_k S_k).
        let df = ycrb.mul_motion(&data.motion_subspace_dot[k]) + bcrb.mul_motion(s_k);
        for &i in support {
            c[i + k * n] = data.motion_subspace[i].dot(&df);
        }
        // Row k, strict ancestors j: S_kᵀ (Ycrb_k Ṡ_j + Bcrb_k S_j).
        let a = ycrb.mul_motion(s_k);
        let b = ang(&bcrb.transpose_mul_motion(s_k));
        for &j in &support[1..] {
            c[k + j * n] =
                a.dot(&data.motion_subspace_dot[j]) + b.dot(&ang(&data.motion_subspace[j]));
        }
    }
}

/// `Ṁ = C + Cᵀ` from the Coriolis matrix already in `data`.
fn mass_matrix_dot_from_coriolis(data: &mut Data) {
    let n = data.coriolis_matrix.nrows();
    let c = data.coriolis_matrix.as_slice();
    let md = data.mass_matrix_dot.as_mut_slice();
    strata_linalg::by_size!(n, symmetric_sum(c, md), symmetric_sum_loops(n, c, md));
}

/// `out = a + aᵀ` for a column-major `N × N` matrix (unrolled, see
/// [`strata_linalg::by_size!`]).
#[inline(never)]
fn symmetric_sum<const N: usize>(a: &[f64], out: &mut [f64]) {
    symmetric_sum_loops(N, a, out)
}

#[inline(always)]
fn symmetric_sum_loops(n: usize, a: &[f64], out: &mut [f64]) {
    let (a, out) = (&a[..n * n], &mut out[..n * n]);
    for j in 0..n {
        for i in 0..n {
            out[i + j * n] = a[i + j * n] + a[j + i * n];
        }
    }
}

/// `Ṁ = C + Cᵀ` into `data.mass_matrix_dot` (computes the Coriolis matrix as well).
pub fn mass_matrix_derivative(model: &Model, data: &mut Data) {
    coriolis_matrix(model, data);
    mass_matrix_dot_from_coriolis(data);
}

/// Everything one control step needs, in one pass: the kinematics of `(q, q̇)` (as
/// [`update_kinematics`], so frame Jacobians and their derivatives can be read
/// afterwards), `M` (`data.mass_matrix`), `C` (`data.coriolis_matrix`), `Ṁ = C + Cᵀ`
/// (`data.mass_matrix_dot`) and `g` (`data.gravity_torque`). The results are
/// bit-for-bit those of the separate functions, but composite inertias are computed once
/// and `M`, `C` and `g` share their products.
pub fn compute_all_terms(
    model: &Model,
    data: &mut Data,
    q: &nalgebra::DVector<f64>,
    qd: &nalgebra::DVector<f64>,
) -> Result<()> {
    update_kinematics(model, data, q, qd)?;
    composite_inertias(model, data);
    composite_factors(model, data);
    let g = model.gravity();
    let gravity_free = g == Vector3::zeros();
    let n = model.nv();
    strata_linalg::by_size!(
        n,
        mass_and_coriolis_sized(model, data, &g, gravity_free),
        mass_and_coriolis(n, model, data, &g, gravity_free)
    );
    mass_matrix_dot_from_coriolis(data);
    Ok(())
}

/// [`mass_and_coriolis`] at the compile-time size `N = n ≤ 8` (constant strides into
/// `M` and `C`, so their stores need no bounds checks).
#[inline(never)]
fn mass_and_coriolis_sized<const N: usize>(
    model: &Model,
    data: &mut Data,
    g: &Vector3<f64>,
    gravity_free: bool,
) {
    mass_and_coriolis(N, model, data, g, gravity_free)
}

/// `M`, `C` and `g` of [`compute_all_terms`] from the composite inertias and factors:
/// for each joint `k`, its entries with every ancestor `i` (and itself).
#[inline(always)]
fn mass_and_coriolis(
    n: usize,
    model: &Model,
    data: &mut Data,
    g: &Vector3<f64>,
    gravity_free: bool,
) {
    let m = &mut data.mass_matrix.as_mut_slice()[..n * n];
    let c = &mut data.coriolis_matrix.as_mut_slice()[..n * n];
    m.fill(0.0);
    c.fill(0.0);
    for k in 0..n {
        let s_k = &data.motion_subspace[k];
        let ycrb = &data.composite[k];
        let bcrb = &data.composite_factor[k];
        let support = model.support(k);
        let f = ycrb.mul_motion(s_k);
        let df = ycrb.mul_motion(&data.motion_subspace_dot[k]) + bcrb.mul_motion(s_k);
        // Bᵀ S has no linear part: only its angular part pairs with S_j below.
        let b = ang(&bcrb.transpose_mul_motion(s_k));
        // (No gravity, e.g. a robot moving in a horizontal plane: no products.)
        data.gravity_torque[k] = if gravity_free {
            0.0
        } else {
            gravity_component(ycrb, s_k, g)
        };
        for &i in support {
            let s_i = &data.motion_subspace[i];
            let mik = s_i.dot(&f);
            m[k + i * n] = mik;
            m[i + k * n] = mik;
            c[i + k * n] = s_i.dot(&df);
        }
        for &j in &support[1..] {
            c[k + j * n] =
                f.dot(&data.motion_subspace_dot[j]) + b.dot(&ang(&data.motion_subspace[j]));
        }
    }
}

/// Spatial acceleration that stands for gravity: the base accelerates upwards.
#[inline]
fn gravity_acceleration(model: &Model) -> Vector6<f64> {
    spatial(&(-model.gravity()), &Vector3::zeros())
}

/// `S · (Y a_g)`: the torque of gravity on inertia `y` about motion `s`, with the
/// gravity acceleration `a_g = (−g, 0)`, for which `Y a_g = (−m g, g × h)`.
#[inline]
fn gravity_component(y: &SpatialInertia, s: &Vector6<f64>, g: &Vector3<f64>) -> f64 {
    let f = spatial(&(-g * y.mass), &g.cross(&y.first_moment));
    s.dot(&f)
}

/// Generalized gravity `g(q)` into `data.gravity_torque`: `g_i = S_iᵀ Ycrb_i a_g` with
/// the composite inertias of the subtrees (the same numbers as in
/// [`compute_all_terms`]).
pub fn gravity_torque(model: &Model, data: &mut Data) {
    composite_inertias(model, data);
    let g = model.gravity();
    for i in 0..model.nv() {
        data.gravity_torque[i] =
            gravity_component(&data.composite[i], &data.motion_subspace[i], &g);
    }
}

/// Sums body forces over subtrees and projects them on the joints, into `data.tau`.
fn backward_torques(model: &Model, data: &mut Data) {
    for i in (0..model.nv()).rev() {
        data.tau[i] = data.motion_subspace[i].dot(&data.force[i]);
        if let Some(p) = model.bodies()[i].parent {
            let f = data.force[i];
            data.force[p] += f;
        }
    }
}

/// Inverse dynamics (recursive Newton–Euler): `τ = M q̈ + C q̇ + g` for the `(q, q̇)` of
/// the last kinematics update, into `data.tau`.
pub fn rnea(model: &Model, data: &mut Data, qdd: &nalgebra::DVector<f64>) -> Result<()> {
    check_vec("qdd", qdd, model.nv())?;
    rnea_unchecked(model, data, Some(qdd.as_slice()));
    Ok(())
}

/// RNEA without argument checks; `qdd = None` means zero acceleration (bias torques).
fn rnea_unchecked(model: &Model, data: &mut Data, qdd: Option<&[f64]>) {
    let a0 = gravity_acceleration(model);
    for (i, body) in model.bodies().iter().enumerate() {
        let a_parent = body.parent.map_or(a0, |p| data.acc[p]);
        let qdd_i = qdd.map_or(0.0, |a| a[i]);
        let a =
            a_parent + data.motion_subspace_dot[i] * data.qd[i] + data.motion_subspace[i] * qdd_i;
        data.acc[i] = a;
        let y = &data.inertia_world[i];
        let v = &data.velocity[i];
        data.force[i] = y.mul_motion(&a) + cross_force(v, &y.mul_motion(v));
    }
    backward_torques(model, data);
}

/// Forward dynamics: `q̈ = M⁻¹ (τ − C q̇ − g)` for the state of the last kinematics
/// update, into `data.qdd` (also leaves `M` in `data.mass_matrix` and the bias torques
/// `C q̇ + g` in `data.tau`). `M` is factorised by `strata_linalg`'s allocation-free
/// Cholesky; a failing pivot `j` (M singular at this `q`, only possible for degenerate
/// models) is [`DynamicsError::SingularMassMatrix`]` { pivot: j }`, and `data.qdd` is
/// then zero.
pub fn forward_dynamics(
    model: &Model,
    data: &mut Data,
    tau: &nalgebra::DVector<f64>,
) -> Result<()> {
    let n = model.nv();
    check_vec("tau", tau, n)?;
    crba(model, data);
    // Bias torques with zero acceleration: C q̇ + g.
    rnea_unchecked(model, data, None);
    let chol = data.mass_cholesky.as_mut_slice();
    chol.copy_from_slice(data.mass_matrix.as_slice());
    for ((a, t), b) in data.qdd.iter_mut().zip(tau.iter()).zip(data.tau.iter()) {
        *a = t - b;
    }
    // The relative pivot threshold of `strata_linalg::cholesky`, on the contiguous kernels.
    let max_diag = (0..n).map(|i| chol[i * (n + 1)].abs()).fold(0.0, f64::max);
    let tol = n as f64 * strata_linalg::cholesky::CHOLESKY_TOL_FACTOR * max_diag;
    let solved =
        strided::cholesky_in_place(MatMut::from(&mut data.mass_cholesky), tol).and_then(|()| {
            strided::cholesky_solve_in_place(
                MatRef::from(&data.mass_cholesky),
                MatMut::from(&mut data.qdd),
            )
        });
    let result = match solved {
        Err(strata_linalg::LinalgError::NotPositiveDefinite { pivot }) => {
            Err(DynamicsError::SingularMassMatrix { pivot })
        }
        // Shapes match by construction of `Data`; nothing else can fail.
        Err(_) => Err(DynamicsError::SingularMassMatrix { pivot: n }),
        // Inputs were checked finite, so this is overflow of an ill-conditioned solve.
        Ok(()) if !data.qdd.iter().all(|x| x.is_finite()) => {
            Err(DynamicsError::NonFinite { what: "qdd" })
        }
        Ok(()) => Ok(()),
    };
    if result.is_err() {
        data.qdd.fill(0.0);
    }
    result
}

/// Kinetic energy `½ q̇ᵀ M q̇` of the last kinematics update.
pub fn kinetic_energy(model: &Model, data: &Data) -> f64 {
    (0..model.nv())
        .map(|i| data.inertia_world[i].kinetic_energy(&data.velocity[i]))
        .sum()
}

/// Potential energy of gravity, `−Σ m_i gᵀ c_i` (zero at the world origin height).
pub fn potential_energy(model: &Model, data: &Data) -> f64 {
    let g = model.gravity();
    -(0..model.nv())
        .map(|i| g.dot(&data.inertia_world[i].first_moment))
        .sum::<f64>()
}

/// World placement of frame `frame` (index from [`Model::frame_index`]).
pub fn frame_placement(model: &Model, data: &Data, frame: usize) -> Transform {
    let f = &model.frames()[frame];
    match f.body {
        Some(b) => data.body_placement[b].compose(&f.placement),
        None => f.placement,
    }
}

/// Velocity of a frame: linear velocity of its origin and angular velocity, in world
/// axes (the local-world-aligned twist).
pub fn frame_velocity(model: &Model, data: &Data, frame: usize) -> Vector6<f64> {
    let f = &model.frames()[frame];
    match f.body {
        Some(b) => {
            let p = frame_placement(model, data, frame).translation;
            let v = &data.velocity[b];
            spatial(&(lin(v) + ang(v).cross(&p)), &ang(v))
        }
        None => Vector6::zeros(),
    }
}

/// Column `j` of the local-world-aligned Jacobian of a point `p` (world coordinates)
/// that moves with a descendant of joint `j`: `(v_j + ω_j × p, ω_j)` for the joint's
/// world motion subspace `S_j = (v_j, ω_j)`. Columns of joints that do not support the
/// point are zero; that choice is the caller's (see [`Model::support`]).
#[inline]
pub fn point_jacobian_column(data: &Data, j: usize, p: &Vector3<f64>) -> Vector6<f64> {
    let s = &data.motion_subspace[j];
    spatial(&(lin(s) + ang(s).cross(p)), &ang(s))
}

/// Time derivative of [`point_jacobian_column`] for the point velocity `ṗ`:
/// `(v̇_j + ω̇_j × p + ω_j × ṗ, ω̇_j)` with `Ṡ_j = (v̇_j, ω̇_j)`.
#[inline]
pub fn point_jacobian_column_dot(
    data: &Data,
    j: usize,
    p: &Vector3<f64>,
    p_dot: &Vector3<f64>,
) -> Vector6<f64> {
    let (s, sd) = (&data.motion_subspace[j], &data.motion_subspace_dot[j]);
    spatial(
        &(lin(sd) + ang(sd).cross(p) + ang(s).cross(p_dot)),
        &ang(sd),
    )
}

/// Frame Jacobian (6 × n, linear rows first) in the chosen reference frame.
pub fn frame_jacobian<S: StorageMut<f64, U6, Dyn>>(
    model: &Model,
    data: &Data,
    frame: usize,
    reference: ReferenceFrame,
    out: &mut Matrix<f64, U6, Dyn, S>,
) -> Result<()> {
    frame_jacobian_impl(model, data, frame, reference, out, false)
}

/// Time derivative `J̇(q, q̇)` of [`frame_jacobian`] in the same reference frame
/// (the exact derivative along the velocity of the last kinematics update).
pub fn frame_jacobian_dot<S: StorageMut<f64, U6, Dyn>>(
    model: &Model,
    data: &Data,
    frame: usize,
    reference: ReferenceFrame,
    out: &mut Matrix<f64, U6, Dyn, S>,
) -> Result<()> {
    frame_jacobian_impl(model, data, frame, reference, out, true)
}

fn frame_jacobian_impl<S: StorageMut<f64, U6, Dyn>>(
    model: &Model,
    data: &Data,
    frame: usize,
    reference: ReferenceFrame,
    out: &mut Matrix<f64, U6, Dyn, S>,
    derivative: bool,
) -> Result<()> {
    let n = model.nv();
    if out.ncols() != n {
        return Err(DynamicsError::Dimension {
            what: "frame Jacobian columns",
            expected: n,
            got: out.ncols(),
        });
    }
    if frame >= model.frames().len() {
        return Err(DynamicsError::Dimension {
            what: "frame index",
            expected: model.frames().len(),
            got: frame,
        });
    }
    let Some(body) = model.frames()[frame].body else {
        out.fill(0.0);
        return Ok(());
    };
    let f = &model.frames()[frame];
    let xb = &data.body_placement[body];
    let p = xb.rotation * f.placement.translation + xb.translation;
    // Frame axes, needed only for the LOCAL reference.
    let rt = match reference {
        ReferenceFrame::Local => (xb.rotation * f.placement.rotation).transpose(),
        _ => nalgebra::Matrix3::identity(),
    };
    let vb = &data.velocity[body];
    // Velocity of the frame origin and angular velocity of the frame (world axes).
    let p_dot = lin(vb) + ang(vb).cross(&p);
    let omega = ang(vb);
    // Columns of the support of `body` are written, all others are zero (columns above
    // `body` are never in its support: parents come first in depth-first order).
    let support = model.support(body);
    let mut next = 0;
    for j in (0..n).rev() {
        if next >= support.len() || support[next] != j {
            for r in 0..6 {
                out[(r, j)] = 0.0;
            }
            continue;
        }
        next += 1;
        let col = if !derivative {
            match reference {
                ReferenceFrame::World => data.motion_subspace[j],
                ReferenceFrame::LocalWorldAligned => point_jacobian_column(data, j, &p),
                ReferenceFrame::Local => {
                    let c = point_jacobian_column(data, j, &p);
                    spatial(&(rt * lin(&c)), &(rt * ang(&c)))
                }
            }
        } else {
            match reference {
                ReferenceFrame::World => data.motion_subspace_dot[j],
                ReferenceFrame::LocalWorldAligned => point_jacobian_column_dot(data, j, &p, &p_dot),
                ReferenceFrame::Local => {
                    // d/dt (Rᵀ x) = Rᵀ (ẋ − ω × x)
                    let c = point_jacobian_column(data, j, &p);
                    let cd = point_jacobian_column_dot(data, j, &p, &p_dot);
                    spatial(
                        &(rt * (lin(&cd) - omega.cross(&lin(&c)))),
                        &(rt * (ang(&cd) - omega.cross(&ang(&c)))),
                    )
                }
            }
        };
        for r in 0..6 {
            out[(r, j)] = col[r];
        }
    }
    Ok(())
}
