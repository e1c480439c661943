"""The compiled core: numba kernels, reached from Python through ``entry`` only.

Layers, bottom up (``docs/architecture.md``): ``_jit`` (the decorator and the cache),
``layout`` (every flat form), ``vec3``, ``geometry`` (eqs. 1–7), ``chain`` (the virtual
joint chain), ``target``, ``constraints`` (limits: the phases' and the finish's one
interface), ``reaching`` (Section III's phases), ``problem``, ``paper`` (Section III's
loop), ``lsq`` and ``varmodel`` (the least-squares toolkit), ``finish`` (Gauss–Newton),
``baselines`` (Jacobian, DLS), ``strategy`` (method "fabrikc"), ``entry``.
"""
