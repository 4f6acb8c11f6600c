"""Run the side-by-side benchmark scripts of ``benchmarks/`` and merge their JSON results.

A benchmark is a script ``benchmarks/bench_<name>.py`` that accepts ``--json FILE`` and writes
``{"benchmarks": [{"name", "case", "metric", "ours", "peers", "ratio_to", "note"}]}`` there,
all its timings measured in that one run (ours and the peers'). Each script runs in its own
Python process, one after the other, so they do not compete for the cores. A script that
exits non-zero or writes something else is reported as failed; the others still run.

Examples
--------
>>> import pathlib, tempfile
>>> with tempfile.TemporaryDirectory() as folder:
...     _ = (pathlib.Path(folder) / "bench_demo.py").write_text("")
...     sorted(discover(pathlib.Path(folder)))
['demo']
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.report.outcome import json_ready

ROW_KEYS = ("name", "case", "metric", "ours", "peers", "ratio_to", "note")
"""The keys of one benchmark row (the ``constrained-control bench`` JSON schema)."""


@dataclass
class BenchmarkOutcome:
    """One benchmark script's run.

    Parameters
    ----------
    name : str
        The benchmark's name (``bench_<name>.py``).
    rows : list of dict
        Its result rows (empty when it failed).
    error : str or None
        Why it failed: the exit status and the last line of its error output, or the problem
        with its JSON.
    seconds : float
        Wall-clock time of the whole script.
    output : str
        What the script printed.
    """

    name: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    error: str | None = None
    seconds: float = 0.0
    output: str = ""

    @property
    def ran(self) -> bool:
        """True when the script succeeded and wrote valid rows."""
        return self.error is None


def discover(folder: Path) -> dict[str, Path]:
    """The benchmark scripts ``bench_<name>.py`` of ``folder``, by name, sorted.

    Raises
    ------
    InvalidArgumentError
        ``folder`` is not a folder.
    """
    if not folder.is_dir():
        raise InvalidArgumentError(
            "benchmarks", "a folder of bench_<name>.py scripts (run from a source checkout)",
            str(folder))
    scripts = sorted(folder.glob("bench_*.py"))
    return {path.stem.removeprefix("bench_"): path for path in scripts}


def run_benchmark(name: str, script: Path, timeout: float | None = None) -> BenchmarkOutcome:
    """Run one benchmark script with ``--json`` and read its rows.

    Parameters
    ----------
    name : str
        The benchmark's name.
    script : pathlib.Path
        The script.
    timeout : float, optional
        Seconds after which the script is stopped and reported as failed.
    """
    with tempfile.TemporaryDirectory(prefix="constrained-control-bench-") as folder:
        result_file = Path(folder) / "result.json"
        start = time.perf_counter()
        try:
            completed = subprocess.run(
                [sys.executable, str(script), "--json", str(result_file)],
                capture_output=True, text=True, timeout=timeout, check=False,
                cwd=script.parent.parent,
            )
        except subprocess.TimeoutExpired:
            return BenchmarkOutcome(name, error=f"stopped after {timeout} s",
                                    seconds=time.perf_counter() - start)
        seconds = time.perf_counter() - start
        output = completed.stdout
        if completed.returncode != 0:
            lines = (completed.stderr or completed.stdout).strip().splitlines()
            last = lines[-1] if lines else "(no output)"
            return BenchmarkOutcome(name, error=f"exit status {completed.returncode}: {last}",
                                    seconds=seconds, output=output)
        try:
            document = json.loads(result_file.read_text(encoding="utf-8"))
            rows = validate_rows(document)
        except (OSError, ValueError) as error:
            return BenchmarkOutcome(name, error=f"{type(error).__name__}: {error}",
                                    seconds=seconds, output=output)
    return BenchmarkOutcome(name, rows=rows, seconds=seconds, output=output)


def validate_rows(document: Any) -> list[dict[str, Any]]:
    """Check a benchmark script's JSON and return its rows.

    Examples
    --------
    >>> row = {"name": "sim", "case": "tank", "metric": "seconds per run", "ours": 0.1,
    ...        "peers": {"python-control": 1.0}, "ratio_to": {"python-control": 10.0}, "note": ""}
    >>> len(validate_rows({"benchmarks": [row]}))
    1
    >>> validate_rows({"benchmarks": [{"name": "sim"}]})
    Traceback (most recent call last):
    ...
    ValueError: benchmark row 0 lacks case, metric, ours, peers, ratio_to, note
    """
    if not isinstance(document, Mapping) or not isinstance(document.get("benchmarks"), list):
        raise ValueError('expected {"benchmarks": [...]} in the JSON the script wrote')
    rows = []
    for index, row in enumerate(document["benchmarks"]):
        if not isinstance(row, Mapping):
            raise ValueError(f"benchmark row {index} is not an object")
        missing = [key for key in ROW_KEYS if key not in row]
        if missing:
            raise ValueError(f"benchmark row {index} lacks {', '.join(missing)}")
        if not isinstance(row["peers"], Mapping) or not isinstance(row["ratio_to"], Mapping):
            raise ValueError(f"benchmark row {index}: peers and ratio_to must be objects")
        rows.append(dict(row))
    return rows


def benchmarks_document(outcomes: Iterable[BenchmarkOutcome]) -> dict[str, Any]:
    """The merged ``{"benchmarks": [...]}`` document, rows in run order.

    Failed scripts are listed under an extra key ``"failed": [{"name", "error"}]``, present
    only when a script failed.
    """
    outcomes = list(outcomes)
    document: dict[str, Any] = {
        "benchmarks": [json_ready(row) for outcome in outcomes for row in outcome.rows]
    }
    failed = [{"name": outcome.name, "error": outcome.error}
              for outcome in outcomes if not outcome.ran]
    if failed:
        document["failed"] = failed
    return document
