"""Kinesthetic demonstrations: a person's (``teach``) and the sim teacher's (``record``),
and showing them."""
