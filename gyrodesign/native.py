"""CasADi Functions as C code compiled by the system's C compiler, kept in a cache on disk.

Evaluating an expanded (SX) Function runs CasADi's virtual machine; its generated C code,
compiled, computes the same operations in the same order, to the same bits (checked:
``tests/test_native.py``), 10-13x faster for the OCPs' interval functions.  Compiling costs
seconds (the standstill OCP's interval Hessian, 1 MB of C, 14 s at -O1), so a compiled
Function is kept on disk under the hash of its C code, the compiler's identity and flags, and
CasADi's version: the same structure in a later process loads in milliseconds.

``GYRODESIGN_COMPILE`` chooses when: ``auto`` (the default) uses what the cache holds and
compiles a structure when it is solved a second time (``want_compiled``), ``always`` compiles
at once, ``never`` keeps to the interpreter.  Without a C compiler, or when a build fails
(a warning says why), the interpreted Function serves: the results are the same.
``GYRODESIGN_CACHE`` moves the cache (default ``$XDG_CACHE_HOME/gyrodesign``, else
``~/.cache/gyrodesign``).
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca

from .errors import ParameterError

__all__ = ["CACHE_VARIABLE", "FLAGS", "MODE_VARIABLE", "cache_folder", "cached", "compile_all",
           "compiler", "mode", "want_compiled"]

MODE_VARIABLE, CACHE_VARIABLE = "GYRODESIGN_COMPILE", "GYRODESIGN_CACHE"
MODES = ("auto", "always", "never")
# -O1: the interval functions 10-13x the interpreter's speed, compiled in 22 s together
# (-O2: 31 s, no faster; -O0: 5 s, only 3-4x).  No contraction into fused multiply-adds, so
# that the compiled code rounds as the interpreter does on every target.
FLAGS = ("-O1", "-ffp-contract=off", "-fPIC", "-shared")


def compiler() -> str | None:
    """The C compiler: $CC, else cc, gcc or clang on the PATH; None without one."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def mode() -> str:
    """``GYRODESIGN_COMPILE``, checked: auto, always or never (module doc)."""
    asked = os.environ.get(MODE_VARIABLE, "auto").strip().lower() or "auto"
    if asked not in MODES:
        raise ParameterError(f"{MODE_VARIABLE} = {os.environ[MODE_VARIABLE]!r}: must be one of "
                             + ", ".join(MODES))
    return asked


def want_compiled(solves: int) -> bool:
    """Whether a structure solved ``solves`` times in this process should be compiled now."""
    chosen = mode()
    return compiler() is not None and (chosen == "always" or (chosen == "auto" and solves >= 2))


def cache_folder() -> Path:
    """Where compiled Functions are kept (module doc)."""
    asked = os.environ.get(CACHE_VARIABLE)
    if asked:
        return Path(asked).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "gyrodesign"


@functools.lru_cache(maxsize=4)
def _identity(cc: str) -> str:
    """The compiler's path and the first line of its version, part of every key."""
    done = subprocess.run([cc, "--version"], capture_output=True, text=True)
    return f"{os.path.realpath(cc)} {(done.stdout or done.stderr).splitlines()[:1]}"


def _source(function: ca.Function, reverse: bool) -> str:
    """C code of ``function``; with ``reverse``, of its reverse derivative too (named as
    ``ca.external`` looks for it: an NLP solver differentiates the functions in f and g once,
    for the multipliers)."""
    generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    generator.add(function)
    if reverse:
        generator.add(function.reverse(1))
    return generator.dump()


def _library(function: ca.Function, cc: str, reverse: bool) -> tuple[Path, str]:
    """The cache file of ``function`` and its C source."""
    source = _source(function, reverse)
    key = hashlib.sha256("\0".join([source, _identity(cc), " ".join(FLAGS),
                                    ca.__version__]).encode()).hexdigest()[:32]
    return cache_folder() / f"{function.name()}-{key}.so", source


@functools.lru_cache(maxsize=64)
def _load(path: str, name: str) -> ca.Function:
    return ca.external(name, path)


def cached(function: ca.Function, reverse: bool = False) -> ca.Function | None:
    """The compiled ``function`` (with its reverse derivative: ``_source``) if the cache
    holds it (and a compiler exists, for the key), else None."""
    cc = compiler()
    if cc is None or mode() == "never":
        return None
    path, _ = _library(function, cc, reverse)
    if not path.is_file():
        return None
    try:
        return _load(str(path), function.name())
    except RuntimeError:            # a damaged file: compile_all builds it again
        path.unlink(missing_ok=True)
        return None


def _build(function: ca.Function, cc: str, reverse: bool) -> ca.Function:
    path, source = _library(function, cc, reverse)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=".build-") as folder:
        c_file, library = Path(folder) / f"{function.name()}.c", Path(folder) / path.name
        c_file.write_text(source)
        done = subprocess.run([cc, *FLAGS, str(c_file), "-o", str(library), "-lm"],
                              capture_output=True, text=True)
        if done.returncode:
            said = (done.stderr or done.stdout).strip().splitlines()
            raise RuntimeError(f"{cc} failed (exit {done.returncode})"
                               + (f": {said[0]}" if said else ""))
        os.replace(library, path)   # atomic: a reader sees no file or the whole library
    return _load(str(path), function.name())


def compile_all(functions: list[ca.Function], reverse: list[bool]) -> list[ca.Function]:
    """Each of ``functions`` compiled (with its reverse derivative where ``reverse`` says),
    from the cache or built into it, the builds in parallel on the cores; where no compiler
    exists or a build fails, the Function itself, with a warning that says why."""
    cc = compiler()
    if cc is None or mode() == "never":
        return list(functions)
    found = [cached(f, r) for f, r in zip(functions, reverse)]
    missing = [(f, r) for f, r, hit in zip(functions, reverse, found) if hit is None]

    def build(job):
        function, with_reverse = job
        try:
            return _build(function, cc, with_reverse)
        except (OSError, RuntimeError) as failure:
            warnings.warn(f"{function.name()} not compiled, interpreted instead: {failure}",
                          RuntimeWarning, stacklevel=3)
            return function

    with ThreadPoolExecutor(max(1, min(len(missing), os.cpu_count() or 1))) as pool:
        built = iter(list(pool.map(build, missing)))
    return [hit if hit is not None else next(built) for hit in found]
