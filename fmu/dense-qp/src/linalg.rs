//! Small dense kernels on plain `f64` slices. Every routine works in place on caller-provided
//! storage and never allocates.
//!
//! Layouts: `row-major n x n` means entry `(i, j)` at `i * n + j`; `column-major` means entry
//! `(i, j)` at `j * n + i`.

/// Cholesky factor of the symmetric matrix `h` (row-major `n x n`, only the lower triangle is
/// read): writes the upper-triangular `u` (row-major, lower triangle zeroed) with `h = u'u`
/// (so `u` is `L'` for the lower factor `L`). Dot-product (Cholesky-Crout) form: `L` is built
/// row by row in the lower triangle of `u`, where each entry is one contiguous `dot` of two row
/// prefixes (it vectorises; the right-looking form's strided row updates cost about twice the
/// time at the MPC's sizes), then transposed into place.
///
/// Returns `false` when a pivot is not positive or is below `rel_pivot * max(diag(h))` (the
/// matrix is not numerically positive definite) or not finite.
pub(crate) fn cholesky_upper(n: usize, h: &[f64], u: &mut [f64], rel_pivot: f64) -> bool {
    let mut dmax: f64 = 0.0;
    for i in 0..n {
        dmax = dmax.max(h[i * n + i].abs());
    }
    if !dmax.is_finite() || dmax == 0.0 {
        return false;
    }
    let floor = rel_pivot * dmax;
    for i in 0..n {
        let (done, rest) = u.split_at_mut(i * n);
        let row_i = &mut rest[..n];
        for j in 0..i {
            let row_j = &done[j * n..j * n + j + 1];
            let s = h[i * n + j] - dot(&row_i[..j], &row_j[..j]);
            row_i[j] = s / row_j[j];
        }
        let d = h[i * n + i] - dot(&row_i[..i], &row_i[..i]);
        if d.is_nan() || d <= floor || !d.is_finite() {
            return false;
        }
        row_i[i] = d.sqrt();
        row_i[i + 1..].fill(0.0);
    }
    for i in 0..n {
        for j in 0..i {
            u[j * n + i] = u[i * n + j];
            u[i * n + j] = 0.0;
        }
    }
    true
}

/// Inverse of the upper-triangular `u` (row-major), written column-major into `out`:
/// `U^{-1} = L^{-T}`, the solver's initial `J`. Column `c` by back substitution.
pub(crate) fn upper_inverse(n: usize, u: &[f64], out: &mut [f64]) {
    for c in 0..n {
        let col = &mut out[c * n..(c + 1) * n];
        col[c + 1..].fill(0.0);
        col[c] = 1.0 / u[c * n + c];
        for i in (0..c).rev() {
            let s = dot(&u[i * n + i + 1..i * n + c + 1], &col[i + 1..c + 1]);
            col[i] = -s / u[i * n + i];
        }
    }
}

/// Solves `U' y = b` in place (`b` becomes `y`), starting at index `first` (entries of `b`
/// before it are zero). `inv_d` holds `1 / U_jj`: the recurrence then chains a multiply, not
/// a division, from one unknown to the next.
pub(crate) fn forward_upper_t(n: usize, u: &[f64], inv_d: &[f64], b: &mut [f64], first: usize) {
    for j in first..n {
        let yj = b[j] * inv_d[j];
        b[j] = yj;
        if yj != 0.0 {
            axpy(-yj, &u[j * n + j + 1..(j + 1) * n], &mut b[j + 1..n]);
        }
    }
}

/// Solves `U x = b` (back substitution), `x` and `b` distinct; `inv_d` as above.
pub(crate) fn backward_upper(n: usize, u: &[f64], inv_d: &[f64], b: &[f64], x: &mut [f64]) {
    for i in (0..n).rev() {
        let s = dot(&u[i * n + i + 1..(i + 1) * n], &x[i + 1..n]);
        x[i] = (b[i] - s) * inv_d[i];
    }
}

#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Four independent accumulators: vectorises and keeps a fixed summation order
    // (deterministic for a given length).
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        s[0] += x[0] * y[0];
        s[1] += x[1] * y[1];
        s[2] += x[2] * y[2];
        s[3] += x[3] * y[3];
    }
    let mut t = (s[0] + s[2]) + (s[1] + s[3]);
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        t += x * y;
    }
    t
}

/// `y += alpha * x`.
#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

#[inline]
pub(crate) fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_and_inverse() {
        let n = 3;
        let h = [4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let mut u = [0.0; 9];
        assert!(cholesky_upper(n, &h, &mut u, 1e-14));
        for i in 0..n {
            for j in 0..n {
                let s: f64 = (0..n).map(|k| u[k * n + i] * u[k * n + j]).sum();
                assert!((s - h[i * n + j]).abs() < 1e-14);
            }
        }
        // out is U^{-1} column-major: (U U^{-1})[i][j] = sum_k U[i][k] out[j*n + k].
        let mut ui = [0.0; 9];
        upper_inverse(n, &u, &mut ui);
        for i in 0..n {
            for j in 0..n {
                let s: f64 = (0..n).map(|k| u[i * n + k] * ui[j * n + k]).sum();
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((s - e).abs() < 1e-14);
            }
        }
        // U'y = b and U x = b.
        let b = [1.0, -2.0, 0.5];
        let inv_d: Vec<f64> = (0..n).map(|i| 1.0 / u[i * n + i]).collect();
        let mut y = b;
        forward_upper_t(n, &u, &inv_d, &mut y, 0);
        for i in 0..n {
            let s: f64 = (0..n).map(|k| u[k * n + i] * y[k]).sum();
            assert!((s - b[i]).abs() < 1e-14);
        }
        let mut x = [0.0; 3];
        backward_upper(n, &u, &inv_d, &b, &mut x);
        for i in 0..n {
            let s: f64 = (0..n).map(|k| u[i * n + k] * x[k]).sum();
            assert!((s - b[i]).abs() < 1e-14);
        }
        let bad = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_upper(2, &bad, &mut u, 1e-14));
    }
}
