//! Rank-revealing bases: a level's kept rows by diagonally pivoted Cholesky of its Gram
//! matrix, and the basis of the remaining space (module doc of [`super`]).

use super::batched::Stack;
use super::projector::Projector;
use super::{BasisKind, Context, LevelDecoupling};

use crate::error::Result;
use nalgebra::DMatrix;
use strata_linalg::strided::{self, gemm, MatMut, MatRef};
use strata_linalg::Op;

/// Default relative pivot threshold of the rank decision (see [`Hierarchy`]).
pub const DEFAULT_RANK_TOL: f64 = 1e-8;

/// Diagonally pivoted Cholesky of the leading `d × d` block of `g` (PSD), in place in
/// `l` (lower, in pivoted order). Stops after `max_rank` pivots or when the largest
/// remaining pivot is `≤ tol`. Returns the rank; `perm[..rank]` are the chosen indices.
pub(crate) fn pivoted_cholesky(
    g: &DMatrix<f64>,
    d: usize,
    tol: f64,
    max_rank: usize,
    l: &mut DMatrix<f64>,
    perm: &mut [usize],
) -> usize {
    let (ldg, ldl) = (g.nrows(), l.nrows());
    let (gs, ls) = (g.as_slice(), l.as_mut_slice());
    if d.min(max_rank) == 1 {
        // One pivot (a one-dimensional task, or one direction left): the largest
        // diagonal entry, without copying the block.
        let mut best = 0;
        for i in 1..d {
            if gs[i + i * ldg] > gs[best + best * ldg] {
                best = i;
            }
        }
        let piv = gs[best + best * ldg];
        if piv.is_nan() || piv <= tol {
            return 0;
        }
        perm[0] = best;
        ls[0] = piv.sqrt();
        return 1;
    }
    if d == 2 {
        // Two-dimensional tasks (a planar position) written out, with the general
        // path's operations in its order.
        let (g00, g10, g11) = (gs[0], gs[1], gs[1 + ldg]);
        let (best, other, piv, rest) = if g11 > g00 {
            (1, 0, g11, g00)
        } else {
            (0, 1, g00, g11)
        };
        if piv.is_nan() || piv <= tol {
            return 0;
        }
        let s = piv.sqrt();
        let l10 = g10 * (1.0 / s);
        (perm[0], perm[1]) = (best, other);
        ls[0] = s;
        ls[ldl] = 0.0;
        let piv2 = rest - l10 * l10;
        if piv2.is_nan() || piv2 <= tol {
            return 1;
        }
        ls[1] = l10;
        ls[1 + ldl] = piv2.sqrt();
        return 2;
    }
    // Work on a copy of the block in `l` (lower triangle only), permuting as we go.
    for c in 0..d {
        perm[c] = c;
        ls[c * ldl + c..c * ldl + d].copy_from_slice(&gs[c * ldg + c..c * ldg + d]);
    }
    // Symmetric access to the lower triangle.
    let idx = |i: usize, k: usize| if i >= k { i + k * ldl } else { k + i * ldl };
    let mut rank = 0;
    for p in 0..d.min(max_rank) {
        let mut best = p;
        for i in p + 1..d {
            if ls[i + i * ldl] > ls[best + best * ldl] {
                best = i;
            }
        }
        let piv = ls[best + best * ldl];
        // NaN pivots also stop the factorisation.
        if piv.is_nan() || piv <= tol {
            break;
        }
        if best != p {
            perm.swap(p, best);
            // Symmetric swap of rows/columns p and best in the lower triangle.
            for k in 0..d {
                if k != p && k != best {
                    let (a, b) = (idx(p, k), idx(best, k));
                    ls.swap(a, b);
                }
            }
            ls.swap(p + p * ldl, best + best * ldl);
        }
        let s = piv.sqrt();
        ls[p + p * ldl] = s;
        let inv = 1.0 / s;
        for x in &mut ls[p * ldl + p + 1..p * ldl + d] {
            *x *= inv;
        }
        rank += 1;
        if rank == d.min(max_rank) {
            // No further pivot: the trailing block is never read.
            break;
        }
        // Trailing update of the lower triangle, column by column.
        for c in p + 1..d {
            let lc = ls[c + p * ldl];
            let (head, tail) = ls.split_at_mut(c * ldl);
            strided::axpy(-lc, &head[p * ldl + c..p * ldl + d], &mut tail[c..d]);
        }
    }
    // Leading rank × rank block as a proper lower factor.
    for c in 0..rank {
        for i in 0..c {
            ls[i + c * ldl] = 0.0;
        }
    }
    rank
}

/// Whether every column of `Jᵀ` (every row of `J`) is a unit vector; their positions go
/// to `sel`.
pub(crate) fn find_selection(jt: &DMatrix<f64>, sel: &mut [usize]) -> bool {
    let n = jt.nrows();
    for (a, col) in jt.as_slice().chunks(n.max(1)).enumerate() {
        let mut hit = None;
        for (i, &x) in col.iter().enumerate() {
            if x == 1.0 && hit.is_none() {
                hit = Some(i);
            } else if x != 0.0 {
                return false;
            }
        }
        match hit {
            Some(i) => sel[a] = i,
            None => return false,
        }
    }
    true
}

/// `dst[r, c] = src[cols[c], r]`, i.e. `srcᵀ J_pᵀ` for unit rows `J_p = [e_cols[c]]ᵀ`: the
/// product as an exact gather.
pub(crate) fn gather_unit(src: MatRef<'_>, cols: &[usize], mut dst: MatMut<'_>) {
    for (c, &col) in cols.iter().enumerate() {
        for r in 0..dst.nrows() {
            *dst.at_mut(r, c) = src.at(col, r);
        }
    }
}

/// `dst (n × m) = srcᵀ` for an `m × n` source.
pub(crate) fn transpose_into(src: &DMatrix<f64>, dst: &mut DMatrix<f64>) {
    let (m, n) = src.shape();
    let (s, d) = (src.as_slice(), dst.as_mut_slice());
    if m == 1 {
        // A single row is laid out as its own transpose.
        d[..n].copy_from_slice(s);
        return;
    }
    if m == 2 {
        // (A planar position: the two rows out of the interleaved columns.)
        let (d0, d1) = d[..2 * n].split_at_mut(n);
        for ((c, a), b) in s.chunks_exact(2).zip(d0).zip(d1) {
            *a = c[0];
            *b = c[1];
        }
        return;
    }
    for c in 0..n {
        for r in 0..m {
            d[c + r * n] = s[r + c * m];
        }
    }
}

/// Basis, `Λ`, `X` of one level given the stacked levels above it, and `Ż` (with `Λ̇`
/// and the update of the explicit projector if lower levels need it) when `proj` is
/// given. In per-level mode (`!ctx.batched`) the level's `Wᵀ` and remaining-space basis
/// come from the explicit `N_i` of `proj`; otherwise from the stacked form.
///
/// The phases, in order: the transposes of `J` and `J̇` ([`refresh_transposes`]), the
/// task metric `M⁻¹ Jᵀ` and `Φ` ([`task_metric`]), the rank decision on the projected
/// Gram matrix ([`rank_decision`]), the kept rows ([`keep_rows`]), the level's blocks of
/// the stacked form ([`stacked_blocks`]) and the rates `Ż`, `Λ̇` ([`basis_rates`]).
pub(crate) fn level_basis(
    lvl: &mut LevelDecoupling,
    prev: &Stack,
    kind: BasisKind,
    ctx: &Context<'_>,
    remaining: usize,
    s1: &mut DMatrix<f64>,
    proj: Option<&mut Projector>,
) -> Result<()> {
    lvl.basis = kind;
    refresh_transposes(lvl);
    // The explicit projector serves the level's own basis in per-level mode.
    let explicit = if ctx.batched { None } else { proj.as_deref() };
    task_metric(lvl, kind, ctx, explicit.is_some())?;
    if remaining == 0 {
        lvl.rank = 0;
        return Ok(());
    }
    let k = rank_decision(lvl, prev, kind, ctx, remaining, s1, explicit)?;
    lvl.rank = k;
    if k == 0 {
        return Ok(());
    }
    keep_rows(lvl, kind, k);
    stacked_blocks(lvl, prev, ctx, k)?;
    match proj {
        Some(pj) => basis_rates(lvl, pj, k, remaining),
        None => Ok(()),
    }
}

/// `Jᵀ`, whether `J` selects joints, and `J̇ᵀ` — recomputed only when `J` or `J̇`
/// changed since the last evaluation (or the level holds its Jacobian).
fn refresh_transposes(lvl: &mut LevelDecoupling) {
    let m = lvl.m;
    let unchanged = lvl.derived_valid
        && lvl.rate_valid
        && (lvl.jacobian_held
            || (lvl.j.as_slice() == lvl.j_prev.as_slice()
                && lvl.jdot.as_slice() == lvl.jdot_prev.as_slice()));
    if m > 0 && !unchanged {
        transpose_into(&lvl.j, &mut lvl.jt);
        lvl.is_selection = find_selection(&lvl.jt, &mut lvl.selection);
        if lvl.rate_valid {
            lvl.jdot_zero = lvl.jdot.as_slice().iter().all(|&x| x == 0.0);
            // With J̇ = 0 every use of J̇ᵀ is skipped, so it need not be transposed.
            if !lvl.jdot_zero {
                transpose_into(&lvl.jdot, &mut lvl.jdt);
            }
            lvl.j_prev.as_mut_slice().copy_from_slice(lvl.j.as_slice());
            lvl.jdot_prev
                .as_mut_slice()
                .copy_from_slice(lvl.jdot.as_slice());
            lvl.derived_valid = true;
        } else {
            // (Only a remaining-space basis gets here, which reads no J̇.)
            lvl.jdot_zero = true;
            lvl.derived_valid = false;
        }
    } else if m == 0 {
        lvl.is_selection = false;
        lvl.jdot_zero = true;
    }
}

/// `Aᵀ = M⁻¹ Jᵀ` when the stacked projection or `Φ` needs it, and the task's inverse
/// inertia `Φ = J M⁻¹ Jᵀ` when the level wants it (gathers for a joint selection).
fn task_metric(
    lvl: &mut LevelDecoupling,
    kind: BasisKind,
    ctx: &Context<'_>,
    explicit: bool,
) -> Result<()> {
    if lvl.want_phi || (kind == BasisKind::Projected && !explicit) {
        if lvl.is_selection {
            let n = ctx.minv.nrows();
            for (a, &col) in lvl.selection.iter().enumerate() {
                lvl.at.as_mut_slice()[a * n..a * n + n].copy_from_slice(ctx.minv.col(col));
            }
        } else {
            gemm(
                1.0,
                ctx.minv,
                Op::N,
                MatRef::from(&lvl.jt),
                Op::N,
                0.0,
                MatMut::from(&mut lvl.at),
            )?;
        }
    }
    if lvl.want_phi {
        if lvl.is_selection {
            for (b, &cb) in lvl.selection.iter().enumerate() {
                for (a, &ca) in lvl.selection.iter().enumerate() {
                    lvl.phi[(a, b)] = ctx.minv.at(ca, cb);
                }
            }
        } else {
            strided::gemm_tn_symmetric(
                1.0,
                MatRef::from(&lvl.jt),
                MatRef::from(&lvl.at),
                MatMut::from(&mut lvl.phi),
            )?;
        }
    }
    Ok(())
}

/// The level's rank: a pivoted Cholesky of the Gram matrix of its candidate rows in the
/// space the levels above leave (`G = J N Jᵀ` for a task, `N` itself for the remaining
/// space), at most `remaining` pivots. Leaves the candidate rows in `wt`, the factor of
/// `Λ` in `lam_chol` and the pivots in `perm`.
fn rank_decision(
    lvl: &mut LevelDecoupling,
    prev: &Stack,
    kind: BasisKind,
    ctx: &Context<'_>,
    remaining: usize,
    s1: &mut DMatrix<f64>,
    explicit: Option<&Projector>,
) -> Result<usize> {
    let n = ctx.minv.nrows();
    match (kind, explicit) {
        (BasisKind::Projected, _) => {
            projected_gram(lvl, prev, ctx, s1, explicit)?;
            // Scale of the unprojected task, max_a ‖J_a‖² · max diag(M⁻¹): within a
            // factor n of max diag(J M⁻¹ Jᵀ), and enough for a relative threshold.
            let jmax = (0..lvl.m)
                .map(|a| {
                    let c = &lvl.jt.as_slice()[a * n..a * n + n];
                    strided::dot(c, c)
                })
                .fold(0.0, f64::max);
            let tol = ctx.rank_tol * jmax * ctx.minv_scale;
            Ok(pivoted_cholesky(
                &lvl.g,
                lvl.m,
                tol,
                remaining,
                &mut lvl.lam_chol,
                &mut lvl.perm,
            ))
        }
        // Exactly `remaining` directions are left; the tolerance only guards against
        // round-off. The explicit N is its own Gram matrix (N M N = N), its columns the
        // candidate rows.
        (BasisKind::Remaining, Some(pj)) => {
            let tol = 1e-14 * ctx.minv_scale;
            lvl.wt.as_mut_slice()[..n * n].copy_from_slice(pj.n.as_slice());
            Ok(pivoted_cholesky(
                &pj.n,
                n,
                tol,
                remaining,
                &mut lvl.lam_chol,
                &mut lvl.perm,
            ))
        }
        (BasisKind::Remaining, None) => {
            let tol = 1e-14 * ctx.minv_scale;
            Ok(remaining_basis(lvl, prev, ctx, tol, remaining))
        }
    }
}

/// A task's candidate rows `Wᵀ = N Jᵀ` and their Gram matrix `G = W Jᵀ = J N Jᵀ`, from
/// the explicit `N` or from the stacked form `N = M⁻¹ − Σ_j X_jᵀ Z_j`.
fn projected_gram(
    lvl: &mut LevelDecoupling,
    prev: &Stack,
    ctx: &Context<'_>,
    s1: &mut DMatrix<f64>,
    explicit: Option<&Projector>,
) -> Result<()> {
    let (n, m, kp) = (ctx.minv.nrows(), lvl.m, prev.k);
    match explicit {
        // Wᵀ = N Jᵀ, G = J N Jᵀ (gathers from N for a joint selection).
        Some(pj) if lvl.is_selection => {
            for (a, &ca) in lvl.selection.iter().enumerate() {
                lvl.wt.as_mut_slice()[a * n..a * n + n].copy_from_slice(pj.n.column(ca).as_slice());
                for (b, &cb) in lvl.selection.iter().enumerate() {
                    lvl.g[(b, a)] = pj.n[(cb, ca)];
                }
            }
        }
        Some(pj) => gemm(
            1.0,
            MatRef::from(&pj.n),
            Op::N,
            MatRef::from(&lvl.jt),
            Op::N,
            0.0,
            MatMut::from(&mut lvl.wt).left(m),
        )?,
        None => {
            // Wᵀ = N Jᵀ = M⁻¹ Jᵀ − Σ_j X_jᵀ (Z_j Jᵀ)
            MatMut::from(&mut lvl.wt)
                .left(m)
                .copy_from(MatRef::from(&lvl.at))?;
            if kp > 0 {
                let p = MatMut::from(&mut *s1).block(0, 0, kp, m);
                if lvl.is_selection {
                    gather_unit(prev.zt_ref(), &lvl.selection[..m], p);
                } else {
                    gemm(
                        1.0,
                        prev.zt_ref(),
                        Op::T,
                        MatRef::from(&lvl.jt),
                        Op::N,
                        0.0,
                        p,
                    )?;
                }
                gemm(
                    -1.0,
                    prev.xt_ref(),
                    Op::N,
                    MatRef::from(&*s1).block(0, 0, kp, m),
                    Op::N,
                    1.0,
                    MatMut::from(&mut lvl.wt).left(m),
                )?;
            }
        }
    }
    // G = W Jᵀ (= J N Jᵀ), exactly symmetric so round-off cannot make the pivoting
    // asymmetric. On the first level N = M⁻¹, so G is Φ if computed.
    if kp == 0 && lvl.want_phi {
        MatMut::from(&mut lvl.g)
            .block(0, 0, m, m)
            .copy_from(MatRef::from(&lvl.phi))?;
    } else if !(explicit.is_some() && lvl.is_selection) {
        strided::gemm_tn_symmetric(
            1.0,
            MatRef::from(&lvl.wt).left(m),
            MatRef::from(&lvl.jt),
            MatMut::from(&mut lvl.g).block(0, 0, m, m),
        )?;
    }
    Ok(())
}

/// The `k` kept rows, in pivot order: `Zᵀ` from the candidate rows `Wᵀ`, the projected
/// task rows `J_pᵀ` and `J̇_pᵀ` (unit rows for the remaining space).
fn keep_rows(lvl: &mut LevelDecoupling, kind: BasisKind, k: usize) {
    let n = lvl.jt.nrows();
    let jpdot_zero = kind == BasisKind::Remaining || lvl.jdot_zero;
    for row in 0..k {
        let p = lvl.perm[row];
        lvl.unit_cols[row] = match kind {
            BasisKind::Remaining => p,
            BasisKind::Projected => lvl.selection.get(p).copied().unwrap_or(0),
        };
        let (zt, wt) = (lvl.zt.as_mut_slice(), lvl.wt.as_slice());
        zt[row * n..row * n + n].copy_from_slice(&wt[p * n..p * n + n]);
        let (jpt, jpdt) = (
            &mut lvl.jpt.as_mut_slice()[row * n..row * n + n],
            &mut lvl.jpdt.as_mut_slice()[row * n..row * n + n],
        );
        match kind {
            BasisKind::Projected => {
                jpt.copy_from_slice(&lvl.jt.as_slice()[p * n..p * n + n]);
                if !jpdot_zero {
                    jpdt.copy_from_slice(&lvl.jdt.as_slice()[p * n..p * n + n]);
                }
            }
            BasisKind::Remaining => {
                jpt.fill(0.0);
                jpt[p] = 1.0;
            }
        }
    }
    lvl.jpd_zero = jpdot_zero;
}

/// Whether the kept rows are unit vectors (joint selection or remaining space), so
/// products with them are gathers.
fn unit_rows(lvl: &LevelDecoupling) -> bool {
    lvl.basis == BasisKind::Remaining || lvl.is_selection
}

/// The level's blocks of the stacked form: `Q = X_{<i} J_pᵀ` (its column block of `Uᵀ`)
/// and `Ĵ_dᵀ = J̇_pᵀ − Ĵ_d,<iᵀ Q` in batched mode, and `Xᵀ = Zᵀ Λ⁻¹` always.
fn stacked_blocks(
    lvl: &mut LevelDecoupling,
    prev: &Stack,
    ctx: &Context<'_>,
    k: usize,
) -> Result<()> {
    let kp = prev.k;
    let unit = unit_rows(lvl);
    let (jpt, jpdt) = (
        MatRef::from(&lvl.jpt).left(k),
        MatRef::from(&lvl.jpdt).left(k),
    );
    if kp > 0 && ctx.batched {
        let q = MatMut::from(&mut lvl.uq).block(0, 0, kp, k);
        if unit {
            gather_unit(prev.xt_ref(), &lvl.unit_cols[..k], q);
        } else {
            gemm(1.0, prev.xt_ref(), Op::T, jpt, Op::N, 0.0, q)?;
        }
    }
    // Ĵ_dᵀ = J̇_pᵀ − Ĵ_d,<iᵀ Q (the level's rows of U⁻¹ J̇_p).
    let from_above = kp > 0 && prev.jd_any;
    lvl.jd_nonzero = ctx.batched && (!lvl.jpd_zero || from_above);
    if lvl.jd_nonzero {
        let mut jd = MatMut::from(&mut lvl.jdhat).left(k);
        if lvl.jpd_zero {
            jd.fill(0.0);
        } else {
            jd.copy_from(jpdt)?;
        }
        if from_above {
            let q = MatRef::from(&lvl.uq).block(0, 0, kp, k);
            gemm(-1.0, prev.jdhat_ref(), Op::N, q, Op::N, 1.0, jd)?;
        }
    }
    // Xᵀ = Zᵀ Λ⁻¹ = Zᵀ L⁻ᵀ L⁻¹ (triangular solves, no inverse).
    MatMut::from(&mut lvl.xt)
        .left(k)
        .copy_from(MatRef::from(&lvl.zt).left(k))?;
    strided::cholesky_solve_right_in_place(
        MatRef::from(&lvl.lam_chol).block(0, 0, k, k),
        MatMut::from(&mut lvl.xt).left(k),
    )?;
    Ok(())
}

/// `Żᵀ = Ṅ J_pᵀ + N J̇_pᵀ` from the explicit projector, and — when lower levels remain —
/// `Λ̇ = Ż J_pᵀ + Z J̇_pᵀ` and the projector's update past this level.
fn basis_rates(
    lvl: &mut LevelDecoupling,
    pj: &mut Projector,
    k: usize,
    remaining: usize,
) -> Result<()> {
    let n = lvl.jt.nrows();
    let unit = unit_rows(lvl);
    let (jpt, jpdt) = (
        MatRef::from(&lvl.jpt).left(k),
        MatRef::from(&lvl.jpdt).left(k),
    );
    // Gathers of Ṅ for unit rows.
    if unit {
        for (row, &c) in lvl.unit_cols[..k].iter().enumerate() {
            lvl.zdt.as_mut_slice()[row * n..row * n + n]
                .copy_from_slice(pj.ndot.column(c).as_slice());
        }
    } else {
        let mut zdt = MatMut::from(&mut lvl.zdt).left(k);
        gemm(
            1.0,
            MatRef::from(&pj.ndot),
            Op::N,
            jpt,
            Op::N,
            0.0,
            zdt.reborrow(),
        )?;
        if !lvl.jpd_zero {
            gemm(1.0, MatRef::from(&pj.n), Op::N, jpdt, Op::N, 1.0, zdt)?;
        }
    }
    if k < remaining {
        let mut ld = MatMut::from(&mut lvl.lamdot).block(0, 0, k, k);
        let (zt, zdt) = (
            MatRef::from(&lvl.zt).left(k),
            MatRef::from(&lvl.zdt).left(k),
        );
        if unit {
            gather_unit(zdt, &lvl.unit_cols[..k], ld.reborrow());
        } else {
            gemm(1.0, zdt, Op::T, jpt, Op::N, 0.0, ld.reborrow())?;
        }
        if !lvl.jpd_zero {
            gemm(1.0, zt, Op::T, jpdt, Op::N, 1.0, ld.reborrow())?;
        }
        symmetrize(ld);
        pj.remove(lvl, k)?;
    }
    Ok(())
}

/// Rank-revealing pivoted Cholesky of the remaining-space projector
/// `N = M⁻¹ − Σ_j Z_jᵀ X_j` (the Gram matrix of its own rows, `N M N = N`), computing only
/// the diagonal and the pivot columns of `N` (`O(n K k)` instead of forming `N`, `O(n² K)`).
/// The pivot columns go to `wt` at their own index (they are the kept rows of `N`), the
/// factor of `Λ = N[p, p]` to `lam_chol`, the pivots to `perm`. Returns the rank.
pub(crate) fn remaining_basis(
    lvl: &mut LevelDecoupling,
    prev: &Stack,
    ctx: &Context<'_>,
    tol: f64,
    max_rank: usize,
) -> usize {
    let n = ctx.minv.nrows();
    let kp = prev.k;
    let (zt, xt) = (prev.zt.as_slice(), prev.xt.as_slice());
    // Diagonal of N, in `v` (free until the velocities are computed; cap ≥ n entries).
    let diag = &mut lvl.v.as_mut_slice()[..n];
    for (i, di) in diag.iter_mut().enumerate() {
        let mut v = ctx.minv.at(i, i);
        for l in 0..kp {
            v -= zt[i + l * n] * xt[i + l * n];
        }
        *di = v;
    }
    let lcols = lvl.tmp.as_mut_slice();
    let mut rank = 0;
    while rank < max_rank {
        let mut best = usize::MAX;
        let mut dmax = f64::NEG_INFINITY;
        for (i, &di) in diag.iter().enumerate() {
            if di > dmax {
                dmax = di;
                best = i;
            }
        }
        // A NaN diagonal also stops here.
        if best == usize::MAX || dmax.is_nan() || dmax <= tol {
            break;
        }
        // Column `best` of N.
        let col = &mut lvl.wt.as_mut_slice()[best * n..best * n + n];
        col.copy_from_slice(ctx.minv.col(best));
        for l in 0..kp {
            let x = xt[best + l * n];
            strided::axpy(-x, &zt[l * n..l * n + n], col);
        }
        // Its Cholesky column: (N[:, best] − Σ_s L[:, s] L[best, s]) / sqrt(d_best).
        let (done, cur) = lcols.split_at_mut(rank * n);
        let lc = &mut cur[..n];
        lc.copy_from_slice(col);
        for s in 0..rank {
            let ls = &done[s * n..s * n + n];
            strided::axpy(-ls[best], ls, lc);
        }
        let inv = 1.0 / dmax.sqrt();
        for x in lc.iter_mut() {
            *x *= inv;
        }
        for s in 0..rank {
            lc[lvl.perm[s]] = 0.0;
        }
        for (di, li) in diag.iter_mut().zip(lc.iter()) {
            *di -= li * li;
        }
        diag[best] = f64::NEG_INFINITY;
        lvl.perm[rank] = best;
        rank += 1;
    }
    // Λ = N[p, p] = L_p L_pᵀ with L_p = rows p of L (lower triangular by construction).
    let ld = lvl.lam_chol.nrows();
    let lam = lvl.lam_chol.as_mut_slice();
    for b in 0..rank {
        for a in 0..rank {
            lam[a + b * ld] = if a >= b {
                lcols[lvl.perm[a] + b * n]
            } else {
                0.0
            };
        }
    }
    rank
}

/// `A ← (A + Aᵀ)/2` for a square block.
#[inline]
pub(crate) fn symmetrize(mut a: MatMut<'_>) {
    let d = a.nrows();
    for c in 0..d {
        for r in c + 1..d {
            let v = 0.5 * (a.at(r, c) + a.at(c, r));
            *a.at_mut(r, c) = v;
            *a.at_mut(c, r) = v;
        }
    }
}
