// The unit rollout of a D-dimensional discrete DMP, eqs. (3)-(5) of the seed, compiled: from
// x0 = 0 to g = 1 (per degree of freedom), n rows a time step dt apart, by explicit Euler or
// classical RK4 in the DMP's own time (step h = dt / lambda), as
// tactile_dsl/motion/position_dmp.py documents it:
//
//   lambda y' = z,  lambda z' = alpha_z (beta_z (1 - y) - z) + f(s),  s = exp(-alpha_s t / lambda)
//   f(s) = (sum_j w_j psi_j(s)) / (sum_j psi_j(s)) s,  psi_j(s) = exp(-(s - c_j)^2 / (2 d_j^2))
//
// Contract with the Python side: `w` (D, N) the weights (a last row of zeros gives A(t), the
// unforced response), `c` and `d` (N,) the basis' centres and widths, `ys` and `zs` (n, D)
// C-contiguous float64 outputs, written row by row (row i before step i).

#include <cmath>
#include <cstdint>
#include <vector>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

namespace nb = nanobind;

namespace {

using In1 = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using In2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Out2 = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

struct Unit {
  const double* w;
  const double* c;
  const double* d2;  // 2 d_j^2
  size_t dims, basis;
  double alpha_z, beta_z;
  std::vector<double> psi;

  // lambda (y', z') at phase s into (dy, dz)
  void rhs(const double* y, const double* z, double s, double* dy, double* dz) {
    double total = 0.0;
    for (size_t j = 0; j < basis; ++j) {
      const double e = s - c[j];
      psi[j] = std::exp(-(e * e) / d2[j]);
      total += psi[j];
    }
    const double norm = 1e-300 > total ? 1e-300 : total;  // Python's max(total, 1e-300)
    for (size_t r = 0; r < dims; ++r) {
      const double* wr = w + r * basis;
      double f = 0.0;
      for (size_t j = 0; j < basis; ++j) f += wr[j] * psi[j];
      f = f / norm * s;
      dy[r] = z[r];
      dz[r] = alpha_z * (beta_z * (1.0 - y[r]) - z[r]) + f;
    }
  }
};

void unit_rollout(const In2& w, const In1& c, const In1& d, double alpha_z, double beta_z,
                  double alpha_s, double dt, double duration, bool rk4, Out2 ys, Out2 zs) {
  const size_t dims = w.shape(0), basis = w.shape(1), n = ys.shape(0);
  if (c.shape(0) != basis || d.shape(0) != basis)
    throw nb::value_error("unit rollout: c and d need one value per basis function");
  if (ys.shape(1) != dims || zs.shape(0) != n || zs.shape(1) != dims)
    throw nb::value_error("unit rollout: ys and zs are (n, D)");
  if (!(duration > 0.0) || !(dt > 0.0)) throw nb::value_error("unit rollout: dt, lambda > 0");
  std::vector<double> d2(basis);
  for (size_t j = 0; j < basis; ++j) d2[j] = 2.0 * (d.data()[j] * d.data()[j]);
  Unit u{w.data(), c.data(), d2.data(), dims, basis, alpha_z, beta_z, std::vector<double>(basis)};
  std::vector<double> y(dims, 0.0), z(dims, 0.0), k(8 * dims), ty(dims), tz(dims);
  double* k1y = k.data();
  double* k1z = k1y + dims;
  double* k2y = k1z + dims;
  double* k2z = k2y + dims;
  double* k3y = k2z + dims;
  double* k3z = k3y + dims;
  double* k4y = k3z + dims;
  double* k4z = k4y + dims;
  const double h = dt / duration;  // the time step in units of lambda
  double* yo = ys.data();
  double* zo = zs.data();
  for (size_t i = 0; i < n; ++i) {
    for (size_t r = 0; r < dims; ++r) {
      yo[i * dims + r] = y[r];
      zo[i * dims + r] = z[r];
    }
    const double s = std::exp(-alpha_s * static_cast<double>(i) * dt / duration);
    if (!rk4) {
      u.rhs(y.data(), z.data(), s, k1y, k1z);
      for (size_t r = 0; r < dims; ++r) {
        y[r] = y[r] + h * k1y[r];
        z[r] = z[r] + h * k1z[r];
      }
      continue;
    }
    const double s_half = s * std::exp(-alpha_s * 0.5 * h);
    const double s_next = s * std::exp(-alpha_s * h);
    u.rhs(y.data(), z.data(), s, k1y, k1z);
    for (size_t r = 0; r < dims; ++r) {
      ty[r] = y[r] + 0.5 * h * k1y[r];
      tz[r] = z[r] + 0.5 * h * k1z[r];
    }
    u.rhs(ty.data(), tz.data(), s_half, k2y, k2z);
    for (size_t r = 0; r < dims; ++r) {
      ty[r] = y[r] + 0.5 * h * k2y[r];
      tz[r] = z[r] + 0.5 * h * k2z[r];
    }
    u.rhs(ty.data(), tz.data(), s_half, k3y, k3z);
    for (size_t r = 0; r < dims; ++r) {
      ty[r] = y[r] + h * k3y[r];
      tz[r] = z[r] + h * k3z[r];
    }
    u.rhs(ty.data(), tz.data(), s_next, k4y, k4z);
    for (size_t r = 0; r < dims; ++r) {
      y[r] = y[r] + h / 6.0 * (k1y[r] + 2.0 * k2y[r] + 2.0 * k3y[r] + k4y[r]);
      z[r] = z[r] + h / 6.0 * (k1z[r] + 2.0 * k2z[r] + 2.0 * k3z[r] + k4z[r]);
    }
  }
}

}  // namespace

NB_MODULE(native_dmp, m) {
  m.doc() = "The unit rollout of a discrete DMP, eqs. (3)-(5) (see native_dmp.cpp).";
  m.def("unit_rollout", &unit_rollout, nb::arg("w"), nb::arg("c"), nb::arg("d"),
        nb::arg("alpha_z"), nb::arg("beta_z"), nb::arg("alpha_s"), nb::arg("dt"),
        nb::arg("duration"), nb::arg("rk4"), nb::arg("ys"), nb::arg("zs"),
        "Integrate the unit DMP of weights w into ys and zs (see native_dmp.cpp).");
}
