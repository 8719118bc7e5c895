"""pcss: point cloud semantic segmentation, from the thesis of M. E. Atik, end to end."""

__version__ = "0.1.0"
