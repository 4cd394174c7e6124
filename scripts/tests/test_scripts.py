"""Issue 5: the scripts against the packaged FMUs and the Rust harness."""

import csv
import json
import re
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

import compare
import cosim
from conftest import PYTHON, REPO, SCRIPTS
from test_fmus import cargo_json

COMPARED = ("iae", "rmse", "max_err", "violations", "tail_err", "settled", "status")


def script(name, *args, timeout=1800):
    return subprocess.run([PYTHON, str(SCRIPTS / name), *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


@pytest.mark.parametrize("tuning", cosim.TUNINGS)
def test_cosim_json_equals_harness_study(fmu_dir, tuning):
    # The harness first: it repackages stale FMUs in target/fmu before its study.
    theirs = {(str(r["scenario"]), r["controller"], r.get("tuning", "default")): r
              for r in cargo_json("-p", "harness", "--", "study", "--json", "--tuning", tuning)}
    p = script("cosim.py", "--json", "--tuning", tuning, "--fmu-dir", str(fmu_dir))
    assert p.returncode == 0, p.stderr
    ours = [json.loads(x) for x in p.stdout.splitlines()]
    assert len(ours) == len(cosim.SCENARIOS) * len(cosim.CONTROLLERS)
    for rec in ours:
        assert list(rec) == ["scenario", "controller", "tuning", *cosim.METRIC_FIELDS,
                             "tail_err", "settled", "status"]
    for rec in ours:
        key = (str(rec["scenario"]), rec["controller"], rec["tuning"])
        assert key in theirs, f"harness study has no run {key}"
        h = theirs[key]
        for f in COMPARED:
            if isinstance(rec[f], (int, str, bool)):
                assert rec[f] == h[f], (key, f, rec[f], h[f])
            else:
                assert abs(rec[f] - h[f]) <= 1e-9, (key, f, rec[f], h[f])


def test_first_row_is_the_initial_state_and_time_is_k_h(fmu_dir, tmp_path):
    out = tmp_path / "run.csv"
    p = script("cosim.py", "--scenario", "1", "--controller", "pid", "--stop-time", "1",
               "--fmu-dir", str(fmu_dir), "--csv", str(out))
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 100
    assert [float(r["t"]) for r in rows] == [k * 0.01 for k in range(100)]
    first = rows[0]
    starts = {v.name: v.start for v in fmpy.read_model_description(str(fmu_dir / "Quadcopter.fmu")).modelVariables}
    for n in cosim.MEASUREMENT:
        assert float(first[n]) == float(starts[f"{n}0"]), n
    assert set(cosim.ROW_FIELDS) <= set(first)


def test_scenario_2_applies_the_north_east_gust(fmu_dir):
    r = cosim.run(2, "pid", stop_time=6.0, fmu_dir=fmu_dir)
    w = np.column_stack([r.rows["wind_used_x"], r.rows["wind_used_y"], r.rows["wind_used_z"]])
    speed = np.linalg.norm(w, axis=1)
    assert np.max(speed) == pytest.approx(25 / 3.6, rel=1e-3)
    k = int(np.argmax(speed))
    assert w[k, 0] == pytest.approx(w[k, 1]) and w[k, 0] < 0 and abs(w[k, 2]) < 1e-12
    assert np.all(speed[r.rows["t"] < 1.0 - 0.011] == 0.0)  # the gust starts at t0 = 1 s
    s1 = cosim.run(1, "pid", stop_time=1.0, fmu_dir=fmu_dir)
    assert np.all(s1.rows["wind_used_x"] == 0.0)


def test_param_is_applied_and_bad_params_are_readable_errors(fmu_dir):
    # A model mismatch reaches the controller and changes the run.
    a = cosim.run(1, "pid", stop_time=1.0, fmu_dir=fmu_dir)
    b = cosim.run(1, "pid", stop_time=1.0, fmu_dir=fmu_dir, params={"model_m": 0.55})
    assert ("QuadController", "model_m", 0.55) in b.assignments
    assert a.metrics["iae"] != b.metrics["iae"]
    # T_prev0 left at its start value stands for the model's hover (docs/fmu-interface.md,
    # "Tuning and overrides"), so a model mass set alone is also the thrust the vehicle is held by.
    assert b.hover_thrust == pytest.approx(0.55 * 9.81)
    e = cosim.run(1, "pid", stop_time=1.0, fmu_dir=fmu_dir, params={"model_m": 0.55, "T_prev0": 5.0})
    assert e.hover_thrust == 5.0
    d = cosim.run(1, "pid", stop_time=1.0, fmu_dir=fmu_dir, params={"m": 0.55, "T_prev0": 0.55 * 9.81})
    assert d.hover_thrust == pytest.approx(0.55 * 9.81)
    # Enumeration by item name, applied to the plant only.
    c = cosim.run(2, "pid", stop_time=0.5, fmu_dir=fmu_dir, params={"wind_model": "dryden", "wind_seed": "7"})
    assert ("Quadcopter", "wind_model", 4) in c.assignments
    assert ("Quadcopter", "wind_model", 3) not in c.assignments
    for args, msg in ((["--param", "no_such_thing=1"], "unknown parameter"),
                      (["--param", "wind_model=storm"], "wind_model"),
                      (["--param", "x=1"], "not a parameter"),
                      (["--param", "controller=pid"], "--controller"),
                      (["--param", "m=-1"], "Quadcopter")):
        p = script("cosim.py", "--scenario", "1", "--controller", "pid", "--stop-time", "0.1",
                   "--fmu-dir", str(fmu_dir), *args)
        assert p.returncode == 1, (args, p.stdout, p.stderr)
        assert msg in p.stderr, (args, p.stderr)
        assert "Traceback" not in p.stderr, p.stderr


def broken_copy(src: Path, dst: Path) -> None:
    """The FMU with its second variable renamed to the first one's name (a duplicate name)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                names = re.findall(r'<ScalarVariable\s[^>]*?name="([^"]+)"', text)
                assert len(names) >= 2
                first, second = names[0], names[1]
                text = text.replace(f'name="{second}"', f'name="{first}"', 1)
                data = text.encode("utf-8")
            zout.writestr(item, data)


def test_validate_exit_codes(fmu_dir, tmp_path):
    fmus = [str(fmu_dir / "QuadController.fmu"), str(fmu_dir / "Quadcopter.fmu")]
    p = script("validate.py", *fmus)
    assert p.returncode == 0, p.stdout + p.stderr
    assert p.stdout.count("no problems") == 2
    bad = tmp_path / "Quadcopter.fmu"
    broken_copy(fmu_dir / "Quadcopter.fmu", bad)
    p = script("validate.py", fmus[0], str(bad))
    assert p.returncode != 0
    assert "is not unique" in p.stdout, p.stdout
    assert f"{bad}: 1 problem" in p.stdout
    assert "Traceback" not in p.stderr


def test_compare_writes_every_figure(fmu_dir, tmp_path):
    out = tmp_path / "figs"
    p = script("compare.py", "--stop-time", "2", "--out", str(out), "--fmu-dir", str(fmu_dir))
    assert p.returncode == 0, p.stderr
    assert "0.0134" in p.stdout and "0.2688" in p.stdout and "61.0" in p.stdout
    expected = []
    for sc in cosim.SCENARIOS:
        expected += [f"s{sc}_fig3_path.png", f"s{sc}_position_error.png"]
        for c, tuning in compare.RUNS:
            label = compare.run_label(c, tuning)
            expected += [f"s{sc}_fig4_attitude_{label}.png", f"s{sc}_fig5_tau_prime_{label}.png"]
    # Per scenario: the path and the error figure, and two per run (every controller + mpc paper).
    assert len(expected) == len(cosim.SCENARIOS) * (2 + 2 * (len(cosim.CONTROLLERS) + 1))
    for name in expected:
        f = out / name
        assert f.is_file(), name
        data = f.read_bytes()
        assert len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n", name
    lines = (out / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == len(cosim.SCENARIOS) * (len(cosim.CONTROLLERS) + 1)
