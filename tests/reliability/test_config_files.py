"""Mutated scenario and sweep files give one clear error: ``FILE: KEY: expected ...``, exit 2.

The valid files of ``examples/`` are the seeds: ``fuzz_config_files`` deletes keys, replaces
values by random TOML values, adds unknown keys, truncates the text or inserts random bytes,
and reads each file the way ``constrained-control run`` / ``sweep`` do.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from constrained_control import cli
from constrained_control.reliability import fuzz_config_files, to_toml
from tests.reliability.counts import SEED, examples

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SCENARIOS = sorted(p for p in EXAMPLES.glob("*.toml") if "sweep" not in p.name)
SWEEPS = sorted(p for p in EXAMPLES.glob("*.toml") if "sweep" in p.name)


@pytest.mark.parametrize("slow", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_mutated_files_give_one_clear_error(slow: bool) -> None:
    n = examples("config_files", slow)
    outcome = fuzz_config_files(n, SEED, SCENARIOS, SWEEPS)
    assert outcome["tried"] == n
    # every mutation ends valid or in one clear line (bugs 4 and 5 of docs/reliability.md, a
    # missing base file and millions of draws, are fixed: both now give a clear error)
    assert outcome["failures"] == []
    assert outcome["unclear"] == []
    assert (outcome["clear"] + outcome["valid"] + len(outcome["unclear"])
            + len(outcome["failures"])) == n
    assert outcome["clear"] > n // 2  # most mutations break the file
    assert set(outcome["per_file"]) == {p.name for p in SCENARIOS + SWEEPS}


def test_toml_writer_round_trips_every_example() -> None:
    for path in SCENARIOS + SWEEPS:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
        assert tomllib.loads(to_toml(document)) == document, path.name


@pytest.mark.parametrize("mutation", ["delete", "type", "truncate", "garbage"])
def test_command_line_exits_2_with_one_line(mutation: str, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    source = EXAMPLES / "first_order_pi.toml"
    document = tomllib.loads(source.read_text(encoding="utf-8"))
    path = tmp_path / "loop.toml"
    if mutation == "delete":
        del document["controller"]["gain"]
        path.write_text(to_toml(document), encoding="utf-8")
        key = "controller"
    elif mutation == "type":
        document["actuator"]["lower"] = [[1, "x"]]
        path.write_text(to_toml(document), encoding="utf-8")
        key = "actuator.lower"
    elif mutation == "truncate":
        path.write_text(to_toml(document)[:40], encoding="utf-8")
        key = "valid TOML"
    else:
        path.write_bytes(to_toml(document).encode()[:30] + b"\xff\xfe" + b"[plant]\n")
        key = "UTF-8"
    code = cli.main(["run", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1, err
    assert str(path) in err[0] and key in err[0] and "expected" in err[0]
