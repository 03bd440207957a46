"""Compiled Functions kept on disk (``gyrodesign/native.py``) and the NLPs that use them.

What is asserted and why:
- compiled C code computes what CasADi's interpreter computes, to the last bit (a Function
  with the operations the model uses), so that a compiled solve is the interpreted one;
- a compiled Function is found again in the cache by a fresh process (not rebuilt), under a
  key that changes with the Function, and a damaged cache file is built again;
- GYRODESIGN_COMPILE is checked; ``never``, no compiler, or a failing build leave the
  interpreted Function (with a warning for the failure);
- an NLP is compiled on its second solve under ``auto``, at once under ``always``, and its
  solution is the interpreted one bit for bit: a small NLP, and the standstill recovery OCP
  on the full motorcycle.
Skipped, with the reason, where no C compiler exists.
"""

import math
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from gyrodesign import native
from gyrodesign.errors import ParameterError
from gyrodesign.optimal.nlp import SparseNLP

needs_compiler = pytest.mark.skipif(native.compiler() is None, reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(native.CACHE_VARIABLE, str(tmp_path / "cache"))
    monkeypatch.setenv(native.MODE_VARIABLE, "auto")
    return tmp_path / "cache"


def _sample(scale: float = 1.0) -> ca.Function:
    x = ca.SX.sym("x", 3)
    y = ca.vertcat(ca.sin(x[0]) * ca.exp(x[1] / scale), ca.sqrt(1 + x[2] ** 2) / ca.cos(x[0]),
                   ca.atan2(x[1], x[2]) - ca.tanh(x[0] * x[1]) + ca.fmax(x[0], 0.1))
    return ca.Function("sample", [x], [y, ca.jacobian(y, x)])


@needs_compiler
def test_compiled_code_computes_the_interpreters_bits(cache):
    function = _sample()
    (compiled,) = native.compile_all([function], [False])
    assert compiled.is_a("External")
    points = np.random.default_rng(3).normal(size=(3, 500))
    for a, b in zip(function.map(500)(points), compiled.map(500)(points)):
        assert np.array_equal(np.asarray(a), np.asarray(b))


@needs_compiler
def test_a_fresh_process_finds_the_compiled_function_in_the_cache(cache):
    native.compile_all([_sample()], [True])
    (library,) = cache.glob("sample-*.so")
    probe = ("import casadi as ca, sys; sys.path.insert(0, %r); from test_native import _sample;"
             "from gyrodesign import native; f = native.cached(_sample(), True);"
             "print(f.is_a('External'), f.reverse(1).name())") % str(__file__.rsplit("/", 1)[0])
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          cwd=str(cache.parent))
    assert done.stdout.split() == ["True", "adj1_sample"], done.stderr
    assert list(cache.glob("*.so")) == [library]      # found, not built again
    # another Function, another key; without the reverse derivative, another key too
    native.compile_all([_sample(2.0), _sample()], [True, False])
    assert len(list(cache.glob("sample-*.so"))) == 3
    assert native.cached(_sample(3.0)) is None


@needs_compiler
def test_a_damaged_cache_file_is_built_again(cache):
    native.compile_all([_sample(5.0)], [False])
    (library,) = cache.glob("sample-*.so")
    native._load.cache_clear()
    library.write_bytes(b"not a library")
    assert native.cached(_sample(5.0)) is None and not library.exists()
    (again,) = native.compile_all([_sample(5.0)], [False])
    assert again.is_a("External") and library.stat().st_size > 1000


def test_the_mode_is_checked(monkeypatch):
    monkeypatch.setenv(native.MODE_VARIABLE, "sometimes")
    with pytest.raises(ParameterError, match="GYRODESIGN_COMPILE = 'sometimes'.*auto, always"):
        native.mode()


def test_never_no_compiler_or_a_failed_build_leave_the_interpreter(cache, monkeypatch):
    function = _sample(7.0)
    monkeypatch.setenv(native.MODE_VARIABLE, "never")
    assert native.compile_all([function], [False]) == [function]
    assert not native.want_compiled(5)
    monkeypatch.setenv(native.MODE_VARIABLE, "always")
    monkeypatch.setattr(native, "compiler", lambda: None)
    assert native.compile_all([function], [False]) == [function]
    assert not native.want_compiled(5)
    monkeypatch.setattr(native, "compiler", lambda: "/bin/false")
    with pytest.warns(RuntimeWarning, match="sample not compiled, interpreted instead: "
                                            "/bin/false failed"):
        assert native.compile_all([function], [False]) == [function]
    assert not cache.exists() or not list(cache.glob("*.so"))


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
def test_an_nlp_is_compiled_on_its_second_solve_and_solves_alike(cache, monkeypatch):
    monkeypatch.setenv(native.MODE_VARIABLE, "never")
    _, interpreted = _small_nlp().solver({"print_level": 0})()
    monkeypatch.setenv(native.MODE_VARIABLE, "auto")
    solver = _small_nlp().solver({"print_level": 0})
    solver()
    assert not solver.compiled and not list(cache.glob("*.so"))
    _, second = solver()
    assert solver.compiled and len(list(cache.glob("*.so"))) == 4   # flat and 3 derivatives
    fresh = _small_nlp().solver({"print_level": 0})
    assert fresh.compiled                       # the cache holds it: compiled from the start
    _, third = fresh()
    for solution in (second, third):
        assert np.array_equal(solution.x, interpreted.x)
    assert np.allclose(interpreted.x * 2.0, math.log(2.0), atol=1e-7)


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
    assert len(list(cache.glob("interval_*.so"))) == 4
    assert compiled.iterations == interpreted.iterations
    for name, series in interpreted.states.items():
        assert np.array_equal(series, compiled.states[name]), name
