"""Fuzz tests of every decoder: wire payloads, documents and recordings (docs/security.md)."""
