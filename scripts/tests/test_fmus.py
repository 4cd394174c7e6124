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


def enum_value(fmu, name, item):
    """The value of the enumeration item `item` of the variable `name`, from the modelDescription."""
    md = fmpy.read_model_description(str(fmu))
    var = next(v for v in md.modelVariables if v.name == name)
    return next(it.value for it in var.declaredType.items if it.name == item)


def test_the_scripts_know_every_controller_of_the_fmu(controller_fmu):
    md = fmpy.read_model_description(str(controller_fmu))
    var = next(v for v in md.modelVariables if v.name == "controller")
    assert tuple(it.name for it in var.declaredType.items) == cosim.CONTROLLERS


@pytest.mark.parametrize("controller", cosim.CONTROLLERS)
def test_controller_starts_at_hover_with_inputs_held_at_the_start(controller_fmu, controller):
    s = starts(controller_fmu)
    hover = s["model_m"] * s["model_g"]
    code = int(enum_value(controller_fmu, "controller", controller))
    res = fmpy.simulate_fmu(str(controller_fmu), stop_time=1.0, output_interval=H,
                            start_values={"controller": code}, output=["T", "z_ref"])
    t = res["T"]
    assert len(t) == 101
    # Before it has acted, the command is the previous input: hover.
    assert abs(t[0] - hover) < 1e-9
    # The reference starts at rest (docs/design.md §4) and has moved by < 0.1 mm after 0.3 s, so the first
    # commands stay near hover: the MPCs' 0.2 s look-ahead starts the rate-bounded climb early
    # (2.6e-5 N at the first step). The measurement is held while the reference rises (z_ref
    # gains 2 cm in 1 s), so the controller rightly climbs, and mpc_dob's observer reads the
    # held velocity as a disturbance and climbs faster (0.010 N at 0.3 s): only the first 0.1 s (3.8e-4 N)
    # is hover. The strict hover check is the resting-reference test below.
    assert abs(res["z_ref"][30] - res["z_ref"][0]) < 1e-4
    assert abs(t[1] - hover) < 1e-4
    assert np.max(np.abs(t[:11] - hover)) < 1e-3  # measured 3.8e-4
    if controller in ("mpc", "mpc_dob"):
        steps = np.abs(np.diff(t))  # t[0] is hover: the first change is against hover
        assert np.max(steps) <= s["dT_max"] * (1 + 1e-9), "the T rate bound is hard"


@pytest.mark.parametrize("controller", cosim.CONTROLLERS)
def test_controller_on_a_resting_reference_commands_hover(controller_fmu, controller):
    s = starts(controller_fmu)
    hover = s["model_m"] * s["model_g"]
    code = int(enum_value(controller_fmu, "controller", controller))
    # Two waypoints at the start point: the reference stays there, and so do the held inputs.
    still = {"controller": code, "n_waypoints": 2, "wp2_x": s["wp1_x"], "wp2_y": s["wp1_y"],
             "wp2_z": s["wp1_z"], "wp2_t": s["wp2_t"]}
    res = fmpy.simulate_fmu(str(controller_fmu), stop_time=1.0, output_interval=H, start_values=still,
                            output=["T", "tau_phi", "tau_theta", "tau_psi"])
    assert abs(res["T"][0] - hover) < 1e-9
    # Within the QP solvers' tolerance (about 1e-7 relative) of hover at every sample.
    assert np.max(np.abs(res["T"] - hover)) < 1e-6
    for name in ("tau_phi", "tau_theta", "tau_psi"):
        assert np.max(np.abs(res[name])) < 1e-9, name


def test_tuning_paper_sets_the_printed_tables(controller_fmu):
    """docs/fmu-interface.md: the tuning sets the defaults of every bound and weight."""
    from quadfmu.fmu import Slave
    from quadfmu.metrics import BOUND_PARAMETERS, PAPER_BOUNDS

    s = Slave(str(controller_fmu))
    try:
        s.setup_experiment(0.0, 10.0)
        s.enter_initialization_mode()
        s.set_value("tuning", 2)
        s.exit_initialization_mode()
        got = {k: s.get_value(p) for k, p in BOUND_PARAMETERS.items()}
        assert got == PAPER_BOUNDS.as_dict()
        assert s.get_value("att_Np") == 10 and s.get_value("tq_Np") == 8
        assert s.get_value("tq_Qu_1") == 1.5
    finally:
        s.close()


def test_fmu_coupling_reproduces_the_in_process_closed_loop(fmu_dir):
    [ref] = cargo_json("-p", "quad-sim", "--example", "closed_loop", "--",
                       "--json", "--scenario", "1", "--controller", "mpc")
    assert (ref["scenario"], ref["controller"], ref["tuning"]) == ("paper_1", "mpc", "default")
    r = cosim.run(1, "mpc", fmu_dir=fmu_dir)
    assert r.diverged is None
    assert abs(r.metrics["iae"] - ref["iae"]) <= 1e-9, (r.metrics["iae"], ref["iae"])


def test_each_instance_gets_its_own_log_lines(controller_fmu, plant_fmu):
    """fmpy's logger proxy is process-wide; messages must still reach the instance that sent them."""
    from quadfmu.fmu import CosimError, Slave

    ctrl, plant = Slave(str(controller_fmu)), Slave(str(plant_fmu))
    try:
        for s in (ctrl, plant):
            s.setup_experiment(0.0, 10.0)
            s.enter_initialization_mode()
        # Each value within its declared range, together inconsistent: refused at exit.
        ctrl.set_value("T_min", 5.2)
        ctrl.set_value("T_max", 5.1)
        with pytest.raises(CosimError, match=r"^QuadController: exitInitializationMode failed: .*T_min < T_max"):
            ctrl.exit_initialization_mode()
        assert plant.log == []
        with pytest.raises(CosimError, match=r"^Quadcopter: setReal\(m\) failed: .*'m'.*below min"):
            plant.set_value("m", -1.0)
        assert len(ctrl.log) == 1
    finally:
        ctrl.close()
        plant.close()


# Wall-clock outputs differ from run to run by nature; every other output is compared exactly.
WALL_CLOCK = ("att_solve_time", "tq_solve_time", "step_time")


def _outputs(fmu) -> list:
    md = fmpy.read_model_description(str(fmu))
    return [v.name for v in md.modelVariables if v.causality == "output" and v.name not in WALL_CLOCK]


def test_every_start_value_written_keeps_tuning_paper(controller_fmu):
    """Issue 12: fmpy writing all ~111 start values before initialization (as many importers do)
    with tuning = paper runs the paper tuning: exactly the outputs of setting only tuning = paper.
    A start value is not an override (docs/fmu-interface.md, "Tuning and overrides")."""
    paper = int(enum_value(controller_fmu, "tuning", "paper"))
    every = {k: v for k, v in starts(controller_fmu).items() if k != "tuning"}
    md = fmpy.read_model_description(str(controller_fmu))
    parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert len(every) > 100 and set(every) <= parameters | {v.name for v in md.modelVariables
                                                             if v.causality == "input"}
    outputs = _outputs(controller_fmu)
    kw = dict(stop_time=0.5, output_interval=H, output=outputs)
    only = fmpy.simulate_fmu(str(controller_fmu), start_values={"tuning": paper}, **kw)
    written = fmpy.simulate_fmu(str(controller_fmu), start_values={**every, "tuning": paper}, **kw)
    assert len(only) == len(written) == 51
    for name in outputs:
        assert np.array_equal(only[name], written[name]), name
    # The paper tuning really runs: its horizons and bounds are read back, whatever order the
    # values come in (tuning first or last).
    from quadfmu.fmu import Slave
    from quadfmu.metrics import BOUND_PARAMETERS, PAPER_BOUNDS

    for tuning_first in (True, False):
        s = Slave(str(controller_fmu))
        try:
            s.setup_experiment(0.0, 10.0)
            s.enter_initialization_mode()
            if tuning_first:
                s.set_value("tuning", paper)
            for name, value in every.items():
                s.set_value(name, value)
            if not tuning_first:
                s.set_value("tuning", paper)
            s.exit_initialization_mode()
            assert {k: s.get_value(p) for k, p in BOUND_PARAMETERS.items()} == PAPER_BOUNDS.as_dict()
            assert (s.get_value("att_Np"), s.get_value("tq_Np")) == (10, 8)
        finally:
            s.close()


def test_a_value_other_than_the_start_still_overrides_the_tuning(controller_fmu):
    paper = int(enum_value(controller_fmu, "tuning", "paper"))
    every = {k: v for k, v in starts(controller_fmu).items() if k != "tuning"}
    outputs = _outputs(controller_fmu)
    kw = dict(stop_time=0.5, output_interval=H, output=outputs)
    only = fmpy.simulate_fmu(str(controller_fmu), start_values={"tuning": paper}, **kw)
    bumped = {**every, "tuning": paper, "dT_max": 2 * every["dT_max"], "att_Np": 12}
    changed = fmpy.simulate_fmu(str(controller_fmu), start_values=bumped, **kw)
    assert not np.array_equal(only["T"], changed["T"]), "dT_max and att_Np must change the command"
    from quadfmu.fmu import Slave

    s = Slave(str(controller_fmu))
    try:
        s.setup_experiment(0.0, 10.0)
        s.enter_initialization_mode()
        for name, value in bumped.items():
            s.set_value(name, value)
        s.exit_initialization_mode()
        assert s.get_value("dT_max") == 2 * every["dT_max"]
        assert s.get_value("att_Np") == 12
        # The untouched ones stay the paper's.
        assert s.get_value("tq_Np") == 8
    finally:
        s.close()
