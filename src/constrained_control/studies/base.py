"""What a thesis study returns: figures, tables, and checks of our numbers against the thesis.

Each study's thesis values live in ``studies/reference/<name>.json``::

    {"name": "double_tank_pid", "title": "...", "section": "2.6.2",
     "checks": [{"quantity": "Table 2.6 Ma Full", "source": "Table 2.6", "thesis": 1.11,
                 "tolerance": 0.02, "relative": false, "note": ""}, ...],
     "notes": ["reconstruction notes ..."]}

A study computes its own numbers as a mapping ``quantity -> value`` and builds the result
with :meth:`StudyResult.from_reference`. ``relative: true`` means the tolerance is a fraction
of the thesis value (``0.01`` is 1 %); ``thesis`` may also be a string (a ranking, a verdict),
which must then match exactly.

Examples
--------
>>> from constrained_control.studies.base import Check
>>> Check("min(I) Full", "Table 2.6", 0.0478, 0.0479, 0.01, relative=True).holds
True
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import pandas as pd

from constrained_control.core.errors import InvalidArgumentError


@dataclass(frozen=True)
class Check:
    """One thesis number beside ours.

    Parameters
    ----------
    quantity : str
        What is compared, e.g. ``"Table 2.6 Ma Full"``.
    source : str
        Where the thesis states it (table, figure, equation, page).
    thesis : float or str
        The thesis's value.
    ours : float or str
        Our value.
    tolerance : float
        Allowed absolute difference (or relative, see ``relative``).
    relative : bool
        Interpret ``tolerance`` as a fraction of ``|thesis|``.
    note : str
        Reconstruction or deviation note.
    """

    quantity: str
    source: str
    thesis: float | str
    ours: float | str
    tolerance: float = 0.0
    relative: bool = False
    note: str = ""

    @property
    def informational(self) -> bool:
        """True for a bound on our own measurement (its ``source`` begins "informational"),
        where the thesis prints no number (chapter 3)."""
        return self.source.lower().startswith("informational")

    @property
    def holds(self) -> bool:
        """True when ours agrees with the thesis within the tolerance."""
        if isinstance(self.thesis, str) or isinstance(self.ours, str):
            return str(self.thesis) == str(self.ours)
        ours = float(self.ours)
        if not math.isfinite(ours):
            return False
        allowed = self.tolerance * abs(float(self.thesis)) if self.relative else self.tolerance
        return abs(ours - float(self.thesis)) <= allowed + 1e-12

    def as_dict(self) -> dict[str, Any]:
        """The check as a JSON-ready mapping (the ``results.json`` schema)."""
        tolerance = f"{self.tolerance:.3g} (relative)" if self.relative else self.tolerance
        return {
            "quantity": self.quantity,
            "source": self.source,
            "thesis": self.thesis,
            "ours": self.ours,
            "tolerance": tolerance,
            "holds": self.holds,
            "note": self.note,
        }


@dataclass
class Table:
    """A table of a study: a data frame with a caption."""

    caption: str
    frame: pd.DataFrame


@dataclass
class StudyResult:
    """The outcome of one study run.

    Parameters
    ----------
    name, title, section : str
        Registry name, human title, thesis section.
    checks : list of Check
        Thesis values beside ours.
    figures : dict
        ``name -> matplotlib.figure.Figure``.
    tables : list of Table
        Tables to show in the report.
    notes : list of str
        Reconstruction notes: what the thesis lost and which choice the study makes.
    seconds : float
        Wall-clock run time.
    quick : bool
        Whether the quick mode produced it.
    """

    name: str
    title: str
    section: str
    checks: list[Check] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    tables: list[Table] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0
    quick: bool = False
    data: dict[str, Any] = field(default_factory=dict)

    @property
    def held(self) -> int:
        """Number of checks that hold."""
        return sum(check.holds for check in self.checks)

    def compare(self) -> pd.DataFrame:
        """Thesis value, ours, tolerance and verdict for every check, as a data frame."""
        return pd.DataFrame([check.as_dict() for check in self.checks])

    def as_dict(self) -> dict[str, Any]:
        """The ``results.json`` entry of this study."""
        return {
            "name": self.name,
            "title": self.title,
            "section": self.section,
            "seconds": round(self.seconds, 3),
            "quick": self.quick,
            "checks": [check.as_dict() for check in self.checks],
            "notes": list(self.notes),
        }

    @classmethod
    def from_reference(cls, name: str, ours: dict[str, float | str], **kwargs: Any) -> StudyResult:
        """Build a result by pairing ``ours`` with the thesis values of ``reference/<name>.json``.

        Every reference quantity must be present in ``ours``: a missing one is an error, so no
        check is silently dropped. Quantities in ``ours`` without a reference are ignored.
        """
        reference = load_reference(name)
        missing = [c["quantity"] for c in reference["checks"] if c["quantity"] not in ours]
        if missing:
            raise InvalidArgumentError(
                "ours", f"a value for every reference quantity of {name}", missing
            )
        checks = [
            Check(
                quantity=c["quantity"],
                source=c["source"],
                thesis=c["thesis"],
                ours=ours[c["quantity"]],
                tolerance=float(c.get("tolerance", 0.0)),
                relative=bool(c.get("relative", False)),
                note=c.get("note", ""),
            )
            for c in reference["checks"]
        ]
        notes = list(reference.get("notes", [])) + list(kwargs.pop("notes", []))
        return cls(
            name=name,
            title=kwargs.pop("title", reference["title"]),
            section=kwargs.pop("section", reference["section"]),
            checks=checks,
            notes=notes,
            **kwargs,
        )


def load_reference(name: str) -> dict[str, Any]:
    """Read ``studies/reference/<name>.json``.

    Examples
    --------
    >>> load_reference("no_such_study")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    constrained_control.core.errors.InvalidArgumentError: name: expected a study with a ...
    """
    path = resources.files("constrained_control.studies") / "reference" / f"{name}.json"
    if not path.is_file():
        raise InvalidArgumentError(
            "name", "a study with a reference file studies/reference/<name>.json", name
        )
    with path.open("r", encoding="utf-8") as handle:
        data: dict[str, Any] = json.load(handle)
    return data
