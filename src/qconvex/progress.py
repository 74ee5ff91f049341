"""Progress bars for long runs (sweeps, comparisons, the demo), on stderr.

A bar is shown only where a person watches: when the stream is a terminal and the
caller did not ask for quiet (``progress=False``, the CLI's ``--quiet``).  In a pipe,
a log file, CI or a test, nothing is drawn.  The bar is tqdm's; the output that goes
with it (tables, per-design lines) stays on stdout, written through the bar so that
the two do not interleave.
"""

from __future__ import annotations

import sys
from typing import IO, Any

__all__ = ["ProgressBar", "progress_enabled"]


def progress_enabled(progress: bool | None, stream: IO[str] | None = None) -> bool:
    """Whether to draw a bar: ``progress`` when given, else whether ``stream``
    (default stderr) is a terminal.

    Examples
    --------
    >>> progress_enabled(False), progress_enabled(True)
    (False, True)
    """
    if progress is not None:
        return bool(progress)
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except ValueError:  # a closed stream
        return False


class ProgressBar:
    """A tqdm bar on stderr, or nothing when disabled (same interface either way).

    Parameters
    ----------
    total : int
        Number of steps.
    description : str
        Text before the bar.
    enabled : bool or None
        Draw it (None: only when stderr is a terminal, :func:`progress_enabled`).
    initial : int, optional
        Steps already done (a resumed sweep).

    Examples
    --------
    >>> with ProgressBar(3, "designs", enabled=False) as bar:
    ...     bar.update("binomial q=0")
    >>> bar.count
    1
    """

    def __init__(self, total: int, description: str, enabled: bool | None = None,
                 initial: int = 0) -> None:
        self.count = initial
        self._bar: Any = None
        if progress_enabled(enabled):
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, desc=description, initial=initial, file=sys.stderr,
                             unit="design", dynamic_ncols=True, leave=True)

    def update(self, postfix: str = "") -> None:
        """One step done; ``postfix`` is shown after the bar (the last design)."""
        self.count += 1
        if self._bar is not None:
            if postfix:
                self._bar.set_postfix_str(postfix, refresh=False)
            self._bar.update(1)

    def write(self, line: str) -> None:
        """Print a line to stdout without breaking the bar."""
        if self._bar is not None:
            self._bar.write(line, file=sys.stdout)
        else:
            print(line, flush=True)

    def close(self) -> None:
        """Finish the bar (idempotent)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
