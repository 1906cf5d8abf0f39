"""Symbolic (sympy) derivations of the paper's closed forms, checked against enumjam's numerics."""
