// Python binding of the Riccati interior point (ipqp.hpp): wbto._native.solve_lq_qp.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "ipqp.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

Eigen::MatrixXd matrix(const nb::dict& d, const char* key) {
  if (!d.contains(key) || d[key].is_none()) return Eigen::MatrixXd();
  return nb::cast<Eigen::MatrixXd>(d[key]);
}

Eigen::VectorXd vector(const nb::dict& d, const char* key) {
  if (!d.contains(key) || d[key].is_none()) return Eigen::VectorXd();
  return nb::cast<Eigen::VectorXd>(d[key]);
}

}  // namespace

void bind_ipqp(nb::module_& m) {
  m.def(
      "solve_lq_qp",
      [](const nb::list& knot_dicts, const nb::dict& settings) {
        std::vector<wbto::LQKnot> knots;
        for (nb::handle h : knot_dicts) {
          nb::dict d = nb::cast<nb::dict>(h);
          wbto::LQKnot kn;
          kn.Q = matrix(d, "Q");
          kn.R = matrix(d, "R");
          kn.S = matrix(d, "S");
          kn.A = matrix(d, "A");
          kn.B = matrix(d, "B");
          kn.G_x = matrix(d, "G_x");
          kn.G_u = matrix(d, "G_u");
          kn.q = vector(d, "q");
          kn.r = vector(d, "r");
          kn.c = vector(d, "c");
          kn.lo = vector(d, "lo");
          kn.hi = vector(d, "hi");
          kn.price = vector(d, "price");
          kn.du_lo = vector(d, "du_lo");
          kn.du_hi = vector(d, "du_hi");
          kn.price2 = vector(d, "price2");
          knots.push_back(std::move(kn));
        }
        if (knots.empty()) throw nb::value_error("solve_lq_qp: no knots");
        wbto::IPSettings st;
        if (settings.contains("tolerance")) st.tolerance = nb::cast<double>(settings["tolerance"]);
        if (settings.contains("max_iterations"))
          st.max_iterations = nb::cast<int>(settings["max_iterations"]);
        if (settings.contains("boundary")) st.boundary = nb::cast<double>(settings["boundary"]);
        if (settings.contains("regularisation"))
          st.regularisation = nb::cast<double>(settings["regularisation"]);
        if (settings.contains("big")) st.big = nb::cast<double>(settings["big"]);
        if (settings.contains("stall_iterations"))
          st.stall_iterations = nb::cast<int>(settings["stall_iterations"]);
        if (settings.contains("stall_tolerance"))
          st.stall_tolerance = nb::cast<double>(settings["stall_tolerance"]);
        wbto::IPResult r;
        {
          nb::gil_scoped_release release;
          r = wbto::solve_lq_qp(knots, st);
        }
        nb::dict out;
        out["status"] = r.status;
        out["dx"] = r.dx;
        out["du"] = r.du;
        out["s"] = r.s;
        out["z_row"] = r.z_row;
        out["z_box"] = r.z_box;
        out["costate"] = r.costate;
        out["K"] = r.K;
        out["iterations"] = r.iterations;
        out["objective"] = r.objective;
        out["elastic"] = r.elastic;
        out["slack_sum"] = r.slack_sum;
        nb::dict residuals;
        residuals["primal"] = r.primal;
        residuals["dual"] = r.dual;
        residuals["dual_slack"] = r.dual_slack;
        residuals["complementarity"] = r.complementarity;
        residuals["scale"] = r.scale;
        out["residuals"] = residuals;
        return out;
      },
      "knots"_a, "settings"_a);
}
