"""The outcome of one OCP solve: trajectories, how the solver did, and what was checked."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..files import atomic_write_text, csv_text
from ..results import Result, array, arrays, plain

__all__ = ["OCPResult"]

_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class OCPResult(Result):
    """States on the mesh (``time``), controls per interval, design values, solver figures.

    ``success`` (``ok``) is IPOPT's verdict; ``violations`` are the largest excess over each named
    limit and final condition (in the limit's unit), ``binding`` the limits the L1
    diagnosis of a failed solve had to relax (and by how much), ``checks`` what was
    verified afterwards (re-simulation, eq. 7).
    """

    problem: str
    transcription: str
    status: str
    success: bool
    iterations: int
    build_time_s: float
    solve_time_s: float
    objective: float
    time: np.ndarray
    states: dict[str, np.ndarray]
    controls: dict[str, np.ndarray]
    design: dict[str, float]
    max_violation: float
    violations: dict[str, float]
    binding: dict[str, float] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)   # of each limit, by label
    diagnosis_status: str = ""
    checks: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)

    def state_matrix(self, names) -> np.ndarray:
        return np.stack([self.states[n] for n in names])

    def control_matrix(self, names) -> np.ndarray:
        return np.stack([self.controls[n] for n in names])

    def with_binding(self, binding: dict[str, float], status: str) -> "OCPResult":
        return dataclasses.replace(self, binding=binding, diagnosis_status=status)

    def with_checks(self, **checks) -> "OCPResult":
        return dataclasses.replace(self, checks={**self.checks, **checks})

    def peak(self, name: str) -> float:
        table = self.controls if name in self.controls else self.states
        return float(np.abs(table[name]).max())

    @property
    def message(self) -> str:
        """One line: solved, or why not (with the binding limits when diagnosed)."""
        if self.success:
            return f"solved ({self.status}, {self.iterations} iterations)"
        text = f"not solved: IPOPT {self.status}"
        if self.diagnosis_status and not self.binding:
            text += ("; relaxing the limits did not help either (diagnosis: "
                     f"{self.diagnosis_status})" if self.diagnosis_status not in _SOLVED else
                     "; no limit is binding (the relaxed problem needs no slack): a solver "
                     "failure, not an infeasible problem")
        if self.binding:
            text += "; binding limits: " + ", ".join(
                f"{k} (needs {v:.4g} {self.units.get(k, '')} more)".replace("  ", " ")
                for k, v in self.binding.items())
        return text

    @property
    def ok(self) -> bool:
        return self.success

    def to_dict(self) -> dict:
        """``result.json``: the verdict, the figures and the trajectories (``message`` and
        ``peaks`` are derived, for a reader of the file)."""
        return {
            "problem": self.problem, "transcription": self.transcription,
            "status": self.status, "success": self.success, "message": self.message,
            "objective": plain(self.objective), "iterations": self.iterations,
            "max_violation": plain(self.max_violation), "violations": plain(self.violations),
            "binding": plain(self.binding), "units": self.units,
            "diagnosis_status": self.diagnosis_status, "solve_time_s": self.solve_time_s,
            "build_time_s": self.build_time_s, "design": plain(self.design),
            "peaks": {n: self.peak(n) for n in (*self.controls, "swing", "swing_rate", "roll")
                      if n in self.controls or n in self.states},
            "checks": plain(self.checks), "settings": plain(self.settings),
            "time_s": plain(self.time), "states": plain(self.states),
            "controls": plain(self.controls),
        }

    @classmethod
    def from_dict(cls, data: dict) -> "OCPResult":
        number = lambda v: float(v) if isinstance(v, str) else v        # noqa: E731 "nan"
        return cls(data["problem"], data["transcription"], data["status"], data["success"],
                   data["iterations"], data["build_time_s"], data["solve_time_s"],
                   number(data["objective"]), array(data["time_s"]), arrays(data["states"]),
                   arrays(data["controls"]), data["design"], number(data["max_violation"]),
                   data["violations"], data["binding"], data["units"],
                   data["diagnosis_status"], data["checks"], data["settings"])

    def summary(self) -> dict:
        """The headline of ``to_dict`` (``gyrodesign solve --json``): the verdict, the design
        and every check, without the trajectories' peaks and settings."""
        summary = {"status": self.status, "success": self.success, "message": self.message,
                   "objective": self.objective, "max_violation": self.max_violation,
                   "solve_time_s": self.solve_time_s, "iterations": self.iterations,
                   "binding": self.binding, "design": self.design,
                   "checks": plain(self.checks)}
        if "angular_momentum" in self.design:
            summary["angular_momentum"] = self.design["angular_momentum"]
        for key in ("impulse_bound", "minimum_time"):
            if key in self.checks:
                summary[key] = plain(self.checks[key])
        return summary

    def to_csv(self) -> str:
        cols = {"time_s": self.time}
        cols.update(self.states)
        # controls are constant on each interval: listed at the interval's start
        cols.update({n: np.append(v, v[-1]) for n, v in self.controls.items()})
        return csv_text(cols)

    def save_files(self, directory) -> Path:
        """result.json (``to_dict``: ``OCPResult.load`` reads it back), trajectory.csv and
        trajectory.png in ``directory`` (atomic writes)."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "result.json", json.dumps(self.to_dict(), indent=2) + "\n")
        atomic_write_text(out / "trajectory.csv", self.to_csv())
        self.plot(out / "trajectory.png")
        return out

    def plot(self, path=None):
        """Roll, swing angle and rate, swing torque (and steer when present)."""
        from .. import plots   # lazy on purpose: matplotlib only when a figure is drawn

        fig, axes = plots.new_axes(2, 2, size=(5.5, 2.6))
        t = self.time
        step_t = np.repeat(t, 2)[1:-1]
        panels = [(axes[0, 0], "roll", "roll (deg)", True), (axes[0, 1], "swing", "swing (deg)", True),
                  (axes[1, 0], "swing_rate", "swing rate (rad/s)", False)]
        for ax, name, label, degrees in panels:
            if name in self.states:
                ax.plot(t, np.degrees(self.states[name]) if degrees else self.states[name])
            plots.label_axes(ax, "time (s)", label, legend=False)
        forces = [n for n in self.controls if n == "longitudinal_force"]   # N, not N m
        for name in self.controls:
            if name not in forces:
                axes[1, 1].plot(step_t, np.repeat(self.controls[name], 2), label=name)
        plots.label_axes(axes[1, 1], "time (s)", "torque (N m)", legend=len(self.controls) > 1)
        if forces:  # on its own axis, so that the torques stay readable
            twin = axes[1, 1].twinx()
            twin.plot(step_t, np.repeat(self.controls[forces[0]], 2) / 1e3, "k--", lw=0.8)
            twin.set_ylabel("longitudinal force (kN, dashed)")
        if path is not None:
            plots.save_figure(fig, path, f"{self.problem}: {self.message}")
        return fig
