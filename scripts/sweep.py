#!/usr/bin/env python3
"""Monte Carlo sweep through the FMUs: wind (Dryden seeds and intensities, gust speeds and
directions) and mismatch of the controller's model (model_m, model_Ixx, model_Iyy, model_Izz,
model_KT scaled by random factors), distributed with Dask.

    sweep.py --runs 40 --seed 1                       # embedded LocalCluster, 2 worker processes
    sweep.py --runs 40 --workers 4 --controllers mpc,mpc_dob
    sweep.py --runs 40 --scheduler tcp://host:8786    # an existing cluster (FMU paths must be visible to it)
    sweep.py --runs 8 --serial                        # the same runs in this process, without Dask

Run i draws its conditions from numpy's default_rng(seed), in order, a fixed number of draws per
run, so a sweep is reproducible and run i is the same for every --runs >= i. Every controller sees
the same conditions of run i (paired comparison). Each worker process extracts each FMU once and
reuses it for all its tasks (cache keyed by FMU path, mtime and size in quadfmu.fmu).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
import sys
import time
import zipfile
from pathlib import Path

import numpy as np

SCRIPTS = Path(__file__).resolve().parent
sys.path.insert(0, str(SCRIPTS))

import cosim  # noqa: E402
from quadfmu.fmu import CosimError, extracted, extraction_count, start_value  # noqa: E402
from quadfmu.metrics import METRIC_FIELDS, percentile  # noqa: E402

#: The controller's model parameters the mismatch scales.
MISMATCH_PARAMETERS = ("model_m", "model_Ixx", "model_Iyy", "model_Izz", "model_KT")
WIND_MODELS = ("gust", "dryden")
#: Peak gust speed range (m/s): up to the paper's 25 km/h.
GUST_VMAX = (0.0, 25.0 / 3.6)
#: Dryden horizontal sigma range (m/s).
DRYDEN_INTENSITY = (0.0, 1.5)

CONDITION_FIELDS = ["wind_model", "wind_seed", "wind_intensity", "wind_vmax", "wind_dir_x", "wind_dir_y"] + \
    [f"f_{p[len('model_'):]}" for p in MISMATCH_PARAMETERS]
CSV_FIELDS = ["run", "controller", "tuning"] + CONDITION_FIELDS + list(METRIC_FIELDS) + ["wall_time", "error"]


# ----------------------------------------------------------------------------------------------
# Conditions

def draw_conditions(n_runs: int, seed: int, winds=WIND_MODELS, mismatch: float = 0.05) -> list:
    """The conditions of runs 0..n_runs-1: a dict per run (9 draws per run, always in this order)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_runs):
        pick = rng.random()
        wind_seed = int(rng.integers(1, 2**31 - 1))
        intensity = float(rng.uniform(*DRYDEN_INTENSITY))
        vmax = float(rng.uniform(*GUST_VMAX))
        angle = float(rng.uniform(0.0, 2.0 * math.pi))  # direction the air moves toward
        factors = rng.uniform(1.0 - mismatch, 1.0 + mismatch, size=len(MISMATCH_PARAMETERS))
        wind = winds[min(int(pick * len(winds)), len(winds) - 1)]
        c = {"wind_model": wind}
        if wind == "dryden":
            c.update(wind_seed=wind_seed, wind_intensity=intensity)
        else:
            c.update(wind_vmax=vmax, wind_dir_x=math.cos(angle), wind_dir_y=math.sin(angle))
        for p, f in zip(MISMATCH_PARAMETERS, factors):
            c[f"f_{p[len('model_'):]}"] = float(f)
        out.append(c)
    return out


def nominal_model(fmu_dir=None) -> dict:
    """Start values of the mismatched controller parameters, from the controller's modelDescription."""
    ctrl_path, _ = cosim.fmu_paths(fmu_dir)
    md = extracted(str(ctrl_path)).md
    by_name = {v.name: v for v in md.modelVariables}
    out = {}
    for p in MISMATCH_PARAMETERS:
        if p not in by_name or by_name[p].start is None:
            raise CosimError(f"QuadController has no parameter {p} with a start value (docs/fmu-interface.md)")
        out[p] = float(start_value(by_name[p]))
    return out


def params_of(cond: dict, nominal: dict) -> dict:
    """FMU parameters of a run's conditions."""
    p = {k: cond[k] for k in ("wind_model", "wind_seed", "wind_intensity", "wind_vmax", "wind_dir_x", "wind_dir_y")
         if k in cond}
    for name in MISMATCH_PARAMETERS:
        p[name] = nominal[name] * cond[f"f_{name[len('model_'):]}"]
    return p


def task_specs(conds: list, controllers, tuning: str, stop_time: float, fmu_dir, nominal: dict) -> list:
    fmu_dir = str(Path(fmu_dir).resolve()) if fmu_dir is not None else str(cosim.DEFAULT_FMU_DIR)
    return [
        {"run": i, "controller": c, "tuning": tuning, "stop_time": stop_time, "fmu_dir": fmu_dir,
         "conditions": cond, "params": params_of(cond, nominal)}
        for i, cond in enumerate(conds) for c in controllers
    ]


# ----------------------------------------------------------------------------------------------
# One task (runs in a worker process)

def run_task(spec: dict) -> dict:
    """One co-simulation; a CosimError comes back as the record's `error`, not as an exception."""
    started = time.perf_counter()
    rec = {"run": spec["run"], "controller": spec["controller"], "tuning": spec["tuning"], **spec["conditions"]}
    try:
        # Scenario 2 is only the base: the wind model and its parameters come from the conditions.
        r = cosim.run(2, spec["controller"], params=spec["params"], tuning=spec["tuning"],
                      stop_time=spec["stop_time"], fmu_dir=spec["fmu_dir"])
        rec.update(r.metrics)
        rec["error"] = ""
    except CosimError as e:
        rec.update({k: math.nan for k in METRIC_FIELDS})
        rec["error"] = str(e)
    rec["wall_time"] = time.perf_counter() - started
    rec["pid"] = os.getpid()
    rec["extractions"] = extraction_count()
    return rec


# ----------------------------------------------------------------------------------------------
# Execution

class Progress:
    def __init__(self, total: int, stream=sys.stderr):
        self.total, self.done, self.stream = total, 0, stream
        self.started = time.perf_counter()
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.last = -1

    def step(self, n: int = 1) -> None:
        self.done += n
        pct = int(100 * self.done / max(self.total, 1))
        if not self.tty and pct // 10 == self.last // 10 and self.done != self.total:
            return  # a log file gets a line per 10 %
        self.last = pct
        width = 30
        fill = int(width * self.done / max(self.total, 1))
        line = f"[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} runs, {time.perf_counter() - self.started:.0f} s"
        self.stream.write(("\r" + line) if self.tty else (line + "\n"))
        if self.tty and self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def run_serial(specs: list, progress: bool = True) -> list:
    bar = Progress(len(specs)) if progress else None
    out = []
    for s in specs:
        out.append(run_task(s))
        if bar:
            bar.step()
    return out


def _package_zip() -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted((SCRIPTS / "quadfmu").glob("*.py")):
            z.write(p, f"quadfmu/{p.name}")
    return buf.getvalue()


def _upload_code(client) -> None:
    """Makes quadfmu, cosim and sweep importable on the workers of an external cluster."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        z = Path(d) / "quadfmu.zip"
        z.write_bytes(_package_zip())
        client.upload_file(str(z))
    client.upload_file(str(SCRIPTS / "cosim.py"))
    client.upload_file(str(SCRIPTS / "sweep.py"))


def run_dask(specs: list, workers: int = 2, scheduler: str | None = None, progress: bool = True) -> list:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        # Spawned worker processes inherit the environment: make scripts/ importable there.
        old = os.environ.get("PYTHONPATH")
        os.environ["PYTHONPATH"] = str(SCRIPTS) + (os.pathsep + old if old else "")
        try:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40)
        finally:
            if old is None:
                os.environ.pop("PYTHONPATH", None)
            else:
                os.environ["PYTHONPATH"] = old
        client = Client(cluster)
    else:
        client = Client(scheduler)
        _upload_code(client)
    try:
        futures = client.map(run_task, specs, pure=False)
        bar = Progress(len(specs)) if progress else None
        out = []
        for fut in as_completed(futures):
            try:
                out.append(fut.result())
            except Exception as e:  # a bug, not an FMU failure: keep going, report it in the record
                i = futures.index(fut)
                rec = {"run": specs[i]["run"], "controller": specs[i]["controller"],
                       "tuning": specs[i]["tuning"], **specs[i]["conditions"],
                       **{k: math.nan for k in METRIC_FIELDS},
                       "error": f"task failed: {type(e).__name__}: {e}", "wall_time": math.nan}
                out.append(rec)
            if bar:
                bar.step()
        return sorted(out, key=lambda r: (r["run"], specs_order(specs, r)))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def specs_order(specs: list, rec: dict) -> int:
    order = {}
    for s in specs:
        order.setdefault(s["controller"], len(order))
    return order[rec["controller"]]


# ----------------------------------------------------------------------------------------------
# Output

def write_csv(path, records: list) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in records:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items() if k in CSV_FIELDS})


def summary(records: list, controllers) -> str:
    head = (f"{'controller':<10} {'ok':>4} {'fail':>4} {'IAE mean':>9} {'IAE p95':>9} {'IAE worst':>9} "
            f"{'viol mean':>9} {'viol p95':>8} {'viol worst':>10} {'T1 mean':>8} {'T1 worst':>8} {'solver fails':>12}")
    lines = [head, "-" * len(head)]
    for c in controllers:
        rs = [r for r in records if r["controller"] == c]
        ok = [r for r in rs if not r["error"]]
        if not ok:
            lines.append(f"{c:<10} {0:>4} {len(rs):>4}   (no successful run)")
            continue
        iae = sorted(r["iae"] for r in ok)
        vio = sorted(r["violations"] for r in ok)
        vp = [r["violations_paper"] for r in ok]
        lines.append(
            f"{c:<10} {len(ok):>4} {len(rs) - len(ok):>4} {np.mean(iae):9.4f} {percentile(iae, 95):9.4f} "
            f"{iae[-1]:9.4f} {np.mean(vio):9.1f} {percentile(vio, 95):8.0f} {vio[-1]:10d} {np.mean(vp):8.1f} "
            f"{max(vp):8d} {sum(r['solver_failures'] for r in ok):12d}")
    lines.append("p95: nearest rank. viol: samples breaking the enforced bounds; T1: the printed Table 1.")
    fails = [r for r in records if r["error"]]
    for r in fails[:5]:
        lines.append(f"failed: run {r['run']} {r['controller']}: {r['error']}")
    if len(fails) > 5:
        lines.append(f"... and {len(fails) - 5} more failures (see the CSV's error column)")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Monte Carlo sweep over wind and model mismatch (Dask).")
    ap.add_argument("--runs", type=int, default=20, help="number of sampled conditions (default 20)")
    ap.add_argument("--seed", type=int, default=0, help="seed of numpy's default_rng (default 0)")
    ap.add_argument("--controllers", default=",".join(cosim.CONTROLLERS), help="comma-separated (default all)")
    ap.add_argument("--tuning", choices=cosim.TUNINGS, default="default")
    ap.add_argument("--wind", default="gust,dryden", help="wind models to draw from (default gust,dryden)")
    ap.add_argument("--mismatch", type=float, default=0.05,
                    help="model factors in [1-x, 1+x] (default 0.05: model_m beyond about +-8 %% puts hover "
                         "outside the default T bounds [4.5, 5.5] N and the controller refuses to start)")
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    ap.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="use an existing Dask cluster")
    ap.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    ap.add_argument("--out", default="results/sweep.csv", help="per-run CSV (default results/sweep.csv)")
    ap.add_argument("--fmu-dir", default=None)
    a = ap.parse_args(argv)

    controllers = [c.strip() for c in a.controllers.split(",") if c.strip()]
    bad = [c for c in controllers if c not in cosim.CONTROLLERS]
    winds = tuple(w.strip() for w in a.wind.split(",") if w.strip())
    bad_w = [w for w in winds if w not in WIND_MODELS]
    if bad or not controllers:
        print(f"error: --controllers: unknown {', '.join(bad) or '(none given)'}; "
              f"choose from {', '.join(cosim.CONTROLLERS)}", file=sys.stderr)
        return 1
    if bad_w or not winds:
        print(f"error: --wind: choose from {', '.join(WIND_MODELS)}", file=sys.stderr)
        return 1
    if a.runs < 1 or a.workers < 1 or not (0.0 <= a.mismatch < 1.0):
        print("error: --runs and --workers must be >= 1, --mismatch in [0, 1)", file=sys.stderr)
        return 1
    try:
        nominal = nominal_model(a.fmu_dir)
    except CosimError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    conds = draw_conditions(a.runs, a.seed, winds, a.mismatch)
    specs = task_specs(conds, controllers, a.tuning, a.stop_time, a.fmu_dir, nominal)
    where = "this process (--serial)" if a.serial else (a.scheduler or f"a LocalCluster of {a.workers} worker processes")
    print(f"{len(specs)} co-simulations ({a.runs} conditions x {len(controllers)} controllers) on {where}",
          file=sys.stderr)
    started = time.perf_counter()
    if a.serial:
        records = run_serial(specs)
    else:
        try:
            records = run_dask(specs, workers=a.workers, scheduler=a.scheduler)
        except OSError as e:
            print(f"error: cannot reach the Dask scheduler {a.scheduler}: {e}", file=sys.stderr)
            return 1
    write_csv(a.out, records)
    print(summary(records, controllers))
    print(f"\n{len(records)} runs in {time.perf_counter() - started:.1f} s; per-run metrics in {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
