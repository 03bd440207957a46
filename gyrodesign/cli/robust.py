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
    uncertain: list[str] = typer.Option(None, help="A vehicle field known only to an interval, "
                                        "FIELD=LOW:HIGH (file unit) or FIELD=-20%:+20%; "
                                        "repeat for several: the proof covers every vehicle "
                                        "of the box."),
    p_over_box: str = typer.Option("multilinear", help="With --uncertain: P multilinear in "
                                   "the uncertain parameters (parameter-dependent) | common "
                                   "(one P for every vehicle) | dual (x^T Q^-1 x, one Q for "
                                   "every vehicle: the box synthesis's form; also without "
                                   "--uncertain, for the vehicle as given)."),
    box_pieces: int = typer.Option(1, min=1, max=4, help="With --uncertain: cells along each "
                                   "uncertain parameter."),
    out: str = typer.Option(None, help="Write the certificate here (JSON)."),
    json_out: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    quiet: bool = typer.Option(False, help="No progress display and no table: the result line."),
) -> None:
    """Prove (or fail to prove) that a gain schedule stabilises the active motorcycle over a
    speed/acceleration region, with a Lyapunov certificate re-checked by numpy.

    With --uncertain the proof covers every vehicle of the box too; where it fails, the
    worst vehicle and speed are searched for (a counterexample: "refuted").

    Exit 0 when the whole region is proved, 1 when not, 2 on bad input.

    Example: gyrodesign certify --speeds 20:60 --out cert.json --uncertain
    rear_tyre.cornering_stiffness=-20%:+20%
    """
    from ..stabilisers.active import active_vehicle, resolve_schedule

    if out:
        output_file(out)
    checked("decay", decay, "1/s", 0.0)
    checked("jerk", jerk, "m/s^3", 0.0, above=True)
    base, region = _vehicle_and_region(vehicle, gyro, speeds, accel, jerk)
    if solver is not None and solver.upper() not in ("CLARABEL", "SCS"):
        raise ParameterError(f"solver = {solver!r}: must be CLARABEL or SCS")
    if p_over_box == "common" and not uncertain:   # was ignored without a word
        raise ParameterError("--p-over-box common: only with --uncertain (one P for every "
                             "vehicle of a box)")
    # over a box, or in the dual form (which only the box machinery has; an empty box then)
    box = _box(base, uncertain or [], p_over_box,
               dict(form=form == "quadratic", refine=refine, polish=polish)) \
        if uncertain or p_over_box == "dual" else None
    gains = resolve_schedule(active_vehicle(base), schedule)
    if box is not None:
        given = {k: v for k, v in dict(pieces=pieces, decay=decay, accel_pieces=accel_pieces,
                                       solver=solver and solver.upper()).items() if v is not None}
        _certify_over_box(base, gains, region, box, dict(given, p_over_box=p_over_box,
                                                         box_pieces=box_pieces),
                          out, json_out, quiet)
        return
    # what is not given takes certify_schedule's own default (one place for each)
    given = {k: v for k, v in dict(form=form, pieces=pieces, decay=decay, refine=refine,
                                   accel_pieces=accel_pieces,
                                   solver=solver and solver.upper()).items() if v is not None}
    _certify_exact(base, gains, region, dict(given, polish=polish), out, json_out, quiet)


def _certify_exact(base, gains, region, options: dict, out, json_out: bool, quiet: bool):
    """certify for the vehicle as given (``certify_schedule``), printed; exit 1 unproved."""
    from ..robust.certificate import certify_schedule

    with spinner(quiet, "solving the Lyapunov LMIs") as status:
        cert = certify_schedule(base, gains, region, progress=status.update, **options)
    if out:
        cert.save(out)
    if json_out:
        print_json(cert.summary())
    else:
        _print_certificate(cert, f"{base.name}: {gains.source}", out, quiet)
    if not cert.proved:
        raise typer.Exit(1)


def _vehicle_and_region(vehicle: str, gyro, speeds: str, accel: str, jerk):
    """The vehicle (its rotor layout ``gyro`` if given) and the region, validated."""
    import dataclasses
    from ..ranges import parse_interval
    from ..robust.region import Region
    from ..vehicle import load_vehicle

    base = load_vehicle(vehicle)
    if gyro is not None:
        if gyro not in ("single", "twin") or base.gyroscope is None:
            raise ParameterError(f"gyro = {gyro!r}: must be single or twin (on a vehicle "
                                 "with a [gyroscope] table)")
        base = dataclasses.replace(base, gyroscope=dataclasses.replace(base.gyroscope,
                                                                       layout=gyro))
    u_range = parse_interval(speeds, "speeds", "m/s", 0.0, 200.0)
    if u_range[0] <= 0 or u_range[0] == u_range[1]:
        raise ParameterError(f"speeds = {speeds!r}: need 0 < LOW < HIGH m/s")
    a_range = parse_interval(accel, "accel", "m/s^2", -20.0, 20.0)
    return base, Region(u_range, a_range, jerk)


def _box(vehicle, specs, p_over_box: str, exact_only: dict):
    """The uncertainty box of --uncertain, validated before any computation."""
    from ..robust.box_lyapunov import P_OVER_BOX
    from ..robust.uncertainty import MAX_UNCERTAIN, Uncertainty, parse_uncertain

    if p_over_box not in P_OVER_BOX:
        raise ParameterError(f"p_over_box = {p_over_box!r}: must be one of "
                             + ", ".join(P_OVER_BOX))
    given = [name for name, value in exact_only.items() if value]
    if given:
        raise ParameterError(f"--{given[0]}: not with --uncertain or --p-over-box dual (a "
                             "certificate over a box uses P affine in speed, no refinement "
                             "rounds and no polish)")
    box = Uncertainty(tuple(parse_uncertain(spec, vehicle) for spec in specs))
    if len(box) > MAX_UNCERTAIN:
        raise ParameterError(f"--uncertain: {len(box)} parameters; a certificate takes at "
                             f"most {MAX_UNCERTAIN} (its cells grow as (degree + 1)^k)")
    return box


def _certify_over_box(vehicle, gains, region, box, options: dict, out, json_out: bool,
                      quiet: bool) -> None:
    """Certify over the box; the certificate written, printed; exit 1 unless proved."""
    from ..robust.box_certificate import certify_over_box

    with spinner(quiet, "solving the Lyapunov LMIs over the box") as status:
        cert = certify_over_box(vehicle, gains, region, box, progress=status.update, **options)
    if out:
        cert.save(out)
    r = cert.result
    if json_out:
        print_json(cert.summary())
    else:
        console.print(safe(f"{cert.statement()}; {r.variables} variables, {r.blocks} LMI "
                           f"blocks, {r.solver} {r.solve_time_s:.1f} s"
                           + (f"; written to {out}" if out else "")), highlight=False)
        if not quiet:
            console.print(safe(f"assumes {cert.assumptions()}; the LPV form over the box "
                               f"equals the model to {cert.form.residual:.1e} (relative) at "
                               "random points"), highlight=False)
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
    from ..robust.box_certificate import verify_file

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
