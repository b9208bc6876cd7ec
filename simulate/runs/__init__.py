"""Runs: one scene on the engine, batches, ensembles, sweeps, and their storage."""
