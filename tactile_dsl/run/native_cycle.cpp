// The run loop's per-cycle arithmetic, compiled: its measurements (the contact force and its
// statistics, the guards' counts, the tip in the task frame, the motion's envelope) and the
// recording row's base columns.
//
// The arithmetic the loop did in Python before (tests/run/test_native_cycle.py keeps it as the
// reference the tests hold this to), in the same order: the force |f| = sqrt(fx^2 + fy^2 + fz^2), the
// running maxima kept as Python's max(old, new) keeps them (a NaN never replaces a number), the
// joint envelope as numpy's minimum and maximum keep it (a NaN does), the tip in the task frame
// R_t^T (x - p), the row's vectors rotated into it, its orientation q_t-bar * q. Sums of
// products are plain left-to-right sums here, where numpy's products (BLAS) may round the last
// bit otherwise.
//
// Contract with the Python side: every bound array is float64 and C-contiguous (anything else
// is refused at construction, a TypeError, not copied), bound once and kept alive here (the backend's state arrays, the controller's twist and
// f_d, the loop's quaternion buffer, the recording's row), so that a call passes scalars and
// the arrays that change identity between cycles (x_d, a table's row; J, some dynamics' own);
// `tally` holds the statistics at the offsets exported below (T_*). No array is allocated per
// cycle (nanobind makes a small handle for each array argument of a call).

#include <cmath>
#include <cstdint>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

namespace nb = nanobind;

namespace {

enum Tally : int {
  T_FORCE = 0,           // this cycle's contact force |f| [N]
  T_MAX_FORCE = 1,       // [N]
  T_N_CONTACT = 2,       // cycles above the contact threshold
  T_SUM_CONTACT = 3,     // [N]
  T_N_APPLY = 4,         // cycles applying force (P2)
  T_SUM_APPLY = 5,       // [N]
  T_SQ_APPLY = 6,        // [N^2]
  T_OVER = 7,            // cycles in a row above the force limit
  T_N_OVER = 8,          // cycles above it in all
  T_MOMENT_MAX = 9,      // [Nm]
  T_SPEED_MAX = 10,      // the tip's [m/s]
  T_ANGULAR_MAX = 11,    // [rad/s]
  T_FD_NORM = 12,        // this cycle's |f_d| (force part) [N]
  T_LOCAL = 13,          // 3: the tip in the task frame [m]
  T_Q_MIN = 16,          // 7 [rad]
  T_Q_MAX = 23,          // 7 [rad]
  T_DQ_MAX = 30,         // 7 [rad/s]
  T_TAU_EXT_MAX = 37,    // 7: |J^T f| [Nm]
  T_SIZE = 44,
};

// what guard() returns
enum Verdict : int {
  GUARD_OK = 0,
  GUARD_FORCE = 1,      // the force stayed above its limit for over_steps cycles
  GUARD_WORKSPACE = 2,  // the tip left the workspace box
};

// the recording row's base columns (tactile_dsl.recording.BASE_COLUMNS)
constexpr int ROW_BASE = 39;

using Vec = nb::ndarray<const double, nb::ndim<1>, nb::device::cpu>;
using Mat = nb::ndarray<const double, nb::ndim<2>, nb::device::cpu>;
using Buf = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

double* bound(Buf& a, size_t n, const char* what) {
  if (a.shape(0) < n) throw nb::value_error(what);
  return a.data();
}

// Python's max(a, b) of floats: b only when it is greater (NaN never replaces a)
inline double py_max(double a, double b) { return b > a ? b : a; }
// numpy's minimum and maximum: NaN wherever either is NaN
inline double np_min(double a, double b) { return (a != a || b != b) ? NAN : (b < a ? b : a); }
inline double np_max(double a, double b) { return (a != a || b != b) ? NAN : (b > a ? b : a); }

class Cycle {
 public:
  Cycle(Buf tally, Buf x, Buf wrench, Buf q, Buf dq, Buf twist, Buf f_d, Buf quat, Buf row,
        const Vec& task_position, const Vec& task_quaternion, const Mat& task_rotation,
        const Vec& box_low,
        const Vec& box_high, double force_limit, double contact_force, int over_steps)
      : tally_a_(tally), x_a_(x), wrench_a_(wrench), q_a_(q), dq_a_(dq), twist_a_(twist),
        fd_a_(f_d), quat_a_(quat), row_a_(row), force_limit_(force_limit),
        contact_force_(contact_force), over_steps_(over_steps) {
    tally_ = bound(tally_a_, T_SIZE, "cycle: tally too short");
    x_ = bound(x_a_, 3, "cycle: x needs 3 values");
    wrench_ = bound(wrench_a_, 6, "cycle: the wrench needs 6 values");
    q_ = bound(q_a_, 7, "cycle: q needs 7 values");
    dq_ = bound(dq_a_, 7, "cycle: dq needs 7 values");
    twist_ = bound(twist_a_, 6, "cycle: the twist needs 6 values");
    fd_ = bound(fd_a_, 6, "cycle: f_d needs 6 values");
    quat_ = bound(quat_a_, 4, "cycle: the quaternion needs 4 values");
    row_ = row_a_.shape(0) == 0 ? nullptr : bound(row_a_, ROW_BASE, "cycle: row too short");
    if (task_position.shape(0) != 3 || task_quaternion.shape(0) != 4 ||
        task_rotation.shape(0) != 3 || task_rotation.shape(1) != 3 || box_low.shape(0) != 3 ||
        box_high.shape(0) != 3)
      throw nb::value_error("cycle: p_t and the box are 3-vectors, q_t 4, R_t 3 x 3");
    const double* qt = task_quaternion.data();
    const int64_t qs = task_quaternion.stride(0);
    conj_[0] = qt[0];  // q_t-bar
    for (int i = 1; i < 4; ++i) conj_[i] = -qt[i * qs];
    for (int i = 0; i < 3; ++i) {
      p_[i] = task_position.data()[i * task_position.stride(0)];
      lo_[i] = box_low.data()[i * box_low.stride(0)];
      hi_[i] = box_high.data()[i * box_high.stride(0)];
      for (int j = 0; j < 3; ++j)
        rt_[i][j] = task_rotation.data()[i * task_rotation.stride(0) + j * task_rotation.stride(1)];
    }
  }

  // the contact force and its statistics, before the commander's step
  double pre() {
    const double* w = wrench_;
    const double force = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    double* t = tally_;
    t[T_FORCE] = force;
    t[T_MAX_FORCE] = py_max(t[T_MAX_FORCE], force);
    if (force > contact_force_) {
      t[T_N_CONTACT] += 1.0;
      t[T_SUM_CONTACT] += force;
    }
    return force;
  }

  // after the commander's step: the force while applying, the tip in the task frame, the
  // guards' counts; which guard, if any, ends the run
  int guard(bool applying) {
    double* t = tally_;
    const double force = t[T_FORCE];
    if (applying) {
      t[T_N_APPLY] += 1.0;
      t[T_SUM_APPLY] += force;
      t[T_SQ_APPLY] += force * force;
    }
    const double d0 = x_[0] - p_[0], d1 = x_[1] - p_[1], d2 = x_[2] - p_[2];
    double* local = t + T_LOCAL;
    for (int j = 0; j < 3; ++j) local[j] = d0 * rt_[0][j] + d1 * rt_[1][j] + d2 * rt_[2][j];
    if (force > force_limit_) {
      t[T_OVER] += 1.0;
      t[T_N_OVER] += 1.0;
    } else {
      t[T_OVER] = 0.0;
    }
    if (t[T_OVER] >= over_steps_) return GUARD_FORCE;
    for (int j = 0; j < 3; ++j)
      if (!(lo_[j] <= local[j] && local[j] <= hi_[j])) return GUARD_WORKSPACE;
    return GUARD_OK;
  }

  // after the law's step: |f_d| and the motion's envelope (J (6, 7) the tip Jacobian the law
  // used, world axes); returns |f_d|
  double post(const Mat& J) {
    if (J.shape(0) != 6 || J.shape(1) != 7) throw nb::value_error("cycle: J is 6 x 7");
    double* t = tally_;
    const double* fd = fd_;
    const double fd_norm = std::sqrt(fd[0] * fd[0] + fd[1] * fd[1] + fd[2] * fd[2]);
    t[T_FD_NORM] = fd_norm;
    const double* jp = J.data();
    const int64_t s0 = J.stride(0), s1 = J.stride(1);
    for (int j = 0; j < 7; ++j) {
      t[T_Q_MIN + j] = np_min(t[T_Q_MIN + j], q_[j]);
      t[T_Q_MAX + j] = np_max(t[T_Q_MAX + j], q_[j]);
      t[T_DQ_MAX + j] = np_max(t[T_DQ_MAX + j], std::fabs(dq_[j]));
      double e = 0.0;
      for (int i = 0; i < 6; ++i) e += wrench_[i] * jp[i * s0 + j * s1];
      t[T_TAU_EXT_MAX + j] = np_max(t[T_TAU_EXT_MAX + j], std::fabs(e));
    }
    const double* w = wrench_;
    t[T_MOMENT_MAX] = py_max(t[T_MOMENT_MAX], std::sqrt(w[3] * w[3] + w[4] * w[4] + w[5] * w[5]));
    const double* v = twist_;
    t[T_SPEED_MAX] = py_max(t[T_SPEED_MAX], std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
    t[T_ANGULAR_MAX] = py_max(t[T_ANGULAR_MAX], std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5]));
    return fd_norm;
  }

  // the recording row's base columns at time t [s]: x_d (3,) the set point [m], tau (7,) the
  // command [Nm], the active primitive, mu and rho (the task state's columns are the caller's)
  void row(double time, const Vec& x_d, const Vec& tau, double primitive, double mu, double rho) {
    if (row_ == nullptr) throw nb::value_error("cycle: made without a row");
    if (x_d.shape(0) != 3 || tau.shape(0) != 7) throw nb::value_error("cycle: x_d 3, tau 7");
    double* r = row_;
    r[0] = time;
    const double* local = tally_ + T_LOCAL;
    r[1] = local[0];
    r[2] = local[1];
    r[3] = local[2];
    const double w0 = conj_[0], x0 = conj_[1], y0 = conj_[2], z0 = conj_[3];
    const double w1 = quat_[0], x1 = quat_[1], y1 = quat_[2], z1 = quat_[3];
    r[4] = w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1;
    r[5] = w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1;
    r[6] = w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1;
    r[7] = w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1;
    // seven world 3-vectors, each v -> (R_t^T v)^T: the twist, the wrench, f_d, x_d - p
    double vectors[7][3];
    for (int i = 0; i < 3; ++i) {
      vectors[0][i] = twist_[i];
      vectors[1][i] = twist_[3 + i];
      vectors[2][i] = wrench_[i];
      vectors[3][i] = wrench_[3 + i];
      vectors[4][i] = fd_[i];
      vectors[5][i] = fd_[3 + i];
      vectors[6][i] = x_d.data()[i * x_d.stride(0)] - p_[i];
    }
    for (int k = 0; k < 7; ++k)
      for (int j = 0; j < 3; ++j)
        r[8 + 3 * k + j] =
            vectors[k][0] * rt_[0][j] + vectors[k][1] * rt_[1][j] + vectors[k][2] * rt_[2][j];
    for (int j = 0; j < 7; ++j) r[29 + j] = tau.data()[j * tau.stride(0)];
    r[36] = primitive;
    r[37] = mu;
    r[38] = rho;
  }

 private:
  Buf tally_a_, x_a_, wrench_a_, q_a_, dq_a_, twist_a_, fd_a_, quat_a_, row_a_;
  double *tally_, *x_, *wrench_, *q_, *dq_, *twist_, *fd_, *quat_, *row_;
  double p_[3], lo_[3], hi_[3], rt_[3][3];
  double conj_[4];  // q_t-bar: the task frame's orientation, conjugated
  double force_limit_, contact_force_;
  int over_steps_;
};

}  // namespace

NB_MODULE(native_cycle, m) {
  m.doc() = "The run loop's per-cycle arithmetic: measurements and the recording row.";
  nb::class_<Cycle>(m, "Cycle", "The loop's per-cycle arithmetic, bound to its arrays")
      .def(nb::init<Buf, Buf, Buf, Buf, Buf, Buf, Buf, Buf, Buf, const Vec&, const Vec&,
                    const Mat&, const Vec&, const Vec&, double, double, int>(),
           // the bound arrays as they are (float64, C-contiguous), never a converted copy:
           // a copy would be bound instead and read, stale, for the rest of the run
           nb::arg("tally").noconvert(), nb::arg("x").noconvert(), nb::arg("wrench").noconvert(),
           nb::arg("q").noconvert(), nb::arg("dq").noconvert(), nb::arg("twist").noconvert(),
           nb::arg("f_d").noconvert(), nb::arg("quat").noconvert(), nb::arg("row").noconvert(),
           nb::arg("task_position"), nb::arg("task_quaternion"), nb::arg("task_rotation"),
           nb::arg("box_low"),
           nb::arg("box_high"), nb::arg("force_limit"), nb::arg("contact_force"),
           nb::arg("over_steps"))
      .def("pre", &Cycle::pre)
      .def("guard", &Cycle::guard, nb::arg("applying"))
      .def("post", &Cycle::post, nb::arg("J"))
      .def("row", &Cycle::row, nb::arg("t"), nb::arg("x_d"), nb::arg("tau"), nb::arg("primitive"),
           nb::arg("mu"), nb::arg("rho"));
#define TSKILL_EXPORT(name) m.attr(#name) = static_cast<int>(name)
  TSKILL_EXPORT(T_FORCE);
  TSKILL_EXPORT(T_MAX_FORCE);
  TSKILL_EXPORT(T_N_CONTACT);
  TSKILL_EXPORT(T_SUM_CONTACT);
  TSKILL_EXPORT(T_N_APPLY);
  TSKILL_EXPORT(T_SUM_APPLY);
  TSKILL_EXPORT(T_SQ_APPLY);
  TSKILL_EXPORT(T_OVER);
  TSKILL_EXPORT(T_N_OVER);
  TSKILL_EXPORT(T_MOMENT_MAX);
  TSKILL_EXPORT(T_SPEED_MAX);
  TSKILL_EXPORT(T_ANGULAR_MAX);
  TSKILL_EXPORT(T_FD_NORM);
  TSKILL_EXPORT(T_LOCAL);
  TSKILL_EXPORT(T_Q_MIN);
  TSKILL_EXPORT(T_Q_MAX);
  TSKILL_EXPORT(T_DQ_MAX);
  TSKILL_EXPORT(T_TAU_EXT_MAX);
  TSKILL_EXPORT(T_SIZE);
  TSKILL_EXPORT(GUARD_OK);
  TSKILL_EXPORT(GUARD_FORCE);
  TSKILL_EXPORT(GUARD_WORKSPACE);
  TSKILL_EXPORT(ROW_BASE);
#undef TSKILL_EXPORT
}
