"""One suite for every ForceTorqueSensor backend."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivers.errors import InvalidCommandError
from drivers.force_torque import ForceTorqueSensor


def test_samples_have_the_documented_shape(force_torque: ForceTorqueSensor) -> None:
    sample = force_torque.read()
    assert sample.force_n.shape == (3,) and sample.torque_nm.shape == (3,)
    assert np.isfinite(sample.wrench).all()
    assert force_torque.rate_hz > 0
    assert force_torque.flange_to_sensor.shape == (4, 4)


def test_bias_zeroes_an_unloaded_sensor(force_torque: ForceTorqueSensor) -> None:
    force_torque.bias(50)
    forces = np.array([force_torque.read().force_n for _ in range(20)])
    assert np.abs(forces.mean(axis=0)).max() < 0.1


def test_sequence_numbers_do_not_go_back(force_torque: ForceTorqueSensor) -> None:
    sequences = [force_torque.read().sequence for _ in range(20)]
    assert sequences == sorted(sequences)


@pytest.mark.parametrize("timeout", [math.nan, -1.0, math.inf, 1e9])
def test_bad_timeouts_are_rejected(force_torque: ForceTorqueSensor, timeout: float) -> None:
    with pytest.raises(InvalidCommandError) as info:
        force_torque.read(timeout)
    assert info.value.field == "timeout_s"


def test_bad_bias_sample_counts_are_rejected(force_torque: ForceTorqueSensor) -> None:
    with pytest.raises(InvalidCommandError) as info:
        force_torque.bias(0)
    assert info.value.field == "samples"
