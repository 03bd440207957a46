"""gyrodesign study run | list and gyrodesign report paper | design.

The library is imported inside each command (lazy on purpose: ``gyrodesign --help`` stays
under a second)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from ..errors import ParameterError
from .app import report_app, study_app
from .options import output_folder
from .terminal import console, errors, print_json, progress_bar, safe


def _engine(workers, scheduler):
    """The sweep engine the options ask for, or None: the study's own settings.workers."""
    import os

    from ..sweeps import SCHEDULER_VARIABLE, Engine

    if workers is None and not scheduler and not os.environ.get(SCHEDULER_VARIABLE):
        return None
    return Engine.of(workers, scheduler)


@study_app.command("run")
def study_run(
    file: str = typer.Argument(..., help="A study TOML file, or a shipped study's name "
                               "(gyrodesign study list)."),
    out: str = typer.Option(None, help="Output folder (default results/<study name>)."),
    quick: bool = typer.Option(False, help="Reduced resolution (for CI); same methods."),
    quiet: bool = typer.Option(False, help="No progress bar."),
    set_: list[str] = typer.Option(None, "--set", help="KEY=VALUE: a setting in place of the "
                                   "file's (repeatable), e.g. --set solver=SCS."),
    vehicle: str = typer.Option(None, help="Shipped set name or vehicle TOML file in place of "
                                "the study's base vehicle."),
    json_out: bool = typer.Option(False, "--json", help="Print the claims as JSON."),
    workers: int = typer.Option(None, min=0, max=64, help="A sweep's local worker processes "
                                "(design maps, Monte Carlo; 0: in this process; default the "
                                "study's settings.workers, whose 'auto' is one per core)."),
    scheduler: str = typer.Option(None, help="A Dask scheduler address (tcp://HOST:PORT) to "
                                  "run a sweep's tasks on; default $GYRODESIGN_SCHEDULER."),
    dashboard: bool = typer.Option(False, help="Start Dask's dashboard with a sweep's local "
                                   "cluster, its address in the progress line (as "
                                   "GYRODESIGN_DASHBOARD=1; off by default: it slows the "
                                   "cluster's start by about 0.8 s)."),
) -> None:
    """Run a study: data (CSV/JSON, NetCDF for sweeps), figures (PNG) and summary.md with
    each claim met or not.

    Exit code 1 when a claim is not met, or a sweep's task failed (the files are written all
    the same, the failed tasks named).

    Example: gyrodesign study run studies/fig05a_fixed_gyroscope.toml --out results/fig5a
    """
    from ..studies import load_study, run_study, shipped_file
    from ..studies.kinds import progress_steps
    from ..studies.spec import parse_setting

    if dashboard:        # read by every engine of this command (sweeps.Engine.of)
        import os

        from ..sweeps import DASHBOARD_VARIABLE
        os.environ[DASHBOARD_VARIABLE] = "1"
    out_dir = output_folder(out) if out else None   # the default needs the study's name
    spec = load_study(shipped_file(file, "studies"), dict(parse_setting(text) for text in set_ or []), vehicle)
    out_dir = out_dir or output_folder(Path("results") / spec.name)
    engine = _engine(workers, scheduler)        # a bad one: one line before anything runs
    # a kind that runs a sweep has settings.workers (studies/kinds.py)
    if (workers is not None or scheduler) and "workers" not in spec.settings:
        errors.print(f"note: --workers and --scheduler have no effect on a {spec.kind!r} "
                     "study: it runs no sweep", markup=False)
    with progress_bar(progress_steps(spec, quick), quiet, spec.name) as tick:
        result = run_study(spec, out_dir, quick=quick, progress=tick, engine=engine)
    if json_out:
        print_json({"study": spec.name, "out": str(out_dir), "all_met": result.all_met,
                    "checks": [c.__dict__ for c in result.checks]})
        if not result.all_met:
            raise typer.Exit(1)
        return
    table = Table(title=safe(spec.title))
    for col in ("claim", "paper", "ours", "met"):
        table.add_column(col)
    for c in result.checks:
        table.add_row(safe(c.claim), safe(c.paper), safe(c.ours),
                      "[green]met[/]" if c.met else "[red]not met[/]")
    if not quiet:
        console.print(table)
    met = sum(c.met for c in result.checks)
    console.print(safe(f"{spec.name}: {met} of {len(result.checks)} claims met; "
                       f"results in {out_dir}/ (summary.md)"), highlight=False)
    if not result.all_met:
        raise typer.Exit(1)


@study_app.command("list")
def study_list(
    folder: str = typer.Option(None, help="Folder of studies (default: ./studies, else the shipped ones)."),
    json_out: bool = typer.Option(False, "--json", help="Print the list as JSON."),
) -> None:
    """List the studies with one line each.

    Example: gyrodesign study list
    """
    from ..studies import load_study, shipped_studies_dir

    base = Path(folder) if folder else shipped_studies_dir()
    if not base.is_dir():
        raise ParameterError(f"folder = '{base}': no such folder of studies (give --folder)")
    listed = []
    for path in sorted(base.glob("*.toml")):
        try:
            spec = load_study(path, design=False)
            listed.append({"file": path.name, "title": spec.title, "figure": spec.figure,
                           "kind": spec.kind, "claims": len(spec.checks), "error": None})
        except ParameterError as exc:
            listed.append({"file": path.name, "title": None, "error": str(exc)})
    if json_out:
        print_json(listed)
        return
    for item in listed:
        text = (safe(item["title"]) if item["error"] is None
                else f"[red]invalid[/]: {safe(item['error'])}")
        console.print(f"[bold]{safe(item['file'])}[/]: {text}", highlight=False)


@report_app.command("paper")
def report_paper(
    out: str = typer.Option("results/report", help="Output folder: index.html, report.md, "
                            "studies/<name>/."),
    quick: bool = typer.Option(False, help="Reduced resolution (for CI); same methods."),
    quiet: bool = typer.Option(False, help="No progress bar."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    workers: int = typer.Option(2, min=1, max=16, help="Studies run at once (processes)."),
    only: list[str] = typer.Option(None, "--only", help="Run only this study (repeatable)."),
    folder: str = typer.Option(None, help="Folder of studies (default: ./studies, else the shipped ones)."),
    vehicle: str = typer.Option(None, help="Shipped set name or vehicle TOML file in place of "
                                "every study's base vehicle (default: each study's own)."),
    compare: str = typer.Option(None, help="Also run the paper's figure studies on this "
                                "vehicle (shipped set or TOML file) and show its claims beside; "
                                "'none' for one reading (default: paper_calibrated, none with "
                                "--vehicle)."),
    scheduler: str = typer.Option(None, help="Run the studies on this Dask cluster "
                                  "(tcp://HOST:PORT; default $GYRODESIGN_SCHEDULER; its "
                                  "workers must see --out)."),
) -> None:
    """Run every shipped study (the paper's figures and beyond) into one report:
    index.html and report.md with each figure, its settings and its claims table; the
    paper's figure studies also on paper_calibrated (Table 1's open values fitted to the
    paper's section 4), side by side, each claim marked fitted or held out.

    Exit 0 when every study ran and the report is written: a claim not met is a finding the
    report lists, not a failure of the run.  Exit 1 when a study failed: the report is still
    written, its section saying why (and the others complete).  Exit 2 on bad input.

    Example: gyrodesign report paper --out results/report --quick
    """
    from ..report import COMPARE_DEFAULT, paper_studies, run_report, study_paths
    from ..studies.claims import PaperClaims, claims_path, load_claims
    from ..sweeps import Engine

    Engine.of(workers, scheduler)      # a bad --scheduler: one line before anything runs
    output_folder(out)
    paths = study_paths(folder, only, vehicle)
    base = paths[0].parent
    claims = (load_claims(claims_path(base), {p.stem for p in base.glob("*.toml")})
              if claims_path(base).is_file() else PaperClaims())
    if compare is None:
        compare = None if vehicle else COMPARE_DEFAULT
    elif compare.strip().lower() == "none":
        compare = None
    twice = paper_studies(paths) if compare else []
    if twice:
        study_paths(folder, [p.stem for p in twice], compare)
    try:
        with progress_bar(len(paths) + len(twice), quiet, "report") as tick:
            report = run_report(out, paths, quick=quick, workers=workers, progress=tick,
                                vehicle=vehicle, compare=compare, claims=claims,
                                scheduler=scheduler)
    except KeyboardInterrupt:  # SIGTERM ends as SystemExit(143) from run_report
        raise _interrupted(out) from None
    _summarise(report, out, quick, json_out)


def _summarise(report, out: str, quick: bool, json_out: bool) -> None:
    """A finished report in one line (or JSON); exit 1 when a study failed (the report is
    written all the same)."""
    compared = list(report.compared.values())
    if json_out:
        print_json({"out": out, "studies": len(report.outcomes), "claims": report.claims,
                    "met": report.met, "seconds": round(report.seconds, 1), "quick": quick,
                    "not_met": [{"study": o.name, "claim": c["claim"], "ours": c["ours"]}
                                for o in report.outcomes for c in o.checks if not c["met"]],
                    "failed": [{"study": o.name, "vehicle": o.vehicle, "error": o.error}
                               for o in report.failed],
                    "compare": report.compare,
                    "compared": {"studies": len(compared),
                                 "claims": sum(len(o.checks) for o in compared),
                                 "met": sum(o.met for o in compared)}})
        raise typer.Exit(1 if report.failed else 0)
    for o in report.failed:     # the report is written; the run still failed
        errors.print(safe(f"error: study {o.name} on {o.vehicle}: {o.error}"), highlight=False)
    line = (f"report: {len(report.outcomes)} studies, {report.met} of {report.claims} "
            f"{report.heading.checks} met"
            + (f", {len(report.failed)} failed" if report.failed else ""))
    if compared:
        line += (f"; on {report.compare}, {sum(o.met for o in compared)} of "
                 f"{sum(len(o.checks) for o in compared)}")
    console.print(safe(f"{line}; {report.seconds:.0f} s; open {out}/index.html"),
                  highlight=False)
    if report.failed:
        raise typer.Exit(1)


def _interrupted(out: str) -> typer.Exit:
    errors.print(safe(f"interrupted: {out} is incomplete (marked by its INCOMPLETE file)"),
                 highlight=False)
    return typer.Exit(130)


@report_app.command("design")
def report_design(
    vehicle: str = typer.Option(..., help="Shipped set name or vehicle TOML file: the vehicle "
                                "to design stabilisers for."),
    stabiliser: str = typer.Option("both", help="passive | active | both: which designs."),
    speeds: str = typer.Option("0.5:80", help="LOW:HIGH, the vehicle's speed range (m/s)."),
    out: str = typer.Option(None, help="Output folder (default results/design_<vehicle>)."),
    quick: bool = typer.Option(False, help="Reduced resolution (for CI); same methods."),
    quiet: bool = typer.Option(False, help="No progress bar."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    workers: int = typer.Option(2, min=1, max=16, help="Studies run at once (processes)."),
) -> None:
    """A design report for your own vehicle: its modes and critical speeds open loop; a
    passive unit sized for it (design map, loci); an active LQR schedule for its speed range
    (loci, certificate, manoeuvres within the actuator's torque limit); the minimum I_g Omega
    for its swing-angle and torque limits.  index.html and report.md under --out, with the
    designed vehicle and every study and problem file under design/ (each re-runnable).

    Exit 0 when every study ran: a design check not met is a finding.  Exit 1 when a study
    failed (the report is still written, that section saying why).  Exit 2 on bad input.

    Example: gyrodesign report design --vehicle scooter --quick
    """
    from ..design_report import parse_speed_range, plan_design, run_design_report

    if out:
        output_folder(out)
    plan = plan_design(vehicle, parse_speed_range(speeds), stabiliser)   # bad input: exit 2
    out = str(output_folder(out or Path("results") / f"design_{plan.given.name}"))
    try:
        with progress_bar(plan.studies, quiet, "design report") as tick:
            report = run_design_report(plan, out, quick=quick, workers=workers, progress=tick)
    except KeyboardInterrupt:
        raise _interrupted(out) from None
    _summarise(report, out, quick, json_out)
