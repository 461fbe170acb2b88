"""Notebook display: the example notebook runs, and the HTML of a manipulator and a result carries the numbers."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import vnlkit

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "notebook.ipynb"


def test_manipulator_and_result_html():
    m = vnlkit.load("paper-6")
    h = m._repr_html_()
    assert "paper-6" in h and "<svg" in h and "circles r 6" in h and "10.67 g" in h
    res = vnlkit.solve(m, [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    r = res._repr_html_()
    for v in np.degrees(res.joint_angles):
        assert f"{v:.4g}" in r  # every joint angle, deg, to 4 significant digits
    assert f"{res.tip_pose[0, 3] * 1e3:.6g}" in r
    batch = vnlkit.solve(m, [[1.0] * 8, [-1.0] + [1.0] * 7])
    b = batch._repr_html_()
    assert "1 of 2 rows valid" in b and "a tension is negative" in b
    assert "-0<" not in b and "-0.0<" not in b  # no negative zero in a straight row


def test_example_notebook_runs():
    nbformat = pytest.importorskip("nbformat", reason="the notebook test needs nbformat (test extra)")
    nbclient = pytest.importorskip("nbclient", reason="the notebook test needs nbclient (test extra)")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                            resources={"metadata": {"path": str(NOTEBOOK.parent)}}).execute()
    html_out = [o["data"]["text/html"] for c in nb.cells if c.cell_type == "code" for o in c.outputs
                if "data" in o and "text/html" in o["data"]]
    assert len(html_out) == 3  # the manipulator, its equilibrium, the batch on general faces
    assert "paper-6" in html_out[0] and "decoupled solve, batch (2,), 2 of 2 rows valid" in html_out[2]
    res = vnlkit.solve("paper-6", [2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    shown = [float(x) for x in re.findall(r"<td>(-?[0-9.]+)</td>", html_out[1])[:9]]
    np.testing.assert_allclose(shown, np.degrees(res.joint_angles), rtol=1e-3)  # 4 significant digits
