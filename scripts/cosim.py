#!/usr/bin/env python3
"""Couples QuadController.fmu and Quadcopter.fmu with fmpy's FMU2Slave and computes the study
metrics (study-metrics) of each run.

Sampling order (docs/fmu-interface.md), Gauss-Seidel, controller first, at t_k = k h:
read the plant outputs at t_k, set them as controller inputs, controller.doStep(t_k, h), read the
command u_k, set it as plant inputs, plant.doStep(t_k, h), record the row of t_k.

    cosim.py                                  # every scenario x controller, like `harness study`
    cosim.py --scenario 2 --controller mpc_dob --csv run.csv
    cosim.py --json --param wind_vmax=5 --param model_m=0.55

Importable (scripts/ on sys.path):  from cosim import run;  r = run(1, "mpc");  r.metrics["iae"]
"""

from __future__ import annotations

import argparse
import csv
import difflib
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Optional

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from quadfmu.fmu import CosimError, ParameterError, Slave, parse_value  # noqa: E402
from quadfmu.metrics import BOUND_PARAMETERS, METRIC_FIELDS, PAPER_BOUNDS, Bounds, Samples, compute, tail_error  # noqa: E402
from quadfmu.metrics import json_line as metrics_json_line  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DEFAULT_FMU_DIR = REPO / "target" / "fmu"
CONTROLLER_FMU = "QuadController.fmu"
PLANT_FMU = "Quadcopter.fmu"

SCENARIOS = (1, 2)
#: The controller FMU's `controller` items (a test checks them against its modelDescription).
CONTROLLERS = ("mpc", "mpc_dob", "pid", "lqr", "se3")
TUNINGS = ("default", "paper", "tracking")
#: Plant `wind_model` of each scenario (docs/design.md §7); the gust parameters' defaults are docs/design.md §3's.
SCENARIO_WIND = {1: "none", 2: "gust"}

MEASUREMENT = ["x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r"]
COMMAND = ["T", "tau_phi", "tau_theta", "tau_psi"]
REFERENCE = ["x_ref", "y_ref", "z_ref", "vx_ref", "vy_ref", "vz_ref", "phi_ref", "theta_ref", "psi_ref"]
CONTROLLER_REALS = COMMAND + REFERENCE + [
    "phi_star", "theta_star", "tau_prime_phi", "tau_prime_theta", "tau_prime_psi",
    "att_solve_time", "tq_solve_time", "step_time", "d_hat_x", "d_hat_y", "d_hat_z",
]
CONTROLLER_INTEGERS = ["att_status", "tq_status", "att_iterations", "tq_iterations"]
WIND_USED = ["wind_used_x", "wind_used_y", "wind_used_z"]
PLANT_REALS = MEASUREMENT + WIND_USED

ROW_FIELDS = ["t"] + MEASUREMENT + CONTROLLER_REALS + CONTROLLER_INTEGERS + WIND_USED
ROW_DTYPE = np.dtype([(n, np.int32 if n in CONTROLLER_INTEGERS else np.float64) for n in ROW_FIELDS])

#: Settable names that are labels of a run, not free parameters.
RESERVED = {"controller": "--controller", "tuning": "--tuning"}
#: The controller's model, read after initialization (for the flat reference of the figures).
MODEL_PARAMETERS = ["model_m", "model_g", "model_C_D", "model_rho", "model_Ax", "model_Ay", "model_Az",
                    "model_KT", "model_Ixx", "model_Iyy", "model_Izz"]

STATUS_FAILED = 2
from quadfmu.paper import DIVERGED_ERR  # noqa: E402,F401  (position error beyond which a run diverged)


@dataclass
class Result:
    scenario: int
    controller: str
    tuning: str
    stop_time: float
    #: Communication step = the controller's sample_period (s).
    h: float
    #: One row per sample k = 0..N-1 (numpy structured array, fields ROW_FIELDS).
    rows: np.ndarray
    #: The study metrics (METRIC_FIELDS).
    metrics: dict
    #: The bounds the controller enforced (read back after initialization) and the printed Table 1.
    bounds: Bounds
    paper_bounds: Bounds = PAPER_BOUNDS
    hover_thrust: float = float("nan")
    #: The controller's model parameters after initialization.
    model: dict = field(default_factory=dict)
    #: Reference waypoints [(x, y, z, t), ...] read from the controller.
    waypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    #: (FMU, name, value) actually set at initialization.
    assignments: list = field(default_factory=list)
    #: Log lines of both FMUs ("[Warning] QuadController: ...").
    log: list = field(default_factory=list)
    wall_time: float = 0.0
    #: (t, why) when the run stopped early (diverged), else None.
    diverged: Optional[tuple] = None

    #: The largest position error over the last 5 s (m).
    tail_err: float = 0.0

    def status(self) -> str:
        """`completed` or `diverged at T s`, as the harness says it."""
        return "completed" if self.diverged is None else f"diverged at {self.diverged[0]:.2f} s"

    def json_record(self) -> dict:
        """The `--json` line: exactly the harness' fields, in its order (docs/metrics.md)."""
        return metrics_json_line(f"paper_{self.scenario}", self.controller, self.tuning,
                                 self.metrics, self.tail_err, self.status())


# ----------------------------------------------------------------------------------------------
# Parameters

def fmu_paths(fmu_dir=None) -> tuple:
    d = Path(fmu_dir) if fmu_dir is not None else DEFAULT_FMU_DIR
    paths = (d / CONTROLLER_FMU, d / PLANT_FMU)
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise CosimError(
            f"FMU not found: {', '.join(missing)} (build them with `cargo run --release -p harness -- package`, "
            f"or pass --fmu-dir)"
        )
    return paths


def _settable(var, coupled: set) -> bool:
    if var.causality == "parameter" and var.variability in ("fixed", "tunable"):
        return True
    # An input no coupling drives (the plant's wind_x/y/z) keeps the value set at initialization.
    return var.causality == "input" and var.name not in coupled


def _coerce(var, value):
    """A Python value (or a command-line string) as a value of var's type."""
    if isinstance(value, str):
        return parse_value(var, value)
    if var.type == "Real":
        if isinstance(value, bool):
            raise ValueError(f"{var.name} is Real, got a bool")
        return float(value)
    if var.type in ("Integer", "Enumeration"):
        if isinstance(value, bool) or not float(value).is_integer():
            raise ValueError(f"{var.name} is {var.type}: {value!r} is not an integer")
        return parse_value(var, str(int(value)))
    if var.type == "Boolean":
        return bool(value)
    return str(value)


def resolve_params(ctrl: Slave, plant: Slave, params: Mapping) -> list:
    """[(slave, name, typed value)] for user parameters: each goes to every FMU that has it."""
    coupled = {id(ctrl): set(MEASUREMENT), id(plant): set(COMMAND)}
    out = []
    for name, value in params.items():
        if name in RESERVED:
            raise ParameterError(f"parameter {name!r}: choose it with {RESERVED[name]}, not --param")
        targets = []
        found_unsettable = []
        for s in (ctrl, plant):
            if s.has(name):
                var = s.var(name)
                if _settable(var, coupled[id(s)]):
                    targets.append((s, var))
                else:
                    found_unsettable.append(f"{s.name} ({var.causality})")
        if not targets:
            if found_unsettable:
                raise ParameterError(f"parameter {name!r} cannot be set: it is a variable of "
                                 f"{', '.join(found_unsettable)}, not a parameter")
            known = sorted({n for s in (ctrl, plant) for n, v in s.variables.items()
                            if _settable(v, coupled[id(s)])})
            near = difflib.get_close_matches(name, known, n=3)
            hint = f" (did you mean {', '.join(near)}?)" if near else ""
            raise ParameterError(f"unknown parameter {name!r}: neither {ctrl.name} nor {plant.name} has it{hint}")
        for s, var in targets:
            try:
                out.append((s, name, _coerce(var, value)))
            except ValueError as e:
                raise ParameterError(f"parameter {name!r} of {s.name}: {e}") from None
    return out


def _enum(slave: Slave, name: str, item: str) -> int:
    var = slave.var(name)
    if var.type != "Enumeration" or var.declaredType is None or not var.declaredType.items:
        raise CosimError(f"{slave.name}: {name!r} is not an enumeration with items")
    return parse_value(var, item)


# ----------------------------------------------------------------------------------------------
# The run

def _samples(rows: np.ndarray) -> Samples:
    col = lambda *names: np.column_stack([rows[n] for n in names]) if len(rows) else np.zeros((0, len(names)))  # noqa: E731
    return Samples(
        pos=col("x", "y", "z"),
        pos_ref=col("x_ref", "y_ref", "z_ref"),
        eta=col("phi", "theta", "psi"),
        thrust=rows["T"],
        tau=col("tau_phi", "tau_theta", "tau_psi"),
        phi_star=rows["phi_star"],
        theta_star=rows["theta_star"],
        # All four controllers report the tau' they apply (docs/fmu-interface.md).
        tau_prime=col("tau_prime_phi", "tau_prime_theta", "tau_prime_psi"),
        step_time=rows["step_time"],
        solver_failed=(rows["att_status"] == STATUS_FAILED) | (rows["tq_status"] == STATUS_FAILED),
    )


def metrics_of(rows: np.ndarray, h: float, hover_thrust: float, bounds: Bounds) -> dict:
    return compute(_samples(rows), h, hover_thrust, bounds, PAPER_BOUNDS)


def run(scenario: int, controller: str, params: Optional[Mapping] = None, tuning: str = "default",
        stop_time: float = 10.0, fmu_dir=None) -> Result:
    """One closed-loop run through both FMUs. Raises CosimError (with `.partial` rows) on failure."""
    if scenario not in SCENARIOS:
        raise CosimError(f"scenario {scenario!r}: expected one of {SCENARIOS}")
    if controller not in CONTROLLERS:
        raise CosimError(f"controller {controller!r}: expected one of {', '.join(CONTROLLERS)}")
    if tuning not in TUNINGS:
        raise CosimError(f"tuning {tuning!r}: expected one of {', '.join(TUNINGS)}")
    stop_time = float(stop_time)
    if not (math.isfinite(stop_time) and stop_time > 0):
        raise CosimError(f"stop time {stop_time} s must be finite and > 0")
    ctrl_path, plant_path = fmu_paths(fmu_dir)
    started = time.perf_counter()
    ctrl = plant = None
    records: list = []
    try:
        ctrl = Slave(str(ctrl_path), "QuadController")
        plant = Slave(str(plant_path), "Quadcopter")
        base = [
            (ctrl, "controller", _enum(ctrl, "controller", controller)),
            (ctrl, "tuning", _enum(ctrl, "tuning", tuning)),
            (plant, "wind_model", _enum(plant, "wind_model", SCENARIO_WIND[scenario])),
        ]
        user = resolve_params(ctrl, plant, dict(params or {}))
        # A user value replaces the scenario's default of the same variable (e.g. wind_model).
        overridden = {(id(s), n) for s, n, _ in user}
        assignments = [a for a in base if (id(a[0]), a[1]) not in overridden] + user

        for s in (ctrl, plant):
            s.setup_experiment(0.0, stop_time)
        for s in (ctrl, plant):
            s.enter_initialization_mode()
        for s, name, value in assignments:
            s.set_value(name, value)
        for s in (ctrl, plant):
            s.exit_initialization_mode()

        h = float(ctrl.get_value("sample_period"))
        if not (math.isfinite(h) and h > 0):
            raise CosimError(f"QuadController: sample_period = {h} s is not usable")
        n_steps = int(round(stop_time / h))
        if n_steps < 1 or abs(n_steps * h - stop_time) > 1e-9 * max(1.0, stop_time):
            raise CosimError(f"stop time {stop_time} s is not a whole number of sample periods ({h} s)")
        bounds = Bounds(**{k: float(ctrl.get_value(p)) for k, p in BOUND_PARAMETERS.items()})
        model = {n: float(ctrl.get_value(n)) for n in MODEL_PARAMETERS if ctrl.has(n)}
        # The thrust before the first sample (docs/design.md §7: hover), T_{-1} of the first rate check.
        hover = float(ctrl.get_value("T_prev0"))
        waypoints = _waypoints(ctrl)

        y_port = plant.reals(PLANT_REALS)
        u_port_plant = plant.reals(COMMAND)
        m_port = ctrl.reals(MEASUREMENT)
        c_port = ctrl.reals(CONTROLLER_REALS)
        i_port = ctrl.integers(CONTROLLER_INTEGERS)
        n_meas = len(MEASUREMENT)
        n_cmd = len(COMMAND)
        i_ref = CONTROLLER_REALS.index("x_ref")
        isfinite = math.isfinite

        diverged = None
        for k in range(n_steps):
            t = k * h  # by multiplication: no accumulated rounding
            y = y_port.get(t)
            meas = y[:n_meas]
            if not all(map(isfinite, meas)):
                bad = [n for n, v in zip(MEASUREMENT, meas) if not isfinite(v)]
                diverged = (t, f"non-finite plant output {', '.join(bad)}")
                break
            m_port.set(meas, t)
            ctrl.do_step(t, h)
            c = c_port.get(t)
            # The study's divergence rule (quad-sim, harness/sim/src/lib.rs), with the reference at t_k
            # as the controller reports it: the sample is not recorded and the run stops.
            d0, d1, d2 = meas[0] - c[i_ref], meas[1] - c[i_ref + 1], meas[2] - c[i_ref + 2]
            err = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if not err <= DIVERGED_ERR:
                diverged = (t, f"position error {err:.3e} m")
                break
            if not all(map(isfinite, c[:n_cmd])):
                diverged = (t, "non-finite command")
                break
            ints = i_port.get(t)
            u_port_plant.set(c[:n_cmd], t)
            plant.do_step(t, h)
            records.append((t, *meas, *c, *ints, *y[n_meas:]))

        for s in (ctrl, plant):
            s.terminate()
        rows = np.array(records, dtype=ROW_DTYPE)
        metrics = metrics_of(rows, h, hover, bounds)
        tail = tail_error(_samples(rows), rows["t"].tolist(), n_steps * h)
        if diverged is not None:
            metrics["iae"] += _held_error_iae(rows, n_steps, h)
        return Result(
            scenario=scenario, controller=controller, tuning=tuning, stop_time=stop_time, h=h,
            rows=rows, metrics=metrics, bounds=bounds, hover_thrust=hover, model=model,
            waypoints=waypoints,
            assignments=[(s.name, n, v) for s, n, v in assignments],
            log=ctrl.log_text() + plant.log_text(),
            wall_time=time.perf_counter() - started,
            diverged=diverged,
            tail_err=tail,
        )
    except CosimError as e:
        if records:
            e.partial = np.array(records, dtype=ROW_DTYPE)
        raise
    finally:
        for s in (ctrl, plant):
            if s is not None:
                s.close()


def _held_error_iae(rows: np.ndarray, n_steps: int, h: float) -> float:
    """A diverged run's IAE continues with the last recorded error held to the end (study.rs),
    so that stopping early cannot make a run look better."""
    if len(rows) == 0:
        return 0.0
    last = rows[-1]
    d = [float(last[a]) - float(last[b]) for a, b in (("x", "x_ref"), ("y", "y_ref"), ("z", "z_ref"))]
    last_err = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    return (n_steps - len(rows)) * h * last_err


def _waypoints(ctrl: Slave) -> np.ndarray:
    if not ctrl.has("n_waypoints"):
        return np.zeros((0, 4))
    n = int(ctrl.get_value("n_waypoints"))
    out = []
    for i in range(1, n + 1):
        names = [f"wp{i}_{c}" for c in ("x", "y", "z", "t")]
        if all(ctrl.has(x) for x in names):
            out.append([float(ctrl.get_value(x)) for x in names])
    return np.array(out).reshape(-1, 4)


# ----------------------------------------------------------------------------------------------
# Output

def write_csv(path, results: Iterable[Result]) -> None:
    """All rows of all runs, long format: scenario, controller, tuning, then ROW_FIELDS."""
    path = Path(path)
    if path.parent != Path(""):
        path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scenario", "controller", "tuning"] + ROW_FIELDS)
        for r in results:
            for row in r.rows.tolist():
                w.writerow([r.scenario, r.controller, r.tuning] + [repr(v) for v in row])


def format_metrics_line(r: Result) -> str:
    m = r.metrics
    return (f"scenario {r.scenario}  {r.controller:<8} {r.tuning:<8} IAE {m['iae']:.6g}  "
            f"RMSE {m['rmse']:.4g} m  max {m['max_err']:.4g} m  violations {m['violations']} "
            f"(Table 1: {m['violations_paper']}, worst {m['worst_violation']:.3g})  effort {m['effort']:.4g}  "
            f"step p50/p99/max {m['step_us_p50']:.0f}/{m['step_us_p99']:.0f}/{m['step_us_max']:.0f} us  "
            f"solver failures {m['solver_failures']}  ({r.wall_time:.1f} s wall)"
            + (f"  DIVERGED at {r.diverged[0]:.2f} s: {r.diverged[1]}" if r.diverged else ""))


def parse_param_args(items: Iterable[str]) -> dict:
    out = {}
    for it in items or []:
        name, sep, value = it.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParameterError(f"--param {it!r}: expected NAME=VALUE")
        out[name] = value
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", type=int, choices=SCENARIOS, help="default: both")
    ap.add_argument("--controller", choices=CONTROLLERS, help="default: all")
    ap.add_argument("--tuning", choices=TUNINGS, default="default")
    ap.add_argument("--stop-time", type=float, default=10.0, help="s (default 10)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="set a parameter of whichever FMU has it (repeatable)")
    ap.add_argument("--csv", metavar="FILE", help="write every recorded row of every run")
    ap.add_argument("--json", action="store_true", help="one JSON object of metrics per run and line")
    ap.add_argument("--fmu-dir", default=None, help=f"default {DEFAULT_FMU_DIR}")
    a = ap.parse_args(argv)

    try:
        params = parse_param_args(a.param)
        fmu_paths(a.fmu_dir)
    except CosimError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    scenarios = [a.scenario] if a.scenario else list(SCENARIOS)
    controllers = [a.controller] if a.controller else list(CONTROLLERS)
    results = []
    failed = False
    for sc in scenarios:
        for c in controllers:
            try:
                r = run(sc, c, params=params, tuning=a.tuning, stop_time=a.stop_time, fmu_dir=a.fmu_dir)
            except ParameterError as e:
                print(f"error: {e}", file=sys.stderr)
                return 1  # the same mistake would fail every run
            except CosimError as e:
                print(f"error: scenario {sc}, {c}, {a.tuning}: {e}", file=sys.stderr)
                failed = True
                continue
            results.append(r)
            if a.json:
                print(json.dumps(r.json_record()), flush=True)
            else:
                print(format_metrics_line(r), flush=True)
            warnings = [x for x in r.log if not x.startswith("[OK]")]
            if warnings:
                print(f"note: scenario {sc}, {c}: the FMUs logged {len(warnings)} warning(s); first: {warnings[0]}",
                      file=sys.stderr)
    if a.csv and results:
        write_csv(a.csv, results)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
