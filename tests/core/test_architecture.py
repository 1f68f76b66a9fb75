"""The structure of the package, checked on its source (docs/architecture.md).

An AST walk over every module of ``wfbridge/`` and ``converters/`` (installed as
``wfbridge.converters``), with every import, also those inside functions and under
``TYPE_CHECKING``: the import graph has no cycle, no module imports a higher
layer, no private name crosses from one package into another, no module only
re-exports names that live elsewhere, and no source file or function outgrows
the sizes docs/architecture.md sets (for the C extension: no unit over 1,000
lines, and setup.py builds every unit into the one module).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Bottom to top; a module may import its own layer and those below it.
# The first pattern that matches a module name gives its layer.
LAYERS: list[tuple[str, list[str]]] = [
    ("foundation", [r"wfbridge\._typing", r"wfbridge\.diagnostics", r"wfbridge\.tolerance",
                    r"wfbridge\.limits", r"wfbridge\.keywords", r"wfbridge\.atomic",
                    r"wfbridge\.native", r"wfbridge\._fastobj", r"wfbridge\.gcpause"]),
    ("geometry", [r"wfbridge\.geometry(\..*)?"]),
    ("freeform", [r"wfbridge\.freeform(\..*)?"]),
    ("lexer", [r"wfbridge\.lexer"]),
    ("model", [r"wfbridge\.model(\..*)?"]),
    ("audit", [r"wfbridge\.audit(\..*)?"]),
    ("reader", [r"wfbridge\.reader(\..*)?"]),
    ("passes", [r"wfbridge\.upgrade", r"wfbridge\.writer"]),
    ("api", [r"wfbridge", r"wfbridge\.mtl"]),
    # converters/, by the job a user comes for (docs/architecture.md): what every job
    # shares (the engine boundary, the OCP names, MTL colours) at the bottom
    ("engines", [r"wfbridge\.converters(\..*)?"]),
    ("cad export", [r"wfbridge\.converters\.cadexport(\..*)?"]),
    ("cad import", [r"wfbridge\.converters\.cadimport(\..*)?"]),
    ("meshes", [r"wfbridge\.converters\.mesh(\..*)?"]),
    ("pictures", [r"wfbridge\.converters\.pictures(\..*)?"]),
    ("jobs", [r"wfbridge\.converters\.jobs"]),
    ("runner", [r"wfbridge\.converters\.batch(\..*)?"]),
    ("cli", [r"wfbridge\.cli(\..*)?", r"wfbridge\.__main__"]),
]
# a module in several layers takes the last (most specific): batch is the runner
LAYER_ORDER = [name for name, _ in LAYERS]
MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 100
MAX_C_UNIT_LINES = 1000  # a .c or .h file of a native extension


def layer_of(module: str) -> int:
    best = None
    for rank, (_, patterns) in enumerate(LAYERS):
        if any(re.fullmatch(p, module) for p in patterns):
            best = rank  # the last (highest, most specific) match wins
    assert best is not None, f"{module} is in no layer of tests/core/test_architecture.py"
    return best


def source_files() -> dict[str, Path]:
    """Module name -> file, as installed (converters/ is wfbridge.converters)."""
    out: dict[str, Path] = {}
    for base, prefix in ((ROOT / "wfbridge", "wfbridge"), (ROOT / "converters",
                                                          "wfbridge.converters")):
        for path in sorted(base.rglob("*.py")):
            rel = path.relative_to(base).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([prefix, *parts])] = path
    for path in sorted((ROOT / "wfbridge").glob("*.c")):  # native extension modules
        out.setdefault(native_module(path), path)  # of several units: the first, its init
    return out


def extensions() -> dict[str, tuple[list[str], list[str]]]:
    """Extension module -> (sources, depends), as setup.py lists them."""
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    out = {}
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id == "Extension"):
            kw = {k.arg: ast.literal_eval(k.value) for k in node.keywords
                  if k.arg in ("sources", "depends")}
            out[ast.literal_eval(node.args[0])] = (list(kw.get("sources", [])),
                                                  list(kw.get("depends", [])))
    return out


def native_module(path: Path) -> str:
    """The module a C file of wfbridge/ is compiled into: the Extension of setup.py
    that lists it (every unit of the fast path is wfbridge._fastobj), else, as a
    module of one file, wfbridge.<stem>."""
    rel = path.relative_to(ROOT).as_posix()
    for module, (sources, _depends) in extensions().items():
        if rel in sources:
            return module
    return f"wfbridge.{path.stem}"


def c_units() -> list[Path]:
    """Every C source and header under wfbridge/."""
    return sorted(p for ext in ("*.c", "*.h") for p in (ROOT / "wfbridge").rglob(ext))


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def imports_of(module: str, path: Path, modules: dict[str, Path]
               ) -> list[tuple[str, list[str], int]]:
    """(imported module, names taken from it, line) for every import in the file."""
    if path.suffix != ".py":
        return []
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = module if _is_package(path) else module.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append((alias.name, [], node.lineno))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [a.name for a in node.names]
            # "from pkg import sub" imports the submodule pkg.sub
            subs = [n for n in names if f"{target}.{n}" in modules]
            for n in subs:
                found.append((f"{target}.{n}", [], node.lineno))
            rest = [n for n in names if n not in subs]
            if rest or not subs:
                found.append((target, rest, node.lineno))
    return found


def graph() -> tuple[dict[str, set[str]], list[tuple[str, str, list[str], int]]]:
    modules = source_files()
    edges: dict[str, set[str]] = {m: set() for m in modules}
    details = []
    for module, path in modules.items():
        for target, names, line in imports_of(module, path, modules):
            if target in modules and target != module:
                edges[module].add(target)
                details.append((module, target, names, line))
    return edges, details


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_every_module_has_a_layer():
    for module in source_files():
        layer_of(module)


def test_no_import_cycles():
    edges, _ = graph()
    found = cycles(edges)
    assert not found, "import cycles (imports inside functions count too):\n" + "\n".join(
        " <-> ".join(c) for c in found)


def test_no_import_from_a_higher_layer():
    _, details = graph()
    bad = [f"{ROOT / source_files()[m]}:{line}: {m} ({LAYER_ORDER[layer_of(m)]}) imports "
           f"{t} ({LAYER_ORDER[layer_of(t)]})"
           for m, t, _, line in details if layer_of(t) > layer_of(m)]
    assert not bad, "\n".join(bad)


def _may_share_private(module: str, target: str) -> bool:
    """A private name is shared only inside one split package (``wfbridge.model.*``,
    ``wfbridge.converters.cadexport.brep.*``), or by a package with its own submodules; never
    between the top-level modules of ``wfbridge`` or of ``wfbridge.converters``."""
    if target.startswith(module + "."):
        return True
    package = module.rpartition(".")[0]
    if package in ("wfbridge", "wfbridge.converters", ""):
        return False
    return target == package or target.startswith(package + ".")


def test_no_private_names_across_modules():
    _, details = graph()
    bad = []
    for module, target, names, line in details:
        private = [n for n in names if n.startswith("_") and not n.startswith("__")]
        if private and not _may_share_private(module, target):
            bad.append(f"{source_files()[module]}:{line}: {module} imports {private} "
                       f"from {target}")
    assert not bad, "\n".join(bad)


def test_no_private_attributes_of_other_modules():
    """``from . import brep as _brep`` then ``_brep._explore(...)`` is a private name
    crossing modules too."""
    modules = source_files()
    bad = []
    for module, path in modules.items():
        if path.suffix != ".py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        aliases: dict[str, str] = {}
        for target, _names, _line in imports_of(module, path, modules):
            if target in modules:
                aliases[target.rpartition(".")[2]] = target
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom | ast.Import):
                for a in node.names:
                    if a.asname:
                        full = next((t for t in aliases.values() if t.endswith("." + a.name)),
                                    None)
                        if full:
                            aliases[a.asname] = full
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__")
                    and not _may_share_private(module, aliases[node.value.id])):
                bad.append(f"{path}:{node.lineno}: {module} uses "
                           f"{aliases[node.value.id]}.{node.attr}")
    assert not bad, "\n".join(bad)


def test_the_graph_sees_imports_inside_functions(tmp_path):
    """The walk must count an import inside a function as an edge (else the cycle test
    could not fail on the cycles issue 9 removed)."""
    pkg = tmp_path / "m.py"
    pkg.write_text("def f():\n    from .other import x\n")
    found = imports_of("wfbridge.m", pkg, {"wfbridge.m": pkg, "wfbridge.other": pkg})
    assert ("wfbridge.other", ["x"], 2) in found
    assert cycles({"a": {"b"}, "b": {"a"}}) == [["a", "b"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize("module", sorted(m for m, p in source_files().items()
                                          if p.suffix == ".py"))
def test_sizes(module):
    path = source_files()[module]
    text = path.read_text(encoding="utf-8")
    n = text.count("\n")
    assert n <= MAX_FILE_LINES, f"{path}: {n} lines (at most {MAX_FILE_LINES})"
    long = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            length = (node.end_lineno or node.lineno) - node.lineno + 1
            if length > MAX_FUNCTION_LINES:
                long.append(f"{path}:{node.lineno}: {node.name} has {length} lines")
    assert not long, "\n".join(long)


@pytest.mark.parametrize("unit", [str(p.relative_to(ROOT)) for p in c_units()])
def test_c_unit_sizes(unit):
    n = (ROOT / unit).read_text(encoding="utf-8").count("\n")
    assert n <= MAX_C_UNIT_LINES, f"{unit}: {n} lines (at most {MAX_C_UNIT_LINES})"


def test_setup_builds_every_c_unit():
    """setup.py compiles every .c under wfbridge/ and lists every header in depends
    (a changed header rebuilds the units; the sdist carries it)."""
    units = {p.relative_to(ROOT).as_posix() for p in c_units()}
    sources = {f for s, _ in extensions().values() for f in s}
    depends = {f for _, d in extensions().values() for f in d}
    assert sources == {u for u in units if u.endswith(".c")}, "setup.py sources="
    assert depends == {u for u in units if u.endswith(".h")}, "setup.py depends="


def test_the_fast_path_is_one_module():
    units = sorted((ROOT / "wfbridge").glob("_fastobj*.c"))
    assert len(units) > 1
    assert {native_module(p) for p in units} == {"wfbridge._fastobj"}
    assert source_files()["wfbridge._fastobj"] == ROOT / "wfbridge" / "_fastobj.c"
    assert not any(m.startswith("wfbridge._fastobj_") for m in source_files())


def test_no_tolerance_literals_outside_tolerance_and_limits():
    """Every tolerance is a named field of Tolerance (or Limits): no float literal
    below 1e-5 anywhere else in the package."""
    bad = []
    for module, path in source_files().items():
        if path.suffix != ".py" or path.name in ("tolerance.py", "limits.py"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Constant) and isinstance(node.value, float)
                    and 0 < abs(node.value) < 1e-5):
                bad.append(f"{path}:{node.lineno}: {node.value!r} in {module}")
    assert not bad, "name these in wfbridge/tolerance.py:\n" + "\n".join(bad)


#: the packages of converters/, one per job a user comes for (docs/architecture.md)
JOB_PACKAGES = {"cadexport", "cadimport", "mesh", "pictures", "batch"}
#: the modules at the top of converters/: only what every job shares
SHARED_MODULES = {"__init__", "jobs", "mtl", "engine", "ocp"}


def test_converters_are_grouped_by_job():
    top = ROOT / "converters"
    packages = {p.name for p in top.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    modules = {p.stem for p in top.glob("*.py")}
    assert packages == JOB_PACKAGES, f"converters/ packages: {sorted(packages)}"
    assert modules <= SHARED_MODULES, (f"loose modules in converters/ (put them in the "
                                       f"package of their job): {sorted(modules - SHARED_MODULES)}")


#: the one module that imports OCP: the table of OCP names every job shares
OCP_TABLE = "wfbridge.converters.ocp"


def _is_ocp(name: str) -> bool:
    return name.split(".")[0] == "OCP"


_OCP_MODULE = re.compile(r"OCP(\.\w+)*\.?")
#: functions that import the module named by their first argument
_IMPORTERS = {"import_module", "__import__", "require", "find_spec"}


def _imports_by_name(node: ast.AST, parents: dict[int, ast.AST]) -> bool:
    """A string (or the start of an f-string) naming an OCP module, given to an
    importing function or listed in a tuple, list or set (a preload list)."""
    if isinstance(node, ast.JoinedStr):
        first = node.values[0] if node.values else None
        text = first.value if isinstance(first, ast.Constant) else ""
    elif isinstance(node, ast.Constant) and isinstance(node.value, str):
        text = node.value
    else:
        return False
    if not isinstance(text, str) or not _OCP_MODULE.fullmatch(text):
        return False
    parent = parents.get(id(node))
    if isinstance(parent, ast.Call) and parent.args and parent.args[0] is node:
        fn = parent.func
        return (fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", "")) \
            in _IMPORTERS
    return isinstance(parent, ast.Tuple | ast.List | ast.Set)


def ocp_imports(path: Path) -> list[int]:
    """The lines where a file imports OCP, at any depth (inside functions too):
    ``import OCP...``, ``from OCP... import``, and an OCP module named by a string
    (``"OCP.gp"``, ``f"OCP.{name}"``) given to ``importlib.import_module``,
    ``__import__``, ``require`` or ``find_spec``, or listed for a preload."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    parents = {id(c): n for n in ast.walk(tree) for c in ast.iter_child_nodes(n)}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            hit = any(_is_ocp(a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            hit = node.level == 0 and _is_ocp(node.module or "")
        else:
            hit = _imports_by_name(node, parents)
        if hit:
            found.append(node.lineno)
    return sorted(found)


def test_only_the_ocp_table_imports_ocp():
    """Every OCP name of converters/ comes from ``wfbridge.converters.ocp.ocp()``."""
    files = {m: p for m, p in source_files().items()
             if p.suffix == ".py" and m.startswith("wfbridge.converters")}
    bad = [f"{path}:{line}: {module} imports OCP (take the name from "
           f"wfbridge.converters.ocp.ocp(), adding it to the table there)"
           for module, path in files.items() if module != OCP_TABLE
           for line in ocp_imports(path)]
    assert not bad, "\n".join(bad)
    assert ocp_imports(files[OCP_TABLE])


def test_the_ocp_check_sees_every_kind_of_import(tmp_path):
    path = tmp_path / "m.py"
    path.write_text("import importlib\nimport OCP.gp\n\n\ndef f():\n"
                    "    from OCP.TopoDS import TopoDS\n    import OCP\n"
                    "    importlib.import_module(f'OCP.{1}')\n    __import__('OCP.Geom')\n"
                    "    PRELOAD = ('numpy', 'OCP.XCAFDoc')\n"
                    "    from .OCP import x\n    import OCPx\n"
                    "    require('OCP', 'cad')\n"
                    "    return 'made with OCP', f'{x}OCP', ('OCPx.y',), f'the {x} OCP.', "
                    "t.startswith('OCP')\n")
    assert ocp_imports(path) == [2, 6, 7, 8, 9, 10, 13]


def ocp_names_used(path: Path) -> dict[str, int]:
    """The names a module takes from the table (``k = ocp()`` then ``k.Name``, or
    ``ocp().Name``; ``occ`` is the old name of ``ocp``) -> the first line."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))

    def is_table(node: ast.AST) -> bool:
        return (isinstance(node, ast.Call) and not node.args and isinstance(node.func, ast.Name)
                and node.func.id in ("ocp", "occ"))

    out: dict[str, int] = {}
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.Module | ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        bound = {t.id for n in ast.walk(fn) if isinstance(n, ast.Assign) and is_table(n.value)
                 for t in n.targets if isinstance(t, ast.Name)}
        for n in ast.walk(fn):
            if isinstance(n, ast.Attribute) and (is_table(n.value) or (
                    isinstance(n.value, ast.Name) and n.value.id in bound)):
                out.setdefault(n.attr, n.lineno)
    return out


def test_every_ocp_name_used_is_in_the_table():
    """A name missing from the table would fail only when its code runs."""
    modules = source_files()
    table = {a.asname or a.name
             for n in ast.walk(ast.parse(modules[OCP_TABLE].read_text(encoding="utf-8")))
             if isinstance(n, ast.ImportFrom) and _is_ocp(n.module or "") for a in n.names}
    used: dict[str, str] = {}
    for module, path in modules.items():
        if path.suffix == ".py" and module.startswith("wfbridge.converters"):
            for name, line in ocp_names_used(path).items():
                used.setdefault(name, f"{path}:{line}")
    missing = [f"{where}: {name}" for name, where in sorted(used.items()) if name not in table]
    assert not missing, "not in converters/ocp.py:\n" + "\n".join(missing)
    assert not table - set(used), f"unused names in converters/ocp.py: {sorted(table - set(used))}"


# --------------------------------------------------------------------------- re-exports


def _imported_names(tree: ast.Module) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
    return names


def _only_reexports(stmt: ast.stmt, imported: set[str]) -> bool:
    """An import, ``__all__ = ...``, ``sys.modules[...] = ...``, an alias (a name bound
    to an expression of imported names and constants only), or an ``if`` / ``try``
    made of those."""
    if isinstance(stmt, (ast.Import, ast.ImportFrom)):
        return True
    if isinstance(stmt, (ast.If, ast.Try)):
        blocks = [stmt.body, stmt.orelse] + (
            [h.body for h in stmt.handlers] + [stmt.finalbody] if isinstance(stmt, ast.Try)
            else [])
        return all(_only_reexports(s, imported) for block in blocks for s in block)
    if isinstance(stmt, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
        targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
        if all(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            return True
        if all(isinstance(t, ast.Subscript) and ast.unparse(t.value) == "sys.modules"
               for t in targets):
            return True
        if stmt.value is not None and all(isinstance(t, ast.Name) for t in targets):
            used = {n.id for n in ast.walk(stmt.value) if isinstance(n, ast.Name)}
            return bool(used) and used <= imported and not any(
                isinstance(n, ast.Lambda) for n in ast.walk(stmt.value))
    return False


def reexport_modules(modules: dict[str, Path] | None = None) -> list[str]:
    """The modules of wfbridge/ and converters/ that are pure re-exports.

    The body of a module is what follows its docstring and ``from __future__``
    imports. A module is a pure re-export when its body is not empty, every statement
    of it only re-exports (:func:`_only_reexports`: imports, ``__all__``,
    ``sys.modules`` tricks, aliases of imported names) and it imports from wfbridge
    itself (a relative import or ``wfbridge.``): it gives a name of this project a
    second home. A module that gathers an engine's names only (OCP's, say) gives no
    name of this project a second home.

    A package ``__init__.py`` is the package's public face: it is excepted when it
    defines something (a statement that does not only re-export) or carries a
    docstring that documents the package's API; one that does neither is flagged.
    """
    found = []
    for module, path in (modules or source_files()).items():
        if path.suffix != ".py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        body = list(tree.body)
        docstring = ast.get_docstring(tree)
        if docstring is not None:
            body = body[1:]
        body = [s for s in body
                if not (isinstance(s, ast.ImportFrom) and s.module == "__future__")]
        imported = _imported_names(tree)
        if not body or not all(_only_reexports(s, imported) for s in body):
            continue
        own = any(isinstance(n, ast.ImportFrom) and (n.level or (n.module or "").startswith(
            "wfbridge")) or isinstance(n, ast.Import) and any(
            a.name.startswith("wfbridge") for a in n.names) for n in ast.walk(tree))
        if not own:
            continue
        if _is_package(path) and docstring and docstring.strip():
            continue
        found.append(module)
    return sorted(found)


def test_no_module_is_a_pure_reexport():
    # issue 20: wfbridge.nurbs, wfbridge.fastpath and wfbridge.freeform.ops only
    # re-exported; every name has one home, and the public API is wfbridge/__init__.py
    assert reexport_modules() == []


def test_the_reexport_rule_finds_the_three_old_shapes(tmp_path):
    cases = {
        "nurbs.py": '"""Old home."""\nfrom __future__ import annotations\n\n'
                    'from .freeform.nurbs import NurbsCurve\n\n__all__ = ["NurbsCurve"]\n',
        "fastpath.py": '"""Old name."""\nimport sys\n\nfrom .reader import scan\n\n'
                       'sys.modules[__name__] = scan\n',
        "ops.py": "from functools import partial\n\nfrom ..limits import DEFAULT_LIMITS\n"
                  "from ..diagnostics import make_error, FreeformError\n"
                  "GATHER_BUDGET = DEFAULT_LIMITS.gather_budget\n"
                  "fail = partial(make_error, cls=FreeformError)\n",
        "bare/__init__.py": "from .api import read\n",
        # not re-exports: code of its own, an engine's names, a documented package
        "code.py": "from .x import y\n\n\ndef f():\n    return y\n",
        "_ocp.py": '"""OCP names."""\nfrom OCP.gp import gp_Pnt\n',
        "api/__init__.py": '"""The API: read(path)."""\nfrom .core import read\n',
        "empty.py": '"""Nothing yet."""\n',
    }
    modules = {}
    for rel, text in cases.items():
        path = tmp_path / rel
        path.parent.mkdir(exist_ok=True)
        path.write_text(text)
        modules["pkg." + rel.removesuffix(".py").removesuffix("/__init__")] = path
    assert reexport_modules(modules) == ["pkg.bare", "pkg.fastpath", "pkg.nurbs", "pkg.ops"]
