"""Load-unload cycles (docs/model.md, section 8): `vnlkit hysteresis`, its figure, and the energy of a cycle.

The CLI's numbers are checked against a cycle built here by hand and followed with `vnlkit.solve_path`; the
energy claims (net actuator work = friction dissipation >= 0, ~0 without friction, growing with mu while mu is
small, falling again once the tendon's stroke shrinks, self-locking beyond a coefficient derived from the
geometry) against paths, the branches of `vnlkit.solve` and the span lengths.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re

import numpy as np
import pytest

import vnlkit
from vnlkit import cli

SMALL = ("[[segments]]\njoints = 3\n[[segments.tendon_sets]]\ncount = 2\nfirst_angle_deg = 90\n"
         "friction = 0.15\n")


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


def by_hand(m, j, lo, hi, steps, others):
    """Tendon j's tension lo -> hi -> lo in `steps` per branch, the others at `others` (n_tendons,)."""
    up = np.linspace(lo, hi, steps)
    T = np.tile(np.asarray(others, float), (2 * steps - 1, 1))
    T[:, j] = np.concatenate([up, up[-2::-1]])
    return T


# ------------------------------------------------------------------------------------------------ CLI
def test_cli_json_is_solve_path():
    """Every number of `vnlkit hysteresis --json` is solve_path's (and solve's for the frictionless curve) on the
    same cycle, built here independently; the schema rules of docs/json.md hold."""
    code, out, err = _run(["hysteresis", "paper-3", "--tendon", "1", "--range", "0.5,2.5", "--tensions", "1.2,0.8",
                           "--friction", "0.12", "--steps", "5", "--json"])
    assert code == 0, err
    doc = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert list(doc)[:3] == ["schema", "schema_version", "vnlkit_version"] and doc["schema"] == "vnlkit.hysteresis"
    assert not re.search(r"-0\.0\b(?![0-9])", out)
    m = vnlkit.load("paper-3")
    T = by_hand(m, 1, 0.5, 2.5, 5, [1.2, 0.0, 0.8])  # the others in the file's order, skipping tendon 1
    path = vnlkit.solve_path(m, T, friction=0.12)
    free = vnlkit.solve(m, T)
    assert doc["tendon"] == 1 and doc["n_steps"] == 9 and doc["steps_per_branch"] == 5
    assert doc["fixed_tensions_N"] == [1.2, None, 0.8] and doc["friction"] == [0.12] * 3
    assert doc["branch"] == ["loading"] * 5 + ["unloading"] * 4
    np.testing.assert_array_equal(doc["tension_N"], T[:, 1])
    np.testing.assert_allclose(doc["joint_angles_deg"], np.degrees(path.joint_angles), rtol=0, atol=1e-12)
    np.testing.assert_allclose(doc["tip_position_mm"], path.tip_pose[:, :3, 3] * 1e3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(doc["dissipation_J"], path.dissipation, rtol=1e-14, atol=1e-20)
    np.testing.assert_allclose(doc["actuator_work_J"], path.actuator_work, rtol=1e-14, atol=1e-20)
    assert doc["cycle_dissipation_J"] == doc["dissipation_J"][-1] > 0
    np.testing.assert_allclose(doc["frictionless"]["joint_angles_deg"], np.degrees(free.joint_angles), atol=1e-12)
    np.testing.assert_allclose(doc["frictionless"]["tip_position_mm"], free.tip_pose[:, :3, 3] * 1e3, atol=1e-12)
    p = path.tip_pose[:, :3, 3]
    band = max(np.linalg.norm(p[s] - p[8 - s]) for s in range(5))
    assert doc["tip_band_mm"] == pytest.approx(band * 1e3, rel=1e-12)


def test_cli_defaults_table_and_file_friction(tmp_path):
    """Without --tensions the others sit at LO; without --friction the file's coefficient; the table's last
    dissipation is the path's."""
    src = tmp_path / "small.toml"
    src.write_text(SMALL)
    code, out, err = _run(["hysteresis", str(src), "--tendon", "1", "--range", "0.5,2", "--steps", "5"])
    assert code == 0, err
    m = vnlkit.load(src)
    path = vnlkit.solve_path(m, by_hand(m, 1, 0.5, 2.0, 5, [0.5, 0.5]))  # the file's friction, 0.15
    assert path.dissipation[-1] > 0
    assert f"dissipated {path.dissipation[-1] * 1e3:.6g} mJ" in out
    assert "T0 0.5 N" in out and "friction 0.15" in out
    rows = [line.split() for line in out.splitlines() if re.match(r"^\s+\d+\s+(loading|unloading)", line)]
    assert [r[1] for r in rows] == ["loading"] * 5 + ["unloading"] * 4


@pytest.mark.parametrize("args,piece", [
    (["--tendon", "2", "--range", "1,2"], "--tendon: paper-1 has tendons 0..1, got 2"),
    (["--tendon", "-1", "--range", "1,2"], "--tendon: paper-1 has tendons 0..1, got -1"),
    (["--tendon", "x", "--range", "1,2"], "--tendon: expected a tendon number"),
    (["--tendon", "0", "--range", "2,1"], "--range: LO must be below HI"),
    (["--tendon", "0", "--range", "2,2"], "--range: LO must be below HI"),
    (["--tendon", "0", "--range", "-1,2"], "--range: tensions must be >= 0 N"),
    (["--tendon", "0", "--range", "1"], "--range: expected 2 numbers"),
    (["--tendon", "0", "--range", "1,nan"], "--range: every value must be finite"),
    (["--tendon", "0", "--range", "1,2", "--tensions", "-1"], "--tensions: tensions must be >= 0 N"),
    (["--tendon", "0", "--range", "1,2", "--tensions", "1,1"], "--tensions: give the other tendons' tensions"),
    (["--tendon", "0", "--range", "1,2", "--friction", "-0.1"], "--friction: coefficients must be >= 0"),
    (["--tendon", "0", "--range", "1,2", "--friction", "0.1,0.1,0.1"], "--friction: give one coefficient or 2"),
    (["--tendon", "0", "--range", "1,2", "--steps", "1"], "--steps: tensions per branch must be >= 2"),
    (["--tendon", "0", "--range", "1,2", "-o", "loop.txt"], "-o: the figure's suffix must be"),
    (["--tendon", "0", "--range", "1,2", "-o", "no/such/dir/loop.png"], "does not exist"),
    (["--tendon", "0", "--range", "0,2", "--tensions", "0"], "joint 1 is left with no tension"),  # step 0: every tendon at 0
    (["--range", "1,2"], "--tendon"),
])
def test_cli_bad_input_exits_2_with_one_error_line(args, piece):
    code, out, err = _run(["hysteresis", "paper-1", *args])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and piece in err, err


def test_cli_writes_the_figure_atomically(tmp_path):
    src = tmp_path / "small.toml"
    src.write_text(SMALL)
    target = tmp_path / "loop.png"
    code, out, err = _run(["hysteresis", str(src), "--tendon", "0", "--range", "1,2.5", "--steps", "4", "-o",
                           str(target), "--json"])
    assert code == 0, err
    assert json.loads(out)["figure"] == str(target)
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["loop.png", "small.toml"]  # no temporary left


def test_figure_draws_both_branches_and_the_reference():
    """Every panel (tip coordinates that move, every joint) has the loading and unloading lines with the path's
    numbers, the frictionless curve and the shaded band; the legend names them."""
    from vnlkit.viz import plot_hysteresis

    m = vnlkit.loads_toml(SMALL)
    c = vnlkit.hysteresis_cycle(m, 0, (1.0, 2.5), steps=4)
    fig = plot_hysteresis(c)
    try:
        axes = fig.axes
        assert len(axes) == 2 + m.n_joints  # planar: tip y and z move, x stays 0 (said in the title)
        assert "x = 0 mm throughout" in axes[0].get_title()
        phi = np.degrees(c.path.joint_angles)
        for k, a in enumerate(axes[2:]):
            lines = {ln.get_gid(): ln for ln in a.get_lines() if ln.get_gid()}
            up, down = lines["loading"], lines["unloading"]
            np.testing.assert_allclose(up.get_xdata(), c.tension[:4])
            np.testing.assert_allclose(up.get_ydata(), phi[:4, k])
            np.testing.assert_allclose(down.get_ydata(), phi[3:, k])
            assert len(a.collections) == 1  # the band
            assert a.get_title() == f"joint {k + 1}"
        texts = [t.get_text() for t in fig.legends[0].get_texts()]
        assert texts == ["loading (tension rising)", "unloading (tension falling)", "friction band",
                         "frictionless (same tensions)"]
        assert f"{c.dissipation * 1e3:.4g} mJ" in fig.legends[0].get_title().get_text()
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_hysteresis_cycle_input_errors():
    with pytest.raises(vnlkit.ShapeError, match="tendon 2: paper-1 has tendons 0..1"):
        vnlkit.hysteresis_cycle("paper-1", 2, (1, 2))
    with pytest.raises(vnlkit.SolveError, match="lo must be below hi"):
        vnlkit.hysteresis_cycle("paper-1", 0, (2, 1))
    with pytest.raises(vnlkit.SolveError, match=">= 0"):
        vnlkit.hysteresis_cycle("paper-1", 0, (-1, 1))
    with pytest.raises(vnlkit.SolveError, match="steps"):
        vnlkit.hysteresis_cycle("paper-1", 0, (1, 2), steps=1)
    with pytest.raises(vnlkit.ShapeError, match=r"shape \(2,\)"):
        vnlkit.hysteresis_cycle("paper-1", 0, (1, 2), tensions=[1.0])
    with pytest.raises(vnlkit.SolveError, match=r"tensions\[1\]"):
        vnlkit.hysteresis_cycle("paper-1", 0, (1, 2), tensions=[5.0, -1.0])


# --------------------------------------------------------------------------------------------- energy
def cycle(mu, top=3.0, steps=11, name="paper-1"):
    return vnlkit.hysteresis_cycle(name, 0, (1.0, top), friction=mu, steps=steps)


def stroke(c):
    """m: the range of the cycled tendon's length change over the cycle."""
    return float(np.ptp(vnlkit.tendon_length_changes(c.manipulator, c.path.joint_angles)[:, c.tendon]))


def test_cycle_energy_balance_and_zero_without_friction():
    """Over a closed cycle the net actuator work is the friction dissipation (the trapezoid in the steps: 3 % at
    11 steps per branch), both > 0 with friction; without friction the dissipation is 0 exactly and the work
    round-off (asserted 1e-12 J against ~5 mJ with friction)."""
    c0 = cycle(0.0)
    assert c0.dissipation == 0.0 and abs(c0.actuator_work) < 1e-12
    np.testing.assert_allclose(c0.path.joint_angles[-1], 0.0, atol=1e-9)
    for mu in (0.05, 0.5):
        c = cycle(mu)
        assert c.dissipation > 1e-4 and c.actuator_work > 0
        assert abs(c.actuator_work - c.dissipation) <= 0.03 * c.dissipation
        # the actuators' work from the tendon lengths of the path's shapes (vnlkit.tendon_length_changes), every
        # tendon, trapezoidal like the path's: the loop's area in the (tension, length) plane
        dl = np.diff(vnlkit.tendon_length_changes(c.manipulator, c.path.joint_angles), axis=0)
        W = -np.sum(0.5 * (c.tensions[1:] + c.tensions[:-1]) * dl)
        assert W == pytest.approx(c.actuator_work, rel=1e-9)
        # friction work never comes back (a step where stuck holes only creep, stick_compliance, may store ~1e-9 J)
        assert np.all(np.diff(c.path.dissipation) >= -1e-5 * c.dissipation)
        np.testing.assert_allclose(c.path.joint_angles[-1], 0.0, atol=1e-9)  # closed: straight again


def test_dissipation_grows_with_small_mu_then_falls_with_the_stroke():
    """paper-1, tendon 0 at 1 -> 3 -> 1 N: the dissipation grows with mu up to a peak near mu = 0.1 and falls
    beyond it; it is proportional to mu for small mu and sublinear after (E / mu falls throughout), and it stays
    below its bound (HI - LO) x stroke, which falls as friction keeps the distal joints from bending."""
    mus = [0.01, 0.05, 0.1, 0.15, 0.5]
    cs = [cycle(mu) for mu in mus]
    E = np.array([c.dissipation for c in cs])
    S = np.array([stroke(c) for c in cs])
    k = mus.index(0.1)
    assert np.all(np.diff(E[:k + 1]) > 0) and np.all(np.diff(E[k:]) < 0)  # up to mu = 0.1, then down
    assert np.all(np.diff(E / mus) < 0)
    assert np.all(np.diff(S) < 0) and S[-1] < 0.25 * S[0]  # 16 mm of stroke at mu -> 0, 3.3 mm at 0.5
    assert np.all(E <= (3.0 - 1.0) * S)


def test_dissipation_is_linear_in_mu_as_mu_goes_to_zero():
    E1, E2 = cycle(0.001, top=1.5).dissipation, cycle(0.002, top=1.5).dissipation
    assert E2 / E1 == pytest.approx(2.0, rel=0.02)


def test_the_peak_is_the_band_of_the_branches_too():
    """The band between the pulling and the releasing branch (vnlkit.solve alone, no path) bounds the cycle's
    loop: its area, the envelope of the dissipation, peaks near the same mu (paper-1, 1 -> 3 N)."""
    m = vnlkit.load("paper-1")
    Ts = np.linspace(1.0, 3.0, 101)
    T = np.stack([Ts, np.ones_like(Ts)], axis=-1)

    def envelope(mu):
        up = vnlkit.solve(m, T, friction=mu, sliding=[1, -1]).tendon_length_changes[:, 0]
        down = np.maximum(vnlkit.solve(m, T, friction=mu, sliding=[-1, 1]).tendon_length_changes[:, 0], up[-1])
        return float(np.sum(0.5 * ((up - down)[1:] + (up - down)[:-1]) * np.diff(Ts)))  # oint l dT

    A = [envelope(mu) for mu in (0.05, 0.1, 0.2, 1.0)]
    assert A[0] < A[1] > A[2] > A[3]
    assert cycle(0.1).dissipation <= A[1]


def test_beyond_the_locking_coefficient_the_cycle_does_not_close():
    """Joint 1 of paper-1 bent by phi holds at equal actuator tensions when the span tensions' ratio it needs,
    -g'_1 / g'_0, is within the capstans' exp(mu |phi|) (each tendon turns |phi|/2 at the base disk's edge):
    ln(ratio) / |phi| rises from kappa = 2 g''(0) / |g'(0)| = 1.39.  Below kappa the cycle comes back straight,
    above it (mu = 1.5: the 21 deg bend needs 1.44) it stays bent, admissible, and the work still equals the
    dissipation (no loads: along any history)."""
    m = vnlkit.load("paper-1")
    h = 1e-4
    _, g1, g2 = vnlkit.span_terms(m, np.zeros(m.n_joints))
    kappa = 2 * g2[0, 0] / abs(g1[0, 0])
    assert kappa == pytest.approx(1.3924, abs=1e-3)
    _, a, _ = vnlkit.span_terms(m, np.r_[-h, np.zeros(m.n_joints - 1)])
    assert math.log(-a[1, 0] / a[0, 0]) / h == pytest.approx(kappa, rel=1e-3)
    assert np.abs(cycle(1.0).path.joint_angles[-1]).max() < 1e-9
    c = cycle(1.5)
    phi = c.path.joint_angles
    assert abs(math.degrees(phi[-1, 0])) > 20 and np.allclose(phi[-1], phi[10], atol=1e-3)  # held (stuck holes creep: 2e-4 rad)
    _, g1, _ = vnlkit.span_terms(m, phi[-1])
    need = math.log(-g1[1, 0] / g1[0, 0])
    assert kappa < need / abs(phi[-1, 0]) < 1.5
    assert abs(c.actuator_work - c.dissipation) <= 0.03 * c.dissipation
