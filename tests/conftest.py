"""Shared fixtures and hypothesis strategies: random valid manipulators and tensions."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings, strategies as st

import vnlkit

os.environ.setdefault("MPLBACKEND", "Agg")

# "ci" (the default): a fixed set of examples, the same on every run, so CI is reproducible;
# "dev" (HYPOTHESIS_PROFILE=dev): fresh random examples and many more of them, to go looking for trouble.
_quiet = [HealthCheck.too_slow, HealthCheck.data_too_large]
settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True, suppress_health_check=_quiet)
settings.register_profile("dev", max_examples=400, deadline=None, suppress_health_check=_quiet)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


STYLES = ("typical", "extreme_radii", "offsets_at_limit", "tiny_offsets")


def random_manipulator(rng: np.random.Generator, n_joints=None, n_tendons=None, style: str = "typical",
                       max_joints: int = 12, max_tendons: int = 8) -> vnlkit.Manipulator:
    """A random valid manipulator: radii differ per joint, tendons end on random disks.

    ``style`` reaches the corners of the geometry (``"typical"``, the default, draws exactly what it always
    has, so seeded callers keep their manipulators):

    * ``"extreme_radii"``: curve radii log-uniform in 0.5-200 mm (nearly flat faces to tight ones) and
      disk radii log-uniform in 1-40 mm, independently, so either may be the smaller;
    * ``"offsets_at_limit"``: holes within 1e-9 .. 1e-3 (relative) of the smaller of the smallest curve
      and disk radii, where ``sqrt(r^2 - y^2)`` nearly vanishes and ``psi`` nears 90 deg;
    * ``"tiny_offsets"``: holes at 1e-6 .. 1e-1 of that limit (almost on the axis: weak moment arms).
    """
    n = int(rng.integers(1, max_joints + 1)) if n_joints is None else n_joints
    m = int(rng.integers(1, max_tendons + 1)) if n_tendons is None else n_tendons
    if style == "extreme_radii":
        r = 10.0 ** rng.uniform(np.log10(0.5e-3), np.log10(200e-3), n)
        c = 10.0 ** rng.uniform(-3, np.log10(40e-3), n + 1)
    else:
        r = rng.uniform(3e-3, 10e-3, n)
        c = rng.uniform(3e-3, 8e-3, n + 1)
    L = rng.uniform(0.5e-3, 15e-3, n + 1)
    for k in range(n):  # add each face's deepest drop (at the rim) to the disks it bounds
        for i in (k, k + 1):
            rho = min(r[k], c[i])
            L[i] += r[k] - np.sqrt(r[k] ** 2 - rho**2)
    theta = rng.uniform(-np.pi, np.pi, n)
    tau = rng.uniform(-np.pi, np.pi, m)
    ends = rng.integers(1, n + 1, m)
    ends[0] = n  # every joint is crossed by at least tendon 0
    limit = min(r.min(), c.min())
    if style == "offsets_at_limit":
        d = (1.0 - 10.0 ** rng.uniform(-9, -3, m)) * limit
    elif style == "tiny_offsets":
        d = 10.0 ** rng.uniform(-6, -1, m) * limit
    else:
        d = rng.uniform(0.1, 0.95, m) * limit
    return vnlkit.Manipulator(disk_lengths=L, disk_radii=c, joint_orientations=theta, curve_radii=r,
                              tendon_angles=tau, tendon_offsets=d, tendon_end_disks=ends, name="random")


@st.composite
def manipulators(draw, max_joints=12, max_tendons=8, corners=True, styles=STYLES):
    """Random manipulators with 1..max_joints joints and 1..max_tendons tendons; with ``corners`` one of
    ``styles`` of :func:`random_manipulator`, drawn evenly (else typical ones only)."""
    n = draw(st.integers(1, max_joints))
    m = draw(st.integers(1, max_tendons))
    style = draw(st.sampled_from(styles)) if corners else "typical"
    seed = draw(st.integers(0, 2**32 - 1))
    return random_manipulator(np.random.default_rng(seed), n, m, style=style)


TENSION_STYLES = ("uniform", "some_zero", "near_slack", "decades")


def random_tensions(rng, m, shape, style="uniform"):
    """Valid tensions (no joint exactly slack: tendon 0 crosses every joint and keeps a positive tension).

    * ``"uniform"``: 0..5 N, tendon 0 at least 0.05 N;
    * ``"some_zero"``: as uniform, with each other tendon at exactly 0 N with probability 1/2;
    * ``"near_slack"``: tendon 0 at 1e-9 .. 1e-4 N and each other tendon 0 N with probability 1/2: the
      joints that only tendon 0 (and slack tendons) cross are nearly slack, next to joints held by newtons;
    * ``"decades"``: log-uniform over 1e-3 .. 1e3 N, several decades apart in one row.
    """
    if style == "decades":
        T = 10.0 ** rng.uniform(-3, 3, shape)
    else:
        T = rng.uniform(0.0, 5.0, shape)
    if style in ("some_zero", "near_slack") and m.n_tendons > 1:
        T[..., 1:] *= rng.random(T[..., 1:].shape) < 0.5
    if style == "near_slack":
        T[..., 0] = 10.0 ** rng.uniform(-9, -4, shape[:-1])
    elif style != "decades":
        T[..., 0] += 0.05
    return T


@st.composite
def manipulators_and_tensions(draw, batch=None, max_joints=12, max_tendons=8, corners=True,
                              tension_styles=TENSION_STYLES, styles=STYLES):
    """``(manipulator, tensions)``: tensions ``(n_tendons,)`` or ``(batch, n_tendons)``, every row valid.

    With ``corners`` the manipulator's style and the tensions' style (one of ``tension_styles``, see
    :func:`random_tensions`) are drawn too; ``corners=False`` gives typical manipulators under uniform
    tensions only."""
    m = draw(manipulators(max_joints, max_tendons, corners, styles))
    style = draw(st.sampled_from(tension_styles)) if corners else "uniform"
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    shape = (m.n_tendons,) if batch is None else (batch, m.n_tendons)
    return m, random_tensions(rng, m, shape, style)


def load_capacity(m, T) -> float:
    """N m: the least, over the joints, of the largest moment the tendons can make there, ``min_k r_k sum T``."""
    return float(np.min((np.asarray(T, float) @ m.crossing) * m.curve_radii))


@st.composite
def random_loads(draw, m, T, fraction=0.3):
    """Random gravity, tip force, tip moment and 0-2 point forces, scaled so that the moment of all of them
    about any joint is at most ``fraction`` of :func:`load_capacity`: an equilibrium exists, near or far
    from the load-free one.  Each kind is present or absent independently."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    on = [draw(st.booleans()) for _ in range(4)]
    if not any(on):
        on[1] = True
    g = rng.normal(0, 9.81, 3) if on[0] else np.zeros(3)
    f = rng.normal(0, 0.1, 3) if on[1] else np.zeros(3)
    M = rng.normal(0, 0.001, 3) if on[2] else np.zeros(3)
    pts = []
    if on[3]:
        for _ in range(int(rng.integers(1, 3))):
            pts.append((int(rng.integers(1, m.n_joints + 1)), rng.normal(0, 0.1, 3), rng.normal(0, 0.003, 3)))
    Lmax = m.straight_length + 2 * float(m.disk_radii.max())  # lever arm bound of any point on the manipulator
    moment = (np.linalg.norm(g) * m.masses[1:].sum() + np.linalg.norm(f)) * Lmax + np.linalg.norm(M)
    moment += sum(np.linalg.norm(p[1]) * (Lmax + np.linalg.norm(p[2])) for p in pts)
    k = min(1.0, fraction * load_capacity(m, T) / max(moment, 1e-300))
    return vnlkit.Loads(gravity=tuple(k * g), tip_force=tuple(k * f), tip_moment=tuple(k * M),
                        point_forces=[vnlkit.PointForce(disk=b, force=tuple(k * fo), point=tuple(p))
                                      for b, fo, p in pts])


FRICTION_STYLES = ("uniform", "some_zero", "tiny", "large")


@st.composite
def frictions(draw, m, styles=FRICTION_STYLES):
    """Capstan coefficients ``(n_tendons,)`` for ``m``, one of ``styles``: ``uniform`` 0.01-0.3; ``some_zero``
    each tendon frictionless with probability 1/2 (at least one not); ``tiny`` 1e-9..1e-4 (the frictionless
    limit); ``large`` 0.3-1.0 (losses of exp(-mu beta) down to a few percent over a bent manipulator)."""
    style = draw(st.sampled_from(styles))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = m.n_tendons
    if style == "tiny":
        return 10.0 ** rng.uniform(-9, -4, n)
    if style == "large":
        return rng.uniform(0.3, 1.0, n)
    mu = rng.uniform(0.01, 0.3, n)
    if style == "some_zero":
        mu *= rng.random(n) < 0.5
        mu[int(rng.integers(0, n))] = rng.uniform(0.01, 0.3)
    return mu


@st.composite
def elastic_manipulators_and_displacements(draw, batch=None, max_joints=8, max_tendons=6, styles=("typical",)):
    """``(manipulator with stiffnesses and pretensions, displacements)``: stiffnesses log-uniform 1e2..1e5 N/m
    (soft to steel-like), pretensions 0..3 N, each exactly 0 with probability 1/4; displacements with some
    tendons paid out far enough to go slack (down to -5 mm) and others pulled in up to 2 mm, and tendon 0
    (which crosses every joint) pulled so that no joint is left slack."""
    m = draw(manipulators(max_joints, max_tendons, True, styles))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = m.n_tendons
    k = 10.0 ** rng.uniform(2, 5, n)
    T0 = rng.uniform(0.0, 3.0, n) * (rng.random(n) >= 0.25)
    m = m.replace(tendon_stiffnesses=k, tendon_pretensions=T0)
    shape = (n,) if batch is None else (batch, n)
    d = rng.uniform(-5e-3, 2e-3, shape)
    d[..., 0] = rng.uniform(0.2e-3, 2e-3, shape[:-1]) + 0.5 / k[0]  # tendon 0 taut: at least 0.5 N
    return m, d


def counted(fn):
    """``fn`` that records each call's keyword arguments in ``.calls`` (to watch which code serves a call)."""
    def counted_fn(*a, **k):
        counted_fn.calls.append(k)
        return fn(*a, **k)

    counted_fn.calls = []
    return counted_fn


def forbidden(what):
    """A stand-in that fails the test when called: ``what`` must not run on the path under test."""
    def fail(*a, **k):
        raise AssertionError(f"{what} was run")

    return fail


def pytest_configure(config):
    """Every skip prints its reason in the summary (as ``-rs``), however pytest was started; scripts/test
    also fails a CI run (CI=true) that skipped anything."""
    chars = config.option.reportchars or ""
    if "s" not in chars and "a" not in chars and "A" not in chars:
        config.option.reportchars = chars + "s"


@pytest.fixture(params=vnlkit.builtin_names())
def paper(request):
    return vnlkit.load(request.param)
