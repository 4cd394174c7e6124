//! The dual active-set solver. See the crate documentation for the algorithm.

use crate::linalg::{
    axpy, backward_upper, cholesky_upper, dot, forward_upper_t, norm_inf, upper_inverse,
};
use crate::types::{KktResiduals, QpError, RowState, Settings, SolveInfo, Status};

/// Relative pivot floor of the Cholesky factorisation of `H`.
const CHOL_REL_PIVOT: f64 = 1e-13;
/// Hot-start repairs and post-polish corrections allowed before giving up.
const MAX_POLISH: usize = 8;
/// Squared relative dependence threshold of the range-space form (`|w| <= 1e-6 |m|`).
const RS_DEP2: f64 = 1e-12;

/// Outcome of one Goldfarb-Idnani step sequence for an entering row.
enum Step {
    Added,
    Saturated,
    /// The row was dependent on the active set and already satisfied (equality phase only).
    Skipped,
    Infeasible,
    IterationLimit,
}

/// Dense dual active-set QP solver with preallocated workspace.
///
/// Problem: minimise `1/2 x'Hx + q'x + sum_{i soft} w_i dist(a_i'x, [l_i, u_i])` subject to
/// `l_i <= a_i'x <= u_i` for the hard rows. See the crate documentation.
#[derive(Clone, Debug)]
pub struct DenseQp {
    nmax: usize,
    mmax: usize,
    n: usize,
    m: usize,
    settings: Settings,
    // ---- data ----
    /// The Hessian as given, row-major `n x n`; only its lower triangle is used.
    h: Vec<f64>,
    q: Vec<f64>,
    lo: Vec<f64>,
    up: Vec<f64>,
    /// Soft weight per row, `+inf` for a hard row.
    w: Vec<f64>,
    /// `A` in compressed sparse rows (exact zeros dropped), and row 2-norms.
    rp: Vec<usize>,
    ci: Vec<usize>,
    cv: Vec<f64>,
    anrm: Vec<f64>,
    // ---- factors ----
    /// Cholesky factor of `H` as the upper `U = L'` (row-major, `H = U'U`) and
    /// `L^{-T} = U^{-1}` (column-major).
    l: Vec<f64>,
    j0: Vec<f64>,
    /// `j0` matches the current factor (computed on first need).
    j0_ok: bool,
    h_ok: bool,
    /// Range-space hot start: `M = L^{-1} N` (column-major, one column per active entry).
    mw: Vec<f64>,
    /// The active set is held in the range-space form (`mw`, `rm`) instead of (`jm`, `rm`).
    rs: bool,
    /// `J = L^{-T} Q` (column-major `n x n`) and `R` (column-major, leading dimension `n`,
    /// upper triangular `nact x nact`): `J' N = [R; 0]` for the oriented active normals `N`.
    jm: Vec<f64>,
    rm: Vec<f64>,
    /// `1 / U_jj`.
    uinv: Vec<f64>,
    /// `jm`, `rm` and the active list still describe the last solve's final active set with
    /// the current `H` and `A`.
    fact_valid: bool,
    hint_valid: bool,
    hint: Vec<RowState>,
    // ---- active set ----
    nact: usize,
    act_row: Vec<usize>,
    /// Orientation of the stored normal: `sgn * a_row`.
    act_sgn: Vec<f64>,
    /// The row is held at its upper (else lower) bound.
    act_upper: Vec<bool>,
    /// Multiplier of the oriented normal and its bounds (`[0, inf)` hard inequality,
    /// `(-inf, inf)` equality, `[0, w]` soft).
    act_mu: Vec<f64>,
    act_lo: Vec<f64>,
    act_hi: Vec<f64>,
    act_beta: Vec<f64>,
    active: Vec<bool>,
    /// Fixed multiplier part of each row (`0`, or `+-w` for a saturated soft row), folded into
    /// `qeff = q + A' ybase`.
    ybase: Vec<f64>,
    qeff: Vec<f64>,
    // ---- results and workspace ----
    x: Vec<f64>,
    y: Vec<f64>,
    ax: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
    v: Vec<f64>,
    wk: Vec<f64>,
    wk2: Vec<f64>,
    iter: usize,
    /// Iterations spent before the current form started (range-space then `J`).
    iter_base: usize,
    /// `x` or the multipliers moved by steps since the last `eqp`.
    dirty: bool,
    info: SolveInfo,
}

#[inline]
fn check_len(what: &'static str, s: &[f64], n: usize) -> Result<(), QpError> {
    if s.len() == n {
        Ok(())
    } else {
        Err(QpError::Dimension {
            what,
            expected: n,
            got: s.len(),
        })
    }
}

impl DenseQp {
    /// A solver for up to `n_max` variables and `m_max` rows, initially of that size with
    /// `H = I`, `q = 0`, `A = 0`, all rows unbounded and hard. All memory is allocated here.
    pub fn new(n_max: usize, m_max: usize) -> Self {
        let (n, m) = (n_max, m_max);
        let mut s = Self {
            nmax: n,
            mmax: m,
            n,
            m,
            settings: Settings::default(),
            h: vec![0.0; n * n],
            q: vec![0.0; n],
            lo: vec![f64::NEG_INFINITY; m],
            up: vec![f64::INFINITY; m],
            w: vec![f64::INFINITY; m],
            rp: vec![0; m + 1],
            ci: vec![0; m * n],
            cv: vec![0.0; m * n],
            anrm: vec![0.0; m],
            l: vec![0.0; n * n],
            j0: vec![0.0; n * n],
            j0_ok: false,
            mw: vec![0.0; n * n],
            rs: false,
            h_ok: false,
            jm: vec![0.0; n * n],
            uinv: vec![0.0; n],
            rm: vec![0.0; n * n],
            fact_valid: false,
            hint_valid: false,
            hint: vec![RowState::Inactive; m],
            nact: 0,
            act_row: vec![0; n],
            act_sgn: vec![0.0; n],
            act_upper: vec![false; n],
            act_mu: vec![0.0; n],
            act_lo: vec![0.0; n],
            act_hi: vec![0.0; n],
            act_beta: vec![0.0; n],
            active: vec![false; m],
            ybase: vec![0.0; m],
            qeff: vec![0.0; n],
            x: vec![0.0; n],
            y: vec![0.0; m],
            ax: vec![0.0; m],
            d: vec![0.0; n],
            z: vec![0.0; n],
            r: vec![0.0; n],
            v: vec![0.0; n],
            wk: vec![0.0; n],
            wk2: vec![0.0; n],
            iter: 0,
            iter_base: 0,
            dirty: true,
            info: SolveInfo::default(),
        };
        for i in 0..n {
            s.h[i * n + i] = 1.0;
        }
        s.refactor().expect("identity is positive definite");
        s
    }

    /// Changes the problem size within the capacity. Resets every datum to the defaults of
    /// [`DenseQp::new`] and forgets the hot-start hint. Does not allocate.
    pub fn resize(&mut self, n: usize, m: usize) -> Result<(), QpError> {
        if n > self.nmax || m > self.mmax || n == 0 {
            return Err(QpError::Capacity);
        }
        self.n = n;
        self.m = m;
        self.h[..n * n].fill(0.0);
        for i in 0..n {
            self.h[i * n + i] = 1.0;
        }
        self.q[..n].fill(0.0);
        self.lo[..m].fill(f64::NEG_INFINITY);
        self.up[..m].fill(f64::INFINITY);
        self.w[..m].fill(f64::INFINITY);
        self.rp[..=m].fill(0);
        self.anrm[..m].fill(0.0);
        self.hint_valid = false;
        self.fact_valid = false;
        self.active.fill(false);
        self.nact = 0;
        self.ybase.fill(0.0);
        self.refactor()
    }

    pub fn n(&self) -> usize {
        self.n
    }

    pub fn m(&self) -> usize {
        self.m
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn settings_mut(&mut self) -> &mut Settings {
        &mut self.settings
    }

    /// Sets `H` (row-major `n x n`; only the lower triangle is read, the matrix is taken as
    /// symmetric) and factorises it: `O(n^3 / 3)`. Call once for a constant Hessian, or
    /// before each solve when it changes (LTV problems). Keeps the hot-start hint; the next
    /// solve rebuilds its factorisation from it.
    pub fn set_hessian(&mut self, h: &[f64]) -> Result<(), QpError> {
        let n = self.n;
        check_len("H", h, n * n)?;
        if h.iter().any(|v| !v.is_finite()) {
            self.h_ok = false;
            self.fact_valid = false;
            return Err(QpError::InvalidData("H"));
        }
        self.h[..n * n].copy_from_slice(h);
        self.refactor()
    }

    fn refactor(&mut self) -> Result<(), QpError> {
        let n = self.n;
        self.fact_valid = false;
        self.h_ok = cholesky_upper(n, &self.h[..n * n], &mut self.l[..n * n], CHOL_REL_PIVOT);
        if !self.h_ok {
            return Err(QpError::NotPositiveDefinite);
        }
        for i in 0..n {
            self.uinv[i] = 1.0 / self.l[i * n + i];
        }
        self.j0_ok = false;
        Ok(())
    }

    /// Sets the linear term `q` (length `n`). Keeps the factorisation.
    pub fn set_linear(&mut self, q: &[f64]) -> Result<(), QpError> {
        check_len("q", q, self.n)?;
        self.q[..self.n].copy_from_slice(q);
        Ok(())
    }

    /// Mutable access to `q` for in-place updates (checked for finiteness at solve time).
    pub fn linear_mut(&mut self) -> &mut [f64] {
        &mut self.q[..self.n]
    }

    /// Sets the constraint matrix `A` (row-major `m x n`). Rows are stored sparse, so unit
    /// rows (simple bounds) and short rows cost only their nonzeros in every row operation.
    pub fn set_constraints(&mut self, a: &[f64]) -> Result<(), QpError> {
        let (n, m) = (self.n, self.m);
        check_len("A", a, m * n)?;
        if a.iter().any(|v| !v.is_finite()) {
            return Err(QpError::InvalidData("A"));
        }
        let mut k = 0;
        self.rp[0] = 0;
        for i in 0..m {
            let mut s = 0.0;
            for j in 0..n {
                let v = a[i * n + j];
                if v != 0.0 {
                    self.ci[k] = j;
                    self.cv[k] = v;
                    s += v * v;
                    k += 1;
                }
            }
            self.rp[i + 1] = k;
            self.anrm[i] = s.sqrt();
        }
        self.fact_valid = false;
        Ok(())
    }

    /// Sets the row bounds `l <= A x <= u` (length `m` each; `-inf` / `+inf` for a missing
    /// side; `l = u` makes an equality row). Keeps the factorisation.
    pub fn set_bounds(&mut self, lo: &[f64], up: &[f64]) -> Result<(), QpError> {
        check_len("lower bounds", lo, self.m)?;
        check_len("upper bounds", up, self.m)?;
        self.lo[..self.m].copy_from_slice(lo);
        self.up[..self.m].copy_from_slice(up);
        Ok(())
    }

    /// Mutable access to the lower and upper bounds for in-place updates.
    pub fn bounds_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.lo[..self.m], &mut self.up[..self.m])
    }

    /// Makes rows soft (elastic): row `i` with a finite weight `w_i > 0` is not a constraint
    /// but costs `w_i dist(a_i'x, [l_i, u_i])`, the exact L1 penalty; `w_i = +inf` keeps it
    /// hard. Length `m`.
    pub fn set_soft_weights(&mut self, w: &[f64]) -> Result<(), QpError> {
        check_len("soft weights", w, self.m)?;
        if w.iter().any(|v| v.is_nan() || *v <= 0.0) {
            return Err(QpError::InvalidData("soft weights"));
        }
        self.w[..self.m].copy_from_slice(w);
        self.fact_valid = false;
        Ok(())
    }

    /// Hot-start hint (length `m`): the next solve starts from these rows' states instead of
    /// the previous solve's. States that do not fit a row (a side with an infinite bound, a
    /// saturated state on a hard row) are ignored, dependent rows are skipped.
    pub fn set_hint(&mut self, states: &[RowState]) -> Result<(), QpError> {
        if states.len() != self.m {
            return Err(QpError::Dimension {
                what: "hint",
                expected: self.m,
                got: states.len(),
            });
        }
        self.hint[..self.m].copy_from_slice(states);
        self.hint_valid = true;
        self.fact_valid = false;
        Ok(())
    }

    /// Forgets the hint: the next solve is cold (unless a solve succeeds in between).
    pub fn clear_hint(&mut self) {
        self.hint_valid = false;
        self.fact_valid = false;
    }

    /// Row states of the last successful solve (the hint of the next one).
    pub fn row_states(&self) -> &[RowState] {
        &self.hint[..self.m]
    }

    /// Primal solution of the last solve.
    pub fn x(&self) -> &[f64] {
        &self.x[..self.n]
    }

    /// Row multipliers of the last solve, signed: `Hx + q + A'y = 0`, `y_i > 0` when the upper
    /// bound holds the row, `y_i < 0` for the lower one; `|y_i| <= w_i` for a soft row.
    pub fn y(&self) -> &[f64] {
        &self.y[..self.m]
    }

    pub fn info(&self) -> &SolveInfo {
        &self.info
    }

    // ------------------------------------------------------------------ row helpers

    #[inline]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let (s, e) = (self.rp[i], self.rp[i + 1]);
        let mut acc = 0.0;
        for (c, v) in self.ci[s..e].iter().zip(&self.cv[s..e]) {
            acc += v * x[*c];
        }
        acc
    }

    #[inline]
    fn is_soft(&self, i: usize) -> bool {
        self.w[i].is_finite()
    }

    #[inline]
    fn is_hard_eq(&self, i: usize) -> bool {
        !self.is_soft(i) && self.lo[i] == self.up[i]
    }

    /// `qeff += alpha * a_i`.
    fn qeff_add_row(&mut self, i: usize, alpha: f64) {
        let (s, e) = (self.rp[i], self.rp[i + 1]);
        for k in s..e {
            self.qeff[self.ci[k]] += alpha * self.cv[k];
        }
    }

    fn rebuild_qeff(&mut self) {
        let n = self.n;
        self.qeff[..n].copy_from_slice(&self.q[..n]);
        for i in 0..self.m {
            let yb = self.ybase[i];
            if yb != 0.0 {
                self.qeff_add_row(i, yb);
            }
        }
    }

    // ------------------------------------------------------------------ factorisation

    fn reset_factor(&mut self) {
        let n = self.n;
        self.ensure_j0();
        self.jm[..n * n].copy_from_slice(&self.j0[..n * n]);
        self.rs = false;
        for k in 0..self.nact {
            self.active[self.act_row[k]] = false;
        }
        self.nact = 0;
    }

    /// `d = J' (sgn a_i)`; returns `(|d|^2, |d_2|^2)` with `d_2 = d[nact..]`.
    fn compute_d(&mut self, i: usize, sgn: f64) -> (f64, f64) {
        let n = self.n;
        let (s, e) = (self.rp[i], self.rp[i + 1]);
        let idx = &self.ci[s..e];
        let val = &self.cv[s..e];
        let (mut dd, mut d2) = (0.0, 0.0);
        for c in 0..n {
            let col = &self.jm[c * n..c * n + n];
            let mut acc = 0.0;
            for (j, v) in idx.iter().zip(val) {
                acc += v * col[*j];
            }
            acc *= sgn;
            self.d[c] = acc;
            dd += acc * acc;
            if c >= self.nact {
                d2 += acc * acc;
            }
        }
        (dd, d2)
    }

    /// Appends the normal whose `d = J'n` is in `self.d` to the factorisation: a Householder
    /// reflection of `J_2` maps `d_2` to `|d_2| e_1`, and `R` gains the column `[d_1; |d_2|]`.
    fn add_to_factor(&mut self, d2sq: f64) {
        let n = self.n;
        let k = self.nact;
        let alpha = d2sq.sqrt();
        let dk = self.d[k];
        if n - k > 1 {
            let s = if dk >= 0.0 { 1.0 } else { -1.0 };
            let v = &mut self.v[..n - k];
            v.copy_from_slice(&self.d[k..n]);
            v[0] += s * alpha;
            let vtv = 2.0 * alpha * (alpha + dk.abs());
            let wk = &mut self.wk[..n];
            wk.fill(0.0);
            for (t, vt) in v.iter().enumerate() {
                if *vt != 0.0 {
                    axpy(*vt, &self.jm[(k + t) * n..(k + t + 1) * n], wk);
                }
            }
            let coef = 2.0 / vtv;
            for (t, vt) in v.iter().enumerate() {
                if *vt != 0.0 {
                    axpy(-coef * vt, wk, &mut self.jm[(k + t) * n..(k + t + 1) * n]);
                }
            }
            // The reflection maps d_2 to -s |d_2| e_1; make the diagonal of R positive.
            if s > 0.0 {
                for x in &mut self.jm[k * n..(k + 1) * n] {
                    *x = -*x;
                }
            }
        } else if dk < 0.0 {
            for x in &mut self.jm[k * n..(k + 1) * n] {
                *x = -*x;
            }
        }
        self.rm[k * n..k * n + k].copy_from_slice(&self.d[..k]);
        self.rm[k * n + k] = alpha;
    }

    fn push_entry(&mut self, row: usize, sgn: f64, upper: bool, mu: f64, lo: f64, hi: f64) {
        let k = self.nact;
        self.act_row[k] = row;
        self.act_sgn[k] = sgn;
        self.act_upper[k] = upper;
        self.act_mu[k] = mu;
        self.act_lo[k] = lo;
        self.act_hi[k] = hi;
        self.act_beta[k] = sgn * if upper { self.up[row] } else { self.lo[row] };
        self.active[row] = true;
        self.nact = k + 1;
    }

    /// Removes active entry `idx`: deletes column `idx` of `R`, restores the triangle with
    /// Givens rotations (applied to the matching columns of `J`).
    fn drop_entry(&mut self, idx: usize) {
        let n = self.n;
        let k = self.nact;
        self.active[self.act_row[idx]] = false;
        for c in idx..k - 1 {
            self.act_row[c] = self.act_row[c + 1];
            self.act_sgn[c] = self.act_sgn[c + 1];
            self.act_upper[c] = self.act_upper[c + 1];
            self.act_mu[c] = self.act_mu[c + 1];
            self.act_lo[c] = self.act_lo[c + 1];
            self.act_hi[c] = self.act_hi[c + 1];
            self.act_beta[c] = self.act_beta[c + 1];
            self.rm.copy_within((c + 1) * n..(c + 1) * n + c + 2, c * n);
        }
        for c in idx..k - 1 {
            let a = self.rm[c * n + c];
            let b = self.rm[c * n + c + 1];
            let rr = (a * a + b * b).sqrt();
            let (cs, sn) = (a / rr, b / rr);
            self.rm[c * n + c] = rr;
            self.rm[c * n + c + 1] = 0.0;
            for cc in c + 1..k - 1 {
                let x0 = self.rm[cc * n + c];
                let x1 = self.rm[cc * n + c + 1];
                self.rm[cc * n + c] = cs * x0 + sn * x1;
                self.rm[cc * n + c + 1] = -sn * x0 + cs * x1;
            }
            let (left, right) = self.jm.split_at_mut((c + 1) * n);
            let j0 = &mut left[c * n..];
            let j1 = &mut right[..n];
            for (p, q) in j0.iter_mut().zip(j1.iter_mut()) {
                let (x0, x1) = (*p, *q);
                *p = cs * x0 + sn * x1;
                *q = -sn * x0 + cs * x1;
            }
        }
        self.nact = k - 1;
    }

    /// `r = R^{-1} d_1` (back substitution).
    fn solve_r(&mut self) {
        let n = self.n;
        let k = self.nact;
        self.r[..k].copy_from_slice(&self.d[..k]);
        for j in (0..k).rev() {
            let rj = self.r[j] / self.rm[j * n + j];
            self.r[j] = rj;
            let col = &self.rm[j * n..j * n + j];
            for (ri, c) in self.r[..j].iter_mut().zip(col) {
                *ri -= c * rj;
            }
        }
    }

    /// Solution of the equality-constrained problem on the active set with `qeff`:
    /// `x = J_1 y - J_2 J_2' qeff`, `mu = R^{-1} (-J_1' qeff - y)`, `R' y = beta`.
    fn eqp(&mut self) {
        self.dirty = false;
        let n = self.n;
        let k = self.nact;
        // c = J' qeff into wk.
        for c in 0..n {
            self.wk[c] = dot(&self.jm[c * n..(c + 1) * n], &self.qeff[..n]);
        }
        // y into v: forward substitution with R'.
        for i in 0..k {
            let s = self.act_beta[i] - dot(&self.rm[i * n..i * n + i], &self.v[..i]);
            self.v[i] = s / self.rm[i * n + i];
        }
        let x = &mut self.x[..n];
        x.fill(0.0);
        for c in 0..n {
            let coef = if c < k { self.v[c] } else { -self.wk[c] };
            if coef != 0.0 {
                axpy(coef, &self.jm[c * n..(c + 1) * n], x);
            }
        }
        // mu = R^{-1}(-c_1 - y).
        for i in 0..k {
            self.act_mu[i] = -self.wk[i] - self.v[i];
        }
        for j in (0..k).rev() {
            let mj = self.act_mu[j] / self.rm[j * n + j];
            self.act_mu[j] = mj;
            axpy(-mj, &self.rm[j * n..j * n + j], &mut self.act_mu[..j]);
        }
    }

    // ------------------------------------------------------------------ iteration

    /// Iteration budget of the current form: the range-space form is for hot starts that
    /// need few changes and gets [`Settings::range_space_changes`] of them (default `2n + 10`)
    /// before handing over to the `J` form.
    fn iter_budget(&self) -> usize {
        if self.rs {
            let changes = self.settings.range_space_changes.unwrap_or(2 * self.n + 10);
            self.max_iter().min(self.iter_base + changes)
        } else {
            self.iter_base + self.max_iter()
        }
    }

    fn max_iter(&self) -> usize {
        if self.settings.max_iter > 0 {
            self.settings.max_iter
        } else {
            (4 * (self.n + self.m)).max(50)
        }
    }

    /// Addition threshold for a violation `v` of a row with bound `b`.
    #[inline]
    fn add_thresh(&self, b: f64) -> f64 {
        0.25 * self.settings.tol * (1.0 + b.abs())
    }

    /// Most violated inactive row (hard sides, soft rows from their current state), scored by
    /// violation over row norm, smallest index on ties. Returns `(row, sgn, upper, cap)`.
    fn scan(&mut self) -> Option<(usize, f64, bool, f64)> {
        let (n, m) = (self.n, self.m);
        let x = &self.x[..n];
        let (ci, cv) = (&self.ci, &self.cv);
        let thr = 0.25 * self.settings.tol;
        let mut best: Option<(usize, f64, bool, f64)> = None;
        let mut best_score = 0.0;
        let rows = self.rp[..=m]
            .windows(2)
            .zip(&self.lo[..m])
            .zip(&self.up[..m])
            .zip(&self.anrm[..m])
            .zip(&self.active[..m])
            .zip(&self.ybase[..m])
            .zip(&self.w[..m])
            .zip(self.ax[..m].iter_mut())
            .enumerate();
        for (i, (((((((rp, &l), &u), &an), &act), &yb), &w), axi)) in rows {
            if an == 0.0 || (l == f64::NEG_INFINITY && u == f64::INFINITY) {
                continue;
            }
            let mut s = 0.0;
            for (c, v) in ci[rp[0]..rp[1]].iter().zip(&cv[rp[0]..rp[1]]) {
                s += v * x[*c];
            }
            *axi = s;
            if act {
                continue;
            }
            let soft = w != f64::INFINITY;
            // Candidate: (violation, sgn, upper, bound).
            let (viol, sgn, upper, b) = if soft && yb > 0.0 {
                (u - s, -1.0, true, u)
            } else if soft && yb < 0.0 {
                (s - l, 1.0, false, l)
            } else if s - u >= l - s {
                (s - u, 1.0, true, u)
            } else {
                (l - s, -1.0, false, l)
            };
            if viol > thr * (1.0 + b.abs()) {
                let score = viol / an;
                if score > best_score {
                    best_score = score;
                    best = Some((i, sgn, upper, if soft { w } else { f64::INFINITY }));
                }
            }
        }
        best
    }

    /// Goldfarb-Idnani step sequence making row `p` (normal `sgn a_p`, bound side `upper`,
    /// multiplier cap `cap`) active or saturated. Partial steps drop blocking entries.
    fn step_row(&mut self, p: usize, sgn: f64, upper: bool, cap: f64, eq_phase: bool) -> Step {
        let n = self.n;
        let beta = sgn * if upper { self.up[p] } else { self.lo[p] };
        let maxit = self.iter_budget();
        // The range-space form measures |w| after a normal-equations projection: a coarser
        // dependence threshold (|w| <= 1e-6 |m|) keeps it away from ill-conditioned R.
        let dep2 = if self.rs {
            RS_DEP2.max(self.settings.dep_tol * self.settings.dep_tol)
        } else {
            self.settings.dep_tol * self.settings.dep_tol
        };
        let rtol = self.settings.ratio_tol * self.anrm[p];
        let mut lam = 0.0;
        let mut first = true;
        loop {
            let (dd, d2) = if self.rs {
                self.rs_direction(p, sgn)
            } else {
                self.compute_d(p, sgn)
            };
            // With n rows active every normal is in their span (exactly so in the J form).
            let dependent = d2 <= dep2 * dd || self.nact >= n;
            let viol = sgn * self.row_dot(p, &self.x[..n]) - beta;
            if first && eq_phase && dependent && viol.abs() <= self.add_thresh(beta) {
                return Step::Skipped;
            }
            first = false;
            if self.iter >= maxit {
                return Step::IterationLimit;
            }
            self.iter += 1;
            let k = self.nact;
            if !self.rs {
                self.solve_r();
            }
            // Partial (dual) step length over the active multipliers' bounds.
            let mut t1 = f64::INFINITY;
            let mut kb = usize::MAX;
            let mut kb_hi = false;
            for idx in 0..k {
                let rk = self.r[idx];
                if rk.abs() * self.anrm[self.act_row[idx]] <= rtol {
                    continue;
                }
                let t = if rk > 0.0 && self.act_lo[idx].is_finite() {
                    (self.act_mu[idx] - self.act_lo[idx]).max(0.0) / rk
                } else if rk < 0.0 && self.act_hi[idx].is_finite() {
                    (self.act_hi[idx] - self.act_mu[idx]).max(0.0) / -rk
                } else {
                    continue;
                };
                if t < t1 {
                    t1 = t;
                    kb = idx;
                    kb_hi = rk < 0.0;
                }
            }
            let t2 = if dependent {
                f64::INFINITY
            } else {
                viol.max(0.0) / d2
            };
            let t3 = cap - lam;
            if t1 == f64::INFINITY && t2 == f64::INFINITY && t3 == f64::INFINITY {
                return Step::Infeasible;
            }
            let t = t1.min(t2).min(t3);
            self.dirty = true;
            if !dependent && t > 0.0 {
                // z = J_2 d_2 (the range-space form has it already); x -= t z.
                if !self.rs {
                    let z = &mut self.z[..n];
                    z.fill(0.0);
                    for c in k..n {
                        let dc = self.d[c];
                        if dc != 0.0 {
                            axpy(dc, &self.jm[c * n..(c + 1) * n], z);
                        }
                    }
                }
                axpy(-t, &self.z[..n], &mut self.x[..n]);
            }
            if t > 0.0 {
                for idx in 0..k {
                    self.act_mu[idx] -= t * self.r[idx];
                }
            }
            lam += t;
            if t2 <= t1 && t2 <= t3 {
                if self.rs {
                    self.rs_add(d2);
                } else {
                    self.add_to_factor(d2);
                }
                let (lo, hi) = if self.is_hard_eq(p) {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (0.0, cap)
                };
                self.push_entry(p, sgn, upper, lam, lo, hi);
                return Step::Added;
            }
            if t3 <= t1 {
                self.ybase[p] += sgn * cap;
                self.qeff_add_row(p, sgn * cap);
                return Step::Saturated;
            }
            // Partial step: entry kb leaves the active set at a bound of its multiplier.
            let row = self.act_row[kb];
            if kb_hi {
                let delta = self.act_sgn[kb] * self.act_hi[kb];
                self.ybase[row] += delta;
                self.qeff_add_row(row, delta);
            }
            self.drop_any(kb);
        }
    }

    /// Checks a Farkas certificate from the last `step_row` that returned `Infeasible`:
    /// `n_p - sum r_k n_k ~ 0` and `beta_p - sum r_k beta_k < 0`.
    fn certify_infeasible(&mut self, p: usize, sgn: f64, upper: bool) -> bool {
        let n = self.n;
        let beta_p = sgn * if upper { self.up[p] } else { self.lo[p] };
        let g = &mut self.wk[..n];
        g.fill(0.0);
        let mut scale = self.anrm[p];
        let mut gap = beta_p;
        let mut gscale = 1.0 + beta_p.abs();
        let (s, e) = (self.rp[p], self.rp[p + 1]);
        for t in s..e {
            g[self.ci[t]] += sgn * self.cv[t];
        }
        for k in 0..self.nact {
            let row = self.act_row[k];
            let rk = if self.w[row].is_finite() {
                0.0
            } else {
                self.r[k]
            };
            if rk == 0.0 {
                continue;
            }
            let coef = -rk * self.act_sgn[k];
            let (s, e) = (self.rp[row], self.rp[row + 1]);
            for t in s..e {
                g[self.ci[t]] += coef * self.cv[t];
            }
            scale += rk.abs() * self.anrm[row];
            gap -= rk * self.act_beta[k];
            gscale += (rk * self.act_beta[k]).abs();
        }
        let res = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        res <= 1e-8 * scale && gap < -self.settings.tol * gscale
    }

    /// Hot-start repair: drops the entry whose multiplier is furthest outside its bounds
    /// (beyond a tolerance), moving a soft row past its cap into its saturated state.
    /// Returns whether an entry was dropped.
    fn dual_fix(&mut self) -> bool {
        let Some((which, hi)) = self.worst_multiplier() else {
            return false;
        };
        if hi {
            let row = self.act_row[which];
            let delta = self.act_sgn[which] * self.act_hi[which];
            self.ybase[row] += delta;
            self.qeff_add_row(row, delta);
        }
        self.drop_any(which);
        true
    }

    /// `out = L^{-1} (sgn a_i)`: forward substitution with `U' = L` from the row's first
    /// nonzero (cheaper here than a gather from `L^{-T}`, which would need `n^3/6` to form).
    fn l_solve_row(&self, i: usize, sgn: f64, out: &mut [f64]) {
        let n = self.n;
        out[..n].fill(0.0);
        let (s, e) = (self.rp[i], self.rp[i + 1]);
        let mut first = n;
        for t in s..e {
            out[self.ci[t]] = sgn * self.cv[t];
            first = first.min(self.ci[t]);
        }
        forward_upper_t(n, &self.l[..n * n], &self.uinv[..n], &mut out[..n], first);
    }

    fn ensure_j0(&mut self) {
        if !self.j0_ok {
            let n = self.n;
            upper_inverse(n, &self.l[..n * n], &mut self.j0[..n * n]);
            self.j0_ok = true;
        }
    }

    /// Range-space hot start for a new factorisation (H or the set changed): `M = L^{-1} N` for
    /// the hinted set, `R` from the Cholesky factor of `M'M` built column by column (a column
    /// whose new pivot is below `1e-6 |m|` is skipped as dependent), the equality-constrained
    /// minimiser `u = -L^{-1}q - M mu`, `R'R mu = -(M'L^{-1}q + beta)`, `x = L^{-T} u`,
    /// and multiplier repairs by dropping (Givens on `R` only). About a third of the cost of
    /// building `J`; the iteration then continues in this form (`rs_direction`, `rs_add`).
    /// If the final check fails, `run` rebuilds `J` from the same hint and continues there.
    fn range_space_start(&mut self) -> Result<(), Status> {
        let (n, m) = (self.n, self.m);
        for k in 0..self.nact {
            self.active[self.act_row[k]] = false;
        }
        self.nact = 0;
        self.set_ybase_from_hint();
        let dep2 = RS_DEP2.max(self.settings.dep_tol * self.settings.dep_tol);
        let mut col = std::mem::take(&mut self.d);
        for pass in 0..2 {
            for i in 0..m {
                if self.anrm[i] == 0.0 || self.nact == n {
                    continue;
                }
                let eq = self.is_hard_eq(i);
                let (sgn, upper) = match (pass, eq, self.hint[i]) {
                    (0, true, _) => (1.0, true),
                    (1, false, RowState::AtUpper) if self.up[i].is_finite() => (1.0, true),
                    (1, false, RowState::AtLower) if self.lo[i].is_finite() => (-1.0, false),
                    _ => continue,
                };
                self.l_solve_row(i, sgn, &mut col);
                let k = self.nact;
                // c = M'm, then R' d1 = c in place.
                let mm = dot(&col[..n], &col[..n]);
                for j in 0..k {
                    self.r[j] = dot(&self.mw[j * n..(j + 1) * n], &col[..n]);
                }
                let mut d1sq = 0.0;
                for j in 0..k {
                    let v = (self.r[j] - dot(&self.rm[j * n..j * n + j], &self.r[..j]))
                        / self.rm[j * n + j];
                    self.r[j] = v;
                    d1sq += v * v;
                }
                let rho2 = mm - d1sq;
                if rho2.is_nan() || rho2 <= dep2 * mm {
                    continue;
                }
                self.mw[k * n..(k + 1) * n].copy_from_slice(&col[..n]);
                self.rm[k * n..k * n + k].copy_from_slice(&self.r[..k]);
                self.rm[k * n + k] = rho2.sqrt();
                let (lo, hi) = if eq {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (0.0, self.w[i])
                };
                self.push_entry(i, sgn, upper, 0.0, lo, hi);
            }
        }
        self.d = col;
        self.rs = true;
        self.info.range_space = true;
        self.rebuild_qeff();
        self.range_space_eqp();
        let maxit = self.iter_budget();
        while self.dual_fix() {
            if self.iter >= maxit {
                return Err(Status::IterationLimit);
            }
            self.iter += 1;
            self.range_space_eqp();
        }
        Ok(())
    }

    /// Range-space step data for the entering normal `n = sgn a_p`: `m = L^{-1} n` (in `d`),
    /// `d_1 = R^{-T} M'm` (in `v`), `r = R^{-1} d_1`, the residual `w = m - M r` and the
    /// primal direction `z = L^{-T} w`. Returns `(|m|^2, |w|^2)`; `|w|` is computed from `w`
    /// itself, not by subtraction, so dependence is detected as in the `J` form.
    fn rs_direction(&mut self, p: usize, sgn: f64) -> (f64, f64) {
        let n = self.n;
        let k = self.nact;
        let mut col = std::mem::take(&mut self.d);
        self.l_solve_row(p, sgn, &mut col);
        self.d = col;
        let mm = dot(&self.d[..n], &self.d[..n]);
        for j in 0..k {
            self.v[j] = dot(&self.mw[j * n..(j + 1) * n], &self.d[..n]);
        }
        for j in 0..k {
            let v =
                (self.v[j] - dot(&self.rm[j * n..j * n + j], &self.v[..j])) / self.rm[j * n + j];
            self.v[j] = v;
        }
        self.r[..k].copy_from_slice(&self.v[..k]);
        for j in (0..k).rev() {
            let rj = self.r[j] / self.rm[j * n + j];
            self.r[j] = rj;
            axpy(-rj, &self.rm[j * n..j * n + j], &mut self.r[..j]);
        }
        self.wk2[..n].copy_from_slice(&self.d[..n]);
        for j in 0..k {
            axpy(-self.r[j], &self.mw[j * n..(j + 1) * n], &mut self.wk2[..n]);
        }
        let ww = dot(&self.wk2[..n], &self.wk2[..n]);
        backward_upper(
            n,
            &self.l[..n * n],
            &self.uinv[..n],
            &self.wk2[..n],
            &mut self.z[..n],
        );
        (mm, ww)
    }

    /// Appends the entering normal of the last `rs_direction` to the range-space form.
    fn rs_add(&mut self, wwsq: f64) {
        let n = self.n;
        let k = self.nact;
        self.mw[k * n..(k + 1) * n].copy_from_slice(&self.d[..n]);
        self.rm[k * n..k * n + k].copy_from_slice(&self.v[..k]);
        self.rm[k * n + k] = wwsq.sqrt();
    }

    /// Equality-constrained minimiser in the range-space representation (see
    /// [`Self::range_space_start`]); writes `x` and the active multipliers.
    fn range_space_eqp(&mut self) {
        let n = self.n;
        let k = self.nact;
        // v = L^{-1} qeff into wk.
        self.wk[..n].copy_from_slice(&self.qeff[..n]);
        forward_upper_t(n, &self.l[..n * n], &self.uinv[..n], &mut self.wk[..n], 0);
        // rhs = -(M'v + beta); R'R mu = rhs.
        for j in 0..k {
            self.act_mu[j] = -(dot(&self.mw[j * n..(j + 1) * n], &self.wk[..n]) + self.act_beta[j]);
        }
        for j in 0..k {
            let v = (self.act_mu[j] - dot(&self.rm[j * n..j * n + j], &self.act_mu[..j]))
                / self.rm[j * n + j];
            self.act_mu[j] = v;
        }
        for j in (0..k).rev() {
            let mj = self.act_mu[j] / self.rm[j * n + j];
            self.act_mu[j] = mj;
            axpy(-mj, &self.rm[j * n..j * n + j], &mut self.act_mu[..j]);
        }
        // u = -v - M mu (in wk), x = L^{-T} u.
        for v in &mut self.wk[..n] {
            *v = -*v;
        }
        for j in 0..k {
            axpy(
                -self.act_mu[j],
                &self.mw[j * n..(j + 1) * n],
                &mut self.wk[..n],
            );
        }
        backward_upper(
            n,
            &self.l[..n * n],
            &self.uinv[..n],
            &self.wk[..n],
            &mut self.x[..n],
        );
        self.dirty = false;
    }

    /// Entry whose multiplier is furthest outside its bounds beyond a tolerance, and whether
    /// it is above its upper bound.
    fn worst_multiplier(&self) -> Option<(usize, bool)> {
        let k = self.nact;
        let mumax = norm_inf(&self.act_mu[..k]);
        let mut worst = 0.1 * self.settings.tol * (1.0 + mumax);
        let mut out = None;
        for idx in 0..k {
            let mu = self.act_mu[idx];
            let below = self.act_lo[idx] - mu;
            let above = mu - self.act_hi[idx];
            if below > worst {
                worst = below;
                out = Some((idx, false));
            }
            if above > worst {
                worst = above;
                out = Some((idx, true));
            }
        }
        out
    }

    /// Removes entry `idx` from the range-space representation: column of `M` and of `R`,
    /// Givens rotations on `R` only.
    fn drop_entry_range_space(&mut self, idx: usize) {
        let n = self.n;
        let k = self.nact;
        self.active[self.act_row[idx]] = false;
        for c in idx..k - 1 {
            self.act_row[c] = self.act_row[c + 1];
            self.act_sgn[c] = self.act_sgn[c + 1];
            self.act_upper[c] = self.act_upper[c + 1];
            self.act_mu[c] = self.act_mu[c + 1];
            self.act_lo[c] = self.act_lo[c + 1];
            self.act_hi[c] = self.act_hi[c + 1];
            self.act_beta[c] = self.act_beta[c + 1];
            self.rm.copy_within((c + 1) * n..(c + 1) * n + c + 2, c * n);
            self.mw.copy_within((c + 1) * n..(c + 2) * n, c * n);
        }
        for c in idx..k - 1 {
            let a = self.rm[c * n + c];
            let b = self.rm[c * n + c + 1];
            let rr = (a * a + b * b).sqrt();
            let (cs, sn) = (a / rr, b / rr);
            self.rm[c * n + c] = rr;
            self.rm[c * n + c + 1] = 0.0;
            for cc in c + 1..k - 1 {
                let x0 = self.rm[cc * n + c];
                let x1 = self.rm[cc * n + c + 1];
                self.rm[cc * n + c] = cs * x0 + sn * x1;
                self.rm[cc * n + c + 1] = -sn * x0 + cs * x1;
            }
        }
        self.nact = k - 1;
    }

    fn set_ybase_from_hint(&mut self) {
        for i in 0..self.m {
            self.ybase[i] = 0.0;
            if self.is_soft(i) {
                match self.hint[i] {
                    RowState::AboveUpper if self.up[i].is_finite() => self.ybase[i] = self.w[i],
                    RowState::BelowLower if self.lo[i].is_finite() => self.ybase[i] = -self.w[i],
                    _ => {}
                }
            }
        }
    }

    fn cold_start(&mut self) -> Result<(), Status> {
        self.reset_factor();
        self.ybase[..self.m].fill(0.0);
        self.rebuild_qeff();
        self.eqp();
        for i in 0..self.m {
            if !self.is_hard_eq(i) || self.anrm[i] == 0.0 {
                continue;
            }
            let s = self.row_dot(i, &self.x[..self.n]);
            let sgn = if s >= self.lo[i] { 1.0 } else { -1.0 };
            match self.step_row(i, sgn, true, f64::INFINITY, true) {
                Step::Added | Step::Skipped | Step::Saturated => {}
                Step::Infeasible => {
                    return Err(if self.certify_infeasible(i, sgn, true) {
                        Status::Infeasible
                    } else {
                        Status::NumericalFailure
                    });
                }
                Step::IterationLimit => return Err(Status::IterationLimit),
            }
        }
        Ok(())
    }

    fn hot_start(&mut self) -> Result<(), Status> {
        let m = self.m;
        if self.fact_valid {
            // The previous final active set with the same H and A: only the bounds changed.
            // Row kinds must be unchanged (an equality stays one, the held bound is finite).
            for k in 0..self.nact {
                let row = self.act_row[k];
                let b = if self.act_upper[k] {
                    self.up[row]
                } else {
                    self.lo[row]
                };
                let eq_now = self.is_hard_eq(row);
                let eq_then = self.act_lo[k] == f64::NEG_INFINITY;
                if !b.is_finite() || eq_now != eq_then {
                    self.fact_valid = false;
                    break;
                }
                self.act_beta[k] = self.act_sgn[k] * b;
            }
        }
        if self.fact_valid {
            self.info.factor_reused = true;
        } else {
            self.reset_factor();
            let dep2 = self.settings.dep_tol * self.settings.dep_tol;
            self.set_ybase_from_hint();
            // Equalities first, then the hinted active sides; dependent rows are skipped.
            for pass in 0..2 {
                for i in 0..m {
                    if self.anrm[i] == 0.0 || self.nact == self.n {
                        continue;
                    }
                    let eq = self.is_hard_eq(i);
                    let (sgn, upper) = match (pass, eq, self.hint[i]) {
                        (0, true, _) => (1.0, true),
                        (1, false, RowState::AtUpper) if self.up[i].is_finite() => (1.0, true),
                        (1, false, RowState::AtLower) if self.lo[i].is_finite() => (-1.0, false),
                        _ => continue,
                    };
                    let (dd, d2) = self.compute_d(i, sgn);
                    if d2 <= dep2 * dd {
                        continue;
                    }
                    self.add_to_factor(d2);
                    let (lo, hi) = if eq {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    } else {
                        (0.0, self.w[i])
                    };
                    self.push_entry(i, sgn, upper, 0.0, lo, hi);
                }
            }
        }
        self.rebuild_qeff();
        self.eqp();
        let maxit = self.iter_budget();
        while self.dual_fix() {
            if self.iter >= maxit {
                return Err(Status::IterationLimit);
            }
            self.iter += 1;
            self.eqp();
        }
        Ok(())
    }

    /// Solves from the hint when there is one and hot starts are on, cold otherwise.
    pub fn solve(&mut self) -> Status {
        let hot = self.settings.hot_start && self.hint_valid;
        self.solve_impl(hot)
    }

    /// Solves from scratch (Goldfarb-Idnani from the unconstrained minimum), ignoring any hint.
    pub fn solve_cold(&mut self) -> Status {
        self.solve_impl(false)
    }

    fn solve_impl(&mut self, hot: bool) -> Status {
        self.info = SolveInfo {
            hot_started: hot,
            ..SolveInfo::default()
        };
        self.iter = 0;
        self.iter_base = 0;
        let status = self.run(hot);
        self.info.status = status;
        self.info.iterations = self.iter;
        self.info.active = self.nact;
        self.info.range_space = self.rs;
        if status == Status::Solved {
            for i in 0..self.m {
                self.hint[i] = if self.ybase[i] > 0.0 && !self.active[i] {
                    RowState::AboveUpper
                } else if self.ybase[i] < 0.0 && !self.active[i] {
                    RowState::BelowLower
                } else {
                    RowState::Inactive
                };
            }
            for k in 0..self.nact {
                let row = self.act_row[k];
                let upper = if self.is_hard_eq(row) {
                    self.y[row] >= 0.0
                } else {
                    self.act_upper[k]
                };
                self.hint[row] = if upper {
                    RowState::AtUpper
                } else {
                    RowState::AtLower
                };
            }
            self.hint_valid = true;
            // The range-space form leaves no J to reuse.
            self.fact_valid = !self.rs;
        } else {
            self.fact_valid = false;
        }
        status
    }

    fn run(&mut self, hot: bool) -> Status {
        let (n, m) = (self.n, self.m);
        if !self.h_ok {
            return Status::NumericalFailure;
        }
        if self.q[..n].iter().any(|v| !v.is_finite()) {
            return Status::NumericalFailure;
        }
        let thr = 0.25 * self.settings.tol;
        let rows = self.lo[..m]
            .iter()
            .zip(&self.up[..m])
            .zip(&self.w[..m])
            .zip(&self.anrm[..m]);
        for (((&l, &u), &w), &an) in rows {
            if l.is_nan() || u.is_nan() || l == f64::INFINITY || u == f64::NEG_INFINITY {
                return Status::NumericalFailure;
            }
            if l > u {
                // Infeasible as a hard row; meaningless as a soft one.
                return if w == f64::INFINITY {
                    Status::Infeasible
                } else {
                    Status::NumericalFailure
                };
            }
            if an == 0.0
                && w == f64::INFINITY
                && (l > thr * (1.0 + l.abs()) || u < -thr * (1.0 + u.abs()))
            {
                return Status::Infeasible;
            }
        }
        let start = if hot && !self.fact_valid && self.settings.range_space_hot {
            self.range_space_start()
        } else if hot {
            self.hot_start()
        } else {
            self.cold_start()
        };
        let mut st = match start {
            Ok(()) => self.iterate(),
            Err(s) => s,
        };
        if (st == Status::NumericalFailure || st == Status::IterationLimit) && self.rs {
            // The range-space form could not certify (or needs many changes, where J is
            // cheaper and more robust): rebuild J from the same hint, with a fresh budget.
            self.iter_base = self.iter;
            st = match self.hot_start() {
                Ok(()) => self.iterate(),
                Err(s) => s,
            };
        }
        st
    }

    /// Goldfarb-Idnani iterations from the current dual-feasible point until a terminal status.
    fn iterate(&mut self) -> Status {
        let mut polish = 0;
        loop {
            match self.scan() {
                Some((p, sgn, upper, cap)) => match self.step_row(p, sgn, upper, cap, false) {
                    Step::Added | Step::Saturated | Step::Skipped => {}
                    Step::Infeasible => {
                        return if self.certify_infeasible(p, sgn, upper) {
                            Status::Infeasible
                        } else {
                            Status::NumericalFailure
                        };
                    }
                    Step::IterationLimit => return Status::IterationLimit,
                },
                None => {
                    if self.dirty && polish < MAX_POLISH {
                        // Polish: recompute x and the multipliers from the factorisation (no
                        // accumulated step error), repair the rare multiplier pushed out of its
                        // bounds by that, and scan again with the polished x.
                        polish += 1;
                        self.eqp_any();
                        if self.dual_fix() {
                            self.iter += 1;
                            self.eqp_any();
                        }
                        continue;
                    }
                    // x is the factorisation's own and `ax` (from the scan just made) matches it.
                    let kkt = self.kkt();
                    self.info.kkt = kkt;
                    return if kkt.max() <= self.settings.tol {
                        Status::Solved
                    } else {
                        Status::NumericalFailure
                    };
                }
            }
        }
    }

    fn eqp_any(&mut self) {
        if self.rs {
            self.range_space_eqp();
        } else {
            self.eqp();
        }
    }

    fn drop_any(&mut self, idx: usize) {
        if self.rs {
            self.drop_entry_range_space(idx);
        } else {
            self.drop_entry(idx);
        }
    }

    /// Multipliers `y` from the active set, the objective and the scaled KKT residuals,
    /// recomputed from the data.
    fn kkt(&mut self) -> KktResiduals {
        let (n, m) = (self.n, self.m);
        self.y[..m].copy_from_slice(&self.ybase[..m]);
        for k in 0..self.nact {
            self.y[self.act_row[k]] += self.act_sgn[k] * self.act_mu[k];
        }
        // g = Hx + q + A'y; wk = Hx, wk2 = A'y.
        // Hx from the lower triangle: row i gives (Hx)_i's part j <= i and, transposed, the
        // parts i of (Hx)_j for j < i.
        self.wk[..n].fill(0.0);
        for i in 0..n {
            let row = &self.h[i * n..i * n + i];
            let xi = self.x[i];
            self.wk[i] += dot(row, &self.x[..i]) + self.h[i * n + i] * xi;
            axpy(xi, row, &mut self.wk[..i]);
        }
        self.wk2[..n].fill(0.0);
        let mut pen = 0.0;
        let ymax = norm_inf(&self.y[..m]);
        let (mut primal, mut dual, mut comp) = (0.0f64, 0.0f64, 0.0f64);
        // A'y over the rows with a nonzero multiplier (active or saturated).
        for (rp, &yi) in self.rp[..=m].windows(2).zip(&self.y[..m]) {
            if yi != 0.0 {
                for t in rp[0]..rp[1] {
                    self.wk2[self.ci[t]] += yi * self.cv[t];
                }
            }
        }
        let rows = self.rp[..=m]
            .windows(2)
            .zip(&self.lo[..m])
            .zip(&self.up[..m])
            .zip(&self.w[..m])
            .zip(&self.y[..m])
            .zip(&self.ax[..m]);
        for (((((rp, &l), &u), &w), &yi), &ax) in rows {
            if rp[0] == rp[1] || (l == f64::NEG_INFINITY && u == f64::INFINITY) {
                continue;
            }
            let over = if ax > u { ax - u } else { 0.0 };
            let under = if ax < l { l - ax } else { 0.0 };
            let soft = w != f64::INFINITY;
            if yi == 0.0 && over == 0.0 && under == 0.0 {
                // Inactive and satisfied: nothing to check.
                continue;
            }
            let su = 1.0 + if u.is_finite() { u.abs() } else { 0.0 };
            let sl = 1.0 + if l.is_finite() { l.abs() } else { 0.0 };
            if yi == 0.0 {
                // Inactive row violated: a primal error, or for a soft row a zero multiplier
                // while the penalty is paid (complementarity of the penalty).
                if soft {
                    pen += w * (over + under);
                    let sc = 1.0 + ymax.max(w);
                    comp = comp.max(w * (over / su + under / sl) / sc);
                } else {
                    primal = primal.max(over / su + under / sl);
                }
                continue;
            }
            let (yp, yn) = (yi.max(0.0), (-yi).max(0.0));
            if soft {
                pen += w * (over + under);
                let sc = 1.0 + ymax.max(w);
                dual = dual.max((yi.abs() - w).max(0.0) / sc);
                if (yp > 0.0 && !u.is_finite()) || (yn > 0.0 && !l.is_finite()) {
                    dual = dual.max(yi.abs() / sc);
                }
                let c1 = if u.is_finite() {
                    (yp * (u - ax).max(0.0)).max((w - yp) * over) / (sc * su)
                } else {
                    0.0
                };
                let c2 = if l.is_finite() {
                    (yn * (ax - l).max(0.0)).max((w - yn) * under) / (sc * sl)
                } else {
                    0.0
                };
                comp = comp.max(c1).max(c2);
            } else {
                primal = primal.max(over / su).max(under / sl);
                let sc = 1.0 + ymax;
                if (yp > 0.0 && !u.is_finite()) || (yn > 0.0 && !l.is_finite()) {
                    dual = dual.max(yi.abs() / sc);
                }
                if u.is_finite() {
                    comp = comp.max(yp * (u - ax).max(0.0) / (sc * su));
                }
                if l.is_finite() {
                    comp = comp.max(yn * (ax - l).max(0.0) / (sc * sl));
                }
            }
        }
        let hxn = norm_inf(&self.wk[..n]);
        let qn = norm_inf(&self.q[..n]);
        let atyn = norm_inf(&self.wk2[..n]);
        let mut gmax = 0.0f64;
        let mut obj = pen;
        for i in 0..n {
            let g = self.wk[i] + self.q[i] + self.wk2[i];
            gmax = gmax.max(g.abs());
            obj += self.x[i] * (0.5 * self.wk[i] + self.q[i]);
        }
        self.info.objective = obj;
        KktResiduals {
            stationarity: gmax / (1.0 + hxn.max(qn).max(atyn)),
            primal,
            dual,
            complementarity: comp,
        }
    }
}
