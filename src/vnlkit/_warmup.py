"""Compile every numba kernel into numba's on-disk cache ahead of use.

numba compiles a kernel on its first call in a process and keeps the machine code in ``__pycache__``
(``cache=True``); every later process loads it in milliseconds.  A fresh checkout has no cache, so the first
calls of a session pay the compilation (tens of seconds in all).  This module makes those first calls, in
two groups of about equal cost so that two processes can share the work::

    python -m vnlkit._warmup            # both groups in this process
    python -m vnlkit._warmup friction   # the tendon-friction and displacement kernels
    python -m vnlkit._warmup forward    # the closed form, outputs, feasibility, loads, faces, tip

The test script runs the two groups side by side before the suite, so that its workers and the command-line
tests it starts load the kernels instead of each compiling them again.  Nothing here is checked: the calls
are ordinary API calls whose results are thrown away (the tests check the same calls).
"""

from __future__ import annotations

import sys

import numpy as np

GROUPS = ("friction", "forward")


def _friction():
    import vnlkit as v

    m = v.load("paper-1")
    T = np.full(m.n_tendons, 1.0)
    v.solve(m, T, friction=0.1)
    v.solve(m, np.stack([T, 2 * T]), friction=0.1)
    v.hysteresis_cycle(m, 0, (0.5, 2.0), steps=5, friction=0.1)
    k = np.full(m.n_tendons, 1e3)
    d = np.full(m.n_tendons, 1e-3)
    v.solve_displacements(m, d, stiffnesses=k, pretensions=T)
    v.solve_displacements(m, np.stack([d, 2 * d]), stiffnesses=k, pretensions=T)
    v.solve_displacements(m, d, stiffnesses=k, pretensions=T, friction=0.1)
    v.solve_path(m, displacements=np.linspace(0, 1, 3)[:, None] * d, stiffnesses=k, pretensions=T, friction=0.1)
    v.solve_path(m, tensions=np.linspace(0.5, 1, 3)[:, None] * T, friction=0.1)


def _forward():
    import vnlkit as v

    m = v.load("paper-6")
    T = np.full(m.n_tendons, 1.0)
    for t in (T, np.stack([T, 2 * T])):
        e = v.solve(m, t)
        e.contact_forces, e.tendon_lengths  # the outputs alone
        v.solve(m, t).feasible  # the outputs and the trust checks together
        v.solve(m, t, loads=v.Loads(gravity=(0.0, 0.0, -9.81), tip_force=(0.01, 0.0, 0.0))).joint_angles
    from ._kernels_outputs import outputs_batch
    from ._loads import _residual  # the loaded residual and Jacobian of many rows (numpy continuation, stiffness)

    outputs_batch(m, np.zeros(m.n_joints), T, np.int8(0))  # one row's outputs pass on its own

    g = v.Loads(gravity=(0.0, 0.0, -9.81))
    _residual(m, np.stack([T, T]), np.zeros((2, m.n_joints)), g, np.ones(2))
    p = v.load("paper-1")
    v.tensions_for_tip(p, v.solve(p, np.full(p.n_tendons, 1.0)).tip_pose[:3, 3], starts=2)
    f = m.replace(faces=[(v.Circle(0.006), v.Circle(0.009))] * 3 + [(v.Ellipse(0.0065, 0.005), v.Circle(0.007))] * 3
                  + [(v.Ellipse(0.007, 0.004), v.Ellipse(0.0065, 0.009))] * 3, disk_lengths=np.full(10, 0.014))
    for t in (T, np.stack([T, 2 * T])):
        v.solve(f, t).feasible


def main(argv=None):
    names = list(sys.argv[1:] if argv is None else argv) or list(GROUPS)
    for name in names:
        if name not in GROUPS:
            raise SystemExit(f"error: unknown group {name!r}; expected one of {', '.join(GROUPS)}")
        {"friction": _friction, "forward": _forward}[name]()


if __name__ == "__main__":
    main()
