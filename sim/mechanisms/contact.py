"""Contact settings for tight clearances, measured on this rig (sim/mechanisms/README.md).

Moving parts that must touch the housing (a pin, a latch tongue, a knob head) get
contype = conaffinity = 0, so only the explicit pairs made here act on them: each pair sets
its own stiff solref/solimp and friction, and nothing else collides with them by accident.
Housing walls live in static bodies of their own: MuJoCo filters contacts between a body
and its parent, so walls in the moving part's parent would never collide.
"""

from __future__ import annotations

import mujoco

#: Contact time constant 5 ms at critical damping: 5 steps at 1 kHz. Stiffer (2 ms) chatters
#: under friction; the default 20 ms lets a pin sink 0.27 mm and lever through corners.
WALL_SOLREF = (0.005, 1.0)
#: Impedance 0.95 -> 0.99 over 1 mm of penetration: penetration stays below 0.1 mm.
WALL_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
#: Friction rows relax on a slower time constant: with the stiff normal setting this stops
#: stick-slip chatter while sliding (the cost: ~0.1 mm/s creep under a steady side load).
WALL_SOLREF_FRICTION = (0.1, 1.0)
#: Torsional and rolling friction are off (condim 3): sliding pins only need tangential.
TORSION_FRICTION = 0.005
ROLLING_FRICTION = 0.0001

#: Collision bits (sim.rig.names.RigNames): housings collide with the hand, so fingers
#: cannot pass through a mechanism; the grasped knob collides with the finger pads only.
BIT_WORLD = 1
BIT_HAND = 4


def add_wall_pair(
    spec: mujoco.MjSpec, moving_geom: str, wall_geom: str, friction: float, name: str = ""
) -> None:
    """A contact pair between a moving part and one housing wall (margin 0: no phantom
    contact before touching)."""
    spec.add_pair(
        name=name or f"{moving_geom}|{wall_geom}",
        geomname1=moving_geom,
        geomname2=wall_geom,
        condim=3,
        friction=[friction, friction, TORSION_FRICTION, ROLLING_FRICTION, ROLLING_FRICTION],
        solref=list(WALL_SOLREF),
        solimp=list(WALL_SOLIMP),
        solreffriction=list(WALL_SOLREF_FRICTION),
        margin=0.0,
    )


#: The grasped knob touches the finger pads only, frictionless (its priority sets condim 1
#: over the pads' 4): the weld holds the knob, the pads only keep the fingers on its surface
#: for the camera. That cuts a grasp's constraint rows from 16 to 4. Without the weld (a
#: free start) the knob takes the pads' friction instead (sim/mechanisms/grasp.py).
KNOB_CONDIM = 1
KNOB_CONTACT: dict[str, object] = {
    "contype": 0,
    "conaffinity": BIT_HAND,
    "condim": KNOB_CONDIM,
    "priority": 1,
    "solref": [0.005, 1.0],  # stiff like the walls: the squeezing pads sink < 0.2 mm
    "solimp": [0.95, 0.99, 0.001, 0.5, 2.0],
}

#: Joint limits of mechanisms are hard stops (a slit's end, a drawer's back): as stiff as
#: the walls. MuJoCo's default (20 ms) lets a stiff push sink a stop by millimetres.
STOP_LIMIT: dict[str, object] = {
    "solref_limit": list(WALL_SOLREF),
    "solimp_limit": list(WALL_SOLIMP),
}
