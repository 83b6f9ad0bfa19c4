// The ProxSuite side of LevelQP (the only translation unit that includes ProxSuite).
#include "level_qp.hpp"

#include <proxsuite/proxqp/dense/dense.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include "errors.hpp"

namespace uvms_wbc {

namespace pq = proxsuite::proxqp;

struct LevelQP::Impl {
  pq::dense::QP<double> qp;
  Impl(int nv, int nc) : qp(nv, 0, nc, false) {}
};

const char* status_name(int status) {
  switch (static_cast<pq::QPSolverOutput>(status)) {
    case pq::QPSolverOutput::PROXQP_SOLVED:
      return "PROXQP_SOLVED";
    case pq::QPSolverOutput::PROXQP_MAX_ITER_REACHED:
      return "PROXQP_MAX_ITER_REACHED";
    case pq::QPSolverOutput::PROXQP_PRIMAL_INFEASIBLE:
      return "PROXQP_PRIMAL_INFEASIBLE";
    case pq::QPSolverOutput::PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE:
      return "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE";
    case pq::QPSolverOutput::PROXQP_DUAL_INFEASIBLE:
      return "PROXQP_DUAL_INFEASIBLE";
    case pq::QPSolverOutput::PROXQP_NOT_RUN:
      return "PROXQP_NOT_RUN";
  }
  return "UNKNOWN";
}

int status_solved() { return static_cast<int>(pq::QPSolverOutput::PROXQP_SOLVED); }
int status_max_iter() { return static_cast<int>(pq::QPSolverOutput::PROXQP_MAX_ITER_REACHED); }

namespace {

// The sizes and settings of a LevelQP, checked before any buffer is sized by them; returns d. The dense QP holds
// (d + s) x (d + s + nc) doubles in H and C (and ProxSuite as many again): at most kMaxEntries of them.
int checked_sizes(int d, int s, int nc, double eps_abs, int max_iter) {
  constexpr long long kMaxEntries = 50'000'000;   // 400 MB per matrix
  if (d < 0 || s < 0 || nc < 0)
    throw ParameterError("LevelQP: d, s and nc must be >= 0, got " + std::to_string(d) + ", " + std::to_string(s) +
                         ", " + std::to_string(nc));
  if (nc < s)
    throw ShapeError("LevelQP: needs nc >= s rows (one per slack), got d = " +
                     std::to_string(d) + ", s = " + std::to_string(s) + ", nc = " + std::to_string(nc));
  const long long n = static_cast<long long>(d) + s;
  if (n * (n + nc) > kMaxEntries)
    throw ParameterError("LevelQP: a dense QP of " + std::to_string(n) + " variables and " + std::to_string(nc) +
                         " rows is too large (at most " + std::to_string(kMaxEntries) + " matrix entries)");
  check_non_negative(eps_abs, "LevelQP: eps_abs");
  check_count(max_iter, 1, kMaxIter, "LevelQP: max_iter");
  return d;
}

}  // namespace

LevelQP::LevelQP(int d_, int s_, int nc_, double eps_abs, int max_iter, bool bcl_update)
    : d(checked_sizes(d_, s_, nc_, eps_abs, max_iter)),
      s(s_),
      nc(nc_),
      H(RowMatrix::Zero(d_ + s_, d_ + s_)),
      g(Eigen::VectorXd::Zero(d_ + s_)),
      C(RowMatrix::Zero(nc_, d_ + s_)),
      l(Eigen::VectorXd::Zero(nc_)),
      u(Eigen::VectorXd::Zero(nc_)),
      impl_(std::make_unique<Impl>(d_ + s_, nc_)) {
  if (s > 0) {
    H.bottomRightCorner(s, s).setIdentity();
    C.bottomRightCorner(s, s) = -Eigen::MatrixXd::Identity(s, s);
  }
  auto& st = impl_->qp.settings;
  st.initial_guess = pq::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;  // before init
  st.eps_abs = eps_abs;
  st.eps_rel = 0.0;
  st.max_iter = max_iter;
  st.verbose = false;
  // Feasible, bounded QPs by construction; ProxSuite's infeasibility tests gave false alarms.
  st.eps_primal_inf = 0.0;
  st.eps_dual_inf = 0.0;
  // A semidefinite H can stop on small residuals away from the optimum: test the gap too.
  st.check_duality_gap = true;
  st.eps_duality_gap_abs = 10.0 * eps_abs;
  st.eps_duality_gap_rel = 1e-7;
  st.bcl_update = bcl_update;
}

LevelQP::~LevelQP() = default;

void LevelQP::run() {
  auto& qp = impl_->qp;
  const auto none = proxsuite::nullopt;
  if (fresh) {
    if (nc > 0) {
      qp.init(H, g, none, none, C, l, u);
    } else {
      qp.init(H, g, none, none, none, none, none);
    }
    fresh = false;
  } else if (nc > 0) {
    qp.update(H, g, none, none, C, l, u);
  } else {
    qp.update(H, g, none, none, none, none, none);
  }
  qp.solve();
}

const Eigen::VectorXd& LevelQP::x() const { return impl_->qp.results.x; }
const Eigen::VectorXd& LevelQP::z() const { return impl_->qp.results.z; }

QPInfo LevelQP::info() const {
  const auto& in = impl_->qp.results.info;
  return QPInfo{static_cast<int>(in.status), static_cast<long>(in.iter), in.pri_res, in.dua_res,
                in.duality_gap, in.objValue};
}

bool LevelQP::complementary() const {
  if (nc == 0) return true;
  const Eigen::VectorXd& zm = impl_->qp.results.z;
  const Eigen::VectorXd& xx = impl_->qp.results.x;
  const double zt = 1e-6 * (1.0 + std::max(zm.maxCoeff(), -zm.minCoeff()));  // below: rounding noise
  // ProxSuite leaves an active row up to ~mu_in * z inside its bound: a row is only "wrongly
  // released" if it is clearly inside and its share of the duality gap is clearly too big.
  Eigen::VectorXd v;
  bool any = false;
  for (int i = 0; i < nc; ++i) {
    if (zm[i] > zt || zm[i] < -zt) {
      any = true;
      break;
    }
  }
  if (!any) return true;
  v.noalias() = C * xx;
  for (int i = 0; i < nc; ++i) {
    if (zm[i] > zt) {
      const double su = u[i] - v[i];
      if (su > 1e-4 * (1.0 + std::abs(v[i])) && zm[i] * su > 1e-6) return false;
    } else if (zm[i] < -zt) {
      const double sl = v[i] - l[i];
      if (sl > 1e-4 * (1.0 + std::abs(v[i])) && -zm[i] * sl > 1e-6) return false;
    }
  }
  return true;
}

}  // namespace uvms_wbc
