"""Lint that can fail: ruff (pyflakes + bugbear rules, configured in pyproject.toml) over the code."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from .conftest import ROOT


def test_ruff_is_clean():
    if importlib.util.find_spec("ruff") is None:
        pytest.fail("ruff is not installed (pip install -e '.[test]')")
    cmd = [sys.executable, "-m", "ruff", "check", "src", "tests", "benchmarks"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_package_imports_without_matplotlib_or_plotly():
    # the core stays light: importing fabrikc does not import the plot extra
    code = "import sys, fabrikc; sys.exit(int('matplotlib' in sys.modules or 'plotly' in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0
