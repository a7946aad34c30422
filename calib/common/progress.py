"""Progress of long library calls, shown on stderr by the CLI (stdout stays the result).

A library function that runs long takes ``progress`` (a :class:`Progress` or None) and calls
``progress.stage(text, total)`` when it starts a stage of ``total`` steps and ``progress.step()``
after each. :func:`stderr_progress` is the CLI's: a tqdm bar on a terminal; otherwise (logs, pipes,
tests) one line per stage when it ends, with its time, so that an input error raised before the
first stage ends is still the only line on stderr.
"""
from __future__ import annotations

import sys
import time


class Progress:
    """Does nothing: the base of every progress sink (and the default)."""

    def stage(self, text: str, total: int | None = None) -> None:
        """A new stage ``text`` of ``total`` steps (None: unknown) starts."""

    def step(self, n: int = 1) -> None:
        """``n`` steps of the current stage are done."""

    def close(self) -> None:
        """The call is over."""


class _Stderr(Progress):
    def __init__(self, prefix: str, stream=None):
        self.prefix, self.stream = prefix, stream or sys.stderr
        self.bar, self.text, self.t0, self.start = None, None, None, time.perf_counter()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def _finish(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        elif self.text is not None and not self.tty:
            print(f"{self.prefix}: {self.text}: done in {time.perf_counter() - self.t0:.1f} s", file=self.stream,
                  flush=True)

    def stage(self, text, total=None):
        self._finish()
        self.text, self.t0 = text, time.perf_counter()
        if self.tty:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=f"{self.prefix}: {text}", file=self.stream, leave=False,
                            mininterval=0.5)

    def step(self, n=1):
        if self.bar is not None:
            self.bar.update(n)

    def close(self):
        self._finish()
        self.text = None


def stderr_progress(prefix: str = "calib", stream=None) -> Progress:
    """The CLI's progress sink (see the module docstring)."""
    return _Stderr(prefix, stream)


def quiet(progress: Progress | None) -> Progress:
    """``progress``, or the do-nothing sink."""
    return progress if progress is not None else Progress()
