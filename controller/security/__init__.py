"""Who may command the robot: a lab's certificates (``certs``) and what each identity may do
(``access``), enforced by zenoh's own mutual TLS and access control (docs/security.md)."""
