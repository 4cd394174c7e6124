//! Public value types: settings, statuses, row states, residuals, errors.

use std::fmt;

/// Outcome of a solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// The returned `x`, `y` satisfy the KKT conditions of the problem (hard rows, equality rows
    /// and the exact L1 penalty of the soft rows) within [`Settings::tol`], checked after the
    /// iteration from the data as given (not from the iteration's own bookkeeping).
    Solved,
    /// The hard rows (with the equalities) admit no point: the solver found a Farkas combination
    /// of rows `y` (nonnegative on inequality sides) with `A'y ~ 0` and `b'y < 0`, and checked
    /// it. Soft rows never make a problem infeasible.
    Infeasible,
    /// [`Settings::max_iter`] active-set changes were not enough. `x` is the last iterate
    /// (dual feasible, primal infeasible): not to be used as a solution.
    IterationLimit,
    /// Anything the solver cannot certify: the Hessian is not numerically positive definite,
    /// data are not finite, an infeasibility certificate did not check, or the final KKT check
    /// failed although the iteration ended. Fall back to another solver.
    NumericalFailure,
}

/// Role of one row `l_i <= a_i'x <= u_i` in a solution, and the form of a hot-start hint.
///
/// For a hard row the states are `Inactive`, `AtLower`, `AtUpper` (an equality row, `l = u`,
/// reports `AtUpper` or `AtLower` by the sign of its multiplier). A soft row may also be
/// `AboveUpper` / `BelowLower`: violated, paying the penalty, multiplier at `+w` / `-w`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RowState {
    #[default]
    Inactive,
    AtLower,
    AtUpper,
    BelowLower,
    AboveUpper,
}

/// Scaled KKT residuals of the returned point (all dimensionless, see the crate docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KktResiduals {
    /// `|Hx + q + A'y|_inf / (1 + max(|Hx|_inf, |q|_inf, |A'y|_inf))`.
    pub stationarity: f64,
    /// Largest hard-row violation `max(a'x - u, l - a'x, 0) / (1 + |bound|)`.
    pub primal: f64,
    /// Largest multiplier outside its set (sign for hard rows, `[-w, w]` for soft rows),
    /// divided by `1 + |y|_inf` (`1 + max(|y|_inf, w)` for soft rows).
    pub dual: f64,
    /// Largest product of a multiplier's distance from its "inactive" value and the row's
    /// distance from the matching bound, divided by `(1 + |y|_inf)(1 + |bound|)`.
    pub complementarity: f64,
}

impl KktResiduals {
    pub fn max(&self) -> f64 {
        self.stationarity
            .max(self.primal)
            .max(self.dual)
            .max(self.complementarity)
    }
}

/// Statistics of the last solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveInfo {
    pub status: Status,
    /// Active-set changes: additions, drops, saturations of soft rows, and drops made while
    /// repairing a hot start.
    pub iterations: usize,
    /// The solve started from a hint (the previous solve's active set, or one given with
    /// [`crate::DenseQp::set_hint`]).
    pub hot_started: bool,
    /// The hot start reused the factorisation left by the previous solve (same H, same A,
    /// same active set): no factorisation work at all.
    pub factor_reused: bool,
    /// The hot start was certified by the range-space check (`M = L^{-1} N`, Cholesky of
    /// `M'M`) without building `J` (used when the factorisation had to be rebuilt).
    pub range_space: bool,
    /// Rows in the final active set (including equalities).
    pub active: usize,
    /// `1/2 x'Hx + q'x + sum_soft w_i dist(a_i'x, [l_i, u_i])`.
    pub objective: f64,
    pub kkt: KktResiduals,
}

impl Default for SolveInfo {
    fn default() -> Self {
        Self {
            status: Status::NumericalFailure,
            iterations: 0,
            hot_started: false,
            factor_reused: false,
            range_space: false,
            active: 0,
            objective: f64::NAN,
            kkt: KktResiduals::default(),
        }
    }
}

/// Solver settings. The defaults suit well-scaled problems of the sizes the crate is for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Bound on active-set changes per solve; 0 means `max(50, 4 (n + m))`.
    pub max_iter: usize,
    /// KKT certification tolerance on the scaled residuals ([`KktResiduals`]). Rows are added
    /// while their scaled violation exceeds `tol / 4`.
    pub tol: f64,
    /// A new row is linearly dependent on the active ones when the part of `L^{-1} a` outside
    /// their span is below `dep_tol` times its norm.
    pub dep_tol: f64,
    /// A multiplier change `r_k` blocks a step only if `|r_k| |a_k| > ratio_tol |a_p|`.
    pub ratio_tol: f64,
    /// Start from the previous solve's active set when there is one.
    pub hot_start: bool,
    /// When a hot start needs a new factorisation (new `H`, or an explicit hint), start in the
    /// range-space form (`L^{-1} N` and the Cholesky factor of its Gram matrix, about a third
    /// of the cost of building `J`) and fall back to `J` only if it cannot certify. Off: build
    /// `J` directly.
    pub range_space_hot: bool,
    /// Active-set changes allowed in the range-space form before the solve continues in the
    /// `J` form; `None` means `2 n + 10`.
    pub range_space_changes: Option<usize>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_iter: 0,
            tol: 1e-9,
            dep_tol: 1e-10,
            ratio_tol: 1e-12,
            hot_start: true,
            range_space_hot: true,
            range_space_changes: None,
        }
    }
}

/// Errors of the data setters (a solve itself never errors: it returns a [`Status`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpError {
    /// A slice has the wrong length for the current `n`, `m`.
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// `n` or `m` above the capacity given at construction.
    Capacity,
    /// The Hessian is not numerically positive definite (or not finite).
    NotPositiveDefinite,
    /// A value is NaN (or, for `A` and `H`, infinite), or a soft weight is not positive.
    InvalidData(&'static str),
}

impl fmt::Display for QpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            QpError::Dimension {
                what,
                expected,
                got,
            } => write!(f, "{what}: expected length {expected}, got {got}"),
            QpError::Capacity => write!(f, "problem size above the solver's capacity"),
            QpError::NotPositiveDefinite => write!(f, "Hessian not positive definite"),
            QpError::InvalidData(what) => write!(f, "invalid data in {what}"),
        }
    }
}

impl std::error::Error for QpError {}
