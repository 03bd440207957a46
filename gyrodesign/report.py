"""The paper end to end: every shipped study run into one report (``gyrodesign report paper``).

Each study runs as it would under ``gyrodesign study run`` (its data, figures and
``summary.md`` under ``DIR/studies/<name>/``), on two worker processes, longest first; then
``DIR/index.html`` and ``DIR/report.md`` gather, per study, its figures (PNG, with SVG
beside except in a quick report), its settings and its claims table (claim, the paper's
value, ours, met / not met, note), under a summary table, the paper-notes claims and where
each is checked, the reference vehicle's parameters, versions and the date.

Every file is written atomically, so an interrupted report leaves no half-written file; the
data files (CSV, JSON) hold no time stamps or timings, so two runs give identical data.  What
depends on the run (the date, the machine, how long each study took) is only in
``index.html``, ``report.md`` and ``timings.json``.
"""

from __future__ import annotations

import contextlib
import datetime
import html
import json
import os
import signal
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from . import __version__
from .errors import ParameterError
from .files import atomic_write_text

__all__ = ["PAPER_CLAIMS", "StudyOutcome", "run_report", "study_paths"]

# The quantitative claims of the paper (``paper-notes.md``), each with the study checks that
# test it: (study, text the check's claim starts with).
PAPER_CLAIMS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("capsize stable over the whole range, negligible damping at medium and high speed",
     (("fig05a_fixed_gyroscope", "capsize"),)),
    ("wobble 7-10 Hz, unstable above about 53 m/s", (("fig05a_fixed_gyroscope", "wobble"),)),
    ("weave 0-3 Hz, unstable below about 7.2 m/s; coupled to the rider lean, splits in two",
     (("fig05a_fixed_gyroscope", "weave"),)),
    ("a fixed gyroscope (100 N m s) stabilises the high-speed weave near 20 rad/s (3.2 Hz)",
     (("fig05a_fixed_gyroscope", "a fixed gyroscope"),
      ("fig05a_fixed_gyroscope", "the fixed gyroscope"))),
    ("a freely swinging gyroscope stabilises weave and wobble at high speed; a new "
     "non-oscillatory mode appears, unstable at low speed; single and twin give the same "
     "eigenvalues", (("fig05b_free_precession", ""),)),
    ("above about 400 N m/rad of swing stiffness the high-speed stabilisation is lost; the "
     "design uses k_s = 160 N m/rad, c_s = 3.35 N m s/rad (critical)",
     (("fig06a_swing_stiffness", ""), ("fig06b_swing_damping", "c_s"))),
    ("swing-axis angle 0, 30, 60 deg keep the high-speed stabilisation, 90 deg loses it",
     (("fig06c_swing_axis", ""),)),
    ("a steering damper c = 9 gives wobble damping near 60 m/s like the passive gyroscope, "
     "but slightly worsens weave",
     (("fig06d_final_design", "c_delta"), ("fig06d_final_design", "the steering damper"))),
    ("passive cornering at 15 m/s into 40 deg of roll: peak swing 17 deg with the linear "
     "spring, 3.3 deg with the non-linear one",
     (("fig08_passive_cornering", "the original motorcycle reaches 40"),
      ("fig08_passive_cornering", "peak swing angle"))),
    ("the Table 2 gain-scheduled LQR stabilises every mode from 0.5 to 80 m/s, also under "
     "braking at 4 m/s^2 (frozen-time eigenvalues)",
     (("fig09_active_constant_speed", "Table 2 stabilises"),
      ("fig10_active_braking", "Table 2 stabilises"))),
    ("active cornering at 15 m/s: twin gyroscopes leave the response practically unchanged, "
     "peak swing torque about 80 N m; a single gyroscope needs more steer torque",
     (("fig12_cornering_active", "a single active gyroscope"),
      ("fig12_cornering_active", "twin"), ("fig13_active_cornering", "twin"))),
)

# Studies known to take longest go first, so two workers finish together (refined by the
# previous run's timings.json when there is one).
_SLOW_KINDS = ("sizing", "certificate", "lean_in", "design_map", "manoeuvre", "cornering")


@dataclass(frozen=True)
class StudyOutcome:
    """One study as the report shows it (plain data: it crosses process boundaries)."""

    name: str
    title: str
    figure: str | None
    kind: str
    description: str
    discussion: str
    settings: dict
    variants: list
    checks: list             # dicts: claim, paper, ours, met, note
    files: list
    seconds: float

    @property
    def met(self) -> int:
        return sum(c["met"] for c in self.checks)


def _run_one(path: str, out_dir: str, quick: bool, vehicle: str | None) -> StudyOutcome:
    """Run one study file into ``out_dir`` (in a worker process)."""
    from .studies import load_study, run_study
    from .studies.runner import setting_text, variant_row

    start = time.perf_counter()
    spec = load_study(path, vehicle=vehicle)
    # quick: PNG only (the SVG copies were a third of the quick report's figure time)
    result = run_study(spec, out_dir, quick=quick, svg=not quick)
    return StudyOutcome(
        spec.name, spec.title, spec.figure, spec.kind, spec.description.strip(),
        spec.discussion.strip(), {k: setting_text(v).strip("`") for k, v in spec.settings.items()},
        [variant_row(v) for v in spec.variants],
        [dict(c.__dict__) for c in result.checks], list(result.files),
        time.perf_counter() - start)


def _order(paths: list[Path], out: Path) -> list[Path]:
    """Longest first: the previous run's timings if any, else the slow kinds first."""
    from .studies import load_study

    try:
        previous = json.loads((out / "timings.json").read_text())["studies"]
    except (OSError, ValueError, KeyError):
        previous = {}

    def weight(path: Path) -> float:
        if path.stem in previous:
            return float(previous[path.stem])
        return 100.0 if load_study(path, design=False).kind in _SLOW_KINDS else 1.0
    return sorted(paths, key=lambda p: (-weight(p), p.stem))


def study_paths(studies_dir: str | Path | None = None, only: list[str] | None = None,
                vehicle: str | None = None) -> list:
    """The study files of ``studies_dir`` (default ``./studies``), or those named in
    ``only``, each validated (on ``vehicle`` if given: a bad file stops the report before
    anything runs)."""
    from .studies import load_study

    base = Path(studies_dir) if studies_dir else Path.cwd() / "studies"
    if not base.is_dir():
        raise ParameterError(f"folder = '{base}': no such folder of studies (run from the "
                             "repository root, or give --folder)")
    paths = sorted(base.glob("*.toml"))
    if only:
        unknown = sorted(set(only) - {p.stem for p in paths})
        if unknown:
            raise ParameterError(f"only = {unknown[0]!r}: no such study in {base}")
        paths = [p for p in paths if p.stem in only]
    if not paths:
        raise ParameterError(f"folder = '{base}': no study files (*.toml)")
    for path in paths:
        load_study(path, vehicle=vehicle, design=False)
    return paths


def run_report(out_dir: str | Path, paths: list[Path], *, quick: bool = False,
               workers: int = 2, vehicle: str | None = None,
               progress=lambda name: None) -> tuple[list, float]:
    """Run the studies at ``paths`` on ``workers`` processes (on ``vehicle`` in place of each
    study's own, if given) and write the report; returns the outcomes (in file order) and
    the wall time."""
    if not 1 <= workers <= 16:
        raise ParameterError(f"workers = {workers}: must be from 1 to 16 processes")
    out = Path(out_dir)
    start = time.perf_counter()
    outcomes = {}
    jobs = [(str(p), str(out / "studies" / p.stem), quick, vehicle) for p in _order(paths, out)]
    if workers == 1:
        for job in jobs:
            outcome = _run_one(*job)
            outcomes[outcome.name] = outcome
            progress(outcome.name)
    else:
        with _one_thread_each(), \
                ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_run_one, *job) for job in jobs]
            try:
                for future in as_completed(futures):
                    outcome = future.result()
                    outcomes[outcome.name] = outcome
                    progress(outcome.name)
            except BaseException:
                _interrupt(pool, futures)
                raise
    ordered = [outcomes[p.stem] for p in paths]
    total = time.perf_counter() - start
    atomic_write_text(out / "timings.json", json.dumps(
        {"total_s": round(total, 1), "quick": quick, "workers": workers,
         "studies": {o.name: round(o.seconds, 1) for o in ordered}}, indent=1) + "\n")
    context = _context(quick, total, workers, vehicle)
    atomic_write_text(out / "report.md", _markdown(ordered, context))
    atomic_write_text(out / "index.html", _html(ordered, context))
    return ordered, total


# Each worker keeps to one core: OpenBLAS would start a thread per core in every worker
# (two workers, four threads on two cores; the quick report 137 -> 130 s of work with one)
_THREAD_LIMITS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def _one_thread_each():
    """The workers spawned inside start with one BLAS thread each (unless the caller set
    a limit); the parent's environment is restored after."""
    saved = {k: os.environ.get(k) for k in _THREAD_LIMITS}
    for k in _THREAD_LIMITS:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _interrupt(pool, futures) -> None:
    """Stop the workers the way Ctrl-C stops a process (SIGINT, so that their atomic writes
    remove their temporary files), drop the queued studies, and wait for the workers."""
    for future in futures:
        future.cancel()
    for process in list(getattr(pool, "_processes", {}).values()):  # no public handle
        if process.is_alive():
            os.kill(process.pid, signal.SIGINT)
    pool.shutdown(wait=True, cancel_futures=True)


# -- what the report says about its run --------------------------------------------------------

def _context(quick: bool, total: float, workers: int, vehicle: str | None) -> dict:
    import importlib.metadata as md

    from .bench import hardware_line
    from .vehicle import load_vehicle
    from .vehicle.io import dump_vehicle
    from .vehicle.summary import summarise

    versions = {"gyrodesign": __version__}
    for package in ("casadi", "numpy", "scipy", "control", "cvxpy", "clarabel", "scs",
                    "matplotlib"):
        try:
            versions[package] = md.version(package)
        except md.PackageNotFoundError:
            versions[package] = "not installed"
    reference = load_vehicle(vehicle or "reference")
    return {"date": datetime.date.today().isoformat(), "hardware": hardware_line(),
            "versions": versions, "quick": quick, "total": total, "workers": workers,
            "vehicle_name": reference.name, "vehicle_rows": summarise(reference).rows(),
            "vehicle_toml": dump_vehicle(reference)}


def _paper_claims(outcomes: list[StudyOutcome]) -> list[dict]:
    """Each paper-notes claim with the checks that test it and how many are met."""
    by_name = {o.name: o for o in outcomes}
    rows = []
    for claim, refs in PAPER_CLAIMS:
        checks = [(name, c) for name, prefix in refs if name in by_name
                  for c in by_name[name].checks if c["claim"].startswith(prefix)]
        rows.append({"claim": claim, "studies": list(dict.fromkeys(name for name, _ in refs)),
                     "checks": len(checks), "met": sum(c["met"] for _, c in checks)})
    return rows


def _sections(outcomes):
    paper = sorted((o for o in outcomes if o.figure), key=lambda o: (_figure_key(o.figure),
                                                                     o.name))
    return [("The paper's figures", paper),
            ("Beyond the paper", [o for o in outcomes if not o.figure])]


def _figure_key(figure: str) -> tuple:
    digits = "".join(ch for ch in figure if ch.isdigit())
    return (int(digits or 0), figure)


def _images(o: StudyOutcome) -> list[str]:
    return [f for f in o.files if f.endswith(".png")]


# -- Markdown -----------------------------------------------------------------------------------

def _md_cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _resolution(ctx: dict) -> str:
    return "quick (reduced resolution, PNG figures only)" if ctx["quick"] else "full resolution"


def _markdown(outcomes: list[StudyOutcome], ctx: dict) -> str:
    met = sum(o.met for o in outcomes)
    claims = sum(len(o.checks) for o in outcomes)
    lines = ["# gyrodesign: Lot & Fleming, \"Gyroscopic stabilisers for powered two-wheeled "
             "vehicles\", reproduced", "",
             f"{len(outcomes)} studies, {met} of {claims} claims met; "
             f"{_resolution(ctx)}; "
             f"{ctx['date']}; {ctx['total']:.0f} s on {ctx['workers']} workers "
             f"({ctx['hardware']}).", "",
             "## Summary", "", "| study | figure | claims met | time |", "|---|---|---|---|"]
    for title, group in _sections(outcomes):
        for o in group:
            lines.append(f"| [{_md_cell(o.title)}](#{o.name}) | {o.figure or '-'} | "
                         f"{o.met} of {len(o.checks)} | {o.seconds:.0f} s |")
    lines += ["", "## The paper's claims (paper-notes) and where they are checked", "",
              "| claim | studies | checks met |", "|---|---|---|"]
    for row in _paper_claims(outcomes):
        lines.append(f"| {_md_cell(row['claim'])} | {', '.join(row['studies'])} | "
                     f"{row['met']} of {row['checks']} |")
    for title, group in _sections(outcomes):
        lines += ["", f"## {title}"]
        for o in group:
            lines += ["", f"### {o.title}", "", f"<a id=\"{o.name}\"></a>", ""]
            if o.description:
                lines += [o.description, ""]
            lines += [f"- study `{o.name}`" + (f" (paper Figure {o.figure})" if o.figure else ""),
                      f"- analysis `{o.kind}`: " + ", ".join(f"{k} = {v}"
                                                             for k, v in o.settings.items()),
                      "- variants: " + "; ".join(f"{v['name']} ({v['stabiliser']}; "
                                                 f"{v['overrides']})" for v in o.variants), ""]
            lines += [f"![{o.name} {f}](studies/{o.name}/{f})" for f in _images(o)]
            lines += ["", "| claim | paper | ours | met | note |", "|---|---|---|---|---|"]
            lines += [f"| {_md_cell(c['claim'])} | {_md_cell(c['paper'])} | {_md_cell(c['ours'])} "
                      f"| {'met' if c['met'] else '**not met**'} | {_md_cell(c['note'])} |"
                      for c in o.checks]
            if o.discussion:
                lines += ["", o.discussion]
    lines += ["", f"## The vehicle: {ctx['vehicle_name']}", "", "| quantity | value |",
              "|---|---|"]
    lines += [f"| {_md_cell(k)} | {_md_cell(v)} |" for k, v in ctx["vehicle_rows"]]
    lines += ["", "```toml", ctx["vehicle_toml"].rstrip(), "```", "", "## Versions", ""]
    lines += [f"- {k} {v}" for k, v in ctx["versions"].items()] + [""]
    return "\n".join(lines)


# -- HTML ---------------------------------------------------------------------------------------

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 75rem; margin: 2rem auto; padding: 0 1rem;
       line-height: 1.45; color: #222; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.5rem; vertical-align: top; text-align: left; }
th { background: #f2f2f2; }
.met { color: #176b2c; font-weight: 600; } .notmet { color: #b3261e; font-weight: 600; }
figure { margin: 0.8rem 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.8rem; color: #555; }
img.missing { min-height: 3rem; outline: 3px solid #b3261e; }
pre { background: #f6f6f6; padding: 0.6rem; overflow-x: auto; font-size: 0.8rem; }
.settings { font-size: 0.85rem; color: #444; }
"""


# Each figure says whether it loaded: a broken one is flagged on the page (and a browser test
# reads data-loaded).
_IMG_STATUS = ("onload=\"this.dataset.loaded='yes'\" "
               "onerror=\"this.dataset.loaded='no'; this.classList.add('missing')\"")


def _e(text) -> str:
    return html.escape(str(text))


def _count(met: int, total: int) -> str:
    """A "k of n" cell, green when every one is met."""
    return f'<td class="{"met" if met == total else "notmet"}">{met} of {total}</td>'


def _verdict(met: bool) -> str:
    return '<td class="met">met</td>' if met else '<td class="notmet">not met</td>'


def _html(outcomes: list[StudyOutcome], ctx: dict) -> str:
    met = sum(o.met for o in outcomes)
    claims = sum(len(o.checks) for o in outcomes)
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             "<title>gyrodesign: the paper reproduced</title>", f"<style>{_STYLE}</style>",
             "</head><body>",
             "<h1>Lot &amp; Fleming, &ldquo;Gyroscopic stabilisers for powered two-wheeled "
             "vehicles&rdquo;, reproduced by gyrodesign</h1>",
             f"<p>{len(outcomes)} studies, <b>{met} of {claims} claims met</b>; "
             f"{_resolution(ctx)}; "
             f"{_e(ctx['date'])}; {ctx['total']:.0f} s on {ctx['workers']} workers "
             f"({_e(ctx['hardware'])}).</p>",
             "<h2>Summary</h2><table><tr><th>study</th><th>figure</th><th>claims met</th>"
             "<th>time</th></tr>"]
    for title, group in _sections(outcomes):
        for o in group:
            parts.append(f'<tr><td><a href="#{o.name}">{_e(o.title)}</a></td>'
                         f"<td>{_e(o.figure or '-')}</td>{_count(o.met, len(o.checks))}"
                         f"<td>{o.seconds:.0f} s</td></tr>")
    parts.append("</table><h2>The paper's claims (paper-notes) and where they are checked</h2>"
                 "<table><tr><th>claim</th><th>studies</th><th>checks met</th></tr>")
    for row in _paper_claims(outcomes):
        links = ", ".join(f'<a href="#{n}">{_e(n)}</a>' for n in row["studies"])
        parts.append(f"<tr><td>{_e(row['claim'])}</td><td>{links}</td>"
                     f"{_count(row['met'], row['checks'])}</tr>")
    parts.append("</table>")
    for title, group in _sections(outcomes):
        parts.append(f"<h2>{_e(title)}</h2>")
        for o in group:
            parts.append(f'<section id="{o.name}"><h3>{_e(o.title)}</h3>')
            if o.description:
                parts.append(f"<p>{_e(o.description)}</p>")
            settings = ", ".join(f"{_e(k)} = {_e(v)}" for k, v in o.settings.items())
            parts.append(f'<p class="settings">study <code>{_e(o.name)}</code>'
                         + (f" (paper Figure {_e(o.figure)})" if o.figure else "")
                         + f"; analysis <code>{_e(o.kind)}</code>: {settings}</p>")
            parts.append("<table><tr><th>variant</th><th>stabiliser</th><th>overrides</th></tr>"
                         + "".join(f"<tr><td>{_e(v['name'])}</td><td>{_e(v['stabiliser'])}</td>"
                                   f"<td>{_e(v['overrides'])}</td></tr>" for v in o.variants)
                         + "</table>")
            for f in _images(o):
                src = f"studies/{o.name}/{f}"
                svg = f[:-4] + ".svg"
                link = f' (<a href="{_e(src[:-4])}.svg">SVG</a>)' if svg in o.files else ""
                parts.append(f'<figure><img src="{_e(src)}" alt="{_e(o.name)}: {_e(f)}" '
                             f'{_IMG_STATUS}><figcaption>{_e(f)}{link}</figcaption></figure>')
            parts.append("<table><tr><th>claim</th><th>paper</th><th>ours</th><th>met</th>"
                         "<th>note</th></tr>")
            parts += [f"<tr><td>{_e(c['claim'])}</td><td>{_e(c['paper'])}</td>"
                      f"<td>{_e(c['ours'])}</td>{_verdict(c['met'])}<td>{_e(c['note'])}</td></tr>"
                      for c in o.checks]
            parts.append("</table>")
            if o.discussion:
                parts.append(f"<p>{_e(o.discussion)}</p>")
            parts.append("</section>")
    parts.append(f"<h2>The vehicle: {_e(ctx['vehicle_name'])}</h2><table>"
                 + "".join(f"<tr><td>{_e(k)}</td><td>{_e(v)}</td></tr>"
                           for k, v in ctx["vehicle_rows"])
                 + f"</table><pre>{_e(ctx['vehicle_toml'])}</pre>")
    parts.append("<h2>Versions</h2><ul>"
                 + "".join(f"<li>{_e(k)} {_e(v)}</li>" for k, v in ctx["versions"].items())
                 + "</ul></body></html>")
    return "\n".join(parts) + "\n"
