//! Dense dual active-set QP solver (Goldfarb–Idnani) for small problems, allocation-free per
//! solve, with two-sided rows, equality rows, exact L1-penalised soft rows, hot starts and a
//! KKT certificate on every answer.
//!
//! # Problem
//!
//! ```text
//! minimise    1/2 x'Hx + q'x + sum_{i soft} w_i dist(a_i'x, [l_i, u_i])
//! subject to  l_i <= a_i'x <= u_i          for every hard row i
//! ```
//!
//! `H` symmetric positive definite (`n x n`, dense), `A` (`m x n`) given dense and stored as
//! sparse rows, `l_i = -inf` / `u_i = +inf` for a missing side, `l_i = u_i` for an equality
//! row. A row is soft when its weight `w_i` is finite ([`DenseQp::set_soft_weights`]); its
//! penalty is the exact L1 penalty of the slack formulation `a'x <= u + s, a'x >= l - s,
//! s >= 0, cost w s`, solved without slack variables.
//!
//! # Use
//!
//! ```
//! use dense_qp::{DenseQp, Status};
//! // min 1/2 |x|^2 - x_0 - x_1  s.t.  x_0 + x_1 <= 1
//! let mut qp = DenseQp::new(2, 1);
//! qp.set_hessian(&[1.0, 0.0, 0.0, 1.0]).unwrap();    // factorised once
//! qp.set_constraints(&[1.0, 1.0]).unwrap();
//! qp.set_linear(&[-1.0, -1.0]).unwrap();
//! qp.set_bounds(&[f64::NEG_INFINITY], &[1.0]).unwrap();
//! assert_eq!(qp.solve(), Status::Solved);
//! assert!((qp.x()[0] - 0.5).abs() < 1e-12 && (qp.y()[0] - 0.5).abs() < 1e-12);
//! // Next step: new q and bounds only; the solve hot-starts from this active set and
//! // reuses the factorisation of H and of the active normals.
//! qp.set_linear(&[-1.0, -0.9]).unwrap();
//! assert_eq!(qp.solve(), Status::Solved);
//! assert!(qp.info().factor_reused);
//! ```
//!
//! For a Hessian that changes every step (LTV MPC) call [`DenseQp::set_hessian`] before each
//! solve: the Cholesky factor is recomputed and the hot start rebuilds the active-set
//! factorisation from the previous active set.
//!
//! # Algorithm
//!
//! Goldfarb–Idnani dual active-set method (Math. Programming 27, 1983; the method of
//! `quadprog`), written from the paper's description:
//!
//! * `H = L L'` (Cholesky) once per Hessian; `J = L^{-T} Q` and the upper-triangular `R` with
//!   `J'N = [R; 0]` are kept for the oriented normals `N` of the active set (`+a_i` for a row
//!   held at its upper bound, `-a_i` at its lower one). The unconstrained minimum
//!   `-H^{-1} q` is the cold start.
//! * Each iteration takes the most violated inactive row (violation over `|a_i|`), computes
//!   `d = J'n`, the primal direction `z = J_2 d_2` and the multiplier direction `r = R^{-1} d_1`,
//!   and raises the new row's multiplier: a full step makes it active (a Householder
//!   reflection of `J_2` appends it to `R`), a partial step drops the active row whose
//!   multiplier reaches its bound first (Givens rotations delete its column of `R`). The dual
//!   objective rises at every step; each row is added only while violated.
//! * Equality rows are added first and never dropped (free multipliers).
//! * **Soft rows (elastic mode).** The dual of an L1 penalty is a box: a soft row's
//!   multiplier lies in `[-w, w]`. The method runs unchanged with boxed multipliers: a soft
//!   row entering the active set stops at `w` if its row is still violated there (it becomes
//!   *saturated*: its multiplier is frozen at `+-w` and folded into the linear term
//!   `q + w a_i`), an active soft row whose multiplier reaches `w` moves to the saturated
//!   state, and a saturated row that the iterate no longer violates is re-entered with its
//!   multiplier running back from `w`. If no soft multiplier reaches its weight, the answer
//!   is the hard problem's solution (the exact-penalty theorem); otherwise it is the exact
//!   L1-penalty optimum. No slack variables, so `H` stays positive definite.
//! * **Hot start.** The next solve starts from the previous active set (or a hint,
//!   [`DenseQp::set_hint`]): the equality-constrained minimiser on that set is computed
//!   (`x = J_1 R^{-T} beta - J_2 J_2' q`, `mu = R^{-1}(-J_1'q - R^{-T}beta)`), multipliers
//!   outside their bounds are repaired by dropping the worst entry and solving again, which
//!   gives the dual-feasible point the method continues from. Three cases:
//!   - `H`, `A` and the active set unchanged (constant-Hessian MPC): the factorisation `J, R`
//!     of the previous solve is reused as it is, `O(n^2)` for the whole hot start
//!     ([`SolveInfo::factor_reused`]).
//!   - A new factorisation is needed (new `H` in LTV MPC, or an explicit hint): the active set
//!     is held in the *range-space form* `M = L^{-1} N` with `R` the Cholesky factor of `M'M`
//!     (the same `R` as in `J'N = [R; 0]`), built column by column without forming `J`, about
//!     a third of the cost of building `J`. The iteration continues in that form: for an
//!     entering normal `n`, `m = L^{-1}n`, `d_1 = R^{-T}M'm`, `r = R^{-1}d_1`, the residual
//!     `w = m - M r` (its norm, computed directly, is the dependence test and the new
//!     diagonal of `R`) and `z = L^{-T} w`; drops are Givens rotations on `R` only
//!     ([`SolveInfo::range_space`], [`Settings::range_space_hot`]).
//!   - If the range-space form cannot certify its result (it is the numerically weaker form:
//!     its pivots come from `M'M`), or needs more than [`Settings::range_space_changes`]
//!     active-set changes (default `2n + 10`; many changes are cheaper in the `J` form), the
//!     solve rebuilds `J` from the same hint and continues in the `J` form with a fresh
//!     iteration budget.
//! * **Polish and certificate.** When no row is violated, `x` and the multipliers are
//!   recomputed from the factorisation (no accumulated step error), and the KKT conditions
//!   are evaluated from the data: stationarity, primal feasibility of hard rows, multiplier
//!   signs and soft boxes, complementarity (including the penalty's subgradient conditions).
//!   Only then is the status [`Status::Solved`].
//!
//! # Safeguards
//!
//! * **Linear dependence.** A row is dependent on the active set when `|d_2| <= dep_tol |d|`
//!   (the part of `L^{-1}a` outside the active span is relatively negligible, default
//!   `1e-10`). Then no primal step is taken (no division by `|d_2|^2 ~ 0`): the step is purely
//!   dual, and it drops a blocking active row, after which the row is independent. Hot-start
//!   rows that are dependent are skipped; duplicated rows never both enter. `R` thus keeps
//!   diagonal entries `>= dep_tol |d|`, and at most `n` rows are active (enforced, not only
//!   implied). The range-space form uses the coarser threshold `|w| <= 1e-6 |m|`.
//! * **Ratio test.** An active multiplier blocks a step only if its change is significant,
//!   `|r_k| |a_k| > ratio_tol |a_p|` (default `1e-12`); lengths use `max(mu - bound, 0)`, so
//!   a multiplier a rounding error outside its bound never gives a negative step. Ties go to
//!   the first entry (deterministic).
//! * **No cycling.** Every full step raises the dual objective strictly (a row is added only
//!   with violation `> tol/4`); the steps between two full steps each remove an active row or
//!   saturate the entering one, so they are finitely many. On top, the number of active-set
//!   changes is bounded by [`Settings::max_iter`] ([`Status::IterationLimit`]).
//! * **Infeasibility** is declared only when the dual step is unbounded (entering hard row
//!   dependent on the active rows, no blocking multiplier), and only after checking the
//!   Farkas certificate `n_p - sum r_k n_k ~ 0`, `beta_p - sum r_k beta_k < 0`; otherwise the
//!   status is [`Status::NumericalFailure`].
//! * Cholesky pivots below `1e-13 max(diag H)` reject the Hessian
//!   ([`QpError::NotPositiveDefinite`]); non-finite data give `NumericalFailure`.
//!
//! # Tolerances
//!
//! [`Settings::tol`] (default `1e-9`) bounds every scaled residual in [`KktResiduals`]:
//! stationarity relative to `1 + max(|Hx|, |q|, |A'y|)`, hard-row violations relative to
//! `1 + |bound|`, multiplier errors relative to `1 + |y|_inf`, complementarity products
//! relative to both. Rows are added while their scaled violation exceeds `tol/4`.
//!
//! # Statuses
//!
//! [`Status::Solved`] (certified), [`Status::Infeasible`] (certified), [`Status::IterationLimit`],
//! [`Status::NumericalFailure`]. Anything but `Solved` means: do not use `x`, fall back.
//!
//! # Complexity
//!
//! `J` form, per active-set change: `O(n (n - k))` for an addition (Householder on `J_2`, `k`
//! active), `O(n (k - j) + k^2)` for dropping entry `j`. Range-space form: `O(n^2 + n k)` per
//! change, `O(k (n^2/2 + n k))` to set up a hot start of `k` rows. Every iteration also scans
//! all rows, `O(nnz(A))` (rows are stored sparse: a simple bound costs one multiply).
//! Factorising `H`: `n^3/3` (plus `n^3/6` for `L^{-T}` when the `J` form is built). Memory
//! `O(n^2 + nnz_max(A))`, all allocated by [`DenseQp::new`]; solves allocate nothing (tested
//! with a counting global allocator). Results are deterministic: fixed summation orders, no
//! threads, no time- or address-dependent choices, so the same inputs (including the hot-start
//! state) give bitwise the same outputs.
//!
//! # Limits
//!
//! `H` must be positive definite (no semidefinite or LP problems; the soft rows' slacks are
//! handled without variables precisely for this reason). Dense `n x n` work: meant for `n`
//! up to about 100 and `m` up to a few hundred. No presolve and no scaling: badly scaled data
//! (row norms or `H` entries over many orders of magnitude) can fail the certificate, which is
//! reported as [`Status::NumericalFailure`], never as a wrong `Solved`.

#![forbid(unsafe_code)]

mod linalg;
mod solver;
mod types;

pub use solver::DenseQp;
pub use types::{KktResiduals, QpError, RowState, Settings, SolveInfo, Status};
