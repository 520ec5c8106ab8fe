#include "dense_kernels.hpp"

#include <cstdlib>
#include <stdexcept>

#define WBTO_DENSE_NS generic
#include "dense_kernels_impl.hpp"

namespace wbto::dense {

#ifdef WBTO_HAVE_AVX2_KERNELS
namespace avx2 {
void q_blocks(int, int, const double*, double, const double*, const double*, const double*,
              const double*, const double*, double*, double*, double*, double*);
void value_hessian(int, int, const double*, const double*, const double*, double*);
}  // namespace avx2
#endif

namespace {

const Kernels GENERIC{"generic", &generic::q_blocks, &generic::value_hessian};
#ifdef WBTO_HAVE_AVX2_KERNELS
const Kernels AVX2{"avx2-fma", &avx2::q_blocks, &avx2::value_hessian};
#endif

}  // namespace

bool avx2_available() {
#if defined(WBTO_HAVE_AVX2_KERNELS) && (defined(__x86_64__) || defined(__i386__))
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

const Kernels& kernels(const std::string& isa) {
  if (isa == "generic") return GENERIC;
#ifdef WBTO_HAVE_AVX2_KERNELS
  if (isa == "avx2-fma" && avx2_available()) return AVX2;
#endif
  throw std::invalid_argument("dense kernels '" + isa + "' are not available on this build and "
                              "CPU (available: generic" +
                              std::string(avx2_available() ? ", avx2-fma)" : ")"));
}

const Kernels& kernels() {
  static const Kernels& chosen = [] () -> const Kernels& {
    const char* forced = std::getenv("WBTO_NATIVE_ISA");
    if (forced != nullptr && *forced != '\0') return kernels(std::string(forced));
    return avx2_available() ? kernels("avx2-fma") : GENERIC;
  }();
  return chosen;
}

}  // namespace wbto::dense
