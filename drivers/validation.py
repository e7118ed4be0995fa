"""Checks that turn a bad command into an InvalidCommandError naming the field."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from drivers.errors import InvalidCommandError


def finite_vector(name: str, value: ArrayLike, size: int) -> NDArray[np.float64]:
    """Return ``value`` as a float64 vector of ``size``, or raise naming ``name``."""
    try:
        vec = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidCommandError(name, f"not a numeric array ({exc})") from None
    if vec.shape != (size,):
        raise InvalidCommandError(name, f"expected shape ({size},), got {vec.shape}")
    if not np.isfinite(vec).all():
        i = int(np.flatnonzero(~np.isfinite(vec))[0])
        raise InvalidCommandError(f"{name}[{i}]", f"not finite ({vec[i]})")
    return vec


def bounded_vector(
    name: str, value: ArrayLike, size: int, limit: NDArray[np.float64], unit: str
) -> NDArray[np.float64]:
    """``value`` as a float64 vector of ``size`` with |value| <= ``limit`` elementwise, or raise
    naming the first bad element. The common, valid case costs one comparison."""
    if (
        isinstance(value, np.ndarray)
        and value.dtype == np.float64
        and value.shape == (size,)
        and value.flags.c_contiguous  # the layout _all_within is compiled for
        and _all_within(value, limit)
    ):
        return value  # NaN fails the comparison, so this also proves finiteness
    vec = finite_vector(name, value, size)
    within(name, vec, -limit, limit, unit)
    return vec


@njit(cache=True)
def _all_within(value, limit):
    """Whether |value| <= limit elementwise (never for NaN). Compiled: every command of the
    1 kHz loop passes here, and numpy's three calls took 1.7 µs of each tick."""
    for i in range(value.shape[0]):
        if not abs(value[i]) <= limit[i]:
            return False
    return True


@njit(cache=True)
def all_finite(vec):
    """Whether every element of the vector ``vec`` is finite (numpy's two calls take 1 µs)."""
    for i in range(vec.shape[0]):
        if not math.isfinite(vec[i]):
            return False
    return True


def _load_kernels() -> None:
    """Compile the kernels above (or load them from numba's cache) now, at import, for the
    argument types they meet: not on the first tick of a control loop, where a compile
    (some 0.3 s on a fresh checkout) would cost a real robot a reflex."""
    read_only = np.ones(1)
    read_only.flags.writeable = False  # PandaLimits' arrays are, and np.frombuffer's
    for vector in (np.zeros(1), read_only):
        for bound in (np.ones(1), read_only):
            _all_within(vector, bound)
        all_finite(vector)


_load_kernels()


def within(name: str, vec: NDArray[np.float64], low: ArrayLike, high: ArrayLike, unit: str) -> None:
    """Raise naming the first element of ``vec`` outside [low, high]."""
    lo = np.broadcast_to(low, vec.shape)
    hi = np.broadcast_to(high, vec.shape)
    bad = (vec < lo) | (vec > hi)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InvalidCommandError(
            f"{name}[{i}]", f"{vec[i]:.6g} {unit} outside [{lo[i]:.6g}, {hi[i]:.6g}]"
        )


def finite_scalar(name: str, value: object, low: float, high: float, unit: str) -> float:
    """Return ``value`` as a float in [low, high], or raise naming ``name``."""
    if type(value) is float and low <= value <= high and math.isfinite(value):
        return value  # the common case, first: this runs on the 1 kHz loop's reads
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise InvalidCommandError(name, f"expected a number, got {type(value).__name__}")
    out = float(value)
    if not math.isfinite(out):
        raise InvalidCommandError(name, f"not finite ({out})")
    if not low <= out <= high:
        raise InvalidCommandError(name, f"{out:.6g} {unit} outside [{low:.6g}, {high:.6g}]")
    return out
