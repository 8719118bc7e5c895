"""Datasets: registry, download, synthetic clouds and tiling."""
