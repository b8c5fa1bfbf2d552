"""The one base of every file the program reads (gear sets, campaign specs, duty tables,
observation files): strict pydantic models, one TOML loader and one translator of
validation errors into a :class:`~taichi_wear.errors.SpecError` that names the key as the
user wrote it.

Strict means: unknown keys refused, no type coercion (a quoted number is not a number),
frozen, and no infinite or NaN float anywhere (a physical quantity is finite; ``inf`` in a
file is a slip, refused where it is written rather than where it first breaks something).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from pydantic import BaseModel, ConfigDict, ValidationError

from .errors import NO_VALUE, SpecError


class Strict(BaseModel):
    """Base of every validated file section."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


def strict_section(name: str, settings, doc: str, module: str) -> type[Strict]:
    """A :class:`Strict` file section with the fields of the settings dataclass ``settings``
    (their types, ranges, defaults and descriptions, declared once there), for a file to embed."""
    import copy

    from pydantic import create_model

    fields = {f: (info.annotation, copy.deepcopy(info)) for f, info in settings.__pydantic_fields__.items()}
    return create_model(name, __base__=Strict, __doc__=doc, __module__=module, **fields)


def _entries(n) -> str:
    return f"{n} entr{'y' if n == 1 else 'ies'}"


# pydantic's error types in plain words (what a TOML file should hold instead); a type not
# listed keeps pydantic's message with "Input should" read as "must" (:func:`_reason`)
_PLAIN = {
    "extra_forbidden": lambda e: "unknown key",
    "missing": lambda e: "missing required key",
    "finite_number": lambda e: "must be a finite number",
    "float_type": lambda e: "must be a number" + (" (not a quoted string)" if isinstance(e.get("input"), str) else ""),
    "float_parsing": lambda e: "must be a number",
    "int_type": lambda e: "must be a whole number (an integer" + (", written without a decimal point)"
                                                                 if isinstance(e.get("input"), float) else ")"),
    "int_from_float": lambda e: "must be a whole number (an integer)",
    "int_parsing": lambda e: "must be a whole number (an integer)",
    "bool_type": lambda e: "must be true or false",
    "string_type": lambda e: "must be a quoted string",
    "list_type": lambda e: "must be a list, e.g. [1.0, 2.0]",
    "dict_type": lambda e: "must be a table ([section] or {key = value, ...})",
    "model_type": lambda e: "must be a table ([section] or {key = value, ...})",
    "model_attributes_type": lambda e: "must be a table ([section] or {key = value, ...})",
    "literal_error": lambda e: f"must be one of {e['ctx']['expected']}",
    "greater_than": lambda e: f"must be > {e['ctx']['gt']}",
    "greater_than_equal": lambda e: f"must be >= {e['ctx']['ge']}",
    "less_than": lambda e: f"must be < {e['ctx']['lt']}",
    "less_than_equal": lambda e: f"must be <= {e['ctx']['le']}",
    "too_short": lambda e: f"needs at least {_entries(e['ctx']['min_length'])}, has {e['ctx']['actual_length']}",
    "too_long": lambda e: f"takes at most {_entries(e['ctx']['max_length'])}, has {e['ctx']['actual_length']}",
    "value_error": lambda e: str(e["ctx"]["error"]) if "error" in e.get("ctx", {}) else e["msg"],
    "assertion_error": lambda e: str(e["ctx"]["error"]) if "error" in e.get("ctx", {}) else e["msg"],
}


def _reason(e: dict) -> str:
    plain = _PLAIN.get(e["type"])
    return plain(e) if plain is not None else e["msg"].replace("Input should", "must")


def translate(err: ValidationError, prefix: str = "", drop=frozenset(), root: str = "spec", tags=None) -> SpecError:
    """The first error of a validation as a :class:`SpecError` in plain words (no validation
    library's phrasing reaches the user): the dotted key (``prefix`` first, the tags of tagged
    unions in ``drop`` left out; ``root`` when there is no key), the value given and the
    reason.  A tagged union's missing or unknown tag is reported at the tag's own key, with
    its choices (``tags``: {discriminator: choices} for the missing case, where pydantic
    lists none)."""
    e = err.errors()[0]
    loc = [str(p) for p in e["loc"] if str(p) not in drop]
    if e["type"] in ("union_tag_invalid", "union_tag_not_found"):  # reported at the tag's key
        disc = str(e["ctx"]["discriminator"]).strip("'")
        loc.append(disc)
    key = ".".join(([prefix] if prefix else []) + loc) or root
    if e["type"] == "union_tag_invalid":
        given = e["input"].get(disc, e["ctx"]["tag"]) if isinstance(e.get("input"), dict) else e["ctx"]["tag"]
        return SpecError(key, given, f"unknown {disc}: one of {e['ctx']['expected_tags']}")
    if e["type"] == "union_tag_not_found":
        known = (tags or {}).get(disc)
        return SpecError(key, NO_VALUE, "missing required key" + (f" (one of {', '.join(map(repr, known))})"
                                                                 if known else ""))
    if e["type"] == "missing":
        return SpecError(key, NO_VALUE, "missing required key")
    return SpecError(key, e.get("input"), _reason(e))


def validate(model: type[BaseModel], data, prefix: str = "", drop=frozenset(), root: str = "spec", tags=None):
    """``model.model_validate(data)``, its first error translated (:func:`translate`)."""
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise translate(err, prefix, drop, root, tags) from None


def read_toml(path, key: str) -> tuple[dict, str]:
    """(mapping, text) of a TOML file; a missing, non-UTF-8 or invalid file is refused with a
    :class:`SpecError` naming ``key`` and the path."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(key, str(path), "no such file")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise SpecError(key, str(path), "not a UTF-8 TOML file") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(key, str(path), f"invalid TOML: {exc}") from None


def _plain(value):
    """``value`` without None entries (TOML has no null), tuples as lists."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def to_toml(data: dict) -> str:
    """TOML text of a mapping (tomli-w; floats are written so that they read back bitwise,
    None entries are left out)."""
    import tomli_w

    return tomli_w.dumps(_plain(data))
