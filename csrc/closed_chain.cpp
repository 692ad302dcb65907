// The closed-chain hot path on Pinocchio's C++ API (planar_pm._compiled).
//
// One ClosedChain per robot: the open chain's pinocchio::Model (handed over
// from Python by Pinocchio's own serialisation, so that no URDF parser is
// needed here), the 3d loops with the closure rows the Python core kept, and
// the actuated / dependent index sets. It does what the Python reference
// (planar_pm/core/robot.py, closure.py) does, step for step:
//
//   assemble:          Newton on the kept closure rows over the dependent
//                      coordinates, each step halved until the max-norm of
//                      the rows falls; the full residual (every row) checked
//                      at the end;
//   inverse_dynamics:  v = W qd_a from the LU of G_u; the drift of a trial
//                      [qdd_a; 0] from the frames' classical accelerations;
//                      qdd_u = -G_u^-1 (drift); tau = RNEA(q, v, qdd);
//                      tau_a = tau_oa - G_a^T G_u^-T tau_ou   (paper eqs. 18-27);
//   forward_dynamics:  M_a = W^T M_o W (CRBA, eq. 27) and the bias
//                      C_a qd_a + g_a (inverse dynamics at qdd_a = 0), then
//                      qdd_a = M_a^-1 (tau_a - bias) by Cholesky.
//
//   dynamics:          at an assembled q: W, Wdot (G_u Wdot_u = -Gdot W, from the
//                      frames' Jacobian time variations), M_o (CRBA), C_o
//                      (computeCoriolisMatrix), M_a, C_a = W^T M_o Wdot + W^T C_o W
//                      and g_a = W^T g_o (eq. 27).
//
// Failures (no convergence, a singular G_u) return a status instead of
// throwing: the Python side then runs its own path, which raises the
// library's error with every detail, so both paths fail alike.

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/serialization/model.hpp>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

namespace nb = nanobind;
namespace pin = pinocchio;

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using RefVec = nb::DRef<const Eigen::VectorXd>;

namespace {

constexpr double kFloorTol = 1e-11;  // FLOOR_TOL of planar_pm.core.robot
constexpr double kPivotRatio = 1e-10;  // LU_PIVOT_RATIO of planar_pm.core.closure

struct Loop {
  pin::FrameIndex a, b;
  std::vector<int> rows;  // kept rows of p_a - p_b (0: x, 1: y, 2: z)
  int first;              // first of its rows in the stacked kept rows
  std::vector<int> cols_a, cols_b;  // v indices of the joints supporting each frame
};

class ClosedChain {
 public:
  ClosedChain(const std::string& model_text, const std::vector<std::tuple<int, int, std::vector<int>>>& loops,
              const std::vector<int>& active, const std::vector<int>& dependent)
      : active_(active), dependent_(dependent) {
    model_.loadFromString(model_text);
    data_ = pin::Data(model_);
    int k = 0;
    for (const auto& [a, b, rows] : loops) {
      Loop lp{static_cast<pin::FrameIndex>(a), static_cast<pin::FrameIndex>(b), rows, k, {}, {}};
      lp.cols_a = support(lp.a);
      lp.cols_b = support(lp.b);
      loops_.push_back(lp);
      k += static_cast<int>(rows.size());
    }
    rank_ = k;
    if (rank_ != static_cast<int>(dependent_.size()))
      throw std::invalid_argument("the kept closure rows must be as many as the dependent coordinates");
    G_.resize(rank_, model_.nv);
  }

  int nq() const { return model_.nq; }
  int nv() const { return model_.nv; }

  // Newton on the kept rows; returns (q, status): 0 converged, 1 no convergence,
  // 2 singular G_u, 3 a removed row not closed.
  std::tuple<Vec, int> assemble(RefVec q_a, RefVec q_guess, double tol, int max_iter) {
    Vec q = q_guess;
    for (size_t i = 0; i < active_.size(); ++i) q[active_[i]] = q_a[i];
    int status = newton(q, tol, max_iter);
    return {q, status};
  }

  // (tau_a, q, status) at (q_a, qd_a, qdd_a), assembled from q_guess.
  std::tuple<Vec, Vec, int> inverse_dynamics(RefVec q_a, RefVec qd_a, RefVec qdd_a, RefVec q_guess, double tol,
                                             int max_iter) {
    Vec q = q_guess;
    const int na = static_cast<int>(active_.size());
    for (int i = 0; i < na; ++i) q[active_[i]] = q_a[i];
    int status = newton(q, tol, max_iter);
    Vec tau_a = Vec::Zero(na);
    if (status != 0) return {tau_a, q, status};
    status = projected_id(q, qd_a, qdd_a, tau_a);
    return {tau_a, q, status};
  }

  // Inverse dynamics of N assembled states at once: rows of Q (N, nq), QD_a and
  // QDD_a (N, n_a); returns tau_a (N, n_a) and a status per row (0 or 2).
  std::tuple<Mat, Eigen::VectorXi> inverse_dynamics_batch(nb::DRef<const Mat> Q, nb::DRef<const Mat> QD,
                                                          nb::DRef<const Mat> QDD) {
    const int n = static_cast<int>(Q.rows()), na = static_cast<int>(active_.size());
    Mat out = Mat::Zero(n, na);
    Eigen::VectorXi status = Eigen::VectorXi::Zero(n);
    Vec q, tau(na);
    for (int k = 0; k < n; ++k) {
      q = Q.row(k).transpose();
      status[k] = projected_id(q, QD.row(k).transpose(), QDD.row(k).transpose(), tau);
      out.row(k) = tau.transpose();
    }
    return {out, status};
  }

 private:
  // tau_a at an assembled q (the part of inverse_dynamics after assembly); 2: singular G_u.
  int projected_id(const Vec& q, const Eigen::Ref<const Vec>& qd_a, const Eigen::Ref<const Vec>& qdd_a,
                   Vec& tau_a) {
    const int na = static_cast<int>(active_.size());
    jacobian(q);  // G at the assembled q, and the joint placements
    Mat Gu(rank_, rank_), Ga(rank_, na);
    for (int j = 0; j < rank_; ++j) Gu.col(j) = G_.col(dependent_[j]);
    for (int j = 0; j < na; ++j) Ga.col(j) = G_.col(active_[j]);
    Eigen::PartialPivLU<Mat> lu(Gu);
    if (!pivots_ok(lu)) return 2;
    Vec v(model_.nv), a(model_.nv);
    for (int i = 0; i < na; ++i) v[active_[i]] = qd_a[i];
    Vec vu = lu.solve(-(Ga * qd_a));
    for (int j = 0; j < rank_; ++j) v[dependent_[j]] = vu[j];
    for (int i = 0; i < na; ++i) a[active_[i]] = qdd_a[i];
    for (int j = 0; j < rank_; ++j) a[dependent_[j]] = 0.0;
    pin::forwardKinematics(model_, data_, q, v, a);
    Vec drift(rank_);
    for (const Loop& lp : loops_) {
      const auto acc_a = pin::getFrameClassicalAcceleration(model_, data_, lp.a, pin::LOCAL_WORLD_ALIGNED);
      const auto acc_b = pin::getFrameClassicalAcceleration(model_, data_, lp.b, pin::LOCAL_WORLD_ALIGNED);
      const Eigen::Vector3d d = acc_a.linear() - acc_b.linear();
      for (size_t r = 0; r < lp.rows.size(); ++r) drift[lp.first + static_cast<int>(r)] = d[lp.rows[r]];
    }
    Vec au = lu.solve(-drift);
    for (int j = 0; j < rank_; ++j) a[dependent_[j]] = au[j];
    const Vec& tau = pin::rnea(model_, data_, q, v, a);
    Vec tau_u(rank_);
    for (int j = 0; j < rank_; ++j) tau_u[j] = tau[dependent_[j]];
    Vec lam = lu.transpose().solve(tau_u);
    tau_a.resize(na);
    for (int i = 0; i < na; ++i) tau_a[i] = tau[active_[i]];
    tau_a -= Ga.transpose() * lam;
    return 0;
  }

 public:

  // (W, Wdot, M_o, C_o, M_a, C_a, g_a, status) at an assembled q and qd_a; 2: singular G_u.
  std::tuple<Mat, Mat, Mat, Mat, Mat, Mat, Vec, int> dynamics(RefVec q_in, RefVec qd_a) {
    const int na = static_cast<int>(active_.size()), nv = model_.nv;
    const Vec q = q_in;
    jacobian(q);
    Mat Gu(rank_, rank_), Ga(rank_, na);
    for (int j = 0; j < rank_; ++j) Gu.col(j) = G_.col(dependent_[j]);
    for (int j = 0; j < na; ++j) Ga.col(j) = G_.col(active_[j]);
    Eigen::PartialPivLU<Mat> lu(Gu);
    Mat W = Mat::Zero(nv, na), Wd = Mat::Zero(nv, na);
    if (!pivots_ok(lu)) return {W, Wd, Mat(), Mat(), Mat(), Mat(), Vec(), 2};
    const Mat Wu = lu.solve(-Ga);
    for (int i = 0; i < na; ++i) W(active_[i], i) = 1.0;
    for (int j = 0; j < rank_; ++j) W.row(dependent_[j]) = Wu.row(j);
    const Vec v = W * qd_a;
    pin::computeJointJacobiansTimeVariation(model_, data_, q, v);
    Mat Gd = Mat::Zero(rank_, nv);
    pin::Data::Matrix6x dJa(6, nv), dJb(6, nv);
    for (const Loop& lp : loops_) {
      dJa.setZero();
      dJb.setZero();
      pin::getFrameJacobianTimeVariation(model_, data_, lp.a, pin::LOCAL_WORLD_ALIGNED, dJa);
      pin::getFrameJacobianTimeVariation(model_, data_, lp.b, pin::LOCAL_WORLD_ALIGNED, dJb);
      for (size_t k = 0; k < lp.rows.size(); ++k)
        Gd.row(lp.first + static_cast<int>(k)) = dJa.row(lp.rows[k]) - dJb.row(lp.rows[k]);
    }
    const Mat Wdu = lu.solve(-(Gd * W));
    for (int j = 0; j < rank_; ++j) Wd.row(dependent_[j]) = Wdu.row(j);
    pin::crba(model_, data_, q);
    data_.M.triangularView<Eigen::StrictlyLower>() = data_.M.transpose().triangularView<Eigen::StrictlyLower>();
    const Mat M = data_.M;
    const Mat C = pin::computeCoriolisMatrix(model_, data_, q, v);
    const Vec g = pin::computeGeneralizedGravity(model_, data_, q);
    const Mat MW = M * W;
    const Mat Ma = W.transpose() * MW;
    const Mat Ca = MW.transpose() * Wd + W.transpose() * (C * W);
    const Vec ga = W.transpose() * g;
    return {W, Wd, M, C, Ma, Ca, ga, 0};
  }

  // (qdd_a, q, status) for the efforts tau_a at (q_a, qd_a), assembled from q_guess:
  // qdd_a = M_a^-1 (tau_a - C_a qd_a - g_a), M_a = W^T M_o W (CRBA), the bias by the
  // projected RNEA at qdd_a = 0. Status 4: M_a numerically singular (the Python
  // path then raises SingularConfigurationError).
  std::tuple<Vec, Vec, int> forward_dynamics(RefVec q_a, RefVec qd_a, RefVec tau_a, RefVec q_guess, double tol,
                                             int max_iter) {
    const int na = static_cast<int>(active_.size());
    const Vec zero = Vec::Zero(na);
    auto [bias, q, status] = inverse_dynamics(q_a, qd_a, zero, q_guess, tol, max_iter);
    Vec qdd = Vec::Zero(na);
    if (status != 0) return {qdd, q, status};
    // W = dq/dq_a from the LU of G_u at q (G_ is the Jacobian at q from inverse_dynamics)
    Mat Gu(rank_, rank_), Ga(rank_, na);
    for (int j = 0; j < rank_; ++j) Gu.col(j) = G_.col(dependent_[j]);
    for (int j = 0; j < na; ++j) Ga.col(j) = G_.col(active_[j]);
    const Mat Wu = Eigen::PartialPivLU<Mat>(Gu).solve(-Ga);
    Mat W = Mat::Zero(model_.nv, na);
    for (int i = 0; i < na; ++i) W(active_[i], i) = 1.0;
    for (int j = 0; j < rank_; ++j) W.row(dependent_[j]) = Wu.row(j);
    pin::crba(model_, data_, q);
    data_.M.triangularView<Eigen::StrictlyLower>() = data_.M.transpose().triangularView<Eigen::StrictlyLower>();
    const Mat Ma = W.transpose() * data_.M * W;
    Eigen::LLT<Mat> llt(Ma);
    if (llt.info() != Eigen::Success) return {qdd, q, 4};
    const Vec d = Mat(llt.matrixU()).diagonal().cwiseAbs();
    const double ratio = d.maxCoeff() > 0.0 ? std::pow(d.minCoeff() / d.maxCoeff(), 2) : 0.0;
    if (ratio <= 1e-12) return {qdd, q, 4};  // the threshold of State.forward_dynamics
    qdd = llt.solve(tau_a - bias);
    return {qdd, q, 0};
  }

 private:
  bool pivots_ok(const Eigen::PartialPivLU<Mat>& lu) const {
    const Vec d = lu.matrixLU().diagonal().cwiseAbs();
    if (d.size() == 0) return true;
    const double top = d.maxCoeff();
    return top > 0.0 && d.minCoeff() / top >= kPivotRatio;
  }

  // The kept rows of the residual at the frame placements in data_, and their max-norm.
  double selected_residual(Vec& r) {
    r.resize(rank_);
    for (const Loop& lp : loops_) {
      const Eigen::Vector3d d = data_.oMf[lp.a].translation() - data_.oMf[lp.b].translation();
      for (size_t k = 0; k < lp.rows.size(); ++k) r[lp.first + static_cast<int>(k)] = d[lp.rows[k]];
    }
    return r.size() ? r.cwiseAbs().maxCoeff() : 0.0;
  }

  double full_residual() {
    double worst = 0.0;
    for (const Loop& lp : loops_) {
      const Eigen::Vector3d d = data_.oMf[lp.a].translation() - data_.oMf[lp.b].translation();
      worst = std::max(worst, d.cwiseAbs().maxCoeff());
    }
    return worst;
  }

  std::vector<int> support(pin::FrameIndex f) const {
    std::vector<int> cols;
    for (pin::JointIndex j : model_.supports[model_.frames[f].parentJoint])
      if (j > 0) cols.push_back(model_.joints[j].idx_v());
    return cols;
  }

  // G: the kept rows of J_a - J_b, the frames' origin velocities in world
  // axes (LOCAL_WORLD_ALIGNED linear rows). From the joint Jacobians in the
  // world frame, column j of a point p's velocity is J_j.linear + J_j.angular x p
  // for the joints supporting it: the same numbers as getFrameJacobian's,
  // without forming two 6 x nv matrices per loop.
  void jacobian(const Vec& q) {
    pin::computeJointJacobians(model_, data_, q);
    G_.setZero();
    for (const Loop& lp : loops_) {
      pin::updateFramePlacement(model_, data_, lp.a);
      pin::updateFramePlacement(model_, data_, lp.b);
      add_point_columns(lp, lp.cols_a, data_.oMf[lp.a].translation(), 1.0);
      add_point_columns(lp, lp.cols_b, data_.oMf[lp.b].translation(), -1.0);
    }
  }

  void add_point_columns(const Loop& lp, const std::vector<int>& cols, const Eigen::Vector3d& p, double sign) {
    for (int c : cols) {
      const auto Jc = data_.J.col(c);
      const Eigen::Vector3d vel = Jc.head<3>() + Jc.tail<3>().cross(p);
      for (size_t k = 0; k < lp.rows.size(); ++k) G_(lp.first + static_cast<int>(k), c) += sign * vel[lp.rows[k]];
    }
  }

  // Joint placements, and the placements of the loops' frames only (a robot's
  // URDF has many more frames than loops; updating them all doubles the cost).
  void place(const Vec& q) {
    pin::forwardKinematics(model_, data_, q);
    for (const Loop& lp : loops_) {
      pin::updateFramePlacement(model_, data_, lp.a);
      pin::updateFramePlacement(model_, data_, lp.b);
    }
  }

  int newton(Vec& q, double tol, int max_iter) {
    Vec r, rn;
    place(q);
    double res = selected_residual(r);
    int it = 0, status = 1;
    Mat Gu(rank_, rank_);
    while (true) {
      if (res <= tol) {
        status = 0;
        break;
      }
      if (it == max_iter) break;
      jacobian(q);
      for (int j = 0; j < rank_; ++j) Gu.col(j) = G_.col(dependent_[j]);
      Eigen::PartialPivLU<Mat> lu(Gu);
      if (lu.matrixLU().diagonal().cwiseAbs().minCoeff() == 0.0) {
        status = 2;
        break;
      }
      const Vec step = lu.solve(r);
      double t = 1.0;
      bool descended = false;
      Vec qn;
      double res_n = res;
      for (int h = 0; h < 30; ++h) {
        qn = q;
        for (int j = 0; j < rank_; ++j) qn[dependent_[j]] -= t * step[j];
        place(qn);
        res_n = selected_residual(rn);
        if (res_n < res || res_n <= tol) {
          descended = true;
          break;
        }
        t *= 0.5;
      }
      if (!descended) {
        place(q);  // the placements of q again, for the floor check below
        break;
      }
      q = qn;
      res = res_n;
      r = rn;
      ++it;
    }
    if (status != 0 && status != 2 && res <= kFloorTol) status = 0;
    if (status == 0) {
      // data_ holds the placements of q: the last evaluation was q itself
      if (full_residual() > std::max(kFloorTol, tol)) status = 3;
    }
    return status;
  }

  pin::Model model_;
  pin::Data data_;
  std::vector<Loop> loops_;
  std::vector<int> active_, dependent_;
  int rank_ = 0;
  Mat G_;
};

// The plant's RK4 step over pinocchio::constraintDynamics (planar_pm.sim.plant.Plant.step),
// with the friction laws of planar_pm.Friction and the step or constant disturbance at the
// actuated joints, the effort held over the step (ZOH).
class PlantStepper {
 public:
  // loops: (6d?, joint1, placement1 (4x4), joint2, placement2 (4x4)); friction: (coulomb,
  // viscous, smoothing) per actuated joint; disturbance: 0 none, 1 constant, 2 from t0 on.
  PlantStepper(const std::string& model_text, const std::vector<std::tuple<bool, int, Mat, int, Mat>>& loops,
               double kp, double kd, double accuracy, double mu, int max_iter, const std::vector<int>& active,
               const std::vector<std::tuple<double, double, double>>& friction, int disturbance, double t0,
               const std::vector<double>& torque)
      : active_(active), friction_(friction), disturbance_(disturbance), t0_(t0), torque_(torque),
        prox_(accuracy, mu, max_iter) {
    model_.loadFromString(model_text);
    data_ = pin::Data(model_);
    for (const auto& [six, j1, M1, j2, M2] : loops) {
      const pin::SE3 p1(Eigen::Matrix3d(M1.topLeftCorner<3, 3>()), Eigen::Vector3d(M1.topRightCorner<3, 1>()));
      const pin::SE3 p2(Eigen::Matrix3d(M2.topLeftCorner<3, 3>()), Eigen::Vector3d(M2.topRightCorner<3, 1>()));
      pin::RigidConstraintModel cm(six ? pin::CONTACT_6D : pin::CONTACT_3D, model_, static_cast<pin::JointIndex>(j1),
                                   p1, static_cast<pin::JointIndex>(j2), p2,
                                   six ? pin::LOCAL : pin::LOCAL_WORLD_ALIGNED);
      cm.setBaumgarteCorrectorParameters(pin::BaumgarteCorrectorParametersTpl<double>(kp, kd));
      models_.push_back(cm);
    }
    for (const auto& cm : models_) datas_.push_back(pin::RigidConstraintData(cm));
    pin::initConstraintDynamics(model_, data_, models_, datas_);
    tau_ = Vec::Zero(model_.nv);
  }

  Vec acceleration(const Vec& q, const Vec& v, const Eigen::Ref<const Vec>& tau_a, double t) {
    const bool on = disturbance_ == 1 || (disturbance_ == 2 && t >= t0_);
    for (size_t k = 0; k < active_.size(); ++k) {
      const auto& [fc, fv, fs] = friction_[k];
      const double w = v[active_[k]];
      double s;
      if (fs > 0.0) {
        s = w / fs;
        s = s > 1.0 ? 1.0 : (s < -1.0 ? -1.0 : s);
      } else {
        s = w > 0.0 ? 1.0 : (w < 0.0 ? -1.0 : 0.0);
      }
      const double load = tau_a[k] - (fc * s + fv * w);
      tau_[active_[k]] = on ? load - torque_[k] : load;
    }
    return pin::constraintDynamics(model_, data_, q, v, tau_, models_, datas_, prox_);
  }

  // One RK4 step of h from (q, v, t): the same stages as Plant.step.
  std::tuple<Vec, Vec> step(RefVec q, RefVec v, RefVec tau_a, double t, double h) {
    const Vec q0 = q, v0 = v;
    const Vec k1 = acceleration(q0, v0, tau_a, t);
    const Vec v2 = v0 + (0.5 * h) * k1;
    const Vec k2 = acceleration(q0 + (0.5 * h) * v0, v2, tau_a, t + 0.5 * h);
    const Vec v3 = v0 + (0.5 * h) * k2;
    const Vec k3 = acceleration(q0 + (0.5 * h) * v2, v3, tau_a, t + 0.5 * h);
    const Vec v4 = v0 + h * k3;
    const Vec k4 = acceleration(q0 + h * v3, v4, tau_a, t + h);
    const Vec q_new = q0 + (h / 6.0) * (v0 + 2.0 * (v2 + v3) + v4);
    const Vec v_new = v0 + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
    return {q_new, v_new};
  }

 private:
  pin::Model model_;
  pin::Data data_;
  PINOCCHIO_STD_VECTOR_WITH_EIGEN_ALLOCATOR(pin::RigidConstraintModel) models_;
  PINOCCHIO_STD_VECTOR_WITH_EIGEN_ALLOCATOR(pin::RigidConstraintData) datas_;
  std::vector<int> active_;
  std::vector<std::tuple<double, double, double>> friction_;
  int disturbance_;
  double t0_;
  std::vector<double> torque_;
  pin::ProximalSettings prox_;
  Vec tau_;
};

}  // namespace

NB_MODULE(_compiled, m) {
  m.doc() = "planar_pm's compiled closed-chain core (Pinocchio C++ API); see planar_pm.core.compiled";
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
  m.attr("eigen_version") = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                            std::to_string(EIGEN_MINOR_VERSION);
  nb::class_<ClosedChain>(m, "ClosedChain")
      .def(nb::init<const std::string&, const std::vector<std::tuple<int, int, std::vector<int>>>&,
                    const std::vector<int>&, const std::vector<int>&>(),
           nb::arg("model"), nb::arg("loops"), nb::arg("active"), nb::arg("dependent"))
      .def_prop_ro("nq", &ClosedChain::nq)
      .def_prop_ro("nv", &ClosedChain::nv)
      .def("assemble", &ClosedChain::assemble, nb::arg("q_a"), nb::arg("q_guess"), nb::arg("tol"),
           nb::arg("max_iter"))
      .def("inverse_dynamics", &ClosedChain::inverse_dynamics, nb::arg("q_a"), nb::arg("qd_a"), nb::arg("qdd_a"),
           nb::arg("q_guess"), nb::arg("tol"), nb::arg("max_iter"))
      .def("inverse_dynamics_batch", &ClosedChain::inverse_dynamics_batch, nb::arg("Q"), nb::arg("QD_a"),
           nb::arg("QDD_a"))
      .def("dynamics", &ClosedChain::dynamics, nb::arg("q"), nb::arg("qd_a"))
      .def("forward_dynamics", &ClosedChain::forward_dynamics, nb::arg("q_a"), nb::arg("qd_a"), nb::arg("tau_a"),
           nb::arg("q_guess"), nb::arg("tol"), nb::arg("max_iter"));
  nb::class_<PlantStepper>(m, "PlantStepper")
      .def(nb::init<const std::string&, const std::vector<std::tuple<bool, int, Mat, int, Mat>>&, double, double,
                    double, double, int, const std::vector<int>&,
                    const std::vector<std::tuple<double, double, double>>&, int, double,
                    const std::vector<double>&>())
      .def("step", &PlantStepper::step, nb::arg("q"), nb::arg("v"), nb::arg("tau_a"), nb::arg("t"), nb::arg("h"));
}
