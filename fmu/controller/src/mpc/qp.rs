//! Thin layer over Clarabel 0.11 shared by the two MPC layers: fixed-pattern CSC builders, the
//! solver settings, and a solve that reports status, iterations and wall time.
//!
//! Every QP here is built once per controller with a sparsity pattern that never changes; each
//! step only overwrites values through `update_P` / `update_q` / `update_b` (docs/notes.md §2: presolve
//! off, structural zeros kept), so no symbolic factorisation happens after construction.

use crate::controller::{ControllerError, LayerStats, SolveStatus};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus as ClStatus,
};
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

/// One QP `min 1/2 z'Pz + q'z  s.t.  A z <= b`, with preallocated data buffers.
pub(crate) struct Qp {
    solver: DefaultSolver<f64>,
    /// Values of `P` in the fixed pattern, `q` and `b`: written by the layer, pushed by `solve`.
    pub p: Vec<f64>,
    pub q: Vec<f64>,
    pub b: Vec<f64>,
    /// Solution of the last successful solve.
    pub x: Vec<f64>,
}

impl Qp {
    pub fn new(
        layer: &'static str,
        p: CscMatrix<f64>,
        q: Vec<f64>,
        a: CscMatrix<f64>,
        b: Vec<f64>,
        max_iter: u32,
    ) -> Result<Self, ControllerError> {
        let n = q.len();
        let m = b.len();
        let cones = [NonnegativeConeT(m)];
        let solver =
            DefaultSolver::new(&p, &q, &a, &b, &cones, settings(max_iter)).map_err(|e| {
                ControllerError::Solver {
                    layer,
                    msg: e.to_string(),
                }
            })?;
        if !solver.is_data_update_allowed() {
            return Err(ControllerError::Solver {
                layer,
                msg: "Clarabel refuses in-place data updates (presolve or dropped zeros)".into(),
            });
        }
        // One solve at construction: Clarabel builds its internal timer tree on the first call,
        // so this keeps that allocation out of the control steps. The data are unchanged by it.
        let mut solver = solver;
        solver.solve();
        Ok(Self {
            solver,
            p: p.nzval.clone(),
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
        let ok = (!update_p || self.solver.update_P(&self.p).is_ok())
            && self.solver.update_q(&self.q).is_ok()
            && self.solver.update_b(&self.b).is_ok();
        let mut status = SolveStatus::Failed;
        let mut iterations = 0;
        if ok {
            self.solver.solve();
            let sol = &self.solver.solution;
            iterations = sol.iterations;
            let finite = sol.x.iter().all(|v| v.is_finite());
            status = match sol.status {
                ClStatus::Solved if finite => SolveStatus::Solved,
                ClStatus::AlmostSolved if finite => SolveStatus::AlmostSolved,
                _ => SolveStatus::Failed,
            };
            if status != SolveStatus::Failed {
                self.x.copy_from_slice(&sol.x);
            }
        }
        LayerStats {
            solve_time: t0.elapsed().as_secs_f64(),
            iterations,
            status,
        }
    }
}
