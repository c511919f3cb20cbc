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


#: Third-party packages a function may import when it runs, not its module on
#: import (a module name or a package of it): optional extras and the heavy
#: ones that the light modules (the CLI's parsing, the FMU hosts, the Dask
#: workers, ``hpamd reproduce``) must not load.
DEFERRED_THIRD_PARTY = {
    "control",  # python-control: the studies, reproduce, modal and simulate never load it
    "matplotlib",  # the figures: only the report and the plots draw
    "PIL",  # the figures' PNG metadata, with matplotlib
    "pandas",  # optional: Response.to_pandas only
    "pyarrow",  # the Parquet and CSV results of studies, kept out of the toolbox's import
    "yaml",  # optional: YAML study files only
    "dask",  # optional `study` extra: the Dask scheduler
    "distributed",  # optional `study` extra: the Dask scheduler
    "tqdm",  # optional: the progress bars
    "threadpoolctl",  # the BLAS thread limits, loaded only when they are set or read
    "scipy.linalg",  # the CLI's parsing, threads and plausibility (records' checks): numpy only
    "scipy.optimize",  # the root locus's assignment, only for followed poles that stay together
    "opensees",  # optional `opensees` extra (its openseespy)
    "fmpy",  # optional `fmu` extra: the hosts that are not FMPy do not load it
    "libcosimpy",  # optional: the libcosim host
    "ecospy",  # optional: the Ecos host
    "fmu_manipulation_toolbox",  # optional: the FMU container host
    "pythonfmu",  # optional: building the pythonfmu kind of FMU
    "pythonfmu3",  # optional: building the pythonfmu3 kind of FMU
}

#: The FMUs' scripts, left out of the walk: shipped inside the FMU, run by pythonfmu.
FMU_SCRIPTS = {"hpamd_fmu/controller.py", "hpamd_fmu/controller3.py",
               "hpamd_fmu/controller_law.py", "hpamd_fmu/structure.py"}

_CLI = "loads scipy (the models); `hpamd --help` and an argument error load only numpy"
_FMU_CLI = "loads scipy; hpamd_fmu.cli, which the `hpamd` command line loads, loads only numpy"
_CONTROL = "loads python-control, for the user's object only"
_PYTHONFMU = "structure_resource loads pythonfmu (it imports the structure FMU's script)"

#: Functions that import a module of the two packages when they run, and why.
DEFERRED_INTERNAL = {
    "control_design/cli/arguments.py:_centring": _CLI,
    "control_design/cli/arguments.py:_perturbation": _CLI,
    "control_design/cli/common.py:model_from_args": _CLI,
    "control_design/cli/common.py:_model": _CLI,
    "control_design/cli/common.py:design_from_args": _CLI,
    "control_design/cli/common.py:_paper_alpha": _CLI,
    "control_design/cli/evaluate.py:_evaluate": _CLI,
    "control_design/cli/hysteretic.py:add_substeps_argument": _CLI,
    "control_design/cli/hysteretic.py:structure_hysteresis": _CLI,
    "control_design/cli/hysteretic.py:hysteretic_run": _CLI,
    "control_design/cli/loop.py:centring_from_args": _CLI,
    "control_design/cli/loop.py:loop_from_args": _CLI,
    "control_design/cli/modal.py:_modal": _CLI,
    "control_design/cli/reproduce.py:_reproduce": "the report loads matplotlib",
    "control_design/cli/simulate.py:_simulate": _CLI,
    "control_design/cli/simulate.py:_responses": _CLI,
    "control_design/cli/study.py:_run": _CLI,
    "control_design/cli/study.py:_validate": _CLI,
    "control_design/cli/table2.py:_table2": "the report loads matplotlib, the study scipy",
    "control_design/histories.py:ResponseHistory.to_time_response": _CONTROL,
    "control_design/histories.py:BatchResponse.__getitem__": _CONTROL,
    "control_design/kept.py:kept_discretization":
        "layers: kept (infrastructure) does not import discretize (model) on import",
    "control_design/response.py:_response_type": _CONTROL,
    "control_design/response.py:simulate": _CONTROL,
    "control_design/saturation.py:_response_type": _CONTROL,
    "control_design/saturation.py:simulate_limited_batch": _CONTROL,
    "control_design/sweep/spec.py:Study.from_dict": "import cycle: sweep.parse imports this module",
    "hpamd_fmu/build.py:_controller": "controller3 loads pythonfmu3, for FMI 3.0 builds only",
    "hpamd_fmu/cli.py:_fmu_setup": _FMU_CLI,
    "hpamd_fmu/cli.py:_build_for": _FMU_CLI,
    "hpamd_fmu/cli.py:_check_fmu_size": _FMU_CLI,
    "hpamd_fmu/cli.py:_build": _FMU_CLI,
    "hpamd_fmu/cli.py:_warn_if_unstable": _FMU_CLI,
    "hpamd_fmu/cli.py:_controller_values": _FMU_CLI,
    "hpamd_fmu/cli.py:_cosim_run": _FMU_CLI,
    "hpamd_fmu/cli_found_fmus.py:_check_structure_matches": _FMU_CLI,
    "hpamd_fmu/cli_system.py:cosim_ssp": _FMU_CLI,
    "hpamd_fmu/cli_system.py:crosscheck": _FMU_CLI,
    "hpamd_fmu/cli_system.py:write_build_ssp": _FMU_CLI,
    "hpamd_fmu/ground_motion.py:build_ground_motion_fmu":
        "import cycle: model_fmu imports variables, which imports this module",
    "hpamd_fmu/hosts/__init__.py:run_host": "fmpy_master loads fmpy; the other hosts do not",
    "hpamd_fmu/hosts/ssp_master.py:run_ssp":
        "import cycle: ecos and libcosim import this module; ssp_read loads scipy and lxml",
    "hpamd_fmu/hosts/ssp_master.py:run_fmpy_ssp": "fmpy_master loads fmpy",
    "hpamd_fmu/hysteretic_reference.py:hysteretic_reference": _FMU_CLI,
    "hpamd_fmu/hysteretic_reference.py:hysteretic_comparison": _FMU_CLI,
    "hpamd_fmu/hysteretic_reference.py:storeys_mismatch": _PYTHONFMU,
    "hpamd_fmu/model_description.py:check_registered_variables": _PYTHONFMU,
    "hpamd_fmu/opensees_cli.py:cosim_opensees": _FMU_CLI,
    "hpamd_fmu/opensees_cli.py:_against_toolbox": _FMU_CLI,
    "hpamd_fmu/variable_table.py:numbered": "import cycle: interface imports this module",
}


def _function_imports():
    """(``path:function``, absolute module) of every import inside a function."""
    for path in SOURCES:
        rel = path.relative_to(ROOT).as_posix()
        if rel not in FMU_SCRIPTS:
            yield from _imports_inside(ast.parse(path.read_text(encoding="utf-8")), path, [])


def _imports_inside(node, path, names, in_function=False):
    package = _module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            inside = in_function or not isinstance(child, ast.ClassDef)
            yield from _imports_inside(child, path, [*names, child.name], inside)
        elif isinstance(child, ast.Import | ast.ImportFrom) and in_function:
            where = f"{path.relative_to(ROOT).as_posix()}:{'.'.join(names)}"
            if isinstance(child, ast.Import):
                yield from ((where, alias.name) for alias in child.names)
            elif child.level:
                base = package[: len(package) - child.level + 1]
                yield where, ".".join(base + ([child.module] if child.module else []))
            else:
                yield where, child.module
        else:
            yield from _imports_inside(child, path, names, in_function)


def _internal(module: str) -> bool:
    return module.split(".")[0] in ("control_design", "hpamd_fmu")


def _deferred_third_party(module: str) -> bool:
    parts = module.split(".")
    return any(".".join(parts[:i]) in DEFERRED_THIRD_PARTY for i in range(1, len(parts) + 1))


def test_the_import_walk_sees_the_deferred_imports():
    # Independent count: dozens of python-control, fmpy and pyarrow imports alone.
    assert sum(1 for _ in _function_imports()) > 50


def test_function_level_imports_are_deferred_for_a_stated_reason():
    # Every other import is at the top of its module (docs/ARCHITECTURE.md).
    imports = list(_function_imports())
    offenders = sorted(f"{where}: {module}" for where, module in imports
                       if not _deferred_third_party(module)
                       and not (_internal(module) and where in DEFERRED_INTERNAL))
    assert offenders == []
    deferring = {where for where, module in imports if _internal(module)}
    assert sorted(set(DEFERRED_INTERNAL) - deferring) == []  # a hoisted one leaves the list
    deferred = {m for _, m in imports}
    unused = [name for name in DEFERRED_THIRD_PARTY
              if not any(m == name or m.startswith(f"{name}.") for m in deferred)]
    assert sorted(unused) == []

