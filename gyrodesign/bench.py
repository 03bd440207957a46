"""Benchmarks: our path against the obvious alternative on the same work, in one run.

Each comparison returns a :class:`BenchRow` with the best-of-N wall time of both sides
(``Timing``: with the CPU time of that run and the load average when the side started) and
their ratio.  The sides of a row are run in turn, round after round (``_interleaved``): on a
shared machine whose speed drifts by 2x between runs a few minutes apart, each side's best
then comes from the same stretch of time, and the ratio reproduces where the times do not.
``gyrodesign bench`` prints them with a hardware line and the load average at start and end.
No test asserts a time; these numbers are for people.
"""

from __future__ import annotations

import dataclasses
import gc
import math
import multiprocessing
import os
import platform
import shutil
import tempfile
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .analysis import vehicle_modes
from .analysis.calibration import calibrate
from .analysis.design_map import damping_row, design_map, row_tasks
from .analysis.eig import stacked_eigvals
from .export import write_controller_library
from .export.c_library import operation_count
from . import native
from .export.compiled import compiler, host_bench
from .model import linearise, vehicle_model
from .model.assembly import derive
from .model.linearise import descriptor_function
from .model.parameters import flatten
from .optimal import Collocation, solve, standstill_recovery
from .optimal.guess import initial_guess
from .optimal.transcription import forget_transcriptions
from .processes import THREADS_VARIABLE, call_pickled, environment, one_thread_each
from .problems.calibration import load_calibration
from .robust.lpv import closed_loop_cells, lpv_form
from .robust.box_certificate import certify_over_box
from .robust.lyapunov import certify
from .robust.uncertainty import Uncertainty, parse_uncertain
from .robust.region import Region
from .simulation import RiderGains, cornering, simulate, tune_rider
from .simulation.integrate import closed_loop_expressions, forget_compiled
from .stabilisers import with_stabiliser
from .stabilisers.active import active_vehicle, named_schedule, table2_schedule
from .stabilisers.discrete import discrete_controller
from .simulation.batch import run_samples
from .studies.monte_carlo import box_samples, run_monte_carlo, sample_chunks
from .sweeps import Engine
from .vehicle import load_vehicle
from .vehicle.overrides import with_overrides, with_rider_lean

__all__ = ["BenchRow", "Timing", "run_benchmarks", "hardware_line", "load_line"]


@dataclass(frozen=True)
class Timing:
    """One side of a comparison: its best wall time of ``runs``, the CPU time of that run
    (every thread of this process, not a compiler it starts: CPU above wall shows threads at
    work, well below it a side waiting for a busy machine or a child process), and the
    one-minute load average when it started."""

    wall_s: float
    cpu_s: float
    runs: int
    load: float
    calls: int = 1     # calls timed together in each run (a run of one call is too short)


# two sides whose starting load averages differ by more than this ran on a machine busy in a
# different way: the row says so
LOAD_DIFFERENCE = 0.5


@dataclass(frozen=True)
class BenchRow:
    """One comparison: our time, the alternative's time, alternative / ours."""

    task: str
    ours: str
    ours_time: Timing
    alternative: str
    alternative_time: Timing
    alternative_failed: bool = False   # no ratio: the alternative did not do the work
    alternative_stopped: bool = False  # stopped unfinished: its time, the ratio are lower bounds

    @property
    def ours_s(self) -> float:
        return self.ours_time.wall_s

    @property
    def alternative_s(self) -> float:
        return self.alternative_time.wall_s

    @property
    def ratio(self) -> float:
        return self.alternative_s / self.ours_s

    def ratio_text(self) -> str:
        if self.alternative_failed:
            return "no ratio"
        return f"{'> ' if self.alternative_stopped else ''}{self.ratio:.1f}x"

    def note(self) -> str:
        """How the row was measured, and whether its sides ran under different load."""
        a, b = self.ours_time, self.alternative_time
        text = f"best of {_runs_text(a)} and {_runs_text(b)}"
        if abs(a.load - b.load) > LOAD_DIFFERENCE:
            text += f"; ran under different load ({a.load:.2f} and {b.load:.2f})"
        return text


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan


def _compiling(mode: str, cache: str | None = None):
    """``GYRODESIGN_COMPILE`` = ``mode`` (and ``GYRODESIGN_CACHE`` = ``cache``) inside: the
    bench interprets unless a row measures compiled code, in a scratch cache of its own (the
    user's is left alone, and a compilation is measured from empty)."""
    return environment({native.MODE_VARIABLE: mode,
                        **({native.CACHE_VARIABLE: cache} if cache else {})})


def _runs_text(t: Timing) -> str:
    return f"{t.runs}" + (f" (of {t.calls} calls each)" if t.calls > 1 else "")


# a run shorter than this is timed over a loop of calls (as timeit's autorange): a timer
# reading and a scheduler tick are not small against a run of 0.1 ms
MIN_RUN_S = 0.05
# a side runs until its runs have lasted SPAN_S in all, SPREAD times its runs at most: on a
# shared machine the same Python loop took 35 ms for seconds on end, then 58 ms (either core),
# and five runs within half a second may all fall in a slow stretch.  A time, not a threshold
# on the first run: a side of 0.99 s and one of 1.01 s run as often
SPAN_S, SPREAD = 8.0, 4


def _interleaved(sides: dict, runs, budgets: dict | None = None) -> dict:
    """{name: (Timing, the last result)} of each side of ``sides`` ({name: fn}) run ``runs``
    times (an int, or {name: int}) or more, the sides in turn: one run of each, then the next
    round (module doc).  A side runs again while its runs have lasted under SPAN_S in all, up
    to SPREAD times its runs; one whose first run took under MIN_RUN_S is timed from then on
    over enough calls to last MIN_RUN_S, per call; one whose run lasted its
    ``budgets[name]`` seconds (stopped there) is not run again."""
    runs = dict(runs) if isinstance(runs, dict) else dict.fromkeys(sides, runs)
    most = {name: SPREAD * n for name, n in runs.items()}
    best = {name: (math.inf, math.inf) for name in sides}
    calls, done = dict.fromkeys(sides, 1), dict.fromkeys(sides, 0)
    spent = dict.fromkeys(sides, 0.0)
    loads, results = {}, {}

    def again(name):
        return done[name] < runs[name] or (spent[name] < SPAN_S and done[name] < most[name])

    while any(again(name) for name in sides):
        for name, fn in sides.items():
            if not again(name):
                continue
            loads.setdefault(name, _load())
            n = calls[name]
            wall, cpu = time.perf_counter(), time.process_time()
            for _ in range(n):
                results[name] = fn()
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            spent[name] += wall
            best[name] = min(best[name], (wall / n, cpu / n))
            done[name] += 1
            if done[name] == 1 and wall < MIN_RUN_S:
                calls[name] = math.ceil(MIN_RUN_S / max(wall, 1e-9))
            if wall >= (budgets or {}).get(name, math.inf):
                runs[name] = most[name] = done[name]
    return {name: (Timing(*best[name], done[name], loads[name], calls[name]), results[name])
            for name in sides}


def _measure(fn, repeats: int):
    """(the best of ``repeats`` runs of ``fn`` as a Timing, the last run's result)."""
    return _interleaved({"": fn}, repeats)[""]


def _best(fn, repeats: int) -> Timing:
    return _measure(fn, repeats)[0]


def load_line() -> str:
    """The one-, five- and fifteen-minute load averages (or "unknown")."""
    if not hasattr(os, "getloadavg"):
        return "unknown"
    return " / ".join(f"{x:.2f}" for x in os.getloadavg())


def hardware_line() -> str:
    """Processor, core count, Python and CasADi versions."""
    cpu = platform.processor() or platform.machine()
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"CasADi {ca.__version__}, NumPy {np.__version__}")


SCRATCH = "gyrodesign-bench-"     # the prefix of the bench's scratch cache of compiled code
# a compilation is timed this many times: best of two, the simulation's took 10.5 s in one
# bench run and 7.7 s in the next (gcc, on a machine whose speed drifts for tens of seconds)
COMPILATIONS = 3


def run_benchmarks(vehicle_name: str = "reference", speeds: int = 1000,
                   repeats: int = 5) -> list[BenchRow]:
    """Every row: ours against the obvious alternative (interpreted unless a row says it
    runs compiled code, with a scratch cache of compiled code: ``_compiling``)."""
    with tempfile.TemporaryDirectory(prefix=SCRATCH) as scratch, _compiling("never", scratch):
        try:
            return _rows(vehicle_name, speeds, repeats)
        finally:
            _free_compiled()


def _free_compiled() -> None:
    """The compiled Functions of this process freed: before their cache goes (a Function
    freed later looks for its files, and warns)."""
    forget_compiled()
    forget_transcriptions()
    native.forget_loaded()
    gc.collect()


def _compiled_from_nothing(fn):
    """``fn()`` with the bench's scratch cache of compiled code emptied first: it compiles
    again (a user's cache is never emptied)."""
    folder = native.cache_folder()
    if not folder.name.startswith(SCRATCH):
        raise RuntimeError(f"{folder} is not the bench's scratch cache")
    _free_compiled()
    shutil.rmtree(folder, ignore_errors=True)
    return fn()


def _rows(vehicle_name: str, speeds: int, repeats: int) -> list[BenchRow]:
    vehicle = load_vehicle(vehicle_name)
    values = flatten(vehicle)
    key = (vehicle.configuration, tuple(values))

    def cold_build():
        derivation = derive.__wrapped__(*key)
        descriptor_function.__wrapped__(derivation)

    model = vehicle_model(vehicle)
    grid = np.linspace(0.5, 80.0, speeds)
    linearise(model, grid)  # warm the caches
    single = descriptor_function(model.derivation)[0]

    def loop():
        for u in grid:
            single(u, 0.0, model.p)

    # Eigen sweep: batched linearisation + E^-1 A + one stacked eig, against python-control
    # (a StateSpace per speed and its poles) and against bare eig on the same stack (the floor).
    def eigen_sweep():
        a, _ = linearise(model, grid).standard_form()
        return stacked_eigvals(a)

    a_std, _ = linearise(model, grid).standard_form()

    # here, not at module level: importing python-control costs 2-4 s, which every report
    # worker paid (report.py imports hardware_line from here) and which a Ctrl-C could hit
    import control

    def python_control_loop():  # the obvious way: a StateSpace per speed, then its poles
        for u in grid:
            lin = linearise(model, [u])
            a, b = lin.standard_form()
            k = a.shape[1]
            control.ss(a[0], b[0], np.eye(k), np.zeros((k, 3))).poles()

    t = {name: timing for name, (timing, _) in _interleaved({
        "build": cold_build, "cached": lambda: vehicle_model(vehicle),
        "batched": lambda: linearise(model, grid), "loop": loop, "sweep": eigen_sweep,
        "control": python_control_loop, "floor": lambda: np.linalg.eigvals(a_std),
        "modes": lambda: vehicle_modes(vehicle, grid)}, repeats).items()}
    sim_ours, sim_default, sim_compile, sim_scipy = _simulation_times(vehicle, repeats)
    slow = max(1, repeats // 2)      # best of fewer runs where one run takes seconds
    cert_rows = _certificate_rows(vehicle, slow)
    ocp_rows = _ocp_rows(repeats=slow)
    return [
        BenchRow(f"model for one configuration ({vehicle_name})", "cached lookup",
                 t["cached"], "derive symbolically + generate Functions", t["build"]),
        BenchRow(f"E, A, B at {speeds} speeds", "one batched CasADi map call", t["batched"],
                 "Python loop of single-speed calls", t["loop"]),
        BenchRow(f"eigenvalues at {speeds} speeds", "batched linearise + threaded eig",
                 t["sweep"], "per speed: linearise, python-control StateSpace, poles",
                 t["control"]),
        BenchRow(f"eigenvalues at {speeds} speeds", "batched linearise + threaded eig",
                 t["sweep"], "floor: numpy eig on the ready stack", t["floor"]),
        BenchRow(f"mode analysis at {speeds} speeds", "tracked, labelled, critical speeds",
                 t["modes"], "eigenvalues only (batched linearise + eig)", t["sweep"]),
        BenchRow("5 s cornering manoeuvre (15 m/s, 40 deg)",
                 "CVODES in CasADi, interpreted, 0.5 s a call", sim_ours,
                 "scipy solve_ivp (BDF) on the same CasADi RHS", sim_scipy),
        BenchRow("5 s cornering manoeuvre (15 m/s, 40 deg)",
                 "the default call, its compiled code in the cache", sim_default,
                 "scipy solve_ivp (BDF) on the same CasADi RHS", sim_scipy),
        BenchRow("5 s cornering manoeuvre (15 m/s, 40 deg)",
                 "the default call, its compiled code in the cache", sim_default,
                 "its one-off compilation into the cache (gcc -O1)", sim_compile),
        *cert_rows,
        *ocp_rows,
        *_calibration_rows(slow),
        *_monte_carlo_rows(vehicle),
        *_design_map_rows(vehicle),
        *_controller_rows(vehicle, repeats),
    ]


MAP_POINTS, MAP_SPEEDS = 40, 200      # issue 21's design map: 40 x 40 points x 200 speeds


def _peak_mib(fn) -> float:
    """The peak of the memory Python and numpy allocate while ``fn`` runs, MiB (tracemalloc:
    CasADi's own C++ allocations are not traced)."""
    import tracemalloc

    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2 ** 20
    finally:
        tracemalloc.stop()


def _design_map_rows(vehicle) -> list[BenchRow]:
    """The 40 x 40 design map at 200 speeds (I_g Omega x k_s, the passive unit) on the sweep
    engine with two local Dask workers against one and against a standard-library pool
    (``_engine_rows``), and one worker against the plain loop in this process on one core,
    as a worker has it (the engine's overhead); the time per design point, the largest
    task's pickled size and its peak memory in the task's name (every task is a row of the
    same size)."""
    import cloudpickle

    passive = with_stabiliser(vehicle, "passive")
    x, y = np.linspace(0.0, 200.0, MAP_POINTS), np.linspace(0.0, 1000.0, MAP_POINTS)
    speeds = np.linspace(10.0, 80.0, MAP_SPEEDS)
    fields = ("gyroscope.angular_momentum", "gyroscope.swing_stiffness")

    def make(xv, yv):
        return with_overrides(passive, dict(zip(fields, (xv, yv))))

    def run(workers):
        return design_map(make, fields[0], x, fields[1], y, speeds, engine=Engine(workers))

    def loop():
        with environment({THREADS_VARIABLE: "1"}):   # on one core, as one worker has
            return run(0)
    rows = row_tasks(make, x, [(None, yv) for yv in y], speeds, True)   # design_map's own
    # best of two rounds: one run of each side took 9.8 then 14.1 s in two bench runs
    t = _interleaved({"two": lambda: run(2), "one": lambda: run(1), "here": loop,
                      "pool two": lambda: _process_pool(damping_row, rows, 2),
                      "pool one": lambda: _process_pool(damping_row, rows, 1)}, 2)
    t = {side: timing for side, (timing, _) in t.items()}
    size = len(cloudpickle.dumps(rows[0])) / 1024       # a row (its vehicles built remotely)
    peak = _peak_mib(lambda: design_map(make, fields[0], x, fields[1], y[:1], speeds))
    per_point = 1e3 * t["here"].wall_s / MAP_POINTS ** 2
    name = (f"design map {MAP_POINTS} x {MAP_POINTS} x {MAP_SPEEDS} speeds ({per_point:.1f} ms "
            f"a point on one core; a task, one row, {size:.0f} kB pickled, {peak:.1f} MiB "
            "at its peak)")
    return [*_engine_rows(name, t),
            BenchRow(name, "the sweep engine, one local Dask worker", t["one"],
                     "the plain loop in this process, on one core (no engine)", t["here"])]


def _process_pool(fn, tasks, workers: int) -> list:
    """``fn`` of every task, in order, on a standard-library pool of ``workers`` spawned
    processes with one thread each, started and stopped here as the engine's local cluster
    is: the obvious alternative to the sweep engine on one machine."""
    import cloudpickle
    from concurrent.futures import ProcessPoolExecutor

    with one_thread_each(), ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(call_pickled, [cloudpickle.dumps((fn, task)) for task in tasks]))


def _engine_rows(task: str, t: dict) -> list[BenchRow]:
    """A sweep's rows from the times ``t`` of its sides "two" and "one" (Dask workers) and
    "pool two" and "pool one" (``_process_pool``): two workers against one; the engine
    against the standard library's pool, two processes each; and what a second process gains
    on this machine without Dask (the ceiling of the first row)."""
    engine, pool = "the sweep engine, {} local Dask worker{}", "a standard-library pool of {}"
    return [BenchRow(task, engine.format("two", "s"), t["two"], engine.format("one", ""),
                     t["one"]),
            BenchRow(task, engine.format("two", "s"), t["two"],
                     pool.format("two processes (concurrent.futures)"), t["pool two"]),
            BenchRow(task, pool.format("two processes"), t["pool two"],
                     pool.format("one process (what a second core gives without Dask)"),
                     t["pool one"])]


def _controller_rows(vehicle, repeats: int, calls: int = 200000) -> list[BenchRow]:
    """One step of the exported stabiliser (the braking schedule: gains and observer over
    speed x acceleration, 500 Hz): the generated C ``gd_step`` timed by its host program
    against the same law called from Python; none without a C compiler."""
    if compiler() is None:
        return []
    bike = active_vehicle(vehicle)
    law = discrete_controller(bike, named_schedule(bike, "braking"), 500.0, observer=True)
    y, estimate = np.full(len(law.measurements), 0.01), np.zeros(10)
    steps = 5000               # a run of a quarter of a second or so, over several seconds

    def python():
        for k in range(steps):
            law.step(12.0 + 0.01 * k, -1.0, y, estimate)

    with tempfile.TemporaryDirectory(prefix="gyrodesign-bench-") as folder:
        write_controller_library(law, folder)
        c_ns = []              # the host program's own timing of each run, not its start-up
        with host_bench(folder, calls) as (size, timed):
            t = {name: timing for name, (timing, _) in _interleaved(
                {"c": lambda: c_ns.append(timed()), "python": python}, repeats).items()}
    c_t = dataclasses.replace(t["c"], wall_s=min(c_ns) * 1e-9, cpu_s=min(c_ns) * 1e-9)
    python_t = dataclasses.replace(t["python"], wall_s=t["python"].wall_s / steps,
                                   cpu_s=t["python"].cpu_s / steps)
    count = operation_count(law)
    return [BenchRow("one stabiliser step (braking schedule, observer, 500 Hz)",
                     f"generated C gd_step, -O2 ({size} bytes; worst case {count['flops']} "
                     f"flops, {count['comparisons']} comparisons)",
                     c_t, "the same law called from Python (CasADi Function)", python_t)]


def _calibration_rows(repeats: int) -> list[BenchRow]:
    """The shipped paper_calibrated calibration (problems/paper_calibrated.toml, in a
    checkout: none where the package is installed alone) with the exact Jacobian against
    the same fit with scipy's finite differences."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "problems" / "paper_calibrated.toml"
    if not path.is_file():
        return []
    spec = load_calibration(path)
    runs = _interleaved({how: lambda how=how: calibrate(spec.fitted, spec.fields, spec.targets,
                                                        starts=spec.starts, jacobian=how)
                         for how in ("exact", "2-point")}, repeats)
    fits = {how: fit for how, (_, fit) in runs.items()}
    met = {how: f"{sum(f.met)}/{len(f.met)} targets met" for how, f in fits.items()}
    return [BenchRow(f"calibrate paper_calibrated ({len(spec.fields)} fields, "
                     f"{len(spec.targets)} targets, {spec.starts} starts)",
                     f"exact eigenvalue and critical-speed sensitivities ({met['exact']})",
                     runs["exact"][0],
                     f"scipy least_squares, finite-difference Jacobian ({met['2-point']})",
                     runs["2-point"][0], alternative_failed=not fits["2-point"].success)]


def _paper_like(vehicle):
    """``vehicle`` active, with the paper-like capsize (the tyres' aligning moment removed)."""
    tyres = {k: dataclasses.replace(getattr(vehicle, k), aligning_coefficient=0.0)
             for k in ("front_tyre", "rear_tyre")}
    return active_vehicle(dataclasses.replace(vehicle, **tyres))


SCS_BUDGET = 120.0   # s: the certificate's SCS alternative is stopped there


def _certificate_rows(vehicle, repeats: int) -> list[BenchRow]:
    """Certify Table 2 (paper-like capsize: aligning moment removed) with Clarabel and with
    SCS on the same LMIs: 20-60 m/s braking at up to 0.5 m/s^2, and the robust issue's
    benchmark, 0.5-80 m/s braking at 4 m/s^2 (SCS stopped after SCS_BUDGET seconds)."""
    active = _paper_like(vehicle)
    schedule, lpv = table2_schedule(active), lpv_form(active)
    rows = []
    for speeds, accelerations, label in (((20.0, 60.0), (-0.5, 0.0), "a_x -0.5..0"),
                                         ((0.5, 80.0), (-4.0, -4.0), "a_x = -4 m/s^2")):
        def run(solver, options=None, region=Region(speeds, accelerations)):
            cells = closed_loop_cells(lpv, schedule, region, 2)      # built on both sides
            return certify(cells, solver=solver, solver_options=options)
        t = _interleaved({"ours": lambda: run("CLARABEL"),
                          "alt": lambda: run("SCS", {"time_limit_secs": SCS_BUDGET})},
                         repeats, budgets={"alt": SCS_BUDGET})
        (ours_t, ours), (alt_t, alt) = t["ours"], t["alt"]
        stopped = alt_t.wall_s >= SCS_BUDGET
        verdict = "proved" if alt.proved else (
            f"stopped at {SCS_BUDGET:g} s, " if stopped else "") + f"not proved: {alt.status}"
        rows.append(BenchRow(
            f"certify Table 2, {speeds[0]:g}-{speeds[1]:g} m/s, {label} ({ours.variables} "
            f"variables, {ours.blocks} LMI blocks)",
            f"LPV + Bernstein LMIs, Clarabel ({'proved' if ours.proved else 'not proved'})",
            ours_t, f"the same LMIs with SCS ({verdict})", alt_t,
            alternative_failed=not alt.proved and not stopped,
            alternative_stopped=stopped and not alt.proved))
    return rows + [_box_certificate_row(active, schedule)]


# the box of the robust issue's benchmark: a 50-120 kg rider (the reference's 35 kg upper body
# taken as an 80 kg rider's, scaled with it) and both cornering stiffnesses +-20 %
BENCH_BOX = ("rider.scaled_mass=21.875:52.5", "rear_tyre.cornering_stiffness=-20%:+20%",
             "front_tyre.cornering_stiffness=-20%:+20%")


def _box_certificate_row(active, schedule) -> BenchRow:
    """Table 2 over 20-60 m/s at constant speed for every vehicle of ``BENCH_BOX``, Clarabel
    against SCS on the same LMIs (form and cells built in each run; one run each: a minute)."""
    box = Uncertainty(tuple(parse_uncertain(spec, active) for spec in BENCH_BOX))
    region = Region((20.0, 60.0))

    def run(solver, options=None):
        return certify_over_box(active, schedule, region, box, solver=solver, search=False,
                                solver_options=options)
    ours_t, ours = _measure(lambda: run("CLARABEL"), 1)
    alt_t, alt = _measure(lambda: run("SCS", {"time_limit_secs": SCS_BUDGET}), 1)
    stopped = alt.result.solve_time_s >= SCS_BUDGET
    r = ours.result
    return BenchRow(f"certify Table 2 at every constant speed 20-60 m/s and every vehicle of a "
                    f"3-parameter box ({r.variables} variables, {r.blocks} LMI blocks)",
                    f"descriptor LPV over the box, Bernstein LMIs, Clarabel ({ours.verdict.value})",
                    ours_t, f"the same LMIs with SCS ({'stopped at ' + format(SCS_BUDGET, 'g') + ' s, ' if stopped else ''}{alt.verdict.value})",
                    alt_t, alternative_failed=not alt.proved and not stopped,
                    alternative_stopped=stopped and not alt.proved)


MONTE_CARLO_SAMPLES = 256     # the shipped study's


def _monte_carlo_rows(vehicle) -> list[BenchRow]:
    """The Monte-Carlo study's samples (the 40 deg corner, Table 2, the box of BENCH_BOX) on
    two local worker processes against one, and against a standard-library pool
    (``_engine_rows``), best of two rounds; the same rows either way (tested).  Interpreted,
    as the bench runs, and again on compiled code, as a study runs where a C compiler is."""
    active = _paper_like(vehicle)
    schedule = table2_schedule(active)
    box = Uncertainty(tuple(parse_uncertain(spec, active) for spec in BENCH_BOX))
    manoeuvre = cornering(15.0, 40.0, 5.0)
    rider = tune_rider(active, 15.0, schedule)
    tasks = sample_chunks(active, schedule, box, manoeuvre, rider,
                          box_samples(len(box), MONTE_CARLO_SAMPLES, "sobol", 0), 100)

    def run(workers):
        return run_monte_carlo(active, schedule, box, manoeuvre, rider,
                               samples=MONTE_CARLO_SAMPLES, engine=Engine(workers))

    def sides():
        # best of two interleaved rounds, as the design map: one run of each side was its
        # own verdict, and the same code's two against one measured 1.61-1.87x in sessions
        # 18-22
        t = _interleaved({"two": lambda: run(2), "one": lambda: run(1),
                          "pool two": lambda: _process_pool(run_samples, tasks, 2),
                          "pool one": lambda: _process_pool(run_samples, tasks, 1)}, 2)
        return {side: timing for side, (timing, _) in t.items()}
    # the engine's first import (dask.distributed, a second or more) is once a process: here,
    # not in whichever side runs first (the first row to start a cluster)
    import dask.distributed  # noqa: F401
    task = (f"Monte Carlo: {MONTE_CARLO_SAMPLES} vehicles of the box through the 40 deg "
            "corner (each worker builds its simulator)")
    rows = _engine_rows(task, sides())
    if compiler() is None:
        return rows
    with _compiling("always"):
        run_samples(tasks[0])    # the simulator compiled into the scratch cache, once
    with _compiling("auto"):     # the workers (spawned inside) find it there
        return rows + _engine_rows(task.replace("(each", "on compiled code (each"), sides())


def _ocp_rows(intervals: int = 200, repeats: int = 1) -> list[BenchRow]:
    """The standstill recovery of ``problems/standstill_recovery.toml`` (the builder's
    defaults on the reference motorcycle) at ``intervals``: our collocation (build + solve;
    a second solve with the NLP kept, interpreted, and compiled from the cache) against
    scipy's SLSQP single shooting on the same plant, controls, objective and limits
    (``_single_shooting``)."""
    problem = standstill_recovery(load_vehicle("reference"))
    transcription = Collocation(intervals, 3)

    def cold():                   # the NLP built afresh each time: no transcription cached
        forget_transcriptions()
        return solve(problem, transcription, diagnose=False)

    # the same NLP kept, new numbers (a 2.8 s horizon): the solve without the build
    other = dataclasses.replace(problem, duration=2.8)
    t = _interleaved({"cold": cold,
                      "warm": lambda: solve(other, transcription, diagnose=False)}, repeats)
    (ours_t, ours), (warm_t, warm) = t["cold"], t["warm"]
    with _compiling("always"):    # compiled into the scratch cache, then kept
        # best of three: a compilation's time varies by a third (gcc and the machine)
        compile_t, _ = _measure(lambda: _compiled_from_nothing(cold), COMPILATIONS)
        fast_t, fast = _measure(lambda: solve(other, transcription, diagnose=False), repeats)
    forget_transcriptions()
    verdict, alt_t, failed, stopped = _single_shooting(problem, intervals)
    task = f"standstill recovery OCP, {intervals} intervals (3 s, 5 deg)"
    alternative = f"SLSQP single shooting, FD gradients ({verdict})"
    kept = "the same NLP kept, a 2.8 s horizon"
    return [BenchRow(task, f"Radau collocation, IPOPT, NLP built and solved ({ours.iterations} "
                     f"iterations, objective {ours.objective:.4g})", ours_t, alternative, alt_t,
                     failed, stopped),
            BenchRow(task, f"{kept} ({'solved' if warm.success else 'failed'}, "
                     f"{warm.iterations} iterations)", warm_t, alternative, alt_t, failed,
                     stopped),
            BenchRow(task, f"{kept}, compiled code in the cache ("
                     f"{'solved' if fast.success else 'failed'}, {fast.iterations} iterations)",
                     fast_t, alternative, alt_t, failed, stopped),
            BenchRow(task, f"{kept}, compiled code in the cache", fast_t,
                     "build, compile into the cache (gcc -O1) and solve", compile_t)]


def _single_shooting(problem, intervals: int, budget: float = 60.0):
    """The obvious alternative to collocation: scipy's SLSQP on the piecewise-constant swing
    torque, CVODES over the horizon in one call, finite-difference gradients, the same LQR
    guess; stopped after ``budget`` s (it needs minutes, then falls).  Returns (verdict,
    Timing of its one run, failed, stopped)."""
    import scipy.optimize

    plant = problem.plant
    h = problem.duration / intervals
    x, c = ca.SX.sym("x", len(plant.state_names)), ca.SX.sym("c", 1)
    lim = {l.quantity: l for l in problem.limits}
    idx = {n: plant.index(n) for n in ("swing", "swing_rate", "roll")}
    # the same objective as ours: the swing-rate term integrated (CVODES quadrature)
    step = ca.integrator("step", "cvodes",
                         {"x": x, "p": c, "ode": plant.derivative(x, c, []),
                          "quad": (x[idx["swing_rate"]] / lim["swing_rate"].upper) ** 2},
                         0.0, h, {"abstol": 1e-10, "reltol": 1e-8,
                                  "show_eval_warnings": False,
                                  "disable_internal_warnings": True})
    horizon = step.mapaccum(intervals)
    x0 = problem.initial_state()
    final = [plant.index(k) for k in problem.final]
    cache = {}

    def trajectory(u):
        key = u.tobytes()
        if key not in cache:
            cache.clear()
            out = horizon(x0=x0, p=u[None, :])
            cache[key] = np.asarray(out["xf"]), float(np.asarray(out["qf"]).sum())  # per interval
        return cache[key]

    def objective(u):
        if time.perf_counter() - start > budget:
            raise TimeoutError
        return (h * np.sum((u / lim["swing_torque"].upper) ** 2) + trajectory(u)[1]) \
            / problem.duration

    def inequalities(u):  # >= 0
        X = trajectory(u)[0]
        return np.concatenate([lim[q].upper - np.abs(X[idx[q]])
                               for q in ("swing", "swing_rate", "roll")])

    guess = initial_guess(problem, intervals).controls["swing_torque"]
    load, start, cpu = _load(), time.perf_counter(), time.process_time()
    try:
        alt = scipy.optimize.minimize(
            objective, guess, method="SLSQP",
            bounds=[(lim["swing_torque"].lower, lim["swing_torque"].upper)] * intervals,
            constraints=[{"type": "eq", "fun": lambda u: trajectory(u)[0][final, -1]},
                         {"type": "ineq", "fun": inequalities}],
            options={"maxiter": 200})
        failed, stopped = not alt.success, False
        verdict = f"failed: {alt.message}" if failed else f"objective {alt.fun:.4g}"
    except RuntimeError:  # CVODES gives up: open loop, the guess's controls let it fall over
        failed, stopped = True, False
        verdict = "fails: the vehicle falls over in the open-loop simulation"
    except TimeoutError:  # still iterating: its time to converge is at least the budget
        failed, stopped = False, True
        verdict = f"stopped after {budget:g} s, not converged"
    # once: it is stopped at its budget or fails (minutes to converge, then falls)
    timing = Timing(time.perf_counter() - start, time.process_time() - cpu, 1, load)
    return verdict, timing, failed, stopped


def _simulation_times(vehicle, repeats: int) -> tuple[Timing, Timing, Timing, Timing]:
    """Our simulate() (interpreted; the default call with its compiled code in the cache)
    against solve_ivp calling the same closed-loop RHS from Python, in turn.  Ours are
    best-of-N after a first run, so the graph and the integrator come from the cache, as in
    any sweep; the compilation itself is returned as the third number."""

    from scipy.integrate import solve_ivp

    passive = with_stabiliser(with_rider_lean(vehicle, "locked"), "passive")
    man = cornering()
    rider = RiderGains(-500.0, -75.0, 0.0)
    x, t, _, xdot, _ = closed_loop_expressions(passive, man, rider)
    f = ca.Function("f", [t, x], [xdot]).expand()  # the same SX graph simulate() integrates
    x0 = vehicle_model(passive).zero_state(man.speed)
    grid = np.linspace(0.0, man.duration, 501)

    def scipy_run():
        solve_ivp(lambda tt, xx: np.asarray(f(tt, xx)).ravel(), (0.0, man.duration), x0,
                  method="BDF", t_eval=grid, rtol=1e-6, atol=1e-8, max_step=man.ramp / 10)

    def ours(compiled=None):
        return simulate(passive, man, rider, samples_per_second=100, compiled=compiled)

    ours(False)                                # the graph and the integrator into the cache
    with _compiling("auto"):
        # its one-off compilation into the emptied scratch cache, best of three
        compile_t = _best(lambda: _compiled_from_nothing(lambda: ours(True)), COMPILATIONS)
        forget_compiled()                      # the default call finds it in the cache
        t = _interleaved({"interpreted": lambda: ours(False), "default": ours,
                          "scipy": scipy_run}, repeats)
    return t["interpreted"][0], t["default"][0], compile_t, t["scipy"][0]
