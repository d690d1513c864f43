"""The package layout is the architecture: imports run one way, and the model core does no I/O.

Layers, bottom to top: ``model`` (the paper's model and design method) → ``fabrication`` (meshes,
print and laser files) → ``checks`` and ``fea`` (judging a design) → ``report`` (figures, markdown)
→ ``app`` (design files, build, CLI). A module may import its own layer and the layers below it,
never above, whether at module level or lazily inside a function (every ``import`` statement in the
source is read, so a lazy import cannot hide an upward dependency).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "cppr_fab"
LAYERS = {"model": 0, "fabrication": 1, "checks": 2, "fea": 2, "report": 3, "app": 4}
#: Libraries that read or write files or draw: none may be imported by the model core.
IO_LIBRARIES = {"matplotlib", "manifold3d", "trimesh", "ezdxf", "json", "jsonschema", "pathlib", "io",
                "os", "shutil", "tempfile", "zipfile", "importlib", "pickle", "csv", "meshio", "gmsh", "skfem"}
MAX_LINES = 500


def modules() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def layer_of(path: Path) -> str | None:
    rel = path.relative_to(PKG).parts
    return rel[0] if len(rel) > 1 else None


def imported_names(path: Path) -> list[tuple[int, str]]:
    """Every absolute module name an import statement in ``path`` names (relative ones resolved)."""
    tree = ast.parse(path.read_text("utf-8"))
    package = ".".join(("cppr_fab", *path.relative_to(PKG).parts[:-1]))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
            # ``from cppr_fab import checks`` names a subpackage through its alias list
            if mod == "cppr_fab":
                out += [(node.lineno, f"cppr_fab.{a.name}") for a in node.names]
    return out


def test_every_module_lives_in_a_layer():
    loose = [p.name for p in PKG.glob("*.py") if p.name not in ("__init__.py", "__main__.py")]
    assert loose == [], "modules belong in a layer subpackage"
    assert {layer_of(p) for p in modules()} - {None} <= set(LAYERS)


@pytest.mark.parametrize("path", modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_imports_point_down(path):
    here = layer_of(path)
    if here is None:
        return  # cppr_fab/__init__ and __main__ sit above everything
    for line, name in imported_names(path):
        parts = name.split(".")
        if parts[0] != "cppr_fab" or len(parts) < 2 or parts[1] not in LAYERS:
            continue
        assert LAYERS[parts[1]] <= LAYERS[here], f"{path.relative_to(PKG)}:{line} imports {name} (upward)"


def _is_command_module(name: str) -> bool:
    """``cppr_fab.app.cli`` and the command modules beside it (``…_cli``)."""
    parts = name.split(".")
    return parts[:2] == ["cppr_fab", "app"] and len(parts) == 3 and (parts[2] == "cli" or parts[2].endswith("_cli"))


@pytest.mark.parametrize("path", [p for p in modules() if layer_of(p) == "app" and p.name != "cli.py"],
                         ids=lambda p: p.name)
def test_only_the_cli_imports_command_modules(path):
    """Below the entry point the app layer is one-way too: the build, files and shared CLI helpers
    (cli_common, fea_check) never import a command module, and no command module imports another
    (#23: cli.py and fea_cli.py imported each other, build.py the fea command)."""
    for line, name in imported_names(path):
        assert not _is_command_module(name), f"app/{path.name}:{line} imports the command module {name}"


@pytest.mark.parametrize("path", [p for p in modules() if layer_of(p) == "model"],
                         ids=lambda p: p.name)
def test_model_core_does_no_io(path):
    for line, name in imported_names(path):
        assert name.split(".")[0] not in IO_LIBRARIES, f"model/{path.name}:{line} imports {name}"
    text = path.read_text("utf-8")
    assert "open(" not in text, f"model/{path.name} opens a file"


def test_importing_the_model_core_loads_no_io_library():
    code = ("import sys, pkgutil, importlib, cppr_fab.model as m\n"
            "for i in pkgutil.iter_modules(m.__path__): importlib.import_module('cppr_fab.model.' + i.name)\n"
            "print(' '.join(sorted(k for k in sys.modules if k.split('.')[0] in "
            f"{sorted(IO_LIBRARIES - {'os', 'io', 'importlib', 'pathlib', 'json', 'pickle'})!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == ""


@pytest.mark.parametrize("path", modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_modules_stay_small(path):
    n = len(path.read_text("utf-8").splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(PKG)} has {n} lines; split it by idea"
