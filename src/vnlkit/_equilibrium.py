"""The result of every solve: :class:`Equilibrium`, batch-first, its heavy outputs computed when read.

Every solver (closed form, decoupled general faces, recursions, the loaded
Newton, friction branches and paths, displacement actuation) returns this one
type; the flagged-row rule (``docs/conventions.md``) is applied here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _feasibility, _kernels_outputs
from . import _kinematics as kin
from ._statics import contact_loads
from ._tensions import STATUS_MESSAGES, Status, describe_row

__all__ = ["Equilibrium"]

# the compiled outputs stored as the cached properties' values (the contact loads last: not where the solver
# gave the contacts)
_STORED = ("disk_poses", "hole_positions", "tendon_lengths", "in_contact_range", "contact_forces", "contact_moments",
           "contact_normal_forces", "contact_tangential_forces", "required_contact_friction")
_N_CONTACT = 5  # the last ones: contact outputs


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """The static equilibrium of a manipulator under tensions (and loads), batch-first.

    Attributes
    ----------
    manipulator : Manipulator
    tensions : ndarray, shape (..., n_tendons)
        N, as given (NaN in flagged rows; the given ones are in ``input_tensions``).
    joint_angles : ndarray, shape (..., n_joints)
        rad, right-handed about each joint's rolling axis (NaN in flagged rows).
    status : ndarray of int8, shape (...)
        0 where the row is valid; otherwise a :class:`vnlkit.Status` code.
    method : str
        ``"closed_form"``, ``"recursion"`` or ``"loaded"``.
    converged, iterations, residual :
        Solver information: all True / 0 / 0.0 for the load-free direct
        methods; for loaded solves see :func:`vnlkit.solve`.

    The heavy outputs (:attr:`disk_poses`, :attr:`contact_forces`, ...) are
    computed when first read; so are the trust checks (:attr:`clearance`,
    :attr:`collides`, :attr:`contact_normal_forces`, :attr:`contact_separates`,
    :attr:`required_contact_friction`, :attr:`feasible`).

    A flagged row (``status != 0``) holds NaN in every float output and
    False in every bool output; ``converged``, ``iterations`` and
    ``residual`` describe the solver's attempt and keep their values
    (``docs/conventions.md``).
    """

    manipulator: object
    tensions: np.ndarray
    joint_angles: np.ndarray
    status: np.ndarray
    method: str = "closed_form"
    loads: object = None
    converged: np.ndarray | bool = True
    iterations: np.ndarray | int = 0
    residual: np.ndarray | float = 0.0
    _contacts: object = field(default=None, repr=False)
    input_tensions: np.ndarray | None = field(default=None, repr=False)
    _extra: dict | None = field(default=None, repr=False)  # friction: span tensions, coefficients, sliding

    def __repr__(self) -> str:
        m = self.manipulator
        shape = self.status.shape
        if shape:
            head = f"batch {shape}, {int(np.count_nonzero(self.status == 0))} of {self.status.size} rows valid"
        else:
            head = "valid" if self.valid else f"invalid ({STATUS_MESSAGES[int(self.status)]})"
            if self.valid:
                head += ", joint angles (deg) " + np.array2string(np.degrees(self.joint_angles), precision=3)
        extra = ""
        if self.method == "loaded":
            extra = f", converged {np.all(self.converged)}, residual <= {np.nanmax(self.residual):.1e} N m"
        return f"Equilibrium({m.name or 'manipulator'}, {self.method}, {head}{extra})"

    @property
    def valid(self) -> np.ndarray:
        """``(...)`` bool: the row's inputs were good and its answer is trustworthy."""
        return self.status == Status.OK

    @property
    def shape(self) -> tuple:
        """The batch shape."""
        return self.status.shape

    @cached_property
    def in_contact_range(self) -> np.ndarray:
        """``(..., n_joints)`` bool: ``|phi_k| <=`` the joint's contact-range bound."""
        with np.errstate(invalid="ignore"):
            return np.abs(self.joint_angles) <= self.manipulator.contact_range

    @cached_property
    def tip_pose(self) -> np.ndarray:
        """``world_T_tip``, ``(..., 4, 4)``, m."""
        return self._nan_flagged(kin.tip_pose(self.manipulator, self.joint_angles))

    def _compiled(self, name, contact=False):
        """Output ``name`` from the compiled pass over the rows (:func:`vnlkit._kernels_outputs.outputs_batch`,
        flagged rows NaN), or None where the numpy paths serve: faces other than two equal circles, numba not
        installed, or (a contact output, ``contact``) contacts the solver gave.

        The first call fills every output at once, stored as the cached properties' values so that later
        reads are attribute look-ups (a single row: the trust checks too, in the same compiled call,
        :meth:`_every_one`); for a batch too large for all of them (``OUTPUT_BUDGET``) it keeps only
        the large output asked for (disk poses or hole positions) beside the small ones.
        """
        if contact and self._contacts is not None:
            return None
        d = self.__dict__
        done = d.get("_kernel_outputs")
        if done is None or name not in done:
            m = self.manipulator
            if not _kernels_outputs.supported(m):
                return None
            if done is None and not self.status.shape and self._contacts is None:
                return self._every_one()[name]
            size = self.status.size
            skip = _kernels_outputs.skipped(m, size, name) if size > 1 else ()
            new = _kernels_outputs.outputs_batch(m, self.joint_angles, self.tensions, self.status, skip=skip)
            if done is not None:
                new = dict(done, **new)
            d["_kernel_outputs"] = done = new
            for key in _STORED if self._contacts is None else _STORED[:-_N_CONTACT]:
                if key in new and key not in d:
                    d[key] = new[key]
        return done[name]

    def _every_one(self):
        """A single row's outputs and trust checks from one compiled call (:func:`vnlkit._kernels_outputs.every_one`),
        stored at once as the cached properties' values (the trust checks, where no pair overlaps, as
        ``_collision_``, which ``clearance`` and ``collides`` read: else :meth:`_trust` gives them, with the numpy
        EPA's depth)."""
        res = _kernels_outputs.every_one(self.manipulator, self.joint_angles, self.tensions, self.status,
                                         _feasibility._disk_table)
        d = self.__dict__
        done = d["_kernel_outputs"] = dict(zip(_kernels_outputs.NAMES, res))
        if d.keys().isdisjoint(done):
            d.update(done)
        else:  # (read before by the numpy path: those values stay)
            for key, value in done.items():
                d.setdefault(key, value)
        if not res[-1]:  # (clearance and collides read it)
            clear, collides, _, disks = res[9:13]
            d["_collision_"] = (clear, collides, disks)
        return done

    @cached_property
    def disk_poses(self) -> np.ndarray:
        """``world_T_disk`` for every disk, ``(..., n_disks, 4, 4)``, m."""
        out = self._compiled("disk_poses")
        if out is not None:
            return out
        return self._nan_flagged(kin.disk_poses(self.manipulator, self.joint_angles))

    def _contact(self):
        if self._contacts is None:
            return contact_loads(self.manipulator, self.tensions, self.joint_angles)
        if callable(self._contacts):
            return self._contacts()
        return self._contacts

    @cached_property
    def contact_forces(self) -> np.ndarray:
        """``(..., n_joints, 3)`` N: force on disk k from disk k-1, in disk k's paper frame."""
        out = self._compiled("contact_forces", contact=True)
        if out is not None:
            return out
        return self._nan_flagged(self._contact()[0])

    @cached_property
    def contact_moments(self) -> np.ndarray:
        """``(..., n_joints, 3)`` N m: pure contact moment on disk k, about the contact line's centre."""
        out = self._compiled("contact_moments", contact=True)
        if out is not None:
            return out
        return self._nan_flagged(self._contact()[1])

    @cached_property
    def hole_positions(self) -> np.ndarray:
        """World positions of the hole exits, ``(..., n_tendons, n_joints, 2, 3)``; see :func:`vnlkit.hole_positions`."""
        out = self._compiled("hole_positions")
        if out is not None:
            return out
        return self._nan_flagged(kin.hole_positions(self.manipulator, self.joint_angles))

    @cached_property
    def tendon_lengths(self) -> np.ndarray:
        """``(..., n_tendons)`` m, base bottom face to knot."""
        out = self._compiled("tendon_lengths")
        if out is not None:
            return out
        return self._nan_flagged(kin.tendon_lengths(self.manipulator, self.joint_angles))

    @cached_property
    def tendon_length_changes(self) -> np.ndarray:
        """``(..., n_tendons)`` m, relative to straight; negative when pulled in."""
        return self._nan_flagged(kin.tendon_length_changes(self.manipulator, self.joint_angles))

    @cached_property
    def span_tensions(self) -> np.ndarray:
        """``(..., n_tendons, n_joints)`` N: tendon j's tension in its span at joint k (0 where it does not cross).

        Without friction every span carries the tendon's tension; with it, the
        capstan losses from the actuator (docs/model.md, section 8).
        """
        if self._extra is not None and "span_tensions" in self._extra:
            return self._extra["span_tensions"]
        return np.where(self.manipulator.crossing, np.asarray(self.tensions, float)[..., None], 0.0)

    @property
    def friction(self):
        """``(n_tendons,)`` capstan coefficients used, or None for a frictionless solve."""
        return None if self._extra is None else self._extra.get("friction")

    @property
    def slip(self):
        """:func:`vnlkit.solve_path` only: ``(n_steps, n_tendons, n_joints, 2)`` int8 state of every hole edge
        (lower, upper) of every joint: +1 sliding toward the actuator, -1 away, 0 stuck."""
        return self._path_info("slip")

    @property
    def actuator_work(self):
        """:func:`vnlkit.solve_path` only: ``(n_steps,)`` J, the actuators' work from the start (cumulative)."""
        return self._path_info("actuator_work")

    @property
    def dissipation(self):
        """:func:`vnlkit.solve_path` only: ``(n_steps,)`` J, the friction work at the holes (cumulative)."""
        return self._path_info("dissipation")

    def _path_info(self, name):
        if self._extra is None or "path" not in self._extra:
            raise AttributeError(f"`{name}` belongs to vnlkit.solve_path results")
        return getattr(self._extra["path"], name)

    @property
    def sliding(self):
        """``(..., n_tendons)`` sliding direction of every tendon (+1 toward its actuator, -1 away), or None."""
        return None if self._extra is None else self._extra.get("sliding")

    @cached_property
    def _stability(self):
        from ._loads import is_zero, stability

        loads = None if self.loads is None or is_zero(self.loads) else self.loads
        return stability(self.manipulator, np.nan_to_num(self.tensions), self.joint_angles, loads)

    @property
    def stable(self) -> np.ndarray:
        """``(...)`` bool: the Hessian of the total potential is positive definite (a stable equilibrium)."""
        return self._stability[0]

    @property
    def min_eigenvalue(self) -> np.ndarray:
        """``(...)`` N m/rad: the Hessian's smallest eigenvalue (symmetric part, see :mod:`vnlkit.loads`)."""
        return self._stability[1]

    # -------------------------------------------------------------- trust: collision and contact feasibility
    @property
    def _collision(self):
        """``(clearance, collides, colliding disks)``, computed on first use (a plain dict look-up after)."""
        done = self.__dict__.get("_collision_")
        if done is None:
            done = self.__dict__["_collision_"] = self._collision_compute()
        return done

    def _collision_compute(self):
        trust = self._trust()
        if trust is not None:
            return trust
        from ._feasibility import collision

        # (flagged rows hold NaN angles and poses already: _flag_rows, _nan_flagged)
        return collision(self.manipulator, self.joint_angles, poses=self.disk_poses)

    def _trust(self):
        """``(clearance, collides, colliding disks)`` by the compiled trust pass
        (:func:`vnlkit._feasibility.trust_rows`) over the compiled outputs' rows; None where it does not serve
        (the outputs pass does not, or the contacts are the solver's, not the tendons' alone)."""
        if self._contacts is not None or self._compiled("disk_poses") is None:
            return None
        done = self.__dict__["_kernel_outputs"]  # (with the disk poses: `_compiled` made sure)
        clear, collides, disks, _ = _feasibility.trust_rows(
            self.manipulator, self.joint_angles, done["disk_poses"], self.status, done["in_contact_range"],
            done["contact_normal_forces"])
        return clear, collides, disks

    @cached_property
    def clearance(self) -> np.ndarray:
        """``(...)`` m: smallest distance between the solids of non-adjacent disks (``<= 0``: minus the depth of the
        deepest overlap; ``inf`` without such pairs; NaN in flagged rows).  See :mod:`vnlkit._feasibility`."""
        return self._collision[0]

    @cached_property
    def collides(self) -> np.ndarray:
        """``(...)`` bool: two non-adjacent disks overlap or touch (``clearance <= 0``)."""
        return self._collision[1]

    @cached_property
    def _contact_split(self):
        done = self.__dict__.get("_kernel_outputs")
        if done is not None and self._contacts is None and "contact_normal_forces" in done:
            return (done["contact_normal_forces"], done["contact_tangential_forces"],
                    done["required_contact_friction"])
        from ._feasibility import contact_feasibility

        normal = self._compiled("contact_normal_forces", contact=True)
        if normal is not None:
            return (normal, self._compiled("contact_tangential_forces", contact=True),
                    self._compiled("required_contact_friction", contact=True))
        return contact_feasibility(self.manipulator, self.contact_forces, self.joint_angles)

    @cached_property
    def contact_normal_forces(self) -> np.ndarray:
        """``(..., n_joints)`` N: contact force on disk k along the faces' common normal (positive: compression)."""
        return self._contact_split[0]

    @cached_property
    def contact_tangential_forces(self) -> np.ndarray:
        """``(..., n_joints)`` N: in-plane tangential contact force, along ``x cross n`` of disk k's paper frame."""
        return self._contact_split[1]

    @property
    def contact_separates(self) -> np.ndarray:
        """``(..., n_joints)`` bool: the contact would have to pull (negative normal force): the disks lift off."""
        return self._contact_split[0] < 0  # (NaN compares False, without a warning)

    @cached_property
    def required_contact_friction(self) -> np.ndarray:
        """``(..., n_joints)``: ``|tangential| / normal``, the friction coefficient needed to roll without slip
        (``inf`` where the contact separates, NaN in flagged rows)."""
        return self._contact_split[2]

    @cached_property
    def feasible(self) -> np.ndarray:
        """``(...)`` bool: valid, every joint in its contact range, no self-collision, no contact separating."""
        return (self.valid & self.in_contact_range.all(axis=-1) & ~self.collides
                & ~self.contact_separates.any(axis=-1))

    def _nan_flagged(self, arr):
        """``arr`` (batch axes first) with NaN in the flagged rows (the rule of docs/conventions.md)."""
        bad = self.status != Status.OK
        if np.any(bad):
            arr = np.array(arr, dtype=float)
            arr[bad] = np.nan
        return arr

    def _flag_rows(self) -> None:
        """The flagged-row rule (docs/conventions.md): a row whose status is not OK holds NaN in every float
        output; its given tensions stay in ``input_tensions``."""
        bad = self.status != Status.OK
        if not np.any(bad):
            return
        phi = self.joint_angles
        if phi.flags.writeable:
            phi[bad] = np.nan  # in place: a lazy output's closure (the loaded contacts) shares the array
        else:
            phi = phi.copy()
            phi[bad] = np.nan
            object.__setattr__(self, "joint_angles", phi)
        T = np.array(self.tensions)  # a copy: it may be the caller's array (float: as_real_array)
        T[bad] = np.nan
        object.__setattr__(self, "tensions", T)
        for key in ("tip_pose",):
            if key in self.__dict__:
                arr = np.array(self.__dict__[key])
                arr[bad] = np.nan
                self.__dict__[key] = arr
        if isinstance(self._contacts, tuple):
            f, M = (np.array(a) for a in self._contacts)
            f[bad] = np.nan
            M[bad] = np.nan
            object.__setattr__(self, "_contacts", (f, M))

    def errors(self) -> list[tuple[tuple, str]]:
        """``[(index, message), ...]`` for every rejected row of the batch."""
        out = []
        for idx in zip(*np.nonzero(self.status)) if self.status.ndim else ([()] if self.status else []):
            code = int(self.status[idx])
            if code in (Status.NONFINITE_TENSION, Status.NEGATIVE_TENSION, Status.SLACK_JOINT,
                        Status.TENSION_OUT_OF_RANGE):
                raw = self.tensions if self.input_tensions is None else self.input_tensions
                msg = describe_row(self.manipulator, raw[idx], code)
            else:
                msg = STATUS_MESSAGES[code]
            out.append((tuple(int(i) for i in idx), msg))
        return out

    def _repr_html_(self) -> str:
        """Notebook display: status, joint angles and tip position per row (see :mod:`vnlkit._display`)."""
        from ._display import result_html

        return result_html(self)
