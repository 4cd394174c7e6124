"""Metrics of one closed-loop run, a line-by-line port of the Rust crate `study-metrics`
(harness/metrics/src/lib.rs), so the scripts, the in-process study and the harness agree.

Definitions on the sample grid t_k = k dt, k = 0..N-1 (the samples at which the controller acted):
- e_k = |xi_ref(t_k) - xi(t_k)| (Euclidean); IAE = dt sum e_k; RMSE = sqrt(mean e_k^2); max_err = max e_k.
- effort = dt sum ((T_k - m g)^2 + |tau_k|^2).
- violations: samples at which any bound is exceeded by more than 1e-9 relative; per-step changes
  v_k - v_{k-1} with the hover value before the first sample for T, phi*, theta* and tau'
  (T = m g, the others 0) and the first measured angles for phi, theta, psi (as the Rust code does).
- worst_violation: the largest relative excess |v|/bound - 1 over all enforced checks (0 if none).
- step_us_p50/p99 by the nearest-rank method, step_us_max; solver_failures.

Sums are plain left-to-right loops (not numpy's pairwise sum, not Python 3.12's compensated
`sum`), in the operand order of the Rust code, so the results agree bit for bit with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Optional, Sequence

import numpy as np

from . import paper

#: Relative tolerance of a violation (study-metrics VIOLATION_RTOL).
VIOLATION_RTOL = 1e-9

DEG = math.pi / 180.0

#: Names of the checks, in the order of study-metrics' CHECK_NAMES.
CHECK_NAMES = (
    "T", "dT", "phi*", "theta*", "dphi*", "dtheta*", "phi", "theta", "dphi", "dtheta", "dpsi",
    "tau'_phi", "tau'_theta", "tau'_psi", "dtau'_phi", "dtau'_theta", "dtau'_psi",
)

#: The fields of a metrics record, in the order of the Rust `Metrics` struct (paper.toml).
METRIC_FIELDS = paper.METRIC_FIELDS


@dataclass(frozen=True)
class Bounds:
    """Table 1 bounds in SI units and radians (study-metrics `Bounds`)."""

    t_min: float
    t_max: float
    dt_max: float
    angle_att: float
    dangle_att: float
    angle_tq: float
    dangle_tq: float
    dpsi: float
    taup: float
    dtaup: float

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


#: Controller FMU parameter that holds each bound (the keys of paper.toml's Table 1, in the order
#: of the `Bounds` fields).
BOUND_PARAMETERS = dict(zip((f.name for f in fields(Bounds)), paper.TABLE1))

#: Table 1 exactly as printed in the paper (SI, rad).
PAPER_BOUNDS = Bounds(**{k: paper.TABLE1[p] for k, p in BOUND_PARAMETERS.items()})


@dataclass
class Samples:
    """The recorded signals a metric needs, one entry per sample k (arrays of length N).

    pos, pos_ref, eta, tau: shape (N, 3); thrust, phi_star, theta_star, step_time: (N,);
    tau_prime: (N, 3) or None for a controller without one; solver_failed: (N,) bool.
    """

    pos: np.ndarray
    pos_ref: np.ndarray
    eta: np.ndarray
    thrust: np.ndarray
    tau: np.ndarray
    phi_star: np.ndarray
    theta_star: np.ndarray
    tau_prime: Optional[np.ndarray]
    step_time: np.ndarray
    solver_failed: np.ndarray

    def __len__(self) -> int:
        return len(self.thrust)


@dataclass
class BoundCheck:
    count: int = 0
    worst: float = 0.0


@dataclass
class Violations:
    samples: int = 0
    worst: float = 0.0
    #: Per bound, by name, in order of first violation (study-metrics `per_bound`).
    per_bound: dict = field(default_factory=dict)


def _excess(value: float, lo: float, hi: float) -> float:
    """Relative excess of `value` over [lo, hi], as study-metrics' Checker::check (IEEE division)."""
    scale = max(abs(lo), abs(hi))
    if value > hi:
        num = value - hi
    elif value < lo:
        num = lo - value
    elif math.isnan(value):
        return math.inf
    else:
        return 0.0
    if scale == 0.0:
        return math.inf if num > 0.0 else math.nan
    return num / scale


def wrap_angle(a: float) -> float:
    """a - 2 pi round(a / 2 pi), with Rust's round (half away from zero)."""
    two_pi = 2.0 * math.pi
    return a - two_pi * _round_half_away(a / two_pi)


def _round_half_away(x: float) -> float:
    if not math.isfinite(x):
        return x
    r = float(math.trunc(x))
    if abs(x - r) >= 0.5:
        r += math.copysign(1.0, x)
    return r


def violations(s: Samples, b: Bounds, hover_thrust: float) -> Violations:
    """Counts the samples that break any of `b` (study-metrics `violations`)."""
    out = Violations()
    n = len(s)
    thrust = [float(v) for v in s.thrust]
    star = np.column_stack([s.phi_star, s.theta_star]).tolist() if n else []
    eta = np.asarray(s.eta, dtype=float).tolist()
    taup = None if s.tau_prime is None else np.asarray(s.tau_prime, dtype=float).tolist()

    prev_t = hover_thrust
    prev_star = [0.0, 0.0]
    prev_eta = eta[0] if n else [0.0, 0.0, 0.0]
    prev_taup = [0.0, 0.0, 0.0]
    for k in range(n):
        broken = False
        worst = 0.0
        idx = 0

        def check(value: float, lo: float, hi: float) -> None:
            nonlocal broken, worst, idx
            name = CHECK_NAMES[idx]
            idx += 1
            excess = _excess(value, lo, hi)
            if excess > VIOLATION_RTOL:
                slot = out.per_bound.setdefault(name, BoundCheck())
                slot.count += 1
                slot.worst = max(slot.worst, excess)
                broken = True
                worst = max(worst, excess)

        check(thrust[k], b.t_min, b.t_max)
        check(thrust[k] - prev_t, -b.dt_max, b.dt_max)
        st = star[k]
        for v in st:
            check(v, -b.angle_att, b.angle_att)
        for i in range(2):
            check(st[i] - prev_star[i], -b.dangle_att, b.dangle_att)
        e = eta[k]
        for v in e[:2]:
            check(v, -b.angle_tq, b.angle_tq)
        for i in range(2):
            check(e[i] - prev_eta[i], -b.dangle_tq, b.dangle_tq)
        check(wrap_angle(e[2] - prev_eta[2]), -b.dpsi, b.dpsi)
        if taup is not None:
            tp = taup[k]
            for v in tp:
                check(v, -b.taup, b.taup)
            for i in range(3):
                check(tp[i] - prev_taup[i], -b.dtaup, b.dtaup)
            prev_taup = tp
        if broken:
            out.samples += 1
        out.worst = max(out.worst, worst)
        prev_t = thrust[k]
        prev_star = st
        prev_eta = e
    return out


def percentile(sorted_values: Sequence[float], p: float) -> float:
    """Nearest-rank percentile of an ascending sequence (0 if empty)."""
    n = len(sorted_values)
    if n == 0:
        return 0.0
    rank = math.ceil((p / 100.0) * n)
    return float(sorted_values[min(max(rank, 1), n) - 1])


def position_errors(pos: np.ndarray, pos_ref: np.ndarray) -> list:
    """e_k = |xi_ref - xi|, evaluated as (d0 d0 + d1 d1) + d2 d2 like the Rust code."""
    out = []
    for p, r in zip(np.asarray(pos, dtype=float).tolist(), np.asarray(pos_ref, dtype=float).tolist()):
        d0, d1, d2 = r[0] - p[0], r[1] - p[1], r[2] - p[2]
        out.append(math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
    return out


def tail_error(s: Samples, t: Sequence[float], end: float, window: float = paper.SETTLE_WINDOW) -> float:
    """The largest position error over the samples of the last `window` s before `end`
    (study-metrics `tail_error`); 0 if there are none."""
    errs = position_errors(s.pos, s.pos_ref)
    return max((e for e, tk in zip(errs, t) if tk >= end - window - 1e-9), default=0.0)


def json_line(scenario: str, controller: str, tuning: str, metrics: Optional[dict],
              tail_err: Optional[float], status: str) -> dict:
    """The fields of a JSON line (study-metrics `json_line`), in order: a failed run's metrics
    are None (null); `settled` needs a completed run."""
    rec = {"scenario": scenario, "controller": controller, "tuning": tuning}
    for k in METRIC_FIELDS:
        v = None if metrics is None else metrics[k]
        rec[k] = v if v is None or isinstance(v, int) or math.isfinite(v) else None
    rec["tail_err"] = tail_err
    rec["settled"] = None if tail_err is None else (status == "completed" and tail_err < paper.SETTLE_TOLERANCE)
    rec["status"] = status
    return rec


def compute(s: Samples, dt: float, hover_thrust: float, enforced: Bounds, paper: Bounds = PAPER_BOUNDS) -> dict:
    """All metrics of a run (study-metrics `compute`), as a dict with METRIC_FIELDS as keys."""
    errs = position_errors(s.pos, s.pos_ref)
    n = float(max(len(errs), 1))
    acc = 0.0
    acc2 = 0.0
    max_err = 0.0
    for e in errs:
        acc += e
        acc2 += e * e
        if e > max_err:  # f64::max ignores NaN, so does this comparison
            max_err = e
    effort_sum = 0.0
    for t, tau in zip([float(v) for v in s.thrust], np.asarray(s.tau, dtype=float).tolist()):
        d = t - hover_thrust
        tau_sq = -0.0
        for x in tau:
            tau_sq += x * x
        effort_sum += d * d + tau_sq
    v = violations(s, enforced, hover_thrust)
    vp = violations(s, paper, hover_thrust)
    times = sorted((float(x) * 1e6 for x in s.step_time), key=_total_order_key)
    return {
        "iae": dt * acc,
        "rmse": math.sqrt(acc2 / n),
        "max_err": max_err,
        "violations": v.samples,
        "violations_paper": vp.samples,
        "worst_violation": v.worst,
        "effort": dt * effort_sum,
        "step_us_p50": percentile(times, 50.0),
        "step_us_p99": percentile(times, 99.0),
        "step_us_max": times[-1] if times else 0.0,
        "solver_failures": int(np.count_nonzero(np.asarray(s.solver_failed, dtype=bool))),
    }


def _total_order_key(x: float):
    # f64::total_cmp puts NaN after +inf (positive NaN); step times are never negative NaN here.
    return (1, 0.0) if math.isnan(x) else (0, x)

