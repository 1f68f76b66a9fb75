"""Packages and the optional native fast path (wfbridge._fastobj).

All project metadata lives in pyproject.toml; this file declares what needs code:

* the packages: ``wfbridge/`` and every subpackage below it, and the top-level
  ``converters/`` folder (the user's layout) installed as ``wfbridge.converters``
  with every subpackage below it, found automatically so that a new subpackage can
  never be left out of the wheel;
* the C extension, ``optional=True``: where it cannot be compiled the install still
  succeeds and wfbridge uses its pure-Python fast path (same results, slower). Its
  units are ``wfbridge/_fastobj*.c`` (``_fastobj.c`` has the list), their shared
  declarations ``wfbridge/_fastobj.h`` (``depends``: a changed header rebuilds them
  all, and it goes into the sdist).
"""

import sys

from setuptools import Extension, find_packages, setup

args = [] if sys.platform == "win32" else ["-O3", "-fno-fast-math"]

packages = ["wfbridge", *(f"wfbridge.{p}" for p in find_packages("wfbridge")),
            "wfbridge.converters",
            *(f"wfbridge.converters.{p}" for p in find_packages("converters"))]

setup(
    packages=packages,
    package_dir={"wfbridge": "wfbridge", "wfbridge.converters": "converters"},
    ext_modules=[
        Extension(
            "wfbridge._fastobj",
            # every unit, as tests/core/test_architecture.py checks
            sources=[
                "wfbridge/_fastobj.c",
                "wfbridge/_fastobj_common.c",
                "wfbridge/_fastobj_scan.c",
                "wfbridge/_fastobj_scanner.c",
                "wfbridge/_fastobj_format.c",
                "wfbridge/_fastobj_freeform.c",
                "wfbridge/_fastobj_crossings.c",
            ],
            depends=["wfbridge/_fastobj.h"],
            extra_compile_args=args,
            optional=True,
        )
    ],
)
