"""gyrodesign: gyroscopic stabilisers for single-track vehicles (Lot & Fleming).

The public face: ``import gyrodesign as gd`` and reach the library's main tools by name; each
is imported on first use, so ``import gyrodesign`` stays instant.

>>> import gyrodesign as gd
>>> bike = gd.load_vehicle("reference")                  # Table 1, passive stabiliser
>>> original = gd.with_stabiliser(bike, "none")         # the paper's original motorcycle
>>> sweep = gd.vehicle_modes(original, [20.0, 40.0, 60.0])
>>> wobble = next(m for m in sweep.modes if m.label == "wobble")
>>> [round(float(f), 1) for f in wobble.frequency_hz]
[8.2, 7.8, 7.5]

The names, by storey (``help(gd.NAME)`` for each; the README's "Python API" lists them):

- vehicles: ``load_vehicle``, ``save_vehicle``, ``shipped_vehicles``, ``with_overrides``,
  ``with_scaled_rotor``, ``with_stabiliser``;
- the model: ``vehicle_model``, ``linearise``;
- analysis: ``vehicle_modes``, ``frequency_response``, ``eigen_sensitivity``,
  ``critical_speed_sensitivity``, ``calibrate``;
- stabilisers: ``table2_schedule``, ``design_schedule``, ``resolve_schedule``,
  ``closed_loop``, ``critical_damping``, ``discrete_controller`` (sampled at a rate);
- simulation: ``simulate``, ``simulate_sampled``, ``cornering``, ``braking``,
  ``standstill_recovery``;
- the stabiliser in C: ``write_controller_library``;
- optimal control: ``solve`` (its problems built by ``gyrodesign.optimal``'s builders);
- robust control: ``Region``, ``certify_schedule``, ``verify_file``, ``synthesise``; over a
  box of uncertain parameters: ``Uncertainty``, ``parse_uncertain``, ``certify_over_box``;
- studies (the application storey): ``load_study``, ``run_study``.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> the module that defines it (imported on first use)
_API = {
    "load_vehicle": "gyrodesign.vehicle.io", "save_vehicle": "gyrodesign.vehicle.io",
    "shipped_vehicles": "gyrodesign.vehicle.io",
    "with_overrides": "gyrodesign.vehicle.overrides",
    "with_scaled_rotor": "gyrodesign.vehicle.rotor",
    "with_stabiliser": "gyrodesign.stabilisers.passive",
    "vehicle_model": "gyrodesign.model.vehicle_model", "linearise": "gyrodesign.model.linearise",
    "vehicle_modes": "gyrodesign.analysis.modes",
    "frequency_response": "gyrodesign.analysis.frequency",
    "eigen_sensitivity": "gyrodesign.analysis.sensitivity",
    "critical_speed_sensitivity": "gyrodesign.analysis.sensitivity",
    "calibrate": "gyrodesign.analysis.calibration",
    "table2_schedule": "gyrodesign.stabilisers.active",
    "design_schedule": "gyrodesign.stabilisers.active",
    "resolve_schedule": "gyrodesign.stabilisers.active",
    "closed_loop": "gyrodesign.stabilisers.active",
    "critical_damping": "gyrodesign.stabilisers.passive",
    "discrete_controller": "gyrodesign.stabilisers.discrete",
    "simulate_sampled": "gyrodesign.simulation.sampled",
    "write_controller_library": "gyrodesign.export.c_library",
    "simulate": "gyrodesign.simulation.integrate",
    "cornering": "gyrodesign.simulation.manoeuvre",
    "braking": "gyrodesign.simulation.manoeuvre",
    "standstill_recovery": "gyrodesign.simulation.manoeuvre",
    "solve": "gyrodesign.optimal.transcription",
    "certify_schedule": "gyrodesign.robust.certificate", "Region": "gyrodesign.robust.region",
    "verify_file": "gyrodesign.robust.box_certificate",
    "certify_over_box": "gyrodesign.robust.box_certificate",
    "Uncertainty": "gyrodesign.robust.uncertainty",
    "parse_uncertain": "gyrodesign.robust.uncertainty",
    "synthesise": "gyrodesign.robust.synthesis",
    "load_study": "gyrodesign.studies.spec", "run_study": "gyrodesign.studies.runner",
}

__all__ = ["__version__", *sorted(_API)]


def __getattr__(name: str):
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value          # the next lookup is a plain attribute
        return value
    raise AttributeError(f"module 'gyrodesign' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
