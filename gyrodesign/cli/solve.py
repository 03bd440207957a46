"""gyrodesign solve and gyrodesign calibrate: problem files run to a verdict.

The library is imported inside each command (lazy on purpose: ``gyrodesign --help`` stays
under a second)."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from ..errors import ParameterError
from .app import app
from .options import checked, output_folder
from .terminal import console, print_json, safe, spinner


@app.command()
def solve(
    problem: str = typer.Argument(..., help="An optimal-control problem file, or a shipped "
                                  "problem's name (problems/*.toml)."),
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
    from ..files import read_toml
    from ..problems.ocp import load_problem, run_problem
    from ..studies import shipped_file

    problem = shipped_file(problem, "problems")
    folder = output_folder(out or Path("results") / Path(problem).stem)
    checked("intervals", intervals, "", 1.0)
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
    with spinner(quiet, f"solving {spec.path.name} ({spec.transcription.name})"):
        result = run_problem(spec)
    result.save_files(folder)
    if json_out:
        print_json(result.summary())
    else:
        console.print(safe(f"{spec.title}: {result.message}; objective "
                           f"{result.objective:.6g}, {result.solve_time_s:.1f} s; files in "
                           f"{folder}/"), highlight=False)
        checks = result.checks
        if "replay" in checks:
            r = checks["replay"]
            console.print(safe(f"  re-simulated (CVODES, interval by interval): roll and "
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
            console.print(safe(f"  {name} = {shown:.4g} {unit}"), highlight=False)
    # a solved problem whose re-simulation or eq. (7) check fails is a failed check too
    if not result.success or any(c.get("holds") is False for c in result.checks.values()):
        raise typer.Exit(1)


def _solve_lmi_sizing(problem: str, folder: Path, json_out: bool, quiet: bool,
                      vehicle=None) -> None:
    """``gyrodesign solve`` for kind = "lmi_sizing": bisection over robust syntheses."""
    from ..problems.synthesis import load_problem, run_lmi_sizing

    spec = load_problem(problem, vehicle)
    with spinner(quiet, "bisecting I_g Omega (one LMI synthesis per trial)") as status:
        run = run_lmi_sizing(spec, folder, progress=status.update)
    result, H = run.sizing, run.sizing.angular_momentum
    if json_out:
        print_json(run.to_dict())
    elif result.found:
        spring = (f" with k_s = {result.spring[0]:.4g} N m/rad, c_s = {result.spring[1]:.4g} "
                  "N m s/rad" if result.spring else "")
        console.print(safe(f"{spec.title}: minimum I_g Omega {H:.2f} N m s{spring} "
                           f"(verified; {result.infeasible_below:.2f} N m s is not), "
                           f"{len(result.trials)} trials, {run.seconds:.1f} s; files in "
                           f"{folder}/"), highlight=False)
        if result.not_feasible_above:
            console.print("  but no verified gains at the larger "
                          + ", ".join(f"{h:.4g}" for h in result.not_feasible_above)
                          + " N m s (feasibility is not monotone here)", highlight=False)
    else:
        console.print(safe(f"{spec.title}: no feasible I_g Omega up to "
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
    from ..problems.calibration import load_calibration, run_calibration, summary, unmet

    spec = load_calibration(file, vehicle)
    folder = output_folder(out or f"results/{Path(file).stem}")
    import shlex

    # the command that reproduces the fit (recorded in vehicle.toml's header)
    command = shlex.join(["gyrodesign", "calibrate", file, "--out", str(folder),
                          *(["--vehicle", vehicle] if vehicle else [])])
    with spinner(quiet, f"calibrating {len(spec.fields)} fields to {len(spec.targets)} "
                        "targets") as status:
        fit = run_calibration(spec, folder, command, progress=status.update)
    missed = unmet(fit)
    if json_out:
        print_json(summary(spec, fit))
    else:
        console.print(safe(f"{spec.title}: {sum(fit.met)} of {len(fit.met)} targets met, "
                           f"{fit.evaluations} evaluations, {fit.seconds:.1f} s; files in "
                           f"{folder}/"), highlight=False, soft_wrap=True)
        for f, a, b, iv in zip(fit.fields, fit.start, fit.values, fit.intervals):
            span = "not determined" if iv is None else f"[{iv[0]:.4g}, {iv[1]:.4g}]"
            console.print(safe(f"  {f.name}: {a:.4g} -> {b:.4g} ({span})"), highlight=False)
        for direction in fit.undetermined:
            console.print(safe("  undetermined: " + ", ".join(
                f"{c:+.3f} {n}" for n, c in direction.items())), highlight=False)
        for line in missed:
            console.print(safe(f"  not met: {line}"), highlight=False)
    if missed:
        raise typer.Exit(1)
