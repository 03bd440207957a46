"""The generic LMI layer against an independent answer: the H-infinity state-feedback level
from the bounded real lemma equals the Riccati bisection's, and the backed-off gain achieves
its level (frequency sweep of the closed loop)."""

import numpy as np

from gyrodesign.robust.hinf import hinf_state_feedback, riccati_gamma

# An unstable second-order plant, a disturbance on both states, z = (x1, x2 / 2, u):
# D^T C = 0 and D^T D = I as the Riccati test needs.
A = np.array([[0.0, 1.0], [2.0, -0.5]])
B = np.array([[0.0], [1.0]])
Bw = np.array([[1.0], [0.3]])
C = np.array([[1.0, 0.0], [0.0, 0.5], [0.0, 0.0]])
D = np.array([[0.0], [0.0], [1.0]])


def test_lmi_level_equals_riccati_bisection_and_the_gain_achieves_it():
    gamma, K = hinf_state_feedback(A, B, Bw, C, D, backoff=0.05)
    assert abs(gamma - riccati_gamma(A, B, Bw, C)) <= 1e-4 * gamma
    closed, output = A + B @ K, C + D @ K
    assert np.linalg.eigvals(closed).real.max() < 0
    peak = max(np.linalg.svd(output @ np.linalg.solve(1j * w * np.eye(2) - closed, Bw),
                             compute_uv=False)[0] for w in np.logspace(-3, 3, 4000))
    assert gamma <= peak * 1.0001 and peak <= 1.05 * gamma * (1 + 1e-6)
