"""Executors: where batches of independent jobs run (local processes, Dask).

Infrastructure for the offline phase (data generation, training, benchmarks); no
thesis method lives here.
"""
