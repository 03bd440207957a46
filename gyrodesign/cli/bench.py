"""gyrodesign bench: our paths against the obvious alternatives, side by side.

The benchmarks are imported inside the command (lazy on purpose: ``gyrodesign --help`` stays
under a second)."""

from __future__ import annotations

import typer
from rich.table import Table

from .app import app
from .terminal import console, print_json


@app.command()
def bench(
    speeds: int = typer.Option(1000, min=1, max=100000, help="Number of speeds to linearise at."),
    repeats: int = typer.Option(5, min=1, max=100, help="Best of this many runs."),
    json_out: bool = typer.Option(False, "--json", help="Print the rows as JSON."),
) -> None:
    """Time our paths against the obvious alternatives, side by side, with the ratio: each
    side best of --repeats runs (of half as many where a run takes seconds), the sides of a
    row in turn, its CPU time beside its wall time, and the load average at start and end (a
    row whose sides started under different load says so).

    Example: gyrodesign bench --speeds 1000
    """
    import dataclasses

    from ..bench import hardware_line, load_line, run_benchmarks

    start = load_line()
    rows = run_benchmarks(speeds=speeds, repeats=repeats)
    machine = f"{hardware_line()}; load average {start} at start, {load_line()} at end"
    if json_out:
        print_json({"hardware": machine,
                    "rows": [{**dataclasses.asdict(r), "ratio": r.ratio_text(),
                              "note": r.note()} for r in rows]})
        return
    table = Table(title="gyrodesign bench", caption=machine)
    for col in ("task", "ours", "time (CPU)", "alternative", "time (CPU)", "alternative / ours",
                "how"):
        table.add_column(col, justify="right" if col.startswith(("time", "alternative /"))
                         else "left")
    for r in rows:
        table.add_row(r.task, r.ours, _time(r.ours_time), r.alternative,
                      _time(r.alternative_time), r.ratio_text(), r.note())
    console.print(table)


def _time(t) -> str:
    """Wall time (CPU time) in ms, or in us for a step of microseconds."""
    if t.wall_s < 1e-3:
        return f"{t.wall_s * 1e6:.2f} us ({t.cpu_s * 1e6:.1f})"
    return f"{t.wall_s * 1e3:.2f} ms ({t.cpu_s * 1e3:.0f})"
