"""Old home of the exact NURBS forms, kept so ``wfbridge.nurbs`` imports still work.

The code is in :mod:`wfbridge.freeform.nurbs`.
"""

from __future__ import annotations

from .freeform.nurbs import NurbsCurve, NurbsSurface

__all__ = ["NurbsCurve", "NurbsSurface"]
