"""Issue 3: the packaged FMUs under fmpy. fmpy's validation, each FMU standalone with
`fmpy.simulate_fmu`, and an FMU2Slave coupling against the in-process closed loop."""

import json
import subprocess

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

import cosim
from conftest import REPO
from quadfmu.fmu import start_value

H = 0.01


def starts(path) -> dict:
    md = fmpy.read_model_description(str(path))
    return {v.name: start_value(v) for v in md.modelVariables if v.start is not None}


def cargo_json(*args, timeout=1800) -> list:
    """JSON lines printed by `cargo run --release -q ...` from the repository root."""
    p = subprocess.run(["cargo", "run", "--release", "-q", *args], cwd=REPO, capture_output=True,
                       text=True, timeout=timeout)
    assert p.returncode == 0, f"cargo run {' '.join(args)} failed ({p.returncode}):\n{p.stderr[-3000:]}"
    lines = [json.loads(x) for x in p.stdout.splitlines() if x.strip().startswith("{")]
    assert lines, f"cargo run {' '.join(args)} printed no JSON:\n{p.stdout[-2000:]}"
    return lines


@pytest.mark.parametrize("name", ["QuadController.fmu", "Quadcopter.fmu"])
def test_fmpy_validation_finds_no_problems(fmu_dir, name):
    assert validate_fmu(str(fmu_dir / name)) == []


def test_plant_hovers_standalone(plant_fmu):
    s = starts(plant_fmu)
    assert s["T"] == pytest.approx(s["m"] * s["g"], rel=1e-15), "the T input's start must be hover"
    res = fmpy.simulate_fmu(str(plant_fmu), stop_time=2.0, output_interval=H,
                            output=["x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi"])
    assert res["time"][-1] == pytest.approx(2.0)
    assert len(res) == 201
    for name, start in (("x", s["x0"]), ("y", s["y0"]), ("z", s["z0"])):
        assert np.max(np.abs(res[name] - start)) < 1e-6, f"{name} drifted from {start}"
    for name in ("vx", "vy", "vz", "phi", "theta", "psi"):
        assert np.max(np.abs(res[name])) < 1e-6, name


@pytest.mark.parametrize("controller", cosim.CONTROLLERS)
def test_controller_commands_hover_with_inputs_held_at_the_start(controller_fmu, controller):
    s = starts(controller_fmu)
    hover = s["model_m"] * s["model_g"]
    code = cosim.ENUM_CODES["controller"][controller]
    res = fmpy.simulate_fmu(str(controller_fmu), stop_time=1.0, output_interval=H,
                            start_values={"controller": code}, output=["T", "tau_phi", "tau_theta", "tau_psi"])
    t = res["T"]
    assert len(t) == 101
    # At rest on its reference, before it has acted, the command is hover (the previous input).
    assert abs(t[0] - hover) < 1e-9
    # Held at the first waypoint, it stays near hover over the first second.
    assert np.max(np.abs(t - hover)) < 0.01
    if controller in ("mpc", "mpc_dob"):
        d_t_max = s["dT_max"]
        steps = np.abs(np.diff(np.concatenate([[hover], t])))
        assert np.max(steps) <= d_t_max * (1 + 1e-9), "the T rate bound is hard"


def test_fmu_coupling_reproduces_the_in_process_closed_loop(fmu_dir):
    [ref] = cargo_json("-p", "quad-controller", "--example", "closed_loop", "--",
                       "--json", "--scenario", "1", "--controller", "mpc")
    assert (ref["scenario"], ref["controller"], ref["tuning"]) == (1, "mpc", "default")
    r = cosim.run(1, "mpc", fmu_dir=fmu_dir)
    assert r.diverged is None
    assert abs(r.metrics["iae"] - ref["iae"]) <= 1e-9, (r.metrics["iae"], ref["iae"])
