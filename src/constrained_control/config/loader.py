"""Read scenario files: TOML (``tomllib``) -> pydantic validation -> library objects.

Examples
--------
>>> import tempfile, pathlib
>>> text = '''
... [plant]
... num = [1.0]
... den = [1.0, 1.0]
... [actuator]
... lower = -1.0
... upper = 1.0
... [controller]
... type = "pid"
... gain = 2.0
... integral_time = "one second"
... sample_time = 0.1
... [scenario]
... duration = 5.0
... '''
>>> path = pathlib.Path(tempfile.mkdtemp()) / "loop.toml"
>>> _ = path.write_text(text)
>>> try:
...     load_scenario(path)
... except ConfigError as error:
...     print(str(error).replace(str(path), "loop.toml"))
loop.toml: controller.integral_time: expected a number, got 'one second'
"""

from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from constrained_control.config.build import Loop, build_loop
from constrained_control.config.errors import ConfigError, from_validation_error
from constrained_control.config.models import ScenarioFile

__all__ = ["apply_overrides", "load_scenario", "read_toml", "validate_scenario"]

_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def read_toml(path: str | Path) -> dict[str, Any]:
    """The TOML document of ``path`` as a dict; unreadable or invalid TOML is a ConfigError."""
    file = Path(path)
    try:
        with file.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(file, "", "an existing file (not found)") from None
    except IsADirectoryError:
        raise ConfigError(file, "", "a file, not a folder") from None
    except OSError as error:
        raise ConfigError(file, "", f"a readable file ({error.strerror})") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(file, "", f"valid TOML ({' '.join(str(error).split())})") from None
    except UnicodeDecodeError:
        raise ConfigError(file, "", "a UTF-8 text file") from None


def validate_scenario(document: Mapping[str, Any], file: str | Path = "<scenario>"
                      ) -> ScenarioFile:
    """Validate a scenario document against the schema (``config.models``)."""
    try:
        return ScenarioFile.model_validate(dict(document))
    except ValidationError as error:
        raise from_validation_error(file, error, ScenarioFile) from None


def split_key(key: str) -> list[str | int]:
    """``"plant.A[0][1]"`` -> ``["plant", "A", 0, 1]``.

    Examples
    --------
    >>> split_key("plant.A[0][1]")
    ['plant', 'A', 0, 1]
    """
    parts: list[str | int] = []
    position = 0
    for match in _PART.finditer(key):
        if match.start() != position and key[position:match.start()] != ".":
            raise ValueError(key)
        name, index = match.groups()
        parts.append(int(index) if index is not None else name)
        position = match.end()
    if position != len(key) or not parts or not isinstance(parts[0], str):
        raise ValueError(key)
    return parts


def apply_overrides(document: Mapping[str, Any], overrides: Mapping[str, Any],
                    file: str | Path = "<sweep>", prefix: str = "") -> dict[str, Any]:
    """A copy of ``document`` with values set at key paths (``{"controller.gain": 2.0}``).

    The key must lead through existing tables and lists (a missing last key of a table is
    created, so optional keys may be swept).

    Examples
    --------
    >>> apply_overrides({"plant": {"A": [[1.0, 2.0]]}}, {"plant.A[0][1]": 5.0})
    {'plant': {'A': [[1.0, 5.0]]}}
    """
    out = copy.deepcopy(dict(document))
    for key, value in overrides.items():
        where = f"{prefix}.{key}" if prefix else key
        try:
            parts = split_key(key)
        except ValueError:
            raise ConfigError(file, where, "a key path such as controller.gain or "
                              "plant.A[0][1]") from None
        node: Any = out
        for depth, part in enumerate(parts[:-1]):
            following = parts[depth + 1]
            try:
                child = node[part]
            except (KeyError, IndexError, TypeError):
                if isinstance(part, str) and isinstance(node, dict) and isinstance(following,
                                                                                  str):
                    child = node[part] = {}
                else:
                    raise ConfigError(file, where, f"a path that exists in the base scenario "
                                      f"(no {part!r} there)") from None
            node = child
        last = parts[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise ConfigError(file, where, "an index inside a list of the base scenario")
        elif not isinstance(node, dict):
            raise ConfigError(file, where, "a path to a table key of the base scenario")
        node[last] = value
    return out


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Loop:
    """Read, validate and build a scenario file.

    Parameters
    ----------
    path : str or Path
        The TOML file.
    overrides : mapping of key path to value, optional
        Values replacing those of the file (what a sweep varies).

    Returns
    -------
    Loop

    Raises
    ------
    ConfigError
        Any problem, in one line: file, key path, what was expected.
    """
    document = read_toml(path)
    if overrides:
        document = apply_overrides(document, overrides, path)
    return build_loop(validate_scenario(document, path), path)
