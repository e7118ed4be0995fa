"""A policy turned with its mechanism: every direction turns, nothing else changes, and the
turned policy is still a valid policy document."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from learning.ece import Ece
from learning.policy import Policy, policy_from_json


def test_a_turned_policy_turns_every_direction_and_keeps_the_rest() -> None:
    eces = [
        Ece(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0])),
        Ece(np.array([0.0, 0.0, 1.0]), np.zeros(3), "travel", 0.02, 0.01),
    ]
    policy = Policy(eces, source={"demo": "d.mcap"})
    turn = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    turned = policy_from_json(policy.turned(turn).to_json())
    assert np.allclose(turned.eces[0].motion, [np.cos(np.pi / 6), 0.5, 0.0])
    assert np.allclose(turned.eces[0].force, [0.0, 0.0, -1.0])
    assert np.allclose(turned.eces[1].force, 0.0)
    assert (turned.eces[1].end, turned.eces[1].travel_m) == ("travel", 0.02)
    assert turned.source == {"demo": "d.mcap", "turned_deg": 30.0}
    assert policy.eces[0].motion[1] == 0.0  # the original is left as it was
