"""Frequency responses of the linear model: G(jw) = e_out^T (jw E - A)^-1 B e_in (paper Figs. 7, 11).

Batched: for every speed and frequency the descriptor resolvent is solved in one
stacked ``numpy.linalg.solve``; no state-space conversion is needed, so E need
not be inverted.  Closed loop: pass the closed-loop :class:`LinearModel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..files import csv_text
from ..model.linearise import LinearModel

__all__ = ["FrequencyResponse", "frequency_response"]


@dataclass(frozen=True)
class FrequencyResponse:
    """Complex response (speeds, frequencies) from one input to one state."""

    vehicle_name: str
    input_name: str
    output_name: str
    speeds: np.ndarray
    frequencies_hz: np.ndarray
    response: np.ndarray

    @property
    def magnitude(self) -> np.ndarray:
        return np.abs(self.response)

    @property
    def phase_deg(self) -> np.ndarray:
        return np.degrees(np.unwrap(np.angle(self.response), axis=-1))

    def to_csv(self) -> str:
        """Rows: frequency; columns: magnitude and phase at each speed."""
        cols = {"frequency_hz": self.frequencies_hz}
        for i, u in enumerate(self.speeds):
            cols[f"magnitude_at_{u:g}_m_per_s"] = self.magnitude[i]
            cols[f"phase_deg_at_{u:g}_m_per_s"] = self.phase_deg[i]
        return csv_text(cols)


def frequency_response(lin: LinearModel, input_name: str, output_name: str,
                       frequencies_hz) -> FrequencyResponse:
    """Response from ``input_name`` (N m) to state ``output_name`` at every speed of ``lin``.

    Examples
    --------
    >>> import numpy as np, gyrodesign as gd
    >>> lin = gd.linearise(gd.vehicle_model(gd.load_vehicle("reference")), [15.0])
    >>> frf = gd.frequency_response(lin, "steer_torque", "roll", np.array([0.5, 1.0]))
    >>> frf.magnitude.shape                          # (speeds, frequencies)
    (1, 2)
    """
    if input_name not in lin.input_names:
        raise ParameterError(f"input = {input_name!r}: must be one of {', '.join(lin.input_names)}")
    if output_name not in lin.state_names:
        raise ParameterError(f"output = {output_name!r}: must be one of {', '.join(lin.state_names)}")
    freqs = np.asarray(frequencies_hz, dtype=float)
    if freqs.ndim != 1 or np.any(freqs < 0):
        raise ParameterError("frequencies must be a 1-D array of values >= 0 Hz")
    j_in = lin.input_names.index(input_name)
    i_out = lin.state_names.index(output_name)
    s = 2j * np.pi * freqs
    # (n_speeds, n_freqs, k, k) resolvent systems, solved in one call.
    lhs = s[None, :, None, None] * lin.E[:, None] - lin.A[:, None]
    rhs = np.broadcast_to(lin.B[:, None, :, j_in:j_in + 1], lhs.shape[:-1] + (1,))
    try:
        x = np.linalg.solve(lhs, rhs)[..., 0]
    except np.linalg.LinAlgError:  # e.g. the free gyroscope's integrator at 0 Hz: no response
        x = np.full(lhs.shape[:-1], np.nan, dtype=complex)
        for idx in np.ndindex(*lhs.shape[:2]):
            try:
                x[idx] = np.linalg.solve(lhs[idx], rhs[idx])[:, 0]
            except np.linalg.LinAlgError:
                pass
    return FrequencyResponse(lin.vehicle_name, input_name, output_name, lin.speeds, freqs,
                             x[:, :, i_out])
