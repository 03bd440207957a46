"""Mode tracking keeps identities where modes cross in frequency and where real pairs turn complex.

Synthetic systems with known answers: decoupled oscillators, so each true mode
lives on its own coordinate and the right answer is unambiguous.
"""

import numpy as np

from gyrodesign.analysis import track_modes


def oscillators(params, stiffness, damping):
    """Eigen-decomposition of decoupled x_i'' + c_i x_i' + k_i x_i = 0 for each parameter."""
    vals, vecs = [], []
    for s in params:
        k = np.array([f(s) for f in stiffness])
        c = np.array([f(s) for f in damping])
        n = k.size
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(k), -np.diag(c)]])
        ev, V = np.linalg.eig(a)
        order = np.argsort(ev.imag)  # a deliberately naive order: by frequency
        vals.append(ev[order])
        vecs.append(V[:, order])
    return np.array(vals), np.array(vecs)


def owner(vecs, n_osc):
    """Which oscillator (coordinate) each tracked mode lives on, at every step."""
    amp = np.abs(vecs[:, :n_osc, :]) + np.abs(vecs[:, n_osc:, :])
    return amp.argmax(axis=1)


def test_modes_crossing_in_frequency_keep_their_identity():
    s = np.linspace(0.0, 10.0, 101)
    stiffness = [lambda s: (5 + s) ** 2, lambda s: (15 - s) ** 2]
    damping = [lambda s: 0.2, lambda s: 0.3]
    vals, vecs = oscillators(s, stiffness, damping)
    # The naive frequency order swaps the modes at the crossing (s = 5) ...
    naive = owner(vecs, 2)
    assert np.any(naive[0] != naive[-1])
    # ... tracking does not: every track stays on one oscillator and its frequency is smooth.
    tv, tvec = track_modes(vals, vecs)
    tracked = owner(tvec, 2)
    assert np.all(tracked == tracked[0])
    for j in range(4):
        freq = np.abs(tv[:, j].imag)
        expected = 5 + s if tracked[0, j] == 0 else 15 - s
        np.testing.assert_allclose(freq, np.sqrt(expected ** 2 - (0.1 if tracked[0, j] == 0 else 0.15) ** 2),
                                   rtol=1e-9)


def test_real_pair_becoming_complex_stays_with_its_mode():
    s = np.linspace(0.0, 1.0, 81)
    # Oscillator 0 goes from overdamped (zeta 1.5) to underdamped (zeta 0.5) at s = 0.5;
    # oscillator 1 is an unrelated mode of similar size, to be confused with.
    stiffness = [lambda s: 4.0, lambda s: 9.0]
    damping = [lambda s: 6.0 - 4.0 * s, lambda s: 1.0]
    vals, vecs = oscillators(s, stiffness, damping)
    tv, tvec = track_modes(vals, vecs)
    tracked = owner(tvec, 2)
    assert np.all(tracked == tracked[0])
    pair = [j for j in range(4) if tracked[0, j] == 0]
    assert len(pair) == 2
    # Each track stays on one branch: before the merge (s < 0.5) always the faster or always
    # the slower real root, after it always the upper or always the lower half-plane.
    before, after = s < 0.5 - 1e-9, s > 0.5 + 1e-9
    for j in pair:
        other = pair[1] if j == pair[0] else pair[0]
        faster = tv[before, j].real < tv[before, other].real
        assert np.all(faster) or not np.any(faster)
        upper = tv[after, j].imag > 0
        assert np.all(upper) or not np.any(upper)
    assert abs(tv[-1, pair[0]] - np.conj(tv[-1, pair[1]])) < 1e-9
