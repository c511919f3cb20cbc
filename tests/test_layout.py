"""The package layout's rules (docs/ARCHITECTURE.md), checked on the source."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted(p for pkg in ("control_design", "hpamd_fmu") for p in (ROOT / pkg).rglob("*.py"))

#: Longest module (lines), from the style rules.
MAX_MODULE_LINES = 500


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path):
    """(absolute module, imported names, node) of every ``from ... import``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = _module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            yield module, [a.name for a in node.names], node
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, [], node


def test_the_sources_were_found():
    # Independent count: the two packages hold dozens of modules, not none.
    assert len(SOURCES) > 40


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_module_size(path):
    assert len(path.read_text(encoding="utf-8").splitlines()) <= MAX_MODULE_LINES


def test_control_design_never_imports_hpamd_fmu():
    offenders = [f"{p.relative_to(ROOT)}:{node.lineno}"
                 for p in SOURCES if _module_name(p).startswith("control_design")
                 for module, _, node in _imports(p) if module.split(".")[0] == "hpamd_fmu"]
    assert offenders == []


def test_no_private_name_imported_across_modules():
    offenders = [f"{p.relative_to(ROOT)}:{node.lineno}: {module}.{name}"
                 for p in SOURCES for module, names, node in _imports(p)
                 if module.split(".")[0] in ("control_design", "hpamd_fmu")
                 for name in names if name.startswith("_") and name != "__version__"]
    assert offenders == []


def test_no_module_imported_by_name_string():
    # The one exception: the lazy names of the packages' stubs (their own
    # submodules, so that an FMU host need not load python-control).
    lazy = ROOT / "control_design" / "lazy.py"
    offenders = [f"{p.relative_to(ROOT)}:{node.lineno}"
                 for p in SOURCES if p != lazy
                 for node in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
                 if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                 and node.func.attr == "import_module"]
    assert offenders == []


@pytest.mark.parametrize("package", ["control_design", "control_design.sweep"])
def test_the_lazy_names_are_the_stubs_and_resolve(package):
    # Independent of the loader: the stub's imports read by ast, resolved by import.
    mod = importlib.import_module(package)
    stub = Path(mod.__file__).with_suffix(".pyi")
    expected = []
    for node in ast.parse(stub.read_text(encoding="utf-8")).body:
        assert isinstance(node, ast.ImportFrom | ast.Expr), ast.dump(node)
        if isinstance(node, ast.ImportFrom):
            target = importlib.import_module(
                ("." * node.level) + (node.module or ""), package)
            for alias in node.names:
                assert alias.asname == alias.name  # re-exported under its own name
                expected.append(alias.name)
                assert getattr(mod, alias.name) is getattr(target, alias.name)
    assert mod.__all__ == expected and len(set(expected)) == len(expected)
    init = Path(mod.__file__).read_text(encoding="utf-8")
    assert not [n for n in expected if f'"{n}"' in init]  # listed once, in the stub


def test_the_stubs_are_installed_with_the_package():
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert '"*.pyi"' in text and '"sweep/*.pyi"' in text


def test_fmu_hosts_do_not_load_python_control():
    # A fresh interpreter: in this one python-control is already loaded.
    code = "import sys, hpamd_fmu.hosts; print('control' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120, check=True)
    assert out.stdout.strip() == "False"


def test_study_worker_loads_neither_python_control_nor_matplotlib():
    # What a Dask worker imports to run a chunk (the function it unpickles).
    code = ("import sys, pickle, control_design.sweep.run as run; "
            "name = run.run_chunk.__module__; del run; "
            "print(name)")
    module = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=ROOT, timeout=120, check=True).stdout.strip()
    code = (f"import sys, {module}; "
            "print(sorted(m for m in ('control', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120, check=True)
    assert out.stdout.strip() == "[]"


def test_sweep_exports_resolve():
    import control_design.sweep as sweep

    for name in sweep.__all__:
        assert getattr(sweep, name) is not None, name


#: Longest function or method (lines, decorators excluded, docstring included).
MAX_FUNCTION_LINES = 100


def _functions():
    for path in SOURCES:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                yield path, node


def test_the_function_walk_sees_every_function():
    # Independent count: hundreds of functions in the two packages.
    assert sum(1 for _ in _functions()) > 500


#: Functions still to be split, ``path:name``; each stays listed only while it is too long.
STILL_TOO_LONG: set[str] = set()


def test_no_function_is_longer_than_the_limit():
    long = {f"{p.relative_to(ROOT)}:{n.name}": n.end_lineno - n.lineno + 1
            for p, n in _functions() if n.end_lineno - n.lineno + 1 > MAX_FUNCTION_LINES}
    assert sorted(set(long) - STILL_TOO_LONG) == []
    assert sorted(STILL_TOO_LONG - set(long)) == []  # a split one leaves the list


def test_the_architecture_page_lists_every_module_of_the_package_root():
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text(encoding="utf-8")
    table = text[text.index("## Layers of `control_design`"):text.index("## What may import")]
    root = ROOT / "control_design"
    names = sorted([p.stem for p in root.glob("*.py") if p.stem != "__init__"]
                   + [f"{p.name}/" for p in root.iterdir() if (p / "__init__.py").is_file()])
    missing = [name for name in names if f"`{name}`" not in table]
    assert missing == []
