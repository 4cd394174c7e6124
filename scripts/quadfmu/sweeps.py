"""The sweep definition file, the sweeps' one random generator and the per-run CSV
(docs/sweeps.md), ported line by line from the Rust harness (harness/src/sweep/), so that
`harness sweep` and `scripts/sweep.py` draw the same conditions for the same seed and definition,
write the same columns, and reject a bad file with the same one line.

Needs no FMU: `sweep.py` couples the conditions with the FMUs.
"""

from __future__ import annotations

import csv
import io
import math
import os
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Optional

from . import paper

REPO = Path(__file__).resolve().parents[2]
#: The default definition, shared with `harness sweep`.
DEFAULT_DEFINITION = REPO / "harness" / "sweeps" / "default.toml"

#: The controller FMU's `controller` and `tuning` items (as harness/src/study.rs).
CONTROLLERS = ("mpc", "mpc_dob", "pid", "lqr", "se3")
TUNINGS = ("default", "paper", "tracking")
WIND_MODELS = ("none", "gust", "dryden")

#: The largest `runs`: each run owns a block of 2^32 generator outputs (docs/sweeps.md §3.1).
MAX_RUNS = 1 << 32
STEP = paper.STEP

_TOP_KEYS = ("runs", "seed", "controllers", "tuning", "stop_time", "wind", "mismatch")
_WIND_KEYS = ("models", "gust", "dryden")
_GUST_KEYS = ("speed", "direction")
_DRYDEN_KEYS = ("intensity", "seed")
_MISMATCH_KEYS = ("half_width", "parameters")

I32_MIN, I32_MAX = -(1 << 31), (1 << 31) - 1
U64_MAX = (1 << 64) - 1
I64_MAX = (1 << 63) - 1


class DefinitionError(ValueError):
    """A bad definition file or option; `str()` is the one line naming what is at fault."""


class ResumeError(ValueError):
    """An existing CSV that --resume cannot continue."""


# ----------------------------------------------------------------------------------------------
# The definition (docs/sweeps.md §2)

@dataclass(frozen=True)
class Definition:
    source: str
    runs: int
    seed: int
    controllers: tuple
    tuning: str
    stop_time: float
    models: tuple
    gust_speed: tuple
    gust_direction: tuple
    dryden_intensity: tuple
    dryden_seed: tuple
    half_width: float
    parameters: tuple = field(default=())


def _bad(at: str, msg: str) -> DefinitionError:
    return DefinitionError(f"{at}: {msg}")


def _type_name(v) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int):
        return "an integer"
    if isinstance(v, float):
        return "a float"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, dict):
        return "a table"
    return "a datetime"


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return _is_int(v) or isinstance(v, float)


class _Tab:
    """One table of the file, with the dotted path of its keys (as definition.rs)."""

    def __init__(self, file: str, path: str, t: dict):
        self.file, self.path, self.t = file, path, t

    def key(self, k: str) -> str:
        return f"{self.path}.{k}" if self.path else k

    def at(self, k: str) -> str:
        return f"{self.file}: {self.key(k)}"

    def check_keys(self, expected) -> None:
        unknown = sorted(k for k in self.t if k not in expected)
        if unknown:
            raise _bad(self.at(unknown[0]), f"unknown key (expected one of {', '.join(expected)})")
        for k in expected:
            if k not in self.t:
                raise _bad(self.at(k), "missing key")

    def expected(self, k: str, what: str) -> DefinitionError:
        return _bad(self.at(k), f"expected {what}, found {_type_name(self.t[k])}")

    def sub(self, k: str, path: str) -> "_Tab":
        v = self.t[k]
        if not isinstance(v, dict):
            raise self.expected(k, "a table")
        return _Tab(self.file, path, v)

    def int(self, k: str) -> int:
        v = self.t[k]
        if not _is_int(v):
            raise self.expected(k, "an integer")
        return v

    def float(self, k: str) -> float:
        v = self.t[k]
        if not _is_number(v):
            raise self.expected(k, "a number")
        return float(v)

    def string(self, k: str) -> str:
        v = self.t[k]
        if not isinstance(v, str):
            raise self.expected(k, "a string")
        return v

    def strings(self, k: str) -> list:
        v = self.t[k]
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise self.expected(k, "a list of strings")
        return v

    def _pair(self, k: str, what: str, ok) -> tuple:
        v = self.t[k]
        if not isinstance(v, list) or len(v) != 2 or not all(ok(x) for x in v):
            raise self.expected(k, what)
        return v[0], v[1]

    def float_range(self, k: str, minimum: Optional[float]) -> tuple:
        lo, hi = self._pair(k, "[low, high] (two numbers)", _is_number)
        lo, hi = float(lo), float(hi)
        _check_float_range(self.at(k), lo, hi, minimum)
        return lo, hi

    def int_range(self, k: str, minimum: int, maximum: int) -> tuple:
        lo, hi = self._pair(k, "[low, high] (two integers)", _is_int)
        if not (minimum <= lo <= hi <= maximum):
            raise _bad(self.at(k), f"[{lo}, {hi}] must satisfy {minimum} <= low <= high <= {maximum}")
        return lo, hi


def _check_float_range(at: str, lo: float, hi: float, minimum: Optional[float]) -> None:
    if math.isfinite(lo) and math.isfinite(hi) and lo <= hi and (minimum is None or minimum <= lo):
        return
    rule = f"{minimum!r} <= low <= high, both finite" if minimum is not None else "low <= high, both finite"
    raise _bad(at, f"[{lo!r}, {hi!r}] must satisfy {rule}")


def _check_runs(at: str, runs: int) -> int:
    if 1 <= runs <= MAX_RUNS:
        return runs
    raise _bad(at, f"{runs} is out of range (1 to {MAX_RUNS})")


def _check_names(at: str, what: str, names, known) -> tuple:
    if not names:
        raise _bad(at, "the list is empty")
    for i, n in enumerate(names):
        if n not in known:
            raise _bad(at, f"unknown {what} `{n}` (expected one of {', '.join(known)})")
        if n in names[:i]:
            raise _bad(at, f"`{n}` is listed twice")
    return tuple(names)


def _check_tuning(at: str, t: str) -> str:
    if t in TUNINGS:
        return t
    raise _bad(at, f"unknown tuning `{t}` (expected one of {', '.join(TUNINGS)})")


def _check_stop_time(at: str, s: float) -> float:
    if math.isfinite(s):
        steps = _round_half_away(s / STEP)
        if steps >= 1.0 and abs(steps * STEP - s) <= 1e-9 * max(s, 1.0):
            return s
    raise _bad(at, f"{s!r} s is not a positive whole number of {STEP!r} s steps")


def _round_half_away(x: float) -> float:
    """Rust's f64::round (half away from zero), not Python's round (half to even)."""
    return math.copysign(math.floor(abs(x) + 0.5), x) if abs(x) < 2.0 ** 52 else x


def _check_half_width(at: str, m: float) -> float:
    if 0.0 <= m < 1.0:
        return m
    raise _bad(at, f"{m!r} is out of range (0 <= m < 1)")


def _comma_list(s: str) -> list:
    return [x.strip() for x in s.split(",") if x.strip()]


def parse_definition(text: str, file: str) -> Definition:
    """Parses and checks the text of a definition; `file` names it in the errors."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _bad(file, f"TOML syntax error: {e}") from None
    top = _Tab(file, "", table)
    top.check_keys(_TOP_KEYS)
    runs = _check_runs(top.at("runs"), top.int("runs"))
    seed = top.int("seed")
    if not 0 <= seed <= I64_MAX:
        raise _bad(top.at("seed"), f"{seed} is out of range (0 to {I64_MAX})")
    controllers = _check_names(top.at("controllers"), "controller", top.strings("controllers"), CONTROLLERS)
    tuning = _check_tuning(top.at("tuning"), top.string("tuning"))
    stop_time = _check_stop_time(top.at("stop_time"), top.float("stop_time"))

    wind = top.sub("wind", "wind")
    wind.check_keys(_WIND_KEYS)
    models = _check_names(wind.at("models"), "wind model", wind.strings("models"), WIND_MODELS)
    gust = wind.sub("gust", "wind.gust")
    gust.check_keys(_GUST_KEYS)
    dryden = wind.sub("dryden", "wind.dryden")
    dryden.check_keys(_DRYDEN_KEYS)
    gust_speed = gust.float_range("speed", 0.0)
    gust_direction = gust.float_range("direction", None)
    dryden_intensity = dryden.float_range("intensity", 0.0)
    dryden_seed = dryden.int_range("seed", I32_MIN, I32_MAX)

    mm = top.sub("mismatch", "mismatch")
    mm.check_keys(_MISMATCH_KEYS)
    half_width = _check_half_width(mm.at("half_width"), mm.float("half_width"))
    names = mm.strings("parameters")
    for i, n in enumerate(names):
        if not n.startswith("model_") or n == "model_":
            raise _bad(mm.at("parameters"), f"`{n}` is not a model_* parameter of the controller")
        if n in names[:i]:
            raise _bad(mm.at("parameters"), f"`{n}` is listed twice")
    return Definition(source=file, runs=runs, seed=seed, controllers=controllers, tuning=tuning,
                      stop_time=stop_time, models=models, gust_speed=gust_speed,
                      gust_direction=gust_direction, dryden_intensity=dryden_intensity,
                      dryden_seed=dryden_seed, half_width=half_width, parameters=tuple(names))


def load_definition(path) -> Definition:
    label = str(path)
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise _bad(label, e.strerror or str(e)) from None
    return parse_definition(text, label)


def with_overrides(d: Definition, runs=None, seed=None, controllers=None, tuning=None, stop_time=None,
                   mismatch=None, wind=None) -> Definition:
    """The definition with the given options in place of the file's values (None keeps it),
    each checked by the file's rule and named by its option in an error (docs/sweeps.md §2.2)."""
    changes = {}
    if runs is not None:
        changes["runs"] = _check_runs("--runs", runs)
    if seed is not None:
        if not 0 <= seed <= U64_MAX:
            raise _bad("--seed", f"{seed} is out of range (0 to {U64_MAX})")
        changes["seed"] = seed
    if controllers is not None:
        changes["controllers"] = _check_names("--controllers", "controller", _comma_list(controllers), CONTROLLERS)
    if tuning is not None:
        changes["tuning"] = _check_tuning("--tuning", tuning)
    if stop_time is not None:
        changes["stop_time"] = _check_stop_time("--stop-time", float(stop_time))
    if mismatch is not None:
        changes["half_width"] = _check_half_width("--mismatch", float(mismatch))
    if wind is not None:
        changes["models"] = _check_names("--wind", "wind model", _comma_list(wind), WIND_MODELS)
    return replace(d, **changes)


# ----------------------------------------------------------------------------------------------
# The generator (docs/sweeps.md §3)

MASK = (1 << 64) - 1
GAMMA = 0x9E3779B97F4A7C15
RUN_STRIDE = 1 << 32
SLOT_WIND_MODEL, SLOT_DRYDEN_SEED, SLOT_DRYDEN_INTENSITY, SLOT_GUST_SPEED, SLOT_GUST_DIRECTION = range(5)
SLOT_MISMATCH = 5


def mix64(z: int) -> int:
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def splitmix64_at(seed: int, n: int) -> int:
    """Output number n (from 0) of SplitMix64 seeded with `seed`."""
    return mix64((seed + GAMMA * (n + 1)) & MASK)


def draw(seed: int, run: int, slot: int) -> int:
    return splitmix64_at(seed, (run * RUN_STRIDE + slot) & MASK)


def unit(x: int) -> float:
    """A double in [0, 1): the top 53 bits times 2^-53 (exact)."""
    return float(x >> 11) * (1.0 / (1 << 53))


def uniform(x: int, lo: float, hi: float) -> float:
    return lo + (hi - lo) * unit(x)


def integer(x: int, lo: int, hi: int) -> int:
    return lo + (((x >> 11) * (hi - lo + 1)) >> 53)


def index(x: int, n: int) -> int:
    return ((x >> 11) * n) >> 53


def condition_columns(d: Definition) -> list:
    return ["wind_model", "wind_seed", "wind_intensity", "wind_vmax", "wind_dir_deg"] + \
        [f"f_{p}" for p in d.parameters]


def conditions(d: Definition, run: int) -> dict:
    """The conditions of `run`: the condition columns by name, None where not applicable."""
    def dr(slot):
        return draw(d.seed, run, slot)

    model = d.models[index(dr(SLOT_WIND_MODEL), len(d.models))]
    c = {"run": run, "wind_model": model, "wind_seed": None, "wind_intensity": None,
         "wind_vmax": None, "wind_dir_deg": None}
    if model == "gust":
        c["wind_vmax"] = uniform(dr(SLOT_GUST_SPEED), *d.gust_speed)
        c["wind_dir_deg"] = uniform(dr(SLOT_GUST_DIRECTION), *d.gust_direction)
    elif model == "dryden":
        c["wind_seed"] = integer(dr(SLOT_DRYDEN_SEED), *d.dryden_seed)
        c["wind_intensity"] = uniform(dr(SLOT_DRYDEN_INTENSITY), *d.dryden_intensity)
    m = d.half_width
    for k, p in enumerate(d.parameters):
        c[f"f_{p}"] = 1.0 + uniform(dr(SLOT_MISMATCH + k), -m, m)
    return c


def all_conditions(d: Definition) -> list:
    return [conditions(d, i) for i in range(d.runs)]


def fmu_params(d: Definition, c: dict, nominal: dict) -> dict:
    """The FMU parameters of conditions `c` (docs/sweeps.md §3.4); `nominal` holds the start
    values of the scaled parameters."""
    p = {"wind_model": c["wind_model"]}
    if c["wind_model"] == "gust":
        a = c["wind_dir_deg"] * (math.pi / 180.0)
        p.update(wind_vmax=c["wind_vmax"], wind_dir_x=math.cos(a), wind_dir_y=math.sin(a), wind_dir_z=0.0)
    elif c["wind_model"] == "dryden":
        p.update(wind_seed=c["wind_seed"], wind_intensity=c["wind_intensity"])
    for name in d.parameters:
        p[name] = nominal[name] * c[f"f_{name}"]
    return p


# ----------------------------------------------------------------------------------------------
# The CSV (docs/sweeps.md §4, §5)

LEAD = ["run", "controller", "tuning", "stop_time"]
TAIL = ["diverged_at", "wall_time", "error"]


def header(d: Definition) -> list:
    return LEAD + condition_columns(d) + list(paper.METRIC_FIELDS) + TAIL


def cell(v) -> str:
    """A value as written into the CSV: floats by repr (the shortest decimal that reads back),
    None as an empty field."""
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _matches(expected, found: str) -> bool:
    if expected is None:
        return found == ""
    if isinstance(expected, float):
        try:
            return float(found) == expected
        except ValueError:
            return False
    if isinstance(expected, int):
        try:
            return int(found) == expected
        except ValueError:
            return False
    return found == expected


def row_fields(d: Definition, c: dict, controller: str, metrics: Optional[dict], diverged_at, wall_time: float,
               error: str) -> list:
    f = [str(c["run"]), controller, d.tuning, repr(float(d.stop_time))]
    f += [cell(c[k]) for k in condition_columns(d)]
    if metrics is not None and not error:
        f += [cell(metrics[k]) for k in paper.METRIC_FIELDS]
        f.append(cell(None if diverged_at is None else float(diverged_at)))
    else:
        f += [""] * (len(paper.METRIC_FIELDS) + 1)
    f.append(repr(float(wall_time)))
    # One line per record, so a torn last line is the only partial record.
    f.append(" ".join(error.splitlines()) if error else "")
    return f


def _writer(f):
    return csv.writer(f, lineterminator="\n")


class CsvSink:
    """Appends rows to the CSV, each flushed to the file as soon as it is written."""

    def __init__(self, path, head: list, keep: Optional[int] = None):
        self.path = Path(path)
        if keep is None:
            if self.path.parent != Path(""):
                self.path.parent.mkdir(parents=True, exist_ok=True)
            self.f = open(self.path, "w", newline="")
            _writer(self.f).writerow(head)
            self.f.flush()
        else:
            self.f = open(self.path, "r+", newline="")
            self.f.truncate(keep)
            self.f.seek(keep)

    def write(self, fields: list) -> None:
        buf = io.StringIO()
        _writer(buf).writerow(fields)
        self.f.write(buf.getvalue())
        self.f.flush()

    def close(self) -> None:
        self.f.close()


def rewrite(path, head: list, rows: list) -> None:
    """Writes rows after the header through a temporary file and a rename."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = _writer(f)
        w.writerow(head)
        w.writerows(rows)
    os.replace(tmp, path)


def read_existing(path, d: Definition, conds: list):
    """(rows, byte length of the whole records) of an existing CSV for --resume, or None if there
    is no file or it is empty; every row must belong to this sweep (as read_existing in
    harness/src/sweep/table.rs, with the same messages)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return None
    whole = data.rfind(b"\n") + 1
    if whole == 0:
        return None
    text = data[:whole].decode("utf-8")
    head = header(d)

    def at(line, msg):
        return ResumeError(f"{path}: line {line}: {msg} (cannot resume: remove the file or fix the options)")

    records = list(csv.reader(io.StringIO(text)))
    if not records:
        return None
    found = records[0]
    if found != head:
        i = next((i for i, (a, b) in enumerate(zip(found, head)) if a != b), min(len(found), len(head)))
        if i < len(found) and i < len(head):
            what = f"column {i + 1} is `{found[i]}`, this sweep's is `{head[i]}`"
        elif i < len(head):
            what = f"column {i + 1} (`{head[i]}`) is missing"
        else:
            what = f"column {i + 1} (`{found[i]}`) is not this sweep's"
        raise at(1, f"not this sweep's columns ({what}; mismatch.parameters must be the same)")
    cols = condition_columns(d)
    first_cond = len(LEAD)
    seen = {}
    rows = []
    # One line per record (errors are written on one line), so record k is on line k + 1.
    for line, rec in enumerate(records[1:], start=2):
        if len(rec) != len(head):
            raise at(line, f"{len(rec)} fields, expected {len(head)}")
        try:
            run = int(rec[0])
        except ValueError:
            run = -1
        if not 0 <= run < d.runs:
            raise at(line, f"run `{rec[0]}` is not one of this sweep's runs 0..{d.runs - 1}")
        if rec[1] not in d.controllers:
            raise at(line, f"controller `{rec[1]}` is not one of this sweep's ({', '.join(d.controllers)})")
        if rec[2] != d.tuning:
            raise at(line, f"tuning `{rec[2]}`, this sweep's is `{d.tuning}`")
        if not _matches(float(d.stop_time), rec[3]):
            raise at(line, f"stop_time {rec[3]}, this sweep's is {float(d.stop_time)!r}")
        c = conds[run]
        for k, name in enumerate(cols):
            if not _matches(c[name], rec[first_cond + k]):
                raise at(line, f"run {run} has {name} = `{rec[first_cond + k]}`, this sweep draws "
                               f"`{cell(c[name])}` (another seed or definition?)")
        key = (run, rec[1])
        if key in seen:
            raise at(line, f"run {run}, {rec[1]} is already on line {seen[key]}")
        seen[key] = line
        rows.append(rec)
    return rows, whole


def sort_rows(rows: list, d: Definition) -> list:
    order = {c: i for i, c in enumerate(d.controllers)}
    return sorted(rows, key=lambda r: (int(r[0]), order.get(r[1], len(order))))


# ----------------------------------------------------------------------------------------------
# The summary (docs/sweeps.md §6), the same text as harness sweep's

def _percentile(sorted_values: list, p: float) -> float:
    if not sorted_values:
        return math.nan
    rank = math.ceil(p / 100.0 * len(sorted_values))
    return sorted_values[min(max(rank, 1), len(sorted_values)) - 1]


def summary(rows: list, d: Definition) -> str:
    head = header(d)
    col = {n: i for i, n in enumerate(head)}
    title = (f"{'controller':<10} {'ok':>4} {'errors':>6} {'diverged':>8} {'IAE mean':>9} {'IAE p95':>9} "
             f"{'IAE worst':>9} {'viol mean':>9} {'viol p95':>8} {'viol worst':>10} {'T1 mean':>8} "
             f"{'T1 worst':>8} {'solver fails':>12}")
    lines = [title, "-" * len(title)]

    def num(r, name):
        try:
            return float(r[col[name]])
        except ValueError:
            return math.nan

    def mean(v):
        s = 0.0
        for x in v:
            s += x
        return s / len(v)

    for c in d.controllers:
        rs = [r for r in rows if r[1] == c]
        ok = [r for r in rs if not r[col["error"]]]
        errors = len(rs) - len(ok)
        diverged = sum(1 for r in ok if r[col["diverged_at"]])
        if not ok:
            lines.append(f"{c:<10} {0:>4} {errors:>6} {diverged:>8}   (no run with metrics)")
            continue

        def values(name):
            v = [num(r, name) for r in ok]
            return sorted(v), mean(v)

        iae, iae_mean = values("iae")
        vio, vio_mean = values("violations")
        t1, t1_mean = values("violations_paper")
        fails = 0.0
        for r in ok:
            fails += num(r, "solver_failures")
        lines.append(
            f"{c:<10} {len(ok):>4} {errors:>6} {diverged:>8} {iae_mean:>9.4f} {_percentile(iae, 95):>9.4f} "
            f"{iae[-1]:>9.4f} {vio_mean:>9.1f} {_percentile(vio, 95):>8.0f} {vio[-1]:>10.0f} "
            f"{t1_mean:>8.1f} {t1[-1]:>8.0f} {fails:>12.0f}")
    lines.append("ok: runs with metrics (diverged ones among them, their last error held: docs/metrics.md §7); "
                 "errors: runs that could not be evaluated (the CSV's error column).")
    lines.append("p95: nearest rank. viol: samples breaking the enforced bounds; T1: the printed Table 1.")
    return "\n".join(lines) + "\n"
