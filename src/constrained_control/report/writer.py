"""Write the reproduction report folder atomically.

The folder holds ``index.html`` (the summary), one ``<study>.html`` page per study with its
PNG figures next to it, ``results.json`` (schema in :mod:`constrained_control.report.outcome`)
and a marker file, :data:`MARKER`. It is built in a temporary sibling folder and swapped in
only once complete, so a crash while writing leaves the previous report as it was.

To protect a user's files, an existing folder is replaced only when it is empty or is a
previous report (it holds the marker); anything else is refused with an error.

Examples
--------
>>> import tempfile, pathlib, json
>>> from constrained_control.studies.base import Check, StudyResult
>>> from constrained_control.report.outcome import StudyOutcome
>>> check = Check("gain", "Eq. 2.41", 1.0, 1.004, 0.01)
>>> result = StudyResult("demo", "Demo study", "2.6", checks=[check])
>>> with tempfile.TemporaryDirectory() as folder:
...     out = write_report([StudyOutcome.from_result(result)], pathlib.Path(folder) / "report")
...     sorted(path.name for path in out.iterdir())
['.constrained-control-report', 'demo.html', 'index.html', 'results.json']
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.report.figures import save_figures
from constrained_control.report.html import ReportInfo, page_name, render_index, render_study_page
from constrained_control.report.outcome import StudyOutcome, results_document

MARKER = ".constrained-control-report"
"""File that marks a folder as a report this module wrote (and may therefore replace)."""


def check_output_folder(out: Path) -> Path:
    """Resolve ``out`` and make sure a report may be written there.

    Parameters
    ----------
    out : pathlib.Path
        The report folder: new, empty, or a previous report.

    Returns
    -------
    pathlib.Path
        The absolute folder.

    Raises
    ------
    InvalidArgumentError
        ``out`` is a file, or a non-empty folder that is not a previous report.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     _ = (pathlib.Path(folder) / "notes.txt").write_text("mine")
    ...     check_output_folder(pathlib.Path(folder))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    constrained_control.core.errors.InvalidArgumentError: out: expected a new folder, ...
    """
    folder = Path(out).expanduser().resolve()
    expected = f"a new folder, an empty folder or a previous report (a folder holding {MARKER})"
    if folder.exists() and not folder.is_dir():
        raise InvalidArgumentError("out", expected, str(out))
    if folder.is_dir() and any(folder.iterdir()) and not (folder / MARKER).is_file():
        raise InvalidArgumentError("out", expected, str(out))
    if folder.parent == folder:
        raise InvalidArgumentError("out", "a folder below the file-system root", str(out))
    existing = next(parent for parent in folder.parents if parent.exists())
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise InvalidArgumentError("out", f"a folder in a writable place ({existing} is not)",
                                   str(out))
    return folder


def write_report(
    outcomes: Sequence[StudyOutcome],
    out: Path,
    info: ReportInfo | None = None,
    progress: Callable[[str], None] | None = None,
) -> Path:
    """Write the report of ``outcomes`` to ``out``, replacing a previous report atomically.

    Parameters
    ----------
    outcomes : sequence of StudyOutcome
        The studies, in the order the summary lists them.
    out : pathlib.Path
        The report folder (see :func:`check_output_folder`); parents are created.
    info : ReportInfo, optional
        Run facts for the page headers.
    progress : callable, optional
        Called with a study name after its page is written (for progress bars).

    Returns
    -------
    pathlib.Path
        The absolute report folder.
    """
    folder = check_output_folder(out)
    info = info if info is not None else ReportInfo()
    folder.parent.mkdir(parents=True, exist_ok=True)
    build = Path(tempfile.mkdtemp(prefix=f".{folder.name}.building-", dir=folder.parent))
    try:
        _build(outcomes, build, info, progress)
        _swap(build, folder)
    except BaseException:
        shutil.rmtree(build, ignore_errors=True)
        raise
    return folder


def _build(
    outcomes: Sequence[StudyOutcome],
    build: Path,
    info: ReportInfo,
    progress: Callable[[str], None] | None,
) -> None:
    names = [outcome.name for outcome in outcomes]
    if len(set(names)) != len(names) or "index" in names:
        raise InvalidArgumentError("outcomes", "distinct study names other than 'index'", names)
    (build / MARKER).write_text("Written by constrained-control; this folder may be replaced.\n",
                                encoding="utf-8")
    taken: set[str] = set()  # figure files of all studies share the folder
    for outcome in outcomes:
        figures = (save_figures(outcome.result.figures, build, outcome.name, taken=taken)
                   if outcome.result is not None else [])
        _write_text(build / page_name(outcome.name), render_study_page(outcome, figures, info))
        if progress is not None:
            progress(outcome.name)
    _write_text(build / "index.html", render_index(outcomes, info))
    document = json.dumps(results_document(outcomes), indent=2, allow_nan=False)
    _write_text(build / "results.json", document + "\n")


def _write_text(path: Path, text: str) -> None:
    path.write_text(text, encoding="utf-8")


def _swap(build: Path, folder: Path) -> None:
    """Move the finished ``build`` to ``folder``; the old report is removed only afterwards."""
    os.chmod(build, 0o755)  # mkdtemp creates 0o700; a report is an ordinary folder
    if not folder.exists():
        os.replace(build, folder)
        return
    previous = folder.parent / f".{folder.name}.previous-{uuid.uuid4().hex[:8]}"
    os.replace(folder, previous)
    try:
        os.replace(build, folder)
    except BaseException:
        os.replace(previous, folder)
        raise
    shutil.rmtree(previous, ignore_errors=True)
