// The one source of the dense knot kernels (dense_kernels.hpp), included twice (no include
// guard, on purpose): by dense_kernels.cpp with the extension's flags and by
// dense_kernels_avx2.cpp with AVX2 + FMA under a renamed Eigen. WBTO_DENSE_NS names each
// build's namespace.
#include <Eigen/Core>

namespace wbto::dense::WBTO_DENSE_NS {

using MatX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;
using CMap = Eigen::Map<const MatX>;
using MMap = Eigen::Map<MatX>;

// W = V + reg I, FxTW = Fx' W, FuTW = Fu' W; Qxx = Lxx + FxTW Fx and Quu = Luu + FuTW Fu on
// their lower triangles (both are symmetric), mirrored; Qux = Lxu' + FuTW Fx
void q_blocks(int ndx, int nu, const double* V, double reg, const double* Fx, const double* Fu,
              const double* Lxx, const double* Lxu, const double* Luu, double* Qxx,
              double* Qux, double* Quu, double* work) {
  MMap W(work, ndx, ndx);
  W = CMap(V, ndx, ndx);
  if (reg > 0) W.diagonal().array() += reg;
  const CMap fx(Fx, ndx, ndx);
  MMap FxTW(work + ndx * ndx, ndx, ndx);
  FxTW.noalias() = fx.transpose() * W;
  MMap qxx(Qxx, ndx, ndx);
  qxx.template triangularView<Eigen::Lower>() = CMap(Lxx, ndx, ndx);
  qxx.template triangularView<Eigen::Lower>() += FxTW * fx;
  qxx.template triangularView<Eigen::StrictlyUpper>() = qxx.transpose();
  if (nu == 0) return;
  const CMap fu(Fu, ndx, nu);
  MMap FuTW(work + 2 * ndx * ndx, nu, ndx);
  FuTW.noalias() = fu.transpose() * W;
  MMap quu(Quu, nu, nu);
  quu.template triangularView<Eigen::Lower>() = CMap(Luu, nu, nu);
  quu.template triangularView<Eigen::Lower>() += FuTW * fu;
  quu.template triangularView<Eigen::StrictlyUpper>() = quu.transpose();
  MMap qux(Qux, nu, ndx);
  qux = CMap(Lxu, ndx, nu).transpose();
  qux.noalias() += FuTW * fx;
}

// Vxx = Qxx + Qux' K on the lower triangle, mirrored (Qux' K = -Qux_f' Quu_ff^-1 Qux_f is
// symmetric, as Qxx is)
void value_hessian(int ndx, int nu, const double* Qxx, const double* Qux, const double* K,
                   double* Vxx) {
  MMap vxx(Vxx, ndx, ndx);
  vxx.template triangularView<Eigen::Lower>() = CMap(Qxx, ndx, ndx);
  if (nu > 0)
    vxx.template triangularView<Eigen::Lower>() +=
        CMap(Qux, nu, ndx).transpose() * CMap(K, nu, ndx);
  vxx.template triangularView<Eigen::StrictlyUpper>() = vxx.transpose();
}

}  // namespace wbto::dense::WBTO_DENSE_NS
