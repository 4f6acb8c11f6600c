"""Reliability figures: examples per invariant, malformed inputs, faults injected, results lost.

Runs ``constrained_control.reliability.run_reliability`` (Hypothesis, fixed seed) with the
conformance battery of ``tests/conformance/battery.py`` (loaded from this checkout by path)
and the scenario and sweep files of ``examples/`` as the seeds of the file fuzzing, and
prints one line per figure; ``--json FILE`` writes them in the schema of
``constrained-control bench``: ``{"benchmarks": [{"name", "case", "metric", "ours", "peers",
"ratio_to", "note"}]}``. These are counts, not timings, so ``peers`` and ``ratio_to`` are
empty. The script exits 1 when an invariant failed, a malformed input ended in anything but
a clear library error, or a result was lost. docs/reliability.md explains each figure.

Run: python benchmarks/bench_reliability.py [--examples 40] [--seed 0] [--json out.json]
[--quick] [--details details.json]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path
from typing import Any

from constrained_control.reliability import run_reliability

ROOT = Path(__file__).resolve().parents[1]


def load_battery() -> Any:
    """``check_controller`` of tests/conformance/battery.py, or None outside a checkout."""
    path = ROOT / "tests" / "conformance" / "battery.py"
    if not path.exists():
        return None
    spec = importlib.util.spec_from_file_location("conformance_battery", path)
    if spec is None or spec.loader is None:
        return None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.check_controller


def rows(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The figures as bench rows."""
    out: list[dict[str, Any]] = []

    def row(case: str, metric: str, value: Any, note: str = "") -> None:
        out.append({"name": "reliability", "case": case, "metric": metric, "ours": value,
                    "peers": {}, "ratio_to": {}, "note": note})

    for name, entry in result["invariants"].items():
        row(name, "examples tried", entry["examples"],
            f"{len(entry['failures'])} failing" + (f": {entry['failures'][0][:200]}"
                                                   if entry["failures"] else ""))
    malformed = result.get("malformed_inputs")
    if malformed is not None:
        row("constructors", "malformed inputs tried", malformed["tried"],
            f"{malformed['clear']} clear library errors naming the argument, "
            f"{len(malformed['names_other'])} naming another, {len(malformed['accepted'])} "
            f"accepted, {len(malformed['failures'])} other exceptions or hangs")
        random = malformed["random"]
        row("constructors", "random inputs tried", random["tried"],
            f"{random['rejected']} rejected with a library error, {random['accepted']} "
            f"accepted, {len(random['failures'])} other exceptions or hangs")
        row("constructors", "failing call sites", len(malformed["failure_sites"]),
            "; ".join(f"{site} ({n})" for site, n in malformed["failure_sites"].items()))
    files = result.get("config_files")
    if files is not None:
        row("scenario/sweep files", "mutated files tried", files["tried"],
            f"{files['clear']} one-line errors naming the file and key, {files['valid']} still "
            f"valid, {len(files['unclear'])} unclear, {len(files['failures'])} other exceptions "
            f"or hangs")
    faults = result["faults_injected"]
    row("faults", "faults injected", faults["total"],
        ", ".join(f"{k}: {v}" for k, v in faults.items() if k != "total"))
    row("faults", "results lost", result["results_lost"],
        "loop samples without a finite command (must be 0)")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--details", type=Path, default=None,
                        help="write the full result (every failure message) here")
    parser.add_argument("--quick", action="store_true", help="8 examples per invariant")
    args = parser.parse_args()
    examples = 8 if args.quick else args.examples
    start = time.perf_counter()
    toml = sorted((ROOT / "examples").glob("*.toml"))
    files = ([p for p in toml if "sweep" not in p.name], [p for p in toml if "sweep" in p.name])
    result = run_reliability(examples, args.seed, battery=load_battery(),
                             config_files=files if toml else None)
    seconds = time.perf_counter() - start
    table = rows(result)
    print(f"reliability (seed {args.seed}, {examples} examples per invariant part, "
          f"{seconds:.0f} s)")
    for entry in table:
        print(f"  {entry['case']:<18} {entry['metric']:<24} {entry['ours']:>7}  {entry['note']}")
    for item in result["not_covered"]:
        print(f"  not covered: {item}")
    if args.json is not None:
        args.json.write_text(json.dumps({"benchmarks": table}, indent=2) + "\n", encoding="utf-8")
    if args.details is not None:
        args.details.write_text(json.dumps(result, indent=2, default=str) + "\n",
                                encoding="utf-8")
    malformed = result.get("malformed_inputs", {})
    files = result.get("config_files", {})
    failed = (any(e["failures"] for e in result["invariants"].values())
              or malformed.get("failures") or malformed.get("random", {}).get("failures")
              or files.get("failures") or files.get("unclear") or result["results_lost"])
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
