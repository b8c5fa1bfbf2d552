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

from .errors import SpecError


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


def translate(err: ValidationError, prefix: str = "", drop=frozenset(), root: str = "spec") -> SpecError:
    """The first error of a validation as a :class:`SpecError`: the dotted key (``prefix``
    first, the tags of tagged unions in ``drop`` left out; ``root`` when there is no key),
    the value given and the reason."""
    e = err.errors()[0]
    loc = [str(p) for p in e["loc"] if str(p) not in drop]
    key = ".".join(([prefix] if prefix else []) + loc) or root
    if e["type"] == "extra_forbidden":
        return SpecError(key, e.get("input"), "unknown key")
    if e["type"] == "missing":
        return SpecError(key, None, "missing required key")
    if e["type"] == "finite_number":
        return SpecError(key, e.get("input"), "must be a finite number")
    return SpecError(key, e.get("input"), e["msg"].removeprefix("Value error, "))


def validate(model: type[BaseModel], data, prefix: str = "", drop=frozenset(), root: str = "spec"):
    """``model.model_validate(data)``, its first error translated (:func:`translate`)."""
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise translate(err, prefix, drop, root) from None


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
