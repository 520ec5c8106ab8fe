"""wbto's compiled core (``wbto._native``, C++ in ``src/native/``): the robot knot models,
Box-FDDP and the ``wbc`` step, behind the same interfaces as the Python they speed up.

``available()`` says whether the extension is importable; :func:`load` returns it after checking
that it was compiled against the Pinocchio that runs it (the crocoddyl 3.2.1 / pin 4.1.0 wheels
showed that a mismatch gives silently wrong dynamics).
"""
from __future__ import annotations

import importlib

_MODULE = None
_ERROR = None


class NativeUnavailable(RuntimeError):
    """The compiled core is missing or was built against another Pinocchio."""


def load():
    """The ``wbto._native`` module, checked; raises :class:`NativeUnavailable`."""
    global _MODULE, _ERROR
    if _MODULE is not None:
        return _MODULE
    if _ERROR is not None:
        raise NativeUnavailable(_ERROR)
    import pinocchio  # loads the wheel's libpinocchio before the extension that links it
    try:
        module = importlib.import_module("wbto._native")
    except ImportError as err:
        _ERROR = (f"the compiled core wbto._native is not built ({err}); run `make install` "
                  "(or select the Python reference: backend: python)")
        raise NativeUnavailable(_ERROR) from None
    if module.pinocchio_version != pinocchio.__version__:
        _ERROR = (f"wbto._native was compiled against Pinocchio {module.pinocchio_version} but "
                  f"Pinocchio {pinocchio.__version__} is running: rebuild it with `make install`")
        raise NativeUnavailable(_ERROR)
    _MODULE = module
    return module


def available() -> bool:
    try:
        load()
        return True
    except NativeUnavailable:
        return False


BACKENDS = ("native", "python")


def native_isa(backend: str = "native") -> str | None:
    """The build of the compiled dense kernels that a solve with ``backend`` uses: ``avx2-fma``
    on CPUs with AVX2 and FMA, else ``generic`` (``WBTO_NATIVE_ISA=generic`` forces it); None
    for the Python reference. Results are byte-identical run to run within one build; the two
    builds differ in the last digits."""
    if backend != "native":
        return None
    try:
        return load().dense_isa()
    except ValueError as err:  # WBTO_NATIVE_ISA names a build this machine cannot run
        raise ValueError(f"WBTO_NATIVE_ISA: {err}") from None
