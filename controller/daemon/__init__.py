"""The controller daemon: one process per robot that owns the hardware and its 1 kHz loop.

Modules, one job each:

- ``config``: the daemon's settings (robot, rates, safety, transport);
- ``devices``: opening the backends by name or from ``robot.toml``;
- ``loop``: the tick (read sensors, safety, active controller, torques, publish);
- ``timing``: the loop's own timing statistics;
- ``safety``, ``watchdog``, ``modes``, ``skills/``: what the tick computes;
- ``commands``, ``requests``: checking what clients send;
- ``publishers``, ``camera``, ``gripper``, ``recorder``, ``events``: what leaves the loop;
- ``services``: the ``srv/*`` queryables;
- ``daemon``: wiring, start-up and shutdown.
"""
