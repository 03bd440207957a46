"""Vehicle files: shipped sets load, round-trip, and bad input fails with one clear line."""

import json
import dataclasses
import math
import re
import subprocess
import sys

import pytest
import tomli_w

from gyrodesign.errors import ParameterError
from gyrodesign.vehicle import dump_vehicle, load_vehicle, parse_vehicle, shipped_vehicles
from gyrodesign.vehicle.io import vehicle_text
from gyrodesign.vehicle.io import vehicle_to_dict


def test_shipped_sets():
    assert {"reference", "benchmark_bicycle"} <= set(shipped_vehicles())


def test_reference_is_table_1():
    v = load_vehicle("reference")
    assert v.steering.wheelbase == 1.413
    assert v.steering.caster == pytest.approx(math.radians(21.2))
    assert v.rear_frame.mass == 216.2 and v.front_frame.mass == 39.0
    assert v.gyroscope.spin_speed == pytest.approx(30000 * 2 * math.pi / 60)
    assert v.gyroscope.angular_momentum == pytest.approx(99.9, abs=0.05)  # "I_g Omega = 100 Nms"


@pytest.mark.parametrize("name", ["reference", "paper_calibrated", "benchmark_bicycle"])
def test_round_trip(name):
    v = load_vehicle(name)
    again = parse_vehicle(dump_vehicle(v))
    assert again == v or vehicle_to_dict(again) == pytest.approx(vehicle_to_dict(v))


@pytest.mark.parametrize("name", ["reference", "paper_calibrated", "benchmark_bicycle"])
def test_a_shipped_file_shown_keeps_its_comments_and_values(name):
    """``vehicle show`` (issue 19, item 8): the file it was read from is the template, so
    every comment line of it stays, in order, and the text reads back to the same vehicle."""
    text = vehicle_text(name)
    v = parse_vehicle(text)
    shown = dump_vehicle(v, template=text)
    comments = [line for line in text.splitlines() if line.lstrip().startswith("#")]
    kept = [line for line in shown.splitlines() if line.lstrip().startswith("#")]
    assert comments and kept == comments
    assert parse_vehicle(shown) == v


def test_a_changed_value_is_rewritten_and_the_rest_kept():
    text = vehicle_text("reference")
    heavier = dataclasses.replace(load_vehicle("reference"), rear_frame=dataclasses.replace(
        load_vehicle("reference").rear_frame, mass=250.0))
    shown = dump_vehicle(heavier, template=text)
    assert "mass = 250.0" in shown and "mass = 216.2" not in shown
    assert "# m_r = 216.2 kg is taken to include the rear wheel" in shown   # its comment stays
    assert parse_vehicle(shown) == heavier


def test_a_matrix_is_written_one_row_to_a_line():
    text = dump_vehicle(load_vehicle("reference"))       # no template: written afresh
    rows = re.findall(r"^ {4}\[[^\[\]\n]+\],$", text, flags=re.M)
    inertias = text.count("inertia = [\n")
    assert inertias >= 3 and len(rows) == 3 * inertias
    assert "position = [0.522, 0.538]" in text              # a vector on one line


def reference_dict():
    return vehicle_to_dict(load_vehicle("reference"))


def fails_with(data, pattern):
    with pytest.raises(ParameterError) as info:
        parse_vehicle(tomli_w.dumps(data))
    message = str(info.value)
    assert "\n" not in message
    assert re.search(pattern, message), message
    return message


def test_negative_mass():
    d = reference_dict()
    d["rear_frame"]["mass"] = -5.0
    fails_with(d, r"^rear_frame\.mass = -5\.0 kg: must be > 0 kg \(allowed range 0 to 2000 kg\)$")


def test_angle_range_is_in_file_units():
    d = reference_dict()
    d["steering"]["caster_deg"] = 75.0
    fails_with(d, r"steering\.caster_deg = 75\.0 deg: must be < 60 deg \(allowed range 0 to 60 deg\)")


def test_inertia_not_positive_definite():
    d = reference_dict()
    d["front_frame"]["inertia"] = [[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]]
    fails_with(d, r"front_frame\.inertia: principal moments .* must all be > 0")


def test_inertia_violates_triangle_inequality():
    d = reference_dict()
    d["rear_frame"]["inertia"] = [[1.0, 0, 0], [0, 5.0, 0], [0, 0, 1.0]]
    fails_with(d, r"rear_frame\.inertia: principal moments \[1, 1, 5\] kg m\^2: the largest must "
                  r"be <= the sum of the other two")


def test_inertia_not_symmetric():
    d = reference_dict()
    d["rear_frame"]["inertia"] = [[12.4, 0, 1.0], [0, 32.1, 0], [0, 0, 27.2]]
    fails_with(d, r"rear_frame\.inertia = .* must be symmetric")


def test_unknown_key():
    d = reference_dict()
    d["rear_tyre"]["stifness"] = 3.0
    fails_with(d, r"rear_tyre\.stifness: unknown key \(allowed: .*cornering_stiffness")


def test_missing_field():
    d = reference_dict()
    del d["front_tyre"]["relaxation_length"]
    fails_with(d, r"front_tyre\.relaxation_length: missing \(required: relaxation length sigma, m\)")


def test_missing_section():
    d = reference_dict()
    del d["steering"]
    fails_with(d, r"^steering: missing")


def test_wrong_type():
    d = reference_dict()
    d["gyroscope"]["swing_stiffness"] = "soft"
    fails_with(d, r"gyroscope\.swing_stiffness = 'soft' N m/rad: must be a finite number")
    d = reference_dict()
    d["rider"]["lean"] = "wobbly"
    fails_with(d, r"rider\.lean = 'wobbly': must be one of free, locked")
    d = reference_dict()
    d["rear_frame"]["position"] = [0.5]
    fails_with(d, r"rear_frame\.position = \[0\.5\] m: must be \[b, h\]")


def test_stated_trail_must_match_geometry():
    d = reference_dict()
    d["steering"]["normal_trail"] = 0.09
    fails_with(d, r"steering\.normal_trail = 0\.09 m: disagrees with the trail .* = 0\.112 m")


def test_wheel_must_be_spin_only_or_a_body():
    d = reference_dict()
    d["rear_wheel"]["mass"] = 12.0
    fails_with(d, r"rear_wheel: mass = 12 kg and diametral_inertia = 0 kg m\^2: must be both 0")


@pytest.mark.parametrize("table, key, value, message", [
    ("rear_frame", "mass", 1e300,
     r"^rear_frame\.mass = 1e\+300 kg: must be <= 2000 kg \(allowed range 0 to 2000 kg\)$"),
    ("rear_frame", "position", [1e300, 0.5],
     r"^rear_frame\.position = \[1e\+300, 0\.5\] m: b: must be <= 10 m \(allowed range -10 to "
     r"10 m\)$"),
    ("gyroscope", "spin_speed_rpm", 1e300,
     r"^gyroscope\.spin_speed_rpm = 1e\+300 rpm: must be <= 100000 rpm"),
    ("rear_wheel", "radius", 5.0, r"^rear_wheel\.radius = 5\.0 m: must be <= 2 m"),
    ("gyroscope", "swing_stiffness", 1e9, r"^gyroscope\.swing_stiffness = 1000000000\.0 N m/rad: "
                                          r"must be <= 1e\+06 N m/rad"),
    ("steering", "damping", 1e9, r"^steering\.damping = 1000000000\.0 N m s/rad: must be <= "
                                 r"100000 N m s/rad"),
    ("rider", "inertia", [[1e5, 0, 0], [0, 1e5, 0], [0, 0, 1e5]],
     r"^rider\.inertia = .* kg m\^2: entries must be between -10000 and 10000 kg m\^2"),
])
def test_physical_upper_bounds(table, key, value, message):
    """A value no single-track vehicle has (1e300 kg) is refused with its unit and range,
    instead of giving 1e150 Hz modes without a word."""
    d = reference_dict()
    d[table][key] = value
    fails_with(d, message)


@pytest.mark.parametrize("value, shown", [
    (True, "true"), (float("nan"), "nan"), (float("inf"), "inf"),
    (10 ** 400, "<a 401-digit integer>")])
def test_booleans_non_finite_and_huge_integers_are_not_numbers(value, shown):
    d = reference_dict()
    d["rear_frame"]["mass"] = value
    fails_with(d, rf"^rear_frame\.mass = {re.escape(shown)} kg: must be a finite number "
                  r"\(allowed range 0 to 2000 kg\)$")


def test_boolean_in_a_position_or_tensor():
    d = reference_dict()
    d["rear_frame"]["position"] = [True, 0.5]
    fails_with(d, r"rear_frame\.position = \[true, 0\.5\] m: must be \[b, h\], two numbers")
    d = reference_dict()
    d["rider"]["inertia"][0][0] = True
    fails_with(d, r"rider\.inertia = .*: must be a 3x3 matrix of numbers")


def test_huge_integer_in_the_file_text():
    """TOML integers have no size limit: a 400-digit mass is a clean error, not OverflowError."""
    text = dump_vehicle(load_vehicle("reference")).replace("mass = 216.2", "mass = " + "9" * 400)
    with pytest.raises(ParameterError, match=r"^rear_frame\.mass = <a 400-digit integer> kg"):
        parse_vehicle(text)


@pytest.mark.parametrize("name", ["reference", "paper_calibrated", "benchmark_bicycle"])
def test_shipped_sets_are_within_the_bounds(name):
    """The bounds are generous: both shipped sets (near-rigid benchmark tyres included) load."""
    assert load_vehicle(name).name == name


@pytest.mark.parametrize("content, message", [
    (b"\xff\xfe" + "name = 'x'".encode("utf-16-le"), r"not UTF-8 text \(byte 0xff at offset 0"),
    ("name = 'caf\u00e9'".encode("latin-1"), r"not UTF-8 text \(byte 0xe9 at offset 11"),
    (b"\x00\x01\x02binary", r"not valid TOML"),
    (b"a = " + b"[" * 100000, r"not valid TOML: nested too deeply"),
])
def test_unreadable_vehicle_files(tmp_path, content, message):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(ParameterError, match=message) as info:
        load_vehicle(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_a_directory_is_not_a_vehicle(tmp_path):
    with pytest.raises(ParameterError, match=r"vehicle '.*': is a directory, not a file"):
        load_vehicle(tmp_path)


def test_vehicle_must_be_a_name_or_a_path():
    with pytest.raises(ParameterError, match=r"^vehicle = 5: must be the name of a shipped set"):
        load_vehicle(5)


def test_not_toml():
    with pytest.raises(ParameterError, match="not valid TOML"):
        parse_vehicle("mass = = 3")


def test_unknown_vehicle_name():
    with pytest.raises(ParameterError, match="no such file and not a shipped set"):
        load_vehicle("no-such-bike")


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "gyrodesign", *args], capture_output=True,
                          text=True, timeout=120)


def test_cli_rejects_bad_file_with_one_line_and_exit_2(tmp_path):
    d = reference_dict()
    d["rear_frame"]["mass"] = -5.0
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(d))
    result = run_cli("vehicle", "check", str(path))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "rear_frame.mass = -5.0 kg: must be > 0 kg" in lines[0]


def test_cli_check_and_show(tmp_path):
    result = run_cli("vehicle", "check", "reference")
    assert result.returncode == 0, result.stderr
    assert "static normal load" in result.stdout and "valid" in result.stdout
    summary = json.loads(run_cli("vehicle", "check", "reference", "--json").stdout)
    assert summary["valid"] and summary["summary"]["mass: rear frame"] == "216.200 kg"  # Table 1
    shown = run_cli("vehicle", "show", "reference")
    assert shown.returncode == 0
    assert parse_vehicle(shown.stdout) == load_vehicle("reference")
    listed = json.loads(run_cli("vehicle", "list", "--json").stdout)
    assert set(listed) == {"reference", "paper_calibrated", "benchmark_bicycle", "scooter",
                           "touring"}
    written = run_cli("vehicle", "show", "reference", "--out", str(tmp_path / "b.toml"))
    assert written.returncode == 0, written.stderr
    assert load_vehicle(tmp_path / "b.toml") == load_vehicle("reference")


def test_the_file_dict_of_a_vehicle_shares_nothing_with_it():
    """``with_overrides`` edits ``vehicle_to_dict``'s dict in place (no copy): every dict and
    list in it must be new, so that editing it leaves the vehicle and the next dict alone."""
    from gyrodesign.vehicle.overrides import with_overrides

    bike = load_vehicle("reference")
    first, second = vehicle_to_dict(bike), vehicle_to_dict(bike)

    def containers(node):
        if isinstance(node, (dict, list)):
            yield node
            for child in (node.values() if isinstance(node, dict) else node):
                yield from containers(child)
    assert not {id(c) for c in containers(first)} & {id(c) for c in containers(second)}
    stiffer = with_overrides(bike, {"steering.damping": 9.0, "rear_frame.inertia":
                                    [[40.0, 0.0, 0.0], [0.0, 50.0, 0.0], [0.0, 0.0, 30.0]]})
    assert stiffer.steering.damping == 9.0 and vehicle_to_dict(bike) == second
