"""The two sweeps against each other and against Ctrl-C (docs/sweeps.md): `harness sweep` and
`scripts/sweep.py` draw the same conditions for the same seed and definition, give the same
metrics (to 1e-9) in the same CSV columns, reject a bad file with the same line, and both keep
every finished run on SIGINT and complete it with --resume without repeating a run."""

import csv
import json
import math
import os
import signal
import subprocess
import time
from collections import Counter
from pathlib import Path

import pytest

import sweep
from conftest import PYTHON, REPO, SCRIPTS
from quadfmu import sweeps

#: Columns that depend on the machine, not on the run.
VOLATILE = {"step_us_p50", "step_us_p99", "step_us_max", "wall_time"}


@pytest.fixture(scope="session")
def harness_bin() -> Path:
    """The release `harness` binary, built once from the repository."""
    p = subprocess.run(["cargo", "build", "--release", "-q", "-p", "harness"], cwd=REPO, capture_output=True,
                       text=True, timeout=1800)
    assert p.returncode == 0, f"cargo build -p harness failed:\n{p.stderr[-3000:]}"
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return (target if target.is_absolute() else REPO / target) / "release" / "harness"


def py_sweep(*args, timeout=1800):
    return subprocess.run([PYTHON, str(SCRIPTS / "sweep.py"), *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


def rs_sweep(harness_bin, *args, timeout=1800):
    return subprocess.run([str(harness_bin), "sweep", *args], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO)


def read_csv(path) -> tuple:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


@pytest.mark.parametrize("options", [
    ["--runs", "300"],
    ["--runs", "200", "--seed", "18446744073709551615", "--wind", "none,gust,dryden", "--mismatch", "0.3"],
    ["--runs", "100", "--seed", "0", "--wind", "dryden"],
])
def test_rust_and_python_draw_the_same_conditions(harness_bin, options):
    p = rs_sweep(harness_bin, "--list-conditions", *options)
    assert p.returncode == 0, p.stderr
    theirs = [json.loads(x) for x in p.stdout.splitlines()]
    q = py_sweep("--list-conditions", *options)
    assert q.returncode == 0, q.stderr
    ours = [json.loads(x) for x in q.stdout.splitlines()]
    d = sweeps.load_definition(sweeps.DEFAULT_DEFINITION)
    kw = dict(zip((o.lstrip("-").replace("-", "_") for o in options[::2]), options[1::2]))
    d = sweeps.with_overrides(d, runs=int(kw["runs"]), seed=int(kw["seed"]) if "seed" in kw else None,
                              wind=kw.get("wind"), mismatch=float(kw["mismatch"]) if "mismatch" in kw else None)
    assert len(theirs) == d.runs
    # Exactly: every float read back from both is the same double, every key in the same order.
    assert theirs == ours == sweeps.all_conditions(d)
    assert [list(x) for x in theirs] == [list(x) for x in ours]


@pytest.mark.parametrize("old,new,message", [
    ("speed = [2.0, 10.0]", "sped = [2.0, 10.0]", "wind.gust.sped: unknown key (expected one of speed, direction)"),
    ("intensity = [0.25, 1.5]", "intensity = [1.5, 0.25]",
     "wind.dryden.intensity: [1.5, 0.25] must satisfy 0.0 <= low <= high, both finite"),
    ('"se3"]', '"se4"]', "controllers: unknown controller `se4` (expected one of mpc, mpc_dob, pid, lqr, se3)"),
    ("half_width = 0.05", 'half_width = "5 %"', "mismatch.half_width: expected a number, found a string"),
    ("[wind.dryden]", "[wind.dryden]\nsigma = 1", "wind.dryden.sigma: unknown key (expected one of intensity, seed)"),
])
def test_a_bad_definition_is_the_same_line_in_both(harness_bin, tmp_path, old, new, message):
    text = sweeps.DEFAULT_DEFINITION.read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    p = rs_sweep(harness_bin, "--list-conditions", "--definition", str(bad))
    q = py_sweep("--list-conditions", "--definition", str(bad))
    assert p.returncode == q.returncode == 1, (p.stderr, q.stderr)
    assert p.stderr == f"harness: error: {bad}: {message}\n"
    assert q.stderr == f"sweep.py: error: {bad}: {message}\n"
    assert "Traceback" not in q.stderr


def test_harness_and_python_sweeps_give_the_same_csv(harness_bin, fmu_dir, tmp_path):
    common = ["--runs", "3", "--controllers", "pid,lqr", "--stop-time", "2", "--fmu-dir", str(fmu_dir)]
    rs, py = tmp_path / "rs.csv", tmp_path / "py.csv"
    p = rs_sweep(harness_bin, *common, "--out", str(rs), "--quiet")
    assert p.returncode == 0, p.stderr
    q = py_sweep(*common, "--out", str(py), "--serial", "--quiet")
    assert q.returncode == 0, q.stderr
    head_r, rows_r = read_csv(rs)
    head_p, rows_p = read_csv(py)
    assert head_r == head_p
    assert [(r[0], r[1]) for r in rows_r] == [(str(i), c) for i in range(3) for c in ("pid", "lqr")]
    assert [(r[0], r[1]) for r in rows_p] == [(r[0], r[1]) for r in rows_r]
    ints = {"run", "violations", "violations_paper", "solver_failures", "wind_seed"}
    metrics = set(sweeps.paper.METRIC_FIELDS)
    n_cond = 0
    for a, b in zip(rows_r, rows_p):
        for name, x, y in zip(head_r, a, b):
            if name in VOLATILE:
                continue
            if name in metrics and name not in ints:
                assert abs(float(x) - float(y)) <= 1e-9, (a[:2], name, x, y)
            elif x and y and name not in ints and name not in ("controller", "tuning", "wind_model", "error"):
                assert float(x) == float(y), (a[:2], name, x, y)  # conditions, exactly
                n_cond += 1
            else:
                assert x == y, (a[:2], name, x, y)
        assert a[head_r.index("error")] == ""
    assert n_cond >= 6 * (2 + 5)
    # The same summary text: the same rows, the same arithmetic, the same format.
    assert p.stdout == q.stdout


def test_dask_cluster_equals_serial(fmu_dir):
    d = sweeps.with_overrides(sweeps.load_definition(sweeps.DEFAULT_DEFINITION), runs=6, controllers="mpc",
                              stop_time=2.0)
    conds = sweeps.all_conditions(d)
    nominal = sweep.nominal_model(d, fmu_dir)
    jobs = [(i, "mpc") for i in range(d.runs)]
    specs = sweep.task_specs(d, jobs, conds, fmu_dir, nominal)
    distributed, serial = [], []
    sweep.run_dask(specs, distributed.append, workers=2)
    sweep.run_serial(specs, serial.append)
    assert len(distributed) == len(serial) == 6
    head = sweeps.header(d)
    keep = [i for i, n in enumerate(head) if n not in VOLATILE]
    by_run = {r["run"]: r for r in distributed}
    for s in serial:
        a, b = by_run[s["run"]]["fields"], s["fields"]
        assert a[head.index("error")] == "" and b[head.index("error")] == ""
        assert [a[i] for i in keep] == [b[i] for i in keep]
    assert {r["fields"][head.index("wind_model")] for r in serial} == {"gust", "dryden"}
    # Two worker processes, each extracting the two FMUs once and reusing them for every task.
    pids = Counter(r["pid"] for r in distributed)
    assert len(pids) <= 2 and sum(pids.values()) == 6
    assert all(r["extractions"] == 2 for r in distributed)
    # The draws matter: different conditions give different results.
    assert len({r["fields"][head.index("iae")] for r in serial}) == 6


RUNS, CONTROLLERS = 30, ("pid", "lqr")


def interrupt_after(args: list, out: Path, rows: int, timeout: float = 600) -> subprocess.CompletedProcess:
    """Starts a sweep in its own process group, waits for `rows` finished runs in `out`, then sends
    SIGINT to the whole group (a Ctrl-C at a terminal) and waits for the sweep to exit."""
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                         start_new_session=True)
    started = time.monotonic()
    try:
        while True:
            n = out.read_text().count("\n") - 1 if out.exists() else 0
            if n >= rows:
                break
            assert p.poll() is None, f"the sweep ended before it was interrupted: {p.stderr.read()}"
            assert time.monotonic() - started < timeout, f"fewer than {rows} runs in {timeout} s"
            time.sleep(0.01)
        os.killpg(p.pid, signal.SIGINT)
        stdout, stderr = p.communicate(timeout=timeout)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    return subprocess.CompletedProcess(args, p.returncode, stdout, stderr)


def check_interrupted_then_resumed(interrupted, first, resumed, final, head):
    assert interrupted.returncode == 130, interrupted.stderr
    assert "Traceback" not in interrupted.stderr, interrupted.stderr
    assert "--resume" in interrupted.stderr
    n, total = len(first), RUNS * len(CONTROLLERS)
    assert 3 <= n < total
    assert len({(r[0], r[1]) for r in first}) == n, "a pair twice in the interrupted CSV"
    assert all(len(r) == len(head) for r in first)
    assert resumed.returncode == 0, resumed.stderr
    assert [(r[0], r[1]) for r in final] == [(str(i), c) for i in range(RUNS) for c in CONTROLLERS]
    # The runs finished before the interrupt are kept verbatim (wall times among them): none ran again.
    kept = {tuple(r) for r in final}
    assert all(tuple(r) in kept for r in first)
    assert f"{n} kept, {total - n} run now" in resumed.stderr, resumed.stderr


@pytest.mark.parametrize("mode", ["serial", "dask"])
def test_sigint_keeps_the_finished_runs_and_resume_completes_them(harness_bin, fmu_dir, tmp_path, mode):
    out = tmp_path / "sweep.csv"
    common = ["--runs", str(RUNS), "--controllers", ",".join(CONTROLLERS), "--stop-time", "1",
              "--fmu-dir", str(fmu_dir), "--out", str(out)]
    extra = ["--serial"] if mode == "serial" else ["--workers", "2"]
    interrupted = interrupt_after([PYTHON, str(SCRIPTS / "sweep.py"), *common, *extra], out, rows=3)
    head, first = read_csv(out)
    assert head == sweeps.header(sweeps.with_overrides(sweeps.load_definition(sweeps.DEFAULT_DEFINITION),
                                                       controllers="pid,lqr"))
    if mode == "serial":
        # The other implementation completes it: the same file, the same rules.
        resumed = rs_sweep(harness_bin, *common, "--resume", "--workers", "2")
    else:
        resumed = py_sweep(*common, "--resume", "--serial")
    head2, final = read_csv(out)
    assert head2 == head
    check_interrupted_then_resumed(interrupted, first, resumed, final, head)


def test_sigint_to_harness_sweep_then_python_resume(harness_bin, fmu_dir, tmp_path):
    out = tmp_path / "sweep.csv"
    common = ["--runs", str(RUNS), "--controllers", ",".join(CONTROLLERS), "--stop-time", "1",
              "--fmu-dir", str(fmu_dir), "--out", str(out)]
    interrupted = interrupt_after([str(harness_bin), "sweep", *common, "--workers", "2"], out, rows=3)
    head, first = read_csv(out)
    resumed = py_sweep(*common, "--resume", "--serial")
    _, final = read_csv(out)
    check_interrupted_then_resumed(interrupted, first, resumed, final, head)
    # Completed, the CSV has metrics for every run.
    assert all(r[head.index("error")] == "" and math.isfinite(float(r[head.index("iae")])) for r in final)
