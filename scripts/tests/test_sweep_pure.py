"""The sweep's generator, definition file and CSV in Python (docs/sweeps.md), without an FMU:
fixed known values (the same as the Rust unit tests in harness/src/sweep/), the error messages
of bad files and options, and the --resume checks on crafted CSVs."""

import json
import math

import pytest

from quadfmu import sweeps

DEFAULT_TEXT = sweeps.DEFAULT_DEFINITION.read_text()


def default() -> sweeps.Definition:
    return sweeps.load_definition(sweeps.DEFAULT_DEFINITION)


def test_splitmix64_matches_the_reference_outputs():
    # Vigna's splitmix64.c, seed 0 and seed 1234567 (as harness/src/sweep/generator.rs).
    seed0 = [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F, 0xF88BB8A8724C81EC, 0x1B39896A51A8749B]
    assert [sweeps.splitmix64_at(0, n) for n in range(5)] == seed0
    assert sweeps.splitmix64_at(1234567, 0) == 6457827717110365317
    assert sweeps.splitmix64_at(1234567, 1) == 3203168211198807973
    state = 42
    for n in range(100):  # random access equals the sequential generator
        state = (state + sweeps.GAMMA) & sweeps.MASK
        assert sweeps.splitmix64_at(42, n) == sweeps.mix64(state)


def test_run_blocks_and_slots():
    assert sweeps.draw(7, 0, 3) == sweeps.splitmix64_at(7, 3)
    assert sweeps.draw(7, 2, 5) == sweeps.splitmix64_at(7, 2 * 2**32 + 5)
    assert sweeps.draw(1, 0, 0) == 0x910A2DEC89025CC1
    assert sweeps.draw(1, 3, 4) == 0x15F3DEB07192D106


def test_conversions_are_exact():
    top = 2**64 - 1
    assert sweeps.unit(0) == 0.0
    assert sweeps.unit(top) == 1.0 - 2.0**-53
    assert sweeps.unit(1 << 63) == 0.5
    assert sweeps.uniform(1 << 63, 2.0, 10.0) == 6.0
    assert sweeps.uniform(top, -0.05, 0.05) == -0.05 + 0.1 * (1.0 - 2.0**-53)
    assert sweeps.integer(0, 1, 2147483647) == 1
    assert sweeps.integer(top, 1, 2147483647) == 2147483647
    assert sweeps.integer(1 << 63, -3, 3) == 0
    assert sweeps.integer(top, -2147483648, 2147483647) == 2147483647
    assert sweeps.index(0, 3) == 0 and sweeps.index(top, 3) == 2
    assert sweeps.index((1 << 63) - 1, 2) == 0 and sweeps.index(1 << 63, 2) == 1


#: The --list-conditions lines of runs 0..2 of the default definition (seed 1), pinned in
#: harness/src/sweep/mod.rs too.
PINNED = [
    '{"run":0,"wind_model":"dryden","wind_seed":1601554128,"wind_intensity":1.4637534419834952,"wind_vmax":null,"wind_dir_deg":null,"f_model_m":1.026289439191176,"f_model_Ixx":1.0377348686764174,"f_model_Iyy":1.0023067179850982,"f_model_Izz":0.9785508684396966,"f_model_KT":1.0293996605662306}',  # noqa: E501
    '{"run":1,"wind_model":"gust","wind_seed":null,"wind_intensity":null,"wind_vmax":4.034546053742682,"wind_dir_deg":35.668055428895286,"f_model_m":0.9668333036977819,"f_model_Ixx":1.0381714893319522,"f_model_Iyy":0.9900170832034156,"f_model_Izz":1.049464816943813,"f_model_KT":0.989862982508013}',  # noqa: E501
    '{"run":2,"wind_model":"gust","wind_seed":null,"wind_intensity":null,"wind_vmax":2.590827936275554,"wind_dir_deg":120.4872913123136,"f_model_m":0.9884909879626516,"f_model_Ixx":0.9601074486811628,"f_model_Iyy":0.9895486182014586,"f_model_Izz":0.99499092356223,"f_model_KT":1.0221017899016365}',  # noqa: E501
]


def test_default_conditions_of_seed_1_are_pinned():
    d = default()
    assert [json.dumps(sweeps.conditions(d, i), separators=(",", ":")) for i in range(3)] == PINNED


def test_draws_are_deterministic_prefix_stable_and_in_range():
    d = sweeps.with_overrides(default(), runs=200)
    a = sweeps.all_conditions(d)
    assert a == sweeps.all_conditions(d)
    assert sweeps.all_conditions(sweeps.with_overrides(d, runs=7)) == a[:7]
    assert sweeps.all_conditions(sweeps.with_overrides(d, seed=2)) != a
    kinds = {"gust": 0, "dryden": 0}
    for c in a:
        kinds[c["wind_model"]] += 1
        for p in d.parameters:
            assert 0.95 <= c[f"f_{p}"] <= 1.05
        if c["wind_model"] == "gust":
            assert 2.0 <= c["wind_vmax"] <= 10.0 and 0.0 <= c["wind_dir_deg"] <= 360.0
            assert c["wind_seed"] is None and c["wind_intensity"] is None
        else:
            assert 1 <= c["wind_seed"] <= 2**31 - 1 and 0.25 <= c["wind_intensity"] <= 1.5
            assert c["wind_vmax"] is None and c["wind_dir_deg"] is None
    assert kinds["gust"] > 70 and kinds["dryden"] > 70, kinds
    # Another wind list changes the model drawn, not the other draws.
    for x, y in zip(sweeps.all_conditions(sweeps.with_overrides(d, wind="dryden")), a):
        assert all(x[f"f_{p}"] == y[f"f_{p}"] for p in d.parameters)
        if y["wind_model"] == "dryden":
            assert x == y
    none = sweeps.all_conditions(sweeps.with_overrides(d, runs=3, wind="none"))
    assert all(c["wind_model"] == "none" and c["wind_vmax"] is None and c["wind_seed"] is None for c in none)


def test_fmu_parameters_scale_the_nominal_model_and_set_the_wind():
    d = default()
    nominal = {p: 1.0 + i for i, p in enumerate(d.parameters)}
    gust = dict(sweeps.conditions(d, 1))
    p = sweeps.fmu_params(d, gust, nominal)
    assert p["wind_model"] == "gust" and p["wind_vmax"] == gust["wind_vmax"] and p["wind_dir_z"] == 0.0
    a = gust["wind_dir_deg"] * (math.pi / 180.0)
    assert (p["wind_dir_x"], p["wind_dir_y"]) == (math.cos(a), math.sin(a))
    for name in d.parameters:
        assert p[name] == nominal[name] * gust[f"f_{name}"]
    dry = sweeps.fmu_params(d, sweeps.conditions(d, 0), nominal)
    assert dry["wind_model"] == "dryden" and dry["wind_seed"] == 1601554128 and "wind_vmax" not in dry


#: (text replaced in the default file, its replacement, the error): the same cases and the same
#: messages as every_bad_file_names_the_key_at_fault in harness/src/sweep/definition.rs.
BAD_FILES = [
    ("speed = [2.0, 10.0]", "sped = [2.0, 10.0]",
     "f.toml: wind.gust.sped: unknown key (expected one of speed, direction)"),
    ("speed = [2.0, 10.0]", "speed = [10.0, 2.0]",
     "f.toml: wind.gust.speed: [10.0, 2.0] must satisfy 0.0 <= low <= high, both finite"),
    ("speed = [2.0, 10.0]", "speed = [2.0]",
     "f.toml: wind.gust.speed: expected [low, high] (two numbers), found an array"),
    ("speed = [2.0, 10.0]", "", "f.toml: wind.gust.speed: missing key"),
    ("runs = 20", "runs = 0", "f.toml: runs: 0 is out of range (1 to 4294967296)"),
    ("runs = 20", 'runs = "many"', "f.toml: runs: expected an integer, found a string"),
    ('"lqr",', '"lqr", "foo",',
     "f.toml: controllers: unknown controller `foo` (expected one of mpc, mpc_dob, pid, lqr, se3)"),
    ("stop_time = 10.0", "stop_time = 2.005",
     "f.toml: stop_time: 2.005 s is not a positive whole number of 0.01 s steps"),
    ("half_width = 0.05", "half_width = 1.5", "f.toml: mismatch.half_width: 1.5 is out of range (0 <= m < 1)"),
    ("seed = [1, 2147483647]", "seed = [1, 2147483648]",
     "f.toml: wind.dryden.seed: [1, 2147483648] must satisfy -2147483648 <= low <= high <= 2147483647"),
    ('"model_KT"]', '"m"]', "f.toml: mismatch.parameters: `m` is not a model_* parameter of the controller"),
    ('models = ["gust", "dryden"]', 'models = ["gust", "storm"]',
     "f.toml: wind.models: unknown wind model `storm` (expected one of none, gust, dryden)"),
]


@pytest.mark.parametrize("old,new,message", BAD_FILES)
def test_every_bad_file_names_the_key_at_fault(old, new, message):
    assert old in DEFAULT_TEXT
    with pytest.raises(sweeps.DefinitionError) as e:
        sweeps.parse_definition(DEFAULT_TEXT.replace(old, new, 1), "f.toml")
    assert str(e.value) == message


def test_a_toml_syntax_error_is_one_line():
    with pytest.raises(sweeps.DefinitionError) as e:
        sweeps.parse_definition("runs = [", "f.toml")
    assert str(e.value).startswith("f.toml: TOML syntax error: ") and "\n" not in str(e.value)


def test_options_override_and_are_checked_by_name():
    d = sweeps.with_overrides(default(), runs=3, seed=2**64 - 1, controllers="pid, lqr", stop_time=2,
                              mismatch=0.1, wind="dryden")
    assert (d.runs, d.seed, d.stop_time, d.controllers, d.models, d.half_width) == \
        (3, 2**64 - 1, 2.0, ("pid", "lqr"), ("dryden",), 0.1)
    for kw, message in ((dict(controllers="pid,pid"), "--controllers: `pid` is listed twice"),
                        (dict(tuning="fast"), "--tuning: unknown tuning `fast` (expected one of default, paper, tracking)"),
                        (dict(seed=-1), "--seed: -1 is out of range (0 to 18446744073709551615)"),
                        (dict(wind=","), "--wind: the list is empty")):
        with pytest.raises(sweeps.DefinitionError) as e:
            sweeps.with_overrides(default(), **kw)
        assert str(e.value) == message


def small() -> sweeps.Definition:
    return sweeps.with_overrides(default(), runs=2, controllers="pid,lqr", stop_time=1.0)


def write_rows(path, d, pairs, torn: str = ""):
    """A CSV of this sweep with made-up metrics for `pairs`, optionally a torn last line."""
    conds = sweeps.all_conditions(d)
    metrics = {k: 0.5 for k in sweeps.paper.METRIC_FIELDS}
    metrics.update(violations=0, violations_paper=3, solver_failures=0)
    sink = sweeps.CsvSink(path, sweeps.header(d))
    for run, c in pairs:
        sink.write(sweeps.row_fields(d, conds[run], c, metrics, None, 0.25, ""))
    sink.close()
    if torn:
        with open(path, "a") as f:
            f.write(torn)
    return conds


def test_resume_reads_back_its_rows_and_drops_a_torn_line(tmp_path):
    d = small()
    p = tmp_path / "s.csv"
    conds = write_rows(p, d, [(0, "pid"), (1, "lqr")], torn="0,lqr,defa")
    rows, whole = sweeps.read_existing(p, d, conds)
    assert [(r[0], r[1]) for r in rows] == [("0", "pid"), ("1", "lqr")]
    assert p.read_bytes()[:whole].endswith(b"\n") and len(p.read_bytes()) == whole + len("0,lqr,defa")
    sink = sweeps.CsvSink(p, sweeps.header(d), keep=whole)
    sink.close()
    assert len(p.read_bytes()) == whole and p.read_bytes().endswith(b"\n")
    assert sweeps.read_existing(tmp_path / "absent.csv", d, conds) is None


@pytest.mark.parametrize("change,message", [
    (dict(seed=5), "line 2: run 0 has wind_model = `dryden`, this sweep draws `gust` (another seed or definition?)"),
    (dict(tuning="paper"), "line 2: tuning `default`, this sweep's is `paper`"),
    (dict(stop_time=2.0), "line 2: stop_time 1.0, this sweep's is 2.0"),
    (dict(controllers="lqr"), "line 2: controller `pid` is not one of this sweep's (lqr)"),
    (dict(runs=1), "line 3: run `1` is not one of this sweep's runs 0..0"),
])
def test_resume_refuses_rows_of_another_sweep(tmp_path, change, message):
    d = small()
    p = tmp_path / "s.csv"
    write_rows(p, d, [(0, "pid"), (1, "lqr")])
    other = sweeps.with_overrides(d, **change)
    with pytest.raises(sweeps.ResumeError) as e:
        sweeps.read_existing(p, other, sweeps.all_conditions(other))
    assert str(e.value) == f"{p}: {message} (cannot resume: remove the file or fix the options)"


def test_resume_refuses_other_columns_and_duplicates(tmp_path):
    d = small()
    p = tmp_path / "s.csv"
    conds = write_rows(p, d, [(0, "pid"), (0, "pid")])
    with pytest.raises(sweeps.ResumeError, match="line 3: run 0, pid is already on line 2"):
        sweeps.read_existing(p, d, conds)
    fewer = sweeps.replace(d, parameters=d.parameters[:4])
    with pytest.raises(sweeps.ResumeError, match="line 1: not this sweep's columns .column 14 is `f_model_KT`"):
        sweeps.read_existing(p, fewer, sweeps.all_conditions(fewer))


def test_summary_counts_errors_and_diverged_runs():
    d = small()
    conds = sweeps.all_conditions(d)
    m = {k: 1.0 for k in sweeps.paper.METRIC_FIELDS}
    m.update(violations=2, violations_paper=4, solver_failures=1, iae=0.25)
    rows = [sweeps.row_fields(d, conds[0], "pid", m, None, 0.1, ""),
            sweeps.row_fields(d, conds[1], "pid", dict(m, iae=0.75), 0.5, 0.1, ""),
            sweeps.row_fields(d, conds[0], "lqr", None, None, 0.1, "QuadController: failed\nat t = 0")]
    assert rows[2][-1] == "QuadController: failed at t = 0"
    text = sweeps.summary(rows, d).splitlines()
    assert text[2].split() == ["pid", "2", "0", "1", "0.5000", "0.7500", "0.7500", "2.0", "2", "2", "4.0", "4", "2"]
    assert text[3].split()[:4] == ["lqr", "0", "1", "0"]
