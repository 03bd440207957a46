"""The bench's timing (gyrodesign/bench.py): the sides of a row run in turn, a short side is
timed over a loop of calls, and a side stopped at its budget is not run again; the
standard-library pool it sets against the sweep engine computes what it is given.  Nothing
here asserts a time: the functions count their calls."""

import math

import pytest

import gyrodesign.bench as bench


def _counting(log, name):
    def fn():
        log.append(name)
        return len(log)
    return fn


def _plain(monkeypatch):
    """Every run one call, and no side counts as short."""
    monkeypatch.setattr(bench, "MIN_RUN_S", 0.0)
    monkeypatch.setattr(bench, "SPAN_S", 0.0)


def test_the_sides_of_a_row_run_in_turn(monkeypatch):
    _plain(monkeypatch)
    log = []
    t = bench._interleaved({"a": _counting(log, "a"), "b": _counting(log, "b")},
                           {"a": 3, "b": 2})
    assert log == ["a", "b", "a", "b", "a"]
    assert (t["a"][0].runs, t["b"][0].runs) == (3, 2)
    assert (t["a"][1], t["b"][1]) == (5, 4)            # each side's last result


def test_a_short_side_runs_more_often_over_a_loop_of_calls_per_call(monkeypatch):
    monkeypatch.setattr(bench, "MIN_RUN_S", 0.02)      # far longer than one append
    log = []
    timing, _ = bench._interleaved({"a": _counting(log, "a")}, 3)["a"]
    runs = 3 * bench.SPREAD                            # far shorter than SPAN_S
    assert timing.runs == runs and timing.calls > 1
    assert len(log) == 1 + (runs - 1) * timing.calls   # the first run, then the loops
    assert timing.wall_s < 0.02                        # per call, not per loop
    row = bench.BenchRow("task", "ours", timing, "alternative", timing)
    assert f"best of {runs} (of {timing.calls} calls each)" in row.note()


class _Clock:
    """A stand-in for the time module: each call of ``work(seconds)`` advances it."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        return self.now

    process_time = perf_counter

    def work(self, seconds):
        return lambda: setattr(self, "now", self.now + seconds)


@pytest.mark.parametrize("seconds", [0.3, 0.99, 1.01, 2.5, 9.0])
def test_a_side_runs_until_its_runs_have_lasted_the_span(monkeypatch, seconds):
    clock = _Clock()
    monkeypatch.setattr(bench, "time", clock)
    timing, _ = bench._interleaved({"a": clock.work(seconds)}, 2)["a"]
    # the fewest runs lasting SPAN_S in all, at least 2 and at most SPREAD x 2: no jump
    assert timing.runs == min(2 * bench.SPREAD, max(2, math.ceil(bench.SPAN_S / seconds)))
    assert timing.wall_s == pytest.approx(seconds) and timing.calls == 1


def test_a_side_stopped_at_its_budget_is_not_run_again(monkeypatch):
    _plain(monkeypatch)
    log = []
    t = bench._interleaved({"ours": _counting(log, "ours"), "alt": _counting(log, "alt")},
                           3, budgets={"alt": 0.0})    # every run of alt reaches 0 s
    assert log == ["ours", "alt", "ours", "ours"]
    assert (t["ours"][0].runs, t["alt"][0].runs) == (3, 1)


def test_the_bench_empties_only_its_own_scratch_cache(monkeypatch, tmp_path):
    mine = tmp_path / "my-cache"
    (mine / "kept").mkdir(parents=True)
    monkeypatch.setenv(bench.native.CACHE_VARIABLE, str(mine))
    with pytest.raises(RuntimeError, match="not the bench's scratch cache"):
        bench._compiled_from_nothing(lambda: None)
    assert (mine / "kept").is_dir()
    scratch = tmp_path / f"{bench.SCRATCH}x"
    (scratch / "old").mkdir(parents=True)
    monkeypatch.setenv(bench.native.CACHE_VARIABLE, str(scratch))
    assert bench._compiled_from_nothing(lambda: "ran") == "ran"
    assert not scratch.exists()


def test_the_standard_library_pool_runs_a_closure_on_its_processes_in_task_order():
    """The engine's plain-process alternative (bench._process_pool) gives each task's value in
    task order, computed in other processes with one BLAS thread each: a closure travels as
    it does to a Dask worker."""
    import os

    scale = 3.0

    def work(task):
        return task, scale * task, os.getpid(), os.environ.get("OPENBLAS_NUM_THREADS")
    out = bench._process_pool(work, list(range(7)), 2)
    assert [(t, s) for t, s, _, _ in out] == [(t, scale * t) for t in range(7)]
    assert os.getpid() not in {pid for _, _, pid, _ in out}
    assert {threads for *_, threads in out} == {os.environ.get("OPENBLAS_NUM_THREADS", "1")}
