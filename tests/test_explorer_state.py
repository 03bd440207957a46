"""The explorer's settings and views without a browser (issue 23): a control change is
validated as the command line validates it, the view is what ``gyrodesign modes`` computes
for the command it offers, and the saved file is the vehicle shown."""

import shlex

import numpy as np
import pytest

import gyrodesign as gd
from gyrodesign.errors import ParameterError
from gyrodesign.explorer.state import CONTROLS, Settings, view
from gyrodesign.vehicle.io import parse_vehicle


@pytest.fixture(scope="module")
def settings(reference):
    return Settings(reference, "reference")


def test_the_view_is_what_its_command_computes(settings):
    changed = settings.changed("angular_momentum", "120").changed("swing_stiffness", "240")
    shown = view(changed)
    words = shlex.split(shown.command)
    sets = dict(w.split("=", 1) for w in words[words.index("--set") + 1::2])
    vehicle = gd.with_overrides(settings.vehicle, {k: float(v) for k, v in sets.items()})
    sweep = gd.vehicle_modes(gd.with_stabiliser(vehicle, "passive"), np.linspace(0.5, 80, 200))
    for mode in sweep.modes:
        np.testing.assert_array_equal(shown.modes[mode.label], mode.eigenvalues)
        assert shown.critical[mode.label] == tuple(mode.critical_speeds)
    saved = parse_vehicle(shown.toml)
    assert saved.gyroscope.swing_stiffness == 240.0
    assert saved.gyroscope.angular_momentum == pytest.approx(120.0, rel=1e-12)


@pytest.mark.parametrize("name, text, message", [
    ("swing_stiffness", "-5", "gyroscope.swing_stiffness = -5 N m/rad: must be >= 0"),
    ("angular_momentum", "1e9", "gyroscope.angular_momentum = 1000000000.0 N m s: must be"),
    ("swing_axis_angle", "120", "gyroscope.swing_axis_angle_deg = 120"),
    ("speeds", "80:0.5:10", "speeds"),
    ("acceleration", "abc", "acceleration = 'abc': must be a number"),
    ("stabiliser", "turbo", "stabiliser = 'turbo': must be one of"),
])
def test_a_bad_value_is_refused_with_one_line(settings, name, text, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        settings.changed(name, text)


def test_critical_damping_is_eq_16(settings):
    g = settings.vehicle.gyroscope
    damped = settings.changed("swing_stiffness", "300").critically_damped()
    assert damped.base().gyroscope.swing_damping == pytest.approx(
        2.0 * np.sqrt(300.0 * g.diametral_inertia), rel=1e-12)


def test_every_control_names_a_field_with_its_unit(settings):
    for name, control in CONTROLS.items():
        assert control.unit, name
        settings.changed(name, "0.5" if name == "swing_spring_scale" else "10")
