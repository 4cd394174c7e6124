//! Top layer: MPC attitude controller (docs/design.md §5, paper 3.1, eq. 4-9).
//!
//! Model: `xi_ddot = (T/m) R(phi, theta, psi) e3 - g e3 + F_drag(xi_dot)/m + d`, with the
//! controller's nominal drag, no wind, and `d` the observer's estimate (zero for `mpc`). It is
//! linearised at every predicted sample `j = 0..Np-1` at the reference point `(x_j, u_j, psi_j)`
//! (time-varying along the horizon). `psi_j` is the measured yaw shifted by the reference's yaw
//! change over the horizon (docs/design.md §5: psi is taken from the measurement, it is no decision variable).
//!
//! Per inertial axis `i` the linearised model is `xi_ddot_i = D_i v_i + w_i` with `D_i` the drag
//! slope and `w_i = (B_j u)_i + c_i` (`c` the affine residue), constant over a step. It is
//! discretised exactly (zero-order hold; docs/design.md §9 found Euler about 20 % worse):
//! `v+ = e v + dt phi1 w`, `p+ = p + dt phi1 v + dt^2 phi2 w` with `e = exp(D dt)`,
//! `phi1 = (e - 1)/(D dt)`, `phi2 = (e - 1 - D dt)/(D dt)^2`.
//!
//! Condensed QP in the deviations `z_s = u_s - u_ref_s`, restricted by move blocking to knot
//! values `zeta` with `z = M zeta` (`knot_steps`; `3 K` variables, `K = 13` at `Np = 20`):
//! `J = sum_{s=1}^{Np-1} |x_s - x_ref_s|^2_Qx + |x_Np - x_ref_Np|^2_Qtx
//!      + sum_{s=0}^{Np-1} |z_s|^2_Qu + |u_s - u_{s-1}|^2_Qdu` (eq. 7-9; the `s = 0` state term is
//! a constant), `u_{-1}` the input applied at the previous sample (hover at the start). The
//! Hessian is built per axis in O(Np^2) with a backward Riccati-like sweep instead of forming
//! the prediction matrices. Constraints (Table 1, hard): the input box and the per-step change
//! of every input over the whole horizon, the first against `u_{-1}` (eq. 5-6). All of them are
//! rows of a constant matrix; only `P`, `q` and `b` change from step to step.

use super::qp::{FastRow, Qp, dense_upper, upper_index};
use crate::controller::{ControllerError, LayerStats, SolveStatus};
use crate::reference::{RefSample, flat_thrust_angles_sc};
use crate::tuning::{AttitudeTuning, QpSolver};
use quad_model::QuadParams;
#[cfg(test)]
use quad_model::kinematics::r_e3;

/// Per-axis ZOH coefficients of one step: `p+ = p + a01 v + b0 w`, `v+ = a11 v + b1 w`.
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
        // Series below 1e-4: the closed forms lose digits to cancellation there.
        let (e, phi1, phi2) = if x.abs() < 1e-4 {
            (
                1.0 + x + x * x / 2.0 + x * x * x / 6.0,
                1.0 + x / 2.0 + x * x / 6.0 + x * x * x / 24.0,
                0.5 + x / 6.0 + x * x / 24.0 + x * x * x / 120.0,
            )
        } else {
            let em1 = x.exp_m1();
            (em1 + 1.0, em1 / x, (em1 - x) / (x * x))
        };
        Self {
            a01: dt * phi1,
            a11: e,
            b0: dt * dt * phi2,
            b1: dt * phi1,
        }
    }
}

/// `d/du [(T/m) R e3]` at `u = [T, phi, theta]` and yaw `psi`, rows = inertial axes.
#[cfg(test)]
fn input_jacobian(m: f64, u: [f64; 3], psi: f64) -> [[f64; 3]; 3] {
    input_jacobian_sc(m, u, psi.sin_cos()).0
}

/// [`input_jacobian`] from `(sin psi, cos psi)`, with `R e3` (the same as `r_e3`, operation for
/// operation), so the linearisation takes each sine and cosine once.
fn input_jacobian_sc(m: f64, u: [f64; 3], (sp, cp): (f64, f64)) -> ([[f64; 3]; 3], [f64; 3]) {
    let (sf, cf) = u[1].sin_cos();
    let (st, ct) = u[2].sin_cos();
    let t = u[0] / m;
    let r = [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct];
    let dphi = [-sf * st * cp + cf * sp, -sf * st * sp - cf * cp, -sf * ct];
    let dtheta = [cf * ct * cp, cf * ct * sp, -cf * st];
    (
        std::array::from_fn(|i| [r[i] / m, t * dphi[i], t * dtheta[i]]),
        r,
    )
}

/// Relative tolerance of "the applied input sits at its bound" (the schedule's trigger): the
/// clip in `step` puts an input planned past the bound exactly on it.
const AT_BOUND_REL: f64 = 1e-9;

/// Whether the applied `u = [T, phi*, theta*]` has an input at its box bound: the large-signal
/// regime of docs/design.md §5.9.
fn at_a_box_bound(tun: &AttitudeTuning, u: [f64; 3]) -> bool {
    let a = tun.angle_max * (1.0 - AT_BOUND_REL);
    u[1].abs() >= a
        || u[2].abs() >= a
        || u[0] >= tun.t_max * (1.0 - AT_BOUND_REL)
        || u[0] <= tun.t_min * (1.0 + AT_BOUND_REL)
}

pub struct AttitudeMpc {
    n: usize,
    dt: f64,
    model: QuadParams,
    tun: AttitudeTuning,
    qp: Qp,
    // Per-step work buffers, sized at construction (no allocation in `step`).
    uref: Vec<[f64; 3]>,
    /// Input rows of step `s` (rows = inertial axes): how `z_s` enters `w_s`; with sampled
    /// angles (docs/design.md §5.8) also `bc_next`, how `z_s` enters `w_{s+1}` (the angle
    /// sample `s+1` is the end of step `s` and the start of step `s+1`; zero otherwise).
    bc: Vec<[[f64; 3]; 3]>,
    bc_next: Vec<[[f64; 3]; 3]>,
    /// Sampled angles: the flat roll and pitch at `t_{k+j}`, `j = 0..=Np`.
    aref: Vec<[f64; 2]>,
    steps: Vec<[AxisStep; 3]>,
    wfree: Vec<[f64; 3]>,
    /// Free response minus reference, `s = 0..=Np` (index 0 unused).
    efree: Vec<[f64; 6]>,
    /// Per axis: `H_w(r, q)` for `r <= q` (row-major `Np x Np`), the gradient in `w`, and the
    /// running column `g_{q+1, r}` of the condensation.
    hw: Vec<[f64; 3]>,
    gw: [Vec<f64>; 3],
    gcol: Vec<[f64; 2]>,
    hq: Vec<[f64; 2]>,
    svec: Vec<[f64; 3]>,
    /// Move blocking: the decision variables are the input deviations at the knot steps
    /// `knots` (first 0, last Np-1); the deviation at any other step is the linear interpolation
    /// of its two neighbouring knots, `z_s = (1 - w) zeta_b + w zeta_{b+1}`: `spread[s]`, the
    /// (at most two) knots of step `s` with their weights.
    knots: Vec<usize>,
    spread: Vec<Spread>,
    /// The gradient in `z` before the reduction `q = M' q_z`.
    qz: Vec<f64>,
    /// `M' D M` (dense `3K x 3K`) of the constant input-weight part `D` of the Hessian
    /// (`Qu`, `Qdu`), and the accumulator of the state part (`prepare`).
    p_const: Vec<f64>,
    p_acc: Vec<f64>,
    /// The plan `u_s` (absolute), `s = 0..Np-1`; after a failed solve, the shifted previous one.
    plan: Vec<[f64; 3]>,
    /// Input applied at the previous sample (`[m g, 0, 0]` at the start).
    u_prev: [f64; 3],
    /// The large-signal schedule (`AttitudeTuning::saturated_qu_factor`, docs/design.md §5.9):
    /// `M' D M` with the input weights scaled (`None`: off), whether the next solve uses it, and
    /// the samples in a row no applied input has been at its box bound.
    saturated: Option<Saturated>,
}

/// The top layer's large-signal schedule (docs/design.md §5.9).
struct Saturated {
    p_const: Vec<f64>,
    active: bool,
    off: u32,
    hold: u32,
}

impl AttitudeMpc {
    /// Builds the QP once. `refs` are `Np + 1` reference samples (from the start of the
    /// trajectory) used only to give the solver representative data for its equilibration.
    pub fn new(
        tun: &AttitudeTuning,
        dt: f64,
        model: &QuadParams,
        refs: &[RefSample],
        solver: QpSolver,
    ) -> Result<Self, ControllerError> {
        let n = tun.np;
        if refs.len() != n + 1 {
            return Err(ControllerError::Config(format!(
                "attitude layer: {} reference samples given, {} needed",
                refs.len(),
                n + 1
            )));
        }
        let nz = 3 * n;
        let m = 4 * nz;
        let knots = knot_steps(n);
        let nk = knots.len();
        let nv = 3 * nk;
        let mut seg = vec![(0usize, 0.0f64); n];
        for (b, w) in knots.windows(2).enumerate() {
            for (st, sg) in seg.iter_mut().enumerate().take(w[1] + 1).skip(w[0]) {
                *sg = (b, (st - w[0]) as f64 / (w[1] - w[0]) as f64);
            }
        }
        if n == 1 {
            seg[0] = (0, 0.0);
        }
        // Constant constraint matrix in z: rows per (s, c): box up, box low, rate up, rate low;
        // then in the knot variables, A = A_z M.
        let mut dense_z = vec![0.0; m * nz];
        for s in 0..n {
            for c in 0..3 {
                let j = 3 * s + c;
                let row = 4 * j;
                dense_z[row * nz + j] = 1.0;
                dense_z[(row + 1) * nz + j] = -1.0;
                dense_z[(row + 2) * nz + j] = 1.0;
                dense_z[(row + 3) * nz + j] = -1.0;
                if s > 0 {
                    dense_z[(row + 2) * nz + j - 3] = -1.0;
                    dense_z[(row + 3) * nz + j - 3] = 1.0;
                }
            }
        }
        let mut dense = vec![0.0; m * nv];
        for row in 0..m {
            for (st, &(b, w)) in seg.iter().enumerate() {
                for c in 0..3 {
                    let v = dense_z[row * nz + 3 * st + c];
                    if v != 0.0 {
                        dense[row * nv + 3 * b + c] += (1.0 - w) * v;
                        if w != 0.0 {
                            dense[row * nv + 3 * (b + 1) + c] += w * v;
                        }
                    }
                }
            }
        }
        let a = super::qp::csc_from_dense(m, nv, &dense);
        let hover = [model.hover_thrust(), 0.0, 0.0];
        let spread: Vec<Spread> = seg.iter().map(|&(b, w)| Spread::new(b, w)).collect();
        let p_const = input_weight_hessian(tun, &spread, nv);
        // Prepared once, like `p_const`: a switch changes which constant part is added.
        let saturated = (tun.saturated_qu_factor > 1.0).then(|| {
            let mut scaled = *tun;
            scaled.qu = tun.qu.map(|q| q * tun.saturated_qu_factor);
            Saturated {
                p_const: input_weight_hessian(&scaled, &spread, nv),
                active: false,
                off: 0,
                hold: (tun.saturated_hold / dt).round() as u32,
            }
        });
        // The fast path: per (step, input) the box and the rate rows as two-sided rows.
        let fast_rows: Vec<FastRow> = (0..nz)
            .flat_map(|j| {
                [0, 2].map(|k| FastRow {
                    upper: 4 * j + k,
                    lower: Some(4 * j + k + 1),
                    slack: None,
                })
            })
            .collect();
        let fast = (solver == QpSolver::ActiveSet).then_some((nv, fast_rows.as_slice()));
        let mut me = Self {
            n,
            dt,
            model: *model,
            tun: *tun,
            // Placeholder data; replaced below by a representative problem before the solver
            // is created, so its equilibration sees realistic magnitudes. With the fast path
            // it builds no Clarabel either (that waits for a first fallback, docs/design.md
            // §12.1), which saves most of the layer's set-up.
            qp: Qp::new(
                "attitude",
                dense_upper(nv, identity_upper(nv)),
                vec![0.0; nv],
                a.clone(),
                vec![1.0; m],
                100,
                fast,
            )?,
            uref: vec![[0.0; 3]; n],
            bc: vec![[[0.0; 3]; 3]; n],
            bc_next: vec![[[0.0; 3]; 3]; n],
            aref: vec![[0.0; 2]; n + 1],
            steps: vec![[AxisStep::default(); 3]; n],
            wfree: vec![[0.0; 3]; n],
            efree: vec![[0.0; 6]; n + 1],
            hw: vec![[0.0; 3]; n * n],
            gw: std::array::from_fn(|_| vec![0.0; n]),
            gcol: vec![[0.0; 2]; n],
            hq: vec![[0.0; 2]; n],
            svec: vec![[0.0; 3]; n + 1],
            knots,
            spread,
            qz: vec![0.0; nz],
            p_const,
            saturated,
            p_acc: vec![0.0; nv * nv],
            plan: vec![hover; n],
            u_prev: hover,
        };
        let r0 = &refs[0];
        let x0 = [
            r0.pos[0], r0.pos[1], r0.pos[2], r0.vel[0], r0.vel[1], r0.vel[2],
        ];
        me.prepare(x0, r0.eta, [0.0; 3], refs, [0.0; 3]);
        me.qp = Qp::new(
            "attitude",
            dense_upper(nv, me.qp.p.clone()),
            me.qp.q.clone(),
            a,
            me.qp.b.clone(),
            100,
            fast,
        )?;
        Ok(me)
    }

    pub fn horizon(&self) -> usize {
        self.n
    }

    /// The layer's QP (its data are those of the last solve): `mpc::record`.
    pub(crate) fn qp(&self) -> &Qp {
        &self.qp
    }

    /// The plan `[T, phi, theta]` at `s = 0..Np-1`; entry 0 is what was applied.
    pub fn plan(&self) -> &[[f64; 3]] {
        &self.plan
    }

    /// With sampled angles (docs/design.md §5.8): the flat roll and pitch at `t_{k+j}`,
    /// `j = 0..=Np`, of the last step.
    pub fn angle_reference(&self) -> &[[f64; 2]] {
        &self.aref
    }

    pub fn u_prev(&self) -> [f64; 3] {
        self.u_prev
    }

    /// Writes `P`, `q`, `b` for the measured state `x0 = [xi; xi_dot]`, measured attitude
    /// (the yaw always, roll and pitch with sampled angles) and its rate (with
    /// `first_step_from_rate`), the reference at `t_k + s dt`, `s = 0..=Np`, and the
    /// disturbance estimate.
    fn prepare(
        &mut self,
        x0: [f64; 6],
        eta_meas: [f64; 3],
        eta_dot_meas: [f64; 3],
        refs: &[RefSample],
        d_hat: [f64; 3],
    ) {
        let n = self.n;
        let dt = self.dt;
        let mass = self.model.m;
        let g = self.model.g;
        let psi_meas = eta_meas[2];
        let psi0_ref = refs[0].eta[2];
        let sampled = self.tun.sampled_angles;
        let from_rate = sampled && self.tun.first_step_from_rate;
        if sampled {
            // docs/design.md §5.8: the angle references are the flat angles at the samples.
            for (j, r) in refs.iter().enumerate() {
                let sc = (psi_meas + (r.eta[2] - psi0_ref)).sin_cos();
                let (_, phi, theta) = flat_thrust_angles_sc(&self.model, r.acc, r.vel, sc, d_hat);
                self.aref[j] = [phi, theta];
            }
        }
        // Linearisation points and discretisation along the horizon.
        for (s, r) in refs.iter().enumerate().take(n) {
            let psi = psi_meas + (r.eta[2] - psi0_ref);
            // Input reference through the flat map of a_ref - d_hat (docs/design.md §9: the target
            // correction is what makes the estimate useful); d_hat = 0 gives the flat input.
            let sc = psi.sin_cos();
            let (u, lin) = if sampled {
                // The thrust is held over the step: its reference is the flat thrust at the
                // step's middle (the mean of the two ends' acceleration and velocity), not at its
                // start, which lags the reference by half a step (docs/design.md §5.8). The
                // angles move linearly from sample `s` to `s + 1`: the model applies their mean.
                let rn = &refs[s + 1];
                let acc = std::array::from_fn(|i| 0.5 * (r.acc[i] + rn.acc[i]));
                let vel = std::array::from_fn(|i| 0.5 * (r.vel[i] + rn.vel[i]));
                let (t_mid, _, _) = flat_thrust_angles_sc(&self.model, acc, vel, sc, d_hat);
                let (a0, a1) = (self.aref[s], self.aref[s + 1]);
                let mean = if s == 0 && from_rate {
                    // Step 0's mean angle from the measured rate (fixed): `eta + eta_dot dt/2`.
                    [
                        eta_meas[0] + 0.5 * dt * eta_dot_meas[0],
                        eta_meas[1] + 0.5 * dt * eta_dot_meas[1],
                    ]
                } else {
                    [0.5 * (a0[0] + a1[0]), 0.5 * (a0[1] + a1[1])]
                };
                ([t_mid, a1[0], a1[1]], [t_mid, mean[0], mean[1]])
            } else {
                let (t_ref, phi_ref, theta_ref) =
                    flat_thrust_angles_sc(&self.model, r.acc, r.vel, sc, d_hat);
                let u = [t_ref, phi_ref, theta_ref];
                (u, u)
            };
            self.uref[s] = u;
            let (bc, re3) = input_jacobian_sc(mass, lin, sc);
            self.bc[s] = bc;
            let slope = self.model.drag_jacobian(r.vel);
            let drag = self.model.drag_force(r.vel);
            for i in 0..3 {
                let d_i = slope[i] / mass;
                let f_i = lin[0] / mass * re3[i] - if i == 2 { g } else { 0.0 }
                    + drag[i] / mass
                    + d_hat[i];
                // w = B u + c with c = f - D v_j - B u_j: at u = u_ref, w = f - D v_j.
                self.wfree[s][i] = f_i - d_i * r.vel[i];
                self.steps[s][i] = AxisStep::zoh(d_i, dt);
            }
        }
        if sampled {
            // Step s applies the mean of the angle samples s and s + 1, i.e. of z_{s-1} and z_s
            // (z_{-1}: the measured angles, fixed): half of each Jacobian column on either.
            for s in 0..n {
                for i in 0..3 {
                    self.bc_next[s][i][0] = 0.0;
                    for c in 1..3 {
                        self.bc_next[s][i][c] = if s + 1 < n {
                            0.5 * self.bc[s + 1][i][c]
                        } else {
                            0.0
                        };
                        self.bc[s][i][c] *= 0.5;
                    }
                }
            }
            if from_rate {
                // Step 0 is linearised at its fixed mean angle: z_0 (the sample at t_{k+1})
                // enters from step 1 on only.
                for i in 0..3 {
                    self.bc[0][i][1] = 0.0;
                    self.bc[0][i][2] = 0.0;
                }
            } else {
                // The measured angles' part of step 0's mean, off its linearisation point.
                let a0 = self.aref[0];
                for i in 0..3 {
                    self.wfree[0][i] += self.bc[0][i][1] * (eta_meas[0] - a0[0])
                        + self.bc[0][i][2] * (eta_meas[1] - a0[1]);
                }
            }
        }
        // Free response (z = 0, i.e. u = u_ref) and its tracking error.
        let mut x = x0;
        for s in 0..n {
            for i in 0..3 {
                let st = self.steps[s][i];
                let (p, v) = (x[i], x[3 + i]);
                let w = self.wfree[s][i];
                x[i] = p + st.a01 * v + st.b0 * w;
                x[3 + i] = st.a11 * v + st.b1 * w;
            }
            let r = &refs[s + 1];
            for i in 0..3 {
                self.efree[s + 1][i] = x[i] - r.pos[i];
                self.efree[s + 1][3 + i] = x[3 + i] - r.vel[i];
            }
        }
        // Per axis: backward sweep S_t = Q_t + A_t' S_{t+1} A_t, lambda_t = Q_t e_t + A_t' lambda_{t+1},
        // then H_w(r, q) = g_{q+1,r}' S_{q+1} b_q and grad_w(r) = b_r' lambda_{r+1}.
        for ax in 0..3 {
            let qw = |s: usize| -> (f64, f64) {
                if s == n {
                    (self.tun.qtx[ax], self.tun.qtx[3 + ax])
                } else {
                    (self.tun.qx[ax], self.tun.qx[3 + ax])
                }
            };
            // S as [s00, s01, s11], lambda as [l0, l1]; svec[t] holds S_t, t = 1..=N.
            let (qp_n, qv_n) = qw(n);
            self.svec[n] = [qp_n, 0.0, qv_n];
            let e = self.efree[n];
            let mut lam = [qp_n * e[ax], qv_n * e[3 + ax]];
            self.gw[ax][n - 1] = {
                let b = self.steps[n - 1][ax];
                b.b0 * lam[0] + b.b1 * lam[1]
            };
            for t in (1..n).rev() {
                let st = self.steps[t][ax];
                let sn = self.svec[t + 1];
                // A = [[1, a01], [0, a11]]; A' S A.
                let s00 = sn[0];
                let s01 = sn[0] * st.a01 + sn[1] * st.a11;
                let s11 = st.a01 * (sn[0] * st.a01 + sn[1] * st.a11)
                    + st.a11 * (sn[1] * st.a01 + sn[2] * st.a11);
                let (qp_t, qv_t) = qw(t);
                self.svec[t] = [s00 + qp_t, s01, s11 + qv_t];
                let e = self.efree[t];
                lam = [
                    qp_t * e[ax] + lam[0],
                    qv_t * e[3 + ax] + st.a01 * lam[0] + st.a11 * lam[1],
                ];
                let b = self.steps[t - 1][ax];
                self.gw[ax][t - 1] = b.b0 * lam[0] + b.b1 * lam[1];
            }
            for q in 0..n {
                let b = self.steps[q][ax];
                let s = self.svec[q + 1];
                self.hq[q] = [s[0] * b.b0 + s[1] * b.b1, s[1] * b.b0 + s[2] * b.b1];
            }
            let hw = &mut self.hw;
            for q in 0..n {
                let st = self.steps[q][ax];
                // Advance the column: g_{q+1,r} = A_q g_{q,r} for r < q, g_{q+1,q} = b_q.
                for r in 0..q {
                    let gv = self.gcol[r];
                    self.gcol[r] = [gv[0] + st.a01 * gv[1], st.a11 * gv[1]];
                }
                self.gcol[q] = [st.b0, st.b1];
                let h = self.hq[q];
                for r in 0..=q {
                    let gv = self.gcol[r];
                    hw[r * n + q][ax] = gv[0] * h[0] + gv[1] * h[1];
                }
            }
        }
        self.assemble_hessian();
        // q and b.
        let qdu = self.tun.qdu;
        let umin = [self.tun.t_min, -self.tun.angle_max, -self.tun.angle_max];
        let umax = [self.tun.t_max, self.tun.angle_max, self.tun.angle_max];
        let du = [self.tun.dt_max, self.tun.dangle_max, self.tun.dangle_max];
        for s in 0..n {
            for c in 0..3 {
                let j = 3 * s + c;
                let prev = if s == 0 {
                    self.u_prev[c]
                } else {
                    self.uref[s - 1][c]
                };
                let dref = self.uref[s][c] - prev;
                let dref_next = if s + 1 < n {
                    self.uref[s + 1][c] - self.uref[s][c]
                } else {
                    0.0
                };
                let mut gq = qdu[c] * (dref - dref_next);
                for ax in 0..3 {
                    gq += self.gw[ax][s] * self.bc[s][ax][c];
                    if sampled && s + 1 < n {
                        gq += self.gw[ax][s + 1] * self.bc_next[s][ax][c];
                    }
                }
                self.qz[j] = gq;
                let row = 4 * j;
                self.qp.b[row] = umax[c] - self.uref[s][c];
                self.qp.b[row + 1] = self.uref[s][c] - umin[c];
                self.qp.b[row + 2] = du[c] - dref;
                self.qp.b[row + 3] = du[c] + dref;
            }
        }
        self.reduce();
    }

    /// `P = M' P_z M` straight into the knot variables, without forming `P_z` (`3Np x 3Np`):
    /// for each pair of horizon steps `r <= q` the `3 x 3` block
    /// `B = sum_ax H_w,ax(r, q) b_r,ax b_q,ax'` (`b_s,ax` the input row of axis `ax`, `bc`) is
    /// spread onto the knots of `r` and `q` with their interpolation weights. Pairs `r < q` and
    /// half of each `r = q` block go into `p_acc`, so `P = p_acc + p_acc' + M' D M`. Same
    /// figures as forming `P_z` (to rounding), at about a third of the time (issue: performance).
    fn assemble_hessian(&mut self) {
        let n = self.n;
        let nv = 3 * self.knots.len();
        let acc = &mut self.p_acc[..];
        acc.fill(0.0);
        let hw = &self.hw[..];
        let bc = &self.bc[..];
        let bn = &self.bc_next[..];
        let spread = &self.spread[..];
        let sampled = self.tun.sampled_angles;
        // H_w(i, j) for any i, j < n (stored for i <= j).
        let hij = |i: usize, j: usize| hw[i.min(j) * n + i.max(j)];
        for r in 0..n {
            let br = bc[r];
            let sr = spread[r];
            for q in r..n {
                let h = hw[r * n + q];
                let bq = bc[q];
                let mut blk = [[0.0; 3]; 3];
                if sampled {
                    // z_r enters w_r (bc) and w_{r+1} (bc_next), and so does z_q: four H_w terms.
                    let zero = [0.0; 3];
                    let h01 = if q + 1 < n { hij(r, q + 1) } else { zero };
                    let h10 = if r + 1 < n { hij(r + 1, q) } else { zero };
                    let h11 = if q + 1 < n { hij(r + 1, q + 1) } else { zero };
                    let (bnr, bnq) = (bn[r], bn[q]);
                    for ax in 0..3 {
                        let x: [f64; 3] =
                            std::array::from_fn(|c| h[ax] * bq[ax][c] + h01[ax] * bnq[ax][c]);
                        let y: [f64; 3] =
                            std::array::from_fn(|c| h10[ax] * bq[ax][c] + h11[ax] * bnq[ax][c]);
                        for (c1, row) in blk.iter_mut().enumerate() {
                            let (a, b) = (br[ax][c1], bnr[ax][c1]);
                            for (c2, v) in row.iter_mut().enumerate() {
                                *v += a * x[c2] + b * y[c2];
                            }
                        }
                    }
                } else {
                    for ax in 0..3 {
                        let hr = [h[ax] * br[ax][0], h[ax] * br[ax][1], h[ax] * br[ax][2]];
                        for (row, &hc) in blk.iter_mut().zip(&hr) {
                            for (v, &b) in row.iter_mut().zip(&bq[ax]) {
                                *v += hc * b;
                            }
                        }
                    }
                }
                let half = if r == q { 0.5 } else { 1.0 };
                let sq = spread[q];
                for (&kr, &wr) in sr.knots[..sr.len].iter().zip(&sr.weights) {
                    for (&kq, &wq) in sq.knots[..sq.len].iter().zip(&sq.weights) {
                        let w = half * wr * wq;
                        for (c1, row) in blk.iter().enumerate() {
                            let at = (3 * kr + c1) * nv + 3 * kq;
                            for (a, &v) in acc[at..at + 3].iter_mut().zip(row) {
                                *a += w * v;
                            }
                        }
                    }
                }
            }
        }
        let pc = match &self.saturated {
            Some(sat) if sat.active => &sat.p_const,
            _ => &self.p_const,
        };
        for j in 0..nv {
            for i in 0..=j {
                self.qp.p[upper_index(i, j)] = acc[i * nv + j] + acc[j * nv + i] + pc[i * nv + j];
            }
        }
    }

    /// `q = M' q_z`.
    fn reduce(&mut self) {
        self.qp.q.fill(0.0);
        for (s, sp) in self.spread.iter().enumerate() {
            for (&k, &w) in sp.knots[..sp.len].iter().zip(&sp.weights) {
                for c in 0..3 {
                    self.qp.q[3 * k + c] += w * self.qz[3 * s + c];
                }
            }
        }
    }

    /// One step: solve, or on failure shift the previous plan; then clip the first input into
    /// its box and rate bounds (the solver's ~1e-8 tolerance is coarser than the 1e-9 violation
    /// count) and make it the applied input.
    pub fn step(
        &mut self,
        x0: [f64; 6],
        eta_meas: [f64; 3],
        eta_dot_meas: [f64; 3],
        refs: &[RefSample],
        d_hat: [f64; 3],
    ) -> LayerStats {
        self.prepare(x0, eta_meas, eta_dot_meas, refs, d_hat);
        let stats = self.qp.solve(true);
        if stats.status == SolveStatus::Failed {
            self.plan.copy_within(1.., 0);
        } else {
            for (s, sp) in self.spread.iter().enumerate() {
                for c in 0..3 {
                    self.plan[s][c] = sp.interpolate(&self.qp.x, c) + self.uref[s][c];
                }
            }
        }
        let umin = [self.tun.t_min, -self.tun.angle_max, -self.tun.angle_max];
        let umax = [self.tun.t_max, self.tun.angle_max, self.tun.angle_max];
        let du = [self.tun.dt_max, self.tun.dangle_max, self.tun.dangle_max];
        for c in 0..3 {
            // `u_prev` is inside `[umin, umax]` (`set_previous_*` and `load` clip it there, and
            // so does this clip), so `lo <= u_prev <= hi`: the clamp is ordered.
            let lo = umin[c].max(self.u_prev[c] - du[c]);
            let hi = umax[c].min(self.u_prev[c] + du[c]);
            let v = self.plan[0][c];
            self.plan[0][c] = if v.is_nan() {
                self.u_prev[c]
            } else {
                v.clamp(lo, hi)
            };
        }
        self.u_prev = self.plan[0];
        if let Some(sat) = &mut self.saturated {
            // An applied input at its box bound is the large-signal regime; the scaled weights
            // from the next step on, until `hold` steps in a row without one (hysteresis: a
            // swing leaves the bound between its reversals).
            if at_a_box_bound(&self.tun, self.u_prev) {
                sat.off = 0;
                sat.active = true;
            } else {
                sat.off = sat.off.saturating_add(1);
                sat.active = sat.active && sat.off < sat.hold;
            }
        }
        stats
    }

    /// Sets the previous thrust `u_{-1}[0]` and the thrust of the (not yet used) plan; only
    /// meaningful before the first step (`Controller::set_previous_thrust`).
    ///
    /// A thrust outside `[T_min, T_max]` starts from the nearest bound, and a non-finite one is
    /// ignored, as by the baselines: the first QP's rate rows are taken against `u_{-1}`, so a
    /// `u_{-1}` more than `dT_max` outside the box would make it infeasible, and keeping `u_{-1}`
    /// inside the box is what orders the clip in `step` (docs/design.md §11).
    pub fn set_previous_thrust(&mut self, thrust: f64) {
        if !thrust.is_finite() {
            return;
        }
        let thrust = thrust.clamp(self.tun.t_min, self.tun.t_max);
        self.u_prev[0] = thrust;
        for u in &mut self.plan {
            u[0] = thrust;
        }
    }

    /// Sets the previous planned angles `u_{-1}[1..3]` and those of the (not yet used) plan,
    /// clipped into the angle box: a start off the reference plans from the measured tilt
    /// (docs/design.md §4.6). Only meaningful before the first step.
    pub fn set_previous_angles(&mut self, angles: [f64; 2]) {
        let a = self.tun.angle_max;
        for (c, v) in angles.iter().enumerate() {
            if v.is_finite() {
                let v = v.clamp(-a, a);
                self.u_prev[1 + c] = v;
                for u in &mut self.plan {
                    u[1 + c] = v;
                }
            }
        }
    }

    pub fn reset(&mut self) {
        let hover = [self.model.hover_thrust(), 0.0, 0.0];
        self.plan.fill(hover);
        self.u_prev = hover;
        if let Some(sat) = &mut self.saturated {
            sat.active = false;
            sat.off = 0;
        }
    }

    /// `u_prev` then the plan, `3 (Np + 1)` values.
    pub fn save(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(&self.u_prev);
        for u in &self.plan {
            out.extend_from_slice(u);
        }
        self.qp.save(out);
        if let Some(sat) = &self.saturated {
            out.push(f64::from(u8::from(sat.active)));
            out.push(f64::from(sat.off));
        }
    }

    pub fn state_len(&self) -> usize {
        3 * (self.n + 1) + self.qp.state_len() + if self.saturated.is_some() { 2 } else { 0 }
    }

    pub fn load(&mut self, s: &[f64]) {
        self.u_prev.copy_from_slice(&s[..3]);
        // Keep `u_{-1}` inside the input box (a saved state always is; a hand-made one may not
        // be), which orders the clip in `step`.
        let a = self.tun.angle_max;
        self.u_prev[0] = self.u_prev[0].clamp(self.tun.t_min, self.tun.t_max);
        self.u_prev[1] = self.u_prev[1].clamp(-a, a);
        self.u_prev[2] = self.u_prev[2].clamp(-a, a);
        for (k, u) in self.plan.iter_mut().enumerate() {
            u.copy_from_slice(&s[3 + 3 * k..6 + 3 * k]);
        }
        let k = 3 * (self.n + 1);
        let nq = self.qp.state_len();
        self.qp.load(&s[k..k + nq]);
        if let Some(sat) = &mut self.saturated {
            // A saved state has 0 or 1 and a count; anything else reads as its nearest meaning.
            sat.active = s[k + nq] >= 0.5;
            sat.off = s[k + nq + 1].clamp(0.0, f64::from(u32::MAX)) as u32;
        }
    }
}

/// Steps carrying a decision variable (move blocking, linear interpolation in between): every
/// step up to `FREE_STEPS - 1`, which covers the torque layer's `phi*(k+1..=k+8)`, then every
/// `BLOCK`-th step, always including the last (`Np = 20`: steps 0-8, 11, 14, 17, 19, so 39
/// variables instead of 60). The interpolated inputs keep the per-step box and rate
/// constraints exact: they stay rows on every step, not only on the knots. The dense
/// Hessian's size sets the factorisation cost; measured on scenario 1, the attitude solve
/// takes about half the time (fastest steps 300 us against 580-660 us on the loaded 2-core
/// machine) and the closed-loop IAE moves in the 4th digit (README, solver notes).
pub const FREE_STEPS: usize = 9;
pub const BLOCK: usize = 3;

fn knot_steps(n: usize) -> Vec<usize> {
    let mut k: Vec<usize> = (0..n.min(FREE_STEPS)).collect();
    let mut s = FREE_STEPS - 1 + BLOCK;
    while s < n - 1 {
        k.push(s);
        s += BLOCK;
    }
    if *k.last().unwrap_or(&0) != n - 1 {
        k.push(n - 1);
    }
    k
}

/// The knots (one or two) a horizon step's input deviation interpolates, with their weights.
#[derive(Clone, Copy, Debug)]
struct Spread {
    knots: [usize; 2],
    weights: [f64; 2],
    len: usize,
}

impl Spread {
    fn new(b: usize, w: f64) -> Self {
        if w == 0.0 {
            Self {
                knots: [b, b],
                weights: [1.0, 0.0],
                len: 1,
            }
        } else {
            Self {
                knots: [b, b + 1],
                weights: [1.0 - w, w],
                len: 2,
            }
        }
    }

    /// The step's value of input `c` from the knot values `x` (`3 K`, knot-major).
    fn interpolate(&self, x: &[f64], c: usize) -> f64 {
        let mut v = self.weights[0] * x[3 * self.knots[0] + c];
        if self.len == 2 {
            v += self.weights[1] * x[3 * self.knots[1] + c];
        }
        v
    }
}

/// `M' D M` (dense `nv x nv`, both triangles) of the input weights of eq. 7-9:
/// `sum_s |z_s|^2_Qu + |z_s - z_{s-1}|^2_Qdu` (the `s = 0` rate term's `u_{-1}` part is in `q`).
fn input_weight_hessian(tun: &AttitudeTuning, spread: &[Spread], nv: usize) -> Vec<f64> {
    let n = spread.len();
    let (qu, qdu) = (tun.qu, tun.qdu);
    let mut p = vec![0.0; nv * nv];
    let mut add = |s1: usize, s2: usize, c: usize, v: f64| {
        let (a, b) = (spread[s1], spread[s2]);
        for (&k1, &w1) in a.knots[..a.len].iter().zip(&a.weights) {
            for (&k2, &w2) in b.knots[..b.len].iter().zip(&b.weights) {
                p[(3 * k1 + c) * nv + 3 * k2 + c] += w1 * w2 * v;
            }
        }
    };
    for s in 0..n {
        for c in 0..3 {
            add(
                s,
                s,
                c,
                qu[c] + if s + 1 < n { 2.0 * qdu[c] } else { qdu[c] },
            );
            if s + 1 < n {
                add(s, s + 1, c, -qdu[c]);
                add(s + 1, s, c, -qdu[c]);
            }
        }
    }
    p
}

fn identity_upper(n: usize) -> Vec<f64> {
    let mut v = vec![0.0; n * (n + 1) / 2];
    for j in 0..n {
        v[upper_index(j, j)] = 1.0;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ZOH coefficients match a fine Euler integration of `v' = D v + w`, `p' = v`.
    #[test]
    fn zoh_matches_integration() {
        for slope in [0.0, -1e-6, -0.3, -5.0] {
            let dt = 0.01;
            let st = AxisStep::zoh(slope, dt);
            let (mut p, mut v) = (0.3, -0.7);
            let w = 1.7;
            // RK4 is exact to rounding here (the error term is (slope h)^4 ~ 1e-20).
            let k = 1000;
            let h = dt / k as f64;
            let f = |v: f64| slope * v + w;
            for _ in 0..k {
                let k1 = (v, f(v));
                let k2 = (v + 0.5 * h * k1.1, f(v + 0.5 * h * k1.1));
                let k3 = (v + 0.5 * h * k2.1, f(v + 0.5 * h * k2.1));
                let k4 = (v + h * k3.1, f(v + h * k3.1));
                p += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                v += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            }
            let pz = 0.3 + st.a01 * -0.7 + st.b0 * w;
            let vz = st.a11 * -0.7 + st.b1 * w;
            assert!((p - pz).abs() < 1e-12, "slope {slope}: p {p} vs {pz}");
            assert!((v - vz).abs() < 1e-12, "slope {slope}: v {v} vs {vz}");
        }
    }

    /// The condensed `P`, `q` reproduce the cost of eq. 7-9 evaluated by simulating the
    /// linearised ZOH model: `J(z) - J(0) = z'Pz + 2 q'z` (`P`, `q` are `H`, `g` of
    /// `J = z'Hz + 2 g'z + c`), for a few input deviations `z`, off the reference.
    #[test]
    fn condensed_cost_matches_simulation() {
        condensed_cost_matches_simulation_with(false);
    }

    /// The same with sampled angles (docs/design.md §5.8): step `s` applies `z_s` through `bc`
    /// and `z_{s-1}` through `bc_next`.
    #[test]
    fn condensed_cost_matches_simulation_with_sampled_angles() {
        condensed_cost_matches_simulation_with(true);
    }

    /// The same with sampled angles and step 0 from the measured rate (`first_step_from_rate`):
    /// `z_0` enters from step 1 on only.
    #[test]
    fn condensed_cost_matches_simulation_with_the_first_step_from_the_rate() {
        condensed_cost_matches_simulation_with_mode(true, true);
    }

    fn condensed_cost_matches_simulation_with(sampled: bool) {
        condensed_cost_matches_simulation_with_mode(sampled, false);
    }

    fn condensed_cost_matches_simulation_with_mode(sampled: bool, from_rate: bool) {
        use crate::reference::{Reference, ReferenceConfig};
        let model = QuadParams::default();
        let reference = Reference::new(&ReferenceConfig::default(), &model).unwrap();
        let mut tun = crate::tuning::Tuning::default_tuning().attitude;
        tun.qdu = [0.3, 0.2, 0.1];
        tun.sampled_angles = sampled;
        tun.first_step_from_rate = from_rate;
        let n = tun.np;
        let dt = 0.01;
        let t0 = 2.0;
        let refs: Vec<RefSample> = (0..=n)
            .map(|s| reference.sample(t0 + s as f64 * dt))
            .collect();
        let mut mpc = AttitudeMpc::new(&tun, dt, &model, &refs, QpSolver::default()).unwrap();
        mpc.u_prev = [5.0, 0.01, -0.02];
        let r0 = &refs[0];
        let x0 = [
            r0.pos[0] + 0.01,
            r0.pos[1] - 0.02,
            r0.pos[2] + 0.005,
            r0.vel[0] - 0.03,
            r0.vel[1] + 0.01,
            r0.vel[2],
        ];
        let d_hat = [0.05, -0.02, 0.01];
        mpc.prepare(x0, [0.004, -0.003, 0.01], [0.02, -0.03, 0.01], &refs, d_hat);
        let cost = |z: &[f64]| -> f64 {
            let mut x = x0;
            let mut j = 0.0;
            for s in 0..n {
                let u: [f64; 3] = std::array::from_fn(|c| z[3 * s + c] + mpc.uref[s][c]);
                let prev = if s == 0 {
                    mpc.u_prev
                } else {
                    std::array::from_fn(|c| z[3 * (s - 1) + c] + mpc.uref[s - 1][c])
                };
                for c in 0..3 {
                    j += tun.qu[c] * z[3 * s + c].powi(2) + tun.qdu[c] * (u[c] - prev[c]).powi(2);
                }
                for i in 0..3 {
                    let st = mpc.steps[s][i];
                    let mut bz: f64 = (0..3).map(|c| mpc.bc[s][i][c] * z[3 * s + c]).sum();
                    if s > 0 {
                        bz += (0..3)
                            .map(|c| mpc.bc_next[s - 1][i][c] * z[3 * (s - 1) + c])
                            .sum::<f64>();
                    }
                    let w = mpc.wfree[s][i] + bz;
                    let (p, v) = (x[i], x[3 + i]);
                    x[i] = p + st.a01 * v + st.b0 * w;
                    x[3 + i] = st.a11 * v + st.b1 * w;
                }
                let q = if s + 1 == n { tun.qtx } else { tun.qx };
                let r = &refs[s + 1];
                for i in 0..3 {
                    j +=
                        q[i] * (x[i] - r.pos[i]).powi(2) + q[3 + i] * (x[3 + i] - r.vel[i]).powi(2);
                }
            }
            j
        };
        let nv = 3 * n;
        let j0 = cost(&vec![0.0; nv]);
        // The blocked problem is the restriction z = M zeta of the full one: its cost is the
        // simulated cost of the interpolated inputs, for a few knot deviations.
        let nk = 3 * mpc.knots.len();
        assert!(nk < nv, "Np = {n} is blocked");
        for trial in 0..3 {
            let zeta: Vec<f64> = (0..nk)
                .map(|k| {
                    0.02 * ((5 * k + 1 + 7 * trial) as f64).cos()
                        * if k % 3 == 0 { 10.0 } else { 1.0 }
                })
                .collect();
            let z: Vec<f64> = (0..nv)
                .map(|i| mpc.spread[i / 3].interpolate(&zeta, i % 3))
                .collect();
            let mut blocked = 0.0;
            for i in 0..nk {
                for j in 0..nk {
                    blocked += zeta[i] * mpc.qp.p[upper_index(i.min(j), i.max(j))] * zeta[j];
                }
                blocked += 2.0 * mpc.qp.q[i] * zeta[i];
            }
            let direct = cost(&z) - j0;
            assert!(
                (blocked - direct).abs() <= 1e-9 * direct.abs().max(1.0),
                "trial {trial}: condensed {blocked} vs simulated {direct}"
            );
        }
    }

    /// Sampled angles (docs/design.md §5.8): the linear model's `w_s` is the nonlinear
    /// acceleration at the step's thrust and the mean of its two angle samples (the first the
    /// measured angles), to second order in the deviations.
    #[test]
    fn sampled_angles_apply_the_mean_of_two_samples() {
        sampled_angles_apply_the_mean_with(false);
    }

    /// The same with step 0 from the measured rate: its mean angle is `eta + eta_dot dt/2`,
    /// whatever the plan.
    #[test]
    fn sampled_angles_from_the_rate_apply_the_measured_mean_at_step_0() {
        sampled_angles_apply_the_mean_with(true);
    }

    fn sampled_angles_apply_the_mean_with(from_rate: bool) {
        use crate::reference::{Reference, ReferenceConfig};
        let model = QuadParams::default();
        let reference = Reference::new(&ReferenceConfig::default(), &model).unwrap();
        let mut tun = crate::tuning::Tuning::default_tuning().attitude;
        tun.sampled_angles = true;
        tun.first_step_from_rate = from_rate;
        let n = tun.np;
        let dt = 0.01;
        let refs: Vec<RefSample> = (0..=n)
            .map(|s| reference.sample(3.0 + s as f64 * dt))
            .collect();
        let mut mpc = AttitudeMpc::new(&tun, dt, &model, &refs, QpSolver::default()).unwrap();
        let r0 = &refs[0];
        let x0 = [
            r0.pos[0], r0.pos[1], r0.pos[2], r0.vel[0], r0.vel[1], r0.vel[2],
        ];
        let psi = 0.02;
        mpc.prepare(x0, [0.0, 0.0, psi], [0.0; 3], &refs, [0.0; 3]);
        // Measured angles a little off the flat ones (the check is to second order), and a
        // measured rate.
        let eta = [mpc.aref[0][0] + 3e-4, mpc.aref[0][1] - 2e-4, psi];
        let eta_dot = [0.02, -0.015, 0.0];
        mpc.prepare(x0, eta, eta_dot, &refs, [0.0; 3]);
        let eps = 1e-4;
        let z: Vec<[f64; 3]> = (0..n)
            .map(|s| std::array::from_fn(|c| eps * ((3 * s + c) as f64 * 0.7).sin()))
            .collect();
        let psi0 = refs[0].eta[2];
        for s in 0..n {
            let u: [f64; 3] = std::array::from_fn(|c| mpc.uref[s][c] + z[s][c]);
            let prev = if s == 0 {
                [eta[0], eta[1]]
            } else {
                [
                    mpc.uref[s - 1][1] + z[s - 1][1],
                    mpc.uref[s - 1][2] + z[s - 1][2],
                ]
            };
            let mean = if s == 0 && from_rate {
                [
                    eta[0] + 0.5 * dt * eta_dot[0],
                    eta[1] + 0.5 * dt * eta_dot[1],
                ]
            } else {
                [0.5 * (prev[0] + u[1]), 0.5 * (prev[1] + u[2])]
            };
            let psi_s = psi + refs[s].eta[2] - psi0;
            let re3 = r_e3([mean[0], mean[1], psi_s]);
            let r = &refs[s];
            let slope = model.drag_jacobian(r.vel);
            let drag = model.drag_force(r.vel);
            for i in 0..3 {
                let f = u[0] / model.m * re3[i] - if i == 2 { model.g } else { 0.0 }
                    + drag[i] / model.m;
                let mut w = mpc.wfree[s][i];
                w += (0..3).map(|c| mpc.bc[s][i][c] * z[s][c]).sum::<f64>();
                if s > 0 {
                    w += (0..3)
                        .map(|c| mpc.bc_next[s - 1][i][c] * z[s - 1][c])
                        .sum::<f64>();
                }
                let lin = w + slope[i] / model.m * r.vel[i];
                assert!(
                    (lin - f).abs() < 1e-6,
                    "step {s} axis {i}: linear {lin} vs nonlinear {f}"
                );
            }
        }
    }

    /// A failed solve (non-finite measurement) keeps the shifted previous plan, reports
    /// `Failed` and applies a finite input within the box and rate bounds.
    #[test]
    fn failed_solve_falls_back_to_the_shifted_plan() {
        use crate::reference::{Reference, ReferenceConfig};
        let model = QuadParams::default();
        let reference = Reference::new(&ReferenceConfig::default(), &model).unwrap();
        let tun = crate::tuning::Tuning::default_tuning().attitude;
        let n = tun.np;
        let dt = 0.01;
        let refs: Vec<RefSample> = (0..=n)
            .map(|s| reference.sample(1.0 + s as f64 * dt))
            .collect();
        let mut mpc = AttitudeMpc::new(&tun, dt, &model, &refs, QpSolver::default()).unwrap();
        let r0 = &refs[0];
        let x0 = [
            r0.pos[0], r0.pos[1], r0.pos[2], r0.vel[0], r0.vel[1], r0.vel[2],
        ];
        assert_ne!(
            mpc.step(x0, [0.0; 3], [0.0; 3], &refs, [0.0; 3]).status,
            SolveStatus::Failed
        );
        let plan = mpc.plan().to_vec();
        let prev = mpc.u_prev();
        let mut bad = x0;
        bad[3] = f64::NAN;
        assert_eq!(
            mpc.step(bad, [0.0; 3], [0.0; 3], &refs, [0.0; 3]).status,
            SolveStatus::Failed
        );
        let du = [tun.dt_max, tun.dangle_max, tun.dangle_max];
        for c in 0..3 {
            let applied = mpc.plan()[0][c];
            assert!(applied.is_finite());
            assert!((applied - prev[c]).abs() <= du[c] * (1.0 + 1e-12));
            assert_eq!(applied, plan[1][c].clamp(prev[c] - du[c], prev[c] + du[c]));
        }
        assert_eq!(&mpc.plan()[1..n - 1], &plan[2..n]);
    }

    /// The large-signal schedule (docs/design.md §5.9): a start 0.5 m off in x asks for the
    /// full pitch, which switches the scaled input weights on, and the next plan is that of the
    /// scaled weights (a layer without the schedule, stepped alike, plans the same until then and
    /// otherwise after); `hold` steps in a row with no applied input at its bound switch them
    /// off; the flag and the count go through `save`/`load`, `reset` clears them, and `paper` has
    /// no schedule (its state is shorter).
    #[test]
    fn saturated_input_weights_switch_at_the_bound_with_hysteresis() {
        use crate::reference::{Reference, ReferenceConfig};
        let model = QuadParams::default();
        let reference = Reference::new(&ReferenceConfig::default(), &model).unwrap();
        let tun = crate::tuning::Tuning::default_tuning().attitude;
        assert_eq!((tun.saturated_qu_factor, tun.saturated_hold), (4.0, 1.0));
        let (n, dt) = (tun.np, 0.01);
        let refs: Vec<RefSample> = (0..=n).map(|s| reference.sample(s as f64 * dt)).collect();
        let mut mpc = AttitudeMpc::new(&tun, dt, &model, &refs, QpSolver::default()).unwrap();
        let fixed = AttitudeTuning {
            saturated_qu_factor: 0.0,
            ..tun
        };
        let mut plain = AttitudeMpc::new(&fixed, dt, &model, &refs, QpSolver::default()).unwrap();
        let r0 = &refs[0];
        let on = |m: &AttitudeMpc| m.saturated.as_ref().map(|s| (s.active, s.off));
        let mut far = [r0.pos[0] - 0.5, r0.pos[1], r0.pos[2], 0.0, 0.0, 0.0];
        let mut k = 0;
        while on(&mpc) != Some((true, 0)) {
            mpc.step(far, [0.0; 3], [0.0; 3], &refs, [0.0; 3]);
            plain.step(far, [0.0; 3], [0.0; 3], &refs, [0.0; 3]);
            assert_eq!(
                mpc.plan(),
                plain.plan(),
                "step {k}: the schedule acted before its trigger"
            );
            k += 1;
            assert!(k < 200, "the pitch never reached its bound");
        }
        assert!(at_a_box_bound(&tun, mpc.u_prev()));
        assert!(mpc.u_prev()[2].abs() >= tun.angle_max * (1.0 - AT_BOUND_REL));
        let mut twin = AttitudeMpc::new(&tun, dt, &model, &refs, QpSolver::default()).unwrap();
        let mut st = Vec::new();
        mpc.save(&mut st);
        twin.load(&st);
        mpc.step(far, [0.0; 3], [0.0; 3], &refs, [0.0; 3]);
        plain.step(far, [0.0; 3], [0.0; 3], &refs, [0.0; 3]);
        assert_ne!(mpc.plan(), plain.plan(), "the scaled weights were not used");
        twin.step(far, [0.0; 3], [0.0; 3], &refs, [0.0; 3]);
        assert_eq!(
            twin.plan(),
            mpc.plan(),
            "a loaded state plans as the original"
        );
        let mut saved = Vec::new();
        mpc.save(&mut saved);
        assert_eq!(saved.len(), mpc.state_len());
        assert_eq!(&saved[saved.len() - 2..], &[1.0, 0.0]);
        // On the reference, with the plan brought back: off after exactly `hold` steps off the
        // bound.
        far = [r0.pos[0], r0.pos[1], r0.pos[2], 0.0, 0.0, 0.0];
        let hold = (tun.saturated_hold / dt).round() as u32;
        let mut steps_off = 0;
        for _ in 0..2000 {
            mpc.step(far, [0.0; 3], [0.0; 3], &refs, [0.0; 3]);
            steps_off = if at_a_box_bound(&tun, mpc.u_prev()) {
                0
            } else {
                steps_off + 1
            };
            assert_eq!(on(&mpc), Some((steps_off < hold, steps_off)));
            if steps_off > hold {
                break;
            }
        }
        assert_eq!(on(&mpc).map(|s| s.0), Some(false));
        let mut other = AttitudeMpc::new(&tun, dt, &model, &refs, QpSolver::default()).unwrap();
        other.load(&saved);
        assert_eq!(on(&other), Some((true, 0)));
        other.reset();
        assert_eq!(on(&other), Some((false, 0)));
        let paper = crate::tuning::Tuning::paper().attitude;
        let p = AttitudeMpc::new(&paper, dt, &model, &refs[..=paper.np], QpSolver::default());
        assert!(p.unwrap().saturated.is_none());
    }

    /// The input Jacobian matches central differences of `(T/m) R e3`.
    #[test]
    fn input_jacobian_matches_differences() {
        let m = 0.5;
        let u = [5.1, 0.07, -0.04];
        let psi = 0.3;
        let jac = input_jacobian(m, u, psi);
        let f = |u: [f64; 3]| -> [f64; 3] {
            let r = r_e3([u[1], u[2], psi]);
            r.map(|x| u[0] / m * x)
        };
        for c in 0..3 {
            let h = 1e-6;
            let mut up = u;
            let mut um = u;
            up[c] += h;
            um[c] -= h;
            let (fp, fm) = (f(up), f(um));
            for i in 0..3 {
                let d = (fp[i] - fm[i]) / (2.0 * h);
                assert!(
                    (d - jac[i][c]).abs() < 1e-7,
                    "d f_{i}/d u_{c}: {d} vs {}",
                    jac[i][c]
                );
            }
        }
    }
}
