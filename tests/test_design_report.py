"""``gyrodesign report design`` (issue 19, item 1): a design report for a vehicle other than the
paper's.  The rules that choose the designs are checked from first principles (the roll moment
m g h summed part by part, the eigenvalues of the chosen unit, critical damping, the set-points'
weights), and the report is run on three shipped vehicles besides the reference: every planned
section is written, none fails, and each names the vehicle."""

import html
import math
import subprocess
import sys

import numpy as np
import pytest

import gyrodesign as gd
from gyrodesign.design_report import (DAMPING_TARGET, REAL_ROOT_MAX, parse_speed_range,
                                      plan_design, run_design_report, with_starting_unit)
from gyrodesign.errors import ParameterError
from gyrodesign.stabilisers.active import DENSE
from gyrodesign.studies import load_study

# (vehicle, speed range): a light scooter, a heavy touring motorcycle, the benchmark bicycle
VEHICLES = [("scooter", (0.5, 30.0)), ("touring", (0.5, 70.0)),
            ("benchmark_bicycle", (0.5, 12.0))]


def _roll_moment(v) -> float:
    """m g h about the ground line, summed part by part (wheels at their radius)."""
    parts = [(v.rear_frame.mass, v.rear_frame.position[1]),
             (v.front_frame.mass, v.front_frame.position[1]),
             (v.rear_wheel.mass, v.rear_wheel.radius), (v.front_wheel.mass, v.front_wheel.radius)]
    if v.rider is not None:
        parts.append((v.rider.mass, v.rider.position[1]))
    if v.gyroscope is not None:
        parts.append((v.gyroscope.mass, v.gyroscope.position[1]))
    return v.gravity * sum(m * h for m, h in parts)


def test_a_vehicle_without_a_gyroscope_gets_the_reference_unit_scaled_by_m_g_h():
    bike = gd.load_vehicle("benchmark_bicycle")
    reference = gd.load_vehicle("reference")
    assert bike.gyroscope is None
    unit = with_starting_unit(bike).gyroscope
    ratio = _roll_moment(bike) / _roll_moment(reference)
    assert unit.angular_momentum == pytest.approx(
        reference.gyroscope.angular_momentum * ratio, rel=1e-9)
    # the rotor law: mass ~ H^(3/4), at the rear frame's centre of mass, damper critical
    assert unit.mass == pytest.approx(reference.gyroscope.mass * ratio ** 0.75, rel=1e-9)
    assert unit.position == bike.rear_frame.position
    assert unit.swing_damping == pytest.approx(
        2 * math.sqrt(unit.swing_stiffness * unit.diametral_inertia), rel=1e-12)


@pytest.mark.parametrize("name, speeds", VEHICLES + [("reference", (0.5, 80.0))])
def test_the_chosen_passive_unit_has_the_damping_it_claims(name, speeds):
    plan = plan_design(name, speeds, "passive")
    p, g = plan.passive, plan.vehicle.gyroscope
    assert (g.angular_momentum, g.swing_stiffness) == pytest.approx(
        (p.angular_momentum, p.swing_stiffness), rel=1e-12)
    assert p.swing_damping == pytest.approx(2 * math.sqrt(p.swing_stiffness
                                                          * g.diametral_inertia), rel=1e-12)
    assert p.band == (max(speeds[0], speeds[1] / 8), speeds[1])
    # the eigenvalues of the designed vehicle over the band, computed here
    lin = gd.linearise(gd.vehicle_model(gd.with_stabiliser(plan.vehicle, "passive")),
                       np.linspace(*p.band, 24))
    a, _ = lin.standard_form()
    ev = np.concatenate([np.linalg.eigvals(m) for m in a])
    ev = ev[np.abs(ev) > 1e-6]
    oscillatory = ev[np.abs(ev.imag) > 2 * np.pi * 0.05]
    zeta = float((-oscillatory.real / np.abs(oscillatory)).min())
    if zeta > -1:
        assert p.least_damping == pytest.approx(zeta, abs=1e-6)
    real = ev[np.abs(ev.imag) <= 2 * np.pi * 0.05].real
    assert p.reached == (p.least_damping >= DAMPING_TARGET)
    if p.reached:
        assert real.max() <= REAL_ROOT_MAX


def test_the_paper_s_range_gives_the_paper_s_passive_band_and_a_damped_reference():
    p = plan_design("reference", (0.5, 80.0), "passive").passive
    assert p.band == (10.0, 80.0)
    assert p.reached   # the reference's own unit reaches 0.064 (design_map study): some does


def test_the_active_set_points_cover_the_range_with_the_dense_weights():
    plan = plan_design("scooter", (0.7, 33.0), "active")
    speeds = [u for u, _, _ in plan.setpoints]
    assert speeds[0] == 0.7 and speeds[-1] == 33.0 and speeds == sorted(set(speeds))
    dense = {u: (q, r) for u, q, r in DENSE}
    for u, q, r in plan.setpoints:
        if u in dense:
            assert (q, r) == dense[u]
    # an end between two dense set-points: q and r between theirs (log interpolation)
    q_end, r_end = plan.setpoints[-1][1:]
    assert q_end == pytest.approx(1e6) and r_end == pytest.approx(1.0)
    q_low = plan.setpoints[0][1]
    assert q_low == pytest.approx(1.0)


@pytest.mark.parametrize("call, message", [
    (lambda: parse_speed_range("5"), "speeds = '5': must be LOW:HIGH in m/s"),
    (lambda: parse_speed_range("10:5"), "speeds = '10:5': LOW and HIGH (m/s) must lie in"),
    (lambda: parse_speed_range("0:50"), "must lie in [0.1, 200]"),
    (lambda: parse_speed_range("1:nan"), "must lie in"),
    (lambda: plan_design("scooter", (0.5, 30.0), "magic"),
     "stabiliser = 'magic': must be one of passive, active, both"),
])
def test_bad_input_is_one_clear_line(call, message):
    with pytest.raises(ParameterError) as info:
        call()
    assert message in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("args, message", [
    (["--vehicle", "scooter", "--stabiliser", "magic"], "stabiliser = 'magic'"),
    (["--vehicle", "scooter", "--speeds", "abc"], "speeds = 'abc'"),
    (["--vehicle", "no_such_vehicle"], "no_such_vehicle"),
])
def test_the_command_refuses_bad_input_with_exit_2_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "gyrodesign", "report", "design", *args,
                          "--out", str(out), "--quiet"], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2, run.stderr
    assert message in run.stderr and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert not out.exists()


@pytest.fixture(scope="module", params=VEHICLES, ids=[v for v, _ in VEHICLES])
def design_report(request, tmp_path_factory):
    name, speeds = request.param
    out = tmp_path_factory.mktemp(f"design_{name}")
    plan = plan_design(name, speeds, "both")
    return plan, out, run_design_report(plan, out, quick=True, workers=2)


@pytest.mark.slow
def test_every_section_is_written_and_names_the_vehicle(design_report):
    plan, out, report = design_report
    name = plan.given.name
    expected = {"1_open_loop", "2_passive_map", "3_passive_loci", "4_active_loci",
                "5_active_certificate"}
    if not plan.linear_only:
        expected |= {"6_active_recovery", "7_active_braking", "8_sizing"}
    assert {o.name for o in report.outcomes} == expected
    assert not report.failed, [(o.name, o.error) for o in report.failed]
    markdown = (out / "report.md").read_text()
    page = (out / "index.html").read_text()
    assert markdown.startswith(f"# Design report: {name}")
    assert f"<h1>Design report: {name}</h1>" in page
    for o in report.outcomes:
        assert o.title.startswith(f"{name}: ") and o.vehicle == name
        assert o.title in markdown
        assert any(f.endswith(".png") for f in o.files), o.name      # each has its figure
    # the designed vehicle is the plan's, and every study file re-runs as written
    written = gd.load_vehicle(out / "design" / "vehicle.toml")
    assert written.name == name
    for field in ("angular_momentum", "swing_stiffness", "swing_damping", "mass"):
        assert getattr(written.gyroscope, field) == pytest.approx(
            getattr(plan.vehicle.gyroscope, field), rel=1e-5), field
    for path in sorted((out / "design" / "studies").glob("*.toml")):
        assert load_study(path, design=False).variants[0].vehicle.name == name
    for note in plan.notes():      # the choices, stated in the first section
        assert html.escape(note) in page


@pytest.mark.slow
def test_a_vehicle_with_constraint_like_tyres_is_told_why_it_gets_the_linear_sections(
        design_report):
    plan, out, report = design_report
    assert plan.linear_only == (plan.given.name == "benchmark_bicycle")
    if plan.linear_only:
        assert "stand in for rolling constraints" in (out / "report.md").read_text()
