"""The shared checks of every reader: what counts as a number, and how a value is shown."""

import math

import numpy as np
import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.validate import is_number, number_array, real, shown, whole


@pytest.mark.parametrize("value, ok", [
    (1, True), (2.5, True), (-1e308, True), (True, False), (False, False), (math.nan, False),
    (math.inf, False), (10 ** 400, False), (10 ** 300, True), ("1", False), (None, False),
    ([1], False)])
def test_is_number(value, ok):
    """Python's bool is an int, integers have no size limit: neither passes as a number
    unless it is a finite float."""
    assert is_number(value) is ok


def test_shown_spells_a_boolean_as_the_files_do_and_leaves_text_alone():
    # TOML and JSON write true; "True" was a word the user never wrote
    assert (shown(True), shown(False)) == ("true", "false")
    assert shown([[1.0, True], [False, 2]]) == "[[1.0, true], [false, 2]]"
    assert shown("True") == "'True'" and shown(["True", True]) == "['True', True]"


def test_shown_keeps_a_message_short():
    assert shown(10 ** 400) == "<a 401-digit integer>"
    assert shown(1e300) == "1e+300"
    assert len(shown("x" * 1000)) == 60 and shown("x" * 1000).endswith("...")


def test_real_names_field_value_unit_and_range():
    with pytest.raises(ParameterError, match=r"^a\.b = true kg: must be a number from 0 to 2 kg$"):
        real(True, "a.b", "kg", 0, 2)
    assert real(1, "a", "kg", 0, 2) == 1.0


@pytest.mark.parametrize("value", [2.5, 0, True, "3"])
def test_whole(value):
    with pytest.raises(ParameterError, match=r"^n = .* intervals: must be a whole number from 1"):
        whole(value, "n", "intervals", 1, 10)


def test_whole_accepts_an_integral_float():
    assert whole(3.0, "n", "", 1, 10) == 3


@pytest.mark.parametrize("value, message", [
    (42, "must be a list of finite numbers"), ([[1, 2], [3]], "rows must all have the same length"),
    ([1, True], "must be a list of finite numbers"), ([1, math.nan], "must be a list of finite"),
    ([[1, "x"]], "must be a list of finite numbers")])
def test_number_array_refuses(value, message):
    with pytest.raises(ParameterError, match=message):
        number_array(value, "g", "N m")


def test_number_array():
    np.testing.assert_array_equal(number_array([[1, 2], [3, 4]], "g", ""), [[1.0, 2.0], [3.0, 4.0]])


def test_deeply_nested_lists_are_refused_not_recursed_into():
    """JSON and TOML parse lists nested ~900 deep; walking (or showing) them recursed to
    Python's limit (RecursionError)."""
    deep = []
    for _ in range(5000):
        deep = [deep]
    assert shown(deep) == "<list nested too deeply>"
    with pytest.raises(ParameterError, match=r"^g = <list nested too deeply> N m: must be a list"):
        number_array(deep, "g", "N m")
    with pytest.raises(ParameterError, match="must be a list of finite numbers"):
        number_array([[[[[1.0]]]]], "g", "")
