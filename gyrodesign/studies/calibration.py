"""The ``calibration`` study kind: a calibration file run inside a study, judged against a
known vehicle.

``settings.problem`` names a calibration file (``gyrodesign calibrate``'s, relative to the
study).  Its fit runs once; each variant's vehicle is a truth the fit is compared with: the
identifiability checks a user runs before trusting a fit to track data (targets made by the
model itself, recovered exactly; noisy targets, whose intervals must hold the truth).  Data:
``vehicle.toml`` and ``calibration.json`` as ``gyrodesign calibrate`` writes them (without
the run's seconds), and ``calibration.png``.
"""

from __future__ import annotations

from pathlib import Path

from ..analysis.calibration import field_value
from ..problems.calibration import (calibration_figure, calibration_files, fit_calibration,
                                load_calibration)
from .outputs import KindResult

__all__ = ["run_calibration_study"]


def run_calibration_study(spec, progress) -> KindResult:
    """The measurements per variant, the data files and the figure of a calibration study."""
    base = Path(spec.path).parent if spec.path else Path(".")
    calibration = load_calibration(base / spec.settings["problem"])
    fit = fit_calibration(calibration, progress)
    fitted = {"fields": [f.name for f in fit.fields], "start": fit.start.tolist(),
              "values": fit.values.tolist(), "intervals": list(fit.intervals),
              "targets": [t.label() for t in fit.targets], "met": fit.met,
              "undetermined": len(fit.undetermined)}
    measurements = {v.name: {**fitted, "truth": [field_value(v.vehicle, name)
                                                 for name in fitted["fields"]]}
                    for v in spec.variants}
    return KindResult(measurements, calibration_files(calibration, fit, timing=False),
                      {"calibration.png": calibration_figure(calibration, fit)})
