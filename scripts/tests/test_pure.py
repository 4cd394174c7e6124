"""Tests of the scripts that need no FMU: value parsing and the error paths of the command lines
(the sweep's generator and definition file: test_sweep_pure.py)."""

import subprocess
import zipfile

import numpy as np
import pytest
from fmpy.model_description import Item, ModelVariable, SimpleType

import cosim
from conftest import PYTHON, SCRIPTS
from quadfmu.fmu import parse_value


def var(name, type_, items=None):
    v = ModelVariable(name=name, type=type_)
    if items:
        v.declaredType = SimpleType(name="K", type="Enumeration",
                                    items=[Item(name=n, value=str(i + 1)) for i, n in enumerate(items)])
    return v


def test_parse_value_per_type():
    assert parse_value(var("m", "Real"), " 0.55 ") == 0.55
    assert parse_value(var("wind_seed", "Integer"), "42") == 42
    wind = var("wind_model", "Enumeration", ["none", "constant", "gust", "dryden"])
    assert parse_value(wind, "dryden") == 4
    assert parse_value(wind, "3") == 3
    flag = var("on", "Boolean")
    assert parse_value(flag, "true") is True and parse_value(flag, "False") is False
    with pytest.raises(ValueError, match="not a number"):
        parse_value(var("m", "Real"), "heavy")
    with pytest.raises(ValueError, match="not an integer"):
        parse_value(var("wind_seed", "Integer"), "4.5")
    with pytest.raises(ValueError, match="none of"):
        parse_value(wind, "storm")
    with pytest.raises(ValueError, match="none of the items"):
        parse_value(wind, "7")
    with pytest.raises(ValueError, match="neither true nor false"):
        parse_value(flag, "yes please")


def test_param_arguments():
    assert cosim.parse_param_args(["m=0.6", "wind_model = gust", "x0=1=2"]) == \
        {"m": "0.6", "wind_model": " gust", "x0": "1=2"}
    with pytest.raises(cosim.CosimError, match="NAME=VALUE"):
        cosim.parse_param_args(["m"])


def test_json_record_has_exactly_the_study_fields():
    m = {k: 0.0 for k in cosim.METRIC_FIELDS}
    m.update(violations=0, violations_paper=0, solver_failures=0, iae=float("nan"))
    r = cosim.Result(scenario=1, controller="mpc", tuning="default", stop_time=10.0, h=0.01,
                     rows=np.zeros(0, dtype=cosim.ROW_DTYPE), metrics=m, bounds=cosim.PAPER_BOUNDS)
    rec = r.json_record()
    assert list(rec) == ["scenario", "controller", "tuning", "iae", "rmse", "max_err", "violations",
                         "violations_paper", "worst_violation", "effort", "step_us_p50", "step_us_p99",
                         "step_us_max", "solver_failures", "tail_err", "settled", "status"]
    assert rec["scenario"] == "paper_1" and rec["status"] == "completed"
    assert rec["iae"] is None  # NaN as JSON null, like serde_json


def run_script(name, *args, timeout=120):
    return subprocess.run([PYTHON, str(SCRIPTS / name), *args], capture_output=True, text=True, timeout=timeout)


def test_validate_reports_a_file_that_is_no_fmu(tmp_path):
    junk = tmp_path / "junk.fmu"
    junk.write_text("not a zip")
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("readme.txt", "no model description")
    p = run_script("validate.py", str(junk), str(empty), str(tmp_path / "missing.fmu"))
    assert p.returncode == 1
    assert "not a ZIP archive" in p.stdout
    assert "no modelDescription.xml" in p.stdout
    assert "file not found" in p.stdout
    assert "Traceback" not in p.stderr


def test_cosim_without_fmus_is_a_readable_error(tmp_path):
    p = run_script("cosim.py", "--fmu-dir", str(tmp_path))
    assert p.returncode == 1
    assert "FMU not found" in p.stderr and "QuadController.fmu" in p.stderr
    assert "Traceback" not in p.stderr


def test_compare_and_sweep_without_fmus_are_readable_errors(tmp_path):
    for script in ("compare.py", "sweep.py"):
        p = run_script(script, "--fmu-dir", str(tmp_path), "--out", str(tmp_path / "out"))
        assert p.returncode == 1, script
        assert "FMU not found" in p.stderr, script
        assert "Traceback" not in p.stderr, script
