"""The files of a batch: inputs expanded to files with output names that never collide,
inputs and outputs kept apart, stale temporaries swept, ``.mtl`` files and the texture
maps they name copied beside OBJ outputs.

Used by :mod:`wfbridge.converters.batch` (the runner); no engine is imported here.
"""

from __future__ import annotations

import glob
import os
import re
import shutil
import stat
from collections.abc import Iterable
from pathlib import Path

from wfbridge.atomic import (
    atomic_path,
    check_writable,
    refuse_overwrite_of_input,
    same_file,
    sweep_stale,
)
from wfbridge.diagnostics import Code, Location, ObjFileError, make_error
from wfbridge.limits import DEFAULT_LIMITS
from wfbridge.reader.inputs import not_text

from ..jobs import option_error

__all__ = [
    "check_input",
    "check_inside_root",
    "check_places",
    "check_report_path",
    "check_run",
    "copy_materials",
    "distinct_stems",
    "expand_inputs_for",
    "input_roots",
    "refuse_overlap",
    "root_of",
    "shorten",
    "sweep_temporaries",
]

_MAGIC = "*?["
_SUFFIX = re.compile(r"\.[A-Za-z0-9][A-Za-z0-9_-]*")


def shorten(text: str, width: int) -> str:
    """``text`` cut at a word (never mid-word) to at most ``width`` characters, with
    ``...`` when something was left out."""
    text = " ".join(text.split())
    if len(text) <= width:
        return text
    cut = text[:max(1, width - 3)]
    if " " in cut:
        cut = cut[:cut.rindex(" ")]
    return cut.rstrip(" ,;:") + "..."


def check_run(job: str, jobs: object, suffix: str, in_place: bool,
              outdir: object, skip_existing: bool) -> None:
    """Refuse bad run settings before any file is touched.

    Raises:
        OptionError: a usage error (exit 2) naming the option.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise option_error(f"--jobs must be a whole number of at least 1, not {jobs!r}")
    if not _SUFFIX.fullmatch(suffix or ""):
        raise option_error(f"--format must name an output format such as obj, ply or "
                           f"step, not {suffix.lstrip('.')!r}")
    if in_place:
        if job != "upgrade":
            raise option_error(f"--in-place is for upgrade only ({job} changes what the "
                               f"file holds; write it to an output folder)")
        if outdir is not None:
            raise option_error("--in-place replaces the inputs: give no -o/--outdir")
        if skip_existing:
            raise option_error("--skip-existing has no meaning with --in-place")
        return
    if outdir is None:
        raise option_error("an output folder (-o OUTDIR) is needed (or, for upgrade, "
                           "--in-place)")
    if os.path.exists(str(outdir)) and not os.path.isdir(str(outdir)):
        raise make_error(Code.FILE_UNWRITABLE, f"the output folder {outdir} is a file",
                         Location(str(outdir)), cls=ObjFileError)


def check_places(outdir: object, report: object, backup_dir: object) -> None:
    """Refuse, before the first file runs, an output folder, a report's folder or a
    backup folder where nothing can be written (each checked by a real write; the
    message names the place as given).

    Raises:
        ObjFileError: FILE_UNWRITABLE (exit 2).
    """
    if outdir is not None:
        check_writable(str(outdir), f"the output folder {outdir}")
    if report is not None:
        check_writable(os.path.dirname(str(report)) or ".", f"the report {report}")
    if backup_dir is not None:
        check_writable(str(backup_dir), f"the backup folder {backup_dir}")


def check_report_path(path: str | os.PathLike) -> None:
    """Refuse a report path that is a folder or not a regular file (a device such as
    ``/dev/full``, a FIFO), before any work.

    Raises:
        ObjFileError: FILE_UNWRITABLE (exit 2).
    """
    p = str(path)
    why = None
    if "\x00" in p:
        why = "the name holds a NUL byte"
    elif os.path.isdir(p):
        why = "it is a folder; name a file, e.g. report.json"
    elif os.path.exists(p) and not os.path.isfile(p):
        why = "it is not a regular file"
    if why is not None:
        raise make_error(Code.FILE_UNWRITABLE, f"cannot write the report {p}: {why}",
                         Location(p.replace("\x00", "\\0")), cls=ObjFileError)


def check_input(in_path: str) -> None:
    """Refuse what is not a regular file before a job opens it: a dangling link, a
    folder, a FIFO (whose open would block the worker forever) or a device.

    Raises:
        ObjFileError: FILE_UNREADABLE, missing, dangling or not a regular file.
    """
    try:
        st = os.stat(in_path)  # follows links; a dangling one raises FileNotFoundError
        why = None if stat.S_ISREG(st.st_mode) else "not a regular file"
    except (OSError, ValueError) as exc:
        why = getattr(exc, "strerror", None) or str(exc)
    if why is not None:
        raise make_error(Code.FILE_UNREADABLE, f"cannot read {in_path}: {why}",
                         Location(str(in_path), 0, 0), cls=ObjFileError)


def _glob_base(pattern: str) -> Path:
    """The literal folder a glob pattern starts from (``a/b/**/*.obj`` -> ``a/b``)."""
    parts = Path(pattern).parts
    literal = []
    for part in parts[:-1]:
        if any(ch in part for ch in _MAGIC):
            break
        literal.append(part)
    return Path(*literal) if literal else Path(".")


def expand_inputs_for(inputs: Iterable[str | os.PathLike], exts: tuple[str, ...]
                      ) -> list[tuple[str, str]]:
    """[(path, output stem)] for folders (recursively, by extension), globs and files.

    The stem keeps the folder structure below a folder input or below the literal
    folder of a glob; a file given by name has its name. Repeated stems are then made
    distinct by :func:`distinct_stems`.
    """
    seen: set[str] = set()
    out: list[tuple[str, str]] = []

    def add(path: Path, stem: str) -> None:
        key = os.path.abspath(path)
        if key not in seen:
            seen.add(key)
            out.append((str(path), stem))

    for item in inputs:
        s = str(item)
        p = Path(s)
        if p.is_dir():
            # everything but folders: a dangling link, a FIFO or an unreadable file is
            # kept and becomes a failed outcome, never dropped silently
            files = sorted(f for f in p.rglob("*")
                           if f.suffix.lower() in exts and not f.is_dir())
            for f in files:
                add(f, str(f.relative_to(p).with_suffix("")))
        elif any(ch in s for ch in _MAGIC):
            base = _glob_base(s)
            for name in sorted(glob.glob(s, recursive=True)):
                fp = Path(name)
                if not fp.is_dir():
                    try:
                        stem = str(fp.relative_to(base).with_suffix(""))
                    except ValueError:
                        stem = fp.stem
                    add(fp, stem)
        else:
            add(p, p.stem)       # a missing file is reported as a failure later
    return distinct_stems(out)


def _common_stem(path: str, base: str) -> str:
    return str(Path(os.path.relpath(os.path.abspath(path), base)).with_suffix(""))


def distinct_stems(files: list[tuple[str, str]]) -> list[tuple[str, str]]:
    """The same files with stems that never collide (compared without case, for file
    systems that ignore it).

    Files that share a stem get their path below the folder the group has in common
    (``x/a.obj`` and ``y/a.obj`` -> ``x/a`` and ``y/a``) when that is longer than the
    stem, so a stem never loses a folder; files of one folder that differ by suffix
    (or by its case only) keep it (``a.obj`` -> ``a``, ``a.ply`` -> ``a.ply``,
    ``b/a.OBJ`` -> ``b/a``, ``b/a.obj`` -> ``b/a.obj``); any stem
    still taken gets the first free ``-N``, checked against every stem in use (so
    ``a-1.obj`` given by name keeps ``a-1``).
    """
    stems = [stem for _, stem in files]
    for rule in ("folder", "suffix"):
        groups: dict[str, list[int]] = {}
        for k, stem in enumerate(stems):
            groups.setdefault(stem.casefold(), []).append(k)
        for idx in groups.values():
            if len(idx) < 2:
                continue
            if rule == "folder":
                base = os.path.commonpath([os.path.dirname(os.path.abspath(files[k][0]))
                                           for k in idx])
                for k in idx:  # a longer path only: a file never leaves its folder
                    longer = _common_stem(files[k][0], base)
                    if len(Path(longer).parts) > len(Path(stems[k]).parts):
                        stems[k] = longer
            else:
                for k in idx[1:]:
                    stems[k] = stems[k] + Path(files[k][0]).suffix.lower()
    used: set[str] = set()
    final = []
    for (path, _), stem in zip(files, stems, strict=True):
        name, n = stem, 0
        while name.casefold() in used:
            n += 1
            name = f"{stem}-{n}"
        used.add(name.casefold())
        final.append((path, name))
    return final


def refuse_overlap(inputs: Iterable[str | os.PathLike], outdir: str | os.PathLike,
                   planned: list[tuple[str, str]]) -> None:
    """Refuse an output folder inside (or equal to) a folder, or the literal folder
    of a glob, that the batch reads, and an output path that is one of the inputs.

    Raises:
        ObjFileError: OUTPUT_IS_INPUT, a usage error (exit 2).
    """
    trees = []
    for item in inputs:
        s = str(item)
        if os.path.isdir(s):
            trees.append(s)
        elif any(ch in s for ch in _MAGIC) and "**" in s:
            trees.append(str(_glob_base(s)))
    refuse_overwrite_of_input(outdir, trees)
    for path, out_path in planned:
        if os.path.lexists(out_path) and same_file(path, out_path):
            raise make_error(Code.OUTPUT_IS_INPUT,
                             f"the output {out_path} is the input {path}; choose another "
                             f"output folder (or, for upgrade, --in-place, which keeps "
                             f"a backup)", Location(str(out_path)), cls=ObjFileError)


def sweep_temporaries(out_path: str) -> None:
    """Remove what a killed run left of ``out_path``: hidden ``.NAME.wfb-*`` files, and
    the temporaries of those (``..NAME.wfb-*.wfb-*``: a job that writes its temporary
    output through an atomic write of its own), whose owning process is gone; the live
    temporary of a batch running beside this one stays (see
    :func:`wfbridge.atomic.sweep_stale`)."""
    sweep_stale(out_path)


_MTLLIB = re.compile(rb"(?m)^[ \t]*mtllib[ \t]+([^\r\n#]*)")
_MAPS = re.compile(rb"(?m)^[ \t]*(?:map_\w+|bump|disp|decal|refl)[ \t]+([^\r\n#]*)")


def _names(data: bytes, pattern: re.Pattern[bytes], last_only: bool) -> list[str]:
    names: list[str] = []
    for m in pattern.finditer(data):
        words = m.group(1).decode("utf-8", "surrogateescape").split()
        names.extend(words[-1:] if last_only else words)
    return names


class _Copier:
    """Copies the files one output names, beside it, within the rules: resolved (after
    links) inside ``root``; never a file named like an input or an output of the run
    (its suffix is in ``reserved``), nor the file's own input or output."""

    def __init__(self, in_path: str, out_path: str, root: str | None,
                 reserved: Iterable[str]):
        self.in_path, self.out_path = in_path, out_path
        self.root = os.path.realpath(root if root is not None
                                     else os.path.dirname(os.path.abspath(in_path)))
        self.reserved = {r.lower() for r in reserved}
        self.warnings: list[str] = []

    def refused(self, name: str, src: Path, dst: Path, library: bool) -> str | None:
        """Why ``src`` is not copied to ``dst`` (None: it may be)."""
        suffix = Path(name).suffix.lower()
        if suffix in self.reserved or same_file(src, self.in_path) or same_file(
                dst, self.out_path):
            return (f"{name} is named like an input or an output of the run; not "
                    f"copied (it would replace one)")
        if library and suffix != ".mtl":
            return f"the material library {name} is not an .mtl file; not copied"
        if not src.is_file():
            return f"{src} (named by the file) does not exist; not copied"
        real = os.path.realpath(src)
        if os.path.commonpath([real, self.root]) != self.root:
            return (f"{name} resolves to {real}, outside the input's root {self.root}; "
                    f"not copied")
        if library:
            limits = DEFAULT_LIMITS
            if os.path.getsize(src) > limits.max_file_bytes:
                return (f"the material library {name} has more than "
                        f"{limits.max_file_bytes} bytes (Limits.max_file_bytes); not copied")
            with open(src, "rb") as fh:
                found = not_text(fh.read(limits.text_sniff_bytes), limits)
            if found is not None:
                return f"the material library {name} is not text ({found[1]}); not copied"
        return None

    def copy(self, name: str, src: Path, dst: Path, library: bool = False) -> bool:
        why = self.refused(name, src, dst, library)
        if why is not None:
            self.warnings.append(why)
            return False
        if dst.exists() and same_file(src, dst):
            return True
        dst.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(dst) as tmp:
            shutil.copyfile(src, tmp)
        return True


def _relative(name: str, warnings: list[str]) -> bool:
    if os.path.isabs(name):
        return False  # an absolute name still resolves from the output
    if ".." in Path(name).parts:
        warnings.append(f"{name} leaves its folder; not copied beside the output")
        return False
    return True


def copy_materials(in_path: str, out_path: str, root: str | None = None,
                   reserved: Iterable[str] = ()) -> tuple[list[str], list[str]]:
    """Copy the ``.mtl`` files an OBJ output names (``mtllib``, resolved beside the
    input), and the texture maps each ``.mtl`` names, to the same relative names
    beside the output.

    Nothing is copied from outside ``root`` (the input's root, after links; default:
    the input's folder), a material library must be a text ``.mtl``, and a name with
    a suffix in ``reserved`` (the run's input and output suffixes), the input itself
    or the output itself is never copied (it would replace an input or a finished
    output).

    Returns:
        (copied file names, warnings for names that were not copied).
    """
    copied: list[str] = []
    copier = _Copier(in_path, out_path, root, reserved)
    warnings = copier.warnings
    src_dir, dst_dir = Path(in_path).parent, Path(out_path).parent
    with open(out_path, "rb") as fh:
        libs = _names(fh.read(), _MTLLIB, last_only=False)
    for lib in dict.fromkeys(libs):
        if not _relative(lib, warnings) or not copier.copy(lib, src_dir / lib,
                                                           dst_dir / lib, library=True):
            continue
        copied.append(lib)
        data = (src_dir / lib).read_bytes()
        lib_dir = Path(lib).parent
        for tex in dict.fromkeys(_names(data, _MAPS, last_only=True)):
            rel = str(lib_dir / tex)
            if _relative(rel, warnings) and copier.copy(rel, src_dir / rel, dst_dir / rel):
                copied.append(rel)
    return copied, warnings


def input_roots(inputs: Iterable[str | os.PathLike]) -> list[tuple[str, bool]]:
    """The root of each input, as (absolute folder, whether it is a tree): a folder
    input and the literal folder of a glob are trees (what is found in them must
    resolve inside them), a file given by name has its folder (for the files it
    names)."""
    roots: dict[str, bool] = {}
    for item in inputs:
        s = str(item)
        if os.path.isdir(s):
            roots[os.path.abspath(s)] = True
        elif any(ch in s for ch in _MAGIC):
            roots[os.path.abspath(_glob_base(s))] = True
        else:
            roots.setdefault(os.path.dirname(os.path.abspath(s)), False)
    return sorted(roots.items())


def root_of(in_path: str, roots: Iterable[tuple[str, bool]] | None) -> tuple[str, bool]:
    """The root (see :func:`input_roots`) an input file was found under: the deepest
    tree that holds it by name, else its own folder."""
    path = os.path.abspath(in_path)
    best: tuple[str, bool] | None = None
    for root, tree in roots or ():
        if tree and os.path.commonpath([path, root]) == root and (
                best is None or len(root) > len(best[0])):
            best = (root, True)
    return best or (os.path.dirname(path), False)


def check_inside_root(in_path: str, root: str) -> None:
    """Refuse a file found in an input folder that resolves (after links) outside it.

    Raises:
        ObjFileError: INPUT_OUTSIDE_ROOT.
    """
    real, top = os.path.realpath(in_path), os.path.realpath(root)
    if os.path.commonpath([real, top]) != top:
        raise make_error(Code.INPUT_OUTSIDE_ROOT,
                         f"{in_path} resolves to {real}, outside the input folder {root}; "
                         f"not read (name it on the command line to read it)",
                         Location(str(in_path), 0, 0), cls=ObjFileError)
