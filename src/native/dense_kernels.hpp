// The dense products of a backward-pass knot, behind one interface with two builds of the same
// source (dense_kernels_impl.hpp): the extension's own ISA (SSE2 on x86-64, as the pin wheel) and,
// on x86-64 CPUs that have them, AVX2 + FMA. They are matrix-matrix products of ndx x ndx and
// nu x ndx blocks (52 and 20 for 26 velocity dofs): most of a backward pass's time, about 1.5x
// faster with four-wide fused multiply-adds (docs/solver.md, "The backward pass's dense kernels").
//
// Why a raw-pointer interface and a renamed Eigen: the rest of the extension must keep the
// pin wheel's Eigen ABI (16-byte alignment, its allocator: objects cross into
// libpinocchio_default), and the linker merges same-named template instantiations across
// translation units. The AVX2 unit therefore includes Eigen under another namespace (no symbol
// in common with the rest) and sees only column-major double arrays. Its matrix-matrix products
// pack their operands, so their results do not depend on the arrays' addresses: the same inputs
// give the same bits in every run (the solver's byte-identical results), on one machine. A CPU
// with AVX2 and one without give results that differ in the last digits (as numpy's BLAS
// kernels do); `WBTO_NATIVE_ISA=generic` forces the generic build (tests compare the two).
#pragma once

#include <string>

namespace wbto::dense {

// Q blocks of a knot (all column-major, ndx x ndx unless said):
//   W = V + reg I (reg added only when reg > 0), Qxx = Lxx + Fx' W Fx,
//   Qux (nu x ndx) = Lxu' + Fu' W Fx, Quu (nu x nu) = Luu + Fu' W Fu.
// Fu is ndx x nu, Lxu ndx x nu; work holds (2 ndx + nu) x ndx doubles. nu may be 0.
using QBlocks = void (*)(int ndx, int nu, const double* V, double reg, const double* Fx,
                         const double* Fu, const double* Lxx, const double* Lxu,
                         const double* Luu, double* Qxx, double* Qux, double* Quu,
                         double* work);
// value Hessian along the closed-loop policy: Vxx = sym(Qxx + Qux' K), K nu x ndx
using ValueHessian = void (*)(int ndx, int nu, const double* Qxx, const double* Qux,
                              const double* K, double* Vxx);

struct Kernels {
  const char* isa;  // "avx2-fma" or "generic"
  QBlocks q_blocks;
  ValueHessian value_hessian;
};

// the kernels of this CPU (chosen once: AVX2 + FMA when built and supported, unless
// WBTO_NATIVE_ISA=generic)
const Kernels& kernels();
// a build by name ("generic", "avx2-fma"); throws std::invalid_argument if not available here
const Kernels& kernels(const std::string& isa);
// the builds this module and CPU can run
bool avx2_available();

}  // namespace wbto::dense
