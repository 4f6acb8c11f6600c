"""One-line errors of scenario and sweep files: file, key path, what was expected.

Every problem in a file, whether found by the schema (:mod:`constrained_control.config.models`)
or by a library object while it is built, becomes a :class:`ConfigError` whose message reads
``FILE: KEY: expected WHAT[, got VALUE]``, with ``KEY`` a path into the file such as
``controller.poles[1]`` or ``scenario.loads[0].value``.

Examples
--------
>>> str(ConfigError("loop.toml", "controller.poles[1]", "a number or [re, im] pair", "x"))
"loop.toml: controller.poles[1]: expected a number or [re, im] pair, got 'x'"
>>> key_path(("controller", "statespace", "poles", 1))
'controller.poles[1]'
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from constrained_control.core.errors import InvalidArgumentError

__all__ = ["ConfigError", "from_library_error", "from_validation_error", "key_path"]

# Tags of the discriminated controller union: pydantic puts the tag into the location.
_TAGS = {"controller": ("pid", "statespace", "mpc", "gain_scheduling")}
# Members of a plain union (``float | list[float]``) also appear in the location.
_UNION_MEMBER = re.compile(r"^(float|int|str|bool|complex|(list|tuple|dict)\[.*\]|"
                           r"function-\w+\[.*\]|\w+Model)$")


class ConfigError(InvalidArgumentError):
    """A scenario or sweep file is not usable.

    Parameters
    ----------
    file : str or Path
        The file.
    key : str
        Key path inside the file (``""`` for the whole file).
    expected : str
        What was expected, in words.
    got : object, optional
        What the file holds there.
    """

    def __init__(self, file: str | Path, key: str, expected: str, got: Any = None) -> None:
        self.file = str(file)
        self.key = key
        where = f"{self.file}: {key}" if key else self.file
        super().__init__(where, expected, _short(got))

    def __reduce__(self) -> Any:  # picklable across Dask workers
        return (ConfigError, (self.file, self.key, self.expected, self.got))


def _short(value: Any) -> Any:
    if value is None:
        return None
    text = repr(value)
    return value if len(text) <= 60 else _Elided(text[:57] + "...")


class _Elided(str):
    def __repr__(self) -> str:
        return str(self)


def key_path(location: Sequence[Any]) -> str:
    """A pydantic location as a key path: ``("scenario", "loads", 0, "value")`` ->
    ``scenario.loads[0].value`` (the controller's type tag is dropped)."""
    parts = list(location)
    if len(parts) > 1 and parts[0] in _TAGS and parts[1] in _TAGS[parts[0]]:
        del parts[1]
    parts = [p for p in parts if not (isinstance(p, str) and _UNION_MEMBER.match(p))]
    text = ""
    for part in parts:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


def _valid_keys(root: type[BaseModel], location: Sequence[Any]) -> list[str] | None:
    """The keys of the table at ``location`` (for "unknown key" messages)."""
    model: Any = root
    for part in list(location)[:-1]:
        if isinstance(part, int):
            continue
        fields = getattr(model, "model_fields", None)
        if fields is None:
            return None
        if part in fields:
            model = _model_of(fields[part].annotation, None)
        else:  # a union tag
            model = _model_of(model, part)
        if model is None:
            return None
    fields = getattr(model, "model_fields", None)
    return sorted(fields) if fields else None


def _model_of(annotation: Any, tag: Any) -> Any:
    """The BaseModel inside an annotation (list[X], X | None, a tagged union)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()) or getattr(annotation, "__metadata__", ()):
        found = _model_of(arg, tag)
        if found is not None:
            if tag is None:
                return found
            type_field = found.model_fields.get("type")
            if type_field is not None and tag in getattr(type_field.annotation, "__args__", ()):
                return found
    origin = getattr(annotation, "__origin__", None)
    if origin is not None and origin is not annotation:
        return _model_of(origin, tag)
    return None


def _expected(error: Any, root: type[BaseModel]) -> str:
    kind = error["type"]
    ctx = error.get("ctx") or {}
    message = str(error.get("msg", ""))
    if kind == "missing":
        return "this key (required)"
    if kind == "extra_forbidden":
        keys = _valid_keys(root, error["loc"])
        return "no such key" + (f" (valid keys: {', '.join(keys)})" if keys else "")
    if kind in ("float_type", "float_parsing", "finite_number"):
        return "a number"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return "an integer"
    if kind in ("complex_type", "complex_str_parsing") or (
            kind == "is_instance_of" and ctx.get("class") == "complex"):
        return "a number or an [re, im] pair"
    if kind in ("bool_type", "bool_parsing"):
        return "true or false"
    if kind == "string_type":
        return "a string"
    if kind in ("list_type", "tuple_type"):
        return "a list"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return "a table"
    if kind == "literal_error":
        return f"one of {ctx.get('expected', '')}"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        return f"type one of {ctx.get('expected_tags', ', '.join(_TAGS['controller']))}"
    if kind == "greater_than":
        return f"a number > {ctx.get('gt')}"
    if kind == "greater_than_equal":
        return f"a number >= {ctx.get('ge')}"
    if kind in ("too_short", "too_long") and ctx.get("field_type") == "Tuple":
        count = ctx.get("max_length") if kind == "too_long" else ctx.get("min_length")
        return f"a list of {count} values"
    if kind == "too_short":
        return f"a list of at least {ctx.get('min_length')} values"
    if kind == "too_long":
        return f"a list of at most {ctx.get('max_length')} values"
    if kind == "value_error":
        return message.removeprefix("Value error, ")
    return message[:1].lower() + message[1:]


def from_validation_error(
    file: str | Path, error: ValidationError, root: type[BaseModel], prefix: str = ""
) -> ConfigError:
    """The first problem of a pydantic ``ValidationError`` as a :class:`ConfigError`."""
    errors = error.errors(include_url=False)
    # union branches and "missing" are less telling than a wrong value: report a value first
    errors.sort(key=lambda e: e["type"] in ("missing",))
    first = errors[0]
    key = key_path(first["loc"])
    # the branches of a union at the same key: one message, "a number or a list"
    branches = [e for e in errors if key_path(e["loc"]) == key]
    errors = [e for e in errors if key_path(e["loc"]) != key] + branches[:1]
    if prefix:
        key = f"{prefix}.{key}" if key else prefix
    got = None if first["type"] in ("missing", "union_tag_not_found") else first.get("input")
    if first["type"] == "value_error":
        got = None  # model-level rules: the message says what is wrong
    if isinstance(got, tuple):
        got = list(got)  # as written in TOML (arrays are read as tuples for pairs)
    expected = " or ".join(dict.fromkeys(_expected(e, root) for e in branches))
    if len(errors) > 1:
        expected += f" [and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''}]"
    return ConfigError(file, key, expected, got)


def from_library_error(
    file: str | Path, section: str, error: Exception, keys: Sequence[str] = (),
    aliases: Mapping[str, str] | None = None,
) -> ConfigError:
    """A library error raised while building ``section`` as a :class:`ConfigError`.

    The library names the argument (``poles``, ``loads[0] value``); when it is one of the
    section's ``keys`` (or renamed to one by ``aliases``) the key path includes it
    (``controller.poles``).
    """
    argument = getattr(error, "argument", None)
    expected = getattr(error, "expected", None)
    if argument is not None and expected is not None:
        name = str(argument).replace(" value", ".value").replace(" delta_x", ".delta")
        name = re.sub(r"\['([^']*)'\]", r".\1", name)  # windows['Full'] -> windows.Full
        head = name.split("[")[0].split(".")[0]
        if aliases and head in aliases:  # the library's argument name for a file key
            name, head = aliases[head] + name[len(head):], aliases[head]
        key = f"{section}.{name}" if head in keys else section
        if key == section and name != section:
            expected = f"{name}: {expected}"
        return ConfigError(file, key, str(expected), getattr(error, "got", None))
    text = " ".join(str(error).split())
    head = text.split(":", 1)[0]
    if head in keys:
        return ConfigError(file, f"{section}.{head}", text.split(":", 1)[1].strip())
    return ConfigError(file, section, f"a usable {section} ({type(error).__name__}: {text})")
