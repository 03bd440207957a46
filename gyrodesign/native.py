"""CasADi Functions compiled to machine code by the system's C compiler, kept on disk.

An expanded (SX) Function runs in CasADi's virtual machine; compiled (CasADi's ``jit``) it
computes the same operations in the same order, to the same bits (checked:
``tests/test_native.py``), 10-13x faster for the OCPs' interval functions and 5-10x for a
simulation's integrator and outputs.  Compiling costs seconds (the standstill OCP's interval
Hessian, 43 000 instructions, 14 s at -O1), so a compiled Function is saved in a folder of the
cache beside its library and linked to it (``jit_serialize = "link"``), under the hash of what
it was made from, the compiler's identity and flags, and CasADi's version: the same structure
in a later process loads in milliseconds, compiling nothing.

``GYRODESIGN_COMPILE`` says when (``Tier``): ``auto`` (the default) uses what the cache holds
and compiles a structure once the interpreter has spent on it the time compiling it would
take (so it never costs more than twice the better choice in hindsight), ``always`` compiles
at once, ``never`` keeps to the interpreter.  Without a C compiler, or when a build fails (a
warning says why), the interpreted Function serves: the results are the same.
``GYRODESIGN_CACHE`` moves the cache (default ``$XDG_CACHE_HOME/gyrodesign``, else
``~/.cache/gyrodesign``).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable

import casadi as ca

from .errors import ParameterError

__all__ = ["CACHE_VARIABLE", "FLAGS", "MODE_VARIABLE", "Recipe", "Tier", "cache_folder",
           "compiled", "compiler", "forget_loaded", "mode"]

MODE_VARIABLE, CACHE_VARIABLE = "GYRODESIGN_COMPILE", "GYRODESIGN_CACHE"
MODES = ("auto", "always", "never")
# -O1: the OCP's interval functions 10-13x the interpreter's speed, compiled in 22 s together
# (-O2: 31 s, no faster; -O0: 5 s, only 3-4x).  No contraction into fused multiply-adds, so
# that the compiled code rounds as the interpreter does on every target.
FLAGS = ("-O1", "-ffp-contract=off")
# s per SX instruction, compiling at FLAGS on this project's 2-core machine (the standstill
# OCP's interval functions: 0.15-0.33 ms; the larger bound, so that a compilation is not
# started before it has paid)
COMPILE_S_PER_INSTRUCTION = 3.3e-4
SUFFIX = ".casadi"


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


def jit_options(cc: str, folder: Path) -> dict:
    """CasADi's options for a Function compiled by ``cc`` into ``folder``, and saved with a
    link to its library there (loading it compiles nothing and unpacks nothing)."""
    # derivatives interpreted: they would inherit the jit and compile in every process that
    # differentiates (an NLP solver does, once, for its multipliers: 3 s at each start)
    return {"jit": True, "compiler": "shell", "jit_serialize": "link",
            # the C source beside the library (CasADi writes it on every load too, and
            # removes it when the Function goes; a nested one's copy in the working folder
            # ``_build`` removes)
            "jit_name": "source",
            "jit_options": {"compiler": cc, "linker": cc, "flags": list(FLAGS),
                            "directory": str(folder) + os.sep, "cleanup": False},
            "der_options": {"jit": False}}


class Recipe:
    """How to make one compiled Function: ``make(options)`` builds it with CasADi's options
    (``jit_options``), ``made_from()`` gives what it is made from (the bytes of its key,
    computed only when the cache is looked in) and ``instructions`` the SX instructions to
    compile (the estimate of its cost)."""

    def __init__(self, name: str, make: Callable[[dict], ca.Function],
                 made_from: Callable[[], bytes], instructions: int):
        self.name, self.make, self.made_from, self.instructions = \
            name, make, made_from, instructions

    @classmethod
    def of(cls, function: ca.Function) -> "Recipe | None":
        """An expanded Function, compiled as it is (None for another kind: an MX Function
        with a root-finder, say, stays interpreted)."""
        if not function.is_a("SXFunction"):
            return None
        def make(options):
            inputs = function.sx_in()
            return ca.Function(function.name(), inputs, function.call(inputs),
                               function.name_in(), function.name_out(), options)
        return cls(function.name(), make, lambda: function.serialize().encode(),
                   function.n_instructions())

    @functools.cached_property
    def _digest(self) -> bytes:
        return hashlib.sha256(self.made_from()).digest()

    def path(self, cc: str) -> Path:
        """The saved Function, in its folder beside its compiled library."""
        key = hashlib.sha256(b"\0".join([self._digest, _identity(cc).encode(),
                                         " ".join(FLAGS).encode(), ca.__version__.encode()]))
        return cache_folder() / f"{self.name}-{key.hexdigest()[:32]}" / f"function{SUFFIX}"


@functools.lru_cache(maxsize=64)
def _load(path: str) -> ca.Function:
    return ca.Function.load(path)


def forget_loaded() -> None:
    """Drop the compiled Functions loaded from the cache (``gyrodesign bench`` frees its
    scratch cache's before removing it: a Function freed later looks for its files)."""
    _load.cache_clear()


def _cached(recipe: Recipe, cc: str) -> ca.Function | None:
    path = recipe.path(cc)
    if not path.is_file():
        return None
    try:
        return _load(str(path))
    except RuntimeError:            # a damaged file: built again
        path.unlink(missing_ok=True)
        return None


def _build(recipe: Recipe, cc: str) -> ca.Function:
    """Compile ``recipe`` into its folder of the cache, and save it there last (atomically:
    a reader finds no Function or one whose library is in place)."""
    path = recipe.path(cc)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, saved = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        built = recipe.make(jit_options(cc, path.parent))
        built.save(saved)
        _remove_working_copies(path.parent)
        os.replace(saved, path)
        return _load(str(path))
    finally:
        Path(saved).unlink(missing_ok=True)
        for leftover in path.parent.glob("*.o"):
            leftover.unlink(missing_ok=True)         # the library is what is linked


def _remove_working_copies(folder: Path) -> None:
    """An integrator hands the jit options on to its DAE, whose C source CasADi writes into
    the working folder under the name of an empty placeholder it made in ``folder``: remove
    each working-folder file of such a name that CasADi generated (nothing else)."""
    for placeholder in folder.glob("*.c"):
        copy = Path(placeholder.name)
        with contextlib.suppress(OSError):
            with copy.open("rb") as handle:
                generated = handle.read(len(_BANNER)) == _BANNER
            if generated:
                copy.unlink()


_BANNER = b"/* This file was automatically generated by CasADi"


def compiled(recipes: list[Recipe], build: bool) -> list[ca.Function] | None:
    """The compiled Functions of ``recipes`` from the cache, the missing ones built into it
    when ``build`` (in parallel on the cores); None where no compiler exists, the mode is
    ``never``, one is missing and not built, or a build fails (with a warning saying why)."""
    cc = compiler()
    if cc is None or mode() == "never":
        return None
    found = [_cached(r, cc) for r in recipes]
    missing = [r for r, hit in zip(recipes, found) if hit is None]
    if missing and not build:
        return None
    try:
        with ThreadPoolExecutor(max(1, min(len(missing), os.cpu_count() or 1))) as pool:
            built = iter(list(pool.map(lambda r: _build(r, cc), missing)))
    except (OSError, RuntimeError) as failure:
        warnings.warn(f"{', '.join(r.name for r in missing)} not compiled, interpreted "
                      f"instead: {str(failure).strip().splitlines()[-1]}", RuntimeWarning,
                      stacklevel=2)
        return None
    return [hit if hit is not None else next(built) for hit in found]


class Tier:
    """One structure's Functions (``interpreted``, and ``recipes`` to compile them), run
    interpreted until compiling pays (module doc): ``current`` are the Functions to use,
    ``charge(seconds)`` counts the interpreter's time and says whether ``current`` changed."""

    def __init__(self, interpreted: list[ca.Function], recipes: list[Recipe | None]):
        self.interpreted, self.recipes, self.spent = interpreted, recipes, 0.0
        self.compiled, self.current = False, list(interpreted)
        chosen = mode()
        if chosen != "never" and any(recipes):
            self._use(compiled([r for r in recipes if r], build=chosen == "always"))

    def _use(self, hits: list[ca.Function] | None) -> bool:
        """Put the compiled Functions ``hits`` (those of the recipes given) in ``current``."""
        if hits is None:
            return False
        hits = iter(hits)
        self.current = [next(hits) if r else f for f, r in zip(self.interpreted, self.recipes)]
        self.compiled = True
        return True

    @property
    def cost_s(self) -> float:
        """Estimated seconds to compile the recipes (in parallel on the cores)."""
        each = [COMPILE_S_PER_INSTRUCTION * r.instructions for r in self.recipes if r]
        return max(max(each, default=0.0), sum(each) / (os.cpu_count() or 1))

    def compile_now(self) -> bool:
        """Compile (or load) the recipes now, whatever the mode but ``never``; whether the
        compiled Functions are ``current``."""
        if not self.compiled and any(self.recipes):
            self._use(compiled([r for r in self.recipes if r], build=True))
        return self.compiled

    def charge(self, seconds: float) -> bool:
        """Count ``seconds`` of the interpreter's time; under ``auto``, compile once they
        reach ``cost_s`` (once: a failed build is not tried again).  Whether ``current``
        changed."""
        if self.compiled or not any(self.recipes) or mode() != "auto":
            return False
        self.spent += seconds
        if self.spent < self.cost_s:
            return False
        self.spent = -float("inf")       # compiled now, or failed (then not tried again)
        return self._use(compiled([r for r in self.recipes if r], build=True))
