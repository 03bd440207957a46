"""Certificates over a box of uncertain parameters (issue 20, items 1-3).

Checked against first principles: the tensor Bernstein algebra against direct evaluation and
finite differences; the LPV form over the box against each vehicle's own exact LPV form
(itself checked against the model's linearisation) at random points; a family of oscillators
that a switching law destabilises (so no common quadratic Lyapunov function exists) but that
is stable for every frozen parameter (a parameter-dependent P proves it); a box whose corner is
unstable, refuted there with the eigenvalue recomputed from a fresh linearisation; the exact
eigenvalue sensitivity against finite differences; and forged certificate files."""

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gyrodesign.errors import ParameterError
from gyrodesign.model import linearise, vehicle_model
from gyrodesign.robust import bernstein, box_lyapunov
from gyrodesign.robust.box import BoxCell, box_form
from gyrodesign.robust.box_certificate import (BoxScheduleCertificate, certify_over_box,
                                               verify_file)
from gyrodesign.robust.box_lyapunov import certify_box, verify_box
from gyrodesign.robust.box_search import abscissa
from gyrodesign.robust.lpv import lpv_form
from gyrodesign.robust.lyapunov import Verdict
from gyrodesign.robust.region import Region
from gyrodesign.robust.uncertainty import Uncertainty, parse_uncertain
from gyrodesign.stabilisers.active import active_vehicle, closed_loop, table2_schedule
from gyrodesign.vehicle.overrides import with_overrides


def _box(vehicle, *specs):
    return Uncertainty(tuple(parse_uncertain(s, vehicle) for s in specs))


# -- the tensor Bernstein algebra ----------------------------------------------------------------

def test_tensor_products_elevations_and_derivatives_are_the_polynomials_they_claim():
    rng = np.random.default_rng(3)
    X, Y = rng.normal(size=(3, 2, 4, 1, 3, 3)), rng.normal(size=(2, 1, 2, 1, 3, 3))
    Z = bernstein.tensor_product(X, Y, 3)
    assert Z.shape[:3] == (4, 2, 5)
    for x in rng.uniform(0, 1, (5, 3)):
        at = lambda C: bernstein.tensor_evaluate(C, x, 3)        # noqa: E731
        np.testing.assert_allclose(at(Z), at(X) @ at(Y), atol=1e-12)
        np.testing.assert_allclose(at(bernstein.tensor_elevate(X, (5, 3, 6), 3)), at(X),
                                   atol=1e-12)
        h = 1e-6
        step = x + np.array([0, h, 0])
        fd = (bernstein.tensor_evaluate(X, step, 3) - at(X)) / h / 2.5
        np.testing.assert_allclose(at(bernstein.tensor_derivative(X, 1, 2.5)), fd, atol=1e-5)
    nodes = np.array([[[bernstein.tensor_evaluate(X, (i / 2, j, k / 3), 3) for k in range(4)]
                       for j in range(2)] for i in range(3)])
    np.testing.assert_allclose(bernstein.tensor_coefficients(nodes, 3), X, atol=1e-12)


# -- the LPV form over the box -------------------------------------------------------------------

def _standard(E, A):
    return np.linalg.solve(E, A)


@pytest.mark.parametrize("specs, acceleration", [
    (("rider.scaled_mass=-20%:+20%", "rear_tyre.cornering_stiffness=-20%:+20%",
      "front_tyre.relaxation_length=-20%:+20%"), 0.0),
    (("front_tyre.cornering_stiffness=-20%:+20%", "gyroscope.spin_speed_rpm=20000:30000"),
     None),
])
def test_the_form_over_the_box_is_each_vehicles_exact_form(paper_like, specs, acceleration):
    """At random points of the box, E^-1 A of the form equals the standard form of the
    vehicle at those parameter values (its own LPV form, exact to the model): < 1e-10."""
    vehicle = active_vehicle(paper_like)
    box = _box(vehicle, *specs)
    form = box_form(vehicle, box, acceleration)
    assert form.residual < 1e-10
    rng = np.random.default_rng(7)
    for _ in range(3):
        rho = rng.uniform(0, 1, len(box))
        own = lpv_form(box.vehicle_at(vehicle, rho))
        for u in rng.uniform(1.0, 80.0, 2):
            a = 0.0 if acceleration is not None else float(rng.uniform(-6.0, 2.0))
            piece = own.piece_at(u, a)
            assert form.piece_at(u, a, rho) == piece
            E, A = form.matrices(np.concatenate([[u, a], rho])[None, :], piece)[:2]
            mine = _standard(E[0], A[0])
            theirs = own.matrix(own.pieces[piece][0], u, a)[0]
            assert np.abs(mine - theirs).max() < 1e-10 * np.abs(theirs).max()


def test_without_uncertainty_the_box_form_is_the_lpv_form(paper_like):
    vehicle = active_vehicle(paper_like)
    form, exact = box_form(vehicle, Uncertainty()), lpv_form(vehicle)
    for u, a in ((3.0, 0.0), (30.0, 2.0), (60.0, -9.0)):
        piece = exact.piece_at(u, a)
        E, A = form.matrices(np.array([[u, a]]), piece)[:2]
        np.testing.assert_allclose(E[0], np.eye(len(form.state_names)), atol=1e-13)
        theirs = exact.matrix(exact.pieces[piece][0], u, a)[0]
        assert np.abs(A[0] - theirs).max() < 1e-12 * np.abs(theirs).max()


def test_masses_over_an_acceleration_interval_are_refused_with_the_reason(paper_like):
    vehicle = active_vehicle(paper_like)
    box = _box(vehicle, "rider.mass=30:40")
    with pytest.raises(ParameterError, match="rational in the masses"):
        certify_over_box(paper_like, table2_schedule(vehicle), Region((20.0, 40.0), (-1.0, 0.0)),
                         box, pieces=1)


# -- known answers ---------------------------------------------------------------------------------

def _oscillators(k1, k2, c, pieces=1):
    """x'' + c x' + k x = 0, k in [k1, k2] affine in rho: cells in rho (E = I)."""
    cells = []
    for i in range(pieces):
        lo, hi = i / pieces, (i + 1) / pieces
        A = np.zeros((1, 1, 2, 1, 2, 2))
        for j, r in enumerate((lo, hi)):
            A[0, 0, j, 0] = [[0.0, 1.0], [-(k1 + r * (k2 - k1)), -c]]
        E = np.eye(2).reshape(1, 1, 1, 1, 2, 2)
        cells.append(BoxCell((1.0, 2.0), (0.0, 0.0), ((lo, hi),), E, A, "driving", np.ones(2)))
    return cells


def test_stable_for_every_frozen_parameter_but_not_quadratically_stable():
    k1, k2, c = 1.0, 9.0, 0.2
    # every frozen k: x'' + c x' + k x = 0 with c, k > 0 is stable
    for k in np.linspace(k1, k2, 9):
        assert np.linalg.eigvals([[0, 1], [-k, -c]]).real.max() < 0
    # switching k by the state (soft while moving outwards) pumps energy in: a common quadratic
    # Lyapunov function would decrease along it, so none exists
    run = solve_ivp(lambda t, x: [x[1], -(k1 if x[0] * x[1] > 0 else k2) * x[0] - c * x[1]],
                    (0.0, 60.0), [1.0, 0.0], max_step=0.01)
    assert np.hypot(*run.y[:, -1]) > 1e6
    common = certify_box(_oscillators(k1, k2, c), form="frozen-speed", p_over_box="common")
    assert not common.proved and common.verdict is Verdict.NOT_PROVED
    # the dual form's x^T Q^-1 x with one Q is a common quadratic function too (E = I)
    assert not certify_box(_oscillators(k1, k2, c), form="frozen-speed", p_over_box="dual").proved
    dependent = certify_box(_oscillators(k1, k2, c), form="frozen-speed",
                            p_over_box="multilinear")
    assert dependent.proved and verify_box(dependent).ok


def test_lmi_problems_side_by_side_give_the_answers_of_one_after_another(monkeypatch):
    """The groups of cells (one LMI problem each) solved on two threads and on one: the same
    P to the last bit, the same statuses and the same failing cells, in the groups' order;
    the progress counts every problem.  On two threads the least stable group starts first
    (the saddle's; the others, all with eigenvalues of real part -c/2, in their order)."""
    stable = _oscillators(1.0, 9.0, 0.2, pieces=3)
    unstable = _oscillators(-2.0, -1.0, 0.2, pieces=1)[0]     # k < 0: a saddle, no P exists
    unstable = replace(unstable, box=((1.0, 2.0),))            # a sub-box of its own
    cells = stable[:2] + [unstable] + stable[2:]
    groups = [[0], [1], [2], [3]]
    assert box_lyapunov._least_stable_first(cells, groups) == [2, 0, 1, 3]
    answers = []
    for threads in ("1", "2"):
        monkeypatch.setenv("GYRODESIGN_THREADS", threads)
        said = []
        answers.append(certify_box(cells, form="frozen-speed", progress=said.append))
        assert said[0] == f"4 LMI problems, {threads} at a time"
        assert said[-1] == "LMI problems solved: 4/4"
    one, two = answers
    assert one.failing == two.failing == (2,) and not one.proved
    assert one.status == two.status and "infeasible" in one.status
    monkeypatch.setenv("GYRODESIGN_THREADS", "2")
    proved = certify_box(stable, form="frozen-speed")
    monkeypatch.setenv("GYRODESIGN_THREADS", "1")
    assert proved.proved and np.array_equal(proved.P, certify_box(stable, form="frozen-speed").P)


def test_a_forged_P_over_the_box_is_refused():
    cert = certify_box(_oscillators(1.0, 9.0, 0.2), form="frozen-speed")
    assert cert.proved
    common = cert.P.copy()
    common[:, :, :, 1] = common[:, :, :, 0]          # one P for both ends of the box
    assert not verify_box(type(cert)(**{**cert.__dict__, "P": common})).ok
    assert not verify_box(type(cert)(**{**cert.__dict__, "p_over_box": "common"})).ok


@pytest.fixture(scope="module")
def corner(paper_like):
    """Table 2 with the rotor's spin anywhere from 5000 to 30000 rpm, 40-80 m/s."""
    schedule = table2_schedule(active_vehicle(paper_like))
    box = _box(paper_like, "gyroscope.spin_speed_rpm=5000:30000")
    return paper_like, schedule, box, certify_over_box(paper_like, schedule,
                                                        Region((40.0, 80.0)), box, pieces=2)


def test_a_box_with_an_unstable_corner_is_refuted_there(corner):
    vehicle, schedule, box, cert = corner
    assert cert.verdict is Verdict.REFUTED
    ce = cert.counterexample
    assert dict(ce.parameters) == {"gyroscope.spin_speed_rpm": pytest.approx(5000.0)}
    assert ce.eigenvalue.real > 0
    at = box.vehicle_at(vehicle, [0.0])
    lin = closed_loop(linearise(vehicle_model(active_vehicle(at)), [ce.speed]), schedule)
    fresh = np.linalg.eigvals(np.linalg.solve(lin.E[0], lin.A[0]))
    assert np.min(np.abs(fresh - ce.eigenvalue)) < 1e-8 * (1 + abs(ce.eigenvalue))
    nominal = closed_loop(linearise(vehicle_model(active_vehicle(vehicle)), [ce.speed]),
                          schedule)
    assert np.linalg.eigvals(np.linalg.solve(nominal.E[0], nominal.A[0])).real.max() < 0
    assert cert.statement().startswith("refuted:") and "5000" in cert.statement()


def test_the_eigenvalue_sensitivity_is_exact(corner):
    vehicle, schedule, box, cert = corner
    q = np.array([47.0, 0.37])
    value, grad = abscissa(cert.form, schedule, q[0], q[1:])
    # a central difference errs by h^2 f'''/6 and by the eigenvalues' rounding over h: at
    # h = 1e-7 the latter was 1.2e-5 of the box coordinate's derivative on one machine (and
    # within 1e-5 on another); at h = 1e-3, 1e-4 and 1e-5 both agree within 2.5e-8
    for i in range(2):
        e = np.zeros(2)
        e[i] = 1e-4
        up = abscissa(cert.form, schedule, (q + e)[0], (q + e)[1:])[0]
        down = abscissa(cert.form, schedule, (q - e)[0], (q - e)[1:])[0]
        assert grad[i] == pytest.approx((up - down) / 2e-4, rel=1e-7)


# -- the certificate file ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def proved_file(paper_like, tmp_path_factory):
    schedule = table2_schedule(active_vehicle(paper_like))
    box = _box(paper_like, "rider.scaled_mass=-20%:+20%", "rear_tyre.cornering_stiffness=-20%:+20%")
    cert = certify_over_box(paper_like, schedule, Region((20.0, 40.0)), box, pieces=2)
    assert cert.proved, cert.statement()
    path = tmp_path_factory.mktemp("box") / "cert.json"
    cert.save(path)
    return cert, path


def test_a_proved_box_certificate_verifies_and_loads(proved_file, paper_like):
    cert, path = proved_file
    report = verify_file(path, paper_like)
    assert report.valid and report.statement == cert.statement()
    again = BoxScheduleCertificate.load(path)
    assert again.proved and again.to_dict(timing=False) == cert.to_dict(timing=False)


def _tampered(path, tmp_path, change):
    data = json.loads(path.read_text())
    change(data)
    out = tmp_path / "tampered.json"
    out.write_text(json.dumps(data))
    return verify_file(out)


@pytest.mark.parametrize("what, change", [
    ("P changed at one corner", lambda d: d["P"][0][0][0][0][0][0].__setitem__(
        0, d["P"][0][0][0][0][0][0][0] * 0.5)),
    ("a wider box", lambda d: d["uncertain"][0].__setitem__("low", 20.0)),
    ("another vehicle", lambda d: d["vehicle_parameters"]["rider"].__setitem__("mass", 40.0)),
    ("a cell dropped", lambda d: (d["cells"].pop(), d["P"].pop())),
    ("a statement that claims more", lambda d: d.__setitem__(
        "statement", d["statement"].replace("20-40 m/s", "5-40 m/s"))),
    ("a bigger margin claimed than held", lambda d: d.__setitem__("margin", 1e9)),
    ("a bad balancing", lambda d: d["cells"][0].__setitem__(
        "scale", [-1.0] * len(d["cells"][0]["scale"]))),
])
def test_a_tampered_box_certificate_is_refused(proved_file, tmp_path, what, change):
    _, path = proved_file
    assert not _tampered(path, tmp_path, change).valid, what


# -- bad input ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("spec, message", [
    ("rider.mas=1:2", "no such field"),
    ("rider.mass=40:30", "empty interval"),
    ("rider.mass=35:35", "empty interval"),
    ("rider.mass=-1:30", "must be > 0 kg"),
    ("rider.lean=1:2", "not a number"),
    ("rider.inertia=1:2", "not a number"),
    ("rider.mass=1:x", "FIELD=LOW:HIGH"),
    ("rider.mass", "FIELD=LOW:HIGH"),
    ("rider.mass=nan:40", r"\[nan, 40\] kg: .*must be a finite number \(allowed range"),
    ("rider.mass=30:inf", r"must be a finite number \(allowed range"),
    ("rear_tyre.cornering_stiffness=-20%:+20", "both ends percentages"),   # a forgotten %
    ("rear_wheel.mass=-20%:+20%", "the vehicle's value is 0 kg, so a percentage of it is 0"),
])
def test_bad_uncertain_parameters_are_one_line(reference, spec, message):
    with pytest.raises(ParameterError, match=message) as info:
        parse_uncertain(spec, reference)
    assert "\n" not in str(info.value)


def test_percentages_are_of_the_values_size_so_a_negative_value_has_its_lower_end_first(
        reference):
    tilted = with_overrides(reference, {"gyroscope.swing_axis_angle_deg": -30.0})
    one = parse_uncertain("gyroscope.swing_axis_angle_deg=-20%:+20%", tilted)
    assert (one.low, one.high) == pytest.approx((-36.0, -24.0))
    two = parse_uncertain("rear_tyre.cornering_stiffness=-20%:+10%", reference)
    c = reference.rear_tyre.cornering_stiffness
    assert (two.low, two.high) == pytest.approx((0.8 * c, 1.1 * c))


def test_a_field_the_linear_model_does_not_use_in_the_region_is_refused(reference):
    """The front/rear split of a braking force: no force to split at constant speed, so a
    box over it would read as a proof over vehicles it never varied."""
    box = _box(reference, "braking.front_fraction=0.4:0.6")
    with pytest.raises(ParameterError, match="uncertain braking.front_fraction: the linear "
                                             "model at a_x = 0 m/s.2 does not depend on it"):
        box_form(reference, box, 0.0)


def test_a_field_the_model_is_not_polynomial_in_is_named(reference):
    with pytest.raises(ParameterError, match="not a polynomial of degree <= 8 in the "
                                             "uncertain gyroscope.swing_axis_angle_deg"):
        box_form(reference, _box(reference, "gyroscope.swing_axis_angle_deg=0:10"), 0.0)


@pytest.mark.parametrize("entry, message", [
    ({"field": "rider.mass", "low": 30.0, "high": "40"}, "low and high \\(numbers\\)"),
    ({"field": "rider.mass", "low": True, "high": 40.0}, "low and high \\(numbers\\)"),
    ({"field": 3, "low": 30.0, "high": 40.0}, "field \\(text\\)"),
])
def test_a_certificates_box_entries_are_numbers_and_a_field_twice_says_so(entry, message):
    with pytest.raises(ParameterError, match=message):
        Uncertainty.from_dict([entry])
    good = {"field": "rider.mass", "low": 30.0, "high": 40.0, "unit": "kg"}
    with pytest.raises(ParameterError, match="declared twice"):
        Uncertainty.from_dict([good, good])


def test_a_box_declared_twice_or_too_large_is_refused(reference):
    one = parse_uncertain("rider.mass=30:40", reference)
    with pytest.raises(ParameterError, match="declared twice"):
        Uncertainty((one, one))
    five = Uncertainty(tuple(parse_uncertain(f"{f}=-10%:+10%", reference) for f in (
        "rider.mass", "rear_tyre.cornering_stiffness", "front_tyre.cornering_stiffness",
        "rear_tyre.relaxation_length", "front_tyre.relaxation_length")))   # sampled: fine
    with pytest.raises(ParameterError, match="a certificate takes at most 4"):
        certify_over_box(reference, table2_schedule(active_vehicle(reference)),
                         Region((20.0, 40.0)), five)


def test_a_field_the_model_reaches_non_affinely_is_refused(reference):
    box = _box(reference, "rear_wheel.radius=0.29:0.31")
    box.affine_parameters(reference)         # a plain length: affine
    # the model takes 1 / sigma_0^2 of the non-linear spring's scale
    spring = with_overrides(reference, {"gyroscope.swing_spring_scale": 0.5})
    with pytest.raises(ParameterError, match="swing_spring_inverse_square does not depend "
                                             "affinely"):
        _box(spring, "gyroscope.swing_spring_scale=0.4:0.6").affine_parameters(spring)


# -- the dual form with a jerk bound, for the vehicle as given (no uncertain parameter) ----------

@pytest.fixture(scope="module")
def dual_braking(paper_like, tmp_path_factory):
    schedule = table2_schedule(active_vehicle(paper_like))
    cert = certify_over_box(paper_like, schedule, Region((36.0, 44.0), (-4.0, 0.0), jerk=1.0),
                            Uncertainty(()), p_over_box="dual", pieces=2, accel_pieces=4)
    path = tmp_path_factory.mktemp("dual") / "cert.json"
    cert.save(path)
    return cert, path


def test_the_dual_form_proves_braking_under_a_jerk_bound_and_its_file_verifies(dual_braking,
                                                                               paper_like):
    cert, path = dual_braking
    # 36-44 m/s x [-4, 0]: no P(u) proves it without a jerk bound (README)
    assert cert.proved, cert.statement()
    assert "x^T Q^-1 x" in cert.statement() and "|a_x'| <= 1 m/s^3" in cert.statement()
    report = verify_file(path, paper_like)
    assert report.valid and report.statement == cert.statement()


@pytest.mark.parametrize("what, change", [
    ("a larger jerk bound claimed", lambda d: d["region"].__setitem__("jerk_m_s3", 100.0)),
    ("Q read as the primal P", lambda d: d.__setitem__("p_over_box", "common")),
])
def test_a_tampered_dual_certificate_is_refused(dual_braking, tmp_path, what, change):
    _, path = dual_braking
    assert not _tampered(path, tmp_path, change).valid, what


def test_without_uncertain_parameters_only_the_dual_form_goes_over_the_box(paper_like):
    with pytest.raises(ParameterError, match="no uncertain parameter"):
        certify_over_box(paper_like, table2_schedule(active_vehicle(paper_like)),
                         Region((20.0, 30.0)), Uncertainty(()), p_over_box="common")
