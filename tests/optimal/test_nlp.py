"""The sparse NLP's assembled derivatives (``gyrodesign/optimal/nlp.py``).

What is asserted and why:
- the gradient, constraint Jacobian and Lagrangian Hessian IPOPT receives (chain rule over
  the intervals' own derivatives) equal CasADi's AD of the same NLP with the intervals
  inlined, at points away from any optimum, for problems that use every path: mapped
  collocation and shooting intervals, design variables entering the plant (the gyroscope's
  angular momentum) and the horizon, a steady end, final-state objective terms;
- a small NLP with a known optimum (min sum w_k^2 with exp(w_k) >= 2 imposed through a
  mapped function, w_0 bounded) is solved to it;
- a simple bound on something that is not a declared variable is refused.
"""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from gyrodesign.optimal import transcription as tr
from gyrodesign.optimal.guess import initial_guess
from gyrodesign.optimal.nlp import SparseNLP
from gyrodesign.problems.ocp import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


def _assembled_against_casadi(problem, transcription, at):
    nlp = tr._Transcribed(problem, transcription)
    nlp.bind(problem)
    nlp.prepare(10)
    program, solver = nlp.program, nlp.solver.solver
    x, p = ca.MX.sym("x", program.x.numel()), ca.MX.sym("p", program.p.numel())
    g_all = ca.vertcat(*[rows for rows, _, _ in program._g])
    f, g = program.evaluator([program.f, g_all])(x, p)
    sigma, lam = ca.MX.sym("sigma"), ca.MX.sym("lambda", g.numel())
    lagrangian = sigma * f + ca.dot(lam, g)
    reference = ca.Function("reference", [x, p, sigma, lam], [
        ca.gradient(f, x), ca.jacobian(g, x), ca.triu(ca.hessian(lagrangian, x)[0])])
    rng = np.random.default_rng(1)
    x0 = at(nlp) + 0.05 * rng.normal(size=x.numel())
    p0 = np.concatenate(program._p_value)
    s0, l0 = 0.7, rng.normal(size=g.numel())
    expected = [np.asarray(ca.DM(v)) for v in reference(x0, p0, s0, l0)]
    ours = [np.asarray(solver.get_function("nlp_grad_f")(x0, p0)[1]),
            np.asarray(solver.get_function("nlp_jac_g")(x0, p0)[1]),
            np.asarray(solver.get_function("nlp_hess_l")(x0, p0, s0, l0))]
    for name, a, b in zip(("gradient", "jacobian", "hessian"), ours, expected):
        assert np.abs(a - b).max() <= 1e-10 * max(1.0, np.abs(b).max()), name


def _at_guess(problem, transcription):
    def at(nlp):
        nlp.set_guess(initial_guess(problem, transcription.intervals,
                                    held=transcription.held_guess))
        return nlp.program._x0.copy()
    return at


@pytest.mark.parametrize("name, transcription", [
    ("min_angular_momentum.toml", tr.Collocation(5)),
    ("optimal_lean_in.toml", tr.Collocation(5)),
    ("optimal_lean_in.toml", tr.MultipleShooting(3, steps=1)),
    ("braking_to_stop.toml", tr.Collocation(4)),
])
def test_assembled_derivatives_equal_casadi_ad(name, transcription):
    problem = load_problem(PROBLEMS / name, intervals=transcription.intervals).problem
    _assembled_against_casadi(problem, transcription, _at_guess(problem, transcription))


def test_known_optimum_through_a_mapped_constraint():
    nlp = SparseNLP()
    N = 4
    w = nlp.variable(1, N, scale=2.0)
    s = ca.SX.sym("w")
    (y,) = nlp.mapped(ca.Function("grow", [s], [ca.exp(s)]), [w])
    nlp.subject_to(y, 2.0, np.inf)
    lower = nlp.parameter()
    nlp.bound(w[0], lower, 10.0)
    nlp.set_value(lower, 1.0)
    nlp.minimize(ca.sumsqr(w))
    nlp.set_initial(w, np.ones(N))
    stats, solution = nlp.solver({"print_level": 0, "sb": "yes", "tol": 1e-10})()
    assert stats["success"]
    # exp(w_k) >= 2 binds at ln 2, except where the bound w_0 >= 1 lies above it
    np.testing.assert_allclose(solution(w).ravel(), [1.0] + [np.log(2.0)] * 3, atol=1e-7)


def test_bound_on_an_expression_is_refused():
    nlp = SparseNLP()
    w = nlp.variable(2)
    nlp.bound(w[0] + w[1], 0, 1)
    nlp.minimize(ca.sumsqr(w))
    with pytest.raises(ValueError, match="declared variables"):
        nlp.solver({"print_level": 0, "sb": "yes"})


def test_the_interval_threads_follow_the_setting_and_change_no_answer(monkeypatch):
    """GYRODESIGN_THREADS sets the interval map's threads (a bad value is one clear line);
    one thread and two give the same solution to the last bit (each interval is evaluated
    on its own)."""
    import gyrodesign as gd
    from gyrodesign.errors import ParameterError
    from gyrodesign.optimal import Collocation, solve, standstill_recovery
    from gyrodesign.optimal.transcription import forget_transcriptions
    from gyrodesign.processes import free_threads

    monkeypatch.delenv("GYRODESIGN_THREADS", raising=False)
    assert free_threads() in (1, 2)
    for bad in ("0", "two", "-1", "1e3"):
        monkeypatch.setenv("GYRODESIGN_THREADS", bad)
        with pytest.raises(ParameterError, match="GYRODESIGN_THREADS"):
            free_threads()
    problem = standstill_recovery(gd.load_vehicle("reference"))
    answers = []
    for threads in ("1", "2"):
        monkeypatch.setenv("GYRODESIGN_THREADS", threads)
        assert free_threads() == int(threads)
        forget_transcriptions()
        answers.append(solve(problem, Collocation(20, 3), diagnose=False))
    forget_transcriptions()
    one, two = answers
    assert one.success and one.objective == two.objective
    for name, x in one.states.items():
        assert np.array_equal(x, two.states[name]), name
