"""``gyrodesign report paper``: every shipped study into one report whose figures all load,
whose tables carry every claim of the paper's notes, whose data are the same on every run,
and which an interrupt leaves without a half-written file."""

import html
import json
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

from gyrodesign.report import PAPER_CLAIMS, run_report, study_paths
from gyrodesign.studies import load_study

ROOT = Path(__file__).resolve().parents[1]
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


@pytest.fixture(scope="module")
def small_reports(tmp_path_factory):
    """The same small report run twice at full resolution (two workers: PNG and SVG)."""
    paths = study_paths(ROOT / "studies", SMALL)
    outs = [tmp_path_factory.mktemp(f"report{k}") for k in range(2)]
    results = [run_report(out, paths, quick=False, workers=2) for out in outs]
    return outs, results


@pytest.mark.slow
def test_report_pages_carry_every_figure_and_claim(small_reports):
    (out, _), ((outcomes, _), _) = small_reports
    page = (out / "index.html").read_text()
    parser = _Links()
    parser.feed(page)
    figures = [f"studies/{o.name}/{f}" for o in outcomes for f in o.files if f.endswith(".png")]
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
            assert c["claim"] in markdown and html.escape(c["claim"]) in page
    for claim, _ in PAPER_CLAIMS:
        assert html.escape(claim) in page and claim in markdown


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
    (out, _), _ = small_reports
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


@pytest.mark.slow
def test_an_interrupted_report_leaves_no_half_written_file(tmp_path):
    out = tmp_path / "report"
    run = subprocess.Popen([sys.executable, "-m", "gyrodesign", "report", "paper", "--quick",
                            "--quiet", "--out", str(out), "--only", "fig08_passive_cornering",
                            "--only", "fig09_active_constant_speed", "--only",
                            "certificate_table2"], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not any(out.rglob("*.png")) and time.time() < deadline:   # mid-way through
        time.sleep(0.2)
    run.send_signal(signal.SIGINT)
    run.communicate(timeout=120)
    assert run.returncode != 0                       # it was interrupted, not finished
    assert not (out / "index.html").exists()
    leftovers = [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    assert not leftovers, leftovers
    for path in out.rglob("*"):                      # what is there is whole
        if path.suffix == ".png":
            png_size(path)
        elif path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix == ".svg":
            ET.parse(path)
