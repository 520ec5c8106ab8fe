// Python bindings of wbto's compiled core (nanobind): wbto._native.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/function.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/unique_ptr.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/serialization/model.hpp>

#include "box_qp.hpp"
#include "dense_kernels.hpp"
#include "fddp.hpp"
#include "robot_knots.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace wbto;

void bind_wbc(nb::module_& m);  // wbc_bindings.cpp
void bind_ipqp(nb::module_& m);  // ipqp_bindings.cpp

namespace {

template <typename T>
T get(const nb::dict& d, const char* key, T fallback) {
  return d.contains(key) ? nb::cast<T>(d[key]) : fallback;
}

ResidualType residual_type(const std::string& name) {
  static const std::map<std::string, ResidualType> types = {
      {"state", ResidualType::State},
      {"control", ResidualType::Control},
      {"joint_position", ResidualType::JointPosition},
      {"joint_velocity", ResidualType::JointVelocity},
      {"velocity", ResidualType::Velocity},
      {"com_position", ResidualType::CoM},
      {"frame_placement", ResidualType::FramePlacement},
      {"frame_translation", ResidualType::FrameTranslation},
      {"wrench_linear", ResidualType::WrenchLinear}};
  auto it = types.find(name);
  if (it == types.end()) throw nb::value_error(("unknown residual type '" + name + "'").c_str());
  return it->second;
}

ResidualSpec residual_spec(const nb::dict& d) {
  ResidualSpec r;
  r.type = residual_type(nb::cast<std::string>(d["type"]));
  r.nr = nb::cast<int>(d["nr"]);
  r.reference = get<Vec>(d, "reference", Vec());
  r.indices = get<std::vector<int>>(d, "indices", {});
  r.frame_id = get<int>(d, "frame_id", -1);
  if (d.contains("inv_ref_rotation"))
    r.inv_ref = pinocchio::SE3(nb::cast<Mat>(d["inv_ref_rotation"]),
                               nb::cast<Vec>(d["inv_ref_translation"]));
  r.contact = get<int>(d, "contact", -1);
  r.A = get<Mat>(d, "A", Mat());
  return r;
}

nb::dict diagnostics_dict(const Diagnostics& d) {
  nb::dict out;
  if (!d.set) return out;
  out["iteration"] = d.iteration;
  out["knot"] = d.knot >= 0 ? nb::cast(d.knot) : nb::none();
  out["where"] = d.where;
  out["nonfinite"] = d.nonfinite;
  out["message"] = d.message;
  if (d.has_trial) {
    nb::dict trial;
    trial["knot"] = d.trial_knot;
    trial["alpha"] = d.trial_alpha;
    out["last_nonfinite_trial"] = trial;
  }
  return out;
}

nb::dict history_dict(const HistoryEntry& e) {
  nb::dict h;
  h["iteration"] = e.iteration;
  h["cost"] = e.cost;
  h["stop"] = e.stop;
  h["step"] = e.step;
  h["reg"] = e.reg;
  h["max_gap"] = e.max_gap;
  return h;
}

nb::dict result_dict(const FddpResult& r) {
  nb::dict out;
  out["status"] = r.status;
  out["message"] = r.message;
  out["xs"] = r.xs;
  out["us"] = r.us;
  out["k"] = r.k;
  out["K"] = r.K;
  out["iterations"] = r.iterations;
  out["cost"] = r.cost;
  out["stop"] = r.stop;
  out["max_gap"] = r.max_gap;
  out["timings"] = r.timings;
  nb::list history;
  for (const auto& e : r.history) history.append(history_dict(e));
  out["history"] = history;
  out["diagnostics"] = diagnostics_dict(r.diagnostics);
  out["trials_cut"] = r.trials_cut;
  return out;
}

FddpSettings fddp_settings(const nb::dict& d) {
  FddpSettings s;
  s.max_iterations = get<int>(d, "max_iterations", s.max_iterations);
  s.stop_tolerance = get<double>(d, "stop_tolerance", s.stop_tolerance);
  s.gap_tolerance = get<double>(d, "gap_tolerance", s.gap_tolerance);
  s.reg_initial = get<double>(d, "reg_initial", s.reg_initial);
  s.reg_min = get<double>(d, "reg_min", s.reg_min);
  s.reg_max = get<double>(d, "reg_max", s.reg_max);
  s.reg_increase = get<double>(d, "reg_increase", s.reg_increase);
  s.reg_decrease = get<double>(d, "reg_decrease", s.reg_decrease);
  s.step_factor = get<double>(d, "step_factor", s.step_factor);
  s.min_step = get<double>(d, "min_step", s.min_step);
  s.accept_step = get<double>(d, "accept_step", s.accept_step);
  s.accept_neg_step = get<double>(d, "accept_neg_step", s.accept_neg_step);
  s.step_increase_reg = get<double>(d, "step_increase_reg", s.step_increase_reg);
  s.step_decrease_reg = get<double>(d, "step_decrease_reg", s.step_decrease_reg);
  s.verbose = get<bool>(d, "verbose", s.verbose);
  return s;
}

}  // namespace

NB_MODULE(_native, m) {
  m.doc() = "wbto's compiled core: robot knot models, Box-FDDP, the wbc step";
  m.attr("pinocchio_version") = WBTO_PINOCCHIO_VERSION;
  m.attr("pinocchio_header_version") = PINOCCHIO_VERSION;
  m.attr("proxsuite_version") = WBTO_PROXSUITE_VERSION;
  m.attr("eigen_version") = std::to_string(EIGEN_WORLD_VERSION) + "." +
                            std::to_string(EIGEN_MAJOR_VERSION) + "." +
                            std::to_string(EIGEN_MINOR_VERSION);

  nb::class_<StateSpace>(m, "StateSpace")
      .def_ro("nx", &StateSpace::nx)
      .def_ro("ndx", &StateSpace::ndx)
      .def("integrate", [](const StateSpace& s, const Vec& x, const Vec& dx) {
        Vec out;
        s.integrate(x, dx, out);
        return out;
      })
      .def("difference", [](const StateSpace& s, const Vec& x0, const Vec& x1) {
        Vec out;
        s.difference(x0, x1, out);
        return out;
      });
  nb::class_<EuclideanSpace, StateSpace>(m, "EuclideanSpace").def(nb::init<int>());
  nb::class_<MultibodyState, StateSpace>(m, "MultibodyState")
      .def("__init__",
           [](MultibodyState* self, const std::string& serialized) {
             auto model = std::make_shared<PinModel>();
             model->loadFromString(serialized);
             new (self) MultibodyState(model);
           },
           "serialized_model"_a, "From pin.Model.saveToString().")
      .def_ro("nq", &MultibodyState::nq)
      .def_ro("nv", &MultibodyState::nv)
      .def_ro("euclidean_joints", &MultibodyState::euclidean_joints);

  nb::class_<KnotData>(m, "KnotData")
      .def_ro("xnext", &KnotData::xnext)
      .def_ro("cost", &KnotData::cost)
      .def_ro("Fx", &KnotData::Fx)
      .def_ro("Fu", &KnotData::Fu)
      .def_ro("Lx", &KnotData::Lx)
      .def_ro("Lu", &KnotData::Lu)
      .def_ro("Lxx", &KnotData::Lxx)
      .def_ro("Lxu", &KnotData::Lxu)
      .def_ro("Luu", &KnotData::Luu)
      .def_ro("g", &KnotData::g)
      .def_ro("Gx", &KnotData::Gx)
      .def_ro("Gu", &KnotData::Gu);
  nb::class_<RobotKnotData, KnotData>(m, "RobotKnotData")
      .def_ro("forces", &RobotKnotData::forces)
      .def_ro("a", &RobotKnotData::a)
      .def_ro("df_dx", &RobotKnotData::df_dx)
      .def_ro("df_du", &RobotKnotData::df_du);

  nb::class_<Knot>(m, "Knot")
      .def_ro("nx", &Knot::nx)
      .def_ro("ndx", &Knot::ndx)
      .def_ro("nu", &Knot::nu)
      .def_ro("nc", &Knot::nc)
      .def_ro("u_lower", &Knot::u_lower)
      .def_ro("u_upper", &Knot::u_upper)
      .def_ro("g_lower", &Knot::g_lower)
      .def_ro("g_upper", &Knot::g_upper)
      .def_ro("g_kinds", &Knot::g_kinds)
      .def_ro("nonnegative_cost", &Knot::nonnegative_cost)
      .def("create_data", &Knot::create_data)
      .def("calc", [](const Knot& k, KnotData& d, const Vec& x, const Vec& u) { k.calc(d, x, u); })
      .def("calc_diff",
           [](const Knot& k, KnotData& d, const Vec& x, const Vec& u) { k.calc_diff(d, x, u); });

  m.def(
      "robot_knot",
      [](const std::string& kind, std::shared_ptr<MultibodyState> state, const nb::list& contacts,
         double alpha, double beta, double restitution, double dt, const nb::list& costs,
         const nb::list& constraints, const Vec& u_lower,
         const Vec& u_upper) -> std::shared_ptr<Knot> {
        RobotKnot::Kind k = kind == "contact"   ? RobotKnot::ContactKind
                            : kind == "impulse" ? RobotKnot::ImpulseKind
                            : kind == "terminal"
                                ? RobotKnot::TerminalKind
                                : throw nb::value_error("kind: contact, impulse or terminal");
        std::vector<Contact> cs;
        for (nb::handle h : contacts) {
          nb::dict c = nb::cast<nb::dict>(h);
          cs.push_back({nb::cast<int>(c["frame_id"]),
                        pinocchio::SE3(nb::cast<Mat>(c["rotation"]),
                                       nb::cast<Vec>(c["translation"]))});
        }
        std::vector<CostTerm> cost_terms;
        for (nb::handle h : costs) {
          nb::dict c = nb::cast<nb::dict>(h);
          CostTerm t;
          t.residual = residual_spec(c);
          t.activation.barrier = nb::cast<bool>(c["barrier"]);
          t.activation.weights = nb::cast<Vec>(c["weights"]);
          t.activation.lower = get<Vec>(c, "lower", Vec());
          t.activation.upper = get<Vec>(c, "upper", Vec());
          t.weight = nb::cast<double>(c["weight"]);
          cost_terms.push_back(std::move(t));
        }
        std::vector<ConstraintTerm> rows;
        for (nb::handle h : constraints) {
          nb::dict c = nb::cast<nb::dict>(h);
          rows.push_back({residual_spec(c), nb::cast<Vec>(c["lower"]), nb::cast<Vec>(c["upper"]),
                          nb::cast<std::string>(c["kind"])});
        }
        return std::make_shared<RobotKnot>(k, state, cs, alpha, beta, restitution, dt,
                                           std::move(cost_terms), std::move(rows), u_lower,
                                           u_upper);
      },
      "kind"_a, "state"_a, "contacts"_a, "alpha"_a, "beta"_a, "restitution"_a, "dt"_a, "costs"_a,
      "constraints"_a, "u_lower"_a, "u_upper"_a);

  nb::class_<Problem>(m, "Problem")
      .def("__init__",
           [](Problem* self, const Vec& x0, std::vector<std::shared_ptr<Knot>> knots,
              std::shared_ptr<Knot> terminal, std::shared_ptr<StateSpace> state) {
             new (self) Problem();
             self->x0 = x0;
             for (auto& k : knots) self->knots.push_back(k);
             self->terminal = terminal;
             self->state = state;
           })
      .def_prop_ro("horizon", &Problem::horizon);

  nb::class_<BoxFDDP>(m, "BoxFDDP")
      .def("__init__", [](BoxFDDP* self, const Problem& p,
                          const nb::dict& settings) { new (self) BoxFDDP(p, fddp_settings(settings)); })
      .def(
          "solve",
          [](BoxFDDP& solver, const std::vector<Vec>& xs, const std::vector<Vec>& us,
             std::function<void(nb::dict)> callback) {
            IterationCallback cb;
            if (callback) {
              cb = [&callback](const HistoryEntry& e) {
                nb::gil_scoped_acquire gil;
                callback(history_dict(e));
              };
            }
            FddpResult r;
            {
              nb::gil_scoped_release release;
              r = solver.solve(xs, us, cb);
            }
            return result_dict(r);
          },
          "xs"_a, "us"_a, "callback"_a = nb::none())
      .def("time_sweeps", &BoxFDDP::time_sweeps, "xs"_a, "us"_a, "reg"_a);

  m.def(
      "solve_box_qp",
      [](const Mat& H, const Vec& g, const Vec& lb, const Vec& ub) {
        BoxQPResult r;
        solve_box_qp(H, g, lb, ub, r);
        return nb::make_tuple(r.du, r.free, r.iterations);
      },
      "H"_a, "g"_a, "lb"_a, "ub"_a);

  // the dense knot kernels (dense_kernels.hpp): the build in use, the builds available, and
  // each build's products (tests compare them)
  m.def("dense_isa", []() { return std::string(dense::kernels().isa); },
        "the build of the dense knot kernels in use (WBTO_NATIVE_ISA forces one)");
  m.def("dense_isas", []() {
    std::vector<std::string> out{"generic"};
    if (dense::avx2_available()) out.emplace_back("avx2-fma");
    return out;
  });
  m.def(
      "q_blocks",
      [](const std::string& isa, const Mat& V, double reg, const Mat& Fx, const Mat& Fu,
         const Mat& Lxx, const Mat& Lxu, const Mat& Luu) {
        const int ndx = static_cast<int>(Fx.rows()), nu = static_cast<int>(Fu.cols());
        const bool ok = V.rows() == ndx && V.cols() == ndx && Fx.cols() == ndx &&
                        Fu.rows() == ndx && Lxx.rows() == ndx && Lxx.cols() == ndx &&
                        Lxu.rows() == ndx && Lxu.cols() == nu && Luu.rows() == nu &&
                        Luu.cols() == nu;
        if (!ok) throw std::invalid_argument("q_blocks: inconsistent dimensions");
        Mat Qxx(ndx, ndx), Qux(nu, ndx), Quu(nu, nu);
        Vec work((2 * ndx + nu) * ndx);
        dense::kernels(isa).q_blocks(ndx, nu, V.data(), reg, Fx.data(), Fu.data(), Lxx.data(),
                                     Lxu.data(), Luu.data(), Qxx.data(), Qux.data(),
                                     Quu.data(), work.data());
        return nb::make_tuple(Qxx, Qux, Quu);
      },
      "isa"_a, "V"_a, "reg"_a, "Fx"_a, "Fu"_a, "Lxx"_a, "Lxu"_a, "Luu"_a);
  m.def(
      "value_hessian",
      [](const std::string& isa, const Mat& Qxx, const Mat& Qux, const Mat& K) {
        const int ndx = static_cast<int>(Qxx.rows()), nu = static_cast<int>(Qux.rows());
        if (Qxx.cols() != ndx || Qux.cols() != ndx || K.rows() != nu || K.cols() != ndx)
          throw std::invalid_argument("value_hessian: inconsistent dimensions");
        Mat Vxx(ndx, ndx);
        dense::kernels(isa).value_hessian(ndx, nu, Qxx.data(), Qux.data(), K.data(), Vxx.data());
        return Vxx;
      },
      "isa"_a, "Qxx"_a, "Qux"_a, "K"_a);

  bind_wbc(m);
  bind_ipqp(m);
}
