"""The ``gyrodesign`` command line: parses, calls the library, prints with Rich.

Exit codes: 0 success, 1 a failed check or an infeasible/unsolved problem,
2 bad input (the message names the field, value, unit and allowed range) or an output path
that cannot be written, 3 an internal error (a bug: one line, the traceback with
``GYRODESIGN_DEBUG=1``).  Every error is one line on stderr starting ``error:``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import time
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table
from typer.core import TyperGroup

from . import __version__
from .errors import ParameterError
from .text import plain

try:   # the base of Click's errors: Typer's vendored Click's (recent Typer), or Click's own
    from typer import TyperException as _ClickError
except ImportError:   # pragma: no cover - older Typer on Click
    from click import ClickException as _ClickError


def _safe(text) -> str:
    """``text`` (a name, title or message from a file or the command line) as Rich markup
    that prints exactly as written: control characters removed (a raw ESC could set the
    window title or clear the screen), ``[...]`` escaped (``[/bold]`` would crash Rich,
    ``[link=...]`` would render a link)."""
    from rich.markup import escape

    return escape(plain(text))


def _toml_safe(text: str) -> str:
    """TOML text with the C1 control characters tomli_w writes raw (U+0080-U+009F: a terminal
    may take U+009B for CSI) as \\u escapes: the same string to a TOML reader, since they can
    only occur inside its basic strings."""
    return "".join(f"\\u{ord(ch):04x}" if 0x80 <= ord(ch) < 0xA0 else ch for ch in text)


def _error_line(message) -> None:
    """One line on stderr, ``error: <message>``: the form every failure of the CLI takes."""
    errors.print(f"[bold red]error:[/] {_safe(message)}", highlight=False)


def _internal_error(exc: BaseException) -> int:
    """A bug, not bad input: one line naming it (exit 3), or with GYRODESIGN_DEBUG=1 the
    traceback, so that genuine bugs surface without looking like the user's fault."""
    if os.environ.get("GYRODESIGN_DEBUG", "") not in ("", "0"):
        raise exc
    _error_line(f"internal error (a bug in gyrodesign, please report it): "
                f"{type(exc).__name__}: {exc} (GYRODESIGN_DEBUG=1 shows the traceback)")
    return 3


class _OneLineErrors(TyperGroup):
    """The root command: every bad input ends as one ``error:`` line and exit 2, whatever
    raised it: a ``ParameterError`` from the library (wherever in a command it is raised), an
    ``OSError`` (an output that cannot be written, a full disk) and Click's own usage errors
    (``--decay abc``, an unknown option: one line instead of Typer's usage box)."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            code = super().main(*args, standalone_mode=False, **kwargs)
        except _ClickError as exc:
            # no arguments: Typer has printed the help already (its own test, by class name)
            if type(exc).__name__ != "NoArgsIsHelpError":
                _error_line(exc.format_message())
            code = exc.exit_code
        except typer.Abort:
            _error_line("aborted")
            code = 1
        except ParameterError as exc:
            _error_line(exc)
            code = 2
        except OSError as exc:
            _error_line(_os_message(exc))
            code = 2
        except Exception as exc:   # noqa: BLE001 - a bug: see _internal_error
            code = _internal_error(exc)
        sys.exit(code if isinstance(code, int) else 0)


def _os_message(exc: OSError) -> str:
    """'<path>: <reason>' for an OSError (no errno number: it says nothing to a user)."""
    where = f"'{exc.filename}': " if exc.filename else ""
    return f"{where}{exc.strerror or exc}"


app = typer.Typer(add_completion=False, no_args_is_help=True, cls=_OneLineErrors,
                  pretty_exceptions_enable=False,
                  help="Design gyroscopic stabilisers for motorcycles (Lot & Fleming).")


def _version(value: bool) -> None:
    if value:
        console.print(f"gyrodesign {__version__}", highlight=False)
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    """Design gyroscopic stabilisers for motorcycles (Lot & Fleming)."""


vehicle_app = typer.Typer(no_args_is_help=True, help="Check, show and list vehicle parameter sets.")
app.add_typer(vehicle_app, name="vehicle")
study_app = typer.Typer(no_args_is_help=True, help="Run and list design studies (studies/*.toml).")
app.add_typer(study_app, name="study")
report_app = typer.Typer(no_args_is_help=True, help="Reproduce the paper into one report.")
app.add_typer(report_app, name="report")

# emoji off: a name with ":warning:" is text; user text goes through _safe before printing
console = Console(emoji=False)
errors = Console(stderr=True, soft_wrap=True, emoji=False)  # one line per error, however long


def _option(name: str, value, unit: str = "", low: float = -math.inf, high: float = math.inf,
            above: bool = False):
    """``value`` of option ``name`` if finite and within [low, high] (``above``: > low);
    ``ParameterError`` otherwise.  Click accepts "nan" and "inf" as floats and its ranges let
    NaN through, so every numeric option of every command comes here.  None (not given)
    passes."""
    from .validate import is_number, shown

    if value is None:
        return value
    if not (is_number(value) and (value > low if above else value >= low) and value <= high):
        unit = f" {unit}" if unit else ""
        bound = ("" if low == -math.inf else f" {'>' if above else '>='} {low:g}{unit}") \
            if high == math.inf else f" from {low:g} to {high:g}{unit}"
        raise ParameterError(f"--{name} = {shown(value)}{unit}: must be a finite number{bound}")
    return value


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _probe_writable(folder: Path, option: str, target: Path) -> None:
    """``ParameterError`` unless a file can be created in ``folder`` (tried, then removed:
    permission bits say nothing when running as root, nor about a read-only file system)."""
    import tempfile

    if not folder.is_dir():
        raise ParameterError(f"--{option} '{target}': '{folder}' is a file, not a folder")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".gyrodesign-probe-"):
            pass
    except OSError as exc:
        raise ParameterError(f"--{option} '{target}': cannot write in '{folder}': "
                             f"{exc.strerror or exc}") from None


def _output_folder(path, option: str = "out") -> Path:
    """``path`` as an output folder, checked before any computation: not an existing file,
    and it or its nearest existing ancestor a folder we can write in (the folder itself is
    made later, by the first write)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ParameterError(f"--{option} '{path}': is a file, not a folder")
    _probe_writable(_nearest_existing(path), option, path)
    return path


def _output_file(path, option: str = "out") -> Path:
    """``path`` as an output file, checked before any computation: not an existing folder,
    and its folder writable or creatable (see ``_output_folder``)."""
    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"--{option} '{path}': is a folder, not a file")
    _probe_writable(_nearest_existing(path.parent), option, path)
    return path


def _configure(vehicle: str, stabiliser: str, schedule: str):
    """The vehicle with its stabiliser, and the gain schedule when that is active."""
    from .stabilisers import with_stabiliser
    from .stabilisers.active import resolve_schedule
    from .vehicle import load_vehicle

    configured = with_stabiliser(load_vehicle(vehicle), stabiliser)
    gains = resolve_schedule(configured, schedule) if stabiliser == "active" else None
    return configured, gains


class _Silent:
    """What ``_status`` yields with --quiet: progress updates go nowhere."""

    def update(self, text: str) -> None:
        pass


class _Spinner:
    """What ``_status`` yields: a Rich spinner whose progress texts (from the library: they
    may hold names) are made safe like any other user text."""

    def __init__(self, status):
        self.status = status

    def update(self, text: str) -> None:
        self.status.update(_safe(text))


@contextlib.contextmanager
def _status(quiet: bool, text: str):
    """A Rich spinner showing ``text`` (``.update(text)`` shows progress), or with --quiet
    nothing."""
    if quiet:
        yield _Silent()
        return
    with console.status(_safe(text)) as status:
        yield _Spinner(status)


def _print_json(data) -> None:
    """The --json output: one JSON document on stdout (json escapes control characters)."""
    print(json.dumps(data, indent=1))


@vehicle_app.command("check")
def vehicle_check(
    file: str = typer.Argument(..., help="A vehicle TOML file or a shipped set name."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Validate a vehicle file and print its masses, centre of mass, trail and static loads.

    Example: gyrodesign vehicle check my_bike.toml
    """
    from .vehicle import load_vehicle
    from .analysis.summary import summarise

    vehicle = load_vehicle(file)
    summary = summarise(vehicle)
    if json_out:
        _print_json({"valid": True, "vehicle": vehicle.name,
                     "summary": dict(summary.rows())})
        return
    table = Table(title=_safe(f"{vehicle.name}: {vehicle.description}"), show_header=True)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for name, value in summary.rows():
        table.add_row(_safe(name), _safe(value))
    console.print(table)
    console.print(f"[green]valid[/]: {_safe(file)}", highlight=False)


@vehicle_app.command("show")
def vehicle_show(
    name: str = typer.Argument("reference", help="A shipped set name or a TOML file."),
    out: str = typer.Option(None, help="Write the TOML to this file (atomically) instead."),
) -> None:
    """Print a vehicle parameter set as TOML (validated, SI units; angles in degrees, spin in rpm).

    Example: gyrodesign vehicle show reference --out my_bike.toml
    """
    from .vehicle import dump_vehicle, load_vehicle

    if out:
        _output_file(out)
    vehicle = load_vehicle(name)
    if out:
        from .files import atomic_write_text

        atomic_write_text(out, _toml_safe(dump_vehicle(vehicle)))
        console.print(_safe(f"{vehicle.name} written to {out}"), highlight=False)
    else:
        sys.stdout.write(_toml_safe(dump_vehicle(vehicle)))


@vehicle_app.command("list")
def vehicle_list(
    json_out: bool = typer.Option(False, "--json", help="Print the list as JSON."),
) -> None:
    """List the shipped vehicle parameter sets.

    Example: gyrodesign vehicle list
    """
    from .vehicle import load_vehicle, shipped_vehicles

    sets = {name: load_vehicle(name).description for name in shipped_vehicles()}
    if json_out:
        _print_json(sets)
        return
    for name, description in sets.items():
        console.print(f"[bold]{_safe(name)}[/]: {_safe(description)}", highlight=False)


def _progress(total: int, quiet: bool, description: str):
    """A Rich progress bar on a terminal; silent with --quiet or when not a TTY.  The
    description and the names shown are escaped: a study's "[/bold]" is text, not markup."""
    from contextlib import nullcontext

    from rich.progress import Progress

    if quiet or not console.is_terminal:
        return nullcontext(lambda name: None)

    class _Bar:
        def __enter__(self):
            self.progress = Progress(console=console, transient=True)
            self.progress.start()
            self.task = self.progress.add_task(_safe(description), total=total)
            return lambda name: self.progress.update(
                self.task, advance=1, description=_safe(f"{description}: {name}"))

        def __exit__(self, *exc):
            self.progress.stop()

    return _Bar()


@study_app.command("run")
def study_run(
    file: str = typer.Argument(..., help="A study TOML file (see studies/)."),
    out: str = typer.Option(None, help="Output folder (default results/<study name>)."),
    quick: bool = typer.Option(False, help="Reduced resolution (for CI); same methods."),
    quiet: bool = typer.Option(False, help="No progress bar."),
    set_: list[str] = typer.Option(None, "--set", help="KEY=VALUE: a setting in place of the "
                                   "file's (repeatable), e.g. --set solver=SCS."),
    vehicle: str = typer.Option(None, help="Shipped set name or vehicle TOML file in place of "
                                "the study's base vehicle."),
    json_out: bool = typer.Option(False, "--json", help="Print the claims as JSON."),
) -> None:
    """Run a study: data (CSV/JSON), figures (PNG) and summary.md with each claim met or not.

    Exit code 1 when a claim is not met (the files are written all the same).

    Example: gyrodesign study run studies/fig05a_fixed_gyroscope.toml --out results/fig5a
    """
    from .studies import load_study, run_study
    from .studies.kinds import progress_steps
    from .studies.spec import parse_setting

    out_dir = _output_folder(out) if out else None   # the default needs the study's name
    spec = load_study(file, dict(parse_setting(text) for text in set_ or []), vehicle)
    out_dir = out_dir or _output_folder(Path("results") / spec.name)
    with _progress(progress_steps(spec), quiet, spec.name) as tick:
        result = run_study(spec, out_dir, quick=quick, progress=tick)
    if json_out:
        _print_json({"study": spec.name, "out": str(out_dir), "all_met": result.all_met,
                     "checks": [c.__dict__ for c in result.checks]})
        if not result.all_met:
            raise typer.Exit(1)
        return
    table = Table(title=_safe(spec.title))
    for col in ("claim", "paper", "ours", "met"):
        table.add_column(col)
    for c in result.checks:
        table.add_row(_safe(c.claim), _safe(c.paper), _safe(c.ours),
                      "[green]met[/]" if c.met else "[red]not met[/]")
    if not quiet:
        console.print(table)
    met = sum(c.met for c in result.checks)
    console.print(_safe(f"{spec.name}: {met} of {len(result.checks)} claims met; "
                        f"results in {out_dir}/ (summary.md)"), highlight=False)
    if not result.all_met:
        raise typer.Exit(1)


@study_app.command("list")
def study_list(
    folder: str = typer.Option(None, help="Folder of studies (default: ./studies)."),
    json_out: bool = typer.Option(False, "--json", help="Print the list as JSON."),
) -> None:
    """List the studies with one line each.

    Example: gyrodesign study list
    """
    from .studies import load_study, shipped_studies_dir

    base = Path(folder) if folder else shipped_studies_dir()
    if not base.is_dir():
        raise ParameterError(f"folder = '{base}': no such folder of studies (run from the "
                             "repository root, or give --folder)")
    listed = []
    for path in sorted(base.glob("*.toml")):
        try:
            spec = load_study(path, design=False)
            listed.append({"file": path.name, "title": spec.title, "figure": spec.figure,
                           "kind": spec.kind, "claims": len(spec.checks), "error": None})
        except ParameterError as exc:
            listed.append({"file": path.name, "title": None, "error": str(exc)})
    if json_out:
        _print_json(listed)
        return
    for item in listed:
        text = (_safe(item["title"]) if item["error"] is None
                else f"[red]invalid[/]: {_safe(item['error'])}")
        console.print(f"[bold]{_safe(item['file'])}[/]: {text}", highlight=False)


@report_app.command("paper")
def report_paper(
    out: str = typer.Option("results/report", help="Output folder: index.html, report.md, "
                            "studies/<name>/."),
    quick: bool = typer.Option(False, help="Reduced resolution (for CI); same methods."),
    quiet: bool = typer.Option(False, help="No progress bar."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    workers: int = typer.Option(2, min=1, max=16, help="Studies run at once (processes)."),
    only: list[str] = typer.Option(None, "--only", help="Run only this study (repeatable)."),
    folder: str = typer.Option(None, help="Folder of studies (default: ./studies)."),
    vehicle: str = typer.Option(None, help="Shipped set name or vehicle TOML file in place of "
                                "every study's base vehicle (default: each study's own)."),
    compare: str = typer.Option(None, help="Also run the paper's figure studies on this "
                                "vehicle (shipped set or TOML file) and show its claims beside; "
                                "'none' for one reading (default: paper_calibrated, none with "
                                "--vehicle)."),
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
    from .report import COMPARE_DEFAULT, paper_studies, run_report, study_paths
    from .studies.claims import PaperClaims, claims_path, load_claims

    _output_folder(out)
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
        with _progress(len(paths) + len(twice), quiet, "report") as tick:
            report = run_report(out, paths, quick=quick, workers=workers, progress=tick,
                                vehicle=vehicle, compare=compare, claims=claims)
    except KeyboardInterrupt:  # SIGTERM ends as SystemExit(143) from run_report
        errors.print(_safe(f"interrupted: {out} is incomplete (marked by its INCOMPLETE file)"),
                     highlight=False)
        raise typer.Exit(130) from None
    compared = [o for o in report.compared.values()]
    if json_out:
        _print_json({"out": out, "studies": len(report.outcomes), "claims": report.claims,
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
        errors.print(_safe(f"error: study {o.name} on {o.vehicle}: {o.error}"), highlight=False)
    line = (f"report: {len(report.outcomes)} studies, {report.met} of {report.claims} claims "
            "met" + (f", {len(report.failed)} failed" if report.failed else ""))
    if compared:
        line += (f"; on {report.compare}, {sum(o.met for o in compared)} of "
                 f"{sum(len(o.checks) for o in compared)}")
    console.print(_safe(f"{line}; {report.seconds:.0f} s; open {out}/index.html"),
                  highlight=False)
    if report.failed:
        raise typer.Exit(1)


@app.command()
def modes(
    vehicle: str = typer.Option("reference", help="Shipped set name or vehicle TOML file."),
    stabiliser: str = typer.Option("none", help="none | fixed | free | passive | active"),
    schedule: str = typer.Option("table2", help="Active gains: table2 | dense | braking | a JSON file."),
    speeds: str = typer.Option("0.5:80:200", help="START:STOP:N in m/s."),
    accel: float = typer.Option(0.0, help="Longitudinal acceleration a_x in m/s^2 (braking < 0)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
    plot: str = typer.Option(None, help="Write a root locus and mode properties to this PNG."),
    out: str = typer.Option(None, help="Write modes.csv, modes.json and modes.png here."),
    quiet: bool = typer.Option(False, help="No table: the result line only."),
) -> None:
    """Eigenvalues over speed: tracked, labelled modes and their critical speeds.

    With --stabiliser active the swing-torque loop is closed with a gain schedule.

    Example: gyrodesign modes --stabiliser active --schedule dense --accel -4 --json
    """
    from .analysis import vehicle_modes
    from .ranges import parse_range

    if plot:
        _output_file(plot, "plot")
    if out:
        _output_folder(out)
    grid = parse_range(speeds)
    _option("accel", accel, "m/s^2", -20.0, 20.0)
    configured, gains = _configure(vehicle, stabiliser, schedule)
    sweep = vehicle_modes(configured, grid, accel, schedule=gains)
    title = f"{configured.name}, stabiliser {stabiliser}, a_x = {accel:g} m/s^2"
    if plot:
        _plot_modes(sweep, plot, title)
    if out:
        from .files import atomic_write_text

        atomic_write_text(Path(out) / "modes.csv", sweep.to_csv())
        atomic_write_text(Path(out) / "modes.json", sweep.to_json() + "\n")
        _plot_modes(sweep, str(Path(out) / "modes.png"), title)
    if json_out:
        sys.stdout.write(sweep.to_json() + "\n")
        return
    table = Table(title=_safe(f"modes of {configured.name} (stabiliser: {stabiliser}, "
                              f"a_x = {accel:g} m/s^2)"))
    for col in ("mode", "frequency range (Hz)", "max real part (1/s)", "critical speeds (m/s)"):
        table.add_column(col)
    for mode in sweep.modes:
        hz = mode.frequency_hz
        crit = ", ".join(f"{c:.4f}" for c in mode.critical_speeds) or "none"
        table.add_row(_safe(mode.label), f"{hz.min():.2f} - {hz.max():.2f}",
                      f"{mode.eigenvalues.real.max():+.3f}", crit)
    if not quiet:
        console.print(table)
    stable = sweep.is_stable()
    console.print(_safe(f"stable at {stable.sum()} of {stable.size} speeds "
                        f"({grid[0]:g} to {grid[-1]:g} m/s)"
                        + (f"; results in {out}/" if out else "")), highlight=False)


def _plot_modes(sweep, path: str, title: str) -> None:
    from . import plots

    fig, axes = plots.new_axes(2, 2, size=(6.4, 4.2))
    plots.root_locus(sweep, ax=axes[0, 0])
    axes[1, 1].axis("off")
    plots.mode_properties(sweep, axes=[axes[0, 1], axes[1, 0], axes[1, 1]])
    axes[1, 1].axis("on")
    plots.save_figure(fig, path, title)


@app.command()
def simulate(
    manoeuvre: str = typer.Option("cornering", help="cornering | braking | standstill_recovery | "
                                                    "a manoeuvre TOML file."),
    vehicle: str = typer.Option("reference", help="Shipped set name or vehicle TOML file."),
    stabiliser: str = typer.Option("passive", help="none | fixed | free | passive | active"),
    schedule: str = typer.Option("table2", help="Active gains: table2 | dense | braking | a JSON file."),
    speed: float = typer.Option(None, help="Initial speed, m/s (default: the manoeuvre's)."),
    roll: float = typer.Option(None, help="Cornering roll target, deg."),
    deceleration: float = typer.Option(None, help="Braking deceleration, m/s^2."),
    initial_roll: float = typer.Option(None, help="Initial roll (braking, recovery), deg."),
    duration: float = typer.Option(None, help="Simulated time, s (cornering, recovery)."),
    rider: str = typer.Option("tuned", help="tuned (PD steer torque on the roll target, tuned "
                                            "at the initial speed) | none (hands off)."),
    out: str = typer.Option("results/simulation", help="Output folder."),
    quiet: bool = typer.Option(False, help="Print only the result line."),
    json_out: bool = typer.Option(False, "--json", help="Print the result as JSON."),
) -> None:
    """Simulate a manoeuvre on the non-linear model and write its results.

    Writes simulation.csv (every state, input and output) and simulation.png; exits 1 when an
    event (fall, swing stop, tyre saturation) stopped the run.  Options override the named
    manoeuvre's defaults (a file gives every value itself).

    Example: gyrodesign simulate --manoeuvre braking --stabiliser active --schedule braking --rider none
    """
    from .simulation import RiderGains, simulate as run, tune_rider

    folder = _output_folder(out)
    # finite here; the manoeuvre checks each value's range and says it
    options = dict(speed=_option("speed", speed, "m/s"), roll_deg=_option("roll", roll, "deg"),
                   deceleration=_option("deceleration", deceleration, "m/s^2"),
                   initial_roll_deg=_option("initial-roll", initial_roll, "deg"),
                   duration=_option("duration", duration, "s"))
    given = {k: v for k, v in options.items() if v is not None}
    if rider not in ("tuned", "none"):
        raise ParameterError(f"rider = {rider!r}: must be tuned or none")
    man = _manoeuvre(manoeuvre, given)
    configured, gains = _configure(vehicle, stabiliser, schedule)
    steer = (tune_rider(configured, max(man.speed, 0.5), gains) if rider == "tuned"
             else RiderGains(0.0, 0.0, float("nan")))
    result = run(configured, man, steer, gains)
    result.save_csv(folder / "simulation.csv")
    result.plot(folder / "simulation.png", f"{configured.name}: {man.name}")
    peaks = [f"peak roll {math.degrees(result.peak('roll')):.1f} deg",
             f"peak steer torque {result.peak('steer_torque'):.1f} N m"]
    if "swing" in result.states:
        peaks += [f"peak swing {math.degrees(result.peak('swing')):.1f} deg",
                  f"peak swing torque {result.peak('swing_torque'):.1f} N m"]
    if json_out:
        peak = {"roll_deg": math.degrees(result.peak("roll")),
                "steer_torque_N_m": result.peak("steer_torque")}
        if "swing" in result.states:
            peak.update(swing_deg=math.degrees(result.peak("swing")),
                        swing_torque_N_m=result.peak("swing_torque"))
        _print_json({"manoeuvre": man.name, "stopped_by": result.stopped_by,
                     "end_time_s": float(result.time[-1]), "peaks": peak,
                     "rider": {"k_p": steer.proportional, "k_d": steer.derivative},
                     "out": str(folder)})
    elif not quiet:
        console.print(_safe(f"{man.name}: rider k_p = {steer.proportional:.0f} N m/rad, "
                            f"k_d = {steer.derivative:.0f} N m s/rad")
                      + (" (tuned on the linear model)" if rider == "tuned" else " (hands off)"),
                      highlight=False)
    if not json_out:
        console.print(_safe(f"{result.stopped_by} at {result.time[-1]:.2f} s; "
                            + "; ".join(peaks) + f"; results in {folder}/"), highlight=False)
    if result.stopped_by != "completed":
        raise typer.Exit(1)


def _manoeuvre(manoeuvre: str, given: dict):
    """The named manoeuvre with the options ``given`` in place of its defaults, or the
    manoeuvre file (which must give every value itself)."""
    import inspect

    from .simulation import MANOEUVRES, resolve_manoeuvre

    if manoeuvre in MANOEUVRES:
        allowed = inspect.signature(MANOEUVRES[manoeuvre]).parameters
        extra = sorted(set(given) - set(allowed))
        if extra:
            raise ParameterError(f"--{extra[0].replace('_deg', '').replace('_', '-')}: not an "
                                 f"option of the {manoeuvre} manoeuvre (it takes: "
                                 f"{', '.join(allowed)})")
        return MANOEUVRES[manoeuvre](**given)
    if given:
        raise ParameterError(f"manoeuvre file '{manoeuvre}': give every value in the file, "
                             f"not as options ({', '.join(given)})")
    return resolve_manoeuvre(manoeuvre)


@app.command()
def certify(
    vehicle: str = typer.Option("reference", help="Shipped set name or vehicle TOML file."),
    schedule: str = typer.Option("table2", help="Gains: table2 | dense | braking | a JSON file."),
    gyro: str = typer.Option(None, help="single | twin (default: the vehicle file's layout)."),
    speeds: str = typer.Option("0.5:80", help="Speed interval LOW:HIGH, m/s."),
    accel: str = typer.Option("0", help="Acceleration interval LOW:HIGH, m/s^2 (u' = a_x)."),
    form: str = typer.Option(None, help="parameter-dependent (P(u), rate bounded by --accel; "
                             "the default) | quadratic."),
    pieces: int = typer.Option(None, help="Cells per interval between set-points (default: "
                               "certify_schedule's, 4)."),
    refine: int = typer.Option(None, help="Rounds of splitting failed cells and trying again "
                               "(default none)."),
    decay: float = typer.Option(None, help="Guaranteed decay rate to prove, 1/s (default 0)."),
    jerk: float = typer.Option(None, help="Jerk bound |a_x'| <= JERK, m/s^3: P may then "
                                           "depend on a_x (needs an --accel interval)."),
    accel_pieces: int = typer.Option(None, min=1, max=16, help="Cells across the --accel "
                                     "interval (with --jerk; default 1)."),
    solver: str = typer.Option(None, help="CLARABEL (default) | SCS."),
    polish: bool = typer.Option(False, help="After the proof, solve for the least-conditioned "
                                "P (min kappa): slower, a better conditioned certificate."),
    out: str = typer.Option(None, help="Write the certificate here (JSON)."),
    json_out: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    quiet: bool = typer.Option(False, help="No progress display and no table: the result line."),
) -> None:
    """Prove (or fail to prove) that a gain schedule stabilises the active motorcycle over a
    speed/acceleration region, with a Lyapunov certificate re-checked by numpy.

    Exit 0 when the whole region is proved, 1 when not, 2 on bad input.

    Example: gyrodesign certify --schedule table2 --speeds 20:60 --accel -0.5:0 --out cert.json
    """
    import dataclasses
    from .ranges import parse_interval
    from .robust.certificate import certify_schedule
    from .stabilisers.active import active_vehicle, resolve_schedule
    from .vehicle import load_vehicle

    if out:
        _output_file(out)
    _option("decay", decay, "1/s", 0.0)
    _option("jerk", jerk, "m/s^3", 0.0, above=True)
    base = load_vehicle(vehicle)
    if gyro is not None:
        if gyro not in ("single", "twin") or base.gyroscope is None:
            raise ParameterError(f"gyro = {gyro!r}: must be single or twin (on a vehicle "
                                 "with a [gyroscope] table)")
        base = dataclasses.replace(base, gyroscope=dataclasses.replace(base.gyroscope,
                                                                       layout=gyro))
    active = active_vehicle(base)
    gains = resolve_schedule(active, schedule)
    u_range = parse_interval(speeds, "speeds", "m/s", 0.0, 200.0)
    if u_range[0] <= 0 or u_range[0] == u_range[1]:
        raise ParameterError(f"speeds = {speeds!r}: need 0 < LOW < HIGH m/s")
    a_range = parse_interval(accel, "accel", "m/s^2", -20.0, 20.0)
    if solver is not None and solver.upper() not in ("CLARABEL", "SCS"):
        raise ParameterError(f"solver = {solver!r}: must be CLARABEL or SCS")
    # what is not given takes certify_schedule's own default (one place for each)
    given = {k: v for k, v in dict(form=form, pieces=pieces, decay=decay, refine=refine,
                                   accel_pieces=accel_pieces,
                                   solver=solver and solver.upper()).items() if v is not None}
    with _status(quiet, "solving the Lyapunov LMIs") as status:
        cert = certify_schedule(base, gains, u_range, a_range, jerk=jerk, polish=polish,
                                progress=status.update, **given)
    if out:
        cert.save(out)
    r = cert.result
    if json_out:
        _print_json({"proved": cert.proved, "statement": cert.statement(),
                     "segments": cert.segments(), "solver_status": r.status,
                     "formulation": r.formulation,
                     "solve_time_s": r.solve_time_s, "variables": r.variables,
                     "lmi_blocks": r.blocks})
    else:
        table = Table(title=_safe(f"{base.name}: {gains.source}"))
        for col in ("speeds (m/s)", "verdict", "margin"):
            table.add_column(col)
        for seg in cert.segments():
            verdict = "proved" if seg["proved"] else ("fails alone" if seg["fails_alone"]
                                                      else "not proved")
            margin = "" if seg["margin"] is None else f"{seg['margin']:.3g}"
            table.add_row(f"{seg['speeds'][0]:g}-{seg['speeds'][1]:g}", verdict, margin)
        if not quiet:
            console.print(table)
        console.print(_safe(f"{cert.statement()}; {r.variables} variables, {r.blocks} LMI "
                            f"blocks, {r.solver} ({r.formulation}) {r.solve_time_s:.1f} s"
                            + (f"; written to {out}" if out else "")), highlight=False)
    if not cert.proved:
        raise typer.Exit(1)


@app.command()
def verify(
    certificate: str = typer.Argument(..., help="A certificate JSON file from gyrodesign certify."),
    vehicle: str = typer.Option(None, help="Shipped set name or vehicle TOML file: confirm the "
                                "certificate is this vehicle's (the differing fields named)."),
    json_out: bool = typer.Option(False, "--json", help="Print the verdict as JSON."),
) -> None:
    """Re-check a certificate, trusting nothing in it that can be recomputed: its terms, that
    its cells tile its region, its vehicle (parameters, digest, the LPV matrices rebuilt from
    them) and every inequality with numpy alone (no solver). Exit 0 only if all hold.

    Example: gyrodesign verify cert.json --vehicle reference
    """
    from .robust.verification import verify_file

    report = verify_file(certificate, vehicle)
    if json_out:
        _print_json({"certificate": certificate, **report.to_dict()})
    else:
        console.print(_safe(report.summary()), highlight=False, soft_wrap=True)
    if not report.valid:
        raise typer.Exit(1)


@app.command()
def synthesise(
    problem: str = typer.Argument(..., help="A synthesis problem file (problems/*.toml)."),
    out: str = typer.Option("results/synthesis", help="Output folder."),
    json_out: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    vehicle: str = typer.Option(None, help="Shipped set name or vehicle TOML file in place of "
                                "the problem's vehicle (its overrides still applied)."),
    quiet: bool = typer.Option(False, help="No progress display."),
) -> None:
    """Synthesise scheduled swing-torque gains by LMIs (region, limits from the problem file),
    then certify them on the full model; writes schedule.json and certificate.json.

    Exit 0 when the gains are found and certified, 1 when not (an infeasible synthesis names
    the limit that binds), 2 on bad input.

    Example: gyrodesign synthesise problems/synthesis_limits.toml --out results/synthesis
    """
    from .robust.certificate import certify_schedule
    from .problems.synthesis import load_problem
    from .robust.synthesis import synthesise as run

    folder = _output_folder(out)
    spec = load_problem(problem, vehicle)
    if spec.kind != "synthesis":
        raise ParameterError(f"{problem}: kind = {spec.kind!r}: synthesise runs "
                             "kind = 'synthesis' (an lmi_sizing runs with gyrodesign solve)")
    with _status(quiet, "synthesising (LMIs on the design model)") as status:
        syn = run(spec.vehicle, spec.speeds, spec.accelerations, nodes=spec.nodes,
                  decay=spec.decay, limits=spec.limits, feasibility=not spec.smallest_gains,
                  diagnose=True)
        cert = None
        if syn.feasible:
            syn.schedule.save(folder / "schedule.json")
            status.update("certifying the gains on the full model")
            cert = certify_schedule(spec.vehicle, syn.schedule, spec.speeds, spec.accelerations,
                                    pieces=spec.pieces, decay=spec.decay, refine=1)
            cert.save(folder / "certificate.json")
    ok = cert is not None and cert.proved
    lim = spec.limits
    summary = {"feasible": syn.feasible, "synthesis_status": syn.status,
               "verdict": syn.verdict, "binding": syn.binding,
               "relaxations": list(syn.relaxations), "diagnosis_time_s": syn.diagnosis_time_s,
               "synthesis_check": list(syn.notes) or "every inequality re-checks",
               "solve_time_s": syn.solve_time_s, "variables": syn.variables,
               "lmi_blocks": syn.blocks, "certified": ok,
               "certificate": None if cert is None else cert.statement(),
               "limits": {"swing_angle_deg": None if lim.swing_angle is None
                          else math.degrees(lim.swing_angle),
                          "swing_torque_N_m": lim.swing_torque,
                          "initial_roll_deg": math.degrees(lim.initial_roll),
                          "disturbance": lim.disturbance,
                          "disturbance_to_swing_rad_per_N_m_s05": lim.disturbance_to_swing}}
    if json_out:
        _print_json(summary)
    else:
        console.print(_safe(f"{spec.title}: synthesis {syn.status} ({syn.variables} "
                            f"variables, {syn.blocks} LMI blocks, {syn.solve_time_s:.1f} s)"
                            + (f"; re-check failed: {'; '.join(syn.notes)}" if syn.notes
                               else "")), highlight=False)
        if not syn.feasible:
            console.print(_safe(f"  {syn.verdict} (diagnosis {syn.diagnosis_time_s:.1f} s)"),
                          highlight=False)
        if cert is not None:
            console.print(_safe(f"{cert.statement()}; files in {folder}/"), highlight=False)
    if not ok:
        raise typer.Exit(1)


@app.command()
def solve(
    problem: str = typer.Argument(..., help="An optimal-control problem file (problems/*.toml)."),
    out: str = typer.Option(None, help="Output folder (default results/<problem name>)."),
    method: str = typer.Option(None, help="Transcription: collocation or multiple_shooting (overrides the file)."),
    intervals: int = typer.Option(None, help="Mesh intervals (overrides the file)."),
    json_out: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress display."),
    vehicle: str = typer.Option(None, help="Shipped set name or vehicle TOML file in place of "
                                "the problem's vehicle (its overrides still applied)."),
) -> None:
    """Solve a trajectory-optimisation or sizing problem on the non-linear model (IPOPT), then
    re-simulate the optimum and check the eq. (7) impulse bound; writes result.json,
    trajectory.csv and trajectory.png.

    Exit 0 when solved and every check holds, 1 when infeasible or not converged (the message
    names the binding limits) or a check fails, 2 on bad input.

    Example: gyrodesign solve problems/standstill_recovery.toml --json
    """
    from .files import read_toml
    from .problems.ocp import load_problem, run_problem

    folder = _output_folder(out or Path("results") / Path(problem).stem)
    _option("intervals", intervals, "", 1.0)
    kind = read_toml(problem, "problem").get("kind")
    if kind == "calibration":
        raise ParameterError(f"{problem}: kind = 'calibration': it runs with gyrodesign "
                             "calibrate")
    if kind == "lmi_sizing":
        if method is not None or intervals is not None:
            raise ParameterError(f"--{'method' if method is not None else 'intervals'}: not an "
                                 "option of an lmi_sizing problem (it has no transcription)")
        return _solve_lmi_sizing(problem, folder, json_out, quiet, vehicle)
    spec = load_problem(problem, method=method, intervals=intervals, base_vehicle=vehicle)
    with _status(quiet, f"solving {spec.path.name} ({spec.transcription.name})"):
        result = run_problem(spec)
    result.save(folder)
    if json_out:
        summary = {"status": result.status, "success": result.success,
                   "message": result.message, "objective": result.objective,
                   "max_violation": result.max_violation, "solve_time_s": result.solve_time_s,
                   "iterations": result.iterations, "binding": result.binding,
                   "design": result.design, "checks": result.to_dict()["checks"]}
        if "angular_momentum" in result.design:
            summary["angular_momentum"] = result.design["angular_momentum"]
        for key in ("impulse_bound", "minimum_time"):
            if key in result.checks:
                summary[key] = result.checks[key]
        _print_json(summary)
    else:
        console.print(_safe(f"{spec.title}: {result.message}; objective "
                            f"{result.objective:.6g}, {result.solve_time_s:.1f} s; files in "
                            f"{folder}/"), highlight=False)
        checks = result.checks
        if "replay" in checks:
            r = checks["replay"]
            console.print(_safe(f"  re-simulated (CVODES, interval by interval): roll and "
                                f"swing within {r['slow_state_defect']:.2g} of scale (bound "
                                f"{r['bound']:g}: {'holds' if r['holds'] else 'EXCEEDED'}); "
                                f"largest defect {r['interval_defect']:.3g} "
                                f"({r['worst_state']} at {r['worst_time_s']:g} s)"),
                          highlight=False)
        if "impulse_bound" in checks:
            b = checks["impulse_bound"]
            console.print(f"  eq. (7): roll impulse needed {b['needed_N_m_s']:.1f} N m s, "
                          f"available I_g Omega sin(sigma_max) {b['capacity_N_m_s']:.1f} N m s: "
                          + ("holds" if b["holds"] else "VIOLATED"), highlight=False)
        if "minimum_time" in checks:
            b = checks["minimum_time"]
            console.print(f"  minimum time between {b['lower_s']:.4g} and {b['upper_s']:.4g} s "
                          f"({len(b['trials'])} fixed-horizon solves)", highlight=False)
        for name, value in result.design.items():
            unit = "N m s" if name == "angular_momentum" else "deg"
            shown = value if name == "angular_momentum" else math.degrees(value)
            console.print(_safe(f"  {name} = {shown:.4g} {unit}"), highlight=False)
    # a solved problem whose re-simulation or eq. (7) check fails is a failed check too
    if not result.success or any(c.get("holds") is False for c in result.checks.values()):
        raise typer.Exit(1)


def _solve_lmi_sizing(problem: str, folder: Path, json_out: bool, quiet: bool,
                      vehicle=None) -> None:
    """``gyrodesign solve`` for kind = "lmi_sizing": bisection over robust syntheses."""
    from .files import atomic_write_text
    from .robust.lmi_sizing import minimum_momentum_lmi
    from .optimal.sizing import impulse_capacity
    from .problems.synthesis import load_problem

    spec = load_problem(problem, vehicle)
    start = time.perf_counter()
    with _status(quiet, "bisecting I_g Omega (one LMI synthesis per trial)") as status:
        def progress(H, ok):
            status.update(f"I_g Omega = {H:.2f} N m s: {'feasible' if ok else 'infeasible'}")
        result = minimum_momentum_lmi(spec.vehicle, spec.speeds, spec.accelerations, spec.limits,
                                      bounds=spec.momentum_bounds, tolerance=spec.tolerance,
                                      nodes=spec.nodes, decay=spec.decay, passive=spec.passive,
                                      progress=progress)
    elapsed = time.perf_counter() - start
    H, sigma = result.angular_momentum, spec.limits.swing_angle
    summary = {
        "status": "solved" if result.found else "infeasible in the interval",
        "success": result.found, "objective": H, "angular_momentum": H,
        "infeasible_below": result.infeasible_below, "tolerance": result.tolerance,
        "not_feasible_above": list(result.not_feasible_above),
        **({"swing_stiffness": result.spring[0], "swing_damping": result.spring[1]}
           if result.spring else {}),
        "max_violation": None, "verified": result.found,
        "solve_time_s": elapsed,
        "trials": [{"angular_momentum": h, "feasible": ok, "solver": st}
                   for h, ok, st in result.trials],
        "impulse_bound": {
            "capacity_N_m_s": (impulse_capacity(H, sigma) if result.found and sigma else None),
            "statement": "eq. (7) bounds a trajectory's roll impulse; the LMI sizing has no "
                         "single trajectory, so only the capacity I_g Omega sin(sigma_max) "
                         "is reported"},
    }
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "result.json", json.dumps(summary, indent=1) + "\n")
    if result.found:
        result.synthesis.schedule.save(folder / "schedule.json")
    if json_out:
        _print_json(summary)
    elif result.found:
        spring = (f" with k_s = {result.spring[0]:.4g} N m/rad, c_s = {result.spring[1]:.4g} "
                  "N m s/rad" if result.spring else "")
        console.print(_safe(f"{spec.title}: minimum I_g Omega {H:.2f} N m s{spring} "
                            f"(verified; {result.infeasible_below:.2f} N m s is not), "
                            f"{len(result.trials)} trials, {elapsed:.1f} s; files in "
                            f"{folder}/"), highlight=False)
        if result.not_feasible_above:
            console.print("  but no verified gains at the larger "
                          + ", ".join(f"{h:.4g}" for h in result.not_feasible_above)
                          + " N m s (feasibility is not monotone here)", highlight=False)
    else:
        console.print(_safe(f"{spec.title}: no feasible I_g Omega up to "
                            f"{spec.momentum_bounds[1]:g} N m s"), highlight=False)
    if not result.found:
        raise typer.Exit(1)


@app.command()
def calibrate(
    file: str = typer.Argument(..., help="A calibration file: fields to fit, modal targets."),
    out: str = typer.Option(None, help="Output folder (default results/<file name>)."),
    vehicle: str = typer.Option(None, help="Shipped set name or vehicle TOML file in place of "
                                "the file's vehicle (its overrides still applied)."),
    json_out: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    quiet: bool = typer.Option(False, help="No progress display."),
) -> None:
    """Fit vehicle fields to modal targets (critical speeds, frequencies, damping, stability
    over speed) with exact sensitivities; report what the targets do not determine; write
    vehicle.toml (the fitted vehicle, its header recording the fit), calibration.json and
    calibration.png.

    Exit 0 when every target is met, 1 when not (the targets and by how much), 2 on bad input.

    Example: gyrodesign calibrate my_track_tests.toml --out results/calibrated
    """
    from .problems.calibration import load_calibration, run_calibration, summary, unmet

    spec = load_calibration(file, vehicle)
    folder = _output_folder(out or f"results/{Path(file).stem}")
    import shlex

    # the command that reproduces the fit (recorded in vehicle.toml's header)
    command = shlex.join(["gyrodesign", "calibrate", file, "--out", str(folder),
                          *(["--vehicle", vehicle] if vehicle else [])])
    with _status(quiet, f"calibrating {len(spec.fields)} fields to {len(spec.targets)} "
                        "targets") as status:
        fit = run_calibration(spec, folder, command, progress=status.update)
    missed = unmet(fit)
    if json_out:
        _print_json(summary(spec, fit))
    else:
        console.print(_safe(f"{spec.title}: {sum(fit.met)} of {len(fit.met)} targets met, "
                            f"{fit.evaluations} evaluations, {fit.seconds:.1f} s; files in "
                            f"{folder}/"), highlight=False, soft_wrap=True)
        for f, a, b, iv in zip(fit.fields, fit.start, fit.values, fit.intervals):
            span = "not determined" if iv is None else f"[{iv[0]:.4g}, {iv[1]:.4g}]"
            console.print(_safe(f"  {f.name}: {a:.4g} -> {b:.4g} ({span})"), highlight=False)
        for direction in fit.undetermined:
            console.print(_safe("  undetermined: " + ", ".join(
                f"{c:+.3f} {n}" for n, c in direction.items())), highlight=False)
        for line in missed:
            console.print(_safe(f"  not met: {line}"), highlight=False)
    if missed:
        raise typer.Exit(1)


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
    from .bench import hardware_line, run_benchmarks

    rows = run_benchmarks(speeds=speeds, repeats=repeats)
    if json_out:
        _print_json({"hardware": hardware_line(),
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


def main() -> None:  # pragma: no cover - console entry point
    app()
