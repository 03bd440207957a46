"""Design studies: declarative TOML files that run an analysis and check the paper's claims.

(ARCHITECTURE.md sketches a single ``studies.py``; the format, the analyses, the
checks and the runner are separate jobs, so they are separate modules here.)
"""

from .checks import CHECKS, CheckResult
from .kinds import KINDS
from .runner import StudyResult, run_study, shipped_file, shipped_studies_dir
from .spec import StudySpec, load_study, parse_study

__all__ = ["CHECKS", "KINDS", "CheckResult", "StudyResult", "StudySpec", "load_study",
           "parse_study", "run_study", "shipped_file", "shipped_studies_dir"]
