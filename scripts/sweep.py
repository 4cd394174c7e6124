#!/usr/bin/env python3
"""Monte Carlo sweep through the FMUs with fmpy, distributed with Dask: the same sweep as
`harness sweep` (docs/sweeps.md). Both read the same definition file, draw the same conditions
for the same seed with the same generator, write the same CSV columns and take the same options.

    sweep.py                                          # harness/sweeps/default.toml, LocalCluster
    sweep.py --runs 40 --seed 1 --controllers mpc,mpc_dob
    sweep.py --definition my.toml --out results/my.csv
    sweep.py --resume                                 # complete an interrupted sweep
    sweep.py --list-conditions --runs 5               # the drawn conditions as JSON lines
    sweep.py --scheduler tcp://host:8786              # an existing cluster (FMU paths must be visible to it)
    sweep.py --serial                                 # in this process, without Dask

Each finished run is appended to the CSV at once (flushed). Ctrl-C stops dispatching: the runs in
flight finish (serial) or are dropped (Dask), the CSV keeps every finished run, and the exit status
is 130; a second Ctrl-C quits at once. --resume skips the (run, controller) pairs already in the
CSV. Each worker process extracts each FMU once and reuses it for all its tasks (cache keyed by
FMU path, mtime and size in quadfmu.fmu).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import signal
import sys
import time
import zipfile
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parent
sys.path.insert(0, str(SCRIPTS))

import cosim  # noqa: E402
from quadfmu import sweeps  # noqa: E402
from quadfmu.fmu import CosimError, extracted, extraction_count, start_value  # noqa: E402

#: Exit status of an interrupted sweep (128 + SIGINT), as `harness sweep`.
EXIT_INTERRUPTED = 130


# ----------------------------------------------------------------------------------------------
# Conditions -> tasks

def nominal_model(d: sweeps.Definition, fmu_dir=None) -> dict:
    """Start values of the scaled controller parameters, from the controller's modelDescription."""
    ctrl_path, _ = cosim.fmu_paths(fmu_dir)
    md = extracted(str(ctrl_path)).md
    by_name = {v.name: v for v in md.modelVariables}
    out = {}
    for p in d.parameters:
        v = by_name.get(p)
        if v is None or v.type != "Real" or v.start is None:
            raise sweeps.DefinitionError(f"{d.source}: mismatch.parameters: {md.modelName} has no Real "
                                         f"parameter `{p}` with a start value")
        out[p] = float(start_value(v))
    return out


def task_specs(d: sweeps.Definition, jobs: list, conds: list, fmu_dir, nominal: dict) -> list:
    """One task per (run, controller) pair of `jobs`, in that order."""
    fmu_dir = str(Path(fmu_dir).resolve()) if fmu_dir is not None else str(cosim.DEFAULT_FMU_DIR)
    return [{"definition": d, "run": run, "controller": c, "conditions": conds[run], "fmu_dir": fmu_dir,
             "params": sweeps.fmu_params(d, conds[run], nominal)} for run, c in jobs]


def run_task(spec: dict) -> dict:
    """One co-simulation; a CosimError comes back as the row's `error`, not as an exception."""
    started = time.perf_counter()
    d = spec["definition"]
    metrics, diverged_at, error = None, None, ""
    try:
        # Scenario 1 (no wind) is only the base: the wind and the model come from the conditions.
        r = cosim.run(1, spec["controller"], params=spec["params"], tuning=d.tuning,
                      stop_time=d.stop_time, fmu_dir=spec["fmu_dir"])
        metrics = r.metrics
        diverged_at = r.diverged[0] if r.diverged else None
    except CosimError as e:
        error = str(e) or type(e).__name__
    fields = sweeps.row_fields(d, spec["conditions"], spec["controller"], metrics, diverged_at,
                               time.perf_counter() - started, error)
    return {"run": spec["run"], "controller": spec["controller"], "fields": fields, "pid": os.getpid(),
            "extractions": extraction_count()}


# ----------------------------------------------------------------------------------------------
# Progress (docs/sweeps.md §6): n/N and an ETA, tqdm on a terminal, else a line per 10 %

class Progress:
    def __init__(self, total: int, kept: int, quiet: bool = False, stream=sys.stderr):
        self.total, self.done, self.kept, self.stream = total, kept, kept, stream
        self.started = time.perf_counter()
        self.quiet = quiet
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.bar = None
        self.last_tenth = None
        if quiet:
            return
        if self.tty:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=kept, unit="run", file=stream, desc="sweep",
                            dynamic_ncols=True, smoothing=0.1)
        else:
            self._line()

    def _line(self) -> None:
        tenth = 10 * self.done // max(self.total, 1)
        if tenth == self.last_tenth:
            return
        self.last_tenth = tenth
        elapsed = time.perf_counter() - self.started
        ran = self.done - self.kept
        eta = "?" if ran == 0 else f"{elapsed / ran * (self.total - self.done):.0f} s"
        self.stream.write(f"sweep.py: sweep {self.done}/{self.total} runs, {elapsed:.0f} s, eta {eta}\n")
        self.stream.flush()

    def step(self) -> None:
        self.done += 1
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.update(1)
        else:
            self._line()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


# ----------------------------------------------------------------------------------------------
# Execution

class Interrupt:
    """The first SIGINT sets `stop` (stop dispatching); the second raises KeyboardInterrupt."""

    def __init__(self, quiet: bool, what: str):
        self.stop = False
        self.quiet, self.what = quiet, what
        self.old = None

    def __enter__(self):
        self.old = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        if self.stop:
            raise KeyboardInterrupt
        self.stop = True
        if not self.quiet:
            print(f"sweep.py: interrupted: {self.what} (Ctrl-C again to quit at once)", file=sys.stderr, flush=True)

    def __exit__(self, *exc):
        signal.signal(signal.SIGINT, self.old)
        return False


def run_serial(specs: list, on_result, should_stop=lambda: False) -> None:
    for s in specs:
        if should_stop():
            return
        on_result(run_task(s))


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


def _leave_process_group() -> int:
    """Run on each worker of the embedded cluster: a Ctrl-C at the terminal then reaches only this
    script, which stops the workers itself (instead of every worker dying with a traceback)."""
    os.setpgrp()
    return os.getpid()


def run_dask(specs: list, on_result, should_stop=lambda: False, workers: int = 2, scheduler=None) -> None:
    """Runs the tasks on a Dask cluster and calls `on_result` with each as it completes. When
    `should_stop()` turns true, the tasks not yet completed are cancelled."""
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        # Spawned worker processes inherit the environment: make scripts/ importable there.
        old = os.environ.get("PYTHONPATH")
        os.environ["PYTHONPATH"] = str(SCRIPTS) + (os.pathsep + old if old else "")
        try:
            # Started with SIGINT ignored, so that a Ctrl-C during the start leaves them alone;
            # then each leaves the terminal's process group (_leave_process_group).
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
            finally:
                signal.signal(signal.SIGINT, previous)
        finally:
            if old is None:
                os.environ.pop("PYTHONPATH", None)
            else:
                os.environ["PYTHONPATH"] = old
        client = Client(cluster)
        client.run(_leave_process_group)
    else:
        client = Client(scheduler)
        _upload_code(client)
    try:
        futures = client.map(run_task, specs, pure=False)
        pending = set(futures)
        for fut in as_completed(futures):
            pending.discard(fut)
            try:
                rec = fut.result()
            except Exception as e:  # a bug, not an FMU failure: keep going, report it in the row
                s = specs[futures.index(fut)]
                fields = sweeps.row_fields(s["definition"], s["conditions"], s["controller"], None, None,
                                           float("nan"), f"task failed: {type(e).__name__}: {e}")
                rec = {"run": s["run"], "controller": s["controller"], "fields": fields}
            on_result(rec)
            if should_stop():
                break
        if pending:
            client.cancel(list(pending))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def execute(d: sweeps.Definition, out, resume: bool, runner, quiet: bool = False, fmu_dir=None,
            interrupt: Interrupt | None = None) -> dict:
    """Runs the sweep `d` into `out` (docs/sweeps.md §4, §5) with `runner(specs, on_result,
    should_stop)`; returns {rows, kept, ran, total, interrupted}."""
    conds = sweeps.all_conditions(d)
    head = sweeps.header(d)
    existing = sweeps.read_existing(out, d, conds) if resume else None
    nominal = nominal_model(d, fmu_dir)
    rows, keep = existing if existing is not None else ([], None)
    done = {(int(r[0]), r[1]) for r in rows}
    jobs = [(run, c) for run in range(d.runs) for c in d.controllers if (run, c) not in done]
    total = d.runs * len(d.controllers)
    kept = len(rows)
    sink = sweeps.CsvSink(out, head, keep=keep)
    bar = Progress(total, kept, quiet=quiet)
    ran = 0

    def on_result(rec):
        nonlocal ran
        sink.write(rec["fields"])
        rows.append(rec["fields"])
        ran += 1
        bar.step()

    try:
        runner(task_specs(d, jobs, conds, fmu_dir, nominal), on_result,
               (lambda: interrupt.stop) if interrupt is not None else (lambda: False))
    finally:
        sink.close()
        bar.close()
    interrupted = kept + ran < total
    rows = sweeps.sort_rows(rows, d)
    if not interrupted:
        sweeps.rewrite(out, head, rows)
    return {"rows": rows, "kept": kept, "ran": ran, "total": total, "interrupted": interrupted}


# ----------------------------------------------------------------------------------------------
# Command line

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Monte Carlo sweep over wind and model mismatch (docs/sweeps.md).")
    ap.add_argument("--definition", default=None, metavar="FILE",
                    help=f"the sweep definition (TOML, docs/sweeps.md §2; default {sweeps.DEFAULT_DEFINITION.relative_to(sweeps.REPO)}); "
                         "each option below overrides its value")
    ap.add_argument("--runs", type=int, default=None, metavar="N", help="number of drawn conditions")
    ap.add_argument("--seed", type=int, default=None, metavar="S", help="seed of the generator (docs/sweeps.md §3)")
    ap.add_argument("--controllers", default=None, metavar="LIST", help="comma-separated controllers")
    ap.add_argument("--tuning", default=None, help="default, paper or tracking")
    ap.add_argument("--stop-time", type=float, default=None, metavar="S", help="length of each run (s)")
    ap.add_argument("--mismatch", type=float, default=None, metavar="M",
                    help="half-width of the model-mismatch factors (mismatch.half_width)")
    ap.add_argument("--wind", default=None, metavar="LIST",
                    help="comma-separated wind models to draw from: none, gust, dryden (wind.models)")
    ap.add_argument("--workers", type=int, default=None, metavar="N",
                    help="LocalCluster worker processes (default: the number of cores)")
    ap.add_argument("--out", default="results/sweep.csv", metavar="FILE",
                    help="per-run CSV, one row appended as each run finishes (default results/sweep.csv)")
    ap.add_argument("--resume", action="store_true", help="keep the runs already in --out and run only the others")
    ap.add_argument("--list-conditions", action="store_true",
                    help="print the drawn conditions as JSON lines and exit (runs nothing, needs no FMU)")
    ap.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="use an existing Dask cluster")
    ap.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    ap.add_argument("--fmu-dir", default=None)
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress or notes (errors are still printed)")
    a = ap.parse_args(argv)

    def err(msg: str) -> int:
        print(f"sweep.py: error: {msg}", file=sys.stderr)
        return 1

    try:
        d = sweeps.load_definition(a.definition or sweeps.DEFAULT_DEFINITION)
        d = sweeps.with_overrides(d, runs=a.runs, seed=a.seed, controllers=a.controllers, tuning=a.tuning,
                                  stop_time=a.stop_time, mismatch=a.mismatch, wind=a.wind)
    except sweeps.DefinitionError as e:
        return err(str(e))
    if a.list_conditions:
        for c in sweeps.all_conditions(d):
            print(json.dumps(c, separators=(",", ":")))
        return 0
    workers = a.workers if a.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        return err(f"--workers: {workers} is out of range (at least 1)")
    try:
        cosim.fmu_paths(a.fmu_dir)
    except CosimError as e:
        return err(str(e))

    if a.serial:
        runner, where = run_serial, "this process (--serial)"
        stopping = "finishing the run in flight"
    else:
        def runner(specs, on_result, should_stop):
            run_dask(specs, on_result, should_stop, workers=workers, scheduler=a.scheduler)
        where = a.scheduler or f"a LocalCluster of {workers} worker processes"
        stopping = "keeping the next run to finish, cancelling the others"
    started = time.perf_counter()
    if not a.quiet:
        print(f"sweep.py: {d.runs} conditions x {len(d.controllers)} controllers on {where}"
              + (f", resuming {a.out}" if a.resume else ""), file=sys.stderr)
    try:
        with Interrupt(a.quiet, stopping) as interrupt:
            res = execute(d, a.out, a.resume, runner, quiet=a.quiet, fmu_dir=a.fmu_dir, interrupt=interrupt)
    except KeyboardInterrupt:
        print(f"sweep.py: interrupted: the finished runs are in {a.out}; run again with --resume to complete it",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except (sweeps.DefinitionError, sweeps.ResumeError, CosimError) as e:
        return err(str(e))
    except OSError as e:
        if a.scheduler is not None and not isinstance(e, FileNotFoundError):
            return err(f"cannot reach the Dask scheduler {a.scheduler}: {e}")
        return err(f"{getattr(e, 'filename', None) or a.out}: {e.strerror or e}")
    print(sweeps.summary(res["rows"], d), end="")
    if not a.quiet:
        print(f"sweep.py: {len(res['rows'])} of {res['total']} runs in {a.out} ({res['kept']} kept, "
              f"{res['ran']} run now in {time.perf_counter() - started:.1f} s on {where})", file=sys.stderr)
    if res["interrupted"]:
        print(f"sweep.py: interrupted: {len(res['rows'])} of {res['total']} runs are in {a.out}; "
              "run again with --resume to complete it", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


if __name__ == "__main__":
    sys.exit(main())
