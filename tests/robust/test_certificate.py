"""The vehicle's LPV form against the linearisation, and schedule certificates end to end:
proved and re-checked from the file, tampering caught, a destabilising schedule refused
with the failing cells named."""

import dataclasses
import json

import numpy as np
import pytest

from gyrodesign.model import linearise, vehicle_model
from gyrodesign.robust.region import Region
from gyrodesign.robust.certificate import certify_schedule
from gyrodesign.robust.verification import verify_file
from gyrodesign.robust.lpv import closed_loop_matrix, lpv_form
from gyrodesign.stabilisers.active import active_vehicle, closed_loop, table2_schedule


@pytest.fixture(scope="module")
def setup(paper_like):
    active = active_vehicle(paper_like)
    return active, table2_schedule(active), lpv_form(active)


def test_lpv_form_is_exact_and_matches_the_linearisation(setup):
    active, schedule, lpv = setup
    assert lpv.residual < 1e-12
    for piece in ("driving", "braking"):
        assert lpv.basis(piece) == ["1", "a", "u", "u^2"]
    model = vehicle_model(active)
    # Closed-loop eigenvalues by two paths: LPV in model coordinates, linearise + closed_loop in
    # the paper's; on both sides of the force kink (X(80, -4) > 0 > X(10, -4)).
    for u, a in ((10.0, -4.0), (80.0, -4.0), (33.0, 0.0), (61.0, -1.5)):
        force = float(lpv.matrix(lpv.force, u, a)[0])
        piece = "driving" if force >= 0 else "braking"
        mine = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(lpv, schedule, u, a,
                                                                    piece)[0]))
        ref = closed_loop(linearise(model, [u], a), schedule).standard_form()[0][0]
        theirs = np.sort_complex(np.linalg.eigvals(ref))
        np.testing.assert_allclose(mine, theirs, rtol=1e-8, atol=1e-8)


def test_a_draggy_light_vehicle_has_an_lpv_form_and_a_certificate():
    """Issue 19, item 3: a 150 kg scooter with C_D A = 0.45 m^2 (its drag outweighs 8 m/s^2
    of braking at 77 m/s) was refused whatever region was asked.  Its braking nodes now lie
    lower, and the form matches the linearisation at braking points of the asked region."""
    from gyrodesign.vehicle.overrides import with_overrides
    from gyrodesign.vehicle import load_vehicle

    scooter = active_vehicle(with_overrides(load_vehicle("reference"), {
        "name": "scooter", "rear_frame.mass": 95.0, "front_frame.mass": 18.0,
        "rider.mass": 30.0, "gyroscope.mass": 7.0, "aerodynamics.drag_area": 0.45}))
    lpv = lpv_form(scooter)
    assert lpv.residual < 1e-12
    schedule = table2_schedule(scooter)
    model = vehicle_model(scooter)
    for u, a in ((12.0, -3.0), (40.0, -6.0), (25.0, 0.0)):
        force = float(lpv.matrix(lpv.force, u, a)[0])
        piece = "driving" if force >= 0 else "braking"
        mine = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(lpv, schedule, u, a,
                                                                    piece)[0]))
        ref = closed_loop(linearise(model, [u], a), schedule).standard_form()[0][0]
        np.testing.assert_allclose(mine, np.sort_complex(np.linalg.eigvals(ref)),
                                   rtol=1e-8, atol=1e-8)
    cert = certify_schedule(scooter, schedule, Region((10.0, 40.0)), diagnose=False)
    assert cert.result.status != "not solved"      # the LMIs were built and solved


def test_certificate_proves_verifies_and_catches_tampering(paper_like, setup, tmp_path):
    _, schedule, _ = setup
    cert = certify_schedule(paper_like, schedule, Region((20.0, 40.0), (-0.5, 0.0)), pieces=2)
    assert cert.proved, cert.statement()
    assert "proved: the closed loop is stable" in cert.statement()
    path = cert.save(tmp_path / "cert.json")
    assert verify_file(path).valid
    data = json.loads(path.read_text())
    data["P"][1][0][0] *= 1e-3                       # one entry of one stored P
    (tmp_path / "bad.json").write_text(json.dumps(data))
    report = verify_file(tmp_path / "bad.json")
    ok, notes = report.valid, report.notes
    assert not ok and notes


def test_destabilising_schedule_is_refused_with_the_failing_cells(paper_like, setup):
    _, schedule, _ = setup
    wrong = dataclasses.replace(schedule, gains=-schedule.gains, source="negated Table 2")
    cert = certify_schedule(paper_like, wrong, Region((20.0, 40.0)), pieces=1)
    assert not cert.proved
    assert cert.failing_alone and "cells that fail on their own: 20-40 m/s" in cert.statement()


def test_certify_and_verify_cli(paper_like, tmp_path):
    import subprocess
    import sys

    from gyrodesign.vehicle.io import save_vehicle

    vehicle = save_vehicle(paper_like, tmp_path / "paper_like.toml")

    def run(*args):
        return subprocess.run([sys.executable, "-m", "gyrodesign", *args], capture_output=True,
                              text=True, timeout=300)

    cert = tmp_path / "cert.json"
    ok = run("certify", "--vehicle", str(vehicle), "--speeds", "20:40", "--accel", "-0.5:0",
             "--pieces", "2", "--out", str(cert), "--json")
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert json.loads(ok.stdout)["proved"] is True
    assert run("verify", str(cert)).returncode == 0
    assert json.loads(run("verify", str(cert), "--json").stdout)["valid"] is True
    quiet = run("certify", "--vehicle", str(vehicle), "--speeds", "20:40", "--pieces", "1",
                "--quiet")
    assert quiet.returncode == 0 and quiet.stdout.startswith("proved: ")
    assert "speeds (m/s)" not in quiet.stdout                  # no table
    assert run("verify", str(tmp_path / "none.json")).returncode == 2
    bad = run("certify", "--accel", "fast")
    assert bad.returncode == 2 and "accel = 'fast': must be LOW:HIGH" in bad.stderr
    bad = run("certify", "--speeds", "0:40")
    assert bad.returncode == 2 and "need 0 < LOW < HIGH" in bad.stderr


def test_adaptive_splitting_finds_a_proof_the_coarse_cells_miss(paper_like, setup):
    """One cell over 20-60 m/s is too coarse for the Bernstein bound; halving it (the cell fails
    alone, so it is the one split) proves the region."""
    _, schedule, _ = setup
    coarse = certify_schedule(paper_like, schedule, Region((20.0, 60.0), (-0.5, 0.0)), pieces=1,
                              diagnose=False)
    refined = certify_schedule(paper_like, schedule, Region((20.0, 60.0), (-0.5, 0.0)), pieces=1,
                               refine=2)
    assert not coarse.proved and refined.proved
    assert sorted({c.speed_range for c in refined.result.cells}) == [(20.0, 40.0), (40.0, 60.0)]


def test_a_jerk_bound_proves_braking_where_p_of_speed_alone_cannot(paper_like, setup, tmp_path):
    # at about 40 m/s the loops at a_x = 0 and -4 m/s^2 share no quadratic Lyapunov function,
    # so with a_x free to switch nothing is provable; with |a_x'| <= 1 m/s^3 P(u, a_x) exists
    _, schedule, _ = setup
    braking = ((36.0, 44.0), (-4.0, 0.0))
    assert not certify_schedule(paper_like, schedule, Region(*braking), pieces=1,
                                diagnose=False).proved
    cert = certify_schedule(paper_like, schedule, Region(*braking, jerk=1.0), pieces=1,
                            diagnose=False, accel_pieces=2)
    assert cert.proved and "|a_x'| <= 1 m/s^3" in cert.statement()
    path = cert.save(tmp_path / "jerk.json")
    assert verify_file(path).valid
    data = json.loads(path.read_text())
    data["P"][0][1][0][0] *= 1e-3                    # one entry of P at (u_a, a_x = -2)
    (tmp_path / "bad.json").write_text(json.dumps(data))
    report = verify_file(tmp_path / "bad.json")
    ok, notes = report.valid, report.notes
    assert not ok and notes


def test_constant_speed_cells_are_certified_alone_by_either_solver(paper_like, setup, tmp_path):
    """u' = 0: each speed cell alone, in its own balancing (form "frozen-speed"); Clarabel and
    SCS give the same verdict, the file re-checks, and a tampered P, a tampered balancing or a
    missing cell is caught."""
    _, schedule, _ = setup
    certs = {solver: certify_schedule(paper_like, schedule, Region((3.0, 13.0)), pieces=1,
                                      solver=solver) for solver in ("CLARABEL", "SCS")}
    for solver, cert in certs.items():
        assert cert.proved and cert.result.form == "frozen-speed", (solver, cert.statement())
        assert "every constant speed in 3-13 m/s" in cert.statement()
        # cut at the set-point 4 m/s
        assert [c.speed_range for c in cert.result.cells] == [(3.0, 4.0), (4.0, 13.0)]
    path = certs["SCS"].save(tmp_path / "frozen.json")
    assert verify_file(path).valid
    data = json.loads(path.read_text())

    def smaller_p(d):
        d["P"][1][1][0][0] *= 1e-3                  # one entry of P at the second cell's end

    def other_balancing(d):
        d["scaling"][0][3] *= 1e3

    def missing_cell(d):
        for key in ("cells", "P", "scaling"):
            d[key].pop(1)

    for tamper in (smaller_p, other_balancing, missing_cell):
        name = tamper.__name__
        bad = json.loads(json.dumps(data))
        tamper(bad)
        (tmp_path / f"bad_{name}.json").write_text(json.dumps(bad))
        report = verify_file(tmp_path / f"bad_{name}.json")
        ok, notes = report.valid, report.notes
        assert not ok and notes, name
