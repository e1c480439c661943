"""The decorators of the compiled core, and its on-disk cache keyed on all of the core's sources.

Four kinds of kernel, all ``numba.njit`` with ``error_model="numpy"`` (a float division
carries no zero check; each division in the core is guarded by its own small-value branch):

- :func:`entry_kernel`: called from Python, wrapped and cached on disk (``entry``);
- :func:`kernel`: allocates (workspaces, views), with numba's runtime;
- :func:`leaf_kernel`: allocates nothing and returns no arrays, compiled without numba's
  reference counting, which would otherwise cost more than the arithmetic on every array
  taken from a NamedTuple (a reaching iteration 2.5 µs instead of 0.7 µs);
- :func:`inlined_kernel`: a short step or builder, inlined into its callers by numba.

Only entries are machine code, and only entries are cached: numba links the LLVM IR of every
kernel an entry calls into the entry's own module and optimizes it there, so an internal
kernel's module is kept as IR for linking (:class:`LinkOnlyLibrary`) instead of being
optimized and turned into machine code of its own that nothing would call. numba
keys a cached kernel on its own source file only, so an entry whose callee in another
module changed would load stale machine code; the locator below gives every kernel of
``fabrikc._core`` one source stamp, a hash of all the core's ``.py`` files, so that an
edit to any of them invalidates the whole cache at the next call.
"""

from __future__ import annotations

import gc
import hashlib
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

from numba import njit as _numba_njit
from numba.core import caching, event
from numba.core.codegen import JITCodeLibrary
from numba.core.compiler import Compiler

__all__ = ["entry_kernel", "kernel", "leaf_kernel", "inlined_kernel", "parallel_kernel", "CORE_DIR", "core_source_hash", "compile_notice", "COMPILE_GC_THRESHOLDS", "LinkOnlyLibrary", "LINK_ONLY"]

F = TypeVar("F", bound=Callable[..., Any])

# numba's own stubs do not know its private options (_nrt); the decorators here are typed instead.
njit: Any = _numba_njit

CORE_DIR = Path(__file__).resolve().parent


def core_source_hash() -> str:
    """SHA-256 over the names and contents of every ``.py`` file of the core, in name order."""
    digest = hashlib.sha256()
    for path in sorted(CORE_DIR.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


_STAMP = core_source_hash()


def _caching_class(*names: str) -> Any:
    """A class of numba's cache machinery by its public name, or its older underscored one."""
    for name in names:
        found = getattr(caching, name, None)
        if found is not None:
            return found
    raise ImportError(f"numba.core.caching has none of {', '.join(names)}: this numba is not supported")


_CacheImpl: Any = _caching_class("CacheImpl", "_CacheImpl")
_InTree: Any = _caching_class("InTreeCacheLocator", "_InTreeCacheLocator")
_UserWide: Any = _caching_class("UserWideCacheLocator", "_UserWideCacheLocator")


def _in_core(py_file: str) -> bool:
    return Path(py_file).resolve().parent == CORE_DIR


class CoreInTreeLocator(_InTree):
    """The core's ``__pycache__``, stamped with the hash of all core sources."""

    def get_source_stamp(self) -> str:
        return _STAMP

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        return super().from_function(py_func, py_file) if _in_core(py_file) else None


class CoreUserWideLocator(_UserWide):
    """The user-wide numba cache (an install without a writable tree), stamped likewise."""

    def get_source_stamp(self) -> str:
        return _STAMP

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        return super().from_function(py_func, py_file) if _in_core(py_file) else None


for _cls in (CoreUserWideLocator, CoreInTreeLocator):
    if _cls not in _CacheImpl._locator_classes:
        _CacheImpl._locator_classes.insert(0, _cls)


class _EnvlessCodegen:
    """numba's code generator, except that it writes no environment pointer into machine code
    that a :class:`LinkOnlyLibrary` never makes. An internal kernel's environment (the Python
    objects it would need) is then set only when its entry is loaded from the cache, so an
    internal kernel must not need one: no ``print``, no exception built from runtime values, no
    object mode, and no recursion (an unresolved call is resolved only in machine code). The core
    has none of them; ``tests/test_lint.py`` checks the first two."""

    def __init__(self, codegen: Any) -> None:
        self._codegen = codegen

    def set_env(self, env_name: str, env: Any) -> None:
        pass

    def __getattr__(self, name: str) -> Any:
        return getattr(self._codegen, name)


class LinkOnlyLibrary(JITCodeLibrary):
    """An internal kernel's code, kept as LLVM IR only for linking into its callers.

    numba would optimize the module of every compiled function, with all the modules of its
    callees linked in, and turn it into machine code. An internal kernel's machine code is
    never called, and its callers optimize its IR again inside their own modules, so both
    steps are skipped here: each entry's module is optimized once, whole (the functions of
    each module still get numba's function-level passes when they are added). The entry's
    machine code is then as fast, and its answers are the same bit for bit (BENCHMARKS.md).
    """

    def _optimize_final_module(self) -> None:
        pass

    def _finalize_final_module(self) -> None:
        self._finalize_dynamic_globals()
        self._finalized = True

    def get_pointer_to_function(self, name: str) -> int:
        self._ensure_finalized()
        return 0

    @property
    def codegen(self) -> Any:
        return _EnvlessCodegen(self._codegen)


#: Whether this numba has the library hooks that :class:`LinkOnlyLibrary` overrides; without
#: them internal kernels are compiled as numba does by default (the same code, compiled slower).
LINK_ONLY = all(callable(getattr(JITCodeLibrary, name, None)) for name in ("_optimize_final_module", "_finalize_final_module", "_finalize_dynamic_globals"))


class _InternalCompiler(Compiler):
    """numba's compiler, keeping the kernel's code in a :class:`LinkOnlyLibrary`."""

    def compile_extra(self, func: Any) -> Any:
        if self.state.library is None:
            self.state.library = LinkOnlyLibrary(self.state.targetctx.codegen(), func.__qualname__)
        return super().compile_extra(func)


#: Kernels called only from other kernels: no CPython or C wrapper (generating the wrapper of a
#: kernel that takes NamedTuples of arrays costs more compile time than the kernel itself), no
#: cache of their own (the entry's cached machine code holds theirs) and no machine code.
_INTERNAL: dict[str, Any] = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}
if LINK_ONLY:
    _INTERNAL["pipeline_class"] = _InternalCompiler


def entry_kernel(func: F) -> F:
    """A kernel called from Python: wrapped, and cached on disk."""
    return njit(cache=True, error_model="numpy", _nrt=True)(func)


def kernel(func: F) -> F:
    """A kernel that allocates: with numba's runtime, even when a leaf kernel calls it (numba
    would otherwise inherit the caller's setting)."""
    return njit(error_model="numpy", _nrt=True, **_INTERNAL)(func)


def leaf_kernel(func: F) -> F:
    """A kernel that allocates nothing and returns no array: without numba's runtime."""
    return njit(error_model="numpy", _nrt=False, **_INTERNAL)(func)


def inlined_kernel(func: F) -> F:
    """A kernel inlined into its callers by numba, taking on their runtime setting.

    For steps called from one place and for builders: views built inside the allocating
    caller cost no reference counts across a call. Not for large bodies: numba copies an
    inlined body once per block of it, each copy with all of its variables, so the time grows
    with blocks × variables (the finish's loop of 99 blocks and 1130 variables took 1.3 s to
    inline).
    """
    return njit(error_model="numpy", inline="always", **_INTERNAL)(func)


def parallel_kernel(func: F) -> F:
    """An entry kernel whose ``prange`` loops are spread over numba's threads."""
    return njit(cache=True, parallel=True, error_model="numpy", _nrt=True)(func)


#: Python's collector thresholds while the core compiles. numba's compiler makes millions of
#: short-lived objects (IR copied at every inlined call), and with the default thresholds
#: the collector's full passes over them took about a tenth of the compile.
COMPILE_GC_THRESHOLDS = (100_000, 20, 100)


class _CompileNotice(event.Listener):
    """Prints one line on stderr at the first compilation it hears of, and from then on
    collects garbage less often (the caller's thresholds kept in ``saved``)."""

    def __init__(self, what: str) -> None:
        self.what = what
        self.shown = False
        self.saved: tuple[int, ...] = ()

    def on_start(self, ev: Any) -> None:
        if not self.shown:
            self.shown = True
            self.saved = gc.get_threshold()
            gc.set_threshold(*COMPILE_GC_THRESHOLDS)
            sys.stderr.write(f"fabrikc: compiling the {self.what} (once per install; up to a minute on two cores) ...\n")
            sys.stderr.flush()

    def on_end(self, ev: Any) -> None:
        pass


@contextmanager
def compile_notice(what: str) -> Iterator[None]:
    """Within this block, say on stderr once if numba compiles (not when it loads the cache).

    numba raises its ``numba:compile`` event only for a real compilation, after a
    cache miss, so a warm install prints nothing. While it compiles, the garbage collector
    runs at :data:`COMPILE_GC_THRESHOLDS`; the caller's thresholds are restored on leaving.
    """
    notice = _CompileNotice(what)
    try:
        with event.install_listener("numba:compile", notice):
            yield
    finally:
        if notice.shown:
            gc.set_threshold(*notice.saved)
