"""The fast path of the reader and writer: now :mod:`wfbridge.reader.scan`.

This name stays for existing imports; it is the same module object, so reading or
setting ``wfbridge.fastpath.X`` is reading or setting ``wfbridge.reader.scan.X``.
"""

from __future__ import annotations

import sys

from .reader import scan

sys.modules[__name__] = scan
