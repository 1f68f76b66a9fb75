"""CAD to OBJ 3.0: exact free-form OBJ from STEP, IGES, BRep and build123d /
cadquery shapes (docs/import.md). Needs the ``cad`` extra.

>>> from wfbridge.converters import cadimport
>>> doc = cadimport.read_cad("part.step")                       # doctest: +SKIP
>>> summary = cadimport.import_cad("part.step", "part.obj")     # doctest: +SKIP
"""

from .api import (
    UNITS,
    ImportSummary,
    from_shape,
    import_cad,
    read_cad,
    read_cad_coloured,
    write_mtl,
)

__all__ = ["UNITS", "ImportSummary", "from_shape", "import_cad", "read_cad", "read_cad_coloured",
           "write_mtl"]
