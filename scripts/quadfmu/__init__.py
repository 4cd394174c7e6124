"""Shared helpers of the fmpy scripts: checked FMU access (`fmu`) and the study metrics (`metrics`)."""

from .fmu import CosimError, Slave, extracted, extraction_count, parse_value  # noqa: F401
from .metrics import PAPER_BOUNDS, Bounds, Samples, compute  # noqa: F401
