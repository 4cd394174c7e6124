//! Lower layer: CTC-MPC torque controller (docs/design.md §6, paper 3.2, eq. 10-15).
//!
//! After the computed torque (eq. 11) each axis is a double integrator `eta_ddot = tau'`, so the
//! layer is three decoupled QPs, one per axis, each with horizon `Np`. Discretisation: exact ZOH,
//! `eta+ = eta + dt eta_dot + dt^2/2 tau'`, `eta_dot+ = eta_dot + dt tau'`. This departs from the
//! paper's Euler form (eq. 14, `eta+ = eta + dt eta_dot`), which ignores the effect of `tau'(k)`
//! on `eta(k+1)`; the ZOH form is what the plant does under a held `tau'`.
//!
//! Index alignment ("same", docs/design.md §9): the predicted `eta(k+s)`, `s = 1..Np`, tracks the attitude
//! layer's planned `phi*(k+s)`, `theta*(k+s)` (its input applied over `[t_{k+s}, t_{k+s+1}]`),
//! which is why the attitude horizon must be at least `Np + 1`. The yaw tracks the flat
//! `psi_ref(t_{k+s})`. The `eta_dot(k+s)` reference is the flat `eta_dot_ref(t_{k+s})` (docs/design.md §9:
//! differences of `phi*` diverged) and the `tau'(k+s)` reference, `s = 0..Np-1`, the flat
//! `eta_ddot_ref(t_{k+s})`.
//!
//! Cost per axis: `sum_{s=1}^{Np-1} qx_eta e_eta(s)^2 + qx_rate e_rate(s)^2` + the same with `Qtx`
//! at `s = Np`, `+ sum_{s=0}^{Np-1} Qu (tau'_s - tau'_ref,s)^2 + Qdu (tau'_s - tau'_{s-1})^2`,
//! plus `slack_weight` times the sum of the slacks (an exact L1 penalty). With
//! `TorqueTuning::terminal_lqr_qu` (off in every tuning) the terminal term of roll and pitch is
//! instead the full quadratic `[e_eta; e_rate]' P [e_eta; e_rate]` at `s = Np`, `P` the DARE
//! cost-to-go of the axis (cross term included): the 80 ms horizon cannot see that braking a
//! 10 °/s angle rate at `taup_max` takes 0.6 s (docs/region-of-attraction.md, "Tried and
//! rejected"), and a slow LQR's cost-to-go values the end state by what stopping costs. With
//! `TorqueTuning::terminal_lqr_schedule` that terminal term is used only in the large-signal
//! regime (docs/design.md §6.5), per axis: from the step after an applied `tau'` at its bound
//! until it has stayed off the bound for `terminal_lqr_hold`. Each variant has its own
//! constant Hessian, so a scheduled axis keeps two prepared QPs and a switch only hands the fast
//! path's active set from one to the other.
//! Constraints: `|tau'| <= taup_max` and `|tau'_s - tau'_{s-1}| <= dtaup_max` hard (the first
//! against the `tau'` applied at the previous sample, 0 at the start); the per-step angle change
//! (`dangle_max` for roll and pitch, `dpsi_max` for yaw, the first against the measured angle)
//! and, for roll and pitch, `|eta| <= angle_max`, soft with nonnegative slacks per predicted step.
//! Every QP is feasible (the inputs alone satisfy their hard bounds by holding `tau'_{-1}`).
//! The Hessian is constant; only `q` and `b` change.

use super::qp::{FastRow, Qp, csc_from_dense, dense_upper_leading, upper_index};
use crate::controller::{ControllerError, LayerStats, SolveStatus};
use crate::tuning::QpSolver;
use crate::tuning::TorqueTuning;

/// Per-step data of one axis.
pub struct AxisInput<'a> {
    /// Measured angle and rate at `t_k`.
    pub eta0: f64,
    pub rate0: f64,
    /// References at `s = 1..=Np` (index `s - 1`).
    pub eta_ref: &'a [f64],
    pub rate_ref: &'a [f64],
    /// `tau'` references at `s = 0..Np-1`.
    pub taup_ref: &'a [f64],
}

/// Relative tolerance of "the applied `tau'` sits at its bound" (the schedule's trigger):
/// the clip in `step_axis` puts a saturated input exactly on `taup_max`, a solve riding the
/// bound lands within rounding of it, and the violation count's tolerance is 1e-9 relative
/// too (docs/metrics.md §4.4).
pub const AT_BOUND_REL: f64 = 1e-9;

/// The scheduled braking-aware terminal cost of one axis (roll, pitch;
/// `TorqueTuning::terminal_lqr_schedule`, docs/design.md §6.5).
struct Braking {
    /// The axis's QP with the DARE terminal weights: its own constant Hessian, factorised once,
    /// so a switch costs no factorisation.
    qp: Qp,
    qta: f64,
    qtr: f64,
    qtc: f64,
    /// The next solve uses `qp`.
    active: bool,
    /// The last solve used `qp` (`axis_qp`, `mpc::record`).
    last: bool,
    /// Consecutive applied steps off the `tau'` bound since the last one at it.
    off: u32,
    /// Steps off the bound after which the axis returns to the printed weights
    /// (`terminal_lqr_hold` in samples).
    hold: u32,
    /// Scratch for handing the fast path's active set to the other QP at a switch (its
    /// capacity reserved at construction, so a step allocates nothing).
    hint: Vec<f64>,
}

struct Axis {
    /// The QP with the printed terminal weights (the DARE ones if `terminal_lqr_qu` is on
    /// unscheduled).
    qp: Qp,
    /// The scheduled DARE variant (roll and pitch with `terminal_lqr_schedule`).
    braking: Option<Braking>,
    /// Soft angle bound on this axis (roll, pitch), none on yaw.
    bounded: bool,
    dangle_max: f64,
    /// Weights: angle and rate at `s < Np`, and at `s = Np`; input and input rate.
    qa: f64,
    qr: f64,
    qta: f64,
    qtr: f64,
    /// Weight of the terminal cross term `2 e_eta e_rate` (`terminal_lqr_qu`; 0 otherwise).
    qtc: f64,
    qu: f64,
    qdu: f64,
    plan: Vec<f64>,
    prev: f64,
}

/// Terminal weights `(P11, P22, P12)` of one axis: the DARE solution of its ZOH double
/// integrator with the stage weights `qa`, `qr` and the input weight `r`
/// (`TorqueTuning::terminal_lqr_qu`). `x'Px` is the cost-to-go of the LQR law from the state at
/// `s = Np` (its own stage term included), so with `r = Qu` and no active bound the QP's first
/// input is the LQR's (tested below); a larger `r` values the end state by the cost of a slower
/// law that stays within the `tau'` bound.
fn terminal_lqr(dt: f64, qa: f64, qr: f64, r: f64) -> Result<(f64, f64, f64), ControllerError> {
    use nalgebra::DMatrix;
    let a = DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.5 * dt * dt, dt]);
    let q = DMatrix::from_row_slice(2, 2, &[qa, 0.0, 0.0, qr]);
    let rm = DMatrix::from_element(1, 1, r);
    let sol = crate::riccati::solve_dare(&a, &b, &q, &rm)
        .map_err(|e| ControllerError::Config(format!("torque-layer terminal LQR: {e}")))?;
    Ok((sol.p[(0, 0)], sol.p[(1, 1)], sol.p[(0, 1)]))
}

pub struct TorqueMpc {
    n: usize,
    dt: f64,
    tun: TorqueTuning,
    slack_weight: f64,
    axes: [Axis; 3],
    /// `G_eta[s-1][r]`: coefficient of `tau'_r` in `eta(k+s)`, row-major `Np x Np`.
    g_eta: Vec<f64>,
}

impl TorqueMpc {
    /// The QP of axis `ax` (0 roll, 1 pitch, 2 yaw; its data are those of the last solve):
    /// `mpc::record`.
    pub(crate) fn axis_qp(&self, ax: usize) -> &Qp {
        let a = &self.axes[ax];
        match &a.braking {
            Some(b) if b.last => &b.qp,
            _ => &a.qp,
        }
    }

    /// Whether the next solve of roll and pitch uses the scheduled DARE terminal weights
    /// (`terminal_lqr_schedule`; `false` without it).
    pub fn braking(&self) -> [bool; 2] {
        std::array::from_fn(|ax| self.axes[ax].braking.as_ref().is_some_and(|b| b.active))
    }
}

impl TorqueMpc {
    pub fn new(
        tun: &TorqueTuning,
        dt: f64,
        slack_weight: f64,
        solver: QpSolver,
    ) -> Result<Self, ControllerError> {
        let n = tun.np;
        let mut g_eta = vec![0.0; n * n];
        for s in 1..=n {
            for r in 0..s {
                g_eta[(s - 1) * n + r] = dt * dt * ((s - r) as f64 - 0.5);
            }
        }
        let build = |ax: usize| -> Result<Axis, ControllerError> {
            let bounded = ax < 2;
            let nv = if bounded { 3 * n } else { 2 * n };
            let m = if bounded { 10 * n } else { 7 * n };
            let mut a = vec![0.0; m * nv];
            let mut set = |i: usize, j: usize, v: f64| a[i * nv + j] = v;
            for r in 0..n {
                set(r, r, 1.0);
                set(n + r, r, -1.0);
                set(2 * n + r, r, 1.0);
                set(3 * n + r, r, -1.0);
                if r > 0 {
                    set(2 * n + r, r - 1, -1.0);
                    set(3 * n + r, r - 1, 1.0);
                }
            }
            // Angle change eta(k+s) - eta(k+s-1) = dt eta_dot(k+s-1) + dt^2/2 tau'_{s-1}:
            // dt^2 on tau'_r for r < s-1, dt^2/2 on tau'_{s-1}. Slack rho_s at column n + s - 1.
            for s in 1..=n {
                for r in 0..s {
                    let c = if r + 1 == s { 0.5 * dt * dt } else { dt * dt };
                    set(4 * n + s - 1, r, c);
                    set(5 * n + s - 1, r, -c);
                }
                set(4 * n + s - 1, n + s - 1, -1.0);
                set(5 * n + s - 1, n + s - 1, -1.0);
                set(6 * n + s - 1, n + s - 1, -1.0);
                if bounded {
                    for r in 0..s {
                        let c = g_eta[(s - 1) * n + r];
                        set(7 * n + s - 1, r, c);
                        set(8 * n + s - 1, r, -c);
                    }
                    set(7 * n + s - 1, 2 * n + s - 1, -1.0);
                    set(8 * n + s - 1, 2 * n + s - 1, -1.0);
                    set(9 * n + s - 1, 2 * n + s - 1, -1.0);
                }
            }
            let qa = tun.qx[ax];
            let qr = tun.qx[3 + ax];
            // Roll and pitch only: the horizontal cycle is theirs, and the yaw keeps its
            // printed terminal weights (its clairvoyant floor, docs/region-of-attraction.md).
            let lqr = bounded && tun.terminal_lqr_qu > 0.0;
            let scheduled = lqr && tun.terminal_lqr_schedule;
            let printed = (tun.qtx[ax], tun.qtx[3 + ax], 0.0);
            let dare = if lqr {
                Some(terminal_lqr(dt, qa, qr, tun.terminal_lqr_qu)?)
            } else {
                None
            };
            let (qta, qtr, qtc) = match dare {
                Some(d) if !scheduled => d,
                _ => printed,
            };
            let qu = tun.qu[ax];
            let qdu = tun.qdu[ax];
            // Constant Hessian of J (P = 2 H in the 1/2 z'Pz form) for terminal weights
            // `(qta, qtr, qtc)`.
            let hessian = |(qta, qtr, qtc): (f64, f64, f64)| {
                let mut p = vec![0.0; n * (n + 1) / 2];
                for j in 0..n {
                    for i in 0..=j {
                        let mut h = 0.0;
                        for s in 1..=n {
                            let (wa, wr) = if s == n { (qta, qtr) } else { (qa, qr) };
                            // eta_dot(k+s) = eta_dot0 + dt sum_{r<s} tau'_r.
                            let gr_i = if i < s { dt } else { 0.0 };
                            let gr_j = if j < s { dt } else { 0.0 };
                            h += wa * g_eta[(s - 1) * n + i] * g_eta[(s - 1) * n + j]
                                + wr * gr_i * gr_j;
                            // Only with the option, so the default Hessian is bitwise the old one.
                            if s == n && qtc != 0.0 {
                                h += qtc
                                    * (g_eta[(s - 1) * n + i] * gr_j
                                        + gr_i * g_eta[(s - 1) * n + j]);
                            }
                        }
                        if i == j {
                            h += qu + if j + 1 < n { 2.0 * qdu } else { qdu };
                        } else if i + 1 == j {
                            h -= qdu;
                        }
                        p[upper_index(i, j)] = 2.0 * h;
                    }
                }
                p
            };
            let mut q = vec![0.0; nv];
            q[n..].fill(slack_weight);
            // The planned changes stay within `1 - dangle_margin` of the bound (0 in both
            // tunings: the printed bound itself).
            let dangle_max = (1.0 - tun.dangle_margin)
                * if bounded {
                    tun.dangle_max
                } else {
                    tun.dpsi_max
                };
            let mut b = vec![0.0; m];
            b[..2 * n].fill(tun.taup_max);
            b[2 * n..4 * n].fill(tun.dtaup_max);
            b[4 * n..6 * n].fill(dangle_max);
            if bounded {
                b[7 * n..9 * n].fill(tun.angle_max);
            }
            // The fast path over tau' alone: the box and the rate rows hard, the angle-change
            // and angle rows soft with their slack's weight (exact L1, no slack variables).
            let mut fast_rows = Vec::with_capacity(4 * n);
            for r in 0..n {
                for k in [0, 2] {
                    fast_rows.push(FastRow {
                        upper: k * n + r,
                        lower: Some((k + 1) * n + r),
                        slack: None,
                    });
                }
                fast_rows.push(FastRow {
                    upper: 4 * n + r,
                    lower: Some(5 * n + r),
                    slack: Some(n + r),
                });
                if bounded {
                    fast_rows.push(FastRow {
                        upper: 7 * n + r,
                        lower: Some(8 * n + r),
                        slack: Some(2 * n + r),
                    });
                }
            }
            let a = csc_from_dense(m, nv, &a);
            let make_qp = |p: Vec<f64>| {
                Qp::new(
                    "torque",
                    dense_upper_leading(nv, n, p),
                    q.clone(),
                    a.clone(),
                    b.clone(),
                    100,
                    (solver == QpSolver::ActiveSet).then_some((n, fast_rows.as_slice())),
                )
            };
            let qp = make_qp(hessian((qta, qtr, qtc)))?;
            let braking = match dare {
                Some(d) if scheduled => {
                    let qp = make_qp(hessian(d))?;
                    let hint = Vec::with_capacity(qp.state_len());
                    Some(Braking {
                        qp,
                        qta: d.0,
                        qtr: d.1,
                        qtc: d.2,
                        active: false,
                        last: false,
                        off: 0,
                        // Whole samples; validated to at most 60 s, so the count fits.
                        hold: (tun.terminal_lqr_hold / dt).round() as u32,
                        hint,
                    })
                }
                _ => None,
            };
            Ok(Axis {
                qp,
                braking,
                bounded,
                dangle_max,
                qa,
                qr,
                qta,
                qtr,
                qtc,
                qu,
                qdu,
                plan: vec![0.0; n],
                prev: 0.0,
            })
        };
        Ok(Self {
            n,
            dt,
            tun: *tun,
            slack_weight,
            axes: [build(0)?, build(1)?, build(2)?],
            g_eta,
        })
    }

    pub fn horizon(&self) -> usize {
        self.n
    }

    /// Solves axis `ax` (0 roll, 1 pitch, 2 yaw) and returns the clipped `tau'` to apply.
    pub fn step_axis(&mut self, ax: usize, inp: &AxisInput) -> (f64, LayerStats) {
        let n = self.n;
        let dt = self.dt;
        let tun = self.tun;
        let w = self.slack_weight;
        let g_eta = &self.g_eta;
        let a = &mut self.axes[ax];
        // The variant of this solve (docs/design.md §6.5): the scheduled DARE terminal weights
        // and their QP while the schedule is active, the axis's own otherwise.
        let (qta, qtr, qtc, qp) = match &mut a.braking {
            Some(b) if b.active => (b.qta, b.qtr, b.qtc, &mut b.qp),
            _ => (a.qta, a.qtr, a.qtc, &mut a.qp),
        };
        // Gradient of J in tau' (q = 2 g), slacks weighted linearly.
        for r in 0..n {
            let mut g = -a.qu * inp.taup_ref[r];
            if r == 0 {
                g -= a.qdu * a.prev;
            }
            for s in (r + 1)..=n {
                let (wa, wr) = if s == n { (qta, qtr) } else { (a.qa, a.qr) };
                let e_eta = inp.eta0 + s as f64 * dt * inp.rate0 - inp.eta_ref[s - 1];
                let e_rate = inp.rate0 - inp.rate_ref[s - 1];
                g += wa * g_eta[(s - 1) * n + r] * e_eta + wr * dt * e_rate;
                if s == n && qtc != 0.0 {
                    g += qtc * (g_eta[(s - 1) * n + r] * e_rate + dt * e_eta);
                }
            }
            qp.q[r] = 2.0 * g;
        }
        qp.q[n..].fill(w);
        // Right-hand sides that depend on the step's data.
        qp.b[2 * n] = tun.dtaup_max + a.prev;
        qp.b[3 * n] = tun.dtaup_max - a.prev;
        let free_change = dt * inp.rate0;
        for s in 1..=n {
            qp.b[4 * n + s - 1] = a.dangle_max - free_change;
            qp.b[5 * n + s - 1] = a.dangle_max + free_change;
            if a.bounded {
                let free = inp.eta0 + s as f64 * dt * inp.rate0;
                qp.b[7 * n + s - 1] = tun.angle_max - free;
                qp.b[8 * n + s - 1] = tun.angle_max + free;
            }
        }
        let stats = qp.solve(false);
        if stats.status == SolveStatus::Failed {
            a.plan.copy_within(1.., 0);
        } else {
            a.plan.copy_from_slice(&qp.x[..n]);
        }
        // `prev` is inside `[-taup_max, taup_max]` (0 at the start, clipped on load, and the
        // result of this clip), so `lo <= prev <= hi`: the clamp is ordered (docs/design.md §6.6).
        let lo = (-tun.taup_max).max(a.prev - tun.dtaup_max);
        let hi = tun.taup_max.min(a.prev + tun.dtaup_max);
        let v = a.plan[0];
        let v = if v.is_nan() { a.prev } else { v.clamp(lo, hi) };
        a.plan[0] = v;
        a.prev = v;
        if let Some(b) = &mut a.braking {
            // The schedule (docs/design.md §6.5): an applied input at the bound is the
            // large-signal regime, where the printed 80 ms terminal cost chases each target and
            // overshoots; the DARE weights from the next step on, until `hold` steps in a row
            // have stayed off the bound (hysteresis: the swings of a cycle leave the bound
            // between reversals, and switching back there would restart it).
            b.last = b.active;
            let next = if v.abs() >= tun.taup_max * (1.0 - AT_BOUND_REL) {
                b.off = 0;
                true
            } else {
                b.off = b.off.saturating_add(1);
                b.active && b.off < b.hold
            };
            if next != b.active {
                // The other QP starts from this step's active set, as the same QP would: the
                // rows are the same, only the terminal weights differ.
                b.hint.clear();
                if b.active {
                    b.qp.save(&mut b.hint);
                    a.qp.load(&b.hint);
                } else {
                    a.qp.save(&mut b.hint);
                    b.qp.load(&b.hint);
                }
                b.active = next;
            }
        }
        (v, stats)
    }

    pub fn prev(&self) -> [f64; 3] {
        std::array::from_fn(|i| self.axes[i].prev)
    }

    pub fn plan(&self, ax: usize) -> &[f64] {
        &self.axes[ax].plan
    }

    pub fn reset(&mut self) {
        for a in &mut self.axes {
            a.plan.fill(0.0);
            a.prev = 0.0;
            if let Some(b) = &mut a.braking {
                b.active = false;
                b.last = false;
                b.off = 0;
            }
        }
    }

    /// The saved values: per axis the previous `tau'` and the plan, the fast paths' hints,
    /// then per scheduled axis (`terminal_lqr_schedule`) whether the next solve is braking,
    /// the steps off the bound and its second QP's hint (none without the option, so the
    /// layout without it is unchanged).
    pub fn state_len(&self) -> usize {
        3 * (self.n + 1)
            + self.axes.iter().map(|a| a.qp.state_len()).sum::<usize>()
            + self
                .axes
                .iter()
                .filter_map(|a| a.braking.as_ref())
                .map(|b| 2 + b.qp.state_len())
                .sum::<usize>()
    }

    pub fn save(&self, out: &mut Vec<f64>) {
        for a in &self.axes {
            out.push(a.prev);
            out.extend_from_slice(&a.plan);
        }
        for a in &self.axes {
            a.qp.save(out);
        }
        for b in self.axes.iter().filter_map(|a| a.braking.as_ref()) {
            out.push(f64::from(u8::from(b.active)));
            out.push(f64::from(b.off));
            b.qp.save(out);
        }
    }

    pub fn load(&mut self, s: &[f64]) {
        let n = self.n;
        for (k, a) in self.axes.iter_mut().enumerate() {
            let base = k * (n + 1);
            // Inside the hard box, as every applied tau' is: orders the clip in `step_axis`.
            a.prev = s[base].clamp(-self.tun.taup_max, self.tun.taup_max);
            a.plan.copy_from_slice(&s[base + 1..base + 1 + n]);
        }
        let mut k = 3 * (n + 1);
        for a in &mut self.axes {
            let len = a.qp.state_len();
            a.qp.load(&s[k..k + len]);
            k += len;
        }
        for b in self.axes.iter_mut().filter_map(|a| a.braking.as_mut()) {
            b.active = s[k] == 1.0;
            b.last = b.active;
            // A count (`as` saturates; the caller has refused non-finite values).
            b.off = s[k + 1].max(0.0) as u32;
            let len = b.qp.state_len();
            b.qp.load(&s[k + 2..k + 2 + len]);
            k += 2 + len;
        }
    }
}

#[cfg(test)]
mod tests {
    /// `default` without the scheduled terminal cost (docs/design.md §6.5): the printed `Qtx`
    /// on every step, the layer these tests were written for; the terminal LQR tests switch it
    /// on themselves.
    fn default_unscheduled() -> crate::tuning::Tuning {
        let mut t = crate::tuning::Tuning::default_tuning();
        t.torque.terminal_lqr_qu = 0.0;
        t.torque.terminal_lqr_schedule = false;
        t.torque.terminal_lqr_hold = 0.0;
        t
    }

    use super::*;

    const DEG: f64 = std::f64::consts::PI / 180.0;

    /// `dangle_margin` (docs/design.md §5.8): a reference far ahead makes the plan ride the
    /// per-step angle-change bound; with the margin the planned first change stays within
    /// `(1 - margin)` of it, without the margin it reaches the bound.
    #[test]
    fn angle_change_margin_keeps_the_plan_inside_the_bound() {
        let dt = 0.01;
        for margin in [0.0, 1e-3] {
            let mut tun = default_unscheduled().torque;
            tun.dangle_margin = margin;
            let mut mpc = TorqueMpc::new(&tun, dt, 1e4, QpSolver::default()).unwrap();
            let n = tun.np;
            let eta_ref = vec![0.1; n];
            let rate_ref = vec![tun.dangle_max / dt; n];
            let taup_ref = vec![0.0; n];
            // Moving at the bound's rate already: the first change is the rate's, unless braked.
            let rate0 = tun.dangle_max / dt;
            for ax in 0..2 {
                let inp = AxisInput {
                    eta0: 0.0,
                    rate0,
                    eta_ref: &eta_ref,
                    rate_ref: &rate_ref,
                    taup_ref: &taup_ref,
                };
                let (v, _) = mpc.step_axis(ax, &inp);
                let change = dt * rate0 + 0.5 * dt * dt * v;
                let bound = (1.0 - margin) * tun.dangle_max;
                assert!(
                    change <= bound * (1.0 + 1e-9) && change >= bound * (1.0 - 1e-6),
                    "margin {margin} axis {ax}: change {change} against {bound}"
                );
            }
        }
    }

    /// The constant Hessian and the gradient reproduce the cost evaluated by simulating the
    /// double integrator (`J(z) - J(0) = 1/2 z'Pz + q'z` over `tau'`, slacks at zero), and the
    /// constraint rows give the simulated angles and angle changes; also with the terminal LQR
    /// cost and its cross term (`terminal_lqr_qu`).
    #[test]
    fn condensed_cost_and_rows_match_simulation() {
        for lqr_qu in [0.0, 5.0] {
            condensed_cost_and_rows_match_simulation_with(lqr_qu);
        }
    }

    fn condensed_cost_and_rows_match_simulation_with(lqr_qu: f64) {
        let mut tun = default_unscheduled().torque;
        tun.qdu = [0.2, 0.3, 0.4];
        tun.terminal_lqr_qu = lqr_qu;
        let dt = 0.01;
        let mut mpc = TorqueMpc::new(&tun, dt, 1e4, QpSolver::default()).unwrap();
        let n = tun.np;
        let eta_ref: Vec<f64> = (0..n).map(|s| 0.02 + 0.001 * s as f64).collect();
        let rate_ref: Vec<f64> = (0..n).map(|s| 0.1 - 0.01 * s as f64).collect();
        let taup_ref: Vec<f64> = (0..n).map(|s| 0.3 * (s as f64).cos()).collect();
        for ax in 0..3 {
            mpc.axes[ax].prev = 0.05;
            let inp = AxisInput {
                eta0: 0.01,
                rate0: -0.05,
                eta_ref: &eta_ref,
                rate_ref: &rate_ref,
                taup_ref: &taup_ref,
            };
            mpc.step_axis(ax, &inp);
            let a = &mpc.axes[ax];
            let prev = 0.05;
            let cost = |z: &[f64]| -> (f64, Vec<f64>, Vec<f64>) {
                let (mut e, mut r) = (inp.eta0, inp.rate0);
                let mut j = 0.0;
                let mut etas = vec![];
                let mut changes = vec![];
                for s in 0..n {
                    let before = if s == 0 { prev } else { z[s - 1] };
                    j += a.qu * (z[s] - taup_ref[s]).powi(2) + a.qdu * (z[s] - before).powi(2);
                    let e_new = e + dt * r + 0.5 * dt * dt * z[s];
                    changes.push(e_new - e);
                    e = e_new;
                    r += dt * z[s];
                    etas.push(e);
                    let (wa, wr, wc) = if s + 1 == n {
                        (a.qta, a.qtr, a.qtc)
                    } else {
                        (a.qa, a.qr, 0.0)
                    };
                    j += wa * (e - eta_ref[s]).powi(2)
                        + wr * (r - rate_ref[s]).powi(2)
                        + 2.0 * wc * (e - eta_ref[s]) * (r - rate_ref[s]);
                }
                (j, etas, changes)
            };
            // q as built from the step's data (prev = 0.05 before the step overwrote it).
            let mut g = vec![0.0; n];
            for (r, gr) in g.iter_mut().enumerate() {
                let mut v = -a.qu * taup_ref[r];
                if r == 0 {
                    v -= a.qdu * prev;
                }
                for s in (r + 1)..=n {
                    let (wa, wr) = if s == n { (a.qta, a.qtr) } else { (a.qa, a.qr) };
                    let e_eta = inp.eta0 + s as f64 * dt * inp.rate0 - eta_ref[s - 1];
                    let e_rate = inp.rate0 - rate_ref[s - 1];
                    v += wa * mpc.g_eta[(s - 1) * n + r] * e_eta + wr * dt * e_rate;
                    if s == n {
                        v += a.qtc * (mpc.g_eta[(s - 1) * n + r] * e_rate + dt * e_eta);
                    }
                }
                *gr = 2.0 * v;
            }
            assert!(
                (0..n).all(|r| (g[r] - a.qp.q[r]).abs() < 1e-12),
                "axis {ax}: q differs from the gradient of the data"
            );
            assert_eq!(
                a.qtc != 0.0,
                lqr_qu > 0.0 && ax < 2,
                "axis {ax}: the cross term is the option's, on roll and pitch"
            );
            let (j0, eta0s, ch0) = cost(&vec![0.0; n]);
            let z: Vec<f64> = (0..n).map(|k| 0.2 * ((3 * k + ax) as f64).sin()).collect();
            let (jz, etas, changes) = cost(&z);
            let pf = |i: usize, j: usize| a.qp.p[upper_index(i.min(j), i.max(j))];
            let mut quad = 0.0;
            for i in 0..n {
                for j in 0..n {
                    quad += 0.5 * z[i] * pf(i, j) * z[j];
                }
                quad += a.qp.q[i] * z[i];
            }
            assert!(
                (quad - (jz - j0)).abs() < 1e-9 * (jz - j0).abs().max(1.0),
                "axis {ax}: {quad} vs {}",
                jz - j0
            );
            for s in 0..n {
                let lin: f64 = (0..n).map(|r| mpc.g_eta[s * n + r] * z[r]).sum();
                assert!(
                    (eta0s[s] + lin - etas[s]).abs() < 1e-14,
                    "axis {ax}: eta row {s}"
                );
                // Angle-change row: dt^2 on earlier inputs, dt^2/2 on the last one.
                let lin: f64 = (0..=s)
                    .map(|r| if r == s { 0.5 * dt * dt } else { dt * dt } * z[r])
                    .sum();
                assert!(
                    (ch0[s] + lin - changes[s]).abs() < 1e-14,
                    "axis {ax}: change row {s}"
                );
            }
        }
    }

    /// A failed solve (here: non-finite data) keeps the shifted previous plan, reports
    /// `Failed`, and applies a finite input inside the hard bounds.
    /// `1/2 x'Px + q'x` of the QP's last solution (`P` dense on the leading `n x n` block).
    fn objective(qp: &Qp, n: usize) -> f64 {
        let x = &qp.x;
        let mut o: f64 = qp.q.iter().zip(x).map(|(q, x)| q * x).sum();
        for j in 0..n {
            for i in 0..=j {
                let w = if i == j { 0.5 } else { 1.0 };
                o += w * qp.p[upper_index(i, j)] * x[i] * x[j];
            }
        }
        o
    }

    #[test]
    fn fast_path_equals_clarabel_with_the_soft_rows_active() {
        // docs/design.md §12.1: the fast path drops the slack variables and treats the angle and
        // angle-change rows as exact L1 soft rows; from states far enough off that those rows
        // are violated at the optimum it must give Clarabel's plan.
        let mut lqr = default_unscheduled();
        lqr.torque.terminal_lqr_qu = 40.0;
        for tuning in [default_unscheduled(), crate::tuning::Tuning::paper(), lqr] {
            let tun = tuning.torque;
            let n = tun.np;
            let mut fast = TorqueMpc::new(&tun, 0.01, 1e4, QpSolver::ActiveSet).unwrap();
            let mut slow = TorqueMpc::new(&tun, 0.01, 1e4, QpSolver::Clarabel).unwrap();
            let (mut soft_active, mut cases, mut max_diff) = (0, 0, 0.0f64);
            for k in 0..200 {
                let f = k as f64;
                let eta0 = 0.2 * (0.37 * f).sin();
                let rate0 = 0.5 * (0.71 * f).cos();
                let eta_ref: Vec<f64> =
                    (0..n).map(|s| 0.1 * (0.3 * (f + s as f64)).sin()).collect();
                let rate_ref = vec![0.05 * (0.13 * f).sin(); n];
                let taup_ref = vec![0.0; n];
                let inp = AxisInput {
                    eta0,
                    rate0,
                    eta_ref: &eta_ref,
                    rate_ref: &rate_ref,
                    taup_ref: &taup_ref,
                };
                for ax in 0..3 {
                    let (_, sf) = fast.step_axis(ax, &inp);
                    let (_, ss) = slow.step_axis(ax, &inp);
                    assert_eq!(sf.fallbacks, 0, "step {k} axis {ax}: fell back");
                    assert_eq!(
                        (sf.status, ss.status),
                        (SolveStatus::Solved, SolveStatus::Solved)
                    );
                    // The same optimum: Clarabel's interior point stops at 1e-8 relative gap and
                    // feasibility, which with the slacks' weight of 1e4 leaves its plan about
                    // 1e-5 relative off and its objective up to about 1e-8 relative below the
                    // exact optimum (rows met only to 1e-8); the certified active-set answer is
                    // no worse than that.
                    let (of, os) = (
                        objective(&fast.axes[ax].qp, n),
                        objective(&slow.axes[ax].qp, n),
                    );
                    assert!(
                        (of - os).abs() <= 1e-7 * (1.0 + os.abs()),
                        "{:?} step {k} axis {ax}: objective {of} vs Clarabel's {os}",
                        tuning.kind
                    );
                    for (a, b) in fast.plan(ax).iter().zip(slow.plan(ax)) {
                        max_diff = max_diff.max((a - b).abs() / tun.taup_max);
                    }
                    let x = &slow.axes[ax].qp.x;
                    if x[n..].iter().any(|&v| v > 1e-6) {
                        soft_active += 1;
                    }
                    cases += 1;
                    // The same previous input on both sides for the next step.
                    fast.axes[ax].prev = slow.axes[ax].prev;
                }
            }
            // Plans: the objective is nearly flat along some directions at these weights, so
            // Clarabel's 1e-8 stop leaves its plan up to about 1e-3 of taup_max away.
            eprintln!(
                "{:?}: plans differ by up to {max_diff:.1e} of taup_max",
                tuning.kind
            );
            assert!(
                max_diff <= 1e-3,
                "{:?}: plans {max_diff:.1e} of taup_max apart",
                tuning.kind
            );
            assert!(
                soft_active * 10 >= cases,
                "{:?}: soft rows active in only {soft_active} of {cases} QPs",
                tuning.kind
            );
        }
    }

    /// With the terminal LQR cost at the layer's own input weight (`terminal_lqr_qu = Qu`, `Qdu
    /// = 0`) and no bound active, the finite-horizon QP is the infinite-horizon LQR problem: its
    /// first input is `-K x0`. Off, the printed `Qtx` gives another input.
    #[test]
    fn terminal_lqr_cost_makes_the_first_input_the_lqr_law() {
        use nalgebra::DMatrix;
        let dt = 0.01;
        let base = default_unscheduled().torque;
        assert_eq!(base.qdu, [0.0; 3]);
        let n = base.np;
        let zeros = vec![0.0; n];
        let (eta0, rate0) = (1e-4, 1e-3);
        for ax in 0..2 {
            let (qa, qr, r) = (base.qx[ax], base.qx[3 + ax], base.qu[ax]);
            let sol = crate::riccati::solve_dare(
                &DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]),
                &DMatrix::from_row_slice(2, 1, &[0.5 * dt * dt, dt]),
                &DMatrix::from_row_slice(2, 2, &[qa, 0.0, 0.0, qr]),
                &DMatrix::from_element(1, 1, r),
            )
            .unwrap();
            let u_lqr = -(sol.k[(0, 0)] * eta0 + sol.k[(0, 1)] * rate0);
            // Small enough that no bound is near: |u| well inside taup_max and the rate window.
            assert!(u_lqr.abs() < 0.5 * base.dtaup_max, "u_lqr {u_lqr}");
            // The active set is exact to rounding; Clarabel stops at its 1e-8 gap (§12.1).
            for (solver, tol) in [(QpSolver::ActiveSet, 1e-9), (QpSolver::Clarabel, 1e-5)] {
                let mut first = [0.0; 2];
                for (k, lqr_qu) in [r, 0.0].into_iter().enumerate() {
                    let mut tun = base;
                    tun.terminal_lqr_qu = lqr_qu;
                    let mut mpc = TorqueMpc::new(&tun, dt, 1e4, solver).unwrap();
                    let inp = AxisInput {
                        eta0,
                        rate0,
                        eta_ref: &zeros,
                        rate_ref: &zeros,
                        taup_ref: &zeros,
                    };
                    let (v, st) = mpc.step_axis(ax, &inp);
                    assert_eq!(st.status, SolveStatus::Solved);
                    assert_eq!(st.fallbacks, 0, "axis {ax} {solver:?}: fell back");
                    first[k] = v;
                }
                assert!(
                    (first[0] - u_lqr).abs() <= tol * u_lqr.abs(),
                    "axis {ax} {solver:?}: first input {} against the LQR's {u_lqr}",
                    first[0]
                );
                assert!(
                    (first[1] - u_lqr).abs() > 1e-3 * u_lqr.abs(),
                    "axis {ax} {solver:?}: without the option the first input {} is the LQR's too",
                    first[1]
                );
            }
        }
    }

    /// A roll and pitch input toward `target` (rad) held over the horizon, from `eta0`, `rate0`.
    fn held(n: usize, target: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        (vec![target; n], vec![0.0; n], vec![0.0; n])
    }

    /// `terminal_lqr_schedule` (docs/design.md §6.5): off the `tau'` bound the scheduled layer
    /// is bitwise the one without the option; the step after an applied input at the bound it
    /// solves with the DARE terminal weights (the unscheduled option's plan), and it returns to
    /// the printed weights after `hold` steps in a row off the bound. Three layers in lock-step
    /// (the others given the scheduled one's previous input), on both solvers.
    #[test]
    fn terminal_lqr_schedule_switches_at_the_bound_with_hysteresis() {
        let dt = 0.01;
        let base = default_unscheduled().torque;
        let n = base.np;
        for solver in [QpSolver::ActiveSet, QpSolver::Clarabel] {
            let mut tun = base;
            tun.terminal_lqr_qu = 40.0;
            tun.terminal_lqr_hold = 0.05;
            let on_tun = tun;
            tun.terminal_lqr_schedule = true;
            let mut sched = TorqueMpc::new(&tun, dt, 1e4, solver).unwrap();
            let mut off = TorqueMpc::new(&base, dt, 1e4, solver).unwrap();
            let mut on = TorqueMpc::new(&on_tun, dt, 1e4, solver).unwrap();
            assert_eq!(sched.braking(), [false; 2]);
            assert_eq!(off.braking(), [false; 2]);
            assert_eq!(on.braking(), [false; 2], "unscheduled: no schedule");
            let hold = 5;
            // Phases: small (never at the bound), a 5° step (at the bound), then at rest on the
            // target, long enough for the hold to run out.
            let mut eta = [0.0f64; 2];
            let mut rate = [0.0f64; 2];
            let (mut at_bound_seen, mut released) = ([false; 2], [false; 2]);
            let mut last_bound = [None::<usize>; 2];
            for k in 0..120 {
                let target = if k < 20 { 0.01 * DEG } else { 5.0 * DEG };
                for ax in 0..2 {
                    let (eta_ref, rate_ref, taup_ref) = held(n, target);
                    let inp = AxisInput {
                        eta0: eta[ax],
                        rate0: rate[ax],
                        eta_ref: &eta_ref,
                        rate_ref: &rate_ref,
                        taup_ref: &taup_ref,
                    };
                    let braking = sched.braking()[ax];
                    off.axes[ax].prev = sched.axes[ax].prev;
                    on.axes[ax].prev = sched.axes[ax].prev;
                    let (v, st) = sched.step_axis(ax, &inp);
                    let (v_off, _) = off.step_axis(ax, &inp);
                    let (v_on, _) = on.step_axis(ax, &inp);
                    assert_ne!(st.status, SolveStatus::Failed);
                    if solver == QpSolver::ActiveSet {
                        assert_eq!(st.fallbacks, 0, "step {k} axis {ax}: fell back");
                    }
                    let expect = if braking { v_on } else { v_off };
                    if last_bound[ax].is_none() {
                        // Never switched: the same QP with the same history.
                        assert_eq!(
                            v.to_bits(),
                            expect.to_bits(),
                            "{solver:?} step {k} axis {ax}: not bitwise the printed layer"
                        );
                    } else {
                        // The active set handed over at a switch, where the other layer has its
                        // own: the same optimum to rounding (active set), to Clarabel's 1e-8
                        // stop otherwise.
                        let tol = if solver == QpSolver::ActiveSet {
                            1e-9
                        } else {
                            1e-4
                        };
                        assert!(
                            (v - expect).abs() <= tol * tun.taup_max,
                            "{solver:?} step {k} axis {ax} (braking {braking}): {v} against \
                             {expect}"
                        );
                    }
                    let at = v.abs() >= tun.taup_max * (1.0 - AT_BOUND_REL);
                    if k < 20 {
                        assert!(!at && !sched.braking()[ax], "small signal at the bound");
                    }
                    if at {
                        at_bound_seen[ax] = true;
                        last_bound[ax] = Some(k);
                        assert!(sched.braking()[ax], "step {k}: at the bound, not braking");
                    } else if let Some(b) = last_bound[ax] {
                        // Braking for the next solve exactly while fewer than `hold` steps
                        // have been off the bound.
                        assert_eq!(sched.braking()[ax], k - b < hold, "step {k} axis {ax}");
                        released[ax] |= k - b >= hold;
                    }
                    // The plant: the double integrator itself.
                    eta[ax] += dt * rate[ax] + 0.5 * dt * dt * v;
                    rate[ax] += dt * v;
                }
            }
            assert_eq!(
                at_bound_seen, [true; 2],
                "{solver:?}: the step never reached the bound"
            );
            assert_eq!(
                released, [true; 2],
                "{solver:?}: never back to the printed weights"
            );
            sched.reset();
            assert_eq!(sched.braking(), [false; 2]);
        }
    }

    /// The schedule's state is part of the saved state (docs/design.md §6.5): a layer restored
    /// mid-braking continues bitwise as the uninterrupted one; without the option the layout
    /// is unchanged.
    #[test]
    fn terminal_lqr_schedule_state_is_saved_and_restored() {
        let dt = 0.01;
        let base = default_unscheduled().torque;
        let n = base.np;
        let mut tun = base;
        tun.terminal_lqr_qu = 40.0;
        tun.terminal_lqr_schedule = true;
        tun.terminal_lqr_hold = 0.2;
        let off = TorqueMpc::new(&base, dt, 1e4, QpSolver::ActiveSet).unwrap();
        let mut a = TorqueMpc::new(&tun, dt, 1e4, QpSolver::ActiveSet).unwrap();
        let extra: usize = (0..2).map(|ax| 2 + a.axes[ax].qp.state_len()).sum();
        assert_eq!(a.state_len(), off.state_len() + extra);
        let mut st = [(0.0f64, 0.0f64); 2];
        let step = |m: &mut TorqueMpc, st: &mut [(f64, f64); 2], target: f64| -> [f64; 2] {
            std::array::from_fn(|ax| {
                let (eta_ref, rate_ref, taup_ref) = held(n, target);
                let inp = AxisInput {
                    eta0: st[ax].0,
                    rate0: st[ax].1,
                    eta_ref: &eta_ref,
                    rate_ref: &rate_ref,
                    taup_ref: &taup_ref,
                };
                let (v, _) = m.step_axis(ax, &inp);
                st[ax].0 += dt * st[ax].1 + 0.5 * dt * dt * v;
                st[ax].1 += dt * v;
                v
            })
        };
        for _ in 0..30 {
            step(&mut a, &mut st, 5.0 * DEG);
        }
        assert_eq!(a.braking(), [true; 2], "braking when saved");
        let mut saved = Vec::new();
        a.save(&mut saved);
        assert_eq!(saved.len(), a.state_len());
        let mut b = TorqueMpc::new(&tun, dt, 1e4, QpSolver::ActiveSet).unwrap();
        b.load(&saved);
        assert_eq!(b.braking(), a.braking());
        let mut st_b = st;
        for k in 0..100 {
            let target = if k < 40 {
                -3.0 * DEG
            } else {
                -3.0 * DEG + 1e-4
            };
            let va = step(&mut a, &mut st, target);
            let vb = step(&mut b, &mut st_b, target);
            assert_eq!(va.map(f64::to_bits), vb.map(f64::to_bits), "step {k}");
            assert_eq!(a.braking(), b.braking(), "step {k}");
        }
        let (mut sa, mut sb) = (Vec::new(), Vec::new());
        a.save(&mut sa);
        b.save(&mut sb);
        assert_eq!(sa, sb);
    }

    #[test]
    fn failed_solve_falls_back_to_the_shifted_plan() {
        let tun = default_unscheduled().torque;
        let n = tun.np;
        let mut mpc = TorqueMpc::new(&tun, 0.01, 1e4, QpSolver::default()).unwrap();
        let eta_ref = vec![0.01; n];
        let rate_ref = vec![0.0; n];
        let taup_ref = vec![0.0; n];
        let good = AxisInput {
            eta0: 0.0,
            rate0: 0.0,
            eta_ref: &eta_ref,
            rate_ref: &rate_ref,
            taup_ref: &taup_ref,
        };
        let (_, st) = mpc.step_axis(0, &good);
        assert_ne!(st.status, SolveStatus::Failed);
        let plan: Vec<f64> = mpc.plan(0).to_vec();
        let prev = mpc.prev()[0];
        let bad = AxisInput {
            eta0: f64::NAN,
            ..good
        };
        let (v, st) = mpc.step_axis(0, &bad);
        assert_eq!(st.status, SolveStatus::Failed);
        let lo = (-tun.taup_max).max(prev - tun.dtaup_max);
        let hi = tun.taup_max.min(prev + tun.dtaup_max);
        assert_eq!(v, plan[1].clamp(lo, hi));
        assert_eq!(&mpc.plan(0)[1..n - 1], &plan[2..n]);
        // The next good step solves again.
        let (_, st) = mpc.step_axis(0, &good);
        assert_ne!(st.status, SolveStatus::Failed);
    }
}
