"""Study files: validation before computation, the checks' verdicts, and every shipped study runs."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.mdtext import md_cell
from gyrodesign.studies import load_study, parse_study, run_study
from gyrodesign.sweeps import Engine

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
    (minimal(checks=[{"claim": "c", "type": ["stable"]}]), "type = ['stable']: unknown check"),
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


def _stable(**params):
    return minimal(checks=[{"claim": "c", "type": "stable", "variant": "benchmark_bicycle",
                            **params}])


def _critical(**params):
    return minimal(checks=[{"claim": "c", "type": "critical_speed", "variant": "benchmark_bicycle",
                            "modes": ["weave"], "paper": 4.3, **params}])


@pytest.mark.parametrize("data, message", [
    (_stable(speeds="fast"), "checks[0]: speeds = 'fast' m/s: must be [LOW, HIGH], two speeds"),
    (_stable(speeds=[5.0, 1.0]), "speeds = [5.0, 1.0] m/s: must be [LOW, HIGH]"),
    (_stable(speeds=[1.0, 2.0, 3.0]), "speeds = [1.0, 2.0, 3.0] m/s: must be [LOW, HIGH]"),
    (_stable(margin="big"), "checks[0]: margin = 'big' 1/s: must be a number"),
    (_stable(margin=True), "checks[0]: margin = true 1/s: must be a number"),
    (_stable(margin=float("nan")), "checks[0]: margin = nan 1/s: must be a number"),
    (_stable(modes="weave"), "checks[0]: modes = 'weave': must be a list of names"),
    (_critical(paper="53"), "checks[0]: paper = '53': must be a number"),
    (_critical(paper=10 ** 400), "checks[0]: paper = <a 401-digit integer>: must be a number"),
    (_critical(direction="up"), "direction = 'up': must be one of destabilising, stabilising, any"),
    (minimal(checks=[{"claim": "c", "type": "parameter_threshold", "variant": "benchmark_bicycle",
                      "field": "steering.dampin", "low": 0.0, "high": 10.0, "speeds": [1, 10],
                      "paper": 5.0}]), "checks[0]: low: steering.dampin: unknown key"),
    (minimal(checks=[{"claim": "c", "type": "parameter_threshold", "variant": "benchmark_bicycle",
                      "field": "steering.damping", "low": 0.0, "high": 1e9, "speeds": [1, 10],
                      "paper": 5.0}]),
     "checks[0]: high: steering.damping = 1000000000.0 N m s/rad: must be <= 100000 N m s/rad"),
])
def test_check_parameters_of_the_wrong_type_fail_when_read(data, message):
    """A string where a number belongs failed halfway through the report (which then wrote
    nothing); now the study is refused when it is read."""
    with pytest.raises(ParameterError) as info:
        parse_study(data, name="s")
    assert message in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("names", [("Twin", "twin"), ("a b", "a_b"), ("x!", "X"), ("a", "a")])
def test_variants_that_would_share_data_files_are_refused(names):
    data = minimal(variants=[{"name": n} for n in names])
    with pytest.raises(ParameterError, match=r"variants: names .* would share the data files"):
        parse_study(data, name="s")


@pytest.mark.parametrize("name", ["..", ".", ".hidden", 'x"><img src=x onerror=alert(1)>',
                                  "a/b", "", "a b"])
def test_unsafe_study_names_are_refused(name):
    with pytest.raises(ParameterError, match="must be a safe file name"):
        parse_study(minimal(), name=name)


def test_a_file_named_dots_toml_is_refused(tmp_path):
    """``...toml`` has the stem ``..``: its results would go into the parent folder."""
    path = tmp_path / "...toml"
    path.write_text('title = "t"\nkind = "modes"\nvehicle = "benchmark_bicycle"\n')
    with pytest.raises(ParameterError, match=r"study name '\.\.': must be a safe file name"):
        load_study(path)


@pytest.mark.parametrize("data, message", [
    (minimal(variants=[{"name": "a", "overrides": "x"}]),
     "variants[0] 'a': overrides: must be a table of dotted vehicle fields"),
    (minimal(variants=[{"name": "a", "overrides": {"rear_frame.mass": True}}]),
     "rear_frame.mass = true kg: must be a finite number"),
    (minimal(vehicle="reference", variants=[
        {"name": "a", "overrides": {"gyroscope.angular_momentum": True}}]),
     "gyroscope.angular_momentum = true N m s: must be a number from 0 to 333.009 N m s"),
    (minimal(vehicle="reference", variants=[
        {"name": "a", "overrides": {"gyroscope.angular_momentum": 1e6}}]),
     "gyroscope.angular_momentum = 1000000.0 N m s: must be a number from 0 to 333.009 N m s"),
    (minimal(variants=5), "variants: must be an array of tables"),
    (minimal(checks={"claim": "c"}), "checks: must be an array of tables"),
    (minimal(figure=5), "figure = 5: must be a string"),
])
def test_bad_variants_and_overrides(data, message):
    with pytest.raises(ParameterError) as info:
        parse_study(data, name="s")
    assert message in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("content, message", [
    (b"title = 'caf\xe9'", "not UTF-8 text (byte 0xe9"),
    (b"title = [" + b"[" * 100000, "not valid TOML: nested too deeply"),
])
def test_unreadable_study_file(tmp_path, content, message):
    path = tmp_path / "s.toml"
    path.write_bytes(content)
    with pytest.raises(ParameterError, match=re.escape(f"study '{path}': {message}")):
        load_study(path)


def test_settings_that_are_not_a_table_with_settings_given(tmp_path):
    """``--set`` merged into a file's settings that are not a table: refused, not a TypeError."""
    path = tmp_path / "s.toml"
    path.write_text('title = "t"\nkind = "modes"\nvehicle = "benchmark_bicycle"\nsettings = 3\n')
    with pytest.raises(ParameterError, match="settings: must be a table"):
        load_study(path, {"speeds": "1:10:5"})


def test_a_directory_is_not_a_study(tmp_path):
    with pytest.raises(ParameterError, match="is a directory, not a file"):
        load_study(tmp_path)


@pytest.mark.parametrize("axis, message", [
    ({"field": "gyroscope.swing_stifness", "range": "0:10:3"},
     "settings.y: gyroscope.swing_stifness: unknown key"),
    ({"field": "gyroscope.swing_stiffness", "range": "0:1e9:3"},
     "settings.y: gyroscope.swing_stiffness = 1000000000.0 N m/rad: must be <= 1e+06 N m/rad"),
])
def test_design_map_axes_checked_when_read(axis, message):
    """Both ends of each axis, on the study's vehicle, before any of the map is computed."""
    data = minimal(kind="design_map", vehicle="reference", settings={"y": axis})
    with pytest.raises(ParameterError) as info:
        parse_study(data, name="s")
    assert message in str(info.value)


_OMEGA = {"field": "gyroscope.angular_momentum", "range": "0:200:3"}


@pytest.mark.parametrize("settings, variants, message", [
    ({"y": _OMEGA}, None, "settings.y.field = 'gyroscope.angular_momentum': the same field as "
                          "settings.x"),       # a map with one axis, exit 0, before
    ({"z": _OMEGA}, None, "settings.z.field = 'gyroscope.angular_momentum': the same field as "
                          "settings.x"),       # an internal error after the whole map, before
    ({"z": {"field": "gyroscope.swing_axis_angle_deg", "range": "0:400:4"}}, None,
     "settings.z: gyroscope.swing_axis_angle_deg = 400.0 deg: must be <= 90 deg"),
    ({"x": {"field": "gyroscope.angular_momentum", "range": "0:200:1001"}}, None,
     "settings.x.range = '0:200:1001': N = 1001 must be between 2 and 1000"),
    ({"x": {"field": "gyroscope.angular_momentum", "range": "0:200:1000"},
      "y": {"field": "gyroscope.swing_stiffness", "range": "0:1000:1000"},
      "z": {"field": "gyroscope.swing_axis_angle_deg", "range": "0:90:2"}}, None,
     "settings: 2000000 design points (1000 x 1000 x 2); a design map takes at most 1000000"),
    ({}, [{"name": "a", "stabiliser": "passive"}, {"name": "b", "stabiliser": "passive"}],
     "variants: 2 variants (a, b); a design map maps one vehicle"),   # b was ignored
    ({"y": {"field": "gyroscope.layout", "range": "0:1:3"}}, None,    # was "must be a string"
     "settings.y.field = 'gyroscope.layout': not a number of the vehicle (it is 'single')"),
])
def test_a_design_maps_axes_and_variants_are_checked_when_read(settings, variants, message):
    data = minimal(kind="design_map", vehicle="reference", settings=settings,
                   **({"variants": variants} if variants else {}))
    with pytest.raises(ParameterError) as info:
        parse_study(data, name="s")
    assert message in str(info.value) and "np.float64" not in str(info.value)


def test_every_variants_box_is_checked_before_anything_is_computed():
    """The second variant's box was checked only when its turn came, after the first's runs."""
    box = ["gyroscope.swing_damping=2:4"]
    data = minimal(kind="monte_carlo", vehicle="reference", settings={"uncertain": box},
                   variants=[{"name": "a", "stabiliser": "passive"},
                             {"name": "b", "stabiliser": "passive",
                              "overrides": {"gyroscope.swing_damping": 0.0}}])
    parse_study(dict(data, variants=data["variants"][:1]), name="s")
    data["settings"]["uncertain"] = ["gyroscope.swing_damping=-20%:+20%"]
    with pytest.raises(ParameterError, match="variant 'b': settings.uncertain "
                                             "gyroscope.swing_damping: the vehicle's value is 0"):
        parse_study(data, name="s")


def test_every_shipped_study_still_loads():
    """The checks' types and the vehicle bounds accept every shipped study as it is."""
    for path in SHIPPED:
        assert load_study(path, design=False).checks


def _active(schedule):
    return minimal(vehicle="reference", variants=[
        {"name": "a", "stabiliser": "active", "schedule": schedule}])


@pytest.mark.parametrize("design", [True, False])
@pytest.mark.parametrize("schedule, message", [
    ("tabel2", "schedule '" + str(ROOT / "studies" / "tabel2") + "': no such file"),
    ({"setpoints": [[10.0, -1.0, 1.0]]}, "set-point at 10 m/s: q = -1 must be >= 0"),
    ({"setpoints": [[10.0, 1.0]]}, "setpoints: must be a list of [speed m/s, q, r] triples"),
    ({"synthesis": "no_such_problem.toml"}, "no_such_problem.toml"),
    ({"synthesis": 5}, "synthesis = 5: must be the path of a synthesis problem file"),
    ({"setpoints": [[10.0, True, 1.0]]}, "setpoints = [[10.0, true, 1.0]]: must be a list of finite"),
    ({"setpoints": [[10.0, float("nan"), 1.0]]}, "setpoints = [[10.0, nan, 1.0]]: must be a list"),
    ({"setpoints": [[10.0, 1.0, 1.0]], "design_acceleration": "x"},
     "design_acceleration = ['x'] m/s^2: must be a list of finite numbers"),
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


def test_a_studys_summary_says_where_and_how_long_its_sweep_ran(tmp_path):
    """The data files are the same on any engine; the summary is the run's account."""
    data = minimal(kind="design_map", vehicle="reference", settings={
        "x": {"field": "gyroscope.angular_momentum", "range": "40:200:3"},
        "y": {"field": "gyroscope.swing_stiffness", "range": "0:1000:2"}, "speeds": "10:80:5"})
    run_study(parse_study(data, name="map"), tmp_path, engine=Engine(0))
    assert re.search(r"^- computed: 2 rows on this process in \d+\.\d s$",
                     (tmp_path / "summary.md").read_text(), re.M)
    run_study(parse_study(minimal(), name="modes"), tmp_path / "modes")
    assert "- computed:" not in (tmp_path / "modes" / "summary.md").read_text()   # no sweep


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    """Every shipped study run quick, once, as `gyrodesign report paper --quick` runs them
    (two workers, the paper's studies also on paper_calibrated); the tests below read each
    study's files from it."""
    from gyrodesign.report import COMPARE_DEFAULT, run_report, study_paths

    out = tmp_path_factory.mktemp("quick_report")
    report = run_report(out, study_paths(ROOT / "studies"), quick=True, workers=2,
                        compare=COMPARE_DEFAULT)
    return out, {o.name: o for o in report.outcomes}, report.compared


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_study_runs_quick(path, quick_report):
    spec = load_study(path)
    out, outcomes, _ = quick_report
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
    from gyrodesign.robust.box_certificate import verify_file      # either kind

    for name in result.files:
        if name.startswith("certificate_"):
            claimed = json.loads((folder / name).read_text())["proved"]
            assert verify_file(folder / name).valid == claimed, name


@pytest.mark.slow
def test_the_paper_studies_run_on_paper_calibrated_and_meet_its_targets(quick_report):
    """Every figure study runs on paper_calibrated too, each check beside its reference twin;
    the calibration's critical-speed and stability targets are met there through the studies'
    own checks (its wobble band was fitted over 40-80 m/s; the study checks 5-80 m/s)."""
    from gyrodesign.studies.claims import claims_path, load_claims

    fitted_checks = load_claims(claims_path(ROOT / "studies")).fitted

    out, outcomes, compared = quick_report
    assert sorted(compared) == sorted(n for n, o in outcomes.items() if o.figure)
    for name, o in compared.items():
        assert o.vehicle == "paper_calibrated"
        assert [c["claim"] for c in o.checks] == [c["claim"] for c in outcomes[name].checks]
        assert (out / "compare" / name / "summary.md").is_file()
    fitted = {c["claim"]: c["met"] for c in compared["fig05a_fixed_gyroscope"].checks
              if c["claim"] in fitted_checks["paper_calibrated"]["fig05a_fixed_gyroscope"]}
    assert {k for k, met in fitted.items() if met} == {
        "capsize stable over the whole range", "weave unstable below about 7.2 m/s",
        "wobble unstable above about 53 m/s"}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["certificate_table2_constant_speed"])
def test_shipped_certificates_get_clarabels_verdicts_from_scs(name, tmp_path):
    """Solver independence: with SCS in place of Clarabel every claim of the study is met
    again.  certificate_table2 (whose refusal of the reference as read takes SCS about three
    minutes: a diagnosis per cell, four kappas each) and the jerk-bounded study are measured
    by `gyrodesign study run studies/NAME.toml --set solver=SCS` (README), not here: the CI
    run's budget."""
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
    assert bad.returncode == 2 and "--set: settings.speeds = 'fast'" in bad.stderr


def test_a_bad_setting_is_named_where_it_was_given(tmp_path):
    """A --set value's error was attributed to the study file, which held no such value."""
    study = tmp_path / "modes.toml"
    study.write_text('title = "t"\nkind = "modes"\nvehicle = "benchmark_bicycle"\n'
                     '[settings]\nspeeds = "fast"\n')
    with pytest.raises(ParameterError, match=rf"^{re.escape(str(study))}: settings\.speeds = "
                                             "'fast'"):
        load_study(study)
    with pytest.raises(ParameterError, match=r"^--set: settings\.speeds = 'slow'"):
        load_study(study, {"speeds": "slow"})
    with pytest.raises(ParameterError, match=r"^--set: settings\.bogus: unknown setting"):
        load_study(study, {"speeds": "1:10:5", "bogus": 1})


def test_sweep_options_on_a_study_without_a_sweep_say_they_do_nothing(tmp_path):
    """--workers on a modes study was ignored without a word."""
    study = tmp_path / "modes.toml"
    study.write_text('title = "t"\nkind = "modes"\nvehicle = "benchmark_bicycle"\n'
                     '[settings]\nspeeds = "1:10:5"\n')
    result = subprocess.run([sys.executable, "-m", "gyrodesign", "study", "run", str(study),
                             "--workers", "2", "--quiet", "--out", str(tmp_path / "o")],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode in (0, 1), result.stderr
    assert "note: --workers and --scheduler have no effect on a 'modes' study" in result.stderr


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


@pytest.mark.slow
def test_a_calibration_study_judges_the_fit_against_its_truth(tmp_path):
    """The shipped synthetic calibration study: met against the reference it was made from,
    not met against another truth (the rider's lean stiffness 10 % off), whose value its
    interval then misses too."""
    source = (ROOT / "studies" / "calibration_synthetic.toml").read_text()
    text = source.replace('problem = "../problems/', f'problem = "{ROOT}/problems/') \
        .replace('stabiliser = "passive"', 'stabiliser = "passive"\n'
                 'overrides = { "rider.lean_stiffness" = 486.0 }') \
        + '\n[[checks]]\nclaim = "intervals"\ntype = "calibration_intervals"\n' \
          'variant = "reference"\n'
    path = tmp_path / "calibration_other_truth.toml"
    path.write_text(text)
    result = run_study(load_study(path), tmp_path / "out")
    assert [c.met for c in result.checks] == [True, False, False]
    assert "rider.lean_stiffness: 700 -> 441.8 (truth 486" in result.checks[1].ours
    assert json.loads((tmp_path / "out" / "calibration.json").read_text())["seconds"] is None


def test_a_sizing_study_whose_lmi_problem_is_not_an_lmi_sizing_stops_before_any_work(
        tmp_path, monkeypatch):
    """settings.lmi_problem names a synthesis problem, or an OCP: one line, and no task of
    the sweep (OCP or LMI) has started."""
    from gyrodesign.studies import sizing

    text = (ROOT / "studies" / "sizing_angular_momentum.toml").read_text()
    text = text.replace('"../problems/min_angular_momentum.toml"',
                        f'"{(ROOT / "problems" / "min_angular_momentum.toml").as_posix()}"')

    def no_work(*args, **kwargs):
        raise AssertionError("a sweep started")
    monkeypatch.setattr(sizing, "run_sweep", no_work)
    for problem, message in (("synthesis_limits", "must be an lmi_sizing problem"),
                             ("min_angular_momentum", "kind = 'min_angular_momentum': must be "
                                                      "'synthesis' or 'lmi_sizing'")):
        wrong = text.replace('"../problems/lmi_min_angular_momentum.toml"',
                             f'"{(ROOT / "problems" / f"{problem}.toml").as_posix()}"')
        (tmp_path / "sizing_wrong_lmi.toml").write_text(wrong)
        spec = load_study(tmp_path / "sizing_wrong_lmi.toml")
        with pytest.raises(ParameterError, match=message):
            sizing.run_sizing(spec, True, lambda text: None)
