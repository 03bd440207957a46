"""The hostile-input corpus (issue 16; the cases and their files: tests/hostile/generate.py).

Every case runs the CLI in-process (``typer.testing.CliRunner``: the corpus is hundreds of
cases, a subprocess each would spend most of its time importing CasADi) and must give its
exit code with no traceback; bad input must give exactly one ``error:`` line on stderr and
fail before any computation starts (the entry points of the computations raise for those
cases, so a check that comes too late fails the case instead of running for minutes);
hostile text must be printed as written, with no control character reaching the terminal.
A few cases also run end to end in a subprocess (``python -m gyrodesign``).
"""

from __future__ import annotations

import atexit
import errno
import importlib
import os
import pkgutil
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from typer.testing import CliRunner

from gyrodesign import cli
from tests.hostile.generate import cases as corpus

ROOT = Path(tempfile.mkdtemp(prefix="gyrodesign-hostile-"))
atexit.register(shutil.rmtree, ROOT, True)   # also when every case is deselected
CASES = corpus(ROOT)
# the computations a bad input must never reach (module, attribute the CLI imports)
COMPUTATIONS = [("gyrodesign.analysis", "vehicle_modes"), ("gyrodesign.simulation", "simulate"),
                ("gyrodesign.simulation", "tune_rider"),
                ("gyrodesign.robust.certificate", "lpv_form"),   # after its own checks
                ("gyrodesign.problems.synthesis", "synthesise"),   # as the problem runs call
                ("gyrodesign.problems.ocp", "run_problem"),
                ("gyrodesign.problems.synthesis", "minimum_momentum_lmi"),
                ("gyrodesign.studies", "run_study"), ("gyrodesign.report", "run_report"),
                ("gyrodesign.design_report", "design_choices"),
                ("gyrodesign.analysis.calibration", "vehicle_modes"),   # after its checks
                ("gyrodesign.bench", "run_benchmarks"),
                ("gyrodesign.stabilisers.discrete", "discrete_controller"),
                ("gyrodesign.explorer.server", "start_server")]
# any control character but the newline: ESC, BEL, backspace, C1 (CSI) ...
CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f-\x9f]")
END_TO_END = ["vehicle-check/binary", "certify--decay=nan", "text/vehicle-check",
              "modes--out=under-file", "solve--intervals=0", "study-run/check-tolerance-string",
              "text/study-list"]


class ReachedComputation(BaseException):
    """Raised by a computation a bad input reached (BaseException: no handler of the CLI
    may take it for an error of its own)."""


@pytest.fixture
def no_computation(monkeypatch):
    # every module imported first: one first imported while a computation is replaced would
    # keep the replacement in its globals ("from ..analysis import vehicle_modes") for good
    import gyrodesign

    for info in pkgutil.walk_packages(gyrodesign.__path__, "gyrodesign."):
        if info.name != "gyrodesign.__main__":     # that one runs the CLI
            importlib.import_module(info.name)
    for module, name in COMPUTATIONS:
        def reached(*args, _name=name, **kwargs):
            raise ReachedComputation(f"bad input reached {_name}()")
        monkeypatch.setattr(importlib.import_module(module), name, reached)


def _argv(case, index: int) -> list[str]:
    out = ROOT / "out" / f"{index:04d}"
    return [a.replace("{d}", str(ROOT)).replace("{o}", str(out)) for a in case.args]


def _words(text: str) -> str:
    return " ".join(text.split())   # Rich wraps long titles: compare with the breaks undone


def check_outcome(case, code: int, stdout: str, stderr: str) -> None:
    """What every case must give (the assertions shared by the in-process and the
    end-to-end runs)."""
    said = f"\nstdout:\n{stdout}\nstderr:\n{stderr}"
    assert "Traceback" not in stdout + stderr, said
    assert code == case.code, f"exit {code}, expected {case.code}{said}"
    if case.code == 2:
        lines = [line for line in stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), said
    assert not CONTROL.search(stdout + stderr), f"control character printed{said!r}"
    for text in case.shows:
        assert _words(text) in _words(stdout + stderr), f"{text!r} not printed as written{said}"


@pytest.mark.slow
@pytest.mark.parametrize("index", [pytest.param(i, id=c.id) for i, c in enumerate(CASES)])
def test_hostile_case(index, request, monkeypatch, tmp_path):
    case = CASES[index]
    if not case.computes:
        request.getfixturevalue("no_computation")
    monkeypatch.chdir(tmp_path)   # default output folders (results/...) land here
    if case.reaches:   # a good base line: past every check, into its computation
        with pytest.raises(ReachedComputation, match=rf"reached {case.reaches}\("):
            CliRunner().invoke(cli.app, _argv(case, index))
        return
    result = CliRunner().invoke(cli.app, _argv(case, index))
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    check_outcome(case, result.exit_code, result.stdout, result.stderr)


@pytest.mark.slow
@pytest.mark.parametrize("case_id", END_TO_END)
def test_hostile_case_end_to_end(case_id, tmp_path):
    index = next(i for i, c in enumerate(CASES) if c.id == case_id)
    env = {k: v for k, v in os.environ.items()
           if k not in ("FORCE_COLOR", "TTY_COMPATIBLE", "GYRODESIGN_DEBUG")}
    result = subprocess.run([sys.executable, "-m", "gyrodesign", *_argv(CASES[index], index)],
                            capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env)
    check_outcome(CASES[index], result.returncode, result.stdout, result.stderr)


def test_corpus_covers_every_verb():
    """Every command the CLI has, a new one too, has cases in the corpus."""
    import typer.main

    def names(group, prefix=""):
        for name, command in group.commands.items():
            if hasattr(command, "commands"):
                yield from names(command, f"{prefix}{name} ")
            else:
                yield prefix + name
    verbs = {c.verb for c in CASES}
    assert len(CASES) >= 250
    assert set(names(typer.main.get_command(cli.app))) <= verbs


def test_full_disk_is_one_line_and_keeps_the_old_file(tmp_path, monkeypatch):
    """A write that fails late (here: fsync on a full disk) is one line, exit 2, and the
    file it would have replaced is intact, with no temporary file left beside it."""
    target = tmp_path / "bike.toml"
    target.write_text("old\n")

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(target))

    monkeypatch.setattr("gyrodesign.files.os.fsync", full)
    result = CliRunner().invoke(cli.app, ["vehicle", "show", "reference", "--out", str(target)])
    assert result.exit_code == 2, result.output
    assert result.stderr.strip().splitlines() == [
        f"error: '{target}': {os.strerror(errno.ENOSPC)}"]
    assert target.read_text() == "old\n" and sorted(tmp_path.iterdir()) == [target]


def test_a_bug_is_an_internal_error_not_bad_input(monkeypatch):
    """An exception that is no input error is exit 3 with one line naming it, and with
    GYRODESIGN_DEBUG=1 the exception itself (its traceback), never exit 2."""
    def broken(vehicle):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("gyrodesign.analysis.summary.summarise", broken)
    result = CliRunner().invoke(cli.app, ["vehicle", "check", "reference"])
    assert result.exit_code == 3
    assert result.stderr.startswith("error: internal error") and "ZeroDivisionError: a bug" \
        in result.stderr and len(result.stderr.strip().splitlines()) == 1
    monkeypatch.setenv("GYRODESIGN_DEBUG", "1")
    result = CliRunner().invoke(cli.app, ["vehicle", "check", "reference"])
    assert isinstance(result.exception, ZeroDivisionError)
