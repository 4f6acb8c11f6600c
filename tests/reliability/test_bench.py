"""The reliability figures script runs end to end and reports nothing lost."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_bench_reliability_quick_reports_zero_lost(tmp_path):
    out = tmp_path / "reliability.json"
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_reliability.py"), "--quick",
         "--json", str(out)],
        capture_output=True, text=True, timeout=900, check=False,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    rows = json.loads(out.read_text())["benchmarks"]
    lost = {r["case"]: r["ours"] for r in rows if r["metric"] == "results lost"}
    assert lost == {"faults": 0, "dask sweep": 0}
    faults = {r["case"]: r["ours"] for r in rows if r["metric"] == "faults injected"}
    assert faults["dask sweep"] == 6 and faults["faults"] > 0
