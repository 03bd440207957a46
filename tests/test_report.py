"""``gyrodesign report paper``: every shipped study into one report whose figures all load,
whose tables carry every claim of the paper's notes, whose data are the same on every run,
and which an interrupt leaves without a half-written file; a stop (SIGINT, SIGTERM, SIGKILL)
leaves no process running and the folder marked INCOMPLETE."""

import html
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
import zlib
from html.parser import HTMLParser
from pathlib import Path

import pytest

from gyrodesign.mdtext import md_cell
from gyrodesign.report import run_report, study_paths
from gyrodesign.studies.claims import claims_path, load_claims
from gyrodesign.studies import load_study

ROOT = Path(__file__).resolve().parents[1]
# the shipped claims file, every study it names one of the folder's
CLAIMS = load_claims(claims_path(ROOT / "studies"),
                     {p.stem for p in (ROOT / "studies").glob("*.toml")})
PAPER_CLAIMS, FITTED_CHECKS = CLAIMS.claims, CLAIMS.fitted
# Three quick studies of different kinds (modes, frequency response, certificate).
SMALL = ["fig06c_swing_axis", "fig07ab_steer_roll_frf", "certificate_table2"]


def png_size(path: Path) -> tuple[int, int]:
    """Width and height of a valid PNG: signature, IHDR with its CRC, an IEND chunk."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13, f"{path}: no IHDR"
    crc = struct.unpack(">I", data[29:33])[0]
    assert zlib.crc32(data[12:29]) == crc, f"{path}: IHDR CRC"
    assert data[-8:-4] == b"IEND", f"{path}: truncated (no IEND)"
    return struct.unpack(">II", data[16:24])


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links = [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        elif tag == "a" and not attrs.get("href", "#").startswith("#"):
            self.links.append(attrs["href"])


def test_every_paper_claim_is_checked_by_a_shipped_study():
    """Each claim of paper-notes.md maps to checks that exist in the shipped studies."""
    claims = {p.stem: [c.claim for c in load_study(p).checks]
              for p in (ROOT / "studies").glob("*.toml")}
    assert len(PAPER_CLAIMS) == 11     # the bullets of "Quantitative claims" in paper-notes.md
    for claim, refs in PAPER_CLAIMS:
        for study, prefix in refs:
            assert any(c.startswith(prefix) for c in claims[study]), (claim, study, prefix)


def test_the_fitted_checks_are_the_calibrations_targets():
    """The checks the report marks "fitted" on paper_calibrated are, one for one, the targets
    of the calibration file that made it (same kind, mode, value), and every other check of
    the paper's studies is held out."""
    from gyrodesign.files import read_toml

    calibration = read_toml(ROOT / "problems" / "paper_calibrated.toml", "calibration")
    targets = calibration["target"]
    fitted = FITTED_CHECKS["paper_calibrated"]
    checks = [c for study, claims in fitted.items()
              for c in load_study(ROOT / "studies" / f"{study}.toml").checks
              if c.claim in claims]
    assert len(checks) == sum(len(c) for c in fitted.values()) == len(targets) == 4

    def same(check, target) -> bool:
        p = check.params
        modes = p.get("modes", [p.get("mode")])
        if check.type != target["kind"] or not any(target["mode"].startswith(m) for m in modes):
            return False
        if check.type == "critical_speed":
            return p["paper"] == target["value"]
        if check.type == "frequency_band":
            return [p["low_hz"], p["high_hz"]] == target["value"]
        return check.type == "stable"
    assert all(sum(same(c, t) for t in targets) == 1 for c in checks)
    assert all(sum(same(c, t) for c in checks) == 1 for t in targets)


@pytest.mark.parametrize("text, message", [
    ('[[claim]]\ntext = "x"\nchecks = []\n', "checks: must be a non-empty list"),
    ('[[claim]]\ntext = 5\nchecks = [{ study = "a", starts_with = "" }]\n', "text = 5"),
    ('[[claim]]\ntext = "x"\nchecks = [{ study = "nosuch", starts_with = "" }]\n',
     "study 'nosuch': no such study"),
    ('[[claim]]\ntxt = "x"\n', "claim[0].txt: unknown key"),
    ('claim = 3\n', "claim: must be an array of tables"),
    ('[[fitted]]\nvehicle = "v"\nstudy = "a"\nclaims = "all"\n', "claims = 'all'"),
    ('[extra]\n', "extra: unknown key"),
])
def test_a_bad_claims_file_is_one_line(tmp_path, text, message):
    from gyrodesign.errors import ParameterError

    path = claims_path(tmp_path)
    path.parent.mkdir()
    path.write_text(text)
    with pytest.raises(ParameterError, match=re.escape(message)):
        load_claims(path, {"a"})


def test_bad_input_is_refused_before_anything_runs(tmp_path):
    from gyrodesign.errors import ParameterError

    with pytest.raises(ParameterError, match="only = 'fig99': no such study"):
        study_paths(ROOT / "studies", ["fig99"])
    with pytest.raises(ParameterError, match="no such folder"):
        study_paths(tmp_path / "none")
    bad = subprocess.run([sys.executable, "-m", "gyrodesign", "report", "paper", "--only",
                          "fig99", "--out", str(tmp_path / "r")], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert bad.returncode == 2 and "no such study" in bad.stderr
    assert not (tmp_path / "r").exists()
    bad = subprocess.run([sys.executable, "-m", "gyrodesign", "report", "paper", "--only",
                          "fig06c_swing_axis", "--compare", "nosuch", "--out",
                          str(tmp_path / "r")], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)
    assert bad.returncode == 2 and "nosuch" in bad.stderr and len(bad.stderr.splitlines()) == 1
    assert not (tmp_path / "r").exists()


@pytest.fixture(scope="module")
def small_reports(tmp_path_factory):
    """The same small report run twice at full resolution (two workers: PNG and SVG), its
    paper studies compared on paper_calibrated."""
    paths = study_paths(ROOT / "studies", SMALL)
    outs = [tmp_path_factory.mktemp(f"report{k}") for k in range(2)]
    results = [run_report(out, paths, quick=False, workers=2, compare="paper_calibrated",
                          claims=CLAIMS) for out in outs]
    return outs, results


@pytest.mark.slow
def test_report_pages_carry_every_figure_and_claim(small_reports):
    (out, _), (report, _) = small_reports
    outcomes = report.outcomes
    page = (out / "index.html").read_text()
    parser = _Links()
    parser.feed(page)
    figures = [f"{folder}/{o.name}/{f}" for folder, group in
               (("studies", outcomes), ("compare", report.compared.values()))
               for o in group for f in o.files if f.endswith(".png")]
    assert sorted(parser.images) == sorted(figures) and figures
    for src in parser.images:
        width, height = png_size(out / src)
        assert width > 100 and height > 100
    assert sorted(href[:-4] for href in parser.links) == sorted(f[:-4] for f in figures)
    for href in parser.links:                      # the SVG beside every PNG
        assert href.endswith(".svg") and ET.parse(out / href).getroot().tag.endswith("svg")
    markdown = (out / "report.md").read_text()
    for o in outcomes:
        for c in o.checks:
            assert md_cell(c["claim"]) in markdown and html.escape(c["claim"]) in page
    for claim, _ in PAPER_CLAIMS:
        assert html.escape(claim) in page and md_cell(claim) in markdown


@pytest.mark.slow
def test_the_paper_studies_are_judged_on_both_readings(small_reports):
    """Every study on reference; the paper's figure studies (only) again on paper_calibrated,
    each of their checks beside the reference's, marked held out (none of these is a
    calibration target)."""
    (out, _), (report, _) = small_reports
    assert [o.vehicle for o in report.outcomes] == ["reference"] * len(SMALL)
    assert sorted(report.compared) == sorted(o.name for o in report.outcomes if o.figure)
    assert {o.vehicle for o in report.compared.values()} == {"paper_calibrated"}
    page, markdown = (out / "index.html").read_text(), (out / "report.md").read_text()
    for o in report.compared.values():
        first = next(f for f in report.outcomes if f.name == o.name)
        assert [c["claim"] for c in o.checks] == [c["claim"] for c in first.checks]
        for c in o.checks:
            mark = f"{'met' if c['met'] else 'not met'} (held out)"
            row = f"| {md_cell(c['ours'])} | {mark if c['met'] else f'**{mark}**'} |"
            assert row in markdown and html.escape(mark) in page
    # the fields paper_calibrated moves, with both values
    assert "<tr><td>aerodynamics.pressure_centre</td><td>[0.7, 0.9]</td><td>[0.7, 0.8" in page
    assert json.loads((out / "timings.json").read_text())["compared"].keys() == \
        report.compared.keys()


@pytest.mark.slow
def test_report_data_are_the_same_on_every_run(small_reports):
    outs, _ = small_reports
    files = [sorted(p.relative_to(out) for p in out.rglob("*")
                    if p.suffix in (".csv", ".json", ".svg", ".png") and p.name != "timings.json")
             for out in outs]
    assert files[0] == files[1] and len(files[0]) > 10
    for name in files[0]:
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium not installed")
def test_every_figure_loads_in_headless_chromium(small_reports, tmp_path):
    (out, _), _ = small_reports      # (the compared figures, in a closed <details>, too)
    dom = subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={tmp_path}", "--allow-file-access-from-files",
         "--virtual-time-budget=10000", "--dump-dom", (out / "index.html").as_uri()],
        capture_output=True, text=True, timeout=120).stdout
    images = re.findall(r"<img [^>]*>", dom)
    parser = _Links()
    parser.feed((out / "index.html").read_text())
    assert len(images) == len(parser.images) > 0
    assert all('data-loaded="yes"' in img for img in images), \
        [img for img in images if 'data-loaded="yes"' not in img][:3]


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc: no psutil here)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rpartition(")")[2].split()
        except OSError:                              # ended while we looked
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    """``pid`` exists and is not a zombie (an orphan's zombie is reaped by whoever adopted it)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z"
    except OSError:
        return False


def _whole(out: Path) -> None:
    """Every file under ``out`` is whole: no temporary left, every PNG, JSON and SVG valid."""
    leftovers = [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    assert not leftovers, leftovers
    for path in out.rglob("*"):
        if path.suffix == ".png":
            png_size(path)
        elif path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix == ".svg":
            ET.parse(path)


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux's /proc")
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143),
                                       (signal.SIGKILL, -signal.SIGKILL)])
def test_a_stopped_report_stops_everything_and_says_it_is_incomplete(tmp_path, sig, code):
    """Ctrl-C, SIGTERM (timeout, CI cancellation) or SIGKILL to the parent mid-way: it ends
    within a few seconds with the shell's code, no worker outlives it by 5 s, and the folder
    says INCOMPLETE and has no index.html (with SIGINT and SIGTERM, no temporary left and every
    file whole)."""
    out, log = tmp_path / "report", tmp_path / "stderr.txt"
    with log.open("w") as stderr:     # a file, not a pipe: an orphan would hold a pipe open
        run = subprocess.Popen([sys.executable, "-m", "gyrodesign", "report", "paper",
                                "--quick", "--quiet", "--out", str(out), "--only",
                                "fig08_passive_cornering", "--only",
                                "fig09_active_constant_speed", "--only", "certificate_table2"],
                               cwd=ROOT, stdout=subprocess.DEVNULL, stderr=stderr)
    deadline = time.time() + 120
    while not any(out.rglob("*.png")) and time.time() < deadline:   # mid-way through
        time.sleep(0.2)
    workers = _children(run.pid)
    try:
        assert len(workers) >= 2, workers            # two workers (and the resource tracker)
        stopped = time.time()
        run.send_signal(sig)
        assert run.wait(timeout=30) == code, log.read_text()[-2000:]
        assert time.time() - stopped < 5.0
        time.sleep(max(0.0, stopped + 5.0 - time.time()))
        assert not [pid for pid in workers if _alive(pid)]
    finally:                                         # a failing run leaves nothing either
        for pid in [run.pid] + workers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
    assert (out / "INCOMPLETE").exists() and not (out / "index.html").exists()
    stderr = log.read_text()
    if sig != signal.SIGKILL:
        assert "Traceback" not in stderr, stderr[-2000:]
        assert sig != signal.SIGINT or "interrupted:" in stderr   # one line, not "Aborted!"
        _whole(out)


def test_a_run_starts_by_marking_its_folder_and_clearing_a_killed_runs_temporaries(tmp_path):
    from gyrodesign.files import finish_output, start_output

    (tmp_path / "studies" / "a").mkdir(parents=True)
    stale = [tmp_path / ".index.html.k3x_9abc.tmp", tmp_path / "studies" / "a" /
             ".modes.json.0123abcd.tmp"]
    kept = [tmp_path / ".notes.tmp", tmp_path / "index.html", tmp_path / "data.csv"]
    for path in stale + kept:
        path.write_text("x")
    start_output(tmp_path, "a report", remove=("index.html",))
    assert not any(p.exists() for p in stale)
    assert [p.exists() for p in kept] == [True, False, True]    # index.html: the earlier run's
    assert "a report" in (tmp_path / "INCOMPLETE").read_text()
    finish_output(tmp_path)
    assert not (tmp_path / "INCOMPLETE").exists()


def test_an_interrupted_study_run_leaves_no_summary_beside_new_data(tmp_path, monkeypatch):
    """``study run`` stopped while writing: the earlier summary is gone and the folder is
    marked; run to the end: summary written, marker gone."""
    from gyrodesign.studies import run_study, runner

    spec = load_study(ROOT / "studies" / "fig05a_fixed_gyroscope.toml")
    (tmp_path / "summary.md").write_text("the earlier run's summary")
    (tmp_path / ".modes.json.abcd1234.tmp").write_text("x")

    def stop(*args, **kwargs):
        raise KeyboardInterrupt
    with monkeypatch.context() as patch:
        patch.setattr(runner, "save_figure", stop)
        with pytest.raises(KeyboardInterrupt):
            run_study(spec, tmp_path, quick=True)
    assert (tmp_path / "INCOMPLETE").exists() and (tmp_path / "modes.json").exists()
    assert not (tmp_path / "summary.md").exists()
    assert not (tmp_path / ".modes.json.abcd1234.tmp").exists()
    run_study(spec, tmp_path, quick=True)
    assert not (tmp_path / "INCOMPLETE").exists() and (tmp_path / "summary.md").exists()


CERT, FIG5A = "certificate_table2", "fig05a_fixed_gyroscope"


@pytest.mark.parametrize("text, first", [
    ('{"studies": 5}', CERT), ("[]", CERT), ("\xff\xfe", CERT), ("{", CERT),
    (f'{{"studies": {{"{FIG5A}": "x", "{CERT}": null}}}}', CERT),
    (f'{{"studies": {{"{FIG5A}": true, "{CERT}": NaN}}}}', CERT),
    (f'{{"studies": {{"{FIG5A}": 50, "{CERT}": 1.5}}}}', FIG5A)])
def test_a_corrupt_timings_file_only_loses_the_order(tmp_path, text, first):
    """An earlier run's timings.json orders the studies (longest first); one that is corrupt
    or oddly typed is ignored (entry by entry) and the slow kinds go first."""
    from gyrodesign.report import _order

    (tmp_path / "timings.json").write_bytes(text.encode("latin-1"))
    paths = study_paths(ROOT / "studies", [FIG5A, CERT])
    jobs = [(str(p), str(tmp_path / p.stem), True, None) for p in paths]
    assert Path(_order(jobs, tmp_path)[0][0]).stem == first


def test_an_error_in_a_worker_stops_the_others_and_is_raised(tmp_path):
    """A study that fails in one worker: its error reaches the caller and no worker is left
    (the other, still busy, stopped)."""
    import multiprocessing

    from gyrodesign.errors import ParameterError
    from gyrodesign.report import _run_parallel
    from gyrodesign.sweeps import Engine

    jobs = [(str(ROOT / "studies" / "certificate_table2.toml"), str(tmp_path / "c"), True, None),
            (str(tmp_path / "missing.toml"), str(tmp_path / "m"), True, None)]
    started = time.time()
    with pytest.raises(ParameterError, match="missing.toml"):
        _run_parallel(jobs, Engine(2), lambda job, outcome: None)
    assert time.time() - started < 30 and not multiprocessing.active_children()


def test_a_failing_study_is_its_section_and_the_run_exits_1(tmp_path):
    """A study that raises while it runs (here: its problem file is missing, which only its
    run can find) does not take the report with it: the other study completes, the failed
    one's section and summary row say why in one line, its traceback is in error.txt, the
    command names it on stderr and exits 1 -- no traceback on the terminal."""
    folder = tmp_path / "studies"
    folder.mkdir()
    shutil.copy(ROOT / "studies" / "fig06c_swing_axis.toml", folder)
    broken = (ROOT / "studies" / "sizing_swing_torque.toml").read_text().replace(
        'problem = "../problems/min_angular_momentum.toml"', 'problem = "missing.toml"')
    assert "missing.toml" in broken
    (folder / "sizing_broken.toml").write_text(broken)
    out = tmp_path / "r"
    run = subprocess.run([sys.executable, "-m", "gyrodesign", "report", "paper", "--quick",
                          "--quiet", "--folder", str(folder), "--out", str(out),
                          "--compare", "none"], capture_output=True, text=True, cwd=ROOT,
                         timeout=300)
    assert run.returncode == 1, run.stderr
    assert run.stderr.strip().splitlines() == [
        f"error: study sizing_broken on reference: problem '{folder / 'missing.toml'}': "
        "no such file"]
    assert "Traceback" not in run.stdout + run.stderr
    markdown, page = (out / "report.md").read_text(), (out / "index.html").read_text()
    assert "| **failed** |" in markdown and '<td class="notmet">failed</td>' in page
    assert "failed on reference: problem" in markdown and "failed on reference" in page
    assert "Traceback" in (out / "studies" / "sizing_broken" / "error.txt").read_text()
    assert (out / "studies" / "fig06c_swing_axis" / "summary.md").is_file()
    assert not (out / "INCOMPLETE").exists()
