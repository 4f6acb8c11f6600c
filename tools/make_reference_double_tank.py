"""Write studies/reference/double_tank_pid.json and double_tank_pole_placement.json.

The thesis values are typed once here, from the tables as printed (thesis L1664-1740,
L1796-1805; DETAILS.md 1.6) and the eigenvalues quoted in the text (L1604-1627).
Run: python tools/make_reference_double_tank.py
"""

import json
from pathlib import Path

from constrained_control.sim.experiment import rank_string

OUT = Path(__file__).resolve().parents[1] / "src/constrained_control/studies/reference"
DESIGNS = ["Ma", "Mk", "Mh", "Ms", "no AWBT"]


def table_checks(table, columns, rows, values, minima, tol=0.02, rel=0.01):
    checks = []
    for design, row in zip(rows, values, strict=True):
        for column, value in zip(columns, row, strict=True):
            checks.append(
                {
                    "quantity": f"{table} {design} {column}",
                    "source": table,
                    "thesis": value,
                    "tolerance": tol,
                    "relative": False,
                    "note": "",
                }
            )
    for column, value in zip(columns, minima, strict=True):
        checks.append(
            {
                "quantity": f"{table} min(I) {column}",
                "source": table,
                "thesis": value,
                "tolerance": rel,
                "relative": True,
                "note": "",
            }
        )
    return checks


def ranking(rows, values, columns, table):
    out = []
    for j, column in enumerate(columns):
        col = {d: round(v[j], 2) for d, v in zip(rows, values, strict=True)}
        out.append(
            {
                "quantity": f"{table} ranking {column}",
                "source": table,
                "thesis": rank_string(col),
                "tolerance": 0,
                "relative": False,
                "note": "designs from best to worst; '=' where the printed values tie",
            }
        )
    return out


def pid_reference():
    t26 = [
        [1.11, 1.11, 1.11, 1.07],
        [1.34, 1.50, 1.24, 1.04],
        [1.17, 1.12, 1.21, 1.23],
        [1.00, 1.00, 1.00, 1.00],
        [2.19, 2.44, 1.96, 1.93],
    ]
    t26_min = [0.0478, 0.0696, 0.0582, 0.0155]
    c26 = ["Full", "Reference", "Impulse", "Load"]
    t27 = [
        [1.33, 1.11, 1.09, 1.04, 1.03, 1.01],
        [2.21, 1.50, 1.34, 1.22, 1.13, 1.08],
        [1.76, 1.12, 1.26, 1.12, 1.02, 1.01],
        [1.00] * 6,
        [1.99, 2.46, 2.56, 2.20, 2.02, 1.36],
    ]
    t27_min = [0.0098, 0.0348, 0.0728, 0.1434, 0.2500, 0.4009]
    c27 = ["r=0.5", "r=1", "r=1.5", "r=2", "r=2.5", "r=3"]
    t28 = [
        [1.24, 1.11, 1.11, 1.10, 1.08],
        [2.21, 1.24, 1.09, 1.06, 1.05],
        [1.05, 1.21, 1.35, 1.38, 1.38],
        [1.00] * 5,
        [2.26, 1.96, 1.97, 1.98, 2.00],
    ]
    t28_min = [0.0024, 0.0291, 0.0698, 0.1127, 0.1568]
    c28 = ["dx2=0.1", "dx2=0.5", "dx2=1", "dx2=1.5", "dx2=2"]
    eig = "text L1604-1627"
    checks = [
        {
            "quantity": "closed-loop pole 1 (real)",
            "source": eig,
            "thesis": -0.2549,
            "tolerance": 5e-5,
        },
        {
            "quantity": "closed-loop pole 2 (real)",
            "source": eig,
            "thesis": -0.0569,
            "tolerance": 5e-5,
        },
        {
            "quantity": "closed-loop poles 3,4 real part",
            "source": eig,
            "thesis": -0.0257,
            "tolerance": 5e-5,
        },
        {
            "quantity": "closed-loop poles 3,4 imaginary part",
            "source": eig,
            "thesis": 0.0386,
            "tolerance": 5e-5,
        },
        {"quantity": "Ma eig(F-MH) 1", "source": "L1615-1618", "thesis": -0.05, "tolerance": 5e-5},
        {"quantity": "Ma eig(F-MH) 2", "source": "L1615-1618", "thesis": -0.05, "tolerance": 5e-5},
        {
            "quantity": "Mk eig(F-MH) 1",
            "source": "L1620 (Kapoor (2.41))",
            "thesis": -0.2549,
            "tolerance": 5e-5,
        },
        {
            "quantity": "Mk eig(F-MH) 2",
            "source": "L1620 (Kapoor (2.41))",
            "thesis": -0.0569,
            "tolerance": 5e-5,
        },
        {
            "quantity": "Mh eig(F-MH) real part",
            "source": "L1622-1623 (M = Gr Jr^-1)",
            "thesis": -0.0118,
            "tolerance": 5e-5,
        },
        {
            "quantity": "Mh eig(F-MH) imaginary part",
            "source": "L1622-1623 (M = Gr Jr^-1)",
            "thesis": 0.0379,
            "tolerance": 5e-5,
        },
        {
            "quantity": "Ms eig(F-MH) real part",
            "source": "L1624-1627 (slowest poles)",
            "thesis": -0.0257,
            "tolerance": 5e-5,
        },
        {
            "quantity": "Ms eig(F-MH) imaginary part",
            "source": "L1624-1627 (slowest poles)",
            "thesis": 0.0386,
            "tolerance": 5e-5,
        },
        {
            "quantity": "unconstrained step overshoot (%)",
            "source": "2.6.2, DETAILS 1.6",
            "thesis": 2.0,
            "tolerance": 0.1,
        },
        {
            "quantity": "Fig 2.22 marginal design: min y after 300 s",
            "source": "Fig 2.22",
            "thesis": 0.69,
            "tolerance": 0.05,
            "note": "DETAILS 1.4: keeps oscillating at about 0.69-2.07 after 300 s",
        },
        {
            "quantity": "Fig 2.22 marginal design: max y after 300 s",
            "source": "Fig 2.22",
            "thesis": 2.07,
            "tolerance": 0.05,
        },
        {
            "quantity": "Fig 2.24 cautiousness: gamma where eig(F-MH) become real",
            "source": "Fig 2.24, DETAILS 1.4",
            "thesis": 5.0,
            "tolerance": 0.5,
            "note": "DETAILS: meets the real axis near -0.036 at gamma ~ 5",
        },
        {
            "quantity": "Fig 2.24 cautiousness: real-axis meeting point",
            "source": "Fig 2.24, DETAILS 1.4",
            "thesis": -0.036,
            "tolerance": 0.002,
        },
        {
            "quantity": "Fig 2.24 cautiousness: eig(F-MH) as gamma -> inf (fast pole)",
            "source": "Fig 2.24",
            "thesis": -0.3333,
            "tolerance": 1e-3,
        },
        {
            "quantity": "Fig 2.24 cautiousness reaches the Ma or Ms poles",
            "source": "text L1689-1692",
            "thesis": "no",
            "tolerance": 0,
        },
    ]
    for c in checks:
        c.setdefault("relative", False)
        c.setdefault("note", "")
    checks += table_checks("Table 2.6", c26, DESIGNS, t26, t26_min)
    checks += ranking(DESIGNS, t26, c26, "Table 2.6")
    checks += table_checks("Table 2.7", c27, DESIGNS, t27, t27_min)
    checks += ranking(DESIGNS, t27, c27, "Table 2.7")
    checks += table_checks("Table 2.8", c28, DESIGNS, t28, t28_min)
    checks += ranking(DESIGNS, t28, c28, "Table 2.8")
    notes = [
        "Plant (2.180)-(2.181) with alpha = 0.015, beta = 0.05 and the PID K = 5, Ti = 40, Td = 15, "
        "N = 5, b = 0.3 with the derivative on the error (DETAILS 1.1-1.3): not printed in the "
        "thesis, recovered because they reproduce its closed-loop poles and tables.",
        "Kapoor's (2.41) lost a minus sign in the extraction; M = -T2^-1 T1 B is used (DETAILS 1.4).",
        "Experiments (DETAILS 1.6): impulse x2 += 0.5 at 300 s, load -0.65 added after the "
        "saturation from 600 s; the controller runs at 0.01 s (continuous-time loop) in the full "
        "mode and 0.02 s in the quick mode.",
        "Eigenvalues are computed by the design functions of awbt/design.py, never typed in.",
    ]
    return {
        "name": "double_tank_pid",
        "section": "2.6.2",
        "title": "Double tank, 2-DoF PID with observer-based AWBT (Figs 2.21-2.24, Tables 2.6-2.8)",
        "checks": checks,
        "notes": notes,
    }


def pole_placement_reference():
    rows = ["Mk", "Ms", "Mc", "no AWBT"]
    t29 = [
        [1.26, 1.01, 1.89, 1.31],
        [1.12, 1.41, 1.00, 1.00],
        [1.00, 1.00, 1.22, 1.22],
        [2.04, 3.06, 1.15, 2.08],
    ]
    t29_min = [0.0551, 0.0841, 0.0617, 0.0048]
    cols = ["Full", "Reference", "Impulse", "Load"]
    checks = [
        {
            "quantity": "r1 (2.194)",
            "source": "(2.194), DETAILS 1.7",
            "thesis": 0.5312,
            "tolerance": 5e-5,
        },
        {
            "quantity": "s0 (2.197)",
            "source": "(2.197), DETAILS 1.7",
            "thesis": 102.890,
            "tolerance": 5e-4,
        },
        {
            "quantity": "s1 (2.196)",
            "source": "(2.196), DETAILS 1.7",
            "thesis": 5.75526,
            "tolerance": 5e-5,
        },
        {
            "quantity": "s2 (2.195)",
            "source": "(2.195), DETAILS 1.7",
            "thesis": 0.186298,
            "tolerance": 5e-6,
        },
        {
            "quantity": "unconstrained step overshoot (%)",
            "source": "L1765-1768 ('12% overshoot')",
            "thesis": 12.0,
            "tolerance": 0.5,
            "note": "DETAILS 1.7: 12.4 %",
        },
        {
            "quantity": "Mk eig(F-MH) 1",
            "source": "DETAILS 1.7",
            "thesis": -0.2549,
            "tolerance": 5e-4,
            "note": "a double pole: the computed pair splits by about sqrt(eps)",
        },
        {
            "quantity": "Mk eig(F-MH) 2",
            "source": "DETAILS 1.7",
            "thesis": -0.2549,
            "tolerance": 5e-4,
        },
        {
            "quantity": "Ms eig(F-MH) real part",
            "source": "L1762-1765",
            "thesis": -0.0257,
            "tolerance": 5e-5,
        },
        {
            "quantity": "Ms eig(F-MH) imaginary part",
            "source": "L1762-1765",
            "thesis": 0.0386,
            "tolerance": 5e-5,
        },
    ]
    for c in checks:
        c.setdefault("relative", False)
        c.setdefault("note", "")
    t_checks = table_checks("Table 2.9", cols, rows, t29, t29_min)
    for c in t_checks:
        if " Mc " in c["quantity"]:
            c["note"] = "Mc is a reconstruction (fitted to Table 2.9), see the notes"
    checks += t_checks
    checks += [c for c in ranking(rows, t29, cols, "Table 2.9")]
    notes = [
        "Pole placement (2.191)-(2.197): T(s) = (a4/(alpha beta)) Ao(s) (the 1/(alpha beta) is lost "
        "at L1744 and needed for unit DC gain); Ao = (s + 0.2549)^2, Ac roots -0.0257 +/- 0.0386i.",
        "Experiment (DETAILS 1.7): unit step at 0, x2 += 0.5 at 250 s, load -0.65 from 500 s, 750 s.",
        "Mc is not recoverable from the text (its definition is lost). Reconstruction: eig(F - M H) "
        "= -0.0687 +/- 0.0359i, the least-squares fit of Table 2.9 (DETAILS 1.7). Its Table 2.9 "
        "values are therefore fitted, not predicted. The design assistant's numeric search "
        "(awbt/compare.py) is reported beside it.",
    ]
    return {
        "name": "double_tank_pole_placement",
        "section": "2.6.2",
        "title": "Double tank, pole placement with AWBT (Figs 2.25-2.26, Table 2.9)",
        "checks": checks,
        "notes": notes,
    }


if __name__ == "__main__":
    for data in (pid_reference(), pole_placement_reference()):
        path = OUT / f"{data['name']}.json"
        path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
        print(path, len(data["checks"]), "checks")
