//! The tunings of docs/design.md §6b. `paper` is Tables 1-2 as printed (in SI units and radians);
//! `default` changes only what docs/design.md §9/§9b and this project's measurements show must change.
//! Every departure is listed in the README's tuning table with its measured effect. `tracking` is
//! another name of `default` (docs/design.md §6b.8), kept for the runs that name it.

use quad_model::field;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TuningKind {
    Default,
    Paper,
    Tracking,
}

impl TuningKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::Default => "default",
            Self::Paper => "paper",
            Self::Tracking => "tracking",
        }
    }
    pub const ALL: [TuningKind; 3] = [Self::Default, Self::Paper, Self::Tracking];

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }

    /// One line on what the tuning is (the FMU's enumeration item description).
    pub fn description(self) -> &'static str {
        match self {
            Self::Default => {
                "the project's tuning (docs/design.md §6b: each change from the paper, measured)"
            }
            Self::Paper => "Tables 1-2 exactly as printed",
            Self::Tracking => {
                "the same as default (docs/design.md §6b.8): the name of its sampled-angle \
                 top layer before default took it over"
            }
        }
    }
}

/// Top layer (docs/design.md §5): state `[xi; xi_dot]`, input `[T, phi, theta]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttitudeTuning {
    pub np: usize,
    pub qx: [f64; 6],
    pub qu: [f64; 3],
    pub qdu: [f64; 3],
    pub qtx: [f64; 6],
    /// `|phi|, |theta| <= angle_max` (rad).
    pub angle_max: f64,
    /// Per-step change of `phi, theta` (rad).
    pub dangle_max: f64,
    /// `T in [t_min, t_max]` (N).
    pub t_min: f64,
    pub t_max: f64,
    /// Per-step change of `T` (N).
    pub dt_max: f64,
    /// Angles as samples (docs/design.md §5.8): the planned `phi*, theta*` of step `s` are the
    /// angles at `t_{k+s+1}` the torque layer is to reach, the prediction model applies their
    /// mean over each step (the first step starting from the measured angles), and the thrust's
    /// reference is the flat thrust at the middle of its step. `false` is the paper's form: each
    /// planned angle held over its step, every reference taken at the step's start.
    #[serde(default)]
    pub sampled_angles: bool,
    /// With sampled angles: how far (in steps) the torque layer's angle targets lead the plan's
    /// correction, the planned angles minus the flat ones (docs/design.md §5.8). The flat part
    /// is tracked at its own sample, with the flat rate and `tau'` as feedforward; the
    /// correction has no such feedforward, and this lead stands in for it. 0 aims every sample
    /// at the plan exactly.
    #[serde(default)]
    pub correction_lead: f64,
    /// With sampled angles: the first step's mean angle from the measured rate, `eta +
    /// eta_dot dt/2` (the torque layer cannot move it by more than `tau'_max dt^2/6`), instead of
    /// `(eta + a_1)/2`, the mean of the measured angle and the plan's first sample
    /// (docs/design.md §5.8). The plan's first sample then enters the model from step 1 on.
    #[serde(default)]
    pub first_step_from_rate: bool,
    /// The large-signal regime of the two layers (docs/design.md §5.9): once an applied input
    /// (`T`, `phi*`, `theta*`) sits at its box bound, the input weights are this many times
    /// `qu` until none has been at its bound for `saturated_hold` (s). `<= 1`: off (the paper's
    /// fixed weights). The top layer's 0.2 s horizon asks for the full tilt (or thrust) for any
    /// error above a few cm and reverses it at its rate bound, faster than the inner loop (or
    /// the thrust-rate bound over the swing) follows; weighing the inputs more there slows the
    /// swings to what is followed.
    #[serde(default)]
    pub saturated_qu_factor: f64,
    #[serde(default)]
    pub saturated_hold: f64,
}

/// Lower layer (docs/design.md §6): state `[eta; eta_dot]`, input `tau'`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TorqueTuning {
    pub np: usize,
    pub qx: [f64; 6],
    pub qu: [f64; 3],
    pub qdu: [f64; 3],
    pub qtx: [f64; 6],
    /// `|phi|, |theta| <= angle_max` (rad), soft.
    pub angle_max: f64,
    /// Per-step change of `phi, theta` (rad), soft.
    pub dangle_max: f64,
    /// Per-step change of `psi` (rad), soft.
    pub dpsi_max: f64,
    /// `|tau'| <= taup_max` (rad/s^2), hard.
    pub taup_max: f64,
    /// Per-step change of `tau'` (rad/s^2), hard.
    pub dtaup_max: f64,
    /// Relative tightening of the soft per-step angle-change rows (roll, pitch and yaw) inside
    /// the torque layer's QP: it plans the changes within `(1 - dangle_margin)` of `dangle_max`
    /// and `dpsi_max` (the bounds counted stay the printed ones). The plant's change over a
    /// step differs from the layer's ZOH double integrator by the computed torque held while
    /// `M(eta)` and `V` move (measured 7e-8 to 1.7e-7 of the bound), so a plan that rides the
    /// bound exactly breaks it by that much (docs/design.md §5.8). 0 in both tunings.
    #[serde(default)]
    pub dangle_margin: f64,
    /// Terminal cost of roll and pitch from the discrete Riccati equation (docs/design.md §6.5):
    /// 0 keeps `qtx`; a value `r > 0` replaces their terminal angle and rate weights by the
    /// cost-to-go `[e_eta; e_rate]' P [e_eta; e_rate]` (cross term included) of the axis's ZOH
    /// double integrator under the LQR with the stage weights `qx` (angle, rate) and the input
    /// weight `r` (`qdu` is not in it; 0 in `default`). Why: the 80 ms horizon cannot see that
    /// braking a 10 °/s rate within `taup_max` takes 0.6 s, so it chases each new target at its
    /// bound and overshoots (docs/region-of-attraction.md, "Tried and rejected"). A large `r` is
    /// the cost of a slow linear law that stays within `tau'` (at 86 its gain gives `taup_max`
    /// for a 5° error), whose `P` values the horizon's end by the braking still to come. 0 in
    /// `paper`, 40 (scheduled) in `default` and `tracking`: measured with `examples/torque_probe`,
    /// at 40 on every step it removes the no-join cycle and the Dryden 1.5 m/s cycles but costs
    /// the nominal tracking (scenario 2 `mpc_dob` 0.0297 -> 0.070, scenario 1 0.0020 -> 0.0032);
    /// `terminal_lqr_schedule` keeps the cure without that cost.
    #[serde(default)]
    pub terminal_lqr_qu: f64,
    /// With `terminal_lqr_qu > 0`: use its terminal weights only in the large-signal regime
    /// (docs/design.md §6.5), per axis (roll, pitch): from the step after an applied `tau'` sat
    /// at `taup_max` (within 1e-9 relative) until it has stayed off the bound for
    /// `terminal_lqr_hold`; the printed `qtx` otherwise. Why: the braking-aware terminal cost
    /// cures the two-layer cycle, whose swings ride the `tau'` bound, but always on it makes the
    /// layer aim at the horizon's last target and costs the nominal tracking, which never
    /// reaches the bound (the paper scenarios: scheduled, they are bitwise those without the
    /// option). `false` with `terminal_lqr_qu > 0`: the DARE weights on every step. Off in
    /// `paper`, on in `default` and `tracking`.
    #[serde(default)]
    pub terminal_lqr_schedule: bool,
    /// Hold time (s) of `terminal_lqr_schedule`: how long the applied roll or pitch `tau'` must
    /// stay off its bound before that axis returns to the printed terminal weights (rounded to
    /// whole samples; 0 in `paper`, 1 s in `default` and `tracking`), in `[0, 60]`. Measured with `examples/torque_probe`
    /// at `terminal_lqr_qu = 40` (Dryden seeds 1-20, `mpc_dob` / `mpc` mean IAE): 1 s is the
    /// value to use. Shorter holds switch back inside a cycle's swing and restart it (0.5 s:
    /// 3 m/s 6.29 / 5.96, `mpc_dob` worse than `mpc`; 0 to 0.25 s leave seeds cycling at
    /// 1.5 m/s); 1 s: 1.5 m/s 0.1671 / 0.1856 with no seed cycling, 3 m/s 5.75 / 5.97; longer
    /// ones only keep the DARE cost on after the cycle has gone (2 s: `mpc` 1.5 m/s 0.1899,
    /// 9 `mpc` seeds at 3 m/s against 7).
    #[serde(default)]
    pub terminal_lqr_hold: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tuning {
    pub kind: TuningKind,
    /// Sample period (s).
    pub dt: f64,
    pub attitude: AttitudeTuning,
    pub torque: TorqueTuning,
    /// L1 penalty on the slack of every soft (angle) constraint.
    pub slack_weight: f64,
    /// Number of B-spline control points per axis of the reference (docs/design.md §4: 16 to 20).
    pub n_ctrl: usize,
    /// Joining reference at the first step (docs/design.md §4.6): 1 joins from a start off the
    /// reference, 0 tracks the base reference from wherever the vehicle is.
    pub join_start: f64,
    /// Fraction of each limit the join's correction alone may take in its first length
    /// (docs/design.md §4.6), in `(0, 1]`.
    pub join_share: f64,
    /// In-flight re-plan (docs/design.md §4.6): a new join from the current state when the
    /// position error to the tracked reference exceeds this (m); 0 never re-plans in flight.
    pub replan_err: f64,
    /// Hysteresis of the in-flight re-plan (m): after one, the next needs the error to have come
    /// back below this first, or that join to have ended; in `[0, replan_err)`.
    pub replan_rearm: f64,
    /// Shortest time between two in-flight re-plans (s).
    pub replan_cooldown: f64,
    /// The QP solver of both MPC layers (docs/design.md §12.1); not a tuning of the control law:
    /// both give the same answers to the solvers' tolerances.
    #[serde(default)]
    pub qp_solver: QpSolver,
}

/// Which solver the MPC layers use (docs/design.md §12.1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum QpSolver {
    /// The dense active-set fast path (`dense-qp`), Clarabel when it cannot certify a step.
    #[default]
    ActiveSet,
    /// Clarabel alone: the reference the fast path is tested against.
    Clarabel,
}

const DEG: f64 = std::f64::consts::PI / 180.0;

impl Tuning {
    /// Tables 1 and 2 exactly as printed (data/paper.toml of `quad-model`).
    pub fn paper() -> Self {
        use quad_model::paper::{table1, table2};
        Self {
            kind: TuningKind::Paper,
            dt: quad_model::paper::study::STEP,
            attitude: AttitudeTuning {
                np: table2::attitude::NP,
                qx: table2::attitude::QX,
                qu: table2::attitude::QU,
                qdu: table2::attitude::QDU,
                qtx: table2::attitude::QTX,
                angle_max: table1::ATT_ANGLE_MAX_DEG * DEG,
                dangle_max: table1::ATT_DANGLE_MAX_DEG * DEG,
                t_min: table1::T_MIN,
                t_max: table1::T_MAX,
                dt_max: table1::DT_MAX,
                sampled_angles: false,
                correction_lead: 0.0,
                first_step_from_rate: false,
                saturated_qu_factor: 0.0,
                saturated_hold: 0.0,
            },
            torque: TorqueTuning {
                np: table2::torque::NP,
                qx: table2::torque::QX,
                qu: table2::torque::QU,
                qdu: table2::torque::QDU,
                qtx: table2::torque::QTX,
                angle_max: table1::TQ_ANGLE_MAX_DEG * DEG,
                dangle_max: table1::TQ_DANGLE_MAX_DEG * DEG,
                dpsi_max: table1::TQ_DPSI_MAX_DEG * DEG,
                taup_max: table1::TAUP_MAX_DEG * DEG,
                dtaup_max: table1::DTAUP_MAX_DEG * DEG,
                dangle_margin: 0.0,
                terminal_lqr_qu: 0.0,
                terminal_lqr_schedule: false,
                terminal_lqr_hold: 0.0,
            },
            slack_weight: 1.0e4,
            n_ctrl: 20,
            // The paper has no joining reference (docs/design.md §4.6): none in `paper`.
            join_start: 0.0,
            join_share: 0.5,
            replan_err: 0.0,
            replan_rearm: 0.05,
            replan_cooldown: 2.0,
            qp_solver: QpSolver::ActiveSet,
        }
    }

    /// The project's tuning: see the README's tuning table for each change and its measurement.
    pub fn default_tuning() -> Self {
        let mut t = Self::paper();
        t.kind = TuningKind::Default;
        // docs/design.md §9b: a 100 ms attitude horizon cannot anticipate the printed T rate bound.
        t.attitude.np = 20;
        // docs/design.md §9 cause 1: Qx = 1000 against Qu = 1.5 makes the inner loop slower than the outer one.
        t.torque.qu = t.torque.qu.map(|q| q * 0.01);
        // docs/design.md §9b: a resting min-snap reference needs 4-5x the printed tau' rate budget.
        t.torque.dtaup_max = 10.0 * DEG;
        // docs/design.md §9b: the reference must fit the enforced bounds. With 20 control points no spline
        // through the waypoints meets the bound-aware limits of the printed T rate bound
        // (`ReferenceConfig::with_limits_for`); 26 is the fewest that does.
        t.n_ctrl = 26;
        // Better terminal cost (docs/design.md §6b): the printed Qtx weighs the terminal velocities by 1,
        // so a 200 ms horizon may end at speed and the loop, whose inner attitude lag the top
        // layer does not model, overshoots into a saturated oscillation: from a 5 cm offset it
        // diverged. 200 on the terminal velocities makes 5 and 20 cm offsets converge (README).
        t.attitude.qtx[3..].fill(200.0);
        // Region of attraction (docs/design.md §4.6, docs/region-of-attraction.md): from a
        // start off the reference, and past 0.15 m of error in flight, track a joining reference
        // from where the vehicle is. 0.15 m is above `mpc`'s 0.128 m peak error in the nominal
        // gust of scenario 2, so neither paper scenario re-plans.
        t.join_start = 1.0;
        t.replan_err = 0.15;
        // The two layers' horizontal cycle (docs/design.md §6.5, docs/region-of-attraction.md):
        // once roll's or pitch's applied tau' sits at its bound, the torque layer values its
        // horizon's end by the DARE cost-to-go of a braking law with input weight 40 (a 5 deg
        // error asks for about 10 deg/s^2), for 1 s after it left the bound. The nominal
        // scenarios never reach the bound (largest |tau'|/taup_max 0.85-0.91), so they are
        // unchanged bit for bit; Dryden sigma_u 1.5 m/s no longer cycles, 3 m/s mpc_dob 7.43 ->
        // 5.75, the combined full-magnitude starts 78/80 -> 80/80.
        t.torque.terminal_lqr_qu = 40.0;
        t.torque.terminal_lqr_schedule = true;
        t.torque.terminal_lqr_hold = 1.0;
        // The layers' timing made consistent (docs/design.md §5.6 "Where the scenario-1 error
        // comes from", §5.8): the top layer plans the angles as samples the torque layer is to
        // reach, step 0 from the measured angle rate. Scenario 1 IAE 0.0020 -> 1.4e-5, scenario
        // 2 0.0297 -> 0.0224. No lead of the plan's correction: with the scheduled terminal cost
        // above, the Dryden cycles that a lead of 0.65 traded scenario 2 for (0.0262) are gone
        // at every lead (§5.8's table).
        t.attitude.sampled_angles = true;
        t.attitude.correction_lead = 0.0;
        t.attitude.first_step_from_rate = true;
        // §5.8: the CTC's held torque moves the plant up to 1.7e-7 of the bound off the ZOH
        // prediction; the margin keeps a plan on the bound from landing just past it.
        t.torque.dangle_margin = 1e-5;
        // docs/design.md §5.9: four times the input weights while an applied input rides its
        // box bound, for 1 s after. Ends the ±0.1 m cycle at rest (Dryden 3 m/s seed 7, 11 of
        // the 800 combined-start runs of seeds 1-10), which the joins do not see (below their
        // 0.15 m), and shortens the returns after strong gusts; the paper scenarios never reach
        // a bound and are unchanged bit for bit.
        t.attitude.saturated_qu_factor = 4.0;
        t.attitude.saturated_hold = 1.0;
        t
    }

    /// The name of the tuning that made the layers' timing consistent before `default` took it
    /// over (docs/design.md §5.8): the same tuning as `default`, kept so that runs and FMU
    /// set-ups that name it still load.
    pub fn tracking() -> Self {
        let mut t = Self::default_tuning();
        t.kind = TuningKind::Tracking;
        t
    }

    pub fn of_kind(kind: TuningKind) -> Self {
        match kind {
            TuningKind::Default => Self::default_tuning(),
            TuningKind::Paper => Self::paper(),
            TuningKind::Tracking => Self::tracking(),
        }
    }

    /// The consistency rules the FMU checks at `fmi2ExitInitializationMode`.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(format!(
                "sample period {} s must be finite and > 0",
                self.dt
            ));
        }
        let a = &self.attitude;
        let q = &self.torque;
        if a.np < 1 || q.np < 1 {
            return Err("horizons must be at least 1".into());
        }
        if a.np < q.np + 1 {
            return Err(format!(
                "attitude horizon {} is shorter than torque horizon {} + 1: the torque layer tracks phi*(k+s) for s = 0..={}",
                a.np, q.np, q.np
            ));
        }
        let all =
            a.qx.iter()
                .chain(&a.qu)
                .chain(&a.qdu)
                .chain(&a.qtx)
                .chain(&q.qx)
                .chain(&q.qu)
                .chain(&q.qdu)
                .chain(&q.qtx);
        if all.clone().any(|w| !w.is_finite() || *w < 0.0) {
            return Err("every weight must be finite and >= 0".into());
        }
        let bounds = [
            ("attitude angle bound", a.angle_max),
            ("attitude angle rate bound", a.dangle_max),
            ("thrust rate bound", a.dt_max),
            ("torque-layer angle bound", q.angle_max),
            ("torque-layer angle rate bound", q.dangle_max),
            ("psi rate bound", q.dpsi_max),
            ("tau' bound", q.taup_max),
            ("tau' rate bound", q.dtaup_max),
        ];
        for (name, v) in bounds {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v} must be finite and > 0"));
            }
        }
        if !(a.t_min.is_finite() && a.t_max.is_finite() && 0.0 <= a.t_min && a.t_min < a.t_max) {
            return Err(format!(
                "thrust bounds [{}, {}] N must satisfy 0 <= T_min < T_max",
                a.t_min, a.t_max
            ));
        }
        if !(a.correction_lead.is_finite() && a.correction_lead >= 0.0) {
            return Err(format!(
                "correction lead {} steps must be finite and >= 0",
                a.correction_lead
            ));
        }
        let m = self.torque.dangle_margin;
        if !(m.is_finite() && (0.0..0.1).contains(&m)) {
            return Err(format!(
                "torque-layer angle-change margin {m} must be finite and in [0, 0.1)"
            ));
        }
        let r = self.torque.terminal_lqr_qu;
        if !(r.is_finite() && r >= 0.0) {
            return Err(format!(
                "torque-layer terminal LQR input weight {r} must be finite and >= 0 (0: off)"
            ));
        }
        // The DARE has a stabilising solution only if the angle is weighted (an unweighted angle
        // of a double integrator is not detectable): refused here rather than at construction.
        if r > 0.0 && !(q.qx[0] > 0.0 && q.qx[1] > 0.0) {
            return Err(format!(
                "torque-layer terminal LQR (input weight {r}) needs the roll and pitch angle \
                 weights qx > 0, not {} and {}",
                q.qx[0], q.qx[1]
            ));
        }
        let (f, h) = (a.saturated_qu_factor, a.saturated_hold);
        if !(f.is_finite() && (0.0..=1e6).contains(&f)) {
            return Err(format!(
                "attitude saturated_qu_factor {f} must be finite and in [0, 1e6]"
            ));
        }
        if !(h.is_finite() && (0.0..=60.0).contains(&h)) {
            return Err(format!(
                "attitude saturated_hold {h} s must be finite and in [0, 60]"
            ));
        }
        let hold = self.torque.terminal_lqr_hold;
        if !(hold.is_finite() && (0.0..=60.0).contains(&hold)) {
            return Err(format!(
                "torque-layer terminal LQR hold time {hold} s must be finite and in [0, 60]"
            ));
        }
        if self.torque.terminal_lqr_schedule && r <= 0.0 {
            return Err(
                "terminal_lqr_schedule needs terminal_lqr_qu > 0 (the weights it switches to, \
                 docs/design.md §6.5)"
                    .into(),
            );
        }
        if a.first_step_from_rate && !a.sampled_angles {
            return Err("first_step_from_rate needs sampled_angles (docs/design.md §5.8)".into());
        }
        if !(self.slack_weight.is_finite() && self.slack_weight > 0.0) {
            return Err("slack weight must be finite and > 0".into());
        }
        if self.join_start != 0.0 && self.join_start != 1.0 {
            return Err(format!(
                "join_start = {} must be 0 (no join) or 1 (join from a start off the reference)",
                self.join_start
            ));
        }
        if !(self.join_share.is_finite() && self.join_share > 0.0 && self.join_share <= 1.0) {
            return Err(format!(
                "join_share = {} must be in (0, 1]",
                self.join_share
            ));
        }
        if !(self.replan_err.is_finite() && self.replan_err >= 0.0) {
            return Err(format!(
                "replan_err = {} m must be finite and >= 0 (0: no re-plan in flight)",
                self.replan_err
            ));
        }
        if !(self.replan_rearm.is_finite()
            && self.replan_rearm >= 0.0
            && (self.replan_err == 0.0 || self.replan_rearm < self.replan_err))
        {
            return Err(format!(
                "replan_rearm = {} m must be finite, >= 0 and below replan_err = {} m",
                self.replan_rearm, self.replan_err
            ));
        }
        if !(self.replan_cooldown.is_finite() && self.replan_cooldown >= 0.0) {
            return Err(format!(
                "replan_cooldown = {} s must be finite and >= 0",
                self.replan_cooldown
            ));
        }
        Ok(())
    }
}

const ATT_STATE: [&str; 6] = ["x", "y", "z", "vx", "vy", "vz"];
const ATT_INPUT: [&str; 3] = ["T", "phi", "theta"];
const TQ_STATE: [&str; 6] = ["phi", "theta", "psi", "phi_dot", "theta_dot", "psi_dot"];
const TQ_INPUT: [&str; 3] = ["tau'_phi", "tau'_theta", "tau'_psi"];

impl quad_model::Fields for Tuning {
    /// Every real bound and weight of Tables 1-2, the sample period and the slack weight, as the
    /// controller FMU names its parameters. The bounds carry the names of `Bounds::FIELDS`.
    const FIELDS: &'static [quad_model::Field<Tuning>] = &[
        field!(
            "sample_period",
            "s",
            "",
            "controller sample period; a communication step must be an integer multiple",
            dt
        ),
        field!(
            "att_angle_max",
            "rad",
            "deg",
            "attitude layer: |phi|, |theta| bound (Table 1)",
            attitude.angle_max
        ),
        field!(
            "att_dangle_max",
            "rad",
            "deg",
            "attitude layer: per-step change of phi, theta (Table 1)",
            attitude.dangle_max
        ),
        field!(
            "T_min",
            "N",
            "",
            "attitude layer: thrust lower bound (Table 1)",
            attitude.t_min
        ),
        field!(
            "T_max",
            "N",
            "",
            "attitude layer: thrust upper bound (Table 1)",
            attitude.t_max
        ),
        field!(
            "dT_max",
            "N",
            "",
            "attitude layer: per-step change of the thrust (Table 1)",
            attitude.dt_max
        ),
        field!(
            "tq_angle_max",
            "rad",
            "deg",
            "torque layer: |phi|, |theta| bound, soft (Table 1)",
            torque.angle_max
        ),
        field!(
            "tq_dangle_max",
            "rad",
            "deg",
            "torque layer: per-step change of phi, theta, soft (Table 1)",
            torque.dangle_max
        ),
        field!(
            "tq_dpsi_max",
            "rad",
            "deg",
            "torque layer: per-step change of psi, soft (Table 1)",
            torque.dpsi_max
        ),
        field!(
            "taup_max",
            "rad/s2",
            "deg/s2",
            "torque layer: |tau'| bound (Table 1)",
            torque.taup_max
        ),
        field!(
            "dtaup_max",
            "rad/s2",
            "deg/s2",
            "torque layer: per-step change of tau' (Table 1)",
            torque.dtaup_max
        ),
        field!(
            "slack_weight",
            "",
            "",
            "L1 penalty on the slack of the soft angle constraints",
            slack_weight
        ),
        field!(
            "join_start",
            "",
            "",
            "1: track a joining reference from a start off the reference, 0: none (docs/design.md §4.6)",
            join_start
        ),
        field!(
            "join_share",
            "",
            "",
            "fraction of each limit the join's correction takes in its first length (docs/design.md §4.6)",
            join_share
        ),
        field!(
            "replan_err",
            "m",
            "",
            "re-plan a join in flight past this position error to the tracked reference; 0: never (docs/design.md §4.6)",
            replan_err
        ),
        field!(
            "replan_rearm",
            "m",
            "",
            "after an in-flight re-plan, the error must come back below this, or the join end, before the next (hysteresis)",
            replan_rearm
        ),
        field!(
            "replan_cooldown",
            "s",
            "",
            "shortest time between two in-flight re-plans",
            replan_cooldown
        ),
        field!("att_Qx", numbered ATT_STATE, "", "", "attitude layer state weight (Table 2)", attitude.qx),
        field!("att_Qu", numbered ATT_INPUT, "", "", "attitude layer input weight (Table 2)", attitude.qu),
        field!("att_Qdu", numbered ATT_INPUT, "", "", "attitude layer input-rate weight (Table 2)", attitude.qdu),
        field!("att_Qtx", numbered ATT_STATE, "", "", "attitude layer terminal weight (Table 2)", attitude.qtx),
        field!("tq_Qx", numbered TQ_STATE, "", "", "torque layer state weight (Table 2)", torque.qx),
        field!("tq_Qu", numbered TQ_INPUT, "", "", "torque layer input weight (Table 2)", torque.qu),
        field!("tq_Qdu", numbered TQ_INPUT, "", "", "torque layer input-rate weight (Table 2)", torque.qdu),
        field!("tq_Qtx", numbered TQ_STATE, "", "", "torque layer terminal weight (Table 2)", torque.qtx),
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sampled-angle options and the torque layer's angle-change margin are validated
    /// (docs/design.md §5.8); on in `default`, off in `paper`.
    #[test]
    fn sampled_angle_options_and_angle_change_margin_are_validated() {
        let p = Tuning::paper();
        assert!(!p.attitude.sampled_angles && !p.attitude.first_step_from_rate);
        assert_eq!(p.torque.dangle_margin, 0.0);
        assert!(p.validate().is_ok());
        let d = Tuning::default_tuning();
        assert!(d.attitude.sampled_angles && d.attitude.first_step_from_rate);
        assert_eq!(
            (d.attitude.correction_lead, d.torque.dangle_margin),
            (0.0, 1e-5)
        );
        assert!(d.validate().is_ok());
        let mut t = Tuning::paper();
        t.attitude.first_step_from_rate = true;
        assert!(
            t.validate().is_err(),
            "first_step_from_rate without sampled angles"
        );
        t.attitude.sampled_angles = true;
        assert!(t.validate().is_ok());
        t.attitude.correction_lead = -1.0;
        assert!(t.validate().is_err());
        let mut t = Tuning::default_tuning();
        for m in [-1e-6, 0.1, f64::NAN] {
            t.torque.dangle_margin = m;
            assert!(t.validate().is_err(), "margin {m}");
        }
        t.torque.dangle_margin = 1e-5;
        assert!(t.validate().is_ok());
        // The top layer's large-signal schedule (docs/design.md §5.9): on in `default`, off in
        // `paper`, validated, and a tuning saved before its fields existed reads as off.
        assert_eq!(
            (p.attitude.saturated_qu_factor, p.attitude.saturated_hold),
            (0.0, 0.0)
        );
        for (f, h) in [
            (-1.0, 1.0),
            (f64::NAN, 1.0),
            (4.0, -0.1),
            (4.0, 61.0),
            (4.0, f64::NAN),
        ] {
            let mut t = Tuning::default_tuning();
            t.attitude.saturated_qu_factor = f;
            t.attitude.saturated_hold = h;
            assert!(t.validate().is_err(), "factor {f}, hold {h}");
        }
        let json = serde_json::to_string(&Tuning::paper()).unwrap();
        let old = json.replace(",\"saturated_qu_factor\":0.0,\"saturated_hold\":0.0", "");
        assert_ne!(old, json);
        let back: Tuning = serde_json::from_str(&old).unwrap();
        assert_eq!(back, Tuning::paper());
    }

    /// The torque layer's terminal LQR option (docs/design.md §6.5) is off in `paper`, at 40
    /// in `default` and `tracking`, and validated: finite and >= 0.
    #[test]
    fn terminal_lqr_option_is_set_per_tuning_and_validated() {
        for k in TuningKind::ALL {
            let want = if k == TuningKind::Paper { 0.0 } else { 40.0 };
            assert_eq!(
                Tuning::of_kind(k).torque.terminal_lqr_qu,
                want,
                "{}",
                k.name()
            );
        }
        let mut t = Tuning::paper();
        for r in [-1.0, f64::NAN, f64::INFINITY] {
            t.torque.terminal_lqr_qu = r;
            assert!(t.validate().is_err(), "terminal_lqr_qu {r}");
        }
        for r in [0.0, 0.015, 40.0] {
            t.torque.terminal_lqr_qu = r;
            assert!(t.validate().is_ok(), "terminal_lqr_qu {r}");
        }
        // Valid means the controller builds: with an unweighted angle the DARE has no
        // stabilising solution, so that is refused by the validation already.
        t.torque.qx[1] = 0.0;
        assert!(
            t.validate().is_err(),
            "terminal LQR with an unweighted pitch"
        );
        t.torque.terminal_lqr_qu = 0.0;
        assert!(t.validate().is_ok());
        // A tuning saved before the field existed reads as off.
        let json = serde_json::to_string(&Tuning::paper()).unwrap();
        let old = json.replace(",\"terminal_lqr_qu\":0.0", "");
        assert_ne!(old, json);
        let back: Tuning = serde_json::from_str(&old).unwrap();
        assert_eq!(back, Tuning::paper());
    }

    /// The scheduled terminal LQR (docs/design.md §6.5) is off in `paper`, on with a 1 s hold
    /// in `default` and `tracking`, needs `terminal_lqr_qu > 0`, has a finite hold time in
    /// `[0, 60]` s, and a tuning saved before its fields existed reads as off.
    #[test]
    fn terminal_lqr_schedule_is_set_per_tuning_and_validated() {
        for k in TuningKind::ALL {
            let q = Tuning::of_kind(k).torque;
            let on = k != TuningKind::Paper;
            assert_eq!(q.terminal_lqr_schedule, on, "{}", k.name());
            assert_eq!(
                q.terminal_lqr_hold,
                if on { 1.0 } else { 0.0 },
                "{}",
                k.name()
            );
        }
        let mut t = Tuning::paper();
        t.torque.terminal_lqr_schedule = true;
        assert!(t.validate().is_err(), "schedule without terminal_lqr_qu");
        t.torque.terminal_lqr_qu = 40.0;
        for h in [0.0, 0.5, 60.0] {
            t.torque.terminal_lqr_hold = h;
            assert!(t.validate().is_ok(), "hold {h}");
        }
        for h in [-0.01, 60.5, f64::NAN, f64::INFINITY] {
            t.torque.terminal_lqr_hold = h;
            assert!(t.validate().is_err(), "hold {h}");
            // Checked with the schedule off too: a stored value is always meaningful.
            t.torque.terminal_lqr_schedule = false;
            assert!(t.validate().is_err(), "hold {h}, schedule off");
            t.torque.terminal_lqr_schedule = true;
        }
        let json = serde_json::to_string(&Tuning::paper()).unwrap();
        let old = json.replace(
            ",\"terminal_lqr_schedule\":false,\"terminal_lqr_hold\":0.0",
            "",
        );
        assert_ne!(old, json);
        let back: Tuning = serde_json::from_str(&old).unwrap();
        assert_eq!(back, Tuning::paper());
    }

    /// `tracking` is `default` under its old name (docs/design.md §6b.8), valid, and reached by
    /// its name like the others.
    #[test]
    fn tracking_is_default_under_another_name() {
        let t = Tuning::tracking();
        assert!(t.validate().is_ok());
        assert_eq!(t.kind, TuningKind::Tracking);
        assert_eq!(Tuning::of_kind(TuningKind::Tracking), t);
        for k in TuningKind::ALL {
            assert_eq!(TuningKind::from_name(k.name()), Some(k));
        }
        let mut back = t;
        back.kind = TuningKind::Default;
        assert_eq!(back, Tuning::default_tuning());
    }
}
