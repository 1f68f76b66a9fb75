"""The native extension and the switches that turn it and the fast path off.

``wfbridge._fastobj`` (C, built by ``setup.py``; missing where no compiler was found)
serves several layers: the reader's scanner and tokeniser (:mod:`wfbridge.reader.scan`)
and the geometry's crossing check (:mod:`wfbridge.geometry.crossings`). Each asks here:

* ``WFBRIDGE_NO_NATIVE=1``: no native code (:func:`module` is None), the pure-Python
  forms run (the same results);
* ``WFBRIDGE_FASTPATH=0`` (or ``off``, ``no``, ``false``): no fast path
  (:func:`fastpath_enabled` is False), the general code reads and checks everything.
"""

from __future__ import annotations

import importlib
import os
from typing import Any

MODULE: Any
try:
    MODULE = importlib.import_module("wfbridge._fastobj")
except ImportError:  # pragma: no cover - depends on the build
    MODULE = None


def module() -> Any:
    """The native module, or None (not built, or ``WFBRIDGE_NO_NATIVE=1``)."""
    if os.environ.get("WFBRIDGE_NO_NATIVE", "") not in ("", "0"):
        return None
    return MODULE


def fastpath_enabled() -> bool:
    """False when ``WFBRIDGE_FASTPATH=0``: the general code reads everything."""
    return os.environ.get("WFBRIDGE_FASTPATH", "1") not in ("0", "off", "no", "false")
