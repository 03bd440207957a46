"""Gains synthesised over a box of uncertain parameters (issue 20, item 4).

Checked against first principles: the Bernstein form of the descriptor decrease condition
against the matrices evaluated directly inside a cell; a decay rate the box synthesis promises
(V = x^T Q^-1 x decays at 2 alpha, so every eigenvalue has real part <= -alpha) met at every
corner of the box by each corner vehicle's own exact linear model, where gains synthesised on
the nominal vehicle alone miss it; a sizing over a box needing at least the nominal vehicle's
angular momentum (the box contains it); and bad input refused with the reason."""

import itertools
import json
import math

import numpy as np
import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.problems.synthesis import load_problem
from gyrodesign.robust import bernstein
from gyrodesign.robust.box import nonsingular
from gyrodesign.robust.box_certificate import certify_over_box, verify_file
from gyrodesign.robust.box_synthesis import BoxSynthesisLMIs, cell_polynomial
from gyrodesign.robust.lmi_sizing import minimum_momentum_lmi
from gyrodesign.robust.lpv import lpv_form
from gyrodesign.robust.region import Region
from gyrodesign.robust.synthesis import Limits, Synthesis, synthesise
from gyrodesign.robust.uncertainty import Uncertainty, parse_uncertain
from gyrodesign.stabilisers.active import CONTROLLED_STATES, active_vehicle
from gyrodesign.vehicle.io import load_vehicle
from gyrodesign.vehicle.overrides import with_rider_lean

RIDER_AND_FRONT = ("rider.scaled_mass=21.875:52.5", "front_tyre.cornering_stiffness=-20%:+20%")


def _box(vehicle, *specs):
    return Uncertainty(tuple(parse_uncertain(s, vehicle) for s in specs))


def _spd(rng, n):
    M = rng.normal(size=(n, n))
    return M @ M.T + n * np.eye(n)


def test_the_decrease_condition_over_the_box_is_the_polynomial_it_claims(paper_like):
    box = _box(paper_like, "rear_tyre.cornering_stiffness=-20%:+20%",
               "front_tyre.relaxation_length=-20%:+20%")
    decay, region = 0.4, Region((20.0, 40.0), (-2.0, 0.0))      # braking: u moves
    lmis = BoxSynthesisLMIs.of_box(paper_like, region, Limits(), box, nodes=2, decay=decay,
                                   margin=1e-3, passive=None)
    form, n, rng = lmis.lpv.form, lmis.n, np.random.default_rng(5)
    Qs, Ys = [_spd(rng, n) for _ in range(2)], [rng.normal(size=(1, n)) for _ in range(2)]
    j = form.input_names.index("swing_torque")
    for cell, b in zip(lmis.cells, lmis.b_cells):
        total = cell_polynomial(cell, b, Qs, Ys, decay)
        u_a, width = cell.speed_range[0], cell.speed_range[1] - cell.speed_range[0]
        for x in rng.uniform(0, 1, (4, 2 + len(box))):
            point = cell.physical(x)
            E, A, _, B = (M[0] for M in form.matrices(point, cell.piece))
            D = np.diag(cell.scale)
            E, A = np.linalg.solve(D, E @ D), np.linalg.solve(D, A @ D)
            b_col = np.linalg.solve(D, B[:, [j]])
            t = (point[0] - u_a) / width
            Q, Y = (1 - t) * Qs[0] + t * Qs[1], (1 - t) * Ys[0] + t * Ys[1]
            dQ = (Qs[1] - Qs[0]) / width
            M = A @ Q @ E.T - b_col @ Y @ E.T
            direct = M + M.T + E @ (2 * decay * Q - point[1] * dQ) @ E.T
            got = bernstein.tensor_evaluate(total, x, 2 + len(box))[0]
            np.testing.assert_allclose(got, direct, atol=1e-9 * np.abs(direct).max())


def _worst_real_part(vehicle, syn: Synthesis, reference_lpv, region: Region) -> float:
    """The largest real part of the design model of ``vehicle`` closed by the synthesis's
    gain in the model's coordinates (the schedule mapped back by ``reference_lpv``'s T, the
    one it was written with), at the node speeds (where K = Y Q^-1 exactly)."""
    lpv = lpv_form(active_vehicle(with_rider_lean(vehicle, "locked")), region)
    rows = [lpv.state_names.index(s) for s in CONTROLLED_STATES]
    j = lpv.input_names.index("swing_torque")
    worst = -np.inf
    for u in syn.nodes:
        K = syn.schedule.at(np.array([u]), np.array([0.0]))[0] \
            @ reference_lpv.coordinates(u, 0.0)[rows]
        A = lpv.matrix(lpv.pieces[lpv.piece_at(u, 0.0)][0], u, 0.0)[0] - lpv.B[:, [j]] @ K[None]
        worst = max(worst, float(np.linalg.eigvals(A).real.max()))
    return worst


def test_the_box_synthesis_meets_its_decay_rate_at_every_corner_where_the_nominal_misses(
        paper_like):
    box, region, decay = _box(paper_like, *RIDER_AND_FRONT), Region((20.0, 40.0)), 1.0
    robust = synthesise(paper_like, region, nodes=2, decay=decay, uncertainty=box)
    nominal = synthesise(paper_like, region, nodes=2, decay=decay)
    assert robust.feasible and nominal.feasible
    assert robust.uncertainty == tuple(box.to_dict()) and "every vehicle of the box" in \
        robust.assumptions()
    design = lambda v: lpv_form(active_vehicle(with_rider_lean(v, "locked")), region)  # noqa
    centre, exact = design(box.vehicle_at(paper_like, [0.5, 0.5])), design(paper_like)
    robust_worst, nominal_worst = [], []
    for rho in itertools.product((0.0, 1.0), repeat=2):
        corner = box.vehicle_at(paper_like, rho)
        robust_worst.append(_worst_real_part(corner, robust, centre, region))
        nominal_worst.append(_worst_real_part(corner, nominal, exact, region))
    assert max(robust_worst) <= -decay * (1 - 1e-6), robust_worst
    assert max(nominal_worst) > -decay * 0.99, nominal_worst   # measured -0.949 at (0, 1)
    again = Synthesis.from_dict(robust.to_dict())
    assert again.uncertainty == robust.uncertainty


def test_a_sizing_over_the_box_needs_at_least_the_nominal_momentum(paper_like):
    region = Region((5.0, 20.0))    # measured: 15.8 N m s nominal, 16.8 over the box
    limits = Limits(math.radians(20.0), 100.0, math.radians(2.0))
    box = _box(paper_like, "front_tyre.cornering_stiffness=-20%:+20%")
    common = dict(bounds=(5.0, 200.0), tolerance=0.1, nodes=2, probes=0)
    nominal = minimum_momentum_lmi(paper_like, region, limits, **common)
    robust = minimum_momentum_lmi(paper_like, region, limits, uncertainty=box, **common)
    assert nominal.found and robust.found and nominal.angular_momentum > 5.0  # not the bound
    # the box contains the nominal vehicle, so gains for the box serve it: the nominal
    # bisection's answer is at most the box's, up to the bisection's tolerance
    assert nominal.angular_momentum <= robust.angular_momentum * (1 + common["tolerance"])
    assert robust.synthesis.uncertainty == tuple(box.to_dict())


@pytest.mark.parametrize("call, message", [
    (lambda v, box: synthesise(v, Region((20.0, 40.0)), uncertainty=box,
                               limits=Limits(disturbance="steer_torque",
                                             disturbance_to_swing=0.05)),
     "limits.disturbance: not with uncertain parameters"),
    (lambda v, box: synthesise(v, Region((20.0, 40.0), (-2.0, 0.0)), uncertainty=box),
     "synthesise at one acceleration or without uncertain masses"),
    (lambda v, box: synthesise(v, Region((20.0, 40.0)), uncertainty=box, box_pieces=5),
     "box_pieces = 5: must be from 1 to 4"),
    (lambda v, box: minimum_momentum_lmi(
        v, Region((20.0, 40.0)), Limits(),
        uncertainty=_box(v, "gyroscope.spin_speed_rpm=5000:9000")),
     "a gyroscope field cannot be uncertain in a sizing"),
])
def test_bad_box_synthesis_input_is_refused_with_the_reason(paper_like, call, message):
    with pytest.raises(ParameterError, match=message):
        call(paper_like, _box(paper_like, *RIDER_AND_FRONT))


def _problem(tmp_path, uncertain: str, kind: str = "synthesis") -> str:
    path = tmp_path / "p.toml"
    path.write_text(f'kind = "{kind}"\nvehicle = "reference"\nuncertain = {uncertain}\n'
                    '[region]\nspeeds = "20:40"\n')
    return str(path)


@pytest.mark.parametrize("uncertain, message", [
    ('["rider.nonsense=1:2"]', "rider.nonsense"),
    ('["front_tyre.cornering_stiffness=2:1"]', "LOW < HIGH"),
    ('"rider.scaled_mass=30:40"', "must be a list of 'FIELD=LOW:HIGH' texts"),
    ('["a=1:2", "b=1:2", "c=1:2", "d=1:2", "e=1:2"]', "uncertain"),
])
def test_a_problem_files_uncertain_fields_are_checked_on_loading(tmp_path, uncertain, message):
    with pytest.raises(ParameterError, match=message) as info:
        load_problem(_problem(tmp_path, uncertain))
    assert "\n" not in str(info.value) and "p.toml" in str(info.value)


def test_a_problem_files_box_is_read_against_its_vehicle(tmp_path, reference):
    spec = load_problem(_problem(tmp_path, '["front_tyre.cornering_stiffness=-20%:+20%"]'))
    (p,) = spec.uncertainty().parameters
    nominal = reference.front_tyre.cornering_stiffness
    assert (p.low, p.high) == pytest.approx((0.8 * nominal, 1.2 * nominal))


def _tensor(matrix_of_rho, degree=1):
    """Bernstein coefficients over (u, a, rho) of a matrix polynomial of ``degree`` in rho,
    shaped as a ``box.BoxCell``'s E."""
    values = np.array([matrix_of_rho(r) for r in np.linspace(0, 1, degree + 1)])
    return bernstein.tensor_coefficients(values.reshape((1, 1, degree + 1, 1) + values.shape[1:]),
                                         3)


def test_nonsingularity_is_shown_by_the_determinant_not_the_symmetric_part():
    # det = 1 + rho > 0 on [0, 1] though E + E^T is indefinite (eigenvalue 2 - 4 rho < 0)
    assert nonsingular(_tensor(lambda r: np.array([[1.0, 4.0 * r + 2.0], [0.0, 1.0 + r]])), 3)
    # det = 1 - 2 rho vanishes at rho = 1/2
    assert not nonsingular(_tensor(lambda r: np.diag([1.0, 1.0 - 2.0 * r])), 3)
    # two rows of degree 1, so det of degree 2: 1 - rho + rho^2 >= 3/4
    assert nonsingular(_tensor(lambda r: np.array([[1.0 - r, -r], [r, 1.0]])), 3)
    # det = (1 - 2.2 rho)^2 vanishes at rho = 1/2.2 though it is 1 and 1.44 at the ends (a
    # degree-1 reading of det, one row's degree, would miss it)
    assert not nonsingular(_tensor(lambda r: np.array([[1.0 - 2.2 * r, 0.0],
                                                       [0.0, 1.0 - 2.2 * r]])), 3)


# -- the dual form: the synthesis's own Lyapunov function, on the full model ---------------------

@pytest.fixture(scope="module")
def calibrated_box(tmp_path_factory):
    """The gains synthesised over the rider x tyres box on the calibrated reading, and their
    certificate in the dual form on the full model (rider lean free), saved."""
    vehicle = load_vehicle("paper_calibrated")
    box = _box(vehicle, "rider.scaled_mass=21.875:52.5", "rear_tyre.cornering_stiffness=-20%:+20%",
               "front_tyre.cornering_stiffness=-20%:+20%")
    region = Region((20.0, 60.0))
    syn = synthesise(vehicle, region, nodes=3, uncertainty=box,
                     limits=Limits(math.radians(20.0), 100.0, math.radians(2.0)))
    assert syn.feasible, syn.verdict
    dual = certify_over_box(vehicle, syn.schedule, region, box, pieces=1, p_over_box="dual")
    path = tmp_path_factory.mktemp("dual") / "cert.json"
    dual.save(path)
    return vehicle, box, region, syn, dual, path


def test_the_dual_form_proves_the_synthesised_gains_where_one_P_over_the_box_does_not(
        calibrated_box):
    vehicle, box, region, syn, dual, _ = calibrated_box
    assert dual.proved and "x^T Q^-1 x" in dual.statement()
    # V = x^T E^T P E x with one P is another class (E^-T Q^-1 E^-1 is rational in the box):
    # measured not proved here, with no counterexample (the gains are stable: dual above)
    common = certify_over_box(vehicle, syn.schedule, region, box, pieces=1, p_over_box="common",
                              search=False)
    assert not common.proved


def _halved_at_first_corner(P):
    P = np.array(P)
    P[0, 0] *= 0.5
    return P.tolist()


@pytest.mark.parametrize("what, change", [
    (None, lambda d: None),
    ("Q read as the primal form's P", lambda d: d.__setitem__("p_over_box", "common")),
    ("Q halved at one node", lambda d: d.__setitem__("P", _halved_at_first_corner(d["P"]))),
])
def test_a_dual_certificate_file_verifies_and_tampering_is_refused(calibrated_box, tmp_path,
                                                                   what, change):
    vehicle, *_, path = calibrated_box
    data = json.loads(path.read_text())
    change(data)
    out = tmp_path / "cert.json"
    out.write_text(json.dumps(data))
    assert verify_file(out, vehicle).valid is (what is None), what
