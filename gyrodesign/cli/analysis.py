"""gyrodesign modes and gyrodesign simulate: the linear and the non-linear look at a vehicle.

The library is imported inside each command (lazy on purpose: ``gyrodesign --help`` stays
under a second)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import typer
from rich.table import Table

from ..errors import ParameterError
from .app import app
from .options import checked, configured_vehicle, output_file, output_folder
from .terminal import console, print_json, safe


@app.command()
def modes(
    vehicle: str = typer.Option("reference", help="Shipped set name or vehicle TOML file."),
    stabiliser: str = typer.Option("none", help="none | fixed | free | passive | active"),
    schedule: str = typer.Option("table2", help="Active gains: table2 | dense | braking | a JSON file."),
    speeds: str = typer.Option("0.5:80:200", help="START:STOP:N in m/s."),
    accel: float = typer.Option(0.0, help="Longitudinal acceleration a_x in m/s^2 (braking < 0)."),
    set_: list[str] = typer.Option(None, "--set", help="FIELD=VALUE: a vehicle field in file "
                                   "units (repeatable), e.g. --set gyroscope.swing_stiffness=200"
                                   " (gyroscope.angular_momentum sets the spin speed)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
    plot: str = typer.Option(None, help="Write a root locus and mode properties to this PNG."),
    out: str = typer.Option(None, help="Write modes.csv, modes.json and modes.png here."),
    quiet: bool = typer.Option(False, help="No table: the result line only."),
) -> None:
    """Eigenvalues over speed: tracked, labelled modes and their critical speeds.

    With --stabiliser active the swing-torque loop is closed with a gain schedule.

    Example: gyrodesign modes --stabiliser active --schedule dense --accel -4 --json
    """
    import numpy as np

    from ..analysis import vehicle_modes
    from ..ranges import parse_range

    if plot:
        output_file(plot, "plot")
    if out:
        output_folder(out)
    grid = parse_range(speeds)
    checked("accel", accel, "m/s^2", -20.0, 20.0)
    configured, gains = configured_vehicle(vehicle, stabiliser, schedule, set_ or ())
    sweep = vehicle_modes(configured, grid, accel, schedule=gains)
    title = f"{configured.name}, stabiliser {stabiliser}, a_x = {accel:g} m/s^2"
    if plot:
        _plot_modes(sweep, plot, title)
    if out:
        from ..files import atomic_write_text

        atomic_write_text(Path(out) / "modes.csv", sweep.to_csv())
        atomic_write_text(Path(out) / "modes.json", sweep.to_json() + "\n")
        _plot_modes(sweep, str(Path(out) / "modes.png"), title)
    if json_out:
        sys.stdout.write(sweep.to_json() + "\n")
        return
    table = Table(title=safe(f"modes of {configured.name} (stabiliser: {stabiliser}, "
                             f"a_x = {accel:g} m/s^2)"))
    for col in ("mode", "frequency range (Hz)", "max real part (1/s)", "critical speeds (m/s)"):
        table.add_column(col)
    for mode in sweep.modes:
        hz = mode.frequency_hz
        crit = ", ".join(f"{c:.4f}" for c in mode.critical_speeds) or "none"
        # NaN where the track is the conjugate of another's eigenvalue (analysis.modes)
        table.add_row(safe(mode.label), f"{np.nanmin(hz):.2f} - {np.nanmax(hz):.2f}",
                      f"{np.nanmax(mode.eigenvalues.real):+.3f}", crit)
    if not quiet:
        console.print(table)
    stable = sweep.is_stable()
    console.print(safe(f"stable at {stable.sum()} of {stable.size} speeds "
                       f"({grid[0]:g} to {grid[-1]:g} m/s)"
                       + (f"; results in {out}/" if out else "")), highlight=False)


def _plot_modes(sweep, path: str, title: str) -> None:
    from .. import plots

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
    from ..simulation import RiderGains, simulate as run, tune_rider

    folder = output_folder(out)
    # finite here; the manoeuvre checks each value's range and says it
    options = dict(speed=checked("speed", speed, "m/s"), roll_deg=checked("roll", roll, "deg"),
                   deceleration=checked("deceleration", deceleration, "m/s^2"),
                   initial_roll_deg=checked("initial-roll", initial_roll, "deg"),
                   duration=checked("duration", duration, "s"))
    given = {k: v for k, v in options.items() if v is not None}
    if rider not in ("tuned", "none"):
        raise ParameterError(f"rider = {rider!r}: must be tuned or none")
    man = _manoeuvre(manoeuvre, given)
    configured, gains = configured_vehicle(vehicle, stabiliser, schedule)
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
    limits = {k: v for k, v in result.settings["actuator"].items() if v is not None}
    at_limits = result.time_at_limits()
    if limits:
        peaks += [f"{at_limits['torque']:.2f} s at the torque limit, {at_limits['rate']:.2f} s "
                  "at the rate limit (" + ", ".join(f"{k} = {v:g}" for k, v in limits.items())
                  + ")"]
    if json_out:
        peak = {"roll_deg": math.degrees(result.peak("roll")),
                "steer_torque_N_m": result.peak("steer_torque")}
        if "swing" in result.states:
            peak.update(swing_deg=math.degrees(result.peak("swing")),
                        swing_torque_N_m=result.peak("swing_torque"))
        print_json({"manoeuvre": man.name, "stop": result.stop.value,
                    "stopped_by": result.stopped_by,
                    "end_time_s": float(result.time[-1]), "peaks": peak,
                    "actuator": result.settings["actuator"], "time_at_limits_s": at_limits,
                    "rider": {"k_p": steer.proportional, "k_d": steer.derivative},
                    "out": str(folder)})
    elif not quiet:
        console.print(safe(f"{man.name}: rider k_p = {steer.proportional:.0f} N m/rad, "
                           f"k_d = {steer.derivative:.0f} N m s/rad")
                      + (" (tuned on the linear model)" if rider == "tuned" else " (hands off)"),
                      highlight=False)
    if not json_out:
        console.print(safe(f"{result.stopped_by} at {result.time[-1]:.2f} s; "
                           + "; ".join(peaks) + f"; results in {folder}/"), highlight=False)
    if not result.completed:
        raise typer.Exit(1)


def _manoeuvre(manoeuvre: str, given: dict):
    """The named manoeuvre with the options ``given`` in place of its defaults, or the
    manoeuvre file (which must give every value itself)."""
    import inspect

    from ..simulation import MANOEUVRES, resolve_manoeuvre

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
