//! Thin layer over the two QP solvers shared by the two MPC layers: fixed-pattern CSC builders,
//! the solver settings, and a solve that reports status, iterations and wall time.
//!
//! Each solve first tries the fast path (docs/design.md §12.1): the dense dual active-set solver of
//! the `dense-qp` crate on the same problem, hot-started from the previous step's active set
//! and accepted only with its KKT certificate; the torque layer's slack variables become exact
//! L1 soft rows there, so its Hessian stays positive definite. When the fast path cannot
//! certify an answer, Clarabel (the interior-point solver every QP is also built for) solves
//! the step: the fallback, and the reference the fast path is tested against.
//!
//! Every QP here is built once per controller with a sparsity pattern that never changes; each
//! step only overwrites values through `update_P` / `update_q` / `update_b` (docs/notes.md §2: presolve
//! off, structural zeros kept), so no symbolic factorisation happens after construction.

use crate::controller::{ControllerError, LayerStats, SolveStatus};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus as ClStatus,
};
use dense_qp::{DenseQp, RowState, Status as FastStatus};
use std::time::Instant;

/// Solver settings of both layers. Presolve and zero dropping off so the data can be updated in
/// place. Tolerances 1e-8 (Clarabel's defaults; 1e-7 saved under 5 % and moved the IAE in the
/// third digit): the applied inputs are clipped into their bounds afterwards anyway (docs/design.md §9b).
/// Iterative refinement off: it cost about 30 % of the solve time (measured on both layers) and
/// changed neither the iteration counts nor the closed-loop figures. Equilibration on: without it
/// the torque layer needs about 30 % more iterations.
pub(crate) fn settings(max_iter: u32) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        max_iter,
        iterative_refinement_enable: false,
        ..DefaultSettings::default()
    }
}

/// Clarabel to 1e-12, at least 400 iterations: the accurate reference solve (`Tuning::qp_solver
/// = Clarabel`, the replay's reference). At 1e-8 the solutions of these QPs still move in the 6th
/// digit, which at the scenario-1 IAE of 1.4e-5 is 3e-4 of it (`tests/fast_qp.rs`).
pub(crate) fn accurate_settings(max_iter: u32) -> DefaultSettings<f64> {
    DefaultSettings {
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        tol_ktratio: 1e-10,
        max_iter: max_iter.max(400),
        ..settings(max_iter)
    }
}

/// Dense upper triangle of an `n x n` matrix in CSC order (column by column, rows `0..=j`):
/// the pattern of a condensed Hessian, every entry of which can be nonzero.
pub(crate) fn dense_upper(n: usize, nzval: Vec<f64>) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::with_capacity(n * (n + 1) / 2);
    colptr.push(0);
    for j in 0..n {
        for i in 0..=j {
            rowval.push(i);
        }
        colptr.push(rowval.len());
    }
    assert_eq!(nzval.len(), rowval.len(), "dense_upper: value count");
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

/// Index of entry `(i, j)`, `i <= j`, in the `dense_upper` layout.
#[inline]
pub(crate) fn upper_index(i: usize, j: usize) -> usize {
    debug_assert!(i <= j);
    j * (j + 1) / 2 + i
}

/// Upper triangle of `n x n` that is dense on the leading `k x k` block and empty elsewhere
/// (slack variables enter the cost linearly only).
pub(crate) fn dense_upper_leading(n: usize, k: usize, nzval: Vec<f64>) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::with_capacity(k * (k + 1) / 2);
    colptr.push(0);
    for j in 0..n {
        if j < k {
            for i in 0..=j {
                rowval.push(i);
            }
        }
        colptr.push(rowval.len());
    }
    assert_eq!(
        nzval.len(),
        rowval.len(),
        "dense_upper_leading: value count"
    );
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

/// CSC of a constant constraint matrix given row-major dense (`m x n`); exact zeros are left out
/// because these matrices are never updated.
pub(crate) fn csc_from_dense(m: usize, n: usize, dense: &[f64]) -> CscMatrix<f64> {
    assert_eq!(dense.len(), m * n);
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..n {
        for i in 0..m {
            let v = dense[i * n + j];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// One row `l <= a'z <= u` of the fast path's problem, over the QP's leading `nf` variables,
/// made of rows of `A z <= b`: `a'z <= b[upper]`, and `-a'z <= b[lower]` when the row is
/// two-sided. A soft row's rows also carry `-s` for the slack column `slack` (and the QP has the
/// row `-s <= 0`): the fast path drops the slack and penalises the row's distance outside
/// `[l, u]` by the slack's cost `q[slack]`, the same exact L1 penalty without the variable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FastRow {
    pub upper: usize,
    pub lower: Option<usize>,
    pub slack: Option<usize>,
}

/// The fast path of one QP (`dense-qp`).
struct FastPath {
    qp: DenseQp,
    nf: usize,
    rows: Vec<FastRow>,
    /// The rows' coefficients (row-major, `rows x nf`).
    a: Vec<f64>,
    /// `(i, j)` of each value of `P`'s upper pattern, and the dense `nf x nf` Hessian.
    p_entries: Vec<(usize, usize)>,
    h: Vec<f64>,
    hessian_set: bool,
    /// The active set the next solve starts from (the last certified one), given to the solver
    /// as an explicit hint on every solve, so a step after `load` does exactly what the step
    /// of the uninterrupted run did (the hint is part of the saved state).
    states: Vec<RowState>,
    have_hint: bool,
}

impl FastPath {
    fn new(
        nf: usize,
        rows: &[FastRow],
        p: &CscMatrix<f64>,
        q: &[f64],
        a: &CscMatrix<f64>,
    ) -> Result<Self, String> {
        let n = q.len();
        if nf == 0 || nf > n {
            return Err(format!("fast path over {nf} of {n} variables"));
        }
        // A row-major, from CSC.
        let m = a.m;
        let mut dense = vec![0.0; m * n];
        for j in 0..n {
            for k in a.colptr[j]..a.colptr[j + 1] {
                dense[a.rowval[k] * n + j] = a.nzval[k];
            }
        }
        let mut ar = vec![0.0; rows.len() * nf];
        let mut weights = vec![f64::INFINITY; rows.len()];
        for (r, row) in rows.iter().enumerate() {
            let up = row.upper;
            if up >= m || row.lower.is_some_and(|l| l >= m) {
                return Err(format!("fast row {r}: a row index beyond {m}"));
            }
            ar[r * nf..(r + 1) * nf].copy_from_slice(&dense[up * n..up * n + nf]);
            if let Some(l) = row.lower
                && (0..nf).any(|j| dense[l * n + j] != -dense[up * n + j])
            {
                return Err(format!(
                    "fast row {r}: row {l} is not the negative of row {up}"
                ));
            }
            let slack_ok = |i: usize, c: Option<usize>| {
                // The slack column as a plain index (none: past the end) before the loop: a
                // comparison with `Some(j)` reads the payload of a `None`, which memcheck
                // reports as a jump on an uninitialised value.
                let c = c.map_or(n, |c| c);
                (nf..n).all(|j| dense[i * n + j] == if j == c { -1.0 } else { 0.0 })
            };
            if !slack_ok(up, row.slack) || row.lower.is_some_and(|l| !slack_ok(l, row.slack)) {
                return Err(format!("fast row {r}: slack columns do not match"));
            }
            if let Some(c) = row.slack {
                if !(c >= nf && c < n && q[c].is_finite() && q[c] > 0.0) {
                    return Err(format!(
                        "fast row {r}: slack column {c} has no positive cost"
                    ));
                }
                weights[r] = q[c];
            }
        }
        let mut p_entries = Vec::with_capacity(p.nzval.len());
        for j in 0..p.n {
            for k in p.colptr[j]..p.colptr[j + 1] {
                p_entries.push((p.rowval[k], j));
            }
        }
        if p_entries.iter().any(|&(i, j)| i >= nf || j >= nf) {
            return Err("the slack columns of P are not zero".into());
        }
        let mut qp = DenseQp::new(nf, rows.len());
        qp.set_constraints(&ar).map_err(|e| e.to_string())?;
        qp.set_soft_weights(&weights).map_err(|e| e.to_string())?;
        Ok(Self {
            qp,
            nf,
            rows: rows.to_vec(),
            a: ar,
            p_entries,
            h: vec![0.0; nf * nf],
            hessian_set: false,
            states: vec![RowState::Inactive; rows.len()],
            have_hint: false,
        })
    }

    /// Solves the current data; `Some(iterations)` if certified, with the solution in the
    /// solver's `x`.
    fn solve(&mut self, p: &[f64], q: &[f64], b: &[f64], update_p: bool) -> Option<u32> {
        let nf = self.nf;
        if update_p || !self.hessian_set {
            self.h.fill(0.0);
            for (&(i, j), &v) in self.p_entries.iter().zip(p) {
                if i < nf && j < nf {
                    self.h[i * nf + j] = v;
                    self.h[j * nf + i] = v;
                }
            }
            self.hessian_set = self.qp.set_hessian(&self.h).is_ok();
            if !self.hessian_set {
                return None;
            }
        }
        self.qp.set_linear(&q[..nf]).ok()?;
        let (lo, up) = self.qp.bounds_mut();
        for ((l, u), row) in lo.iter_mut().zip(up.iter_mut()).zip(&self.rows) {
            *u = b[row.upper];
            *l = row.lower.map_or(f64::NEG_INFINITY, |k| -b[k]);
        }
        if self.have_hint {
            self.qp.set_hint(&self.states).ok()?;
        } else {
            self.qp.clear_hint();
        }
        if self.qp.solve() != FastStatus::Solved {
            return None;
        }
        self.states.copy_from_slice(self.qp.row_states());
        self.have_hint = true;
        Some(self.qp.info().iterations as u32)
    }

    fn state_len(&self) -> usize {
        1 + self.states.len()
    }

    fn save(&self, out: &mut Vec<f64>) {
        out.push(if self.have_hint { 1.0 } else { 0.0 });
        out.extend(self.states.iter().map(|s| match s {
            RowState::Inactive => 0.0,
            RowState::AtLower => 1.0,
            RowState::AtUpper => 2.0,
            RowState::BelowLower => 3.0,
            RowState::AboveUpper => 4.0,
        }));
    }

    /// Restores a saved hint; an unknown code restores no hint (the next solve is cold).
    fn load(&mut self, s: &[f64]) {
        let mut ok = s[0] == 1.0;
        for (st, &v) in self.states.iter_mut().zip(&s[1..]) {
            *st = match v {
                0.0 => RowState::Inactive,
                1.0 => RowState::AtLower,
                2.0 => RowState::AtUpper,
                3.0 => RowState::BelowLower,
                4.0 => RowState::AboveUpper,
                _ => {
                    ok = false;
                    RowState::Inactive
                }
            };
        }
        self.have_hint = ok;
    }
}

/// `P`'s pattern, `A`, the iteration limit and the fast path's rows over its leading `nf`
/// variables of a [`Qp`].
pub(crate) struct QpStructure<'a> {
    pub p: &'a CscMatrix<f64>,
    pub a: &'a CscMatrix<f64>,
    pub max_iter: u32,
    pub fast: Option<(usize, &'a [FastRow])>,
}

/// One QP `min 1/2 z'Pz + q'z  s.t.  A z <= b`, with preallocated data buffers.
pub(crate) struct Qp {
    /// Clarabel on this QP. With a fast path it is built on the first fallback (`None` until
    /// then): the set-up of the four (ordering, symbolic factorisation, a first solve) was
    /// 58 % of the instructions of building a two-layer controller (issue: performance, item
    /// 4), for a solver that the `default` and `paper` tunings never call in the paper
    /// scenarios (docs/design.md §12). Without a fast path it is built here, since every step
    /// uses it.
    solver: Option<Box<DefaultSolver<f64>>>,
    settings: DefaultSettings<f64>,
    fast: Option<FastPath>,
    /// What the QP was built from, for [`Qp::structure`] (the replay test, `mpc::record`) and
    /// for building Clarabel later: its construction data (`p_pattern`'s values, `q0`, `b0`),
    /// so a solver built on the first fallback is the one built here would have been (its
    /// equilibration is computed from them) and solves bit for bit as it would.
    p_pattern: CscMatrix<f64>,
    a: CscMatrix<f64>,
    q0: Vec<f64>,
    b0: Vec<f64>,
    max_iter: u32,
    /// Values of `P` in the fixed pattern, `q` and `b`: written by the layer, pushed by `solve`.
    pub p: Vec<f64>,
    pub q: Vec<f64>,
    pub b: Vec<f64>,
    /// Solution of the last successful solve.
    pub x: Vec<f64>,
}

/// Clarabel on the construction data. With `first_solve`, after one solve of them: Clarabel
/// builds its internal timer tree on the first call, so this keeps that allocation out of later
/// solves (for the Clarabel-only path: out of the control steps; the data are unchanged by it).
/// A solver built on a first fallback skips it: that step allocates anyway, and the solves
/// after it are bit for bit those of a solver that had it (tested below), so the fallback pays
/// only the set-up.
fn clarabel(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    settings: &DefaultSettings<f64>,
    first_solve: bool,
) -> Result<Box<DefaultSolver<f64>>, String> {
    let cones = [NonnegativeConeT(b.len())];
    let mut solver =
        DefaultSolver::new(p, q, a, b, &cones, settings.clone()).map_err(|e| e.to_string())?;
    if !solver.is_data_update_allowed() {
        return Err(
            "Clarabel refuses in-place data updates (presolve or dropped zeros)".to_string(),
        );
    }
    if first_solve {
        solver.solve();
    }
    Ok(Box::new(solver))
}

impl Qp {
    /// `fast`: the fast path's rows over the leading `nf` variables (`None`: Clarabel alone, to
    /// the accurate tolerances; as the fast path's fallback to Clarabel's 1e-8 defaults).
    pub fn new(
        layer: &'static str,
        p: CscMatrix<f64>,
        q: Vec<f64>,
        a: CscMatrix<f64>,
        b: Vec<f64>,
        max_iter: u32,
        fast: Option<(usize, &[FastRow])>,
    ) -> Result<Self, ControllerError> {
        let settings = if fast.is_some() {
            settings(max_iter)
        } else {
            accurate_settings(max_iter)
        };
        Self::with_settings(layer, p, q, a, b, fast, settings)
    }

    /// As [`Qp::new`], with Clarabel's settings given (the replay's accurate reference solve).
    pub fn with_settings(
        layer: &'static str,
        p: CscMatrix<f64>,
        q: Vec<f64>,
        a: CscMatrix<f64>,
        b: Vec<f64>,
        fast: Option<(usize, &[FastRow])>,
        settings: DefaultSettings<f64>,
    ) -> Result<Self, ControllerError> {
        let err = |msg: String| ControllerError::Solver { layer, msg };
        let max_iter = settings.max_iter;
        let n = q.len();
        let m = b.len();
        // What Clarabel's constructor checks (dimensions, settings, in-place updates allowed),
        // here, so a QP whose Clarabel is built later fails at construction as before.
        if p.m != n || p.n != n || a.n != n || a.m != m {
            return Err(err(format!(
                "P is {} x {}, A {} x {}, for {n} variables and {m} rows",
                p.m, p.n, a.m, a.n
            )));
        }
        clarabel::solver::traits::Settings::validate(&settings).map_err(|e| err(e.to_string()))?;
        if settings.presolve_enable || settings.input_sparse_dropzeros {
            return Err(err(
                "Clarabel refuses in-place data updates (presolve or dropped zeros)".into(),
            ));
        }
        let fast = fast
            .map(|(nf, rows)| FastPath::new(nf, rows, &p, &q, &a))
            .transpose()
            .map_err(|msg| err(format!("fast path: {msg}")))?;
        let solver = if fast.is_none() {
            Some(clarabel(&p, &q, &a, &b, &settings, true).map_err(err)?)
        } else {
            None
        };
        Ok(Self {
            solver,
            settings,
            fast,
            p: p.nzval.clone(),
            p_pattern: p,
            a,
            q0: q.clone(),
            b0: b.clone(),
            max_iter,
            q,
            b,
            x: vec![0.0; n],
        })
    }

    /// Pushes `p`, `q`, `b` into the solver and solves. On success the solution is in `x` and
    /// the status is `Solved` or `AlmostSolved`; otherwise `x` is untouched and the status is
    /// `Failed` (the caller falls back to its shifted plan).
    pub fn solve(&mut self, update_p: bool) -> LayerStats {
        let t0 = Instant::now();
        if let Some(f) = self.fast.as_mut()
            && let Some(iterations) = f.solve(&self.p, &self.q, &self.b, update_p)
        {
            let nf = f.nf;
            self.x[..nf].copy_from_slice(f.qp.x());
            // Each slack at the distance of its soft row outside its bounds: the value
            // Clarabel's slack variable takes at the same optimum.
            self.x[nf..].fill(0.0);
            for (r, (row, &st)) in f.rows.iter().zip(f.qp.row_states()).enumerate() {
                if let (Some(c), RowState::AboveUpper | RowState::BelowLower) = (row.slack, st) {
                    let av: f64 = f.a[r * nf..(r + 1) * nf]
                        .iter()
                        .zip(&self.x[..nf])
                        .map(|(a, x)| a * x)
                        .sum();
                    let lo = row.lower.map_or(f64::NEG_INFINITY, |k| -self.b[k]);
                    let d = (av - self.b[row.upper]).max(lo - av).max(0.0);
                    self.x[c] = self.x[c].max(d);
                }
            }
            return LayerStats {
                solve_time: t0.elapsed().as_secs_f64(),
                iterations,
                status: SolveStatus::Solved,
                fallbacks: 0,
            };
        }
        let fallbacks = u32::from(self.fast.is_some());
        let (iterations, status) = self.clarabel_solve(update_p);
        LayerStats {
            solve_time: t0.elapsed().as_secs_f64(),
            iterations,
            status,
            fallbacks,
        }
    }

    /// Clarabel on the current data (the fallback, or the only solver): builds it first if
    /// this is the first fallback, from the construction data, then updates it as the solver
    /// built at construction would have been (it had received no update before either: data
    /// are pushed only here). On success the solution is in `x`. A first fallback costs
    /// Clarabel's set-up on top of the solve (measured: about 0.2 ms for a torque-sized QP,
    /// 1-2 ms for the attitude QP's size), and allocates.
    fn clarabel_solve(&mut self, update_p: bool) -> (u32, SolveStatus) {
        if self.solver.is_none() {
            self.solver = clarabel(
                &self.p_pattern,
                &self.q0,
                &self.a,
                &self.b0,
                &self.settings,
                false,
            )
            .ok();
        }
        let Some(solver) = self.solver.as_mut() else {
            return (0, SolveStatus::Failed);
        };
        let ok = (!update_p || solver.update_P(&self.p).is_ok())
            && solver.update_q(&self.q).is_ok()
            && solver.update_b(&self.b).is_ok();
        if !ok {
            return (0, SolveStatus::Failed);
        }
        solver.solve();
        let sol = &solver.solution;
        let finite = sol.x.iter().all(|v| v.is_finite());
        let status = match sol.status {
            ClStatus::Solved if finite => SolveStatus::Solved,
            ClStatus::AlmostSolved if finite => SolveStatus::AlmostSolved,
            _ => SolveStatus::Failed,
        };
        if status != SolveStatus::Failed {
            self.x.copy_from_slice(&sol.x);
        }
        (sol.iterations, status)
    }

    /// What [`Qp::new`] took, for rebuilding this QP elsewhere (`mpc::record`).
    pub fn structure(&self) -> QpStructure<'_> {
        QpStructure {
            p: &self.p_pattern,
            a: &self.a,
            max_iter: self.max_iter,
            fast: self.fast.as_ref().map(|f| (f.nf, f.rows.as_slice())),
        }
    }

    /// The fast path's multipliers of its rows after a certified solve (`None` without a fast
    /// path): positive at an upper bound, negative at a lower one (`dense-qp`'s convention).
    pub fn fast_multipliers(&self) -> Option<&[f64]> {
        self.fast.as_ref().map(|f| f.qp.y())
    }

    /// Length of the fast path's saved hint (0 without a fast path).
    pub fn state_len(&self) -> usize {
        self.fast.as_ref().map_or(0, FastPath::state_len)
    }

    pub fn save(&self, out: &mut Vec<f64>) {
        if let Some(f) = &self.fast {
            f.save(out);
        }
    }

    /// `s` has [`Qp::state_len`] values.
    pub fn load(&mut self, s: &[f64]) {
        if let Some(f) = &mut self.fast {
            f.load(s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random strictly convex QP with `n` variables and `rows` two-sided rows (`A z <= b` as
    /// `2 rows` one-sided rows: row `2 r` the upper bound, `2 r + 1` its negative), dense `P`.
    fn problem(
        n: usize,
        rows: usize,
        seed: &mut u64,
    ) -> (CscMatrix<f64>, Vec<f64>, CscMatrix<f64>, Vec<f64>) {
        let p = dense_upper(n, random_upper(n, seed));
        let mut dense = vec![0.0; 2 * rows * n];
        for r in 0..rows {
            // Box rows first, then rate-like rows on neighbouring variables (the MPC layers'
            // `A`: two nonzeros a row), with random coefficients.
            let k = (r - n.min(r)) % (n - 1);
            for j in 0..n {
                let v = if r < n {
                    f64::from(u8::from(j == r))
                } else if j == k || j == k + 1 {
                    uniform(seed)
                } else {
                    0.0
                };
                dense[2 * r * n + j] = v;
                dense[(2 * r + 1) * n + j] = -v;
            }
        }
        let a = csc_from_dense(2 * rows, n, &dense);
        (p, random_q(n, seed), a, random_b(rows, seed))
    }

    /// A uniform draw in `[-1, 1)` (a 64-bit LCG: the test needs no random crate).
    fn uniform(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// The upper triangle of `M M' + n I` in the `dense_upper` layout.
    fn random_upper(n: usize, seed: &mut u64) -> Vec<f64> {
        let m: Vec<f64> = (0..n * n).map(|_| uniform(seed)).collect();
        let mut v = vec![0.0; n * (n + 1) / 2];
        for j in 0..n {
            for i in 0..=j {
                let d: f64 = (0..n).map(|k| m[i * n + k] * m[j * n + k]).sum();
                v[upper_index(i, j)] = d + if i == j { n as f64 } else { 0.0 };
            }
        }
        v
    }

    fn random_q(n: usize, seed: &mut u64) -> Vec<f64> {
        (0..n).map(|_| 5.0 * uniform(seed)).collect()
    }

    /// Bounds `l <= a'z <= u` with `l < 0 < u`, so `z = 0` is feasible.
    fn random_b(rows: usize, seed: &mut u64) -> Vec<f64> {
        (0..2 * rows)
            .map(|_| 0.1 + 0.5 * (1.0 + uniform(seed)))
            .collect()
    }

    /// A Clarabel built on the first fallback solves bit for bit as the one the QP used to
    /// build at construction (and still builds without a fast path) would have: same status,
    /// iterations and solution, through updates of `P`, `q`, `b` and steps that keep `P`.
    #[test]
    fn clarabel_built_on_first_fallback_solves_as_one_built_at_construction() {
        let mut seed = 7;
        for (n, rows) in [(8, 24), (39, 120)] {
            let (p, q, a, b) = problem(n, rows, &mut seed);
            let fast_rows: Vec<FastRow> = (0..rows)
                .map(|r| FastRow {
                    upper: 2 * r,
                    lower: Some(2 * r + 1),
                    slack: None,
                })
                .collect();
            let mut lazy = Qp::new(
                "test",
                p.clone(),
                q.clone(),
                a.clone(),
                b.clone(),
                100,
                Some((n, fast_rows.as_slice())),
            )
            .expect("lazy QP");
            assert!(lazy.solver.is_none(), "built before any fallback");
            // The construction-time solver of before, updated and solved as it was (at the
            // fallback's settings; Clarabel alone now solves to `accurate_settings`).
            let eager = Qp::with_settings("test", p.clone(), q, a, b, None, settings(100))
                .expect("eager QP");
            let mut eager = eager.solver.expect("built at construction");
            for step in 0..6 {
                let update_p = step % 3 != 2;
                let (pv, qv, bv) = (
                    random_upper(n, &mut seed),
                    random_q(n, &mut seed),
                    random_b(rows, &mut seed),
                );
                if update_p {
                    lazy.p.copy_from_slice(&pv);
                    assert!(eager.update_P(&pv).is_ok());
                }
                lazy.q.copy_from_slice(&qv);
                lazy.b.copy_from_slice(&bv);
                assert!(eager.update_q(&qv).is_ok() && eager.update_b(&bv).is_ok());
                let t0 = Instant::now();
                let (it, status) = lazy.clarabel_solve(update_p);
                let took = t0.elapsed();
                eager.solve();
                if step == 0 {
                    // What a first fallback takes, set-up and solve (printed with
                    // `--nocapture`).
                    eprintln!("n = {n}, {rows} two-sided rows: first fallback {took:?}");
                }
                assert_eq!(status, SolveStatus::Solved, "n = {n} step {step}");
                assert_eq!(it, eager.solution.iterations, "n = {n} step {step}");
                let same = lazy
                    .x
                    .iter()
                    .zip(&eager.solution.x)
                    .all(|(u, v)| u.to_bits() == v.to_bits());
                assert!(same, "n = {n} step {step}: solutions differ");
            }
            assert!(lazy.solver.is_some());
        }
    }

    /// A QP Clarabel cannot take is refused at construction, as when Clarabel was built there.
    #[test]
    fn bad_dimensions_fail_at_construction() {
        let mut seed = 3;
        let (p, q, a, mut b) = problem(4, 6, &mut seed);
        b.pop();
        let rows = [FastRow {
            upper: 0,
            lower: Some(1),
            slack: None,
        }];
        assert!(Qp::new("test", p, q, a, b, 100, Some((4, &rows))).is_err());
    }
}
