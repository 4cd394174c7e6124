#!/usr/bin/env python3
"""Validates FMUs with fmpy (`fmpy.validation.validate_fmu`: the modelDescription.xml against the
FMI XSD, variable names, causality/variability/initial combinations, start values, units, model
structure) and checks that the archive holds a binary for its modelIdentifier.

    validate.py                      # every .fmu in target/fmu/
    validate.py A.fmu B.fmu

Prints the problems per FMU; exits 0 if there are none, 1 if any FMU has a problem or is
missing or unreadable, 2 if there is nothing to validate.
"""

from __future__ import annotations

import argparse
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DIR = REPO / "target" / "fmu"

#: Shared-library extension per FMI 2.0 platform folder.
BINARY_EXTENSIONS = {"linux64": ".so", "linux32": ".so", "win64": ".dll", "win32": ".dll",
                     "darwin64": ".dylib", "aarch64-linux": ".so"}


def _binary_problems(path: Path) -> list:
    """The archive must contain binaries/<platform>/<modelIdentifier>.<ext> for some platform."""
    import fmpy

    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception:
        return []  # fmpy's validation has already reported why the XML is unreadable
    if md.coSimulation is None:
        return ["the FMU declares no CoSimulation interface"]
    ident = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    found = [p for p, ext in BINARY_EXTENSIONS.items() if f"binaries/{p}/{ident}{ext}" in names]
    if not found:
        return [f"no binary for modelIdentifier {ident!r} (expected binaries/<platform>/{ident}.so|.dll|.dylib)"]
    return []


def validate(path) -> list:
    """The problems of one FMU (empty list: valid). Never raises for a bad file."""
    from fmpy.validation import validate_fmu

    path = Path(path)
    if not path.exists():
        return [f"file not found: {path}"]
    if not path.is_file():
        return [f"not a file: {path}"]
    if not zipfile.is_zipfile(path):
        return ["not a ZIP archive (an FMU is a ZIP file with a modelDescription.xml)"]
    try:
        with zipfile.ZipFile(path) as zf:
            if "modelDescription.xml" not in zf.namelist():
                return ["the archive has no modelDescription.xml at its root"]
            bad = zf.testzip()
            if bad is not None:
                return [f"corrupt archive member {bad!r} (CRC mismatch)"]
        problems = list(validate_fmu(str(path)))
    except Exception as e:  # zipfile/lxml errors on a damaged file
        return [f"cannot read the FMU: {type(e).__name__}: {e}"]
    return problems + _binary_problems(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Validate FMUs with fmpy.")
    ap.add_argument("fmus", nargs="*", help=f"FMU files (default: every .fmu in {DEFAULT_DIR})")
    a = ap.parse_args(argv)
    if a.fmus:
        fmus = [Path(f) for f in a.fmus]
    else:
        fmus = sorted(DEFAULT_DIR.glob("*.fmu"))
        if not fmus:
            print(f"error: no .fmu files in {DEFAULT_DIR} (build them with "
                  f"`cargo run --release -p harness -- package`)", file=sys.stderr)
            return 2
    n_bad = 0
    for f in fmus:
        problems = validate(f)
        if problems:
            n_bad += 1
            print(f"{f}: {len(problems)} problem{'s' if len(problems) != 1 else ''}")
            for p in problems:
                print(f"  - {p}")
        else:
            print(f"{f}: no problems")
    if n_bad:
        print(f"{n_bad} of {len(fmus)} FMU(s) failed validation", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
