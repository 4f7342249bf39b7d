"""The documentation builds warning-free (Sphinx -W) with the tutorial executed, into a
temporary directory, and what it generates is complete: every command and option of the
parser, every public module of every layer, every curated name, every schema field.

The oracles are independent of the generating extensions (docs/_ext): the CLI's own
``--help`` text, the source tree's files, ``jacketctl.__all__``, a pydantic model's fields.
"""

from __future__ import annotations

import contextlib
import html
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import jacketctl
from jacketctl.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXT = DOCS / "_ext"
SRC = ROOT / "src" / "jacketctl"
LAYERS = sorted(p.name for p in SRC.iterdir()
                if (p / "__init__.py").exists() and p.name not in ("cli",))


def _sphinx(src: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
           "-d", str(out.parent / (out.name + "-doctrees")), *extra, str(src), str(out)]
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}  # nothing written next to docs/_ext
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=out.parent,
                          env=env)


def _tree(root: Path) -> dict[str, int]:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in root.rglob("*")
            if "__pycache__" not in p.parts}


def _text(page: Path) -> str:
    raw = page.read_text(encoding="utf-8")
    raw = re.sub(r"<(script|style)\b.*?</\1>", "", raw, flags=re.S)
    return html.unescape(re.sub(r"<[^>]+>", "", raw))


SITE_WROTE: dict[str, bool] = {}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The whole site, built once (the tutorial executed once, by myst-nb, during it)."""
    out = tmp_path_factory.mktemp("docs") / "html"
    before = _tree(ROOT / "docs"), _tree(SRC)
    res = _sphinx(DOCS, out)
    SITE_WROTE["docs, src"] = (before != (_tree(ROOT / "docs"), _tree(SRC)))
    log = res.stdout + res.stderr
    assert res.returncode == 0, log[-6000:]
    # every Sphinx or docutils warning fails the build (-W); the notebook kernel's own
    # start-up notice (ipykernel, on its stderr) is no warning of the documentation
    problems = [line for line in log.splitlines() if re.search(r"\b(WARNING|ERROR)\b", line)
                and not line.startswith("[IPKernelApp]")]
    assert not problems, problems
    return out


# ------------------------------------------------------------------ the site
def test_the_build_writes_only_into_its_output_directory(site):
    assert (site / "index.html").exists()
    assert SITE_WROTE == {"docs, src": False}  # no file of docs/ or src/ created or changed


def test_the_tutorial_is_executed_with_figures(site):
    page = site / "tutorial.html"
    text = _text(page)
    # the last cell ran (a cell that raises fails the build: nb_execution_raise_on_error)
    assert re.search(r"tutorial executed in \d+\.\d s", text)
    assert "exact delay margin of the published SFC gain" in text
    assert "reproduce --quick:" in text and "results.json" in text
    images = re.findall(r'<img[^>]+src="(_images/[^"]+\.png)"', page.read_text("utf-8"))
    assert len(images) >= 3, images
    for img in images:
        assert (site / img).stat().st_size > 5000, img


def _help(args: list[str]) -> str:
    """What ``jacketctl ARGS --help`` prints."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit):
        build_parser().parse_args([*args, "--help"])
    return buf.getvalue()


def _commands(help_text: str) -> list[str]:
    """The sub-commands listed under "positional arguments" of a help text."""
    section = help_text.split("positional arguments:", 1)[-1].split("options:", 1)[0]
    return re.findall(r"^    ([a-z][a-z-]*)(?:\s|$)", section, re.M)


def test_the_cli_reference_has_every_command_and_option(site):
    text = _text(site / "cli.html")
    assert "%%" not in text and "%(" not in text  # argparse's help expansion applied
    names = _commands(_help([]))
    assert len(names) >= 11 and "simulate" in names, names
    seen = 0
    for name in names:
        sub = _commands(_help([name]))
        for args in ([[name, kind] for kind in sub] if sub else [[name]]):
            prog = " ".join(["jacketctl", *args])
            assert prog in text, prog
            section = text[text.index(prog):]
            for opt in set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", _help(args))):
                assert opt in section, f"{prog}: {opt}"
                seen += 1
    assert seen > 60


def test_the_api_reference_has_every_public_module_of_every_layer(site):
    assert {"model", "analysis", "simulation", "synthesis", "controllers", "studies",
            "io"} <= set(LAYERS)
    for layer in LAYERS:
        page = site / "api" / f"{layer}.html"
        assert page.exists(), f"no API page for the layer {layer}"
        raw = page.read_text("utf-8")
        for path in sorted((SRC / layer).rglob("*.py")):
            rel = path.relative_to(SRC).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts.pop()
            if any(p.startswith("_") for p in parts):
                continue  # private modules (docs/architecture.md)
            mod = "jacketctl." + ".".join(parts)
            assert f'id="module-{mod}"' in raw, mod


def test_every_curated_name_links_to_its_documented_home(site):
    raw = (site / "api" / "jacketctl.html").read_text("utf-8")
    names = [n for n in jacketctl.__all__ if not n.startswith("__")]
    for name in names:
        obj = getattr(jacketctl, name)
        m = re.search(r'<a class="reference internal" href="([^"#]+)#([^"]+)"[^>]*>'
                      r'(?:<[^>]+>)*' + re.escape(name) + r"<", raw)
        assert m, f"{name}: no resolved link"
        page, anchor = m.groups()
        target = (site / "api" / page).read_text("utf-8")
        assert f'id="{anchor}"' in target, (name, anchor)
        if hasattr(obj, "__module__") and callable(obj):
            assert anchor == f"{obj.__module__}.{name}", (name, anchor)


def test_the_model_page_keeps_its_equations(site):
    text = _text(site / "model.html")
    for eq in ("(3)", "(8)", "(22)", "(26)", "(30)"):
        assert eq in text, eq
    assert "What the source leaves open" in text


# ------------------------------------------------------------------ the extensions
sys.path.insert(0, str(EXT))
_bytecode, sys.dont_write_bytecode = sys.dont_write_bytecode, True
import numpy_docstrings  # noqa: E402
import pydantic_schema  # noqa: E402

sys.dont_write_bytecode = _bytecode


def test_bars_are_escaped_outside_literals_only():
    lines = ["max |x| and ||f(x, t)|| <= mu ||x||", "keep ``a|b`` and :class:`A|B` as is",
             "a block::", "", "    |x| literal", "after |y|"]
    out = numpy_docstrings.escape_bars(lines)
    assert out[0] == r"max \|x\| and \|\|f(x, t)\|\| <= mu \|\|x\|\|"
    assert out[1] == lines[1]
    assert out[4] == lines[4]
    assert out[5] == r"after \|y\|"


def test_schema_type_text():
    t = pydantic_schema.type_text
    assert t({"type": "number", "exclusiveMinimum": 0}) == "number (> 0)"
    assert t({"anyOf": [{"type": "integer"}, {"type": "null"}]}) == "integer | null"
    assert t({"type": "array", "items": {"$ref": "#/$defs/Floor"}}) == "array of Floor"
    assert t({"type": "array", "prefixItems": [{"type": "number"}] * 2, "minItems": 2,
              "maxItems": 2}) == "[number, number]"
    assert t({"enum": ["a", "b"], "type": "string"}) == 'one of "a", "b"'


def _schema_project(tmp_path: Path, target: str) -> Path:
    src = tmp_path / "src"
    src.mkdir()
    (src / "conf.py").write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(EXT)!r})\n"
        "extensions = ['myst_parser', 'pydantic_schema']\n"
        "exclude_patterns = ['_build']\n", encoding="utf-8")
    (src / "index.md").write_text(
        f"# Schema\n\n```{{pydantic-schema}} {target}\n```\n", encoding="utf-8")
    return src


def test_the_schema_directive_renders_every_field(tmp_path):
    sys.dont_write_bytecode = True
    try:
        from schema_example import ExampleSchema
    finally:
        sys.dont_write_bytecode = _bytecode

    src = _schema_project(tmp_path, "schema_example:ExampleSchema")
    res = _sphinx(src, tmp_path / "html")
    assert res.returncode == 0, res.stdout + res.stderr
    raw = (tmp_path / "html" / "index.html").read_text("utf-8")
    rows = re.findall(r"<tr[^>]*>(.*?)</tr>", raw, re.S)
    cells = [[html.unescape(re.sub(r"<[^>]+>", "", c)).strip()
              for c in re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", r, re.S)] for r in rows]
    table = {c[0]: c for c in cells if c and c[0] != "field"}
    schema = ExampleSchema.model_json_schema()
    for model in (schema, schema["$defs"]["ExampleFloor"]):
        for field, prop in model["properties"].items():
            assert field in table, field
            _, kind, default, desc = table[field]
            assert desc == prop["description"], field
            assert kind == pydantic_schema.type_text(prop), field
            if field in model.get("required", []):
                assert default == "required", field
    assert table["tau_s"][1:3] == ["number (> 0)", "0.02"]
    assert table["seed"][2] == "null"
    assert "Unknown keys are rejected." in _text(tmp_path / "html" / "index.html")


@pytest.mark.parametrize("target", ["schema_example:NoSuchSchema", "no_such_module:Schema",
                                    "schema_example:ExampleFloor.name", "schema_example"])
def test_the_schema_directive_fails_the_build_for_a_missing_class(tmp_path, target):
    src = _schema_project(tmp_path, target)
    res = _sphinx(src, tmp_path / "html")
    assert res.returncode != 0
    assert "pydantic-schema" in res.stdout + res.stderr


def test_the_schemas_page_names_the_three_schema_classes():
    text = (DOCS / "schemas.md").read_text(encoding="utf-8")
    for target in ("jacketctl.model.presets:PresetFileSchema",
                   "jacketctl.model.presets:OverrideSchema",
                   "jacketctl.studies.sweep.config:SweepFileSchema"):
        assert f"{{pydantic-schema}} {target}" in text, target


def test_a_reexport_path_resolves_to_the_home():
    import jacketctl_api

    assert jacketctl_api.home_path("jacketctl.ClosedLoop") == \
        "jacketctl.controllers.loop.ClosedLoop"
    assert jacketctl_api.home_path("jacketctl.controllers.simulate_controller") == \
        "jacketctl.controllers.base.simulate_controller"
    assert jacketctl_api.home_path("jacketctl.controllers.base.simulate_controller") is None
    assert jacketctl_api.home_path("jacketctl.controllers.no_such_name") is None


@pytest.mark.parametrize("target, resolves", [
    ("jacketctl.io.gains.parse_gain", True),     # documented at its home
    ("jacketctl.parse_gain", True),              # the curated path of the same function
    ("jacketctl.io.gains.no_such_gain", False),  # a renamed or removed name
    ("jacketctl.no_such_module.parse_gain", False),
])
def test_a_reference_to_a_missing_jacketctl_name_fails_the_build(tmp_path, target, resolves):
    src = tmp_path / "src"
    src.mkdir()
    (src / "conf.py").write_text(
        "import runpy, sys\n"
        f"sys.path.insert(0, {str(EXT)!r})\n"
        f"real = runpy.run_path({str(DOCS / 'conf.py')!r})\n"
        "nitpicky, nitpick_ignore_regex = real['nitpicky'], real['nitpick_ignore_regex']\n"
        "extensions = ['sphinx.ext.autodoc', 'numpy_docstrings', 'jacketctl_api']\n",
        encoding="utf-8")
    (src / "index.rst").write_text(
        "Page\n====\n\n.. py:function:: jacketctl.io.gains.parse_gain(spec, n)\n\n"
        f"See :func:`{target}` and :class:`numpy.ndarray` (not linked, not an error).\n",
        encoding="utf-8")
    res = _sphinx(src, tmp_path / "html")
    assert (res.returncode == 0) is resolves, res.stdout + res.stderr
    if not resolves:
        assert f"reference target not found: {target}" in res.stderr
    else:
        raw = (tmp_path / "html" / "index.html").read_text("utf-8")
        assert 'href="#jacketctl.io.gains.parse_gain"' in raw
