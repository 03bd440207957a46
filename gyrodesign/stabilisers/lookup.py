"""A schedule's table as a CasADi expression: the one interpolation law that the simulator
integrates and that the C export generates (``export/c_library.py``).

A table holds a row of ``width`` numbers (gains, an observer's matrices) at every set-point
(u_i, a_j).  Between set-points the row is linear in speed, then in acceleration, and
clamped outside them: ``interpolate_schedule``'s law (np.interp is clamped; CasADi's linear
interpolant extrapolates, so its arguments are clamped first).  An axis of one set-point
is not an axis of the lookup (the paper's schedules have one acceleration).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["flat_table", "table_lookup"]


def flat_table(table: np.ndarray) -> np.ndarray:
    """A table (n_a, n_u, ...) flattened in the order ``table_lookup`` reads: a row's
    entries fastest, then speed, then acceleration (CasADi's grid order)."""
    return np.asarray(table, dtype=float).reshape(-1)


def table_lookup(axes, values, width: int, speed, acceleration, name: str = "gains"):
    """The row (a column of ``width``) at (speed, acceleration) of the table whose
    ``flat_table`` is ``values`` (a CasADi expression or numbers), on set-point ``axes``
    (speeds, accelerations); ``name`` names the interpolant (in generated code)."""
    grid, args = [], []
    for axis, arg in zip(axes, (speed, acceleration)):
        if len(axis) > 1:
            grid.append([float(v) for v in axis])
            args.append(ca.fmin(ca.fmax(arg, axis[0]), axis[-1]))
    symbolic = isinstance(values, (ca.MX, ca.SX))
    if not grid:
        return values if symbolic else ca.DM(values)
    if symbolic:
        return ca.interpolant(name, "linear", grid, width)(ca.vertcat(*args), values)
    # numbers: the table is the interpolant's own (generated code keeps it in a constant
    # array; as an argument it would be copied into the work vector at every call)
    return ca.interpolant(name, "linear", grid, np.asarray(values, float).tolist()
                          )(ca.vertcat(*args))
