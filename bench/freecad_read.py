"""FreeCAD's column of the issue-11 table: read the files ``bench/exchange_clients.py
--export DIR`` wrote, with FreeCAD's ``Part.read`` (OCCT 7.6 in FreeCAD 0.20), and
print per format the files whose every face is valid and the worst relative error of
``Shape.Area`` (OCCT's default integration) against the references in
``DIR/references.json``. Runs with the system Python that FreeCAD is built for:

    python bench/exchange_clients.py --export /tmp/x
    /usr/bin/python3 bench/freecad_read.py /tmp/x

(``apt-get install freecad-python3``; names and colours need FreeCAD's GUI and are
not read here.)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path += ["/usr/lib/freecad-python3/lib", "/usr/lib/freecad/lib"]

import FreeCAD  # noqa: E402,F401
import Part  # noqa: E402


def main() -> None:
    folder = Path(sys.argv[1])
    refs = json.loads((folder / "references.json").read_text())
    print(f"FreeCAD {'.'.join(FreeCAD.Version()[:3])}, OCCT {Part.OCC_VERSION}")
    for fmt in ("step", "iges", "brep"):
        valid, worst, where = 0, 0.0, ""
        for stem, ref in refs.items():
            shape = Part.read(str(folder / f"{stem}.{fmt}"))
            valid += all(f.isValid() for f in shape.Faces) and len(shape.Faces) > 0
            err = abs(shape.Area / ref - 1)
            if err >= worst:
                worst, where = err, stem
        print(f"| {fmt.upper()} | FreeCAD | {valid}/{len(refs)} | {worst:.1e} ({where}) |")


if __name__ == "__main__":
    main()
