"""What the CLI prints and how: the Rich consoles, user text made safe, spinners and
progress bars, the --json output.

Where no bar can be drawn (a pipe, a CI log, ssh without a terminal) progress goes to
stderr as lines instead: one per step, or per tenth of the steps when there are more than
ten, and a spinner's latest text at most every ``QUIET_INTERVAL_S`` seconds, so that a long
command is never silent and stdout keeps only the result (``--json`` stays one document)."""

from __future__ import annotations

import contextlib
import json
import time

from rich.console import Console

from ..text import plain

__all__ = ["console", "errors", "error_line", "print_json", "progress_bar", "safe", "spinner",
           "toml_safe"]

QUIET_INTERVAL_S = 10.0   # s between a spinner's progress lines when not on a terminal
# emoji off: a name with ":warning:" is text; user text goes through safe before printing
console = Console(emoji=False)
errors = Console(stderr=True, soft_wrap=True, emoji=False)  # one line per error, however long


def safe(text) -> str:
    """``text`` (a name, title or message from a file or the command line) as Rich markup
    that prints exactly as written: control characters removed (a raw ESC could set the
    window title or clear the screen), ``[...]`` escaped (``[/bold]`` would crash Rich,
    ``[link=...]`` would render a link)."""
    from rich.markup import escape

    return escape(plain(text))


def toml_safe(text: str) -> str:
    """TOML text with the C1 control characters tomlkit writes raw (U+0080-U+009F: a terminal
    may take U+009B for CSI) as \\u escapes: the same string to a TOML reader, since they can
    only occur inside its basic strings."""
    return "".join(f"\\u{ord(ch):04x}" if 0x80 <= ord(ch) < 0xA0 else ch for ch in text)


def error_line(message) -> None:
    """One line on stderr, ``error: <message>``: the form every failure of the CLI takes."""
    errors.print(f"[bold red]error:[/] {safe(message)}", highlight=False)


class _Silent:
    """What ``_status`` yields with --quiet: progress updates go nowhere."""

    def update(self, text: str) -> None:
        pass


class _Spinner:
    """What ``_status`` yields: a Rich spinner whose progress texts (from the library: they
    may hold names) are made safe like any other user text."""

    def __init__(self, status):
        self.status = status

    def update(self, text: str) -> None:
        self.status.update(safe(text))


class _Lines:
    """Progress where no spinner or bar can be drawn: lines on stderr (module text)."""

    def __init__(self, description: str, total: int | None = None):
        self.description, self.total, self.done = description, total, 0
        self.last = time.monotonic()

    def _line(self, text: str) -> None:
        errors.print(safe(text), highlight=False)
        self.last = time.monotonic()

    def update(self, text: str) -> None:
        """A spinner's progress text: shown when ``QUIET_INTERVAL_S`` have passed."""
        if time.monotonic() - self.last >= QUIET_INTERVAL_S:
            self._line(f"{self.description}: {text}")

    def __call__(self, name) -> None:
        """A progress bar's step ``name`` done: a line per step, or per tenth of them."""
        self.done += 1
        total = max(self.total or 1, 1)
        if total <= 10 or self.done * 10 // total > (self.done - 1) * 10 // total:
            self._line(f"{self.description}: {self.done}/{total} {name}")


@contextlib.contextmanager
def spinner(quiet: bool, text: str):
    """A Rich spinner showing ``text`` (``.update(text)`` shows progress), progress lines on
    stderr when not on a terminal, or with --quiet nothing."""
    if quiet:
        yield _Silent()
        return
    if not console.is_terminal:
        yield _Lines(text)
        return
    with console.status(safe(text)) as status:
        yield _Spinner(status)


def print_json(data) -> None:
    """The --json output: one JSON document on stdout (json escapes control characters)."""
    print(json.dumps(data, indent=1))


def progress_bar(total: int, quiet: bool, description: str):
    """A Rich progress bar on a terminal, progress lines on stderr when not, nothing with
    --quiet.  The description and the names shown are escaped: a study's "[/bold]" is text,
    not markup."""
    from contextlib import nullcontext

    from rich.progress import Progress

    if quiet:
        return nullcontext(lambda name: None)
    if not console.is_terminal:
        return nullcontext(_Lines(description, total))

    class _Bar:
        def __enter__(self):
            self.progress = Progress(console=console, transient=True)
            self.progress.start()
            self.task = self.progress.add_task(safe(description), total=total)
            return lambda name: self.progress.update(
                self.task, advance=1, description=safe(f"{description}: {name}"))

        def __exit__(self, *exc):
            self.progress.stop()

    return _Bar()
