"""vnlkit: statics of tendon-driven rolling-joint (variable neutral-line) manipulators.

Units are SI everywhere in the Python API (m, N, rad, kg); frames and signs
are stated once in ``docs/conventions.md``.

Examples
--------
>>> import vnlkit
>>> m = vnlkit.load("paper-1")
>>> res = vnlkit.solve(m, [2.0, 1.0])
>>> round(float(np.degrees(res.joint_angles[0])), 2)
-26.93
"""

import numpy as np  # noqa: F401  (doctest namespace)

from ._errors import FileFormatError, GeometryError, ShapeError, SolveError, TensionError, VnlkitError
from ._faces import Circle, Ellipse, Face, JointShape, Profile, pair_length_change, span_terms
from ._geometry import DEFAULT_DENSITY, GeometryWarning, Manipulator, contact_range_bound, disk_volumes
from ._io import builtin_names, dumps_toml, load, loads_toml, save
from ._kinematics import (
    disk_poses,
    hole_positions,
    joint_transforms,
    straight_tendon_lengths,
    tendon_length_changes,
    tendon_lengths,
    tip_jacobian,
    tip_pose,
    vnl_length_change,
)
from ._inverse import (
    InverseError,
    TipForceEstimate,
    TipSolution,
    estimate_tip_force,
    tensions_for_angles,
    tensions_for_tip,
)
from ._loads import Loads, PointForce
from ._stiffness import ComplianceDirections, compliance_directions, joint_stiffness, tip_compliance
from ._paper import TABLE_II, PaperCase, paper_cases
from ._equilibrium import Equilibrium
from ._solve import solve
from ._statics import closed_form_angles, contact_loads, recursion
from ._friction import edge_turns, span_turns
from ._hysteresis import HysteresisCycle, hysteresis_cycle
from ._tensions import Status
from ._kernels import num_threads, set_num_threads
from ._actuation import solve_path
from ._stream import solve_chunks
from ._actuation import (
    ActuationError,
    ActuatorSolution,
    DisplacementEquilibrium,
    displacements_for_angles,
    displacements_for_tip,
    elastic_tensions,
    solve_displacements,
)
from ._feasibility import colliding_disks
from .sweep import read_sweep

__version__ = "0.1.0"


def __getattr__(name):  # vnlkit.joint_states, imported from vnlkit.ros only when used
    if name == "joint_states":
        from .ros import joint_states

        return joint_states
    raise AttributeError(f"module 'vnlkit' has no attribute {name!r}")

__all__ = [
    "__version__",
    # geometry and files
    "Manipulator",
    "load",
    "loads_toml",
    "save",
    "dumps_toml",
    "builtin_names",
    "contact_range_bound",
    # rolling faces
    "Face",
    "Circle",
    "Ellipse",
    "Profile",
    "JointShape",
    "span_terms",
    "pair_length_change",
    "read_sweep",
    # the paper's data
    "paper_cases",
    "PaperCase",
    "TABLE_II",
    # statics
    "solve",
    "solve_chunks",
    "Equilibrium",
    "Status",
    "closed_form_angles",
    "recursion",
    "contact_loads",
    "colliding_disks",
    # tendon friction
    "solve_path",
    "edge_turns",
    "span_turns",
    "hysteresis_cycle",
    "HysteresisCycle",
    # kinematics
    "joint_transforms",
    "disk_poses",
    "tip_pose",
    "tip_jacobian",
    "hole_positions",
    "tendon_lengths",
    "tendon_length_changes",
    "straight_tendon_lengths",
    "vnl_length_change",
    # loads
    "Loads",
    "PointForce",
    "disk_volumes",
    "DEFAULT_DENSITY",
    # stiffness, inverse statics, estimation
    "joint_stiffness",
    "tip_compliance",
    "compliance_directions",
    "ComplianceDirections",
    "tensions_for_angles",
    "tensions_for_tip",
    "TipSolution",
    "estimate_tip_force",
    "TipForceEstimate",
    "InverseError",
    # displacement actuation
    "solve_displacements",
    "DisplacementEquilibrium",
    "displacements_for_angles",
    "displacements_for_tip",
    "ActuatorSolution",
    "elastic_tensions",
    "ActuationError",
    # ROS
    "joint_states",
    # threads of batch solves
    "num_threads",
    "set_num_threads",
    # errors
    "VnlkitError",
    "GeometryError",
    "FileFormatError",
    "TensionError",
    "ShapeError",
    "SolveError",
    "GeometryWarning",
]
