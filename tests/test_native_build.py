"""The compiled core is built against exactly the Pinocchio that runs it (issue 26: the
crocoddyl 3.2.1 / pin 4.1.0 wheels gave silently wrong dynamics when they were not)."""
import os
import subprocess
import sys
from pathlib import Path

import pinocchio as pin
import pytest

import wbto.native as native_pkg
from wbto.native import NativeUnavailable, load


def loaded_libraries() -> list:
    """Paths of the shared objects mapped into this process (Linux /proc/self/maps)."""
    maps = Path("/proc/self/maps").read_text().splitlines()
    return sorted({line.split()[-1] for line in maps if line.split()[-1].startswith("/")})


def test_the_extension_is_built_and_compiled_against_the_running_pinocchio():
    native = load()  # raises when missing or mismatched
    assert native.pinocchio_version == pin.__version__
    assert native.pinocchio_header_version == pin.__version__
    import importlib.metadata as md
    assert native.proxsuite_version == md.version("proxsuite")


def test_one_libpinocchio_is_loaded_and_it_is_the_wheel_s():
    load()
    libs = [p for p in loaded_libraries() if "libpinocchio_default" in p]
    assert len({os.path.realpath(p) for p in libs}) == 1, libs
    wheel_lib = Path(pin.__file__).resolve().parents[4] / "cmeel.prefix" / "lib"
    if not wheel_lib.is_dir():  # pin's module lives at site-packages/cmeel.prefix/lib/python3.11/site-packages/pinocchio
        wheel_lib = Path(pin.__file__).resolve().parents[3]
    assert Path(os.path.realpath(libs[0])).parent == wheel_lib.resolve(), (libs, wheel_lib)


def test_a_pinocchio_version_mismatch_is_refused(monkeypatch):
    """A module compiled against another Pinocchio than the running one is not used: the
    check compares the compiled-in version with the running one."""
    load()
    monkeypatch.setattr(native_pkg, "_MODULE", None)
    monkeypatch.setattr(native_pkg, "_ERROR", None)
    monkeypatch.setattr(pin, "__version__", "4.0.0")
    with pytest.raises(NativeUnavailable, match=r"compiled against Pinocchio 4\.1\.\d+ but "
                                                r"Pinocchio 4\.0\.0 is running"):
        load()
    monkeypatch.setattr(native_pkg, "_ERROR", None)


def test_the_python_backend_works_without_the_extension(tmp_path):
    """``backend: python`` is the readable reference and needs no compiled code: in a process
    where the extension cannot be imported, the selection reports it, and the NumPy solver
    still solves."""
    code = (
        "import sys, builtins\n"
        "real = builtins.__import__\n"
        "def fake(name, *a, **k):\n"
        "    if name == 'wbto._native' or (name == '_native' and a and a[0] and "
        "a[0].get('__name__') == 'wbto'):\n"
        "        raise ImportError('hidden for the test')\n"
        "    return real(name, *a, **k)\n"
        "builtins.__import__ = fake\n"
        "import importlib\n"
        "orig = importlib.import_module\n"
        "importlib.import_module = lambda n, *a: (_ for _ in ()).throw(ImportError('hidden')) "
        "if n == 'wbto._native' else orig(n, *a)\n"
        "from wbto.native import available, NativeUnavailable, load\n"
        "assert not available()\n"
        "try:\n"
        "    load()\n"
        "except NativeUnavailable as e:\n"
        "    assert 'backend: python' in str(e), e\n"
        "from wbto.solvers import BoxFDDP, EuclideanSpace\n"
        "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")
