"""A sparse NLP for IPOPT whose mapped interval functions keep their derivatives per interval.

The transcriptions apply one small function to every interval (``mapped``).  CasADi
differentiates a mapped function, or the SX expansion of the whole NLP, by sweeps over
the whole graph with symbolic seeds: at 200 intervals of the standstill recovery the
expanded NLP's Jacobian and Hessian took 29 s to generate, and the unexpanded MX graph's
took 0.32 s and 0.44 s per evaluation.  The interval's own SX Jacobian and Lagrangian
Hessian, generated once (0.03 s and 0.05 s) and mapped, evaluate in 24 ms and 52 ms.  So
here the NLP is written with the mapped outputs Y as symbols, g = G(x, p, Y), and its
derivatives are assembled by the chain rule with M_x = blockdiag(dy_k/dw_k) A_x, where the
mapped inputs W = A x + a(p) are affine in the variables (checked):

    dg/dx   = G_x + G_Y M_x
    hess L  = L_xx + L_xY M_x + M_x^T L_Yx + M_x^T L_YY M_x
              + A^T blockdiag(hess_w (mu_k^T y_k)) A,       mu = dL/dY,

with L = sigma f + lambda^T g: the small rest of the NLP (boundary conditions,
objective, limits) is differentiated by CasADi, each interval by its own function.

Variables are declared in their own units with a scale: the NLP's unknowns are the
scaled values (every column O(1)).  A bound on a variable (``bound``) goes to IPOPT as a
simple bound; everything else is a constraint row.  Numbers that change between solves
(limits, targets, weights) are parameters, so one NLP serves a sweep.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import native
from ..processes import free_threads

__all__ = ["SparseNLP"]

@dataclass
class _Block:
    """``fn`` mapped over the columns of W; its outputs stacked are the symbol Y."""

    flat: ca.Function        # w -> y (inputs and outputs stacked)
    W: ca.MX                 # n_w x N, affine in the variables
    Y: ca.MX                 # n_y * N symbol: the outputs, column by column

    @property
    def N(self) -> int:
        return self.W.shape[1]

    def map(self, fn: ca.Function) -> ca.Function:
        """``fn`` over the intervals, on ``free_threads()`` threads (the solver's
        evaluations are most of a solve's time, and IPOPT itself is single-threaded)."""
        return fn.map(self.N, "thread", free_threads())

    @functools.cached_property
    def mapped_flat(self) -> ca.Function:  # built once: every read of a solution uses it
        return self.map(self.flat)

    def value(self):  # y_k for every k, as a column
        return ca.vec(self.mapped_flat(self.W))

    def input_jacobian(self, x: ca.MX, p: ca.MX) -> ca.DM:
        """dW/dx, constant: the mapped inputs must be affine in the variables."""
        A = ca.jacobian(ca.vec(self.W), x)
        if ca.depends_on(A, ca.vertcat(x, p)):
            raise ValueError("the inputs of a mapped function must be affine in the variables, "
                             "with coefficients independent of the parameters")
        return ca.Function("input_jacobian", [x, p], [A])(0, 0)

    def derivatives(self):
        """The interval's Jacobian dy/dw, its vector-Jacobian product w_bar = (dy/dw)^T y_bar
        and its Hessian hess_w (mu^T y), as functions of one interval."""
        w = self.flat.sx_in(0) if self.flat.is_a("SXFunction") else self.flat.mx_in(0)
        y = self.flat(w)
        y_bar = type(w).sym("y_bar", y.numel())
        return (ca.Function("interval_jacobian", [w], [ca.jacobian(y, w)]),
                ca.Function("interval_vjp", [w, y_bar], [ca.jtimes(y, w, y_bar, True)]),
                ca.Function("interval_hessian", [w, y_bar],
                            [ca.hessian(ca.dot(y_bar, y), w)[0]]))


class SparseNLP:
    """Variables, parameters, constraints and objective; ``solver`` builds the IPOPT solver."""

    def __init__(self):
        self._x: list[ca.MX] = []          # scaled unknowns, one column symbol per variable
        self._x0 = np.zeros(0)             # their initial values
        self._p: list[ca.MX] = []
        self._p_value: list[np.ndarray] = []
        self._g: list[tuple[ca.MX, ca.MX, ca.MX]] = []       # (rows, lower, upper)
        self._bounds: list[tuple[ca.MX, ca.MX, ca.MX]] = []  # (expression, lower, upper)
        self._blocks: list[_Block] = []
        self.f = ca.MX(0)

    # -- declaring ---------------------------------------------------------------------------
    def variable(self, rows: int, cols: int = 1, scale=1.0) -> ca.MX:
        """A rows x cols variable in its own units, the NLP's unknown being it / ``scale``."""
        n = rows * cols
        sym = ca.MX.sym(f"x{len(self._x)}", n)
        scale = np.broadcast_to(np.asarray(scale, dtype=float), (rows, cols)).ravel(order="F")
        self._x.append(sym)
        self._x0 = np.concatenate([self._x0, np.zeros(n)])
        return ca.reshape(ca.DM(scale) * sym, rows, cols)

    def parameter(self, size: int = 1) -> ca.MX:
        sym = ca.MX.sym(f"p{len(self._p)}", size)
        self._p.append(sym)
        self._p_value.append(np.zeros(size))
        return sym

    def set_value(self, parameter: ca.MX, value) -> None:
        k = next(i for i, s in enumerate(self._p) if s is parameter)
        self._p_value[k] = np.broadcast_to(np.asarray(value, dtype=float),
                                           self._p_value[k].shape).copy()

    def subject_to(self, rows, lower=0.0, upper=None) -> None:
        """lower <= rows <= upper (upper = lower when omitted), bounds broadcast."""
        rows = ca.vec(ca.MX(rows))
        upper = lower if upper is None else upper
        self._g.append((rows, _broadcast(lower, rows.numel()), _broadcast(upper, rows.numel())))

    def bound(self, variables, lower, upper) -> None:
        """lower <= variables <= upper as simple bounds; ``variables`` are entries of
        declared variables (checked when the solver is built)."""
        variables = ca.vec(ca.MX(variables))
        n = variables.numel()
        self._bounds.append((variables, _broadcast(lower, n), _broadcast(upper, n)))

    def mapped(self, fn: ca.Function, args) -> list[ca.MX]:
        """fn applied to each column of the ``args`` (matrices with one column per
        interval, affine in the variables); its outputs, one column per interval."""
        N = args[0].shape[1]
        W = ca.vertcat(*[ca.MX(a) for a in args])
        kind = ca.SX if fn.is_a("SXFunction") else ca.MX
        w = kind.sym("w", W.shape[0])
        offsets = np.cumsum([0] + [fn.numel_in(i) for i in range(fn.n_in())])
        outs = fn(*[ca.reshape(w[a:b], fn.size_in(i))
                    for i, (a, b) in enumerate(zip(offsets[:-1], offsets[1:]))])
        outs = list(outs) if isinstance(outs, (tuple, list)) else [outs]
        outs = [ca.vec(o) for o in outs]
        flat = ca.Function(f"{fn.name()}_flat", [w], [ca.vertcat(*outs)])
        n_y = flat.size1_out(0)
        Y = ca.MX.sym(f"y{len(self._blocks)}", n_y * N)
        self._blocks.append(_Block(flat, W, Y))
        stacked, offset = ca.reshape(Y, n_y, N), 0
        result = []
        for out in outs:
            result.append(stacked[offset:offset + out.shape[0], :])
            offset += out.shape[0]
        return result

    def minimize(self, f) -> None:
        self.f = ca.MX(f)

    def set_initial(self, variable_entries, value) -> None:
        """Initial values (own units) of entries of declared variables."""
        idx, coef = self._entries(ca.vec(ca.MX(variable_entries)))
        self._x0[idx] = np.asarray(value, dtype=float).ravel(order="F") / coef

    # -- assembled -----------------------------------------------------------------------------
    @property
    def x(self) -> ca.MX:
        return ca.vertcat(*self._x)

    @property
    def p(self) -> ca.MX:
        return ca.vertcat(*self._p) if self._p else ca.MX(0, 1)

    def evaluator(self, exprs: list) -> ca.Function:
        """(x, p) -> exprs, the mapped outputs in them computed."""
        with_Y = ca.Function("with_Y", [self.x, self.p, *[b.Y for b in self._blocks]], exprs)
        out = with_Y.call([self.x, self.p, *[b.value() for b in self._blocks]])
        return ca.Function("evaluate", [self.x, self.p], out)

    def _entries(self, variables: ca.MX):
        """Index into x and coefficient of each entry of ``variables`` (each must be one
        scaled unknown)."""
        x = self.x
        J = ca.Function("entries", [x, self.p], [ca.jacobian(variables, x), variables])
        jac, at0 = J(np.zeros(x.numel()), np.zeros(self.p.numel()))
        jac = jac.sparse().tocsr()
        jac.eliminate_zeros()
        if (np.diff(jac.indptr) != 1).any() or np.abs(np.asarray(at0)).max(initial=0) > 0 \
                or (jac.data <= 0).any():
            raise ValueError("a simple bound must apply to entries of declared variables")
        return jac.indices, jac.data

    @functools.cached_property
    def tier(self) -> native.Tier:
        """Every block's interval functions (flat, Jacobian, vector-Jacobian product,
        Hessian), interpreted or compiled (``native.Tier``), one for all the NLP's solvers:
        their solves together pay for the compilation, and all switch to it."""
        functions = [f for b in self._blocks for f in (b.flat, *b.derivatives())]
        return native.Tier(functions, [native.Recipe.of(f) for f in functions])

    def solver(self, ipopt: dict, name: str = "ocp") -> "_Solver":
        return _Solver(self, ipopt, name)


class _Solver:
    """IPOPT on the assembled NLP, with the chain-rule derivatives of the module doc; its
    interval functions compiled (``SparseNLP.tier``) when the cache holds them or once
    compiling has paid, the solver then assembled again on them (the same numbers)."""

    def __init__(self, nlp: SparseNLP, ipopt: dict, name: str):
        self.nlp, self.ipopt, self.name = nlp, ipopt, name
        _, lbg, ubg = (ca.vertcat(*column) for column in zip(*(nlp._g or [(ca.MX(0, 1),) * 3])))
        self.bounds_of = ca.Function("bounds", [nlp.p], [lbg, ubg, *[e for b in nlp._bounds
                                                                    for e in b[1:]]])
        self.entries = [nlp._entries(b[0]) for b in nlp._bounds]
        self.tier = nlp.tier
        self.solver, self._on = self._assembled(self.tier.current), self.tier.current

    def _assembled(self, functions: list[ca.Function]):
        """nlpsol on the interval functions ``functions`` (flat, Jacobian, vector-Jacobian
        product, Hessian of each block)."""
        nlp = self.nlp
        x, p, blocks = nlp.x, nlp.p, nlp._blocks
        g = ca.vertcat(*[rows for rows, _, _ in nlp._g]) if nlp._g else ca.MX(0, 1)
        f = nlp.f
        # the rest of the NLP, differentiated by CasADi with the mapped outputs Y symbols;
        # one function per NLP callback (a call computes all its function's outputs)
        Ys = [b.Y for b in blocks]
        Y = ca.vertcat(*Ys)
        sigma, lam = ca.MX.sym("sigma"), ca.MX.sym("lambda", g.numel())
        L = sigma * f + ca.dot(lam, g)
        L_x, L_Y = ca.gradient(L, x), ca.gradient(L, Y)
        objective = ca.Function("objective", [x, p, *Ys],
                                [f, ca.gradient(f, x), ca.jacobian(f, Y)])
        constraints = ca.Function("constraints", [x, p, *Ys],
                                  [g, ca.jacobian(g, x), ca.jacobian(g, Y)])
        second = ca.Function("second_order", [x, p, *Ys, sigma, lam],
                             [ca.jacobian(L_x, x), ca.jacobian(L_x, Y), ca.jacobian(L_Y, Y), L_Y])
        per_block = [functions[4 * k:4 * k + 4] for k in range(len(blocks))]
        Yv = [ca.vec(b.map(fns[0])(b.W)) for b, fns in zip(blocks, per_block)]
        f_, f_x, f_Y = objective(x, p, *Yv)
        g_, g_x, g_Y = constraints(x, p, *Yv)
        L_xx, L_xY, L_YY, mu = second(x, p, *Yv, sigma, lam)
        # each block's part: A = dW/dx (constant), its intervals' derivatives
        grad, H, M_x, offset = f_x, L_xx, [], 0
        for b, (_, jacobian, vjp, hessian) in zip(blocks, per_block):
            n = b.Y.numel()
            A = b.input_jacobian(x, p)
            # the objective's gradient by one reverse sweep per interval
            y_bar = ca.reshape(f_Y[:, offset:offset + n].T, -1, b.N)
            grad += A.T @ ca.vec(b.map(vjp)(b.W, y_bar))
            M_x.append(_blockdiag(b.map(jacobian)(b.W), jacobian.sparsity_out(0), b.N) @ A)
            mu_b = ca.reshape(mu[offset:offset + n], -1, b.N)
            H += A.T @ _blockdiag(b.map(hessian)(b.W, mu_b), hessian.sparsity_out(0), b.N) @ A
            offset += n
        M_x = ca.vertcat(*M_x) if M_x else ca.MX(0, x.numel())
        jac = g_x + g_Y @ M_x
        cross = L_xY @ M_x
        H = ca.triu(H + cross + cross.T + M_x.T @ L_YY @ M_x)
        options = {"print_time": False, "ipopt": self.ipopt,
                   "grad_f": ca.Function("grad_f", [x, p], [f_, grad]),
                   "jac_g": ca.Function("jac_g", [x, p], [g_, jac]),
                   "hess_lag": ca.Function("hess_lag", [x, p, sigma, lam], [H])}
        return ca.nlpsol(self.name, "ipopt", {"x": x, "p": p, "f": f_, "g": g_}, options)

    def __call__(self):
        """Solve from the NLP's initial values and parameter values."""
        if self._on is not self.tier.current:    # compiled since, after a solve of any solver
            self.solver, self._on = self._assembled(self.tier.current), self.tier.current
        nlp = self.nlp
        pv = np.concatenate(nlp._p_value) if nlp._p_value else np.zeros(0)
        lbg, ubg, *bounds = [np.asarray(v, dtype=float).ravel() for v in self.bounds_of(pv)]
        n = nlp.x.numel()
        lbx, ubx = np.full(n, -np.inf), np.full(n, np.inf)
        for (idx, coef), lo, up in zip(self.entries, bounds[0::2], bounds[1::2]):
            np.maximum.at(lbx, idx, lo / coef)
            np.minimum.at(ubx, idx, up / coef)
        start = time.perf_counter()
        sol = self.solver(x0=nlp._x0, p=pv, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = self.solver.stats()
        self.tier.charge(time.perf_counter() - start)   # compiled, if paid: the next solves
        return stats, Solution(nlp, np.asarray(sol["x"]).ravel(), pv,
                               np.asarray(sol["g"]).ravel(), lbg, ubg)


@dataclass
class Solution:
    """The NLP's last iterate: ``solution(expr)`` is the value of any expression of the
    variables and parameters there (mapped outputs included); g and its bounds as solved."""

    nlp: SparseNLP
    x: np.ndarray
    p: np.ndarray
    g: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray

    def __call__(self, expr) -> np.ndarray:
        value = self.nlp.evaluator([ca.MX(expr)])(self.x, self.p)
        return np.asarray(value, dtype=float).reshape(ca.MX(expr).shape, order="F")


def _broadcast(bound, n: int) -> ca.MX:
    bound = ca.MX(bound) if not isinstance(bound, ca.MX) else bound
    if bound.numel() == 1:
        return ca.repmat(bound, n, 1)
    if bound.numel() != n:
        raise ValueError(f"a bound of {bound.numel()} entries on {n} rows")
    return ca.vec(bound)


def _blockdiag(mapped: ca.MX, local: ca.Sparsity, N: int) -> ca.MX:
    """The map's output (local blocks side by side) as the block diagonal: the nonzeros
    are in the same column-major order in both."""
    return ca.sparsity_cast(mapped, ca.diagcat(*[local] * N))
