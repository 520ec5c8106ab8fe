"""The compiled dense knot kernels (src/native/dense_kernels.hpp): the Riccati products of a
backward-pass knot in two builds of one source, ``generic`` (the extension's ISA) and, on CPUs
with AVX2 and FMA, ``avx2-fma``. Each build is checked against NumPy, the builds against each
other, their results for bit-for-bit repeatability, and the run-time selection."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from wbto.native import available, load, native_isa

pytestmark = pytest.mark.skipif(not available(), reason="wbto._native is not built")

SHAPES = [(52, 20), (58, 22), (12, 0), (7, 3), (1, 1)]


def random_knot(ndx, nu, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(ndx, ndx))
    big = rng.normal(size=(ndx + nu, ndx + nu))
    hess = big @ big.T
    return dict(V=a @ a.T, Fx=rng.normal(size=(ndx, ndx)), Fu=rng.normal(size=(ndx, nu)),
                Lxx=hess[:ndx, :ndx], Lxu=hess[:ndx, ndx:], Luu=hess[ndx:, ndx:])


def reference(k, reg):
    W = k["V"] + (reg * np.eye(len(k["V"])) if reg > 0 else 0.0)
    return (k["Lxx"] + k["Fx"].T @ W @ k["Fx"], k["Lxu"].T + k["Fu"].T @ W @ k["Fx"],
            k["Luu"] + k["Fu"].T @ W @ k["Fu"])


def rel(a, b):
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))) if np.size(b) else 0.0


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("reg", [0.0, 1e-3])
def test_each_build_computes_the_q_blocks_and_the_value_hessian(shape, reg):
    native = load()
    k = random_knot(*shape)
    ref = reference(k, reg)
    K = np.random.default_rng(1).normal(size=(shape[1], shape[0]))
    for isa in native.dense_isas():
        out = native.q_blocks(isa, k["V"], reg, k["Fx"], k["Fu"], k["Lxx"], k["Lxu"], k["Luu"])
        for name, a, b in zip(("Qxx", "Qux", "Quu"), out, ref):
            assert a.shape == b.shape, (isa, name)
            assert rel(a, b) < 1e-13, (isa, name, rel(a, b))
        Qxx, Qux, Quu = out
        assert np.array_equal(Qxx, Qxx.T) and np.array_equal(Quu, Quu.T)  # mirrored exactly
        # the closed-loop K of an unconstrained knot makes Qux' K symmetric
        Kc = -np.linalg.solve(Quu, Qux) if shape[1] else K
        Vxx = native.value_hessian(isa, Qxx, Qux, Kc)
        full = Qxx + Qux.T @ Kc
        assert rel(Vxx, 0.5 * (full + full.T)) < 1e-10, (isa, rel(Vxx, 0.5 * (full + full.T)))
        assert np.array_equal(Vxx, Vxx.T)
        # the same inputs give the same bits, call after call (no address-dependent order)
        for _ in range(3):
            again = native.q_blocks(isa, k["V"], reg, k["Fx"], k["Fu"], k["Lxx"], k["Lxu"],
                                    k["Luu"])
            assert all(np.array_equal(a, b) for a, b in zip(out, again)), isa
            assert np.array_equal(native.value_hessian(isa, Qxx, Qux, Kc), Vxx), isa


def test_the_builds_agree_with_each_other():
    native = load()
    if "avx2-fma" not in native.dense_isas():
        pytest.skip("this CPU has no AVX2 + FMA: only the generic build runs")
    k = random_knot(52, 20, seed=3)
    a = native.q_blocks("generic", k["V"], 1e-9, k["Fx"], k["Fu"], k["Lxx"], k["Lxu"], k["Luu"])
    b = native.q_blocks("avx2-fma", k["V"], 1e-9, k["Fx"], k["Fu"], k["Lxx"], k["Lxu"],
                        k["Luu"])
    assert all(rel(x, y) < 1e-13 for x, y in zip(a, b))


def test_a_bad_build_name_or_dimension_is_refused():
    native = load()
    k = random_knot(6, 2)
    with pytest.raises(ValueError, match=r"dense kernels 'sse9' are not available .*available: "
                                         r"generic"):
        native.q_blocks("sse9", k["V"], 0.0, k["Fx"], k["Fu"], k["Lxx"], k["Lxu"], k["Luu"])
    with pytest.raises(ValueError, match="inconsistent dimensions"):
        native.q_blocks("generic", k["V"][:5], 0.0, k["Fx"], k["Fu"], k["Lxx"], k["Lxu"],
                        k["Luu"])


def _isa_in_subprocess(value):
    env = dict(os.environ, WBTO_NATIVE_ISA=value)
    code = ("import json; from wbto.native import native_isa\n"
            "try:\n    print(json.dumps(native_isa()))\n"
            "except ValueError as e:\n    print(json.dumps('error: ' + str(e)))\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_build_is_chosen_by_the_cpu_unless_forced():
    native = load()
    expected = "avx2-fma" if "avx2-fma" in native.dense_isas() else "generic"
    if not os.environ.get("WBTO_NATIVE_ISA"):
        assert native_isa() == expected
    assert native_isa("python") is None
    assert _isa_in_subprocess("generic") == "generic"
    message = _isa_in_subprocess("avx512")
    assert message.startswith("error: WBTO_NATIVE_ISA: dense kernels 'avx512' are not "
                              "available"), message


SOLVE = """
import sys, numpy as np
sys.path.insert(0, {tests!r})
from test_native_agreement import solved
r = solved("talos", "jump_vertical", "penalty", "native")
np.savez({out!r}, status=r.status, iterations=r.iterations, cost=r.cost,
         xs=np.array(r.xs), us=np.array([u for u in r.us if np.size(u)]))
"""


def test_a_solve_with_each_build_agrees(tmp_path):
    """A short Talos jump (mode penalty) with the generic build and with the CPU's: the same
    status and iterations, and trajectories as close as the NumPy reference's (the builds
    differ in the last digits of each product, amplified as in tests/test_native_agreement)."""
    native = load()
    if "avx2-fma" not in native.dense_isas():
        pytest.skip("this CPU has no AVX2 + FMA: only the generic build runs")
    runs = {}
    for isa in ("generic", "avx2-fma"):
        out = tmp_path / f"{isa}.npz"
        code = SOLVE.format(tests=os.path.dirname(__file__), out=str(out))
        subprocess.run([sys.executable, "-c", code], env=dict(os.environ, WBTO_NATIVE_ISA=isa),
                       check=True, capture_output=True, text=True)
        runs[isa] = np.load(out)
    a, b = runs["generic"], runs["avx2-fma"]
    assert str(a["status"]) == str(b["status"]) == "converged"
    assert int(a["iterations"]) == int(b["iterations"])
    assert abs(float(a["cost"]) - float(b["cost"])) <= 1e-9 * max(1.0, abs(float(a["cost"])))
    assert rel(b["xs"], a["xs"]) < 1e-7 and rel(b["us"], a["us"]) < 1e-7
