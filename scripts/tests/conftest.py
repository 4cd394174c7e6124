"""Shared fixtures. The FMU tests need target/fmu/QuadController.fmu and Quadcopter.fmu
(`cargo run --release -p harness -- package`; scripts/test packages them first). A missing FMU is
a test failure, not a skip; the pure-Python tests (test_metrics.py, test_pure.py) need no FMU.
QUAD_FMU_DIR=DIR points the FMU tests at another directory."""

import os
import sys
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[1]
REPO = SCRIPTS.parent
sys.path.insert(0, str(SCRIPTS))

PYTHON = sys.executable


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    d = Path(os.environ.get("QUAD_FMU_DIR", REPO / "target" / "fmu"))
    missing = [n for n in ("QuadController.fmu", "Quadcopter.fmu") if not (d / n).is_file()]
    if missing:
        pytest.fail(f"FMU(s) missing in {d}: {', '.join(missing)}. Build them first: "
                    f"`cargo run --release -p harness -- package` (scripts/test does this).", pytrace=False)
    return d


@pytest.fixture(scope="session")
def controller_fmu(fmu_dir) -> Path:
    return fmu_dir / "QuadController.fmu"


@pytest.fixture(scope="session")
def plant_fmu(fmu_dir) -> Path:
    return fmu_dir / "Quadcopter.fmu"
