"""Exception hierarchy of qconvex.

Every error the library raises on purpose derives from :class:`QconvexError`, and
each concrete class also derives from the builtin a caller would expect
(``ValueError`` for bad input, ``RuntimeError`` for a failed computation), so that
``except ValueError`` keeps working in user code.  Messages name the offending value,
the rule it breaks and what to do about it.

=============================  ===============================================
class                          raised when
=============================  ===============================================
``InvalidStructureError``      Omega(n, k, q) of (2) is violated, or a filter
                               does not have the structure it must have
``InvalidWeightError``         a weight is unstable, improper where it must be
                               proper, zero, non-finite, or of the wrong kind
``InvalidGridError``           a frequency grid is not finite, positive and
                               increasing, or misses the weights' corners
``InvalidSpecError``           a TOML/dict specification (CLI ``design``,
                               ``sweep``) has a missing or malformed field
``InfeasibleError``            no filter of the structure meets the bound
                               (for example ``||W_TD Q||_inf < 1`` cannot hold)
``SolverError``                an optimiser or Riccati solver failed and no
                               verified design could be produced
``TimeLimitError``             a search hit its time limit before it found any
                               verified design
=============================  ===============================================

The last three carry what is known when they are raised (``bracket``, ``status``,
``statistics``) so that a sweep can record the failure instead of losing it.
"""

from __future__ import annotations

import difflib
from typing import Any, Iterable

__all__ = [
    "QconvexError",
    "UnknownNameError",
    "InvalidOptionError",
    "UnknownOptionError",
    "InvalidArgumentError",
    "MissingDependencyError",
    "did_you_mean",
    "USER_ERRORS",
    "InvalidStructureError",
    "InvalidWeightError",
    "InvalidGridError",
    "InvalidSpecError",
    "InfeasibleError",
    "SolverError",
    "TimeLimitError",
]


class QconvexError(Exception):
    """Base class of every error raised on purpose by qconvex."""


class InvalidStructureError(QconvexError, ValueError):
    """A filter structure Omega(n, k, q) is invalid or is not met."""


class InvalidWeightError(QconvexError, ValueError):
    """A weighting function is not admissible for the problem it is used in."""


class InvalidGridError(QconvexError, ValueError):
    """A frequency grid (or frequency-response data) is not usable."""


class InvalidSpecError(QconvexError, ValueError):
    """A design or sweep specification is malformed; the message names the field."""


class UnknownNameError(QconvexError, ValueError):
    """A method, case or label name that qconvex does not know."""


class InvalidOptionError(QconvexError, ValueError):
    """An option's value breaks its rule (the message names the value and the rule)."""


class UnknownOptionError(QconvexError, TypeError):
    """A method was given an option it does not take.

    As for a function given an unexpected keyword argument, hence ``TypeError``.
    """


class InvalidArgumentError(QconvexError, TypeError):
    """An argument of the wrong type (``design(problem=...)`` given no problem, ...)."""


class MissingDependencyError(QconvexError, ModuleNotFoundError):
    """An optional dependency is not installed; the message names the extra."""


#: Number of near matches :func:`did_you_mean` suggests.
SUGGESTIONS = 1
#: Similarity (difflib ratio) a name needs to be suggested.
SUGGESTION_CUTOFF = 0.6


def did_you_mean(name: object, choices: Iterable[str]) -> str:
    """A " (did you mean 'x'?)" suffix for a near miss of ``name``, else "".

    Parameters
    ----------
    name : object
        The name given (non-strings give no suggestion).
    choices : iterable of str
        The valid names.

    Examples
    --------
    >>> did_you_mean("time_limt", ["time_limit", "tolerance"])
    " (did you mean 'time_limit'?)"
    >>> did_you_mean("wobble", ["time_limit"])
    ''
    """
    if not isinstance(name, str):
        return ""
    choices = list(choices)
    folded = {choice.lower(): choice for choice in choices}
    matches = difflib.get_close_matches(name.lower(), list(folded), n=SUGGESTIONS,
                                        cutoff=SUGGESTION_CUTOFF)
    return f" (did you mean {folded[matches[0]]!r}?)" if matches else ""


class _SearchError(QconvexError):
    """A search ended without a verified design; carries what is known.

    Parameters
    ----------
    message : str
        What went wrong and what to try.
    bracket : GammaBracket or None
        The bracket on gamma known when the search stopped.
    status : Status or None
        The search status.
    statistics : SolverStatistics or None
        Time, number of solves and iterations spent.
    """

    def __init__(
        self,
        message: str,
        *,
        bracket: Any = None,
        status: Any = None,
        statistics: Any = None,
    ) -> None:
        super().__init__(message)
        self.bracket = bracket
        self.status = status
        self.statistics = statistics


class InfeasibleError(_SearchError, ValueError):
    """No filter of the requested structure satisfies the robustness bound."""


class SolverError(_SearchError, RuntimeError):
    """A numerical solver failed and no verified design is available."""


class TimeLimitError(_SearchError, TimeoutError):
    """A search ran out of time before it found any verified design."""


#: The errors that mean "the input is wrong" (the CLI exits 2 on them); the search
#: errors (InfeasibleError, SolverError, TimeLimitError) mean "no design was found".
USER_ERRORS: tuple[type[QconvexError], ...] = (
    InvalidStructureError, InvalidWeightError, InvalidGridError, InvalidSpecError,
    UnknownNameError, InvalidOptionError, UnknownOptionError, InvalidArgumentError,
    MissingDependencyError,
)
