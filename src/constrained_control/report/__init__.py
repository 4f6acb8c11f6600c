"""The HTML report of the thesis studies: thesis numbers beside ours, figures, tables, notes.

:func:`run_outcome` runs a study and keeps its result or its error; :func:`write_report`
writes the self-contained report folder (``index.html``, one page per study, PNG figures,
``results.json``) atomically. ``constrained-control reproduce`` is the command-line front.
"""

from constrained_control.report.html import ReportInfo
from constrained_control.report.outcome import StudyOutcome, results_document, run_outcome
from constrained_control.report.writer import check_output_folder, write_report

__all__ = [
    "ReportInfo",
    "StudyOutcome",
    "check_output_folder",
    "results_document",
    "run_outcome",
    "write_report",
]
