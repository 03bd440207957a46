"""Certificates are decided feasibility-first (issue 22, item 2): the verdict of every shipped
certificate study over a speed x acceleration region with one P per cell is the same whether
the LMIs are solved as a feasibility problem alone or then polished to the least-conditioned
P (min kappa), and both certificates re-check from their own numbers.  The box and dual-form
studies (``certify_over_box``) have no polish: they are decided by feasibility only.
"""

from pathlib import Path

import pytest

from gyrodesign.robust.certificate import certify_schedule
from gyrodesign.robust.lyapunov import verify
from gyrodesign.robust.region import Region
from gyrodesign.studies.spec import load_study

STUDIES = Path(__file__).resolve().parents[2] / "studies"
SHIPPED = sorted(p.stem for p in STUDIES.glob("certificate_*.toml"))
ONE_P = [name for name in SHIPPED
         if not load_study(STUDIES / f"{name}.toml").settings["uncertain"]
         and load_study(STUDIES / f"{name}.toml").settings["p_over_box"] != "dual"]


def test_the_one_p_studies_are_the_ones_expected():
    # a new certificate study of this kind joins the comparison below by itself
    assert {"certificate_table2", "certificate_table2_braking",
            "certificate_table2_constant_speed"} <= set(ONE_P)


@pytest.mark.slow
@pytest.mark.parametrize("name", ONE_P)
def test_polishing_never_changes_a_verdict(name):
    spec = load_study(STUDIES / f"{name}.toml")
    s = spec.settings
    region = Region(s["speeds"], s["accelerations"], s["jerk"] or None)
    for variant in spec.variants:
        kwargs = dict(form=s["form"], pieces=s["pieces"], decay=s["decay"],
                      accel_pieces=s["accel_pieces"], solver=s["solver"])
        first = certify_schedule(variant.vehicle, variant.schedule, region, **kwargs)
        polished = certify_schedule(variant.vehicle, variant.schedule, region, polish=True,
                                    **kwargs)
        assert first.verdict is polished.verdict, (name, variant.name)
        for cert in (first, polished):
            if cert.result.P is not None:     # a proof: re-checked by numpy, not believed
                assert verify(cert.result).ok, (name, variant.name)
