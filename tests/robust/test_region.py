"""The region type: what it accepts, what it refuses (naming field, value and unit), and the
words a certificate uses for it."""

import dataclasses
import math

import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.robust.certificate import certify_schedule
from gyrodesign.robust.region import Region
from gyrodesign.robust.synthesis import synthesise


@pytest.mark.parametrize("args, kwargs, message", [
    (((0.0, 10.0),), {}, "region.speed_range = (0.0, 10.0) m/s: need 0 < LOW < HIGH"),
    (((20.0, 20.0),), {}, "region.speed_range = (20.0, 20.0) m/s"),
    (((5.0, math.inf),), {}, "both finite"),
    (((5.0, math.nan),), {}, "both finite"),
    ((20.0,), {}, "region.speed_range = 20.0: must be two numbers"),
    (((5.0, 10.0), (1.0, -1.0)), {}, "region.acceleration_range = (1.0, -1.0) m/s^2"),
    (((5.0, 10.0), (-1.0, 0.0)), {"jerk": -1.0}, "region.jerk = -1.0 m/s^3: must be finite"),
    (((5.0, 10.0),), {"jerk": 1.0}, "a jerk bound needs an acceleration interval"),
])
def test_a_bad_region_is_refused_with_its_field_value_and_unit(args, kwargs, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("^", r"\^").replace("+", r"\+")):
        Region(*args, **kwargs)


def test_a_region_is_a_value():
    region = Region([5, 60], [-4, 0], jerk=2)
    assert region == Region((5.0, 60.0), (-4.0, 0.0), 2.0)       # lists and ints normalised
    assert hash(region) == hash(Region((5.0, 60.0), (-4.0, 0.0), 2.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        region.jerk = 3.0
    assert Region((5.0, 60.0)).frozen and not region.frozen
    assert not Region((5.0, 60.0), (-1.0, -1.0)).frozen          # constant braking is not u' = 0
    assert Region((5.0, 60.0), (-4.0, 0.0)).text() == \
        "every speed in 5-60 m/s with u' = a_x in [-4, 0] m/s^2"


def test_loose_tuples_are_refused_where_a_region_is_asked():
    with pytest.raises(ParameterError, match="must be a Region"):
        certify_schedule(None, None, (20.0, 40.0))
    with pytest.raises(ParameterError, match="must be a Region"):
        synthesise(None, (20.0, 40.0))
    with pytest.raises(ParameterError, match="the synthesis has no jerk bound"):
        synthesise(None, Region((20.0, 40.0), (-1.0, 0.0), jerk=1.0))


def test_the_lpv_form_is_checked_on_the_requested_region_with_a_margin():
    """The form against the model's own linearisation on the region asked, widened by 5 % of
    each speed end and 0.5 m/s^2 of each acceleration end; a model it does not match there
    is refused naming the requested region and where it fails."""
    import numpy as np

    import gyrodesign as gd
    from gyrodesign.robust import lpv as lpv_module

    bike = gd.with_stabiliser(gd.load_vehicle("reference"), "active")
    region = Region((20.0, 60.0), (-1.0, 0.0))
    form = lpv_module.lpv_form(bike, region)
    check = form.checked_on
    assert check.speed_range == (19.0, 63.0) and check.acceleration_range == (-1.5, 0.5)
    assert check.residual < 1e-12
    assert "19-63 m/s x [-1.5, 0.5] m/s^2" in check.text()
    assert lpv_module.lpv_form(bike).checked_on is None        # no region asked: none stated

    def off_above_50(u, a):      # the form's own A, perturbed above 50 m/s
        A = lpv_module.LPVModel.matrix(form.pieces[form.piece_at(u, a)][0], u, a)[0]
        return None, A + (1e-6 * np.abs(A).max() if u > 50 else 0.0)

    n = len(form.state_names)
    with pytest.raises(ParameterError, match=r"not exact on the requested region every speed "
                       r"in 20-60 m/s .* at 5[0-9.]+ m/s"):
        lpv_module._region_check(form, off_above_50, np.eye(n), region)
