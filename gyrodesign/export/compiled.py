"""An exported C library compiled by the system's C compiler and called through ctypes, with
the Python controller's step signature, so that the software-in-the-loop run puts the
generated code where the Python controller was (``simulation/sampled.py``)."""

from __future__ import annotations

import contextlib
import ctypes
import json
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..native import compiler
from .c_library import LIBRARY_FILES

__all__ = ["STRICT_FLAGS", "BuildFailed", "CompiledController", "build_library", "compiler",
           "host_bench", "host_test", "text_size"]

# The flags: C99, optimised, every warning an error.
STRICT_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror")


class BuildFailed(RuntimeError):
    """The generated library did not build, or its host test failed."""


def _run(command: list[str], folder: Path) -> None:
    done = subprocess.run(command, cwd=folder, capture_output=True, text=True)
    if done.returncode:
        said = (done.stderr or done.stdout).strip().splitlines()
        raise BuildFailed(f"'{' '.join(command)}' failed (exit {done.returncode})"
                          + (f": {said[0]}" if said else ""))


def build_library(folder: str | Path, flags=STRICT_FLAGS) -> dict[str, Path]:
    """Compile the exported library in ``folder``: the object file of ``gd_controller.c``
    (its size is the code size), a shared library of it for ctypes, and the host test
    program; returns their paths."""
    folder = Path(folder)
    cc = compiler()
    if cc is None:
        raise BuildFailed("no C compiler found (set CC, or install cc or gcc)")
    obj, shared, test = folder / "gd_controller.o", folder / "libgd_controller.so", \
        folder / "gd_test"
    _run([cc, *flags, "-c", "gd_controller.c", "-o", obj.name], folder)
    _run([cc, *flags, "-fPIC", "-shared", "gd_controller.c", "-o", shared.name, "-lm"], folder)
    _run([cc, *flags, "gd_test.c", "gd_controller.c", "-o", test.name, "-lm"], folder)
    return {"object": obj, "shared": shared, "test": test}


def text_size(obj: Path) -> int:
    """Bytes of code and constant data in an object file (its sections but symbols and
    debugging: the ``size`` tool's text + data), by reading the ELF section headers."""
    data = obj.read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 2:
        return len(data)
    shoff = int.from_bytes(data[0x28:0x30], "little")
    entsize, count = (int.from_bytes(data[o:o + 2], "little") for o in (0x3A, 0x3C))
    total = 0
    for k in range(count):
        header = data[shoff + k * entsize: shoff + (k + 1) * entsize]
        kind = int.from_bytes(header[4:8], "little")
        flags = int.from_bytes(header[8:16], "little")
        if kind in (1, 8) and flags & 0x2:       # PROGBITS / NOBITS, allocated
            total += int.from_bytes(header[32:40], "little")
    return total


class CompiledController:
    """``gd_step`` of a compiled library, called as ``DiscreteController.step`` is."""

    def __init__(self, folder: str | Path):
        folder = Path(folder)
        meta = json.loads((folder / "controller.json").read_text())
        self.measurements = tuple(meta["measurements"])
        fields = [("speed", ctypes.c_double), ("acceleration", ctypes.c_double)]
        fields += [(name, ctypes.c_double) for name in self.measurements]
        self._Measurements = type("gd_measurements", (ctypes.Structure,), {"_fields_": fields})
        self._State = type("gd_state", (ctypes.Structure,),
                           {"_fields_": [("estimate", ctypes.c_double * 10)]})
        self._Output = type("gd_output", (ctypes.Structure,),
                            {"_fields_": [("swing_torque", ctypes.c_double),
                                          ("swing_torque_command", ctypes.c_double)]})
        self._lib = ctypes.CDLL(str((folder / "libgd_controller.so").resolve()))
        self._lib.gd_step.restype = ctypes.c_int
        self._lib.gd_step.argtypes = [ctypes.POINTER(self._Measurements),
                                      ctypes.POINTER(self._State), ctypes.POINTER(self._Output)]
        self._m, self._s, self._o = self._Measurements(), self._State(), self._Output()

    def step(self, speed: float, acceleration: float, y, estimate):
        """(torque, command, estimate') from gd_step; a non-zero return is an error."""
        m, s, o = self._m, self._s, self._o
        m.speed, m.acceleration = speed, acceleration
        for name, value in zip(self.measurements, y):
            setattr(m, name, float(value))
        s.estimate[:] = [float(v) for v in estimate]
        code = self._lib.gd_step(ctypes.byref(m), ctypes.byref(s), ctypes.byref(o))
        if code:
            raise RuntimeError(f"gd_step returned {code}")
        return o.swing_torque, o.swing_torque_command, np.array(s.estimate[:])


@contextlib.contextmanager
def _host_build(folder: str | Path):
    """(scratch folder, build paths) of a copy of the exported library in ``folder`` built
    with ``STRICT_FLAGS`` (the folder itself is left as written), while inside."""
    folder = Path(folder)
    with tempfile.TemporaryDirectory(prefix="gyrodesign-build-") as scratch:
        scratch = Path(scratch)
        for name in LIBRARY_FILES:              # the library's files, nothing else of --out
            shutil.copy2(folder / name, scratch / name)
        yield scratch, build_library(scratch)


def _ns_per_call(scratch: Path, paths: dict, calls: int) -> float:
    timed = subprocess.run([str(paths["test"]), "--bench", str(calls)], cwd=scratch,
                           capture_output=True, text=True)
    return float(timed.stdout.split()[0])


def host_test(folder: str | Path, bench_calls: int = 0) -> dict:
    """Build a copy of the exported library in ``folder`` (``_host_build``) and run its host
    test: {"vectors": the test's line, "passed", "object_bytes", and with ``bench_calls``
    "ns_per_call"}."""
    with _host_build(folder) as (scratch, paths):
        done = subprocess.run([str(paths["test"]), "gd_test_vectors.csv"], cwd=scratch,
                              capture_output=True, text=True)
        out = {"vectors": done.stdout.strip() or done.stderr.strip(),
               "passed": done.returncode == 0, "object_bytes": text_size(paths["object"])}
        if bench_calls:
            out["ns_per_call"] = _ns_per_call(scratch, paths, bench_calls)
    return out


@contextlib.contextmanager
def host_bench(folder: str | Path, calls: int):
    """(object bytes, a callable timing ``calls`` steps of the host program: ns per call) of
    the library in ``folder`` built once (``_host_build``), while inside: a bench may time it
    again and again, in turn with something else."""
    with _host_build(folder) as (scratch, paths):
        yield text_size(paths["object"]), lambda: _ns_per_call(scratch, paths, calls)
