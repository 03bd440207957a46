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
    """Time our paths against the obvious alternatives, side by side, with the ratio.

    Example: gyrodesign bench --speeds 1000
    """
    import dataclasses
    from ..bench import hardware_line, run_benchmarks

    rows = run_benchmarks(speeds=speeds, repeats=repeats)
    if json_out:
        print_json({"hardware": hardware_line(),
                    "rows": [{**dataclasses.asdict(r), "ratio": r.ratio_text()}
                             for r in rows]})
        return
    table = Table(title="gyrodesign bench", caption=hardware_line())
    for col in ("task", "ours", "time", "alternative", "time", "alternative / ours"):
        table.add_column(col, justify="right" if col in ("time", "alternative / ours") else "left")
    for r in rows:
        table.add_row(r.task, r.ours, f"{r.ours_s * 1e3:.2f} ms", r.alternative,
                      f"{r.alternative_s * 1e3:.2f} ms",
                      r.ratio_text())
    console.print(table)
