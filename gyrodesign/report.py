"""The paper end to end: every shipped study run into one report (``gyrodesign report paper``).

Each study runs as it would under ``gyrodesign study run`` (its data, figures and
``summary.md`` under ``DIR/studies/<name>/``), on two worker processes (Dask's), longest
first; then
``DIR/index.html`` and ``DIR/report.md`` gather, per study, its figures (PNG, with SVG
beside except in a quick report), its settings and its claims table (claim, the paper's
value, ours, met / not met, note), under a summary table, the paper-notes claims and where
each is checked, the reference vehicle's parameters, versions and the date.  With a
compared vehicle (``paper_calibrated`` from the command line) the paper's figure studies run
a second time on it, into ``DIR/compare/<name>/``, and every table shows both readings side
by side, each compared check marked fitted or held out (``studies/claims.py``).  A study
that fails while it runs is its section (the one-line error; the traceback in its
``error.txt``); the others complete.

Every file is written atomically, so an interrupted report leaves no half-written file; the
data files (CSV, JSON) hold no time stamps or timings, so two runs give identical data.  What
depends on the run (the date, the machine, how long each study took) is only in
``index.html``, ``report.md`` and ``timings.json``.

A stopped run leaves nothing running and says what it left: the run starts by writing
``DIR/INCOMPLETE`` (and removing the earlier run's ``index.html`` and ``report.md`` and any
temporary file a killed run left) and removes the marker only after ``index.html``, so a
folder without it holds one run's complete set.  The studies run on the sweep engine
(``sweeps.py``: a local Dask cluster of ``workers`` processes, or a cluster's scheduler), whose
workers end with the parent however it ends; SIGINT (Ctrl-C) and SIGTERM close the cluster,
remove the temporary files its workers left, and end the run with KeyboardInterrupt /
``SystemExit(143)``.

Every name, title and text of a study reaches ``index.html`` HTML-escaped (attributes too;
anchors are ``[A-Za-z0-9_-]`` slugs, file links URL-quoted) and ``report.md`` through
``mdtext``, so a hostile study file cannot put markup or script into the report.
"""

from __future__ import annotations

import contextlib
import datetime
import hashlib
import html
import json
import math
import re
import signal
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

from . import __version__
from .analysis.summary import summarise
from .bench import hardware_line
from .errors import ParameterError
from .files import atomic_write_text, finish_output, remove_temporaries, start_output
from .mdtext import md_cell, md_code, md_text
from .studies import load_study, run_study, shipped_studies_dir
from .sweeps import Engine, run_sweep
from .studies.claims import PaperClaims
from .studies.runner import setting_text, variant_row
from .vehicle import load_vehicle
from .vehicle.io import differing_fields, dump_vehicle, file_fields, vehicle_to_dict

__all__ = ["COMPARE_DEFAULT", "Heading", "PAPER", "Report", "StudyOutcome",
           "paper_studies", "run_report", "study_paths"]

# The second reading the report judges by default: the reference with the values Table 1
# leaves open calibrated to section 4 (problems/paper_calibrated.toml).
COMPARE_DEFAULT = "paper_calibrated"

# Studies known to take longest go first, so two workers finish together (refined by the
# previous run's timings.json when there is one).
_SLOW_KINDS = ("sizing", "certificate", "lean_in", "design_map", "manoeuvre", "cornering")


@dataclass(frozen=True)
class Heading:
    """What a report is: its title, a first paragraph, the name of the claims tables' column
    of expected values, the names of its two sections (the studies that reproduce a figure
    of the paper, the others; a section without studies is not shown) and what its checks
    are called."""

    title: str
    intro: str = ""
    expected: str = "paper"
    sections: tuple[str, str] = ("The paper's figures", "Beyond the paper")
    checks: str = "claims"       # what its checks are called ("3 of 5 claims met")


PAPER = Heading("Lot & Fleming, \u201cGyroscopic stabilisers for powered two-wheeled "
                "vehicles\u201d, reproduced by gyrodesign")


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
    vehicle: str             # the name of the vehicle the study ran on
    error: str | None = None  # why the study failed, in one line (None: it ran)

    @property
    def met(self) -> int:
        return sum(c["met"] for c in self.checks)


def _run_one(path: str, out_dir: str, quick: bool, vehicle: str | None) -> StudyOutcome:
    """Run one study file into ``out_dir`` (in a worker process)."""
    start = time.perf_counter()
    spec = load_study(path, vehicle=vehicle)     # validated before the run began
    checks, files, error = [], [], None
    try:
        # quick: PNG only (the SVG copies were a third of the quick report's figure time)
        result = run_study(spec, out_dir, quick=quick, svg=not quick)
        checks = [dict(c.__dict__) for c in result.checks]
        files = list(result.files)
    except Exception as exc:  # noqa: BLE001 - a failed study is its section, not the report's end
        error = _one_line(exc)
        atomic_write_text(Path(out_dir) / "error.txt", traceback.format_exc())
        files = ["error.txt"]
    return StudyOutcome(
        spec.name, spec.title, spec.figure, spec.kind, spec.description.strip(),
        spec.discussion.strip(), {k: setting_text(v) for k, v in spec.settings.items()},
        [variant_row(v) for v in spec.variants], checks, files,
        time.perf_counter() - start, spec.variants[0].vehicle.name, error)


def _one_line(exc: Exception) -> str:
    """A study's failure as the CLI would say it: bad input as its message, anything else as
    an internal error naming the exception (the traceback is in the study's error.txt)."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, ParameterError):
        return text
    return f"internal error: {type(exc).__name__}" + (f": {text}" if text else "")


def _order(jobs: list[tuple], out: Path) -> list[tuple]:
    """Longest first: the previous run's timings if any (a study takes about as long on
    either reading), else the slow kinds first."""
    previous = _previous_timings(out / "timings.json")

    def weight(path: Path) -> float:
        if path.stem in previous:
            return previous[path.stem]
        return 100.0 if load_study(path, design=False).kind in _SLOW_KINDS else 1.0
    return sorted(jobs, key=lambda job: (-weight(Path(job[0])), Path(job[0]).stem, job[1]))


def _previous_timings(path: Path) -> dict[str, float]:
    """The seconds per study of an earlier run's ``timings.json``: only ordering hints, so a
    missing, corrupt or oddly shaped file (``[]``, ``{"studies": 5}``, a text for a number)
    gives what it can, never an error."""
    try:
        studies = json.loads(path.read_text(encoding="utf-8")).get("studies")
    except (OSError, ValueError, AttributeError, RecursionError):
        return {}
    if not isinstance(studies, dict):
        return {}
    return {name: float(s) for name, s in studies.items()
            if isinstance(s, (int, float)) and not isinstance(s, bool) and math.isfinite(s)}


def study_paths(studies_dir: str | Path | None = None, only: list[str] | None = None,
                vehicle: str | None = None) -> list:
    """The study files of ``studies_dir`` (default ``shipped_studies_dir()``), or those named in
    ``only``, each validated (on ``vehicle`` if given: a bad file stops the report before
    anything runs)."""
    base = Path(studies_dir) if studies_dir else shipped_studies_dir()
    if not base.is_dir():
        raise ParameterError(f"folder = '{base}': no such folder of studies (give --folder)")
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


@dataclass(frozen=True)
class Report:
    """A finished report: each study's outcome on the first reading (file order), the paper's
    studies' outcomes on the compared vehicle (by study name; empty without one), and the
    wall time."""

    outcomes: list
    compared: dict
    compare: str | None      # the compared vehicle's name
    seconds: float
    paper: PaperClaims = PaperClaims()    # the paper's claims and what was fitted
    heading: Heading = PAPER

    @property
    def met(self) -> int:
        return sum(o.met for o in self.outcomes)

    @property
    def claims(self) -> int:
        return sum(len(o.checks) for o in self.outcomes)

    @property
    def failed(self) -> list:
        """The studies that failed (on either reading), each with its one-line error."""
        return [o for o in (*self.outcomes, *self.compared.values()) if o.error]


def paper_studies(paths: list[Path]) -> list[Path]:
    """The studies of ``paths`` that reproduce a figure of the paper: those the report also
    runs on the compared vehicle."""
    return [p for p in paths if load_study(p, design=False).figure]


def run_report(out_dir: str | Path, paths: list[Path], *, quick: bool = False,
               workers: int = 2, vehicle: str | None = None, compare: str | None = None,
               claims: PaperClaims = PaperClaims(), heading: Heading = PAPER,
               progress=lambda name: None, scheduler: str | None = None) -> Report:
    """Run the studies at ``paths`` on ``workers`` processes (on ``vehicle`` in place of each
    study's own, if given) and, with ``compare`` (a shipped set or vehicle file), the paper's
    studies among them a second time on that vehicle (into ``DIR/compare/<name>/``); write
    the report with both readings side by side, and ``claims`` (``studies.claims``: the
    paper's claims, what each compared vehicle was fitted to) in its claims table;
    ``heading`` names it (default: the paper reproduced); ``scheduler``: a Dask cluster's
    address to run the studies on (its workers must see ``out_dir``: a shared file system)."""
    if not 1 <= workers <= 16:
        raise ParameterError(f"workers = {workers}: must be from 1 to 16 processes")
    engine = Engine.of(workers, scheduler)       # validated before anything is written
    out = Path(out_dir)
    start = time.perf_counter()
    first, second = {}, {}
    jobs = [(str(p), str(out / "studies" / p.stem), quick, vehicle) for p in paths]
    if compare:
        jobs += [(str(p), str(out / "compare" / p.stem), quick, compare)
                 for p in paper_studies(paths)]

    compared_jobs = set(jobs[len(paths):])

    def done(job, outcome: StudyOutcome) -> None:
        if job in compared_jobs:
            second[outcome.name] = outcome
            progress(f"{outcome.name} on {outcome.vehicle}")
        else:
            first[outcome.name] = outcome
            progress(outcome.name)

    with _sigterm_exits():
        start_output(out, "a report", remove=("index.html", "report.md"))
        ordered_jobs = _order(jobs, out)
        if workers == 1 and engine.scheduler is None:
            for job in ordered_jobs:
                done(job, _run_one(*job))
        else:
            _run_parallel(ordered_jobs, engine, done)
        report = Report([first[p.stem] for p in paths], second,
                        next(iter(second.values())).vehicle if second else None,
                        time.perf_counter() - start, claims, heading)
        atomic_write_text(out / "timings.json", json.dumps(
            {"total_s": round(report.seconds, 1), "quick": quick, "workers": workers,
             "studies": {o.name: round(o.seconds, 1) for o in report.outcomes},
             "compared": {o.name: round(o.seconds, 1) for o in second.values()}},
            indent=1) + "\n")
        context = _context(quick, report.seconds, workers, vehicle, compare)
        atomic_write_text(out / "report.md", _markdown(report, context))
        atomic_write_text(out / "index.html", _html(report, context))
        finish_output(out)
    return report


# -- stopping: SIGTERM ends the run on the way out, the workers with it -------------------------

def _exit_143(signum, frame):
    raise SystemExit(128 + signal.SIGTERM)


@contextlib.contextmanager
def _sigterm_exits():
    """Inside, SIGTERM (what ``timeout`` and CI cancellation send) raises ``SystemExit(143)``
    instead of ending the process on the spot, so the workers are stopped on the way out (only
    in the main thread, the one Python delivers signals to)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _exit_143)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run_job(job: tuple) -> StudyOutcome:
    """A sweep task: one study (``_run_one``)."""
    return _run_one(*job)


def _run_parallel(jobs: list, engine: Engine, done) -> None:
    """Run ``jobs`` on the sweep engine (``sweeps.run_sweep``: local Dask worker processes, or
    a cluster's), the earlier first, calling ``done`` with each
    job and its outcome as it finishes.  Any exception (a job's, Ctrl-C, SIGTERM) closes the
    cluster before it propagates (Dask's workers also end within a second of a parent killed
    outright); the temporary files a stopped worker left are then removed, so no half-written
    file stays."""
    try:
        run_sweep(_run_job, jobs, engine=engine, name="study",
                  fail_fast=True, on_result=lambda i, outcome: done(jobs[i], outcome))
    except BaseException:
        for job in jobs:
            remove_temporaries(job[1])
        raise


# -- what the report says about its run --------------------------------------------------------

def _context(quick: bool, total: float, workers: int, vehicle: str | None,
             compare: str | None = None) -> dict:
    import importlib.metadata as md

    versions = {"gyrodesign": __version__}
    for package in ("casadi", "numpy", "scipy", "control", "cvxpy", "clarabel", "scs",
                    "matplotlib"):
        try:
            versions[package] = md.version(package)
        except md.PackageNotFoundError:
            versions[package] = "not installed"
    reference = load_vehicle(vehicle or "reference")
    context = {"date": datetime.date.today().isoformat(), "hardware": hardware_line(),
               "versions": versions, "quick": quick, "total": total, "workers": workers,
               "vehicle_name": reference.name, "vehicle_rows": summarise(reference).rows(),
               "vehicle_toml": dump_vehicle(reference), "compare_name": None,
               "compare_rows": []}
    if compare:
        other = load_vehicle(compare)
        mine, theirs = vehicle_to_dict(reference), vehicle_to_dict(other)
        flat_mine, flat_theirs = file_fields(mine), file_fields(theirs)
        context["compare_name"] = other.name
        context["compare_rows"] = [(key, _value_text(flat_mine.get(key)),
                                    _value_text(flat_theirs.get(key)))
                                   for key in differing_fields(mine, theirs)]
    return context


def _value_text(value) -> str:
    """A vehicle field's value in six digits (lists element by element)."""
    if value is None:
        return "-"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value_text(v) for v in value) + "]"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _pairs(report: Report, o: StudyOutcome) -> list[tuple[dict, dict | None]]:
    """Each check of ``o`` with the same check on the compared vehicle (None if not run)."""
    other = report.compared.get(o.name)
    if other is None or o.error or other.error:   # a failed reading has no checks to pair
        return [(c, None) for c in o.checks]
    return list(zip(o.checks, other.checks, strict=True))


def _mark(report: Report, study: str, check: dict) -> str:
    """met / not met on the compared vehicle, with whether it was fitted there."""
    fitted = report.paper.is_fitted(report.compare, study, check["claim"])
    verdict = "met" if check["met"] else "not met"
    return verdict if fitted is None else f"{verdict} ({'fitted' if fitted else 'held out'})"


def _note(c: dict, d: dict | None, second: str | None) -> str:
    """A check's note, with the compared reading's when it says something else."""
    if d is None or d["note"] == c["note"]:
        return c["note"]
    return f"{c['note']} -- on {second}: {d['note']}" if c["note"] else f"on {second}: {d['note']}"


def _compared_counts(report: Report) -> dict:
    """Claims met on the compared vehicle, all and held out only."""
    checks = [(o.name, c) for o in report.compared.values() for c in o.checks]
    held = [c for name, c in checks
            if report.paper.is_fitted(report.compare, name, c["claim"]) is False]
    return {"studies": len(report.compared), "claims": len(checks),
            "met": sum(c["met"] for _, c in checks), "held": len(held),
            "held_met": sum(c["met"] for c in held)}


def _paper_claims(report: Report) -> list[dict]:
    """Each paper-notes claim with the checks that test it, how many are met on each reading
    and how many of the compared reading's were its calibration's targets."""
    rows = []
    for claim, refs in report.paper.claims:
        row = {"claim": claim, "studies": list(dict.fromkeys(name for name, _ in refs))}
        for key, outcomes in (("", report.outcomes), ("compared_", report.compared.values())):
            by_name = {o.name: o for o in outcomes}
            checks = [(name, c) for name, prefix in refs if name in by_name
                      for c in by_name[name].checks if c["claim"].startswith(prefix)]
            row[key + "checks"] = len(checks)
            row[key + "met"] = sum(c["met"] for _, c in checks)
            row[key + "fitted"] = sum(
                bool(report.paper.is_fitted(report.compare, n, c["claim"])) for n, c in checks)
        rows.append(row)
    return rows


def _fit_text(row: dict) -> str:
    """Whether a paper claim's checks on the compared vehicle were fitted or held out."""
    if not row["compared_checks"]:
        return "-"
    if row["compared_fitted"] == 0:
        return "held out"
    if row["compared_fitted"] == row["compared_checks"]:
        return "fitted"
    return f"{row['compared_fitted']} of {row['compared_checks']} fitted"


def _sections(report: Report):
    """The report's sections as (title, outcomes): the paper's figures in figure order, then
    the other studies in file order (a section without studies is left out)."""
    outcomes = report.outcomes
    paper = sorted((o for o in outcomes if o.figure), key=lambda o: (_figure_key(o.figure),
                                                                     o.name))
    sections = zip(report.heading.sections, (paper, [o for o in outcomes if not o.figure]))
    return [(title, group) for title, group in sections if group]


def _figure_key(figure: str) -> tuple:
    digits = "".join(ch for ch in figure if ch.isdigit())
    return (int(digits or 0), figure)


def _images(o: StudyOutcome) -> list[str]:
    return [f for f in o.files if f.endswith(".png")]


def _anchor(name: str) -> str:
    """The id of a study's section: its name when that is a plain slug (the usual case, so
    links stay readable), else a slug of its safe characters and a hash of the whole name
    (unique, and nothing an id or a ``#`` link could be broken out of with)."""
    if re.fullmatch(r"[A-Za-z0-9_-]+", name):
        return name
    slug = re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-")[:40]
    return f"{slug}-{hashlib.sha256(name.encode()).hexdigest()[:8]}".lstrip("-")


def _file_url(o: StudyOutcome, file: str, folder: str = "studies") -> str:
    """The relative URL of one of a study's files (name and file URL-quoted); the compared
    reading's are under ``compare/``."""
    return f"{folder}/{quote(o.name, safe='')}/{quote(file)}"


def _headline(report: Report, ctx: dict, text) -> str:
    """The report's first sentence: the claims met on each reading (``text`` escapes)."""
    line = (f"{len(report.outcomes)} studies on {text(ctx['vehicle_name'])}, "
            f"{report.met} of {report.claims} {report.heading.checks} met")
    if report.failed:
        line += f", {len(report.failed)} failed (see their sections)"
    if report.compared:
        n = _compared_counts(report)
        line += (f"; the paper's {n['studies']} figure studies again on "
                 f"{text(ctx['compare_name'])}, {n['met']} of {n['claims']} met")
        if report.compare in report.paper.fitted:
            line += (f" ({n['held_met']} of the {n['held']} held out, i.e. not its "
                     "calibration's targets)")
    return line


# -- Markdown (every user text through mdtext) --------------------------------------------------

def _resolution(ctx: dict) -> str:
    return "quick (reduced resolution, PNG figures only)" if ctx["quick"] else "full resolution"


def _markdown(report: Report, ctx: dict) -> str:
    second = ctx["compare_name"]
    lines = [f"# {md_text(report.heading.title)}", ""]
    if report.heading.intro:
        lines += [md_text(report.heading.intro), ""]
    lines += [f"{_headline(report, ctx, md_text)}; {_resolution(ctx)}; "
              f"{ctx['date']}; {ctx['total']:.0f} s on {ctx['workers']} workers "
              f"({md_text(ctx['hardware'])}).", ""]
    if second:
        lines += [md_text(_READINGS.format(first=ctx["vehicle_name"], second=second)), ""]
    first = (f"on {md_cell(ctx['vehicle_name'])}" if second
             else f"{md_cell(report.heading.checks)} met")
    head = f"| study | figure | {first} |" + (f" on {md_cell(second)} |" if second else "")
    lines += ["## Summary", "", head + " time |", "|---" * (head.count("|")) + "|"]
    for title, group in _sections(report):
        for o in group:
            other = report.compared.get(o.name)
            lines.append(f"| [{md_cell(o.title)}](#{_anchor(o.name)}) | "
                         f"{md_cell(o.figure or '-')} | {_met_text(o)} | "
                         + (f"{_met_text(other)} | " if other else
                            "- | " if second else "")
                         + f"{o.seconds:.0f} s |")
    head = f"| claim | studies | checks met{' ' + first if second else ''} |" + (
        f" on {md_cell(second)} | fitted or held out |" if second else "")
    if report.paper.claims:         # (a studies folder without a claims file has none)
        lines += ["", "## The paper's claims (paper-notes) and where they are checked", "",
                  head, "|---" * (head.count("|") - 1) + "|"]
    for row in _paper_claims(report):
        lines.append(f"| {md_cell(row['claim'])} | {md_cell(', '.join(row['studies']))} | "
                     f"{row['met']} of {row['checks']} |"
                     + (f" {row['compared_met']} of {row['compared_checks']} | "
                        f"{_fit_text(row)} |" if second else ""))
    for title, group in _sections(report):
        lines += ["", f"## {title}"]
        for o in group:
            lines += _markdown_study(report, o, second)
    lines += ["", f"## The vehicle: {md_cell(ctx['vehicle_name'])}", "", "| quantity | value |",
              "|---|---|"]
    lines += [f"| {md_cell(k)} | {md_cell(v)} |" for k, v in ctx["vehicle_rows"]]
    lines += ["", "```toml", ctx["vehicle_toml"].rstrip(), "```"]
    if second:
        lines += ["", f"### {md_cell(second)}: the fields that differ", "",
                  f"| field | {md_cell(ctx['vehicle_name'])} | {md_cell(second)} |",
                  "|---|---|---|"]
        lines += [f"| {md_cell(k)} | {md_cell(a)} | {md_cell(b)} |"
                  for k, a, b in ctx["compare_rows"]]
    lines += ["", "## Versions", ""]
    lines += [f"- {k} {v}" for k, v in ctx["versions"].items()] + [""]
    return "\n".join(lines)


def _met_text(o: StudyOutcome) -> str:
    return "**failed**" if o.error else f"{o.met} of {len(o.checks)}"


def _failure(o: StudyOutcome, text, folder: str = "studies") -> str:
    """What a failed study says in its section (``text`` escapes)."""
    return (f"failed on {text(o.vehicle)}: {text(o.error)} (the traceback: "
            f"{folder}/{text(o.name)}/error.txt)")


def _markdown_study(report: Report, o: StudyOutcome, second: str | None) -> list[str]:
    expected = md_cell(report.heading.expected)
    lines = ["", f"### {md_cell(o.title)}", "", f"<a id=\"{_anchor(o.name)}\"></a>", ""]
    if o.description:
        lines += [md_text(o.description), ""]
    lines += [f"- study {md_code(o.name)}"
              + (f" (paper Figure {md_text(o.figure)})" if o.figure else ""),
              f"- analysis {md_code(o.kind)}: " + ", ".join(
                  f"{md_text(k)} = {md_text(v)}" for k, v in o.settings.items()),
              "- variants: " + "; ".join(f"{md_text(v['name'])} "
                                         f"({md_text(v['stabiliser'])}; "
                                         f"{md_text(v['overrides'])})"
                                         for v in o.variants), ""]
    lines += [f"![{md_cell(o.name)} {md_cell(f)}]({_file_url(o, f)})" for f in _images(o)]
    other = report.compared.get(o.name)
    lines += [f"**{_failure(r, md_text, folder)}**" for r, folder in ((o, "studies"),
                                                                      (other, "compare"))
              if r is not None and r.error]
    if other:
        lines += ["", f"On {md_text(second)}:", ""]
        lines += [f"![{md_cell(o.name)} {md_cell(f)} (compared)]"
                  f"({_file_url(other, f, 'compare')})" for f in _images(other)]
    if other:
        lines += ["", f"| claim | {expected} | ours | met | on {md_cell(second)} | met | note |",
                  "|---|---|---|---|---|---|---|"]
    else:
        lines += ["", f"| claim | {expected} | ours | met | note |", "|---|---|---|---|---|"]
    for c, d in _pairs(report, o):
        row = (f"| {md_cell(c['claim'])} | {md_cell(c['paper'])} | {md_cell(c['ours'])} "
               f"| {'met' if c['met'] else '**not met**'} |")
        if d is not None:
            mark = _mark(report, o.name, d)
            row += f" {md_cell(d['ours'])} | {mark if d['met'] else f'**{mark}**'} |"
        lines.append(row + f" {md_cell(_note(c, d, second))} |")
    if o.discussion:
        lines += ["", md_text(o.discussion)]
    return lines


# Why the report has two readings (README, "Two readings of the paper").
_READINGS = ("Two readings of the paper's motorcycle. {first}: Table 1 with the values it "
             "leaves open read as stated in the vehicle file (every study). {second}: the same "
             "with those open values fitted to the paper's section-4 results on the original "
             "motorcycle (the paper's figure studies). A claim marked held out was not a "
             "calibration target: it measures whether the model predicts the paper.")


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
    """Text for HTML, in an element or a quoted attribute."""
    return html.escape(str(text), quote=True)


def _count(met: int, total: int) -> str:
    """A "k of n" cell, green when every one is met."""
    return f'<td class="{"met" if met == total else "notmet"}">{met} of {total}</td>'


def _study_count(o: StudyOutcome) -> str:
    """A study's claims cell: "k of n", or "failed"."""
    return '<td class="notmet">failed</td>' if o.error else _count(o.met, len(o.checks))


def _verdict(met: bool) -> str:
    return '<td class="met">met</td>' if met else '<td class="notmet">not met</td>'


def _html(report: Report, ctx: dict) -> str:
    second = ctx["compare_name"]
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>gyrodesign: {_e(report.heading.title)}</title>",
             f"<style>{_STYLE}</style>", "</head><body>",
             f"<h1>{_e(report.heading.title)}</h1>",
             *([f"<p>{_e(report.heading.intro)}</p>"] if report.heading.intro else []),
             f"<p><b>{_headline(report, ctx, _e)}</b>; {_resolution(ctx)}; "
             f"{_e(ctx['date'])}; {ctx['total']:.0f} s on {ctx['workers']} workers "
             f"({_e(ctx['hardware'])}).</p>"]
    if second:
        parts.append(f"<p>{_e(_READINGS.format(first=ctx['vehicle_name'], second=second))}</p>")
    first = (f"on {_e(ctx['vehicle_name'])}" if second
             else f"{_e(report.heading.checks)} met")
    parts.append(f"<h2>Summary</h2><table><tr><th>study</th><th>figure</th><th>{first}</th>"
                 + (f"<th>on {_e(second)}</th>" if second else "") + "<th>time</th></tr>")
    for title, group in _sections(report):
        for o in group:
            other = report.compared.get(o.name)
            parts.append(f'<tr><td><a href="#{_e(_anchor(o.name))}">{_e(o.title)}</a></td>'
                         f"<td>{_e(o.figure or '-')}</td>{_study_count(o)}"
                         + (_study_count(other) if other else
                            "<td>-</td>" if second else "")
                         + f"<td>{o.seconds:.0f} s</td></tr>")
    parts.append("</table>")
    if report.paper.claims:         # (a studies folder without a claims file has none)
        parts.append("<h2>The paper's claims (paper-notes) and where they are checked</h2>"
                     f"<table><tr><th>claim</th><th>studies</th><th>checks met"
                     f"{' ' + first if second else ''}</th>"
                     + (f"<th>on {_e(second)}</th><th>fitted or held out</th>" if second
                        else "") + "</tr>")
    for row in _paper_claims(report):
        links = ", ".join(f'<a href="#{_e(_anchor(n))}">{_e(n)}</a>' for n in row["studies"])
        parts.append(f"<tr><td>{_e(row['claim'])}</td><td>{links}</td>"
                     f"{_count(row['met'], row['checks'])}"
                     + (f"{_count(row['compared_met'], row['compared_checks'])}"
                        f"<td>{_e(_fit_text(row))}</td>" if second else "") + "</tr>")
    if report.paper.claims:
        parts.append("</table>")
    for title, group in _sections(report):
        parts.append(f"<h2>{_e(title)}</h2>")
        for o in group:
            parts += _html_study(report, o, second)
    parts.append(f"<h2>The vehicle: {_e(ctx['vehicle_name'])}</h2><table>"
                 + "".join(f"<tr><td>{_e(k)}</td><td>{_e(v)}</td></tr>"
                           for k, v in ctx["vehicle_rows"])
                 + f"</table><pre>{_e(ctx['vehicle_toml'])}</pre>")
    if second:
        parts.append(f"<h3>{_e(second)}: the fields that differ</h3><table><tr><th>field</th>"
                     f"<th>{_e(ctx['vehicle_name'])}</th><th>{_e(second)}</th></tr>"
                     + "".join(f"<tr><td>{_e(k)}</td><td>{_e(a)}</td><td>{_e(b)}</td></tr>"
                               for k, a, b in ctx["compare_rows"]) + "</table>")
    parts.append("<h2>Versions</h2><ul>"
                 + "".join(f"<li>{_e(k)} {_e(v)}</li>" for k, v in ctx["versions"].items())
                 + "</ul></body></html>")
    return "\n".join(parts) + "\n"


def _html_figures(o: StudyOutcome, folder: str = "studies") -> list[str]:
    parts = []
    for f in _images(o):
        svg = f[:-4] + ".svg"
        link = (f' (<a href="{_e(_file_url(o, svg, folder))}">SVG</a>)' if svg in o.files
                else "")
        parts.append(f'<figure><img src="{_e(_file_url(o, f, folder))}" '
                     f'alt="{_e(o.name)}: {_e(f)}" {_IMG_STATUS}>'
                     f"<figcaption>{_e(f)}{link}</figcaption></figure>")
    return parts


def _html_study(report: Report, o: StudyOutcome, second: str | None) -> list[str]:
    parts = [f'<section id="{_e(_anchor(o.name))}"><h3>{_e(o.title)}</h3>']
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
    parts += _html_figures(o)
    parts += [f'<p class="notmet">{_failure(r, _e, folder)}</p>'
              for r, folder in ((o, "studies"), (report.compared.get(o.name), "compare"))
              if r is not None and r.error]
    other = report.compared.get(o.name)
    if other:
        parts.append(f"<details><summary>The figures on {_e(second)}</summary>")
        parts += _html_figures(other, "compare")
        parts.append("</details>")
    parts.append(f"<table><tr><th>claim</th><th>{_e(report.heading.expected)}</th><th>ours</th>"
                 "<th>met</th>"
                 + (f"<th>on {_e(second)}</th><th>met</th>" if other else "")
                 + "<th>note</th></tr>")
    for c, d in _pairs(report, o):
        parts.append(f"<tr><td>{_e(c['claim'])}</td><td>{_e(c['paper'])}</td>"
                     f"<td>{_e(c['ours'])}</td>{_verdict(c['met'])}"
                     + (f"<td>{_e(d['ours'])}</td><td class=\"{'met' if d['met'] else 'notmet'}"
                        f"\">{_e(_mark(report, o.name, d))}</td>" if d is not None else "")
                     + f"<td>{_e(_note(c, d, second))}</td></tr>")
    parts.append("</table>")
    if o.discussion:
        parts.append(f"<p>{_e(o.discussion)}</p>")
    parts.append("</section>")
    return parts
