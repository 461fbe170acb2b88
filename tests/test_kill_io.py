"""Small tests of ``vnlkit._io`` written to kill mutation-testing survivors (scripts/mutation _io).

The writer's newer keys (faces of every kind, tendon friction, stiffness and pretension) were not written by
the module's selection: each is written and read back exactly (``loads_toml(dumps_toml(m)) == m``), in the
units its key names.
"""

from __future__ import annotations

import numpy as np

import vnlkit

FACES = """name = "faces"
[[segments]]
joints = 1
lower_face = { ellipse_mm = [6.5, 5.0] }
upper_face = { radius_mm = 7.0 }
[[segments]]
joints = 1
lower_face = { points_mm = [[0, 0], [1, 0.08], [2, 0.32], [5, 2.5]] }
upper_face = { radius_mm = 6.0 }
[[segments.tendon_sets]]
count = 3
friction = 0.15
stiffness_N_per_mm = 2.5
pretension_N = 0.75
"""


def test_faces_friction_stiffness_and_pretension_are_written_exactly():
    m = vnlkit.loads_toml(FACES)
    text = vnlkit.dumps_toml(m)
    assert vnlkit.loads_toml(text) == m
    for line in ["ellipse_mm = [6.5, 5.0]", "radius_mm = 7.0", "points_mm = [[0.0, 0.0], [1.0, 0.08], [2.0, 0.32], "
                 "[5.0, 2.5]]", "friction = 0.15", "stiffness_N_per_mm = 2.5", "pretension_N = 0.75"]:
        assert line in text, line
    back = vnlkit.loads_toml(text)
    np.testing.assert_array_equal(back.tendon_friction, [0.15] * 3)
    np.testing.assert_allclose(back.tendon_stiffnesses, [2500.0] * 3, rtol=1e-15)  # N/mm -> N/m
    np.testing.assert_array_equal(back.tendon_pretensions, [0.75] * 3)
