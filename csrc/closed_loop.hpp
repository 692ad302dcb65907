// The closed loop in C++: the built-in controllers' laws and simulate's fixed-step
// loop around them (planar_pm.simulate, planar_pm.simulate_many).
//
// Included by closed_chain.cpp inside its namespace, after ClosedChain and
// PlantStepper: the laws call the nominal robot's ClosedChain (the controller's
// own chain, never the plant's), the loop steps the plant's PlantStepper. The
// Python classes (planar_pm.CTC, SCTC, ASCTC, LQR, SlotineLi) are the reference,
// step for step and in the same floating-point order where numpy's is known
// (its elementwise operations; its pairwise sums, reproduced); their
// _compiled_law() hands over the parameters and state, and the tests hold the
// records of both to 1e-12.
//
// One loop per run, one thread per loop at a time. A run releases the GIL; it
// takes it back for the Python callbacks (a projection of the plant, a law's
// failure handed to the Python controller, the progress tick) and, on the
// calling thread, every kCheckEvery periods to see a Ctrl-C.

using Params = std::map<std::string, Mat>;

// A strided view of a numpy array the run writes (Python keeps it alive
// between bind() and the end of run()).
struct View {
  double* p = nullptr;
  Eigen::Index rows = 0, cols = 0, rs = 0, cs = 0;
  double& operator()(Eigen::Index i, Eigen::Index j) const { return p[i * rs + j * cs]; }
  double& operator[](Eigen::Index i) const { return p[i * rs]; }
};

template <class R>
View view_of(R& m) {
  return View{m.data(), m.rows(), m.cols(), m.rowStride(), m.colStride()};
}

// The built-in laws (planar_pm.control's classes).
enum LawKind { kCTC = 0, kSCTC = 1, kASCTC = 2, kLQR = 3, kSlotineLi = 4 };

// Run statuses (planar_pm.sim.simulation reads them): 0 done; 1 the plant's state not
// finite; 2 the loop-closure residual above residual_tol; 3 interrupted (Ctrl-C);
// 4 the controller's effort not finite; 5 a Python callback raised (many runs: the
// message is kept); 6 a chain in use by another thread.
constexpr int kRunDone = 0, kRunNonFinite = 1, kRunResidual = 2, kRunInterrupted = 3, kRunBadEffort = 4,
              kRunPython = 5, kRunBusy = 6;
constexpr int kCheckEvery = 1024;

inline const Mat& param(const Params& p, const std::string& name) {
  auto it = p.find(name);
  if (it == p.end()) throw std::invalid_argument("law parameter '" + name + "' missing");
  return it->second;
}

inline Vec param_vec(const Params& p, const std::string& name, Eigen::Index n) {
  const Mat& m = param(p, name);
  if (m.size() != n) throw std::invalid_argument("law parameter '" + name + "' has the wrong size");
  return Eigen::Map<const Vec>(m.data(), n);
}

inline double param_num(const Params& p, const std::string& name) {
  const Mat& m = param(p, name);
  if (m.size() != 1) throw std::invalid_argument("law parameter '" + name + "' is not one number");
  return m(0, 0);
}

// numpy's pairwise sum of n contiguous doubles (numpy/_core/src/umath/loops_utils:
// pairwise_sum: below 8 terms in order; up to 128 eight accumulators, combined
// ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)), then the rest in order), the
// rows of ASCTC's (weights * R).sum(axis=1).
inline double numpy_sum(const double* a, int n) {
  if (n < 8) {
    double s = 0.0;  // numpy starts from -0.0 (the identity); equal for every finite sum but -0
    for (int i = 0; i < n; ++i) s = i == 0 ? a[0] : s + a[i];
    return n ? s : 0.0;
  }
  if (n <= 128) {
    double r[8];
    for (int j = 0; j < 8; ++j) r[j] = a[j];
    int i = 8;
    for (; i < n - (n % 8); i += 8)
      for (int j = 0; j < 8; ++j) r[j] += a[i + j];
    double s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) s += a[i];
    return s;
  }
  const int half = (n / 2) - ((n / 2) % 8);
  return numpy_sum(a, half) + numpy_sum(a + half, n - half);
}

// One built-in controller: its parameters (from the Python object) and its state.
class Law {
 public:
  Law(int kind, const Params& p, int na, int nq) : kind_(kind), n_(na), nq_(nq) {
    if (kind < kCTC || kind > kSlotineLi) throw std::invalid_argument("unknown law");
    dt_ = param_num(p, "dt");
    if (kind != kLQR) {
      tol_ = param_num(p, "tol");
      max_iter_ = static_cast<int>(param_num(p, "max_iter"));
      home_ = param_vec(p, "home", nq);
    }
    e_ = Vec::Zero(na);
    u_ = Vec::Zero(na);
    tau_ = Vec::Zero(na);
    qa_ = Vec::Zero(na);
    qda_ = Vec::Zero(na);
    q1_ = Vec::Zero(nq);
    q2_ = Vec::Zero(nq);
    guess_ = Vec::Zero(nq);
    qnew_ = Vec::Zero(nq);
    if (kind == kCTC || kind == kSCTC || kind == kASCTC) {
      Kp_ = param_vec(p, "Kp", na);
      Kv_ = param_vec(p, "Kv", na);
    }
    if (kind == kSCTC || kind == kASCTC) {
      sigma_ = param_num(p, "sigma");
      for (Vec* x : {&integral_, &e_star_, &e_star_dot_, &eps_, &ed_, &deps_, &depsd_, &tmp_}) *x = Vec::Zero(na);
    }
    if (kind == kASCTC) {
      centers_ = param(p, "centers");
      if (centers_.cols() != 2) throw std::invalid_argument("ASCTC's centres are (L, 2)");
      const int L = static_cast<int>(centers_.rows());
      k_ = param_num(p, "k");
      c2_ = param_vec(p, "c2", L);
      mu_ = param_vec(p, "mu", na);
      eta_ = param_vec(p, "eta", na);
      PB_ = param(p, "PB");
      if (PB_.rows() != na || PB_.cols() != 2) throw std::invalid_argument("ASCTC's PB is (n, 2)");
      weights_ = RowMat::Zero(na, L);
      R_ = RowMat::Zero(na, L);
      prod_ = Vec::Zero(L);
      theta_hat_ = Vec::Zero(na);
      rho_hat_ = Vec::Zero(na);
      s_ = Vec::Zero(na);
    }
    if (kind == kLQR) {
      regulate_ = param_num(p, "regulate") != 0.0;
      U_ = param(p, "U");
      K_ = param(p, "K");
      if (U_.cols() != na || K_.cols() != 2 * na * na) throw std::invalid_argument("LQR's U is (N, n), K (k, 2 n n)");
      const Mat& kn = param(p, "knot");
      knot_.resize(kn.size());
      for (Eigen::Index i = 0; i < kn.size(); ++i) {
        knot_[i] = static_cast<int>(kn.data()[i]);
        if (knot_[i] < 0 || knot_[i] >= K_.rows()) throw std::invalid_argument("LQR's knot out of range");
      }
      if (regulate_) {
        xset_ = param_vec(p, "xset", 2 * na);
        if (U_.rows() != 1 || K_.rows() != 1) throw std::invalid_argument("a regulating LQR has one U and one K");
      } else if (U_.rows() != knot_.size()) {
        throw std::invalid_argument("LQR's U and knot have one row per period");
      }
      dx_ = Vec::Zero(2 * na);
    }
    if (kind == kSlotineLi) {
      Lambda_ = param_vec(p, "Lambda", na);
      Ks_ = param_vec(p, "K", na);
      const Mat& cols = param(p, "columns");
      const int r = static_cast<int>(cols.size());
      Gamma_ = param_vec(p, "Gamma", r);
      lo_ = param_vec(p, "lo", r);
      hi_ = param_vec(p, "hi", r);
      adapt_ = param_num(p, "adapt") != 0.0;
      columns_.resize(r);
      for (int i = 0; i < r; ++i) columns_[i] = static_cast<int>(cols.data()[i]);
      theta_ = Vec::Zero(r);
      for (Vec* x : {&ed_, &vr_, &ar_, &s_}) *x = Vec::Zero(na);
      Yb_ = Mat::Zero(na, r);
      ys_ = Vec::Zero(r);
    }
  }

  int kind() const { return kind_; }
  bool needs_chain() const { return kind_ != kLQR; }

  // Columns of a period's signals, in the Python controller's signals() order.
  int width() const {
    switch (kind_) {
      case kCTC:
      case kLQR:
        return n_;
      case kSCTC:
        return 3 * n_;
      case kASCTC:
        return 6 * n_ + static_cast<int>(weights_.size());
      default:
        return 2 * n_ + static_cast<int>(theta_.size());
    }
  }

  // The state (the Python controller's attributes, planar_pm.control): the tracked
  // configurations q1, q2 with has (2: [has q1, has q2]) and the law's own.
  Params state() const {
    Params s;
    s["has"] = (Mat(2, 1) << has1_, has2_).finished();
    s["q1"] = q1_;
    s["q2"] = q2_;
    s["e"] = e_;
    if (kind_ == kSCTC || kind_ == kASCTC) {
      s["integral"] = integral_;
      s["e_star"] = e_star_;
      s["e_star_dot"] = e_star_dot_;
      s["eps"] = eps_;
    }
    if (kind_ == kASCTC) {
      s["weights"] = weights_;
      s["theta_hat"] = theta_hat_;
      s["rho_hat"] = rho_hat_;
      s["s"] = s_;
    }
    if (kind_ == kSlotineLi) {
      s["theta"] = theta_;
      s["s"] = s_;
    }
    return s;
  }

  void set_state(const Params& s) {
    auto get = [&](const char* name, auto& dst) {
      auto it = s.find(name);
      if (it == s.end()) return;
      if (it->second.size() != dst.size()) throw std::invalid_argument(std::string("state '") + name + "' has the wrong size");
      for (Eigen::Index i = 0; i < dst.size(); ++i) dst.data()[i] = it->second.data()[i];
    };
    if (auto it = s.find("has"); it != s.end()) {
      if (it->second.size() != 2) throw std::invalid_argument("state 'has' is two flags");
      has1_ = it->second.data()[0] != 0.0;
      has2_ = it->second.data()[1] != 0.0;
    }
    get("q1", q1_);
    get("q2", q2_);
    get("e", e_);
    if (kind_ == kSCTC || kind_ == kASCTC) {
      get("integral", integral_);
      get("e_star", e_star_);
      get("e_star_dot", e_star_dot_);
      get("eps", eps_);
    }
    if (kind_ == kASCTC) {
      auto it = s.find("weights");  // (n, L) row-major as the Python array
      if (it != s.end()) {
        if (it->second.rows() != weights_.rows() || it->second.cols() != weights_.cols())
          throw std::invalid_argument("state 'weights' has the wrong shape");
        weights_ = it->second;
      }
      get("theta_hat", theta_hat_);
      get("rho_hat", rho_hat_);
      get("s", s_);
    }
    if (kind_ == kSlotineLi) {
      get("theta", theta_);
      get("s", s_);
    }
  }

  // One period at row k: the effort into tau (n_a) and the signals into sig(k, .).
  // A status of the chain (kOk, or why the nominal model failed: the loop then hands
  // the period to the Python controller, which raises the library's error).
  int step(ClosedChain* chain, Eigen::Index k, const View& qa, const View& qda, const View& ref, Vec& tau,
           const View& sig) {
    const int n = n_;
    for (int i = 0; i < n; ++i) {
      qa_[i] = qa(k, i);
      qda_[i] = qda(k, i);
    }
    int status = kOk;
    switch (kind_) {
      case kCTC: {
        // eq. 60: u = qdd_d + Kv (qd_d - qd_a) + Kp e
        for (int i = 0; i < n; ++i) {
          e_[i] = ref(k, i) - qa_[i];
          u_[i] = (ref(k, 2 * n + i) + Kv_[i] * (ref(k, n + i) - qda_[i])) + Kp_[i] * e_[i];
        }
        status = computed_torque(chain, tau);
        if (status == kOk)
          for (int i = 0; i < n; ++i) sig(k, i) = e_[i];
        break;
      }
      case kSCTC:
      case kASCTC: {
        coupled_errors(k, ref);
        for (int i = 0; i < n; ++i) u_[i] = (tmp_[i] + Kv_[i] * e_star_dot_[i]) + Kp_[i] * e_star_[i];
        if (kind_ == kASCTC) {
          rbf();
          for (int i = 0; i < n; ++i) u_[i] = (u_[i] + rho_hat_[i]) + theta_hat_[i];
        }
        status = computed_torque(chain, tau);
        if (status != kOk) break;
        integral_ = integral_next_;  // the Euler step of eq. 34 once the period went through
        if (kind_ == kASCTC) adapt();
        for (int i = 0; i < n; ++i) {
          sig(k, i) = e_star_[i];
          sig(k, n + i) = e_star_dot_[i];
          sig(k, 2 * n + i) = eps_[i];
        }
        if (kind_ == kASCTC) {
          const int L = static_cast<int>(weights_.cols());
          Eigen::Index c = 3 * n;
          for (int i = 0; i < n; ++i)
            for (int j = 0; j < L; ++j) sig(k, c++) = weights_(i, j);
          for (int i = 0; i < n; ++i) sig(k, c + i) = rho_hat_[i];
          for (int i = 0; i < n; ++i) sig(k, c + n + i) = theta_hat_[i];
          for (int i = 0; i < n; ++i) sig(k, c + 2 * n + i) = s_[i];
        }
        break;
      }
      case kLQR: {
        // tau = u_ff - K (x - x_d), the gain of the knot (the schedule) and the
        // feedforward along the reference tabulated before the run
        const Eigen::Index row = regulate_ ? 0 : k;
        const int knot = regulate_ ? 0 : knot_[k];
        for (int i = 0; i < n; ++i) {
          const double qd = regulate_ ? xset_[i] : ref(k, i);
          const double vd = regulate_ ? xset_[n + i] : ref(k, n + i);
          dx_[i] = qa_[i] - qd;
          dx_[n + i] = qda_[i] - vd;
        }
        for (int i = 0; i < n; ++i) {  // row `knot` of K_: the gain (n, 2n) row-major
          double acc = 0.0;
          for (int j = 0; j < 2 * n; ++j) acc += K_(knot, i * 2 * n + j) * dx_[j];
          tau[i] = U_(row, i) - acc;
          e_[i] = -dx_[i];
          sig(k, i) = e_[i];
        }
        break;
      }
      default: {  // Slotine-Li
        for (int i = 0; i < n; ++i) {
          e_[i] = ref(k, i) - qa_[i];
          ed_[i] = ref(k, n + i) - qda_[i];
          vr_[i] = ref(k, n + i) + Lambda_[i] * e_[i];
          ar_[i] = ref(k, 2 * n + i) + Lambda_[i] * ed_[i];
          s_[i] = qda_[i] - vr_[i];
        }
        status = chain->control_regressor(qa_, qda_, vr_, ar_, guess(), tol_, max_iter_, Y_, qnew_);
        if (status != kOk) break;
        track();
        for (int c = 0; c < static_cast<int>(columns_.size()); ++c) Yb_.col(c) = Y_.col(columns_[c]);
        tau.noalias() = Yb_ * theta_;
        for (int i = 0; i < n; ++i) tau[i] = tau[i] - Ks_[i] * s_[i];
        if (adapt_) {
          ys_.noalias() = Yb_.transpose() * s_;
          for (int c = 0; c < theta_.size(); ++c)
            theta_[c] = std::min(std::max(theta_[c] - (dt_ * Gamma_[c]) * ys_[c], lo_[c]), hi_[c]);
        }
        for (int i = 0; i < n; ++i) {
          sig(k, i) = e_[i];
          sig(k, n + i) = s_[i];
        }
        for (int c = 0; c < theta_.size(); ++c) sig(k, 2 * n + c) = theta_[c];
      }
    }
    return status;
  }

 private:
  // ComputedTorque.guess(): the last configuration extrapolated one period.
  const Vec& guess() {
    if (!has1_) return home_;
    if (!has2_) return q1_;
    guess_ = 2.0 * q1_ - q2_;
    return guess_;
  }

  // self._q2, self._q1 = self._q1, q
  void track() {
    q2_ = q1_;
    has2_ = has1_;
    q1_ = qnew_;
    has1_ = true;
  }

  int computed_torque(ClosedChain* chain, Vec& tau) {
    const int status = chain->control_id(qa_, qda_, u_, guess(), tol_, max_iter_, tau, qnew_);
    if (status == kOk) track();
    return status;
  }

  // SCTC.coupled_errors (eqs. 31-36): e* with the integral up to the previous period,
  // e*dot, qdd_r into tmp_, and the integral's next value (taken once the period's
  // effort is computed, as the Python state advances in the same call).
  void coupled_errors(Eigen::Index k, const View& ref) {
    const int n = n_;
    for (int i = 0; i < n; ++i) {
      e_[i] = ref(k, i) - qa_[i];
      ed_[i] = ref(k, n + i) - qda_[i];
    }
    for (int i = 0; i < n; ++i) eps_[i] = e_[i] - e_[(i + 1) % n];                  // eq. 33
    for (int i = 0; i < n; ++i) deps_[i] = eps_[i] - eps_[(i + n - 1) % n];         // Delta eps
    for (int i = 0; i < n; ++i) tmp_[i] = ed_[i] - ed_[(i + 1) % n];                // eps dot
    for (int i = 0; i < n; ++i) depsd_[i] = tmp_[i] - tmp_[(i + n - 1) % n];        // Delta eps dot
    const double s = sigma_;
    for (int i = 0; i < n; ++i) {
      e_star_[i] = e_[i] + s * integral_[i];           // eq. 34
      e_star_dot_[i] = ed_[i] + s * deps_[i];
      tmp_[i] = ref(k, 2 * n + i) + s * depsd_[i];      // eq. 36
    }
    integral_next_.resize(n);
    for (int i = 0; i < n; ++i) integral_next_[i] = integral_[i] + deps_[i] * dt_;
  }

  // ASCTC's networks (eqs. 41-46) at x_i = (e*_i, e*dot_i): R (n, L), rho_hat.
  void rbf() {
    const int n = n_, L = static_cast<int>(centers_.rows());
    for (int i = 0; i < n; ++i) {
      const double x0 = e_star_[i], x1 = e_star_dot_[i];
      const double xx = x0 * x0 + x1 * x1;
      for (int j = 0; j < L; ++j) {
        const double d2 = (xx - 2.0 * (x0 * centers_(j, 0) + x1 * centers_(j, 1))) + c2_[j];
        R_(i, j) = std::exp(-k_ * std::max(d2, 0.0));
        prod_[j] = weights_(i, j) * R_(i, j);
      }
      rho_hat_[i] = numpy_sum(prod_.data(), L);
    }
  }

  // Eqs. 48-49, one Euler step with s_i = X_i^T P_i B_i.
  void adapt() {
    const int n = n_, L = static_cast<int>(centers_.rows());
    for (int i = 0; i < n; ++i) {
      s_[i] = e_star_[i] * PB_(i, 0) + e_star_dot_[i] * PB_(i, 1);
      const double c = dt_ * (mu_[i] * s_[i]);
      for (int j = 0; j < L; ++j) weights_(i, j) = weights_(i, j) + c * R_(i, j);
      theta_hat_[i] = theta_hat_[i] + (dt_ * eta_[i]) * s_[i];
    }
  }

  int kind_, n_, nq_;
  double dt_ = 1e-3, tol_ = 1e-14;
  int max_iter_ = 50;
  Vec home_, Kp_, Kv_, e_, u_, tau_, qa_, qda_, q1_, q2_, guess_, qnew_;
  bool has1_ = false, has2_ = false;
  // SCTC / ASCTC
  double sigma_ = 0.0;
  Vec integral_, integral_next_, e_star_, e_star_dot_, eps_, ed_, deps_, depsd_, tmp_;
  // ASCTC
  Mat centers_, PB_;
  double k_ = 0.0;
  Vec c2_, mu_, eta_, prod_, theta_hat_, rho_hat_, s_;
  RowMat weights_, R_;
  // LQR
  bool regulate_ = false;
  Mat U_, K_;
  std::vector<int> knot_;
  Vec xset_, dx_;
  // Slotine-Li
  Vec Lambda_, Ks_, Gamma_, lo_, hi_, theta_, vr_, ar_, ys_;
  bool adapt_ = true;
  std::vector<int> columns_;
  Mat Y_, Yb_;
};

// One run: a plant, a built-in law on its nominal chain, the record's arrays.
class ClosedLoop {
 public:
  ClosedLoop(PlantStepper& plant, ClosedChain* chain, int kind, const Params& params)
      : plant_(&plant),
        chain_(chain),
        law_(kind, params, plant.n_active(), chain ? chain->nq() : plant.nq()) {
    if (law_.needs_chain() && chain == nullptr) throw std::invalid_argument("this law needs the nominal chain");
  }

  Params state() const { return law_.state(); }
  void set_state(const Params& s) { law_.set_state(s); }
  int width() const { return law_.width(); }
  int status() const { return status_; }
  std::string message() const { return message_; }

  // The run's arrays and settings, as PlantStepper.run; REF (n + 1, 3 n_a): the
  // reference's (q, qd, qdd) per row (may have no rows for a law that reads none),
  // SIG (n + 1, width): the signals. fallback(k): the Python controller's step for
  // row k (it writes TAU and SIG row k) when the law fails; project(): the plant's
  // projection on q, v; tick(k): progress, every kCheckEvery periods (None: none).
  void bind(int n, int sub, double h, OutVec q, OutVec v, OutVec progress, OutMat Q, OutMat QA, OutMat QDA,
            OutMat TAU, OutMat TAUAP, OutVec RES, OutMat REF, OutMat SIG, RefVec limit, double project_tol,
            double residual_tol, double residual, nb::object fallback, nb::object project, nb::object tick) {
    const int na = plant_->n_active(), nq = plant_->nq(), nv = plant_->nv();
    if (n < 0 || sub < 1 || !(h > 0.0) || q.size() != nq || v.size() != nv || progress.size() != 2 ||
        Q.rows() < n + 1 || Q.cols() != nq || QA.rows() < n + 1 || QA.cols() != na || QDA.rows() < n + 1 ||
        QDA.cols() != na || TAU.rows() < n + 1 || TAU.cols() != na || TAUAP.rows() < n + 1 ||
        TAUAP.cols() != na || RES.size() < n + 1 || (limit.size() != 0 && limit.size() != na) ||
        SIG.rows() < n + 1 || SIG.cols() != law_.width() ||
        (law_.kind() != kLQR && (REF.rows() < n + 1 || REF.cols() != 3 * na)) ||
        (law_.kind() == kLQR && REF.rows() > 0 && (REF.rows() < n + 1 || REF.cols() != 3 * na)))
      throw std::invalid_argument("ClosedLoop.bind: wrong sizes");
    n_ = n;
    sub_ = sub;
    h_ = h;
    q_ = view_of(q);
    v_ = view_of(v);
    progress_ = view_of(progress);
    Q_ = view_of(Q);
    QA_ = view_of(QA);
    QDA_ = view_of(QDA);
    TAU_ = view_of(TAU);
    TAUAP_ = view_of(TAUAP);
    RES_ = view_of(RES);
    REF_ = view_of(REF);
    SIG_ = view_of(SIG);
    limit_ = limit;
    project_tol_ = project_tol;
    residual_tol_ = residual_tol;
    residual_ = residual;
    fallback_ = std::move(fallback);
    project_ = std::move(project);
    tick_ = std::move(tick);
    ticks_ = tick_.is_valid() && !tick_.is_none();
    bound_ = true;
    status_ = -1;
    projections_ = 0;
    message_.clear();
  }

  // The run on the calling thread, the GIL released: a Python exception (the
  // controller's, Ctrl-C) propagates with the record consistent up to it.
  int run() {
    if (!bound_) throw std::invalid_argument("ClosedLoop.run: bind first");
    std::atomic<bool> stop{false};
    int status;
    {
      nb::gil_scoped_release release;
      status = loop(false, stop);
    }
    release_objects();
    return status;
  }

  // The loop of rows 0..n: row k records the state, the law gives the effort, the
  // limits apply, and (k < n) `sub` RK4 steps follow with the effort held, each
  // checked as PlantStepper.run does. `many`: Python errors are kept (status
  // kRunPython, message) instead of raised, and Ctrl-C is the caller's to see
  // (`stop`), unless `check` (then this thread looks every kCheckEvery periods).
  int loop(bool many, std::atomic<bool>& stop, bool check = true) {
    std::unique_lock<std::mutex> lock_n;
    if (chain_) {
      lock_n = std::unique_lock<std::mutex>(chain_->mutex(), std::try_to_lock);
      if (!lock_n.owns_lock()) return finish(kRunBusy, "the controller's data is in use by another thread");
    }
    const int na = plant_->n_active(), nq = plant_->nq(), nv = plant_->nv();
    Vec q(nq), v(nv), qn(nq), vn(nv), tau(na);
    for (int i = 0; i < nq; ++i) q[i] = q_[i];
    for (int i = 0; i < nv; ++i) v[i] = v_[i];
    double t = progress_[1], res = residual_;
    const std::vector<int>& active = plant_->active();
    for (int k = 0; k <= n_; ++k) {
      progress_[0] = k;
      progress_[1] = t;
      for (int i = 0; i < nq; ++i) Q_(k, i) = q[i];
      for (int i = 0; i < na; ++i) {
        QA_(k, i) = q[active[i]];
        QDA_(k, i) = v[active[i]];
      }
      RES_[k] = res;
      if (k && k % kCheckEvery == 0) {
        write_state(q, v, t);
        if (many && stop.load(std::memory_order_relaxed)) return finish(kRunInterrupted, "interrupted");
        if (check || ticks_) {
          nb::gil_scoped_acquire gil;
          if (ticks_) {
            if (const int s = call(many, [&]() { tick_(k); }); s != kRunDone) return s;
          }
          if (check && PyErr_CheckSignals() != 0) {
            if (!many) throw nb::python_error();
            PyErr_Clear();
            stop.store(true);
            return finish(kRunInterrupted, "interrupted");
          }
        }
      }
      const int law = law_.step(chain_, k, QA_, QDA_, REF_, tau, SIG_);
      if (law == kOk) {
        for (int i = 0; i < na; ++i) TAU_(k, i) = tau[i];
      } else {  // the Python controller takes this period (and raises the library's error)
        write_state(q, v, t);
        if (lock_n.owns_lock()) lock_n.unlock();  // its steps call the same chain
        {
          nb::gil_scoped_acquire gil;
          if (const int s = call(many, [&]() { fallback_(k); }); s != kRunDone) return s;
        }
        if (chain_ && !lock_n.try_lock()) return finish(kRunBusy, "the controller's data is in use by another thread");
        read_state(q, v);
        for (int i = 0; i < na; ++i) tau[i] = TAU_(k, i);
      }
      if (!tau.allFinite()) return finish(kRunBadEffort, "the controller's effort is not finite");
      if (limit_.size() == na) tau = tau.cwiseMax(-limit_).cwiseMin(limit_);  // np.clip
      for (int i = 0; i < na; ++i) TAUAP_(k, i) = tau[i];
      progress_[0] = k + 1;
      if (k == n_) break;
      for (int s = 0; s < sub_; ++s) {
        plant_->step_into(q, v, tau, t, h_, qn, vn);
        if (!std::isfinite(qn.sum()) || !std::isfinite(vn.sum())) {
          write_state(q, v, t);
          return finish(kRunNonFinite, "");
        }
        q.swap(qn);
        v.swap(vn);
        t = t + h_;
        progress_[1] = t;
        res = plant_->residual(q);
        if (res > project_tol_) {  // on the plant's chain, else (or when it fails) in Python
          if (plant_->project(q, v) == kOk) {
            ++projections_;
          } else {
            write_state(q, v, t);
            {
              nb::gil_scoped_acquire gil;
              if (const int st = call(many, [&]() { project_(); }); st != kRunDone) return st;
            }
            read_state(q, v);
          }
          res = plant_->residual(q);
        }
        if (res > residual_tol_) {
          write_state(q, v, t);
          residual_ = res;
          return finish(kRunResidual, "");
        }
      }
    }
    write_state(q, v, t);
    residual_ = res;
    return finish(kRunDone, "");
  }

  void release_objects() {
    nb::gil_scoped_acquire gil;  // a no-op when held
    fallback_ = nb::object();
    project_ = nb::object();
    tick_ = nb::object();
    bound_ = false;
  }

  double residual() const { return residual_; }
  int projections() const { return projections_; }  // those made in C++ (the others count in Python)

 private:
  template <class F>
  int call(bool many, F f) {
    if (!many) {
      f();  // a Python exception propagates
      return kRunDone;
    }
    try {
      f();
    } catch (nb::python_error& e) {
      if (e.matches(PyExc_KeyboardInterrupt)) return finish(kRunInterrupted, "interrupted");
      return finish(kRunPython, e.what());
    }
    return kRunDone;
  }

  int finish(int status, const std::string& message) {
    status_ = status;
    message_ = message;
    return status;
  }

  void write_state(const Vec& q, const Vec& v, double t) {
    for (Eigen::Index i = 0; i < q.size(); ++i) q_[i] = q[i];
    for (Eigen::Index i = 0; i < v.size(); ++i) v_[i] = v[i];
    progress_[1] = t;
  }

  void read_state(Vec& q, Vec& v) const {
    for (Eigen::Index i = 0; i < q.size(); ++i) q[i] = q_[i];
    for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = v_[i];
  }

  PlantStepper* plant_;
  ClosedChain* chain_;
  Law law_;
  bool bound_ = false, ticks_ = false;
  int n_ = 0, sub_ = 1;
  double h_ = 1e-3, project_tol_ = 0.0, residual_tol_ = 0.0, residual_ = 0.0;
  View q_, v_, progress_, Q_, QA_, QDA_, TAU_, TAUAP_, RES_, REF_, SIG_;
  Vec limit_;
  nb::object fallback_, project_, tick_;
  int status_ = -1, projections_ = 0;
  std::string message_;
};

// Many bound runs on `threads` threads (0: every core), the GIL released: each
// run's status and message in its ClosedLoop; a Python error of one run (its
// fallback or projection) fails that run only. With one thread the calling
// thread runs them and looks for Ctrl-C itself; with more it watches (every 20 ms)
// while the others run. After a Ctrl-C the runs in flight stop at their next
// check (status 3), the others do not start (status -1), and KeyboardInterrupt
// is raised.
inline void run_many(const std::vector<ClosedLoop*>& loops, int threads) {
  for (ClosedLoop* lp : loops)
    if (lp == nullptr) throw std::invalid_argument("run_many: a loop is None");
  const int n = static_cast<int>(loops.size());
  int nt = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  nt = std::max(1, std::min(nt, n));
  std::atomic<int> next{0}, alive{nt};
  std::atomic<bool> stop{false};
  bool interrupted = false;
  {
    nb::gil_scoped_release release;
    auto work = [&](bool check) {
      for (int i; !stop.load() && (i = next.fetch_add(1)) < n;) loops[i]->loop(true, stop, check);
      alive.fetch_sub(1);
    };
    if (nt == 1) {
      work(true);
      interrupted = stop.load();
    } else {
      std::vector<std::thread> ts;
      for (int t = 0; t < nt; ++t) ts.emplace_back(work, false);
      while (alive.load() > 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        nb::gil_scoped_acquire gil;
        if (PyErr_CheckSignals() != 0) {
          PyErr_Clear();
          stop.store(true);
          interrupted = true;
          break;
        }
      }
      for (auto& t : ts) t.join();
    }
  }
  for (ClosedLoop* lp : loops) lp->release_objects();
  if (interrupted) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw nb::python_error();
  }
}
