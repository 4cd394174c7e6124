//! Region-of-attraction runs (issue 10 item 1, docs/region-of-attraction.md): closed loops
//! started off the reference, 30 s on the paper's scenario-1 reference (drag, no wind), the
//! reference holding its end point after its last waypoint.
//!
//! A run has settled when it covers the whole run, the position error stays below
//! [`SETTLE_ERR`] over the last [`SETTLE_WINDOW`] seconds, no enforced bound is broken (the
//! planned angles before the first step taken as the start's tilt clipped into the angle box,
//! which is where the MPC starts its plan, docs/design.md §4.6) and no solve failed.

use crate::{RunOptions, RunResult, Scenario, bounds_of, run_with_options};
use quad_controller::build::{build_controller, reference_for};
use quad_controller::controller::{ControllerError, ControllerKind};
use quad_controller::reference::ReferenceConfig;
use quad_controller::tuning::Tuning;
use quad_model::QuadParams;
use std::sync::Arc;

/// Position error bound over the last [`SETTLE_WINDOW`] seconds (m).
pub const SETTLE_ERR: f64 = 0.02;
/// Length of the settling window at the end of a run (s).
pub const SETTLE_WINDOW: f64 = 5.0;
/// Run length (s).
pub const RUN_LENGTH: f64 = 30.0;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// A start perturbation from rest on the reference's first point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Perturbation {
    /// Position (m) and velocity (m/s).
    pub dp: [f64; 3],
    pub dv: [f64; 3],
    /// Roll, pitch, yaw (deg) and body rates (deg/s).
    pub deta_deg: [f64; 3],
    pub dw_deg: [f64; 3],
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct Verdict {
    pub iae: f64,
    /// Largest position error over the last [`SETTLE_WINDOW`] (m).
    pub late_max: f64,
    /// Samples breaking an enforced bound, and which (`name count`).
    pub violations: usize,
    pub broken: String,
    pub failures: usize,
    pub diverged: Option<String>,
    pub complete: bool,
}

impl Verdict {
    pub fn settled(&self) -> bool {
        self.diverged.is_none()
            && self.complete
            && self.late_max < SETTLE_ERR
            && self.violations == 0
            && self.failures == 0
    }
}

/// One run of `kind` (default tuning, nominal model) from `p`.
pub fn run(
    kind: ControllerKind,
    p: &Perturbation,
) -> Result<(Verdict, RunResult), ControllerError> {
    run_tuned(kind, &Tuning::default_tuning(), p)
}

/// As [`run`] with the tuning given.
pub fn run_tuned(
    kind: ControllerKind,
    tuning: &Tuning,
    p: &Perturbation,
) -> Result<(Verdict, RunResult), ControllerError> {
    let tuning = *tuning;
    let model = QuadParams::default();
    let reference = Arc::new(reference_for(&tuning, &model, ReferenceConfig::default())?);
    let mut ctrl = build_controller(kind, &tuning, &model, reference.clone())?;
    let eta = p.deta_deg.map(|v| v * DEG);
    let opts = RunOptions {
        offset: p.dp,
        vel: p.dv,
        eta,
        omega: p.dw_deg.map(|v| v * DEG),
        duration: Some(RUN_LENGTH),
        ..RunOptions::default()
    };
    let r = run_with_options(
        Scenario::One,
        ctrl.as_mut(),
        &tuning,
        &model,
        &reference,
        &opts,
    )?;
    let a = tuning.attitude.angle_max;
    let star_before = [eta[0].clamp(-a, a), eta[1].clamp(-a, a)];
    let v = study_metrics::violations_from(
        &r.samples,
        &bounds_of(&tuning),
        model.hover_thrust(),
        star_before,
    );
    let t_late = RUN_LENGTH - SETTLE_WINDOW;
    let late_max = r
        .samples
        .iter()
        .filter(|s| s.t >= t_late - 1e-9)
        .map(|s| {
            (0..3)
                .map(|i| (s.pos[i] - s.pos_ref[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    let verdict = Verdict {
        iae: r.metrics.iae,
        late_max,
        violations: v.samples,
        broken: v
            .per_bound
            .iter()
            .map(|(n, c)| format!("{n} {}", c.count))
            .collect::<Vec<_>>()
            .join(", "),
        failures: r.metrics.solver_failures,
        diverged: r.diverged.as_ref().map(|(t, w)| format!("{t:.2} s: {w}")),
        complete: r.samples.len() == (RUN_LENGTH / tuning.dt).round() as usize,
    };
    Ok((verdict, r))
}

/// The acceptance grid's directions: the 26 of the cube's faces, edges and corners
/// (`{-1, 0, 1}^3` without the origin), normalised.
pub fn directions26() -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(26);
    for i in -1..=1 {
        for j in -1..=1 {
            for k in -1..=1 {
                if (i, j, k) == (0, 0, 0) {
                    continue;
                }
                let v = [i as f64, j as f64, k as f64];
                let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                out.push(v.map(|c| c / n));
            }
        }
    }
    out
}

/// Clairvoyant lower bound on the samples that break the enforced yaw-rate bound (`dpsi`, per
/// sample) from a start with attitude `eta` (rad) and body rates `omega` (rad/s), under the
/// enforced `tau'` bounds of `tuning` (docs/region-of-attraction.md). Computed torque makes the
/// yaw a double integrator `psi_ddot = tau'_psi` with `|tau'| <= taup_max` and
/// `|tau'_k - tau'_{k-1}| <= dtaup_max` from `tau'_{-1} = 0`; braking the yaw rate as hard as
/// those allow from the first sample is the fastest way below the bound, so the samples it
/// still breaks the bound on are a floor for every controller. The count stops at the first
/// sample within the bound (the rate only falls after it).
pub fn min_yaw_rate_violations(tuning: &Tuning, eta: [f64; 3], omega: [f64; 3]) -> usize {
    let q = &tuning.torque;
    let dt = tuning.dt;
    let mut rate = quad_model::kinematics::eta_dot_from_omega(eta, omega)[2];
    let dir = -rate.signum();
    let mut taup = 0.0f64;
    let mut count = 0;
    // The metrics' relative tolerance (docs/metrics.md §4.4).
    let bound = q.dpsi_max * (1.0 + 1e-9);
    for _ in 0..(1.0 / dt).round() as usize {
        taup = (taup + dir * q.dtaup_max).clamp(-q.taup_max, q.taup_max);
        let step = rate * dt + 0.5 * taup * dt * dt;
        rate += taup * dt;
        if step.abs() <= bound {
            break;
        }
        count += 1;
    }
    count
}

/// `n` starts at the full magnitudes of the start set, combined (docs/region-of-attraction.md,
/// "Combined starts at full magnitude"): 1 m of position and 0.5 m/s of velocity in uniformly
/// random directions, roll and pitch ±5°, yaw ±10°, each body rate ±10 °/s, signs at random.
/// Starts whose Euler-angle rates already break an enforced per-step angle bound of `tuning`
/// (as the yaw-floor corner does) are skipped, so no start has a clairvoyant violation floor
/// above zero. Seeded (xorshift64*): the same `seed` gives the same starts.
pub fn combined_full_starts(tuning: &Tuning, n: usize, seed: u64) -> Vec<Perturbation> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uniform = move || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        // 53 random bits in [0, 1).
        (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut direction = || loop {
        let v = [(); 3].map(|_| 2.0 * uniform() - 1.0);
        let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if r > 0.1 && r <= 1.0 {
            break v.map(|c| c / r);
        }
    };
    let q = &tuning.torque;
    let per_step = [q.dangle_max, q.dangle_max, q.dpsi_max];
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let dp = direction();
        let dv = direction().map(|c| 0.5 * c);
        let mut sign = [0.0; 6];
        for s in &mut sign {
            *s = if direction()[0] < 0.0 { -1.0 } else { 1.0 };
        }
        let p = Perturbation {
            dp,
            dv,
            deta_deg: [5.0 * sign[0], 5.0 * sign[1], 10.0 * sign[2]],
            dw_deg: [10.0 * sign[3], 10.0 * sign[4], 10.0 * sign[5]],
        };
        let rates = quad_model::kinematics::eta_dot_from_omega(
            p.deta_deg.map(|v| v * DEG),
            p.dw_deg.map(|v| v * DEG),
        );
        if (0..3).all(|i| rates[i].abs() * tuning.dt <= per_step[i]) {
            out.push(p);
        }
    }
    out
}
