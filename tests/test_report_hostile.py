"""Hostile names and texts in a study (its file name, title, description, claims, settings,
variants) reach ``index.html``, ``report.md`` and ``summary.md`` as text: no element, no
attribute, no link of theirs appears, in the page's DOM as Chromium builds it either."""

import dataclasses
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest
from markdown_it import MarkdownIt

from gyrodesign.report import Report, StudyOutcome, _context, _html, _markdown, run_report
from gyrodesign.studies import load_study
from gyrodesign.studies.checks import CheckResult
from gyrodesign.studies.runner import summary_markdown

ROOT = Path(__file__).resolve().parents[1]

# Each payload, were it markup, would add an element or attribute or mark the page's body.
MARK = "document.body.dataset.pwned=1"
NAME = f'x"><img src=x onerror={MARK}>'
TEXTS = [
    f"<script>{MARK}</script>",
    "<iframe src=javascript:alert(1)></iframe>",
    f"[click](javascript:{MARK})",
    f"' onmouseover='{MARK}",
    f"</td></tr></table><img src=y onerror={MARK}>",
    "a | b \\| c & d",
]
HOSTILE = " ".join(TEXTS)
# The study's folder in a URL: NAME percent-encoded.
QUOTED = "x%22%3E%3Cimg%20src%3Dx%20onerror%3Ddocument.body.dataset.pwned%3D1%3E"


def hostile_outcome() -> StudyOutcome:
    """A finished study as a hostile file would make it: every field the user writes."""
    return StudyOutcome(
        name=NAME, title=f"title {HOSTILE}", figure="<b>5a</b>", kind="modes",
        description=f"description {HOSTILE}", discussion=f"discussion {HOSTILE}",
        settings={"speeds": f"speeds {HOSTILE}"},
        variants=[{"name": f"variant {HOSTILE}", "stabiliser": "none",
                   "overrides": f"overrides {HOSTILE}"}],
        checks=[{"claim": f"claim {HOSTILE}", "paper": f"paper {HOSTILE}",
                 "ours": f"ours {HOSTILE}", "met": False, "note": f"note {HOSTILE}"}],
        files=[f"{NAME}.png", f"{NAME}.svg", "root_locus.png"], seconds=1.0,
        vehicle=f"vehicle {HOSTILE}")


class _Dom(HTMLParser):
    """Every element with its attributes, and the text between them."""

    def __init__(self, text: str):
        super().__init__()
        self.elements, self.text = [], []
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self.elements.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)


# What the report itself puts on a figure: it says whether it loaded.
OWN_HANDLERS = {"onload": "this.dataset.loaded='yes'",
                "onerror": "this.dataset.loaded='no'; this.classList.add('missing')"}


def assert_nothing_injected(html_text: str, quoted_name: str) -> None:
    """No script, iframe or foreign handler; every image and link is the report's own (a
    figure under the study's quoted folder, an anchor of safe characters)."""
    dom = _Dom(html_text)
    tags = [tag for tag, _ in dom.elements]
    assert "script" not in tags and "iframe" not in tags, tags
    for tag, attrs in dom.elements:
        assert "data-pwned" not in attrs, (tag, attrs)
        for key, value in attrs.items():
            assert not key.startswith("on") or OWN_HANDLERS.get(key) == value, (tag, attrs)
            assert "javascript:" not in (value or ""), (tag, attrs)
        if tag == "img":
            assert attrs["src"].startswith((f"studies/{quoted_name}/",
                                            f"compare/{quoted_name}/")), attrs
        if tag == "a" and "href" in attrs and attrs["href"].startswith("#"):
            assert set(attrs["href"][1:]) <= set("abcdefghijklmnopqrstuvwxyz"
                                                 "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-"), attrs


def assert_markdown_is_text(markdown: str, quoted_name: str) -> None:
    """No raw tag of the payloads in the file, and rendered (CommonMark with raw HTML on, as
    viewers do, and tables) nothing but the report's own elements."""
    for raw in ("<script", "<img", "<iframe", "<b>"):
        assert raw not in markdown, raw
    assert not re.search(r"(?<!\\)\]\(javascript:", markdown)     # a link's "](", unescaped
    rendered = MarkdownIt("commonmark").enable("table").render(markdown)
    assert_nothing_injected(rendered, quoted_name)


@pytest.fixture(scope="module")
def pages():
    """index.html and report.md of a report on the hostile study, compared on a vehicle with a
    hostile name whose checks' notes differ (its run context otherwise real)."""
    outcome = hostile_outcome()
    compared = dataclasses.replace(outcome, checks=[{**outcome.checks[0], "met": True,
                                                     "note": f"other note {HOSTILE}"}])
    report = Report([outcome], {NAME: compared}, f"compare {HOSTILE}", 1.0)
    context = {**_context(True, 1.0, 2, None), "compare_name": f"compare {HOSTILE}",
               "compare_rows": [(f"field {HOSTILE}", f"a {HOSTILE}", f"b {HOSTILE}")]}
    return _html(report, context), _markdown(report, context)


def test_hostile_names_reach_the_html_as_text(pages):
    page, _ = pages
    assert_nothing_injected(page, QUOTED)
    text = "".join(_Dom(page).text)
    for field in ("title", "description", "speeds", "claim", "paper", "ours", "variant",
                  "overrides", "note", "discussion"):
        assert f"{field} {HOSTILE}" in text, field
    assert NAME in text and "<b>5a</b>" in text


def test_hostile_names_reach_the_markdown_as_text(pages):
    _, markdown = pages
    assert_markdown_is_text(markdown, QUOTED)
    text = "".join(_Dom(MarkdownIt("commonmark").enable("table").render(markdown)).text)
    for field in ("title", "description", "claim", "variant", "discussion"):
        assert f"{field} {HOSTILE}" in text, field
    assert NAME in text


def test_hostile_study_summary_is_text():
    spec = load_study(ROOT / "studies" / "fig05a_fixed_gyroscope.toml", design=False)
    spec = dataclasses.replace(spec, name=NAME, title=f"title {HOSTILE}", figure="<b>5a</b>",
                               description=f"description {HOSTILE}",
                               discussion=f"discussion {HOSTILE}")
    checks = [CheckResult(f"claim {HOSTILE}", f"paper {HOSTILE}", f"ours {HOSTILE}", True,
                          f"note {HOSTILE}")]
    markdown = summary_markdown(spec, checks, [f"{NAME}.csv"], quick=True)
    assert_markdown_is_text(markdown, QUOTED)
    text = "".join(_Dom(MarkdownIt("commonmark").enable("table").render(markdown)).text)
    assert f"claim {HOSTILE}" in text and f"title {HOSTILE}" in text and NAME in text


@pytest.mark.slow
def test_a_hostile_study_file_runs_into_a_report_of_text(tmp_path):
    """The whole path: a study file with hostile texts (and a variant named by one) run into
    a report: its pages, and its study's summary, carry the texts as text."""
    source = (ROOT / "studies" / "fig05a_fixed_gyroscope.toml").read_text()
    head, _, _ = source.partition("[[variants]]")
    study = tmp_path / "studies" / "hostile.toml"
    study.parent.mkdir()
    study.write_text(
        head.replace("Figure 5a: root loci", TEXTS[0] + TEXTS[1])
        .replace('speeds = "0.5:80:200"', 'speeds = "5:10:3"')
        + f'[[variants]]\nname = "{TEXTS[4]}"\nstabiliser = "none"\n\n'
        + f'[[checks]]\nclaim = "{TEXTS[0]} {TEXTS[2]}"\ntype = "frequency_band"\n'
        + f'variant = "{TEXTS[4]}"\nmode = "wobble"\nlow_hz = 7.0\nhigh_hz = 10.0\n')
    out = tmp_path / "report"
    run_report(out, [study], quick=True, workers=1)
    page = (out / "index.html").read_text()
    assert_nothing_injected(page, "hostile")
    assert TEXTS[0] + TEXTS[1] in "".join(_Dom(page).text)
    for markdown in (out / "report.md", out / "studies" / "hostile" / "summary.md"):
        assert_markdown_is_text(markdown.read_text(), "hostile")


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium not installed")
def test_hostile_names_run_no_script_in_headless_chromium(pages, tmp_path):
    page, _ = pages
    (tmp_path / "index.html").write_text(page)
    dom = subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
         "--allow-file-access-from-files", "--virtual-time-budget=5000", "--dump-dom",
         (tmp_path / "index.html").as_uri()],
        capture_output=True, text=True, timeout=120).stdout
    assert "<h1>" in dom                             # the page was loaded and dumped
    assert_nothing_injected(dom, QUOTED)             # data-pwned on <body> if a payload ran
    text = "".join(_Dom(dom).text)
    assert f"claim {HOSTILE}" in text and NAME in text


def test_progress_shows_names_with_markup_as_text(monkeypatch):
    """The progress bar of `report paper` and `study run` prints study names through Rich:
    "[/bold]" (which Rich would reject) and "[link=...]" are shown as text."""
    import io

    from rich.console import Console

    from gyrodesign.cli import terminal

    for name in ("x[/bold]", "[link=file:///etc/passwd]y[/link]"):
        screen = io.StringIO()
        monkeypatch.setattr(terminal, "console", Console(file=screen, force_terminal=True,
                                                         width=200))
        with terminal.progress_bar(1, False, "report [/bold]") as tick:
            tick(name)                               # shown when the bar stops
        assert f"report [/bold]: {name}" in screen.getvalue()
        assert "\x1b]8;" not in screen.getvalue()    # no terminal hyperlink
