"""gyrodesign export controller (issue 24): writes the library and says how it was checked,
or refuses a rate too slow for the schedule (exit 1, naming the speeds, nothing written)."""

import json
import re

import pytest
from typer.testing import CliRunner

from gyrodesign import cli
from gyrodesign.export.c_library import LIBRARY_FILES
from gyrodesign.export.compiled import compiler


def test_writes_the_library_and_reports_the_check(tmp_path):
    out = tmp_path / "stabiliser"
    result = CliRunner().invoke(cli.app, ["export", "controller", "table2", "--rate", "400",
                                          "--torque-limit", "150", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.stdout + result.stderr
    summary = json.loads(result.stdout)
    assert sorted(p.name for p in out.iterdir()) == sorted(LIBRARY_FILES)
    assert "at 400 Hz the sampled loop is stable" in summary["sampled_check"]
    assert re.search(r"not stable at 4\.\d+-7\.\d+", summary["sampled_check"])  # Table 2's gap
    if compiler() is not None:
        assert summary["host_test"]["passed"]
    meta = json.loads((out / "controller.json").read_text())
    assert meta["torque_limit"] == 150.0 and meta["sampled_check"]["holds"]


def test_refuses_a_rate_too_slow_naming_the_speeds(tmp_path):
    out = tmp_path / "stabiliser"
    result = CliRunner().invoke(cli.app, ["export", "controller", "table2", "--rate", "100",
                                          "--slowest", "--out", str(out)])
    assert result.exit_code == 1
    text = " ".join(result.stdout.split())
    assert text.startswith("refused, nothing written: at 100 Hz the sampled loop is unstable "
                           "at 0.5-")
    assert re.search(r"the slowest rate that holds is 22\d\.\d Hz", text)
    assert not out.exists()


def test_refusal_as_json_and_a_filter_too_slow_to_exist(tmp_path):
    out = tmp_path / "stabiliser"
    result = CliRunner().invoke(cli.app, ["export", "controller", "dense", "--observer",
                                          "--rate", "1", "--out", str(out), "--json"])
    assert result.exit_code == 1
    said = json.loads(result.stdout)
    assert said["written"] is False and "the rate is too slow" in said["reason"]
    assert not out.exists()


@pytest.mark.skipif(compiler() is None, reason="no C compiler on this machine")
def test_a_failing_build_writes_nothing(tmp_path, monkeypatch):
    out = tmp_path / "stabiliser"
    monkeypatch.setenv("CC", "false")
    result = CliRunner().invoke(cli.app, ["export", "controller", "table2", "--rate", "400",
                                          "--out", str(out)])
    assert result.exit_code == 1
    said = " ".join(result.stdout.split())
    assert said.startswith("refused, nothing written: '") and "false -std=c99" in said
    assert not any(p.name.startswith("gd_") for p in out.iterdir()) if out.exists() else True


@pytest.mark.parametrize("rate", ["0", "-1", "20000", "nan"])
def test_bad_rate_is_one_line(tmp_path, rate):
    result = CliRunner().invoke(cli.app, ["export", "controller", "table2", "--rate", rate,
                                          "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert result.stderr.strip().startswith("error: --rate")
    assert not (tmp_path / "x").exists()
