//! Discrete algebraic Riccati equation (DARE) for the LQR baseline (docs/design.md §8):
//!
//! `P = Q + A'PA - A'PB (R + B'PB)^-1 B'PA`,  `K = (R + B'PB)^-1 B'PA`,  `u = -K x`.
//!
//! Solved with the structure-preserving doubling algorithm (SDA; Chu, Fan, Lin, Wang 2004,
//! "Structure-preserving algorithms for periodic discrete-time algebraic Riccati equations"):
//! with `A_0 = A`, `G_0 = B R^-1 B'`, `H_0 = Q` and `W_k = I + G_k H_k`,
//!
//! `A_{k+1} = A_k W_k^-1 A_k`, `G_{k+1} = G_k + A_k W_k^-1 G_k A_k'`,
//! `H_{k+1} = H_k + A_k' H_k W_k^-1 A_k`,
//!
//! `H_k` converges quadratically to the stabilising `P` (iteration `k` equals `2^k` steps of the
//! Riccati difference equation). That matters here: at `dt = 0.01 s` the slowest closed-loop
//! pole is near `0.99`, so the plain difference iteration would need thousands of steps.
//! The result is checked, not trusted: the Riccati residual and the closed-loop spectral radius
//! are computed and a solution failing either is an error.

use nalgebra::DMatrix;

/// Relative change of `H_k` at which the doubling has converged.
pub const DARE_TOL: f64 = 1e-14;
/// Doubling iterations allowed (`2^60` difference steps: far beyond any convergent case).
pub const DARE_MAX_ITER: usize = 60;
/// Largest relative Riccati residual accepted for a returned solution.
pub const DARE_MAX_RESIDUAL: f64 = 1e-9;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DareError {
    #[error("DARE: dimensions do not match: {0}")]
    Dimensions(String),
    #[error("DARE: {0} contains a non-finite entry")]
    NonFinite(&'static str),
    #[error("DARE: R is not symmetric positive definite")]
    RNotPositiveDefinite,
    #[error("DARE: Q is not symmetric positive semidefinite")]
    QNotPositiveSemidefinite,
    #[error("DARE: singular matrix I + G H in doubling iteration {0}")]
    Singular(usize),
    #[error(
        "DARE: no convergence after {iterations} doubling iterations (relative change {change:e})"
    )]
    NotConverged { iterations: usize, change: f64 },
    #[error("DARE: relative Riccati residual {0:e} is above {DARE_MAX_RESIDUAL:e}")]
    Residual(f64),
    #[error("DARE: closed loop A - BK is not stable (spectral radius {0})")]
    NotStabilising(f64),
}

/// The stabilising solution and its gain, with the checks that were made on it.
#[derive(Clone, Debug)]
pub struct DareSolution {
    /// `P` (symmetric, n x n).
    pub p: DMatrix<f64>,
    /// `K = (R + B'PB)^-1 B'PA` (m x n); the control law is `u = -K x`.
    pub k: DMatrix<f64>,
    /// Doubling iterations used.
    pub iterations: usize,
    /// `|Riccati(P) - P|_F / max(|P|_F, 1e-300)`.
    pub residual: f64,
    /// Spectral radius of `A - BK`.
    pub spectral_radius: f64,
}

/// Relative residual of `P` in the DARE (Frobenius norms).
pub fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let bt_p = b.transpose() * p;
    let s = r + &bt_p * b;
    let bt_p_a = &bt_p * a;
    let Some(chol) = s.cholesky() else {
        return f64::INFINITY;
    };
    let k = chol.solve(&bt_p_a);
    let rhs = q + a.transpose() * p * a - bt_p_a.transpose() * k;
    (rhs - p).norm() / p.norm().max(1e-300)
}

/// Spectral radius (largest eigenvalue modulus) of a square matrix.
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

fn check_finite(m: &DMatrix<f64>, name: &'static str) -> Result<(), DareError> {
    if m.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(DareError::NonFinite(name))
    }
}

fn is_symmetric(m: &DMatrix<f64>) -> bool {
    let scale = m.norm().max(1e-300);
    (m - m.transpose()).norm() <= 1e-12 * scale
}

/// Solves the DARE for the stabilising solution (see the module docs).
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DareSolution, DareError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n
        || b.nrows() != n
        || q.shape() != (n, n)
        || r.shape() != (m, m)
        || n == 0
        || m == 0
    {
        return Err(DareError::Dimensions(format!(
            "A {:?}, B {:?}, Q {:?}, R {:?}",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    check_finite(a, "A")?;
    check_finite(b, "B")?;
    check_finite(q, "Q")?;
    check_finite(r, "R")?;
    if !is_symmetric(r) {
        return Err(DareError::RNotPositiveDefinite);
    }
    let r_chol = r
        .clone()
        .cholesky()
        .ok_or(DareError::RNotPositiveDefinite)?;
    if !is_symmetric(q)
        || q.symmetric_eigenvalues()
            .iter()
            .any(|&l| l < -1e-12 * q.norm())
    {
        return Err(DareError::QNotPositiveSemidefinite);
    }

    let eye = DMatrix::<f64>::identity(n, n);
    let mut ak = a.clone();
    let mut gk = b * r_chol.solve(&b.transpose());
    let mut hk = q.clone();
    let mut iterations = 0;
    let mut change = f64::INFINITY;
    while iterations < DARE_MAX_ITER {
        iterations += 1;
        let w = &eye + &gk * &hk;
        let lu = w.lu();
        // W^-1 A_k and W^-1 G_k.
        let (Some(winv_a), Some(winv_g)) = (lu.solve(&ak), lu.solve(&gk)) else {
            return Err(DareError::Singular(iterations));
        };
        let h_next = &hk + ak.transpose() * &hk * &winv_a;
        let g_next = &gk + &ak * &winv_g * ak.transpose();
        let a_next = &ak * &winv_a;
        change = (&h_next - &hk).norm() / h_next.norm().max(1e-300);
        // Keep the iterates exactly symmetric: rounding would otherwise accumulate skew parts.
        hk = 0.5 * (&h_next + h_next.transpose());
        gk = 0.5 * (&g_next + g_next.transpose());
        ak = a_next;
        if !change.is_finite() {
            break;
        }
        if change <= DARE_TOL {
            break;
        }
    }
    if change.is_nan() || change > DARE_TOL {
        // One more chance: the doubling may stall at a rounding floor a little above the
        // tolerance while already satisfying the equation to working accuracy.
        let res = dare_residual(a, b, q, r, &hk);
        if !(change.is_finite() && res <= DARE_MAX_RESIDUAL) {
            return Err(DareError::NotConverged { iterations, change });
        }
    }
    let p = hk;
    let bt_p = b.transpose() * &p;
    let s = r + &bt_p * b;
    let k = s
        .cholesky()
        .ok_or(DareError::RNotPositiveDefinite)?
        .solve(&(&bt_p * a));
    let residual = dare_residual(a, b, q, r, &p);
    if residual.is_nan() || residual > DARE_MAX_RESIDUAL {
        return Err(DareError::Residual(residual));
    }
    let rho = spectral_radius(&(a - b * &k));
    if rho.is_nan() || rho >= 1.0 {
        return Err(DareError::NotStabilising(rho));
    }
    Ok(DareSolution {
        p,
        k,
        iterations,
        residual,
        spectral_radius: rho,
    })
}

/// Exact zero-order-hold discretisation of `x_dot = A x + B u` at period `dt`:
/// `exp([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]`.
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let m = b.ncols();
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    let e = aug.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diag(v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(v))
    }

    /// Closed form of the scalar DARE: `b^2 p^2 + (r (1 - a^2) - q b^2) p - q r = 0`, positive root.
    #[test]
    fn scalar_case_matches_closed_form() {
        for &(a, b, q, r) in &[
            (1.2_f64, 0.5_f64, 2.0_f64, 3.0_f64),
            (0.9, 1.0, 1.0, 1.0),
            (-2.0, 0.1, 0.5, 10.0),
        ] {
            let c = r * (1.0 - a * a) - q * b * b;
            let p_exact = (-c + (c * c + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b);
            let k_exact = b * p_exact * a / (r + b * b * p_exact);
            let s = solve_dare(
                &DMatrix::from_element(1, 1, a),
                &DMatrix::from_element(1, 1, b),
                &DMatrix::from_element(1, 1, q),
                &DMatrix::from_element(1, 1, r),
            )
            .expect("scalar DARE");
            let p = s.p[(0, 0)];
            assert!(
                (p - p_exact).abs() <= 1e-12 * p_exact,
                "a={a}: P {p} vs {p_exact}"
            );
            assert!(
                (s.k[(0, 0)] - k_exact).abs() <= 1e-12 * k_exact.abs(),
                "a={a}: K"
            );
            assert!((a - b * s.k[(0, 0)]).abs() < 1.0);
        }
    }

    /// The torque layer's per-axis model (docs/design.md §6, eq. 14) with its default weights.
    #[test]
    fn double_integrator_satisfies_the_riccati_equation() {
        let dt = 0.01;
        let a = DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, dt]);
        for &(qx, qv, qu) in &[(1000.0, 1.0, 0.015), (1000.0, 1.0, 1.5), (1.0, 0.0, 1.0)] {
            let q = diag(&[qx, qv]);
            let r = diag(&[qu]);
            let s = solve_dare(&a, &b, &q, &r).expect("double integrator DARE");
            let res = dare_residual(&a, &b, &q, &r, &s.p);
            assert!(res < 1e-9, "qu={qu}: residual {res}");
            assert_eq!(res, s.residual);
            assert!(s.spectral_radius < 1.0);
            assert!(s.p.symmetric_eigenvalues().iter().all(|&l| l > 0.0));
            // The difference equation started at P is a fixed point: one step moves it by ~0.
            let k = &s.k;
            let acl = &a - &b * k;
            let lyap = &q + k.transpose() * &r * k + acl.transpose() * &s.p * &acl;
            assert!((lyap - &s.p).norm() <= 1e-9 * s.p.norm());
        }
    }

    /// The attitude layer's translation model at hover (6 states, 3 inputs), ZOH at 0.01 s, with
    /// the Table 2 weights.
    #[test]
    fn translation_model_satisfies_the_riccati_equation() {
        let (g, m, psi) = (9.81, 0.5, 0.3_f64);
        let mut ac = DMatrix::<f64>::zeros(6, 6);
        for i in 0..3 {
            ac[(i, 3 + i)] = 1.0;
        }
        let mut bc = DMatrix::<f64>::zeros(6, 3);
        bc[(5, 0)] = 1.0 / m;
        bc[(3, 1)] = g * psi.sin();
        bc[(4, 1)] = -g * psi.cos();
        bc[(3, 2)] = g * psi.cos();
        bc[(4, 2)] = g * psi.sin();
        let (a, b) = zoh(&ac, &bc, 0.01);
        let q = diag(&[150.0, 150.0, 150.0, 1.0, 1.0, 1.0]);
        let r = diag(&[1.0, 5.0, 5.0]);
        let s = solve_dare(&a, &b, &q, &r).expect("translation DARE");
        assert!(s.residual < 1e-9, "residual {}", s.residual);
        assert!(s.spectral_radius < 1.0, "rho {}", s.spectral_radius);
        assert!(s.iterations < 30, "{} iterations", s.iterations);
    }

    /// `A_c` nilpotent (no drag slope): ZOH is `Ad = I + A dt`, `Bd = (I dt + A dt^2/2) B`.
    #[test]
    fn zoh_matches_the_closed_form_of_a_double_integrator() {
        let dt = 0.01;
        let ac = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let bc = DMatrix::from_row_slice(2, 1, &[0.0, 2.0]);
        let (a, b) = zoh(&ac, &bc, dt);
        let a_exact = DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]);
        let b_exact = DMatrix::from_row_slice(2, 1, &[dt * dt, 2.0 * dt]);
        assert!((a - a_exact).norm() < 1e-15);
        assert!((b - b_exact).norm() < 1e-15);
        // With a drag slope -c: Ad_vv = exp(-c dt), Bd_v = (1 - exp(-c dt))/c * b.
        let c = 0.7;
        let ac = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, -c]);
        let (a, b) = zoh(&ac, &bc, dt);
        assert!((a[(1, 1)] - (-c * dt).exp()).abs() < 1e-15);
        assert!((b[(1, 0)] - 2.0 * (1.0 - (-c * dt).exp()) / c).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_problems() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.01, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 0.01]);
        let q = diag(&[1.0, 1.0]);
        assert_eq!(
            solve_dare(&a, &b, &q, &diag(&[0.0])).unwrap_err(),
            DareError::RNotPositiveDefinite
        );
        assert_eq!(
            solve_dare(&a, &b, &diag(&[1.0, f64::NAN]), &diag(&[1.0])).unwrap_err(),
            DareError::NonFinite("Q")
        );
        assert!(matches!(
            solve_dare(&a, &b, &q, &diag(&[1.0, 1.0])).unwrap_err(),
            DareError::Dimensions(_)
        ));
        // An unstable mode that B cannot reach has no stabilising solution.
        let a = DMatrix::from_row_slice(2, 2, &[1.1, 0.0, 0.0, 0.5]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        assert!(solve_dare(&a, &b, &q, &diag(&[1.0])).is_err());
    }
}
