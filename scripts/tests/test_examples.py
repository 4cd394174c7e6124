"""The user examples run as a user runs them, and give the study's figure:
- scripts/examples/closed_loop.py (a plain `python` process, no project import) flies scenario 2
  with mpc_dob through both FMUs with fmpy; its IAE equals
  `harness study --scenario 2 --controller mpc_dob --json` to 1e-9 and it writes the PNG;
- the closed-loop example of each packaged FMU's documentation/index.html, run as printed
  there next to the two FMUs, gives the same IAE to 1e-9; the usage part of the page cites no
  project document (the FMU does not ship them)."""

import html
import re
import subprocess
import zipfile

import pytest

from conftest import PYTHON, SCRIPTS
from test_fmus import cargo_json


@pytest.fixture(scope="module")
def study_iae(fmu_dir):
    runs = cargo_json("-p", "harness", "--", "study", "--scenario", "2", "--controller", "mpc_dob",
                      "--json", "--fmu-dir", str(fmu_dir))
    assert len(runs) == 1 and runs[0]["controller"] == "mpc_dob" and runs[0]["scenario"] == "paper_2"
    return runs[0]["iae"]


def test_closed_loop_example_equals_harness_study(fmu_dir, tmp_path, study_iae):
    png = tmp_path / "closed_loop.png"
    p = subprocess.run([PYTHON, str(SCRIPTS / "examples" / "closed_loop.py"), "--fmu-dir", str(fmu_dir),
                        "--out", str(png)], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    m = re.search(r"IAE = (\S+) m s", p.stdout)
    assert m, p.stdout
    assert abs(float(m.group(1)) - study_iae) <= 1e-9, (m.group(1), study_iae)
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 10_000


def test_closed_loop_example_is_self_contained():
    text = (SCRIPTS / "examples" / "closed_loop.py").read_text()
    imports = set(re.findall(r"^(?:from|import) (\w+)", text, flags=re.M))
    assert imports <= {"argparse", "shutil", "pathlib", "matplotlib", "numpy", "fmpy"}, imports
    assert len(text.splitlines()) <= 120
    assert "quadfmu" not in text and "sys.path" not in text


@pytest.mark.parametrize("name", ["QuadController.fmu", "Quadcopter.fmu"])
def test_documentation_example_runs_and_equals_harness_study(fmu_dir, tmp_path, study_iae, name):
    with zipfile.ZipFile(fmu_dir / name) as z:
        page = z.read("documentation/index.html").decode()
    usage = page[page.index("<h2>Usage</h2>"):page.index("<h2>Sampling semantics</h2>")]
    assert "docs/" not in usage and ".md" not in usage, "the FMU ships no project document"
    code = html.unescape(re.search(r"<pre>(.*?)</pre>", usage, flags=re.S).group(1))
    assert "FMU2Slave" in code and "doStep" in code
    script = tmp_path / "example.py"
    script.write_text(code)
    p = subprocess.run([PYTHON, str(script)], capture_output=True, text=True, timeout=600, cwd=fmu_dir)
    assert p.returncode == 0, p.stderr[-3000:]
    m = re.search(r"^IAE (\S+)$", p.stdout, flags=re.M)
    assert m, p.stdout
    assert abs(float(m.group(1)) - study_iae) <= 1e-9, (m.group(1), study_iae)
