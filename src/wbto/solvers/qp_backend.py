"""ProxQP, pinned to its scalar (non-vectorised) build for bitwise reproducible solves.

``import proxsuite`` picks the AVX-512 or AVX2 build when the CPU has it. Measured (proxsuite
0.8.0, 2-vCPU Xeon with AVX-512): those builds return results that differ in the last bits
from call to call on the *same* QP data (3 of 60 stage QPs of a short jump gave 2
distinct solutions over 10 identical solves; the input alignment is not the cause, so most
likely the alignment of ProxQP's own heap buffers changes the SIMD reductions); the
differences grow to 1e-13 in ``xs`` and 1e-7 in ``K`` over a constrained solve, so two runs of
mode ``constrained`` wrote different npz files. The scalar build ``proxsuite_pywrap`` gave one
result in 50 solves of each QP and is as fast on these small QPs (20 variables).

The build is chosen when proxsuite is first imported: this module makes proxsuite's loader
see no AVX support. If proxsuite was already imported (by other code, before ``wbto.solvers``),
its build is kept: ``BUILD`` names it and mode ``constrained`` reports it (``qp_backend``).
"""
from __future__ import annotations

import importlib
import sys
import types
import warnings


def _import_scalar_proxsuite():
    if "proxsuite" in sys.modules:
        return sys.modules["proxsuite"]
    stub = types.ModuleType("proxsuite.instructionset")
    stub.has_AVX512F = stub.has_AVX2 = lambda: False
    sys.modules["proxsuite.instructionset"] = stub
    try:
        import proxsuite
    finally:
        del sys.modules["proxsuite.instructionset"]
    try:  # the package attribute back to the real module
        proxsuite.instructionset = importlib.import_module("proxsuite.instructionset")
    except ImportError:
        pass
    return proxsuite


proxsuite = _import_scalar_proxsuite()
proxqp = proxsuite.proxqp
BUILD = getattr(getattr(proxsuite, "_submodule", None), "__name__", "unknown").split(".")[-1]
if BUILD != "proxsuite_pywrap":  # imported before wbto.solvers (measured: the pytest session)
    warnings.warn(f"proxsuite was imported before wbto.solvers: its {BUILD} build is used, whose "
                  "mode-constrained solves are not bitwise reproducible; import wbto.solvers "
                  "(or wbto.solvers.qp_backend) first", RuntimeWarning, stacklevel=2)
