"""The package's structure (issue 18): the import-linter contracts of pyproject.toml -- two
storeys, each layer importing only the ones below it, one CLI module per verb group and no
circle inside any package -- hold, and each contract is one that a wrong import breaks
(checked on a copy)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; "
        "sys.exit(lint_imports_command())"]


def _lint(root: Path) -> subprocess.CompletedProcess:
    return subprocess.run(LINT + ["--no-cache"], cwd=root, capture_output=True, text=True,
                          timeout=120, env={"PYTHONPATH": str(root), "PATH": ""})


def test_the_import_contracts_hold():
    result = _lint(ROOT)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "3 kept, 0 broken" in result.stdout


@pytest.mark.parametrize("file, line, broken", [
    # the library importing the application storey (a circle between packages too)
    ("gyrodesign/vehicle/io.py", "from ..studies import spec",
     ["two storeys, no circles", "no circles inside a package"]),
    # one independent sibling importing another (no circle)
    ("gyrodesign/mdtext.py", "from . import text", ["two storeys, no circles"]),
    # a circle inside the studies package
    ("gyrodesign/studies/outputs.py", "from . import kinds", ["no circles inside a package"]),
    # one CLI verb group importing another (no circle: a second owner of a command's logic)
    ("gyrodesign/cli/robust.py", "from . import solve", ["one CLI module per verb group"]),
])
def test_a_wrong_import_breaks_a_contract(tmp_path, file, line, broken):
    copy = tmp_path / "repo"
    shutil.copytree(ROOT / "gyrodesign", copy / "gyrodesign",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", copy / "pyproject.toml")
    with open(copy / file, "a", encoding="utf-8") as f:
        f.write(f"\n{line}  # noqa\n")
    result = _lint(copy)
    assert result.returncode != 0
    for name in broken:
        assert f"{name} BROKEN" in result.stdout, result.stdout[-2000:]
    assert f"{3 - len(broken)} kept, {len(broken)} broken" in result.stdout
