"""Progress display of the command line: a text stream that turns the pipeline's progress lines
into one updating bar.

The stages and Snakemake already print their progress as lines (``[simulate] <robot>: t = 1.25 /
4.00 s``, ``[fddp] iter 12 cost ...``, ``7 of 40 steps (18%) done``). :class:`ProgressStream`
reads those lines, recognises them by :data:`PATTERNS` and draws a bar for them; every other line
passes through unchanged. On a terminal the bar is redrawn in place (carriage return); into a file
or a pipe a short status line is printed every 10 % (every 10 iterations), so a log stays
readable.
"""
from __future__ import annotations

import io
import re
import sys
from dataclasses import dataclass


@dataclass(frozen=True)
class Pattern:
    """A progress line: ``regex`` with groups ``done`` and (optional) ``total``; ``label``."""
    label: str
    regex: re.Pattern


PATTERNS = (
    Pattern("build", re.compile(r"(?P<done>\d+) of (?P<total>\d+) steps \(\d+%\) done")),
    Pattern("simulate", re.compile(
        r"\[simulate\] (?P<what>\S+): t = (?P<done>[0-9.]+) / (?P<total>[0-9.]+) s")),
    Pattern("solve", re.compile(r"\[(?P<what>fddp|constrained)\] iter\s+(?P<done>\d+)")),
)


def bar(fraction: float, width: int = 30) -> str:
    """``[#########.....]`` for ``fraction`` in [0, 1] (clipped)."""
    filled = int(round(max(0.0, min(1.0, fraction)) * width))
    return "[" + "#" * filled + "." * (width - filled) + "]"


def status(pattern: Pattern, match: re.Match) -> tuple:
    """(status text, step) of one recognised progress line; ``step`` changes every 10 % (every
    10 iterations when there is no known end): a log gets one line per step."""
    groups = match.groupdict()
    done = groups["done"]
    total = groups.get("total")
    what = groups.get("what")
    head = f"{pattern.label}{' ' + what if what else ''}"
    if total is None:  # iterations: no known end
        return f"{head}: iteration {done}", (head, int(done) // 10)
    fraction = float(done) / float(total) if float(total) > 0 else 1.0
    unit = " s" if pattern.label == "simulate" else ""
    text = f"{head} {bar(fraction)} {done}/{total}{unit} ({100 * fraction:.0f}%)"
    return text, (head, total, int(100 * fraction) // 10)


class ProgressStream(io.TextIOBase):
    """A writable text stream: progress lines become a bar on ``out``, other lines pass.

    ``tty`` (default: ``out.isatty()``) selects the in-place bar; ``quiet`` drops every line
    that is not progress (the full text then goes only to ``log``, an open text file, if any).
    """

    def __init__(self, out=None, tty: bool | None = None, quiet: bool = False, log=None):
        self.out = out if out is not None else sys.stderr
        self.tty = self.out.isatty() if tty is None else tty
        self.quiet = quiet
        self.log = log
        self._buffer = ""
        self._bar_shown = False
        self._last = None

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        self._buffer += text
        while "\n" in self._buffer:
            line, self._buffer = self._buffer.split("\n", 1)
            self.line(line)
        return len(text)

    def flush(self) -> None:
        self.out.flush()
        if self.log is not None:
            self.log.flush()

    def close_bar(self) -> None:
        """End an in-place bar with a newline (before other text, and at the end)."""
        if self._bar_shown:
            self.out.write("\n")
            self._bar_shown = False

    def line(self, line: str) -> None:
        """Handle one complete line (without its newline)."""
        if self.log is not None:
            self.log.write(line + "\n")
        for pattern in PATTERNS:
            match = pattern.regex.search(line)
            if match:
                text, step = status(pattern, match)
                if self.tty:
                    self.out.write("\r" + text.ljust(78))
                    self._bar_shown = True
                elif step != self._last:
                    self.out.write(text + "\n")
                self._last = step
                self.out.flush()
                return
        if self.quiet:
            return
        self.close_bar()
        self.out.write(line + "\n")
        self.out.flush()

    def finish(self) -> None:
        """Write what is left of an unterminated line and end the bar."""
        if self._buffer:
            rest, self._buffer = self._buffer, ""
            self.line(rest)
        self.close_bar()
        self.flush()
