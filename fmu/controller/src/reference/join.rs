//! Joining reference (docs/design.md §4.6): when the vehicle is off its reference (a perturbed
//! start, or far off in flight), the two-layer MPC tracks the base reference plus a correction
//! `delta` that starts where the vehicle is and fades into the base reference.
//!
//! Per axis, with `s = (t - t0)/L` on `[t0, t0 + L)` and `delta = 0` after:
//!
//! ```text
//! delta(t) = dp phi0(s) + dv L phi1(s) + da L^2 phi2(s) + dj L^3 phi3(s)
//! ```
//!
//! `dp, dv, da, dj` are the vehicle's position, velocity, acceleration and jerk minus the base
//! reference's at `t0` (acceleration and jerk from the held thrust, the measured attitude and
//! attitude rates through the controller's model, [`vehicle_derivs`]). The `phi_k` are fixed
//! polynomials of degree 9 on `[0, 1]` with `phi_k^(j)(0) = delta_jk` and `phi_k^(j)(1) = 0` for
//! `j = 0..=4`: in closed form `phi_k(s) = s^k/k! (1 - s)^5 sum_{n=0}^{4-k} C(n+4, 4) s^n` (the
//! factor `(1 - s)^5` gives the five zeros at 1; the sum is `(1 - s)^-5` truncated, so the first
//! five derivatives at 0 are those of `s^k/k!`). The joined reference therefore has the vehicle's
//! position, velocity, acceleration and jerk at `t0` (so, through the flat map, its attitude and
//! attitude rates), the base reference's snap there, and meets the base reference at `t0 + L`
//! with continuous derivatives up to snap. It is mapped through the same flat map as the base
//! reference (docs/design.md §4.3) on the summed derivatives.
//!
//! The length `L`: a first value from closed-form peaks of the `phi_k` derivatives (each term that
//! shrinks with `L` takes an equal part of `join_share` of each limit), then a check of the joined
//! reference's flat outputs on a coarse grid of [`GRID`] intervals against the limits of §4.5
//! relaxed near the start, growing `L` by [`GROWTH`] at most [`TRIES`] times. Everything is
//! arithmetic on fixed-size arrays: no allocation, a bounded number of operations, the same
//! result for the same inputs.

use super::{
    DEFAULT_LIMIT_MARGIN, DerivativeLimits, RefSample, Reference, ReferenceError, enforced_bounds,
    flat_outputs, flat_sample,
};
use crate::tuning::Tuning;
use quad_model::QuadParams;
use std::sync::Arc;

/// Basis functions (position, velocity, acceleration, jerk) and derivative orders carried
/// (position to crackle).
const NB: usize = 4;
const ORDERS: usize = 6;
/// Coefficients of a degree-9 polynomial.
const NC: usize = 10;

/// Monomial coefficients of `phi_0 .. phi_3` (exact: the closed form of the module docs
/// expanded).
const PHI: [[f64; NC]; NB] = [
    [1.0, 0.0, 0.0, 0.0, 0.0, -126.0, 420.0, -540.0, 315.0, -70.0],
    [0.0, 1.0, 0.0, 0.0, 0.0, -70.0, 224.0, -280.0, 160.0, -35.0],
    [0.0, 0.0, 0.5, 0.0, 0.0, -17.5, 52.5, -63.0, 35.0, -7.5],
    [
        0.0,
        0.0,
        0.0,
        1.0 / 6.0,
        0.0,
        -2.5,
        20.0 / 3.0,
        -7.5,
        4.0,
        -5.0 / 6.0,
    ],
];

/// `DPHI[k][j]`: coefficients of `phi_k^(j)`, `j = 0..=5` (index = power of `s`).
const DPHI: [[[f64; NC]; ORDERS]; NB] = derivative_table();

const fn derivative_table() -> [[[f64; NC]; ORDERS]; NB] {
    let mut out = [[[0.0; NC]; ORDERS]; NB];
    let mut k = 0;
    while k < NB {
        let mut j = 0;
        while j < ORDERS {
            let mut n = 0;
            while n + j < NC {
                // d^j/ds^j s^(n+j) = (n+j)!/n! s^n.
                let mut f = 1.0;
                let mut m = n + 1;
                while m <= n + j {
                    f *= m as f64;
                    m += 1;
                }
                out[k][j][n] = PHI[k][n + j] * f;
                n += 1;
            }
            j += 1;
        }
        k += 1;
    }
    out
}

/// `max_{s in [0,1]} |phi_k^(j)(s)|`, rounded up (checked by a unit test on a dense grid).
const PEAK: [[f64; ORDERS]; NB] = [
    [1.0, 2.461, 9.373, 78.76, 622.6, 15121.0],
    [0.2475, 1.0, 6.146, 39.86, 333.0, 8401.0],
    [0.0337, 0.1361, 1.047, 9.247, 74.89, 2101.0],
    [0.002514, 0.0106, 0.0869, 1.0, 11.73, 301.0],
];

/// Intervals of the check grid on `[t0, t0 + L]`.
pub const GRID: usize = 128;
/// Growth of the length per failed check, and the most lengths tried.
pub const GROWTH: f64 = 1.5;
pub const TRIES: usize = 8;
/// Shortest and longest first length (s).
pub const MIN_LENGTH: f64 = 1.0;
///
/// The longest is also where the check stops growing: a join that no length up to it passes is
/// the least bad one tried, and the MPC's hard constraints keep the bounds while it tracks it.
/// Growing further is worse, not better: the position excursion of the velocity and
/// acceleration terms grows as `L` and `L^2` (a 5 deg roll start, `da = 0.855 m/s^2`, grew to
/// `L = 29 s` and flew `0.855 * 29^2 * 0.0337 = 24 m` along the join), while the terms the
/// check fails on (the base reference's own use of the limits plus a correction's tilt, which
/// starts at the vehicle's) do not shrink. Measured on the 26-direction grid of
/// `harness/sim/tests/roa.rs` (docs/region-of-attraction.md): 4 s leaves 1 m vertical offsets
/// and 0.5 m/s vertical velocities in a cycle, 8 s settles all of them, 30 s does not.
pub const MAX_LENGTH: f64 = 8.0;
/// Shortest time over which the relaxed start limits narrow to the steady ones (s), and the
/// factor on the start's attitude recovery time (docs/design.md §4.6).
const RELAX_MIN: f64 = 1.5;
const RELAX_FACTOR: f64 = 2.5;

/// Checked flat outputs: roll, pitch, their rates, their accelerations, thrust, thrust rate,
/// horizontal crackle (x, y).
const NQ: usize = 10;
const NAMES: [&str; NQ] = [
    "phi",
    "theta",
    "phi_dot",
    "theta_dot",
    "phi_ddot",
    "theta_ddot",
    "T",
    "T_dot",
    "crackle_x",
    "crackle_y",
];

/// `sum c[n] s^n` for `n <= deg`.
fn horner(c: &[f64; NC], deg: usize, s: f64) -> f64 {
    let mut v = 0.0;
    for n in (0..=deg).rev() {
        v = v * s + c[n];
    }
    v
}

/// A designed correction on `[t0, t0 + len)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Join {
    pub t0: f64,
    pub len: f64,
    /// The vehicle minus the base reference at `t0`: position, velocity, acceleration, jerk.
    pub dev: [[f64; 3]; NB],
}

impl Join {
    pub fn end(&self) -> f64 {
        self.t0 + self.len
    }

    /// `delta` and its derivatives up to crackle at `t` (`[order][axis]`); `None` outside
    /// `[t0, t0 + len)`.
    pub fn delta(&self, t: f64) -> Option<[[f64; 3]; ORDERS]> {
        if !(t >= self.t0 && t < self.t0 + self.len) {
            return None;
        }
        let s = (t - self.t0) / self.len;
        // L^e for e = -5..=3, at index e + 5.
        let mut lp = [1.0; 9];
        for e in 6..9 {
            lp[e] = lp[e - 1] * self.len;
        }
        let inv = 1.0 / self.len;
        for e in (0..5).rev() {
            lp[e] = lp[e + 1] * inv;
        }
        let mut out = [[0.0; 3]; ORDERS];
        for (k, dk) in self.dev.iter().enumerate() {
            if dk.iter().all(|v| *v == 0.0) {
                continue;
            }
            for (j, o) in out.iter_mut().enumerate() {
                let v = horner(&DPHI[k][j], NC - 1 - j, s) * lp[k + 5 - j];
                for i in 0..3 {
                    o[i] += dk[i] * v;
                }
            }
        }
        Some(out)
    }
}

/// The yaw's way back (docs/design.md §4.6): the torque layer tracks `psi_ref + p(t)`, `p` the
/// quintic on `[t0, t0 + len)` from the measured yaw offset `d0` and rate `r0` (zero
/// acceleration) to zero with zero rate and acceleration:
/// `p = d0 psi0(s) + r0 len psi1(s)`, `psi0 = 1 - 10 s^3 + 15 s^4 - 6 s^5`,
/// `psi1 = s - 6 s^3 + 8 s^4 - 3 s^5`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YawJoin {
    pub t0: f64,
    pub len: f64,
    pub d0: f64,
    pub r0: f64,
}

/// Peaks on `[0, 1]` of `|psi0'|, |psi0''|, |psi1''|` (rounded up; `|psi1'| <= 1`).
const YAW_PEAK: [f64; 3] = [1.875, 5.774, 3.941];
/// Shortest yaw join (s) and the points of its check.
const YAW_MIN_LENGTH: f64 = 0.5;
const YAW_GRID: usize = 64;

impl YawJoin {
    /// Offset, rate and acceleration at `t` (zero outside `[t0, t0 + len)`).
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        if !(t >= self.t0 && t < self.t0 + self.len) {
            return (0.0, 0.0, 0.0);
        }
        let s = (t - self.t0) / self.len;
        let s2 = s * s;
        let p0 = 1.0 + s2 * s * (-10.0 + s * (15.0 - 6.0 * s));
        let p0d = s2 * (-30.0 + s * (60.0 - 30.0 * s));
        let p0dd = s * (-60.0 + s * (180.0 - 120.0 * s));
        let p1 = s + s2 * s * (-6.0 + s * (8.0 - 3.0 * s));
        let p1d = 1.0 + s2 * (-18.0 + s * (32.0 - 15.0 * s));
        let p1dd = s * (-36.0 + s * (96.0 - 60.0 * s));
        let (l, d0, r0) = (self.len, self.d0, self.r0);
        (
            d0 * p0 + r0 * l * p1,
            d0 * p0d / l + r0 * p1d,
            d0 * p0dd / (l * l) + r0 * p1dd / l,
        )
    }

    /// The shortest length (from a closed-form first value, growing by [`GROWTH`] at most
    /// [`TRIES`] times) whose rate stays within `max(rate_max, |r0|)` and whose acceleration
    /// within `acc_max` on a grid; the last one tried if none does. Returns it and the lengths
    /// tried.
    pub fn design(t0: f64, d0: f64, r0: f64, lim: &JoinLimits) -> (Self, usize) {
        let (rate, acc, share) = (lim.yaw_rate, lim.yaw_acc, lim.share);
        let mut len = YAW_MIN_LENGTH
            .max(YAW_PEAK[0] * d0.abs() / (share * rate))
            .max((YAW_PEAK[1] * d0.abs() / (share * acc)).sqrt())
            .max(YAW_PEAK[2] * r0.abs() / (share * acc));
        let rate_ok = rate.max(r0.abs()) * (1.0 + 1e-9);
        let mut j = Self { t0, len, d0, r0 };
        for tries in 1..=TRIES {
            j = Self { t0, len, d0, r0 };
            let ok = (0..YAW_GRID).all(|i| {
                let (_, r, a) = j.at(t0 + len * i as f64 / YAW_GRID as f64);
                r.abs() <= rate_ok && a.abs() <= acc
            });
            if ok {
                return (j, tries);
            }
            len *= GROWTH;
        }
        (j, TRIES)
    }
}

/// The limits a join is checked against and the budgets of its first length, from a tuning's
/// enforced bounds (docs/design.md §4.6). Built once per controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JoinLimits {
    /// Steady limits of the checked outputs: the base design's (§4.5, margin
    /// [`DEFAULT_LIMIT_MARGIN`]).
    lo: [f64; NQ],
    hi: [f64; NQ],
    /// The bounds themselves (margin 0): the relaxed limits at the start are at least these.
    hard_lo: [f64; NQ],
    hard_hi: [f64; NQ],
    /// Half-widths of the steady limits (the unit of an excess).
    scale: [f64; NQ],
    /// Per derivative order (0 = position .. 5 = crackle): the correction's budget in m/s^j,
    /// horizontal (per axis) and vertical; infinite where nothing bounds that order.
    budget_h: [f64; ORDERS],
    budget_v: [f64; ORDERS],
    /// The angular-acceleration bound, for stopping distances.
    eta_ddot_hard: f64,
    /// Yaw rate (rad/s) and acceleration (rad/s^2) limits of the yaw join.
    yaw_rate: f64,
    yaw_acc: f64,
    /// Fraction of each limit the correction takes in the first length.
    share: f64,
}

impl JoinLimits {
    pub fn new(tuning: &Tuning, model: &QuadParams, psi: f64) -> Result<Self, ReferenceError> {
        let b = enforced_bounds(tuning);
        let dt = tuning.dt;
        let steady = DerivativeLimits::for_bounds(&b, model, dt, psi, DEFAULT_LIMIT_MARGIN)?;
        let hard = DerivativeLimits::for_bounds(&b, model, dt, psi, 0.0)?;
        let share = tuning.join_share;
        if !(share.is_finite() && share > 0.0 && share <= 1.0) {
            return Err(ReferenceError::Invalid(format!(
                "join_share = {share} must be in (0, 1]"
            )));
        }
        let arrays = |l: &DerivativeLimits| {
            let get = |v: Option<f64>| v.unwrap_or(f64::INFINITY);
            let (a, r, e) = (get(l.angle), get(l.angle_rate), get(l.eta_ddot));
            let (tr, c) = (get(l.thrust_rate), get(l.crackle_xy));
            let (t_lo, t_hi) = (l.thrust_min.unwrap_or(f64::NEG_INFINITY), get(l.thrust_max));
            (
                [-a, -a, -r, -r, -e, -e, t_lo, -tr, -c, -c],
                [a, a, r, r, e, e, t_hi, tr, c, c],
            )
        };
        let (lo, hi) = arrays(&steady);
        let (hard_lo, hard_hi) = arrays(&hard);
        let scale = std::array::from_fn(|q| 0.5 * (hi[q] - lo[q]));
        // Linearised about hover: tilt ~ horizontal acceleration / g, and so on for the rates;
        // the thrust ~ m (g + vertical acceleration). The yaw rotates the horizontal components.
        let g = model.g;
        let rot = psi.cos().abs() + psi.sin().abs();
        let hover = model.hover_thrust();
        let inf = f64::INFINITY;
        let t_room = (hi[6] - hover).min(hover - lo[6]) / model.m;
        let budget_h = [
            inf,
            inf,
            g * hi[0] / rot,
            g * hi[2] / rot,
            g * hi[4] / rot,
            hi[8],
        ];
        let budget_v = [inf, inf, t_room, hi[7] / model.m, inf, inf];
        let q = &tuning.torque;
        let keep = 1.0 - DEFAULT_LIMIT_MARGIN;
        Ok(Self {
            lo,
            hi,
            hard_lo,
            hard_hi,
            scale,
            budget_h: budget_h.map(|v| share * v),
            budget_v: budget_v.map(|v| share * v),
            eta_ddot_hard: hard_hi[4],
            yaw_rate: keep * q.dpsi_max / dt,
            yaw_acc: keep * q.taup_max,
            share,
        })
    }

    /// The first length (s): every term of `delta` that shrinks as `L` grows (order `j` of the
    /// term `k < j`, `|dev_k| PEAK[k][j] L^(k-j)`) within an equal part of its order's budget.
    fn first_length(&self, dev: &[[f64; 3]; NB]) -> f64 {
        let mut len = MIN_LENGTH;
        // `j` is a derivative order: it indexes the budgets and the columns of `PEAK[k]` alike.
        #[allow(clippy::needless_range_loop)]
        for j in 2..ORDERS {
            let parts = j.min(NB) as f64;
            for (k, dk) in dev.iter().enumerate().take(j.min(NB)) {
                for (i, d) in dk.iter().enumerate() {
                    let budget = if i < 2 {
                        self.budget_h[j]
                    } else {
                        self.budget_v[j]
                    };
                    if d.abs() > 0.0 && budget.is_finite() {
                        let need =
                            (parts * d.abs() * PEAK[k][j] / budget).powf(1.0 / (j - k) as f64);
                        len = len.max(need);
                    }
                }
            }
        }
        len.min(MAX_LENGTH)
    }
}

/// What one design did (for the cost report and the diagnostics of the studies).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JoinReport {
    /// Lengths checked.
    pub tries: usize,
    /// Whether the chosen length passed the check; if no length did, the one with the least
    /// excess is used.
    pub feasible: bool,
    /// Largest excess of the chosen join over its limits, in units of the limits' half-widths
    /// (`<= 0` when feasible), and which output.
    pub worst: f64,
    pub worst_output: &'static str,
    pub len: f64,
}

/// Designs the join from the vehicle's `init` (position, velocity, acceleration, jerk at `t0`)
/// onto `base` (docs/design.md §4.6).
pub fn design(
    base: &Reference,
    t0: f64,
    init: [[f64; 3]; NB],
    lim: &JoinLimits,
) -> (Join, JoinReport) {
    let d = base.derivs(t0);
    let dev: [[f64; 3]; NB] =
        std::array::from_fn(|k| std::array::from_fn(|i| init[k][i] - d[k][i]));
    let cap = MAX_LENGTH;
    let mut len = lim.first_length(&dev).min(cap);
    let mut best: Option<(Join, JoinReport)> = None;
    for tries in 1..=TRIES {
        let join = Join { t0, len, dev };
        let (worst, q) = check(base, &join, lim);
        let report = JoinReport {
            tries,
            feasible: worst <= 0.0,
            worst,
            worst_output: NAMES[q],
            len,
        };
        if report.feasible {
            return (join, report);
        }
        if best.is_none_or(|(_, b)| worst < b.worst) {
            best = Some((join, report));
        }
        if len >= cap {
            break;
        }
        len = (len * GROWTH).min(cap);
    }
    let (join, mut report) = best.expect("TRIES >= 1");
    report.tries = TRIES;
    (join, report)
}

/// The largest excess of `join` over the limits of [`design`]'s check (`<= 0`: it passes), in
/// units of the limits' half-widths: what the MPC re-checks before re-designing a start join
/// (docs/design.md §4.6).
pub fn excess(base: &Reference, join: &Join, lim: &JoinLimits) -> f64 {
    check(base, join, lim).0
}

/// The checked outputs of the joined reference at `t`.
fn outputs(base: &Reference, join: &Join, t: f64) -> [f64; NQ] {
    let mut d = base.derivs(t);
    if let Some(dd) = join.delta(t) {
        for (o, a) in d.iter_mut().zip(dd) {
            for i in 0..3 {
                o[i] += a[i];
            }
        }
    }
    let f = flat_outputs(base.model(), &[d[1], d[2], d[3], d[4]], base.config().psi);
    [
        f.eta[0],
        f.eta[1],
        f.eta_dot[0],
        f.eta_dot[1],
        f.eta_ddot[0],
        f.eta_ddot[1],
        f.thrust,
        f.thrust_dot,
        d[5][0],
        d[5][1],
    ]
}

/// The largest excess of `join` over its limits on the check grid (`<= 0`: none) and the
/// output it is on. The limits at `t0` are the wider of the bounds and the start's value (for
/// an angle, plus its stopping distance under the angular-acceleration bound: a tilting start
/// keeps tilting while it brakes); they narrow to the steady limits with a smooth step over the
/// start's recovery time (at least [`RELAX_MIN`]).
fn check(base: &Reference, join: &Join, lim: &JoinLimits) -> (f64, usize) {
    let v0 = outputs(base, join, join.t0);
    let (mut lo0, mut hi0) = (lim.hard_lo, lim.hard_hi);
    let mut recovery: f64 = 0.0;
    for q in 0..NQ {
        let stop = if q < 2 {
            let r = v0[q + 2];
            r * r.abs() / (2.0 * lim.eta_ddot_hard)
        } else {
            0.0
        };
        lo0[q] = lo0[q].min(v0[q] + stop.min(0.0));
        hi0[q] = hi0[q].max(v0[q] + stop.max(0.0));
        if q < 2 {
            // Stop the rate, come back from the overshoot past the steady angle limit, and get
            // the rate inside its limit (at the hard angular acceleration).
            let (r, acc) = (v0[q + 2].abs(), lim.eta_ddot_hard);
            let peak = (v0[q] + stop).abs();
            let excess = (peak - lim.hi[q]).max(0.0);
            recovery = recovery
                .max(r / acc + 2.0 * (excess / acc).sqrt() + (r - lim.hi[q + 2]).max(0.0) / acc);
        }
    }
    let tau = RELAX_MIN.max(RELAX_FACTOR * recovery);
    let mut worst = (f64::NEG_INFINITY, 0);
    for i in 0..=GRID {
        let t = join.t0 + join.len * i as f64 / GRID as f64;
        let v = if i == 0 { v0 } else { outputs(base, join, t) };
        let x = ((t - join.t0) / tau).clamp(0.0, 1.0);
        let w = 1.0 - x * x * (3.0 - 2.0 * x);
        for q in 0..NQ {
            let lo = lim.lo[q] + w * (lo0[q] - lim.lo[q]);
            let hi = lim.hi[q] + w * (hi0[q] - lim.hi[q]);
            let e = (v[q] - hi).max(lo - v[q]) / lim.scale[q];
            if e > worst.0 || e.is_nan() {
                worst = (if e.is_nan() { f64::INFINITY } else { e }, q);
            }
        }
    }
    worst
}

/// Position, velocity, acceleration and jerk of a vehicle with model `model` at `pos`, `vel`,
/// attitude `eta` and attitude rates `eta_dot`, under the thrust `thrust` held (zero thrust
/// rate), with the nominal drag and the disturbance acceleration `d` (the attitude layer's
/// model, docs/design.md §5.1).
pub fn vehicle_derivs(
    model: &QuadParams,
    pos: [f64; 3],
    vel: [f64; 3],
    eta: [f64; 3],
    eta_dot: [f64; 3],
    thrust: f64,
    d: [f64; 3],
) -> [[f64; 3]; NB] {
    let m = model.m;
    let (sf, cf) = eta[0].sin_cos();
    let (st, ct) = eta[1].sin_cos();
    let (sp, cp) = eta[2].sin_cos();
    // R e3 (docs/design.md §1) and its partial derivatives in phi, theta, psi.
    let r = [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct];
    let dr_phi = [-sf * st * cp + cf * sp, -sf * st * sp - cf * cp, -sf * ct];
    let dr_theta = [cf * ct * cp, cf * ct * sp, -cf * st];
    let dr_psi = [-cf * st * sp + sf * cp, cf * st * cp + sf * sp, 0.0];
    let drag = model.drag_force(vel);
    let acc: [f64; 3] = std::array::from_fn(|i| {
        thrust / m * r[i] - if i == 2 { model.g } else { 0.0 } + drag[i] / m + d[i]
    });
    let slope = model.drag_jacobian(vel);
    let jerk = std::array::from_fn(|i| {
        let rdot = dr_phi[i] * eta_dot[0] + dr_theta[i] * eta_dot[1] + dr_psi[i] * eta_dot[2];
        thrust / m * rdot + slope[i] * acc[i] / m
    });
    [pos, vel, acc, jerk]
}

/// The reference a two-layer MPC tracks: its base reference, joined from where the vehicle was
/// when it was last off it (`join`), and the yaw's way back (`yaw`).
#[derive(Clone, Debug)]
pub struct Tracked {
    base: Arc<Reference>,
    join: Option<Join>,
    yaw: Option<YawJoin>,
    /// The samples of the last [`Tracked::sample_horizon`], with their times: a horizon one
    /// sample later shares all but one of them. Emptied whenever the join or the yaw changes.
    memo: Vec<(f64, RefSample)>,
}

impl Tracked {
    pub fn new(base: Arc<Reference>) -> Self {
        Self {
            base,
            join: None,
            yaw: None,
            memo: Vec::new(),
        }
    }

    /// Room for horizons of `n` samples, so [`Tracked::sample_horizon`] never allocates.
    pub fn reserve_horizon(&mut self, n: usize) {
        self.memo.reserve(n.saturating_sub(self.memo.len()));
    }

    /// `out[s] = self.sample(t0 + s dt)`, bitwise: a sample whose time equals, bit for bit, one
    /// of the previous call's is copied from it instead of evaluated again (the reference is a
    /// pure function of the time while the join and the yaw stay; a step later the horizon
    /// shares all but its last sample with the one before). No heap allocation once
    /// [`Tracked::reserve_horizon`] has sized it (issue: performance).
    pub fn sample_horizon(&mut self, t0: f64, dt: f64, out: &mut [RefSample]) {
        let mut j = 0;
        for (s, r) in out.iter_mut().enumerate() {
            let t = t0 + s as f64 * dt;
            while j < self.memo.len() && self.memo[j].0 < t {
                j += 1;
            }
            *r = match self.memo.get(j) {
                Some(&(tm, m)) if tm.to_bits() == t.to_bits() => m,
                _ => self.sample(t),
            };
        }
        self.memo.clear();
        if self.memo.capacity() >= out.len() {
            self.memo.extend(
                out.iter()
                    .enumerate()
                    .map(|(s, r)| (t0 + s as f64 * dt, *r)),
            );
        }
    }

    pub fn base(&self) -> &Arc<Reference> {
        &self.base
    }

    pub fn join(&self) -> Option<&Join> {
        self.join.as_ref()
    }

    pub fn yaw(&self) -> Option<&YawJoin> {
        self.yaw.as_ref()
    }

    pub fn set_join(&mut self, j: Option<Join>) {
        self.join = j;
        self.memo.clear();
    }

    pub fn set_yaw(&mut self, y: Option<YawJoin>) {
        self.yaw = y;
        self.memo.clear();
    }

    /// The tracked reference at `t`: the base reference's sample where no join acts (bitwise),
    /// else the flat map of the summed derivatives; the yaw join adds to the yaw, its rate and
    /// acceleration. No heap allocation.
    pub fn sample(&self, t: f64) -> RefSample {
        let mut r = match self.join.as_ref().and_then(|j| j.delta(t)) {
            None => self.base.sample(t),
            Some(dd) => {
                let b = self.base.derivs(t);
                let d: [[f64; 3]; 5] =
                    std::array::from_fn(|k| std::array::from_fn(|i| b[k][i] + dd[k][i]));
                flat_sample(
                    self.base.model(),
                    d[0],
                    [d[1], d[2], d[3], d[4]],
                    self.base.config().psi,
                )
            }
        };
        if let Some(y) = &self.yaw {
            let (p, pd, pdd) = y.at(t);
            r.eta[2] += p;
            r.eta_dot[2] += pd;
            r.eta_ddot[2] += pdd;
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::ReferenceConfig;

    /// The basis meets its conditions at both ends and the peak table bounds it.
    #[test]
    fn basis_conditions_and_peaks() {
        for k in 0..NB {
            for j in 0..ORDERS {
                let at0 = horner(&DPHI[k][j], NC - 1 - j, 0.0);
                let at1 = horner(&DPHI[k][j], NC - 1 - j, 1.0);
                if j <= 4 {
                    let want = if j == k { 1.0 } else { 0.0 };
                    assert!((at0 - want).abs() < 1e-12, "phi{k}^({j})(0) = {at0}");
                    assert!(at1.abs() < 1e-9, "phi{k}^({j})(1) = {at1}");
                }
                let n = 20_000;
                let peak = (0..=n)
                    .map(|i| horner(&DPHI[k][j], NC - 1 - j, i as f64 / n as f64).abs())
                    .fold(0.0, f64::max);
                assert!(
                    peak <= PEAK[k][j] && peak >= 0.99 * PEAK[k][j],
                    "peak of |phi{k}^({j})| {peak} vs table {}",
                    PEAK[k][j]
                );
            }
        }
    }

    #[test]
    fn yaw_peaks() {
        let j = |d0, r0| YawJoin {
            t0: 0.0,
            len: 1.0,
            d0,
            r0,
        };
        let n = 20_000;
        let peak = |f: &dyn Fn(f64) -> f64| {
            (0..=n)
                .map(|i| f(i as f64 / n as f64).abs())
                .fold(0.0, f64::max)
        };
        let (a, b) = (j(1.0, 0.0), j(0.0, 1.0));
        let p = [
            peak(&|s| a.at(s).1),
            peak(&|s| a.at(s).2),
            peak(&|s| b.at(s).2),
        ];
        for (got, table) in p.iter().zip(YAW_PEAK) {
            assert!(*got <= table && *got >= 0.99 * table, "{got} vs {table}");
        }
        assert!(peak(&|s| b.at(s).1) <= 1.0 + 1e-12);
        // Ends: the offset and rate at t0, zero (with zero rate and acceleration) at the end.
        let y = YawJoin {
            t0: 1.0,
            len: 2.0,
            d0: 0.3,
            r0: -0.1,
        };
        let (p0, r0, a0) = y.at(1.0);
        assert!((p0 - 0.3).abs() < 1e-15 && (r0 + 0.1).abs() < 1e-15 && a0.abs() < 1e-15);
        let (p1, r1, a1) = y.at(3.0 - 1e-12);
        assert!(p1.abs() < 1e-9 && r1.abs() < 1e-9 && a1.abs() < 1e-9);
    }

    fn base() -> (Reference, Tuning) {
        let model = QuadParams::default();
        let tuning = Tuning::default_tuning();
        let r = crate::build::reference_for(&tuning, &model, ReferenceConfig::default()).unwrap();
        (r, tuning)
    }

    /// The joined reference starts at the vehicle's position to jerk, matches the base
    /// reference's snap there, and meets the base reference at the end.
    #[test]
    fn joined_reference_starts_at_the_vehicle_and_meets_the_base() {
        let (r, tuning) = base();
        let r = Arc::new(r);
        let lim = JoinLimits::new(&tuning, r.model(), 0.0).unwrap();
        let t0 = 1.3;
        let b = r.derivs(t0);
        let init = [
            [b[0][0] + 0.4, b[0][1] - 0.3, b[0][2] + 0.2],
            [0.1, -0.2, 0.3],
            [0.5, 0.2, -0.1],
            [-0.4, 0.3, 0.2],
        ];
        let (join, report) = design(&r, t0, init, &lim);
        assert!(report.tries >= 1 && report.len >= MIN_LENGTH);
        let mut tr = Tracked::new(r.clone());
        tr.set_join(Some(join));
        let dd = join.delta(t0).unwrap();
        for k in 0..4 {
            for i in 0..3 {
                assert!(
                    (b[k][i] + dd[k][i] - init[k][i]).abs() < 1e-12,
                    "order {k} axis {i}"
                );
            }
        }
        for v in &dd[4] {
            assert!(v.abs() < 1e-12, "snap deviation at t0");
        }
        // Continuity at the end (up to snap) and the base afterwards.
        let te = join.end();
        let before = join.delta(te - 1e-9).unwrap();
        for o in &before[..5] {
            for v in o {
                assert!(v.abs() < 1e-6, "{before:?}");
            }
        }
        assert_eq!(tr.sample(te + 0.01), r.sample(te + 0.01));
        assert_eq!(tr.sample(t0 - 0.01), r.sample(t0 - 0.01));
        // The derivatives of the joined sample match differences of its position.
        let t = t0 + 0.3 * join.len;
        let h = 1e-4;
        let (sp, sm, s) = (tr.sample(t + h), tr.sample(t - h), tr.sample(t));
        for i in 0..3 {
            let v = (sp.pos[i] - sm.pos[i]) / (2.0 * h);
            assert!((v - s.vel[i]).abs() < 1e-6, "{v} vs {}", s.vel[i]);
            let e = (sp.eta[i.min(1)] - sm.eta[i.min(1)]) / (2.0 * h);
            assert!((e - s.eta_dot[i.min(1)]).abs() < 1e-5);
        }
    }

    /// The length never passes [`MAX_LENGTH`], even from a start no length fits (a 5 deg tilt,
    /// the angle bound itself, plus 1 m and 0.5 m/s): longer joins fly further off.
    #[test]
    fn the_length_is_capped() {
        let (r, tuning) = base();
        let lim = JoinLimits::new(&tuning, r.model(), 0.0).unwrap();
        let b = r.derivs(0.0);
        let a = r.model().g * (5f64.to_radians()).tan();
        let init = [
            [b[0][0] + 1.0, b[0][1], b[0][2] - 1.0],
            [0.0, 0.0, 0.5],
            [0.0, -a, 0.0],
            [0.0; 3],
        ];
        let (join, report) = design(&r, 0.0, init, &lim);
        assert!(
            join.len <= MAX_LENGTH && report.len == join.len,
            "{report:?}"
        );
    }

    /// [`excess`] is the check [`design`] reports: the MPC's re-check of a start join
    /// (docs/design.md §4.6) sees what the design saw.
    #[test]
    fn excess_is_the_designs_worst() {
        let (r, tuning) = base();
        let lim = JoinLimits::new(&tuning, r.model(), 0.0).unwrap();
        let b = r.derivs(0.0);
        let a = r.model().g * (5f64.to_radians()).tan();
        for jerk in [0.0, 1.7] {
            let init = [
                [b[0][0] + 1.0, b[0][1], b[0][2] - 1.0],
                [0.0, 0.0, 0.5],
                [0.0, -a, 0.0],
                [0.0, jerk, 0.0],
            ];
            let (join, report) = design(&r, 0.0, init, &lim);
            assert_eq!(excess(&r, &join, &lim), report.worst);
        }
    }

    /// The base reference's crackle (`derivs`) is the derivative of its snap.
    #[test]
    fn base_crackle_is_the_derivative_of_the_snap() {
        let (r, _) = base();
        for t in [0.3, 2.2, 4.9, 7.7] {
            let h = 1e-5;
            let (p, m, d) = (r.derivs(t + h), r.derivs(t - h), r.derivs(t));
            for i in 0..3 {
                let c = (p[4][i] - m[4][i]) / (2.0 * h);
                assert!(
                    (c - d[5][i]).abs() < 1e-4 * (1.0 + c.abs()),
                    "{c} vs {}",
                    d[5][i]
                );
            }
            let s = r.sample(t);
            assert_eq!(
                [d[0], d[1], d[2], d[3], d[4]],
                [s.pos, s.vel, s.acc, s.jerk, s.snap]
            );
        }
    }

    /// Vehicle derivatives: the jerk is the time derivative of the acceleration along the
    /// attitude rates (thrust held).
    #[test]
    fn vehicle_jerk_matches_differences() {
        let m = QuadParams::default();
        let (eta, rates) = ([0.05, -0.07, 0.3], [0.2, -0.1, 0.15]);
        let vel = [0.4, -0.3, 0.2];
        let f = |h: f64| {
            let e = std::array::from_fn(|i| eta[i] + h * rates[i]);
            vehicle_derivs(&m, [0.0; 3], vel, e, rates, 5.1, [0.01, 0.0, -0.02])
        };
        let h = 1e-6;
        let (p, mm, c) = (f(h), f(-h), f(0.0));
        for i in 0..3 {
            // Drag changes with the velocity too; its part of the jerk is slope * acc / m.
            let rot = (p[2][i] - mm[2][i]) / (2.0 * h);
            let drag = m.drag_jacobian(vel)[i] * c[2][i] / m.m;
            assert!((rot + drag - c[3][i]).abs() < 1e-6, "axis {i}");
        }
    }
}
