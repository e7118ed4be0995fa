"""The loop's ``STATE`` record (``controller.ipc.records``), its numbers filled in one
compiled call.

Assigned field by field, numpy's structured fields cost some 0.25 µs each: the 16 the loop
set every tick took 4-5 µs of it. ``STATE`` lays its numbers out as one float64 block and
one int64 pair, which ``fill`` writes through two views in one call (about 1.5 µs). The
fields that seldom change (mode, world, texts) are set as numpy fields, and only when they
change.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from controller.ipc.records import STATE
from drivers.force_torque import WrenchSample

#: Where ``_fill`` puts each field: its first float64 (then int64) in the record.
_WORDS = {
    "time_s": 0,
    "q": 1,
    "dq": 8,
    "tau_j": 15,
    "tau_ext": 22,
    "ee_pose": 29,
    "ee_twist": 45,
    "wrench_base": 51,
    "gripper_width_m": 57,
    "ft_time_s": 58,
    "ft_force_n": 59,
    "ft_torque_nm": 62,
    "ft_sequence": 65,
    "events": 66,
}
_FIELDS = STATE.fields
assert _FIELDS is not None
if any(_FIELDS[name][1] != 8 * word for name, word in _WORDS.items()):
    raise TypeError("STATE's numbers are not where state_record._fill writes them")
_FLOATS_END = 8 * _WORDS["ft_sequence"]  # [bytes]
_INTS_END = 8 * (_WORDS["events"] + 1)
_ZEROS3 = np.zeros(3)


class StateRecord:
    """One ``STATE`` record, ``record`` (a one-element array), and its bytes, ``row``."""

    def __init__(self) -> None:
        self.record = np.zeros(1, STATE)
        self.row: NDArray[np.uint8] = self.record.view(np.uint8)
        self._floats = self.row[:_FLOATS_END].view(np.float64)
        self._ints = self.row[_FLOATS_END:_INTS_END].view(np.int64)

    def fill(
        self,
        time_s: float,
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        tau_j: NDArray[np.float64],
        tau_ext: NDArray[np.float64],
        ee_pose: NDArray[np.float64],
        ee_twist: NDArray[np.float64],
        wrench_base: NDArray[np.float64],
        gripper_width_m: float,
        sample: WrenchSample | None,
        events: int,
    ) -> None:
        """Set the numbers; without a ``sample`` its fields read NaN and zeros
        (``ft_valid`` is the caller's to set)."""
        _fill(
            self._floats,
            self._ints,
            time_s,
            q,
            dq,
            tau_j,
            tau_ext,
            ee_pose.ravel(),  # C order, a view where it is already
            ee_twist,
            wrench_base,
            gripper_width_m,
            np.nan if sample is None else sample.time_s,
            _ZEROS3 if sample is None else sample.force_n,
            _ZEROS3 if sample is None else sample.torque_nm,
            0 if sample is None else sample.sequence,
            events,
        )


@njit(cache=True)
def _fill(
    floats,
    ints,
    time_s,
    q,
    dq,
    tau_j,
    tau_ext,
    ee_pose,
    ee_twist,
    wrench_base,
    width,
    ft_time,
    force,
    torque,
    sequence,
    events,
):
    """``STATE``'s float64 block and int64 pair, in their order."""
    floats[0] = time_s
    for i in range(7):
        floats[1 + i] = q[i]
        floats[8 + i] = dq[i]
        floats[15 + i] = tau_j[i]
        floats[22 + i] = tau_ext[i]
    for k in range(16):
        floats[29 + k] = ee_pose[k]
    for i in range(6):
        floats[45 + i] = ee_twist[i]
        floats[51 + i] = wrench_base[i]
    floats[57] = width
    floats[58] = ft_time
    for i in range(3):
        floats[59 + i] = force[i]
        floats[62 + i] = torque[i]
    ints[0] = sequence
    ints[1] = events


def _load_kernel() -> None:
    """Compile ``_fill`` (or load it from numba's cache) now, at import, not on the loop's
    first tick: every argument reaches it as a C-ordered vector (``fill`` flattens the pose,
    which a backend may hand over in another order: libfranka's is column-major)."""
    joints, six = np.zeros(7), np.zeros(6)
    StateRecord().fill(0.0, joints, joints, joints, joints, np.eye(4), six, six, 0.0, None, 0)


_load_kernel()
