"""`harness simulate` gives the same CSV as `fmpy simulate` with the same settings (issue 4):
both FMUs, with and without start values, compared value by value to 1e-12. The controller's
wall-clock outputs (solve and step times) differ by nature and are left out."""

import csv
import subprocess

import fmpy
import numpy as np
import pytest

from conftest import REPO

WALL_CLOCK = {"att_solve_time", "tq_solve_time", "step_time"}

CASES = [
    ("Quadcopter.fmu", {}, 3.0),
    ("Quadcopter.fmu", {"wind_model": 3, "T": 5.0, "tau_phi": 1e-4}, 6.0),
    ("Quadcopter.fmu", {"wind_model": 4, "wind_seed": 7}, 2.0),
    ("QuadController.fmu", {}, 1.0),
    ("QuadController.fmu", {"controller": 3, "z": 4.9}, 1.0),
]


def harness_simulate(fmu, start_values, stop_time, out):
    args = ["cargo", "run", "--release", "-q", "-p", "harness", "--", "simulate", str(fmu),
            "--stop-time", repr(stop_time), "-o", str(out), "--quiet"]
    for k, v in start_values.items():
        args += ["--start-value", f"{k}={v}"]
    p = subprocess.run(args, cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert p.returncode == 0, f"harness simulate failed ({p.returncode}):\n{p.stderr[-3000:]}"
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


@pytest.mark.parametrize("name,start_values,stop_time", CASES)
def test_harness_simulate_equals_fmpy_simulate(fmu_dir, tmp_path, name, start_values, stop_time):
    fmu = fmu_dir / name
    ref = fmpy.simulate_fmu(str(fmu), stop_time=stop_time, start_values=dict(start_values))
    header, ours = harness_simulate(fmu, start_values, stop_time, tmp_path / "harness.csv")
    assert header[0] == "time"
    assert set(header) == set(ref.dtype.names), "the recorded variables differ from fmpy's"
    assert ours.shape[0] == len(ref), f"{ours.shape[0]} rows, fmpy has {len(ref)}"
    compared = 0
    for j, col in enumerate(header):
        if col in WALL_CLOCK:
            continue
        theirs = np.asarray(ref[col], dtype=float)
        diff = np.max(np.abs(ours[:, j] - theirs)) if len(theirs) else 0.0
        assert diff <= 1e-12, f"{name}: column {col} differs from fmpy by {diff:.3e}"
        compared += 1
    assert compared >= 10
