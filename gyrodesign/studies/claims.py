"""The paper's claims and where the studies check them (``studies/claims/paper.toml``).

::

    [[claim]]                       # a quantitative claim of the paper (paper-notes.md)
    text = "wobble 7-10 Hz, unstable above about 53 m/s"
    checks = [{ study = "fig05a_fixed_gyroscope", starts_with = "wobble" }]

    [[fitted]]                      # the checks a calibrated vehicle was fitted to
    vehicle = "paper_calibrated"    # (problems/paper_calibrated.toml's targets)
    study = "fig05a_fixed_gyroscope"
    claims = ["capsize stable over the whole range", ...]

A check belongs to a claim when its text starts with ``starts_with`` ("" takes every check
of the study).  On a compared vehicle every check not listed under ``fitted`` is held out.
The report reads this file from the studies folder it is given; a folder without one has
no claims table.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ParameterError
from ..files import read_toml
from ..validate import check_keys, shown

__all__ = ["PaperClaims", "claims_path", "load_claims"]


@dataclass(frozen=True)
class PaperClaims:
    """The claims (text, ((study, prefix), ...)) and, per calibrated vehicle, the fitted
    checks (study -> claims)."""

    claims: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = ()
    fitted: dict[str, dict[str, tuple[str, ...]]] = field(default_factory=dict)

    def is_fitted(self, vehicle: str | None, study: str, claim: str) -> bool | None:
        """Whether a check on ``vehicle`` was one of its calibration's targets (None when
        nothing is known of what that vehicle was fitted to)."""
        if vehicle not in self.fitted:
            return None
        return claim in self.fitted[vehicle].get(study, ())


def claims_path(studies_dir: str | Path) -> Path:
    """Where a studies folder keeps its claims file."""
    return Path(studies_dir) / "claims" / "paper.toml"


def _text(value, where: str) -> str:
    if not isinstance(value, str):
        raise ParameterError(f"{where} = {shown(value)}: must be a string")
    return value


def _tables(data: dict, key: str, allowed: set[str], where: str) -> list:
    tables = data.get(key, [])
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise ParameterError(f"{where}{key}: must be an array of tables ([[{key}]])")
    for k, table in enumerate(tables):
        check_keys(table, {"": allowed}, f"{where}{key}[{k}].")
    return tables


def load_claims(path: str | Path, studies: set[str] | None = None) -> PaperClaims:
    """Read and check a claims file; with ``studies`` (the names in its folder), every study
    it names must be one of them."""
    path = Path(path)
    data = read_toml(path, "claims file")
    where = f"{path}: "
    check_keys(data, {"": {"claim", "fitted"}}, where)
    claims = []
    for k, raw in enumerate(_tables(data, "claim", {"text", "checks"}, where)):
        at = f"{where}claim[{k}]."
        checks = raw.get("checks", [])
        if not isinstance(checks, list) or not checks or not all(
                isinstance(c, dict) and set(c) == {"study", "starts_with"} for c in checks):
            raise ParameterError(f"{at}checks: must be a non-empty list of "
                                 "{ study = \"...\", starts_with = \"...\" }")
        refs = tuple((_text(c["study"], f"{at}checks.study"),
                      _text(c["starts_with"], f"{at}checks.starts_with")) for c in checks)
        claims.append((_text(raw.get("text"), f"{at}text"), refs))
    fitted: dict[str, dict[str, tuple[str, ...]]] = {}
    for k, raw in enumerate(_tables(data, "fitted", {"vehicle", "study", "claims"}, where)):
        at = f"{where}fitted[{k}]."
        names = raw.get("claims")
        if not isinstance(names, list):
            raise ParameterError(f"{at}claims = {shown(names)}: must be a list of claims")
        fitted.setdefault(_text(raw.get("vehicle"), f"{at}vehicle"), {})[
            _text(raw.get("study"), f"{at}study")] = tuple(_text(n, f"{at}claims")
                                                         for n in names)
    named = {s for _, refs in claims for s, _ in refs} | {
        s for per in fitted.values() for s in per}
    if studies is not None and named - studies:
        raise ParameterError(f"{where}study {sorted(named - studies)[0]!r}: no such study in "
                             f"{path.parent.parent}")
    return PaperClaims(tuple(claims), fitted)
