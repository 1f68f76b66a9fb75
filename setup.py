"""Build the optional native fast path (wfbridge._fastobj).

All project metadata lives in pyproject.toml; this file only declares the C
extension. ``optional=True``: where it cannot be compiled the install still
succeeds and wfbridge uses its pure-Python fast path (same results, slower).
"""

import sys

from setuptools import Extension, setup

args = [] if sys.platform == "win32" else ["-O3", "-fno-fast-math"]

setup(
    ext_modules=[
        Extension(
            "wfbridge._fastobj",
            sources=["wfbridge/_fastobj.c"],
            extra_compile_args=args,
            optional=True,
        )
    ]
)
