"""Notebook widgets (pythreejs 3D view, ipycanvas pen layer, report view)."""
