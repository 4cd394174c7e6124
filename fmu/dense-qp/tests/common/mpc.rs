//! MPC-like QP sequences shaped like the controller's two layers (same sizes, structure,
//! weights and bounds as `quad-controller`'s default tuning), generated in closed loop so that
//! consecutive QPs change slowly.
//!
//! * Attitude layer: three inertial axes, LTV ZOH double integrators with drag whose input
//!   map (the linearised thrust vector) changes along the horizon and from step to step, 20
//!   steps, move blocking to 13 knots (39 variables), box and rate rows on the 60 inputs as
//!   120 two-sided rows (240 one-sided), dense Hessian rebuilt every step.
//! * Torque layer: one axis of the CTC double integrator, 8 steps, hard `tau'` box and rate
//!   rows, soft (L1, weight 1e4) angle-change and angle rows: 8 variables and 32 rows
//!   (roll/pitch) or 24 rows (yaw) here, 24/80 and 16/56 in the slack form given to Clarabel.
#![allow(dead_code)]
// Dense matrix code reads better with index loops.
#![allow(clippy::needless_range_loop)]

use super::{INF, Qp};

const DEG: f64 = std::f64::consts::PI / 180.0;

#[derive(Clone, Copy, Debug, Default)]
struct AxisStep {
    a01: f64,
    a11: f64,
    b0: f64,
    b1: f64,
}

impl AxisStep {
    fn zoh(slope: f64, dt: f64) -> Self {
        let x = slope * dt;
        let em1 = x.exp_m1();
        let (e, phi1, phi2) = (em1 + 1.0, em1 / x, (em1 - x) / (x * x));
        Self {
            a01: dt * phi1,
            a11: e,
            b0: dt * dt * phi2,
            b1: dt * phi1,
        }
    }
}

fn r_e3(phi: f64, theta: f64, psi: f64) -> [f64; 3] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    [cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf]
}

fn input_jacobian(m: f64, u: [f64; 3], psi: f64) -> [[f64; 3]; 3] {
    let (sf, cf) = u[1].sin_cos();
    let (st, ct) = u[2].sin_cos();
    let (sp, cp) = psi.sin_cos();
    let t = u[0] / m;
    let r = r_e3(u[1], u[2], psi);
    let dphi = [-sf * st * cp + cf * sp, -sf * st * sp - cf * cp, -sf * ct];
    let dtheta = [cf * ct * cp, cf * ct * sp, -cf * st];
    std::array::from_fn(|i| [r[i] / m, t * dphi[i], t * dtheta[i]])
}

/// Knot steps of the controller's move blocking: steps 0-8, then every third, and the last.
pub fn knot_steps(n: usize) -> Vec<usize> {
    let mut k: Vec<usize> = (0..n.min(9)).collect();
    let mut s = 8 + 3;
    while s < n - 1 {
        k.push(s);
        s += 3;
    }
    if *k.last().unwrap() != n - 1 {
        k.push(n - 1);
    }
    k
}

/// Closed-loop generator of attitude-layer QPs.
pub struct AttitudeSeq {
    pub np: usize,
    pub nv: usize,
    pub m: usize,
    dt: f64,
    mass: f64,
    drag: f64,
    /// `M` (60 x 39): z = M zeta.
    mblk: Vec<f64>,
    /// Constraint matrix in the knot variables, rows (s, c): box then rate.
    a: Vec<f64>,
    pub k: usize,
    pos: [f64; 3],
    vel: [f64; 3],
    u_prev: [f64; 3],
    /// Reference kind: 0 = step to an offset from rest, 1 = circle.
    scenario: usize,
}

impl AttitudeSeq {
    pub fn new(scenario: usize) -> Self {
        let np = 20;
        let dt = 0.01;
        let mass = 0.5;
        let knots = knot_steps(np);
        let nk = knots.len();
        let nv = 3 * nk;
        let nz = 3 * np;
        let mut mblk = vec![0.0; nz * nv];
        for (b, w) in knots.windows(2).enumerate() {
            for st in w[0]..=w[1] {
                let f = (st - w[0]) as f64 / (w[1] - w[0]) as f64;
                for c in 0..3 {
                    let row = 3 * st + c;
                    mblk[row * nv..(row + 1) * nv].fill(0.0);
                    mblk[row * nv + 3 * b + c] = 1.0 - f;
                    mblk[row * nv + 3 * (b + 1) + c] += f;
                }
            }
        }
        // Rows in z: per (s, c) a box row then a rate row.
        let m = 2 * nz;
        let mut az = vec![0.0; m * nz];
        for s in 0..np {
            for c in 0..3 {
                let j = 3 * s + c;
                az[(2 * j) * nz + j] = 1.0;
                az[(2 * j + 1) * nz + j] = 1.0;
                if s > 0 {
                    az[(2 * j + 1) * nz + j - 3] = -1.0;
                }
            }
        }
        let mut a = vec![0.0; m * nv];
        for r in 0..m {
            for j in 0..nz {
                let v = az[r * nz + j];
                if v != 0.0 {
                    for c in 0..nv {
                        a[r * nv + c] += v * mblk[j * nv + c];
                    }
                }
            }
        }
        let hover = mass * 9.81;
        Self {
            np,
            nv,
            m,
            dt,
            mass,
            drag: -0.25,
            mblk,
            a,
            k: 0,
            pos: [0.0; 3],
            vel: [0.0; 3],
            u_prev: [hover, 0.0, 0.0],
            scenario,
        }
    }

    fn reference(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3], f64) {
        let hover = self.mass * 9.81;
        match self.scenario {
            0 => (
                [0.05, -0.04, 0.03],
                [0.0; 3],
                [hover, 0.0, 0.0],
                0.3 + 0.4 * t,
            ),
            _ => {
                let (r, om) = (0.2, 1.5);
                let (s, c) = (om * t).sin_cos();
                let acc = [-r * om * om * c, -r * om * om * s];
                // Hover-trimmed angles for the centripetal acceleration (small-angle, psi = 0).
                (
                    [r * c, r * s, 0.0],
                    [-r * om * s, r * om * c, 0.0],
                    [hover, -acc[1] / 9.81, acc[0] / 9.81],
                    0.0,
                )
            }
        }
    }

    /// The current step's QP (H dense and changing, A constant).
    pub fn qp(&self) -> Qp {
        let (np, nv, m, dt) = (self.np, self.nv, self.m, self.dt);
        let nz = 3 * np;
        let st = AxisStep::zoh(self.drag, dt);
        let t0 = self.k as f64 * dt;
        let g = 9.81;
        let mut uref = vec![[0.0; 3]; np];
        let mut bs = vec![[[0.0; 3]; 3]; np];
        let mut wfree = vec![[0.0; 3]; np];
        let mut xref = vec![[0.0; 6]; np + 1];
        for s in 0..np {
            let (_, _, u, psi) = self.reference(t0 + s as f64 * dt);
            uref[s] = u;
            bs[s] = input_jacobian(self.mass, u, psi);
            let r = r_e3(u[1], u[2], psi);
            for i in 0..3 {
                wfree[s][i] = u[0] / self.mass * r[i] - if i == 2 { g } else { 0.0 };
            }
        }
        for (s, xr) in xref.iter_mut().enumerate() {
            let (p, v, _, _) = self.reference(t0 + s as f64 * dt);
            xr[..3].copy_from_slice(&p);
            xr[3..].copy_from_slice(&v);
        }
        // Free response and the error to the reference.
        let mut efree = vec![[0.0; 6]; np + 1];
        let (mut p, mut v) = (self.pos, self.vel);
        for s in 0..np {
            for i in 0..3 {
                let w = wfree[s][i];
                let np_ = p[i] + st.a01 * v[i] + st.b0 * w;
                v[i] = st.a11 * v[i] + st.b1 * w;
                p[i] = np_;
            }
            for i in 0..3 {
                efree[s + 1][i] = p[i] - xref[s + 1][i];
                efree[s + 1][3 + i] = v[i] - xref[s + 1][3 + i];
            }
        }
        // G[(s-1)*6 + row][r*3 + c]: effect of z_{r,c} on state s (s > r).
        let mut gm = vec![0.0; 6 * np * nz];
        for r in 0..np {
            for i in 0..3 {
                // Unit w on axis i at step r, propagated.
                let (mut pp, mut vv) = (st.b0, st.b1);
                for s in r + 1..=np {
                    for c in 0..3 {
                        let bic = bs[r][i][c];
                        gm[((s - 1) * 6 + i) * nz + 3 * r + c] += pp * bic;
                        gm[((s - 1) * 6 + 3 + i) * nz + 3 * r + c] += vv * bic;
                    }
                    let np_ = pp + st.a01 * vv;
                    vv *= st.a11;
                    pp = np_;
                }
            }
        }
        let qx = [150.0, 150.0, 150.0, 1.0, 1.0, 1.0];
        let qtx = [150.0, 150.0, 200.0, 200.0, 200.0, 200.0];
        let qu = [1.0, 5.0, 5.0];
        let qdu = [0.01; 3];
        // H_z = 2 (G'QG + Qu + D'QduD), q_z = 2 (G'Q e + D'Qdu delta).
        let mut hz = vec![0.0; nz * nz];
        let mut qz = vec![0.0; nz];
        for s in 1..=np {
            let wq = if s == np { qtx } else { qx };
            for row in 0..6 {
                let gr = &gm[((s - 1) * 6 + row) * nz..((s - 1) * 6 + row + 1) * nz];
                let e = efree[s][row];
                for a in 0..nz {
                    if gr[a] == 0.0 {
                        continue;
                    }
                    qz[a] += 2.0 * wq[row] * gr[a] * e;
                    for b in 0..nz {
                        hz[a * nz + b] += 2.0 * wq[row] * gr[a] * gr[b];
                    }
                }
            }
        }
        for s in 0..np {
            for c in 0..3 {
                let j = 3 * s + c;
                hz[j * nz + j] += 2.0 * qu[c];
                let before = if s == 0 {
                    self.u_prev[c]
                } else {
                    uref[s - 1][c]
                };
                let delta = uref[s][c] - before;
                // (z_s - z_{s-1} + delta)^2 qdu.
                hz[j * nz + j] += 2.0 * qdu[c];
                qz[j] += 2.0 * qdu[c] * delta;
                if s > 0 {
                    let jp = j - 3;
                    hz[jp * nz + jp] += 2.0 * qdu[c];
                    hz[j * nz + jp] -= 2.0 * qdu[c];
                    hz[jp * nz + j] -= 2.0 * qdu[c];
                    qz[jp] -= 2.0 * qdu[c] * delta;
                }
            }
        }
        // Reduce: H = M' H_z M, q = M' q_z.
        let mb = &self.mblk;
        let mut hm = vec![0.0; nz * nv];
        for a in 0..nz {
            for b in 0..nz {
                let hv = hz[a * nz + b];
                if hv != 0.0 {
                    for c in 0..nv {
                        hm[a * nv + c] += hv * mb[b * nv + c];
                    }
                }
            }
        }
        let mut h = vec![0.0; nv * nv];
        let mut q = vec![0.0; nv];
        for a in 0..nz {
            for r in 0..nv {
                let mv = mb[a * nv + r];
                if mv != 0.0 {
                    q[r] += mv * qz[a];
                    for c in 0..nv {
                        h[r * nv + c] += mv * hm[a * nv + c];
                    }
                }
            }
        }
        for r in 0..nv {
            for c in 0..r {
                let s = 0.5 * (h[r * nv + c] + h[c * nv + r]);
                h[r * nv + c] = s;
                h[c * nv + r] = s;
            }
        }
        let umin = [4.5, -5.0 * DEG, -5.0 * DEG];
        let umax = [5.5, 5.0 * DEG, 5.0 * DEG];
        let du = [0.003, 0.1 * DEG, 0.1 * DEG];
        let mut lo = vec![-INF; m];
        let mut up = vec![INF; m];
        for s in 0..np {
            for c in 0..3 {
                let j = 3 * s + c;
                lo[2 * j] = umin[c] - uref[s][c];
                up[2 * j] = umax[c] - uref[s][c];
                let before = if s == 0 {
                    self.u_prev[c]
                } else {
                    uref[s - 1][c]
                };
                let delta = uref[s][c] - before;
                lo[2 * j + 1] = -du[c] - delta;
                up[2 * j + 1] = du[c] - delta;
            }
        }
        Qp {
            n: nv,
            m,
            h,
            q,
            a: self.a.clone(),
            lo,
            up,
            w: vec![INF; m],
        }
    }

    /// Applies the first input of the solution `zeta` to the (nonlinear thrust) plant.
    pub fn advance(&mut self, zeta: &[f64]) {
        let dt = self.dt;
        let t0 = self.k as f64 * dt;
        let (_, _, uref, psi) = self.reference(t0);
        let mut u = [0.0; 3];
        for c in 0..3 {
            u[c] = uref[c] + zeta[c];
        }
        let st = AxisStep::zoh(self.drag, dt);
        let r = r_e3(u[1], u[2], psi);
        for i in 0..3 {
            let w = u[0] / self.mass * r[i] - if i == 2 { 9.81 } else { 0.0 };
            let p = self.pos[i] + st.a01 * self.vel[i] + st.b0 * w;
            self.vel[i] = st.a11 * self.vel[i] + st.b1 * w;
            self.pos[i] = p;
        }
        self.u_prev = u;
        self.k += 1;
    }

    /// Rows of the explicit one-sided form given to Clarabel (two per two-sided row).
    pub fn one_sided_rows(&self) -> usize {
        2 * self.m
    }
}

/// Closed-loop generator of torque-layer QPs for one axis (L1 form: soft rows).
pub struct TorqueSeq {
    pub np: usize,
    pub bounded: bool,
    dt: f64,
    h: Vec<f64>,
    a: Vec<f64>,
    g_eta: Vec<f64>,
    pub m: usize,
    eta: f64,
    rate: f64,
    prev: f64,
    pub k: usize,
    kick: f64,
}

pub const SLACK_WEIGHT: f64 = 1e4;
const TAUP_MAX: f64 = 17.0 * DEG;
const DTAUP_MAX: f64 = 10.0 * DEG;
const ANGLE_MAX: f64 = 10.0 * DEG;
const QA: f64 = 1000.0;
const QR: f64 = 1.0;
const QTA: f64 = 100.0;
const QTR: f64 = 100.0;
const QU: f64 = 0.015;
const QDU: f64 = 0.0;

impl TorqueSeq {
    /// `bounded`: roll/pitch (soft angle rows too) else yaw. `kick`: rate disturbance size.
    pub fn new(bounded: bool, kick: f64) -> Self {
        let n = 8;
        let dt = 0.01;
        let mut g_eta = vec![0.0; n * n];
        for s in 1..=n {
            for r in 0..s {
                g_eta[(s - 1) * n + r] = dt * dt * ((s - r) as f64 - 0.5);
            }
        }
        let m = if bounded { 4 * n } else { 3 * n };
        let mut a = vec![0.0; m * n];
        for r in 0..n {
            a[r * n + r] = 1.0;
            a[(n + r) * n + r] = 1.0;
            if r > 0 {
                a[(n + r) * n + r - 1] = -1.0;
            }
        }
        for s in 1..=n {
            for r in 0..s {
                let c = if r + 1 == s { 0.5 * dt * dt } else { dt * dt };
                a[(2 * n + s - 1) * n + r] = c;
                if bounded {
                    a[(3 * n + s - 1) * n + r] = g_eta[(s - 1) * n + r];
                }
            }
        }
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let mut v = 0.0;
                for s in 1..=n {
                    let (wa, wr) = if s == n { (QTA, QTR) } else { (QA, QR) };
                    let gi = if i < s { dt } else { 0.0 };
                    let gj = if j < s { dt } else { 0.0 };
                    v += wa * g_eta[(s - 1) * n + i] * g_eta[(s - 1) * n + j] + wr * gi * gj;
                }
                if i == j {
                    v += QU + if j + 1 < n { 2.0 * QDU } else { QDU };
                } else if i + 1 == j || j + 1 == i {
                    v -= QDU;
                }
                h[i * n + j] = 2.0 * v;
            }
        }
        Self {
            np: n,
            bounded,
            dt,
            h,
            a,
            g_eta,
            m,
            eta: 0.0,
            rate: 0.0,
            prev: 0.0,
            k: 0,
            kick,
        }
    }

    fn refs(&self, t: f64) -> (f64, f64, f64) {
        // A manoeuvre up to 9 degrees.
        let (amp, om) = (9.0 * DEG, 2.0);
        let (s, c) = (om * t).sin_cos();
        (amp * s, amp * om * c, -amp * om * om * s)
    }

    pub fn qp(&self) -> Qp {
        let (n, dt, m) = (self.np, self.dt, self.m);
        let t0 = self.k as f64 * dt;
        let mut q = vec![0.0; n];
        let eta_ref: Vec<f64> = (1..=n).map(|s| self.refs(t0 + s as f64 * dt).0).collect();
        let rate_ref: Vec<f64> = (1..=n).map(|s| self.refs(t0 + s as f64 * dt).1).collect();
        let taup_ref: Vec<f64> = (0..n).map(|s| self.refs(t0 + s as f64 * dt).2).collect();
        for r in 0..n {
            let mut g = -QU * taup_ref[r];
            if r == 0 {
                g -= QDU * self.prev;
            }
            for s in (r + 1)..=n {
                let (wa, wr) = if s == n { (QTA, QTR) } else { (QA, QR) };
                let e_eta = self.eta + s as f64 * dt * self.rate - eta_ref[s - 1];
                let e_rate = self.rate - rate_ref[s - 1];
                g += wa * self.g_eta[(s - 1) * n + r] * e_eta + wr * dt * e_rate;
            }
            q[r] = 2.0 * g;
        }
        let dangle = if self.bounded { 0.15 * DEG } else { 0.1 * DEG };
        let mut lo = vec![-INF; m];
        let mut up = vec![INF; m];
        let mut w = vec![INF; m];
        for r in 0..n {
            lo[r] = -TAUP_MAX;
            up[r] = TAUP_MAX;
            let off = if r == 0 { self.prev } else { 0.0 };
            lo[n + r] = off - DTAUP_MAX;
            up[n + r] = off + DTAUP_MAX;
        }
        let free_change = dt * self.rate;
        for s in 1..=n {
            let i = 2 * n + s - 1;
            lo[i] = -dangle - free_change;
            up[i] = dangle - free_change;
            w[i] = SLACK_WEIGHT;
            if self.bounded {
                let i = 3 * n + s - 1;
                let free = self.eta + s as f64 * dt * self.rate;
                lo[i] = -ANGLE_MAX - free;
                up[i] = ANGLE_MAX - free;
                w[i] = SLACK_WEIGHT;
            }
        }
        Qp {
            n,
            m,
            h: self.h.clone(),
            q,
            a: self.a.clone(),
            lo,
            up,
            w,
        }
    }

    /// Applies `tau'_0` (clipped) to the double integrator, with a rate kick every 37 steps.
    pub fn advance(&mut self, x: &[f64]) {
        let dt = self.dt;
        let lo = (-TAUP_MAX).max(self.prev - DTAUP_MAX);
        let hi = TAUP_MAX.min(self.prev + DTAUP_MAX);
        let tau = x[0].clamp(lo, hi);
        self.eta += dt * self.rate + 0.5 * dt * dt * tau;
        self.rate += dt * tau;
        self.prev = tau;
        self.k += 1;
        if self.k.is_multiple_of(37) {
            let sign = if (self.k / 37).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            };
            self.rate += sign * self.kick;
        }
    }
}
