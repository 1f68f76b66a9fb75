"""wfbridge: the complete Wavefront OBJ 3.0 format for CAD and mesh pipelines."""

from __future__ import annotations

__version__ = "0.1.0"
