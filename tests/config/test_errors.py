"""Every mistake in a scenario file is one line: file, key path, what was expected.

The expected messages are written out literally: they are the user interface.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from constrained_control.config import ConfigError, load_scenario

BASE = """
[plant]
num = [2.0]
den = [5.0, 1.0]

[actuator]
lower = -1.0
upper = 1.0

[controller]
{controller}

[scenario]
duration = 5.0
{scenario}
"""
PID = 'type = "pid"\ngain = 3.0\nintegral_time = 2.0\nsample_time = 0.1'
STATESPACE = textwrap.dedent("""\
    type = "statespace"
    sample_time = 0.1
    anti_windup = "astrom"
    poles = [-1.0, -2.0]
    [controller.pid]
    gain = 1.0
    integral_time = 2.0
    derivative_time = 1.0
    filter_ratio = 5.0""")


def _file(tmp_path: Path, controller: str = PID, scenario: str = "reference = 1.0",
          replace: tuple[str, str] | None = None) -> Path:
    text = BASE.format(controller=controller, scenario=scenario)
    if replace is not None:
        assert replace[0] in text
        text = text.replace(*replace)
    path = tmp_path / "loop.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _message(path: Path) -> str:
    with pytest.raises(ConfigError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert "\n" not in message
    return message.replace(str(path), "loop.toml")


CASES = [
    # (controller, scenario, replace, expected message)
    (STATESPACE.replace("[-1.0, -2.0]", '[-1.0, "x"]'), "reference = 1.0", None,
     "loop.toml: controller.poles[1]: expected a number or an [re, im] pair, got 'x'"),
    (STATESPACE.replace("[-1.0, -2.0]", "[-1.0, -2.0, -3.0]"), "reference = 1.0", None,
     "loop.toml: controller.poles: expected shape (2,), got (3,)"),
    (STATESPACE.replace("poles = [-1.0, -2.0]\n", ""), "reference = 1.0", None,
     'loop.toml: controller: expected poles (the eigenvalues of F - M H) for anti_windup = '
     '"astrom"'),
    (STATESPACE.replace('"astrom"', '"astro"'), "reference = 1.0", None,
     "loop.toml: controller.anti_windup: expected one of 'astrom', 'kapoor', 'hanus', "
     "'cautious', 'slowest' or 'none', got 'astro'"),
    (PID.replace("integral_time", "intergral_time"), "reference = 1.0", None,
     "loop.toml: controller.intergral_time: expected no such key (valid keys: "
     "derivative_filter, derivative_time, derivative_weight, gain, hysteresis, "
     "integral_time, sample_time, setpoint_weight, sign_logic, tracking_time, type, "
     "variant), got 2.0"),
    (PID.replace('"pid"', '"lqr"'), "reference = 1.0", None,
     "loop.toml: controller: expected type one of 'pid', 'statespace', 'mpc', "
     "'gain_scheduling', got {'type': 'lqr', 'gain': 3.0, 'integral_time': 2.0, 'sampl..."),
    (PID.replace("sample_time = 0.1", "sample_time = -0.1"), "reference = 1.0", None,
     "loop.toml: controller.sample_time: expected a number > 0.0, got -0.1"),
    (PID.replace("gain = 3.0", "gain = 0.0"), "reference = 1.0", None,
     "loop.toml: controller.gain: expected a non-zero proportional gain, got 0.0"),
    (PID, "reference = [1.0, 2.0]", None,
     "loop.toml: scenario.reference[0].value: expected 1 component (the controller's "
     "references), got [1.0, 2.0]"),
    (PID, "reference = 1.0\n[[scenario.loads]]\ntime = 1.0\nvalue = [1.0, 2.0]", None,
     "loop.toml: scenario.loads[0].value: expected shape (1,), got (2,)"),
    (PID, "reference = 1.0\n[[scenario.impulses]]\ntime = 1.0\ndelta = [1.0, 2.0]", None,
     "loop.toml: scenario.impulses[0].delta: expected shape (1,), got (2,)"),
    (PID, "reference = 1.0\n[scenario.noise]\nkind = \"uniform\"\nstd = 0.1", None,
     'loop.toml: scenario.noise: expected bound (and no std) for kind = "uniform"'),
    (PID, "reference = 1.0\nsample_time = 0.2", None,
     "loop.toml: scenario.sample_time: expected the controller's sample time 0.1 (or no "
     "key), got 0.2"),
    (PID, "reference = 1.0", ("den = [5.0, 1.0]", "den = [5.0, 1.0]\nA = [[1.0]]"),
     "loop.toml: plant: expected either A, B, C[, D] (state space) or num, den (transfer "
     "function), not both"),
    (PID, "reference = 1.0", ("num = [2.0]\nden = [5.0, 1.0]",
                               "A = [[-1.0, 0.0]]\nB = [[1.0]]\nC = [[1.0]]"),
     "loop.toml: plant.A: expected shape (n, n), got (1, 2)"),
    (PID, "reference = 1.0", ("upper = 1.0", "upper = -2.0"),
     "loop.toml: actuator.lower: expected lower <= upper elementwise (upper=[-2.]), got "
     "array([-1.])"),
    (PID, "reference = 1.0", ("duration = 5.0", "duration = \"long\""),
     "loop.toml: scenario.duration: expected a number, got 'long'"),
    (PID, "reference = 1.0", ("[scenario]\nduration = 5.0\nreference = 1.0", ""),
     "loop.toml: scenario: expected this key (required)"),
]


@pytest.mark.parametrize(("controller", "scenario", "replace", "expected"), CASES)
def test_one_line_message_with_key_path(tmp_path, controller, scenario, replace, expected):
    assert _message(_file(tmp_path, controller, scenario, replace)) == expected


def test_invalid_toml_names_the_line(tmp_path):
    path = tmp_path / "loop.toml"
    path.write_text("[plant]\nnum = [1.0,, 2.0]\n", encoding="utf-8")
    message = _message(path)
    assert message.startswith("loop.toml: expected valid TOML (")
    assert message.endswith("(Invalid value (at line 2, column 12))")


def test_missing_file(tmp_path):
    assert _message(tmp_path / "loop.toml") == "loop.toml: expected an existing file (not found)"


def test_library_design_errors_name_the_controller(tmp_path):
    hanus = STATESPACE.replace('"astrom"', '"hanus"').replace("poles = [-1.0, -2.0]\n", "")
    hanus = hanus.replace("[controller.pid]\ngain = 1.0\nintegral_time = 2.0\n"
                          "derivative_time = 1.0\nfilter_ratio = 5.0",
                          "[controller.matrices]\nF = [[0.0]]\nGr = [[1.0]]\nGy = [[1.0]]\n"
                          "H = [[1.0]]\nJr = [[0.0]]\nJy = [[1.0]]")
    message = _message(_file(tmp_path, hanus))
    assert message.startswith("loop.toml: controller: expected a usable controller "
                              "(DesignError: Jr")


EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "double_tank_pid.toml"


@pytest.mark.parametrize(("old", "new", "expected"), [
    ("Full = [0.0, 900.0]", "Full = [0.0, 900.0, 3.0]",
     "loop.toml: awbt.windows.Full: expected a list of 2 values, got [0.0, 900.0, 3.0]"),
    ("Full = [0.0, 900.0]", "Full = [900.0, 0.0]",
     "loop.toml: awbt.windows.Full: expected a window (t0, t1) with t0 < t1, got (900.0, 0.0)"),
    ("astrom_poles = [-0.05, -0.05]", "astrom_poles = [-0.05]",
     "loop.toml: awbt.astrom_poles: expected shape (2,), got (1,)"),
])
def test_awbt_options_errors(tmp_path, old, new, expected):
    from constrained_control.config.awbt import assistant

    path = tmp_path / "loop.toml"
    path.write_text(EXAMPLE.read_text().replace(old, new), encoding="utf-8")
    with pytest.raises(ConfigError) as caught:
        assistant(load_scenario(path), path)
    assert str(caught.value).replace(str(path), "loop.toml") == expected


@pytest.mark.parametrize(("old", "new", "expected"), [
    ("gain = 3.0", 'gain = "3.0"', "loop.toml: controller.gain: expected a number, got '3.0'"),
    ("lower = -1.0", 'lower = "-1"',
     "loop.toml: actuator.lower: expected a number or a list, got '-1'"),
    ("den = [5.0, 1.0]", 'den = [5.0, "1"]',
     "loop.toml: plant.den[1]: expected a number, got '1'"),
])
def test_no_coercion_of_strings(tmp_path, old, new, expected):
    assert _message(_file(tmp_path, replace=(old, new))) == expected
