"""Compiled Functions kept on disk (``gyrodesign/native.py``) and the NLPs that use them.

What is asserted and why:
- compiled code computes what CasADi's interpreter computes, to the last bit (a Function
  with the operations the model uses), so that a compiled solve is the interpreted one;
- a compiled Function is found again in the cache by a fresh process (not rebuilt), under a
  key that changes with the Function, and a damaged cache file is built again;
- GYRODESIGN_COMPILE is checked; ``never``, no compiler, or a failing build leave the
  interpreter (with a warning for the failure); an MX Function stays interpreted;
- ``Tier``: compiled once the interpreter's time reaches the estimated cost, at once under
  ``always``, from the cache at once when it holds the Functions;
- an NLP solved compiled gives the interpreted solution bit for bit: a small NLP, and the
  standstill recovery OCP on the full motorcycle.
Skipped, with the reason, where no C compiler exists.
"""

import math
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from gyrodesign import native
from gyrodesign.errors import ParameterError
from gyrodesign.optimal.nlp import SparseNLP

needs_compiler = pytest.mark.skipif(native.compiler() is None, reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)          # nothing may be left in the working folder
    monkeypatch.setenv(native.CACHE_VARIABLE, str(tmp_path / "cache"))
    monkeypatch.setenv(native.MODE_VARIABLE, "auto")
    return tmp_path / "cache"


def _sample(scale: float = 1.0) -> ca.Function:
    x = ca.SX.sym("x", 3)
    y = ca.vertcat(ca.sin(x[0]) * ca.exp(x[1] / scale), ca.sqrt(1 + x[2] ** 2) / ca.cos(x[0]),
                   ca.atan2(x[1], x[2]) - ca.tanh(x[0] * x[1]) + ca.fmax(x[0], 0.1))
    return ca.Function("sample", [x], [y, ca.jacobian(y, x)])


def _compiled(function):
    (done,) = native.compiled([native.Recipe.of(function)], build=True)
    return done


@needs_compiler
def test_compiled_code_computes_the_interpreters_bits(cache):
    function = _sample()
    compiled = _compiled(function)
    points = np.random.default_rng(3).normal(size=(3, 500))
    for a, b in zip(function.map(500)(points), compiled.map(500)(points)):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    # differentiable still (interpreted derivatives, ``der_options``)
    assert np.array_equal(np.asarray(function.reverse(1)(points[:, 0], 0, 0, [1, 2, 3], 0)[0]),
                          np.asarray(compiled.reverse(1)(points[:, 0], 0, 0, [1, 2, 3], 0)[0]))


@needs_compiler
def test_a_fresh_process_finds_the_compiled_function_in_the_cache(cache):
    _compiled(_sample())
    (saved,) = cache.glob("sample-*/function" + native.SUFFIX)
    before = sorted(saved.parent.iterdir())   # and the C source while this process holds it
    probe = ("import sys; sys.path.insert(0, %r); from test_native import _sample;"
             "from gyrodesign import native;"
             "print(native.compiled([native.Recipe.of(_sample())], build=False) is not None)"
             % str(Path(__file__).parent))
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.stdout.split() == ["True"], done.stderr
    assert sorted(saved.parent.iterdir()) == before       # found: nothing built, nothing left
    assert {p.suffix for p in before} <= {native.SUFFIX, ".so", ".c"}
    assert sorted(p.name for p in cache.parent.iterdir()) == ["cache"]   # none in the cwd
    # another Function, another key
    _compiled(_sample(2.0))
    assert len(list(cache.glob("sample-*"))) == 2
    assert native.compiled([native.Recipe.of(_sample(3.0))], build=False) is None


@needs_compiler
def test_a_damaged_cache_file_is_built_again(cache):
    _compiled(_sample(5.0))
    (saved,) = cache.glob("sample-*/function" + native.SUFFIX)
    native._load.cache_clear()
    saved.write_bytes(b"not a function")
    assert native.compiled([native.Recipe.of(_sample(5.0))], build=False) is None
    assert not saved.exists()
    assert _compiled(_sample(5.0)) is not None and saved.stat().st_size > 1000


def test_the_mode_is_checked(monkeypatch):
    monkeypatch.setenv(native.MODE_VARIABLE, "sometimes")
    with pytest.raises(ParameterError, match="GYRODESIGN_COMPILE = 'sometimes'.*auto, always"):
        native.mode()


def test_never_no_compiler_a_failed_build_or_mx_leave_the_interpreter(cache, monkeypatch):
    recipe = native.Recipe.of(_sample(7.0))
    monkeypatch.setenv(native.MODE_VARIABLE, "never")
    assert native.compiled([recipe], build=True) is None
    monkeypatch.setenv(native.MODE_VARIABLE, "always")
    monkeypatch.setattr(native, "compiler", lambda: None)
    assert native.compiled([recipe], build=True) is None
    monkeypatch.setattr(native, "compiler", lambda: "/bin/false")
    with pytest.warns(RuntimeWarning, match="sample not compiled, interpreted instead"):
        assert native.compiled([recipe], build=True) is None
    assert not list(cache.glob("*/*" + native.SUFFIX))
    x = ca.MX.sym("x")
    assert native.Recipe.of(ca.Function("mx", [x], [2 * x])) is None


@needs_compiler
def test_a_tier_compiles_once_the_interpreter_has_spent_the_cost(cache, monkeypatch):
    function = _sample(11.0)
    tier = native.Tier([function], [native.Recipe.of(function)])
    assert not tier.compiled and tier.current == [function]
    cost = tier.cost_s
    assert cost == pytest.approx(native.COMPILE_S_PER_INSTRUCTION * function.n_instructions())
    assert not tier.charge(0.6 * cost) and not tier.compiled
    assert tier.charge(0.6 * cost) and tier.compiled and tier.current[0] is not function
    assert not tier.charge(10.0)                               # once
    again = native.Tier([function], [native.Recipe.of(function)])
    assert again.compiled                                      # from the cache, at once
    monkeypatch.setenv(native.MODE_VARIABLE, "always")
    other = _sample(13.0)
    assert native.Tier([other], [native.Recipe.of(other)]).compiled


def _small_nlp() -> SparseNLP:
    """min sum w_k^2 subject to exp(w_k) >= 2 (through a mapped function): w_k = ln 2."""
    nlp = SparseNLP()
    w = nlp.variable(1, 4, scale=2.0)
    s = ca.SX.sym("w")
    (y,) = nlp.mapped(ca.Function("grow", [s], [ca.exp(s)]), [w])
    nlp.subject_to(y, 2.0, np.inf)
    nlp.minimize(ca.sumsqr(w))
    nlp.set_initial(w, np.ones(4))
    return nlp


@needs_compiler
def test_an_nlp_solved_compiled_is_the_interpreted_one(cache, monkeypatch):
    monkeypatch.setenv(native.MODE_VARIABLE, "never")
    _, interpreted = _small_nlp().solver({"print_level": 0})()
    monkeypatch.setenv(native.MODE_VARIABLE, "always")
    solver = _small_nlp().solver({"print_level": 0})
    assert solver.tier.compiled and len(list(cache.glob("*/*" + native.SUFFIX))) == 4
    _, compiled = solver()
    assert np.array_equal(compiled.x, interpreted.x)
    assert np.allclose(interpreted.x * 2.0, math.log(2.0), atol=1e-7)


@needs_compiler
def test_an_nlp_compiled_between_two_solves_solves_alike(cache, monkeypatch):
    """Under ``auto``, a solve that pays for the compilation (here the first: the cost set to
    nothing) returns its own result and leaves the compiled solver for the next."""
    monkeypatch.setenv(native.MODE_VARIABLE, "never")
    _, interpreted = _small_nlp().solver({"print_level": 0})()
    monkeypatch.setenv(native.MODE_VARIABLE, "auto")
    monkeypatch.setattr(native, "COMPILE_S_PER_INSTRUCTION", 0.0)
    solver = _small_nlp().solver({"print_level": 0})
    assert not solver.tier.compiled
    stats, first = solver()
    assert solver.tier.compiled and stats["success"]
    stats, second = solver()
    assert stats["success"]
    for solution in (first, second):
        assert np.array_equal(solution.x, interpreted.x)


@needs_compiler
@pytest.mark.slow
def test_a_compiled_standstill_recovery_is_the_interpreted_one(cache, monkeypatch, reference):
    from gyrodesign.optimal import Collocation, solve, standstill_recovery
    from gyrodesign.optimal.transcription import forget_transcriptions

    problem, transcription = standstill_recovery(reference), Collocation(12, 3)
    monkeypatch.setenv(native.MODE_VARIABLE, "never")
    forget_transcriptions()
    interpreted = solve(problem, transcription, diagnose=False)
    monkeypatch.setenv(native.MODE_VARIABLE, "always")
    forget_transcriptions()
    compiled = solve(problem, transcription, diagnose=False)
    forget_transcriptions()
    assert len(list(cache.glob("interval_*/*" + native.SUFFIX))) == 4
    assert compiled.iterations == interpreted.iterations
    for name, series in interpreted.states.items():
        assert np.array_equal(series, compiled.states[name]), name


def test_a_bad_mode_stops_the_command_line_before_any_work(monkeypatch):
    from typer.testing import CliRunner

    from gyrodesign import cli

    monkeypatch.setenv(native.MODE_VARIABLE, "fast")
    result = CliRunner().invoke(cli.app, ["vehicle", "list"])
    assert result.exit_code == 2
    assert result.output.strip() == ("error: GYRODESIGN_COMPILE = 'fast': must be one of auto, "
                                     "always, never")
