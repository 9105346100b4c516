"""Core library: numpy, scipy, pandas and trimesh only. Never imports widget libraries."""
