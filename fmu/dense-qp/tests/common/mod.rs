//! Shared test support: a plain QP description, the Clarabel reference (explicit slack
//! formulation for soft rows), an independent KKT check, random and MPC-like generators.
#![allow(dead_code)]
// Dense matrix code reads better with index loops.
#![allow(clippy::needless_range_loop)]

pub mod mpc;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use dense_qp::DenseQp;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

pub const INF: f64 = f64::INFINITY;

/// `min 1/2 x'Hx + q'x + sum_soft w dist(a'x, [l, u])  s.t.  l <= A x <= u` (hard rows).
#[derive(Clone, Debug)]
pub struct Qp {
    pub n: usize,
    pub m: usize,
    /// Row-major, symmetric.
    pub h: Vec<f64>,
    pub q: Vec<f64>,
    /// Row-major `m x n`.
    pub a: Vec<f64>,
    pub lo: Vec<f64>,
    pub up: Vec<f64>,
    /// `INF` for hard rows.
    pub w: Vec<f64>,
}

impl Qp {
    pub fn has_soft(&self) -> bool {
        self.w.iter().any(|w| w.is_finite())
    }

    /// Loads everything into `s` (sized `n x m`).
    pub fn load(&self, s: &mut DenseQp) {
        s.resize(self.n, self.m).unwrap();
        s.set_hessian(&self.h).unwrap();
        s.set_constraints(&self.a).unwrap();
        s.set_linear(&self.q).unwrap();
        s.set_bounds(&self.lo, &self.up).unwrap();
        s.set_soft_weights(&self.w).unwrap();
    }

    pub fn row(&self, i: usize) -> &[f64] {
        &self.a[i * self.n..(i + 1) * self.n]
    }

    pub fn objective(&self, x: &[f64]) -> f64 {
        let n = self.n;
        let mut f = 0.0;
        for i in 0..n {
            let hx: f64 = (0..n).map(|j| self.h[i * n + j] * x[j]).sum();
            f += x[i] * (0.5 * hx + self.q[i]);
        }
        for i in 0..self.m {
            if self.w[i].is_finite() {
                let ax = dotv(self.row(i), x);
                f += self.w[i] * ((ax - self.up[i]).max(0.0) + (self.lo[i] - ax).max(0.0));
            }
        }
        f
    }

    /// Largest hard-row violation (absolute).
    pub fn max_violation(&self, x: &[f64]) -> f64 {
        let mut v: f64 = 0.0;
        for i in 0..self.m {
            if !self.w[i].is_finite() {
                let ax = dotv(self.row(i), x);
                v = v.max(ax - self.up[i]).max(self.lo[i] - ax);
            }
        }
        v
    }
}

pub fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Independent KKT residual (the same scaled measures as the crate documents, written anew):
/// returns the largest of stationarity, primal, dual and complementarity.
pub fn kkt_residual(p: &Qp, x: &[f64], y: &[f64]) -> f64 {
    let n = p.n;
    let ymax = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut g = vec![0.0; n];
    let mut hx = vec![0.0; n];
    let mut aty = vec![0.0; n];
    for i in 0..n {
        hx[i] = (0..n).map(|j| p.h[i * n + j] * x[j]).sum();
    }
    for i in 0..p.m {
        for j in 0..n {
            aty[j] += p.a[i * n + j] * y[i];
        }
    }
    let inf = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for j in 0..n {
        g[j] = hx[j] + p.q[j] + aty[j];
    }
    let mut res = inf(&g) / (1.0 + inf(&hx).max(inf(&p.q)).max(inf(&aty)));
    for i in 0..p.m {
        let ax = dotv(p.row(i), x);
        let (l, u, yi) = (p.lo[i], p.up[i], y[i]);
        let su = 1.0 + if u.is_finite() { u.abs() } else { 0.0 };
        let sl = 1.0 + if l.is_finite() { l.abs() } else { 0.0 };
        let (yp, yn) = (yi.max(0.0), (-yi).max(0.0));
        let over = (ax - u).max(0.0);
        let under = (l - ax).max(0.0);
        if p.w[i].is_finite() {
            let w = p.w[i];
            let sc = 1.0 + ymax.max(w);
            res = res.max((yi.abs() - w).max(0.0) / sc);
            if u.is_finite() {
                res = res.max(yp * (u - ax).max(0.0) / (sc * su));
                res = res.max((w - yp) * over / (sc * su));
            } else {
                res = res.max(yp / sc);
            }
            if l.is_finite() {
                res = res.max(yn * (ax - l).max(0.0) / (sc * sl));
                res = res.max((w - yn) * under / (sc * sl));
            } else {
                res = res.max(yn / sc);
            }
        } else {
            res = res.max(over / su).max(under / sl);
            let sc = 1.0 + ymax;
            if u.is_finite() {
                res = res.max(yp * (u - ax).max(0.0) / (sc * su));
            } else {
                res = res.max(yp / sc);
            }
            if l.is_finite() {
                res = res.max(yn * (ax - l).max(0.0) / (sc * sl));
            } else {
                res = res.max(yn / sc);
            }
        }
    }
    res
}

/// Clarabel on the explicit formulation: hard rows as `a'x <= u`, `-a'x <= -l` (equalities
/// in a zero cone), soft rows with one slack each: `a'x - s <= u`, `-a'x - s <= -l`,
/// `-s <= 0`, cost `w s`. Tight tolerances. Returns `x` on `Solved`, else `None`.
pub fn clarabel_solve(p: &Qp) -> Option<Vec<f64>> {
    clarabel_solve_status(p).ok()
}

pub fn clarabel_solve_status(p: &Qp) -> Result<Vec<f64>, SolverStatus> {
    let n = p.n;
    let soft: Vec<usize> = (0..p.m).filter(|&i| p.w[i].is_finite()).collect();
    let nv = n + soft.len();
    // P: dense upper triangle of H.
    let mut colptr = vec![0];
    let mut rowval = vec![];
    let mut nzval = vec![];
    for j in 0..nv {
        if j < n {
            for i in 0..=j {
                rowval.push(i);
                nzval.push(p.h[i * n + j]);
            }
        }
        colptr.push(rowval.len());
    }
    let pm = CscMatrix::new(nv, nv, colptr, rowval, nzval);
    let mut q = p.q.clone();
    for &i in &soft {
        q.push(p.w[i]);
    }
    // Rows: equalities first (zero cone), then the inequalities.
    let mut eq_rows: Vec<(Vec<f64>, f64)> = vec![];
    let mut in_rows: Vec<(Vec<f64>, f64)> = vec![];
    for i in 0..p.m {
        let a = p.row(i);
        let mut full = vec![0.0; nv];
        full[..n].copy_from_slice(a);
        if let Some(k) = soft.iter().position(|&s| s == i) {
            if p.up[i].is_finite() {
                let mut r = full.clone();
                r[n + k] = -1.0;
                in_rows.push((r, p.up[i]));
            }
            if p.lo[i].is_finite() {
                let mut r: Vec<f64> = full.iter().map(|v| -v).collect();
                r[n + k] = -1.0;
                in_rows.push((r, -p.lo[i]));
            }
            let mut r = vec![0.0; nv];
            r[n + k] = -1.0;
            in_rows.push((r, 0.0));
        } else if p.lo[i] == p.up[i] {
            eq_rows.push((full, p.up[i]));
        } else {
            if p.up[i].is_finite() {
                in_rows.push((full.clone(), p.up[i]));
            }
            if p.lo[i].is_finite() {
                in_rows.push((full.iter().map(|v| -v).collect(), -p.lo[i]));
            }
        }
    }
    let (ne, ni) = (eq_rows.len(), in_rows.len());
    let rows: Vec<&(Vec<f64>, f64)> = eq_rows.iter().chain(in_rows.iter()).collect();
    let mr = rows.len();
    let mut colptr = vec![0];
    let mut rowval = vec![];
    let mut nzval = vec![];
    for j in 0..nv {
        for (i, r) in rows.iter().enumerate() {
            if r.0[j] != 0.0 {
                rowval.push(i);
                nzval.push(r.0[j]);
            }
        }
        colptr.push(rowval.len());
    }
    let am = CscMatrix::new(mr, nv, colptr, rowval, nzval);
    let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let mut cones: Vec<SupportedConeT<f64>> = vec![];
    if ne > 0 {
        cones.push(ZeroConeT(ne));
    }
    if ni > 0 {
        cones.push(NonnegativeConeT(ni));
    }
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        tol_ktratio: 1e-10,
        max_iter: 400,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&pm, &q, &am, &b, &cones, settings).expect("clarabel");
    solver.solve();
    let s = &solver.solution;
    match s.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(s.x[..n].to_vec()),
        st => Err(st),
    }
}

pub fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller, deterministic per seed.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Random SPD `H = M'M / n + delta I` with condition controlled by `delta`.
pub fn random_spd(rng: &mut ChaCha8Rng, n: usize, delta: f64) -> Vec<f64> {
    let mm: Vec<f64> = (0..n * n).map(|_| gauss(rng)).collect();
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            let s: f64 = (0..n).map(|k| mm[k * n + i] * mm[k * n + j]).sum();
            h[i * n + j] = s / n as f64 + if i == j { delta } else { 0.0 };
        }
    }
    h
}

/// Options of [`random_qp`].
#[derive(Clone, Copy, Debug)]
pub struct RandOpts {
    /// Fraction of unit rows (simple bounds).
    pub unit_rows: f64,
    /// Fraction of rows with only one finite side.
    pub one_sided: f64,
    /// Fraction of rows with no finite side.
    pub free_rows: f64,
    /// Number of equality rows.
    pub n_eq: usize,
    /// Fraction of rows duplicated from earlier ones (exact copies, or scaled copies).
    pub duplicated: f64,
    /// Fraction of rows that are linear combinations of two earlier rows.
    pub dependent: f64,
    /// Fraction of soft rows (weight drawn in [0.05, 5]).
    pub soft: f64,
    /// Scale of `q` (a large one puts the unconstrained minimum far away).
    pub q_scale: f64,
    /// Half-width scale of the feasible slab around the feasible point.
    pub width: f64,
    /// Make the constraints pass through the feasible point (degenerate vertex).
    pub tight_at_feasible: f64,
}

impl Default for RandOpts {
    fn default() -> Self {
        Self {
            unit_rows: 0.2,
            one_sided: 0.3,
            free_rows: 0.02,
            n_eq: 0,
            duplicated: 0.0,
            dependent: 0.0,
            soft: 0.0,
            q_scale: 3.0,
            width: 0.5,
            tight_at_feasible: 0.0,
        }
    }
}

/// A random feasible QP around a random feasible point `x_f` (all hard rows hold at `x_f`).
pub fn random_qp(rng: &mut ChaCha8Rng, n: usize, m: usize, o: RandOpts) -> Qp {
    let delta = 10f64.powf(-2.0 * rng.random::<f64>()) * 0.5;
    let h = random_spd(rng, n, delta);
    let q: Vec<f64> = (0..n).map(|_| o.q_scale * gauss(rng)).collect();
    let xf: Vec<f64> = (0..n).map(|_| gauss(rng)).collect();
    let mut a = vec![0.0; m * n];
    let mut lo = vec![-INF; m];
    let mut up = vec![INF; m];
    let mut w = vec![INF; m];
    for i in 0..m {
        let r: f64 = rng.random();
        let mut row = vec![0.0; n];
        if i > 2 && r < o.duplicated {
            let k = rng.random_range(0..i);
            let s = if rng.random::<bool>() { 1.0 } else { -2.5 };
            for j in 0..n {
                row[j] = s * a[k * n + j];
            }
        } else if i > 2 && r < o.duplicated + o.dependent {
            let k1 = rng.random_range(0..i);
            let k2 = rng.random_range(0..i);
            let (c1, c2) = (gauss(rng), gauss(rng));
            for j in 0..n {
                row[j] = c1 * a[k1 * n + j] + c2 * a[k2 * n + j];
            }
        } else if r < o.duplicated + o.dependent + o.unit_rows {
            let j = rng.random_range(0..n);
            row[j] = if rng.random::<bool>() { 1.0 } else { -1.0 };
        } else {
            for v in row.iter_mut() {
                *v = gauss(rng);
            }
        }
        a[i * n..(i + 1) * n].copy_from_slice(&row);
        let ax = dotv(&a[i * n..(i + 1) * n], &xf);
        let tight = rng.random::<f64>() < o.tight_at_feasible;
        let (dl, du) = if tight {
            (0.0, 0.0)
        } else {
            (o.width * rng.random::<f64>(), o.width * rng.random::<f64>())
        };
        let kind: f64 = rng.random();
        if kind < o.free_rows {
        } else if kind < o.free_rows + o.one_sided {
            if rng.random::<bool>() {
                up[i] = ax + du;
            } else {
                lo[i] = ax - dl;
            }
        } else {
            lo[i] = ax - dl;
            up[i] = ax + du.max(1e-3);
        }
        if rng.random::<f64>() < o.soft {
            w[i] = 0.05 + 5.0 * rng.random::<f64>();
            // Soft rows need not hold at x_f: shift them to be violated there sometimes.
            let shift = gauss(rng);
            if lo[i].is_finite() {
                lo[i] += shift;
            }
            if up[i].is_finite() {
                up[i] += shift;
            }
            if lo[i] > up[i] {
                std::mem::swap(&mut lo[i], &mut up[i]);
            }
        }
    }
    // Equality rows: the first n_eq rows made equalities at x_f.
    for i in 0..o.n_eq.min(m) {
        let ax = dotv(&a[i * n..(i + 1) * n], &xf);
        lo[i] = ax;
        up[i] = ax;
        w[i] = INF;
    }
    Qp {
        n,
        m,
        h,
        q,
        a,
        lo,
        up,
        w,
    }
}

/// Symmetric perturbation of a QP's data (for slowly changing sequences).
pub fn perturb(rng: &mut ChaCha8Rng, p: &Qp, eps: f64, change_h: bool) -> Qp {
    let mut o = p.clone();
    for v in &mut o.q {
        *v += eps * gauss(rng);
    }
    for i in 0..o.m {
        let s = eps * gauss(rng);
        if o.lo[i].is_finite() {
            o.lo[i] += s;
        }
        if o.up[i].is_finite() {
            o.up[i] += s;
        }
    }
    if change_h {
        let n = o.n;
        for i in 0..n {
            for j in 0..=i {
                let s = 0.1 * eps * gauss(rng);
                o.h[i * n + j] += s;
                if i != j {
                    o.h[j * n + i] += s;
                }
            }
            o.h[i * n + i] += eps;
        }
    }
    o
}
