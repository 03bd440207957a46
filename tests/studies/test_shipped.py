"""The shipped studies and problems outside the checkout (issue 19, item 6): they are
package data (gyrodesign/shipped/ links to the repository's studies/ and problems/, and
pyproject's package-data carries them into the wheel), found from any folder, and a
study or problem can be named instead of given as a path.  (Checked by hand on a built
wheel installed in a fresh virtual environment: study list, study run by name, solve by
name and report paper --only all work from an empty folder.)"""

import subprocess
import sys
import tomllib
from pathlib import Path

from gyrodesign.studies import shipped_file, shipped_studies_dir

ROOT = Path(__file__).resolve().parents[2]


def test_the_package_data_covers_every_shipped_study_and_problem():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    globs = data["tool"]["setuptools"]["package-data"]["gyrodesign"]
    package = ROOT / "gyrodesign"
    carried = {p.resolve() for pattern in globs for p in package.glob(pattern)}
    wanted = {p.resolve() for folder in ("studies", "problems")
              for p in (ROOT / folder).rglob("*.toml")}
    assert wanted and wanted <= carried, sorted(str(p) for p in wanted - carried)


def test_from_an_empty_folder_the_shipped_studies_are_found(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    base = shipped_studies_dir()
    assert base.resolve() == (ROOT / "studies").resolve()
    study = Path(shipped_file("fig01b_gyroscopic_torque", "studies"))
    assert study.resolve() == (ROOT / "studies" / "fig01b_gyroscopic_torque.toml").resolve()
    problem = Path(shipped_file("standstill_recovery", "problems"))
    assert problem.resolve() == (ROOT / "problems" / "standstill_recovery.toml").resolve()
    assert shipped_file("no_such_study", "studies") == "no_such_study"   # the reader refuses it
    listed = subprocess.run([sys.executable, "-m", "gyrodesign", "study", "list"],
                            cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0, listed.stderr
    assert len([p for p in (ROOT / "studies").glob("*.toml")]) == listed.stdout.count(".toml:")


def test_a_folder_of_ones_own_comes_first(tmp_path, monkeypatch):
    (tmp_path / "studies").mkdir()
    monkeypatch.chdir(tmp_path)
    assert shipped_studies_dir() == tmp_path / "studies"
