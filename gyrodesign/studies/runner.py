"""Run a study: analysis, checks, and the files it writes (data, figures, summary.md).

Every file is written atomically; data files hold no time stamps, so running a
study twice gives identical data.  The set is consistent too: before its first file a run
removes the temporary files a killed run left, writes ``INCOMPLETE`` into the folder and
deletes the earlier run's ``summary.md`` and ``checks.json``; it removes the marker after
writing its own ``summary.md`` (``files.start_output``).  The computation comes first, so a
run stopped during it leaves the folder as it was.  Titles, names and texts reach
``summary.md`` escaped (``mdtext``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from .. import __version__
from ..files import atomic_write_bytes, atomic_write_text, finish_output, start_output
from ..mdtext import md_cell, md_code, md_text
from ..plots import save_figure
from ..sweeps import Engine, recorded
from .checks import CheckResult, evaluate
from .kinds import run_kind
from .spec import StudySpec

__all__ = ["StudyResult", "run_study", "shipped_file", "shipped_studies_dir"]


@dataclass(frozen=True)
class StudyResult:
    """A finished study: its spec, its claims' verdicts and the files written."""

    spec: StudySpec
    checks: tuple[CheckResult, ...]
    files: tuple[str, ...]
    measurements: dict

    @property
    def all_met(self) -> bool:
        return all(c.met for c in self.checks)


def shipped_studies_dir() -> Path:
    """``./studies`` when the working folder has one (a checkout, or a user's own folder),
    else the studies shipped in the package (``gyrodesign/shipped/studies``: the
    repository's ``studies/``, their problem files beside them), so that ``study list`` and
    ``report paper`` work in any folder of an installed wheel."""
    local = Path.cwd() / "studies"
    if local.is_dir():
        return local
    return Path(str(resources.files("gyrodesign") / "shipped" / "studies"))


def shipped_file(name_or_path: str, folder: str) -> str:
    """``name_or_path`` when it is a file, else the shipped study or problem of that name
    (``folder``: "studies" or "problems", beside ``shipped_studies_dir()``), else itself (for
    the reader to refuse naming it)."""
    if Path(name_or_path).is_file():
        return name_or_path
    shipped = shipped_studies_dir().parent / folder / f"{name_or_path}.toml"
    return str(shipped) if shipped.is_file() else name_or_path


def run_study(spec: StudySpec, out_dir: str | Path, quick: bool = False,
              progress=lambda name: None, svg: bool = False,
              engine: Engine | None = None) -> StudyResult:
    """Run ``spec``, write its files under ``out_dir`` and return the verdicts (``svg``:
    every figure as SVG too; ``engine``: where a sweep's tasks run, default the study's
    ``settings.workers``; a sweep task that fails is a claim not met, named).

    Examples
    --------
    >>> import pathlib, tempfile, gyrodesign as gd
    >>> studies = pathlib.Path(gd.__file__).parents[1] / "studies"     # the repository's
    >>> study = gd.load_study(studies / "fig06c_swing_axis.toml")
    >>> result = gd.run_study(study, tempfile.mkdtemp(), quick=True)
    >>> result.all_met
    True
    """
    out = Path(out_dir)
    with recorded() as sweeps:
        result = run_kind(spec, quick=quick, progress=progress, engine=engine)
    checks = tuple(evaluate(spec, result.measurements))
    if result.failures:    # the sweep completed the other tasks; the study is not met
        checks += (CheckResult("every task of the sweep completed", "", f"{len(result.failures)} "
                               "failed", False, "; ".join(result.failures)),)
    start_output(out, f"study {spec.name}", remove=("summary.md", "checks.json"))
    written = []
    for name, content in result.data.items():
        (atomic_write_bytes if isinstance(content, bytes) else atomic_write_text)(out / name,
                                                                                 content)
        written.append(name)
    for name, fig in result.figures.items():
        save_figure(fig, out / name, spec.title, svg=svg)
        written += [name] + ([name[:-4] + ".svg"] if svg and name.endswith(".png") else [])
    atomic_write_text(out / "checks.json", json.dumps(
        [c.__dict__ for c in checks], indent=1) + "\n")
    written.append("checks.json")
    atomic_write_text(out / "summary.md", summary_markdown(spec, checks, written, quick,
                                                          [s.text() for s in sweeps]))
    written.append("summary.md")
    finish_output(out)
    return StudyResult(spec, checks, tuple(written), result.measurements)


def summary_markdown(spec: StudySpec, checks, files, quick: bool,
                     sweeps: list[str] | tuple[str, ...] = ()) -> str:
    """The human-readable account: what was run, how (``sweeps``: where and how long each
    sweep ran, ``Sweep.text``), and each claim with our number."""
    met = sum(c.met for c in checks)
    lines = [f"# {md_cell(spec.title)}", ""]
    if spec.description:
        lines += [md_text(spec.description.strip()), ""]
    lines += [
        f"- study: {md_code(spec.name)}"
        + (f" (paper Figure {md_text(spec.figure)})" if spec.figure else ""),
        f"- analysis: {md_code(spec.kind)}, settings: "
        + ", ".join(f"{md_text(k)} = {setting_text(v, md_code)}"
                    for k, v in spec.settings.items()),
        f"- resolution: {'quick (reduced, for CI)' if quick else 'full'}",
        *([f"- computed: {md_text('; '.join(sweeps))}"] if sweeps else []),
        f"- vehicle: {md_code(spec.vehicle_source)}; gyrodesign {__version__}",
        "",
        "| variant | stabiliser | overrides |",
        "|---|---|---|",
    ]
    for v in spec.variants:
        row = variant_row(v, md_code)
        lines.append(f"| {md_cell(row['name'])} | {md_cell(row['stabiliser'])} | "
                     f"{row['overrides']} |")
    lines += ["", f"## Claims: {met} of {len(checks)} met", ""]
    if checks:
        lines += ["| claim | paper | ours | met | note |", "|---|---|---|---|---|"]
        for c in checks:
            lines.append(f"| {md_cell(c.claim)} | {md_cell(c.paper)} | {md_cell(c.ours)} "
                         f"| {'met' if c.met else '**not met**'} | {md_cell(c.note)} |")
    if spec.discussion:
        lines += ["", "## Discussion", "", md_text(spec.discussion.strip())]
    lines += ["", "## Files", ""] + [f"- {md_code(f)}" for f in files] + [""]
    return "\n".join(lines)


def variant_row(variant, code=str) -> dict:
    """A variant as the summaries show it: name, stabiliser (with its schedule), overrides
    (each ``key = value`` through ``code``: ``mdtext.md_code`` in Markdown)."""
    stabiliser = variant.stabiliser + (f" ({variant.schedule_source})"
                                       if variant.schedule_source else "")
    overrides = ", ".join(code(f"{k} = {val}") for k, val in variant.overrides.items())
    return {"name": variant.name, "stabiliser": stabiliser, "overrides": overrides or "-"}


def setting_text(value, code=str) -> str:
    """A setting as the summaries print it (a parsed grid by the text it came from), through
    ``code`` (``mdtext.md_code`` in Markdown)."""
    if isinstance(value, tuple) and isinstance(value[0], str):  # (text, parsed grid)
        return code(value[0])
    if isinstance(value, tuple):  # an interval (LOW, HIGH)
        return code(":".join(f"{x:g}" for x in value))
    return code(value)
