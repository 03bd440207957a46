"""The package's structure (issue 18): the import-linter contracts of pyproject.toml -- two
storeys, each layer importing only the ones below it, one CLI module per verb group and no
circle inside any package -- hold, and each contract is one that a wrong import breaks
(checked on a copy); no function is longer than 80 lines; and a function imports the package
only where that is lazy on purpose, said in a comment or the module's docstring, so that the
command line's help imports none of the numerics; and every progress callback is one
protocol, ``progress(text)``."""

import ast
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


MAX_FUNCTION_LINES = 80   # the bound, the symbolic derivation included


def _long_functions(source: str, name: str) -> list[str]:
    return [f"{name}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)"
            for node in ast.walk(ast.parse(source))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]


def test_no_function_is_longer_than_80_lines():
    long = [entry for path in sorted((ROOT / "gyrodesign").rglob("*.py"))
            for entry in _long_functions(path.read_text(), str(path.relative_to(ROOT)))]
    assert not long, long
    # the count is the def line to the last line: 81 lines are caught, 80 pass
    body = "".join(f"    x{k} = {k}\n" for k in range(MAX_FUNCTION_LINES - 1))
    assert _long_functions("def f():\n" + body, "f") == []
    assert _long_functions("def f():\n" + body + "    y = 0\n", "f") != []


LAZY = "lazy on purpose"


def _local_package_imports(path: Path) -> list[str]:
    """Function-local imports of the package in ``path`` without a word on why."""
    source = path.read_text()
    tree, lines = ast.parse(source), source.splitlines()
    explained = LAZY in (ast.get_docstring(tree) or "")
    return [f"{path.relative_to(ROOT)}:{node.lineno}: {lines[node.lineno - 1].strip()}"
            for fn in ast.walk(tree) if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
            for node in ast.walk(fn)
            if isinstance(node, ast.ImportFrom)
            and (node.level > 0 or (node.module or "").startswith("gyrodesign"))
            and not explained and LAZY not in lines[node.lineno - 1]]


def test_function_local_imports_are_lazy_on_purpose():
    unexplained = [entry for path in sorted((ROOT / "gyrodesign").rglob("*.py"))
                   for entry in _local_package_imports(path)]
    assert not unexplained, unexplained


def _loaded_after(statement: str, prefixes: tuple[str, ...]) -> list[str]:
    """The modules of the packages ``prefixes`` (and their submodules) that a fresh
    interpreter has loaded after ``statement``."""
    code = (f"import sys; {statement}; print(' '.join(sorted(m for m in sys.modules if any("
            f"m == p or m.startswith(p + '.') for p in {prefixes!r}))))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=True).stdout.split()


def test_the_command_lines_help_imports_no_numerics():
    loaded = _loaded_after("from gyrodesign.cli import app", (
        "casadi", "cvxpy", "control", "scipy", "matplotlib", "gyrodesign.model",
        "gyrodesign.analysis", "gyrodesign.robust", "gyrodesign.optimal",
        "gyrodesign.simulation", "gyrodesign.studies"))
    assert loaded == [], loaded


def test_a_sweep_workers_task_modules_leave_the_heavy_libraries_alone():
    """A sweep's worker imports the module of its task function (a design map's
    analysis.design_map, a Monte Carlo's simulation.batch) before its first task: neither
    brings the studies, matplotlib, cvxpy, python-control or scipy.optimize, which cost every
    worker's start (2.3 s with the studies, 0.4 s without) and every worker pays at once."""
    loaded = _loaded_after(
        "import gyrodesign.analysis.design_map, gyrodesign.simulation.batch",
        ("matplotlib", "cvxpy", "control", "scipy.optimize", "scipy.stats",
         "gyrodesign.studies", "gyrodesign.robust", "gyrodesign.optimal"))
    assert loaded == [], loaded


def test_every_progress_callback_takes_one_text():
    """One protocol for long work (issue 18): a library function's ``progress`` is called
    with one string; its default must accept exactly that (a two-argument default such as
    ``lambda H, ok: None`` was a second protocol)."""
    import importlib
    import inspect
    import pkgutil

    import gyrodesign

    found, wrong = 0, []
    for info in pkgutil.walk_packages(gyrodesign.__path__, "gyrodesign."):
        if info.name.startswith(("gyrodesign.cli", "gyrodesign.__main__")):
            continue
        module = importlib.import_module(info.name)
        for name, fn in inspect.getmembers(module, inspect.isfunction):
            if fn.__module__ != info.name or "progress" not in inspect.signature(fn).parameters:
                continue
            default = inspect.signature(fn).parameters["progress"].default
            if default is inspect.Parameter.empty:     # the caller's own, passed on
                continue
            found += 1
            try:
                inspect.signature(default).bind("text")
            except TypeError:
                wrong.append(f"{info.name}.{name}")
    assert found >= 8 and not wrong, (found, wrong)
