"""The sweep engine on dask.distributed (issue 21), with real processes on localhost only.

Checked: the results and the data files written from them do not depend on the number of
workers (0, 1, 2, 3: byte-identical NetCDF and CSV); a task that raises is named with its
error while the others complete; a worker killed with SIGKILL mid-sweep loses nothing (a
real ``dask scheduler`` and two ``dask worker`` processes); an interrupted command leaves no
worker process behind and no data file; a design map whose row fails is a study not met;
local workers start without Dask's MALLOC_TRIM_THRESHOLD_ and keep Dask's logs to
themselves; what Dask logs while the local cluster closes stays quiet; lazy tasks are built
once each, in order; a local cluster starts Dask's dashboard only when asked; a malformed or
silent scheduler is one line, not an internal error or a hang."""

import os
import re
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from gyrodesign.analysis import design_map as design_map_module
from gyrodesign.analysis.design_map import design_map
from gyrodesign.errors import ParameterError
from gyrodesign.studies import load_study, run_study
from gyrodesign.studies.outputs import netcdf_bytes
from gyrodesign.sweeps import Engine, Tasks, recorded, run_sweep
from gyrodesign.vehicle.overrides import with_overrides
from tests.sweep_tasks import distributed_log_level, environment_variable, slow_square

ROOT = Path(__file__).resolve().parents[1]
X, Y = "gyroscope.angular_momentum", "gyroscope.swing_stiffness"


def _map(reference, engine):
    passive = with_overrides(reference, {})
    return design_map(lambda x, y: with_overrides(passive, {X: x, Y: y}), X, [40.0, 100.0, 160.0],
                      Y, [0.0, 150.0, 300.0, 450.0], np.linspace(10.0, 80.0, 8), engine=engine)


def test_the_results_do_not_depend_on_the_number_of_workers(reference):
    maps = [_map(reference, Engine(n)) for n in (0, 1, 2, 3)]
    files = {(netcdf_bytes(m.to_dataset()), m.to_csv()) for m in maps}
    assert len(files) == 1 and not any(m.failures for m in maps)
    ds = maps[0].to_dataset()
    assert ds[X].attrs["units"] == "N m s" and ds["worst_real_part"].attrs["units"] == "1/s"
    assert ds["worst_damping_ratio"].dims == (Y, X)


@pytest.mark.parametrize("workers", [0, 2])
def test_a_failing_task_is_named_and_the_others_complete(workers):
    sweep = run_sweep(slow_square, range(16), engine=Engine(workers),
                      describe=lambda i: f"point x = {i}")
    assert [f.task for f in sweep.failures] == ["point x = 13"]
    assert "ValueError: thirteen is refused" in sweep.failures[0].error
    assert [v for i, v in enumerate(sweep.values) if i != 13] == \
        [i * i for i in range(16) if i != 13] and sweep.values[13] is None


def test_a_local_worker_keeps_dasks_logs_to_itself(capfd):
    """A task that raises is reported by the sweep (above); its worker prints nothing of its
    own (Dask's "Compute Failed" and traceback), nor does a heartbeat cut by the close."""
    import logging

    sweep = run_sweep(slow_square, range(12, 15), engine=Engine(1))
    assert [f.task for f in sweep.failures] == ["task 2"]
    assert "Compute Failed" not in capfd.readouterr().err
    assert run_sweep(distributed_log_level, [0], engine=Engine(1)).values == (logging.CRITICAL,)


def test_a_failed_row_of_a_design_map_is_a_study_not_met(monkeypatch, tmp_path):
    real = design_map_module.worst_damping

    def failing(vehicle, speeds, oscillatory_only=True, ev=None):
        if vehicle.gyroscope.swing_stiffness == 500.0:
            raise RuntimeError("no eigenvalues today")
        return real(vehicle, speeds, oscillatory_only, ev)
    monkeypatch.setattr(design_map_module, "worst_damping", failing)
    spec = load_study(ROOT / "studies" / "map_passive_momentum_stiffness.toml")
    result = run_study(spec, tmp_path, quick=True, engine=Engine(0))
    failed = [c for c in result.checks if c.claim == "every task of the sweep completed"]
    assert failed and not failed[0].met and not result.all_met
    assert "gyroscope.swing_stiffness = 500" in failed[0].note and "no eigenvalues" in failed[0].note
    assert (tmp_path / "design_map.nc").is_file()        # the other rows are written


def test_a_value_the_vehicle_refuses_stops_a_design_map_before_any_task(reference, monkeypatch):
    """The rows' vehicles are built on the workers; the grid's corners are built first, in
    the caller's process, so a refused value is one error and no row is computed."""
    computed = []
    monkeypatch.setattr(design_map_module, "worst_damping", lambda *a, **k: computed.append(a))
    with pytest.raises(ParameterError, match="swing_stiffness"):
        design_map(lambda x, y: with_overrides(reference, {X: x, Y: y}), X, [40.0, 100.0],
                   Y, [0.0, 150.0, -300.0], np.linspace(10.0, 80.0, 4), engine=Engine(0))
    assert computed == []


def test_bad_engine_settings_are_refused(monkeypatch):
    from gyrodesign.sweeps import DASHBOARD_VARIABLE, SCHEDULER_VARIABLE

    with pytest.raises(ParameterError, match="workers = -1"):
        Engine(-1)
    with pytest.raises(ParameterError, match="scheduler = 'localhost'"):
        Engine(scheduler="localhost")
    # malformed addresses failed inside Dask, as internal errors
    port = "needs a host and a port"
    for address, why in (("tcp://", port), ("tcp://host", port), ("tcp://host:99999", port),
                         ("tcp://host:port", port), ("xyz://host:1", "unknown scheme 'xyz'")):
        with pytest.raises(ParameterError, match=f"scheduler = '{address}': {why}"):
            Engine(scheduler=address)
    assert Engine(scheduler="tcp://10.0.0.5:8786").scheduler == "tcp://10.0.0.5:8786"
    with pytest.raises(ParameterError, match="a cluster's workers are its own"):
        Engine.of(2, "tcp://host:8786")
    monkeypatch.setenv(SCHEDULER_VARIABLE, "garbage")
    with pytest.raises(ParameterError, match=rf"^\${SCHEDULER_VARIABLE}: scheduler = 'garbage'"):
        Engine.of()
    assert Engine.of(0) == Engine(0)          # an explicit --workers is not the variable's
    monkeypatch.setenv(SCHEDULER_VARIABLE, "tcp://host:8786")
    assert Engine.of(default_workers=2).scheduler == "tcp://host:8786"   # beats the study's
    monkeypatch.delenv(SCHEDULER_VARIABLE)
    assert Engine.of(default_workers=2) == Engine(2)
    monkeypatch.setenv(DASHBOARD_VARIABLE, "banana")
    with pytest.raises(ParameterError, match=rf"\${DASHBOARD_VARIABLE} = 'banana'"):
        Engine.of()


def test_a_scheduler_that_does_not_answer_is_one_line_not_a_hang(monkeypatch):
    """A port where nothing listens is refused at once; one that accepts and never answers
    (Dask's connect waited for its handshake without end) within CONNECT_S."""
    import socket

    from gyrodesign import sweeps

    monkeypatch.setattr(sweeps, "CONNECT_S", 1.0)
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        port = silent.getsockname()[1]
        start = time.perf_counter()
        with pytest.raises(ParameterError, match=f"scheduler tcp://127.0.0.1:{port} "
                                                 r"\(--scheduler or \$GYRODESIGN_SCHEDULER\): "
                                                 "no Dask scheduler answers there"):
            run_sweep(slow_square, range(2), engine=Engine(scheduler=f"tcp://127.0.0.1:{port}"))
        assert time.perf_counter() - start < 15.0
    start = time.perf_counter()          # the port closed now: nothing listens
    with pytest.raises(ParameterError, match="no Dask scheduler answers there"):
        run_sweep(slow_square, range(2), engine=Engine(scheduler=f"tcp://127.0.0.1:{port}"))
    assert time.perf_counter() - start < 5.0


def test_a_local_cluster_has_a_dashboard_only_when_asked(monkeypatch):
    from gyrodesign.sweeps import DASHBOARD_VARIABLE

    texts = {}
    for asked in (False, True):
        said = []
        run_sweep(slow_square, range(2), engine=Engine(1, dashboard=asked), progress=said.append)
        texts[asked] = " ".join(said)
    assert "dashboard http://" in texts[True] and "dashboard" not in texts[False]
    monkeypatch.setenv(DASHBOARD_VARIABLE, "1")
    assert Engine.of(2).dashboard
    monkeypatch.setenv(DASHBOARD_VARIABLE, "0")
    assert not Engine.of(2).dashboard


def _scheduler_address(path: Path, timeout: float = 60.0) -> str:
    import json

    end = time.time() + timeout
    while time.time() < end:
        if path.exists():
            try:
                return json.loads(path.read_text())["address"]
            except (ValueError, KeyError):
                pass
        time.sleep(0.2)
    raise TimeoutError("the dask scheduler did not start")


@pytest.mark.slow
def test_a_worker_killed_mid_sweep_loses_nothing(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    scheduler = subprocess.Popen(dask + ["--scheduler-file", str(file), "--port", "0",
                                         "--no-dashboard"], env=env, cwd=ROOT,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers = []
    try:
        address = _scheduler_address(file)
        workers = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                                     "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                                    env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL) for _ in range(2)]
        done = threading.Event()
        count = []

        def progress(text):
            count.append(text)
            if len(count) == 5:
                workers[0].send_signal(signal.SIGKILL)     # mid-sweep: 5 of 40 done
                done.set()
        tasks = [x for x in range(40) if x != 13]
        sweep = run_sweep(slow_square, tasks, engine=Engine(scheduler=address),
                          progress=progress)
        assert done.is_set() and workers[0].wait(10) == -signal.SIGKILL
        assert sweep.ok and list(sweep.values) == [x * x for x in tasks]
    finally:
        for p in workers + [scheduler]:
            p.kill()
            p.wait(10)


def _alive_with(mark: str) -> list[int]:
    """The processes whose environment holds ``mark``."""
    alive = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if mark.encode() in (entry / "environ").read_bytes():
                    alive.append(int(entry.name))
            except OSError:
                pass
    return alive


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc to find the workers")
def test_an_interrupted_sweep_stops_its_workers_and_writes_nothing(tmp_path):
    mark = f"GYRODESIGN_TEST_MARK={uuid.uuid4().hex}"
    env = {**os.environ, mark.split("=")[0]: mark.split("=")[1]}
    out = tmp_path / "out"
    run = subprocess.Popen([sys.executable, "-m", "gyrodesign", "study", "run",
                            "map_passive_momentum_stiffness", "--out", str(out),
                            "--workers", "2", "--set", "speeds=10:80:720"],   # about a minute
                           env=env, cwd=tmp_path,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    end = time.time() + 120
    while time.time() < end and len(_alive_with(mark)) < 3:   # the command and its workers
        time.sleep(0.2)
    time.sleep(3.0)                                        # the sweep under way
    run.send_signal(signal.SIGINT)
    code = run.wait(60)
    time.sleep(2.0)
    said = run.stdout.read()
    assert _alive_with(mark) == [], said
    assert code != 0 and "Traceback" not in said, said
    assert not (out / "design_map.nc").exists() and not (out / "design_map.csv").exists()


def test_local_workers_start_without_dasks_malloc_trim_setting():
    # Dask's nannies would set it (sweeps.py: our tasks ran slower with it); the one-thread
    # limit stays (one, unless the caller set one: processes.one_thread_each)
    sweep = run_sweep(environment_variable, ["MALLOC_TRIM_THRESHOLD_", "OPENBLAS_NUM_THREADS"],
                      engine=Engine(2))
    assert sweep.values == (None, os.environ.get("OPENBLAS_NUM_THREADS", "1"))



def test_a_local_cluster_leaves_the_commands_environment_as_it_found_it(monkeypatch):
    # Dask's nannies write their workers' variables into the starting process's environment
    # (PYTHONHASHSEED, DASK_LOGGING__DISTRIBUTED, ...): a later child would inherit them
    monkeypatch.setenv("GYRODESIGN_TEST_MARK", "kept")
    before = dict(os.environ)
    sweep = run_sweep(environment_variable, ["DASK_LOGGING__DISTRIBUTED", "PYTHONHASHSEED"],
                      engine=Engine(1))
    assert sweep.values[0] == "critical" and sweep.values[1] is not None   # set for the worker
    assert dict(os.environ) == before

_LOG_AFTER_CLOSE = """
import logging
from distributed.deploy.spec import SpecCluster
from gyrodesign.sweeps import Engine, Tasks, run_sweep
from tests.sweep_tasks import slow_square

close = SpecCluster._close

async def close_then_log(self):
    await close(self)
    try:
        raise ConnectionError("closed")
    except ConnectionError:
        logging.getLogger("distributed.batched").info("Batched Comm Closed", exc_info=True)

if __name__ == "__main__":
    SpecCluster._close = close_then_log
    print(run_sweep(slow_square, [3], engine=Engine(1)).values)
"""


def test_what_dask_logs_while_the_local_cluster_closes_stays_quiet(tmp_path):
    # A report stopped by SIGTERM printed a CommClosedError traceback that Dask logs at INFO
    # when a connection closes after LocalCluster has ended its own silence, inside its close:
    # the script logs such a message at that very point (a process of its own: Dask's log
    # handler writes to the stderr it found at import)
    script = tmp_path / "log_after_close.py"
    script.write_text(_LOG_AFTER_CLOSE)
    run = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert run.returncode == 0 and run.stdout.strip() == "(9,)", run.stdout + run.stderr
    assert "Batched Comm Closed" not in run.stderr and "Traceback" not in run.stderr, run.stderr


def test_lazy_tasks_are_built_once_each_as_the_sweep_comes_to_them():
    built = []
    tasks = Tasks(3, lambda i: built.append(i) or i + 1)
    assert built == [] and len(tasks) == 3
    assert run_sweep(slow_square, tasks, engine=Engine(0)).values == (1, 4, 9)
    assert built == [0, 1, 2]
    assert tasks[-1] == 3 and tasks[1:] == [2, 3]
    with pytest.raises(IndexError):
        tasks[3]


def test_the_sweeps_of_a_computation_are_recorded_with_where_and_how_long_they_ran():
    with recorded() as done:
        run_sweep(abs, [-1, -2], engine=Engine(0), name="row")
        run_sweep(slow_square, [1, 13], engine=Engine(0), name="point")
    assert [re.sub(r"\d+\.\d s$", "T", s.text()) for s in done] == [
        "2 rows on this process in T", "2 points (1 failed) on this process in T"]
    assert run_sweep(abs, [-3], engine=Engine(0)).text().startswith("1 task on this process")

