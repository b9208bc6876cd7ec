"""Pictures of runs, ensembles and sweeps."""
