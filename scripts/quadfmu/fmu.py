"""A thin, checked layer over `fmpy.fmi2.FMU2Slave`.

Every FMI call goes through `Slave`, which turns fmpy's exceptions and non-OK statuses into a
`CosimError` naming the FMU, the call, the simulation time and the log lines the FMU emitted
during the call (captured by a logger callback), e.g.
`Quadcopter: doStep failed at t = 2.31 s: <log message>`.

FMUs are extracted once per process and FMU file (cache keyed by absolute path, mtime and size),
so a Dask worker that runs many tasks extracts each FMU once.
"""

from __future__ import annotations

import atexit
import ctypes
import itertools
import os
import shutil
import tempfile
import threading
import weakref
import zipfile
from dataclasses import dataclass
from typing import Iterable, Sequence

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Boolean,
    fmi2Integer,
    fmi2LastSuccessfulTime,
    fmi2Real,
    fmi2Terminated,
    fmi2ValueReference,
)
from fmpy.model_description import ModelDescription, ModelVariable

STATUS_LABELS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


class CosimError(Exception):
    """A failure of an FMU or of the co-simulation set-up, with a readable message.

    `partial` holds what was recorded before the failure, when there is something.
    """

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        self.partial = partial


class ParameterError(CosimError):
    """A parameter that no FMU has, or a value that does not fit its variable (same for every run)."""


# --------------------------------------------------------------------------------------------
# Extraction cache (one per process)

@dataclass(frozen=True)
class Extracted:
    path: str
    unzipdir: str
    md: ModelDescription


_CACHE: dict = {}
_CACHE_LOCK = threading.Lock()
_EXTRACTIONS = 0


def _cache_key(path: str):
    st = os.stat(path)
    return (os.path.abspath(path), st.st_mtime_ns, st.st_size)


def extracted(path: str) -> Extracted:
    """The extracted FMU at `path` (extracted and its modelDescription read once per process)."""
    global _EXTRACTIONS
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise CosimError(f"{path}: no such FMU file")
    key = _cache_key(path)
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None:
            return hit
        # A rebuilt FMU at the same path replaces the stale entry.
        for old in [k for k in _CACHE if k[0] == key[0]]:
            shutil.rmtree(_CACHE.pop(old).unzipdir, ignore_errors=True)
        try:
            md = fmpy.read_model_description(path, validate=False)
        except (zipfile.BadZipFile, KeyError) as e:
            raise CosimError(f"{path}: not a valid FMU (zip archive with a modelDescription.xml): {e}") from None
        except Exception as e:  # lxml and fmpy raise assorted types for a broken XML
            raise CosimError(f"{path}: cannot read modelDescription.xml: {e}") from None
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise CosimError(f"{path}: not an FMI 2.0 co-simulation FMU (fmiVersion {md.fmiVersion!r})")
        unzipdir = tempfile.mkdtemp(prefix="quadfmu-")
        try:
            fmpy.extract(path, unzipdir=unzipdir)
        except Exception as e:
            shutil.rmtree(unzipdir, ignore_errors=True)
            raise CosimError(f"{path}: extraction failed: {e}") from None
        ex = Extracted(os.path.abspath(path), unzipdir, md)
        _CACHE[key] = ex
        _EXTRACTIONS += 1
        return ex


def extraction_count() -> int:
    """How many FMUs this process has extracted (for the worker-reuse test)."""
    return _EXTRACTIONS


@atexit.register
def _cleanup() -> None:
    for ex in list(_CACHE.values()):
        shutil.rmtree(ex.unzipdir, ignore_errors=True)
    _CACHE.clear()


# --------------------------------------------------------------------------------------------
# Values of variables

def enumeration_items(var: ModelVariable) -> dict:
    """{item name: value} of an Enumeration variable's declared type (FMI 2: values from 1)."""
    t = var.declaredType
    if t is None:
        return {}
    return {it.name: int(it.value) for it in t.items}


def parse_value(var: ModelVariable, text: str):
    """A command-line string as a value of `var`'s type, or ValueError with a readable reason."""
    s = text.strip()
    if var.type == "Real":
        try:
            return float(s)
        except ValueError:
            raise ValueError(f"{var.name} is Real: {text!r} is not a number") from None
    if var.type == "Integer":
        try:
            return int(s, 10)
        except ValueError:
            raise ValueError(f"{var.name} is Integer: {text!r} is not an integer") from None
    if var.type == "Enumeration":
        items = enumeration_items(var)
        if s in items:
            return items[s]
        try:
            v = int(s, 10)
        except ValueError:
            names = ", ".join(f"{n} ({v})" for n, v in items.items())
            raise ValueError(f"{var.name} is an Enumeration: {text!r} is none of {names}") from None
        if items and v not in items.values():
            names = ", ".join(f"{n} ({v})" for n, v in items.items())
            raise ValueError(f"{var.name}: {v} is none of the items {names}")
        return v
    if var.type == "Boolean":
        low = s.lower()
        if low in ("true", "1"):
            return True
        if low in ("false", "0"):
            return False
        raise ValueError(f"{var.name} is Boolean: {text!r} is neither true nor false")
    if var.type == "String":
        return text
    raise ValueError(f"{var.name} has the unsupported type {var.type}")


def start_value(var: ModelVariable):
    """The start value of `var` as a Python value (None if it has none)."""
    if var.start is None:
        return None
    if var.type == "Real":
        return float(var.start)
    if var.type in ("Integer", "Enumeration"):
        return int(var.start)
    if var.type == "Boolean":
        return var.start in ("true", "1")
    return var.start


# --------------------------------------------------------------------------------------------
# Checked slave

# fmpy's native logger proxy (it formats the variadic message) keeps ONE Python logger for the
# whole process: the last one installed wins. So every instance installs the same function, and
# the messages are dispatched by the componentEnvironment the FMU passes back with each of them.
_LOG_TARGETS: dict = {}
_LOG_IDS = itertools.count(1)


def _dispatch_log(env, instance_name, status, category, message):
    try:
        ref = _LOG_TARGETS.get(env or 0)
        slave = ref() if ref is not None else None
        if slave is None:
            return
        label = STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else str(status)
        slave.log.append((label, (category or b"").decode("utf-8", "replace"),
                          (message or b"").decode("utf-8", "replace")))
    except Exception:  # an exception must never propagate into the FMU
        pass


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)


def _fmt_t(t) -> str:
    return "" if t is None else f" at t = {t:.10g} s"


class Slave:
    """One instance of a co-simulation FMU with checked calls and a captured log."""

    def __init__(self, path: str, instance_name: str | None = None):
        ex = extracted(path)
        self.path = ex.path
        self.md = ex.md
        self.name = instance_name or self.md.coSimulation.modelIdentifier
        self.variables = {v.name: v for v in self.md.modelVariables}
        #: (status label, category, message) of every log line, in order.
        self.log: list = []
        self._instantiated = False
        self._terminated = False

        self._log_id = next(_LOG_IDS)
        _LOG_TARGETS[self._log_id] = weakref.ref(self)
        cb = fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        cb.componentEnvironment = self._log_id
        try:
            # The native proxy formats the variadic message before it reaches Python.
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(cb))
        except Exception as e:
            raise CosimError(f"{self.name}: cannot install fmpy's logger proxy: {e}") from None
        self._callbacks = cb  # must outlive the instance: the FMU keeps a copy of its pointers
        try:
            self.fmu = FMU2Slave(
                guid=self.md.guid,
                unzipDirectory=ex.unzipdir,
                modelIdentifier=self.md.coSimulation.modelIdentifier,
                instanceName=self.name,
            )
        except Exception as e:
            raise CosimError(f"{self.name}: cannot load the FMU's binary from {self.path}: {e}") from None
        self.call("instantiate", None, self.fmu.instantiate, callbacks=cb)
        self._instantiated = True

    # -- errors -------------------------------------------------------------------------------

    def _error(self, what: str, t, exc: Exception | None, mark: int) -> CosimError:
        lines = self.log[mark:]
        bad = [m for (lvl, _c, m) in lines if lvl in ("Warning", "Discard", "Error", "Fatal")]
        text = "; ".join(bad or [m for (_l, _c, m) in lines])
        if not text:
            if isinstance(exc, FMICallException):
                text = f"{exc.function} returned {STATUS_LABELS[exc.status] if 0 <= exc.status < 6 else exc.status} (the FMU logged nothing)"
            elif exc is not None:
                text = str(exc)
        return CosimError(f"{self.name}: {what} failed{_fmt_t(t)}: {text}")

    def call(self, what: str, t, fn, *args, **kwargs):
        """Calls an fmpy function, turning any failure into a CosimError."""
        mark = len(self.log)
        try:
            return fn(*args, **kwargs)
        except CosimError:
            raise
        except Exception as e:
            raise self._error(what, t, e, mark) from None

    def _discard(self, t, mark: int) -> CosimError:
        """An early stop of doStep (fmi2Discard): report the last successful time."""
        extra = ""
        try:
            last = fmi2Real(0.0)
            term = fmi2Boolean(0)
            self.fmu.fmi2GetRealStatus(self.fmu.component, fmi2LastSuccessfulTime, ctypes.byref(last))
            self.fmu.fmi2GetBooleanStatus(self.fmu.component, fmi2Terminated, ctypes.byref(term))
            extra = f" (last successful time {last.value:.10g} s, terminated = {bool(term.value)})"
        except Exception:
            pass
        lines = [m for (_l, _c, m) in self.log[mark:]]
        text = "; ".join(lines) if lines else "the FMU logged nothing"
        return CosimError(f"{self.name}: doStep stopped early (Discard){_fmt_t(t)}{extra}: {text}")

    # -- variables ----------------------------------------------------------------------------

    def var(self, name: str) -> ModelVariable:
        try:
            return self.variables[name]
        except KeyError:
            raise CosimError(f"{self.name} has no variable {name!r} (see docs/fmu-interface.md)") from None

    def has(self, name: str) -> bool:
        return name in self.variables

    def reals(self, names: Sequence[str]) -> "RealPort":
        return RealPort(self, names)

    def integers(self, names: Sequence[str]) -> "IntegerPort":
        return IntegerPort(self, names)

    def set_value(self, name: str, value, t=None) -> None:
        v = self.var(name)
        vr = [v.valueReference]
        if v.type == "Real":
            self.call(f"setReal({name})", t, self.fmu.setReal, vr, [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            self.call(f"setInteger({name})", t, self.fmu.setInteger, vr, [int(value)])
        elif v.type == "Boolean":
            self.call(f"setBoolean({name})", t, self.fmu.setBoolean, vr, [bool(value)])
        elif v.type == "String":
            self.call(f"setString({name})", t, self.fmu.setString, vr, [str(value)])
        else:
            raise CosimError(f"{self.name}: cannot set {name} of type {v.type}")

    def get_value(self, name: str, t=None):
        v = self.var(name)
        vr = [v.valueReference]
        if v.type == "Real":
            return self.call(f"getReal({name})", t, self.fmu.getReal, vr)[0]
        if v.type in ("Integer", "Enumeration"):
            return self.call(f"getInteger({name})", t, self.fmu.getInteger, vr)[0]
        if v.type == "Boolean":
            return self.call(f"getBoolean({name})", t, self.fmu.getBoolean, vr)[0]
        if v.type == "String":
            return self.call(f"getString({name})", t, self.fmu.getString, vr)[0]
        raise CosimError(f"{self.name}: cannot get {name} of type {v.type}")

    # -- life cycle ---------------------------------------------------------------------------

    def setup_experiment(self, start: float, stop: float) -> None:
        self.call("setupExperiment", start, self.fmu.setupExperiment, startTime=start, stopTime=stop)

    def enter_initialization_mode(self) -> None:
        self.call("enterInitializationMode", None, self.fmu.enterInitializationMode)

    def exit_initialization_mode(self) -> None:
        self.call("exitInitializationMode", None, self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        mark = len(self.log)
        try:
            status = self.fmu.fmi2DoStep(self.fmu.component, t, h, 1)
        except FMICallException as e:
            if e.status == 2:
                raise self._discard(t, mark) from None
            raise self._error("doStep", t, e, mark) from None
        except Exception as e:
            raise self._error("doStep", t, e, mark) from None
        return status

    def close(self) -> None:
        """terminate + freeInstance, never raising (used on success and on error paths)."""
        if not self._instantiated:
            return
        self._instantiated = False
        try:
            if not self._terminated:
                self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        except Exception:
            pass
        _LOG_TARGETS.pop(self._log_id, None)

    def terminate(self) -> None:
        self.call("terminate", None, self.fmu.terminate)
        self._terminated = True

    def log_text(self) -> list:
        return [f"[{lvl}] {self.name}: {msg}" for (lvl, _c, msg) in self.log]


class RealPort:
    """Fast get/set of a fixed list of Real variables (preallocated ctypes arrays)."""

    def __init__(self, slave: Slave, names: Iterable[str]):
        self.slave = slave
        self.names = list(names)
        for n in self.names:
            if slave.var(n).type != "Real":
                raise CosimError(f"{slave.name}: {n} is {slave.var(n).type}, expected Real")
        n = len(self.names)
        self.vr = (fmi2ValueReference * n)(*[slave.var(x).valueReference for x in self.names])
        self.values = (fmi2Real * n)()
        self.n = n

    def get(self, t=None) -> list:
        s = self.slave
        mark = len(s.log)
        try:
            s.fmu.fmi2GetReal(s.fmu.component, self.vr, self.n, self.values)
        except Exception as e:
            raise s._error(f"getReal({', '.join(self.names)})", t, e, mark) from None
        return self.values[:]

    def set(self, values: Sequence[float], t=None) -> None:
        s = self.slave
        self.values[:] = values
        mark = len(s.log)
        try:
            s.fmu.fmi2SetReal(s.fmu.component, self.vr, self.n, self.values)
        except Exception as e:
            raise s._error(f"setReal({', '.join(self.names)})", t, e, mark) from None


class IntegerPort:
    def __init__(self, slave: Slave, names: Iterable[str]):
        self.slave = slave
        self.names = list(names)
        for n in self.names:
            if slave.var(n).type not in ("Integer", "Enumeration"):
                raise CosimError(f"{slave.name}: {n} is {slave.var(n).type}, expected Integer")
        n = len(self.names)
        self.vr = (fmi2ValueReference * n)(*[slave.var(x).valueReference for x in self.names])
        self.values = (fmi2Integer * n)()
        self.n = n

    def get(self, t=None) -> list:
        s = self.slave
        mark = len(s.log)
        try:
            s.fmu.fmi2GetInteger(s.fmu.component, self.vr, self.n, self.values)
        except Exception as e:
            raise s._error(f"getInteger({', '.join(self.names)})", t, e, mark) from None
        return self.values[:]
