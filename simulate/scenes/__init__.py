"""Scenes: a run's description read from TOML, its rules, and its initial state.

The shipped scenes (``*.toml``) live in this folder too.
"""
