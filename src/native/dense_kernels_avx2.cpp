// The AVX2 + FMA build of dense_kernels_impl.hpp (this file alone is compiled with -mavx2 -mfma,
// CMakeLists.txt; dense_kernels.cpp chooses it at run time on CPUs that have both). Eigen is
// included under the namespace wbto_eigen_avx2, so that none of its instantiations here shares
// a symbol with the rest of the extension, which keeps the pin wheel's ISA and Eigen ABI
// (dense_kernels.hpp says why); nothing but this file's two functions leaves it.
#if !defined(__AVX2__) || !defined(__FMA__)
#error "dense_kernels_avx2.cpp must be compiled with -mavx2 -mfma"
#endif
#define Eigen wbto_eigen_avx2
#define WBTO_DENSE_NS avx2
#include "dense_kernels_impl.hpp"
