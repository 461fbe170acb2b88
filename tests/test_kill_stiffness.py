"""Small tests of ``vnlkit._stiffness`` written to kill mutation-testing survivors (scripts/mutation _stiffness).

The friction arguments (added with tendon friction) were not exercised by the module's selection: with friction the
joint stiffness is the tangent ``dG/dphi`` of the sliding branch that :func:`vnlkit.solve` computes with the
equilibrium (its ``_extra["stiffness"]``), which is not symmetric and depends on the branch.
"""

from __future__ import annotations

import numpy as np

import vnlkit


def test_friction_and_sliding_reach_the_stiffness_and_the_compliance():
    m = vnlkit.load("paper-1")
    T = [2.0, 1.0]
    for sliding in (None, [-1.0, 1.0]):  # None: each tendon's frictionless length change decides (+1, -1 here)
        res = vnlkit.solve(m, T, friction=0.1, sliding=sliding)
        K = vnlkit.joint_stiffness(m, T, friction=0.1, sliding=sliding)
        np.testing.assert_allclose(K, res._extra["stiffness"], rtol=1e-12, atol=1e-15)
        assert np.abs(K - K.T).max() > 1e-4  # the sliding branch's tangent: not symmetric
        J = vnlkit.tip_jacobian(m, res.joint_angles)
        np.testing.assert_allclose(vnlkit.tip_compliance(m, T, friction=0.1, sliding=sliding),
                                   J @ np.linalg.solve(K, J.T), rtol=1e-10, atol=1e-12)
    assert vnlkit.solve(m, T, friction=0.1).sliding.tolist() == [1.0, -1.0]
    K0 = vnlkit.joint_stiffness(m, T)  # frictionless: symmetric, and another matrix
    np.testing.assert_allclose(K0, K0.T, atol=1e-15)
    assert np.abs(vnlkit.joint_stiffness(m, T, friction=0.1) - K0).max() > 1e-4
