"""The package layout (docs/architecture.md): layers import downward only, no module uses
another module's private names, the moved modules' old paths are deprecation shims, and the
light commands stay light.

The import scan walks every module's whole AST, so function-local imports count as much as
top-level ones; a function-local import is only for a heavy dependency (the one pattern of
docs/architecture.md, checked below).
"""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import pytest

import jacketctl
from jacketctl._moved import MOVED, new_path

SRC = Path(jacketctl.__file__).resolve().parent

#: layer -> rank. A module may import modules of its own layer and of any layer of lower rank;
#: layers of equal rank are independent of each other (model / analysis, simulation /
#: synthesis). The root package (jacketctl/__init__, lazy) may be imported by every layer, for
#: ``__version__`` only. Kept in step with the table of docs/architecture.md (tested below).
LAYERS = {
    "io": 0,
    "model": 1,
    "analysis": 1,
    "simulation": 2,
    "synthesis": 2,
    "controllers": 3,
    "studies": 4,
    "cli": 5,
}
#: top-level modules -> their layer (everything else lives in a layer's folder).
TOP_LEVEL = {"__main__": "cli", "_moved": "root"}


@dataclass(frozen=True)
class Violation:
    module: str
    line: int
    what: str

    def __str__(self) -> str:
        return f"{self.module}:{self.line}: {self.what}"


def _modules(root: Path) -> dict[str, Path]:
    """{dotted module name: file} of the package in folder ``root``."""
    out = {}
    for f in sorted(root.rglob("*.py")):
        parts = [root.name, *f.relative_to(root).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def layer_of(module: str) -> str | None:
    """The layer of dotted module name ``module`` (None: not a module of any layer)."""
    parts = module.split(".")
    if len(parts) == 1:
        return "root"
    if parts[1] in LAYERS:
        return parts[1]
    return TOP_LEVEL.get(parts[1]) if len(parts) == 2 else None


def _imports(module: str, file: Path, modules: dict[str, Path]):
    """Yield (line, target module, imported name or None, local alias) of every import of the
    package's own modules in ``file`` (any scope; relative imports resolved)."""
    pkg = module if file.name == "__init__.py" else module.rpartition(".")[0]
    top = module.split(".")[0]
    for node in ast.walk(ast.parse(file.read_text(), str(file))):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == top:
                    yield node.lineno, a.name, None, a.asname or a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != top:
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                if sub in modules:  # a module imported by name: the target is that module
                    yield node.lineno, sub, None, a.asname or a.name
                else:
                    yield node.lineno, target, a.name, a.asname or a.name


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def scan(root: Path) -> list[Violation]:
    """Every layering and private-name violation in the package folder ``root``."""
    modules = _modules(root)
    found: list[Violation] = []
    for module, file in modules.items():
        src = layer_of(module)
        if src is None:
            found.append(Violation(module, 0, "module outside every layer"))
            continue
        module_aliases = set()
        for line, target, name, alias in _imports(module, file, modules):
            if name is None:
                module_aliases.add(alias)
            if target not in modules:
                found.append(Violation(module, line, f"imports unknown module {target} (an old "
                                                     "path? use the new one)"))
                continue
            dst = layer_of(target)
            # layering
            if dst == "root":
                ok = (target == root.name and name == "__version__") or module == root.name
                if not ok:
                    found.append(Violation(module, line, f"imports {target}.{name or ''} from "
                                                         "the root package (only __version__)"))
            elif dst != src and not (src != "root" and LAYERS[dst] < LAYERS[src]):
                found.append(Violation(module, line, f"layer {src} imports {target} (layer "
                                                     f"{dst}): imports run downward only"))
            # private modules: only from their own package folder
            t_pkg, _, t_last = target.rpartition(".")
            if _private(t_last) and t_pkg != (module if file.name == "__init__.py"
                                              else module.rpartition(".")[0]):
                found.append(Violation(module, line, f"imports private module {target} from "
                                                     "outside its package folder"))
            # private names of another module
            if name is not None and _private(name) and target != module:
                found.append(Violation(module, line, f"imports private name {name} of "
                                                     f"{target}"))
        for node in ast.walk(ast.parse(file.read_text(), str(file))):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in module_aliases and _private(node.attr)):
                found.append(Violation(module, node.lineno, f"uses private name "
                                                            f"{node.value.id}.{node.attr}"))
    return found


def test_layers_import_downward_only_and_no_private_names_cross_modules():
    bad = scan(SRC)
    assert not bad, "\n".join(map(str, bad))


def _plant(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "jacketctl"
    for rel, text in {"__init__.py": "", "cli/__init__.py": "", "model/__init__.py": "",
                      "model/platform.py": "", "io/__init__.py": "", "io/jsonsafe.py": "",
                      "studies/__init__.py": "", "studies/sweep.py": "def run_sweep(): pass\n",
                      "simulation/__init__.py": "", "simulation/kernel.py": "_kernel = 1\n",
                      "synthesis/__init__.py": "", "synthesis/_bisect.py": "",
                      **files}.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


def test_scan_sees_planted_violations(tmp_path):
    root = _plant(tmp_path, {
        # an upward import inside a function (model -> studies)
        "model/platform.py": "def f():\n    from ..studies.sweep import run_sweep\n",
        # a private name of another module, and a private module of another package
        "studies/sweep.py": ("from ..simulation import kernel as sim\n"
                             "from ..synthesis._bisect import x\n"
                             "def run_sweep():\n    return sim._kernel\n"),
        # an old (moved) path, an absolute import
        "cli/__init__.py": "def main():\n    import jacketctl.simulate\n",
        # independent layers of equal rank
        "simulation/kernel.py": "from ..synthesis import _bisect\n",
        # the cli folder is the top layer: nothing below imports it, and its command
        # modules share public names only
        "io/jsonsafe.py": "def f():\n    from ..cli.args import UserError\n",
        "cli/args.py": "_helper = 1\n",
        "cli/model.py": "from .args import _helper\n",
    })
    got = {(v.module, v.what.split()[0]) for v in scan(root)}
    assert ("jacketctl.model.platform", "layer") in got
    assert ("jacketctl.studies.sweep", "uses") in got  # sim._kernel
    assert ("jacketctl.studies.sweep", "imports") in got  # _bisect from studies
    assert ("jacketctl.cli", "imports") in got  # unknown module jacketctl.simulate
    assert ("jacketctl.simulation.kernel", "layer") in got  # simulation -> synthesis
    assert ("jacketctl.io.jsonsafe", "layer") in got  # io -> cli
    assert ("jacketctl.cli.model", "imports") in got  # _helper of cli.args
    assert len([v for v in scan(root) if v.module == "jacketctl.studies.sweep"]) == 2
    # the same tree with the downward imports only is clean
    clean = _plant(tmp_path / "ok", {
        "studies/sweep.py": ("from ..model import platform\nfrom ..io.jsonsafe import x\n"
                             "def run_sweep():\n    from .. import __version__\n"),
        "model/platform.py": "def f():\n    from ..io import jsonsafe\n",
        "cli/args.py": "helper = 1\n",
        "cli/model.py": "from .args import helper\nfrom ..studies import sweep\n",
    })
    assert scan(clean) == []


def test_every_module_has_a_layer_and_the_docs_list_the_layers():
    assert all(layer_of(m) is not None for m in _modules(SRC))
    doc = (Path(__file__).resolve().parents[1] / "docs" / "architecture.md").read_text()
    table = dict(re.findall(r"^\| `(\w+)/?` \| (\d) \|", doc, re.M))
    assert {k: int(v) for k, v in table.items()} == LAYERS
    moved = dict(re.findall(r"^\| `jacketctl\.(\w+)` \| `jacketctl\.([\w.]+)` \|", doc, re.M))
    assert moved == MOVED


# ------------------------------------------------------------------ deprecation shims
@pytest.fixture
def fresh_old_path(request):
    """Forget an old path's shim (and the package attribute the import binds) afterwards."""
    names: list[str] = []
    yield names.append
    for old in names:
        sys.modules.pop(old, None)
        short = old.removeprefix("jacketctl.")
        if isinstance(jacketctl.__dict__.get(short), type(sys)):
            delattr(jacketctl, short)


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_path_is_a_deprecation_shim(old, fresh_old_path):
    full = f"jacketctl.{old}"
    new = importlib.import_module(new_path(full))
    sys.modules.pop(full, None)
    fresh_old_path(full)
    with pytest.warns(DeprecationWarning) as rec:
        mod = importlib.import_module(full)
    assert mod is new
    msg = str(rec[0].message)
    assert msg.startswith(f"{full} is deprecated") and f"import {new.__name__} instead" in msg
    for name in getattr(new, "__all__", ()):
        assert getattr(mod, name) is getattr(new, name)


def test_old_from_imports_of_the_readme_still_work(fresh_old_path):
    for full in ("jacketctl.sweep", "jacketctl.delay"):
        sys.modules.pop(full, None)
        fresh_old_path(full)
    with pytest.warns(DeprecationWarning, match=r"import jacketctl\.studies\.sweep instead") as r:
        from jacketctl.sweep import run_sweep
    from jacketctl.studies.sweep import run_sweep as new

    assert run_sweep is new
    assert r[0].filename == __file__  # the warning names the importing code
    with pytest.warns(DeprecationWarning, match=r"jacketctl\.analysis\.margin"):
        from jacketctl import delay
    assert delay.delay_margin is jacketctl.delay_margin
    # the lazy API's names are not shims: the function, no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        from jacketctl import simulate
    assert callable(simulate) and simulate.__module__ == "jacketctl.simulation.kernel"


def test_unknown_submodules_still_fail():
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("jacketctl.no_such_module")


# ------------------------------------------------------------------ light commands
@pytest.mark.parametrize("argv", [["--help"], ["model", "--json"], ["simulate", "--help"],
                                  ["margin", "--gain", "paper-sfc", "--json"]])
def test_light_commands_leave_heavy_dependencies_unloaded(argv):
    code = (
        "import runpy, sys\n"
        f"sys.argv = ['jacketctl', *{argv!r}]\n"
        "try:\n    runpy.run_module('jacketctl', run_name='__main__', alter_sys=True)\n"
        "except SystemExit as e:\n    code = e.code\n"
        "heavy = [m for m in ('numba', 'cvxpy', 'matplotlib', 'dask', 'distributed')"
        " if m in sys.modules]\n"
        "print('HEAVY=' + ','.join(heavy), 'EXIT=' + str(code))\n"
    )
    r = subprocess.run([sys.executable, "-W", "error:jacketctl:DeprecationWarning", "-c", code],
                       capture_output=True, text=True, check=True)
    last = r.stdout.strip().splitlines()[-1]
    assert last == "HEAVY= EXIT=0", (last, r.stderr[-2000:])


# ------------------------------------------------------------------ imports at the top
#: Third-party libraries imported only inside the function that needs them (docs/architecture.md,
#: "Heavy optional dependencies"): each costs >= 50 ms to import on top of numpy and
#: scipy.linalg (the light commands' own cost), or is optional (pandas). A name covers its
#: submodules (``matplotlib`` covers ``matplotlib.pyplot``).
HEAVY_LIBRARIES = frozenset({"numba", "cvxpy", "matplotlib", "dask", "distributed", "control",
                             "pandas", "scipy.optimize"})
#: Lean packages, imported for light work: the cli (``build_parser`` imports every command
#: module, for ``--help`` and the argument parsing) and the sweep package (its config loader,
#: the dask workers); their modules load at most numpy and what reading presets and configs
#: needs (tests/studies/test_sweep_package.py): for them these libraries are heavy too.
LEAN_HEAVY = HEAVY_LIBRARIES | {"scipy", "pyarrow", "joblib", "tqdm", "tomli_w", "threadpoolctl"}
#: The cli loads not even numpy at its top: ``jacketctl`` blocks SIGINT (the Ctrl-C policy of
#: jacketctl.io.quiet) before any library starts a thread, and numpy starts OpenBLAS's pool
#: when it loads; a thread started earlier could take a Ctrl-C meant for the watcher, and a
#: conic solver's own handler would then swallow it (tests/io/test_quiet.py).
LEAN_PACKAGES = {"jacketctl.cli": LEAN_HEAVY | {"numpy"}, "jacketctl.studies.sweep": LEAN_HEAVY}

def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_statements(tree: ast.AST):
    """Yield (import node, when) of every import statement: when is "import" (runs when the
    module is imported: module body, class bodies, try/if blocks), "call" (inside a function
    or lambda) or "never" (under ``if TYPE_CHECKING:``)."""
    def walk(nodes, when):
        for node in nodes:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                yield node, when
            elif isinstance(node, ast.If) and _is_type_checking(node.test):
                yield from walk(node.body, "never")
                yield from walk(node.orelse, when)
            else:
                inner = when
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                    inner = "call" if when == "import" else when
                yield from walk(ast.iter_child_nodes(node), inner)
    yield from walk([tree], "import")


def _targets(node: ast.Import | ast.ImportFrom, module: str, is_pkg: bool,
             modules: dict[str, Path]) -> list[str]:
    """The dotted modules an import statement loads (the package's relative ones resolved;
    ``from m import name`` gives ``m.name``: the submodule or, for a package's own module
    when ``name`` is not a module, ``m``)."""
    top = module.split(".")[0]
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        base = (module if is_pkg else module.rpartition(".")[0]).split(".")
        base = base[:len(base) - (node.level - 1)]
        mod = ".".join(base + ([node.module] if node.module else []))
    else:
        mod = node.module or ""
    own = mod.split(".")[0] == top
    return [f"{mod}.{a.name}" if not own or f"{mod}.{a.name}" in modules else mod
            for a in node.names]


def _lean(module: str) -> frozenset[str] | None:
    """The heavy libraries of the lean package holding ``module``; None outside them."""
    for p, libs in LEAN_PACKAGES.items():
        if module == p or module.startswith(p + "."):
            return frozenset(libs)
    return None


def _hits(names, libraries) -> set[str]:
    """The libraries of ``libraries`` that the dotted module names ``names`` load."""
    return {lib for lib in libraries for n in names if n == lib or n.startswith(lib + ".")}


@dataclass
class ImportGraph:
    modules: dict[str, Path]
    loads: dict[str, set[str]]  # module -> external modules its import loads (transitively)
    local: dict[str, list[tuple[int, str]]]  # module -> (line, target) of function-local imports
    top: dict[str, set[str]]  # module -> the package's modules imported at its top

    def libraries_for(self, module: str) -> frozenset[str]:
        """The libraries heavy for ``module`` (LEAN_HEAVY in a lean package)."""
        return _lean(module) or HEAVY_LIBRARIES

    def heavy(self, module: str, libraries=HEAVY_LIBRARIES) -> set[str]:
        """The heavy libraries that importing ``module`` loads."""
        return _hits(self.loads[module], libraries)


def import_graph(root: Path, pending=frozenset()) -> ImportGraph:
    """What importing each module of the package folder ``root`` loads (its top-level imports,
    transitively, parent packages included), and its function-local imports. The modules of
    ``pending`` count as hoisted: their function-local imports of light targets (by
    HEAVY_LIBRARIES) count as top-level ones."""
    modules = _modules(root)
    ext: dict[str, set[str]] = {}
    top: dict[str, set[str]] = {}
    local: dict[str, list[tuple[int, str]]] = {}
    for module, file in modules.items():
        parts = module.split(".")
        # importing a module runs its parent packages' __init__ first
        top[module] = {".".join(parts[:i]) for i in range(1, len(parts))}
        ext[module], local[module] = set(), []
        for node, when in _import_statements(ast.parse(file.read_text(), str(file))):
            for t in _targets(node, module, file.name == "__init__.py", modules):
                own = t.split(".")[0] == root.name
                if when == "call":
                    local[module].append((node.lineno, t))
                elif when == "import" and own:
                    tp = t.split(".")
                    top[module] |= {".".join(tp[:i]) for i in range(1, len(tp) + 1)} & set(modules)
                elif when == "import":
                    ext[module].add(t)
    def closure() -> dict[str, set[str]]:
        loads = {}
        for module in modules:
            seen, todo = {module}, [module]
            while todo:
                for dep in top[todo.pop()] - seen:
                    seen.add(dep)
                    todo.append(dep)
            loads[module] = set().union(*(ext[m] for m in seen))
        return loads

    loads = closure()
    if pending:  # hoisting light imports leaves the HEAVY_LIBRARIES of every module as they are
        for module in pending:
            for _, t in local[module]:
                if t.split(".")[0] != root.name:
                    if not _hits([t], HEAVY_LIBRARIES):
                        ext[module].add(t)
                elif t in modules and not _hits(loads[t], HEAVY_LIBRARIES):
                    tp = t.split(".")
                    top[module] |= {".".join(tp[:i]) for i in range(1, len(tp) + 1)} & set(modules)
        loads = closure()
    return ImportGraph(modules, loads, local, top)


def local_import_violations(root: Path, pending=frozenset()) -> list[Violation]:
    """Every function-local import in the package folder ``root`` that saves its module no
    heavy library: its target loads none of the module's heavy libraries (HEAVY_LIBRARIES;
    LEAN_HEAVY in a lean package) that the module does not load at its top anyway.
    Modules of ``pending`` are skipped, and count as hoisted."""
    g = import_graph(root, pending)
    found = []
    for module, imports in g.local.items():
        if module in pending:
            continue
        libs = g.libraries_for(module)
        own = g.heavy(module, libs)
        for line, target in sorted(set(imports)):
            if target.split(".")[0] == root.name:
                saved = (g.heavy(target, libs) if target in g.modules else set()) - own
            else:
                saved = _hits([target], libs) - own
            if not saved:
                found.append(Violation(module, line, f"imports {target} inside a function but "
                                                     "it is light: import it at the top"))
    return found


def light_module_violations(root: Path, pending=frozenset()) -> list[Violation]:
    """Modules that must stay light and do not: the modules of the lean packages load none of
    LEAN_HEAVY at import; the root package (lazy) imports none of its layers and no
    third-party library at its top (the modules of ``pending`` count as hoisted)."""
    g = import_graph(root, pending)
    found = []
    for module in g.modules:
        if _lean(module):
            heavy = g.heavy(module, _lean(module))
            if heavy:
                found.append(Violation(module, 0, f"loads {', '.join(sorted(heavy))} at import"))
    rootmod = root.name
    for dep in sorted(g.top[rootmod] - {rootmod, f"{rootmod}._moved"}):
        found.append(Violation(rootmod, 0, f"imports {dep} at its top: the root stays lazy"))
    third = {n for n in g.loads[rootmod] if n.split(".")[0] not in sys.stdlib_module_names}
    if third:
        found.append(Violation(rootmod, 0, f"loads {', '.join(sorted(third))} at import: the "
                                           "root stays lazy"))
    return found


def test_function_local_imports_are_of_heavy_modules_only():
    bad = local_import_violations(SRC)
    assert not bad, "\n".join(map(str, bad))


def test_light_modules_stay_light():
    bad = light_module_violations(SRC)
    assert not bad, "\n".join(map(str, bad))


def test_the_scan_s_light_modules_really_load_no_heavy_library():
    # the static graph against the interpreter: import every module the scan calls light in a
    # fresh interpreter (a third-party library that imports a heavy one would show here)
    g = import_graph(SRC)
    light = sorted(m for m in g.modules if not g.heavy(m) and not m.endswith("__main__"))
    assert {"jacketctl.cli", "jacketctl.analysis.margin", "jacketctl.studies.reproduce"} <= \
        set(light)
    code = ("import importlib, sys\n"
            f"for m in {light!r}:\n    importlib.import_module(m)\n"
            f"print(','.join(m for m in {sorted(HEAVY_LIBRARIES)!r} if m in sys.modules))\n")
    r = subprocess.run([sys.executable, "-W", "error:jacketctl:DeprecationWarning", "-c", code],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "", r.stdout


def test_the_root_package_stays_lazy():
    code = ("import sys, jacketctl\n"
            "print(' '.join(sorted(m for m in sys.modules if m.startswith('jacketctl')"
            " or m.split('.')[0] in ('numpy', 'scipy'))))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    # the composition root registers the design.loop hook (synthesis.designs, standard
    # library only); nothing else of the package, nothing of numpy, is imported
    assert r.stdout.split() == ["jacketctl", "jacketctl._moved", "jacketctl.synthesis",
                                "jacketctl.synthesis.designs"], r.stdout


def test_import_scan_sees_planted_violations(tmp_path):
    root = _plant(tmp_path, {
        "simulation/kernel.py": "import numba\n",  # heavy: numba at its top
        "simulation/metrics.py": "from .kernel import run\n",  # heavy through the kernel
        "model/platform.py": ("def f():\n    import control\n"  # heavy: fine
                              "def g():\n    import json\n"  # standard library: hoist
                              "def h():\n    from . import seas\n"),  # light module: hoist
        "model/seas.py": "import numpy\n",
        "io/jsonsafe.py": ("def f():\n    from scipy.optimize import brentq\n"  # heavy: fine
                           "def g():\n    from scipy.linalg import solve\n"),  # light: hoist
        "studies/sweep/__init__.py": ("def f():\n    import scipy.linalg\n"  # heavy for sweep
                                      "def g():\n    import tomllib\n"),  # light
        "studies/reproduce.py": ("def f():\n    from ..simulation.metrics import measure\n"
                                 "def g():\n    from ..simulation import kernel\n"
                                 "def h():\n    import scipy.linalg\n"  # light outside sweep
                                 "def i():\n    from .. import __version__\n"),  # light root
        "synthesis/sfc.py": ("import cvxpy\n"
                             "def f():\n    import cvxpy as cp\n"),  # already at its top
        "synthesis/lkf.py": ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                             "    from ..simulation.kernel import run\n"  # never runs: light
                             "def f():\n    from . import sfc\n"),  # heavy: fine
        # the cli is lean (not even numpy) and stays so; the root stays lazy
        "cli/model.py": "from ..synthesis import sfc\n",
        "cli/args.py": ("def f():\n    import scipy.linalg\n"  # heavy for the cli: fine
                        "def h():\n    import json\n"),  # standard library: hoist
        "__init__.py": "import numpy\nfrom .model import platform\n",
    })
    (root / "studies/sweep.py").unlink()  # the package replaces the module of _plant
    got = {(v.module, v.line) for v in local_import_violations(root)}
    assert got == {("jacketctl.model.platform", 4), ("jacketctl.model.platform", 6),
                   ("jacketctl.io.jsonsafe", 4), ("jacketctl.studies.sweep", 4),
                   ("jacketctl.studies.reproduce", 6), ("jacketctl.studies.reproduce", 8),
                   ("jacketctl.synthesis.sfc", 3), ("jacketctl.cli.args", 4)}, got
    pending = local_import_violations(root, frozenset({"jacketctl.model.platform"}))
    assert {v.module for v in pending} == {v for v, _ in got} - {"jacketctl.model.platform"}
    light = {(v.module, v.what.split()[1]) for v in light_module_violations(root)}
    # the planted root imports numpy, so every cli module loads it
    assert light == {("jacketctl.cli.model", "cvxpy,"), ("jacketctl.cli", "numpy"),
                     ("jacketctl.cli.args", "numpy"), ("jacketctl", "jacketctl.model"),
                     ("jacketctl", "jacketctl.model.platform"), ("jacketctl", "numpy")}, light
    g = import_graph(root)
    assert g.heavy("jacketctl.simulation.metrics") == {"numba"}
    assert g.heavy("jacketctl.synthesis.lkf") == set()


# ------------------------------------------------------------------ the test tree mirrors it
TESTS = Path(__file__).resolve().parent


def test_layer_folders_of_the_tests_mirror_the_package():
    # tests/<layer>/ exists only for a layer of the package, and every test file in it imports
    # that layer (a test filed in the wrong room, or a room with no layer, fails here)
    layers = {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    rooms = {p.name for p in TESTS.iterdir() if p.is_dir() and not p.name.startswith((".", "_"))}
    assert rooms <= layers, f"test folders without a layer: {sorted(rooms - layers)}"
    stray = []
    for room in sorted(rooms):
        for f in sorted((TESTS / room).glob("test_*.py")):
            tree = ast.parse(f.read_text())
            mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
            mods |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
            if room == "cli" and "cli_run" in mods:  # tests/cli_run.py: the CLI in process
                continue
            if not any(m == f"jacketctl.{room}" or m.startswith(f"jacketctl.{room}.")
                       for m in mods):
                stray.append(f"{room}/{f.name}")
    assert not stray, f"test files that do not import their folder's layer: {stray}"
