//! The manipulability measure `sqrt(det(J Jᵀ))` of selected rows of a frame Jacobian, for
//! unilateral singularity avoidance.

use super::{ang, frame, lin, Task};
use crate::error::{invalid, Result};
use nalgebra::{DMatrix, DMatrixViewMut, Vector3, Vector6};
use strata_dynamics::{
    frame_placement, frame_velocity, point_jacobian_column, point_jacobian_column_dot, Data, Model,
};

/// A row-major `R × R` matrix of compile-time size.
type Square<const R: usize> = [[f64; R]; R];

/// Adjugate `P = adj(A)` of the symmetric `R × R` matrix `a`, its time derivative along
/// `ȧ`, and `det A`. Closed form for `R ≤ 3` (exact through singularities: the cofactors
/// are products of two entries, differentiated by the product rule); for `R > 3` via
/// Cholesky (`det·A⁻¹`), with zero adjugate where `A` is singular. `scratch` is an
/// `R × R` buffer.
fn adjugate_and_derivative<const R: usize, const RATES: bool>(
    a: &Square<R>,
    adot: &Square<R>,
    scratch: &mut DMatrix<f64>,
) -> (f64, Square<R>, Square<R>) {
    let mut p = [[0.0; R]; R];
    let mut pd = [[0.0; R]; R];
    match R {
        1 => {
            p[0][0] = 1.0;
            (a[0][0], p, pd)
        }
        2 => {
            p[0][0] = a[1][1];
            p[1][1] = a[0][0];
            p[0][1] = -a[0][1];
            p[1][0] = -a[1][0];
            if RATES {
                pd[0][0] = adot[1][1];
                pd[1][1] = adot[0][0];
                pd[0][1] = -adot[0][1];
                pd[1][0] = -adot[1][0];
            }
            (a[0][0] * a[1][1] - a[0][1] * a[1][0], p, pd)
        }
        3 => {
            // Cofactor C_ji = a_{r0 c0} a_{r1 c1} − a_{r0 c1} a_{r1 c0} and its product-rule
            // derivative.
            for i in 0..3 {
                for j in 0..3 {
                    let (r0, r1) = ((j + 1) % 3, (j + 2) % 3);
                    let (c0, c1) = ((i + 1) % 3, (i + 2) % 3);
                    p[i][j] = a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0];
                    if RATES {
                        pd[i][j] = adot[r0][c0] * a[r1][c1] + a[r0][c0] * adot[r1][c1]
                            - adot[r0][c1] * a[r1][c0]
                            - a[r0][c1] * adot[r1][c0];
                    }
                }
            }
            let det = (0..3).map(|j| a[0][j] * p[j][0]).sum();
            (det, p, pd)
        }
        _ => {
            for i in 0..R {
                for j in 0..R {
                    scratch[(i, j)] = a[i][j];
                }
            }
            if strata_linalg::cholesky_in_place(scratch).is_err() {
                return (0.0, p, pd);
            }
            let det: f64 = (0..R).map(|i| scratch[(i, i)] * scratch[(i, i)]).product();
            // A⁻¹ column by column, then P = det A⁻¹, Ṗ = ḋet A⁻¹ − det A⁻¹ Ȧ A⁻¹.
            let mut inv = [[0.0; R]; R];
            for c in 0..R {
                let mut col = nalgebra::SVector::<f64, 6>::zeros();
                col[c] = 1.0;
                let mut col_r = col.rows_mut(0, R);
                if strata_linalg::cholesky_solve_in_place(&scratch.view((0, 0), (R, R)), &mut col_r)
                    .is_err()
                {
                    return (0.0, p, pd);
                }
                for i in 0..R {
                    inv[i][c] = col[i];
                }
            }
            if !RATES {
                for i in 0..R {
                    for j in 0..R {
                        p[i][j] = det * inv[i][j];
                    }
                }
                return (det, p, pd);
            }
            let tr: f64 = (0..R)
                .map(|i| (0..R).map(|l| inv[i][l] * adot[l][i]).sum::<f64>())
                .sum();
            for i in 0..R {
                for j in 0..R {
                    // (A⁻¹ Ȧ A⁻¹)_ij
                    let mut aia = 0.0;
                    for l in 0..R {
                        for t in 0..R {
                            aia += inv[i][l] * adot[l][t] * inv[t][j];
                        }
                    }
                    p[i][j] = det * inv[i][j];
                    pd[i][j] = det * tr * inv[i][j] - det * aia;
                }
            }
            (det, p, pd)
        }
    }
}

/// Kinematic manipulability `m_kin(q) = sqrt(det(J_s J_sᵀ))` of a frame, with `J_s` the
/// chosen rows of its local-world-aligned Jacobian (rows 0–2 linear, 3–5 angular; the
/// paper's planar robot uses x, y and the rotation about z). Gradient and its time
/// derivative are analytic: `∂J/∂q_k` follows from the joint twists
/// (`∂S_j/∂q_k = S_k × S_j` for `k` an ancestor of `j`) and `d/dt ∂J/∂q_k` from
/// `Ṡ = v × S` — no finite differences — in `O(r² d)` for a frame `d` joints deep.
#[derive(Debug)]
pub struct Manipulability {
    name: String,
    frame: usize,
    rows: Vec<usize>,
    /// Per supporting joint of the frame (in [`Model::support`] order): the Jacobian
    /// column at the frame origin, its derivative, and the weights `w = P J_s` column
    /// and `ẇ` scattered onto the six rows (`P = adj(J_s J_sᵀ)`).
    col: Vec<Vector6<f64>>,
    col_dot: Vec<Vector6<f64>>,
    weight: Vec<Vector6<f64>>,
    weight_dot: Vec<Vector6<f64>>,
    a: DMatrix<f64>,
    regularization: f64,
}

impl Manipulability {
    /// Default `δ` of the regularised measure `sqrt(det(J Jᵀ) + δ²)`.
    pub const DEFAULT_REGULARIZATION: f64 = 1e-3;

    /// Sets `δ ≥ 0` of `m = sqrt(det(J Jᵀ) + δ²)`. The exact measure (`δ = 0`) has an
    /// unbounded Hessian where `m → 0`, which would make `J̇` and the decoupling
    /// feedback `τ_μ` grow like `1/m` near singularities; `δ = 1e-3` changes `m` by less
    /// than `δ²/(2m)` (2.5e-6 at the paper's threshold 0.2) and bounds them.
    pub fn with_regularization(mut self, delta: f64) -> Result<Self> {
        if !(delta >= 0.0 && delta.is_finite()) {
            return Err(invalid("manipulability regularisation", "must be ≥ 0"));
        }
        self.regularization = delta;
        Ok(self)
    }

    /// From the Jacobian columns `col`, `col_dot` of the `d` supporting joints (rows
    /// `R = rows.len()` selected): `A = J_s J_sᵀ`, `Ȧ`, the adjugate `P = adj(A) =
    /// det(A)·A⁻¹` and `Ṗ` (smooth through singularities, where `A⁻¹` is not), and the
    /// weights `w = P J_s`, `ẇ = Ṗ J_s + P J̇_s` of every column scattered onto the six
    /// rows. Returns `det A`.
    fn weights<const R: usize, const RATES: bool>(&mut self, d: usize) -> f64 {
        let rows: [usize; R] = std::array::from_fn(|i| self.rows[i]);
        let (col, col_dot) = (&self.col[..d], &self.col_dot[..d]);
        let selected = |c: &Vector6<f64>| -> [f64; R] { std::array::from_fn(|i| c[rows[i]]) };
        // A and Ȧ in full: the sums for (i, l) and (l, i) are the same products in the
        // same order, so both come out exactly symmetric.
        let mut a = [[0.0; R]; R];
        let mut adot = [[0.0; R]; R];
        for (cj, cdj) in col.iter().zip(col_dot) {
            let s = selected(cj);
            for i in 0..R {
                for l in 0..R {
                    a[i][l] += s[i] * s[l];
                }
            }
            if RATES {
                let sd = selected(cdj);
                for i in 0..R {
                    for l in 0..R {
                        adot[i][l] += sd[i] * s[l] + s[i] * sd[l];
                    }
                }
            }
        }
        let (det, p_adj, p_adj_dot) = adjugate_and_derivative::<R, RATES>(&a, &adot, &mut self.a);
        for c in 0..d {
            let s = selected(&self.col[c]);
            let mut w = Vector6::zeros();
            for i in 0..R {
                w[rows[i]] = (0..R).fold(0.0, |acc, l| acc + p_adj[i][l] * s[l]);
            }
            self.weight[c] = w;
            if RATES {
                let sd = selected(&self.col_dot[c]);
                let mut wd = Vector6::zeros();
                for i in 0..R {
                    let mut s2 = 0.0;
                    for l in 0..R {
                        s2 += p_adj_dot[i][l] * s[l] + p_adj[i][l] * sd[l];
                    }
                    wd[rows[i]] = s2;
                }
                self.weight_dot[c] = wd;
            }
        }
        det
    }

    /// Manipulability of `frame` with the Jacobian rows `rows` (each 0..6, distinct).
    pub fn new(model: &Model, frame_name: &str, rows: &[usize]) -> Result<Self> {
        let mut sorted = rows.to_vec();
        sorted.sort_unstable();
        sorted.dedup();
        if rows.is_empty() || sorted.len() != rows.len() || rows.iter().any(|&r| r > 5) {
            return Err(invalid(
                format!("manipulability task of '{frame_name}'"),
                "rows must be distinct indices 0..=5",
            ));
        }
        let n = model.nv();
        let r = rows.len();
        Ok(Self {
            name: format!("{frame_name}.manipulability"),
            frame: frame(model, frame_name)?,
            rows: rows.to_vec(),
            col: vec![Vector6::zeros(); n],
            col_dot: vec![Vector6::zeros(); n],
            weight: vec![Vector6::zeros(); n],
            weight_dot: vec![Vector6::zeros(); n],
            a: DMatrix::zeros(r, r),
            regularization: Self::DEFAULT_REGULARIZATION,
        })
    }
}

impl Task for Manipulability {
    fn name(&self) -> &str {
        &self.name
    }
    fn dim(&self) -> usize {
        1
    }
    fn evaluate(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        j_out: DMatrixViewMut<'_, f64>,
        jd_out: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.evaluate_rows::<true>(model, data, x, j_out, jd_out)
    }
    fn evaluate_jacobian(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        j_out: DMatrixViewMut<'_, f64>,
        jd_out: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.evaluate_rows::<false>(model, data, x, j_out, jd_out)
    }
}

impl Manipulability {
    /// `x`, `J` and (with `RATES`) `J̇`; without, `jd_out` is left as it is.
    fn evaluate_rows<const RATES: bool>(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        mut j_out: DMatrixViewMut<'_, f64>,
        mut jd_out: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        let f = self.frame;
        let r = self.rows.len();
        j_out.fill(0.0);
        if RATES {
            jd_out.fill(0.0);
        }
        let support = match model.frames()[f].body {
            Some(body) => model.support(body),
            None => &[],
        };
        let p = frame_placement(model, data, f).translation;
        // Only the supporting joints have non-zero Jacobian columns.
        for (c, &j) in support.iter().enumerate() {
            self.col[c] = point_jacobian_column(data, j, &p);
        }
        if RATES {
            let p_dot = lin(&frame_velocity(model, data, f));
            for (c, &j) in support.iter().enumerate() {
                self.col_dot[c] = point_jacobian_column_dot(data, j, &p, &p_dot);
            }
        }
        // The rows' count as a compile-time size: the r × r algebra below is then
        // unrolled (a runtime r costs several times its arithmetic here).
        let det = match r {
            1 => self.weights::<1, RATES>(support.len()),
            2 => self.weights::<2, RATES>(support.len()),
            3 => self.weights::<3, RATES>(support.len()),
            4 => self.weights::<4, RATES>(support.len()),
            5 => self.weights::<5, RATES>(support.len()),
            _ => self.weights::<6, RATES>(support.len()),
        };
        let m = (det.max(0.0) + self.regularization * self.regularization).sqrt();
        x[0] = m;
        // s_k = ½ ∂det/∂q_k = Σ_j w_j · ∂_k J_j over the supporting joints j, where
        // ∂_k J_j = X(p) (S_k × S_j) [k strict ancestor of j] + (ω_j × Jp_k; 0), with X(p)
        // the shift of a world-origin twist to the point p and Jp_k the linear part of
        // column k. The pairing m₁ · (m₂ ×* f) is invariant under a change of reference
        // point, so with the shifted twists S'_j = X(p) S_j (the Jacobian columns `col`)
        // and the weights w_j themselves as wrenches at p, and f · (a × b) = a · (b ×* f),
        // both sums collapse to
        //   s_k = S'_k · Σ_{j below k} S'_j ×* w_j + Jp_k · Σ_j w_lin,j × ω_j,
        // one pass for the lever sum and one up the support; ṡ_k is the time derivative
        // of the same expression (Ṡ'_j = `col_dot`, which includes the motion of p).
        //
        // v ×* f for a twist v = (v, ω) and a wrench f = (f, n): (ω × f, ω × n + v × f).
        let cross_force = |v: &Vector6<f64>, f: &Vector6<f64>| -> Vector6<f64> {
            let (vl, va, fl, fa) = (lin(v), ang(v), lin(f), ang(f));
            let l = va.cross(&fl);
            let a = va.cross(&fa) + vl.cross(&fl);
            Vector6::new(l[0], l[1], l[2], a[0], a[1], a[2])
        };
        let (mut lever, mut lever_dot) = (Vector3::zeros(), Vector3::zeros());
        for c in 0..support.len() {
            let (w_lin, om) = (lin(&self.weight[c]), ang(&self.col[c]));
            lever += w_lin.cross(&om);
            if RATES {
                let (wd_lin, om_d) = (lin(&self.weight_dot[c]), ang(&self.col_dot[c]));
                lever_dot += wd_lin.cross(&om) + w_lin.cross(&om_d);
            }
        }
        // `support` runs from the frame's body up to the root: `below` collects
        // Σ_{j below k} S'_j ×* w_j on the way.
        let (mut below, mut below_dot) = (Vector6::zeros(), Vector6::zeros());
        let mut m_dot = 0.0;
        for (c, &k) in support.iter().enumerate() {
            let s_k = &self.col[c];
            let jp_k = lin(s_k);
            let s = s_k.dot(&below) + jp_k.dot(&lever);
            j_out[(0, k)] = s / m;
            let w = &self.weight[c];
            if RATES {
                let sd_k = &self.col_dot[c];
                let jpd_k = lin(sd_k);
                let sd = sd_k.dot(&below)
                    + s_k.dot(&below_dot)
                    + jpd_k.dot(&lever)
                    + jp_k.dot(&lever_dot);
                jd_out[(0, k)] = sd;
                m_dot += s * data.qd()[k];
                let wd = &self.weight_dot[c];
                below_dot += cross_force(sd_k, w) + cross_force(s_k, wd);
            }
            below += cross_force(s_k, w);
        }
        if !RATES {
            return Ok(());
        }
        // m = sqrt(det + δ²): ∂m = s/m, ṁ = Σ s_l q̇_l / m, d/dt (s_k/m) = ṡ_k/m − s_k ṁ/m².
        m_dot /= m;
        for &k in support {
            jd_out[(0, k)] = jd_out[(0, k)] / m - j_out[(0, k)] * m_dot / m;
        }
        Ok(())
    }
}
