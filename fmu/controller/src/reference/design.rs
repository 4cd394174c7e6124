//! The spline problem of docs/design.md §4: minimise the integral of the squared snap over the control
//! points subject to the waypoints and the rest conditions, optionally with bounds on a dense
//! time grid (docs/design.md §9b, bound-aware design).
//!
//! The equalities are eliminated exactly: per axis `c = c0 + Z y` with `c0` their
//! minimum-norm solution and `Z` an orthonormal basis of their null space (SVD; the same `Z`
//! for the three axes). The waypoints and the rest conditions then hold to rounding whatever
//! the QP solver's tolerance, and the problem in `y` is a linear solve (no limits) or a small
//! QP with inequalities only (Clarabel).
//!
//! Two kinds of bounds:
//! - linear ones on one axis's derivative (`DerivativeLimits::acc_xy` .. `jerk_z`): rows of the
//!   QP as they are;
//! - bounds on the flat map's outputs (`angle`, `angle_rate`, `eta_ddot`, `thrust_*`): nonlinear
//!   in the control points, imposed by sequential convex programming. Each QP linearises them
//!   about the previous solution (Jacobians by central differences of the exact jet map); at
//!   the fixed point the linearisation is exact, so the limits hold for the nonlinear map. Only
//!   the grid points where a quantity comes within [`ACTIVE`] of its bound enter the QP (a
//!   growing working set); the result is checked on the whole grid.

use super::bspline::{Basis, gauss_legendre};
use super::{Angles, DerivativeLimits, ReferenceConfig, ReferenceError, flat_jets_with};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{DMatrix, DVector};
use quad_model::QuadParams;

/// Largest step of the grid on which limits are imposed (s). Each knot span is cut into equal
/// pieces no longer than this, and both ends of every span are included, so the
/// piecewise-linear derivative of order `degree - 1` and the piecewise-constant one of order
/// `degree` are bounded exactly, and the rest up to their variation within 10 ms.
pub const LIMIT_GRID: f64 = 0.01;

/// Most points of the limit grid (beyond it, for long trajectories, its step grows).
const LIMIT_POINTS: f64 = 100_000.0;

/// Order of the snap (the cost and the rest conditions go up to it).
const SNAP: usize = 4;

/// Highest derivative order a linear limit can bound (crackle).
const CRACKLE: usize = 5;

/// Relative size below which a singular value of the (row-normalised) equality matrix counts
/// as zero.
const RANK_TOL: f64 = 1e-10;

/// Largest accepted excess of a limit in the solution, relative to the limit.
const LIMIT_RTOL: f64 = 1e-6;

/// A grid point enters the working set of a flat limit once its value is past this fraction of
/// the way from the centre to the bound.
const ACTIVE: f64 = 0.8;

/// Most QPs of the sequential linearisation.
const MAX_SCP: usize = 30;

pub struct Design {
    pub basis: Basis,
    /// Control points per axis.
    pub ctrl: [Vec<f64>; 3],
    /// `int |snap|^2 dt` summed over the axes.
    pub cost: f64,
    /// Sequential-linearisation iterations used (0 without flat limits).
    pub iterations: usize,
}

/// `Q_ij = int N_i''''(t) N_j''''(t) dt`, exactly: per span, a Gauss-Legendre rule with
/// `p - 3` points integrates the degree `2 (p - 4)` product exactly.
fn snap_gram(basis: &Basis) -> DMatrix<f64> {
    let p = basis.degree;
    let n = basis.n_ctrl;
    let (x, w) = gauss_legendre(p - 3);
    let mut q = DMatrix::zeros(n, n);
    for s in basis.spans() {
        let (a, b) = (basis.knots[s], basis.knots[s + 1]);
        let half = 0.5 * (b - a);
        for (xq, wq) in x.iter().zip(&w) {
            let t = a + half * (1.0 + xq);
            let d = basis.ders_fixed(s, t, SNAP);
            let first = s - p;
            for i in 0..=p {
                for j in 0..=p {
                    q[(first + i, first + j)] += wq * half * d[SNAP][i] * d[SNAP][j];
                }
            }
        }
    }
    q
}

/// The equality rows (waypoints, then derivatives 1..=4 zero at each end) and their
/// right-hand sides per axis, each row scaled to unit max-norm (the derivative rows scale like
/// `1/h^k`, and the rank test compares singular values).
fn equalities(basis: &Basis, cfg: &ReferenceConfig) -> (DMatrix<f64>, [DVector<f64>; 3]) {
    let n = basis.n_ctrl;
    let spans = basis.spans();
    let (first, last) = (spans[0], spans[spans.len() - 1]);
    let (t0, t1) = (cfg.times[0], cfg.times[cfg.times.len() - 1]);
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs: Vec<[f64; 3]> = Vec::new();
    for (wp, &t) in cfg.waypoints.iter().zip(&cfg.times) {
        rows.push(basis.row(basis.find_span(t), t, 0));
        rhs.push(*wp);
    }
    for (span, t) in [(first, t0), (last, t1)] {
        for k in 1..=SNAP {
            rows.push(basis.row(span, t, k));
            rhs.push([0.0; 3]);
        }
    }
    for (row, r) in rows.iter_mut().zip(rhs.iter_mut()) {
        let s = row.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        row.iter_mut().for_each(|v| *v /= s);
        r.iter_mut().for_each(|v| *v /= s);
    }
    let a = DMatrix::from_fn(rows.len(), n, |i, j| rows[i][j]);
    let b = std::array::from_fn(|ax| DVector::from_iterator(rhs.len(), rhs.iter().map(|r| r[ax])));
    (a, b)
}

/// One point of the limit grid: derivative rows of orders `1..=5` mapped through `Z` (row `r`
/// at `dz[r * nz..(r + 1) * nz]`, one allocation a point; order 0 is left zero), and the derivatives of `c0` per axis.
struct GridPoint {
    t: f64,
    dz: Vec<f64>,
    d0: [[f64; CRACKLE + 1]; 3],
}

impl GridPoint {
    /// Row of derivative `order`.
    fn dz(&self, order: usize, nz: usize) -> &[f64] {
        &self.dz[order * nz..(order + 1) * nz]
    }
}

/// The reduced problem: `c_a = c0_a + Z y_a`, cost `sum_a y_a' H y_a + 2 g_a' y_a + const`.
struct Reduced {
    z: DMatrix<f64>,
    h: DMatrix<f64>,
    c0: [DVector<f64>; 3],
    g: [DVector<f64>; 3],
}

impl Reduced {
    fn nz(&self) -> usize {
        self.z.ncols()
    }

    /// Control points of axis `a` for `y_a`.
    fn ctrl(&self, a: usize, y: &[f64]) -> DVector<f64> {
        &self.c0[a] + &self.z * DVector::from_column_slice(y)
    }
}

pub fn solve(cfg: &ReferenceConfig, model: &QuadParams) -> Result<Design, ReferenceError> {
    let (t0, t1) = (cfg.times[0], cfg.times[cfg.times.len() - 1]);
    let basis = Basis::uniform(cfg.degree, cfg.n_ctrl, t0, t1);
    let n = basis.n_ctrl;
    let q = snap_gram(&basis);
    let (a, b) = equalities(&basis, cfg);
    let n_eq = a.nrows();

    // SVD of the equality matrix padded to n x n, for a full V: its rows with zero singular
    // value span the null space.
    let mut padded = DMatrix::zeros(n, n);
    padded.rows_mut(0, n_eq).copy_from(&a);
    let svd = padded.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u.as_ref(), svd.v_t.as_ref()) else {
        return Err(ReferenceError::Infeasible(
            "SVD of the equality conditions failed".into(),
        ));
    };
    let sv = &svd.singular_values;
    let tol = RANK_TOL * sv.max();
    let range: Vec<usize> = (0..n).filter(|&i| sv[i] > tol).collect();
    let null: Vec<usize> = (0..n).filter(|&i| sv[i] <= tol).collect();
    if range.len() < n_eq {
        return Err(ReferenceError::Infeasible(format!(
            "the {n_eq} conditions (waypoints at their times, rest at both ends) are dependent for \
             {n} control points of degree {}: only {} are independent; move the waypoint times \
             or add control points (n_ctrl)",
            cfg.degree,
            range.len()
        )));
    }
    let z = DMatrix::from_fn(n, null.len(), |i, j| vt[(null[j], i)]);
    let h = z.transpose() * &q * &z;
    let Some(chol) = h.clone().cholesky() else {
        return Err(ReferenceError::Infeasible(
            "the snap cost is not positive definite on the feasible set".into(),
        ));
    };
    let c0: [DVector<f64>; 3] = std::array::from_fn(|ax| {
        // Minimum-norm solution of the equalities.
        let mut bp = DVector::zeros(n);
        bp.rows_mut(0, n_eq).copy_from(&b[ax]);
        let ub = u.transpose() * bp;
        let mut c = DVector::zeros(n);
        for &i in &range {
            c += vt.row(i).transpose() * (ub[i] / sv[i]);
        }
        c
    });
    // Cost (c0 + Z y)' Q (c0 + Z y): gradient 2 (H y + Z' Q c0).
    let g: [DVector<f64>; 3] = std::array::from_fn(|ax| z.transpose() * (&q * &c0[ax]));
    let red = Reduced { z, h, c0, g };
    let plain: [Vec<f64>; 3] =
        std::array::from_fn(|ax| (-chol.solve(&red.g[ax])).iter().copied().collect());
    let (y, iterations) = if cfg.limits.any() && red.nz() > 0 {
        limited(&basis, &red, &cfg.limits, model, cfg.psi, plain)?
    } else {
        (plain, 0)
    };
    let mut cost = 0.0;
    let ctrl = std::array::from_fn(|ax| {
        let c = red.ctrl(ax, &y[ax]);
        cost += c.dot(&(&q * &c));
        c.iter().copied().collect()
    });
    Ok(Design {
        basis,
        ctrl,
        cost,
        iterations,
    })
}

/// What a bound acts on.
#[derive(Clone, Copy)]
enum Kind {
    /// Derivative `order` of axis `axis` (linear in the control points).
    Linear { axis: usize, order: usize },
    /// Output `q` of `flat_outputs`.
    Flat { q: usize },
}

/// `lo <= value <= hi`, with `centre` the value at rest (the working set and the row scaling
/// measure from it).
#[derive(Clone, Copy)]
struct Bound {
    kind: Kind,
    lo: f64,
    hi: f64,
    centre: f64,
    name: &'static str,
}

impl Bound {
    /// Distance from the centre to the nearer finite bound.
    fn scale(&self) -> f64 {
        let up = if self.hi.is_finite() {
            self.hi - self.centre
        } else {
            f64::INFINITY
        };
        let down = if self.lo.is_finite() {
            self.centre - self.lo
        } else {
            f64::INFINITY
        };
        up.min(down)
    }
}

/// Outputs of the flat map bounded by `DerivativeLimits`: `phi, theta, phi_dot, theta_dot,
/// phi_ddot, theta_ddot, T, T_dot`.
const N_OUT: usize = 8;

/// Inputs: velocity, acceleration, jerk, snap per axis (`x[3 (r - 1) + a]` for order `r`).
const N_IN: usize = 12;

/// `psi_sc`: the sine and cosine of the yaw; `angles`: see [`Memo`].
fn flat_outputs(
    model: &QuadParams,
    psi_sc: (f64, f64),
    x: &[f64; N_IN],
    angles: &mut Memo,
) -> [f64; N_OUT] {
    let part = |r: usize| [x[3 * r], x[3 * r + 1], x[3 * r + 2]];
    let (t, phi, theta) = flat_jets_with(
        model,
        part(0),
        part(1),
        part(2),
        part(3),
        psi_sc,
        [0.0; 3],
        angles,
    );
    [phi.v, theta.v, phi.d, theta.d, phi.dd, theta.dd, t.v, t.d]
}

/// The flat map's `asin` and `atan2` values at the first arguments it was asked for (a grid
/// point's flat outputs), returned again for the same arguments, bit for bit: half of the
/// Jacobian's finite differences (those in jerk and snap) leave the angles' arguments
/// unchanged, and `asin`/`atan2` were a sixth of the design (issue: performance, item 4).
/// Other arguments go to the library, as in [`super::flat_jets`].
#[derive(Clone, Copy, Default)]
struct Memo {
    asin: Option<(u64, f64)>,
    atan2: Option<(u64, u64, f64)>,
}

impl Angles for Memo {
    fn asin(&mut self, u: f64) -> f64 {
        match self.asin {
            Some((bits, v)) if bits == u.to_bits() => v,
            Some(_) => u.asin(),
            None => {
                let v = u.asin();
                self.asin = Some((u.to_bits(), v));
                v
            }
        }
    }

    fn atan2(&mut self, y: f64, x: f64) -> f64 {
        match self.atan2 {
            Some((yb, xb, v)) if yb == y.to_bits() && xb == x.to_bits() => v,
            Some(_) => y.atan2(x),
            None => {
                let v = y.atan2(x);
                self.atan2 = Some((y.to_bits(), x.to_bits(), v));
                v
            }
        }
    }
}

/// Every bound `l` sets.
fn bounds(l: &DerivativeLimits, model: &QuadParams) -> Vec<Bound> {
    let mut v = Vec::new();
    let mut sym = |kind: Kind, lim: Option<f64>, name: &'static str| {
        if let Some(lim) = lim {
            v.push(Bound {
                kind,
                lo: -lim,
                hi: lim,
                centre: 0.0,
                name,
            });
        }
    };
    let lin = |axis, order| Kind::Linear { axis, order };
    for axis in 0..2 {
        sym(lin(axis, 2), l.acc_xy, "limits.acc_xy");
        sym(lin(axis, 3), l.jerk_xy, "limits.jerk_xy");
        sym(lin(axis, 4), l.snap_xy, "limits.snap_xy");
        sym(lin(axis, 5), l.crackle_xy, "limits.crackle_xy");
    }
    sym(lin(2, 2), l.acc_z, "limits.acc_z");
    sym(lin(2, 3), l.jerk_z, "limits.jerk_z");
    let flat = |q| Kind::Flat { q };
    sym(flat(0), l.angle, "limits.angle (phi)");
    sym(flat(1), l.angle, "limits.angle (theta)");
    sym(flat(2), l.angle_rate, "limits.angle_rate (phi)");
    sym(flat(3), l.angle_rate, "limits.angle_rate (theta)");
    sym(flat(4), l.eta_ddot, "limits.eta_ddot (phi)");
    sym(flat(5), l.eta_ddot, "limits.eta_ddot (theta)");
    sym(flat(7), l.thrust_rate, "limits.thrust_rate");
    if l.thrust_min.is_some() || l.thrust_max.is_some() {
        v.push(Bound {
            kind: flat(6),
            lo: l.thrust_min.unwrap_or(f64::NEG_INFINITY),
            hi: l.thrust_max.unwrap_or(f64::INFINITY),
            centre: model.m * model.g,
            name: "limits.thrust_min/max",
        });
    }
    v
}

/// Accumulates QP rows `r y <= b` (dense, `3 nz` wide) and solves the QP.
struct Rows {
    a: Vec<f64>,
    b: Vec<f64>,
}

impl Rows {
    fn push(&mut self, row: &[f64], rhs: f64) {
        self.a.extend_from_slice(row);
        self.b.push(rhs);
    }

    fn len(&self) -> usize {
        self.b.len()
    }
}

/// The QP `min sum_a y_a' H y_a + 2 g_a' y_a` s.t. `rows`: first by the dense active-set
/// solver (`dense-qp`, cold, accepted only with its KKT certificate or its checked Farkas
/// certificate of infeasibility, as in the MPC layers, docs/design.md §12.1), which takes a
/// fraction of a millisecond on these few tens of variables and thousands of rows, against
/// 5-20 ms for Clarabel; by Clarabel when it certifies neither.
fn solve_qp(red: &Reduced, rows: &Rows) -> Result<Vec<f64>, SolverStatus> {
    let nz = red.nz();
    let w = 3 * nz;
    // Both minimise 1/2 y' P y + q' y: P = 2 H (block diagonal), q = 2 g, both scaled by one
    // constant.
    let scale = 1.0 / red.h.amax().max(f64::MIN_POSITIVE);
    if let Some(answer) = solve_qp_dense(red, rows, scale) {
        return answer;
    }
    let mut pcol = vec![0usize];
    let mut prow = Vec::new();
    let mut pval = Vec::new();
    for ax in 0..3 {
        for c in 0..nz {
            for r in 0..=c {
                prow.push(ax * nz + r);
                pval.push(2.0 * scale * red.h[(r, c)]);
            }
            pcol.push(prow.len());
        }
    }
    let p = CscMatrix::new(w, w, pcol, prow, pval);
    let q: Vec<f64> = (0..3)
        .flat_map(|ax| {
            red.g[ax]
                .iter()
                .map(|v| 2.0 * scale * v)
                .collect::<Vec<_>>()
        })
        .collect();
    let m = rows.len();
    let mut acol = vec![0usize];
    let mut arow = Vec::new();
    let mut aval = Vec::new();
    for c in 0..w {
        for r in 0..m {
            let v = rows.a[r * w + c];
            if v != 0.0 {
                arow.push(r);
                aval.push(v);
            }
        }
        acol.push(arow.len());
    }
    let a = CscMatrix::new(m, w, acol, arow, aval);
    let settings = DefaultSettings {
        verbose: false,
        max_iter: 200,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..DefaultSettings::default()
    };
    let cones = [NonnegativeConeT(m)];
    let mut solver = DefaultSolver::new(&p, &q, &a, &rows.b, &cones, settings)
        .map_err(|_| SolverStatus::NumericalError)?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver.solution.x.clone()),
        other => Err(other),
    }
}

/// The fast path of [`solve_qp`]: the solution, or infeasibility, when the dense solver
/// certifies it; `None` otherwise.
fn solve_qp_dense(
    red: &Reduced,
    rows: &Rows,
    scale: f64,
) -> Option<Result<Vec<f64>, SolverStatus>> {
    let nz = red.nz();
    let w = 3 * nz;
    let m = rows.len();
    let mut h = vec![0.0; w * w];
    for ax in 0..3 {
        for r in 0..nz {
            for c in 0..nz {
                h[(ax * nz + r) * w + ax * nz + c] = 2.0 * scale * red.h[(r, c)];
            }
        }
    }
    let q: Vec<f64> = (0..3)
        .flat_map(|ax| red.g[ax].iter().map(move |v| 2.0 * scale * v))
        .collect();
    let mut qp = dense_qp::DenseQp::new(w, m);
    qp.settings_mut().max_iter = 10 * (w + m);
    qp.set_hessian(&h).ok()?;
    qp.set_linear(&q).ok()?;
    qp.set_constraints(&rows.a).ok()?;
    qp.set_bounds(&vec![f64::NEG_INFINITY; m], &rows.b).ok()?;
    match qp.solve_cold() {
        dense_qp::Status::Solved => Some(Ok(qp.x().to_vec())),
        // Certified by a Farkas combination of the rows, checked from the data.
        dense_qp::Status::Infeasible => Some(Err(SolverStatus::PrimalInfeasible)),
        _ => None,
    }
}

/// The spline derivatives of orders 1..=4 (velocity to snap) at grid point `gp` for `y`.
fn derivs(gp: &GridPoint, y: &[Vec<f64>; 3], nz: usize) -> [f64; N_IN] {
    let mut x = [0.0; N_IN];
    for r in 1..=SNAP {
        for ax in 0..3 {
            x[3 * (r - 1) + ax] = gp.d0[ax][r]
                + gp.dz(r, nz)
                    .iter()
                    .zip(&y[ax])
                    .map(|(d, v)| d * v)
                    .sum::<f64>();
        }
    }
    x
}

/// The bounded QP and, for limits on the flat map, its sequential linearisation. Returns `y`
/// per axis and the number of QPs solved.
fn limited(
    basis: &Basis,
    red: &Reduced,
    lim: &DerivativeLimits,
    model: &QuadParams,
    psi: f64,
    plain: [Vec<f64>; 3],
) -> Result<([Vec<f64>; 3], usize), ReferenceError> {
    let nz = red.nz();
    let w = 3 * nz;
    let mut grid = Vec::new();
    let spans = basis.spans();
    let duration = basis.knots[basis.knots.len() - 1] - basis.knots[0];
    let step = LIMIT_GRID.max(duration / LIMIT_POINTS);
    // Z row by row (row-major), so a grid point's rows read contiguous memory.
    let zrows: Vec<f64> = (0..red.z.nrows())
        .flat_map(|i| (0..nz).map(move |c| red.z[(i, c)]))
        .collect();
    for s in spans {
        let (a, b) = (basis.knots[s], basis.knots[s + 1]);
        let pieces = ((b - a) / step).ceil().max(1.0) as usize;
        for i in 0..=pieces {
            let t = a + (b - a) * i as f64 / pieces as f64;
            let d = basis.ders_fixed(s, t, CRACKLE);
            let first = s - basis.degree;
            // dz[r][c] = sum_j d[r][j] Z[first + j][c], summed over j in order as `Iterator::sum`
            // does (it starts from -0.0, and -0.0 + x = x, so starting from the j = 0 product
            // gives the same bits), for all c at once.
            // Order 0 (the position) bounds nothing: its row stays zero.
            let mut dz = vec![0.0; (CRACKLE + 1) * nz];
            for (r, out) in dz.chunks_exact_mut(nz).enumerate().skip(1) {
                let z0 = &zrows[first * nz..(first + 1) * nz];
                for (o, z) in out.iter_mut().zip(z0) {
                    *o = d[r][0] * z;
                }
                for j in 1..=basis.degree {
                    let zj = &zrows[(first + j) * nz..(first + j + 1) * nz];
                    for (o, z) in out.iter_mut().zip(zj) {
                        *o += d[r][j] * z;
                    }
                }
            }
            let d0 = std::array::from_fn(|ax| {
                std::array::from_fn(|r| {
                    (0..=basis.degree)
                        .map(|j| d[r][j] * red.c0[ax][first + j])
                        .sum()
                })
            });
            grid.push(GridPoint { t, dz, d0 });
        }
    }
    let bounds = bounds(lim, model);
    let psi_sc = psi.sin_cos();
    let any_flat = bounds.iter().any(|b| matches!(b.kind, Kind::Flat { .. }));
    let names = || {
        let mut n: Vec<&str> = Vec::new();
        for b in &bounds {
            if !n.contains(&b.name) {
                n.push(b.name);
            }
        }
        n.join(", ")
    };

    // Working set: the (grid point, bound) pairs that have come within ACTIVE of the bound.
    let mut active = vec![vec![false; bounds.len()]; grid.len()];
    let mut y = plain;
    let mut iterations = 0;
    // The QP's rows, rebuilt each iteration in the same buffers, one row's workspace, and per
    // grid point the derivatives and flat outputs at the current `y`.
    let mut rows = Rows {
        a: Vec::new(),
        b: Vec::new(),
    };
    let mut row = vec![0.0; w];
    let mut at: Vec<([f64; N_IN], [f64; N_OUT], Memo)> = Vec::with_capacity(grid.len());
    loop {
        // First the values on the whole grid: the worst relative excess (and where) and the
        // working set; the rows (and the flat Jacobians) only if another QP follows, which
        // spares them on the last pass. The rows come out in the same order as when they
        // were built in the same pass (grid point, then bound), from the same values.
        at.clear();
        let mut worst = (0.0, 0usize, 0usize, 0.0);
        for (gi, gp) in grid.iter().enumerate() {
            let x = derivs(gp, &y, nz);
            let mut memo = Memo::default();
            let f = if any_flat {
                flat_outputs(model, psi_sc, &x, &mut memo)
            } else {
                [0.0; N_OUT]
            };
            for (bi, b) in bounds.iter().enumerate() {
                let v = value(b, gp, &f, &y, nz);
                // The relative excess `outside / scale` only matters where it is positive
                // (`worst` starts at 0 and only grows; a NaN never enters it): most points are
                // inside their bounds, so the division is skipped there (`scale > 0`: the
                // limits are validated positive, the thrust's around hover).
                let outside = (v - b.hi).max(b.lo - v);
                if outside > 0.0 {
                    let excess = outside / b.scale();
                    if excess > worst.0 {
                        worst = (excess, gi, bi, v);
                    }
                }
                let u = v - b.centre;
                if u > ACTIVE * (b.hi - b.centre) || u < ACTIVE * (b.lo - b.centre) {
                    active[gi][bi] = true;
                }
            }
            at.push((x, f, memo));
        }
        if worst.0 <= LIMIT_RTOL {
            return Ok((y, iterations));
        }
        if iterations == MAX_SCP {
            let (excess, gi, bi, v) = worst;
            let b = &bounds[bi];
            return Err(ReferenceError::Infeasible(format!(
                "the bound-aware spline still exceeds {} = [{}, {}] at t = {} s ({v}, {excess:.2e} \
                 of the bound) after {iterations} QPs",
                b.name, b.lo, b.hi, grid[gi].t
            )));
        }
        rows.a.clear();
        rows.b.clear();
        for ((gp, (x, f, memo)), act) in grid.iter().zip(&at).zip(&active) {
            let mut jac: Option<[[f64; N_IN]; N_OUT]> = None;
            for (b, _) in bounds.iter().zip(act).filter(|(_, a)| **a) {
                let v = value(b, gp, f, &y, nz);
                let sc = b.scale();
                // value(y') ~ value(y) + row (y' - y), exact for the linear bounds.
                row.fill(0.0);
                match b.kind {
                    Kind::Linear { axis, order } => {
                        row[axis * nz..(axis + 1) * nz].copy_from_slice(gp.dz(order, nz));
                    }
                    Kind::Flat { q } => {
                        let jac = jac.get_or_insert_with(|| jacobian(model, psi_sc, x, *memo));
                        for r in 1..=SNAP {
                            for ax in 0..3 {
                                let j = jac[q][3 * (r - 1) + ax];
                                for (c, d) in gp.dz(r, nz).iter().enumerate() {
                                    row[ax * nz + c] += j * d;
                                }
                            }
                        }
                    }
                }
                let lin0: f64 = (0..3)
                    .map(|ax| dot(&row[ax * nz..(ax + 1) * nz], &y[ax]))
                    .sum();
                let base = v - lin0;
                row.iter_mut().for_each(|r| *r /= sc);
                if b.hi.is_finite() {
                    rows.push(&row, (b.hi - base) / sc);
                }
                if b.lo.is_finite() {
                    rows.a.extend(row.iter().map(|v| -v));
                    rows.b.push((base - b.lo) / sc);
                }
            }
        }
        let sol = solve_qp(red, &rows).map_err(|status| {
            let why = match status {
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    "cannot be met".to_string()
                }
                other => format!("ended with {other:?}"),
            };
            ReferenceError::Infeasible(format!(
                "the bound-aware spline problem ({}) {why} through these waypoints with {} \
                 control points (QP {}); add control points or relax the limits",
                names(),
                basis.n_ctrl,
                iterations + 1
            ))
        })?;
        y = std::array::from_fn(|ax| sol[ax * nz..(ax + 1) * nz].to_vec());
        iterations += 1;
    }
}

/// The value bound `b` acts on at grid point `gp` for `y`, given the flat outputs `f` there.
fn value(b: &Bound, gp: &GridPoint, f: &[f64; N_OUT], y: &[Vec<f64>; 3], nz: usize) -> f64 {
    match b.kind {
        Kind::Linear { axis, order } => gp.d0[axis][order] + dot(gp.dz(order, nz), &y[axis]),
        Kind::Flat { q } => f[q],
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// `d flat_outputs / d x` by central differences (the exact fixed point of the linearisation
/// does not depend on the Jacobian's accuracy, only its convergence does).
/// `memo`: the angles at `x` (from its flat outputs).
fn jacobian(
    model: &QuadParams,
    psi_sc: (f64, f64),
    x: &[f64; N_IN],
    memo: Memo,
) -> [[f64; N_IN]; N_OUT] {
    let mut memo = memo;
    let mut j = [[0.0; N_IN]; N_OUT];
    for i in 0..N_IN {
        let h = 1e-6 * (1.0 + x[i].abs());
        let mut xp = *x;
        let mut xm = *x;
        xp[i] += h;
        xm[i] -= h;
        let fp = flat_outputs(model, psi_sc, &xp, &mut memo);
        let fm = flat_outputs(model, psi_sc, &xm, &mut memo);
        for q in 0..N_OUT {
            j[q][i] = (fp[q] - fm[q]) / (2.0 * h);
        }
    }
    j
}
