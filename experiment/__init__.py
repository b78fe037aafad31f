"""Running experiments: one run, the process pool and Ray engines, grids and sweeps."""
