"""The README's worked example runs and prints what the README says it does."""

from __future__ import annotations

import pathlib
import re

import numpy as np

README = pathlib.Path(__file__).parent.parent / "README.md"


def test_worked_example_runs_and_its_numbers_hold():
    text = README.read_text()
    code = re.search(r"## Worked example\s+```python\n(.*?)```", text, re.S).group(1)
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    res = ns["res"]
    np.testing.assert_allclose(np.degrees(res.joint_angles), [6.337, 7.871, 6.337, 7.871, 5.114, -5.426, 5.114,
                                                               -5.426], atol=5e-4)
    np.testing.assert_allclose(res.tip_pose[:3, 3] * 1e3, [20.455, -25.425, 101.011], atol=5e-4)
    assert ns["batch"].valid.all() and ns["loaded"].converged


def test_readme_names_the_setup_commands():
    text = README.read_text()
    assert "pip install . && vnlkit reproduce" in text and "./scripts/test" in text
    ci = (README.parent / ".ci" / "run").read_text()
    assert "./scripts/test" in ci
