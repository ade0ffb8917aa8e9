"""Symbolic derivations of the monopod models (the only package that imports SymPy)."""
