"""The synthesis inequalities over a box of uncertain parameters (issue 20, item 4).

Over the box (``box.py``) the design model is the descriptor system E(rho) x' = A(u, a_x, rho)
x + b(rho) T_sigma, rho constant in time.  One gain K(u) must serve every vehicle of the box
(the controller does not know the rider), so Q(u) and Y(u) = K(u) Q(u) do not depend on rho.
With V = x^T Q(u)^-1 x and the closed loop x' = E^-1 (A - b K) x, V decreases at rate 2 alpha
when E^-1 (A - b K) Q + Q (A - b K)^T E^-T - a_x Q' + 2 alpha Q < 0, and the congruence with E
(nonsingular: det E > 0 is shown by its Bernstein coefficients, ``box.nonsingular``) gives
the inequality

    A Q E^T + E Q A^T - b Y E^T - E Y^T b^T - a_x E Q'(u) E^T + 2 alpha E Q E^T  <=  -eps I,

linear in (Q, Y) because E is known: a polynomial in (u, a_x, rho) on each cell, imposed on
its Bernstein coefficients.  With no uncertain parameter E = I and it is the inequality of
``synthesis.py``.  The limits (swing angle, torque, initial roll) are on Q and Y alone, so
they are those of ``synthesis.py`` unchanged.

The gain is designed in the model's coordinates, where the tyre state is the slip; the
paper's (and the controller's) coordinates carry the tyre's lateral force N C_lambda s instead,
and N C_lambda depends on the rider's mass and the tyre's stiffness.  The schedule written
in the paper's coordinates is the model's gain at the box's centre, so where the box moves
N C_lambda the implemented gain on the tyre forces is the model's scaled by the ratio: the
synthesis proposes over the box, and ``box_certificate.certify_over_box`` on the full model
(rider lean free) decides.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..stabilisers.active import CONTROLLED_STATES, active_vehicle
from ..vehicle.overrides import with_rider_lean
from . import bernstein
from .box import BoxForm, box_cells, monomials, nonsingular, region_form
from .box_lyapunov import dual_polynomial
from .region import Region
from .synthesis_lmis import SynthesisLMIs, balanced_start, passive_gain
from .uncertainty import MAX_UNCERTAIN, Uncertainty

__all__ = ["BoxSynthesisLMIs", "cell_polynomial"]

@dataclass(frozen=True)
class _CentreCoordinates:
    """The coordinate change x_paper = T(u, a_x, rho_centre) x at the box's centre, in the
    interface ``SynthesisLMIs.schedule`` reads (``lpv.LPVModel``'s)."""

    form: BoxForm

    @property
    def state_names(self) -> tuple[str, ...]:
        return self.form.state_names

    def coordinates(self, u: float, a: float) -> np.ndarray:
        point = np.concatenate([[u, a], np.full(len(self.form.uncertainty), 0.5)])
        return self.form.matrices(point, self.form.piece_at(u, a, point[2:]))[2][0]


@dataclass(frozen=True)
class BoxSynthesisLMIs(SynthesisLMIs):
    """``SynthesisLMIs`` over a box: its cells are ``box.BoxCell``s (E and the open loop A),
    with b's Bernstein coefficients beside each (``b_cells``)."""

    b_cells: tuple = ()
    uncertainty: Uncertainty = Uncertainty()

    @classmethod
    def of_box(cls, vehicle, region: Region, limits, uncertainty: Uncertainty, *, nodes,
               decay, margin, passive, box_pieces: int = 1):
        if not 2 <= nodes <= 65:
            raise ParameterError(f"nodes = {nodes}: must be from 2 to 65 speeds")
        if not 1 <= len(uncertainty) <= MAX_UNCERTAIN:
            raise ParameterError(f"uncertain: {len(uncertainty)} parameters; a synthesis over "
                                 f"a box takes 1 to {MAX_UNCERTAIN}")
        if not 1 <= box_pieces <= 4:
            raise ParameterError(f"box_pieces = {box_pieces}: must be from 1 to 4 per "
                                 "parameter")
        if limits.disturbance is not None:
            raise ParameterError("limits.disturbance: not with uncertain parameters (the "
                                 "disturbance's column moves with the box; bound it on the "
                                 "exact vehicle)")
        form = _design_form(vehicle, uncertainty, region)
        if form.state_names != CONTROLLED_STATES:
            raise ParameterError(f"synthesis needs the states {', '.join(CONTROLLED_STATES)}")
        coordinates = _CentreCoordinates(form)
        edges = np.linspace(*region.speed_range, nodes)
        j = form.input_names.index("swing_torque")
        centre = np.full(len(uncertainty), 0.5)
        middle = [0.5 * sum(region.speed_range), 0.5 * sum(region.acceleration_range)]
        E0, A0, _, B0 = form.matrices(np.concatenate([middle, centre]),
                                      form.piece_at(*middle, centre))
        scale = balanced_start(np.linalg.solve(E0[0], A0[0]),
                               np.linalg.solve(E0[0], B0[0][:, [j]]))
        cells = box_cells(form, None, region, edges=edges, box_pieces=box_pieces,
                          scales=itertools.repeat(scale))
        k_balanced = None if passive is None else \
            passive_gain(coordinates, passive, edges, region.acceleration_range) * scale
        unknowns, x0, c_sigma = SynthesisLMIs.unknowns_and_vectors(
            coordinates.state_names, edges, scale, limits, passive is None)
        return cls(coordinates, edges, tuple(cells), scale, None, None, unknowns, k_balanced,
                   x0, c_sigma, decay, margin,
                   tuple(_b_coefficients(form, cell, j) for cell in cells), uncertainty)

    def stability_blocks(self, Qs, Ys):
        """Every Bernstein block of the decrease condition over the box (module text; numpy,
        batched over leading axes)."""
        out = []
        for cell, b in zip(self.cells, self.b_cells):
            ia = int(np.searchsorted(self.edges, cell.speed_range[0]))
            ib = int(np.searchsorted(self.edges, cell.speed_range[1]))
            out += _cell_blocks(cell, b, (Qs[ia], Qs[ib]), (Ys[ia], Ys[ib]), self.decay)
        return out

    def check(self, Qs, Ys, limits) -> list[str]:
        """``SynthesisLMIs.check``, and E nonsingular on every cell (det E > 0)."""
        return super().check(Qs, Ys, limits) + [
            f"{cell.speed_range[0]:g}-{cell.speed_range[1]:g} m/s: det E > 0 not shown (E may "
            "be singular)" for cell in self.cells if not nonsingular(cell.E, 2 + len(cell.box))]


def _design_form(vehicle, uncertainty: Uncertainty, region: Region) -> BoxForm:
    """The design model's (rider lean locked) form over the box for ``region``."""
    return region_form(active_vehicle(with_rider_lean(vehicle, "locked")), uncertainty, region,
                       "synthesise")


def _b_coefficients(form: BoxForm, cell, j: int) -> np.ndarray:
    """b(rho)'s Bernstein coefficients on ``cell`` in its balanced coordinates, shaped as
    its E ((1, 1, e_1+1, ..., 1, n, 1))."""
    degrees = (0, 0, *form.degrees["B"][2:])
    local = [np.linspace(0, 1, d + 1) if d else np.array([0.0]) for d in degrees]
    grid = np.stack(np.meshgrid(*local, indexing="ij"), axis=-1).reshape(-1, len(degrees))
    values = np.array([monomials(form.pieces[cell.piece][3], cell.physical(x)[None, :])[0]
                       for x in grid])[:, :, j] / cell.scale
    shape = tuple(d + 1 for d in degrees) + (1, len(cell.scale), 1)
    return bernstein.tensor_coefficients(values.reshape(shape), len(degrees))


def _cell_blocks(cell, b, Q_ends, Y_ends, decay: float) -> list:
    """The decrease condition's Bernstein coefficients on one cell as a list of blocks, Q
    and Y affine in u between ``Q_ends`` and ``Y_ends`` (each batched over a leading axis,
    or not)."""
    total = cell_polynomial(cell, b, Q_ends, Y_ends, decay)
    blocks = list(total.reshape((-1,) + total.shape[2 + len(cell.box):]))
    return blocks if np.ndim(Q_ends[0]) == 3 else [blk[0] for blk in blocks]


def cell_polynomial(cell, b, Q_ends, Y_ends, decay: float) -> np.ndarray:
    """The decrease condition's left side on one cell (module text) as a tensor of
    Bernstein coefficients over the cell's coordinates, with a batch axis before the
    matrices (of length 1 when ``Q_ends`` are not batched)."""
    dims = 2 + len(cell.box)
    batched = np.ndim(Q_ends[0]) == 3

    def affine_in_u(ends):    # (2, 1, ..., 1, batch, rows, cols): the cells' batch axis
        ends = np.broadcast_arrays(*(np.asarray(e) if batched else np.asarray(e)[None]
                                     for e in ends))
        return np.stack(ends).reshape((2,) + (1,) * (dims - 1) + ends[0].shape)
    return dual_polynomial(cell, affine_in_u(Q_ends), decay, True,
                           (b, affine_in_u(Y_ends)))
