"""The sim backend's plug-ins: what the simulation adds to the daemon (``daemon``: its
services, ``sim.proto``) and to the client (``client``), through the entry points
``tether.daemon_plugins`` and ``tether.client_extensions``. The glue between the two worlds,
so the one part of sim/ that may import controller/ (docs/architecture.md, Layers).
"""
