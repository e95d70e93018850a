"""Executors: where batches of independent jobs run."""
