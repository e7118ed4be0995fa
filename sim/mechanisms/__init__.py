"""The mechanism library: spec files (TOML) compiled into the rig's scene with MjSpec.

Types: ``latch_lock``, ``drawer_handle``, ``chain_lock``, ``cabinet``. Named instances are
the files in ``specs/``; see README.md for the parameters and the contact settings.
"""

from sim.mechanisms.base import Mechanism, PathSegment
from sim.mechanisms.spec import MechanismSpec, MechanismSpecError, load_spec, named_instances
from sim.mechanisms.state import MechanismState

__all__ = [
    "Mechanism",
    "MechanismSpec",
    "MechanismSpecError",
    "MechanismState",
    "PathSegment",
    "load_spec",
    "named_instances",
]
