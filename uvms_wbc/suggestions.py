"""Suggestions for a misspelt name ("did you mean ...?"): subcommands, scenarios, controllers, keys."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def closest(word: str, choices: Iterable[str], count: int = 1) -> list[str]:
    """Up to ``count`` of ``choices`` that look most like ``word`` (case ignored), best first; none if nothing
    is close (difflib's similarity ratio below 0.6)."""
    options = {str(c).lower(): str(c) for c in choices}
    return [options[m] for m in difflib.get_close_matches(str(word).lower(), list(options), n=count, cutoff=0.6)]


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices``, or ``""`` if none is close."""
    found = closest(word, choices)
    return f" (did you mean '{found[0]}'?)" if found else ""
