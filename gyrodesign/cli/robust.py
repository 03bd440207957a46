"""gyrodesign certify | verify | synthesise: Lyapunov certificates of gain schedules.

The library is imported inside each command (lazy on purpose: ``gyrodesign --help`` stays
under a second)."""

from __future__ import annotations

import typer
from rich.table import Table

from ..errors import ParameterError
from .app import app
from .options import checked, output_file, output_folder
from .terminal import console, print_json, safe, spinner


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
    from ..ranges import parse_interval
    from ..robust.certificate import certify_schedule
    from ..robust.region import Region
    from ..stabilisers.active import active_vehicle, resolve_schedule
    from ..vehicle import load_vehicle

    if out:
        output_file(out)
    checked("decay", decay, "1/s", 0.0)
    checked("jerk", jerk, "m/s^3", 0.0, above=True)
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
    region = Region(u_range, a_range, jerk)
    if solver is not None and solver.upper() not in ("CLARABEL", "SCS"):
        raise ParameterError(f"solver = {solver!r}: must be CLARABEL or SCS")
    # what is not given takes certify_schedule's own default (one place for each)
    given = {k: v for k, v in dict(form=form, pieces=pieces, decay=decay, refine=refine,
                                   accel_pieces=accel_pieces,
                                   solver=solver and solver.upper()).items() if v is not None}
    with spinner(quiet, "solving the Lyapunov LMIs") as status:
        cert = certify_schedule(base, gains, region, polish=polish,
                                progress=status.update, **given)
    if out:
        cert.save(out)
    if json_out:
        print_json(cert.summary())
    else:
        _print_certificate(cert, f"{base.name}: {gains.source}", out, quiet)
    if not cert.proved:
        raise typer.Exit(1)


def _print_certificate(cert, title: str, out, quiet: bool) -> None:
    """The segment table (unless ``quiet``), the verdict line, what the proof assumes and
    where the LPV form was checked."""
    r = cert.result
    if not quiet:
        console.print(_segment_table(cert, safe(title)))
    console.print(safe(f"{cert.statement()}; {r.variables} variables, {r.blocks} LMI "
                       f"blocks, {r.solver} ({r.formulation}) {r.solve_time_s:.1f} s"
                       + (f"; written to {out}" if out else "")), highlight=False)
    if not quiet:
        console.print(safe(f"assumes {cert.assumptions()}"), highlight=False)
        if cert.lpv.checked_on is not None:
            console.print(safe(cert.lpv.checked_on.text()), highlight=False)


def _segment_table(cert, title: str) -> Table:
    """Each speed segment's verdict and margin (the worst coefficient eigenvalue)."""
    table = Table(title=title)
    for col in ("speeds (m/s)", "verdict", "margin"):
        table.add_column(col)
    for seg in cert.segments():
        verdict = "proved" if seg["proved"] else ("fails alone" if seg["fails_alone"]
                                                  else "not proved")
        margin = "" if seg["margin"] is None else f"{seg['margin']:.3g}"
        table.add_row(f"{seg['speeds'][0]:g}-{seg['speeds'][1]:g}", verdict, margin)
    return table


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
    from ..robust.verification import verify_file

    report = verify_file(certificate, vehicle)
    if json_out:
        print_json({"certificate": certificate, **report.to_dict()})
    else:
        console.print(safe(report.summary()), highlight=False, soft_wrap=True)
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
    from ..problems.synthesis import load_problem, run_synthesis

    folder = output_folder(out)
    spec = load_problem(problem, vehicle)
    if spec.kind != "synthesis":
        raise ParameterError(f"{problem}: kind = {spec.kind!r}: synthesise runs "
                             "kind = 'synthesis' (an lmi_sizing runs with gyrodesign solve)")
    with spinner(quiet, "synthesising (LMIs on the design model)") as status:
        run = run_synthesis(spec, folder, progress=status.update)
    syn, cert = run.synthesis, run.certificate
    if json_out:
        print_json(run.to_dict())
    else:
        console.print(safe(f"{spec.title}: synthesis {syn.status} ({syn.variables} "
                           f"variables, {syn.blocks} LMI blocks, {syn.solve_time_s:.1f} s)"
                           + (f"; re-check failed: {'; '.join(syn.notes)}" if syn.notes
                               else "")), highlight=False)
        if not syn.feasible:
            console.print(safe(f"  {syn.verdict} (diagnosis {syn.diagnosis_time_s:.1f} s)"),
                          highlight=False)
        console.print(safe(f"  assumes {syn.assumptions()}"), highlight=False)
        if cert is not None:
            console.print(safe(f"{cert.statement()}; files in {folder}/"), highlight=False)
    if not run.ok:
        raise typer.Exit(1)
