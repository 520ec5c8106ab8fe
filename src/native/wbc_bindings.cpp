// Python bindings of the wbc step (wbc.hpp): wbto._native.WbcStep, built by
// wbto.simulation.wbc.WholeBodyQPController with backend: native.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/serialization/model.hpp>

#include "wbc.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace wbto;

namespace {

WbcTask task(const nb::dict& tasks, const char* name) {
  nb::tuple t = nb::cast<nb::tuple>(tasks[name]);  // (weight, kp, kd)
  return {nb::cast<double>(t[0]), nb::cast<double>(t[1]), nb::cast<double>(t[2])};
}

WbcSettings settings(const nb::dict& d) {
  WbcSettings s;
  nb::dict tasks = nb::cast<nb::dict>(d["tasks"]);
  s.com = task(tasks, "com");
  s.base_orientation = task(tasks, "base_orientation");
  s.posture = task(tasks, "posture");
  s.swing_foot = task(tasks, "swing_foot");
  s.flight_foot = task(tasks, "flight_foot");
  s.force = task(tasks, "force");
  s.regularization = task(tasks, "regularization");
  s.mu = nb::cast<double>(d["mu"]);
  s.cop_margin = nb::cast<double>(d["cop_margin"]);
  s.fz_min = nb::cast<double>(d["fz_min"]);
  s.kd_contact = nb::cast<double>(d["kd_contact"]);
  s.touchdown_height = nb::cast<double>(d["touchdown_height"]);
  s.anchor = nb::cast<bool>(d["anchor"]);
  s.qp_eps = nb::cast<double>(d["qp_eps"]);
  s.qp_max_iter = nb::cast<int>(d["qp_max_iter"]);
  s.qp_warm_start = nb::cast<bool>(d["qp_warm_start"]);
  return s;
}

WbcReference reference(const nb::dict& d) {
  WbcReference r;
  r.q = nb::cast<RowMat>(d["q"]);
  r.v = nb::cast<RowMat>(d["v"]);
  r.a = nb::cast<RowMat>(d["a"]);
  r.com = nb::cast<RowMat>(d["com"]);
  r.schedule = nb::cast<RowMat>(d["schedule"]);
  r.wrench = nb::cast<RowMat>(d["wrench"]);
  for (int j = 0; j < 2; ++j) {
    nb::dict foot = nb::cast<nb::dict>(nb::cast<nb::list>(d["feet"])[j]);
    r.foot_translation[j] = nb::cast<RowMat>(foot["translation"]);
    r.foot_rotation[j] = nb::cast<RowMat>(foot["rotation"]);
    r.foot_vel[j] = nb::cast<RowMat>(foot["velocity"]);
    r.foot_acc[j] = nb::cast<RowMat>(foot["acceleration"]);
  }
  return r;
}

}  // namespace

void bind_wbc(nb::module_& m) {
  nb::class_<WbcStep>(m, "WbcStep")
      .def("__init__",
           [](WbcStep* self, const std::string& serialized, const nb::list& feet,
              const Vec& tau_max, const nb::dict& s, const nb::dict& ref, const Vec& tau0) {
             auto model = std::make_shared<pinocchio::Model>();
             model->loadFromString(serialized);
             std::array<WbcFoot, 2> f;
             if (nb::len(feet) != 2) throw nb::value_error("feet: (left, right)");
             for (int j = 0; j < 2; ++j) {
               nb::tuple t = nb::cast<nb::tuple>(feet[j]);  // (frame_id, length, width)
               f[j] = {nb::cast<int>(t[0]), nb::cast<double>(t[1]), nb::cast<double>(t[2])};
             }
             new (self) WbcStep(model, f, tau_max, settings(s), reference(ref), tau0);
           },
           "serialized_model"_a, "feet"_a, "tau_max"_a, "settings"_a, "reference"_a, "tau0"_a,
           "From pin.Model.saveToString(); see WholeBodyQPController._native_step.")
      .def("step", &WbcStep::step, "k"_a, "q"_a, "v"_a,
           "The torques (nu) for sample k and the measured (q, v); a copy.",
           nb::rv_policy::copy)
      // the same into a caller's float64 array: nanobind's export of a new array costs more
      // (measured 3.4 us) than numpy's copy of `out`
      .def(
          "step_into",
          [](WbcStep& s, int k, const WbcStep::VecIn& q, const WbcStep::VecIn& v,
             Eigen::Ref<Vec> out) { out = s.step(k, q, v); },
          "k"_a, "q"_a, "v"_a, "out"_a.noconvert())
      .def_ro("steps", &WbcStep::steps)
      .def_ro("qp_failures", &WbcStep::qp_failures)
      .def_ro("max_qp_iterations", &WbcStep::max_qp_iterations)
      .def_ro("qp_iterations", &WbcStep::qp_iterations)
      .def_ro("time_model", &WbcStep::time_model)
      .def_ro("time_qp_setup", &WbcStep::time_qp_setup)
      .def_ro("time_qp_solve", &WbcStep::time_qp_solve)
      .def_ro("has_last", &WbcStep::has_last)
      // copies (a view would change with the next step)
      .def_prop_ro("last_a", [](const WbcStep& s) { return Vec(s.last_a); })
      .def_prop_ro("last_wrenches", [](const WbcStep& s) { return Vec(s.last_wrenches); })
      .def_prop_ro("last_contact", [](const WbcStep& s) { return s.last_contact; })
      .def_prop_ro("tau", [](const WbcStep& s) { return Vec(s.tau()); });
}
