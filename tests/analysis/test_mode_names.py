"""Mode names from physics, on four vehicles: the reference, the benchmark bicycle, a light
scooter and a heavy touring motorcycle, bare and with their passive units (issue 19, item 4).

The names are checked against the eigenvectors, computed here afresh from the linear model
(numpy's eig of E^-1 A in the paper's coordinates), not against the classifier's own shares:
capsize is a real root led by roll, castering a real root led by steer, weave-lean led by the
rider's lean, the wobble a steer oscillation faster than the weave with more steer per roll,
a tyre mode led by its tyre's slip.  Every eigenvalue is one mode's at each speed (a complex
pair once, never a mode and its conjugate under two names), and the names stay with their
eigenvalues on a coarse grid."""

import numpy as np
import pytest

from gyrodesign.analysis import vehicle_modes
from gyrodesign.model import linearise, vehicle_model
from gyrodesign.stabilisers.passive import with_stabiliser
from gyrodesign.vehicle import load_vehicle

SPEEDS = np.linspace(0.5, 50.0, 100)
CASES = [("reference", "none"), ("reference", "passive"), ("benchmark_bicycle", "none"),
         ("scooter", "none"), ("scooter", "passive"), ("touring", "none"),
         ("touring", "passive")]


def _vehicle(name, stabiliser):
    vehicle = load_vehicle(name)
    return vehicle if stabiliser == "passive" else with_stabiliser(vehicle, stabiliser)


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{c[1]}")
def case(request):
    vehicle = _vehicle(*request.param)
    return vehicle, vehicle_modes(vehicle, SPEEDS)


def _amplitudes(vehicle, speeds):
    """Per speed: (eigenvalues, {coordinate: |amplitude|} per eigenvalue), from numpy's eig of
    the standard form; tyre slips as the lateral force over its stiffness N C (the A entry
    that multiplies the lateral velocity in the force's relaxation equation)."""
    lin = linearise(vehicle_model(vehicle), speeds)
    names = lin.state_names
    out = []
    for E, A in zip(lin.E, lin.A):
        vals, vecs = np.linalg.eig(np.linalg.solve(E, A))
        amp = {c: np.abs(vecs[names.index(c)]) if c in names else np.zeros(len(vals))
               for c in ("roll", "steer", "lean")}
        for tyre in ("rear", "front"):
            # (sigma/u) Y' + Y = N C alpha, alpha = -v/u + ...: the A entry is -N C/u, the
            # same 1/u for both tyres, so their ratio is that of the slips Y/(N C)
            row = names.index(f"{tyre}_lateral_force")
            stiffness = abs(A[row, names.index("lateral_velocity")])
            amp[tyre] = np.abs(vecs[row]) / max(stiffness, 1e-300)
        out.append((vals, amp))
    return out


def _at(fresh, i, lam):
    """The amplitudes of the fresh eigenvector whose eigenvalue is ``lam`` at speed ``i``."""
    vals, amp = fresh[i]
    k = int(np.argmin(np.abs(vals - lam)))
    assert abs(vals[k] - lam) <= 1e-6 * (1 + abs(lam))
    return {c: a[k] for c, a in amp.items()}


def test_every_eigenvalue_is_one_modes_and_no_mode_is_anothers_conjugate(case):
    _, sweep = case
    labels = sweep.labels
    assert len(set(labels)) == len(labels)
    for i in range(sweep.speeds.size):
        own = np.array([m.eigenvalues[i] for m in sweep.modes])
        own = own[~np.isnan(own)]
        assert np.all(own.imag >= -1e-12)                # a pair appears once, upper member
        spectrum = sweep.all_eigenvalues[i]
        expected = np.sort_complex(spectrum[spectrum.imag >= -1e-9 * (1 + np.abs(spectrum))])
        np.testing.assert_allclose(np.sort_complex(own), expected, rtol=1e-9, atol=1e-9)


def test_the_names_say_what_the_eigenvectors_show(case):
    """Each name's physical rule, judged on the fresh eigenvectors, holds at two thirds of the
    speeds where its mode is of the kind the rule speaks of at least (a mode may change
    character where it veers past another, so the name is the majority's, as for a reader of
    a root locus)."""
    vehicle, sweep = case
    fresh = _amplitudes(vehicle, sweep.speeds)
    by = {m.label: m for m in sweep.modes}
    held: dict[str, list[bool]] = {}
    tyre_share: dict[str, list[float]] = {}

    def judge(label, ok):
        held.setdefault(label, []).append(bool(ok))

    for i in range(sweep.speeds.size):
        def amp(label):
            lam = by[label].eigenvalues[i] if label in by else np.nan
            return None if np.isnan(lam) else (lam, _at(fresh, i, lam))

        for label, lead in (("capsize", "roll"), ("castering", "steer")):
            if (got := amp(label)) is not None and abs(got[0].imag) < 1e-9:   # a real root
                a = got[1]
                judge(label, a[lead] == max(a["roll"], a["steer"], a["lean"]))
        if (got := amp("weave-lean")) is not None and got[0].imag > 0:
            a = got[1]
            judge("weave-lean", a["lean"] >= max(a["roll"], a["steer"]))
        weave, wobble = amp("weave"), amp("wobble")
        if weave and wobble and weave[0].imag > 0 and wobble[0].imag > 0:
            steer_per_roll = [w[1]["steer"] / max(w[1]["roll"], 1e-300) for w in (weave, wobble)]
            judge("wobble", wobble[0].imag > weave[0].imag and wobble[1]["steer"] >
                  wobble[1]["roll"] and steer_per_roll[1] > steer_per_roll[0])
        for label in (x for x in by if x.startswith("tyre-")):
            if (got := amp(label)) is not None:
                a = got[1]
                tyre_share.setdefault(label, []).append(
                    a[label.split("-")[1]] ** 2 / (a["rear"] ** 2 + a["front"] ** 2))
    for label, oks in held.items():
        assert np.mean(oks) >= 2 / 3, (label, f"{np.mean(oks):.0%} of {len(oks)} speeds")
    for label, share in tyre_share.items():    # the tyre whose slip carries more of it
        assert np.mean(share) > 0.5, (label, np.mean(share))
    # the rules were exercised, not skipped: capsize and (with a front tyre) the wobble
    assert len(held.get("capsize", ())) >= 10
    assert "wobble" in held or "wobble" not in by


@pytest.mark.parametrize("name, stabiliser", CASES, ids=[f"{n}-{s}" for n, s in CASES])
def test_names_stay_with_their_eigenvalues_on_a_coarse_grid(name, stabiliser):
    """A 16-point grid from 3 m/s against a grid 7 times finer through the same points."""
    vehicle = _vehicle(name, stabiliser)
    coarse = np.linspace(3.0, 48.0, 16)
    fine = np.linspace(3.0, 48.0, 7 * 15 + 1)
    a, b = vehicle_modes(vehicle, coarse, refine=False), vehicle_modes(vehicle, fine,
                                                                          refine=False)
    main = {"capsize", "weave", "wobble", "weave-lean"} & set(a.labels) & set(b.labels)
    assert {"capsize", "weave"} <= main or name == "benchmark_bicycle"
    for label in main:
        x, y = a[label].eigenvalues, b[label].eigenvalues[::7]
        both = ~np.isnan(x) & ~np.isnan(y)
        assert both.sum() >= 12, label
        np.testing.assert_allclose(x[both], y[both], rtol=1e-9, atol=1e-9, err_msg=label)


@pytest.mark.parametrize("name, stabiliser", [c for c in CASES if c[0] != "benchmark_bicycle"],
                         ids=[f"{n}-{s}" for n, s in CASES if n != "benchmark_bicycle"])
def test_the_weave_is_named_on_a_shorter_range_too(name, stabiliser):
    """On 0.5-30 m/s (a scooter's range) the weave turns lean-led at speed while the rider's
    lean oscillation holds "weave-lean" longer: the weave must still be named, an oscillation
    at most of its own speeds and, on the bare vehicle, led by roll where the lean does not
    lead it (fresh eigenvectors; a passive unit couples the weave to the steer)."""
    vehicle = _vehicle(name, stabiliser)
    speeds = np.linspace(0.5, 30.0, 60)
    sweep = vehicle_modes(vehicle, speeds, refine=False)
    assert "weave" in sweep.labels, sweep.labels
    lam = sweep["weave"].eigenvalues
    own = ~np.isnan(lam)
    assert np.mean(np.abs(lam[own].imag) > 0) >= 0.5
    if stabiliser == "passive":
        return
    fresh = _amplitudes(vehicle, speeds)
    led = [a["roll"] >= a["steer"] for a in (_at(fresh, i, lam[i]) for i in np.nonzero(own)[0])
           if a["lean"] < max(a["roll"], a["steer"])]
    assert led and np.mean(led) >= 2 / 3, led
