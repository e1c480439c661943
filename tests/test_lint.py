"""Lint that can fail: ruff (pyflakes + bugbear rules), mypy strict on the package, and the
shape of the code the architecture asks for (modules, kernels, imports)."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys

import pytest

from .conftest import ROOT

PACKAGE = ROOT / "src" / "fabrikc"
#: The per-call entries take the target and the options as scalars (a tuple of them costs
#: 0.4 µs more per call, measured): the one place with more than eight parameters.
SCALAR_ENTRIES = {"solve_packed_fabrikc", "solve_packed_paper", "solve_packed_baseline"}


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True)


def test_ruff_is_clean():
    if importlib.util.find_spec("ruff") is None:
        pytest.fail("ruff is not installed (pip install -e '.[test]')")
    proc = _run("ruff", "check", "src", "tests", "benchmarks")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_strict_is_clean():
    if importlib.util.find_spec("mypy") is None:
        pytest.fail("mypy is not installed (pip install -e '.[test]')")
    proc = _run("mypy")  # configured in pyproject.toml: strict, on src/fabrikc
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _functions():
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef):
                compiled = any("kernel" in ast.unparse(d) for d in node.decorator_list)
                yield path, node, compiled


def test_no_module_over_400_lines():
    long = [f"{p.relative_to(ROOT)}: {p.read_text().count(chr(10))}" for p in PACKAGE.rglob("*.py") if p.read_text().count("\n") > 400]
    assert not long, long


def test_compiled_functions_are_short_with_few_parameters():
    bad = []
    for path, node, compiled in _functions():
        if not compiled:
            continue
        lines = node.end_lineno - node.lineno + 1
        params = len(node.args.args)
        if lines > 80 or (params > 8 and node.name not in SCALAR_ENTRIES):
            bad.append(f"{path.name}:{node.name} ({params} parameters, {lines} lines)")
    assert not bad, bad


def test_compiled_functions_neither_print_nor_raise():
    # Internal kernels are kept as IR only (_jit.LinkOnlyLibrary): their environment, which a
    # print or an exception built from runtime values needs, is not set on the run that compiles.
    bad = []
    for path, node, compiled in _functions():
        if not compiled:
            continue
        for inner in ast.walk(node):
            printing = isinstance(inner, ast.Call) and isinstance(inner.func, ast.Name) and inner.func.id == "print"
            if printing or isinstance(inner, ast.Raise):
                bad.append(f"{path.name}:{node.name} line {inner.lineno}")
    assert not bad, bad


def test_value_model_and_readers_import_without_numba():
    code = "import sys, fabrikc, fabrikc._model, fabrikc._io; sys.exit(int('numba' in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0


def test_package_imports_without_matplotlib_or_plotly():
    # the core stays light: importing fabrikc does not import the plot extra
    code = "import sys, fabrikc; fabrikc.solve; sys.exit(int('matplotlib' in sys.modules or 'plotly' in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0
