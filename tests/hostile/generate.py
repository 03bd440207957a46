"""The hostile-input corpus of issue 16: files and command lines an adversarial user would try
on every verb, each with the exit code it must give.

``cases(root)`` writes the corpus's files under ``root`` and returns its cases;
``tests/test_hostile_corpus.py`` runs each one.  The files are written afresh for each run
rather than kept in git: directories given as files, paths under a file and files that are
not UTF-8 are part of the corpus, and git keeps none of them faithfully.

    python tests/hostile/generate.py DIR    # writes the files and DIR/cases.json, to try by hand

A case is bad input (``code`` 2: one ``error:`` line on stderr, no traceback, and the command
must fail before it computes anything) unless it says otherwise: ``shows`` marks hostile
text that must be accepted and printed as written (markup escaped, control characters
stripped: on stdout, or in the error line), ``computes`` a case allowed to run its (small)
computation, ``reaches`` a good base command line (what the bad cases change one thing of)
that must get as far as its computation.

Certificate files (``verify``) that are no certificate are here (``_verify``); forged ones,
well formed and refused with the reason, are in ``tests/robust/test_forged_certificates.py``.
"""

from __future__ import annotations

import copy
import json
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import tomli_w

REPO = Path(__file__).resolve().parents[2]
NAN, INF = float("nan"), float("inf")
HUGE_INT = int("9" * 400)                      # a 400-digit number
# the report on one good study of the corpus (tests run in an empty folder: no ./studies)
REPORT = ("report", "paper", "--folder", "{d}/report-ok", "--only", "good_study")
DESIGN = ("report", "design", "--vehicle", "scooter")
EXPORT = ("export", "controller", "table2")
# Rich markup that crashed or rendered a link, and terminal control sequences (window title,
# clear screen, a C1 CSI, a bell): names and titles carry them; they must print literally.
MARKUP = "m[/bold] [link=file:///etc/passwd]L[/link] [bold red]R[/] :warning:"
CONTROLS = "\x1b]0;pwned\x07\x1b[2J\x9b31m\x08"
HOSTILE = f"{MARKUP} {CONTROLS}"
# what must appear in the output of a case printing HOSTILE: each piece as written, controls
# gone (the test also checks that no control character is printed at all)
SHOWN = ("m[/bold]", "[link=file:///etc/passwd]L[/link]", "[bold", "red]R[/]", ":warning:",
         "]0;pwned[2J31m")


@dataclass(frozen=True)
class Case:
    """One command line (``{d}`` stands for the corpus folder, ``{o}`` for a fresh output
    path of this case) and what it must give."""

    id: str
    args: tuple[str, ...]
    code: int = 2
    shows: tuple[str, ...] = ()
    computes: bool = False
    reaches: str = ""   # a good base command line: must get as far as this computation

    @property
    def verb(self) -> str:
        return " ".join(self.args[:2]) if self.args[0] in ("vehicle", "study", "report", "export") \
            else self.args[0]


@dataclass
class _Corpus:
    root: Path
    cases: list[Case] = field(default_factory=list)

    def add(self, id_: str, *args: str, **kw) -> None:
        case = Case(id_, tuple(args), **kw)
        if any(c.id == id_ for c in self.cases):
            raise ValueError(f"duplicate case id {id_}")
        self.cases.append(case)

    def file(self, rel: str, content: str | bytes | dict) -> str:
        """Write ``content`` (text, bytes or a dict as TOML) to ``root/rel``; its path as an
        argument ({d}/rel)."""
        path = self.root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, dict):
            content = tomli_w.dumps(content)
        if isinstance(content, str):
            content = content.encode("utf-8")
        path.write_bytes(content)
        return "{d}/" + rel


def _toml(rel: str) -> dict:
    import tomllib

    return tomllib.loads((REPO / rel).read_text(encoding="utf-8"))


def _reference() -> dict:
    from gyrodesign.vehicle import load_vehicle
    from gyrodesign.vehicle.io import vehicle_to_dict

    return vehicle_to_dict(load_vehicle("reference"))


def _item(node, key: str):
    return node[int(key)] if isinstance(node, list) else node[key]


def _parent(data: dict, dotted: str):
    """A deep copy of ``data``, the container of ``dotted`` (``"a.b"``, ``"a.0.b"`` for a list
    item) in it, and the last key."""
    out = copy.deepcopy(data)
    *parents, last = dotted.split(".")
    node = out
    for key in parents:
        node = _item(node, key)
    return out, node, (int(last) if isinstance(node, list) else last)


def _set(data: dict, dotted: str, value) -> dict:
    """A copy of ``data`` with ``dotted`` set to ``value``."""
    out, node, last = _parent(data, dotted)
    node[last] = value
    return out


def _drop(data: dict, dotted: str) -> dict:
    """A copy of ``data`` without ``dotted``."""
    out, node, last = _parent(data, dotted)
    del node[last]
    return out


# ---------------------------------------------------------------------------------------------
# files that are not what they claim to be: every verb that reads a file gets each of them

def _bad_files(c: _Corpus) -> dict[str, str]:
    """name -> argument of a file that no reader may accept (missing, a directory, binary,
    Latin-1, UTF-16, empty, not TOML/JSON, NUL bytes, nested 100000 deep, a symlink loop,
    a path under a regular file)."""
    (c.root / "adir.toml").mkdir(parents=True, exist_ok=True)
    loop = c.root / "loop.toml"
    if not loop.is_symlink():
        loop.symlink_to(loop)
    c.file("plain.txt", "a regular file\n")
    return {
        "missing": "{d}/missing.toml",
        "directory": "{d}/adir.toml",
        "binary": c.file("bin.toml", bytes(range(256)) * 4),
        "latin1": c.file("latin1.toml", 'name = "caf\xe9"\n'.encode("latin-1")),
        "utf16": c.file("utf16.toml", 'name = "x"\n'.encode("utf-16")),
        "empty": c.file("empty.toml", ""),
        "not-toml": c.file("garbage.toml", "this is [not toml\n"),
        "nul": c.file("nul.toml", b"name = \"\x00\"\n"),
        "deep": c.file("deep.toml", "x = " + "[" * 100000 + "]" * 100000 + "\n"),
        "loop": "{d}/loop.toml",
        "under-file": "{d}/plain.txt/x.toml",
        "dev-null": "/dev/null",
    }


def _bad_file_cases(c: _Corpus, bad: dict[str, str], good: dict[str, str]) -> None:
    """Each bad file in each slot that reads one."""
    slots = {
        "vehicle-check": lambda f: ("vehicle", "check", f),
        "vehicle-show": lambda f: ("vehicle", "show", f),
        "modes-vehicle": lambda f: ("modes", "--vehicle", f, "--speeds", "1:2:2"),
        "modes-schedule": lambda f: ("modes", "--stabiliser", "active", "--schedule", f),
        "simulate-manoeuvre": lambda f: ("simulate", "--manoeuvre", f, "--out", "{o}"),
        "certify-schedule": lambda f: ("certify", "--schedule", f, "--speeds", "20:21"),
        "study-run": lambda f: ("study", "run", f, "--out", "{o}"),
        "solve": lambda f: ("solve", f, "--out", "{o}"),
        "synthesise": lambda f: ("synthesise", f, "--out", "{o}"),
        "calibrate": lambda f: ("calibrate", f, "--out", "{o}"),
    }
    for slot, argv in slots.items():
        for name, path in bad.items():
            c.add(f"{slot}/{name}", *argv(path))
    # the same files as the --vehicle of every other verb that takes one
    vehicle_slots = {
        "simulate": ("simulate", "--duration", "0.1", "--out", "{o}"),
        "certify": ("certify", "--speeds", "20:21"),
        "study-run": ("study", "run", good["study"], "--out", "{o}"),
        "solve": ("solve", good["problem"], "--out", "{o}"),
        "synthesise": ("synthesise", good["synthesis"], "--out", "{o}"),
        "report": (*REPORT, "--out", "{o}"),
        "report-design": ("report", "design", "--out", "{o}"),
    }
    for slot, argv in vehicle_slots.items():
        for name in ("binary", "directory", "latin1", "deep"):
            c.add(f"{slot}-vehicle/{name}", *argv, "--vehicle", bad[name])


# ---------------------------------------------------------------------------------------------
# vehicle files: every value an adversary can put in a field

_FIELDS = ["rear_frame.mass", "front_frame.mass", "gravity", "rear_wheel.radius",
           "gyroscope.spin_speed_rpm", "steering.caster_deg", "rear_tyre.cornering_stiffness"]
_VALUES = {"nan": NAN, "inf": INF, "-inf": -INF, "true": True, "1e300": 1e300,
           "400-digits": HUGE_INT, "-400-digits": -HUGE_INT, "string": "5", "list": [1.0],
           "table": {"a": 1.0}}


def _vehicle_cases(c: _Corpus, ref: dict) -> dict[str, str]:
    files = {}
    for dotted in _FIELDS:
        for label, value in _VALUES.items():
            rel = f"vehicles/{dotted}={label}.toml"
            files[f"{dotted}={label}"] = c.file(rel, _set(ref, dotted, value))
            c.add(f"vehicle-check/{dotted}={label}", "vehicle", "check", files[f"{dotted}={label}"])
    structural = {
        "position-1e300": _set(ref, "rear_frame.position.1", 1e300),
        "position-short": _set(ref, "rear_frame.position", [0.5]),
        "position-nan": _set(ref, "front_frame.position.0", NAN),
        "inertia-2x2": _set(ref, "rear_frame.inertia", [[1.0, 0.0], [0.0, 1.0]]),
        "inertia-nan": _set(ref, "rear_frame.inertia.0.0", NAN),
        "inertia-string": _set(ref, "rear_frame.inertia", "diag"),
        "inertia-ragged": _set(ref, "rear_frame.inertia", [[1.0], [0.0, 1.0], []]),
        "inertia-axes-5": _set(ref, "front_frame.inertia_axes", 5),
        "layout-bogus": _set(ref, "gyroscope.layout", "triple"),
        "mounting-true": _set(ref, "gyroscope.mounting", True),
        "lean-bogus": _set(ref, "rider.lean", 7),
        "name-5": _set(ref, "name", 5),
        "description-list": _set(ref, "description", ["x"]),
        "unknown-key": _set(ref, "rear_frame.colour", "red"),
        "unknown-table": _set(ref, "turbo", {"boost": 2.0}),
        "no-rear-frame": _drop(ref, "rear_frame"),
        "rear-frame-string": _set(ref, "rear_frame", "heavy"),
        "spin-1e300": _set(ref, "gyroscope.spin_speed_rpm", 1e300),
        "mass-negative": _set(ref, "rear_frame.mass", -5.0),
        "mass-zero": _set(ref, "front_frame.mass", 0.0),
        "damping-1e300": _set(ref, "steering.damping", 1e300),
        "inertia-1e300": _set(ref, "gyroscope.spin_inertia", 1e300),
    }
    for label, data in structural.items():
        files[label] = c.file(f"vehicles/{label}.toml", data)
        c.add(f"vehicle-check/{label}", "vehicle", "check", files[label])
    # values tomli_w cannot write: spelled into the text
    raw = {"mass-400-digit-float": "1" * 400 + ".0", "mass-1e400": "1e400",
           "mass-nested-400": "[" * 400 + "1.0" + "]" * 400,
           "mass-nested-100000": "[" * 100000 + "]" * 100000}
    text = tomli_w.dumps(ref)
    for label, value in raw.items():
        files[label] = c.file(f"vehicles/{label}.toml",
                              text.replace("mass = 216.2", f"mass = {value}", 1))
        c.add(f"vehicle-check/{label}", "vehicle", "check", files[label])
    return files


def _vehicle_elsewhere(c: _Corpus, files: dict[str, str], good: dict[str, str]) -> None:
    """A few bad vehicles through every verb that takes --vehicle: each must refuse it
    before computing."""
    picks = ["rear_frame.mass=nan", "rear_frame.mass=true", "rear_frame.mass=1e300",
             "gyroscope.spin_speed_rpm=400-digits", "inertia-nan", "no-rear-frame"]
    verbs = {
        "vehicle-show": ("vehicle", "show"),
        "modes": ("modes", "--speeds", "1:2:2", "--vehicle"),
        "simulate": ("simulate", "--duration", "0.1", "--out", "{o}", "--vehicle"),
        "certify": ("certify", "--speeds", "20:21", "--vehicle"),
        "study-run": ("study", "run", good["study"], "--out", "{o}", "--vehicle"),
        "solve": ("solve", good["problem"], "--out", "{o}", "--vehicle"),
        "synthesise": ("synthesise", good["synthesis"], "--out", "{o}", "--vehicle"),
        "report": (*REPORT, "--out", "{o}",
                   "--vehicle"),
        "report-design": ("report", "design", "--out", "{o}", "--vehicle"),
        "export": (*EXPORT, "--out", "{o}", "--vehicle"),
        "explore": ("explore", "--no-browser", "--vehicle"),
    }
    for verb, argv in verbs.items():
        for pick in picks:
            c.add(f"{verb}-vehicle/{pick}", *argv, files[pick])


# ---------------------------------------------------------------------------------------------
# hostile text: accepted, printed as written

def _text_cases(c: _Corpus, ref: dict, good: dict[str, str]) -> None:
    hostile = _set(_set(ref, "name", f"bike {HOSTILE} $\\frac$"), "description", HOSTILE)
    bike = c.file("text/hostile_bike.toml", hostile)
    shown = SHOWN + ("$\\frac$",)
    c.add("text/vehicle-check", "vehicle", "check", bike, code=0, shows=shown)
    c.add("text/vehicle-check-path", "vehicle", "check",
          c.file("text/[bold]v[red].toml", ref), code=0, shows=("[bold]v[red].toml",))
    c.add("text/vehicle-show", "vehicle", "show", bike, code=0, shows=("[/bold]",))
    c.add("text/vehicle-show-out", "vehicle", "show", bike, "--out", "{o}/bike.toml", code=0,
          shows=SHOWN)
    c.add("text/modes", "modes", "--vehicle", bike, "--speeds", "1:2:2", "--plot",
          "{o}/m.png", code=0, shows=shown, computes=True)
    c.add("text/certify", "certify", "--vehicle", bike, "--speeds", "20:21", "--pieces", "1",
          "--out", "{o}/[bold]c[red].json", code=0, shows=shown + ("[bold]c[red].json",),
          computes=True)
    man = c.file("text/[red]m[/red].toml",
                 {"manoeuvre": {"name": f"man {HOSTILE}", "speed": 10.0, "duration": 0.05}})
    c.add("text/simulate", "simulate", "--vehicle", bike, "--manoeuvre", man, "--out", "{o}",
          code=0, shows=SHOWN, computes=True)
    study = _toml("studies/fig01b_gyroscopic_torque.toml")   # its own resolution: claims met
    study["title"] = f"study {HOSTILE}"
    study["checks"][0]["claim"] = "c[/b]"
    c.add("text/study-run", "study", "run", c.file("text/hostile_study.toml", study), "--out",
          "{o}", code=0, shows=SHOWN + ("c[/b]",), computes=True)
    # "$" starts Matplotlib mathtext in the figure's title: an unbalanced one must not crash
    dollar = _set(study, "title", "study $\\frac$")
    c.add("text/study-run-dollar", "study", "run", c.file("text/dollar_study.toml", dollar),
          "--out", "{o}", code=0, shows=("$\\frac$",), computes=True)
    # the problem's title is printed after the result is written (it crashed there, exit 1);
    # half a second on 5 intervals: infeasible within the limits, exit 1, in seconds
    ocp = _toml("problems/standstill_recovery.toml")
    ocp["title"] = f"ocp {HOSTILE}"
    ocp["scenario"]["duration"] = 0.5
    ocp["transcription"]["intervals"] = 5
    c.add("text/solve", "solve", c.file("text/hostile_ocp.toml", ocp), "--out", "{o}", code=1,
          shows=SHOWN, computes=True)
    # study list prints every file's title, or why it is invalid, with its file name
    for name in ("[bold]s[red]", 'x"><img src=x onerror=alert(1)>'):
        c.file(f"list/{name}.toml", study)
    c.file("list/ok_study.toml", study)
    c.file("list/binary.toml", bytes(range(256)))
    c.add("text/study-list", "study", "list", "--folder", "{d}/list", code=0,
          shows=SHOWN + ("[bold]s[red].toml", 'x"><img src=x onerror=alert(1)>.toml',
                         "binary.toml"))
    c.add("text/study-list-json", "study", "list", "--folder", "{d}/list", "--json", code=0,
          shows=("m[/bold]", "[link=file:///etc/passwd]L[/link]"))   # JSON escapes controls
    syn = _toml("problems/synthesis_limits.toml")
    syn["title"] = f"syn {HOSTILE}"
    syn["region"]["speeds"] = "20:21"
    syn["design"].update(nodes=2, pieces=1)
    # (two nodes over 20-21 m/s are too few for gains within the limits: exit 1, quickly)
    c.add("text/synthesise", "synthesise", c.file("text/hostile_synthesis.toml", syn),
          "--out", "{o}", code=1, shows=SHOWN, computes=True)
    # refused, and the error line shows the text as given
    c.add("text/option-markup", "modes", "--vehicle", f"[bold]{CONTROLS}nope[/bold]",
          shows=("nope[/bold]",))
    c.add("text/solver-markup", "certify", "--solver", f"{CONTROLS}[/bold]",
          shows=("[/bold]",))
    c.add("text/usage-error-markup", "modes", f"--x[/bold]{CONTROLS}",
          shows=("--x[/bold]",))   # Click's own message quotes the option
    c.add("text/set-markup", "study", "run", good["study"], "--set", f"[/bold]{CONTROLS}=1",
          "--out", "{o}", shows=("[/bold]",))


# ---------------------------------------------------------------------------------------------
# options: NaN, infinities, out of range, not numbers

def _option_cases(c: _Corpus, good: dict[str, str]) -> None:
    numbers = {"nan": "nan", "inf": "inf", "-inf": "-inf", "1e400": "1e400", "abc": "abc",
               "empty": ""}
    float_options = {
        "modes": [("--accel", ("modes", "--speeds", "1:2:2"))],
        "simulate": [("--speed", ("simulate", "--out", "{o}")),
                     ("--roll", ("simulate", "--out", "{o}")),
                     ("--duration", ("simulate", "--out", "{o}")),
                     ("--deceleration", ("simulate", "--manoeuvre", "braking", "--out", "{o}")),
                     ("--initial-roll", ("simulate", "--manoeuvre", "braking", "--out", "{o}"))],
        "certify": [("--decay", ("certify", "--speeds", "20:21")),
                    ("--jerk", ("certify", "--speeds", "20:21", "--accel", "-1:0"))],
        "export": [(option, (*EXPORT, "--out", "{o}"))
                   for option in ("--rate", "--torque-limit", "--swing-limit")],
    }
    for verb, options in float_options.items():
        for option, argv in options:
            for label, text in numbers.items():
                c.add(f"{verb}{option}={label}", *argv, option, text)
    out_of_range = [
        ("modes", "--accel=21", "--accel", "21"),
        ("export", "--rate=0", *EXPORT, "--rate", "0", "--out", "{o}"),
        ("export", "--rate=-500", *EXPORT, "--rate", "-500", "--out", "{o}"),
        ("export", "--rate=1e9", *EXPORT, "--rate", "1e9", "--out", "{o}"),
        ("export", "--torque-limit=0", *EXPORT, "--torque-limit", "0", "--out", "{o}"),
        ("export", "--swing-limit=180", *EXPORT, "--swing-limit", "180", "--out", "{o}"),
        ("export", "--speeds=80:0.5", *EXPORT, "--speeds", "80:0.5", "--out", "{o}"),
        ("export", "--speeds=5:5", *EXPORT, "--speeds", "5:5", "--out", "{o}"),
        ("export", "--speeds=abc", *EXPORT, "--speeds", "abc", "--out", "{o}"),
        ("export", "--vehicle=no-gyroscope", *EXPORT, "--vehicle", "benchmark_bicycle",
         "--out", "{o}"),
        ("export", "/schedule=missing-file", "export", "controller", "{d}/nowhere.json",
         "--out", "{o}"),
        ("export", "/no-out", *EXPORT),
        ("explore", "--port=-1", "--port", "-1", "--no-browser"),
        ("explore", "--port=70000", "--port", "70000", "--no-browser"),
        ("explore", "--port=abc", "--port", "abc", "--no-browser"),
        ("explore", "--vehicle=bogus", "--vehicle", "no_such_bike", "--no-browser"),
        ("simulate", "--speed=-1", "--speed", "-1", "--out", "{o}"),
        ("simulate", "--speed=1e6", "--speed", "1e6", "--out", "{o}"),
        ("simulate", "--roll=1000", "--roll", "1000", "--out", "{o}"),
        ("simulate", "--duration=0", "--duration", "0", "--out", "{o}"),
        ("simulate", "--duration=-1", "--duration", "-1", "--out", "{o}"),
        ("simulate", "--duration=100000", "--duration", "100000", "--out", "{o}"),
        ("simulate", "--duration=1e300", "--duration", "1e300", "--out", "{o}"),
        ("simulate", "--deceleration=-3", "--manoeuvre", "braking", "--deceleration", "-3",
         "--out", "{o}"),
        ("simulate", "--roll-on-braking", "--manoeuvre", "braking", "--roll", "10",
         "--out", "{o}"),
        ("simulate", "--rider=bogus", "--rider", "bogus", "--out", "{o}"),
        ("simulate", "--manoeuvre=bogus", "--manoeuvre", "bogus", "--out", "{o}"),
        ("simulate", "--stabiliser=bogus", "--stabiliser", "bogus", "--out", "{o}"),
        ("certify", "--decay=-1", "--decay", "-1", "--speeds", "20:21"),
        ("certify", "--jerk=0", "--jerk", "0", "--speeds", "20:21", "--accel", "-1:0"),
        ("certify", "--jerk=-1", "--jerk", "-1", "--speeds", "20:21", "--accel", "-1:0"),
        ("certify", "--pieces=0", "--pieces", "0", "--speeds", "20:21"),
        ("certify", "--pieces=65", "--pieces", "65", "--speeds", "20:21"),
        ("certify", "--pieces=abc", "--pieces", "abc"),
        ("certify", "--pieces=1.5", "--pieces", "1.5"),
        ("certify", "--pieces=400-digits", "--pieces", str(HUGE_INT)),
        ("certify", "--refine=-1", "--refine", "-1", "--speeds", "20:21"),
        ("certify", "--refine=7", "--refine", "7", "--speeds", "20:21"),
        ("certify", "--accel-pieces=0", "--accel-pieces", "0"),
        ("certify", "--accel-pieces=17", "--accel-pieces", "17"),
        ("certify", "--speeds=nan:5", "--speeds", "nan:5"),
        ("certify", "--speeds=5:5", "--speeds", "5:5"),
        ("certify", "--speeds=0:5", "--speeds", "0:5"),
        ("certify", "--speeds=-1:5", "--speeds", "-1:5"),
        ("certify", "--speeds=5", "--speeds", "5"),
        ("certify", "--speeds=a:b", "--speeds", "a:b"),
        ("certify", "--speeds=5:1e400", "--speeds", "5:1e400"),
        ("certify", "--speeds=400-digits", "--speeds", f"5:{HUGE_INT}"),
        ("certify", "--accel=nan", "--accel", "nan", "--speeds", "20:21"),
        ("certify", "--accel=inf:0", "--accel", "inf:0", "--speeds", "20:21"),
        ("certify", "--accel=-30:0", "--accel", "-30:0", "--speeds", "20:21"),
        ("certify", "--gyro=bogus", "--gyro", "triple", "--speeds", "20:21"),
        ("certify", "--solver=bogus", "--solver", "MOSEK9", "--speeds", "20:21"),
        ("certify", "--form=bogus", "--form", "cubic", "--speeds", "20:21"),
        ("certify", "--schedule=bogus", "--schedule", "bogus", "--speeds", "20:21"),
        ("certify", "--uncertain=no-field", "--uncertain", "rider.mas=30:40", "--speeds", "20:21"),
        ("certify", "--uncertain=empty", "--uncertain", "rider.mass=40:30", "--speeds", "20:21"),
        ("certify", "--uncertain=point", "--uncertain", "rider.mass=35:35", "--speeds", "20:21"),
        ("certify", "--uncertain=out-of-range", "--uncertain", "rider.mass=-5:40", "--speeds",
         "20:21"),
        ("certify", "--uncertain=percent-out-of-range", "--uncertain",
         "rear_tyre.cornering_stiffness=-200%:+20%", "--speeds", "20:21"),
        ("certify", "--uncertain=text-field", "--uncertain", "rider.lean=0:1", "--speeds", "20:21"),
        ("certify", "--uncertain=tensor-field", "--uncertain", "rider.inertia=0:1", "--speeds",
         "20:21"),
        ("certify", "--uncertain=nan", "--uncertain", "rider.mass=nan:40", "--speeds", "20:21"),
        ("certify", "--uncertain=inf", "--uncertain", "rider.mass=30:inf", "--speeds", "20:21"),
        ("certify", "--uncertain=no-equals", "--uncertain", "rider.mass", "--speeds", "20:21"),
        ("certify", "--uncertain=three-ends", "--uncertain", "rider.mass=1:2:3", "--speeds",
         "20:21"),
        ("certify", "--uncertain=words", "--uncertain", "rider.mass=a:b", "--speeds", "20:21"),
        ("certify", "--uncertain=400-digits", "--uncertain", f"rider.mass=30:{HUGE_INT}",
         "--speeds", "20:21"),
        ("certify", "--uncertain=twice", "--uncertain", "rider.mass=30:40", "--uncertain",
         "rider.mass=31:41", "--speeds", "20:21"),
        ("certify", "--uncertain=five", *[x for f in (
            "rider.mass", "rear_tyre.cornering_stiffness", "front_tyre.cornering_stiffness",
            "rear_tyre.relaxation_length", "front_tyre.relaxation_length")
            for x in ("--uncertain", f"{f}=-10%:+10%")], "--speeds", "20:21"),
        ("certify", "--uncertain-with-refine", "--uncertain", "rider.mass=30:40", "--refine",
         "1", "--speeds", "20:21"),
        ("certify", "--p-over-box=bogus", "--uncertain", "rider.mass=30:40", "--p-over-box",
         "bogus", "--speeds", "20:21"),
        ("certify", "--box-pieces=0", "--uncertain", "rider.mass=30:40", "--box-pieces", "0",
         "--speeds", "20:21"),
        ("certify", "--p-over-box=common-without-uncertain", "--p-over-box", "common",
         "--speeds", "20:21"),     # ignored without a word before (session 22)
        ("certify", "--uncertain=forgotten-percent", "--uncertain",
         "rear_tyre.cornering_stiffness=-20%:+20", "--speeds", "20:21"),
        ("certify", "--uncertain=percent-of-zero", "--uncertain", "rear_wheel.mass=-20%:+20%",
         "--speeds", "20:21"),
        ("modes", "--speeds=nan:1:2", "--speeds", "nan:1:2"),
        ("modes", "--speeds=1:2", "--speeds", "1:2"),
        ("modes", "--speeds=a:b:c", "--speeds", "a:b:c"),
        ("modes", "--speeds=1:2:0", "--speeds", "1:2:0"),
        ("modes", "--speeds=1:2:-1", "--speeds", "1:2:-1"),
        ("modes", "--speeds=1:2:1.5", "--speeds", "1:2:1.5"),
        ("modes", "--speeds=1:2:1e9", "--speeds", "1:2:1000000000"),
        ("modes", "--speeds=1:1e400:3", "--speeds", "1:1e400:3"),
        ("modes", "--stabiliser=bogus", "--stabiliser", "bogus"),
        ("modes", "--schedule=bogus", "--stabiliser", "active", "--schedule", "bogus"),
        ("modes", "--unknown-option", "--speed", "5"),
        ("solve", "--intervals=0", good["problem"], "--intervals", "0", "--out", "{o}"),
        ("solve", "--intervals=-5", good["problem"], "--intervals", "-5", "--out", "{o}"),
        ("solve", "--intervals=1.5", good["problem"], "--intervals", "1.5", "--out", "{o}"),
        ("solve", "--intervals=abc", good["problem"], "--intervals", "abc", "--out", "{o}"),
        ("solve", "--intervals=400-digits", good["problem"], "--intervals", str(HUGE_INT),
         "--out", "{o}"),
        ("solve", "--intervals=1e6", good["problem"], "--intervals", "1000000", "--out", "{o}"),
        ("solve", "--method=bogus", good["problem"], "--method", "bogus", "--out", "{o}"),
        ("solve", "--intervals-on-lmi-sizing", good["lmi_sizing"], "--intervals", "5",
         "--out", "{o}"),
        ("solve", "--method-on-lmi-sizing", good["lmi_sizing"], "--method", "collocation",
         "--out", "{o}"),
        ("study", "--workers=-1", "run", good["study"], "--workers", "-1", "--out", "{o}"),
        ("study", "--scheduler=no-address", "run", good["study"], "--scheduler", "localhost",
         "--out", "{o}"),
        ("study", "--scheduler=no-port", "run", good["study"], "--scheduler", "tcp://",
         "--out", "{o}"),     # these three failed inside Dask, exit 3 (session 22)
        ("study", "--scheduler=unknown-scheme", "run", good["study"], "--scheduler",
         "xyz://host:1", "--out", "{o}"),
        ("study", "--workers-with-scheduler", "run", good["study"], "--workers", "2",
         "--scheduler", "tcp://host:8786", "--out", "{o}"),
        ("report", "--scheduler=no-address", "paper", "--scheduler", "localhost", "--out",
         "{o}"),
        ("report", "--scheduler=port-out-of-range", "paper", "--scheduler", "tcp://host:99999",
         "--out", "{o}"),
        ("report", "--workers=0", "paper", "--workers", "0", "--out", "{o}"),
        ("report", "--workers=17", "paper", "--workers", "17", "--out", "{o}"),
        ("report", "--workers=abc", "paper", "--workers", "abc", "--out", "{o}"),
        ("report", "--only=missing", "paper", "--folder", "{d}/report-ok", "--only",
         "no_such_study", "--out", "{o}"),
        ("report", "--only=traversal", "paper", "--folder", "{d}/report-ok", "--only",
         "../../etc/passwd", "--out", "{o}"),
        ("report", "--folder=missing", "paper", "--folder", "{d}/nowhere", "--out", "{o}"),
        ("report", "--folder=file", "paper", "--folder", "{d}/plain.txt", "--out", "{o}"),
        ("report-design", "--stabiliser=magic", *DESIGN[1:], "--stabiliser", "magic",
         "--out", "{o}"),
        ("report-design", "--speeds=abc", *DESIGN[1:], "--speeds", "abc", "--out", "{o}"),
        ("report-design", "--speeds=reversed", *DESIGN[1:], "--speeds", "30:5", "--out", "{o}"),
        ("report-design", "--speeds=nan", *DESIGN[1:], "--speeds", "nan:30", "--out", "{o}"),
        ("report-design", "--speeds=zero", *DESIGN[1:], "--speeds", "0:30", "--out", "{o}"),
        ("report-design", "--speeds=huge", *DESIGN[1:], "--speeds", "1:1e9", "--out", "{o}"),
        ("report-design", "--workers=0", *DESIGN[1:], "--workers", "0", "--out", "{o}"),
        ("report-design", "--vehicle=missing", "design", "--vehicle", "{d}/nowhere.toml",
         "--out", "{o}"),
        ("bench", "--speeds=0", "--speeds", "0"),
        ("bench", "--speeds=-1", "--speeds", "-1"),
        ("bench", "--speeds=100001", "--speeds", "100001"),
        ("bench", "--speeds=abc", "--speeds", "abc"),
        ("bench", "--repeats=0", "--repeats", "0"),
        ("bench", "--repeats=101", "--repeats", "101"),
        ("bench", "--repeats=nan", "--repeats", "nan"),
        ("study-run", "--set=no-equals", "study", "run", good["study"], "--set", "points",
         "--out", "{o}"),
        ("study-run", "--set=empty-key", "study", "run", good["study"], "--set", "=5",
         "--out", "{o}"),
        ("study-run", "--set=points-nan", "study", "run", good["study"], "--set", "points=nan",
         "--out", "{o}"),
        ("study-run", "--set=points-true", "study", "run", good["study"], "--set",
         "points=true", "--out", "{o}"),
        ("study-run", "--set=points-400-digits", "study", "run", good["study"], "--set",
         f"points={HUGE_INT}", "--out", "{o}"),
        ("study-run", "--set=unknown", "study", "run", good["study"], "--set", "turbo=1",
         "--out", "{o}"),
        ("study-run", "--set=deep", "study", "run", good["study"], "--set",
         "points=" + "[" * 5000 + "]" * 5000, "--out", "{o}"),
        ("study-run", "--vehicle=bogus", "study", "run", good["study"], "--vehicle", "nope",
         "--out", "{o}"),
        ("study-list", "--folder=missing", "study", "list", "--folder", "{d}/nowhere"),
        ("study-list", "--folder=file", "study", "list", "--folder", "{d}/plain.txt"),
        ("vehicle-show", "--vehicle=bogus", "vehicle", "show", "no_such_bike"),
        ("vehicle-check", "--vehicle=traversal", "vehicle", "check", "../../../etc/passwd"),
    ]
    # the entries of the study and vehicle sub-commands spell their two words themselves
    prefixes = {"study-run": (), "study-list": (), "vehicle-show": (), "vehicle-check": (),
                "report-design": ("report",), "export": ()}
    for verb, label, *argv in out_of_range:
        c.add(f"{verb}{label}", *prefixes.get(verb, (verb,)), *argv)


# ---------------------------------------------------------------------------------------------
# output paths: an existing file for a folder, a folder for a file, a path under a file, a
# place nobody may write (/proc: permission bits do not stop root, /proc does)

def _output_cases(c: _Corpus, good: dict[str, str]) -> None:
    folder_targets = {"existing-file": "{d}/plain.txt", "under-file": "{d}/plain.txt/out",
                      "unwritable": "/proc/gyrodesign-out"}
    file_targets = {"existing-folder": "{d}/adir.toml", "under-file": "{d}/plain.txt/x.toml",
                    "unwritable": "/proc/gyrodesign.json"}
    folder_verbs = {
        "modes": ("modes", "--speeds", "1:2:2", "--out"),
        "simulate": ("simulate", "--out"),
        "study-run": ("study", "run", good["study"], "--out"),
        "solve": ("solve", good["problem"], "--out"),
        "solve-lmi": ("solve", good["lmi_sizing"], "--out"),
        "synthesise": ("synthesise", good["synthesis"], "--out"),
        "report": (*REPORT, "--out"),
        "report-design": (*DESIGN, "--out"),
        "export": (*EXPORT, "--out"),
    }
    file_verbs = {
        "vehicle-show": ("vehicle", "show", "reference", "--out"),
        "certify": ("certify", "--speeds", "20:21", "--out"),
        "modes-plot": ("modes", "--speeds", "1:2:2", "--plot"),
    }
    for verb, argv in folder_verbs.items():
        for label, target in folder_targets.items():
            c.add(f"{verb}--out={label}", *argv, target)
    for verb, argv in file_verbs.items():
        for label, target in file_targets.items():
            c.add(f"{verb}--out={label}", *argv, target)


# ---------------------------------------------------------------------------------------------
# study files

def _study_dict() -> dict:
    """A small valid study (Figure 1b's, 19 points): the base every hostile study changes."""
    study = _toml("studies/fig01b_gyroscopic_torque.toml")
    study["settings"]["points"] = 19
    return study


def _renamed(study: dict, name: str) -> dict:
    """``study`` with its first variant, and the checks of it, called ``name``."""
    first = study["variants"][0]["name"]
    out = _set(study, "variants.0.name", name)
    for check in out["checks"]:
        if check.get("variant") == first:
            check["variant"] = name
    return out


def _study_cases(c: _Corpus) -> dict[str, str]:
    base = _study_dict()
    good = c.file("studies/good_study.toml", base)
    variants = copy.deepcopy(base["variants"])
    bad = {
        "kind-bogus": _set(base, "kind", "magic"),
        "kind-5": _set(base, "kind", 5),
        "title-5": _set(base, "title", 5),
        "unknown-key": _set(base, "colour", "red"),
        "vehicle-5": _set(base, "vehicle", 5),
        "vehicle-missing": _set(base, "vehicle", "no_such_bike.toml"),
        "vehicle-directory": _set(base, "vehicle", "."),
        "points-string": _set(base, "settings.points", "many"),
        "points-true": _set(base, "settings.points", True),
        "points-nan": _set(base, "settings.points", NAN),
        "points-400-digits": _set(base, "settings.points", HUGE_INT),
        "points-0": _set(base, "settings.points", 0),
        "swing-rate-nan": _set(base, "settings.swing_rate", NAN),
        "swing-rate-1e300": _set(base, "settings.swing_rate", 1e300),
        "settings-string": _set(base, "settings", "x"),
        "variants-string": _set(base, "variants", "x"),
        "variants-empty": _set(base, "variants", []),
        "variant-case-collision": _set(base, "variants", variants + [
            {"name": "Single", "stabiliser": "free"}]),
        "variant-duplicate": _set(base, "variants", variants + [
            {"name": "single", "stabiliser": "free"}]),
        "variant-stabiliser-bogus": _set(base, "variants.0.stabiliser", "rocket"),
        "variant-overrides-string": _set(base, "variants.1.overrides", "x"),
        "variant-overrides-nan": _set(base, "variants.1.overrides",
                                      {"gyroscope.mass": NAN}),
        "variant-overrides-unknown": _set(base, "variants.1.overrides", {"turbo.boost": 1.0}),
        "variant-overrides-bool": _set(base, "variants.1.overrides", {"gyroscope.mass": True}),
        "checks-5": _set(base, "checks", 5),
        "check-tolerance-string": _set(base, "checks.0.tolerance", "tight"),
        "check-tolerance-true": _set(base, "checks.0.tolerance", True),
        "check-tolerance-nan": _set(base, "checks.0.tolerance", NAN),
        "check-tolerance-list": _set(base, "checks.0.tolerance", [1e-4]),
        "check-variant-5": _set(base, "checks.0.variant", 5),
        "check-variant-missing": _set(base, "checks.0.variant", "triple"),
        "check-type-bogus": _set(base, "checks.0.type", "vibes"),
        "check-claim-missing": _drop(base, "checks.0.claim"),
        "check-unknown-parameter": _set(base, "checks.0.colour", "red"),
    }
    # uncertain fields in the studies that take them, each refused when the study is read
    certificate, monte_carlo = (_toml(f"studies/{name}.toml") for name in (
        "certificate_table2_box", "monte_carlo_table2_cornering"))
    for kind, study in (("certificate", certificate), ("monte-carlo", monte_carlo)):
        bad.update({
            f"{kind}-uncertain-no-field": _set(study, "settings.uncertain", ["rider.mas=1:2"]),
            f"{kind}-uncertain-empty": _set(study, "settings.uncertain", ["rider.mass=40:30"]),
            f"{kind}-uncertain-out-of-range": _set(study, "settings.uncertain",
                                                   ["rider.mass=-1:30"]),
            f"{kind}-uncertain-text": _set(study, "settings.uncertain", ["rider.lean=0:1"]),
            f"{kind}-uncertain-number": _set(study, "settings.uncertain", 5),
            f"{kind}-uncertain-list-of-numbers": _set(study, "settings.uncertain", [5]),
        })
    bad["monte-carlo-uncertain-none"] = _set(monte_carlo, "settings.uncertain", [])
    bad["monte-carlo-samples-0"] = _set(monte_carlo, "settings.samples", 0)
    bad["monte-carlo-sampler-bogus"] = _set(monte_carlo, "settings.sampler", "halton")
    bad["monte-carlo-workers--1"] = _set(monte_carlo, "settings.workers", -1)
    bad["monte-carlo-workers-text"] = _set(monte_carlo, "settings.workers", "many")
    design_map = _toml("studies/map_passive_momentum_stiffness.toml")
    bad["design-map-workers-65"] = _set(design_map, "settings.workers", 65)
    bad["design-map-z-string"] = _set(design_map, "settings.z", "alpha")
    bad["certificate-uncertain-five"] = _set(certificate, "settings.uncertain", [
        f"{f}=-10%:+10%" for f in ("rider.mass", "rear_tyre.cornering_stiffness",
                                   "front_tyre.cornering_stiffness", "rear_tyre.relaxation_length",
                                   "front_tyre.relaxation_length")])
    bad["monte-carlo-outcome-bogus"] = _set(monte_carlo, "checks.0.outcome", "exploded")
    bad["certificate-verdict-bogus"] = _set(certificate, "checks.0.verdict", "maybe")
    for label, data in bad.items():
        path = c.file(f"studies/{label}.toml", data)
        c.add(f"study-run/{label}", "study", "run", path, "--out", "{o}")
    # a variant's name is only slugged into file names ("../../x" writes *_x.csv in --out):
    # accepted
    for label, name in (("path", "../../x"), ("markup", "<img src=x onerror=alert(1)>")):
        path = c.file(f"studies/variant-{label}-name.toml",
                      _renamed(_toml("studies/fig01b_gyroscopic_torque.toml"), name))
        c.add(f"study-run/variant-{label}-name", "study", "run", path, "--out", "{o}", code=0,
              computes=True)
    unsafe = {"dots": "...", "markup": 'x"><img src=x onerror=alert(1)>',
              "leading-dash": "-rf", "space": "my study"}
    for label, stem in unsafe.items():
        path = c.file(f"unsafe/{stem}.toml", base)
        c.add(f"study-run/unsafe-name-{label}", "study", "run", path, "--out", "{o}")
    c.file("report-ok/good_study.toml", base)   # REPORT's folder: one good study
    # the report checks every study before running any: a bad one among good ones stops it
    for label in ("check-tolerance-string", "variant-case-collision", "points-nan"):
        folder = f"report-{label}"
        c.file(f"{folder}/good_study.toml", base)
        c.file(f"{folder}/{label}.toml", bad[label])
        c.add(f"report/folder-with-{label}", "report", "paper", "--folder", "{d}/" + folder,
              "--out", "{o}")
        c.add(f"report/only-{label}", "report", "paper", "--folder", "{d}/" + folder,
              "--only", label, "--out", "{o}")
    # an earlier run's timings.json (the report's own cache: a broken one is ignored)
    for label, text in (("not-json", "{not json"), ("list", "[1, 2]"),
                        ("studies-number", '{"studies": 5}'), ("binary", b"\xff\xfe\x00")):
        c.file(f"report-timings/{label}/timings.json", text)
        c.add(f"report/corrupt-timings-{label}", *REPORT, "--quick", "--workers", "1",
              "--quiet", "--out", "{d}/report-timings/" + label, code=0, computes=True)
    c.file("report-unsafe/....toml", base)
    c.add("report/folder-with-unsafe-name", "report", "paper", "--folder", "{d}/report-unsafe",
          "--out", "{o}")
    return {"study": good}


# ---------------------------------------------------------------------------------------------
# problem files (solve, synthesise)

def _problem_cases(c: _Corpus) -> dict[str, str]:
    ocp = _toml("problems/standstill_recovery.toml")
    syn = _toml("problems/synthesis_limits.toml")
    lmi = _toml("problems/lmi_min_angular_momentum.toml")
    good = {"problem": c.file("problems/good_ocp.toml", ocp),
            "synthesis": c.file("problems/good_synthesis.toml", syn),
            "lmi_sizing": c.file("problems/good_lmi_sizing.toml", lmi)}
    for verb, base in (("solve", ocp), ("synthesise", syn), ("solve-lmi", lmi)):
        bad = {
            "overrides-string": _set(base, "overrides", "x"),
            "overrides-nan": _set(base, "overrides", {"rear_frame.mass": NAN}),
            "overrides-unknown": _set(base, "overrides", {"turbo.boost": 1.0}),
            "overrides-bool": _set(base, "overrides", {"rear_frame.mass": True}),
            "vehicle-5": _set(base, "vehicle", 5),
            "vehicle-missing": _set(base, "vehicle", "no_such_bike.toml"),
            "kind-bogus": _set(base, "kind", "magic"),
            "kind-5": _set(base, "kind", 5),
            "title-list": _set(base, "title", [1]),
            "unknown-table": _set(base, "turbo", {"boost": 1.0}),
            "limits-torque-true": _set(base, "limits.swing_torque", True),
            "limits-torque-nan": _set(base, "limits.swing_torque", NAN),
            "limits-angle-400-digits": _set(base, "limits.swing_angle_deg", HUGE_INT),
            "limits-string": _set(base, "limits", "tight"),
        }
        if verb == "solve":
            bad.update({
                "intervals-0": _set(base, "transcription.intervals", 0),
                "intervals--5": _set(base, "transcription.intervals", -5),
                "intervals-true": _set(base, "transcription.intervals", True),
                "intervals-nan": _set(base, "transcription.intervals", NAN),
                "method-5": _set(base, "transcription.method", 5),
                "duration-nan": _set(base, "scenario.duration", NAN),
                "duration-1e300": _set(base, "scenario.duration", 1e300),
                "speed-true": _set(base, "scenario.speed", True),
            })
        else:
            bad.update({
                "speeds-nan": _set(base, "region.speeds", "nan:60"),
                "speeds-5": _set(base, "region.speeds", 5),
                "nodes-0": _set(base, "design.nodes", 0),
                "nodes-true": _set(base, "design.nodes", True),
                "uncertain-string": _set(base, "uncertain", "rider.scaled_mass=30:40"),
                "uncertain-no-field": _set(base, "uncertain", ["rider.mas=30:40"]),
                "uncertain-empty": _set(base, "uncertain", ["rider.mass=40:30"]),
                "uncertain-out-of-range": _set(base, "uncertain", ["rider.mass=-5:40"]),
                "uncertain-five": _set(base, "uncertain", [f"{t}_tyre.{f}=-20%:+20%" for t, f in (
                    ("rear", "cornering_stiffness"), ("front", "cornering_stiffness"),
                    ("rear", "relaxation_length"), ("front", "relaxation_length"),
                    ("rear", "camber_stiffness"))]),
                "box-pieces-9": _set(base, "design.box_pieces", 9),
            })
        if verb == "solve-lmi":
            bad.update({
                "momentum-reversed": _set(base, "sizing.angular_momentum", [400.0, 1.0]),
                "momentum-nan": _set(base, "sizing.angular_momentum", [NAN, 400.0]),
                "tolerance-nan": _set(base, "sizing.tolerance", NAN),
                "tolerance-0": _set(base, "sizing.tolerance", 0.0),
            })
        argv = ("synthesise",) if verb == "synthesise" else ("solve",)
        for label, data in bad.items():
            path = c.file(f"problems/{verb}-{label}.toml", data)
            c.add(f"{verb}/{label}", *argv, path, "--out", "{o}")
    c.add("synthesise/kind-ocp", "synthesise", good["problem"], "--out", "{o}")
    c.add("solve/kind-synthesis", "solve", good["synthesis"], "--out", "{o}")
    return good


# ---------------------------------------------------------------------------------------------
# gain schedules (JSON) and manoeuvre files

def _schedule_cases(c: _Corpus) -> None:
    valid = json.loads((c.root / "table2.json").read_text()) if (c.root / "table2.json").exists() \
        else None
    schedules = {
        "list-of-lists": "[[1,2]]", "number": "42", "empty-object": "{}", "string": '"x"',
        "null": "null", "deep": "[" * 100000 + "]" * 100000,
        "nan-speed": '{"speeds": [NaN, 1.0], "accelerations": [0.0], "states": [], "gains": []}',
        "gains-string": '{"speeds": [0.5, 80.0], "accelerations": [0.0], "states": ["roll"], '
                        '"gains": "big"}',
        "truncated": '{"speeds": [0.5, 80',
    }
    if valid is not None:
        schedules["gains-nan"] = json.dumps(_set(valid, "gains.0.0", NAN))
        schedules["gains-true"] = json.dumps(_set(valid, "gains.0.0", True))
        schedules["gains-1e308"] = json.dumps(_set(valid, "gains.0.0", 1e308))
        schedules["speeds-unsorted"] = json.dumps(_set(valid, "speeds",
                                                        list(reversed(valid["speeds"]))))
        schedules["gains-short"] = json.dumps(_set(valid, "gains", valid["gains"][:1]))
        schedules["states-bogus"] = json.dumps(_set(valid, "states.0", "warp"))
    for label, text in schedules.items():
        path = c.file(f"schedules/{label}.json", text)
        c.add(f"modes-schedule-json/{label}", "modes", "--stabiliser", "active", "--schedule", path,
              "--speeds", "1:2:2")
        c.add(f"certify-schedule-json/{label}", "certify", "--schedule", path, "--speeds", "20:21")
        c.add(f"simulate-schedule-json/{label}", "simulate", "--stabiliser", "active", "--schedule",
              path, "--out", "{o}")
        c.add(f"export-schedule-json/{label}", "export", "controller", path, "--out", "{o}")


def _manoeuvre_cases(c: _Corpus) -> None:
    base = {"speed": 10.0, "duration": 1.0}
    manoeuvres = {
        "speed-true": {**base, "speed": True}, "speed-nan": {**base, "speed": NAN},
        "speed-string": {**base, "speed": "fast"},
        "duration-100000": {**base, "duration": 1e5},
        "duration-400-digits": {**base, "duration": HUGE_INT},
        "roll-true": {**base, "roll_deg": True}, "unknown-key": {**base, "turbo": 1.0},
        "missing-speed": {"duration": 1.0}, "name-5": {**base, "name": 5},
    }
    for label, table in manoeuvres.items():
        path = c.file(f"manoeuvres/{label}.toml", {"manoeuvre": table})
        c.add(f"simulate-manoeuvre/{label}", "simulate", "--manoeuvre", path, "--out", "{o}")
    c.add("simulate-manoeuvre/no-table",
          "simulate", "--manoeuvre", c.file("manoeuvres/no-table.toml", base), "--out", "{o}")
    c.add("simulate-manoeuvre/file-and-option", "simulate", "--manoeuvre",
          c.file("manoeuvres/good.toml", {"manoeuvre": base}), "--speed", "5", "--out", "{o}")


def _base_cases(c: _Corpus, good: dict[str, str]) -> None:
    """The command lines the bad cases change one thing of, unchanged: each must pass every
    check and reach its computation, so that a bad case fails for its own reason."""
    bases = {
        "modes": (("modes", "--speeds", "1:2:2"), "vehicle_modes"),
        "simulate": (("simulate", "--duration", "0.1", "--out", "{o}"), "tune_rider"),
        "certify": (("certify", "--speeds", "20:21"), "lpv_form"),
        "certify-jerk": (("certify", "--speeds", "20:21", "--accel", "-1:0", "--jerk", "1"),
                         "lpv_form"),
        "study-run": (("study", "run", good["study"], "--out", "{o}"), "run_study"),
        "solve": (("solve", good["problem"], "--out", "{o}"), "run_problem"),
        "solve-lmi": (("solve", good["lmi_sizing"], "--out", "{o}"), "minimum_momentum_lmi"),
        "synthesise": (("synthesise", good["synthesis"], "--out", "{o}"), "synthesise"),
        "report": ((*REPORT, "--out", "{o}"), "run_report"),
        "report-design": ((*DESIGN, "--out", "{o}"), "design_choices"),
        "report-design-active": ((*DESIGN, "--stabiliser", "active", "--speeds", "1:30",
                                  "--out", "{o}"), "design_choices"),
        "export": ((*EXPORT, "--out", "{o}"), "discrete_controller"),
        "export-observer": ((*EXPORT, "--observer", "--rate", "250", "--speeds", "1:30",
                             "--torque-limit", "150", "--swing-limit", "60", "--out", "{o}"),
                            "discrete_controller"),
        "export-schedule-json": (("export", "controller", "{d}/table2.json", "--out", "{o}"),
                                 "discrete_controller"),
        "explore": (("explore", "--no-browser", "--port", "0"), "start_server"),
        "bench": (("bench", "--speeds", "10"), "run_benchmarks"),
        "modes-schedule-json": (("modes", "--stabiliser", "active", "--schedule",
                                 "{d}/table2.json", "--speeds", "1:2:2"), "vehicle_modes"),
        "certify-schedule-json": (("certify", "--schedule", "{d}/table2.json", "--speeds",
                                   "20:21"), "lpv_form"),
        "simulate-manoeuvre": (("simulate", "--manoeuvre", "{d}/manoeuvres/good.toml",
                                "--out", "{o}"), "tune_rider"),
    }
    for label, (argv, computation) in bases.items():
        c.add(f"base/{label}", *argv, code=0, reaches=computation)
    # vehicle list reads nothing: an option it does not have is a usage error
    c.add("vehicle-list/unknown-option", "vehicle", "list", "--bogus")
    c.add("base/vehicle-list", "vehicle", "list", "--json", code=0, computes=True)
    # the reference as the vehicle cases write it, unchanged: valid
    c.add("base/vehicle-check", "vehicle", "check", c.file("vehicles/reference.toml",
                                                           _reference()), code=0)


# a calibration file that passes every check (issue 17): two fields, two targets
CALIBRATION = {
    "title": "corpus calibration", "vehicle": "reference",
    "field": [{"name": "aerodynamics.pressure_centre.1", "low": 0.3, "high": 1.2},
              {"name": "rider.lean_stiffness", "low": 100.0, "high": 3000.0, "log": True}],
    "target": [{"kind": "critical_speed", "mode": "capsize", "speed": [70.0, 78.0],
                "value": 74.0, "tolerance": 0.05},
               {"kind": "eigenvalue", "mode": "wobble", "speed": 60.0, "value": [-3.0, 48.0],
                "tolerance": 0.1}]}


def _calibration_cases(c: _Corpus) -> None:
    """Calibration files wrong in one thing each: refused before any eigenvalue is computed."""
    base = CALIBRATION
    bad = {
        "unknown-key": _set(base, "turbo", 1),
        "no-fields": _drop(base, "field"),
        "fields-table": _set(base, "field", {"name": "x"}),
        "field-unknown": _set(base, "field.0.name", "rear_tyre.grip"),
        "field-a-string": _set(base, "field.0.name", "rider.lean"),
        "field-name-5": _set(base, "field.0.name", 5),
        "field-low-true": _set(base, "field.0.low", True),
        "field-low-nan": _set(base, "field.0.low", NAN),
        "field-bounds-reversed": _set(base, "field.0.high", 0.1),
        "field-outside-range": _set(base, "field.0.high", 50.0),
        "field-log-zero": _set(base, "field.1.low", 0.0),
        "field-log-string": _set(base, "field.1.log", "yes"),
        "field-twice": _set(base, "field.1.name", "aerodynamics.pressure_centre.1"),
        "field-unknown-key": _set(base, "field.0.step", 0.1),
        "no-targets": _drop(base, "target"),
        "target-kind": _set(base, "target.0.kind", "magic"),
        "target-mode": _set(base, "target.0.mode", "shimmy"),
        "target-mode-markup": _set(base, "target.0.mode", MARKUP),
        "target-speed-reversed": _set(base, "target.0.speed", [78.0, 70.0]),
        "target-speed-above-80": _set(base, "target.0.speed", [70.0, 200.0]),
        "target-speed-pair-for-eigenvalue": _set(base, "target.1.speed", [50.0, 60.0]),
        "target-eigenvalue-scalar": _set(base, "target.1.value", 48.0),
        "target-tolerance-zero": _set(base, "target.0.tolerance", 0.0),
        "target-tolerance-400-digits": _set(base, "target.0.tolerance", HUGE_INT),
        "target-weight-nan": _set(base, "target.0.weight", NAN),
        "target-band-reversed": _set(_set(base, "target.0.kind", "frequency_band"),
                                     "target.0.value", [9.0, 7.0]),
        "starts-0": _set(base, "starts", 0),
        "starts-true": _set(base, "starts", True),
        "vehicle-5": _set(base, "vehicle", 5),
        "overrides-string": _set(base, "overrides", "x"),
    }
    for name, data in bad.items():
        c.add(f"calibrate/{name}", "calibrate", c.file(f"calibrations/{name}.toml", data),
              "--out", "{o}")
    good = c.file("calibrations/good.toml", base)
    c.add("calibrate/out-under-file", "calibrate", good, "--out", "{d}/plain.txt/out")
    c.add("calibrate/vehicle-binary", "calibrate", good, "--vehicle", "{d}/bin.toml")
    c.add("base/calibrate", "calibrate", good, "--out", "{o}", code=0,
          reaches="vehicle_modes")


def _verify(c: _Corpus, bad: dict[str, str]) -> None:
    """Certificate files for ``verify`` that are no certificate: each bad file, JSON of the
    wrong shape, an older format, a certificate with keys missing or of the wrong type.  The
    forged certificates (well formed, refused with the reason, exit 1) need a genuine one to
    start from and are in ``tests/robust/test_forged_certificates.py``."""
    for name, path in bad.items():
        c.add(f"verify/{name}", "verify", path)
    shapes = {"list": [], "number": 42, "string": "cert", "null": None, "empty-object": {},
              "other-format": {"format": "someone else's"},
              "format-not-string": {"format": 2},
              "version-1": {"format": "gyrodesign certificate 1", "P": None},
              "keys-missing": {"format": "gyrodesign certificate 2"},
              "nan-everywhere": {"format": "gyrodesign certificate 2", "vehicle": NAN}}
    for name, data in shapes.items():
        path = c.file(f"verify/{name}.json", json.dumps(data))
        c.add(f"verify/{name}", "verify", path)
    c.add("verify/json-deep", "verify",
          c.file("verify/deep.json", "[" * 100000 + "]" * 100000))
    c.add("verify/json-huge-number", "verify",
          c.file("verify/huge.json", '{"format": "gyrodesign certificate 2", "margin": '
                 + "9" * 400 + "}"))
    c.add("verify/vehicle-missing", "verify", c.file("verify/v.json", "{}"), "--vehicle",
          "{d}/missing.toml")


# ---------------------------------------------------------------------------------------------

def cases(root: Path) -> list[Case]:
    """Write the corpus's files under ``root`` and return its cases."""
    from gyrodesign.stabilisers.active import active_vehicle, resolve_schedule
    from gyrodesign.vehicle import load_vehicle

    c = _Corpus(Path(root))
    c.root.mkdir(parents=True, exist_ok=True)
    resolve_schedule(active_vehicle(load_vehicle("reference")), "table2").save(
        c.root / "table2.json")
    ref = _reference()
    bad = _bad_files(c)
    good = {**_study_cases(c), **_problem_cases(c)}
    _bad_file_cases(c, bad, good)
    _vehicle_elsewhere(c, _vehicle_cases(c, ref), good)
    _text_cases(c, ref, good)
    _option_cases(c, good)
    _output_cases(c, good)
    _schedule_cases(c)
    _manoeuvre_cases(c)
    _base_cases(c, good)
    _verify(c, bad)
    _calibration_cases(c)
    return c.cases


if __name__ == "__main__":
    target = Path(sys.argv[1] if len(sys.argv) > 1 else "hostile-corpus")
    found = cases(target)
    (target / "cases.json").write_text(json.dumps([asdict(k) for k in found], indent=1))
    counts: dict[str, int] = {}
    for k in found:
        counts[k.verb] = counts.get(k.verb, 0) + 1
    print(f"{len(found)} cases in {target}: " + ", ".join(f"{v} {n}" for v, n in
                                                        sorted(counts.items())))
