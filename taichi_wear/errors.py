"""Errors the command line turns into one-line messages with exit code 2, and the warnings
it shows as one line on stderr."""

from __future__ import annotations

MAX_VALUE_CHARS = 80  # a value echoed in a message is cut to this (a 10 000-entry table is not a message)


class _NoValue:
    """The value of a :class:`SpecError` whose key itself is the problem (a key that is
    missing, or names something that does not exist): the message shows no ``= value``."""

    def __repr__(self) -> str:
        return "NO_VALUE"


NO_VALUE = _NoValue()


def short_repr(value) -> str:
    """``repr(value)``, a long list or table summarised by its length and a long text cut."""
    text = repr(value)
    if len(text) <= MAX_VALUE_CHARS:
        return text
    if isinstance(value, (list, tuple, dict)):
        return f"<{type(value).__name__} of {len(value)} entries>"
    return text[:MAX_VALUE_CHARS - 3] + "..."


def one_line(text: str) -> str:
    """``text`` on one line: a reason quoted from a library (a TOML parser's error names its
    line on a second one) must not break the one-line message."""
    return " ".join(str(text).split())


class SpecError(ValueError):
    """A gear-set or campaign setting that cannot be built.

    ``key`` is the dotted path of the offending setting, ``value`` its value as given
    (:data:`NO_VALUE` when the key itself is the problem).
    """

    def __init__(self, key: str, value: object, reason: str):
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(self.line())

    def line(self, key: str | None = None) -> str:
        """``key = value: reason`` (``key: reason`` without a value) on one line; ``key``
        replaces the library key (the command line shows its flag)."""
        key = self.key if key is None else key
        shown = "" if self.value is NO_VALUE else f" = {short_repr(self.value)}"
        return one_line(f"{key}{shown}: {self.reason}")


class InputWarning(UserWarning):
    """A valid input that does something the user may not expect (one value replacing
    another); the command line prints it as one line on stderr, ``warning: ...``."""
