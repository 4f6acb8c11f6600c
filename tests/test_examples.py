"""Every script in examples/ runs and prints what it promises."""

import runpy
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(path, capsys):
    runpy.run_path(str(path), run_name="__main__")
    out = capsys.readouterr().out
    assert out.strip(), f"{path.name} printed nothing"


def test_retrofit_example_numbers(capsys):
    runpy.run_path(str(EXAMPLES[0].parent / "retrofit_anti_windup.py"), run_name="__main__")
    lines = capsys.readouterr().out.splitlines()
    index = {line.split(" index")[0].strip(): float(line.rsplit("=", 1)[1]) for line in lines[1:]}
    # Table 2.7, r = 1: min(I) = 0.0348 for Ms over 600 s; over 900 s the index of Ms is
    # smaller and no anti-windup is about 2.5 times worse
    assert index["slowest poles"] < index["no anti-windup"] / 2
