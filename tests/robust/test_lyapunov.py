"""The LMI layer on problems with known answers (no vehicle): Bernstein algebra, a scalar
stability region, the best decay rate of an LTI system, a polytope stable at every frozen
point but not quadratically stable, solver independence, and tampering caught by verify."""

import dataclasses

import numpy as np
import pytest

from gyrodesign.robust import bernstein
from gyrodesign.robust.lyapunov import Cell, Verdict, _rescale, certify, verify


def cells_for(f, u_lo, u_hi, pieces, du, accel=(0.0, 0.0), da=0):
    """Cells of a matrix polynomial f(u, a) of degrees (du, da)."""
    edges = np.linspace(u_lo, u_hi, pieces + 1)
    s = np.linspace(0, 1, da + 1) if da else np.array([0.0])
    out = []
    for ua, ub in zip(edges[:-1], edges[1:]):
        values = np.array([[f(ua + t * (ub - ua), accel[0] + y * (accel[1] - accel[0]))
                            for y in s] for t in np.linspace(0, 1, du + 1)])
        out.append(Cell((ua, ub), accel, bernstein.coefficients(values, du, da)))
    return out


def test_bernstein_algebra_reproduces_polynomials():
    rng = np.random.default_rng(0)
    C = rng.normal(size=(4, 3, 2, 2))                        # degree (3, 2) matrix polynomial
    t, s = rng.uniform(size=7), rng.uniform(size=7)
    # evaluate() against the definition sum_kl b_k^3(t) b_l^2(s) C_kl written out.
    from math import comb

    direct = np.array([sum(comb(3, k) * ti ** k * (1 - ti) ** (3 - k) * comb(2, l) * si ** l
                           * (1 - si) ** (2 - l) * C[k, l] for k in range(4) for l in range(3))
                       for ti, si in zip(t, s)])
    np.testing.assert_allclose(bernstein.evaluate(C, t, s), direct, atol=1e-12)
    # Interpolating its values gives back the same coefficients.
    nodes = np.array([[bernstein.evaluate(C, [x], [y])[0] for y in np.linspace(0, 1, 3)]
                      for x in np.linspace(0, 1, 4)])
    np.testing.assert_allclose(bernstein.coefficients(nodes, 3, 2), C, atol=1e-12)
    # Degree elevation and the product rule are identities of polynomials.
    c = rng.normal(size=3)
    up = bernstein.elevate(2, 5) @ c
    np.testing.assert_allclose(bernstein.basis(5, t) @ up, bernstein.basis(2, t) @ c)
    w = bernstein.product_weights(2, 1)
    lhs = bernstein.basis(2, t)[:, :, None] * bernstein.basis(1, t)[:, None, :]
    rhs = np.stack([[w[k, i] * bernstein.basis(3, t)[:, k + i] for i in range(2)]
                    for k in range(3)]).transpose(2, 0, 1)
    np.testing.assert_allclose(lhs, rhs, atol=1e-14)


def test_scalar_stability_region():
    """x' = (u - 1) x is stable exactly for u < 1."""
    f = lambda u, a: np.array([[u - 1.0]])                              # noqa: E731
    assert certify(cells_for(f, 0.1, 0.9, 4, 1)).proved
    beyond = certify(cells_for(f, 0.1, 1.1, 4, 1))
    assert not beyond.proved and beyond.status == "infeasible"
    assert certify(cells_for(f, 0.1, 0.9, 4, 1)).verdict is Verdict.PROVED
    assert beyond.verdict is Verdict.NOT_PROVED      # no such P: not a proof of instability
    # a solver stopped by its iteration limit has decided nothing
    stopped = certify(cells_for(f, 0.1, 0.9, 4, 1), solver_options={"max_iter": 1})
    assert not stopped.proved and stopped.verdict is Verdict.UNKNOWN, stopped.status
    # Each cell alone: only the one that reaches u = 1 fails.
    failing = [c.speed_range for c in cells_for(f, 0.1, 1.1, 4, 1) if not certify([c]).proved]
    assert failing == [pytest.approx((0.85, 1.1))]


def test_best_decay_rate_of_an_lti_system():
    """The largest provable decay rate is -max Re(lambda) (here 0.7)."""
    A = np.array([[-0.7, 5.0], [-5.0, -0.7], ])
    cells = cells_for(lambda u, a: A, 0.0, 1.0, 1, 0)
    assert certify(cells, quadratic=True, decay=0.69, margin=1e-6).proved
    assert not certify(cells, quadratic=True, decay=0.71, margin=1e-6).proved


A1 = np.array([[0.489, 1.669], [-1.415, -1.141]])
A2 = np.array([[-2.827, 4.086], [0.475, -1.477]])


def test_frozen_stable_polytope_that_is_not_quadratically_stable():
    segment = lambda u, a: (1 - u) * A1 + u * A2                          # noqa: E731
    frozen = max(np.linalg.eigvals(segment(t, 0)).real.max() for t in np.linspace(0, 1, 501))
    assert frozen < 0
    assert not certify(cells_for(segment, 0.0, 1.0, 1, 1), quadratic=True, margin=1e-6).proved
    # With the parameter frozen (rate zero) a parameter-dependent P(u) exists.
    assert certify(cells_for(segment, 0.0, 1.0, 8, 1), margin=1e-6).proved


def test_rate_bound_enters_through_the_derivative_of_p():
    """u' = a_x: the same polytope, traversed at a rate, may lose the proof; a slow rate keeps
    it.  The LMI is affine in a_x, so [a_lo, a_hi] is checked at its ends."""
    segment = lambda u, a: (1 - u) * A1 + u * A2                          # noqa: E731
    slow = certify(cells_for(segment, 0.0, 1.0, 8, 1, accel=(-0.01, 0.01), da=1), margin=1e-6)
    fast = certify(cells_for(segment, 0.0, 1.0, 8, 1, accel=(-100.0, 100.0), da=1), margin=1e-6)
    assert slow.proved and not fast.proved


def test_solvers_agree_and_tampering_is_caught():
    f = lambda u, a: np.array([[-1.0, u], [0.0, -2.0 + u]])              # noqa: E731
    cells = cells_for(f, 0.0, 1.5, 3, 1)
    clarabel, scs = certify(cells, solver="CLARABEL"), certify(cells, solver="SCS")
    assert clarabel.proved and scs.proved
    assert verify(clarabel).ok
    tampered = clarabel.P.copy()
    tampered[1] = -tampered[1]
    check = verify(dataclasses.replace(clarabel, P=tampered))
    assert not check.ok and check.notes
    assert clarabel.proved and verify(clarabel).ok          # checking changed nothing


def test_an_answer_just_outside_p_above_i_is_scaled_back_and_rechecked():
    """Every inequality but P >= I is homogeneous in P: a solver's P whose smallest
    eigenvalue ends 1e-5 short of 1 (as Clarabel's "inaccurate" answers do) is scaled by a
    constant and verified again; one whose decrease condition fails is not rescued."""
    f = lambda u, a: np.array([[-1.0, u], [0.0, -2.0 + u]])              # noqa: E731
    cert = certify(cells_for(f, 0.0, 1.5, 3, 1))
    assert cert.proved
    low = np.linalg.eigvalsh(cert.P).min()
    short = dataclasses.replace(cert, P=cert.P * (0.99999 / low))
    short = dataclasses.replace(short, check=verify(short))
    assert not short.proved and "P(u) >= I fails" in short.notes[0]
    scaled = _rescale(short)
    assert scaled.proved and np.linalg.eigvalsh(scaled.P).min() >= 1 - 1e-9
    assert any("scaled" in note for note in scaled.notes)
    unstable = certify(cells_for(lambda u, a: np.array([[0.1, u], [0.0, -2.0]]), 0.0, 1.5, 3, 1))
    unstable = dataclasses.replace(unstable, P=np.array([np.eye(2)] * 4))
    unstable = dataclasses.replace(unstable, check=verify(unstable))
    assert not unstable.proved and _rescale(unstable) is None


def _cells_in_acceleration(f, pieces):
    """Cells of f(a) on u in [0, 100] (A does not depend on u) and a in [0, 1] in pieces."""
    edges = np.linspace(0.0, 1.0, pieces + 1)
    return [Cell((0.0, 100.0), (a0, a1), bernstein.coefficients(
        np.array([[f(a0), f(a1)]]), 0, 1)) for a0, a1 in zip(edges[:-1], edges[1:])]


def test_a_jerk_bound_lets_p_depend_on_the_acceleration():
    """The polytope of the test above with a_x as its parameter: frozen-stable at every a_x
    but with no common quadratic Lyapunov function, so P(u) alone proves nothing (a_x may
    switch arbitrarily fast); with |a_x'| <= J small, P(u, a_x) exists; with J large, not."""
    segment = lambda a: (1 - a) * A1 + a * A2                             # noqa: E731
    cells = _cells_in_acceleration(segment, 8)
    assert not certify(cells, margin=1e-6).proved
    slow = certify(cells, margin=1e-6, jerk=0.01)
    assert slow.proved and slow.form == "jerk-bounded" and slow.P.shape == (2, 9, 2, 2)
    assert not certify(cells, margin=1e-6, jerk=1e3).proved
    # the proof's algebra, sampled: V' < 0 along a trajectory whose a_x ramps at the bound
    # is what the blocks say; tampering with one corner is caught
    tampered = slow.P.copy()
    tampered[0, 4] = -tampered[0, 4]
    check = verify(dataclasses.replace(slow, P=tampered))
    assert not check.ok and check.notes


def test_no_claimed_margin_turns_round_off_into_a_proof():
    """x' = A x with A = [[-d, 1e3], [-1e3, -d]]: with P = I the block is -2 d I.  For
    d = 1e-2 that is a proof at any margin below 0.04; for d = 1e-14 the block's eigenvalue
    is below zero only by round-off of P A (|P| |A| = 1e3), and no margin, however small,
    however NaN or negative, makes it count."""
    from gyrodesign.robust.lyapunov import Certificate

    def attempt(d, margin):
        A = np.array([[-d, 1e3], [-1e3, -d]])
        cells = cells_for(lambda u, a: A, 1.0, 2.0, 1, 0)
        cert = Certificate("parameter-dependent", 0.0, margin, np.array([1.0, 2.0]), cells,
                           P=np.array([np.eye(2), np.eye(2)]))
        check = verify(cert)
        return check.ok, check.notes

    assert attempt(1e-2, 1e-3)[0] and attempt(1e-2, 1e-300)[0]
    for margin in (1e-3, 1e-300):
        ok, notes = attempt(1e-14, margin)
        assert not ok and "coefficient block" in notes[0]
    for margin in (float("nan"), -1e6, 0.0, float("inf")):
        ok, notes = attempt(1e-2, margin)
        assert not ok and notes[0].startswith("margin"), margin
    cert = Certificate("parameter-dependent", -1000.0, 1e-3, np.array([1.0, 2.0]),
                       cells_for(lambda u, a: np.eye(2), 1.0, 2.0, 1, 0),
                       P=np.array([np.eye(2), np.eye(2)]))
    check = verify(cert)
    assert not check.ok and check.notes[0].startswith("decay rate -1000")
