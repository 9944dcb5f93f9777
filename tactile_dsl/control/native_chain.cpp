// See native_chain.hpp.
#include "native_chain.hpp"

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <nanobind/nanobind.h>

#include <string>

namespace tskill {

constexpr int kJoints = 7;

struct ChainModel {
  pinocchio::Model model;
  pinocchio::Data data;
  pinocchio::FrameIndex tip = 0;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;
  Eigen::VectorXd q, dq;
};

namespace {

double at(const Chain::Vec& a, size_t i) {
  if (i >= a.shape(0)) throw nanobind::value_error("native chain: an array is too short");
  return a.data()[i * a.stride(0)];
}

pinocchio::SE3 placement(const Chain::Vec& a, size_t offset) {
  Eigen::Matrix3d rot;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rot(r, c) = at(a, offset + 3 * r + c);
  const Eigen::Vector3d t(at(a, offset + 9), at(a, offset + 10), at(a, offset + 11));
  return pinocchio::SE3(rot, t);
}

}  // namespace

Chain::Chain(const Vec& parents, const Vec& axes, const Vec& placements, const Vec& inertias,
             const Vec& tip, const Vec& gravity)
    : model_(std::make_unique<ChainModel>()) {
  if (parents.shape(0) != kJoints || axes.shape(0) != kJoints ||
      placements.shape(0) != 12 * kJoints || inertias.shape(0) != 10 * kJoints ||
      tip.shape(0) != 13 || gravity.shape(0) != 3)
    throw nanobind::value_error("native chain: expected 7 joints (see native_chain.hpp)");
  pinocchio::Model& m = model_->model;
  for (int j = 0; j < kJoints; ++j) {
    const int parent = static_cast<int>(at(parents, j));
    if (parent < 0 || parent > j) throw nanobind::value_error("native chain: bad parent");
    const int axis = static_cast<int>(at(axes, j));
    const pinocchio::SE3 place = placement(placements, 12 * j);
    const std::string name = "joint" + std::to_string(j + 1);
    pinocchio::JointIndex id;
    if (axis == 0) id = m.addJoint(parent, pinocchio::JointModelRX(), place, name);
    else if (axis == 1) id = m.addJoint(parent, pinocchio::JointModelRY(), place, name);
    else if (axis == 2) id = m.addJoint(parent, pinocchio::JointModelRZ(), place, name);
    else throw nanobind::value_error("native chain: a joint axis must be 0, 1 or 2");
    const size_t o = 10 * j;
    Eigen::Matrix3d inertia;
    inertia << at(inertias, o + 4), at(inertias, o + 5), at(inertias, o + 7),
        at(inertias, o + 5), at(inertias, o + 6), at(inertias, o + 8),
        at(inertias, o + 7), at(inertias, o + 8), at(inertias, o + 9);
    m.inertias[id] = pinocchio::Inertia(
        at(inertias, o), Eigen::Vector3d(at(inertias, o + 1), at(inertias, o + 2), at(inertias, o + 3)),
        inertia);
  }
  const int tip_joint = static_cast<int>(at(tip, 0));
  if (tip_joint < 1 || tip_joint > kJoints) throw nanobind::value_error("native chain: bad tip joint");
  Eigen::Matrix<double, 12, 1> tip_place;
  for (int i = 0; i < 12; ++i) tip_place[i] = at(tip, 1 + i);
  Eigen::Matrix3d rot;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rot(r, c) = tip_place[3 * r + c];
  model_->tip = m.addFrame(pinocchio::Frame(
      "tip", tip_joint, pinocchio::SE3(rot, tip_place.tail<3>()), pinocchio::OP_FRAME));
  m.gravity.linear(Eigen::Vector3d(at(gravity, 0), at(gravity, 1), at(gravity, 2)));
  model_->data = pinocchio::Data(m);
  model_->J.setZero(6, m.nv);
  model_->q.setZero(m.nq);
  model_->dq.setZero(m.nv);
}

Chain::~Chain() = default;

void Chain::update(const double* q, const double* dq) {
  ChainModel& c = *model_;
  const pinocchio::Model& m = c.model;
  pinocchio::Data& d = c.data;
  for (int i = 0; i < kJoints; ++i) {
    c.q[i] = q[i];
    c.dq[i] = dq[i];
  }
  // the passes the law needs, as the Python PinocchioDynamics runs them
  pinocchio::computeJointJacobians(m, d, c.q);
  pinocchio::crba(m, d, c.q);
  d.M.triangularView<Eigen::StrictlyLower>() = d.M.transpose().triangularView<Eigen::StrictlyLower>();
  pinocchio::nonLinearEffects(m, d, c.q, c.dq);
  pinocchio::updateFramePlacement(m, d, c.tip);
  c.J.setZero();
  pinocchio::getFrameJacobian(m, d, c.tip, pinocchio::LOCAL_WORLD_ALIGNED, c.J);
  const pinocchio::SE3& o = d.oMf[c.tip];
  for (int r = 0; r < 7; ++r) {
    bias[r] = d.nle[r];
    for (int k = 0; k < 7; ++k) M[7 * r + k] = d.M(r, k);
  }
  for (int r = 0; r < 6; ++r)
    for (int k = 0; k < 7; ++k) J[7 * r + k] = c.J(r, k);
  for (int r = 0; r < 3; ++r) {
    x[r] = o.translation()[r];
    for (int k = 0; k < 3; ++k) R[3 * r + k] = o.rotation()(r, k);
  }
}

}  // namespace tskill
