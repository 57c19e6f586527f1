"""The README's first model runs as written, and its energy balances.

The block under "A first model in Python" is executed as it stands; the work
of the motor torque, the damper and the gravity and spring potentials must
account for the kinetic energy to within the run's tolerance (a conservation
law, ``flexdae.post.energy.energy_balance``).
"""

from __future__ import annotations

import re
from pathlib import Path

from flexdae.post.energy import energy_balance

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_first_model_runs_and_its_energy_balances(capsys):
    text = README.read_text()
    section = text.split("## A first model in Python", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    scope: dict = {}
    exec(compile(code, str(README), "exec"), scope)  # noqa: S102
    res, model = scope["res"], scope["model"]
    assert res.success
    assert "rocker swing" in capsys.readouterr().out
    balance = energy_balance(res, model)
    assert balance["max_error"] < 1e-4  # rtol 1e-6, output spacing 1 ms
