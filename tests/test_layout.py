"""The package layout (docs/architecture.md): layers import downward only, no module uses
another module's private names, the moved modules' old paths are deprecation shims, and the
light commands stay light.

The import scan walks every module's whole AST, so function-local imports (most of the
package's) count as much as top-level ones.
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
