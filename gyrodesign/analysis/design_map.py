"""Design maps: worst-case damping over a speed range across two design parameters.

Beyond the paper, which varies one parameter at a time (Figs. 5-6).  At each
point of a grid of two vehicle fields (e.g. angular momentum x swing
stiffness) the vehicle is linearised at every speed of the range and the
*least damping ratio* of all its eigenvalues is recorded (structurally zero
eigenvalues, such as a free swing angle, excluded; by default only the
oscillatory modes): positive means every such mode decays at every speed.  The model is
derived once per process; each point only changes the parameter vector.

The rows of the grid are the tasks of a sweep (``sweeps.run_sweep``: in this process, on local
worker processes or on a cluster), one row of points at every speed each, so a task is large
enough that the scheduler's share stays small; a row whose task fails is NaN and named in
``DesignMap.failures``.  ``DesignMap.to_dataset`` labels the result (an ``xarray.Dataset``
with the two fields as coordinates and units as attributes), written as NetCDF.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..files import csv_text
from ..model import linearise, vehicle_model
from ..sweeps import Engine, TaskFailure, Tasks, run_sweep
from ..vehicle.io import field_unit
from ..vehicle.parameters import Vehicle
from .eig import stacked_eigvals

__all__ = ["DesignMap", "damping_row", "design_map", "oscillatory", "row_tasks", "spectrum",
           "worst_damping"]

_NEUTRAL = 1e-6
_OSCILLATORY_HZ = 0.05


@dataclass(frozen=True)
class DesignMap:
    """Least damping ratio (and largest real part) on an (x, y) grid of two vehicle fields,
    or on a (z, y, x) grid of three (``z_field``: one (y, x) map per z value)."""

    x_field: str
    y_field: str
    x: np.ndarray
    y: np.ndarray
    speeds: np.ndarray
    worst_damping: np.ndarray   # (len(y), len(x)), or (len(z), len(y), len(x))
    worst_real: np.ndarray      # the same shape, 1/s
    modes: str = "oscillatory"
    failures: tuple[TaskFailure, ...] = ()   # rows whose task failed (NaN in the map)
    z_field: str | None = None
    z: np.ndarray | None = None

    @property
    def stable(self) -> np.ndarray:
        return self.worst_real < 0

    def at_z(self, k: int) -> "DesignMap":
        """The (y, x) map at the k-th z value (a three-field map)."""
        return DesignMap(self.x_field, self.y_field, self.x, self.y, self.speeds,
                         self.worst_damping[k], self.worst_real[k], self.modes)

    def _fields(self) -> list[tuple[str, np.ndarray]]:
        """(field, values) outermost first: (z,) y, x."""
        return ([(self.z_field, self.z)] if self.z_field else []) + \
            [(self.y_field, self.y), (self.x_field, self.x)]

    def to_csv(self) -> str:
        fields = self._fields()         # row-major: the outer field first, x innermost
        grids = np.meshgrid(*(v for _, v in fields), indexing="ij")
        return csv_text({**{name: g.ravel() for (name, _), g in zip(fields[::-1], grids[::-1])},
                         "worst_damping_ratio": self.worst_damping.ravel(),
                         "worst_real_part_per_s": self.worst_real.ravel()})

    def to_dataset(self):
        """The map as an ``xarray.Dataset``: the fields as coordinates (units from the
        vehicle file's), the speeds it was taken over as an attribute."""
        import xarray as xr

        fields = self._fields()
        dims = tuple(name for name, _ in fields)
        coords = {name: (name, values, {"units": field_unit(name)}) for name, values in fields}
        return xr.Dataset(
            {"worst_damping_ratio": (dims, self.worst_damping, {"units": "1"}),
             "worst_real_part": (dims, self.worst_real, {"units": "1/s"})}, coords,
            attrs={"speeds_m_s": self.speeds, "modes": self.modes,
                   "failed_rows": "; ".join(f.text() for f in self.failures) or "none"})


def spectrum(vehicle: Vehicle, speeds) -> np.ndarray:
    """Every eigenvalue at all ``speeds`` but the structurally zero ones (a free swing angle)."""
    a, _ = linearise(vehicle_model(vehicle), speeds).standard_form()
    ev = stacked_eigvals(a)
    return ev[np.abs(ev) > _NEUTRAL]


def oscillatory(ev: np.ndarray) -> np.ndarray:
    """The mask of the oscillatory eigenvalues (above 0.05 Hz)."""
    return np.abs(ev.imag) > 2 * np.pi * _OSCILLATORY_HZ


def worst_damping(vehicle: Vehicle, speeds, oscillatory_only: bool = True,
                  ev: np.ndarray | None = None) -> tuple[float, float]:
    """(least damping ratio, largest real part) over the eigenvalues at all ``speeds``
    (``ev``: that ``spectrum``, computed already).

    ``oscillatory_only`` counts only oscillatory modes (above 0.05 Hz: weave, wobble, swing
    nutation...): the slow real capsize root, which a rider controls, then does not hide
    what the stabiliser does to the oscillations.
    """
    ev = spectrum(vehicle, speeds) if ev is None else ev
    if oscillatory_only:
        ev = ev[oscillatory(ev)]
    zeta = -ev.real / np.abs(ev)
    return float(zeta.min()), float(ev.real.max())


def damping_row(task) -> list[tuple[float, float]]:
    """A sweep's task: ``worst_damping`` of each vehicle of one row of the grid, the vehicles
    built here, on the worker.  Built in the command's process, they took most of its 2.0-2.6 s
    of CPU beside two workers on two cores in the 40 x 40 map (0.5 s now), and 46 kB a task to
    pickle (5 kB now)."""
    make_vehicle, x, yv, zv, speeds, oscillatory_only = task
    return [worst_damping(_vehicle(make_vehicle, xv, yv, zv), speeds, oscillatory_only)
            for xv in x]


def _vehicle(make_vehicle, xv, yv, zv):
    """The vehicle at a grid point: ``make_vehicle(xv, yv)``, or with a third field's zv."""
    return make_vehicle(xv, yv) if zv is None else make_vehicle(xv, yv, zv)


def row_tasks(make_vehicle, x, rows, speeds, oscillatory_only: bool) -> Tasks:
    """The tasks of a design map's sweep (``damping_row``), one for each ``(zv, yv)`` of
    ``rows``: how to build its vehicles and the values, built when the sweep comes to it."""
    def task(j):
        zv, yv = rows[j]
        return make_vehicle, x, yv, zv, speeds, oscillatory_only
    return Tasks(len(rows), task)


def design_map(make_vehicle, x_field: str, x, y_field: str, y, speeds,
               oscillatory_only: bool = True, progress=lambda text: None,
               engine: Engine | None = None, z_field: str | None = None,
               z=None) -> DesignMap:
    """Evaluate ``make_vehicle(xv, yv)`` on the grid (with ``z_field``, ``make_vehicle(xv,
    yv, zv)`` on the (z, y, x) grid), a row per task on ``engine`` (default: in this
    process), where the task runs (a closure travels: Dask pickles it with cloudpickle);
    ``progress(text)`` after each row."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    speeds = np.asarray(speeds, float)
    layers = [None] if z_field is None else list(np.asarray(z, float))
    rows = [(zv, yv) for zv in layers for yv in y]
    ends = [{v[0], v[-1]} if len(v) else set() for v in (layers, y, x)]
    for zv, yv, xv in itertools.product(*ends):
        # the grid's corners built here: a field or a value the vehicle refuses is one
        # ParameterError before any task runs, not every row failing on the workers
        _vehicle(make_vehicle, xv, yv, zv)

    def describe(j):
        zv, yv = rows[j]
        return f"the row {y_field} = {yv:g}" + ("" if zv is None else f", {z_field} = {zv:g}")
    sweep = run_sweep(damping_row, row_tasks(make_vehicle, x, rows, speeds, oscillatory_only),
                      engine=Engine(0) if engine is None else engine,
                      name="row", describe=describe, progress=progress)
    zeta, real = np.full((len(rows), x.size), np.nan), np.full((len(rows), x.size), np.nan)
    for j, row in enumerate(sweep.values):
        if row is not None:
            zeta[j], real[j] = np.array(row).T
    shape = (y.size, x.size) if z_field is None else (len(layers), y.size, x.size)
    return DesignMap(x_field, y_field, x, y, speeds, zeta.reshape(shape), real.reshape(shape),
                     "oscillatory" if oscillatory_only else "all", sweep.failures, z_field,
                     None if z_field is None else np.asarray(z, float))
