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
    # the README's printed numbers (3 dp), which must also be the model's: the closed form by hand,
    # tan(phi_k/2) = -sum T y / sum T sqrt(r^2 - y^2), from the geometry arrays
    m, T = ns["m"], np.array([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    by_hand = -2 * np.arctan((T @ m.crossing_offsets) / (T @ m.crossing_heights))
    np.testing.assert_allclose(np.degrees(by_hand), [6.337, 7.871, 6.337, 7.871, 5.114, -5.426, 5.114, -5.426],
                               atol=5e-4)
    np.testing.assert_allclose(np.degrees(res.joint_angles), [6.337, 7.871, 6.337, 7.871, 5.114, -5.426, 5.114,
                                                               -5.426], atol=5e-4)
    np.testing.assert_allclose(res.tip_pose[:3, 3] * 1e3, [20.455, -25.425, 101.011], atol=5e-4)
    assert ns["batch"].valid.all() and ns["loaded"].converged


def test_readme_names_the_setup_commands():
    text = README.read_text()
    assert "pip install . && vnlkit reproduce" in text and "./scripts/test" in text
    ci = (README.parent / ".ci" / "run").read_text()
    assert "./scripts/test" in ci
