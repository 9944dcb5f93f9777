// The force/impedance law of the seed's eqs. (10)-(16), one control step, compiled.
//
// The same law as the Python documentation of tactile_dsl/control/impedance.py states, step for
// step: J-dot q-dot by a backward difference of J, Lambda = (J M^-1 J^T + eps I)^-1 through an
// LLT solve and the eigen-decomposition of Lambda^-1 (Lambda^1/2 from it), the damping
// D_C = 2 zeta K^1/4 Lambda^1/2 K^1/4 (or a fixed diagonal), the inertial feed-forward faded
// near singularities, the orientation error log(R_d R^T) as pinocchio's log3 computes it, the
// force PID along n = f_d / |f_d| shaped by rho_frc (eq. 16) with its clamped, frozen integral
// and filtered derivative, the Fig. 5 baseline's shifted set point, the null-space posture
// torque through the dynamically consistent projector, then the torque-rate and torque limits
// with their counters, and a held command where an input or the result is not finite.
//
// Contract with the Python side (impedance.py): every array is float64; `par` holds the
// parameters and `mem` the step-to-step memory and counters, at the offsets exported below
// (PAR_*, MEM_*); `out` holds tau (7) [Nm], the tip twist (6) [m/s, rad/s] and the error x~
// (6) [m, rad]. Nothing is allocated per step; the Python side checks shapes once, when it
// builds the arrays, and the binding checks dtype, shape and device on every call.

#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include "native_chain.hpp"

namespace nb = nanobind;

namespace {

// parameters
enum Par : int {
  PAR_DT = 0,               // control period [s]
  PAR_ALPHA_D = 1,          // the force derivative's filter coefficient dt / (dt + T)
  PAR_K_NS = 2,             // null-space stiffness [Nm/rad]
  PAR_D_NS = 3,             // null-space damping [Nm s/rad]
  PAR_KP = 4,               // force PID [1], [1/s], [s]
  PAR_KI = 5,
  PAR_KD = 6,
  PAR_INTEGRAL_LIMIT = 7,   // [N]
  PAR_DELTA_FRC = 8,        // eq. (16)'s delta [m]
  PAR_MAX_TORQUE_STEP = 9,  // |delta tau| per step [Nm]
  PAR_IMPLICIT = 10,        // 1: the Fig. 5 baseline
  PAR_FIXED_DAMPING = 11,   // 1: D_C = diag(PAR_D)
  PAR_LAMBDA_DAMPING = 12,  // eps of the damped inverse
  PAR_LAMBDA_MAX_T = 13,    // [kg]
  PAR_LAMBDA_MAX_R = 14,    // [kg m^2]
  PAR_K = 15,               // 6: diag K_C
  PAR_K_INV = 21,           // 6: K_C^-1 (0 where K is 0)
  PAR_D = 27,               // 6: the fixed damping
  PAR_DAMPING_SCALE = 33,   // 36: 2 zeta k_i^1/4 k_j^1/4, row-major
  PAR_TAU_MAX = 69,         // 7 [Nm]
  PAR_SIZE = 76,
};

// memory, state and counters
enum Mem : int {
  MEM_INTEGRAL = 0,            // k_i integral of the force error [N]
  MEM_FILTERED = 1,            // the filtered force along n [N]
  MEM_HAVE_FILTERED = 2,       // 0/1
  MEM_HAVE_PREV = 3,           // 0/1: tau_prev is a command the rate limit starts from
  MEM_HAVE_J_PREV = 4,         // 0/1
  MEM_CONSECUTIVE_NONFINITE = 5,
  MEM_TORQUE_CLIPPED = 6,      // steps
  MEM_RATE_CLIPPED = 7,        // steps
  MEM_NONFINITE = 8,           // steps
  MEM_MAX_TORQUE_RATIO = 9,    // max |tau| / tau_max after the limits
  MEM_MAX_STEP_DEMANDED = 10,  // max |delta tau| the law asked for [Nm]
  MEM_RHO = 11,                // rho_frc of the last step
  MEM_INERTIA_FADE = 12,
  MEM_FORCE_ERROR = 13,        // f~ along n [N]
  MEM_TORQUE_CLIPPED_JOINT = 14,  // 7
  MEM_RATE_CLIPPED_JOINT = 21,    // 7
  MEM_TAU_PREV = 28,              // 7 [Nm]
  MEM_J_PREV = 35,                // 42, row-major (6, 7)
  MEM_SIZE = 77,
};

// outputs: the command, then what the step computed on the way (for logging and inspection)
enum Out : int {
  OUT_TAU = 0,       // 7: the command [Nm]
  OUT_TWIST = 7,     // 6: J q-dot [m/s, rad/s]
  OUT_ERROR = 13,    // 6: x~ [m, rad] (the baseline's shifted set point included)
  OUT_JDQ = 19,      // 6: J-dot q-dot [m/s^2, rad/s^2]
  OUT_WRENCH = 25,   // 6: the task-space wrench f of eq. (11) with the force terms [N, Nm]
  OUT_LAMBDA = 31,   // 36: Lambda, row-major [kg, kg m^2]
  OUT_DAMPING = 67,  // 36: D_C, row-major
  OUT_SIZE = 103,
};

using Vec = nb::ndarray<const double, nb::ndim<1>, nb::device::cpu>;
using Mat = nb::ndarray<const double, nb::ndim<2>, nb::device::cpu>;
using Buf = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

using Vector3 = Eigen::Vector3d;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Vector7 = Eigen::Matrix<double, 7, 1>;
using Matrix3 = Eigen::Matrix3d;
using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Matrix7 = Eigen::Matrix<double, 7, 7>;
using Matrix67 = Eigen::Matrix<double, 6, 7>;
using Matrix76 = Eigen::Matrix<double, 7, 6>;

template <int N>
Eigen::Matrix<double, N, 1> vec(const Vec& a) {
  if (a.shape(0) != static_cast<size_t>(N)) throw nb::value_error("native law: wrong length");
  Eigen::Matrix<double, N, 1> v;
  const double* p = a.data();
  const int64_t s = a.stride(0);
  for (int i = 0; i < N; ++i) v[i] = p[i * s];
  return v;
}

template <int R, int C>
Eigen::Matrix<double, R, C> mat(const Mat& a) {
  if (a.shape(0) != static_cast<size_t>(R) || a.shape(1) != static_cast<size_t>(C))
    throw nb::value_error("native law: wrong shape");
  Eigen::Matrix<double, R, C> m;
  const double* p = a.data();
  const int64_t s0 = a.stride(0), s1 = a.stride(1);
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) m(i, j) = p[i * s0 + j * s1];
  return m;
}

double* buf(Buf& a, size_t n) {
  if (a.shape(0) != n) throw nb::value_error("native law: wrong buffer size");
  return a.data();
}

// pinocchio's log3 (src/spatial/log.hxx), re-derived here so that the extension needs Eigen
// only: the rotation renormalised, theta from the trace (its Taylor expansions near 0 and pi),
// the axis from the antisymmetric part, or near pi from the largest diagonal entry.
void theta_axis(int i0, double val, const Matrix3& R, double& angle, Vector3& axis) {
  const double eps = std::numeric_limits<double>::epsilon();
  const int i1 = (i0 + 1) % 3, i2 = (i0 + 2) % 3;
  const double s = std::sqrt(val + eps + eps * eps) * (R(i2, i1) >= R(i1, i2) ? 1.0 : -1.0);
  axis[i0] = s / 2.0;
  axis[i1] = 1.0 / (2.0 * s) * (R(i1, i0) + R(i0, i1));
  axis[i2] = 1.0 / (2.0 * s) * (R(i2, i0) + R(i0, i2));
  const double w = 1.0 / (2.0 * s) * (R(i2, i1) - R(i1, i2));
  const double n = axis.norm();
  angle = 2.0 * std::atan2(n, w);
  axis /= n;
}

Vector3 log3(const Matrix3& R_in) {
  const double eps = std::numeric_limits<double>::epsilon();
  const double prec = std::pow(eps, 1.0 / 3.0);  // pinocchio's TaylorSeriesExpansion<2>
  Matrix3 R;
  R.col(0) = R_in.col(0) / R_in.col(0).norm();
  R.col(1) = R_in.col(1) / R_in.col(1).norm();
  R.col(2) = R.col(0).cross(R.col(1));
  R.col(0) = R.col(1).cross(R.col(2));
  const double tr = R.trace();
  const double cos_value = (tr - 1.0) / 2.0;
  if (!(cos_value >= -1.0 + prec)) {  // near pi: the axis from the largest diagonal entry
    const Vector3 val = 2.0 * R.diagonal().array() - tr + 1.0;
    const int i0 = val[0] >= val[1] ? (val[0] >= val[2] ? 0 : 2) : (val[1] >= val[2] ? 1 : 2);
    double theta;
    Vector3 axis;
    theta_axis(i0, val[i0], R, theta, axis);
    return theta * axis;
  }
  const double acos_expansion = std::sqrt(2.0 * (1.0 - cos_value) + eps * eps);
  const double theta = tr <= 3.0 - prec
                           ? (tr >= -1.0 + prec ? std::acos(cos_value) : M_PI - acos_expansion)
                           : acos_expansion;
  const Vector3 a(
      (R(2, 1) - R(1, 2)) / 2.0, (R(0, 2) - R(2, 0)) / 2.0, (R(1, 0) - R(0, 1)) / 2.0);
  const double n2 = a.squaredNorm();
  const double t =
      theta >= prec ? theta / std::sin(theta) : 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0;
  return t * a;
}

double shaping(double d, double delta) {
  if (d <= 0.0) return 1.0;
  if (d >= delta) return 0.0;
  return 0.5 * (1.0 - std::cos(M_PI * (d / delta - 1.0)));
}

// A step whose inputs or result are not finite: the previous command is held.
void hold(double* mem, double* out) {
  mem[MEM_NONFINITE] += 1.0;
  mem[MEM_CONSECUTIVE_NONFINITE] += 1.0;
  mem[MEM_HAVE_J_PREV] = 0.0;  // the J history may be broken too
  const bool have_prev = mem[MEM_HAVE_PREV] != 0.0;
  for (int i = 0; i < 7; ++i) out[OUT_TAU + i] = have_prev ? mem[MEM_TAU_PREV + i] : 0.0;
}

// Rate- and then magnitude-limit tau into out[OUT_TAU...], counting where each limit acted.
void limit(const double* par, double* mem, double* out, const Vector7& tau_in) {
  double tau[7], diff[7], a[7];
  for (int i = 0; i < 7; ++i) tau[i] = tau_in[i];
  const bool have_prev = mem[MEM_HAVE_PREV] != 0.0;
  const double step = par[PAR_MAX_TORQUE_STEP];
  double largest = 0.0;
  bool nonfinite = false;
  if (have_prev) {
    bool nan = false;
    for (int i = 0; i < 7; ++i) {
      diff[i] = tau[i] - mem[MEM_TAU_PREV + i];
      a[i] = std::fabs(diff[i]);
      if (std::isnan(a[i])) nan = true;
      else if (a[i] > largest) largest = a[i];
    }
    if (!nan && largest > mem[MEM_MAX_STEP_DEMANDED]) mem[MEM_MAX_STEP_DEMANDED] = largest;
    nonfinite = nan || !(largest < std::numeric_limits<double>::infinity());
  } else {
    for (int i = 0; i < 7; ++i)
      if (!std::isfinite(tau[i])) nonfinite = true;
  }
  if (nonfinite) {  // NaN or inf anywhere (e.g. from q): never sent
    hold(mem, out);
    return;
  }
  mem[MEM_CONSECUTIVE_NONFINITE] = 0.0;
  if (have_prev && largest > step) {
    mem[MEM_RATE_CLIPPED] += 1.0;
    for (int i = 0; i < 7; ++i) {
      if (a[i] > step) mem[MEM_RATE_CLIPPED_JOINT + i] += 1.0;
      const double d = diff[i] < step ? diff[i] : step;
      tau[i] = mem[MEM_TAU_PREV + i] + (d > -step ? d : -step);
    }
  }
  double ratio = 0.0;
  for (int i = 0; i < 7; ++i) {
    a[i] = std::fabs(tau[i]) * (1.0 / par[PAR_TAU_MAX + i]);
    if (a[i] > ratio) ratio = a[i];
  }
  if (ratio > 1.0) {
    mem[MEM_TORQUE_CLIPPED] += 1.0;
    for (int i = 0; i < 7; ++i) {
      const double m = par[PAR_TAU_MAX + i];
      if (a[i] > 1.0) mem[MEM_TORQUE_CLIPPED_JOINT + i] += 1.0;
      tau[i] = tau[i] < m ? tau[i] : m;
      tau[i] = tau[i] > -m ? tau[i] : -m;
    }
    ratio = 1.0;
  }
  if (ratio > mem[MEM_MAX_TORQUE_RATIO]) mem[MEM_MAX_TORQUE_RATIO] = ratio;
  for (int i = 0; i < 7; ++i) {
    out[OUT_TAU + i] = tau[i];
    mem[MEM_TAU_PREV + i] = tau[i];
  }
  mem[MEM_HAVE_PREV] = 1.0;
}

// The law, given the model terms (M, bias, J, x, R) at q, dq.
void law(const double* par, double* mem, const Matrix7& M, const Vector7& bias, const Matrix67& J,
         const Vector3& x, const Matrix3& R, const Vector7& q, const Vector7& dq,
         const Vector3& x_d, const Matrix3& R_d, const Vector6& v_d, const Vector6& a_d,
         const Vector6& fd, const Vector6& fext, const Vector7& q_posture, bool feedforward,
         double* out) {
  const double dt = par[PAR_DT];

  const Vector6 twist = J * dq;
  Eigen::Map<Vector6>(out + OUT_TWIST) = twist;
  // J-dot q-dot by a backward difference of J over one step: (J - J_prev) q-dot
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J_prev(mem + MEM_J_PREV);
  Vector6 jd = Vector6::Zero();
  if (mem[MEM_HAVE_J_PREV] != 0.0) jd = (twist - J_prev * dq) * (1.0 / dt);
  J_prev = J;
  mem[MEM_HAVE_J_PREV] = 1.0;

  // Lambda = (J M^-1 J^T + eps I)^-1, the damped inverse; M^-1 J^T by a Cholesky solve
  const Eigen::LLT<Matrix7> llt(M);
  const Matrix76 minv_jt = llt.solve(J.transpose());
  Matrix6 lam_inv = J * minv_jt;
  lam_inv.diagonal().array() += par[PAR_LAMBDA_DAMPING];
  const Eigen::SelfAdjointEigenSolver<Matrix6> eig(lam_inv);
  const Matrix6 lam_sqrt = eig.operatorInverseSqrt();
  const Matrix6 lam = lam_sqrt * lam_sqrt;
  Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(out + OUT_LAMBDA) = lam;
  Eigen::Map<Vector6>(out + OUT_JDQ) = jd;
  const Vector6 ld = lam.diagonal();
  double fade = std::fmin(1.0, par[PAR_LAMBDA_MAX_T] / std::fmax(std::fmax(ld[0], ld[1]), ld[2]));
  fade = std::fmin(fade, par[PAR_LAMBDA_MAX_R] / std::fmax(std::fmax(ld[3], ld[4]), ld[5]));
  mem[MEM_INERTIA_FADE] = fade;

  // x~ (eq. 12) and its rate, world axes
  Vector6 err;
  err.head<3>() = x_d - x;
  err.tail<3>() = log3(R_d * R.transpose());
  const Vector6 derr = v_d - twist;
  // D_C = 2 zeta K^1/4 Lambda^1/2 K^1/4, or the fixed diagonal
  Matrix6 D;
  if (par[PAR_FIXED_DAMPING] != 0.0) {
    D = Eigen::Map<const Vector6>(par + PAR_D).asDiagonal();
  } else {
    D = lam_sqrt.cwiseProduct(
        Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(par + PAR_DAMPING_SCALE));
  }
  Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(out + OUT_DAMPING) = D;
  // null-space posture torque; its task-space part Lambda J M^-1 tau_ns is removed through u
  const Vector7 tau_ns = (q_posture - q) * par[PAR_K_NS] - dq * par[PAR_D_NS];
  Vector6 u = a_d - jd;
  if (fade < 1.0) u *= fade;
  u -= minv_jt.transpose() * tau_ns;

  // eqs. (13)-(16): the force terms c o f_d
  const Eigen::Map<const Vector6> K(par + PAR_K);
  const double fx = fd[0], fy = fd[1], fz = fd[2];
  const double fmag = std::sqrt(fx * fx + fy * fy + fz * fz);
  Vector6 c = Vector6::Zero();
  if (par[PAR_IMPLICIT] != 0.0) {
    // the Fig. 5 baseline: the set point carries f_d (x~ + K^-1 f_d), no force law
    err += fd.cwiseProduct(Eigen::Map<const Vector6>(par + PAR_K_INV));
    double ferr = 0.0;
    if (fmag > 1e-9) ferr = fmag - (fx * fext[0] + fy * fext[1] + fz * fext[2]) / fmag;
    mem[MEM_RHO] = 0.0;
    mem[MEM_FORCE_ERROR] = ferr;
  } else if (fmag > 1e-9) {
    const double nx = fx / fmag, ny = fy / fmag, nz = fz / fmag;
    const double beyond = -(nx * err[0] + ny * err[1] + nz * err[2]);
    const double rho = beyond <= 0.0 ? 1.0 : shaping(beyond, par[PAR_DELTA_FRC]);
    const double measured = nx * fext[0] + ny * fext[1] + nz * fext[2];
    Eigen::Map<Vector6>(out + OUT_ERROR) = err;
    if (!std::isfinite(measured)) {  // a bad sensor sample must not reach the integral
      hold(mem, out);
      return;
    }
    const double ferr = fmag - measured;
    if (rho > 0.5) {  // frozen while fading out (anti-windup across a contact loss)
      const double integral = mem[MEM_INTEGRAL] + par[PAR_KI] * ferr * dt;
      const double lim = par[PAR_INTEGRAL_LIMIT];
      mem[MEM_INTEGRAL] = integral > lim ? lim : integral < -lim ? -lim : integral;
    }
    const double prev = mem[MEM_HAVE_FILTERED] != 0.0 ? mem[MEM_FILTERED] : measured;
    const double filtered = prev + par[PAR_ALPHA_D] * (measured - prev);
    mem[MEM_FILTERED] = filtered;
    mem[MEM_HAVE_FILTERED] = 1.0;
    const double dmeas = (filtered - prev) / dt;
    const double pid = par[PAR_KP] * ferr + mem[MEM_INTEGRAL] - par[PAR_KD] * dmeas;
    const double mag = rho * ((feedforward ? fmag : 0.0) + pid);
    c.head<3>().setConstant(mag / fmag);
    c.tail<3>().setConstant(feedforward ? rho : 0.0);
    mem[MEM_RHO] = rho;
    mem[MEM_FORCE_ERROR] = ferr;
  } else {
    mem[MEM_INTEGRAL] = 0.0;
    mem[MEM_HAVE_FILTERED] = 0.0;
    c.tail<3>().setConstant(feedforward ? 1.0 : 0.0);
    mem[MEM_RHO] = 1.0;
    mem[MEM_FORCE_ERROR] = 0.0;
  }
  Eigen::Map<Vector6>(out + OUT_ERROR) = err;

  // eq. (11) with the force terms: f = Lambda u + K x~ + D x~-dot + c o f_d
  const Vector6 f = lam.transpose() * u + K.cwiseProduct(err) + D.transpose() * derr +
                    c.cwiseProduct(fd);
  Eigen::Map<Vector6>(out + OUT_WRENCH) = f;
  const Vector7 tau = J.transpose() * f + tau_ns + bias;  // + C q-dot (+ g)
  limit(par, mem, out, tau);
}

// The law with its own parameter, memory and output arrays (bound once, kept alive), and the
// chain whose dynamics it evaluates, if any: a step passes only the inputs.
class Law {
 public:
  Law(Buf par, Buf mem, Buf out) : par_(par), mem_(mem), out_(out) {
    buf(par_, PAR_SIZE);
    buf(mem_, MEM_SIZE);
    buf(out_, OUT_SIZE);
  }
  void use_chain(nb::object chain) {
    chain_ = chain.is_none() ? nullptr : &nb::cast<tskill::Chain&>(chain);
    chain_object_ = chain;  // keeps it alive
  }
  // one step with the chain's dynamics
  void step(const Vec& q_a, const Vec& dq_a, const Vec& xd_a, const Mat& Rd_a, const Vec& vd_a,
            const Vec& ad_a, const Vec& fd_a, const Vec& fext_a, const Vec& qp_a,
            bool feedforward) {
    if (chain_ == nullptr) throw nb::value_error("native law: no chain to take the dynamics from");
    const Vector7 q = vec<7>(q_a), dq = vec<7>(dq_a);
    chain_->update(q.data(), dq.data());
    using RowMatrix7 = Eigen::Matrix<double, 7, 7, Eigen::RowMajor>;
    using RowMatrix67 = Eigen::Matrix<double, 6, 7, Eigen::RowMajor>;
    using RowMatrix3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
    const tskill::Chain& c = *chain_;
    law(par_.data(), mem_.data(), Eigen::Map<const RowMatrix7>(c.M),
        Eigen::Map<const Vector7>(c.bias), Eigen::Map<const RowMatrix67>(c.J),
        Eigen::Map<const Vector3>(c.x), Eigen::Map<const RowMatrix3>(c.R), q, dq, vec<3>(xd_a),
        mat<3, 3>(Rd_a), vec<6>(vd_a), vec<6>(ad_a), vec<6>(fd_a), vec<6>(fext_a), vec<7>(qp_a),
        feedforward, out_.data());
  }
  // one step with the model terms given (another dynamics source)
  void step_with(const Mat& M_a, const Vec& bias_a, const Mat& J_a, const Vec& x_a,
                 const Mat& R_a, const Vec& q_a, const Vec& dq_a, const Vec& xd_a,
                 const Mat& Rd_a, const Vec& vd_a, const Vec& ad_a, const Vec& fd_a,
                 const Vec& fext_a, const Vec& qp_a, bool feedforward) {
    law(par_.data(), mem_.data(), mat<7, 7>(M_a), vec<7>(bias_a), mat<6, 7>(J_a), vec<3>(x_a),
        mat<3, 3>(R_a), vec<7>(q_a), vec<7>(dq_a), vec<3>(xd_a), mat<3, 3>(Rd_a), vec<6>(vd_a),
        vec<6>(ad_a), vec<6>(fd_a), vec<6>(fext_a), vec<7>(qp_a), feedforward, out_.data());
  }

 private:
  Buf par_, mem_, out_;
  tskill::Chain* chain_ = nullptr;
  nb::object chain_object_;
};

// A numpy view of one of the chain's buffers, kept alive by the chain's Python object.
nb::ndarray<nb::numpy, double> chain_view(nb::handle owner, double* data, std::initializer_list<size_t> shape) {
  return nb::ndarray<nb::numpy, double>(data, shape, owner);
}

}  // namespace

NB_MODULE(native_law, m) {
  m.doc() = "The force/impedance law of eqs. (10)-(16), one control step (see native_law.cpp).";
  nb::class_<tskill::Chain>(m, "Chain",
                            "A serial chain's dynamics by pinocchio's algorithms (native_chain.cpp)")
      .def(nb::init<Vec, Vec, Vec, Vec, Vec, Vec>(), nb::arg("parents"), nb::arg("axes"),
           nb::arg("placements"), nb::arg("inertias"), nb::arg("tip"), nb::arg("gravity"))
      .def("update",
           [](tskill::Chain& c, const Vec& q, const Vec& dq) {
             const Vector7 qv = vec<7>(q), dqv = vec<7>(dq);
             c.update(qv.data(), dqv.data());
           },
           nb::arg("q"), nb::arg("dq"))
      .def_prop_ro("M", [](nb::handle self) {
         return chain_view(self, nb::cast<tskill::Chain&>(self).M, {7, 7}); })
      .def_prop_ro("bias", [](nb::handle self) {
         return chain_view(self, nb::cast<tskill::Chain&>(self).bias, {7}); })
      .def_prop_ro("J", [](nb::handle self) {
         return chain_view(self, nb::cast<tskill::Chain&>(self).J, {6, 7}); })
      .def_prop_ro("x", [](nb::handle self) {
         return chain_view(self, nb::cast<tskill::Chain&>(self).x, {3}); })
      .def_prop_ro("R", [](nb::handle self) {
         return chain_view(self, nb::cast<tskill::Chain&>(self).R, {3, 3}); });
  nb::class_<Law>(m, "Law", "The law bound to its parameter, memory and output arrays")
      .def(nb::init<Buf, Buf, Buf>(), nb::arg("par"), nb::arg("mem"), nb::arg("out"))
      .def("use_chain", &Law::use_chain, nb::arg("chain").none())
      .def("step", &Law::step, nb::arg("q"), nb::arg("dq"), nb::arg("x_d"), nb::arg("R_d"),
           nb::arg("v_d"), nb::arg("a_d"), nb::arg("f_d"), nb::arg("f_ext"),
           nb::arg("q_posture"), nb::arg("feedforward"))
      .def("step_with", &Law::step_with, nb::arg("M"), nb::arg("bias"), nb::arg("J"),
           nb::arg("x"), nb::arg("R"), nb::arg("q"), nb::arg("dq"), nb::arg("x_d"),
           nb::arg("R_d"), nb::arg("v_d"), nb::arg("a_d"), nb::arg("f_d"), nb::arg("f_ext"),
           nb::arg("q_posture"), nb::arg("feedforward"));
#define TSKILL_EXPORT(name) m.attr(#name) = static_cast<int>(name)
  TSKILL_EXPORT(PAR_DT);
  TSKILL_EXPORT(PAR_ALPHA_D);
  TSKILL_EXPORT(PAR_K_NS);
  TSKILL_EXPORT(PAR_D_NS);
  TSKILL_EXPORT(PAR_KP);
  TSKILL_EXPORT(PAR_KI);
  TSKILL_EXPORT(PAR_KD);
  TSKILL_EXPORT(PAR_INTEGRAL_LIMIT);
  TSKILL_EXPORT(PAR_DELTA_FRC);
  TSKILL_EXPORT(PAR_MAX_TORQUE_STEP);
  TSKILL_EXPORT(PAR_IMPLICIT);
  TSKILL_EXPORT(PAR_FIXED_DAMPING);
  TSKILL_EXPORT(PAR_LAMBDA_DAMPING);
  TSKILL_EXPORT(PAR_LAMBDA_MAX_T);
  TSKILL_EXPORT(PAR_LAMBDA_MAX_R);
  TSKILL_EXPORT(PAR_K);
  TSKILL_EXPORT(PAR_K_INV);
  TSKILL_EXPORT(PAR_D);
  TSKILL_EXPORT(PAR_DAMPING_SCALE);
  TSKILL_EXPORT(PAR_TAU_MAX);
  TSKILL_EXPORT(PAR_SIZE);
  TSKILL_EXPORT(MEM_INTEGRAL);
  TSKILL_EXPORT(MEM_FILTERED);
  TSKILL_EXPORT(MEM_HAVE_FILTERED);
  TSKILL_EXPORT(MEM_HAVE_PREV);
  TSKILL_EXPORT(MEM_HAVE_J_PREV);
  TSKILL_EXPORT(MEM_CONSECUTIVE_NONFINITE);
  TSKILL_EXPORT(MEM_TORQUE_CLIPPED);
  TSKILL_EXPORT(MEM_RATE_CLIPPED);
  TSKILL_EXPORT(MEM_NONFINITE);
  TSKILL_EXPORT(MEM_MAX_TORQUE_RATIO);
  TSKILL_EXPORT(MEM_MAX_STEP_DEMANDED);
  TSKILL_EXPORT(MEM_RHO);
  TSKILL_EXPORT(MEM_INERTIA_FADE);
  TSKILL_EXPORT(MEM_FORCE_ERROR);
  TSKILL_EXPORT(MEM_TORQUE_CLIPPED_JOINT);
  TSKILL_EXPORT(MEM_RATE_CLIPPED_JOINT);
  TSKILL_EXPORT(MEM_TAU_PREV);
  TSKILL_EXPORT(MEM_J_PREV);
  TSKILL_EXPORT(MEM_SIZE);
  TSKILL_EXPORT(OUT_TAU);
  TSKILL_EXPORT(OUT_TWIST);
  TSKILL_EXPORT(OUT_ERROR);
  TSKILL_EXPORT(OUT_JDQ);
  TSKILL_EXPORT(OUT_WRENCH);
  TSKILL_EXPORT(OUT_LAMBDA);
  TSKILL_EXPORT(OUT_DAMPING);
  TSKILL_EXPORT(OUT_SIZE);
#undef TSKILL_EXPORT
}
