//! The decoupling and the control laws at random states of random robots with random
//! hierarchies (2–6 levels; some with Σ m_i > n, some with tasks that depend on higher
//! ones), against the defining identities and against eq. (5) written out directly with
//! an independent construction (SVD bases of `J_i P_i M⁻¹`, finite-difference `Ż`).

#![allow(clippy::needless_range_loop)] // index loops mirror the block formulas of eq. (5)

use nalgebra::{DMatrix, DVector, Vector3};
use strata_control::*;
use strata_dynamics::{JointKind, LinkInertial, Model, RobotBuilder, Transform};

mod common;
use common::Rng;

/// Integer helpers on top of the shared generator.
trait RngExt {
    fn u(&mut self, n: usize) -> usize;
    fn v3(&mut self) -> Vector3<f64>;
}
impl RngExt for Rng {
    fn u(&mut self, n: usize) -> usize {
        ((self.f() + 1.0) * 0.5 * n as f64)
            .floor()
            .min(n as f64 - 1.0) as usize
    }
    fn v3(&mut self) -> Vector3<f64> {
        Vector3::new(self.f(), self.f(), self.f())
    }
}

/// A random tree of `n` joints (revolute, prismatic), links with full inertias.
fn random_robot(rng: &mut Rng, n: usize) -> Model {
    let mut b = RobotBuilder::new("random").link("base", None);
    for k in 1..=n {
        let parent = if k == 1 || rng.f() > -0.4 {
            k - 1
        } else {
            rng.u(k)
        };
        let axis = rng.v3() + Vector3::new(0.0, 0.0, 0.3);
        let kind = if rng.f() > 0.7 {
            JointKind::Prismatic { axis }
        } else {
            JointKind::Revolute { axis }
        };
        let m = 0.5 + rng.f().abs() * 2.0;
        let moments = [
            0.04 + 0.02 * rng.f().abs(),
            0.04 + 0.02 * rng.f().abs(),
            0.04 + 0.02 * rng.f().abs(),
        ];
        let inertia = nalgebra::Matrix3::from_diagonal(&Vector3::from(moments));
        let pname = if parent == 0 {
            "base".to_string()
        } else {
            format!("l{parent}")
        };
        b = b
            .link(
                &format!("l{k}"),
                Some(LinkInertial {
                    mass: m,
                    com: rng.v3() * 0.15,
                    inertia,
                }),
            )
            .joint(
                &format!("j{k}"),
                kind,
                &pname,
                &format!("l{k}"),
                Transform::from_xyz_rpy(
                    [0.1 * rng.f(), 0.1 * rng.f(), 0.3],
                    [rng.f(), rng.f(), rng.f()],
                ),
            );
    }
    Model::from_description(&b.build())
        .unwrap()
        .with_gravity(Vector3::new(0.0, 0.0, -9.81))
        .unwrap()
}

fn spd(rng: &mut Rng, m: usize, scale: f64) -> DMatrix<f64> {
    let a = DMatrix::from_fn(m, m, |_, _| rng.f());
    (&a * a.transpose() + DMatrix::identity(m, m) * 0.5) * scale
}

/// Random hierarchy; returns level specs (quadratic potentials, matrix damping).
fn random_levels(rng: &mut Rng, model: &Model, nlev: usize) -> Vec<LevelSpec> {
    let n = model.nv();
    let mut levels = Vec::new();
    for li in 0..nlev {
        let mut tasks = Vec::new();
        let ntasks = 1 + rng.u(2);
        for _ in 0..ntasks {
            let frame = format!("l{}", 1 + rng.u(n));
            let choice = rng.u(4);
            let task: Box<dyn Task> = match choice {
                0 => {
                    let axes: Vec<usize> = (0..3).filter(|_| rng.f() > -0.3).collect();
                    let axes = if axes.is_empty() { vec![0] } else { axes };
                    Box::new(FramePosition::new(model, &frame, &axes).unwrap())
                }
                1 => Box::new(FrameOrientation::new(model, &frame).unwrap()),
                2 => {
                    let m = 1 + rng.u(3);
                    let w = DMatrix::from_fn(m, n, |_, _| rng.f());
                    Box::new(JointCombination::new("w", w).unwrap())
                }
                _ => {
                    // A task that repeats a direction of level 1: dependent on higher levels.
                    Box::new(JointCombination::joints(model, &["j1"]).unwrap())
                }
            };
            let dim = task.dim();
            let target: Vec<f64> = if task.geometry() == Geometry::Rotation {
                let r = strata_control::geometry::exp_so3(&(rng.v3() * 0.5));
                let mut t = vec![0.0; 9];
                strata_control::geometry::write_rot(&r, &mut t);
                t
            } else {
                (0..dim).map(|_| rng.f()).collect()
            };
            let stiffness = if task.geometry() == Geometry::Rotation {
                Stiffness::Scalar(5.0 + 10.0 * rng.f().abs())
            } else {
                Stiffness::Matrix(spd(rng, dim, 10.0))
            };
            tasks.push(TaskSpec {
                task,
                stiffness,
                target,
            });
        }
        let m: usize = tasks.iter().map(|t| t.task.dim()).sum();
        levels.push(LevelSpec {
            name: format!("L{}", li + 1),
            tasks,
            damping: Damping::Matrix(spd(rng, m, 2.0)),
            drift_gain: 5.0,
            tank: Some(TankParams {
                initial: 0.5,
                max: 1.0,
                min: 0.1,
            }),
        });
    }
    levels
}

/// Orthonormal basis (rows) of the row space of `w`, by SVD, with relative tolerance.
fn svd_row_basis(w: &DMatrix<f64>, rank: usize) -> DMatrix<f64> {
    let svd = w.clone().svd(true, true);
    let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
    idx.sort_by(|&a, &b| {
        svd.singular_values[b]
            .partial_cmp(&svd.singular_values[a])
            .unwrap()
    });
    let vt = svd.v_t.unwrap();
    DMatrix::from_fn(rank, w.ncols(), |r, c| vt[(idx[r], c)])
}

struct Direct {
    z: Vec<DMatrix<f64>>,
}

/// The textbook construction (`docs/theory.md`, hierarchical decoupling), independently: `P_i` from the augmented Jacobian with a
/// pseudo-inverse, bases of the row spaces of `J_i P_i M⁻¹` (or of `P_r M⁻¹` for the
/// levels that take all that remains), with the row-space selection `S` frozen so the
/// basis is smooth in time (needed for the finite-difference `Ż`).
fn direct_bases(
    m: &DMatrix<f64>,
    js: &[DMatrix<f64>],
    ranks: &[usize],
    remaining_kind: &[bool],
    frozen: Option<&[DMatrix<f64>]>,
) -> (Direct, Vec<DMatrix<f64>>) {
    let n = m.nrows();
    let minv = m.clone().try_inverse().unwrap();
    let mut aug: Option<DMatrix<f64>> = None;
    let mut zs = Vec::new();
    let mut sel = Vec::new();
    for (i, j) in js.iter().enumerate() {
        let p = match &aug {
            None => DMatrix::identity(n, n),
            Some(a) => {
                let g = a * &minv * a.transpose();
                let gn = g.norm();
                let gp = g.pseudo_inverse(1e-10 * gn).unwrap();
                DMatrix::identity(n, n) - &minv * a.transpose() * gp * a
            }
        };
        let w = if remaining_kind[i] {
            &p * &minv
        } else {
            j * &p * &minv
        };
        let s = match frozen {
            Some(f) => f[i].clone(),
            None => {
                // Selection S such that Z = S W spans the row space: S = Σ⁻¹Uᵀ restricted.
                let svd = w.clone().svd(true, true);
                let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
                idx.sort_by(|&a, &b| {
                    svd.singular_values[b]
                        .partial_cmp(&svd.singular_values[a])
                        .unwrap()
                });
                let u = svd.u.unwrap();
                DMatrix::from_fn(ranks[i], w.nrows(), |r, c| u[(c, idx[r])])
            }
        };
        zs.push(&s * &w);
        sel.push(s);
        aug = Some(match aug {
            None => j.clone(),
            Some(a) => {
                let mut st = DMatrix::zeros(a.nrows() + j.nrows(), n);
                st.rows_mut(0, a.nrows()).copy_from(&a);
                st.rows_mut(a.nrows(), j.nrows()).copy_from(j);
                st
            }
        });
    }
    let _ = svd_row_basis;
    (Direct { z: zs }, sel)
}

#[test]
fn identities_and_eq5_on_random_hierarchies() {
    let mut rng = Rng(2024);
    let mut worst = [0.0f64; 8];
    let mut cases = 0;
    let mut with_excess = 0;
    let mut with_residual = 0;
    for case in 0..60 {
        let n = 4 + rng.u(6);
        let model = random_robot(&mut rng, n);
        let nlev = 2 + rng.u(5);
        let levels = random_levels(&mut rng, &model, nlev);
        let total_m: usize = levels
            .iter()
            .map(|l| l.tasks.iter().map(|t| t.task.dim()).sum::<usize>())
            .sum();
        let mut cfg = ControllerConfig::new(ControllerKind::Classical, levels);
        cfg.residual_damping = 0.7;
        let mut c = Controller::new(model.clone(), cfg).unwrap();
        let q = DVector::from_fn(n, |_, _| rng.f() * 1.5);
        let qd = DVector::from_fn(n, |_, _| rng.f());
        c.evaluate(&q, &qd).unwrap();
        // The step's τ_μ comes from Ż_iᵀ v_i without forming Ż_i; the diagnostic Ż_i are
        // formed by the recursion of the module doc, so both are checked against each
        // other here (and τ against finite differences below).
        let tau_fast = c.torque().clone();
        c.set_full_diagnostics(true);
        c.evaluate(&q, &qd).unwrap();
        assert_eq!(
            &tau_fast,
            c.torque(),
            "case {case}: Ż diagnostics changed τ"
        );
        let h = c.diagnostics().hierarchy();
        let ranks: Vec<usize> = h.levels().iter().map(|l| l.rank()).collect();
        if total_m > n {
            with_excess += 1;
        }
        if h.residual().is_some() {
            with_residual += 1;
        }
        let mm = c.diagnostics().dynamics().mass_matrix.clone();
        let cc = c.diagnostics().dynamics().coriolis_matrix.clone();
        let mut all: Vec<&LevelDecoupling> = h.levels().iter().collect();
        if let Some(r) = h.residual() {
            all.push(r);
        }
        assert_eq!(
            all.iter().map(|l| l.rank()).sum::<usize>(),
            n,
            "case {case}: ranks {ranks:?}"
        );
        // Z_i M Z_jᵀ = 0 and the full Z is invertible (J̄ J̄⁻¹ = I).
        for (i, li) in all.iter().enumerate() {
            for lj in all.iter().take(i) {
                let zi = li.z().into_owned();
                let zj = lj.z().into_owned();
                let r = (&zi * &mm * zj.transpose()).norm() / (zi.norm() * zj.norm() * mm.norm());
                worst[0] = worst[0].max(r);
            }
        }
        // q̇ = Σ Z_iᵀ v_i, q̇ᵀ τ_μ = 0, μ_off skew.
        let mut qs = DVector::zeros(n);
        for l in &all {
            qs += l.z().transpose() * l.v();
        }
        worst[1] = worst[1].max((qs - &qd).norm() / qd.norm());
        let tmu = h.tau_mu().clone();
        worst[2] =
            worst[2].max(qd.dot(&tmu).abs() / (qd.norm() * (tmu.norm() + (&cc * &qd).norm())));
        let zfull = DMatrix::from_fn(n, n, |r, col| {
            let mut r = r;
            for l in &all {
                if r < l.rank() {
                    return l.z()[(r, col)];
                }
                r -= l.rank();
            }
            unreachable!()
        });
        let zdfull = DMatrix::from_fn(n, n, |r, col| {
            let mut r = r;
            for l in &all {
                if r < l.rank() {
                    return l.z_dot()[(r, col)];
                }
                r -= l.rank();
            }
            unreachable!()
        });
        // u_i = Ż_iᵀ v_i, batched in the step, against the diagonal Ż_i (errors relative
        // to the size of these products over the whole hierarchy: a level whose u is ~0
        // shows only the rounding of the others' scale).
        let u_scale: f64 = all
            .iter()
            .map(|l| l.z_dot().norm() * l.v().norm())
            .sum::<f64>()
            + 1e-300;
        for l in &all {
            let u_diag = l.z_dot().transpose() * l.v();
            worst[7] = worst[7].max((&u_diag - l.coupling_velocity()).norm() / u_scale);
        }
        let mu = &zfull * (&cc * zfull.transpose() + &mm * zdfull.transpose());
        let mut off = mu.clone();
        let mut o = 0;
        for l in &all {
            let k = l.rank();
            off.view_mut((o, o), (k, k)).fill(0.0);
            o += k;
        }
        worst[3] = worst[3].max((&off + off.transpose()).norm() / mu.norm().max(1e-12));
        // J_j Z_iᵀ = 0 for j < i: rebuild J from the tasks' own evaluation.
        let (jacs, _) = task_jacobians(&mut c, &q, &qd);
        for (i, li) in h_levels(&c).iter().enumerate() {
            for jj in jacs.iter().take(i) {
                let zi = li.clone();
                let r = (jj * zi.transpose()).norm() / (jj.norm() * zi.norm()).max(1e-300);
                worst[4] = worst[4].max(r);
            }
        }
        // Eq. (5) directly, with SVD bases and finite-difference Ż.
        let rem: Vec<bool> = c
            .diagnostics()
            .hierarchy()
            .levels()
            .iter()
            .map(|l| l.basis() == BasisKind::Remaining)
            .collect();
        let mut jac_list = jacs.clone();
        let mut rem_list = rem.clone();
        let mut rank_list = ranks.clone();
        if let Some(r) = c.diagnostics().hierarchy().residual() {
            jac_list.push(DMatrix::identity(n, n));
            rem_list.push(true);
            rank_list.push(r.rank());
        }
        let (d0, sel) = direct_bases(&mm, &jac_list, &rank_list, &rem_list, None);
        let eps = 1e-6;
        let shifted = |c: &mut Controller, s: f64| {
            let qs = &q + &qd * s;
            let (mut js, _) = task_jacobians(c, &qs, &qd);
            if rank_list.len() > js.len() {
                js.push(DMatrix::identity(n, n));
            }
            let m = c.diagnostics().dynamics().mass_matrix.clone();
            direct_bases(&m, &js, &rank_list, &rem_list, Some(&sel)).0
        };
        let dp = shifted(&mut c, eps);
        let dm = shifted(&mut c, -eps);
        c.evaluate(&q, &qd).unwrap();
        let tau_direct = eq5(&c, &mm, &cc, &qd, &jacs, &d0, &dp, &dm, eps);
        assert_eq!(
            c.diagnostics().coupling_scale(),
            1.0,
            "case {case}: τ_μ limited, eq. (5) comparison void"
        );
        let tau = c.torque().clone();
        worst[5] = worst[5].max((&tau - &tau_direct).norm() / tau.norm());
        cases += 1;
    }
    println!(
        "{cases} cases ({with_excess} with Σm > n, {with_residual} with a residual level): ZMZ {:.1e}  qd {:.1e}  qd·τμ {:.1e}  μ_off skew {:.1e}  JZ {:.1e}  τ vs eq.(5) {:.1e}  Żᵀv vs Ż {:.1e}",
        worst[0], worst[1], worst[2], worst[3], worst[4], worst[5], worst[7]
    );
    assert!(with_excess > 5 && with_residual > 5);
    assert!(
        worst[0] < 1e-10
            && worst[1] < 1e-9
            && worst[2] < 1e-10
            && worst[3] < 1e-9
            && worst[4] < 1e-9
            && worst[7] < 1e-10,
        "{worst:?}"
    );
    assert!(worst[5] < 1e-6, "τ differs from eq. (5): {worst:?}");
}

fn h_levels(c: &Controller) -> Vec<DMatrix<f64>> {
    c.diagnostics()
        .hierarchy()
        .levels()
        .iter()
        .map(|l| l.z().into_owned())
        .collect()
}

/// Evaluates the controller at (q, qd) and returns the stacked task Jacobians per level.
fn task_jacobians(
    c: &mut Controller,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> (Vec<DMatrix<f64>>, ()) {
    c.evaluate(q, qd).unwrap();
    (
        c.diagnostics()
            .hierarchy()
            .levels()
            .iter()
            .map(|l| l.jacobian().into_owned())
            .collect(),
        (),
    )
}

#[allow(clippy::too_many_arguments)]
fn eq5(
    c: &Controller,
    m: &DMatrix<f64>,
    cmat: &DMatrix<f64>,
    qd: &DVector<f64>,
    jacs: &[DMatrix<f64>],
    d0: &Direct,
    dp: &Direct,
    dm: &Direct,
    eps: f64,
) -> DVector<f64> {
    let n = m.nrows();
    let r = d0.z.len();
    let zdot: Vec<DMatrix<f64>> = (0..r)
        .map(|i| (&dp.z[i] - &dm.z[i]) / (2.0 * eps))
        .collect();
    let lam: Vec<DMatrix<f64>> = d0.z.iter().map(|z| z * m * z.transpose()).collect();
    let jbar: Vec<DMatrix<f64>> = (0..r)
        .map(|i| lam[i].clone().try_inverse().unwrap() * &d0.z[i] * m)
        .collect();
    let v: Vec<DVector<f64>> = jbar.iter().map(|jb| jb * qd).collect();
    // τ_μ = Σ_i J̄_iᵀ Σ_{j≠i} μ_ij v_j,   μ_ij = Z_i (C Z_jᵀ + M Ż_jᵀ)
    let mut tau_mu = DVector::zeros(n);
    for i in 0..r {
        let mut acc = DVector::zeros(d0.z[i].nrows());
        for j in 0..r {
            if i != j {
                let mu_ij = &d0.z[i] * (cmat * d0.z[j].transpose() + m * zdot[j].transpose());
                acc += mu_ij * &v[j];
            }
        }
        tau_mu += jbar[i].transpose() * acc;
    }
    let mut tau = c.diagnostics().dynamics().gravity_torque.clone() + tau_mu;
    for (i, lvl) in c.levels().iter().enumerate() {
        let jtf = jacs[i].transpose() * lvl.force();
        // On level 1, τ_1^p = J_1ᵀ F_1; the projected form below equals it at full rank.
        tau += if i == 0 {
            jtf
        } else {
            jbar[i].transpose() * (&d0.z[i] * jtf)
        };
    }
    if r > c.levels().len() {
        // Residual: −d J̄ᵀ Z (Zᵀ v).
        let i = r - 1;
        let qres = d0.z[i].transpose() * &v[i];
        tau -= jbar[i].transpose() * (&d0.z[i] * qres) * 0.7;
    }
    tau
}

/// `Ż_i` (diagnostic) and the batched `u_i = Ż_iᵀ v_i` of the step against central
/// differences of the library's own `Z_i` along `q̇` (`Z` depends on `q` only; the pivot
/// choice is the same at `q ± h q̇` for these states, checked by the ranks).
#[test]
fn z_dot_and_coupling_velocities_match_finite_differences() {
    let mut rng = Rng(12345);
    let (mut compared, mut worst_zd, mut worst_u) = (0, 0.0f64, 0.0f64);
    for _case in 0..20 {
        let n = 3 + rng.u(6);
        let model = random_robot(&mut rng, n);
        let nlev = 2 + rng.u(5);
        let levels = random_levels(&mut rng, &model, nlev);
        let mut cfg = ControllerConfig::new(ControllerKind::Classical, levels);
        cfg.residual_damping = 0.7;
        let mut c = Controller::new(model.clone(), cfg).unwrap();
        c.set_full_diagnostics(true);
        let q = DVector::from_fn(n, |_, _| rng.f() * 1.5);
        let qd = DVector::from_fn(n, |_, _| rng.f());
        let h = 1e-6;
        let zs = |c: &mut Controller, q: &DVector<f64>| -> Vec<DMatrix<f64>> {
            c.evaluate(q, &qd).unwrap();
            c.diagnostics()
                .hierarchy()
                .levels()
                .iter()
                .map(|l| l.z().into_owned())
                .collect()
        };
        let zp = zs(&mut c, &(&q + &qd * h));
        let zm = zs(&mut c, &(&q - &qd * h));
        c.evaluate(&q, &qd).unwrap();
        for (i, l) in c.diagnostics().hierarchy().levels().iter().enumerate() {
            let k = l.rank();
            if k == 0 || zp[i].nrows() != k || zm[i].nrows() != k {
                continue;
            }
            let zd_fd = (&zp[i] - &zm[i]) / (2.0 * h);
            let scale = zd_fd.norm().max(l.z().norm() * qd.norm());
            worst_zd = worst_zd.max((l.z_dot() - &zd_fd).norm() / scale);
            let u_fd = zd_fd.transpose() * l.v();
            worst_u = worst_u.max((l.coupling_velocity() - &u_fd).norm() / (scale * l.v().norm()));
            compared += 1;
        }
    }
    println!("{compared} levels: Ż against central differences {worst_zd:.1e}, Żᵀv {worst_u:.1e}");
    assert!(compared > 30, "{compared}");
    assert!(
        worst_zd < 1e-6 && worst_u < 1e-6,
        "{worst_zd:e} {worst_u:e}"
    );
}
