"""Time limits for searches: every search in qconvex is bounded in time and steps."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from .errors import InvalidOptionError

__all__ = ["Deadline", "DeadlineExpired", "check_time_limit"]


class DeadlineExpired(Exception):
    """Raised inside a search when its deadline has passed (caught by the route)."""


@dataclass
class Deadline:
    """A wall-clock budget measured from construction.

    Parameters
    ----------
    time_limit : float or None
        Seconds; None means no limit (the iteration limits still bound the search).
    """

    time_limit: float | None
    start: float = field(default_factory=time.perf_counter)

    def elapsed(self) -> float:
        """Seconds since the start."""
        return time.perf_counter() - self.start

    def remaining(self) -> float:
        """Seconds left (inf without a limit, never negative)."""
        if self.time_limit is None:
            return math.inf
        return max(0.0, self.time_limit - self.elapsed())

    def expired(self) -> bool:
        """True once the limit has passed."""
        return self.time_limit is not None and self.elapsed() >= self.time_limit

    def check(self) -> None:
        """Raise :class:`DeadlineExpired` once the limit has passed."""
        if self.expired():
            raise DeadlineExpired(f"time limit of {self.time_limit} s reached")


def check_time_limit(time_limit: float | None) -> float | None:
    """Validate a ``time_limit`` option (positive seconds or None).

    Raises
    ------
    InvalidOptionError
        For zero, a negative, non-finite or non-numeric value (a ``ValueError``).
    """
    if time_limit is None:
        return None
    if isinstance(time_limit, bool) or not isinstance(time_limit, (int, float)) \
            or not math.isfinite(time_limit) or time_limit <= 0:
        raise InvalidOptionError(
            f"time_limit must be a positive number of seconds or None, got {time_limit!r}; "
            "give a finite number of seconds > 0 (e.g. time_limit=60), or None for no limit")
    return float(time_limit)
