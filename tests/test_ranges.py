"""Ranges from the command line and study files: NaN, infinities and absurd counts refused."""

import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.ranges import parse_interval, parse_range


@pytest.mark.parametrize("text, message", [
    ("nan:5:3", "speeds = 'nan:5:3': START and STOP must be finite (m/s)"),
    ("0:inf:3", "speeds = '0:inf:3': START and STOP must be finite (m/s)"),
    ("1e400:2:3", "START and STOP must be finite (m/s)"),
    ("0:5:" + "9" * 4000, "N = <a 4000-digit integer> must be between 2 and 100000"),
    ("0:5:1", "N = 1 must be between 2 and 100000"),
    (True, "speeds = true: must be START:STOP:N"),
])
def test_bad_ranges(text, message):
    with pytest.raises(ParameterError) as info:
        parse_range(text)
    assert message in str(info.value) and len(str(info.value)) < 200, str(info.value)


@pytest.mark.parametrize("text, message", [
    ("nan", "LOW and HIGH must be finite (m/s)"),
    ("nan:1", "LOW and HIGH must be finite (m/s)"),
    ("-inf:0", "LOW and HIGH must be finite (m/s)"),
    ("1:" + "9" * 400, "LOW and HIGH must be finite (m/s)"),
    (True, "region.speeds = true: must be LOW:HIGH"),
    ("1:2:3", "must be LOW:HIGH"),
])
def test_bad_intervals(text, message):
    with pytest.raises(ParameterError) as info:
        parse_interval(text, "region.speeds", "m/s", 0.0, 200.0)
    assert message in str(info.value) and len(str(info.value)) < 200, str(info.value)


def test_good_range_and_interval():
    assert list(parse_range("1:3:3")) == [1.0, 2.0, 3.0]
    assert parse_interval("-4", "a", "m/s^2", -20, 20) == (-4.0, -4.0)
