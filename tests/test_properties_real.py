"""Property tests of the real-manipulator models: tendon friction and displacement actuation, drawn from the
corner-reaching strategies of conftest.py (``frictions``, ``elastic_manipulators_and_displacements``).

Every expected value is computed here from the model's definition (docs/model.md, sections 7 and 8), not
taken from the solver:

* friction on equal circles: the span of tendon j at joint k carries ``t_jk = T_j exp(-s_j mu_j beta_jk)``,
  ``beta_jk = sum_{i<k} |phi_i| + |phi_k| / 2``, and joint k balances ``sum_j t_jk (y_jk cos(phi_k/2) +
  h_jk sin(phi_k/2)) = 0`` (the closed form's balance with each tendon's own span tension);
* one coefficient and one sliding direction for every tendon scales all span tensions at a joint by the same
  factor: the shape is the frictionless one;
* displacement actuation: ``T_j = max(0, T0_j + k_j (delta_j + dl_j(phi)))`` with ``dl`` the tendon's length
  change from the kinematics, and the equilibrium under those tensions is the tension-driven one.
"""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings, strategies as st

import vnlkit

from conftest import elastic_manipulators_and_displacements, frictions, manipulators_and_tensions

SETTINGS = settings(max_examples=25, deadline=None)


def _balance_terms(m, phi):
    """``y_jk cos(phi_k/2) + h_jk sin(phi_k/2)`` (N m per N of span tension), zero where j does not cross k."""
    y = m.lateral_offsets
    h = np.sqrt(m.curve_radii**2 - y**2)
    return np.where(m.crossing, y * np.cos(phi / 2) + h * np.sin(phi / 2), 0.0)


@SETTINGS
@given(manipulators_and_tensions(max_joints=6, max_tendons=5, tension_styles=("uniform", "some_zero")),
       st.data())
def test_friction_span_tensions_follow_the_capstan_law_and_balance_every_joint(mt, data):
    m, T = mt
    mu = data.draw(frictions(m))
    s = np.asarray(data.draw(st.lists(st.sampled_from([1, -1]), min_size=m.n_tendons, max_size=m.n_tendons)))
    res = vnlkit.solve(m, T, friction=mu, sliding=s)
    assume(int(res.status) == 0)
    phi = res.joint_angles
    a = np.abs(phi)
    beta = np.concatenate([[0.0], np.cumsum(a)[:-1]]) + a / 2  # turns before joint k's span, equal circles
    t = T[:, None] * np.exp(-s[:, None] * mu[:, None] * beta[None, :]) * m.crossing
    np.testing.assert_allclose(res.span_tensions, t, rtol=1e-9, atol=1e-12 * T.max())
    # joint k's balance with its own span tensions, relative to the size its terms can reach (sum_j t_jk r_k)
    terms = t * _balance_terms(m, phi)
    scale = t.sum(axis=0) * m.curve_radii
    assert (np.abs(terms.sum(axis=0)) <= 1e-9 * scale).all()
    # the bounds of the capstan law: pulled-in tendons lose tension toward the tip, paid-out ones gain it
    assert (res.span_tensions[s > 0] <= T[s > 0, None] * (1 + 1e-12)).all()
    assert (res.span_tensions[s < 0] >= T[s < 0, None] * m.crossing[s < 0] * (1 - 1e-12)).all()


@SETTINGS
@given(manipulators_and_tensions(max_joints=6, max_tendons=5, tension_styles=("uniform", "some_zero")),
       st.floats(0.01, 0.8), st.sampled_from([1, -1]))
def test_one_coefficient_and_one_direction_keep_the_frictionless_shape(mt, mu, s):
    m, T = mt
    free = vnlkit.solve(m, T)
    res = vnlkit.solve(m, T, friction=mu, sliding=np.full(m.n_tendons, s))
    assert int(res.status) == 0
    np.testing.assert_allclose(res.joint_angles, free.joint_angles, rtol=0, atol=1e-9)


@SETTINGS
@given(manipulators_and_tensions(max_joints=6, max_tendons=5, tension_styles=("uniform", "some_zero")),
       st.data())
def test_vanishing_friction_is_the_frictionless_model(mt, data):
    m, T = mt
    free = vnlkit.solve(m, T)
    assert vnlkit.solve(m, T, friction=0.0).method == free.method
    np.testing.assert_array_equal(vnlkit.solve(m, T, friction=np.zeros(m.n_tendons)).joint_angles, free.joint_angles)
    mu = data.draw(frictions(m, styles=("tiny",)))  # 1e-9 .. 1e-4: the angles move by O(mu) at most
    res = vnlkit.solve(m, T, friction=mu)
    assert int(res.status) == 0
    np.testing.assert_allclose(res.joint_angles, free.joint_angles, rtol=0,
                               atol=50 * mu.max() * (1 + np.abs(free.joint_angles).sum()))


@SETTINGS
@given(elastic_manipulators_and_displacements(batch=3))
def test_displacement_tensions_are_the_elastic_law_at_the_solved_shape(md):
    m, d = md
    res = vnlkit.solve_displacements(m, d)
    ok = res.status == 0
    assume(ok.any())
    phi = res.joint_angles[ok]
    dl = vnlkit.tendon_length_changes(m, phi)  # kinematics alone
    T = np.maximum(0.0, m.tendon_pretensions + m.tendon_stiffnesses * (d[ok] + dl))
    np.testing.assert_allclose(res.tensions[ok], T, rtol=1e-9, atol=1e-9 * (1 + T.max()))
    np.testing.assert_array_equal(res.slack[ok], T == 0)
    # the tension-driven equilibrium under those tensions is the same shape
    again = vnlkit.solve(m, res.tensions[ok])
    good = again.status == 0
    np.testing.assert_allclose(again.joint_angles[good], phi[good], rtol=0, atol=1e-8)
    # flagged rows: a joint every crossing tendon leaves slack
    assert set(res.status[~ok].tolist()) <= {vnlkit.Status.SLACK_JOINT}
