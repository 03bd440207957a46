"""Study files: validation before computation, the checks' verdicts, and every shipped study runs."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.mdtext import md_cell
from gyrodesign.studies import load_study, parse_study, run_study

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "studies").glob("*.toml"))


def minimal(**changes):
    data = {"title": "t", "kind": "modes", "vehicle": "benchmark_bicycle",
            "settings": {"speeds": "1:10:40"}}
    data.update(changes)
    return data


@pytest.mark.parametrize("data, message", [
    (minimal(kind="eigenstuff"), "kind = 'eigenstuff': unknown analysis"),
    (minimal(settings={"speeds": "10:1:40"}), "settings.speeds = '10:1:40': need 0 <= START < STOP"),
    (minimal(settings={"speeds": "1-10"}), "settings.speeds = '1-10': must be START:STOP:N"),
    (minimal(settings={"sppeds": "1:10:40"}), "settings.sppeds: unknown setting for kind 'modes'"),
    (minimal(variants=[{"name": "a", "overrides": {"rear_tyre.stifness": 1.0}}]),
     "variants[0] 'a': overrides: rear_tyre.stifness: unknown key"),
    (minimal(variants=[{"name": "a", "overrides": {"rear_frame.mass": -3.0}}]),
     "variants[0] 'a': overrides: rear_frame.mass = -3.0 kg: must be > 0 kg"),
    (minimal(variants=[{"name": "a", "stabiliser": "passive"}]),
     "has no [gyroscope] table"),
    (minimal(checks=[{"claim": "c", "type": "vibes"}]), "type = 'vibes': unknown check"),
    (minimal(checks=[{"claim": "c", "type": "stable", "variant": "nope"}]),
     "variant = 'nope': no such variant"),
    (minimal(checks=[{"claim": "c", "type": "stable", "variant": "benchmark_bicycle", "mood": 1}]),
     "mood: unknown parameter of check 'stable'"),
    (minimal(checks=[{"claim": "c", "type": "impulse", "variant": "benchmark_bicycle"}]),
     "needs a study of kind 'gyroscopic_torque'"),
])
def test_bad_study_fails_with_one_line(data, message):
    with pytest.raises(ParameterError) as info:
        parse_study(data, name="s")
    assert message in str(info.value) and "\n" not in str(info.value)


def _active(schedule):
    return minimal(vehicle="reference", variants=[
        {"name": "a", "stabiliser": "active", "schedule": schedule}])


@pytest.mark.parametrize("design", [True, False])
@pytest.mark.parametrize("schedule, message", [
    ("tabel2", "schedule '" + str(ROOT / "studies" / "tabel2") + "': no such file"),
    ({"setpoints": [[10.0, -1.0, 1.0]]}, "set-point at 10 m/s: q = -1 must be >= 0"),
    ({"setpoints": [[10.0, 1.0]]}, "setpoints: must be a list of [speed m/s, q, r] triples"),
    ({"synthesis": "no_such_problem.toml"}, "no_such_problem.toml"),
])
def test_bad_schedule_is_refused_with_or_without_its_design(schedule, message, design):
    """The report validates every study without designing its schedules (design=False):
    the same inputs are refused either way."""
    with pytest.raises(ParameterError) as info:
        parse_study(_active(schedule), name="s", base_dir=ROOT / "studies", design=design)
    assert message in str(info.value)


def test_validation_without_design_leaves_the_schedule_undesigned():
    spec = parse_study(_active({"setpoints": [[10.0, 1.0, 1.0], [20.0, 1.0, 1.0]]}), name="s",
                       design=False)
    designed = parse_study(_active({"setpoints": [[10.0, 1.0, 1.0], [20.0, 1.0, 1.0]]}),
                           name="s")
    assert spec.variants[0].schedule is None
    assert designed.variants[0].schedule.speeds == (10.0, 20.0)


def test_checks_judge_against_the_published_benchmark(tmp_path):
    """critical_speed is met within its tolerance and not met outside it (Meijaard 2007: 4.2924)."""
    spec = parse_study(minimal(checks=[
        {"claim": "weave speed", "type": "critical_speed", "variant": "benchmark_bicycle",
         "modes": ["weave"], "paper": 4.2924, "tolerance": 0.001, "direction": "stabilising"},
        {"claim": "wrong weave speed", "type": "critical_speed", "variant": "benchmark_bicycle",
         "modes": ["weave"], "paper": 3.0, "tolerance": 0.05},
        {"claim": "capsize destabilises", "type": "critical_speed", "variant": "benchmark_bicycle",
         "modes": ["capsize"], "paper": 6.0243, "tolerance": 0.001, "direction": "destabilising"},
        {"claim": "self-stable between", "type": "stable", "variant": "benchmark_bicycle",
         "speeds": [4.5, 5.8]},
        {"claim": "unstable at walking pace", "type": "unstable", "variant": "benchmark_bicycle",
         "speeds": [1.0, 3.0]},
    ]), name="bench")
    result = run_study(spec, tmp_path)
    assert [c.met for c in result.checks] == [True, False, True, True, True]
    assert "4.29 m/s" in result.checks[0].ours
    summary = (tmp_path / "summary.md").read_text()
    assert "4 of 5 met" in summary and "wrong weave speed" in summary
    assert json.loads((tmp_path / "checks.json").read_text())[1]["met"] is False


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    """Every shipped study run quick, once, as `gyrodesign report paper --quick` runs them
    (two workers); the tests below read each study's files from it."""
    from gyrodesign.report import run_report, study_paths

    out = tmp_path_factory.mktemp("quick_report")
    outcomes, _ = run_report(out, study_paths(ROOT / "studies"), quick=True, workers=2)
    return out, {o.name: o for o in outcomes}


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_study_runs_quick(path, quick_report):
    spec = load_study(path)
    out, outcomes = quick_report
    result, folder = outcomes[spec.name], out / "studies" / spec.name
    assert len(result.checks) == len(spec.checks) > 0
    for name in result.files:
        assert (folder / name).stat().st_size > 0
    assert any(name.endswith(".png") for name in result.files)
    assert not any(name.endswith(".svg") for name in result.files)   # quick: PNG only
    summary = (folder / "summary.md").read_text()
    for check in spec.checks:
        assert md_cell(check.claim) in summary       # as text: "|jerk|" has escaped pipes
    # Every certificate a study writes re-checks from its file, and says what it claims.
    from gyrodesign.robust.verification import verify_file

    for name in result.files:
        if name.startswith("certificate_"):
            claimed = json.loads((folder / name).read_text())["proved"]
            assert verify_file(folder / name).valid == claimed, name


@pytest.mark.slow
@pytest.mark.parametrize("name", ["certificate_table2", "certificate_table2_constant_speed"])
def test_shipped_certificates_get_clarabels_verdicts_from_scs(name, tmp_path):
    """Solver independence: with SCS in place of Clarabel every claim of the study (proved, or
    for the reference as read not proved) is met again.  The jerk-bounded study takes SCS about
    two minutes and is measured by `gyrodesign study run
    studies/certificate_table2_braking_jerk.toml --set solver=SCS` (README), not here."""
    spec = load_study(ROOT / "studies" / f"{name}.toml", {"solver": "SCS"})
    result = run_study(spec, tmp_path)
    assert result.all_met, [(c.claim, c.ours) for c in result.checks if not c.met]
    assert all(json.loads((tmp_path / f).read_text())["solver"] == "SCS"
               for f in result.files if f.startswith("certificate_"))


def test_study_cli_json_vehicle_and_set(tmp_path):
    """--json prints the claims, --vehicle runs the study on another vehicle file, --set
    replaces a setting (validated like the file's own), and the error keeps its [table]."""
    def run(*args):
        return subprocess.run([sys.executable, "-m", "gyrodesign", "study", "run", *args],
                              capture_output=True, text=True, timeout=300, cwd=ROOT)

    study = str(ROOT / "studies" / "fig06c_swing_axis.toml")
    bike = tmp_path / "bike.toml"
    bike.write_text((ROOT / "gyrodesign" / "vehicle" / "vehicles" / "reference.toml").read_text()
                    .replace('name = "reference"', 'name = "my bike"'))
    ok = run(study, "--quick", "--json", "--vehicle", str(bike), "--out", str(tmp_path / "o"))
    data = json.loads(ok.stdout)
    assert ok.returncode == 0 and data["all_met"] and len(data["checks"]) == 4
    assert "vehicle: `" in (tmp_path / "o" / "summary.md").read_text()
    assert str(bike) in (tmp_path / "o" / "summary.md").read_text()
    bad = run(study, "--vehicle", "benchmark_bicycle")
    assert bad.returncode == 2 and "has no [gyroscope] table" in bad.stderr
    bad = run(study, "--set", "speeds=fast")
    assert bad.returncode == 2 and "settings.speeds" in bad.stderr


def test_study_cli_bad_input_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('title = "t"\nkind = "eigenstuff"\nvehicle = "reference"\n')
    result = subprocess.run([sys.executable, "-m", "gyrodesign", "study", "run", str(bad)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "unknown analysis" in result.stderr
    assert "Traceback" not in result.stderr


def test_study_list_names_every_shipped_study():
    result = subprocess.run([sys.executable, "-m", "gyrodesign", "study", "list"], cwd=ROOT,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0
    for path in SHIPPED:
        assert path.name in result.stdout
    listed = json.loads(subprocess.run([sys.executable, "-m", "gyrodesign", "study", "list",
                                        "--json"], cwd=ROOT, capture_output=True, text=True,
                                       timeout=120).stdout)
    assert [item["file"] for item in listed] == [p.name for p in SHIPPED]
    assert all(item["error"] is None and item["claims"] > 0 for item in listed)
