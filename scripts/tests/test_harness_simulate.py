"""`harness simulate` gives the same CSV as `fmpy simulate` with the same settings (issue 4):
both FMUs, with and without start values, compared value by value to 1e-12. The controller's
wall-clock outputs (solve and step times) differ by nature and are left out. Then both command
lines on the same input file, output variables, start values (fmpy's `--start-values NAME VALUE`)
and output interval, to the same 1e-12."""

import csv
import subprocess

import fmpy
import numpy as np
import pytest

from conftest import PYTHON, REPO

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


# The same comparison with an input file (fmpy's `--input-file`), `--output-variables` and
# `--start-values`, both tools from their command line. The plant's commands step at a repeated
# time off the 0.01 s grid (an input event: both tools end a step there and record a row) and
# ramp in between; the controller's measurement ramps on its sample grid, recorded every 0.02 s.
INPUT_CASES = [
    (
        "Quadcopter.fmu",
        "time,T,tau_phi,tau_theta,tau_psi,wind_x\n"
        "0,4.905,0,0,0,0\n"
        "0.5,4.905,1e-4,0,0,0\n"
        "1.234,5.0,1e-4,-2e-4,0,1.5\n"
        "1.234,4.8,0,0,1e-5,1.5\n"
        "3,4.9,0,0,0,-0.5\n",
        ["psi", "x", "z", "vx", "phi", "theta", "r", "wind_used_x", "T_applied"],
        {"wind_model": "2", "wind_vmax": "0.5", "m": "0.52"},
        [],
        3.0,
    ),
    (
        "QuadController.fmu",
        "time,x,y,z,vx,psi\n"
        "0,0,0,5,0,0\n"
        "0.3,0.01,-0.005,5.02,0.05,0.001\n"
        "0.6,0.02,0.0,4.99,0.0,0.0\n",
        ["T", "tau_phi", "tau_theta", "x_ref", "z_ref", "phi_star", "att_status", "tq_iterations"],
        {"controller": "3", "T_prev0": "4.9"},
        ["--output-interval", "0.02"],
        1.0,
    ),
]


def read_csv_file(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    values = [[1.0 if x == "True" else 0.0 if x == "False" else float(x) for x in r] for r in rows[1:]]
    return rows[0], np.array(values)


@pytest.mark.parametrize("name,input_text,outputs,start_values,extra,stop_time", INPUT_CASES)
def test_harness_simulate_equals_fmpy_with_input_file(fmu_dir, tmp_path, name, input_text, outputs,
                                                      start_values, extra, stop_time):
    fmu = fmu_dir / name
    input_file = tmp_path / "input.csv"
    input_file.write_text(input_text)
    pairs = [s for kv in start_values.items() for s in kv]
    common = [str(fmu), "--stop-time", repr(stop_time), "--input-file", str(input_file),
              "--output-variables", *outputs, "--start-values", *pairs, *extra]
    theirs = tmp_path / "fmpy.csv"
    p = subprocess.run([PYTHON, "-m", "fmpy.cli", "simulate", *common, "--output-file", str(theirs)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, f"fmpy simulate failed:\n{p.stderr[-3000:]}"
    ours = tmp_path / "harness.csv"
    p = subprocess.run(["cargo", "run", "--release", "-q", "-p", "harness", "--", "simulate", *common,
                        "-o", str(ours), "--quiet"], cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert p.returncode == 0, f"harness simulate failed ({p.returncode}):\n{p.stderr[-3000:]}"
    header, a = read_csv_file(ours)
    ref_header, b = read_csv_file(theirs)
    # The columns asked for, in the FMU's order, in both.
    assert header == ref_header
    assert sorted(header[1:]) == sorted(outputs)
    assert a.shape == b.shape, f"{a.shape[0]} rows, fmpy has {b.shape[0]}"
    if name == "Quadcopter.fmu":
        # The input event at 1.234 s is a row of both (off the 0.01 s grid).
        assert np.any(np.abs(a[:, 0] - 1.234) < 1e-12)
    else:
        assert np.allclose(np.diff(a[:, 0]), 0.02)
    for j, col in enumerate(header):
        diff = np.max(np.abs(a[:, j] - b[:, j]))
        assert diff <= 1e-12, f"{name}: column {col} differs from fmpy by {diff:.3e}"
    # The input file reached the FMU (the commands changed the plant's path, the
    # measurement the controller's command).
    assert np.ptp(a[:, 1:], axis=0).max() > 0
