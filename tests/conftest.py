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


def random_manipulator(rng: np.random.Generator, n_joints=None, n_tendons=None) -> vnlkit.Manipulator:
    """A random valid manipulator: radii differ per joint, tendons end on random disks."""
    n = int(rng.integers(1, 13)) if n_joints is None else n_joints
    m = int(rng.integers(1, 9)) if n_tendons is None else n_tendons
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
    d = rng.uniform(0.1, 0.95, m) * limit
    return vnlkit.Manipulator(disk_lengths=L, disk_radii=c, joint_orientations=theta, curve_radii=r,
                              tendon_angles=tau, tendon_offsets=d, tendon_end_disks=ends, name="random")


@st.composite
def manipulators(draw, max_joints=12, max_tendons=8):
    seed = draw(st.integers(0, 2**32 - 1))
    return random_manipulator(np.random.default_rng(seed))


@st.composite
def manipulators_and_tensions(draw, batch=None):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    m = random_manipulator(rng)
    shape = (m.n_tendons,) if batch is None else (batch, m.n_tendons)
    T = rng.uniform(0.0, 5.0, shape)
    T[..., 0] += 0.05  # tendon 0 crosses every joint: no slack joint
    return m, T


def pytest_configure(config):
    """Every skip prints its reason in the summary (as ``-rs``), however pytest was started; scripts/test
    also fails a CI run (CI=true) that skipped anything."""
    chars = config.option.reportchars or ""
    if "s" not in chars and "a" not in chars and "A" not in chars:
        config.option.reportchars = chars + "s"


@pytest.fixture(params=vnlkit.builtin_names())
def paper(request):
    return vnlkit.load(request.param)
