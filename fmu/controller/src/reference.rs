//! Offline flat reference (docs/design.md §4): a clamped B-spline per axis through the waypoints,
//! fully at rest at both ends, and the flatness map to `(T, eta)` with exact derivatives.
//!
//! - Spline: degree `p` (default 5), `n_ctrl` control points, uniform clamped knots on
//!   `[t_0, t_N]`. The control points minimise `int |snap|^2 dt` (exact quadratic form) subject
//!   to every waypoint at its time and velocity, acceleration, jerk and snap zero at both ends
//!   (`design`). With `limits` set, the same problem gets bounds on a 10 ms grid (docs/design.md §9b,
//!   bound-aware design): linear ones on the spline's derivatives, and bounds on the flat map's
//!   outputs (`T`, its rate, the angles, their rates, `eta_ddot`) imposed by sequential
//!   linearisation, so they hold for the exact map. Solved with Clarabel.
//! - Flat map: `a = acc + g e3 - F_drag(vel)/m` (nominal drag, no wind, docs/design.md §5), `T = m |a|`,
//!   `zb = a/|a|`, `phi = asin(zb_x s(psi) - zb_y c(psi))`,
//!   `theta = atan2(zb_x c(psi) + zb_y s(psi), zb_z)`, propagated through second-order jets in
//!   time so `eta_dot`, `eta_ddot` are exact (they use jerk and snap of the spline).
//! - `ReferenceConfig::default()` is the plain min-snap reference of docs/design.md §4 (no limits): it does
//!   not fit the `default` tuning's bounds (docs/design.md §9b). The controllers build theirs with
//!   `ReferenceConfig::for_tuning` / `with_limits_for`, which add the limits that make it fit
//!   their tuning's bounds. With the default waypoints (docs/design.md §4) and the 5 % margin that needs at least 24
//!   control points: with 20 the smallest achievable peak thrust rate is 0.309 N/s, above the
//!   printed 0.003 N per 10 ms step (`examples/reference_report.rs`).

mod bspline;
mod design;
mod jet;
pub mod join;
#[cfg(test)]
mod tests;

use crate::tuning::Tuning;
use jet::Jet;
use quad_model::Bounds;
use quad_model::QuadParams;
use serde::{Deserialize, Serialize};

/// Highest spline degree supported: `sample` works on fixed-size arrays (no allocation).
pub const MAX_DEGREE: usize = 9;

/// Largest `n_ctrl` accepted: the spline problem is dense in the control points.
pub const MAX_CTRL: usize = 400;

/// Rest conditions at each end: derivatives 1 (velocity) to 4 (snap) zero.
const REST_ORDERS: usize = 4;

/// Bounds the spline problem may be asked to respect. `None` fields are not constrained. All act
/// on a dense time grid (every 10 ms at most, plus the knots).
/// - The first six are linear in the control points: bounds on one axis's derivative.
/// - The last six bound the flat map's outputs (docs/design.md §4), nonlinear in the control points: they
///   are imposed by sequential linearisation and hold for the exact map at the solution.
///
/// Bounding a rate bounds the per-step change at any sample period `dt` by `rate * dt` (mean
/// value theorem).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DerivativeLimits {
    /// Per-axis bound on the horizontal acceleration (m/s^2).
    pub acc_xy: Option<f64>,
    /// Per-axis bound on the horizontal jerk (m/s^3).
    pub jerk_xy: Option<f64>,
    /// Per-axis bound on the horizontal snap (m/s^4).
    pub snap_xy: Option<f64>,
    /// Per-axis bound on the horizontal crackle (m/s^5).
    pub crackle_xy: Option<f64>,
    /// Bound on the vertical acceleration (m/s^2).
    pub acc_z: Option<f64>,
    /// Bound on the vertical jerk (m/s^3).
    pub jerk_z: Option<f64>,
    /// Bound on `|phi_ref|, |theta_ref|` (rad).
    pub angle: Option<f64>,
    /// Bound on `|phi_dot_ref|, |theta_dot_ref|` (rad/s).
    pub angle_rate: Option<f64>,
    /// Bound on `|phi_ddot_ref|, |theta_ddot_ref|` (rad/s^2), the reference of `tau'`.
    pub eta_ddot: Option<f64>,
    /// Bounds on `T_ref` (N).
    pub thrust_min: Option<f64>,
    pub thrust_max: Option<f64>,
    /// Bound on `|dT_ref/dt|` (N/s).
    pub thrust_rate: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceConfig {
    /// Waypoints `[x, y, z]` (m), North-East-Up.
    pub waypoints: Vec<[f64; 3]>,
    /// Their times (s), strictly increasing; the first is the start of the trajectory.
    pub times: Vec<f64>,
    /// Spline degree (docs/design.md §4: 5).
    pub degree: usize,
    /// Control points per axis.
    pub n_ctrl: usize,
    /// Constant yaw reference (rad).
    pub psi: f64,
    pub limits: DerivativeLimits,
}

impl Default for ReferenceConfig {
    /// docs/design.md §4 waypoints and times, degree 5, 20 control points, `psi_ref = 0`, no derivative
    /// limits: the plain min-snap reference. Controllers use [`ReferenceConfig::for_tuning`].
    fn default() -> Self {
        Self {
            waypoints: vec![
                [0.0, 0.0, 5.0],
                [0.4, 0.9, 6.0],
                [1.4, 1.2, 6.5],
                [2.0, 0.8, 5.7],
                [1.5, -0.5, 5.0],
            ],
            times: vec![0.0, 3.0, 5.5, 7.0, 10.0],
            degree: 5,
            n_ctrl: 20,
            psi: 0.0,
            limits: DerivativeLimits::default(),
        }
    }
}

/// The reference at one time: flat outputs with derivatives and the flat states and input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RefSample {
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub acc: [f64; 3],
    pub jerk: [f64; 3],
    pub snap: [f64; 3],
    /// `[phi, theta, psi]` (rad) and its first two derivatives.
    pub eta: [f64; 3],
    pub eta_dot: [f64; 3],
    pub eta_ddot: [f64; 3],
    /// Flat thrust `m |a|` (N), `a = acc + g e3 - F_drag(vel)/m`.
    pub thrust: f64,
}

impl quad_model::Fields for RefSample {
    /// What the controller FMU reports of the reference, named as the state with `_ref`.
    const FIELDS: &'static [quad_model::Field<RefSample>] = &[
        quad_model::field!(
            "x",
            "m",
            "",
            "reference position north at the sample",
            pos[0]
        ),
        quad_model::field!("y", "m", "", "reference position east", pos[1]),
        quad_model::field!("z", "m", "", "reference position up", pos[2]),
        quad_model::field!("vx", "m/s", "", "reference velocity north", vel[0]),
        quad_model::field!("vy", "m/s", "", "reference velocity east", vel[1]),
        quad_model::field!("vz", "m/s", "", "reference velocity up", vel[2]),
        quad_model::field!(
            "phi",
            "rad",
            "deg",
            "flat roll reference (docs/design.md §4)",
            eta[0]
        ),
        quad_model::field!("theta", "rad", "deg", "flat pitch reference", eta[1]),
        quad_model::field!("psi", "rad", "deg", "yaw reference", eta[2]),
    ];
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    #[error("reference: {0}")]
    Invalid(String),
    #[error("reference: the spline problem has no solution: {0}")]
    Infeasible(String),
}

/// The margin `for_tuning` keeps inside each bound (fraction of the bound; of the distance from
/// hover for the thrust range). The flat-map limits hold exactly at the solution and a rate
/// bound bounds the per-step change, so the margin is what the controllers get as headroom:
/// the bound report of the `default` tuning's reference then peaks at 0.95 of the thrust rate
/// bound (`examples/reference_report.rs`).
pub const DEFAULT_LIMIT_MARGIN: f64 = 0.05;

impl DerivativeLimits {
    /// Limits that keep the flat reference inside `b` at sample period `dt`, each `margin`
    /// (a fraction) inside its bound:
    /// - on the flat map's outputs: `|phi|, |theta|` within the tighter of `angle_att`,
    ///   `angle_tq`; their rates within the tighter of `dangle_att`, `dangle_tq` per `dt`;
    ///   `|eta_ddot|` within `taup`; `T` within `[t_min, t_max]` (the margin taken from the
    ///   distance to hover); `|dT/dt|` within `dt_max / dt`;
    /// - the rate of `eta_ddot` (against `dtaup`) needs a third time derivative of the flat map,
    ///   so it is bounded through its linearisation about hover, `eta_ddot_dot ~ crackle/g`:
    ///   a per-axis crackle limit `g dtaup/dt`, divided by `|c(psi)| + |s(psi)|` so it also bounds
    ///   the yaw-rotated components the angles depend on.
    ///
    /// `psi` is constant (docs/design.md §4), so `dpsi` needs nothing.
    pub fn for_bounds(
        b: &Bounds,
        model: &QuadParams,
        dt: f64,
        psi: f64,
        margin: f64,
    ) -> Result<Self, ReferenceError> {
        let bad = |what: String| Err(ReferenceError::Invalid(what));
        if !(dt.is_finite() && dt > 0.0) {
            return bad(format!("sample period dt = {dt} must be finite and > 0"));
        }
        if !(margin.is_finite() && (0.0..1.0).contains(&margin)) {
            return bad(format!("limit margin = {margin} must be in [0, 1)"));
        }
        if !psi.is_finite() {
            return bad(format!("psi = {psi} must be finite"));
        }
        model
            .validate()
            .map_err(|e| ReferenceError::Invalid(format!("model: {e}")))?;
        let hover = model.m * model.g;
        if !(b.t_min < hover && hover < b.t_max) {
            return bad(format!(
                "bounds: the hover thrust m g = {hover} N is not inside [t_min, t_max] = [{}, {}] N, \
                 so no reference starting at rest fits them",
                b.t_min, b.t_max
            ));
        }
        let keep = 1.0 - margin;
        let rot = psi.cos().abs() + psi.sin().abs();
        let l = Self {
            crackle_xy: Some(keep * model.g * b.dtaup / dt / rot),
            angle: Some(keep * b.angle_att.min(b.angle_tq)),
            angle_rate: Some(keep * b.dangle_att.min(b.dangle_tq) / dt),
            eta_ddot: Some(keep * b.taup),
            thrust_min: Some(b.t_min + margin * (hover - b.t_min)),
            thrust_max: Some(b.t_max - margin * (b.t_max - hover)),
            thrust_rate: Some(keep * b.dt_max / dt),
            ..Self::default()
        };
        l.validate_for(model)?;
        Ok(l)
    }

    fn named(&self) -> [(&'static str, Option<f64>); 12] {
        [
            ("limits.acc_xy", self.acc_xy),
            ("limits.jerk_xy", self.jerk_xy),
            ("limits.snap_xy", self.snap_xy),
            ("limits.crackle_xy", self.crackle_xy),
            ("limits.acc_z", self.acc_z),
            ("limits.jerk_z", self.jerk_z),
            ("limits.angle", self.angle),
            ("limits.angle_rate", self.angle_rate),
            ("limits.eta_ddot", self.eta_ddot),
            ("limits.thrust_min", self.thrust_min),
            ("limits.thrust_max", self.thrust_max),
            ("limits.thrust_rate", self.thrust_rate),
        ]
    }

    /// Every limit finite and > 0.
    fn validate(&self) -> Result<(), ReferenceError> {
        for (name, v) in self.named() {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(ReferenceError::Invalid(format!(
                    "{name} = {v} must be finite and > 0"
                )));
            }
        }
        Ok(())
    }

    /// The hover thrust of `model` (where the reference rests) strictly inside the thrust
    /// limits.
    fn validate_for(&self, model: &QuadParams) -> Result<(), ReferenceError> {
        self.validate()?;
        let hover = model.m * model.g;
        if let Some(lo) = self.thrust_min
            && lo >= hover
        {
            return Err(ReferenceError::Invalid(format!(
                "limits.thrust_min = {lo} N must be below the hover thrust m g = {hover} N, where \
                 the reference rests"
            )));
        }
        if let Some(hi) = self.thrust_max
            && hi <= hover
        {
            return Err(ReferenceError::Invalid(format!(
                "limits.thrust_max = {hi} N must be above the hover thrust m g = {hover} N, where \
                 the reference rests"
            )));
        }
        Ok(())
    }

    /// Whether any limit is set (the spline problem is then a QP).
    pub fn any(&self) -> bool {
        self.named().iter().any(|(_, v)| v.is_some())
    }
}

/// The bounds a tuning enforces, in the form the metrics check (docs/design.md §6b).
pub fn enforced_bounds(t: &Tuning) -> Bounds {
    let (a, q) = (&t.attitude, &t.torque);
    Bounds {
        t_min: a.t_min,
        t_max: a.t_max,
        dt_max: a.dt_max,
        angle_att: a.angle_max,
        dangle_att: a.dangle_max,
        angle_tq: q.angle_max,
        dangle_tq: q.dangle_max,
        dpsi: q.dpsi_max,
        taup: q.taup_max,
        dtaup: q.dtaup_max,
    }
}

impl ReferenceConfig {
    /// The reference a controller with tuning `tuning` uses: docs/design.md §4 waypoints, `tuning.n_ctrl`
    /// control points, and derivative limits that make it fit the tuning's bounds
    /// (docs/design.md §9b: "design the reference so that it fits the bounds").
    pub fn for_tuning(tuning: &Tuning, model: &QuadParams) -> Result<Self, ReferenceError> {
        Self {
            n_ctrl: tuning.n_ctrl,
            ..Self::default()
        }
        .with_limits_for(tuning, model)
    }

    /// This configuration with the derivative limits of [`DerivativeLimits::for_bounds`] for the
    /// tuning's bounds and sample period, at [`DEFAULT_LIMIT_MARGIN`].
    pub fn with_limits_for(
        mut self,
        tuning: &Tuning,
        model: &QuadParams,
    ) -> Result<Self, ReferenceError> {
        self.limits = DerivativeLimits::for_bounds(
            &enforced_bounds(tuning),
            model,
            tuning.dt,
            self.psi,
            DEFAULT_LIMIT_MARGIN,
        )?;
        Ok(self)
    }

    /// Checks every field, naming the one at fault (the thrust limits against the model's
    /// hover thrust are checked by [`Reference::new`]).
    pub fn validate(&self) -> Result<(), ReferenceError> {
        let bad = |msg: String| Err(ReferenceError::Invalid(msg));
        let nw = self.waypoints.len();
        if nw < 2 {
            return bad(format!(
                "waypoints: {nw} given, at least 2 (start and end) are needed"
            ));
        }
        if self.times.len() != nw {
            return bad(format!(
                "times: {} given for {nw} waypoints; one time per waypoint is needed",
                self.times.len()
            ));
        }
        if let Some((i, w)) = self
            .waypoints
            .iter()
            .enumerate()
            .find(|(_, w)| w.iter().any(|v| !v.is_finite()))
        {
            return bad(format!("waypoints[{i}] = {w:?} is not finite"));
        }
        if let Some((i, t)) = self.times.iter().enumerate().find(|(_, t)| !t.is_finite()) {
            return bad(format!("times[{i}] = {t} is not finite"));
        }
        if let Some(i) = (1..nw).find(|&i| self.times[i] <= self.times[i - 1]) {
            return bad(format!(
                "times[{i}] = {} is not after times[{}] = {}: times must be strictly increasing",
                self.times[i],
                i - 1,
                self.times[i - 1]
            ));
        }
        if !(REST_ORDERS + 1..=MAX_DEGREE).contains(&self.degree) {
            return bad(format!(
                "degree = {}: must be in {}..={MAX_DEGREE} (rest in snap at both ends needs a \
                 snap, docs/design.md §4)",
                self.degree,
                REST_ORDERS + 1
            ));
        }
        let n_eq = nw + 2 * REST_ORDERS;
        if self.n_ctrl < n_eq {
            return bad(format!(
                "n_ctrl = {} is too few: {nw} waypoints and rest (velocity to snap) at both ends \
                 make {n_eq} conditions, so at least {n_eq} control points are needed",
                self.n_ctrl
            ));
        }
        if self.n_ctrl > MAX_CTRL {
            return bad(format!("n_ctrl = {} is more than {MAX_CTRL}", self.n_ctrl));
        }
        if !self.psi.is_finite() {
            return bad(format!("psi = {} is not finite", self.psi));
        }
        self.limits.validate()
    }
}

/// Per-span data of [`Reference::sample`]: derivatives `0..=4` of each axis as polynomials in
/// the normalised span time `s = (t - t_span)/h`, already scaled to time derivatives.
#[derive(Clone, Debug)]
struct Span {
    t0: f64,
    inv_h: f64,
    /// `d[axis][r][k]`: `d^r x/dt^r = sum_k d[axis][r][k] s^(k - r)`.
    d: [[[f64; MAX_DEGREE + 1]; REST_ORDERS + 1]; 3],
}

/// The flat reference of docs/design.md §4. Built once, offline; `sample` is allocation-free.
#[derive(Clone, Debug)]
pub struct Reference {
    cfg: ReferenceConfig,
    model: QuadParams,
    knots: Vec<f64>,
    ctrl: [Vec<f64>; 3],
    spans: Vec<Span>,
    /// Span start times, for the lookup in `sample`.
    span_t0: Vec<f64>,
    snap_cost: f64,
    iterations: usize,
    rest_start: RefSample,
    rest_end: RefSample,
}

/// Step of the grid on which `new` checks the flat map is defined (s), and the most points.
const CHECK_GRID: f64 = 1e-3;
const CHECK_POINTS: f64 = 1e6;

impl Reference {
    pub fn new(cfg: &ReferenceConfig, model: &QuadParams) -> Result<Self, ReferenceError> {
        let r = Self::unchecked(cfg, model)?;
        r.check_flat_map()?;
        Ok(r)
    }

    /// [`Self::new`] without the check that the flat map is defined along the trajectory.
    fn unchecked(cfg: &ReferenceConfig, model: &QuadParams) -> Result<Self, ReferenceError> {
        cfg.validate()?;
        model
            .validate()
            .map_err(|e| ReferenceError::Invalid(format!("model: {e}")))?;
        cfg.limits.validate_for(model)?;
        let design = design::solve(cfg, model)?;
        let basis = &design.basis;
        let p = cfg.degree;
        let mut spans = Vec::new();
        for s in basis.spans() {
            let (a, b) = (basis.knots[s], basis.knots[s + 1]);
            let h = b - a;
            let ders = basis.ders(s, a, p);
            let first = s - p;
            let mut d = [[[0.0; MAX_DEGREE + 1]; REST_ORDERS + 1]; 3];
            for (ax, dax) in d.iter_mut().enumerate() {
                // Taylor coefficients in s: c_k = x^(k)(a) h^k / k!.
                let mut c = [0.0; MAX_DEGREE + 1];
                let mut hk_fact = 1.0;
                for (k, ck) in c.iter_mut().enumerate().take(p + 1) {
                    if k > 0 {
                        hk_fact *= h / k as f64;
                    }
                    let dk: f64 = (0..=p)
                        .map(|j| ders[k][j] * design.ctrl[ax][first + j])
                        .sum();
                    *ck = dk * hk_fact;
                }
                // d^r/dt^r sum c_k s^k = h^-r sum_k c_k k!/(k-r)! s^(k-r).
                for (r, row) in dax.iter_mut().enumerate() {
                    for k in r..=p {
                        let falling: f64 = ((k - r + 1)..=k).map(|v| v as f64).product();
                        row[k] = c[k] * falling / h.powi(r as i32);
                    }
                }
            }
            spans.push(Span {
                t0: a,
                inv_h: 1.0 / h,
                d,
            });
        }
        let snap_cost = design.cost;
        let span_t0 = spans.iter().map(|s| s.t0).collect();
        let rest = |pos: [f64; 3]| flat_sample(model, pos, [[0.0; 3]; 4], cfg.psi);
        let rest_start = rest(cfg.waypoints[0]);
        let rest_end = rest(cfg.waypoints[cfg.waypoints.len() - 1]);
        Ok(Self {
            cfg: cfg.clone(),
            model: *model,
            knots: design.basis.knots.clone(),
            ctrl: design.ctrl,
            spans,
            span_t0,
            snap_cost,
            iterations: design.iterations,
            rest_start,
            rest_end,
        })
    }

    /// The thrust direction must exist (`|a| > 0`) along the whole trajectory: at every point
    /// of a grid of at most [`CHECK_GRID`], the sample's thrust is above `1e-6 m g` and its
    /// angles and their two derivatives are finite.
    ///
    /// Most points are passed by [`Certifier::certified`], a cheap sufficient condition (no
    /// `asin`, `atan2` or jet divisions; sampling every point was about 1.5 ms of the set-up,
    /// issue: performance, item 4); only a point it cannot certify is sampled and checked as
    /// such. The verdict and the first failing point (and so the message) are those of
    /// checking every sample.
    fn check_flat_map(&self) -> Result<(), ReferenceError> {
        let (t0, t1) = (self.t_start(), self.t_end());
        let n = ((t1 - t0) / CHECK_GRID).ceil().min(CHECK_POINTS) as usize;
        let thrust_min = 1e-6 * self.model.m * self.model.g;
        let mut cert = Certifier::new(self, thrust_min);
        for i in 0..=n {
            let t = t0 + (t1 - t0) * i as f64 / n as f64;
            if cert.certified(t) {
                continue;
            }
            let s = self.sample(t);
            let ok = s.thrust > thrust_min
                && s.eta
                    .iter()
                    .chain(&s.eta_dot)
                    .chain(&s.eta_ddot)
                    .all(|v| v.is_finite());
            if !ok {
                return Err(ReferenceError::Invalid(format!(
                    "waypoints/times: the trajectory needs a thrust of {} N at t = {t} s; the flat \
                     map has no attitude where a = acc + g e3 - F_drag/m vanishes",
                    s.thrust
                )));
            }
        }
        Ok(())
    }

    pub fn config(&self) -> &ReferenceConfig {
        &self.cfg
    }

    pub fn t_start(&self) -> f64 {
        self.cfg.times[0]
    }

    pub fn t_end(&self) -> f64 {
        self.cfg.times[self.cfg.times.len() - 1]
    }

    /// The clamped knot vector.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// Control points per axis (x, y, z).
    pub fn control_points(&self) -> &[Vec<f64>; 3] {
        &self.ctrl
    }

    /// `int_{t0}^{tN} |snap|^2 dt`, summed over the axes (the cost the design minimises).
    pub fn snap_cost(&self) -> f64 {
        self.snap_cost
    }

    /// QPs the bound-aware design solved (0 without limits, or when the plain min-snap spline
    /// already meets them).
    pub fn design_iterations(&self) -> usize {
        self.iterations
    }

    /// The reference at `t`. Clamped to `[t_start, t_end]`: before the start and after the end
    /// (and for a NaN `t`, before) it holds the end point exactly at rest. No heap allocation.
    pub fn sample(&self, t: f64) -> RefSample {
        if t.is_nan() || t <= self.t_start() {
            return self.rest_start;
        }
        if t >= self.t_end() {
            return self.rest_end;
        }
        let j = self.span_t0.partition_point(|&a| a <= t).saturating_sub(1);
        let out = self.eval_span(j, (t - self.spans[j].t0) * self.spans[j].inv_h);
        let [pos, vel, acc, jerk, snap] = out;
        flat_sample(&self.model, pos, [vel, acc, jerk, snap], self.cfg.psi)
    }

    /// The flat outputs' derivatives at `t`: position, velocity, acceleration, jerk, snap and
    /// crackle per axis (`[order][axis]`), clamped to `[t_start, t_end]` as [`Self::sample`]
    /// (at rest outside). The joining reference (docs/design.md §4.6) adds its correction to
    /// these and maps the sum through [`flat_outputs`]. No heap allocation.
    pub fn derivs(&self, t: f64) -> [[f64; 3]; REST_ORDERS + 2] {
        let mut out = [[0.0; 3]; REST_ORDERS + 2];
        if t.is_nan() || t <= self.t_start() {
            out[0] = self.rest_start.pos;
            return out;
        }
        if t >= self.t_end() {
            out[0] = self.rest_end.pos;
            return out;
        }
        let j = self.span_t0.partition_point(|&a| a <= t).saturating_sub(1);
        let span = &self.spans[j];
        let s = (t - span.t0) * span.inv_h;
        let d = self.eval_span(j, s);
        out[..=REST_ORDERS].copy_from_slice(&d);
        // Crackle: the time derivative of the snap row, `sum_k d[4][k] (k - 4) s^(k - 5) / h`.
        let p = self.cfg.degree;
        for (ax, o) in out[REST_ORDERS + 1].iter_mut().enumerate() {
            let c = &span.d[ax][REST_ORDERS];
            let mut v = 0.0;
            for k in (REST_ORDERS + 1..=p).rev() {
                v = v * s + c[k] * (k - REST_ORDERS) as f64;
            }
            *o = v * span.inv_h;
        }
        out
    }

    /// The controller's model the flat map of this reference uses.
    pub fn model(&self) -> &QuadParams {
        &self.model
    }

    /// Position and derivatives 1..=4 on span `j` at normalised time `s` in `[0, 1]`.
    fn eval_span(&self, j: usize, s: f64) -> [[f64; 3]; REST_ORDERS + 1] {
        let span = &self.spans[j];
        let p = self.cfg.degree;
        let mut out = [[0.0; 3]; REST_ORDERS + 1];
        for (ax, d) in span.d.iter().enumerate() {
            for (r, o) in out.iter_mut().enumerate() {
                let c = &d[r];
                let mut v = 0.0;
                for k in (r..=p).rev() {
                    v = v * s + c[k];
                }
                o[ax] = v;
            }
        }
        out
    }

    /// Peak values and per-step changes of the reference sampled at `t_start + k dt`, from one
    /// step before the start to one step after the end (the reference holds at rest outside,
    /// so the first and last changes are against rest). NaN figures if `dt` is not finite and > 0.
    pub fn bound_report(&self, dt: f64) -> BoundReport {
        let mut r = BoundReport {
            dt,
            angle_max: 0.0,
            dangle_max: 0.0,
            dpsi_max: 0.0,
            thrust_min: f64::INFINITY,
            thrust_max: f64::NEG_INFINITY,
            dthrust_max: 0.0,
            eta_ddot_max: 0.0,
            deta_ddot_max: 0.0,
        };
        if !(dt.is_finite() && dt > 0.0) {
            return BoundReport {
                dt,
                angle_max: f64::NAN,
                dangle_max: f64::NAN,
                dpsi_max: f64::NAN,
                thrust_min: f64::NAN,
                thrust_max: f64::NAN,
                dthrust_max: f64::NAN,
                eta_ddot_max: f64::NAN,
                deta_ddot_max: f64::NAN,
            };
        }
        let n = ((self.t_end() - self.t_start()) / dt).ceil() as i64 + 1;
        let mut prev = self.sample(self.t_start() - dt);
        for k in 0..=n {
            let s = self.sample(self.t_start() + k as f64 * dt);
            for i in 0..2 {
                r.angle_max = r.angle_max.max(s.eta[i].abs());
                r.dangle_max = r.dangle_max.max((s.eta[i] - prev.eta[i]).abs());
            }
            r.dpsi_max = r.dpsi_max.max((s.eta[2] - prev.eta[2]).abs());
            for i in 0..3 {
                r.eta_ddot_max = r.eta_ddot_max.max(s.eta_ddot[i].abs());
                r.deta_ddot_max = r
                    .deta_ddot_max
                    .max((s.eta_ddot[i] - prev.eta_ddot[i]).abs());
            }
            r.thrust_min = r.thrust_min.min(s.thrust);
            r.thrust_max = r.thrust_max.max(s.thrust);
            r.dthrust_max = r.dthrust_max.max((s.thrust - prev.thrust).abs());
            prev = s;
        }
        r
    }
}

/// The cheap sufficient condition of [`Reference::check_flat_map`], for times in increasing
/// order (it follows the spans along).
///
/// A point strictly inside `(t_start, t_end)` passes when the velocity and acceleration there
/// and bounds on the jerk and snap over its span (the sums of their polynomials' coefficient
/// magnitudes, `s` being in `[0, 1]`) are finite and at most `1e29`, so are the resulting
/// bounds on the jets of `a = acc + g e3 - F_drag/m`, `|a|` is at least `1e-3` and at least
/// 1.000001 times the thrust floor over `m`, and the roll argument of the flat map `|a_x
/// s(psi) - a_y c(psi)| / |a|` is at most 0.99. Then every quantity of [`flat_jets`] is finite:
/// step by step, `|a|^-1 <= 1e3`, the jets of `zb = a / |a|` stay below `1e100` and `1e179`,
/// `asin` at `|u| <= 0.99` has slopes below 8 and 360, and `atan2` sees `x^2 + y^2 = 1 -
/// u^2`, at least 0.0199, so the angles' second derivatives stay below about `1e204`; and the
/// thrust `m |a|` is above the floor. The margins (1e-6 on the thrust, 0.01 on `u`, the factor
/// 10 on the jets) cover the rounding of this evaluation against the sample's.
struct Certifier<'a> {
    r: &'a Reference,
    thrust_min: f64,
    psi_sc: (f64, f64),
    /// `k A_i / m` per axis: the drag law's coefficient over the mass.
    drag: [f64; 3],
    /// The span of the last time, and bounds on `|jerk|` and `|snap|` per axis over it
    /// (`None`: a bound is not finite or too large; its points are sampled).
    span: usize,
    bounds: Option<[[f64; 3]; 2]>,
}

impl<'a> Certifier<'a> {
    /// The jets must stay below this (the proof above assumes `1e30`, with a margin).
    const BIG: f64 = 1e29;

    fn new(r: &'a Reference, thrust_min: f64) -> Self {
        let m = &r.model;
        let k = 0.5 * m.rho * m.cd;
        let mut c = Self {
            r,
            thrust_min,
            psi_sc: r.cfg.psi.sin_cos(),
            drag: std::array::from_fn(|i| k * m.area[i] / m.m),
            span: 0,
            bounds: None,
        };
        c.bounds = c.span_bounds(0);
        c
    }

    /// Bounds on `|jerk|` and `|snap|` per axis over span `j`, with a margin of 0.1 % for
    /// the rounding of the evaluation.
    fn span_bounds(&self, j: usize) -> Option<[[f64; 3]; 2]> {
        let p = self.r.cfg.degree;
        let d = &self.r.spans.get(j)?.d;
        let b: [[f64; 3]; 2] = std::array::from_fn(|o| {
            std::array::from_fn(|ax| {
                let r = 3 + o;
                1.001 * d[ax][r][r..=p].iter().map(|c| c.abs()).sum::<f64>()
            })
        });
        b.iter().flatten().all(|v| *v <= Self::BIG).then_some(b)
    }

    /// Whether the sample at `t` certainly passes (`false`: unknown, sample it). Times must
    /// not decrease from one call to the next.
    fn certified(&mut self, t: f64) -> bool {
        let r = self.r;
        if !(t > r.t_start() && t < r.t_end() && r.cfg.psi.is_finite()) {
            return false;
        }
        // The span `sample` uses: the last one starting at or before `t`.
        while self.span + 1 < r.span_t0.len() && r.span_t0[self.span + 1] <= t {
            self.span += 1;
            self.bounds = self.span_bounds(self.span);
        }
        let Some([jerk, snap]) = self.bounds else {
            return false;
        };
        let span = &r.spans[self.span];
        let s = (t - span.t0) * span.inv_h;
        let p = r.cfg.degree;
        let horner = |c: &[f64]| c.iter().rev().fold(0.0, |v, ck| v * s + ck);
        let big = Self::BIG;
        let m = &r.model;
        let mut a = [0.0; 3];
        for ax in 0..3 {
            let vel = horner(&span.d[ax][1][1..=p]);
            let acc = horner(&span.d[ax][2][2..=p]);
            let (k, v) = (self.drag[ax], vel.abs());
            let gravity = if ax == 2 { m.g } else { 0.0 };
            a[ax] = acc + gravity + k * v * vel;
            // Bounds on the derivatives of `a`: jerk - drag'/m and snap - drag''/m, with
            // drag' = -2 k |v| acc and drag'' = -2 k (sign(v) acc^2 + |v| jerk).
            let ad = jerk[ax] + 2.0 * k * v * acc.abs();
            let add = snap[ax] + 2.0 * k * (acc * acc + v * jerk[ax]);
            if !(vel.abs() <= big
                && acc.abs() <= big
                && a[ax].abs() <= big
                && ad <= big
                && add <= big)
            {
                return false;
            }
        }
        let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if !(norm >= 1e-3 && norm * m.m > self.thrust_min * (1.0 + 1e-6)) {
            return false;
        }
        let (sp, cp) = self.psi_sc;
        (a[0] * sp - a[1] * cp).abs() <= 0.99 * norm
    }
}

/// The flat sample from position and derivatives `[vel, acc, jerk, snap]` (docs/design.md §4.3):
/// the flat map callable on given derivatives, as the joining reference needs it (§4.6).
pub fn flat_sample(model: &QuadParams, pos: [f64; 3], d: [[f64; 3]; 4], psi: f64) -> RefSample {
    let [vel, acc, jerk, snap] = d;
    let (t, phi, theta) = flat_jets(model, vel, acc, jerk, snap, psi.sin_cos(), [0.0; 3]);
    RefSample {
        pos,
        vel,
        acc,
        jerk,
        snap,
        eta: [phi.v, theta.v, psi],
        eta_dot: [phi.d, theta.d, 0.0],
        eta_ddot: [phi.dd, theta.dd, 0.0],
        thrust: t.v,
    }
}

/// What the bound check of a joining reference (docs/design.md §4.6) reads of the flat map at
/// one time: the thrust and its rate, roll and pitch with their first two derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlatOutputs {
    pub thrust: f64,
    pub thrust_dot: f64,
    pub eta: [f64; 2],
    pub eta_dot: [f64; 2],
    pub eta_ddot: [f64; 2],
}

/// The flat map (docs/design.md §4.3) of the derivatives `[vel, acc, jerk, snap]` at the constant
/// yaw `psi`, with the thrust's rate (the jet's first derivative). No disturbance.
pub fn flat_outputs(model: &QuadParams, d: &[[f64; 3]; 4], psi: f64) -> FlatOutputs {
    let (t, phi, theta) = flat_jets(model, d[0], d[1], d[2], d[3], psi.sin_cos(), [0.0; 3]);
    FlatOutputs {
        thrust: t.v,
        thrust_dot: t.d,
        eta: [phi.v, theta.v],
        eta_dot: [phi.d, theta.d],
        eta_ddot: [phi.dd, theta.dd],
    }
}

/// The flat map of docs/design.md §4 on jets: `(T, phi, theta)` with their first two time derivatives,
/// from the flat outputs' derivatives (velocity to snap) and a constant yaw (its sine and cosine,
/// so a caller mapping many points computes them once) and `d_hat`.
fn flat_jets(
    model: &QuadParams,
    vel: [f64; 3],
    acc: [f64; 3],
    jerk: [f64; 3],
    snap: [f64; 3],
    psi_sc: (f64, f64),
    d_hat: [f64; 3],
) -> (Jet, Jet, Jet) {
    flat_jets_with(model, vel, acc, jerk, snap, psi_sc, d_hat, &mut Libm)
}

/// The two transcendental values of the flat map, `asin` of the roll argument and `atan2` of
/// the pitch's, as [`flat_jets_with`] takes them.
pub(super) trait Angles {
    fn asin(&mut self, u: f64) -> f64;
    fn atan2(&mut self, y: f64, x: f64) -> f64;
}

/// The library's `asin` and `atan2`.
struct Libm;

impl Angles for Libm {
    fn asin(&mut self, u: f64) -> f64 {
        u.asin()
    }
    fn atan2(&mut self, y: f64, x: f64) -> f64 {
        y.atan2(x)
    }
}

/// [`flat_jets`] with `asin` and `atan2` given by `angles` (the bound-aware design remembers
/// the values at its base point for the finite differences that leave them unchanged).
#[allow(clippy::too_many_arguments)]
pub(super) fn flat_jets_with(
    model: &QuadParams,
    vel: [f64; 3],
    acc: [f64; 3],
    jerk: [f64; 3],
    snap: [f64; 3],
    (sp, cp): (f64, f64),
    d_hat: [f64; 3],
    angles: &mut impl Angles,
) -> (Jet, Jet, Jet) {
    // F_drag,i = -k A_i |v_i| v_i (docs/design.md §2), with v = vel (no wind); its jet uses acc and jerk.
    let k = 0.5 * model.rho * model.cd;
    let a: [Jet; 3] = std::array::from_fn(|i| {
        let gravity = if i == 2 { model.g } else { 0.0 };
        let drag = Jet::new(vel[i], acc[i], jerk[i]).drag(k * model.area[i]);
        Jet::new(acc[i], jerk[i], snap[i]) + Jet::constant(gravity - d_hat[i])
            - drag * (1.0 / model.m)
    });
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let zb = a.map(|ai| ai / norm);
    let phi = (zb[0] * sp - zb[1] * cp).asin_by(|u| angles.asin(u));
    let theta = (zb[0] * cp + zb[1] * sp).atan2_by(zb[2], |y, x| angles.atan2(y, x));
    (norm * model.m, phi, theta)
}

/// Flatness map (docs/design.md §4): `a = acc + g e3 - F_drag(vel)/m - d_hat`; `T = m|a|`; `zb = a/|a|`;
/// `phi = asin(zb_x s(psi) - zb_y c(psi))`, `theta = atan2(zb_x c(psi) + zb_y s(psi), zb_z)`.
/// `F_drag` is the model's nominal drag on `vel` with no wind (docs/design.md §5); zero when `cd = 0`.
/// Returns `(T, phi, theta)`; `(0, 0, 0)` when `a = 0` (free fall: no thrust direction).
pub fn flat_thrust_angles(
    model: &QuadParams,
    acc: [f64; 3],
    vel: [f64; 3],
    psi: f64,
    d_hat: [f64; 3],
) -> (f64, f64, f64) {
    flat_thrust_angles_sc(model, acc, vel, psi.sin_cos(), d_hat)
}

/// [`flat_thrust_angles`] with `(sin psi, cos psi)` given (the attitude layer reuses them). The
/// value parts of [`flat_jets`] at zero jerk and snap, operation for operation, so the two agree
/// bitwise; without the derivative parts it costs about a third (issue: performance).
pub fn flat_thrust_angles_sc(
    model: &QuadParams,
    acc: [f64; 3],
    vel: [f64; 3],
    (sp, cp): (f64, f64),
    d_hat: [f64; 3],
) -> (f64, f64, f64) {
    let k = 0.5 * model.rho * model.cd;
    let inv_m = 1.0 / model.m;
    let a: [f64; 3] = std::array::from_fn(|i| {
        let gravity = if i == 2 { model.g } else { 0.0 };
        let drag = -(k * model.area[i]) * vel[i].abs() * vel[i];
        acc[i] + (gravity - d_hat[i]) - drag * inv_m
    });
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let t = norm * model.m;
    if t == 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let r = 1.0 / norm;
    let zb = a.map(|ai| ai * r);
    let phi = (zb[0] * sp - zb[1] * cp).clamp(-1.0, 1.0).asin();
    let theta = (zb[0] * cp + zb[1] * sp).atan2(zb[2]);
    (t, phi, theta)
}

/// What a reference needs of a set of bounds (docs/design.md §4: "report what the reference needs of the
/// Table 1 rate budgets"), at one sample period. SI units and radians.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundReport {
    /// Sample period of the per-step changes (s).
    pub dt: f64,
    /// Max `|phi|, |theta|` (rad).
    pub angle_max: f64,
    /// Max per-step change of `phi, theta` (rad).
    pub dangle_max: f64,
    /// Max per-step change of `psi` (rad).
    pub dpsi_max: f64,
    /// Min and max of `T` (N).
    pub thrust_min: f64,
    pub thrust_max: f64,
    /// Max per-step change of `T` (N).
    pub dthrust_max: f64,
    /// Max `|eta_ddot|` over the three axes (rad/s^2): the reference of `tau'`.
    pub eta_ddot_max: f64,
    /// Max per-step change of `eta_ddot` (rad/s^2): against the `tau'` rate bound.
    pub deta_ddot_max: f64,
}

const RAD2DEG: f64 = 180.0 / std::f64::consts::PI;

/// One row of the comparison: name, what, value, bound, display scale and unit, and whether
/// the bound is a lower one.
type Row = (
    &'static str,
    &'static str,
    f64,
    f64,
    f64,
    &'static str,
    bool,
);

impl BoundReport {
    fn rows(&self, b: &Bounds) -> [Row; 10] {
        let d = RAD2DEG;
        [
            (
                "angle_att",
                "max |phi|, |theta|",
                self.angle_max,
                b.angle_att,
                d,
                "deg",
                false,
            ),
            (
                "dangle_att",
                "max per-step change of phi, theta",
                self.dangle_max,
                b.dangle_att,
                d,
                "deg",
                false,
            ),
            ("t_min", "min T", self.thrust_min, b.t_min, 1.0, "N", true),
            ("t_max", "max T", self.thrust_max, b.t_max, 1.0, "N", false),
            (
                "dt_max",
                "max per-step change of T",
                self.dthrust_max,
                b.dt_max,
                1.0,
                "N",
                false,
            ),
            (
                "angle_tq",
                "max |phi|, |theta|",
                self.angle_max,
                b.angle_tq,
                d,
                "deg",
                false,
            ),
            (
                "dangle_tq",
                "max per-step change of phi, theta",
                self.dangle_max,
                b.dangle_tq,
                d,
                "deg",
                false,
            ),
            (
                "dpsi",
                "max per-step change of psi",
                self.dpsi_max,
                b.dpsi,
                d,
                "deg",
                false,
            ),
            (
                "taup",
                "max |eta_ddot|",
                self.eta_ddot_max,
                b.taup,
                d,
                "deg/s^2",
                false,
            ),
            (
                "dtaup",
                "max per-step change of eta_ddot",
                self.deta_ddot_max,
                b.dtaup,
                d,
                "deg/s^2",
                false,
            ),
        ]
    }

    /// `value / bound` for each bound of `b` (named as the fields of `Bounds`); at most 1 means
    /// it fits. For the lower thrust bound the ratio is `t_min / min T`.
    pub fn ratios(&self, b: &Bounds) -> Vec<(&'static str, f64)> {
        self.rows(b)
            .iter()
            .map(|&(name, _, v, bound, _, _, lower)| {
                (name, if lower { bound / v } else { v / bound })
            })
            .collect()
    }

    /// `Ok` if the reference fits every bound of `b`; otherwise every misfit, named.
    pub fn fits(&self, b: &Bounds) -> Result<(), String> {
        let misfits: Vec<String> = self
            .rows(b)
            .iter()
            .zip(self.ratios(b))
            .filter(|(_, (_, ratio))| ratio.is_nan() || *ratio > 1.0)
            .map(
                |(&(name, what, v, bound, scale, unit, lower), (_, ratio))| {
                    let rel = if lower { "is below" } else { "exceeds" };
                    format!(
                        "{what} {:.4} {unit} {rel} {name} = {:.4} {unit} (ratio {ratio:.3})",
                        v * scale,
                        bound * scale
                    )
                },
            )
            .collect();
        if misfits.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "the reference does not fit: {}",
                misfits.join("; ")
            ))
        }
    }

    /// A table of the figures against `b`, one line per bound, in degrees and newtons.
    pub fn table(&self, b: &Bounds) -> String {
        let mut s = String::new();
        for (&(name, what, v, bound, scale, unit, _), (_, ratio)) in
            self.rows(b).iter().zip(self.ratios(b))
        {
            s.push_str(&format!(
                "{name:>10}  {what:<34} {:>10.5} {unit:<8} bound {:>9.5}  ratio {ratio:.3}\n",
                v * scale,
                bound * scale
            ));
        }
        s
    }
}
