"""The documentation site (issue 18): it builds in strict mode -- a broken reference, a page
missing from the navigation or a docstring mkdocstrings cannot read is an error -- and the
tutorials' examples run and give what the pages say (doctest)."""

import doctest
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "gyrodesign" / "docs"
TUTORIALS = sorted((DOCS / "pages" / "tutorials").glob("*.md"))


def test_the_site_builds_strict_without_a_warning(tmp_path):
    pytest.importorskip("mkdocstrings", reason="the test extra's mkdocs packages")
    build = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                            "-f", str(DOCS / "mkdocs.yml"), "-d", str(tmp_path / "site")],
                           capture_output=True, text=True, timeout=300,
                           env={"PATH": "", "NO_MKDOCS_2_WARNING": "1",
                                "PYTHONPATH": str(ROOT)})
    log = build.stdout + build.stderr
    assert build.returncode == 0, log[-3000:]
    assert "WARNING" not in log, log[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    # the reference is generated from the docstrings: every public name has its entry
    import gyrodesign as gd
    missing = [name for name, module in gd._API.items() if f'id="{module}.{name}"' not in api]
    assert not missing, missing


def test_there_are_two_tutorials():
    assert [p.name for p in TUTORIALS] == ["paper-in-ten-minutes.md", "your-own-vehicle.md"]


@pytest.mark.slow
@pytest.mark.parametrize("page", TUTORIALS, ids=lambda p: p.stem)
def test_a_tutorials_examples_run(page):
    result = doctest.testfile(str(page), module_relative=False, optionflags=doctest.ELLIPSIS,
                              verbose=False)
    assert result.attempted > 10 and result.failed == 0, result
