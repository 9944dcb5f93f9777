// A serial chain's dynamics for the compiled control step: pinocchio's algorithms (forward
// kinematics with the joint Jacobians, CRBA, the non-linear effects) on a model built from the
// numbers of the controller's pinocchio model, so that a step needs no call back into Python.
// The outputs are row-major buffers (numpy's order): M (7x7) [kg m^2], the bias C(q, dq) dq
// (+ g(q) when the gravity given is not zero) (7) [Nm], the tip Jacobian in world axes, twists
// [v; w] of the tip point (pinocchio's LOCAL_WORLD_ALIGNED) (6x7), the tip position (3) [m] and
// rotation (3x3). Only pinocchio's headers are used (the algorithms are instantiated here).
#pragma once

#include <memory>

#include <nanobind/ndarray.h>

namespace tskill {

struct ChainModel;

class Chain {
 public:
  using Vec = nanobind::ndarray<const double, nanobind::ndim<1>, nanobind::device::cpu>;
  // parents (7): each joint's parent joint (0: the base); axes (7): 0, 1, 2 for a revolute
  // joint about its x, y or z axis; placements (7 x 12, row-major): each joint's placement in
  // its parent, the rotation row by row then the translation [m]; inertias (7 x 10): the mass
  // [kg], the centre of mass in the joint's frame [m], the rotational inertia about the centre
  // of mass (xx, xy, yy, xz, yz, zz) [kg m^2]; tip (13): the parent joint, then the placement
  // in it as above; gravity (3) [m/s^2], world.
  Chain(const Vec& parents, const Vec& axes, const Vec& placements, const Vec& inertias,
        const Vec& tip, const Vec& gravity);
  ~Chain();
  Chain(const Chain&) = delete;
  Chain& operator=(const Chain&) = delete;

  // Evaluate at joint angles q (7) [rad] and velocities dq (7) [rad/s] into the buffers.
  void update(const double* q, const double* dq);

  double M[49] = {};
  double bias[7] = {};
  double J[42] = {};
  double x[3] = {};
  double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

 private:
  std::unique_ptr<ChainModel> model_;
};

}  // namespace tskill
