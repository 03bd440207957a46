"""Monte-Carlo validation over a box of uncertain parameters on the non-linear model (issue 20,
item 5).

A certificate speaks of the linear loop; a stabiliser maker also wants to see what the
non-linear vehicle does across the box.  The box is sampled (a scrambled Sobol sequence or a
Latin hypercube, seeded, so a study gives the same samples every run), every sample's vehicle
runs the manoeuvre with the rider and gains held (a rider does not retune to a tyre, nor
the stabiliser to a passenger), and what happened is counted: falls, swing-stop hits, and
the peak swing angle and torque as distributions.

Chunks of samples are the tasks of a sweep (``sweeps.run_sweep``: local worker processes, a
cluster, or this process; inside a report worker, which may not start children, this one),
each sample carrying its vehicle (a dataclass, never a CasADi object); a worker builds its
simulator once per configuration.  The outcome does not depend on the number of workers:
each sample is computed alone and the rows come back in sample order.  ``to_dataset`` labels
the rows by sample (an ``xarray.Dataset``, written as NetCDF).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .. import plots
from ..files import csv_text
from ..robust.uncertainty import Uncertainty, parse_uncertain
from ..simulation import RiderGains, braking, cornering, standstill_recovery, tune_rider
from ..simulation.batch import run_samples
from ..simulation.integrate import Stop
from ..sweeps import Engine, TaskFailure, Tasks, run_sweep
from ..vehicle.io import field_unit
from .outputs import KindResult, netcdf_bytes, slug

__all__ = ["SAMPLERS", "MonteCarlo", "box_samples", "manoeuvre_of", "monte_carlo_steps",
           "run_monte_carlo", "run_monte_carlo_study", "sample_chunks"]

SAMPLERS = ("sobol", "latin_hypercube")
_CHUNK = 4          # samples per task: large enough that process overhead stays small


def box_samples(k: int, count: int, sampler: str, seed: int) -> np.ndarray:
    """``count`` points of [0, 1]^k (rows), reproducible from ``seed``."""
    if sampler not in SAMPLERS:
        raise ParameterError(f"sampler = {sampler!r}: must be one of {', '.join(SAMPLERS)}")
    from scipy.stats import qmc   # lazy on purpose: scipy.stats was 0.5 s of every study's start

    if sampler == "sobol":       # a power of 2 keeps the sequence balanced: its first count
        power = max(0, (count - 1).bit_length())
        return qmc.Sobol(d=k, scramble=True, seed=seed).random_base2(power)[:count]
    return qmc.LatinHypercube(d=k, seed=seed).random(count)


@dataclass(frozen=True)
class MonteCarlo:
    """The samples' outcomes (one row each, in sample order) and how they were drawn."""

    uncertainty: Uncertainty
    sampler: str
    seed: int
    rows: tuple[dict, ...]
    failures: tuple[TaskFailure, ...] = ()   # chunks of samples whose task failed (no rows)

    def rate(self, outcome: str) -> float:
        """The share of samples whose run ended by ``outcome`` (a ``Stop`` value: "fell",
        "swing_stop", "tyre_saturated", ...) or did "not_completed"."""
        if outcome == "not_completed":
            return float(np.mean([r["stop"] != "completed" for r in self.rows]))
        return float(np.mean([r["stop"] == outcome for r in self.rows]))

    def columns(self) -> dict:
        """The rows as numeric columns (the stops as 0/1 columns)."""
        out = {"sample": [r["sample"] for r in self.rows]}
        out.update({p.field: [r[p.field] for r in self.rows] for p in self.uncertainty.parameters})
        out.update({stop.value: [float(r["stop"] == stop.value) for r in self.rows]
                    for stop in Stop})
        for key in ("peak_roll_deg", "peak_swing_deg", "peak_swing_torque_N_m", "end_time_s"):
            out[key] = [r[key] for r in self.rows]
        return out

    def to_dataset(self):
        """The rows as an ``xarray.Dataset`` over the dimension ``sample`` (the uncertain
        values, the outcome as text, the peaks; units as attributes)."""
        import xarray as xr

        units = {"peak_roll_deg": "deg", "peak_swing_deg": "deg",
                 "peak_swing_torque_N_m": "N m", "end_time_s": "s"}
        index = [r["sample"] for r in self.rows]
        data = {p.field: ("sample", [r[p.field] for r in self.rows],
                          {"units": p.unit or field_unit(p.field)})
                for p in self.uncertainty.parameters}
        data["stop"] = ("sample", np.array([r["stop"] for r in self.rows], dtype=object))
        data.update({k: ("sample", [r[k] for r in self.rows], {"units": u})
                     for k, u in units.items()})
        return xr.Dataset(data, {"sample": index},
                          attrs={"sampler": self.sampler, "seed": self.seed})

    def summary(self) -> dict:
        swing = np.array([r["peak_swing_deg"] for r in self.rows], dtype=float)
        torque = np.array([r["peak_swing_torque_N_m"] for r in self.rows], dtype=float)
        quantiles = (50, 90, 99, 100)
        return {"samples": len(self.rows), "sampler": self.sampler, "seed": self.seed,
                "uncertain": self.uncertainty.to_dict(),
                "fall_rate": self.rate("fell"), "swing_stop_rate": self.rate("swing_stop"),
                "not_completed_rate": self.rate("not_completed"),
                "stops": {stop.value: sum(r["stop"] == stop.value for r in self.rows)
                          for stop in Stop},
                "peak_swing_deg_percentiles": {str(q): float(np.percentile(swing, q))
                                               for q in quantiles},
                "peak_swing_torque_N_m_percentiles": {str(q): float(np.percentile(torque, q))
                                                      for q in quantiles}}


def sample_chunks(vehicle, schedule, uncertainty: Uncertainty, manoeuvre, rider, points,
                  samples_per_second: int) -> Tasks:
    """The tasks of a Monte-Carlo sweep (``simulation.batch.run_samples``): chunks of
    ``_CHUNK`` of the ``points`` of the unit box, each sample its index, its values and its
    vehicle, with the manoeuvre, rider, schedule and output rate; a chunk is built when the
    sweep comes to it (``sweeps.Tasks``)."""
    def chunk(k):
        samples = [(i, uncertainty.values_at(points[i]), uncertainty.vehicle_at(vehicle, points[i]))
                   for i in range(k * _CHUNK, min((k + 1) * _CHUNK, len(points)))]
        return samples, manoeuvre, rider, schedule, samples_per_second
    return Tasks(-(-len(points) // _CHUNK), chunk)


def run_monte_carlo(vehicle, schedule, uncertainty: Uncertainty, manoeuvre, rider, *,
                    samples: int = 256, sampler: str = "sobol", seed: int = 0,
                    engine: Engine | None = None, samples_per_second: int = 100,
                    progress=lambda text: None) -> MonteCarlo:
    """Every sample of the box run through ``manoeuvre`` (module doc), chunks of samples the
    tasks of a sweep on ``engine`` (default: in this process)."""
    if not len(uncertainty):
        raise ParameterError("Monte Carlo: no uncertain parameter to sample")
    if not 1 <= samples <= 4096:
        raise ParameterError(f"samples = {samples}: need 1-4096 samples")
    points = box_samples(len(uncertainty), samples, sampler, seed)
    tasks = sample_chunks(vehicle, schedule, uncertainty, manoeuvre, rider, points,
                          samples_per_second)
    sweep = run_sweep(run_samples, tasks, engine=Engine(0) if engine is None else engine,
                      name="chunk", progress=progress,
                      describe=lambda k: f"samples {k * _CHUNK}-"
                                         f"{min((k + 1) * _CHUNK, samples) - 1}")
    rows = [row for chunk in sweep.values if chunk is not None for row in chunk]
    return MonteCarlo(uncertainty, sampler, seed, tuple(rows), sweep.failures)


def manoeuvre_of(s: dict):
    """The manoeuvre a study's settings describe."""
    if s["manoeuvre"] == "braking":
        return braking(s["speed"], s["deceleration"], s["initial_roll_deg"])
    if s["manoeuvre"] == "standstill_recovery":
        return standstill_recovery(s["speed"], s["initial_roll_deg"], s["duration"])
    return cornering(s["speed"], s["roll_deg"], s["duration"])


QUICK_SAMPLES = 16


def monte_carlo_steps(samples: int, quick: bool) -> int:
    """How many times a variant's run calls its progress callback (once a chunk)."""
    count = min(samples, QUICK_SAMPLES) if quick else samples
    return -(-count // _CHUNK)


def run_monte_carlo_study(spec, quick: bool, progress, engine: Engine | None = None) -> KindResult:
    """The study kind: every variant's box sampled through the manoeuvre (quick: the first
    ``QUICK_SAMPLES`` samples, at most 50 samples per second), on ``engine`` (default the
    study's ``settings.workers``)."""
    s = spec.settings
    man = manoeuvre_of(s)
    rate = min(s["samples_per_second"], 50) if quick else s["samples_per_second"]
    count = min(s["samples"], QUICK_SAMPLES) if quick else s["samples"]
    runs = {}
    for variant in spec.variants:
        box = Uncertainty(tuple(parse_uncertain(x, variant.vehicle) for x in s["uncertain"]))
        # the rider tuned once, on the nominal vehicle, and held for every sample
        rider = (tune_rider(variant.vehicle, man.speed, variant.schedule)
                 if s["rider"] == "tuned" else RiderGains(0.0, 0.0, float("nan")))
        runs[variant.name] = run_monte_carlo(
            variant.vehicle, variant.schedule, box, man, rider, samples=count,
            sampler=s["sampler"], seed=s["seed"],
            engine=engine or Engine.of(default_workers=s["workers"]),
            samples_per_second=rate,
            progress=lambda text, name=variant.name: progress(f"{name} ({text})"))
    result = KindResult(runs, failures=tuple(f"{name}: {f.text()}" for name, mc in runs.items()
                                             for f in mc.failures))
    for name, mc in runs.items():
        result.data[f"monte_carlo_{slug(name)}.csv"] = csv_text(mc.columns())
        result.data[f"monte_carlo_{slug(name)}.nc"] = netcdf_bytes(mc.to_dataset())
    result.data["monte_carlo.json"] = json.dumps({name: mc.summary()
                                                  for name, mc in runs.items()}, indent=1)
    result.figures["monte_carlo.png"] = _figure(spec, runs)
    return result


def _figure(spec, runs):
    """Peak swing angle and torque over the samples, and the peak swing against each
    uncertain parameter (falls and swing-stop hits marked)."""
    k = max(len(mc.uncertainty) for mc in runs.values())
    fig, axes = plots.new_axes(1, 2 + k, size=(3.0, 2.6))
    for v, (name, mc) in enumerate(runs.items()):
        style = plots.variant_style(v)
        swing = np.array([r["peak_swing_deg"] for r in mc.rows])
        torque = np.array([r["peak_swing_torque_N_m"] for r in mc.rows])
        label = (f"{spec.legend(name)}: falls {mc.rate('fell'):.1%}, swing stop "
                 f"{mc.rate('swing_stop'):.1%} of {len(mc.rows)}")
        axes[0, 0].hist(swing, bins=20, histtype="step", color=style["color"], label=label)
        axes[0, 1].hist(torque, bins=20, histtype="step", color=style["color"])
        bad = np.array([r["stop"] != "completed" for r in mc.rows])
        for j, p in enumerate(mc.uncertainty.parameters):
            x = np.array([r[p.field] for r in mc.rows])
            ax = axes[0, 2 + j]
            ax.plot(x[~bad], swing[~bad], ".", color=style["color"], ms=3)
            ax.plot(x[bad], swing[bad], "x", color=style["color"], ms=5)
            plots.label_axes(ax, f"{p.field} ({p.unit})" if p.unit else p.field,
                             "peak swing (deg)", legend=False)
    plots.label_axes(axes[0, 0], "peak swing angle (deg)", "samples", legend=False)
    plots.label_axes(axes[0, 1], "peak swing torque (N m)", "samples", legend=False)
    plots.legend_below(fig)
    return fig
