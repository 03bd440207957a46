"""gyrodesign vehicle check | show | list.

The library is imported inside each command (lazy on purpose: ``gyrodesign --help`` stays
under a second)."""

from __future__ import annotations

import sys

import typer
from rich.table import Table

from .app import vehicle_app
from .options import output_file
from .terminal import console, print_json, safe, toml_safe


@vehicle_app.command("check")
def vehicle_check(
    file: str = typer.Argument(..., help="A vehicle TOML file or a shipped set name."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Validate a vehicle file and print its masses, centre of mass, trail and static loads.

    Example: gyrodesign vehicle check my_bike.toml
    """
    from ..vehicle import load_vehicle
    from ..analysis.summary import summarise

    vehicle = load_vehicle(file)
    summary = summarise(vehicle)
    if json_out:
        print_json({"valid": True, "vehicle": vehicle.name,
                    "summary": dict(summary.rows())})
        return
    table = Table(title=safe(f"{vehicle.name}: {vehicle.description}"), show_header=True)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for name, value in summary.rows():
        table.add_row(safe(name), safe(value))
    console.print(table)
    console.print(f"[green]valid[/]: {safe(file)}", highlight=False)


@vehicle_app.command("show")
def vehicle_show(
    name: str = typer.Argument("reference", help="A shipped set name or a TOML file."),
    out: str = typer.Option(None, help="Write the TOML to this file (atomically) instead."),
) -> None:
    """Print a vehicle parameter set as TOML (validated, SI units; angles in degrees, spin in rpm).

    Example: gyrodesign vehicle show reference --out my_bike.toml
    """
    from ..files import atomic_write_text
    from ..vehicle.io import dump_vehicle, parse_vehicle, vehicle_text

    if out:
        output_file(out)
    text = vehicle_text(name)
    vehicle = parse_vehicle(text, source=str(name))
    shown_text = toml_safe(dump_vehicle(vehicle, template=text))   # its comments kept
    if out:
        atomic_write_text(out, shown_text)
        console.print(safe(f"{vehicle.name} written to {out}"), highlight=False)
    else:
        sys.stdout.write(shown_text)


@vehicle_app.command("list")
def vehicle_list(
    json_out: bool = typer.Option(False, "--json", help="Print the list as JSON."),
) -> None:
    """List the shipped vehicle parameter sets.

    Example: gyrodesign vehicle list
    """
    from ..vehicle import load_vehicle, shipped_vehicles

    sets = {name: load_vehicle(name).description for name in shipped_vehicles()}
    if json_out:
        print_json(sets)
        return
    for name, description in sets.items():
        console.print(f"[bold]{safe(name)}[/]: {safe(description)}", highlight=False)
