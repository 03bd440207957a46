"""Zero-copy batched evaluation of CasADi Functions into NumPy arrays.

Converting large CasADi DM results to NumPy costs several times the evaluation
itself (measured: 19 ms of conversion against 4 ms of evaluation for 1000
speeds of E, A, B).  A Function *buffer* lets CasADi read the inputs from and
write the outputs into NumPy memory directly.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["evaluate"]


def evaluate(function: ca.Function, *args) -> list[np.ndarray]:
    """Evaluate ``function`` on NumPy inputs; outputs are flat arrays in column-major order.

    Every output must be dense; inputs are converted to contiguous float arrays of
    exactly the Function's input sizes.
    """
    buffer, run = function.buffer()
    keep = []
    for i, arg in enumerate(args):
        data = np.ascontiguousarray(np.asarray(arg, dtype=float).ravel(order="F"))
        if data.size != function.nnz_in(i):
            raise ValueError(f"input {function.name_in(i)}: {data.size} values, "
                             f"expected {function.nnz_in(i)}")
        keep.append(data)
        buffer.set_arg(i, memoryview(data))
    outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
    for i, out in enumerate(outputs):
        buffer.set_res(i, memoryview(out))
    run()
    return outputs
