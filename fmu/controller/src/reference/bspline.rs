//! Clamped B-spline basis (Piegl & Tiller, "The NURBS Book", algorithms A2.1 and A2.3) and
//! Gauss-Legendre rules, used offline to build the spline problem of docs/design.md §4.

use super::MAX_DEGREE;

/// Basis-function derivatives on one span: `[order][function]`, see [`Basis::ders_fixed`].
pub type Ders = [[f64; MAX_DEGREE + 1]; MAX_DEGREE + 1];

/// A clamped knot vector of degree `p` for `n` control points.
#[derive(Clone, Debug, PartialEq)]
pub struct Basis {
    pub degree: usize,
    pub n_ctrl: usize,
    pub knots: Vec<f64>,
}

impl Basis {
    /// Uniform clamped knots on `[t0, t1]`: `p + 1` copies of each end and `n - p - 1`
    /// equally spaced interior knots, so `n - p` spans of equal length.
    pub fn uniform(degree: usize, n_ctrl: usize, t0: f64, t1: f64) -> Self {
        let spans = n_ctrl - degree;
        let mut knots = vec![t0; degree + 1];
        for j in 1..spans {
            knots.push(t0 + (t1 - t0) * j as f64 / spans as f64);
        }
        knots.extend(std::iter::repeat_n(t1, degree + 1));
        Self {
            degree,
            n_ctrl,
            knots,
        }
    }

    /// Indices `i` of the non-empty knot spans `[U_i, U_{i+1})`, in order.
    pub fn spans(&self) -> Vec<usize> {
        (self.degree..self.n_ctrl)
            .filter(|&i| self.knots[i + 1] > self.knots[i])
            .collect()
    }

    /// The span holding `t` (A2.1); `t` at or past the right end gives the last span, so the
    /// end values are the left limits there.
    pub fn find_span(&self, t: f64) -> usize {
        let p = self.degree;
        let n = self.n_ctrl - 1;
        if t >= self.knots[n + 1] {
            return (p..=n)
                .rev()
                .find(|&i| self.knots[i + 1] > self.knots[i])
                .unwrap_or(n);
        }
        if t <= self.knots[p] {
            return p;
        }
        // U_p <= t < U_{n+1}: the last i with U_i <= t.
        self.knots[..=n].partition_point(|&u| u <= t) - 1
    }

    /// Derivatives of order `0..=nd` of the `p + 1` basis functions non-zero on span `span`,
    /// at `t` (A2.3): `out[k][j] = N^(k)_{span-p+j}(t)`. Evaluating at a knot with the span on
    /// either side of it gives the one-sided values. As [`Basis::ders_fixed`], in vectors.
    pub fn ders(&self, span: usize, t: f64, nd: usize) -> Vec<Vec<f64>> {
        let d = self.ders_fixed(span, t, nd);
        d[..=nd]
            .iter()
            .map(|row| row[..=self.degree].to_vec())
            .collect()
    }

    /// [`Basis::ders`] in fixed-size arrays (rows `nd + 1..` and entries `p + 1..` zero), with
    /// no heap allocation: the bound-aware design evaluates it at every point of its limit grid
    /// (issue: performance, item 4). Needs `p, nd <= MAX_DEGREE` (the reference's
    /// configuration checks the degree).
    pub fn ders_fixed(&self, span: usize, t: f64, nd: usize) -> Ders {
        let p = self.degree;
        let u = &self.knots;
        let mut ndu = [[0.0; MAX_DEGREE + 1]; MAX_DEGREE + 1];
        let mut left = [0.0; MAX_DEGREE + 1];
        let mut right = [0.0; MAX_DEGREE + 1];
        ndu[0][0] = 1.0;
        for j in 1..=p {
            left[j] = t - u[span + 1 - j];
            right[j] = u[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        let mut ders = [[0.0; MAX_DEGREE + 1]; MAX_DEGREE + 1];
        for j in 0..=p {
            ders[0][j] = ndu[j][p];
        }
        let mut a = [[0.0; MAX_DEGREE + 1]; 2];
        for r in 0..=p {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for k in 1..=nd.min(p) {
                let mut d = 0.0;
                let rk = r as isize - k as isize;
                let pk = p - k;
                if r >= k {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    d = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if r as isize - 1 <= pk as isize {
                    k - 1
                } else {
                    p - r
                };
                for j in j1..=j2 {
                    let idx = (rk + j as isize) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    d += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                    d += a[s2][k] * ndu[r][pk];
                }
                ders[k][r] = d;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        let mut factor = p as f64;
        for (k, row) in ders.iter_mut().enumerate().take(nd + 1).skip(1) {
            if k > p {
                // Already zero: the derivatives above the degree vanish.
                continue;
            }
            row[..=p].iter_mut().for_each(|v| *v *= factor);
            factor *= (p - k) as f64;
        }
        ders
    }

    /// Row of the linear map control points -> derivative `k` at `t` on span `span` (length
    /// `n_ctrl`, zero outside the `p + 1` active entries).
    pub fn row(&self, span: usize, t: f64, k: usize) -> Vec<f64> {
        let mut row = vec![0.0; self.n_ctrl];
        let d = self.ders(span, t, k);
        let first = span - self.degree;
        row[first..=span].copy_from_slice(&d[k]);
        row
    }
}

/// Gauss-Legendre nodes and weights on `[-1, 1]` with `m` points (exact for polynomials of
/// degree `2m - 1`), by Newton's method on the Legendre polynomial.
pub fn gauss_legendre(m: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; m];
    let mut w = vec![0.0; m];
    for i in 0..m {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (m as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            // Legendre recurrence for P_m(z) and P_{m-1}(z).
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=m {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let (pm, pm1) = if m == 1 { (z, 1.0) } else { (p1, p0) };
            dp = m as f64 * (z * pm - pm1) / (z * z - 1.0);
            let dz = pm / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_is_exact_to_degree_2m_minus_1() {
        for m in 1..=7 {
            let (x, w) = gauss_legendre(m);
            for deg in 0..2 * m {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg + 1) as f64
                };
                assert!(
                    (q - exact).abs() < 1e-14,
                    "m {m} degree {deg}: {q} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn basis_is_a_partition_of_unity_and_derivatives_match_differences() {
        let b = Basis::uniform(5, 12, 0.0, 10.0);
        assert_eq!(b.knots.len(), 12 + 5 + 1);
        assert_eq!(b.spans().len(), 7);
        let h = 1e-5;
        for &t in &[0.0, 0.3, 1.42857, 3.3, 7.0, 9.99, 10.0] {
            let s = b.find_span(t);
            let d = b.ders(s, t, 5);
            let sum: f64 = d[0].iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "t {t}: sum {sum}");
            for (k, dk) in d.iter().enumerate().skip(1) {
                assert!(dk.iter().sum::<f64>().abs() < 1e-9, "t {t}: order {k}");
            }
            // Derivative k against the central difference of order k - 1 inside the span.
            let tc = t.clamp(b.knots[s] + 2.0 * h, b.knots[s + 1] - 2.0 * h);
            let dc = b.ders(s, tc, 5);
            let dp = b.ders(s, tc + h, 5);
            let dm = b.ders(s, tc - h, 5);
            for k in 1..=5 {
                for j in 0..=5 {
                    let fd = (dp[k - 1][j] - dm[k - 1][j]) / (2.0 * h);
                    let scale = 1.0 + dc[k][j].abs();
                    assert!((fd - dc[k][j]).abs() < 1e-5 * scale, "t {tc} k {k} j {j}");
                }
            }
        }
    }
}
