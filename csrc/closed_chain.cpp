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
//                      at the end; one kinematic pass (joint placements and
//                      Jacobians) per evaluation. When q_guess is the
//                      configuration the last call returned, the dependent
//                      coordinates first move along its W (a first-order
//                      prediction, one iteration fewer);
//   inverse_dynamics:  v = W qd_a from the LU of G_u; one RNEA at the trial
//                      [qdd_a; 0], whose joint accelerations give the drift
//                      (the frames' classical accelerations); qdd_u =
//                      -G_u^-1 (drift); tau = tau0 + M_o [0; qdd_u] (CRBA);
//                      tau_a = tau_oa - G_a^T G_u^-T tau_ou   (paper eqs. 18-27);
//   forward_dynamics:  M_a = W^T M_o W (CRBA, eq. 27) and the bias
//                      C_a qd_a + g_a (inverse dynamics at qdd_a = 0), then
//                      qdd_a = M_a^-1 (tau_a - bias) by Cholesky;
//   dynamics:          at an assembled q: W, Wdot (G_u Wdot_u = -Gdot W, from the
//                      frames' Jacobian time variations), M_o (CRBA), C_o
//                      (computeCoriolisMatrix), M_a, C_a = W^T M_o Wdot + W^T C_o W
//                      and g_a = W^T g_o (eq. 27);
//   *_derivatives:     the derivatives of the inverse and forward dynamics in the
//                      actuated coordinates along the loops (planar_pm.core.derivatives):
//                      on the planar kernel forward-mode tangents of its recursions,
//                      otherwise Pinocchio's RNEA and kinematics derivatives (3d and 6d
//                      loops);
//   *_batch:           the same over N assembled states, rows shared among
//                      threads (one scratch each), the GIL released
//                      (derivatives_batch: N states, each assembled from its start).
//
// Every work vector and matrix is sized once (struct Work); the single-state
// calls write into arrays the caller passes, since a returned Eigen object
// costs nanobind about 0.8 us. Failures (no convergence, a singular G_u, bad
// input) return a status instead of throwing: the Python side then runs its
// own path, which raises the library's error with every detail, so both
// paths fail alike.

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/frames-derivatives.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/spatial/skew.hpp>
#include <pinocchio/spatial/explog.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/serialization/model.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <string>
#include <tuple>
#include <vector>

namespace nb = nanobind;
namespace pin = pinocchio;

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using RefVec = nb::DRef<const Eigen::VectorXd>;
using OutVec = nb::DRef<Eigen::VectorXd>;
using OutMat = nb::DRef<Eigen::MatrixXd>;

namespace {

constexpr double kFloorTol = 1e-11;  // FLOOR_TOL of planar_pm.core.robot
constexpr double kPivotRatio = 1e-10;  // LU_PIVOT_RATIO of planar_pm.core.closure

struct Loop {
  pin::FrameIndex a, b;
  bool six;               // a 6d loop: log6(oM_a^-1 oM_b) = 0; else a 3d one: p_a - p_b = 0
  std::vector<int> rows;  // kept rows (3d: 0 x, 1 y, 2 z; 6d: 0..5 of log6)
  int first;              // first of its rows in the stacked kept rows
  std::vector<int> cols_a, cols_b;  // v indices of the joints supporting each frame
};

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Status codes, shared with planar_pm.core.compiled.
constexpr int kOk = 0, kNoConvergence = 1, kSingular = 2, kRowOpen = 3, kSingularMass = 4, kBadInput = 5,
              kFar = 6, kBusy = 7, kOverflow = 8, kNoPoseStart = 9;
// The predictor (ClosedChain::start) only for actuated steps up to this [rad or m].
constexpr double kPredictMax = 1e-2;

// A planar chain (planar_pm.core.planar.PlanarChain: every revolute axis along
// the world normal, every prismatic axis and every placement in the plane)
// has the kinematics and dynamics of 2-D rigid motions. Its joints, as the
// Python class reads them from the pin.Model, in Pinocchio's order (parents
// first): the 2-D placement (R0 may be a reflection), revolute (sign: +-1
// about the local z) or prismatic (axis in the local plane), the v index,
// and the body's mass, centre of mass and inertia about the normal.
struct PJoint {
  int parent;  // index in the joint list, -1: the universe
  Eigen::Matrix2d R0;
  Eigen::Vector2d t0;
  bool revolute;
  double sign;
  Eigen::Vector2d axis;
  int idx;
  double mass;
  Eigen::Vector2d lever;
  double izz;
};

struct PFrame {
  int joint;  // -1: the universe
  Eigen::Vector2d t;
};

inline double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
inline Eigen::Vector2d perp(const Eigen::Vector2d& r) { return Eigen::Vector2d(-r.y(), r.x()); }  // e_z x r

// LU with partial pivoting of a small dense n x n matrix A, row-major, in place
// (N > 0: a fixed size, unrolled by the compiler; 0: n): the multipliers below the
// diagonal, U on and above it, the row exchanges in piv, 1 / U_ii in inv (the solves
// multiply); lo and hi take the smallest and the largest |U_ii|. False at a zero pivot.
template <int N>
inline bool lu_factor(double* A, int* piv, double* inv, int n_, double& lo, double& hi) {
  const int n = N > 0 ? N : n_;
  for (int k = 0; k < n; ++k) {
    int p = k;
    double best = std::abs(A[k * n + k]);
    for (int i = k + 1; i < n; ++i)
      if (const double m = std::abs(A[i * n + k]); m > best) {
        best = m;
        p = i;
      }
    piv[k] = p;
    if (p != k)
      for (int j = 0; j < n; ++j) std::swap(A[k * n + j], A[p * n + j]);
    const double d = A[k * n + k];
    lo = std::min(lo, best);
    hi = std::max(hi, best);
    if (d == 0.0) return false;
    inv[k] = 1.0 / d;
    for (int i = k + 1; i < n; ++i) {
      const double f = (A[i * n + k] *= inv[k]);
      if (f != 0.0)
        for (int j = k + 1; j < n; ++j) A[i * n + j] -= f * A[k * n + j];
    }
  }
  return true;
}

// x = A^-1 x in place, A as lu_factor left it.
template <int N>
inline void lu_solve(const double* A, const int* piv, const double* inv, int n_, double* x) {
  const int n = N > 0 ? N : n_;
  for (int k = 0; k < n; ++k)
    if (piv[k] != k) std::swap(x[k], x[piv[k]]);
  for (int i = 1; i < n; ++i) {
    double s = x[i];
    for (int j = 0; j < i; ++j) s -= A[i * n + j] * x[j];
    x[i] = s;
  }
  for (int i = n - 1; i >= 0; --i) {
    double s = x[i];
    for (int j = i + 1; j < n; ++j) s -= A[i * n + j] * x[j];
    x[i] = s * inv[i];
  }
}

// LU with partial pivoting of a small dense matrix, row-major, by hand: for the
// plant's n_u x n_u G_u and its n_a + 2 solves per evaluation Eigen's dynamic-size
// PartialPivLU costs more in dispatch than in flops (benchmarks/bench_closed_loop.py's
// profile). The same pivots as Eigen's (largest magnitude in the column), the same
// singularity test as ClosedChain::factor (the smallest |U_ii| over the largest).
//
// The arrow form (set_arrow; ClosedChain::set_planar finds it): the 6 x 6 G_u of three
// loops of two rows each (rows 2i, 2i + 1), each loop touching one column of its own
// (pc[i], its leg's passive joint) and three columns every loop shares (sc, the
// platform's), every other entry structurally zero: the 3-RRR's and the 3-RPR's. Its LU
// with partial pivoting, the private columns taken first, eliminates one row per loop
// (the other row of its two: |multiplier| <= 1) and leaves the 3 x 3 LU of the three
// rows left on the shared columns (the Schur complement): 3 divisions, 9 multiply-adds
// and a 3 x 3 LU instead of a 6 x 6 one. The same algorithm as the dense one on G_u's
// columns in that order (the same stability); the pivots, and so the singularity test
// (the smallest |pivot| over the largest), are those of that order, not of G_u's own.
struct SmallLU {
  int n = 0;
  std::vector<double> a, inv;  // the factors, row-major; 1 / U_ii (the solves multiply)
  std::vector<int> piv;
  mutable std::vector<double> tmp;  // one column of solve_many (sizes without a fixed kernel)
  bool arrow = false;
  int pc[3] = {0, 0, 0}, sc[3] = {0, 0, 0};  // the arrow's private and shared columns
  void resize(int m) {
    n = m;
    a.assign(static_cast<size_t>(m) * m, 0.0);
    inv.assign(m, 0.0);
    piv.assign(m, 0);
    tmp.assign(m, 0.0);
  }
  // The arrow form for a 6 x 6 (private columns pc, shared sc: a permutation of 0..5).
  void set_arrow(const int* priv, const int* shared) {
    arrow = true;
    for (int i = 0; i < 3; ++i) {
      pc[i] = priv[i];
      sc[i] = shared[i];
    }
  }
  // Factor a (filled by the caller); false below the pivot ratio. The kernels below are
  // templates on the size (N > 0: fixed, unrolled by the compiler; 0: n), dispatched for
  // the sizes of the shipped chains (n_u = 2..6).
  bool factor(double ratio) {
    if (arrow) return factor_arrow(ratio);
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    bool ok;
    switch (n) {
      case 2: ok = lu_factor<2>(a.data(), piv.data(), inv.data(), n, lo, hi); break;
      case 3: ok = lu_factor<3>(a.data(), piv.data(), inv.data(), n, lo, hi); break;
      case 4: ok = lu_factor<4>(a.data(), piv.data(), inv.data(), n, lo, hi); break;
      case 6: ok = lu_factor<6>(a.data(), piv.data(), inv.data(), n, lo, hi); break;
      default: ok = lu_factor<0>(a.data(), piv.data(), inv.data(), n, lo, hi);
    }
    return ok && (n == 0 || (hi > 0.0 && lo / hi >= ratio));
  }
  // x = A^-1 x in place.
  void solve(double* x) const {
    if (arrow) return solve_arrow(x);
    switch (n) {
      case 2: return lu_solve<2>(a.data(), piv.data(), inv.data(), n, x);
      case 3: return lu_solve<3>(a.data(), piv.data(), inv.data(), n, x);
      case 4: return lu_solve<4>(a.data(), piv.data(), inv.data(), n, x);
      case 6: return lu_solve<6>(a.data(), piv.data(), inv.data(), n, x);
      default: return lu_solve<0>(a.data(), piv.data(), inv.data(), n, x);
    }
  }
  // X = A^-1 X in place for X (n, m) row-major: m right-hand sides in one pass.
  void solve_many(double* X, int m) const {
    if (arrow) return solve_many_n<6, true>(X, m);
    switch (n) {
      case 2: return solve_many_n<2, false>(X, m);
      case 3: return solve_many_n<3, false>(X, m);
      case 4: return solve_many_n<4, false>(X, m);
      case 6: return solve_many_n<6, false>(X, m);
      default: return solve_many_n<0, false>(X, m);
    }
  }

 private:
  // the arrow's factors: per loop the pivot row (0: row 2i, 1: row 2i + 1), the
  // multiplier of the other row, 1 / pivot and the pivot row's shared entries (R, 3 x 3),
  // then the Schur rows' LU (S, 3 x 3, with its own exchanges and reciprocals)
  int prow[3] = {0, 0, 0}, spiv[3] = {0, 0, 0};
  double mult[3] = {0.0, 0.0, 0.0}, ipv[3] = {0.0, 0.0, 0.0}, sinv[3] = {0.0, 0.0, 0.0};
  double R[9] = {}, S[9] = {};

  bool factor_arrow(double ratio) {
    const double* A = a.data();
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double* r0 = A + 12 * i;
      const double* r1 = r0 + 6;
      const int c = pc[i];
      const bool second = std::abs(r1[c]) > std::abs(r0[c]);  // ties: the first row, as GEPP
      const double* p = second ? r1 : r0;
      const double* o = second ? r0 : r1;
      const double d = p[c];
      lo = std::min(lo, std::abs(d));
      hi = std::max(hi, std::abs(d));
      if (d == 0.0) return false;
      prow[i] = second;
      ipv[i] = 1.0 / d;
      const double f = mult[i] = o[c] * ipv[i];
      for (int k = 0; k < 3; ++k) {
        R[3 * i + k] = p[sc[k]];
        S[3 * i + k] = o[sc[k]] - f * R[3 * i + k];
      }
    }
    if (!lu_factor<3>(S, spiv, sinv, 3, lo, hi)) return false;
    return hi > 0.0 && lo / hi >= ratio;
  }
  void solve_arrow(double* x) const {
    double bp[3], y[3];
    for (int i = 0; i < 3; ++i) {
      const double b0 = x[2 * i], b1 = x[2 * i + 1];
      bp[i] = prow[i] ? b1 : b0;
      y[i] = (prow[i] ? b0 : b1) - mult[i] * bp[i];
    }
    lu_solve<3>(S, spiv, sinv, 3, y);
    for (int k = 0; k < 3; ++k) x[sc[k]] = y[k];
    for (int i = 0; i < 3; ++i)
      x[pc[i]] = (bp[i] - (R[3 * i] * y[0] + R[3 * i + 1] * y[1] + R[3 * i + 2] * y[2])) * ipv[i];
  }
  template <int N, bool Arrow>
  void solve_many_n(double* X, int m) const {
    // column by column through the unrolled solve (a loop over the m columns inside each
    // row operation costs twice as many instructions at these sizes: callgrind)
    const int n = N > 0 ? N : this->n;
    double col[N > 0 ? N : 1];
    double* x = N > 0 ? col : tmp.data();
    for (int c = 0; c < m; ++c) {
      for (int i = 0; i < n; ++i) x[i] = X[i * m + c];
      if constexpr (Arrow) solve_arrow(x);
      else lu_solve<N>(a.data(), piv.data(), inv.data(), n, x);
      for (int i = 0; i < n; ++i) X[i * m + c] = x[i];
    }
  }
};

// Cholesky of a small symmetric positive definite matrix (row-major, lower factor in
// place), and its solve; false when not positive definite or below the ratio test of
// ClosedChain::forward ((min L_ii / max L_ii)^2 > 1e-12).
inline bool small_cholesky(double* m, int n) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (int j = 0; j < n; ++j) {
    double d = m[j * n + j];
    for (int k = 0; k < j; ++k) d -= m[j * n + k] * m[j * n + k];
    if (!(d > 0.0)) return false;
    d = std::sqrt(d);
    m[j * n + j] = d;
    lo = std::min(lo, d);
    hi = std::max(hi, d);
    for (int i = j + 1; i < n; ++i) {
      double s = m[i * n + j];
      for (int k = 0; k < j; ++k) s -= m[i * n + k] * m[j * n + k];
      m[i * n + j] = s / d;
    }
  }
  return n == 0 || (lo / hi) * (lo / hi) > 1e-12;
}

inline void small_cholesky_solve(const double* m, int n, double* x) {
  for (int i = 0; i < n; ++i) {
    double s = x[i];
    for (int k = 0; k < i; ++k) s -= m[i * n + k] * x[k];
    x[i] = s / m[i * n + i];
  }
  for (int i = n - 1; i >= 0; --i) {
    double s = x[i];
    for (int k = i + 1; k < n; ++k) s -= m[k * n + i] * x[k];
    x[i] = s / m[i * n + i];
  }
}

// Scratch of the derivatives (ClosedChain::deriv), one per Work, sized on first use:
// the Pinocchio path's partials and the planar kernel's tangents (per joint: placement
// angle, origin and prismatic axis; angular velocity and acceleration, origin velocity
// and acceleration, subtree force and moment).
struct Deriv {
  Vec v, a, tau_o, tau_a, qdd, c0, au, tau_u, lam, dtau, dc, glam;
  Mat Wd, GdW, dtq, dtv, M, dcq, dcv, rhs, dA, Dq, Dv, Ma, Minv, T, Tq, Tv, Cq, GL, auq;
  std::vector<Mat> dWu;
  pin::Data::Matrix6x vq, aq, av, aa, dJa, dJb, sq, sv;
  Eigen::Matrix<double, 3, Eigen::Dynamic> cq, cv, cq_b, cv_b, Jp, dvp;
  std::vector<double> pth, dom, dal, dnz;
  std::vector<Eigen::Vector2d> pt, pu, dtd, dtdd, df;
};

// One thread's scratch: Pinocchio's Data and every work vector and matrix,
// sized once, so that a call allocates nothing but what it returns.
struct Work {
  pin::Data data;
  Vec q, qn, v, a, r, rn, step, rhs, vu, au, drift, tau_u, lam, tau_a, bias, dqa, zero_a, tau, du, vp, zero_v, dplus, dminus;
  Mat G, Gu, Ga, Wu, W, MW, Ma, GdW, Wdu, Wd, CW, Gd;
  Vec g;
  Eigen::PartialPivLU<Mat> lu;
  Eigen::LLT<Mat> llt;
  pin::Data::Matrix6x dJa, dJb, Ja6, Jb6, blk;
  Eigen::Matrix<double, 6, 6> Jlog;
  // the planar kernel's per-joint state: placement, world axis sign (revolute) or
  // world axis (prismatic), angular and origin velocities and accelerations, and
  // the subtree's force and moment about the origin
  std::vector<Eigen::Matrix2d> R;
  std::vector<Eigen::Vector2d> t, u, td, tdd, f;
  std::vector<double> wz, om, al, nz;
  std::unique_ptr<Deriv> deriv;  // the derivatives' scratch, on first use
  SmallLU slu;                    // the plant's G_u (plant_acc)
  std::vector<double> ma;         // the plant's M_a and its Cholesky factor (row-major)
  Vec placed;                       // the q of the placements in R, t, u, wz (p_place)
  bool placed_ok = false;
  std::vector<double> pwr;          // the plant's W, row-major by v index
  std::vector<double> psol;         // the plant's [p_u, G_u^-1 G_a], row-major
  std::vector<double> pjc;          // the plant's J_c W (x, y rows) and J_w W of one body
  Work(const pin::Model& m, int na, int nu)
      : data(m), q(m.nq), qn(m.nq), v(Vec::Zero(m.nv)), a(Vec::Zero(m.nv)), r(nu), rn(nu), step(nu), rhs(nu),
        vu(nu), au(nu), drift(nu), tau_u(nu), lam(nu), tau_a(na), bias(na), dqa(na), zero_a(Vec::Zero(na)), tau(m.nv), du(m.nv), vp(m.nv), zero_v(Vec::Zero(m.nv)), dplus(nu), dminus(nu), G(Mat::Zero(nu, m.nv)), Gu(nu, nu),
        Ga(nu, na), Wu(nu, na), W(Mat::Zero(m.nv, na)), MW(m.nv, na), Ma(na, na), GdW(nu, na), Wdu(nu, na), Wd(m.nv, na), CW(m.nv, na), Gd(nu, m.nv), g(m.nv), lu(nu), llt(na),
        dJa(6, m.nv), dJb(6, m.nv), Ja6(6, m.nv), Jb6(6, m.nv), blk(6, m.nv), R(m.njoints), t(m.njoints),
        u(m.njoints), td(m.njoints), tdd(m.njoints), f(m.njoints), wz(m.njoints), om(m.njoints), al(m.njoints),
        nz(m.njoints) {}
};

class ClosedChain {
 public:
  ClosedChain(const std::string& model_text, const std::vector<std::tuple<int, int, bool, std::vector<int>>>& loops,
              const std::vector<int>& active, const std::vector<int>& dependent)
      : active_(active), dependent_(dependent) {
    model_.loadFromString(model_text);
    int k = 0;
    for (const auto& [a, b, six, rows] : loops) {
      Loop lp{static_cast<pin::FrameIndex>(a), static_cast<pin::FrameIndex>(b), six, rows, k, {}, {}};
      any_six_ = any_six_ || six;
      lp.cols_a = support(lp.a);
      lp.cols_b = support(lp.b);
      loops_.push_back(lp);
      k += static_cast<int>(rows.size());
    }
    nu_ = k;
    na_ = static_cast<int>(active_.size());
    if (nu_ != static_cast<int>(dependent_.size()))
      throw std::invalid_argument("the kept closure rows must be as many as the dependent coordinates");
    if (na_ + nu_ != model_.nv) throw std::invalid_argument("active and dependent must cover every coordinate");
    work_ = std::make_unique<Work>(model_, na_, nu_);
    last_q_ = Vec::Zero(model_.nq);
    last_Wu_ = Mat::Zero(nu_, na_);
  }

  // Switch to the planar kernel: joints (nj x 16: parent, R0 row-major (4), t0 (2),
  // revolute, sign, axis (2), v index, mass, lever (2), izz), the loops' frames
  // (n_loops x 6: joint_a, t_a (2), joint_b, t_b (2)), in-plane gravity, and the
  // loops' constant z offsets (a planar chain's frames keep their heights).
  void set_planar(nb::DRef<const Mat> joints, nb::DRef<const Mat> frames, RefVec gravity, RefVec dz) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) throw std::runtime_error("this compiled chain is in use by another thread");
    if (joints.rows() != model_.njoints - 1 || joints.cols() != 16 || frames.rows() != (int)loops_.size() ||
        frames.cols() != 6 || gravity.size() != 2 || dz.size() != (int)loops_.size())
      throw std::invalid_argument("set_planar: wrong sizes");
    for (const Loop& lp : loops_)
      for (int r : lp.rows)
        if (lp.six || r > 1) throw std::invalid_argument("set_planar: 3d loops with x, y rows only");
    pj_.clear();
    for (int j = 0; j < joints.rows(); ++j) {
      PJoint J;
      J.parent = static_cast<int>(joints(j, 0));
      J.R0 << joints(j, 1), joints(j, 2), joints(j, 3), joints(j, 4);
      J.t0 << joints(j, 5), joints(j, 6);
      J.revolute = joints(j, 7) != 0.0;
      J.sign = joints(j, 8);
      J.axis << joints(j, 9), joints(j, 10);
      J.idx = static_cast<int>(joints(j, 11));
      J.mass = joints(j, 12);
      J.lever << joints(j, 13), joints(j, 14);
      J.izz = joints(j, 15);
      pj_.push_back(J);
    }
    pf_.clear();
    for (int l = 0; l < frames.rows(); ++l) {
      pf_.push_back({static_cast<int>(frames(l, 0)), Eigen::Vector2d(frames(l, 1), frames(l, 2))});
      pf_.push_back({static_cast<int>(frames(l, 3)), Eigen::Vector2d(frames(l, 4), frames(l, 5))});
    }
    g2_ = gravity;
    dz_ = dz;
    planar_ = true;
    find_arrow();
    work_->placed_ok = false;  // placements of the old joints
    work_->slu.n = 0;          // G_u's form, on the next use (small_lu_ready)
    for (auto& w : pool_) {
      w->placed_ok = false;
      w->slu.n = 0;
    }
  }

  // Whether G_u has SmallLU's arrow form (arrow_, its columns in arrow_pc_, arrow_sc_):
  // three loops of two kept rows, each touching one dependent column no other loop
  // touches, and all three the same three others. A loop's rows touch the columns of
  // the joints supporting its two frames; G_u's entries outside them are exactly zero
  // (p_build_G writes no others).
  void find_arrow() {
    arrow_ = false;
    if (nu_ != 6 || loops_.size() != 3) return;
    std::vector<int> dep_of(model_.nv, -1);
    for (int j = 0; j < nu_; ++j) dep_of[dependent_[j]] = j;
    std::vector<std::vector<char>> touch(3, std::vector<char>(nu_, 0));
    for (int l = 0; l < 3; ++l) {
      if (loops_[l].rows.size() != 2 || loops_[l].first != 2 * l) return;
      for (int side = 0; side < 2; ++side)
        for (int k = pf_[2 * l + side].joint; k >= 0; k = pj_[k].parent)
          if (const int j = dep_of[pj_[k].idx]; j >= 0) touch[l][j] = 1;
    }
    int priv[3] = {-1, -1, -1}, shared[3] = {0, 0, 0}, ns = 0;
    for (int j = 0; j < nu_; ++j) {
      int count = 0, who = -1;
      for (int l = 0; l < 3; ++l)
        if (touch[l][j]) {
          ++count;
          who = l;
        }
      if (count == 1 && priv[who] < 0) {
        priv[who] = j;
      } else if (count == 3 && ns < 3) {
        shared[ns++] = j;
      } else {
        return;  // untouched (G_u singular), shared by two, or a loop's second own column
      }
    }
    if (ns != 3 || priv[0] < 0 || priv[1] < 0 || priv[2] < 0) return;
    for (int i = 0; i < 3; ++i) {
      arrow_pc_[i] = priv[i];
      arrow_sc_[i] = shared[i];
    }
    arrow_ = true;
  }

  // w.slu sized for G_u, in its form (arrow or dense), and the plant's M_a scratch.
  void small_lu_ready(Work& w) const {
    SmallLU& lu = w.slu;
    if (lu.n == nu_) return;
    lu.resize(nu_);
    lu.arrow = false;
    if (arrow_) lu.set_arrow(arrow_pc_, arrow_sc_);
    w.ma.assign(static_cast<size_t>(na_) * na_, 0.0);
  }

  // Whether the planar kernel factors G_u in SmallLU's arrow form (the tests' view).
  bool gu_arrow() const { return planar_ && arrow_; }

  bool planar() const { return planar_; }

  // Starts whose closure rows exceed `far` (max-norm) get status 6 instead of a
  // Newton run: from far away Newton on the full configuration may reach
  // another root than a kind's own forward kinematics (a closed form, the
  // 3-RRR's Newton on the platform pose), so the Python path assembles those.
  void set_far(double far) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) throw std::runtime_error("this compiled chain is in use by another thread");
    far_ = far > 0.0 ? far : std::numeric_limits<double>::infinity();
  }

  // The task pose as a guess (pose = true in the single-state calls): the task
  // frame and the row of each task coordinate (0 x, 1 y, 5 phi: rows of its
  // LOCAL_WORLD_ALIGNED Jacobian), and how a pose becomes a start
  // configuration (planar_pm.ParallelRobot.pose_configuration, unchecked):
  // a kind's closed-form program, or with no program Levenberg-Marquardt on
  // [closure; task(q) - X] from `home` (planar_pm.core.robot._newton_ik, to
  // `tol` in `max_iter` steps). Where neither finds a configuration the start
  // is `home`, as in the Python path. A program row (12 numbers) is one leg:
  //   (0, ., ., ., ., ., ., ., ., ix, iy, iphi): q[ix], q[iy], q[iphi] = x, y, phi
  //       (an index -1: none), the platform's own coordinates;
  //   (1, ax, ay, rad, ang, l1, l2, s, flags, i1, i2, .): an RR dyad from the
  //       base point A to the platform point T = (x, y) + rad e(phi + ang):
  //       q[i1] = atan2(T - A) + s acos((l1^2 - l2^2 + r^2) / (2 l1 r)), the
  //       first link's absolute angle (flags & 1: wrapped into (-pi, pi]), and
  //       q[i2] the second's relative to it: -s (pi - acos((l1^2 + l2^2 - r^2)
  //       / (2 l1 l2))), or with flags & 2 atan2(T - B) - q[i1] wrapped into
  //       (-pi, pi] (B the elbow);
  //   (2, ax, ay, rad, ang, lo, hi, ., ., ia, ir, .): an RP leg: q[ia] =
  //       atan2(T - A), q[ir] = |T - A| within [lo, hi].
  // Unset coordinates are 0 (planar_pm.robots KindRobot.configuration_from_values).
  void set_pose_start(int task_frame, const std::vector<int>& task_rows, nb::DRef<const Mat> program, RefVec home,
                      double tol, int max_iter) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) throw std::runtime_error("this compiled chain is in use by another thread");
    if (task_frame < 0 || task_frame >= static_cast<int>(model_.nframes) || task_rows.empty() ||
        home.size() != model_.nq || (program.rows() > 0 && program.cols() != 12))
      throw std::invalid_argument("set_pose_start: bad task frame, rows, program or home");
    if (program.rows() == 0 && model_.nq != model_.nv)
      throw std::invalid_argument("set_pose_start: Levenberg-Marquardt needs nq == nv");
    const PoseIndex pi = check_program(program, task_rows, "set_pose_start");
    ix_ = pi.ix;
    iy_ = pi.iy;
    iphi_ = pi.iphi;
    task_id_ = static_cast<pin::FrameIndex>(task_frame);
    task_rows_ = task_rows;
    program_ = program;
    home_ = home;
    pose_tol_ = tol;
    pose_iter_ = max_iter;
    const int m = nu_ + static_cast<int>(task_rows.size());
    lm_r_ = Vec::Zero(m);
    lm_rn_ = Vec::Zero(m);
    lm_rk_ = Vec::Zero(nu_);
    lm_qn_ = Vec::Zero(model_.nq);
    lm_J_ = Mat::Zero(m, model_.nv);
    lm_J6_ = pin::Data::Matrix6x::Zero(6, model_.nv);
    has_pose_ = true;
  }

  // The start configuration of a task pose X (the test of set_pose_start):
  // 0, or kNoPoseStart without one, kBadInput for a bad X.
  int pose_start(RefVec X, OutVec q_out) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return kBusy;
    if (!has_pose_) return kNoPoseStart;
    if (!ok(X, static_cast<int>(task_rows_.size())) || q_out.size() != model_.nq) return kBadInput;
    pose_configuration(*work_, X);
    q_out = work_->q;
    return kOk;
  }

  // ---- derivatives in the actuated coordinates (planar_pm.core.derivatives) ----
  // The Python reference's quantities: dq/dq_a = W, dv/dq_a = Wdot, dv/dqd_a = W, the
  // dependent accelerations keep the loops closed (G a + Gdot v = 0), tau_a = W^T tau_o
  // (eq. 27). On the planar kernel by forward-mode tangents of its recursions; otherwise
  // from Pinocchio's RNEA and forward-kinematics derivatives (3d and 6d loops). Into
  // `out`: tau_a (n_a), q (nq), then row-major dtau_dq, dtau_dqd, dtau_dqdd (= M_a),
  // n_a x n_a each.
  int inverse_dynamics_derivatives(RefVec q_a, RefVec qd_a, RefVec qdd_a, RefVec q_guess, double tol, int max_iter,
                                   OutVec out, bool pose) {
    return single_derivatives(false, q_a, qd_a, qdd_a, q_guess, tol, max_iter, out, pose);
  }

  // The same for the forward dynamics at tau_a: qdd_a (n_a), q (nq), dqdd_dq = -M_a^-1
  // dtau_dq, dqdd_dqd = -M_a^-1 dtau_dqd, dqdd_dtau = M_a^-1 (at qdd_a).
  int forward_dynamics_derivatives(RefVec q_a, RefVec qd_a, RefVec tau_a, RefVec q_guess, double tol, int max_iter,
                                   OutVec out, bool pose) {
    return single_derivatives(true, q_a, qd_a, tau_a, q_guess, tol, max_iter, out, pose);
  }

  // Derivatives of N states at once (forward: of the forward dynamics, third = the
  // efforts; else of the inverse, third = the accelerations): rows of Q_a, QD_a, THIRD
  // (N, n_a), each assembled by Newton from row k of Q_guess (N, nq; one row: the same
  // start for every row; no predictor), the rows shared among `threads` threads (0:
  // every core), one scratch each, the GIL released. Returns (N, n_a + nq + 3 n_a^2),
  // each row as `out` of the single call, and a status per row (a failed row zero).
  std::tuple<RowMat, Eigen::VectorXi> derivatives_batch(bool forward_dyn, nb::DRef<const Mat> QA,
                                                        nb::DRef<const Mat> QD, nb::DRef<const Mat> X,
                                                        nb::DRef<const Mat> QG, double tol, int max_iter,
                                                        int threads) {
    check_batch_rows(QA, QD, X, QG);
    const int n = static_cast<int>(QA.rows()), na = na_, nq = model_.nq;
    RowMat out = RowMat::Zero(n, na + nq + 3 * na * na);
    Eigen::VectorXi status = Eigen::VectorXi::Zero(n);
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return {out, Eigen::VectorXi::Constant(n, kBusy)};
    run_rows(n, threads, [&](Work& w, int k) {
      const int g = QG.rows() == 1 ? 0 : k;
      if (!QA.row(k).allFinite() || !QD.row(k).allFinite() || !X.row(k).allFinite() || !QG.row(g).allFinite()) {
        status[k] = kBadInput;
        return;
      }
      w.q = QG.row(g).transpose();
      for (int i = 0; i < na; ++i) w.q[active_[i]] = QA(k, i);
      int s = newton(w, w.q, tol, max_iter);
      if (s == kOk) {
        build_G(w);
        if (!factor(w)) s = kSingular;
      }
      if (s == kOk) s = derivatives_into(w, forward_dyn, QD.row(k).transpose(), X.row(k).transpose(), out.row(k).data());
      if (s != kOk) out.row(k).setZero();
      status[k] = s;
    });
    return {out, status};
  }

  // ---- the reference motion of a task motion, batched (planar_pm.core.motion.joint_motion) ----
  // At N assembled configurations Q (N, nq), with task velocities XD and accelerations
  // XDD (N, m): J = [G; J_X], J_X the rows `task_rows` (0..2 linear, 3..5 angular) of the
  // task frame's LOCAL_WORLD_ALIGNED Jacobian; v from J v = [0; Xdot]; at a = 0 one
  // forward pass at (q, v) gives the drift G a + Gdot v of the kept rows and the task
  // frame's classical acceleration Jdot_X v; then J a = [-drift; Xddot - Jdot_X v]. On
  // the planar kernel where it runs (task rows 0, 1, 5), with J solved block by block in
  // its block lower-triangular form (motion_plan), Pinocchio's algorithms otherwise (6d
  // loops, chains out of the plane). Returns qd_a and qdd_a (N, n_a), the
  // two singularity margins (N, 2) of check_margins: numerics.inverse_condition (unit
  // columns, s_min / s_max) of G_u and of J, and a status per row: 0; 2 J has an exactly
  // zero pivot (numpy's LinAlgError); 5 a row not finite; 8 qdd_a not finite. The
  // margins (screened_inverse_condition): threshold > 0, where a certificate shows a
  // margin at least threshold (1 + 1e-6), that bound, elsewhere its exact value; 0, exact
  // everywhere; < 0, none (NaN). Rows shared among `threads` threads (0: every core),
  // the GIL released.
  std::tuple<RowMat, RowMat, RowMat, Eigen::VectorXi> motion_batch(nb::DRef<const RowMat> Q,
                                                                    nb::DRef<const RowMat> XD,
                                                                    nb::DRef<const RowMat> XDD, int task_frame,
                                                                    const std::vector<int>& task_rows,
                                                                    double threshold, int threads) {
    const int n = static_cast<int>(Q.rows()), m = static_cast<int>(task_rows.size()), nv = model_.nv;
    if (Q.cols() != model_.nq || XD.rows() != n || XDD.rows() != n || XD.cols() != m || XDD.cols() != m ||
        nu_ + m != nv)
      throw std::invalid_argument("motion batch shapes: (N, nq), (N, m), (N, m) with n_u + m = nv");
    const MotionPlan plan = motion_plan(task_frame, task_rows, "motion batch");
    RowMat qd = RowMat::Zero(n, na_), qdd = RowMat::Zero(n, na_);
    RowMat margins = RowMat::Constant(n, 2, std::numeric_limits<double>::quiet_NaN());
    Eigen::VectorXi status = Eigen::VectorXi::Zero(n);
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return {qd, qdd, margins, Eigen::VectorXi::Constant(n, kBusy)};
    run_rows(n, threads, [&](Work& w, int k) {
      MotionWork& s = motion_work(nv, m, &plan);
      if (!Q.row(k).allFinite() || !XD.row(k).allFinite() || !XDD.row(k).allFinite()) {
        status[k] = kBadInput;
        return;
      }
      w.q = Q.row(k).transpose();
      status[k] = motion_row(w, s, plan, XD.data() + k * XD.rowStride(), XD.colStride(), XDD.data() + k * XDD.rowStride(), XDD.colStride(), threshold,
                             false, &qd(k, 0), &qdd(k, 0), &margins(k, 0), nullptr);
    });
    return {qd, qdd, margins, status};
  }

  // The reference of a task motion in one pass (planar_pm.core.motion.joint_motion's
  // compiled path, on the planar kernel): per sample the configuration by `program` (a
  // kind's closed form in one working mode, set_pose_start's rows), then motion_batch's
  // row at it. With `unwrap` the coordinates `revolute` of each sample are shifted by
  // whole turns next to the previous sample's as shifted (planar_pm.core.motion.unwrap:
  // q + 2 pi round((prev - q) / 2 pi), rounding half to even; the first sample as the
  // program gives it). Margins as motion_batch's with `threshold`, but exact (threshold
  // 0) at every `stride`-th sample (0, stride, ...), where also the determinant of G_u
  // with unit columns (analysis._unit_det; NaN elsewhere); exact there by the
  // eigenvalues of the scaled Gram matrices (gram_inverse_condition: within about
  // 1e-16 / margin^2 of the SVD's, 1e-13 relative at the refused margin 0.02, where
  // the samples below it are decided on the Python path anyway). Returns Q (N, nq), qd_a,
  // qdd_a (N, n_a), the margins (N, 2), the determinants (N,) and a status per row:
  // motion_batch's, or 9 where the program finds no configuration (out of reach). Rows
  // shared among `threads` threads (0: every core), the GIL released.
  std::tuple<RowMat, RowMat, RowMat, RowMat, Vec, Eigen::VectorXi> reference_batch(
      nb::DRef<const RowMat> X, nb::DRef<const RowMat> XD, nb::DRef<const RowMat> XDD,
      nb::DRef<const Mat> program, int task_frame, const std::vector<int>& task_rows, bool unwrap,
      const std::vector<int>& revolute, double threshold, int stride, int threads) {
    const int n = static_cast<int>(X.rows()), m = static_cast<int>(task_rows.size()), nv = model_.nv;
    if (X.cols() != m || XD.rows() != n || XDD.rows() != n || XD.cols() != m || XDD.cols() != m || nu_ + m != nv)
      throw std::invalid_argument("reference batch shapes: (N, m) three times with n_u + m = nv");
    const MotionPlan plan = motion_plan(task_frame, task_rows, "reference batch");
    if (!plan.planar) throw std::invalid_argument("reference batch: a planar chain and task (rows 0, 1, 5)");
    const PoseIndex pi = check_program(program, task_rows, "reference batch");
    for (int i : revolute)
      if (i < 0 || i >= model_.nq) throw std::invalid_argument("reference batch: a revolute index out of range");
    if (stride < 1) throw std::invalid_argument("reference batch: stride >= 1");
    const double nan = std::numeric_limits<double>::quiet_NaN();
    RowMat Q = RowMat::Constant(n, model_.nq, nan), qd = RowMat::Zero(n, na_), qdd = RowMat::Zero(n, na_);
    RowMat margins = RowMat::Constant(n, 2, nan);
    Vec det = Vec::Constant(n, nan);
    Eigen::VectorXi status = Eigen::VectorXi::Zero(n);
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return {Q, qd, qdd, margins, det, Eigen::VectorXi::Constant(n, kBusy)};
    run_rows(n, threads, [&](Work& w, int k) {
      MotionWork& s = motion_work(nv, m, &plan);
      if (!X.row(k).allFinite() || !XD.row(k).allFinite() || !XDD.row(k).allFinite()) {
        status[k] = kBadInput;
        return;
      }
      for (int i = 0; i < m; ++i) s.x[i] = X(k, i);
      if (!run_program(program, pi, s.x, w.q)) {
        status[k] = kNoPoseStart;
        return;
      }
      for (int i = 0; i < model_.nq; ++i) Q(k, i) = w.q[i];
      const bool exact = k % stride == 0;
      status[k] = motion_row(w, s, plan, XD.data() + k * XD.rowStride(), XD.colStride(), XDD.data() + k * XDD.rowStride(), XDD.colStride(),
                             threshold, exact, &qd(k, 0), &qdd(k, 0), &margins(k, 0), exact ? &det[k] : nullptr);
    });
    if (unwrap) {
      nb::gil_scoped_release release;
      constexpr double kTwoPi = 2.0 * M_PI;
      for (int k = 1; k < n; ++k)
        for (int i : revolute) {
          const double q = Q(k, i);
          Q(k, i) = q + kTwoPi * std::nearbyint((Q(k - 1, i) - q) / kTwoPi);
        }
    }
    return {Q, qd, qdd, margins, det, status};
  }

  // motion_plan's blocks of J on task frame `task_frame` and rows `task_rows`, in their
  // order: (rows, columns, coupled columns) each (the tests' view of the plan).
  std::vector<std::tuple<std::vector<int>, std::vector<int>, std::vector<int>>> motion_blocks(
      int task_frame, const std::vector<int>& task_rows) const {
    std::vector<std::tuple<std::vector<int>, std::vector<int>, std::vector<int>>> out;
    for (const MotionBlock& b : motion_plan(task_frame, task_rows, "motion blocks").blocks)
      out.emplace_back(b.rows, b.cols, b.coupled);
    return out;
  }

  // numerics.inverse_condition of square matrices (N, n * n, each row-major) through
  // motion_batch's screen (threshold > 0, each row near the last anchor first; 0: exact):
  // the screen's test.
  Vec inverse_condition_batch(nb::DRef<const RowMat> A, int n, double threshold) {
    if (n < 0 || A.cols() != static_cast<Eigen::Index>(n) * n)
      throw std::invalid_argument("inverse_condition_batch: rows of n * n numbers");
    Vec out(A.rows());
    Screen s;
    s.K.assign(static_cast<std::size_t>(n) * n, 0.0);
    const double r = threshold * (1.0 + kScreenMargin);
    for (Eigen::Index k = 0; k < A.rows(); ++k) {
      const Mat M = Eigen::Map<const RowMat>(A.row(k).data(), n, n);
      if (!M.allFinite()) {
        out[k] = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      if (threshold > 0.0 && near_anchor(M, r, s)) {
        out[k] = r;
        continue;
      }
      Eigen::Map<RowMat>(s.K.data(), n, n).noalias() = M.transpose() * M;
      out[k] = screened_inverse_condition(M, s.K.data(), threshold, s);
    }
    return out;
  }

  int nq() const { return model_.nq; }
  int nv() const { return model_.nv; }

  // The single-state calls write into arrays the caller gives (returning
  // Eigen objects costs nanobind about 0.8 us each) and return a status:
  // 0 done, 1 no convergence, 2 singular G_u, 3 a removed row not closed,
  // 4 M_a singular, 5 an input of the wrong size or not finite, 8 a result not
  // finite for finite input (it overflowed: Eigen's allFinite on the few
  // outputs, nanoseconds). On a failure the Python side runs its own path,
  // which raises the library's error.

  // Newton on the kept rows from q_guess, into q_out.
  int assemble(RefVec q_a, RefVec q_guess, double tol, int max_iter, OutVec q_out, bool pose) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return kBusy;
    Work& w = *work_;
    if (q_out.size() != model_.nq) return kBadInput;
    if (const int b = begin(w, q_a, q_guess, pose); b != kOk) return b;
    const int status = newton(w, w.q, tol, max_iter);
    if (status == kOk) {  // a root at a singularity is still a root, but no W to remember
      build_G(w);
      if (factor(w)) remember(w);
    }
    q_out = w.q;
    return status;
  }

  // tau_a at (q_a, qd_a, qdd_a) and the configuration, assembled from q_guess.
  int inverse_dynamics(RefVec q_a, RefVec qd_a, RefVec qdd_a, RefVec q_guess, double tol, int max_iter,
                       OutVec tau_out, OutVec q_out, bool pose) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return kBusy;
    Work& w = *work_;
    if (!ok(qd_a, na_) || !ok(qdd_a, na_) || tau_out.size() != na_ || q_out.size() != model_.nq) return kBadInput;
    if (const int b = begin(w, q_a, q_guess, pose); b != kOk) return b;
    if (planar_) {  // the small LU by hand, as the compiled laws (control_id): the same numbers
      const int status = small_newton(w, tol, max_iter);
      if (status != kOk) return status;
      small_projected_id(w, qd_a, qdd_a, w.tau_a);
    } else {
      const int status = assembled(w, tol, max_iter);
      if (status != kOk) return status;
      projected_id(w, w.q, qd_a, qdd_a, w.tau_a);
    }
    if (!w.tau_a.allFinite()) return kOverflow;
    tau_out = w.tau_a;
    q_out = w.q;
    return kOk;
  }

  // qdd_a for the efforts tau_a at (q_a, qd_a), assembled from q_guess:
  // qdd_a = M_a^-1 (tau_a - C_a qd_a - g_a), M_a = W^T M_o W (CRBA, eq. 27), the bias by the
  // projected RNEA at qdd_a = 0. Status 4: M_a numerically singular (the Python
  // path then raises SingularConfigurationError).
  int forward_dynamics(RefVec q_a, RefVec qd_a, RefVec tau_a, RefVec q_guess, double tol, int max_iter,
                       OutVec qdd_out, OutVec q_out, bool pose) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return kBusy;
    Work& w = *work_;
    if (!ok(qd_a, na_) || !ok(tau_a, na_) || qdd_out.size() != na_ || q_out.size() != model_.nq) return kBadInput;
    if (const int b = begin(w, q_a, q_guess, pose); b != kOk) return b;
    int status = assembled(w, tol, max_iter);
    if (status != kOk) return status;
    status = forward(w, w.q, qd_a, tau_a, w.tau_a);
    if (status != kOk) return status;
    if (!w.tau_a.allFinite()) return kOverflow;
    qdd_out = w.tau_a;
    q_out = w.q;
    return kOk;
  }

  // (W, Wdot, M_o, C_o, M_a, C_a, g_a) at an assembled q and qd_a, into the given arrays.
  int dynamics(RefVec q_in, RefVec qd_a, OutMat W, OutMat Wd, OutMat M, OutMat C, OutMat Ma, OutMat Ca,
               OutVec ga) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return kBusy;
    Work& w = *work_;
    if (!ok(q_in, model_.nq) || !ok(qd_a, na_) || !shapes_ok(W, Wd, M, C, Ma, Ca, ga)) return kBadInput;
    w.q = q_in;
    evaluate(w, w.q, w.r);
    build_G(w);
    if (!factor(w)) return kSingular;
    matrices(w, w.q, qd_a, W, Wd, M, C, Ma, Ca, ga);
    if (!Wd.allFinite() || !Ca.allFinite()) return kOverflow;  // M, M_a, g_a depend on q only
    return kOk;
  }

  // Assembly from the guess and the matrices in one call, into one flat array
  // `out` (one allocation and one argument for Python: planar_pm.ActiveDynamics
  // views it): q (nq), v = W qd_a (nv), then row-major W, Wdot (nv x n_a), M_o,
  // C_o (nv x nv), M_a, C_a (n_a x n_a) and g_a (n_a).
  // With `ordered`, the rows of q, v, W and Wdot come in the order set_order gave
  // (the 3-RRR's paper order), M_o and C_o stay in Pinocchio's.
  int state_dynamics(RefVec q_a, RefVec qd_a, RefVec q_guess, double tol, int max_iter, OutVec out, bool ordered,
                     bool pose) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return kBusy;
    Work& w = *work_;
    const int nq = model_.nq, nv = model_.nv, na = na_;
    if (!ok(qd_a, na_) || out.size() != nq + nv + 2 * nv * na + 2 * nv * nv + 2 * na * na + na) return kBadInput;
    double* p = out.data();
    Eigen::Map<Vec> q_out(p, nq);
    Eigen::Map<Vec> v_out(p + nq, nv);
    p += nq + nv;
    using Rows = Eigen::Map<RowMat>;
    Rows W(p, nv, na), Wd(p + nv * na, nv, na);
    p += 2 * nv * na;
    Rows M(p, nv, nv), C(p + nv * nv, nv, nv);
    p += 2 * nv * nv;
    Rows Ma(p, na, na), Ca(p + na * na, na, na);
    p += 2 * na * na;
    Eigen::Map<Vec> ga(p, na);
    if (const int b = begin(w, q_a, q_guess, pose); b != kOk) return b;
    const int status = assembled(w, tol, max_iter);
    if (status != kOk) return status;
    matrices(w, w.q, qd_a, W, Wd, M, C, Ma, Ca, ga);
    if (!Wd.allFinite() || !Ca.allFinite()) return kOverflow;
    if (ordered && !order_.empty()) {
      for (int k = 0; k < model_.nv; ++k) {
        const int i = order_[k];
        q_out[k] = w.q[i];
        v_out[k] = w.v[i];
        W.row(k) = w.W.row(i);
        Wd.row(k) = w.Wd.row(i);
      }
    } else {
      q_out = w.q;
      v_out = w.v;
    }
    return kOk;
  }

  // The output order of state_dynamics(..., ordered=true): row k is coordinate order[k].
  void set_order(const std::vector<int>& order) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) throw std::runtime_error("this compiled chain is in use by another thread");
    if (model_.nq != model_.nv || static_cast<int>(order.size()) != model_.nv)
      throw std::invalid_argument("set_order: one index per coordinate (nq == nv)");
    for (int i : order)
      if (i < 0 || i >= model_.nv) throw std::invalid_argument("set_order: index out of range");
    order_ = order;
  }

  // Where the time of inverse_dynamics goes, stage by stage, at an assembled q
  // (benchmarks/bench_kinds.py prints it), on the path in use (the planar
  // kernel or Pinocchio's algorithms): the median over `reps` runs of each
  // stage, in nanoseconds, named. One Newton iteration costs an evaluation,
  // G and an LU.
  std::vector<std::tuple<std::string, double>> profile(RefVec q_in, RefVec qd_a, RefVec qdd_a, int reps) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) throw std::runtime_error("this compiled chain is in use by another thread");
    Work& w = *work_;
    using clock = std::chrono::steady_clock;
    std::vector<std::string> names = {"one evaluation (placements, closure rows)", "closure Jacobian G",
                                      "LU of G_u", "projected inverse dynamics after assembly"};
    std::vector<std::vector<double>> t(names.size());
    const Vec q = q_in;
    for (int n = 0; n < reps; ++n) {
      std::size_t s = 0;
      auto t0 = clock::now();
      auto lap = [&]() {
        const auto t1 = clock::now();
        t[s++].push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
        t0 = t1;
      };
      evaluate(w, q, w.r);
      lap();
      build_G(w);
      lap();
      factor(w);
      lap();
      projected_id(w, q, qd_a, qdd_a, w.tau_a);
      lap();
    }
    std::vector<std::tuple<std::string, double>> out;
    for (std::size_t k = 0; k < names.size(); ++k) {
      std::sort(t[k].begin(), t[k].end());
      out.emplace_back(names[k], t[k][t[k].size() / 2]);
    }
    return out;
  }

  // Inverse dynamics of N assembled states at once: rows of Q (N, nq), QD_a and
  // QDD_a (N, n_a); returns tau_a (N, n_a) and a status per row (0; 2 singular;
  // 3 the loops open by more than tol, every row, when tol >= 0; 5 not finite; 8 the
  // result not finite). The rows are shared among `threads` threads (0: every core),
  // each with its own scratch, with the GIL released.
  std::tuple<RowMat, Eigen::VectorXi> inverse_dynamics_batch(nb::DRef<const Mat> Q, nb::DRef<const Mat> QD,
                                                             nb::DRef<const Mat> QDD, double tol, int threads) {
    check_batch(Q, QD, QDD);
    RowMat out = RowMat::Zero(Q.rows(), na_);
    Eigen::VectorXi status = Eigen::VectorXi::Zero(Q.rows());
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return {out, Eigen::VectorXi::Constant(Q.rows(), kBusy)};
    run_rows(static_cast<int>(Q.rows()), threads, [&](Work& w, int k) {
      w.q = Q.row(k).transpose();
      if (!w.q.allFinite() || !QD.row(k).allFinite() || !QDD.row(k).allFinite()) {
        status[k] = kBadInput;
        return;
      }
      evaluate(w, w.q, w.r);
      if (tol >= 0.0 && full_residual(w) > tol) {
        status[k] = kRowOpen;
        return;
      }
      build_G(w);
      if (!factor(w)) {
        status[k] = kSingular;
        return;
      }
      projected_id(w, w.q, QD.row(k).transpose(), QDD.row(k).transpose(), w.tau_a);
      if (!w.tau_a.allFinite()) {
        status[k] = kOverflow;
        return;
      }
      out.row(k) = w.tau_a.transpose();
    });
    return {out, status};
  }

  // The closed chain's regressor at N assembled states (planar_pm.core.regressor):
  // Y_a = W^T Y_o(q, v, a), v = W qd_a, a = (qdd_a, a_u) with G a + Gdot v = 0, Y_o
  // Pinocchio's computeJointTorqueRegressor (nv, 10 nb); W^T applied as Y_oa - G_a^T
  // G_u^-T Y_ou (one solve). Rows (N, n_a 10 nb), each Y_a row-major; a status per
  // row as inverse_dynamics_batch.
  std::tuple<RowMat, Eigen::VectorXi> regressor_batch(nb::DRef<const Mat> Q, nb::DRef<const Mat> QD,
                                                      nb::DRef<const Mat> QDD, double tol, int threads) {
    check_batch(Q, QD, QDD);
    const Eigen::Index p = 10 * (model_.njoints - 1);
    RowMat out = RowMat::Zero(Q.rows(), na_ * p);
    Eigen::VectorXi status = Eigen::VectorXi::Zero(Q.rows());
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return {out, Eigen::VectorXi::Constant(Q.rows(), kBusy)};
    run_rows(static_cast<int>(Q.rows()), threads, [&](Work& w, int k) {
      w.q = Q.row(k).transpose();
      if (!w.q.allFinite() || !QD.row(k).allFinite() || !QDD.row(k).allFinite()) {
        status[k] = kBadInput;
        return;
      }
      evaluate(w, w.q, w.r);
      if (tol >= 0.0 && full_residual(w) > tol) {
        status[k] = kRowOpen;
        return;
      }
      build_G(w);
      if (!factor(w)) {
        status[k] = kSingular;
        return;
      }
      velocity(w, QD.row(k).transpose());
      for (int i = 0; i < na_; ++i) w.a[active_[i]] = QDD(k, i);
      for (int j = 0; j < nu_; ++j) w.a[dependent_[j]] = 0.0;
      if (planar_) {  // the frames' accelerations at a_u = 0, as p_projected_id
        p_rnea(w, w.v, w.a, true, w.tau);
        for (std::size_t l = 0; l < loops_.size(); ++l) {
          const Loop& lp = loops_[l];
          const Eigen::Vector2d d = p_point_acc(w, pf_[2 * l]) - p_point_acc(w, pf_[2 * l + 1]);
          for (size_t r = 0; r < lp.rows.size(); ++r) w.drift[lp.first + static_cast<int>(r)] = -d[lp.rows[r]];
        }
      } else {
        pin::rnea(model_, w.data, w.q, w.v, w.a);
        loop_drift(w, true, w.drift);
        w.drift = -w.drift;
      }
      w.au.noalias() = w.lu.solve(w.drift);
      for (int j = 0; j < nu_; ++j) w.a[dependent_[j]] = w.au[j];
      pin::computeJointTorqueRegressor(model_, w.data, w.q, w.v, w.a);
      const auto& Y = w.data.jointTorqueRegressor;
      Mat Yu(nu_, p), Ya(na_, p);
      for (int j = 0; j < nu_; ++j) Yu.row(j) = Y.row(dependent_[j]);
      for (int i = 0; i < na_; ++i) Ya.row(i) = Y.row(active_[i]);
      const Mat L = w.lu.transpose().solve(Yu);  // G_u^-T Y_ou
      Ya.noalias() -= w.Ga.transpose() * L;
      if (!Ya.allFinite()) {
        status[k] = kOverflow;
        return;
      }
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(out.row(k).data(), na_, p) = Ya;
    });
    return {out, status};
  }

  // Forward dynamics of N assembled states at once: qdd_a (N, n_a) for the
  // efforts TAU_a (N, n_a); a status per row (0, 2, 4, 5 or 8).
  std::tuple<RowMat, Eigen::VectorXi> forward_dynamics_batch(nb::DRef<const Mat> Q, nb::DRef<const Mat> QD,
                                                             nb::DRef<const Mat> TAU, double tol, int threads) {
    check_batch(Q, QD, TAU);
    RowMat out = RowMat::Zero(Q.rows(), na_);
    Eigen::VectorXi status = Eigen::VectorXi::Zero(Q.rows());
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return {out, Eigen::VectorXi::Constant(Q.rows(), kBusy)};
    run_rows(static_cast<int>(Q.rows()), threads, [&](Work& w, int k) {
      w.q = Q.row(k).transpose();
      if (!w.q.allFinite() || !QD.row(k).allFinite() || !TAU.row(k).allFinite()) {
        status[k] = kBadInput;
        return;
      }
      evaluate(w, w.q, w.r);
      if (tol >= 0.0 && full_residual(w) > tol) {
        status[k] = kRowOpen;
        return;
      }
      build_G(w);
      if (!factor(w)) {
        status[k] = kSingular;
        return;
      }
      status[k] = forward(w, w.q, QD.row(k).transpose(), TAU.row(k).transpose(), w.tau_a);
      if (status[k] == kOk && !w.tau_a.allFinite()) status[k] = kOverflow;
      if (status[k] == kOk) out.row(k) = w.tau_a.transpose();
    });
    return {out, status};
  }

  // ---- the plant's constrained dynamics on the planar kernel (planar_pm.Plant, engine
  // "planar") --------------------------------------------------------------------------
  // qdd (nv) of the open chain under the loops:
  //     M_o qdd + h(q, v) = S^T tau_a + G^T lambda,   G qdd = -Gdot v - Kd G v - Kp phi(q),
  // the system pinocchio::constraintDynamics solves for CONTACT_3D loops in
  // LOCAL_WORLD_ALIGNED with the Baumgarte corrector (its acceleration error -Kp (p_a -
  // p_b) - Kd (pdot_a - pdot_b) in world axes), on the kept x, y rows. By the null space
  // of G: qdd = p + W qdd_a with p = [0; G_u^-1 gamma], gamma = -Gdot v - Kd G v - Kp phi,
  // and W^T (M_o (p + W qdd_a) + h) = tau_a (W^T G^T = 0, W^T S^T = I): one 2-D forward
  // pass at a = 0 (Gdot v and the bodies' velocity accelerations), the LU of G_u, then
  // per body its centre-of-mass Jacobian along W for M_a = W^T M_o W and W^T RNEA(q, v,
  // p), and the Cholesky of M_a. At an assembled state with a
  // consistent velocity (phi = 0, G v = 0) this is the projected forward dynamics
  // (forward) with the drift; off the manifold the same Baumgarte pull as Pinocchio's.
  // Status kOk, kSingular (G_u), kSingularMass (M_a), kBadInput (sizes).
  int plant_acceleration(RefVec q, RefVec v, RefVec tau_a, double kp, double kd, OutVec qdd_out) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return kBusy;
    if (!planar_) return kBadInput;
    if (!ok(q, model_.nq) || !ok(v, model_.nv) || !ok(tau_a, na_) || qdd_out.size() != model_.nv) return kBadInput;
    Work& w = *work_;
    w.qn = q;
    w.vp = v;
    Vec tau = tau_a, qdd(model_.nv);
    const int status = plant_acc(w.qn, w.vp, tau, kp, kd, qdd);
    if (status == kOk) qdd_out = qdd;
    return status;
  }

  // plant_acceleration without the lock and the checks (the plant's own chain; q and v
  // must not be Work vectors that it overwrites: w.q, w.v, w.a).
  template <class T>
  int plant_acc(const Vec& q, const Vec& v, const T& tau_a, double kp, double kd, Vec& qdd,
                std::chrono::steady_clock::time_point* laps = nullptr) {
    Work& w = *work_;
    auto lap = [&laps]() {
      if (laps) *laps++ = std::chrono::steady_clock::now();
    };
    lap();
    const int nu = nu_, na = na_, nv = model_.nv;
    small_lu_ready(w);
    SmallLU& lu = w.slu;
    if (w.pwr.size() != static_cast<size_t>(nv) * na) {
      w.pwr.assign(static_cast<size_t>(nv) * na, 0.0);
      w.pjc.assign(3 * static_cast<size_t>(na), 0.0);
    }
    if (w.psol.size() < static_cast<size_t>(nu) * (1 + na)) w.psol.assign(static_cast<size_t>(nu) * (1 + na), 0.0);
    p_evaluate(w, q, w.r);  // placements and phi (the kept rows)
    lap();
    p_build_G(w);
    lap();
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nu; ++j) lu.a[i * nu + j] = w.G(i, dependent_[j]);
    if (!lu.factor(kPivotRatio)) return kSingular;
    lap();
    p_forward(w, v);  // zero accelerations: the points' accelerations are Gdot v
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Loop& lp = loops_[l];
      const Eigen::Vector2d d = p_point_acc(w, pf_[2 * l]) - p_point_acc(w, pf_[2 * l + 1]);
      for (size_t r = 0; r < lp.rows.size(); ++r) w.drift[lp.first + static_cast<int>(r)] = d[lp.rows[r]];
    }
    for (std::size_t l = 0; l < loops_.size(); ++l) {  // G v: the frames' points' velocities
      const Loop& lp = loops_[l];
      const Eigen::Vector2d d = p_point_vel(w, pf_[2 * l]) - p_point_vel(w, pf_[2 * l + 1]);
      for (size_t r = 0; r < lp.rows.size(); ++r) w.tau_u[lp.first + static_cast<int>(r)] = d[lp.rows[r]];
    }
    for (int r = 0; r < nu; ++r) w.au[r] = -w.drift[r] + (-(kp * w.r[r]) - kd * w.tau_u[r]);
    lap();
    // [p_u, G_u^-1 G_a] = G_u^-1 [gamma, G_a] in one solve (w.psol, (n_u, 1 + n_a) row-major),
    // then W = [I; -G_u^-1 G_a] row-major by v index (w.pwr)
    const int m = 1 + na;
    double* X = w.psol.data();
    for (int r = 0; r < nu; ++r) {
      X[r * m] = w.au[r];
      for (int i = 0; i < na; ++i) X[r * m + 1 + i] = w.G(r, active_[i]);
    }
    lu.solve_many(X, m);
    lap();
    double* Wr = w.pwr.data();
    for (int i = 0; i < na; ++i)
      for (int c = 0; c < na; ++c) Wr[active_[i] * na + c] = c == i ? 1.0 : 0.0;
    for (int j = 0; j < nu; ++j) {
      w.au[j] = X[j * m];
      for (int i = 0; i < na; ++i) Wr[dependent_[j] * na + i] = -X[j * m + 1 + i];
    }
    for (int i = 0; i < na; ++i) w.a[active_[i]] = 0.0;  // p = [0; p_u]
    for (int j = 0; j < nu; ++j) w.a[dependent_[j]] = w.au[j];
    double* M = w.ma.data();
    p_body_forces(w, Wr, w.a.data(), w.bias.data(), M);
    lap();
    if (!small_cholesky(M, na)) return kSingularMass;
    for (int i = 0; i < na; ++i) w.dqa[i] = tau_a[i] - w.bias[i];
    small_cholesky_solve(M, na, w.dqa.data());  // qdd_a
    for (int i = 0; i < na; ++i) qdd[active_[i]] = w.dqa[i];
    for (int j = 0; j < nu; ++j) {
      double s = w.au[j];
      for (int i = 0; i < na; ++i) s -= X[j * m + 1 + i] * w.dqa[i];
      qdd[dependent_[j]] = s;
    }
    lap();
    return kOk;
  }

  // Plant._project in C++ (robot.project_state on the compiled core): q_a and qd_a kept,
  // the dependent coordinates by Newton from q, their rates W qd_a; the same steps as
  // state_dynamics (no predictor: q is not a configuration this chain returned), so the
  // same numbers. A status; on any but kOk the caller projects in Python (its error).
  int plant_project(Vec& q, Vec& v, double tol, int max_iter) {
    Work& w = *work_;
    w.q = q;
    const int status = newton(w, w.q, tol, max_iter);
    if (status != kOk) return status;
    build_G(w);
    if (!factor(w)) return kSingular;
    build_W(w);
    for (int i = 0; i < na_; ++i) w.dqa[i] = v[active_[i]];
    w.v.noalias() = w.W * w.dqa;
    if (!w.q.allFinite() || !w.v.allFinite()) return kOverflow;
    q = w.q;
    v = w.v;
    return kOk;
  }

  // Max-norm of the loop-closure residual at q, every row, on the planar kernel.
  double plant_residual(const Vec& q) {
    Work& w = *work_;
    p_place(w, q);
    return p_full_residual(w);
  }

  // The two singularity margins of motion_batch at q (G_u's and [G; J_X]'s, screened
  // with threshold), on the planar kernel, without the lock (the plant's own chain, as
  // plant_acc): the vector environment's termination check (planar_pm.envs). The task
  // rows must be planar ones (0, 1, 5); par and ser receive the margins.
  void plant_margins(const Vec& q, int task_frame, const std::vector<int>& task_rows, double threshold,
                     double& par, double& ser) {
    Work& w = *work_;
    const int nv = model_.nv, m = static_cast<int>(task_rows.size());
    MotionWork& s = motion_work(nv, m);
    const pin::FrameIndex tf = static_cast<pin::FrameIndex>(task_frame);
    const PFrame task{static_cast<int>(model_.frames[tf].parentJoint) - 1,
                      model_.frames[tf].placement.translation().head<2>()};
    w.q = q;
    p_place(w, w.q);
    p_build_G(w);
    p_task_jacobian(w, task, task_rows, s.J);
    s.J.topRows(nu_) = w.G;
    for (int j = 0; j < nu_; ++j) w.Gu.col(j) = w.G.col(dependent_[j]);
    double margins[2];
    screen_margins(w, s, threshold, margins);
    par = margins[0];
    ser = margins[1];
  }
  bool margins_apply(int task_frame, const std::vector<int>& task_rows) const {
    if (!planar_ || task_frame < 0 || task_frame >= static_cast<int>(model_.nframes)) return false;
    if (nu_ + static_cast<int>(task_rows.size()) != model_.nv) return false;
    for (int r : task_rows)
      if (r != 0 && r != 1 && r != 5) return false;
    return true;
  }

  // Where plant_acc's time goes, stage by stage (benchmarks/bench_closed_loop.py prints
  // it): the median over `reps` runs of each, in nanoseconds, named.
  std::vector<std::tuple<std::string, double>> plant_profile(RefVec q_in, RefVec v_in, RefVec tau_a, double kp,
                                                             double kd, int reps) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) throw std::runtime_error("this compiled chain is in use by another thread");
    if (!planar_ || q_in.size() != model_.nq || v_in.size() != model_.nv || tau_a.size() != na_)
      throw std::invalid_argument("plant_profile: a planar chain and (nq, nv, n_a) inputs");
    Work& w = *work_;
    using clock = std::chrono::steady_clock;
    // the 7 stages between plant_acc's 8 laps, then the whole call
    const std::vector<std::string> names = {
        "placements and closure rows", "closure Jacobian G", "LU of G_u", "forward pass, gamma",
        "p_u and G_u^-1 G_a (one solve)", "W, bodies: J_c W, J_w W, M_a and W^T tau", "Cholesky of M_a, qdd",
        "the whole plant_acc"};
    std::vector<std::vector<double>> t(names.size());
    const Vec q = q_in, v = v_in, ta = tau_a;
    Vec qdd(model_.nv);
    std::vector<clock::time_point> laps(names.size());
    for (int n = 0; n < reps; ++n) {
      w.placed_ok = false;  // every evaluation places (a plant step's first may not)
      const auto t0 = clock::now();
      plant_acc(q, v, ta, kp, kd, qdd, laps.data());
      const auto t1 = clock::now();
      for (std::size_t k = 0; k + 1 < names.size(); ++k)
        t[k].push_back(std::chrono::duration<double, std::nano>(laps[k + 1] - laps[k]).count());
      t[names.size() - 1].push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    }
    std::vector<std::tuple<std::string, double>> out;
    for (std::size_t k = 0; k < names.size(); ++k) {
      std::sort(t[k].begin(), t[k].end());
      out.emplace_back(names[k], t[k][t[k].size() / 2]);
    }
    return out;
  }

  // The task poses (N, task_dim) of configurations Q (N, nq), row by row as the Python
  // core's _task_from_data: (x, y) of the task frame's origin, phi = atan2(R_10, R_00),
  // by Pinocchio's forward kinematics (the task frame of set_pose_start). Status 9
  // without one (the Python path then computes them).
  std::tuple<RowMat, int> task_poses(nb::DRef<const Mat> Q) {
    const int m = static_cast<int>(task_rows_.size());
    RowMat out = RowMat::Zero(Q.rows(), m);
    if (!has_pose_) return {out, kNoPoseStart};
    if (Q.cols() != model_.nq) throw std::invalid_argument("task_poses: (N, nq)");
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return {out, kBusy};
    Work& w = *work_;
    nb::gil_scoped_release release;
    for (Eigen::Index k = 0; k < Q.rows(); ++k) {
      w.q = Q.row(k).transpose();
      pin::forwardKinematics(model_, w.data, w.q);
      pin::updateFramePlacement(model_, w.data, task_id_);
      const pin::SE3& M = w.data.oMf[task_id_];
      for (int c = 0; c < m; ++c) {
        const int row = task_rows_[c];
        out(k, c) = row == 5 ? std::atan2(M.rotation()(1, 0), M.rotation()(0, 0)) : M.translation()[row];
      }
    }
    return {out, kOk};
  }

  // ---- the built-in controllers' calls (closed_loop.hpp), no lock: the loop holds it ----
  std::mutex& mutex() { return mu_; }

  // tau_a = M_a u + C_a qd_a + g_a at the configuration assembled from the guess (a full
  // configuration, with the predictor of start), into tau and q_out: inverse_dynamics.
  int control_id(const Vec& q_a, const Vec& qd_a, const Vec& u, const Vec& guess, double tol, int max_iter,
                 Vec& tau, Vec& q_out) {
    Work& w = *work_;
    if (!qd_a.allFinite() || !u.allFinite()) return kBadInput;
    if (const int b = begin(w, q_a, guess, false); b != kOk) return b;
    if (planar_) {  // the same steps with the small LU by hand (plant_acc's): no Eigen dispatch
      const int status = small_newton(w, tol, max_iter);
      if (status != kOk) return status;
      small_projected_id(w, qd_a, u, w.tau_a);
    } else {
      const int status = assembled(w, tol, max_iter);
      if (status != kOk) return status;
      projected_id(w, w.q, qd_a, u, w.tau_a);
    }
    if (!w.tau_a.allFinite()) return kOverflow;
    tau = w.tau_a;
    q_out = w.q;
    return kOk;
  }

  // assembled() on the planar kernel with SmallLU: Newton on the kept rows from w.q (the
  // steps of newton(), halved until the rows' max-norm falls), then G and the LU of G_u at
  // the root (w.slu; a pivot ratio below kPivotRatio: singular), remembered for the
  // predictor. Leaves the placements of w.q.
  int small_newton(Work& w, double tol, int max_iter) {
    const int nu = nu_;
    small_lu_ready(w);
    SmallLU& lu = w.slu;
    double res = p_evaluate(w, w.q, w.r);
    if (res > far_) return kFar;
    int it = 0, status = kNoConvergence;
    while (true) {
      if (res <= tol) {
        status = kOk;
        break;
      }
      if (it == max_iter) break;
      p_build_G(w);
      for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nu; ++j) lu.a[i * nu + j] = w.G(i, dependent_[j]);
      if (!lu.factor(0.0)) {
        status = kSingular;
        break;
      }
      w.step = w.r;
      lu.solve(w.step.data());
      double t = 1.0, res_n = res;
      bool descended = false;
      for (int h = 0; h < 30; ++h) {
        w.qn = w.q;
        for (int j = 0; j < nu; ++j) w.qn[dependent_[j]] -= t * w.step[j];
        res_n = p_evaluate(w, w.qn, w.rn);
        if (res_n < res || res_n <= tol) {
          descended = true;
          break;
        }
        t *= 0.5;
      }
      if (!descended) {
        p_evaluate(w, w.q, w.r);
        break;
      }
      w.q.swap(w.qn);
      w.r.swap(w.rn);
      res = res_n;
      ++it;
    }
    if (status != kOk && status != kSingular && res <= kFloorTol) status = kOk;
    if (status == kOk && p_full_residual(w) > std::max(kFloorTol, tol)) status = kRowOpen;
    if (status != kOk) return status;
    p_build_G(w);
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nu; ++j) lu.a[i * nu + j] = w.G(i, dependent_[j]);
    for (int j = 0; j < na_; ++j) w.Ga.col(j) = w.G.col(active_[j]);
    if (!lu.factor(kPivotRatio)) return kSingular;
    last_q_ = w.q;  // remember(): the predictor's G_u^-1 G_a, in one solve
    const int na = na_;
    if (w.psol.size() < static_cast<size_t>(nu) * (1 + na)) w.psol.assign(static_cast<size_t>(nu) * (1 + na), 0.0);
    double* X = w.psol.data();
    for (int r = 0; r < nu; ++r)
      for (int i = 0; i < na; ++i) X[r * na + i] = w.Ga(r, i);
    lu.solve_many(X, na);
    for (int r = 0; r < nu; ++r)
      for (int i = 0; i < na; ++i) last_Wu_(r, i) = X[r * na + i];
    has_last_ = true;
    return kOk;
  }

  // Per body b, from its centre-of-mass Jacobian (columns over its supporting joints k:
  // revolute w_k e_z x (c - t_k) and rate w_k, prismatic u_k): J_c W and J_w W, its
  // accelerations at qdd = a (c_dd = c_dd(a = 0) + J_c a, alpha = J_w a, the first from
  // the forward pass at (v, a = 0) in w: p_forward), and with them
  //     out = W^T RNEA(q, v, a) = sum_b (J_c W)^T m (c_dd - g) + (J_w W)^T I_zz alpha,
  //     M = W^T M_o W = sum_b m (J_c W)^T (J_c W) + I_zz (J_w W)^T (J_w W)  (lower part),
  // eq. 27's projection of the Newton-Euler forces without a backward pass (a planar
  // body's moment about its centre of mass is I_zz alpha) and without G_u^-T. W is
  // row-major by v index (nv, n_a); M may be null.
  void p_body_forces(Work& w, const double* Wr, const double* a, double* out, double* M) const {
    switch (na_) {  // fixed sizes unrolled (SmallLU's dispatch)
      case 2: return p_body_forces_n<2>(w, Wr, a, out, M);
      case 3: return p_body_forces_n<3>(w, Wr, a, out, M);
      default: return p_body_forces_n<0>(w, Wr, a, out, M);
    }
  }
  template <int NA>
  void p_body_forces_n(Work& w, const double* Wr, const double* a, double* out, double* M) const {
    const int na = NA > 0 ? NA : na_;
    if (M)
      for (int i = 0; i < na * na; ++i) M[i] = 0.0;
    for (int i = 0; i < na; ++i) out[i] = 0.0;
    double buf[NA > 0 ? 3 * NA : 1];
    if (NA == 0 && w.pjc.size() != 3 * static_cast<size_t>(na)) w.pjc.assign(3 * static_cast<size_t>(na), 0.0);
    double* jx = NA > 0 ? buf : w.pjc.data();
    double* jy = jx + na;
    double* jw = jy + na;
    const int nb = static_cast<int>(pj_.size());
    for (int b = 0; b < nb; ++b) {
      const PJoint& B = pj_[b];
      if (B.mass == 0.0 && B.izz == 0.0) continue;
      const Eigen::Vector2d rho = w.R[b] * B.lever, c = w.t[b] + rho;
      Eigen::Vector2d cdd = w.tdd[b] + w.al[b] * perp(rho) - (w.om[b] * w.om[b]) * rho;
      double alpha = w.al[b];
      for (int i = 0; i < na; ++i) jx[i] = jy[i] = jw[i] = 0.0;
      for (int k = b; k >= 0; k = pj_[k].parent) {
        const PJoint& K = pj_[k];
        const double* Wk = Wr + K.idx * na;
        const double ak = a[K.idx];
        if (K.revolute) {
          const double s = w.wz[k];
          const double cx = -s * (c.y() - w.t[k].y()), cy = s * (c.x() - w.t[k].x());
          for (int i = 0; i < na; ++i) {
            jx[i] += cx * Wk[i];
            jy[i] += cy * Wk[i];
            jw[i] += s * Wk[i];
          }
          cdd.x() += cx * ak;
          cdd.y() += cy * ak;
          alpha += s * ak;
        } else {
          const double cx = w.u[k].x(), cy = w.u[k].y();
          for (int i = 0; i < na; ++i) {
            jx[i] += cx * Wk[i];
            jy[i] += cy * Wk[i];
          }
          cdd.x() += cx * ak;
          cdd.y() += cy * ak;
        }
      }
      const double fx = B.mass * (cdd.x() - g2_.x()), fy = B.mass * (cdd.y() - g2_.y()), nz = B.izz * alpha;
      for (int i = 0; i < na; ++i) {
        out[i] += (jx[i] * fx + jy[i] * fy) + jw[i] * nz;
        if (!M) continue;
        const double mx = B.mass * jx[i], my = B.mass * jy[i], iw = B.izz * jw[i];
        for (int j = 0; j <= i; ++j) M[i * na + j] += (mx * jx[j] + my * jy[j]) + iw * jw[j];
      }
    }
  }

  // p_projected_id with the solves of w.slu (small_newton's factor) and its W (last_Wu_ =
  // G_u^-1 G_a): v = W qd_a, one forward pass at (v, a = 0) for the drift, a_u = -G_u^-1
  // drift - G_u^-1 G_a qdd_a (the loops closed: G a + Gdot v = 0), tau_a = W^T RNEA(q,
  // v, a) by p_body_forces.
  template <class A, class B>
  void small_projected_id(Work& w, const A& qd_a, const B& qdd_a, Vec& tau_a) const {
    const int nu = nu_, na = na_, nv = model_.nv;
    const SmallLU& lu = w.slu;
    if (w.pwr.size() != static_cast<size_t>(nv) * na) w.pwr.assign(static_cast<size_t>(nv) * na, 0.0);
    double* Wr = w.pwr.data();
    for (int i = 0; i < na; ++i) {
      for (int c = 0; c < na; ++c) Wr[active_[i] * na + c] = c == i ? 1.0 : 0.0;
      w.v[active_[i]] = qd_a[i];
      w.a[active_[i]] = qdd_a[i];
    }
    for (int j = 0; j < nu; ++j) {
      double sv = 0.0, sa = 0.0;
      for (int i = 0; i < na; ++i) {
        const double x = last_Wu_(j, i);
        Wr[dependent_[j] * na + i] = -x;
        sv += x * qd_a[i];
        sa += x * qdd_a[i];
      }
      w.v[dependent_[j]] = -sv;
      w.du[j] = sa;
    }
    p_forward(w, w.v);
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Loop& lp = loops_[l];
      const Eigen::Vector2d d = p_point_acc(w, pf_[2 * l]) - p_point_acc(w, pf_[2 * l + 1]);
      for (size_t r = 0; r < lp.rows.size(); ++r) w.au[lp.first + static_cast<int>(r)] = -d[lp.rows[r]];
    }
    lu.solve(w.au.data());
    for (int j = 0; j < nu; ++j) w.a[dependent_[j]] = w.au[j] - w.du[j];
    p_body_forces(w, Wr, w.a.data(), tau_a.data(), nullptr);
  }

  // Slotine-Li's regressor (planar_pm.core.regressor.slotine_li_regressor) at the
  // configuration assembled from the guess: with v = W qd_a, w = W v_r,
  //   Y_a = W^T [Y_o(q, 0, W a_r + Wdot v_r) + (Y_o(q, v + w, 0) - Y_o(q, v - w, 0)) / 4]
  // (Y_o Pinocchio's computeJointTorqueRegressor: the Christoffel form by polarisation),
  // into Y (n_a, 10 nb) and q_out.
  int control_regressor(const Vec& q_a, const Vec& qd_a, const Vec& v_r, const Vec& a_r, const Vec& guess,
                        double tol, int max_iter, Mat& Y, Vec& q_out) {
    Work& w = *work_;
    if (!qd_a.allFinite() || !v_r.allFinite() || !a_r.allFinite()) return kBadInput;
    if (const int b = begin(w, q_a, guess, false); b != kOk) return b;
    const int status = assembled(w, tol, max_iter);
    if (status != kOk) return status;
    build_W(w);
    w.v.noalias() = w.W * qd_a;
    if (planar_) p_W_rate(w);
    else pin_W_rate(w, w.q);
    w.du.noalias() = w.W * a_r;
    w.du.noalias() += w.Wd * v_r;  // W a_r + Wdot v_r
    w.vp.noalias() = w.W * v_r;
    Y = pin::computeJointTorqueRegressor(model_, w.data, w.q, w.zero_v, w.du);
    const Vec vpl = w.v + w.vp, vmi = w.v - w.vp;
    const Mat Yp = pin::computeJointTorqueRegressor(model_, w.data, w.q, vpl, w.zero_v);
    const Mat& Ym = pin::computeJointTorqueRegressor(model_, w.data, w.q, vmi, w.zero_v);
    Y += 0.25 * (Yp - Ym);
    Y = (w.W.transpose() * Y).eval();
    if (!Y.allFinite()) return kOverflow;
    q_out = w.q;
    return kOk;
  }

 private:
  template <class V>
  static bool ok(const V& x, int n) {
    return x.size() == n && x.allFinite();
  }

  void check_batch(const nb::DRef<const Mat>& Q, const nb::DRef<const Mat>& A, const nb::DRef<const Mat>& B) const {
    if (Q.cols() != model_.nq || A.cols() != na_ || B.cols() != na_ || A.rows() != Q.rows() ||
        B.rows() != Q.rows())
      throw std::invalid_argument("batch shapes: (N, nq), (N, n_a), (N, n_a)");
  }

  // Rows 0..n-1 through fn(work, row), on up to `threads` threads (0: every
  // core); small batches stay on the calling thread.
  template <class Fn>
  void run_rows(int n, int threads, Fn fn) {
    int nt = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    nt = std::min(nt, std::max(1, n / 64));
    nb::gil_scoped_release release;
    if (nt <= 1) {
      for (int k = 0; k < n; ++k) fn(*work_, k);
      return;
    }
    while (static_cast<int>(pool_.size()) < nt - 1) pool_.push_back(std::make_unique<Work>(model_, na_, nu_));
    std::vector<std::thread> ts;
    const int chunk = (n + nt - 1) / nt;
    for (int t = 1; t < nt; ++t) {
      Work* w = pool_[t - 1].get();
      const int lo = t * chunk, hi = std::min(n, lo + chunk);
      ts.emplace_back([&fn, w, lo, hi]() {
        for (int k = lo; k < hi; ++k) fn(*w, k);
      });
    }
    for (int k = 0; k < std::min(n, chunk); ++k) fn(*work_, k);
    for (auto& t : ts) t.join();
  }

  // w.q from the guess with q_a in place: q_guess (nq,) as start(), or with
  // `pose` a task pose (task_dim,) made a configuration (set_pose_start).
  int begin(Work& w, const RefVec& q_a, const RefVec& guess, bool pose) {
    if (!pose) return start(w, q_a, guess) ? kOk : kBadInput;
    if (!has_pose_) return kNoPoseStart;
    if (!ok(q_a, na_) || !ok(guess, static_cast<int>(task_rows_.size()))) return kBadInput;
    pose_configuration(w, guess);
    for (int i = 0; i < na_; ++i) w.q[active_[i]] = q_a[i];
    return kOk;
  }

  // Angles into (-pi, pi] (numpy's pi - mod(pi - a, 2 pi), five_bar._wrap; the same
  // bits without fmod where pi - a lies in [0, 2 pi), fmod's identity there).
  static double wrap_upper(double a) {
    constexpr double kTwoPi = 2.0 * M_PI;
    const double d = M_PI - a;
    if (d >= 0.0 && d < kTwoPi) return M_PI - d;
    double m = std::fmod(d, kTwoPi);
    if (m != 0.0 && m < 0.0) m += kTwoPi;
    return M_PI - m;
  }

  // Angles into [-pi, pi) (planar_pm.core.numerics.wrap_angle, Python's %).
  static double wrap_lower(double a) {
    constexpr double kTwoPi = 2.0 * M_PI;
    double m = std::fmod(a + M_PI, kTwoPi);
    if (m != 0.0 && m < 0.0) m += kTwoPi;
    return m - M_PI;
  }

  // w.q: the configuration of the task pose X (set_pose_start), home where none is found.
  void pose_configuration(Work& w, const RefVec& X) {
    if (program_.rows() > 0) {
      if (!run_program(X, w.q)) w.q = home_;
      return;
    }
    w.q = home_;
    if (!levenberg_marquardt(w, X)) w.q = home_;
  }

  bool run_program(const RefVec& X, Vec& q) const { return run_program(program_, PoseIndex{ix_, iy_, iphi_}, X, q); }

  // The task coordinates' places in a pose (x, y, phi; -1: none), from the task rows.
  struct PoseIndex {
    int ix = -1, iy = -1, iphi = -1;
  };

  // A program's rows checked (set_pose_start's form) against the task rows.
  PoseIndex check_program(const Eigen::Ref<const Mat>& program, const std::vector<int>& task_rows, const char* who) const {
    const std::string w(who);
    if (program.rows() > 0 && program.cols() != 12) throw std::invalid_argument(w + ": a program row has 12 numbers");
    PoseIndex pi;
    for (size_t k = 0; k < task_rows.size(); ++k) {
      const int r = task_rows[k];
      if (r != 0 && r != 1 && r != 5) throw std::invalid_argument(w + ": task rows are 0, 1 or 5");
      (r == 0 ? pi.ix : r == 1 ? pi.iy : pi.iphi) = static_cast<int>(k);
    }
    if (program.rows() > 0 && (pi.ix < 0 || pi.iy < 0)) throw std::invalid_argument(w + ": a program needs x and y");
    for (int k = 0; k < program.rows(); ++k) {
      const double type = program(k, 0);
      if (type != 0.0 && type != 1.0 && type != 2.0) throw std::invalid_argument(w + ": a row type is 0, 1 or 2");
      for (int c : {9, 10, 11}) {
        const double lo = (c == 11) ? -1.0 : 0.0;  // column 11: phi's index of a type-0 row, optional
        if (program(k, c) >= model_.nq || program(k, c) < lo || program(k, c) != std::floor(program(k, c)))
          throw std::invalid_argument(w + ": a program index out of range");
      }
    }
    return pi;
  }

  template <class P, class XV>
  static bool run_program(const P& program, const PoseIndex& pi, const XV& X, Vec& q) {
    const double x = X[pi.ix], y = X[pi.iy], phi = pi.iphi >= 0 ? X[pi.iphi] : 0.0;
    q.setZero();
    for (int k = 0; k < program.rows(); ++k) {
      const auto p = program.row(k);
      const int type = static_cast<int>(p[0]);
      const int i1 = static_cast<int>(p[9]), i2 = static_cast<int>(p[10]), i3 = static_cast<int>(p[11]);
      if (type == 0) {
        q[i1] = x;
        q[i2] = y;
        if (i3 >= 0) q[i3] = phi;
        continue;
      }
      double dx = x - p[1], dy = y - p[2];  // a leg on the task point itself (rad 0): T - A
      if (p[3] != 0.0) {
        double sa, ca;
        ::sincos(phi + p[4], &sa, &ca);
        dx = x + p[3] * ca - p[1];
        dy = y + p[3] * sa - p[2];
      }
      if (type == 2) {
        const double rho = std::hypot(dx, dy);
        if (!(rho >= p[5] && rho <= p[6])) return false;
        q[i1] = std::atan2(dy, dx);
        q[i2] = rho;
        continue;
      }
      const double l1 = p[5], l2 = p[6], s = p[7];
      const int flags = static_cast<int>(p[8]);
      const double r2 = dx * dx + dy * dy;
      if (r2 == 0.0) return false;
      const double r = std::sqrt(r2);
      const double cos_a = (l1 * l1 - l2 * l2 + r2) / (2.0 * l1 * r);
      const double cos_b = (l1 * l1 + l2 * l2 - r2) / (2.0 * l1 * l2);
      if (!(std::abs(cos_a) <= 1.0 + 1e-12) || !(std::abs(cos_b) <= 1.0 + 1e-12)) return false;
      double th = std::atan2(dy, dx) + s * std::acos(std::clamp(cos_a, -1.0, 1.0));
      if (flags & 1) th = wrap_upper(th);
      q[i1] = th;
      if (flags & 2) {
        const double ex = dx - l1 * std::cos(th), ey = dy - l1 * std::sin(th);
        q[i2] = wrap_upper(std::atan2(ey, ex) - th);
      } else {
        q[i2] = -s * (M_PI - std::acos(std::clamp(cos_b, -1.0, 1.0)));
      }
    }
    return true;
  }

  // The max-norm of [every closure row; task(q) - X] and the residual r = [kept rows; task(q) - X].
  double lm_evaluate(Work& w, const Vec& q, const RefVec& X, Vec& r) {
    pin_evaluate(w, q, lm_rk_);
    double worst = pin_full_residual(w);
    pin::updateFramePlacement(model_, w.data, task_id_);
    const pin::SE3& M = w.data.oMf[task_id_];
    r.head(nu_) = lm_rk_;
    for (size_t k = 0; k < task_rows_.size(); ++k) {
      const int row = task_rows_[k];
      double e = row == 5 ? wrap_lower(std::atan2(M.rotation()(1, 0), M.rotation()(0, 0)) - X[k])
                          : M.translation()[row] - X[k];
      r[nu_ + static_cast<int>(k)] = e;
      worst = std::max(worst, std::abs(e));
    }
    return worst;
  }

  // planar_pm.core.robot._newton_ik step for step: (J^T J + mu s I) dq = J^T r, mu
  // from 1e-12, tenfold up on a step that does not lower |r|^2, tenfold down on one
  // that does. From w.q; true with w.q the solution.
  bool levenberg_marquardt(Work& w, const RefVec& X) {
    Vec q = w.q;
    double res = lm_evaluate(w, q, X, lm_r_);
    double mu = 1e-12;
    for (int it = 0; res > pose_tol_ && it < pose_iter_; ++it) {
      pin_build_G(w);
      lm_J_.topRows(nu_) = w.G;
      lm_J6_.setZero();
      pin::getFrameJacobian(model_, w.data, task_id_, pin::LOCAL_WORLD_ALIGNED, lm_J6_);
      for (size_t k = 0; k < task_rows_.size(); ++k) lm_J_.row(nu_ + static_cast<int>(k)) = lm_J6_.row(task_rows_[k]);
      const Mat A = lm_J_.transpose() * lm_J_;
      const Vec g = lm_J_.transpose() * lm_r_;
      const double scale = std::max(A.diagonal().maxCoeff(), 1e-300);
      const double norm = lm_r_.squaredNorm();
      bool descended = false;
      double res_n = res;
      for (int h = 0; h < 40; ++h) {
        Mat Ad = A;
        Ad.diagonal().array() += mu * scale;
        Eigen::PartialPivLU<Mat> lu(Ad);
        if (lu.matrixLU().diagonal().cwiseAbs().minCoeff() == 0.0) {
          mu *= 10.0;
          continue;
        }
        lm_qn_ = q - lu.solve(g);
        res_n = lm_evaluate(w, lm_qn_, X, lm_rn_);
        if (lm_rn_.squaredNorm() < norm || res_n <= pose_tol_) {
          mu = std::max(mu / 10.0, 1e-15);
          descended = true;
          break;
        }
        mu *= 10.0;
      }
      if (!descended) break;
      q.swap(lm_qn_);
      lm_r_.swap(lm_rn_);
      res = res_n;
    }
    if (res > std::max(pose_tol_, kFloorTol)) return false;
    w.q = q;
    return true;
  }

  // w.q = q_guess with q_a in place. When q_guess is the configuration the
  // last call returned (the documented way to follow one assembly mode) and
  // q_a moved by at most kPredictMax, the dependent coordinates move along
  // that configuration's W first: q_u += W_u (q_a - q_a,last), a first-order
  // prediction that saves one Newton iteration. (For larger steps Newton from
  // the prediction and from the guess may reach different roots: there the
  // guess is used as given, as the Python path does.)
  bool start(Work& w, const RefVec& q_a, const RefVec& q_guess) {
    if (!ok(q_a, na_) || !ok(q_guess, model_.nq)) return false;
    w.q = q_guess;
    if (has_last_ && w.q == last_q_) {
      for (int i = 0; i < na_; ++i) w.dqa[i] = q_a[i] - last_q_[active_[i]];
      if (w.dqa.lpNorm<Eigen::Infinity>() > kPredictMax) {
        for (int i = 0; i < na_; ++i) w.q[active_[i]] = q_a[i];
        return true;
      }
      w.vu.noalias() = last_Wu_ * w.dqa;  // last_Wu_ = G_u^-1 G_a = -W_u
      for (int j = 0; j < nu_; ++j) w.q[dependent_[j]] -= w.vu[j];
    }
    for (int i = 0; i < na_; ++i) w.q[active_[i]] = q_a[i];
    return true;
  }

  // Newton from w.q, then G and the LU of G_u at the result (status 2 when singular).
  int assembled(Work& w, double tol, int max_iter) {
    int status = newton(w, w.q, tol, max_iter);
    if (status != kOk) return status;
    build_G(w);
    if (!factor(w)) return kSingular;
    remember(w);
    return kOk;
  }

  // The last assembled configuration and G_u^-1 G_a there (w's G and LU are at w.q).
  void remember(Work& w) {
    last_q_ = w.q;
    last_Wu_.noalias() = w.lu.solve(w.Ga);
    has_last_ = true;
  }

  // tau_a at an assembled q whose G and LU are in w, and whose joint placements
  // are in w.data (the last evaluate), eqs. 18-27: v = W qd_a; one RNEA at the
  // trial acceleration a0 = [qdd_a; 0] gives tau0 = M a0 + b and, on the way, the
  // joints' velocities and accelerations, from which the frames' classical
  // accelerations give the drift; qdd_u = -G_u^-1 (drift); then
  // tau = tau0 + M [0; qdd_u] with M by CRBA (cheaper than a second kinematic
  // pass and a second RNEA), and tau_a = tau_oa - G_a^T G_u^-T tau_ou.
  // Leaves M_o (upper triangle) in w.data.M.
  template <class A, class B>
  void projected_id(Work& w, const Vec& q, const A& qd_a, const B& qdd_a, Vec& tau_a) const {
    if (planar_) return p_projected_id(w, qd_a, qdd_a, tau_a);
    velocity(w, qd_a);
    for (int i = 0; i < na_; ++i) w.a[active_[i]] = qdd_a[i];
    for (int j = 0; j < nu_; ++j) w.a[dependent_[j]] = 0.0;
    w.tau = pin::rnea(model_, w.data, q, w.v, w.a);
    // RNEA's accelerations carry gravity (a_gf = a - g, the same -g in world axes
    // for every body): it cancels in the difference of the two frames' accelerations.
    loop_drift(w, true, w.drift);
    w.drift = -w.drift;
    w.au.noalias() = w.lu.solve(w.drift);
    pin::crba(model_, w.data, q);
    w.du.setZero();
    for (int j = 0; j < nu_; ++j) w.du[dependent_[j]] = w.au[j];
    w.tau.noalias() += w.data.M.selfadjointView<Eigen::Upper>() * w.du;
    for (int j = 0; j < nu_; ++j) w.tau_u[j] = w.tau[dependent_[j]];
    w.lam.noalias() = w.lu.transpose().solve(w.tau_u);
    for (int i = 0; i < na_; ++i) tau_a[i] = w.tau[active_[i]];
    tau_a.noalias() -= w.Ga.transpose() * w.lam;
  }

  // The classical acceleration of frame f's origin in world axes, from the joint
  // velocities and accelerations in w.data (gf: RNEA's, which carry -g) and
  // the joint placements there.
  Eigen::Vector3d classical(const Work& w, pin::FrameIndex f, bool gf) const {
    const pin::Frame& fr = model_.frames[f];
    const pin::JointIndex j = fr.parentJoint;
    const pin::Motion vf = fr.placement.actInv(w.data.v[j]);
    const pin::Motion af = fr.placement.actInv(gf ? w.data.a_gf[j] : w.data.a[j]);
    const Eigen::Vector3d local = af.linear() + vf.angular().cross(vf.linear());
    return w.data.oMi[j].rotation() * (fr.placement.rotation() * local);
  }

  // G a + Gdot v, the kept rows (planar_pm.core.closure's drift): for a 3d loop
  // the difference of the frames' classical accelerations, for a 6d loop
  // a_b - Ad(M_ba) a_a (spatial, LOCAL; exact on the constraint manifold), from
  // the accelerations in w.data (gf: RNEA's a_gf = a - g: the same -g for every
  // body, which cancels in both differences) and the frame placements there.
  void loop_drift(const Work& w, bool gf, Vec& out) const {
    for (const Loop& lp : loops_) {
      if (lp.six) {
        const pin::Frame &fa = model_.frames[lp.a], &fb = model_.frames[lp.b];
        const auto& acc = gf ? w.data.a_gf : w.data.a;
        const pin::Motion aa = fa.placement.actInv(acc[fa.parentJoint]);
        const pin::Motion ab = fb.placement.actInv(acc[fb.parentJoint]);
        const pin::SE3 Mab = w.data.oMf[lp.a].actInv(w.data.oMf[lp.b]);
        const pin::Motion::Vector6 d = (ab - Mab.actInv(aa)).toVector();
        for (size_t r = 0; r < lp.rows.size(); ++r) out[lp.first + static_cast<int>(r)] = d[lp.rows[r]];
      } else {
        const Eigen::Vector3d d = classical(w, lp.a, gf) - classical(w, lp.b, gf);
        for (size_t r = 0; r < lp.rows.size(); ++r) out[lp.first + static_cast<int>(r)] = d[lp.rows[r]];
      }
    }
  }

  // w.v = W qd_a from the LU of G_u.
  template <class A>
  void velocity(Work& w, const A& qd_a) const {
    for (int i = 0; i < na_; ++i) w.v[active_[i]] = qd_a[i];
    w.rhs.noalias() = -(w.Ga * qd_a);
    w.vu.noalias() = w.lu.solve(w.rhs);
    for (int j = 0; j < nu_; ++j) w.v[dependent_[j]] = w.vu[j];
  }

  // W = dq/dq_a (eq. 19) from the LU of G_u in w.
  void build_W(Work& w) const {
    w.Wu.noalias() = w.lu.solve(w.Ga);
    w.W.setZero();
    for (int i = 0; i < na_; ++i) w.W(active_[i], i) = 1.0;
    for (int j = 0; j < nu_; ++j) w.W.row(dependent_[j]) = -w.Wu.row(j);
  }

  // qdd_a for tau_a at an assembled q whose G and LU are in w.
  template <class A, class B>
  int forward(Work& w, const Vec& q, const A& qd_a, const B& tau_a, Vec& qdd) const {
    w.zero_a.setZero();
    projected_id(w, q, qd_a, w.zero_a, w.bias);  // leaves M_o in w.data.M (Pinocchio's path)
    build_W(w);
    if (planar_) {  // M_o W column by column: RNEA at rest, without gravity, at qdd = W e_j
      for (int j = 0; j < na_; ++j) {
        p_rnea(w, w.zero_v, w.W.col(j), false, w.tau);
        w.MW.col(j) = w.tau;
      }
    } else {
      w.MW.noalias() = w.data.M.selfadjointView<Eigen::Upper>() * w.W;
    }
    w.Ma.noalias() = w.W.transpose() * w.MW;
    w.llt.compute(w.Ma);
    if (w.llt.info() != Eigen::Success) return kSingularMass;
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (int i = 0; i < na_; ++i) {
      const double d = std::abs(w.llt.matrixLLT()(i, i));
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    const double ratio = hi > 0.0 ? (lo / hi) * (lo / hi) : 0.0;
    if (ratio <= 1e-12) return kSingularMass;  // the threshold of State.forward_dynamics
    w.dqa = tau_a - w.bias;
    qdd.noalias() = w.llt.solve(w.dqa);
    return kOk;
  }

  bool shapes_ok(const OutMat& W, const OutMat& Wd, const OutMat& M, const OutMat& C, const OutMat& Ma,
                 const OutMat& Ca, const OutVec& ga) const {
    const int nv = model_.nv;
    return W.rows() == nv && W.cols() == na_ && Wd.rows() == nv && Wd.cols() == na_ && M.rows() == nv &&
           M.cols() == nv && C.rows() == nv && C.cols() == nv && Ma.rows() == na_ && Ma.cols() == na_ &&
           Ca.rows() == na_ && Ca.cols() == na_ && ga.size() == na_;
  }

  // Wdot (nv x n_a) into w.Wd at an assembled q whose G, LU and W are in w, along
  // w.v: G_u Wdot_u = -Gdot W, Gdot W from the frames' Jacobian time variations
  // (3d loops) or by polarisation of the drift (a 6d loop). Pinocchio's algorithms.
  void pin_W_rate(Work& w, const Vec& q) const {
    if (any_six_) {
      // with a 6d loop: Gdot W by polarisation of the drift, a quadratic form on the
      // manifold: Gdot(v) w = (drift(v + w) - drift(v - w)) / 4 (closure.jacobian_rate_times)
      for (int j = 0; j < na_; ++j) {
        for (int sgn = 0; sgn < 2; ++sgn) {
          w.vp = w.v;
          if (sgn == 0) w.vp += w.W.col(j);
          else w.vp -= w.W.col(j);
          pin::forwardKinematics(model_, w.data, q, w.vp, w.zero_v);
          for (const Loop& lp : loops_) {
            pin::updateFramePlacement(model_, w.data, lp.a);
            pin::updateFramePlacement(model_, w.data, lp.b);
          }
          loop_drift(w, false, sgn == 0 ? w.dplus : w.dminus);
        }
        w.GdW.col(j) = 0.25 * (w.dplus - w.dminus);
      }
    } else {
      pin::computeJointJacobiansTimeVariation(model_, w.data, q, w.v);
      for (const Loop& lp : loops_) {
        w.dJa.setZero();
        w.dJb.setZero();
        pin::getFrameJacobianTimeVariation(model_, w.data, lp.a, pin::LOCAL_WORLD_ALIGNED, w.dJa);
        pin::getFrameJacobianTimeVariation(model_, w.data, lp.b, pin::LOCAL_WORLD_ALIGNED, w.dJb);
        for (size_t k = 0; k < lp.rows.size(); ++k)
          w.GdW.row(lp.first + static_cast<int>(k)).noalias() =
              (w.dJa.row(lp.rows[k]) - w.dJb.row(lp.rows[k])) * w.W;
      }
    }
    w.Wdu.noalias() = w.lu.solve(w.GdW);  // = -Wdot_u
    w.Wd.setZero();
    for (int j = 0; j < nu_; ++j) w.Wd.row(dependent_[j]) = -w.Wdu.row(j);
  }

  // (W, Wdot, M_o, C_o, M_a, C_a, g_a) at an assembled q whose G and LU are in w:
  // Wdot from G_u Wdot_u = -Gdot W (the frames' Jacobian time variations), M_o by
  // CRBA, C_o = computeCoriolisMatrix, M_a = W^T M_o W, C_a = W^T M_o Wdot + W^T C_o W,
  // g_a = W^T g_o (eq. 27). Leaves w.v = W qd_a.
  template <class A, class MO, class VO>
  void matrices(Work& w, const Vec& q, const A& qd_a, MO& W, MO& Wd, MO& M, MO& C, MO& Ma, MO& Ca,
                VO& ga) const {
    if (planar_) return p_matrices(w, qd_a, W, Wd, M, C, Ma, Ca, ga);
    build_W(w);
    W = w.W;
    w.v.noalias() = w.W * qd_a;
    pin_W_rate(w, q);
    Wd = w.Wd;
    pin::crba(model_, w.data, q);
    w.data.M.triangularView<Eigen::StrictlyLower>() = w.data.M.transpose().triangularView<Eigen::StrictlyLower>();
    M = w.data.M;
    pin::computeCoriolisMatrix(model_, w.data, q, w.v);
    C = w.data.C;
    pin::computeGeneralizedGravity(model_, w.data, q);
    w.MW.noalias() = w.data.M * w.W;
    Ma.noalias() = w.W.transpose() * w.MW;
    Ca.noalias() = w.MW.transpose() * w.Wd;
    w.CW.noalias() = w.data.C * w.W;
    Ca.noalias() += w.W.transpose() * w.CW;
    ga.noalias() = w.W.transpose() * w.data.g;
  }

  // ---- the planar kernel (set_planar) ----------------------------------------

  // Joint placements at q: T_j = T_parent P_j M_j(q_j) in 2-D. The placements of the
  // last q are kept (w.placed): the plant's residual check after a step and the next
  // step's first evaluation are at the same q (the same numbers, computed once).
  void p_place(Work& w, const Vec& q) const {
    if (w.placed_ok && q.size() == w.placed.size() && q == w.placed) return;
    w.placed_ok = false;
    for (std::size_t j = 0; j < pj_.size(); ++j) {
      const PJoint& J = pj_[j];
      Eigen::Matrix2d Rp;
      Eigen::Vector2d tp;
      if (J.parent < 0) {
        Rp = J.R0;
        tp = J.t0;
      } else {
        Rp.noalias() = w.R[J.parent] * J.R0;
        tp = w.t[J.parent] + w.R[J.parent] * J.t0;
      }
      const double x = q[J.idx];
      if (J.revolute) {
        const double c = std::cos(x), sn = J.sign * std::sin(x);
        w.R[j].col(0) = Rp.col(0) * c + Rp.col(1) * sn;
        w.R[j].col(1) = Rp.col(1) * c - Rp.col(0) * sn;
        w.t[j] = tp;
        w.wz[j] = J.sign * Rp.determinant();  // the axis along the world normal: +-1
      } else {
        w.R[j] = Rp;
        w.u[j] = Rp * J.axis;
        w.t[j] = tp + w.u[j] * x;
      }
    }
    w.placed = q;
    w.placed_ok = true;
  }

  Eigen::Vector2d p_point(const Work& w, const PFrame& f) const {
    return f.joint < 0 ? f.t : Eigen::Vector2d(w.t[f.joint] + w.R[f.joint] * f.t);
  }

  // Newton-Euler in world axes: velocities and accelerations of the joint
  // origins forward (a prismatic joint adds u v, u a and the Coriolis
  // 2 omega x u v), then each body's m (c_dd - g) and I_zz alpha, and the
  // subtree's force and moment about each origin backward; tau is the moment
  // about the axis (revolute) or the force along it (prismatic). The same
  // numbers as pinocchio::rnea for a planar chain (the tests compare them).
  template <class V, class A>
  void p_rnea(Work& w, const V& v, const A& a, bool gravity, Vec& tau) const {
    const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j < pj_.size(); ++j) {
      const PJoint& J = pj_[j];
      const int P = J.parent;
      const double omp = P < 0 ? 0.0 : w.om[P], alp = P < 0 ? 0.0 : w.al[P];
      const Eigen::Vector2d r = w.t[j] - (P < 0 ? zero : w.t[P]);
      const Eigen::Vector2d tdp = P < 0 ? zero : w.td[P], tddp = P < 0 ? zero : w.tdd[P];
      const double vj = v[J.idx], aj = a[J.idx];
      w.td[j] = tdp + omp * perp(r);
      w.tdd[j] = tddp + alp * perp(r) - (omp * omp) * r;
      if (J.revolute) {
        w.om[j] = omp + w.wz[j] * vj;
        w.al[j] = alp + w.wz[j] * aj;
      } else {
        w.om[j] = omp;
        w.al[j] = alp;
        w.td[j] += w.u[j] * vj;
        w.tdd[j] += w.u[j] * aj + (2.0 * omp * vj) * perp(w.u[j]);
      }
      w.f[j].setZero();
      w.nz[j] = 0.0;
    }
    for (int j = static_cast<int>(pj_.size()) - 1; j >= 0; --j) {
      const PJoint& J = pj_[j];
      if (J.mass != 0.0 || J.izz != 0.0) {
        const Eigen::Vector2d rho = w.R[j] * J.lever;
        Eigen::Vector2d cdd = w.tdd[j] + w.al[j] * perp(rho) - (w.om[j] * w.om[j]) * rho;
        if (gravity) cdd -= g2_;
        const Eigen::Vector2d F = J.mass * cdd;
        w.f[j] += F;
        w.nz[j] += J.izz * w.al[j] + cross2(rho, F);
      }
      tau[J.idx] = J.revolute ? w.wz[j] * w.nz[j] : w.u[j].dot(w.f[j]);
      if (J.parent >= 0) {
        w.f[J.parent] += w.f[j];
        w.nz[J.parent] += w.nz[j] + cross2(w.t[j] - w.t[J.parent], w.f[j]);
      }
    }
  }

  // Angular and origin velocities of every joint at v (p_rnea's forward pass, no accelerations).
  template <class V>
  void p_velocities(Work& w, const V& v) const {
    const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j < pj_.size(); ++j) {
      const PJoint& J = pj_[j];
      const int P = J.parent;
      const double omp = P < 0 ? 0.0 : w.om[P];
      const Eigen::Vector2d r = w.t[j] - (P < 0 ? zero : w.t[P]);
      w.td[j] = (P < 0 ? zero : w.td[P]) + omp * perp(r);
      w.om[j] = J.revolute ? omp + w.wz[j] * v[J.idx] : omp;
      if (!J.revolute) w.td[j] += w.u[j] * v[J.idx];
    }
  }

  // p_rnea's forward pass at v with zero accelerations (the joints' velocities and
  // accelerations: the points' accelerations are then Jdot v), without the forces.
  template <class V>
  void p_forward(Work& w, const V& v) const {
    const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j < pj_.size(); ++j) {
      const PJoint& J = pj_[j];
      const int P = J.parent;
      const double omp = P < 0 ? 0.0 : w.om[P], alp = P < 0 ? 0.0 : w.al[P];
      const Eigen::Vector2d r = w.t[j] - (P < 0 ? zero : w.t[P]);
      const Eigen::Vector2d tdp = P < 0 ? zero : w.td[P], tddp = P < 0 ? zero : w.tdd[P];
      const double vj = v[J.idx];
      w.td[j] = tdp + omp * perp(r);
      w.tdd[j] = tddp + alp * perp(r) - (omp * omp) * r;
      w.om[j] = J.revolute ? omp + w.wz[j] * vj : omp;
      w.al[j] = alp;
      if (!J.revolute) {
        w.td[j] += w.u[j] * vj;
        w.tdd[j] += (2.0 * omp * vj) * perp(w.u[j]);
      }
    }
  }

  // Column k of the velocity Jacobian of a point p carried by joint j's subtree, and its
  // time derivative (pdot: the point's velocity): revolute w_k e_z x (p - t_k), prismatic u_k.
  Eigen::Vector2d p_col(const Work& w, int k, const Eigen::Vector2d& p) const {
    return pj_[k].revolute ? Eigen::Vector2d(w.wz[k] * perp(p - w.t[k])) : w.u[k];
  }
  Eigen::Vector2d p_col_rate(const Work& w, int k, const Eigen::Vector2d& pdot) const {
    if (pj_[k].revolute) return w.wz[k] * perp(pdot - w.td[k]);
    const int P = pj_[k].parent;  // u_k turns with the parent
    return (P < 0 ? 0.0 : w.om[P]) * perp(w.u[k]);
  }

  // Wdot into w.Wd on the planar kernel, along w.v (placements, G, LU and W in w):
  // Gdot from the points' Jacobian rates; leaves the joints' velocities (p_velocities).
  void p_W_rate(Work& w) const {
    p_velocities(w, w.v);
    w.Gd.setZero();
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Loop& lp = loops_[l];
      for (int side = 0; side < 2; ++side) {
        const PFrame& fr = pf_[2 * l + side];
        if (fr.joint < 0) continue;
        const Eigen::Vector2d p = p_point(w, fr);
        const Eigen::Vector2d pd = w.td[fr.joint] + w.om[fr.joint] * perp(p - w.t[fr.joint]);
        const double sgn = side == 0 ? 1.0 : -1.0;
        for (int k = fr.joint; k >= 0; k = pj_[k].parent) {
          const Eigen::Vector2d col = p_col_rate(w, k, pd);
          for (size_t r = 0; r < lp.rows.size(); ++r)
            w.Gd(lp.first + static_cast<int>(r), pj_[k].idx) += sgn * col[lp.rows[r]];
        }
      }
    }
    w.GdW.noalias() = w.Gd * w.W;
    w.Wdu.noalias() = w.lu.solve(w.GdW);  // = -Wdot_u
    w.Wd.setZero();
    for (int j = 0; j < nu_; ++j) w.Wd.row(dependent_[j]) = -w.Wdu.row(j);
  }

  // The matrices of `matrices` for a planar chain whose placements, G and LU are
  // in w: Gdot from the points' Jacobian rates; M_o = sum_b m J_c^T J_c +
  // I_zz J_w^T J_w; C_o = sum_b m J_c^T Jdot_c (the Christoffel form: for a
  // point mass m J^T Jdot is it, and J_w is constant in the plane); g_o =
  // -sum_b m J_c^T g.
  template <class A, class MO, class VO>
  void p_matrices(Work& w, const A& qd_a, MO& W, MO& Wd, MO& M, MO& C, MO& Ma, MO& Ca, VO& ga) const {
    build_W(w);
    W = w.W;
    w.v.noalias() = w.W * qd_a;
    p_W_rate(w);
    Wd = w.Wd;
    M.setZero();
    C.setZero();
    w.g.setZero();
    for (std::size_t b = 0; b < pj_.size(); ++b) {
      const PJoint& B = pj_[b];
      if (B.mass == 0.0 && B.izz == 0.0) continue;
      const Eigen::Vector2d c = w.t[b] + w.R[b] * B.lever;
      const Eigen::Vector2d cd = w.td[b] + w.om[b] * perp(c - w.t[b]);
      for (int k1 = static_cast<int>(b); k1 >= 0; k1 = pj_[k1].parent) {
        const Eigen::Vector2d J1 = p_col(w, k1, c);
        const double w1 = pj_[k1].revolute ? w.wz[k1] : 0.0;
        const int i1 = pj_[k1].idx;
        w.g[i1] -= B.mass * J1.dot(g2_);
        for (int k2 = static_cast<int>(b); k2 >= 0; k2 = pj_[k2].parent) {
          const int i2 = pj_[k2].idx;
          const double w2 = pj_[k2].revolute ? w.wz[k2] : 0.0;
          M(i1, i2) += B.mass * J1.dot(p_col(w, k2, c)) + B.izz * w1 * w2;
          C(i1, i2) += B.mass * J1.dot(p_col_rate(w, k2, cd));
        }
      }
    }
    w.MW.noalias() = M * w.W;
    Ma.noalias() = w.W.transpose() * w.MW;
    Ca.noalias() = w.MW.transpose() * w.Wd;
    w.CW.noalias() = C * w.W;
    Ca.noalias() += w.W.transpose() * w.CW;
    ga.noalias() = w.W.transpose() * w.g;
  }

  // The velocity of a frame's point from the last forward pass (p_forward, p_velocities).
  Eigen::Vector2d p_point_vel(const Work& w, const PFrame& f) const {
    if (f.joint < 0) return Eigen::Vector2d::Zero();
    return w.td[f.joint] + w.om[f.joint] * perp(w.R[f.joint] * f.t);
  }

  // The acceleration of a frame's point from the last p_rnea's forward pass.
  Eigen::Vector2d p_point_acc(const Work& w, const PFrame& f) const {
    if (f.joint < 0) return Eigen::Vector2d::Zero();
    const Eigen::Vector2d rho = w.R[f.joint] * f.t;
    return w.tdd[f.joint] + w.al[f.joint] * perp(rho) - (w.om[f.joint] * w.om[f.joint]) * rho;
  }

  double p_evaluate(Work& w, const Vec& q, Vec& r) const {
    p_place(w, q);
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Loop& lp = loops_[l];
      const Eigen::Vector2d d = p_point(w, pf_[2 * l]) - p_point(w, pf_[2 * l + 1]);
      for (size_t k = 0; k < lp.rows.size(); ++k) r[lp.first + static_cast<int>(k)] = d[lp.rows[k]];
    }
    return nu_ ? r.cwiseAbs().maxCoeff() : 0.0;
  }

  double p_full_residual(const Work& w) const {
    double worst = 0.0;
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Eigen::Vector2d d = p_point(w, pf_[2 * l]) - p_point(w, pf_[2 * l + 1]);
      worst = std::max({worst, std::abs(d.x()), std::abs(d.y()), std::abs(dz_[l])});
    }
    return worst;
  }

  void p_build_G(Work& w) const {
    w.G.setZero();
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Loop& lp = loops_[l];
      for (int side = 0; side < 2; ++side) {
        const PFrame& fr = pf_[2 * l + side];
        const Eigen::Vector2d p = p_point(w, fr);
        const double sgn = side == 0 ? 1.0 : -1.0;
        const bool xy = lp.rows.size() == 2 && lp.rows[0] == 0 && lp.rows[1] == 1;  // both rows kept
        double* G = w.G.data();
        const Eigen::Index ld = w.G.rows();
        for (int k = fr.joint; k >= 0; k = pj_[k].parent) {
          const Eigen::Vector2d col = pj_[k].revolute ? Eigen::Vector2d(w.wz[k] * perp(p - w.t[k])) : w.u[k];
          double* g = G + pj_[k].idx * ld + lp.first;  // column idx, from row `first` (col-major)
          if (xy) {
            g[0] += sgn * col.x();
            g[1] += sgn * col.y();
          } else {
            for (size_t r = 0; r < lp.rows.size(); ++r) g[r] += sgn * col[lp.rows[r]];
          }
        }
      }
    }
  }

  // The planar projected_id: RNEA at the trial [qdd_a; 0], the drift from the
  // frames' point accelerations, qdd_u, and RNEA again at the full qdd (two
  // passes of a few hundred flops).
  template <class A, class B>
  void p_projected_id(Work& w, const A& qd_a, const B& qdd_a, Vec& tau_a) const {
    velocity(w, qd_a);
    for (int i = 0; i < na_; ++i) w.a[active_[i]] = qdd_a[i];
    for (int j = 0; j < nu_; ++j) w.a[dependent_[j]] = 0.0;
    p_rnea(w, w.v, w.a, true, w.tau);
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Loop& lp = loops_[l];
      const Eigen::Vector2d d = p_point_acc(w, pf_[2 * l]) - p_point_acc(w, pf_[2 * l + 1]);
      for (size_t r = 0; r < lp.rows.size(); ++r) w.drift[lp.first + static_cast<int>(r)] = -d[lp.rows[r]];
    }
    w.au.noalias() = w.lu.solve(w.drift);
    for (int j = 0; j < nu_; ++j) w.a[dependent_[j]] = w.au[j];
    p_rnea(w, w.v, w.a, true, w.tau);
    for (int j = 0; j < nu_; ++j) w.tau_u[j] = w.tau[dependent_[j]];
    w.lam.noalias() = w.lu.transpose().solve(w.tau_u);
    for (int i = 0; i < na_; ++i) tau_a[i] = w.tau[active_[i]];
    tau_a.noalias() -= w.Ga.transpose() * w.lam;
  }

  // G_u, G_a from G, and the LU of G_u; false when a pivot is below
  // LU_PIVOT_RATIO times the largest (a parallel singularity).
  bool factor(Work& w) const {
    for (int j = 0; j < nu_; ++j) w.Gu.col(j) = w.G.col(dependent_[j]);
    for (int j = 0; j < na_; ++j) w.Ga.col(j) = w.G.col(active_[j]);
    w.lu.compute(w.Gu);
    if (nu_ == 0) return true;
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (int i = 0; i < nu_; ++i) {
      const double d = std::abs(w.lu.matrixLU()(i, i));
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    return hi > 0.0 && lo / hi >= kPivotRatio;
  }

  // One kinematic pass at q: joint placements and Jacobians (computeJointJacobians),
  // the loops' frame placements (only theirs: a URDF has many more frames), and the
  // kept rows of the residual with their max-norm.
  double evaluate(Work& w, const Vec& q, Vec& r) const {
    if (planar_) return p_evaluate(w, q, r);
    return pin_evaluate(w, q, r);
  }

  // evaluate on Pinocchio's algorithms, whatever the kernel (the pose start's
  // Levenberg-Marquardt needs the joint Jacobians in w.data for the task frame).
  double pin_evaluate(Work& w, const Vec& q, Vec& r) const {
    pin::computeJointJacobians(model_, w.data, q);
    for (const Loop& lp : loops_) {
      pin::updateFramePlacement(model_, w.data, lp.a);
      pin::updateFramePlacement(model_, w.data, lp.b);
      if (lp.six) {
        const pin::Motion::Vector6 e = pin::log6(w.data.oMf[lp.a].actInv(w.data.oMf[lp.b])).toVector();
        for (size_t k = 0; k < lp.rows.size(); ++k) r[lp.first + static_cast<int>(k)] = e[lp.rows[k]];
      } else {
        const Eigen::Vector3d d = w.data.oMf[lp.a].translation() - w.data.oMf[lp.b].translation();
        for (size_t k = 0; k < lp.rows.size(); ++k) r[lp.first + static_cast<int>(k)] = d[lp.rows[k]];
      }
    }
    return nu_ ? r.cwiseAbs().maxCoeff() : 0.0;
  }

  double full_residual(const Work& w) const {
    if (planar_) return p_full_residual(w);
    return pin_full_residual(w);
  }

  double pin_full_residual(const Work& w) const {
    double worst = 0.0;
    for (const Loop& lp : loops_) {
      if (lp.six) {
        const pin::Motion::Vector6 e = pin::log6(w.data.oMf[lp.a].actInv(w.data.oMf[lp.b])).toVector();
        worst = std::max(worst, e.cwiseAbs().maxCoeff());
      } else {
        const Eigen::Vector3d d = w.data.oMf[lp.a].translation() - w.data.oMf[lp.b].translation();
        worst = std::max(worst, d.cwiseAbs().maxCoeff());
      }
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
  // axes (LOCAL_WORLD_ALIGNED linear rows), from the last evaluate's joint
  // Jacobians (world frame): column j of a point p's velocity is
  // J_j.linear + J_j.angular x p for the joints supporting it, the same
  // numbers as getFrameJacobian's without two 6 x nv matrices per loop.
  void build_G(Work& w) const {
    if (planar_) return p_build_G(w);
    pin_build_G(w);
  }

  void pin_build_G(Work& w) const {
    w.G.setZero();
    for (const Loop& lp : loops_) {
      if (lp.six) {  // Jlog6(M_ab) (J_b - Ad(M_ba) J_a), LOCAL (closure._jacobian_6d)
        const pin::SE3 Mab = w.data.oMf[lp.a].actInv(w.data.oMf[lp.b]);
        w.Ja6.setZero();
        w.Jb6.setZero();
        pin::getFrameJacobian(model_, w.data, lp.a, pin::LOCAL, w.Ja6);
        pin::getFrameJacobian(model_, w.data, lp.b, pin::LOCAL, w.Jb6);
        pin::Jlog6(Mab, w.Jlog);
        w.Jb6.noalias() -= Mab.inverse().toActionMatrix() * w.Ja6;
        w.blk.noalias() = w.Jlog * w.Jb6;
        for (size_t k = 0; k < lp.rows.size(); ++k) w.G.row(lp.first + static_cast<int>(k)) = w.blk.row(lp.rows[k]);
      } else {
        add_point_columns(w, lp, lp.cols_a, w.data.oMf[lp.a].translation(), 1.0);
        add_point_columns(w, lp, lp.cols_b, w.data.oMf[lp.b].translation(), -1.0);
      }
    }
  }

  void add_point_columns(Work& w, const Loop& lp, const std::vector<int>& cols, const Eigen::Vector3d& p,
                         double sign) const {
    for (int c : cols) {
      const auto Jc = w.data.J.col(c);
      const Eigen::Vector3d vel = Jc.head<3>() + Jc.tail<3>().cross(p);
      for (size_t k = 0; k < lp.rows.size(); ++k) w.G(lp.first + static_cast<int>(k), c) += sign * vel[lp.rows[k]];
    }
  }

  // Newton on the kept rows over the dependent coordinates, each step halved
  // until the max-norm of the rows falls (planar_pm.core.robot._newton_fk);
  // status 0 converged, 1 no convergence, 2 singular G_u, 3 a removed row not
  // closed. One kinematic pass per evaluation: on return w.data holds the
  // placements and joint Jacobians of q.
  int newton(Work& w, Vec& q, double tol, int max_iter) const {
    double res = evaluate(w, q, w.r);
    if (res > far_) return kFar;  // a start too far from the closure (see set_far)
    int it = 0, status = kNoConvergence;
    while (true) {
      if (res <= tol) {
        status = kOk;
        break;
      }
      if (it == max_iter) break;
      build_G(w);
      for (int j = 0; j < nu_; ++j) w.Gu.col(j) = w.G.col(dependent_[j]);
      w.lu.compute(w.Gu);
      if (w.lu.matrixLU().diagonal().cwiseAbs().minCoeff() == 0.0) {
        status = kSingular;
        break;
      }
      w.step.noalias() = w.lu.solve(w.r);
      double t = 1.0, res_n = res;
      bool descended = false;
      for (int h = 0; h < 30; ++h) {
        w.qn = q;
        for (int j = 0; j < nu_; ++j) w.qn[dependent_[j]] -= t * w.step[j];
        res_n = evaluate(w, w.qn, w.rn);
        if (res_n < res || res_n <= tol) {
          descended = true;
          break;
        }
        t *= 0.5;
      }
      if (!descended) {
        evaluate(w, q, w.r);  // the placements of q again, for the floor check below
        break;
      }
      q.swap(w.qn);
      w.r.swap(w.rn);
      res = res_n;
      ++it;
    }
    if (status != kOk && status != kSingular && res <= kFloorTol) status = kOk;
    if (status == kOk && full_residual(w) > std::max(kFloorTol, tol)) status = kRowOpen;
    return status;
  }

  int single_derivatives(bool fwd, const RefVec& q_a, const RefVec& qd_a, const RefVec& third, const RefVec& q_guess,
                         double tol, int max_iter, OutVec& out, bool pose) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) return kBusy;
    Work& w = *work_;
    const int na = na_, nq = model_.nq;
    if (!ok(qd_a, na) || !ok(third, na) || out.size() != na + nq + 3 * na * na) return kBadInput;
    if (const int b = begin(w, q_a, q_guess, pose); b != kOk) return b;
    const int status = assembled(w, tol, max_iter);
    if (status != kOk) return status;
    return derivatives_into(w, fwd, qd_a, third, out.data());
  }

  void check_batch_rows(const nb::DRef<const Mat>& QA, const nb::DRef<const Mat>& QD, const nb::DRef<const Mat>& X,
                        const nb::DRef<const Mat>& QG) const {
    const auto n = QA.rows();
    if (QA.cols() != na_ || QD.cols() != na_ || X.cols() != na_ || QG.cols() != model_.nq || QD.rows() != n ||
        X.rows() != n || (QG.rows() != n && QG.rows() != 1))
      throw std::invalid_argument("derivatives batch shapes: (N, n_a) three times and (N or 1, nq)");
  }

  // Scratch of the derivatives (a Work's), sized on first use.
  Deriv& deriv(Work& w) const {
    if (!w.deriv) {
      const int nv = model_.nv, na = na_, nu = nu_, nj = static_cast<int>(pj_.size());
      auto D = std::make_unique<Deriv>();
      for (Vec* x : {&D->v, &D->a, &D->tau_o, &D->dtau, &D->glam}) *x = Vec::Zero(nv);
      for (Vec* x : {&D->tau_a, &D->qdd}) *x = Vec::Zero(na);
      for (Vec* x : {&D->c0, &D->au, &D->tau_u, &D->lam, &D->dc}) *x = Vec::Zero(nu);
      for (Mat* x : {&D->Wd, &D->dA, &D->T, &D->Tq, &D->Tv, &D->GL}) *x = Mat::Zero(nv, na);
      for (Mat* x : {&D->GdW, &D->rhs, &D->Cq, &D->auq}) *x = Mat::Zero(nu, na);
      for (Mat* x : {&D->Dq, &D->Dv, &D->Ma, &D->Minv}) *x = Mat::Zero(na, na);
      for (Mat* x : {&D->dtq, &D->dtv, &D->M}) *x = Mat::Zero(nv, nv);
      for (Mat* x : {&D->dcq, &D->dcv}) *x = Mat::Zero(nu, nv);
      D->dWu.assign(na, Mat::Zero(nu, na));
      for (auto* m : {&D->vq, &D->aq, &D->av, &D->aa, &D->dJa, &D->dJb, &D->sq, &D->sv})
        *m = pin::Data::Matrix6x::Zero(6, nv);
      for (auto* m : {&D->cq, &D->cv, &D->cq_b, &D->cv_b, &D->Jp, &D->dvp})
        *m = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, nv);
      D->pth.assign(nj, 0.0);
      D->dom.assign(nj, 0.0);
      D->dal.assign(nj, 0.0);
      D->dnz.assign(nj, 0.0);
      for (auto* x : {&D->pt, &D->pu, &D->dtd, &D->dtdd, &D->df}) x->assign(nj, Eigen::Vector2d::Zero());
      w.deriv = std::move(D);
    }
    return *w.deriv;
  }

  // The derivatives at the assembled w.q (its G and LU in w) into p: tau_a (inverse) or
  // qdd_a (forward, for the efforts `third`), q, then row-major dtau_dq, dtau_dqd,
  // dtau_dqdd = M_a, or dqdd_dq = -M_a^-1 dtau_dq, dqdd_dqd = -M_a^-1 dtau_dqd and
  // dqdd_dtau = M_a^-1 (at the accelerations the efforts give). A status.
  template <class A, class B>
  int derivatives_into(Work& w, bool fwd, const A& qd_a, const B& third, double* p) const {
    Deriv& D = deriv(w);
    const int na = na_, nq = model_.nq;
    if (fwd) {
      const int status = forward(w, w.q, qd_a, third, D.qdd);  // leaves W, M_o W, M_a, its Cholesky
      if (status != kOk) return status;
      if (!D.qdd.allFinite()) return kOverflow;
      id_derivatives(w, D, qd_a, D.qdd, true);
    } else {
      id_derivatives(w, D, qd_a, third, false);
    }
    if (!D.Dq.allFinite() || !D.Dv.allFinite() || !D.tau_a.allFinite()) return kOverflow;
    Eigen::Map<Vec>(p + na, nq) = w.q;
    double* m = p + na + nq;
    Eigen::Map<RowMat> X(m, na, na), Y(m + na * na, na, na), Z(m + 2 * na * na, na, na);
    if (!fwd) {
      Eigen::Map<Vec>(p, na) = D.tau_a;
      X = D.Dq;
      Y = D.Dv;
      Z = D.Ma;
      return kOk;
    }
    D.Minv.setIdentity();
    w.llt.solveInPlace(D.Minv);
    Eigen::Map<Vec>(p, na) = D.qdd;
    X.noalias() = -D.Minv * D.Dq;
    Y.noalias() = -D.Minv * D.Dv;
    Z = D.Minv;
    if (!X.allFinite() || !Y.allFinite() || !Z.allFinite()) return kOverflow;
    return kOk;
  }

  // The derivatives of tau_a at (w.q, qd_a, qdd_a), w.q assembled with its G and LU in w,
  // into D.tau_a, D.Dq, D.Dv, D.Ma (planar_pm.core.derivatives.inverse_dynamics_derivatives).
  // `mw`: W, M_o W and M_a are in w already (forward()).
  template <class A, class B>
  void id_derivatives(Work& w, Deriv& D, const A& qd_a, const B& qdd_a, bool mw) const {
    if (planar_) return p_id_derivatives(w, D, qd_a, qdd_a, mw);
    pin_id_derivatives(w, D, qd_a, qdd_a, mw);
  }

  // Gdot(vel) W (rank x n_a) at w.q, vel tangent to the manifold: 3d loops from the
  // frames' Jacobian time variations; with a 6d loop by polarisation of the drift, a
  // quadratic form on the manifold (Gdot(v) w = (drift(v + w) - drift(v - w)) / 4, as
  // closure.jacobian_rate_times). Needs the loops' frame placements at w.q in w.data.
  template <class V>
  void gdot_times_W(Work& w, Deriv& D, const V& vel, Mat& out) const {
    if (any_six_) {
      for (int j = 0; j < na_; ++j) {
        for (int sgn = 0; sgn < 2; ++sgn) {
          w.vp = vel;
          if (sgn == 0) w.vp += w.W.col(j);
          else w.vp -= w.W.col(j);
          pin::forwardKinematics(model_, w.data, w.q, w.vp, w.zero_v);
          loop_drift(w, false, sgn == 0 ? w.dplus : w.dminus);
        }
        out.col(j) = 0.25 * (w.dplus - w.dminus);
      }
      return;
    }
    pin::computeJointJacobiansTimeVariation(model_, w.data, w.q, vel);
    for (const Loop& lp : loops_) {
      D.dJa.setZero();
      D.dJb.setZero();
      pin::getFrameJacobianTimeVariation(model_, w.data, lp.a, pin::LOCAL_WORLD_ALIGNED, D.dJa);
      pin::getFrameJacobianTimeVariation(model_, w.data, lp.b, pin::LOCAL_WORLD_ALIGNED, D.dJb);
      for (size_t k = 0; k < lp.rows.size(); ++k)
        out.row(lp.first + static_cast<int>(k)).noalias() = (D.dJa.row(lp.rows[k]) - D.dJb.row(lp.rows[k])) * w.W;
    }
  }

  // d/dq and d/dv (3 x nv) of a frame origin's classical acceleration (world axes),
  // from the WORLD spatial velocity and acceleration: v_p = v_o + w x p, a_p = a_o +
  // alpha x p + w x v_p (Pinocchio's LOCAL_WORLD_ALIGNED dq partials hold the point
  // fixed). After computeForwardKinematicsDerivatives.
  void classical_partials(Work& w, Deriv& D, pin::FrameIndex f, Eigen::Matrix<double, 3, Eigen::Dynamic>& dq,
                          Eigen::Matrix<double, 3, Eigen::Dynamic>& dv) const {
    D.vq.setZero();
    D.aq.setZero();
    D.av.setZero();
    D.aa.setZero();
    pin::getFrameAccelerationDerivatives(model_, w.data, f, pin::WORLD, D.vq, D.aq, D.av, D.aa);
    const Eigen::Vector3d p = w.data.oMf[f].translation();
    const pin::Motion vel = pin::getFrameVelocity(model_, w.data, f, pin::WORLD);
    const pin::Motion acc = pin::getFrameAcceleration(model_, w.data, f, pin::WORLD);
    const Eigen::Vector3d om = vel.angular(), vp = vel.linear() + om.cross(p);
    const Eigen::Matrix3d P = pin::skew(p), Wx = pin::skew(om), V = pin::skew(vp), A = pin::skew(Eigen::Vector3d(acc.angular()));
    D.Jp.noalias() = D.aa.topRows<3>() - P * D.aa.bottomRows<3>();
    D.dvp.noalias() = D.vq.topRows<3>() - P * D.vq.bottomRows<3>() + Wx * D.Jp;
    dq.noalias() = D.aq.topRows<3>() - P * D.aq.bottomRows<3>() + A * D.Jp - V * D.vq.bottomRows<3>() + Wx * D.dvp;
    dv.noalias() = D.av.topRows<3>() - P * D.av.bottomRows<3>() - V * D.aa.bottomRows<3>() + Wx * D.Jp;
  }

  // A 6d loop's rows of d/dq and d/dv of psi = a_b - Ad(M_ba) a_a (spatial accelerations,
  // LOCAL: the drift's expression) into D.dcq, D.dcv. The variation of Ad(M_ba) itself,
  // (J_a - J_b) dq x Ad(M_ba) a_a on the manifold, vanishes along its tangent (G W = 0),
  // the only directions the q partials are taken in. After computeForwardKinematicsDerivatives.
  void spatial_partials(Work& w, Deriv& D, const Loop& lp) const {
    for (auto* m : {&D.vq, &D.sq, &D.sv, &D.aa}) m->setZero();  // it writes the supporting columns only
    pin::getFrameAccelerationDerivatives(model_, w.data, lp.b, pin::LOCAL, D.vq, D.sq, D.sv, D.aa);
    for (auto* m : {&D.vq, &D.aq, &D.av, &D.aa}) m->setZero();
    pin::getFrameAccelerationDerivatives(model_, w.data, lp.a, pin::LOCAL, D.vq, D.aq, D.av, D.aa);
    const pin::SE3 Mab = w.data.oMf[lp.a].actInv(w.data.oMf[lp.b]);
    const Eigen::Matrix<double, 6, 6> Ad = Mab.inverse().toActionMatrix();
    D.sq.noalias() -= Ad * D.aq;
    D.sv.noalias() -= Ad * D.av;
    for (size_t k = 0; k < lp.rows.size(); ++k) {
      const int r = lp.first + static_cast<int>(k);
      D.dcq.row(r) = D.sq.row(lp.rows[k]);
      D.dcv.row(r) = D.sv.row(lp.rows[k]);
    }
  }

  // id_derivatives on Pinocchio's algorithms (any chain, 3d and 6d loops): RNEA
  // derivatives, the frames' acceleration derivatives, Gdot along v and each W e_j.
  // tau_a = W^T tau_o and G^T lambda = the constraint part of tau_o give
  // (dW/dq_a,j)^T tau_o = -(Gdot(W e_j) W)^T lambda; along qd_a the dependent
  // accelerations move by 2 Wdot (the closure's quadratic form is symmetric on the
  // tangent).
  template <class A, class B>
  void pin_id_derivatives(Work& w, Deriv& D, const A& qd_a, const B& qdd_a, bool mw) const {
    const int na = na_;
    if (!mw) build_W(w);
    for (const Loop& lp : loops_) {
      pin::updateFramePlacement(model_, w.data, lp.a);
      pin::updateFramePlacement(model_, w.data, lp.b);
    }
    D.v.noalias() = w.W * qd_a;
    gdot_times_W(w, D, D.v, D.GdW);
    w.Wdu = w.lu.solve(D.GdW);
    D.Wd.setZero();
    for (int j = 0; j < nu_; ++j) D.Wd.row(dependent_[j]) = -w.Wdu.row(j);
    for (int j = 0; j < na; ++j) gdot_times_W(w, D, w.W.col(j), D.dWu[j]);  // Gdot(W e_j) W
    // the acceleration on the manifold: a_a = qdd_a, G_u a_u = -(G_a qdd_a + Gdot v)
    D.a.setZero();
    for (int i = 0; i < na; ++i) D.a[active_[i]] = qdd_a[i];
    pin::forwardKinematics(model_, w.data, w.q, D.v, D.a);
    loop_drift(w, false, D.c0);
    D.au = w.lu.solve(D.c0);
    for (int j = 0; j < nu_; ++j) D.a[dependent_[j]] = -D.au[j];
    D.tau_o = pin::rnea(model_, w.data, w.q, D.v, D.a);
    D.dtq.setZero();
    D.dtv.setZero();
    D.M.setZero();
    pin::computeRNEADerivatives(model_, w.data, w.q, D.v, D.a, D.dtq, D.dtv, D.M);
    D.M.triangularView<Eigen::StrictlyLower>() = D.M.transpose().triangularView<Eigen::StrictlyLower>();
    pin::computeForwardKinematicsDerivatives(model_, w.data, w.q, D.v, D.a);
    for (const Loop& lp : loops_) {
      if (lp.six) {
        spatial_partials(w, D, lp);
        continue;
      }
      classical_partials(w, D, lp.a, D.cq, D.cv);
      classical_partials(w, D, lp.b, D.cq_b, D.cv_b);
      for (size_t k = 0; k < lp.rows.size(); ++k) {
        const int r = lp.first + static_cast<int>(k), c = lp.rows[k];
        D.dcq.row(r) = D.cq.row(c) - D.cq_b.row(c);
        D.dcv.row(r) = D.cv.row(c) - D.cv_b.row(c);
      }
    }
    for (int j = 0; j < nu_; ++j) D.tau_u[j] = D.tau_o[dependent_[j]];
    D.lam = w.lu.transpose().solve(D.tau_u);
    // q_a: dq = W, dv = Wdot, da_u = -G_u^-1 (dc/dq W + dc/dv Wdot)
    D.rhs.noalias() = D.dcq * w.W;
    D.rhs.noalias() += D.dcv * D.Wd;
    D.auq = w.lu.solve(D.rhs);
    D.dA.setZero();
    for (int j = 0; j < nu_; ++j) D.dA.row(dependent_[j]) = -D.auq.row(j);
    D.T.noalias() = D.dtq * w.W;
    D.T.noalias() += D.dtv * D.Wd;
    D.T.noalias() += D.M * D.dA;
    D.Dq.noalias() = w.W.transpose() * D.T;
    for (int j = 0; j < na; ++j) D.Dq.col(j).noalias() -= D.dWu[j].transpose() * D.lam;
    // qd_a: dv = W, da = 2 Wdot
    D.T.noalias() = D.dtv * w.W;
    D.T.noalias() += 2.0 * (D.M * D.Wd);
    D.Dv.noalias() = w.W.transpose() * D.T;
    if (mw) {
      D.Ma = w.Ma;
    } else {
      w.MW.noalias() = D.M * w.W;
      D.Ma.noalias() = w.W.transpose() * w.MW;
    }
    D.tau_a.noalias() = w.W.transpose() * D.tau_o;
  }

  // ---- the planar kernel's derivatives: forward-mode tangents of its recursions ----
  // With the values of one p_rnea pass at (q, v, a) in w and a direction (dq, dv, da = 0)
  // at constant q_a rows of a: p_tangent_place gives the joints' placement tangents
  // (angle, origin, prismatic axis: the velocity recursion along dq), p_tangent_rnea the
  // tangents of tau_o and of the loops' point accelerations (the drift), p_tangent_G
  // Gdot along dq, p_tangent_G_lambda Gdot(dq)^T lambda.

  template <class V>
  void p_tangent_place(const Work& w, Deriv& D, const V& dq) const {
    const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j < pj_.size(); ++j) {
      const PJoint& J = pj_[j];
      const int P = J.parent;
      const double thp = P < 0 ? 0.0 : D.pth[P];
      const Eigen::Vector2d r = w.t[j] - (P < 0 ? zero : w.t[P]);
      D.pt[j] = (P < 0 ? zero : D.pt[P]) + thp * perp(r);
      if (J.revolute) {
        D.pth[j] = thp + w.wz[j] * dq[J.idx];
      } else {
        D.pth[j] = thp;
        D.pu[j] = thp * perp(w.u[j]);
        D.pt[j] += w.u[j] * dq[J.idx];
      }
    }
  }

  void p_zero_place(Deriv& D) const {
    std::fill(D.pth.begin(), D.pth.end(), 0.0);
    for (auto* x : {&D.pt, &D.pu}) std::fill(x->begin(), x->end(), Eigen::Vector2d::Zero());
  }

  // The tangent of a loop point and of column k of its velocity Jacobian.
  Eigen::Vector2d p_point_tangent(const Work& w, const Deriv& D, const PFrame& fr, const Eigen::Vector2d& p) const {
    return D.pt[fr.joint] + D.pth[fr.joint] * perp(p - w.t[fr.joint]);
  }
  Eigen::Vector2d p_col_tangent(const Work& w, const Deriv& D, int k, const Eigen::Vector2d& dp) const {
    return pj_[k].revolute ? Eigen::Vector2d(w.wz[k] * perp(dp - D.pt[k])) : D.pu[k];
  }

  void p_tangent_G(const Work& w, const Deriv& D, Mat& Gd) const {
    Gd.setZero();
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Loop& lp = loops_[l];
      for (int side = 0; side < 2; ++side) {
        const PFrame& fr = pf_[2 * l + side];
        if (fr.joint < 0) continue;
        const Eigen::Vector2d dp = p_point_tangent(w, D, fr, p_point(w, fr));
        const double sgn = side == 0 ? 1.0 : -1.0;
        for (int k = fr.joint; k >= 0; k = pj_[k].parent) {
          const Eigen::Vector2d col = p_col_tangent(w, D, k, dp);
          for (size_t r = 0; r < lp.rows.size(); ++r) Gd(lp.first + static_cast<int>(r), pj_[k].idx) += sgn * col[lp.rows[r]];
        }
      }
    }
  }

  void p_tangent_G_lambda(const Work& w, const Deriv& D, const Vec& lam, Vec& out) const {
    out.setZero();
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Loop& lp = loops_[l];
      for (int side = 0; side < 2; ++side) {
        const PFrame& fr = pf_[2 * l + side];
        if (fr.joint < 0) continue;
        const Eigen::Vector2d dp = p_point_tangent(w, D, fr, p_point(w, fr));
        const double sgn = side == 0 ? 1.0 : -1.0;
        for (int k = fr.joint; k >= 0; k = pj_[k].parent) {
          const Eigen::Vector2d col = p_col_tangent(w, D, k, dp);
          double s = 0.0;
          for (size_t r = 0; r < lp.rows.size(); ++r) s += lam[lp.first + static_cast<int>(r)] * col[lp.rows[r]];
          out[pj_[k].idx] += sgn * s;
        }
      }
    }
  }

  // Tangents of p_rnea (with gravity) at the values in w (the last p_rnea: w.v, w.a) along
  // the placement tangent in D (zero: p_zero_place) and dv, da = 0: into dtau (nv) and
  // dc (rank, the loops' point accelerations a - b, the drift's tangent).
  template <class V>
  void p_tangent_rnea(const Work& w, Deriv& D, const V& dv, Vec& dtau, Vec& dc) const {
    const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j < pj_.size(); ++j) {
      const PJoint& J = pj_[j];
      const int P = J.parent;
      const double omp = P < 0 ? 0.0 : w.om[P], alp = P < 0 ? 0.0 : w.al[P];
      const double domp = P < 0 ? 0.0 : D.dom[P], dalp = P < 0 ? 0.0 : D.dal[P];
      const Eigen::Vector2d r = w.t[j] - (P < 0 ? zero : w.t[P]);
      const Eigen::Vector2d dr = D.pt[j] - (P < 0 ? zero : D.pt[P]);
      D.dtd[j] = (P < 0 ? zero : D.dtd[P]) + domp * perp(r) + omp * perp(dr);
      D.dtdd[j] = (P < 0 ? zero : D.dtdd[P]) + dalp * perp(r) + alp * perp(dr) - (2.0 * omp * domp) * r - (omp * omp) * dr;
      const double vj = w.v[J.idx], aj = w.a[J.idx], dvj = dv[J.idx];
      D.dal[j] = dalp;
      if (J.revolute) {
        D.dom[j] = domp + w.wz[j] * dvj;
      } else {
        D.dom[j] = domp;
        const Eigen::Vector2d& u = w.u[j];
        const Eigen::Vector2d& du = D.pu[j];
        D.dtd[j] += du * vj + u * dvj;
        D.dtdd[j] += du * aj + (2.0 * (domp * vj + omp * dvj)) * perp(u) + (2.0 * omp * vj) * perp(du);
      }
      D.df[j].setZero();
      D.dnz[j] = 0.0;
    }
    for (int j = static_cast<int>(pj_.size()) - 1; j >= 0; --j) {
      const PJoint& J = pj_[j];
      if (J.mass != 0.0 || J.izz != 0.0) {
        const Eigen::Vector2d rho = w.R[j] * J.lever;
        const Eigen::Vector2d drho = D.pth[j] * perp(rho);
        const Eigen::Vector2d F =
            J.mass * (w.tdd[j] + w.al[j] * perp(rho) - (w.om[j] * w.om[j]) * rho - g2_);
        const Eigen::Vector2d dF = J.mass * (D.dtdd[j] + D.dal[j] * perp(rho) + w.al[j] * perp(drho) -
                                             (2.0 * w.om[j] * D.dom[j]) * rho - (w.om[j] * w.om[j]) * drho);
        D.df[j] += dF;
        D.dnz[j] += J.izz * D.dal[j] + cross2(drho, F) + cross2(rho, dF);
      }
      dtau[J.idx] = J.revolute ? w.wz[j] * D.dnz[j] : D.pu[j].dot(w.f[j]) + w.u[j].dot(D.df[j]);
      if (J.parent >= 0) {
        const int P = J.parent;
        D.df[P] += D.df[j];
        D.dnz[P] += D.dnz[j] + cross2(D.pt[j] - D.pt[P], w.f[j]) + cross2(w.t[j] - w.t[P], D.df[j]);
      }
    }
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      const Loop& lp = loops_[l];
      const Eigen::Vector2d d = p_point_acc_tangent(w, D, pf_[2 * l]) - p_point_acc_tangent(w, D, pf_[2 * l + 1]);
      for (size_t r = 0; r < lp.rows.size(); ++r) dc[lp.first + static_cast<int>(r)] = d[lp.rows[r]];
    }
  }

  Eigen::Vector2d p_point_acc_tangent(const Work& w, const Deriv& D, const PFrame& f) const {
    if (f.joint < 0) return Eigen::Vector2d::Zero();
    const int j = f.joint;
    const Eigen::Vector2d rho = w.R[j] * f.t, drho = D.pth[j] * perp(rho);
    return D.dtdd[j] + D.dal[j] * perp(rho) + w.al[j] * perp(drho) - (2.0 * w.om[j] * D.dom[j]) * rho -
           (w.om[j] * w.om[j]) * drho;
  }

  // id_derivatives on the planar kernel: M_o W by RNEA at rest (unless `mw`), one value
  // pass (p_projected_id at qdd_a: tau_o, lambda), Gdot along v (Wdot), and per
  // actuated coordinate one tangent pass along dq = W e_j, dv = Wdot e_j and one along
  // dv = W e_j; the dependent accelerations' tangents from the drift's,
  // da_u = -G_u^-1 dc (2 Wdot along qd_a), then dtau_a = W^T dtau_o + (M_o W)^T da -
  // W^T Gdot(W e_j)^T lambda.
  template <class A, class B>
  void p_id_derivatives(Work& w, Deriv& D, const A& qd_a, const B& qdd_a, bool mw) const {
    const int na = na_;
    if (!mw) {
      build_W(w);
      for (int j = 0; j < na; ++j) {
        p_rnea(w, w.zero_v, w.W.col(j), false, w.tau);
        w.MW.col(j) = w.tau;
      }
      w.Ma.noalias() = w.W.transpose() * w.MW;
    }
    D.Ma = w.Ma;
    if (mw) {  // after forward(): w.v = W qd_a, w.au the dependent accelerations at qdd_a = 0,
               // so a = [qdd_a; au - W_u' qdd_a] (W_u = -w.Wu) and one RNEA gives the values
      for (int i = 0; i < na; ++i) w.a[active_[i]] = qdd_a[i];
      w.rhs.noalias() = w.Wu * qdd_a;
      for (int j = 0; j < nu_; ++j) w.a[dependent_[j]] = w.au[j] - w.rhs[j];
      p_rnea(w, w.v, w.a, true, w.tau);
      for (int j = 0; j < nu_; ++j) w.tau_u[j] = w.tau[dependent_[j]];
      w.lam.noalias() = w.lu.transpose().solve(w.tau_u);
      for (int i = 0; i < na; ++i) D.tau_a[i] = w.tau[active_[i]];
      D.tau_a.noalias() -= w.Ga.transpose() * w.lam;
    } else {
      p_projected_id(w, qd_a, qdd_a, D.tau_a);  // the values: w.v, w.a, w.f, ..., w.tau = tau_o, w.lam
    }
    p_tangent_place(w, D, w.v);
    p_tangent_G(w, D, w.Gd);
    w.GdW.noalias() = w.Gd * w.W;
    w.Wdu = w.lu.solve(w.GdW);  // = -Wdot_u
    D.Wd.setZero();
    for (int j = 0; j < nu_; ++j) D.Wd.row(dependent_[j]) = -w.Wdu.row(j);
    for (int j = 0; j < na; ++j) {
      p_tangent_place(w, D, w.W.col(j));
      p_tangent_G_lambda(w, D, w.lam, D.glam);
      D.GL.col(j) = D.glam;
      p_tangent_rnea(w, D, D.Wd.col(j), D.dtau, D.dc);
      D.Tq.col(j) = D.dtau;
      D.Cq.col(j) = D.dc;
    }
    p_zero_place(D);
    for (int j = 0; j < na; ++j) {
      p_tangent_rnea(w, D, w.W.col(j), D.dtau, D.dc);
      D.Tv.col(j) = D.dtau;
    }
    D.auq = w.lu.solve(D.Cq);  // = -da_u along q_a
    D.Dq.noalias() = w.W.transpose() * D.Tq;
    D.Dq.noalias() -= w.W.transpose() * D.GL;
    D.Dv.noalias() = w.W.transpose() * D.Tv;
    for (int j = 0; j < nu_; ++j) {
      const auto mwj = w.MW.row(dependent_[j]);
      D.Dq.noalias() -= mwj.transpose() * D.auq.row(j);
      D.Dv.noalias() += (2.0 * mwj.transpose()) * D.Wd.row(dependent_[j]);
    }
  }

  // ---- motion_batch's helpers ----
  // A margin's scratch: the Gram matrix K = A^T A (row-major, both triangles), the
  // scaled B and the Cholesky factor L (n x n each), the columns' reciprocal norms, the
  // rare paths' vectors, and the last anchor of near_anchor.
  struct Screen {
    std::vector<double> K, B, L, x, y, c;
    std::vector<double> Sa;  // the anchor: a scaled matrix the screen cleared (near_anchor)
    double lo = 0.0, hi = 0.0;  // proved bounds: s_min(S_a) >= lo, s_max(S_a) <= hi
  };
  // A block of J = [G; J_X] in its block lower-triangular form: its rows, its own
  // columns (v indices, as many), and the earlier blocks' columns its rows touch.
  struct MotionBlock {
    std::vector<int> rows, cols, coupled;
  };
  // What motion_row needs of a call: the task frame (Pinocchio's and the kernel's), its
  // rows, whether the planar kernel runs, and there the blocks of J in their order.
  struct MotionPlan {
    pin::FrameIndex tf = 0;
    PFrame task;
    std::vector<int> rows;
    bool planar = false;
    std::vector<MotionBlock> blocks;
    std::uint64_t id = 0;  // unique per plan made (motion_work's readiness)
  };

  // The plan of a call on task frame `task_frame` with task rows `task_rows`. On the
  // planar kernel J's rows come in groups, each loop's kept rows and the task's, each
  // touching the columns of the joints that support its frames. A group whose columns
  // not yet taken are as many as its rows is the next block (the shipped chains: the
  // task's rows on the platform's or the first leg's joints, then one block per loop on
  // its leg's); where none is, the groups left form one block, and where that is not
  // square the whole J is one (structurally singular: its LU says so).
  MotionPlan motion_plan(int task_frame, const std::vector<int>& task_rows, const char* who) const {
    const std::string name(who);
    if (task_frame < 0 || task_frame >= static_cast<int>(model_.nframes))
      throw std::invalid_argument(name + ": no such task frame");
    MotionPlan plan;
    static std::atomic<std::uint64_t> made{0};
    plan.id = ++made;
    plan.tf = static_cast<pin::FrameIndex>(task_frame);
    plan.rows = task_rows;
    plan.planar = planar_;
    for (int r : task_rows) {
      if (r < 0 || r > 5) throw std::invalid_argument(name + ": task rows are 0..5");
      if (r != 0 && r != 1 && r != 5) plan.planar = false;
    }
    plan.task = PFrame{static_cast<int>(model_.frames[plan.tf].parentJoint) - 1,
                       model_.frames[plan.tf].placement.translation().head<2>()};
    const int nv = model_.nv, m = static_cast<int>(task_rows.size());
    MotionBlock whole;
    for (int i = 0; i < nv; ++i) {
      whole.rows.push_back(i);
      whole.cols.push_back(i);
    }
    if (!plan.planar || nu_ + m != nv) {
      plan.blocks.push_back(whole);
      return plan;
    }
    std::vector<std::vector<int>> g_rows, g_cols;  // the groups: rows, touched columns
    auto support = [&](const PFrame& f, std::vector<char>& on) {
      for (int k = f.joint; k >= 0; k = pj_[k].parent) on[pj_[k].idx] = 1;
    };
    auto add_group = [&](std::vector<int> rows, const std::vector<char>& on) {
      std::vector<int> cols;
      for (int c = 0; c < nv; ++c)
        if (on[c]) cols.push_back(c);
      g_rows.push_back(std::move(rows));
      g_cols.push_back(std::move(cols));
    };
    {
      std::vector<char> on(nv, 0);
      support(plan.task, on);
      std::vector<int> rows;
      for (int i = 0; i < m; ++i) rows.push_back(nu_ + i);
      add_group(rows, on);
    }
    for (std::size_t l = 0; l < loops_.size(); ++l) {
      std::vector<char> on(nv, 0);
      support(pf_[2 * l], on);
      support(pf_[2 * l + 1], on);
      std::vector<int> rows;
      for (size_t r = 0; r < loops_[l].rows.size(); ++r) rows.push_back(loops_[l].first + static_cast<int>(r));
      if (!rows.empty()) add_group(rows, on);
    }
    std::vector<char> taken(nv, 0), used(g_rows.size(), 0);
    std::size_t left = g_rows.size();
    while (left > 0) {
      bool found = false;
      for (std::size_t g = 0; g < g_rows.size() && !found; ++g) {
        if (used[g]) continue;
        MotionBlock b;
        for (int c : g_cols[g]) (taken[c] ? b.coupled : b.cols).push_back(c);
        if (b.cols.size() != g_rows[g].size()) continue;
        b.rows = g_rows[g];
        for (int c : b.cols) taken[c] = 1;
        used[g] = 1;
        --left;
        plan.blocks.push_back(std::move(b));
        found = true;
      }
      if (found) continue;
      MotionBlock b;  // the rest as one block
      std::vector<char> on(nv, 0);
      for (std::size_t g = 0; g < g_rows.size(); ++g) {
        if (used[g]) continue;
        b.rows.insert(b.rows.end(), g_rows[g].begin(), g_rows[g].end());
        for (int c : g_cols[g]) on[c] = 1;
      }
      for (int c = 0; c < nv; ++c)
        if (!taken[c]) b.cols.push_back(c);
        else if (on[c]) b.coupled.push_back(c);
      if (b.cols.size() != b.rows.size()) {
        plan.blocks.assign(1, whole);
        return plan;
      }
      std::sort(b.rows.begin(), b.rows.end());
      plan.blocks.push_back(std::move(b));
      left = 0;
    }
    std::size_t cols = 0;
    for (const MotionBlock& b : plan.blocks) cols += b.cols.size();
    if (cols != static_cast<std::size_t>(nv)) plan.blocks.assign(1, whole);  // a column no row touches
    return plan;
  }

  // One thread's scratch of motion_batch and reference_batch (the batch's threads are its
  // own: thread_local), sized on use: J = [G; J_X], per block its LU, pivots and pivot
  // reciprocals, the right-hand side and solution, Jdot_X v, the task frame's 6 x nv
  // Jacobian, a task pose, and the two margins' (G_u, J).
  struct MotionWork {
    RowMat J;
    std::vector<SmallLU> lu;  // per block (unrolled for the blocks' sizes: 2, 3)
    std::vector<double> t;
    Vec rhs, sol, jd, x;
    pin::Data::Matrix6x J6;
    Screen par, ser;
    std::uint64_t ready = 0;  // the plan this scratch is sized for (MotionPlan::id)
  };

  MotionWork& motion_work(int nv, int m, const MotionPlan* plan = nullptr) const {
    static thread_local MotionWork s;
    if (plan != nullptr && s.ready == plan->id) return s;  // the rows after a batch's first
    if (s.J.rows() != nv || s.jd.size() != m || static_cast<int>(s.par.K.size()) != nu_ * nu_) {
      s.ready = 0;  // resized: ready for no plan (a call without one, another chain)
      s.J = RowMat::Zero(nv, nv);
      s.rhs = Vec::Zero(nv);
      s.sol = Vec::Zero(nv);
      s.jd = Vec::Zero(m);
      s.x = Vec::Zero(m);
      s.t.assign(nv, 0.0);
      s.J6 = pin::Data::Matrix6x::Zero(6, nv);
      s.par.K.assign(static_cast<std::size_t>(nu_) * nu_, 0.0);
      s.ser.K.assign(static_cast<std::size_t>(nv) * nv, 0.0);
    }
    if (plan == nullptr) return s;
    const std::size_t nb = plan->blocks.size();
    if (s.lu.size() != nb) s.lu.resize(nb);
    for (std::size_t b = 0; b < nb; ++b) {
      const int k = static_cast<int>(plan->blocks[b].rows.size());
      if (s.lu[b].n != k || s.lu[b].a.size() != static_cast<std::size_t>(k) * k) s.lu[b].resize(k);
    }
    s.ready = plan->id;
    return s;
  }

  // J's blocks factorised (SmallLU, partial pivoting); false at an exactly zero pivot,
  // where numpy's solve of the whole J raises LinAlgError (a block singular: J singular).
  static bool factor_blocks(MotionWork& s, const MotionPlan& plan) {
    for (std::size_t b = 0; b < plan.blocks.size(); ++b) {
      const MotionBlock& B = plan.blocks[b];
      const int k = static_cast<int>(B.rows.size());
      double* a = s.lu[b].a.data();
      for (int i = 0; i < k; ++i) {
        const double* row = s.J.data() + static_cast<Eigen::Index>(B.rows[i]) * s.J.cols();
        for (int j = 0; j < k; ++j) a[i * k + j] = row[B.cols[j]];
      }
      if (!s.lu[b].factor(0.0)) return false;
    }
    return true;
  }

  // s.sol := J^-1 s.rhs, block after block (forward substitution over the blocks).
  static void solve_blocks(MotionWork& s, const MotionPlan& plan) {
    for (std::size_t b = 0; b < plan.blocks.size(); ++b) {
      const MotionBlock& B = plan.blocks[b];
      const int k = static_cast<int>(B.rows.size());
      double* t = s.t.data();
      for (int i = 0; i < k; ++i) {
        const int r = B.rows[i];
        const double* row = s.J.data() + static_cast<Eigen::Index>(r) * s.J.cols();
        double v = s.rhs[r];
        for (int c : B.coupled) v -= row[c] * s.sol[c];
        t[i] = v;
      }
      s.lu[b].solve(t);
      for (int i = 0; i < k; ++i) s.sol[B.cols[i]] = t[i];
    }
  }

  // One sample of motion_batch at w.q (assembled) with task velocity and acceleration xd,
  // xdd (m each, strides given): qd_a, qdd_a into qd, qdd (n_a each), the two margins
  // into margins[0], margins[1] (threshold as motion_batch's; with `exact` instead by
  // gram_inverse_condition) and, where det is given, the determinant of G_u with unit
  // columns. Returns motion_batch's status.
  int motion_row(Work& w, MotionWork& s, const MotionPlan& plan, const double* xd, Eigen::Index xd_step,
                 const double* xdd, Eigen::Index xdd_step, double threshold, bool exact, double* qd,
                 double* qdd, double* margins, double* det) const {
    const int m = static_cast<int>(plan.rows.size());
    if (plan.planar) {
      p_place(w, w.q);
      p_build_G(w);
      p_task_jacobian(w, plan.task, plan.rows, s.J);
    } else {
      pin_evaluate(w, w.q, w.r);
      pin_build_G(w);
      s.J6.setZero();
      pin::getFrameJacobian(model_, w.data, plan.tf, pin::LOCAL_WORLD_ALIGNED, s.J6);
      for (int i = 0; i < m; ++i) s.J.row(nu_ + i) = s.J6.row(plan.rows[i]);
    }
    s.J.topRows(nu_) = w.G;
    if (!factor_blocks(s, plan)) return kSingular;
    s.rhs.head(nu_).setZero();
    for (int i = 0; i < m; ++i) s.rhs[nu_ + i] = xd[i * xd_step];
    solve_blocks(s, plan);
    w.v = s.sol;
    if (plan.planar) {  // the forward pass at (q, v, a = 0): point accelerations
      p_accelerations(w, w.v);
      for (std::size_t l = 0; l < loops_.size(); ++l) {
        const Loop& lp = loops_[l];
        const Eigen::Vector2d d = p_point_acc(w, pf_[2 * l]) - p_point_acc(w, pf_[2 * l + 1]);
        for (size_t r = 0; r < lp.rows.size(); ++r) w.drift[lp.first + static_cast<int>(r)] = d[lp.rows[r]];
      }
      const Eigen::Vector2d pa = p_point_acc(w, plan.task);
      const double alpha = plan.task.joint < 0 ? 0.0 : w.al[plan.task.joint];
      for (int i = 0; i < m; ++i) s.jd[i] = plan.rows[i] == 5 ? alpha : pa[plan.rows[i]];
    } else {
      pin::forwardKinematics(model_, w.data, w.q, w.v, w.zero_v);
      loop_drift(w, false, w.drift);
      const pin::JointIndex j = model_.frames[plan.tf].parentJoint;
      const Eigen::Vector3d lin = classical(w, plan.tf, false);
      const Eigen::Vector3d ang = w.data.oMi[j].rotation() * w.data.a[j].angular();
      for (int i = 0; i < m; ++i) s.jd[i] = plan.rows[i] < 3 ? lin[plan.rows[i]] : ang[plan.rows[i] - 3];
    }
    s.rhs.head(nu_) = -w.drift;
    for (int i = 0; i < m; ++i) s.rhs[nu_ + i] = xdd[i * xdd_step] - s.jd[i];
    solve_blocks(s, plan);
    if (!s.sol.allFinite()) return kOverflow;
    for (int i = 0; i < na_; ++i) {
      qd[i] = w.v[active_[i]];
      qdd[i] = s.sol[active_[i]];
    }
    if (threshold >= 0.0 || exact || det != nullptr) {
      for (int j = 0; j < nu_; ++j) w.Gu.col(j) = w.G.col(dependent_[j]);
    }
    if (exact) {
      gram_matrices(s);
      margins[0] = gram_inverse_condition(s.par.K.data(), nu_, s.par);
      margins[1] = gram_inverse_condition(s.ser.K.data(), model_.nv, s.ser);
    } else if (threshold >= 0.0) {
      screen_margins(w, s, threshold, margins);
    }
    if (det != nullptr) *det = unit_determinant(w.Gu);
    return kOk;
  }

  // The two margins of G_u (in w.Gu) and J (in s.J), screened with threshold (motion_batch's
  // margins: > 0 a certificate first, near the last anchor or by a Cholesky; 0 exact).
  void screen_margins(Work& w, MotionWork& s, double threshold, double* margins) const {
    const double r = threshold * (1.0 + kScreenMargin);
    const bool par = threshold > 0.0 && near_anchor(w.Gu, r, s.par);
    const bool ser = threshold > 0.0 && near_anchor(s.J, r, s.ser);
    if (!par || !ser) gram_matrices(s);
    margins[0] = par ? r : screened_inverse_condition(w.Gu, s.par.K.data(), threshold, s.par);
    margins[1] = ser ? r : screened_inverse_condition(s.J, s.ser.K.data(), threshold, s.ser);
  }

  // numerics.inverse_condition of a square A from its Gram matrix K = A^T A (n x n,
  // row-major): with S = A's columns scaled to unit norm, sqrt(lambda_min / lambda_max) of
  // B = S^T S (Eigen's symmetric eigensolver), 0 with a zero column, 1 when empty. The
  // eigenvalues carry an error of about eps lambda_max, so the margin m one of about
  // eps / (2 m^2) relative.
  static double gram_inverse_condition(const double* K, int n, Screen& s) {
    if (n == 0) return 1.0;
    s.c.resize(n);
    for (int i = 0; i < n; ++i) {
      if (!(K[i * n + i] > 0.0)) return 0.0;
      s.c[i] = 1.0 / std::sqrt(K[i * n + i]);
    }
    return n <= kSmall ? gram_ratio<SmallMat>(K, n, s.c.data()) : gram_ratio<Mat>(K, n, s.c.data());
  }
  // sqrt(lambda_min / lambda_max) of B = diag(c) K diag(c), in a matrix of type M (SmallMat
  // up to kSmall: on the stack, no allocation in the solver either).
  template <class M>
  static double gram_ratio(const double* K, int n, const double* c) {
    M B(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) B(i, j) = K[i * n + j] * c[i] * c[j];
    const Eigen::SelfAdjointEigenSolver<M> es(B, Eigen::EigenvaluesOnly);
    const auto& ev = es.eigenvalues();
    const double top = ev[n - 1];
    return top > 0.0 ? std::sqrt(std::max(ev[0], 0.0) / top) : 0.0;
  }
  // The margins' and determinants' matrices up to this order live on the stack.
  static constexpr int kSmall = 12;
  using SmallMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kSmall, kSmall>;

  // det of A (square) with every column scaled to unit norm (analysis._unit_det): 0 with a
  // zero column, 1 when empty; by LU with partial pivoting.
  template <class M>
  static double unit_determinant(const M& A) {
    return A.cols() <= kSmall ? unit_det_in<SmallMat>(A) : unit_det_in<Mat>(A);
  }
  template <class S, class M>
  static double unit_det_in(const M& A) {
    const int n = static_cast<int>(A.cols());
    if (n == 0) return 1.0;
    S U(n, n);
    for (int j = 0; j < n; ++j) {
      const double c = A.col(j).norm();
      if (!(c > 0.0)) return 0.0;
      U.col(j) = A.col(j) / c;
    }
    return Eigen::PartialPivLU<S>(U).determinant();
  }

  // Rows `rows` (0 x, 1 y, 5 phi) of the task frame's LOCAL_WORLD_ALIGNED Jacobian on the
  // planar kernel, after p_place, into J's rows from n_u on: per supporting joint k the
  // point's velocity column (p_col) and the angular velocity's (w_k revolute, 0 prismatic).
  void p_task_jacobian(const Work& w, const PFrame& f, const std::vector<int>& rows, RowMat& J) const {
    J.bottomRows(static_cast<Eigen::Index>(rows.size())).setZero();
    const Eigen::Vector2d p = p_point(w, f);
    for (int k = f.joint; k >= 0; k = pj_[k].parent) {
      const Eigen::Vector2d col = p_col(w, k, p);
      const double om = pj_[k].revolute ? w.wz[k] : 0.0;
      for (size_t i = 0; i < rows.size(); ++i)
        J(nu_ + static_cast<int>(i), pj_[k].idx) = rows[i] == 5 ? om : col[rows[i]];
    }
  }

  // p_rnea's forward pass at velocities v and zero joint accelerations: the joints'
  // angular velocities and accelerations, origin velocities and accelerations (what
  // p_point_acc reads), without the backward pass.
  template <class V>
  void p_accelerations(Work& w, const V& v) const {
    const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j < pj_.size(); ++j) {
      const PJoint& J = pj_[j];
      const int P = J.parent;
      const double omp = P < 0 ? 0.0 : w.om[P], alp = P < 0 ? 0.0 : w.al[P];
      const Eigen::Vector2d r = w.t[j] - (P < 0 ? zero : w.t[P]);
      w.td[j] = (P < 0 ? zero : w.td[P]) + omp * perp(r);
      w.tdd[j] = (P < 0 ? zero : w.tdd[P]) + alp * perp(r) - (omp * omp) * r;
      const double vj = v[J.idx];
      w.al[j] = alp;
      if (J.revolute) {
        w.om[j] = omp + w.wz[j] * vj;
      } else {
        w.om[j] = omp;
        w.td[j] += w.u[j] * vj;
        w.tdd[j] += (2.0 * omp * vj) * perp(w.u[j]);
      }
    }
  }

  // sum_k x[k] y[k] for k < len, in two chains (the factorisations here are bound by the
  // latency of their dot products).
  static double dot2(const double* x, const double* y, int len) {
    double s0 = 0.0, s1 = 0.0;
    int k = 0;
    for (; k + 1 < len; k += 2) {
      s0 += x[k] * y[k];
      s1 += x[k + 1] * y[k + 1];
    }
    if (k < len) s0 += x[k] * y[k];
    return s0 + s1;
  }

  // The Gram matrices of the two margins from s.J = [G; J_X]: G^T G over G's rows (its
  // zeros skipped: a loop row involves one leg), G_u^T G_u its dependent block, then
  // J^T J = G^T G + J_X^T J_X.
  void gram_matrices(MotionWork& s) const {
    const int nv = model_.nv;
    double* K = s.ser.K.data();
    std::fill(s.ser.K.begin(), s.ser.K.end(), 0.0);
    auto add_rows = [&](int r0, int r1) {
      for (int r = r0; r < r1; ++r) {
        const double* row = s.J.data() + static_cast<std::size_t>(r) * nv;
        for (int i = 0; i < nv; ++i) {
          const double a = row[i];
          if (a == 0.0) continue;
          for (int j = i; j < nv; ++j) K[i * nv + j] += a * row[j];
        }
      }
    };
    add_rows(0, nu_);
    for (int a = 0; a < nu_; ++a)
      for (int b = a; b < nu_; ++b) {
        const int i = std::min(dependent_[a], dependent_[b]), j = std::max(dependent_[a], dependent_[b]);
        s.par.K[a * nu_ + b] = s.par.K[b * nu_ + a] = K[i * nv + j];
      }
    add_rows(nu_, nv);
    for (int i = 0; i < nv; ++i)
      for (int j = 0; j < i; ++j) K[i * nv + j] = K[j * nv + i];
  }

  // Whether sign B + shift I (n x n, row-major, symmetric) is positive definite: its
  // Cholesky factorisation, into L, completes with positive pivots. A completed
  // factorisation is exact for a matrix within about n^2 eps |B| of it (backward
  // stability), so success proves lambda_min(sign B + shift I) > -1e-13 |B| here.
  static bool definite(const double* B, int n, double sign, double shift, double* L) {
    for (int j = 0; j < n; ++j) {  // column j of the factor: rows j.. of L (lower, row-major)
      const double* lj = L + j * n;
      double x = sign * B[j * n + j] + shift - dot2(lj, lj, j);
      if (!(x > 0.0)) return false;
      x = std::sqrt(x);
      L[j * n + j] = x;
      const double inv = 1.0 / x;
      for (int i = j + 1; i < n; ++i) {
        double* li = L + i * n;
        li[j] = (sign * B[i * n + j] - dot2(li, lj, j)) * inv;
      }
    }
    return true;
  }

  // numerics.inverse_condition of a square A, given K = A^T A: s_min / s_max of S = A with
  // unit columns (0 with a zero column, 1 when empty), exact by JacobiSVD; but where
  // threshold > 0 first a screen: B = S^T S (K scaled to a unit diagonal) and an upper
  // bound U of lambda_max(B) = s_max^2; B - r^2 U I positive definite proves s_min / s_max
  // > r = threshold (1 + 1e-6), and r is returned (A becomes the anchor of the next rows,
  // set_anchor and near_anchor). U: Gershgorin's bound (B's largest
  // absolute row sum), else 1.02 times a power iteration's Rayleigh quotient, itself
  // proved (U I - B positive definite). The margin 1e-6 covers the rounding of K, B and
  // the factorisations (about 1e-13) and the difference between this matrix and the
  // Python path's (1e-15 relative), by many orders of magnitude.
  template <class M>
  static double screened_inverse_condition(const M& A, const double* K, double threshold, Screen& s) {
    const int n = static_cast<int>(A.cols());
    if (n == 0) return 1.0;
    for (int i = 0; i < n; ++i)
      if (!(K[i * n + i] > 0.0)) return 0.0;
    if (threshold > 0.0) {
      const double r = threshold * (1.0 + kScreenMargin);
      s.B.resize(static_cast<std::size_t>(n) * n);
      s.L.resize(s.B.size());
      s.x.resize(n);
      s.y.resize(n);
      s.c.resize(n);
      for (int i = 0; i < n; ++i) s.c[i] = 1.0 / std::sqrt(K[i * n + i]);
      double gershgorin = 0.0;
      for (int i = 0; i < n; ++i) {
        double sum = 0.0;
        for (int j = 0; j < n; ++j) sum += std::abs(s.B[i * n + j] = K[i * n + j] * s.c[i] * s.c[j]);
        gershgorin = std::max(gershgorin, sum);
      }
      if (definite(s.B.data(), n, 1.0, -r * r * gershgorin, s.L.data())) {
        set_anchor(A, r * r * gershgorin, gershgorin, s);
        return r;
      }
      std::fill(s.x.begin(), s.x.end(), 1.0);
      double rayleigh = 0.0;
      for (int it = 0; it < 8; ++it) {
        double xy = 0.0, xx = 0.0, yy = 0.0;
        for (int i = 0; i < n; ++i) {
          double y = 0.0;
          for (int j = 0; j < n; ++j) y += s.B[i * n + j] * s.x[j];
          s.y[i] = y;
          xy += s.x[i] * y;
          xx += s.x[i] * s.x[i];
          yy += y * y;
        }
        rayleigh = xy / xx;
        const double norm = std::sqrt(yy);
        for (int i = 0; i < n; ++i) s.x[i] = s.y[i] / norm;
      }
      const double upper = 1.02 * rayleigh;
      if (std::isfinite(upper) && upper < gershgorin && definite(s.B.data(), n, -1.0, upper, s.L.data()) &&
          definite(s.B.data(), n, 1.0, -r * r * upper, s.L.data())) {
        set_anchor(A, r * r * upper, upper, s);
        return r;
      }
    }
    const Mat S = A.array().rowwise() / A.colwise().norm().array();
    Eigen::JacobiSVD<Mat> svd(S);
    const Vec& sv = svd.singularValues();
    return sv[0] > 0.0 ? sv[n - 1] / sv[0] : 0.0;
  }

  // A cleared matrix as the anchor of the rows after it: S_a = A with the columns scaled by
  // s.c, and bounds from the screen's B (in s.B), lambda_min(B) > t and lambda_max(B) <= U,
  // t raised by factors of 4 (up to 64) while B - 4 t I stays definite. The bounds allow for
  // the rounding between B and S_a^T S_a and of the factorisations (1e-12 U; about 1e-13).
  template <class M>
  static void set_anchor(const M& A, double t, double U, Screen& s) {
    const int n = static_cast<int>(A.cols());
    for (int j = 0; j < 3 && definite(s.B.data(), n, 1.0, -4.0 * t, s.L.data()); ++j) t *= 4.0;
    s.Sa.resize(static_cast<std::size_t>(n) * n);
    const double* a = A.data();  // S_a in A's storage order (near_anchor reads both so)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const int at = M::IsRowMajor ? i * n + j : j * n + i;
        s.Sa[at] = a[at] * s.c[j];
      }
    s.lo = std::sqrt(std::max(0.0, t - 1e-12 * U));
    s.hi = std::sqrt(U * (1.0 + 1e-12));
  }

  // Whether the anchor clears A without a factorisation. Weyl: the singular values of S = A
  // with unit columns differ from S_a's by at most ||S - S_a||_2 <= d = ||S - S_a||_F, so
  // s_min(S) / s_max(S) >= (lo - d) / (hi + d) > r proves the margin above r (d rounded up
  // by 1e-12 relative and absolute). A smooth path's samples stay near their anchor for
  // tens to hundreds of samples; 3 n^2 flops instead of the Gram matrix and a Cholesky,
  // in A's storage order (contiguous: the compiler vectorises both passes).
  template <class M>
  static bool near_anchor(const M& A, double r, Screen& s) {
    const int n = static_cast<int>(A.cols());
    if (!(s.lo > 0.0) || static_cast<int>(s.Sa.size()) != n * n) return false;
    const double* a = A.data();
    const double* sa = s.Sa.data();
    double d2 = 0.0;
    if constexpr (M::IsRowMajor) {
      if (static_cast<int>(s.y.size()) < n) s.y.resize(n);
      double* inv = s.y.data();  // the columns' squared norms, then their reciprocal norms
      std::fill(inv, inv + n, 0.0);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) inv[j] += a[i * n + j] * a[i * n + j];
      for (int j = 0; j < n; ++j) {
        if (!(inv[j] > 0.0)) return false;
        inv[j] = 1.0 / std::sqrt(inv[j]);
      }
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const double e = a[i * n + j] * inv[j] - sa[i * n + j];
          d2 += e * e;
        }
    } else {
      for (int j = 0; j < n; ++j) {
        const double* col = a + j * n;
        const double* ref = sa + j * n;
        double c2 = 0.0;
        for (int i = 0; i < n; ++i) c2 += col[i] * col[i];
        if (!(c2 > 0.0)) return false;
        const double inv = 1.0 / std::sqrt(c2);
        for (int i = 0; i < n; ++i) {
          const double e = col[i] * inv - ref[i];
          d2 += e * e;
        }
      }
    }
    const double d = std::sqrt(d2) * (1.0 + 1e-12) + 1e-12;
    return s.lo - d > r * (s.hi + d);
  }

  // The screen's relative margin above the threshold (screened_inverse_condition).
  static constexpr double kScreenMargin = 1e-6;

  pin::Model model_;
  std::vector<Loop> loops_;
  std::vector<int> active_, dependent_;
  int na_ = 0, nu_ = 0;
  bool any_six_ = false;
  bool planar_ = false;
  bool arrow_ = false;  // G_u in SmallLU's arrow form (find_arrow)
  int arrow_pc_[3] = {0, 0, 0}, arrow_sc_[3] = {0, 0, 0};
  double far_ = std::numeric_limits<double>::infinity();
  std::mutex mu_;  // one user at a time: a batch releases the GIL
  std::vector<int> order_;
  std::vector<PJoint> pj_;
  std::vector<PFrame> pf_;  // the loops' frames: a, b of each loop in turn
  Eigen::Vector2d g2_ = Eigen::Vector2d::Zero();
  Vec dz_;
  std::unique_ptr<Work> work_;
  std::vector<std::unique_ptr<Work>> pool_;
  bool has_last_ = false;
  Vec last_q_;
  Mat last_Wu_;
  // the pose start (set_pose_start)
  bool has_pose_ = false;
  pin::FrameIndex task_id_ = 0;
  std::vector<int> task_rows_;
  int ix_ = -1, iy_ = -1, iphi_ = -1;
  Mat program_;
  Vec home_;
  double pose_tol_ = 1e-14;
  int pose_iter_ = 50;
  Vec lm_r_, lm_rn_, lm_rk_, lm_qn_;
  Mat lm_J_;
  pin::Data::Matrix6x lm_J6_;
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
        prox_(accuracy, mu, max_iter), kp_(kp), kd_(kd) {
    model_.loadFromString(model_text);
    data_ = pin::Data(model_);
    for (const auto& [six, j1, M1, j2, M2] : loops) {
      const pin::SE3 p1(Eigen::Matrix3d(M1.topLeftCorner<3, 3>()), Eigen::Vector3d(M1.topRightCorner<3, 1>()));
      const pin::SE3 p2(Eigen::Matrix3d(M2.topLeftCorner<3, 3>()), Eigen::Vector3d(M2.topRightCorner<3, 1>()));
      loops_.push_back({six, static_cast<pin::JointIndex>(j1), p1, static_cast<pin::JointIndex>(j2), p2});
      pin::RigidConstraintModel cm(six ? pin::CONTACT_6D : pin::CONTACT_3D, model_, static_cast<pin::JointIndex>(j1),
                                   p1, static_cast<pin::JointIndex>(j2), p2,
                                   six ? pin::LOCAL : pin::LOCAL_WORLD_ALIGNED);
      cm.setBaumgarteCorrectorParameters(pin::BaumgarteCorrectorParametersTpl<double>(kp, kd));
      models_.push_back(cm);
    }
    for (const auto& cm : models_) datas_.push_back(pin::RigidConstraintData(cm));
    pin::initConstraintDynamics(model_, data_, models_, datas_);
    tau_ = Vec::Zero(model_.nv);
    load_ = Vec::Zero(static_cast<int>(active_.size()));
    for (Vec* x : {&q0_, &qs_, &qr_, &qp_}) x->resize(model_.nq);
    vp_.resize(model_.nv);
    for (Vec* x : {&v0_, &v2_, &v3_, &v4_, &k1_, &k2_, &k3_, &k4_}) x->resize(model_.nv);
  }

  // qdd (nv) of the constrained chain with friction and the disturbance at t, into out.
  template <class Q, class V>
  void acceleration(const Q& q, const V& v, const Eigen::Ref<const Vec>& tau_a, double t, Vec& out) {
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
    if (chain_ != nullptr) {  // the planar kernel (engine "planar")
      for (size_t k = 0; k < active_.size(); ++k) load_[k] = tau_[active_[k]];
      if (chain_->plant_acc(q, v, load_, kp_, kd_, out) != kOk) out.setConstant(std::numeric_limits<double>::quiet_NaN());
      return;
    }
    out = pin::constraintDynamics(model_, data_, q, v, tau_, models_, datas_, prox_);
  }

  // The plant's dynamics on the planar kernel of `chain` (a ClosedChain of the plant's
  // robot with set_planar, its own: the stepper uses it without its lock), instead of
  // constraintDynamics; the residual too.
  // project: the projection on the chain too (false: always Plant._project's, a robot
  // whose project_state is its own).
  void set_chain(ClosedChain& chain, double fk_tol, bool project) {
    if (!chain.planar() || chain.nq() != model_.nq || chain.nv() != model_.nv)
      throw std::invalid_argument("set_chain: a planar chain of the same model");
    chain_ = &chain;
    fk_tol_ = fk_tol;
    c_project_ = project;
  }

  // The plant's projection on its chain (ClosedChain::plant_project); kBadInput without one.
  int project(Vec& q, Vec& v) {
    return chain_ && c_project_ ? chain_->plant_project(q, v, fk_tol_, 50) : kBadInput;
  }

  // The same on numpy arrays, in place (Plant._project: every loop projects alike).
  int project_arrays(OutVec q, OutVec v) {
    if (q.size() != model_.nq || v.size() != model_.nv) return kBadInput;
    Vec qq = q, vv = v;
    const int status = project(qq, vv);
    if (status == kOk) {
      q = qq;
      v = vv;
    }
    return status;
  }
  bool planar() const { return chain_ != nullptr; }

  // The singularity margins after each period of step_plants (the vector environment):
  // the task frame and rows of the plant's robot and the screen's threshold. False
  // (margins stay NaN) without a planar chain that computes them.
  bool set_margins(int task_frame, const std::vector<int>& task_rows, double threshold) {
    if (chain_ == nullptr || !chain_->margins_apply(task_frame, task_rows)) return false;
    task_frame_ = task_frame;
    task_rows_ = task_rows;
    threshold_ = threshold;
    return true;
  }

  // One control period of step_plants: `sub` RK4 steps of h from (q, v) at t with tau_a
  // held, each followed by the residual check of Plant.step (above project_tol the
  // projection on the chain; above residual_tol stop). Returns the status (0 done, 1 a
  // non-finite state (not taken), 2 the residual above residual_tol, 3 a projection the
  // chain does not make or that fails (Plant._project's, in Python: the step is taken,
  // `done` steps in all)), updating q, v, t, res, projections and done in place.
  template <class Q, class V, class T>
  int period(Q&& q, V&& v, const T& tau_a, double& t, double h, int sub, double project_tol, double residual_tol,
             double& res, int& projections, int& done) {
    Vec& qn = qp_;
    Vec& vn = vp_;
    for (done = 0; done < sub;) {
      step_into(q, v, tau_a, t, h, qn, vn);
      if (!std::isfinite(qn.sum()) || !std::isfinite(vn.sum())) return 1;
      q = qn;
      v = vn;
      t = t + h;
      ++done;
      res = residual(qn);
      if (res > project_tol) {
        if (!(chain_ && c_project_) || chain_->plant_project(qn, vn, fk_tol_, 50) != kOk) return 3;
        q = qn;
        v = vn;
        ++projections;
        res = residual(qn);
      }
      if (res > residual_tol) return 2;
    }
    return 0;
  }
  void margins(const Vec& q, double& par, double& ser) {
    if (task_frame_ < 0) {
      par = ser = std::numeric_limits<double>::quiet_NaN();
      return;
    }
    chain_->plant_margins(q, task_frame_, task_rows_, threshold_, par, ser);
  }
  int n_active() const { return static_cast<int>(active_.size()); }
  int nq() const { return model_.nq; }
  int nv() const { return model_.nv; }
  const std::vector<int>& active() const { return active_; }

  // One RK4 step of h from (q, v, t), into (q_out, v_out): the same stages, in
  // the same floating-point order, as Plant.step (the states are bit-identical).
  // Returns the closure residual at the new state (residual), or -1 when the new
  // state is not finite (Plant.step then raises).
  double step(RefVec q, RefVec v, RefVec tau_a, double t, double h, OutVec q_out, OutVec v_out) {
    step_into(q, v, tau_a, t, h, q_out, v_out);
    if (!std::isfinite(q_out.sum()) || !std::isfinite(v_out.sum())) return -1.0;
    return residual(q_out);
  }

  template <class Q, class V, class T, class QO, class VO>
  void step_into(const Q& q, const V& v, const T& tau_a, double t, double h, QO& q_out, VO& v_out) {
    const int nq = model_.nq, nv = model_.nv, na = static_cast<int>(active_.size());
    if (q.size() != nq || v.size() != nv || tau_a.size() != na || q_out.size() != nq || v_out.size() != nv)
      throw std::invalid_argument("PlantStepper.step: wrong sizes");
    q0_ = q;
    v0_ = v;
    acceleration(q0_, v0_, tau_a, t, k1_);
    v2_ = v0_ + (0.5 * h) * k1_;
    qs_ = q0_ + (0.5 * h) * v0_;
    acceleration(qs_, v2_, tau_a, t + 0.5 * h, k2_);
    v3_ = v0_ + (0.5 * h) * k2_;
    qs_ = q0_ + (0.5 * h) * v2_;
    acceleration(qs_, v3_, tau_a, t + 0.5 * h, k3_);
    v4_ = v0_ + h * k3_;
    qs_ = q0_ + h * v3_;
    acceleration(qs_, v4_, tau_a, t + h, k4_);
    q_out = q0_ + (h / 6.0) * (v0_ + 2.0 * (v2_ + v3_) + v4_);
    v_out = v0_ + (h / 6.0) * (k1_ + 2.0 * (k2_ + k3_) + k4_);
  }

  // Max-norm of the loop-closure residual at q, every row (planar_pm.core.closure's
  // full_residual): p_1 - p_2 for a 3d loop, log6(oM1^-1 oM2) for a 6d one.
  template <class Q>
  double residual(const Q& q) {
    if (chain_ != nullptr) {
      qr_ = q;
      return chain_->plant_residual(qr_);
    }
    pin::forwardKinematics(model_, data_, q);
    double worst = 0.0;
    for (const auto& lp : loops_) {
      const pin::SE3 o1 = data_.oMi[lp.j1] * lp.M1, o2 = data_.oMi[lp.j2] * lp.M2;
      if (lp.six) {
        worst = std::max(worst, pin::log6(o1.actInv(o2)).toVector().cwiseAbs().maxCoeff());
      } else {
        worst = std::max(worst, (o1.translation() - o2.translation()).cwiseAbs().maxCoeff());
      }
    }
    return worst;
  }

  double residual_at(RefVec q) { return residual(q); }

  // The fixed-step loop of planar_pm.simulate around a Python controller, rows
  // 0..n of the record: row k records the state (Q, QA, QDA, RES: the residual
  // after the last step), calls period(k) (the controller; it writes row k of
  // TAU), applies the effort limits (TAUAP) and, for k < n, takes `sub` RK4
  // steps of h with the effort held, each followed by the plant's residual
  // check: above project_tol, project() (Python, it updates q and v in place);
  // above residual_tol, the loop stops. q, v and t (progress[1]) are the
  // plant's state, updated in place, so that an exception (from the
  // controller, or Ctrl-C) leaves a consistent plant and record; progress[0]
  // is the number of complete rows. Returns (status, residual, projections):
  // 0 done, 1 a non-finite state (not taken), 2 the residual above residual_tol.
  std::tuple<int, double, int> run(nb::callable period, nb::callable project, int n, int sub, double h,
                                   OutVec q, OutVec v, OutVec progress, OutMat Q, OutMat QA, OutMat QDA,
                                   OutMat TAU, OutMat TAUAP, OutVec RES, RefVec limit,
                                   double project_tol, double residual_tol, double res) {
    const int na = static_cast<int>(active_.size()), nq = model_.nq, nv = model_.nv;
    if (q.size() != nq || v.size() != nv || progress.size() != 2 || Q.rows() < n + 1 || Q.cols() != nq ||
        QA.rows() < n + 1 || QA.cols() != na || QDA.rows() < n + 1 || QDA.cols() != na || TAU.rows() < n + 1 ||
        TAU.cols() != na || TAUAP.rows() < n + 1 || TAUAP.cols() != na || RES.size() < n + 1 ||
        (limit.size() != 0 && limit.size() != na))
      throw std::invalid_argument("PlantStepper.run: wrong sizes");
    int projections = 0;
    double t = progress[1];
    Vec tau(na), qn(nq), vn(nv);
    for (int k = 0; k <= n; ++k) {
      progress[0] = k;
      progress[1] = t;
      Q.row(k) = q.transpose();
      for (int i = 0; i < na; ++i) {
        QA(k, i) = q[active_[i]];
        QDA(k, i) = v[active_[i]];
      }
      RES[k] = res;
      period(k);  // a Python exception propagates from here, the record consistent
      tau = TAU.row(k).transpose();
      if (limit.size() == na) tau = tau.cwiseMax(-limit).cwiseMin(limit);  // np.clip
      TAUAP.row(k) = tau.transpose();
      progress[0] = k + 1;
      if (k == n) break;
      for (int s = 0; s < sub; ++s) {
        step_into(q, v, tau, t, h, qn, vn);
        if (!std::isfinite(qn.sum()) || !std::isfinite(vn.sum())) return {1, res, projections};
        q = qn;
        v = vn;
        t = t + h;
        progress[1] = t;
        res = residual(q);
        if (res > project_tol) {
          project();  // Plant._project on q, v (in place)
          ++projections;
          res = residual(q);
        }
        if (res > residual_tol) return {2, res, projections};
      }
    }
    return {0, res, projections};
  }

 private:
  pin::Model model_;
  pin::Data data_;
  PINOCCHIO_STD_VECTOR_WITH_EIGEN_ALLOCATOR(pin::RigidConstraintModel) models_;
  PINOCCHIO_STD_VECTOR_WITH_EIGEN_ALLOCATOR(pin::RigidConstraintData) datas_;
  struct PlantLoop {
    bool six;
    pin::JointIndex j1;
    pin::SE3 M1;
    pin::JointIndex j2;
    pin::SE3 M2;
  };
  PINOCCHIO_STD_VECTOR_WITH_EIGEN_ALLOCATOR(PlantLoop) loops_;
  std::vector<int> active_;
  Vec qp_, vp_;
  int task_frame_ = -1;
  std::vector<int> task_rows_;
  double threshold_ = 0.0;
  std::vector<std::tuple<double, double, double>> friction_;
  int disturbance_;
  double t0_;
  std::vector<double> torque_;
  pin::ProximalSettings prox_;
  double kp_, kd_, fk_tol_ = 1e-14;
  bool c_project_ = true;
  ClosedChain* chain_ = nullptr;
  Vec tau_, load_, q0_, v0_, qs_, qr_, v2_, v3_, v4_, k1_, k2_, k3_, k4_;
};

#include "closed_loop.hpp"


}  // namespace

// One control period of N plants at once (planar_pm.envs' vector environment): plant i
// takes PlantStepper::period from (Q[i], V[i]) at T[i] with TAU[i] held, in place, then,
// where set_margins was given, its two singularity margins (MARGINS[i], else NaN). STATUS
// (PlantStepper::period's), RES (the residual at the end), PROJ (projections made) and
// DONE (steps taken) per plant. Plants shared among `threads` threads (0: every core),
// the GIL released; each stepper must appear once (its work data is its own).
inline void step_plants(const std::vector<PlantStepper*>& plants, nb::DRef<RowMat> Q, nb::DRef<RowMat> V,
                        nb::DRef<const RowMat> TAU, OutVec T, double h, int sub, double project_tol,
                        double residual_tol, nb::DRef<Eigen::VectorXi> STATUS, OutVec RES,
                        nb::DRef<Eigen::VectorXi> PROJ, nb::DRef<Eigen::VectorXi> DONE,
                        nb::DRef<RowMat> MARGINS, int threads) {
  const int n = static_cast<int>(plants.size());
  if (Q.rows() != n || V.rows() != n || TAU.rows() != n || T.size() != n || STATUS.size() != n ||
      RES.size() != n || PROJ.size() != n || DONE.size() != n || MARGINS.rows() != n || MARGINS.cols() != 2)
    throw std::invalid_argument("step_plants: one row per plant");
  for (int i = 0; i < n; ++i) {
    const PlantStepper* p = plants[i];
    if (p == nullptr) throw std::invalid_argument("step_plants: a plant is None");
    if (Q.cols() != p->nq() || V.cols() != p->nv() || TAU.cols() != p->n_active())
      throw std::invalid_argument("step_plants: the plants' sizes differ from the arrays'");
  }
  std::vector<const PlantStepper*> sorted(plants.begin(), plants.end());
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
    throw std::invalid_argument("step_plants: a plant appears twice");
  if (!(h > 0.0) || sub < 1) throw std::invalid_argument("step_plants: h > 0 and sub >= 1");
  auto one = [&](int i) {
    PlantStepper& p = *plants[i];
    Vec q = Q.row(i).transpose(), v = V.row(i).transpose(), tau = TAU.row(i).transpose();
    double t = T[i], res = 0.0;
    int projections = 0, done = 0;
    const int status = p.period(q, v, tau, t, h, sub, project_tol, residual_tol, res, projections, done);
    if (status != 1) {  // a non-finite state is not taken
      Q.row(i) = q.transpose();
      V.row(i) = v.transpose();
      T[i] = t;
    }
    STATUS[i] = status;
    RES[i] = res;
    PROJ[i] = projections;
    DONE[i] = done;
    double par = std::numeric_limits<double>::quiet_NaN(), ser = par;
    if (status == 0) p.margins(q, par, ser);
    MARGINS(i, 0) = par;
    MARGINS(i, 1) = ser;
  };
  int nt = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  nt = std::max(1, std::min(nt, n));
  nb::gil_scoped_release release;
  if (nt == 1) {
    for (int i = 0; i < n; ++i) one(i);
    return;
  }
  std::atomic<int> next{0};
  std::vector<std::thread> ts;
  for (int k = 0; k < nt; ++k)
    ts.emplace_back([&]() {
      for (int i; (i = next.fetch_add(1)) < n;) one(i);
    });
  for (auto& th : ts) th.join();
}

NB_MODULE(_compiled, m) {
  m.doc() = "planar_pm's compiled closed-chain core (Pinocchio C++ API); see planar_pm.core.compiled";
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
  m.attr("eigen_version") = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                            std::to_string(EIGEN_MINOR_VERSION);
  nb::class_<ClosedChain>(m, "ClosedChain")
      .def(nb::init<const std::string&, const std::vector<std::tuple<int, int, bool, std::vector<int>>>&,
                    const std::vector<int>&, const std::vector<int>&>(),
           nb::arg("model"), nb::arg("loops"), nb::arg("active"), nb::arg("dependent"))
      .def("set_planar", &ClosedChain::set_planar, nb::arg("joints"), nb::arg("frames"), nb::arg("gravity"),
           nb::arg("dz"))
      .def_prop_ro("planar", &ClosedChain::planar)
      .def_prop_ro("gu_arrow", &ClosedChain::gu_arrow)
      .def("set_far", &ClosedChain::set_far, nb::arg("far"))
      .def_prop_ro("nq", &ClosedChain::nq)
      .def_prop_ro("nv", &ClosedChain::nv)
      .def("inverse_dynamics_derivatives", &ClosedChain::inverse_dynamics_derivatives, nb::arg("q_a"),
           nb::arg("qd_a"), nb::arg("qdd_a"), nb::arg("q_guess"), nb::arg("tol"), nb::arg("max_iter"), nb::arg("out"),
           nb::arg("pose") = false)
      .def("forward_dynamics_derivatives", &ClosedChain::forward_dynamics_derivatives, nb::arg("q_a"),
           nb::arg("qd_a"), nb::arg("tau_a"), nb::arg("q_guess"), nb::arg("tol"), nb::arg("max_iter"), nb::arg("out"),
           nb::arg("pose") = false)
      .def("derivatives_batch", &ClosedChain::derivatives_batch, nb::arg("forward"), nb::arg("Q_a"), nb::arg("QD_a"),
           nb::arg("THIRD"), nb::arg("Q_guess"), nb::arg("tol"), nb::arg("max_iter"), nb::arg("threads"))
      .def("motion_batch", &ClosedChain::motion_batch, nb::arg("Q"), nb::arg("XD"), nb::arg("XDD"),
           nb::arg("task_frame"), nb::arg("task_rows"), nb::arg("threshold"), nb::arg("threads"))
      .def("reference_batch", &ClosedChain::reference_batch, nb::arg("X"), nb::arg("XD"), nb::arg("XDD"),
           nb::arg("program"), nb::arg("task_frame"), nb::arg("task_rows"), nb::arg("unwrap"), nb::arg("revolute"),
           nb::arg("threshold"), nb::arg("stride"), nb::arg("threads"))
      .def("motion_blocks", &ClosedChain::motion_blocks, nb::arg("task_frame"), nb::arg("task_rows"))
      .def("inverse_condition_batch", &ClosedChain::inverse_condition_batch, nb::arg("A"), nb::arg("n"),
           nb::arg("threshold"))
      .def("set_pose_start", &ClosedChain::set_pose_start, nb::arg("task_frame"), nb::arg("task_rows"),
           nb::arg("program"), nb::arg("home"), nb::arg("tol"), nb::arg("max_iter"))
      .def("pose_start", &ClosedChain::pose_start, nb::arg("X"), nb::arg("q_out"))
      .def("assemble", &ClosedChain::assemble, nb::arg("q_a"), nb::arg("q_guess"), nb::arg("tol"),
           nb::arg("max_iter"), nb::arg("q_out"), nb::arg("pose") = false)
      .def("inverse_dynamics", &ClosedChain::inverse_dynamics, nb::arg("q_a"), nb::arg("qd_a"), nb::arg("qdd_a"),
           nb::arg("q_guess"), nb::arg("tol"), nb::arg("max_iter"), nb::arg("tau_out"), nb::arg("q_out"),
           nb::arg("pose") = false)
      .def("inverse_dynamics_batch", &ClosedChain::inverse_dynamics_batch, nb::arg("Q"), nb::arg("QD_a"),
           nb::arg("QDD_a"), nb::arg("tol"), nb::arg("threads"))
      .def("regressor_batch", &ClosedChain::regressor_batch, nb::arg("Q"), nb::arg("QD_a"),
           nb::arg("QDD_a"), nb::arg("tol"), nb::arg("threads"))
      .def("forward_dynamics_batch", &ClosedChain::forward_dynamics_batch, nb::arg("Q"), nb::arg("QD_a"),
           nb::arg("TAU_a"), nb::arg("tol"), nb::arg("threads"))
      .def("profile", &ClosedChain::profile, nb::arg("q"), nb::arg("qd_a"), nb::arg("qdd_a"), nb::arg("reps"))
      .def("dynamics", &ClosedChain::dynamics, nb::arg("q"), nb::arg("qd_a"), nb::arg("W"), nb::arg("Wdot"),
           nb::arg("M_o"), nb::arg("C_o"), nb::arg("M_a"), nb::arg("C_a"), nb::arg("g_a"))
      .def("state_dynamics", &ClosedChain::state_dynamics, nb::arg("q_a"), nb::arg("qd_a"), nb::arg("q_guess"),
           nb::arg("tol"), nb::arg("max_iter"), nb::arg("out"), nb::arg("ordered"), nb::arg("pose") = false)
      .def("set_order", &ClosedChain::set_order, nb::arg("order"))
      .def("forward_dynamics", &ClosedChain::forward_dynamics, nb::arg("q_a"), nb::arg("qd_a"), nb::arg("tau_a"),
           nb::arg("q_guess"), nb::arg("tol"), nb::arg("max_iter"), nb::arg("qdd_out"), nb::arg("q_out"),
           nb::arg("pose") = false)
      .def("plant_acceleration", &ClosedChain::plant_acceleration, nb::arg("q"), nb::arg("v"), nb::arg("tau_a"),
           nb::arg("kp"), nb::arg("kd"), nb::arg("qdd_out"))
      .def("plant_profile", &ClosedChain::plant_profile, nb::arg("q"), nb::arg("v"), nb::arg("tau_a"), nb::arg("kp"),
           nb::arg("kd"), nb::arg("reps"))
      .def("task_poses", &ClosedChain::task_poses, nb::arg("Q"));
  nb::class_<PlantStepper>(m, "PlantStepper")
      .def(nb::init<const std::string&, const std::vector<std::tuple<bool, int, Mat, int, Mat>>&, double, double,
                    double, double, int, const std::vector<int>&,
                    const std::vector<std::tuple<double, double, double>>&, int, double,
                    const std::vector<double>&>())
      .def("step", &PlantStepper::step, nb::arg("q"), nb::arg("v"), nb::arg("tau_a"), nb::arg("t"), nb::arg("h"), nb::arg("q_out"),
           nb::arg("v_out"))
      .def("residual", &PlantStepper::residual_at, nb::arg("q"))
      .def("set_chain", &PlantStepper::set_chain, nb::arg("chain"), nb::arg("fk_tol"), nb::arg("project"),
           nb::keep_alive<1, 2>())
      .def_prop_ro("planar", &PlantStepper::planar)
      .def("project", &PlantStepper::project_arrays, nb::arg("q"), nb::arg("v"))
      .def("set_margins", &PlantStepper::set_margins, nb::arg("task_frame"), nb::arg("task_rows"),
           nb::arg("threshold"))
      .def("run", &PlantStepper::run, nb::arg("period"), nb::arg("project"), nb::arg("n"), nb::arg("sub"),
           nb::arg("h"), nb::arg("q"), nb::arg("v"), nb::arg("progress"), nb::arg("Q"), nb::arg("QA"),
           nb::arg("QDA"), nb::arg("TAU"), nb::arg("TAUAP"), nb::arg("RES"), nb::arg("limit"),
           nb::arg("project_tol"), nb::arg("residual_tol"), nb::arg("residual"));
  nb::class_<ClosedLoop>(m, "ClosedLoop")
      .def(nb::init<PlantStepper&, ClosedChain*, int, const Params&>(), nb::arg("plant"), nb::arg("chain").none(),
           nb::arg("kind"), nb::arg("params"), nb::keep_alive<1, 2>(), nb::keep_alive<1, 3>())
      .def("state", &ClosedLoop::state)
      .def("set_state", &ClosedLoop::set_state, nb::arg("state"))
      .def_prop_ro("width", &ClosedLoop::width)
      .def_prop_ro("status", &ClosedLoop::status)
      .def_prop_ro("message", &ClosedLoop::message)
      .def_prop_ro("residual", &ClosedLoop::residual)
      .def_prop_ro("projections", &ClosedLoop::projections)
      .def("bind", &ClosedLoop::bind, nb::arg("n"), nb::arg("sub"), nb::arg("h"), nb::arg("q"), nb::arg("v"),
           nb::arg("progress"), nb::arg("Q"), nb::arg("QA"), nb::arg("QDA"), nb::arg("TAU"), nb::arg("TAUAP"),
           nb::arg("RES"), nb::arg("REF"), nb::arg("SIG"), nb::arg("limit"), nb::arg("project_tol"),
           nb::arg("residual_tol"), nb::arg("residual"), nb::arg("fallback"), nb::arg("project"),
           nb::arg("tick").none())
      .def("run", &ClosedLoop::run)
      .def("release", &ClosedLoop::release_objects);
  m.def("run_many", &run_many, nb::arg("loops"), nb::arg("threads"));
  m.def("step_plants", &step_plants, nb::arg("plants"), nb::arg("Q"), nb::arg("V"), nb::arg("TAU"), nb::arg("T"),
        nb::arg("h"), nb::arg("sub"), nb::arg("project_tol"), nb::arg("residual_tol"), nb::arg("STATUS"),
        nb::arg("RES"), nb::arg("PROJ"), nb::arg("DONE"), nb::arg("MARGINS"), nb::arg("threads"));
}
