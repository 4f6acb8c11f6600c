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


KILLED = (1, 4)  # tasks whose first attempt kills its Dask worker


def crash_first_attempt(task: Any, results: str) -> str:
    """Kill the worker process (os._exit) on the first attempt at the tasks in KILLED."""
    import os

    from constrained_control.sweep.tasks import run_task

    marker = Path(results).parent / f"killed-{task.index}"
    if task.index in KILLED and not marker.exists():
        marker.touch()
        os._exit(1)
    return run_task(task, results)


def sweep_faults() -> dict[str, Any]:
    """Faults in a Dask sweep: killed workers, then an interruption (half the results lost).

    Runs ``examples/first_order_pi_sweep.toml`` (8 tasks) on a local cluster; counts the
    faults injected, the results present, duplicates, and tasks recomputed by the resume.
    """
    import shutil
    import tempfile

    import distributed

    from constrained_control.sweep.runner import load_sweep, run_sweep
    from constrained_control.sweep.tasks import ATTEMPTS, read_result

    work = Path(tempfile.mkdtemp())
    try:
        for name in ("first_order_pi_sweep.toml", "first_order_pi.toml"):
            shutil.copy(ROOT / "examples" / name, work / name)
        path = work / "first_order_pi_sweep.toml"
        sweep = load_sweep(path)
        out = work / "out"
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster, \
                distributed.Client(cluster) as client:
            first = run_sweep(sweep, path, out, client=client, task_function=crash_first_attempt)
            killed = sum((out / f"killed-{i}").exists() for i in KILLED)
            results = sorted((out / "results").glob("*.parquet"))
            indices = [read_result(f)["index"] for f in results]
            # an interruption: half of the finished results are lost, then the sweep resumes
            removed = results[: len(results) // 2]
            for f in removed:
                f.unlink()
            attempts_before = len(list((out / ATTEMPTS).iterdir()))
            second = run_sweep(sweep, path, out, client=client)
            attempts_after = len(list((out / ATTEMPTS).iterdir()))
            final = [read_result(f)["index"] for f in sorted((out / "results").glob("*.parquet"))]
        tasks = len(first.tasks)
        return {
            "tasks": tasks,
            "workers_killed": killed,
            "results_removed": len(removed),
            "recomputed": attempts_after - attempts_before,
            "duplicates": len(indices) - len(set(indices)),
            "lost": tasks - len(set(final)),
            "complete": bool(first.complete and second.complete
                             and sorted(final) == list(range(tasks))),
        }
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--details", type=Path, default=None,
                        help="write the full result (every failure message) here")
    parser.add_argument("--quick", action="store_true", help="8 examples per invariant")
    parser.add_argument("--no-sweep", action="store_true", help="skip the Dask sweep faults")
    args = parser.parse_args()
    examples = 8 if args.quick else args.examples
    start = time.perf_counter()
    toml = sorted((ROOT / "examples").glob("*.toml"))
    files = ([p for p in toml if "sweep" not in p.name], [p for p in toml if "sweep" in p.name])
    result = run_reliability(examples, args.seed, battery=load_battery(),
                             config_files=files if toml else None)
    sweep = None if args.no_sweep else sweep_faults()
    seconds = time.perf_counter() - start
    table = rows(result)
    if sweep is not None:
        table.append({"name": "reliability", "case": "dask sweep", "metric": "faults injected",
                      "ours": sweep["workers_killed"] + sweep["results_removed"], "peers": {},
                      "ratio_to": {},
                      "note": f"{sweep['workers_killed']} workers killed mid-task, "
                              f"{sweep['results_removed']} finished results removed before a "
                              f"resume; {sweep['recomputed']} tasks recomputed by the resume"})
        table.append({"name": "reliability", "case": "dask sweep", "metric": "results lost",
                      "ours": sweep["lost"], "peers": {}, "ratio_to": {},
                      "note": f"of {sweep['tasks']} tasks; {sweep['duplicates']} duplicates; "
                              "every result present exactly once" if sweep["complete"]
                              else "INCOMPLETE"})
    print(f"reliability (seed {args.seed}, {examples} examples per invariant part, "
          f"{seconds:.0f} s)")
    for entry in table:
        print(f"  {entry['case']:<18} {entry['metric']:<24} {entry['ours']:>7}  {entry['note']}")
    for item in result["not_covered"]:
        if sweep is not None and item.startswith("Dask worker kills"):
            continue  # measured above by sweep_faults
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
              or files.get("failures") or files.get("unclear") or result["results_lost"]
              or (sweep is not None and (sweep["lost"] or sweep["duplicates"]
                                         or not sweep["complete"]
                                         or sweep["recomputed"] != sweep["results_removed"])))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
