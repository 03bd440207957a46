"""Progress where no bar can be drawn (issue 19: long commands printed nothing when stdout
was not a terminal): lines on stderr, one per step or per tenth of the steps, a spinner's
text at most every QUIET_INTERVAL_S, nothing with --quiet, and stdout left to the result."""

import json
import subprocess
import sys
from pathlib import Path

from gyrodesign.cli import terminal

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies" / "fig01b_gyroscopic_torque.toml"   # two variants, a second


def _captured(monkeypatch):
    lines = []
    monkeypatch.setattr(terminal.errors, "print", lambda text, **_: lines.append(text))
    return lines


def test_a_line_per_step_or_per_tenth(monkeypatch):
    lines = _captured(monkeypatch)
    few = terminal._Lines("sweep", 3)
    for name in "abc":
        few(name)
    assert lines == ["sweep: 1/3 a", "sweep: 2/3 b", "sweep: 3/3 c"]
    lines.clear()
    many = terminal._Lines("sweep", 95)
    for k in range(95):
        many(str(k))
    assert len(lines) == 10 and lines[-1] == "sweep: 95/95 94"


def test_a_spinners_text_at_most_every_interval(monkeypatch):
    lines = _captured(monkeypatch)
    now = [100.0]
    monkeypatch.setattr(terminal.time, "monotonic", lambda: now[0])
    ticker = terminal._Lines("solving")
    ticker.update("cell 1")                 # at once: not yet an interval
    now[0] += terminal.QUIET_INTERVAL_S
    ticker.update("cell 2")
    ticker.update("cell 3")                 # no time has passed since the last line
    assert lines == ["solving: cell 2"]


def test_a_piped_command_reports_progress_on_stderr_only(tmp_path):
    run = subprocess.run([sys.executable, "-m", "gyrodesign", "study", "run", str(STUDY),
                          "--out", str(tmp_path), "--json"], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stderr.splitlines() == ["fig01b_gyroscopic_torque: 1/2 single",
                                       "fig01b_gyroscopic_torque: 2/2 twin"]
    json.loads(run.stdout)                  # stdout is the result alone
    quiet = subprocess.run([sys.executable, "-m", "gyrodesign", "study", "run", str(STUDY),
                            "--out", str(tmp_path), "--quiet"], capture_output=True,
                           text=True, timeout=300)
    assert quiet.returncode == 0 and quiet.stderr == ""
