#!/usr/bin/env python3
"""Runs every scenario and controller through the FMUs (and mpc with the paper tuning), prints
the metrics beside the paper's Table 3 and saves the figures of the paper (Fig. 3-5) and a
position-error comparison as PNG files.

    compare.py [--out results/python] [--stop-time 10] [--fmu-dir DIR]

Figures, per scenario N:
  sN_fig3_path.png                 north-east path against the reference and the waypoints, altitude
  sN_fig4_attitude_<run>.png       phi, theta, psi against the flat references, phi*, theta*, bounds
  sN_fig5_tau_prime_<run>.png      tau' and its per-step change against the bounds
  sN_position_error.png            |xi_ref - xi| of every run
with <run> = mpc, mpc_dob, pid, lqr, mpc_paper.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cosim  # noqa: E402
from quadfmu.fmu import CosimError  # noqa: E402
from quadfmu.metrics import PAPER_BOUNDS, position_errors  # noqa: E402

#: Paper, Table 3 (MATLAB/YALMIP on an i7-3770): IAE per scenario and compute time per step.
from quadfmu.paper import PAPER_IAE, PAPER_STEP_TIME  # noqa: E402

PAPER_MS_PER_STEP = PAPER_STEP_TIME * 1e3
RAD2DEG = 180.0 / math.pi

RUNS = [(c, "default") for c in cosim.CONTROLLERS] + [("mpc", "paper")]


def run_label(controller: str, tuning: str) -> str:
    return controller if tuning == "default" else f"{controller}_{tuning}"


class Run:
    """A finished run, or the recorded part of a failed one."""

    def __init__(self, scenario, controller, tuning, result=None, error=None, partial=None):
        self.scenario, self.controller, self.tuning = scenario, controller, tuning
        self.result, self.error = result, error
        self.rows = result.rows if result is not None else partial
        self.label = run_label(controller, tuning)

    @property
    def ok(self) -> bool:
        return self.result is not None


def run_all(stop_time: float, fmu_dir=None, log=print) -> list:
    out = []
    for sc in cosim.SCENARIOS:
        for c, tuning in RUNS:
            try:
                r = cosim.run(sc, c, tuning=tuning, stop_time=stop_time, fmu_dir=fmu_dir)
                out.append(Run(sc, c, tuning, result=r))
                log(f"  scenario {sc} {run_label(c, tuning):<10} done in {r.wall_time:.1f} s", file=sys.stderr)
            except CosimError as e:
                out.append(Run(sc, c, tuning, error=str(e), partial=e.partial))
                log(f"  scenario {sc} {run_label(c, tuning):<10} FAILED: {e}", file=sys.stderr)
    return out


# ----------------------------------------------------------------------------------------------
# Table

def table(runs: list, stop_time: float) -> str:
    head = (f"{'scen':>4} {'run':<10} {'IAE':>9} {'paper':>7} {'RMSE mm':>8} {'max mm':>8} {'viol':>5} "
            f"{'viol T1':>7} {'worst':>8} {'effort':>9} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} "
            f"{'paper ms':>8} {'fails':>5}")
    lines = [head, "-" * len(head)]
    for r in runs:
        paper = f"{PAPER_IAE[r.scenario]:7.4f}"
        if not r.ok:
            lines.append(f"{r.scenario:>4} {r.label:<10} {'failed':>9} {paper}   {r.error}")
            continue
        m = r.result.metrics
        lines.append(
            f"{r.scenario:>4} {r.label:<10} {m['iae']:9.4f} {paper} {m['rmse'] * 1e3:8.2f} "
            f"{m['max_err'] * 1e3:8.2f} {m['violations']:5d} {m['violations_paper']:7d} "
            f"{m['worst_violation']:8.2e} {m['effort']:9.3e} {m['step_us_p50'] / 1e3:7.3f} "
            f"{m['step_us_p99'] / 1e3:7.3f} {m['step_us_max'] / 1e3:7.3f} {PAPER_MS_PER_STEP:8.1f} "
            f"{m['solver_failures']:5d}"
            + (f"  diverged at {r.result.diverged[0]:.2f} s: {r.result.diverged[1]}" if r.result.diverged else ""))
    lines.append("")
    lines.append("paper: Table 3 of the paper (its MPC; IAE over 10 s; 61 ms per control step in MATLAB/YALMIP "
                 "on an i7-3770). viol: samples breaking the run's enforced bounds; viol T1: the printed Table 1; "
                 "worst: largest relative excess of an enforced bound. Step times: the controller's step_time "
                 "output (nearest-rank p50/p99).")
    if abs(stop_time - 10.0) > 1e-12:
        lines.append(f"note: stop time {stop_time:g} s, so the IAE is not comparable with the paper's 10 s figure.")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# Figures

def _bound_lines(ax, value, style, label, color="k"):
    ax.axhline(value, color=color, ls=style, lw=0.8, label=label)
    ax.axhline(-value, color=color, ls=style, lw=0.8)


def fig_path(runs: list, path: Path) -> None:
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5))
    ref = next((r for r in runs if r.rows is not None and len(r.rows)), None)
    if ref is not None:
        rw = ref.rows
        ax1.plot(rw["y_ref"], rw["x_ref"], "k--", lw=1.5, label="reference")
        ax2.plot(rw["t"], rw["z_ref"], "k--", lw=1.5, label="reference")
        wp = ref.result.waypoints if ref.ok else np.zeros((0, 4))
        if len(wp):
            ax1.plot(wp[:, 1], wp[:, 0], "ko", ms=6, mfc="none", label="waypoints")
            ax2.plot(wp[:, 3], wp[:, 2], "ko", ms=6, mfc="none", label="waypoints")
    for r in runs:
        if r.rows is None or not len(r.rows):
            continue
        lab = r.label + ("" if r.ok else " (failed)") + (" (diverged)" if r.ok and r.result.diverged else "")
        ax1.plot(r.rows["y"], r.rows["x"], lw=1, label=lab)
        ax2.plot(r.rows["t"], r.rows["z"], lw=1, label=lab)
    if ref is not None:
        # Frame the reference: a diverged run (the paper tuning) leaves the frame instead of
        # shrinking every other path to a dot.
        def frame(*series, pad=0.25):
            lo = min(float(np.min(v)) for v in series)
            hi = max(float(np.max(v)) for v in series)
            m = max(pad, 0.15 * (hi - lo))
            return lo - m, hi + m
        ax1.set_xlim(*frame(rw["y_ref"]))
        ax1.set_ylim(*frame(rw["x_ref"]))
        ax2.set_ylim(*frame(rw["z_ref"]))
    ax1.set_xlabel("east y (m)")
    ax1.set_ylabel("north x (m)")
    ax1.set_title("path in the north-east plane")
    ax1.set_aspect("equal", adjustable="box")
    ax1.grid(True, alpha=0.3)
    ax1.legend(fontsize=8)
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("altitude z (m)")
    ax2.set_title("altitude")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8)
    fig.suptitle(f"Scenario {runs[0].scenario}: trajectory (paper Fig. 3)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_attitude(r: Run, path: Path) -> None:
    rw = r.rows
    t = rw["t"]
    b = r.result.bounds if r.ok else PAPER_BOUNDS
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    for ax, name, star, fref in ((axes[0], "phi", "phi_star", "phi_ref"), (axes[1], "theta", "theta_star", "theta_ref")):
        ax.plot(t, rw[name] * RAD2DEG, lw=1.2, label=f"{name} (measured)")
        ax.plot(t, rw[star] * RAD2DEG, lw=1, label=f"{name}* (planned, first)")
        ax.plot(t, rw[fref] * RAD2DEG, "k--", lw=1, label=f"{name}_ref (flat)")
        _bound_lines(ax, b.angle_att * RAD2DEG, ":", f"{name}* bound (enforced)", "tab:red")
        _bound_lines(ax, b.angle_tq * RAD2DEG, "-.", f"{name} bound (enforced)", "tab:purple")
        if abs(b.angle_att - PAPER_BOUNDS.angle_att) > 1e-12:
            _bound_lines(ax, PAPER_BOUNDS.angle_att * RAD2DEG, "--", f"{name}* bound (Table 1)", "gray")
        ax.set_ylabel(f"{name} (deg)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="upper right")
    axes[2].plot(t, rw["psi"] * RAD2DEG, lw=1.2, label="psi (measured)")
    axes[2].plot(t, rw["psi_ref"] * RAD2DEG, "k--", lw=1, label="psi_ref")
    axes[2].set_ylabel("psi (deg)")
    axes[2].set_xlabel("t (s)")
    axes[2].grid(True, alpha=0.3)
    axes[2].legend(fontsize=7, loc="upper right")
    status = "" if r.ok else " (failed run: recorded part)"
    fig.suptitle(f"Scenario {r.scenario}, {r.label}: attitude (paper Fig. 4){status}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_tau_prime(r: Run, path: Path) -> None:
    rw = r.rows
    t = rw["t"]
    b = r.result.bounds if r.ok else PAPER_BOUNDS
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), sharex=True)
    for j, axis in enumerate(("phi", "theta", "psi")):
        tp = rw[f"tau_prime_{axis}"]
        d = np.diff(np.concatenate([[0.0], tp]))  # previous tau' at rest = 0 before the first sample
        ax = axes[0, j]
        ax.plot(t, tp * RAD2DEG, lw=1, label=f"tau'_{axis}")
        _bound_lines(ax, b.taup * RAD2DEG, ":", "bound (enforced)", "tab:red")
        if abs(b.taup - PAPER_BOUNDS.taup) > 1e-12:
            _bound_lines(ax, PAPER_BOUNDS.taup * RAD2DEG, "--", "bound (Table 1)", "gray")
        ax.set_title(f"tau'_{axis}")
        ax.set_ylabel("deg/s^2")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        ax = axes[1, j]
        ax.plot(t, d * RAD2DEG, lw=1, label=f"per-step change")
        _bound_lines(ax, b.dtaup * RAD2DEG, ":", "bound (enforced)", "tab:red")
        if abs(b.dtaup - PAPER_BOUNDS.dtaup) > 1e-12:
            _bound_lines(ax, PAPER_BOUNDS.dtaup * RAD2DEG, "--", "bound (Table 1)", "gray")
        ax.set_ylabel("deg/s^2 per step")
        ax.set_xlabel("t (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    status = "" if r.ok else " (failed run: recorded part)"
    fig.suptitle(f"Scenario {r.scenario}, {r.label}: virtual input tau' (paper Fig. 5){status}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_error(runs: list, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(10, 5))
    for r in runs:
        if r.rows is None or not len(r.rows):
            continue
        rw = r.rows
        e = np.array(position_errors(np.column_stack([rw["x"], rw["y"], rw["z"]]),
                                     np.column_stack([rw["x_ref"], rw["y_ref"], rw["z_ref"]])))
        lab = r.label + (f" (IAE {r.result.metrics['iae']:.4f})" if r.ok else " (failed)")
        ax.semilogy(rw["t"], np.maximum(e, 1e-9), lw=1, label=lab)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|xi_ref - xi| (m)")
    ax.set_title(f"Scenario {runs[0].scenario}: position error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figures(runs: list, out: Path) -> list:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for sc in cosim.SCENARIOS:
        rs = [r for r in runs if r.scenario == sc]
        if not rs:
            continue
        p = out / f"s{sc}_fig3_path.png"
        fig_path(rs, p)
        written.append(p)
        for r in rs:
            if r.rows is None or not len(r.rows):
                continue
            for name, fn in (("fig4_attitude", fig_attitude), ("fig5_tau_prime", fig_tau_prime)):
                p = out / f"s{sc}_{name}_{r.label}.png"
                fn(r, p)
                written.append(p)
        p = out / f"s{sc}_position_error.png"
        fig_error(rs, p)
        written.append(p)
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Compare every controller with the paper's Table 3; save figures.")
    ap.add_argument("--out", default="results/python", help="figure directory (default results/python)")
    ap.add_argument("--stop-time", type=float, default=10.0, help="s (default 10)")
    ap.add_argument("--fmu-dir", default=None)
    a = ap.parse_args(argv)
    try:
        cosim.fmu_paths(a.fmu_dir)
    except CosimError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"running {len(cosim.SCENARIOS) * len(RUNS)} co-simulations of {a.stop_time:g} s ...", file=sys.stderr)
    runs = run_all(a.stop_time, a.fmu_dir)
    print(table(runs, a.stop_time))
    out = Path(a.out)
    written = figures(runs, out)
    with open(out / "metrics.jsonl", "w") as f:
        for r in runs:
            if r.ok:
                f.write(json.dumps(r.result.json_record()) + "\n")
            else:
                f.write(json.dumps({"scenario": r.scenario, "controller": r.controller, "tuning": r.tuning,
                                    "error": r.error}) + "\n")
    print(f"\n{len(written)} figures and metrics.jsonl written to {out}/")
    return 0 if all(r.ok for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
