"""Pure unit tests of the Python port of study-metrics (no FMU needed). The first three mirror the
Rust crate's own tests (study-metrics/src/lib.rs) value for value."""

import math

import numpy as np
import pytest

from quadfmu.metrics import (
    CHECK_NAMES,
    DEG,
    METRIC_FIELDS,
    PAPER_BOUNDS,
    Bounds,
    Samples,
    compute,
    percentile,
    violations,
    wrap_angle,
)

HOVER = 4.905


def bounds(**kw) -> Bounds:
    b = dict(t_min=4.5, t_max=5.5, dt_max=0.003, angle_att=0.1, dangle_att=0.01, angle_tq=0.2,
             dangle_tq=0.02, dpsi=0.01, taup=0.3, dtaup=0.01)
    b.update(kw)
    return Bounds(**b)


def hover(n: int) -> dict:
    """n samples at rest in hover, as mutable arrays."""
    return dict(
        pos=np.zeros((n, 3)), pos_ref=np.zeros((n, 3)), eta=np.zeros((n, 3)),
        thrust=np.full(n, HOVER), tau=np.zeros((n, 3)), phi_star=np.zeros(n), theta_star=np.zeros(n),
        tau_prime=np.zeros((n, 3)), step_time=np.zeros(n), solver_failed=np.zeros(n, dtype=bool),
    )


def test_iae_of_constant_error():
    d = hover(100)
    d["pos_ref"][:] = [0.3, 0.4, 0.0]
    m = compute(Samples(**d), 0.01, HOVER, bounds(), bounds())
    assert abs(m["iae"] - 0.5) < 1e-12
    assert abs(m["rmse"] - 0.5) < 1e-12
    assert abs(m["max_err"] - 0.5) < 1e-12
    assert m["violations"] == 0
    assert m["violations_paper"] == 0
    assert m["worst_violation"] == 0.0
    assert tuple(m) == METRIC_FIELDS


def test_counts_samples_not_checks_and_uses_hover_as_previous():
    d = hover(10)
    # First sample jumps from hover by more than dT_max and also breaks T_max: one sample.
    d["thrust"][0] = 5.6
    # A rate break of tau' at sample 5, and its way back at sample 6.
    d["tau_prime"][5] = [0.02, 0.0, 0.0]
    v = violations(Samples(**d), bounds(), HOVER)
    assert v.samples == 4  # k=0 (T, dT), k=1 (dT back), k=5, k=6
    assert v.worst > 0.0
    assert {"T", "dT", "dtau'_phi"} <= set(v.per_bound)
    assert v.per_bound["dT"].count == 2
    assert v.per_bound["T"].count == 1
    assert v.per_bound["dtau'_phi"].count == 2
    assert "tau'_phi" not in v.per_bound  # 0.02 is within |tau'| <= 0.3


def test_tolerance_is_relative():
    d = hover(3)
    d["thrust"][1] = 5.5 * (1.0 + 0.5e-9)
    b = bounds(dt_max=1.0)
    assert violations(Samples(**d), b, HOVER).samples == 0
    d["thrust"][1] = 5.5 * (1.0 + 2e-9)
    assert violations(Samples(**d), b, HOVER).samples == 1


def test_hover_is_the_previous_thrust_of_the_first_sample():
    d = hover(1)
    d["thrust"][0] = HOVER + 0.9 * 0.003
    assert violations(Samples(**d), bounds(), HOVER).samples == 0
    d["thrust"][0] = HOVER + 1.1 * 0.003
    v = violations(Samples(**d), bounds(), HOVER)
    assert v.samples == 1 and list(v.per_bound) == ["dT"]
    # The same command against another hover value: the first step is a jump.
    assert violations(Samples(**hover(1)), bounds(), 4.0).samples == 1


def test_rest_is_the_previous_value_of_planned_angles_and_tau_prime():
    d = hover(1)
    d["phi_star"][0] = 0.011  # within angle_att 0.1, but a step of 0.011 from rest > dangle_att 0.01
    d["tau_prime"][0] = [0.0, 0.0, 0.011]  # a step from rest > dtaup 0.01
    v = violations(Samples(**d), bounds(), HOVER)
    assert v.samples == 1
    assert set(v.per_bound) == {"dphi*", "dtau'_psi"}


def test_measured_angles_start_from_the_first_measurement():
    # study-metrics takes the first sample's eta as the previous one (no rate check at k = 0).
    d = hover(2)
    d["eta"][:] = [0.05, -0.05, 0.3]
    assert violations(Samples(**d), bounds(), HOVER).samples == 0
    d["eta"][1] = [0.05 + 0.021, -0.05, 0.3]
    v = violations(Samples(**d), bounds(), HOVER)
    assert v.samples == 1 and list(v.per_bound) == ["dphi"]


def test_yaw_rate_is_wrapped():
    d = hover(2)
    d["eta"][0, 2] = math.pi - 0.001
    d["eta"][1, 2] = -math.pi + 0.001  # a change of 0.002 across the +-pi seam
    assert violations(Samples(**d), bounds(), HOVER).samples == 0
    d["eta"][1, 2] = d["eta"][0, 2] - 0.0101
    assert list(violations(Samples(**d), bounds(), HOVER).per_bound) == ["dpsi"]


def test_worst_violation_is_the_largest_relative_excess():
    d = hover(2)
    d["thrust"][:] = [HOVER, 5.5 * 1.01]
    b = bounds(dt_max=1.0)
    m = compute(Samples(**d), 0.01, HOVER, b, b)
    assert m["violations"] == 1
    assert m["worst_violation"] == pytest.approx((5.5 * 1.01 - 5.5) / 5.5, rel=1e-12)
    # The rate check of the same sample: (|dT| - dT_max) / dT_max dominates with the tight bound.
    m = compute(Samples(**d), 0.01, HOVER, bounds(), bounds())
    assert m["worst_violation"] == pytest.approx((5.5 * 1.01 - HOVER - 0.003) / 0.003, rel=1e-12)


def test_a_lower_bound_violation_scales_by_the_larger_bound():
    d = hover(1)
    d["thrust"][0] = 4.4
    b = bounds(dt_max=10.0)
    v = violations(Samples(**d), b, 4.4)
    assert v.samples == 1
    assert v.worst == pytest.approx(0.1 / 5.5, rel=1e-12)


def test_nan_is_a_violation_of_infinite_size():
    d = hover(3)
    d["tau_prime"][1, 0] = math.nan
    v = violations(Samples(**d), bounds(), HOVER)
    # Sample 1 (the value and its change) and sample 2 (its change from NaN).
    assert v.samples == 2
    assert v.per_bound["tau'_phi"].count == 1 and v.per_bound["dtau'_phi"].count == 2
    assert math.isinf(v.worst)


def test_no_tau_prime_means_no_tau_prime_checks():
    d = hover(2)
    d["tau_prime"] = None
    assert violations(Samples(**d), bounds(), HOVER).samples == 0


def test_effort_and_step_time_percentiles_and_failures():
    n = 100
    d = hover(n)
    d["thrust"][:] = HOVER + 0.1
    d["tau"][:] = [0.01, 0.0, -0.02]
    d["step_time"][:] = np.arange(n, 0, -1) * 1e-6  # 100 .. 1 us, unsorted
    d["solver_failed"][[3, 7]] = True
    m = compute(Samples(**d), 0.01, HOVER, bounds(dt_max=1.0), bounds(dt_max=1.0))
    assert m["effort"] == pytest.approx(0.01 * n * (0.1**2 + 0.01**2 + 0.02**2), rel=1e-12)
    assert m["step_us_p50"] == pytest.approx(50.0)
    assert m["step_us_p99"] == pytest.approx(99.0)
    assert m["step_us_max"] == pytest.approx(100.0)
    assert m["solver_failures"] == 2


def test_nearest_rank_percentile():
    assert percentile([], 50) == 0.0
    assert percentile([7.0], 99) == 7.0
    assert percentile([1.0, 2.0, 3.0, 4.0], 50) == 2.0  # ceil(0.5 * 4) = 2nd
    assert percentile([1.0, 2.0, 3.0, 4.0], 51) == 3.0
    assert percentile([1.0, 2.0, 3.0, 4.0], 0) == 1.0


def test_sums_are_sequential_like_rust():
    # Left-to-right accumulation, not pairwise/compensated: reproduce it exactly.
    rng = np.random.default_rng(3)
    d = hover(1000)
    d["pos"] = rng.normal(size=(1000, 3)) * 1e-3
    m = compute(Samples(**d), 0.01, HOVER, bounds(), bounds())
    acc = 0.0
    for p in d["pos"].tolist():
        acc += math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    assert m["iae"] == 0.01 * acc


def test_wrap_angle_rounds_half_away_from_zero():
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(2 * math.pi + 0.1) == pytest.approx(0.1)
    assert wrap_angle(-2 * math.pi - 0.1) == pytest.approx(-0.1)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)  # round(0.5) = 1 in Rust
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)


def test_paper_bounds_are_table_1_in_si_and_radians():
    b = PAPER_BOUNDS
    assert (b.t_min, b.t_max, b.dt_max) == (4.5, 5.5, 0.003)
    assert b.angle_att == pytest.approx(5 * math.pi / 180)
    assert b.dangle_att == pytest.approx(0.1 * math.pi / 180)
    assert b.angle_tq == pytest.approx(10 * DEG)
    assert b.dangle_tq == pytest.approx(0.15 * DEG)
    assert b.dpsi == pytest.approx(0.1 * DEG)
    assert b.taup == pytest.approx(17 * DEG)
    assert b.dtaup == pytest.approx(0.1 * DEG)
    assert len(CHECK_NAMES) == 17
