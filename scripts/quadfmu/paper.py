"""The paper's printed figures and the study protocol, read from the project's one source of
them, fmu/model/data/paper.toml (the Rust crates turn the same file into constants).

docs/design.md §5-7 and docs/metrics.md say what each number means.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

#: The data file, relative to the repository root.
PAPER_TOML = Path(__file__).resolve().parents[2] / "fmu" / "model" / "data" / "paper.toml"

with PAPER_TOML.open("rb") as _f:
    DATA = tomllib.load(_f)

_DEG = math.pi / 180.0

#: Table 1 as the controller FMU's parameter names, in SI units and radians (a key ending in
#: `_deg` holds degrees), in the order of the Rust `Bounds` fields.
TABLE1 = {
    (k[: -len("_deg")] if k.endswith("_deg") else k): (v * _DEG if k.endswith("_deg") else v)
    for k, v in DATA["table1"].items()
}

#: Table 3: IAE per scenario number, and the compute time per control step (s).
PAPER_IAE = {i + 1: v for i, v in enumerate(DATA["table3"]["iae"])}
PAPER_STEP_TIME = DATA["table3"]["step_time"]

STUDY = DATA["study"]
#: Scenario length (s) and sample period (s).
DURATION = STUDY["duration"]
STEP = STUDY["step"]
#: Position error (m) beyond which a run counts as diverged.
DIVERGED_ERR = STUDY["diverged_error"]
#: A run has settled when its error stays below SETTLE_TOLERANCE (m) over the last SETTLE_WINDOW (s).
SETTLE_WINDOW = STUDY["settle_window"]
SETTLE_TOLERANCE = STUDY["settle_tolerance"]
#: The metrics of a run, in the order of the JSON lines.
METRIC_FIELDS = tuple(STUDY["metrics"])
