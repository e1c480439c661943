"""How the core is compiled and cached: the disk cache is stamped with a hash of all of the
core's sources, so an edit to any core module makes the next call compile anew (no stale
machine code), and the one-line notice appears only when something is really compiled;
internal kernels become IR for their callers only, and the batch's parallel kernel, which
calls its row solver through a pointer, refuses arrays its signature would misread."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

from fabrikc._core import _jit, entry, geometry, rows

from .conftest import ROOT

_RUN = """
import gc, sys
sys.path.insert(0, {pkg!r})
import numpy as np
from fabrikc._core import _jit, geometry
gc.set_threshold(500, 7, 3)
with _jit.compile_notice("test kernel"):
    frames = geometry.forward_frames(np.array([[0.0, 2.0, 2.0, 1.0, 1.0]]), np.eye(4), np.array([[0.5, 0.2, 2.0]]))
    inside = gc.get_threshold()
print(repr(float(frames[1, 2, 3])), inside, gc.get_threshold())
"""


def _run(pkg):
    proc = subprocess.run([sys.executable, "-c", _RUN.format(pkg=str(pkg))], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip(), [line for line in proc.stderr.splitlines() if line.startswith("fabrikc:")]


def test_every_entry_is_cached_under_the_hash_of_all_core_sources():
    for kernel in (*entry.SOLVE_PACKED, entry.trace_one, rows.solve_range, rows.solve_many, rows.solve_chain, entry.snapshot_configurations, geometry.forward_frames):
        locator = kernel._cache._impl.locator
        assert isinstance(locator, (_jit.CoreInTreeLocator, _jit.CoreUserWideLocator)), kernel
        assert locator.get_source_stamp() == _jit.core_source_hash()


def test_an_edit_to_any_core_module_recompiles_and_only_a_compile_says_so(tmp_path):
    pkg = tmp_path / "pkg"
    shutil.copytree(ROOT / "src" / "fabrikc", pkg / "fabrikc", ignore=shutil.ignore_patterns("__pycache__"))
    first, notice = _run(pkg)
    assert notice == ["fabrikc: compiling the test kernel (once per install; up to a minute on two cores) ..."]
    # While it compiled, the collector ran at the compile's thresholds; the caller's came back after.
    assert first.endswith(f"{_jit.COMPILE_GC_THRESHOLDS} (500, 7, 3)")
    again, notice = _run(pkg)  # cached: loaded, not compiled, nothing said, the thresholds untouched
    assert notice == [] and again == first.replace(str(_jit.COMPILE_GC_THRESHOLDS), "(500, 7, 3)")
    # An edit to a module forward_frames only calls (not its own file): numba alone would
    # load the stale machine code; the core's stamp changes, so it compiles anew.
    with open(pkg / "fabrikc" / "_core" / "vec3.py", "a") as handle:
        handle.write("\n# an edit\n")
    edited, notice = _run(pkg)
    assert edited == first and len(notice) == 1


def test_an_internal_kernel_is_kept_as_ir_for_its_callers_and_only_they_become_machine_code():
    assert _jit.LINK_ONLY, "this numba lacks the library hooks that keep internal kernels as IR only"

    @_jit.leaf_kernel
    def twice(x):
        return 2.0 * x

    @_jit.njit(error_model="numpy")
    def caller(x):
        return twice(x) + 1.0

    assert caller(3.0) == 7.0  # twice's IR was linked into caller's module and runs there
    ((_, inner),) = twice.overloads.items()
    ((_, outer),) = caller.overloads.items()
    assert isinstance(inner.library, _jit.LinkOnlyLibrary) and inner.library.get_pointer_to_function("anything") == 0
    assert not isinstance(outer.library, _jit.LinkOnlyLibrary)


def test_the_batch_entry_refuses_arrays_its_compiled_signature_would_misread(case1):
    from fabrikc._compiled import arrays_of
    from fabrikc._core.layout import N_INFO, TARGET_WIDTH

    blob = arrays_of(case1).blob
    targets, starts, params = np.zeros((2, TARGET_WIDTH)), np.zeros((1, 3, 3)), np.zeros(8)
    with pytest.raises(ValueError, match=r"writable C-ordered float64 arrays of 3 dimensions, got float64 \(2, 3, 3\)"):
        rows.solve_rows(blob, targets, starts, params, np.empty((3, 2, 3)).transpose(1, 0, 2), np.empty((2, N_INFO)))
    with pytest.raises(ValueError, match=r"reads arrays of 3 dimensions here, got shape \(3, 3\)"):
        rows.solve_rows(blob, targets, starts[0], params, np.empty((2, 3, 3)), np.empty((2, N_INFO)))
