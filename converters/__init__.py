"""Bridges from the OBJ document to engines (OCCT, cadquery, pymeshlab, manifold3d)."""
