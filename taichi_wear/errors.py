"""Errors the command line turns into one-line messages with exit code 2."""

from __future__ import annotations

MAX_VALUE_CHARS = 80  # a value echoed in a message is cut to this (a 10 000-entry table is not a message)


def short_repr(value) -> str:
    """``repr(value)``, a long list or table summarised by its length and a long text cut."""
    text = repr(value)
    if len(text) <= MAX_VALUE_CHARS:
        return text
    if isinstance(value, (list, tuple, dict)):
        return f"<{type(value).__name__} of {len(value)} entries>"
    return text[:MAX_VALUE_CHARS - 3] + "..."


class SpecError(ValueError):
    """A gear-set or campaign setting that cannot be built.

    ``key`` is the dotted path of the offending setting, ``value`` its value as given.
    """

    def __init__(self, key: str, value: object, reason: str):
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(f"{key} = {short_repr(value)}: {reason}")
