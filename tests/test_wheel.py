"""The wheel works outside the checkout (issue 19, item 6): ``pip wheel .`` builds it, a fresh
virtual environment installs it (its dependencies from this environment's site-packages, the
wheel itself without network), and from an empty folder ``gyrodesign study list`` lists every
shipped study and ``gyrodesign report paper --quick`` writes the whole report -- the studies,
problems and claims come from the package data, not from the checkout."""

import json
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(args, cwd, timeout=900):
    done = subprocess.run([str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == 0, f"{args}: {done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    return done.stdout


@pytest.mark.slow
def test_a_built_wheel_runs_the_shipped_studies_from_an_empty_folder(tmp_path):
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", wheels, ROOT],
         cwd=tmp_path)
    wheel, = wheels.glob("gyrodesign-*.whl")
    env = tmp_path / "env"
    venv.EnvBuilder(system_site_packages=True, with_pip=False).create(env)
    python = env / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps",
          "--no-index", "--quiet", wheel], cwd=tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    where = _run([python, "-c", "import gyrodesign; print(gyrodesign.__file__)"], cwd=empty)
    assert Path(where.strip()).is_relative_to(env), where      # the wheel's, not the checkout's
    gyrodesign = env / "bin" / "gyrodesign"
    listed = _run([gyrodesign, "study", "list", "--json"], cwd=empty)
    shipped = sorted(p.name for p in (ROOT / "studies").glob("*.toml"))
    assert sorted(item["file"] for item in json.loads(listed)) == shipped
    summary = json.loads(_run([gyrodesign, "report", "paper", "--quick", "--json",
                               "--out", "report"], cwd=empty))
    assert summary["studies"] == len(shipped) and not summary["failed"]
    assert summary["compared"]["studies"] > 0           # the paper_calibrated reading too
    assert (empty / "report" / "index.html").is_file()
    assert not (empty / "report" / "INCOMPLETE").exists()
