"""The frictionless solve: which solver serves a call (compiled kernels, closed form, decoupled faces,
recursions, the loaded Newton), and the flagged-row rule applied to what it returns.

:func:`vnlkit.solve` (``_solve``) calls :func:`solve_frictionless` when no
friction is given; the friction solvers (``_friction``) call it for their
frictionless starting point.  Layering, bottom to top: ``_statics`` (the
load-free model) and ``_loads`` (the load model) -> ``_equilibrium`` (the
result) -> ``_loaded`` (the loaded solver) -> this module -> ``_friction`` ->
``_solve``.
"""

from __future__ import annotations

import numpy as np

from . import _io, _kernels, _kernels_faces
from ._equilibrium import Equilibrium
from ._errors import TensionError, as_real_array
from ._geometry import Manipulator
from ._loaded import solve_loaded, solve_loaded_compiled
from ._loads import Loads, is_zero
from ._statics import decoupled_angles, general_recursion, recursion
from ._tensions import Status, check_tensions, describe_row, raise_for_single

__all__ = ["solve_frictionless"]

_LOADED_OPTIONS = {"tol", "max_iter", "ramp_steps", "max_jump", "min_step", "max_snaps"}


def solve_frictionless(manipulator, tensions, *, loads=None, method: str = "auto", kernel: str = "auto",
                       **options) -> Equilibrium:
    """:func:`vnlkit.solve` without friction (the same parameters but ``friction`` and ``sliding``)."""
    m = manipulator if type(manipulator) is Manipulator else _io.load(manipulator)
    if loads is None:
        loads = m.loads
    no_load = loads is None or is_zero(loads)
    if kernel not in ("auto", "numba", "numpy"):
        raise ValueError(f"Expected `kernel` to be one of 'auto', 'numba', 'numpy', got {kernel!r}")
    if kernel == "numba" and not _kernels.AVAILABLE:
        raise ImportError("kernel='numba' needs numba: pip install 'vnlkit[fast]'")
    if method in ("auto", "closed_form") and no_load and not options and m.equal_circles:
        if kernel != "numpy" and _kernels.AVAILABLE:
            return _solve_kernel(m, tensions, loads)
        from . import _batch_numpy  # the same pass in numpy, in cache-sized chunks of rows

        return _solve_kernel(m, tensions, loads, _batch_numpy.closed_form_batch)
    if (method in ("auto", "closed_form") and no_load and not options and kernel != "numpy"
            and _kernels.AVAILABLE and _kernels_faces.supported(m)):  # general faces, compiled
        return _solve_faces_kernel(m, tensions, loads)
    continued = None
    if (method in ("auto", "loaded") and not no_load and kernel != "numpy" and _kernels.AVAILABLE
            and m.equal_circles and set(options) <= _LOADED_OPTIONS):  # loaded, compiled: the common case
        result, continued = solve_loaded_compiled(m, tensions, loads, **options)
        if result is not None:
            return result
    raw = as_real_array(tensions, "tensions")
    T, status = check_tensions(m, raw)
    raise_for_single(m, raw, T, status)
    if method not in ("auto", "closed_form", "recursion", "loaded"):
        raise ValueError(f"Expected `method` to be one of 'auto', 'closed_form', 'recursion', 'loaded', got {method!r}")
    if method in ("closed_form", "recursion") and not no_load:
        raise ValueError(f"method={method!r} is load-free (the paper's model); with loads use 'auto' or 'loaded', "
                         f"or pass loads=vnlkit.Loads() to solve without them")
    if method == "loaded" or (method == "auto" and not no_load):
        # (method='loaded' without loads: the Newton solve of the load-free balance, with no load at all)
        loads = Loads() if loads is None else loads
        result = solve_loaded(m, T, status, loads, kernel=kernel, continued=continued, **options)
    elif options:
        raise TypeError(f"options {sorted(options)} apply only to loaded solves")
    elif method == "recursion" and not m.equal_circles:
        phi, f, M, solvable = general_recursion(m, T)
        status = status.copy()
        status[(status == 0) & ~solvable.all(axis=-1)] = Status.OUT_OF_CONTACT_RANGE
        result = Equilibrium(m, T, phi, status, method="recursion", loads=loads, _contacts=(f, M))
    elif method == "recursion":
        phi, f, M, solvable = recursion(m, T)
        status = status.copy()
        status[(status == 0) & ~solvable.all(axis=-1)] = Status.NOT_SOLVABLE
        result = Equilibrium(m, T, phi, status, method="recursion", loads=loads, _contacts=(f, M))
    else:  # load-free general faces on the numpy path (equal circles, load-free, took the kernel pass above)
        phi, in_range = decoupled_angles(m, T, kernel=kernel)
        status = status.copy()
        status[(status == 0) & ~in_range] = Status.OUT_OF_CONTACT_RANGE
        result = Equilibrium(m, T, phi, status, method="decoupled", loads=loads)
    if result.method not in ("closed_form", "decoupled"):
        # (the load-free closed form never leaves the range: r|sin(phi/2)| <= max|y| < d < c, see the docs)
        with np.errstate(invalid="ignore"):
            out_of_range = ~(np.abs(result.joint_angles) <= m.contact_range).all(axis=-1)
        st = result.status
        st[(st == 0) & out_of_range] = Status.OUT_OF_CONTACT_RANGE
    if np.any(result.status != 0):
        object.__setattr__(result, "input_tensions", raw)
    result._flag_rows()
    return result


def _solve_kernel(m, tensions, loads, batch_fn=None) -> Equilibrium:
    """The closed form through the compiled kernel (or ``batch_fn``, with its contract: the numpy path's
    :func:`vnlkit._batch_numpy.closed_form_batch`): angles, tip pose and status in one pass."""
    raw = as_real_array(tensions, "tensions")
    n_t = m.n_tendons
    if raw.ndim == 0 or raw.shape[-1] != n_t:
        check_tensions(m, raw)  # raises the ShapeError
    batch = raw.shape[:-1]
    T2 = np.ascontiguousarray(raw.reshape(-1, n_t))
    phi, pose, status, bad = (batch_fn or _kernels.closed_form_batch)(m, T2)
    T = raw
    if bad:
        if not batch:
            raise TensionError(describe_row(m, raw, int(status[0])))
        T = raw.copy()
        T[status.reshape(batch) != 0] = np.nan
    # a plain instance dict (fields without a value here take the dataclass defaults): the hot path of
    # single calls, where building the frozen dataclass field by field would cost as much as the solve
    res = object.__new__(Equilibrium)
    res.__dict__.update(manipulator=m, tensions=T, joint_angles=phi.reshape(batch + (m.n_joints,)),
                        status=status.reshape(batch), method="closed_form", loads=loads,
                        input_tensions=raw if bad else None, tip_pose=pose.reshape(batch + (4, 4)))
    if bad:
        res._flag_rows()
    return res


def _solve_faces_kernel(manipulator, tensions, loads):
    """:func:`vnlkit.solve` without loads for general faces, through the kernel: an ``Equilibrium`` as the numpy
    path makes it (``method="decoupled"``, the same status codes), its tip pose already filled in."""
    m = manipulator
    raw = as_real_array(tensions, "tensions")
    T, status = check_tensions(m, raw)
    raise_for_single(m, raw, T, status)
    batch = T.shape[:-1]
    phi, pose, in_range = _kernels_faces.faces_batch(m, np.ascontiguousarray(T.reshape(-1, m.n_tendons)))
    status = status.copy()
    status[(status == 0) & ~in_range.reshape(batch)] = Status.OUT_OF_CONTACT_RANGE
    res = Equilibrium(m, T, phi.reshape(batch + (m.n_joints,)), status, method="decoupled", loads=loads)
    res.__dict__["tip_pose"] = pose.reshape(batch + (4, 4))
    res._flag_rows()  # the flagged-row rule (docs/conventions.md), as on every other path
    if np.any(status != 0):
        object.__setattr__(res, "input_tensions", raw)
    return res
