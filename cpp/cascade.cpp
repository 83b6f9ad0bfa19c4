// The cascade of cascade.hpp. Every step mirrors uvms_wbc/solvers/hierarchical.py's formulation (its module
// docstring explains the choices); this file holds no ProxSuite header (the QPs are LevelQP objects).
#include "cascade.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>

namespace uvms_wbc {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kDeadRow = 1e-18;             // a row with |G_i|^2 below this times |J_i|^2 is constant
constexpr double kParallelCos = 1.0 - 1e-13;  // rows with |cos| above this are one constraint
// Rounding allowance on the relaxed rows above (already widened by feasibility_tol): a row held at its bound
// by a closed-form step sits there to rounding, and the next step must not read that as a violation.
constexpr double kRound = 1e-12;

// Rows of M selected by a mask.
MatrixXd select_rows(const MatrixXd& M, const std::vector<char>& mask) {
  int k = 0;
  for (char c : mask) k += c ? 1 : 0;
  MatrixXd out(k, M.cols());
  int r = 0;
  for (int i = 0; i < M.rows(); ++i)
    if (mask[i]) out.row(r++) = M.row(i);
  return out;
}

VectorXd select(const VectorXd& v, const std::vector<char>& mask) {
  int k = 0;
  for (char c : mask) k += c ? 1 : 0;
  VectorXd out(k);
  int r = 0;
  for (int i = 0; i < v.size(); ++i)
    if (mask[i]) out[r++] = v[i];
  return out;
}

void append(MatrixXd& A, const MatrixXd& B) {
  const Eigen::Index r = A.rows();
  if (r == 0) {
    A = B;
    return;
  }
  MatrixXd out(r + B.rows(), B.cols());
  out.topRows(r) = A;
  out.bottomRows(B.rows()) = B;
  A.swap(out);
}

void append(VectorXd& a, const VectorXd& b) {
  const Eigen::Index r = a.size();
  VectorXd out(r + b.size());
  out.head(r) = a;
  out.tail(b.size()) = b;
  a.swap(out);
}

// The level's slack w = v - clip(v, lo, hi).
VectorXd slack(const VectorXd& v, const VectorXd& lo, const VectorXd& hi) {
  return v - v.cwiseMax(lo).cwiseMin(hi);
}

}  // namespace

void LevelRows::assign(const double* J, const double* lower, const double* upper, int m_, int n) {
  m = m_;
  int me = 0;
  for (int i = 0; i < m; ++i) me += lower[i] == upper[i] ? 1 : 0;
  const int mi = m - me;
  JE.resize(me, n);
  bE.resize(me);
  JI.resize(mi, n);
  lI.resize(mi);
  uI.resize(mi);
  int e = 0, q = 0;
  for (int i = 0; i < m; ++i) {
    const double* row = J + static_cast<std::ptrdiff_t>(i) * n;
    if (lower[i] == upper[i]) {
      for (int j = 0; j < n; ++j) JE(e, j) = row[j];
      bE[e++] = lower[i];
    } else {
      for (int j = 0; j < n; ++j) JI(q, j) = row[j];
      lI[q] = lower[i];
      uI[q++] = upper[i];
    }
  }
}

// One SVD of a level's equality rows in the free coordinates, as the chain and the level pass share it.
struct Cascade::Svd {
  bool valid = false;
  MatrixXd U;
  VectorXd s;
  MatrixXd V;   // d x d (V, not V^T)
  int rank = 0;
  MatrixXd NV;  // N V (n x d)
};

// Rows lo <= G y <= hi on the free coordinates.
struct Cascade::Rows {
  MatrixXd G;
  VectorXd lo, hi;
};

namespace {

DgesddFn g_dgesdd = nullptr;

// Full SVD of M (r x d) into U (r x r), s (min(r, d)), V (d x d).
void full_svd(const MatrixXd& M, MatrixXd& U, VectorXd& s, MatrixXd& V) {
  if (M.rows() == 0 || M.cols() == 0) {
    U = MatrixXd::Identity(M.rows(), M.rows());
    s.resize(0);
    V = MatrixXd::Identity(M.cols(), M.cols());
    return;
  }
  if (g_dgesdd != nullptr) {
    int m = static_cast<int>(M.rows()), n = static_cast<int>(M.cols());
    const int mn = std::min(m, n);
    MatrixXd A = M;  // dgesdd overwrites its input
    MatrixXd Vt(n, n);
    U.resize(m, m);
    s.resize(mn);
    // SciPy's default workspace size for this call (the Python cascade's): blocking follows it
    int lwork = std::max(4 * mn * mn + std::max(m, n) + 9 * mn, 1);
    thread_local std::vector<double> work;
    thread_local std::vector<int> iwork;
    work.resize(lwork);
    iwork.resize(8 * mn);
    char jobz = 'A';
    int lda = m, ldu = m, ldvt = n, info = 0;
    g_dgesdd(&jobz, &m, &n, A.data(), &lda, s.data(), U.data(), &ldu, Vt.data(), &ldvt, work.data(), &lwork,
             iwork.data(), &info);
    if (info == 0) {
      V = Vt.transpose();
      return;
    }
  }
  Eigen::JacobiSVD<MatrixXd> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  U = svd.matrixU();
  s = svd.singularValues();
  V = svd.matrixV();
}

}  // namespace

void set_dgesdd(DgesddFn fn) { g_dgesdd = fn; }
bool has_dgesdd() { return g_dgesdd != nullptr; }

Cascade::Cascade(int n_, const VectorXd& lb, const VectorXd& ub, bool has_bounds, const CascadeOptions& o)
    : n(n_), opt(o), has_bounds_(has_bounds) {
  z0_ = VectorXd::Zero(n);
  if (has_bounds_) {
    lb_ = lb;
    ub_ = ub;
    z0_ = z0_.cwiseMax(lb_).cwiseMin(ub_);
    lbt_ = lb_.array() - opt.feasibility_tol;
    ubt_ = ub_.array() + opt.feasibility_tol;
    for (int i = 0; i < n; ++i)
      if (std::isfinite(lb_[i]) || std::isfinite(ub_[i])) bounded_.push_back(i);
  }
}

Cascade::~Cascade() = default;

CascadeState Cascade::begin() const {
  CascadeState st;
  st.z = z0_;
  st.C.resize(0, n);
  return st;
}

void Cascade::reset() {
  ws_.clear();
  chain_failed_.clear();
}

int Cascade::rank(const VectorXd& s) const {
  if (s.size() == 0) return 0;
  const double thr = opt.rank_tol * std::max(1.0, s[0]);
  int r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    if (s[i] <= thr) break;
    ++r;
  }
  return r;
}

namespace {

// Increment N y minimising ||M y - e||^2 + damping ||z + N y||^2 (see null_space.ls_increment).
VectorXd ls_increment(const MatrixXd& U, const VectorXd& s, const MatrixXd& NV, int rank, const VectorXd& e,
                      const VectorXd& z, double lam) {
  if (lam == 0.0) {
    if (rank == 0) return VectorXd::Zero(NV.rows());
    VectorXd p = U.leftCols(rank).transpose() * e;
    p.array() /= s.head(rank).array();
    return NV.leftCols(rank) * p;
  }
  const VectorXd p = U.transpose() * e;
  const VectorXd c = NV.transpose() * z;
  const Eigen::Index k = s.size();
  VectorXd coef = -c;
  for (Eigen::Index i = 0; i < k; ++i) coef[i] = (s[i] * p[i] - lam * c[i]) / (s[i] * s[i] + lam);
  return NV * coef;
}

}  // namespace

void Cascade::clip(VectorXd& z) const {
  if (has_bounds_) z = z.cwiseMax(lb_).cwiseMin(ub_);
}

bool Cascade::certify_all(const CascadeState& st, const VectorXd& zc) const {
  if (st.C.rows() > 0) {
    const VectorXd v = st.C * zc;
    for (Eigen::Index i = 0; i < v.size(); ++i)
      if (v[i] < st.cl[i] - kRound || v[i] > st.cu[i] + kRound) return false;
  }
  if (has_bounds_) {
    for (int i = 0; i < n; ++i)
      if (zc[i] < lbt_[i] || zc[i] > ubt_[i]) return false;
  }
  return true;
}

bool Cascade::certify(const CascadeState& st, const VectorXd& zc, const LevelRows& level, bool moved) const {
  if (level.has_ineq()) {
    const double tol = opt.feasibility_tol;
    const VectorXd v = level.JI * zc;
    for (Eigen::Index i = 0; i < v.size(); ++i)
      if (v[i] < level.lI[i] - tol || v[i] > level.uI[i] + tol) return false;
  }
  return !moved || certify_all(st, zc);
}

void Cascade::append_rows(CascadeState& st, const MatrixXd& J, const VectorXd& lo, const VectorXd& hi) const {
  append(st.C, J);
  append(st.cl, lo);
  append(st.cu, hi);
  append(st.csq, VectorXd(J.rowwise().squaredNorm()));
}

bool Cascade::reduced_rows(const CascadeState& st, Rows& out) const {
  const int d = st.free_dim();
  const int mc = static_cast<int>(st.C.rows());
  const int mb = has_bounds_ ? static_cast<int>(bounded_.size()) : 0;
  const int m0 = mc + mb;
  if (m0 == 0) return false;
  MatrixXd G(m0, d);
  VectorXd lo(m0), hi(m0), scale(m0);
  if (mc > 0) {
    const VectorXd v = st.C * st.z;
    if (st.full)
      G.topRows(mc) = st.C;
    else
      G.topRows(mc).noalias() = st.C * st.N;
    lo.head(mc) = st.cl - v;
    hi.head(mc) = st.cu - v;
    scale.head(mc) = st.csq;
  }
  for (int k = 0; k < mb; ++k) {
    const int i = bounded_[k];
    if (st.full) {
      G.row(mc + k).setZero();
      G(mc + k, i) = 1.0;
    } else {
      G.row(mc + k) = st.N.row(i);
    }
    lo[mc + k] = lb_[i] - st.z[i];
    hi[mc + k] = ub_[i] - st.z[i];
    scale[mc + k] = 1.0;
  }
  VectorXd sq = G.rowwise().squaredNorm();
  std::vector<char> keep(m0, 1);
  int m = m0;
  if (!st.full) {  // rows orthogonal to span(N) are constant from here on
    for (int i = 0; i < m0; ++i)
      if (!(sq[i] > kDeadRow * scale[i])) {
        keep[i] = 0;
        --m;
      }
  }
  if (m == 0) return false;
  if (m < m0) {
    G = select_rows(G, keep);
    lo = select(lo, keep);
    hi = select(hi, keep);
    sq = select(sq, keep);
  }
  // merge rows parallel in span(N) (bounds intersected): degenerate copies stalled ProxSuite
  if (m > 1) {
    const VectorXd nrm = sq.cwiseSqrt();
    const MatrixXd Un = nrm.cwiseInverse().asDiagonal() * G;
    const MatrixXd cos = Un * Un.transpose();
    int count = 0;
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) count += std::abs(cos(i, j)) > kParallelCos ? 1 : 0;
    if (count > m) {
      std::vector<char> k2(m, 1);
      for (int i = 0; i < m; ++i) {
        if (!k2[i]) continue;
        for (int j = i + 1; j < m; ++j) {
          if (!(std::abs(cos(i, j)) > kParallelCos) || !k2[j]) continue;
          const double r = nrm[j] / nrm[i] * (cos(i, j) > 0.0 ? 1.0 : -1.0);  // G_j = r G_i
          double a = lo[j] / r, b = hi[j] / r;
          if (r < 0.0) std::swap(a, b);
          lo[i] = std::max(lo[i], a);
          hi[i] = std::min(hi[i], b);
          k2[j] = 0;
        }
        if (lo[i] > hi[i]) lo[i] = hi[i] = 0.5 * (lo[i] + hi[i]);  // only by rounding
      }
      G = select_rows(G, k2);
      lo = select(lo, k2);
      hi = select(hi, k2);
    }
  }
  out.G.swap(G);
  out.lo.swap(lo);
  out.hi.swap(hi);
  return true;
}

namespace {

// An orthonormal basis (n x (n - k)) of the complement of the k orthonormal columns of W (n x k).
MatrixXd complement(const MatrixXd& W) {
  const Eigen::Index n = W.rows(), k = W.cols();
  if (k == 0) return MatrixXd::Identity(n, n);
  Eigen::HouseholderQR<MatrixXd> qr(W);
  return MatrixXd(qr.householderQ()).rightCols(n - k);
}

}  // namespace

namespace {

// One-sided Jacobi SVD of B (n x m, columns b_j): rotations of column pairs until every pair is orthogonal to
// rounding, B V = U diag(s). On return B holds U diag(s) (columns sorted by s, descending), V the rotations.
// Its singular values are accurate to rounding relative to ||B|| (as LAPACK's), so a rank decision on them is the
// SVD path's; a few sweeps suffice for the few rows of a level.
void jacobi_columns(MatrixXd& B, MatrixXd& V, VectorXd& s) {
  const Eigen::Index m = B.cols();
  V.setIdentity(m, m);
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  for (int sweep = 0; sweep < 60; ++sweep) {
    bool rotated = false;
    for (Eigen::Index i = 0; i + 1 < m; ++i) {
      for (Eigen::Index j = i + 1; j < m; ++j) {
        const double a = B.col(i).squaredNorm(), b = B.col(j).squaredNorm(), c = B.col(i).dot(B.col(j));
        if (!(std::abs(c) > kEps * std::sqrt(a * b)) || a * b == 0.0) continue;
        rotated = true;
        const double zeta = (b - a) / (2.0 * c);
        const double t = (zeta >= 0.0 ? 1.0 : -1.0) / (std::abs(zeta) + std::sqrt(1.0 + zeta * zeta));
        const double cs = 1.0 / std::sqrt(1.0 + t * t), sn = cs * t;
        for (Eigen::Index k = 0; k < B.rows(); ++k) {
          const double x = B(k, i), y = B(k, j);
          B(k, i) = cs * x - sn * y;
          B(k, j) = sn * x + cs * y;
        }
        for (Eigen::Index k = 0; k < m; ++k) {
          const double x = V(k, i), y = V(k, j);
          V(k, i) = cs * x - sn * y;
          V(k, j) = sn * x + cs * y;
        }
      }
    }
    if (!rotated) break;
  }
  s = B.colwise().norm().transpose();
  for (Eigen::Index i = 0; i + 1 < m; ++i) {  // selection sort, descending (m is a level's row count)
    Eigen::Index best = i;
    for (Eigen::Index j = i + 1; j < m; ++j)
      if (s[j] > s[best]) best = j;
    if (best != i) {
      std::swap(s[i], s[best]);
      B.col(i).swap(B.col(best));
      V.col(i).swap(V.col(best));
    }
  }
}

// The part of v orthogonal to the first k columns of W (orthonormal), twice (for orthogonality to rounding).
void project_out(const MatrixXd& W, Eigen::Index k, Eigen::Ref<VectorXd> v) {
  if (k == 0) return;
  for (int pass = 0; pass < 2; ++pass) v.noalias() -= W.leftCols(k) * (W.leftCols(k).transpose() * v);
}

}  // namespace

// The point of a held set as the minimum-norm choice: the held rows A y = b (their bounds) by A^+ b, then the
// least-squares step on the rest in null(A), minimum norm; true if its KKT conditions hold (every row within
// rounding, stationarity, every held row's multiplier of the right sign). The active set below ends with this
// point of its final held set when it is certified (it is the same point up to null(A) and null(M), and the
// one the level QP's tolerance would also leave), its own otherwise.
bool Cascade::held_set_point(const MatrixXd& M, const VectorXd& e, const Rows& rows,
                             const std::vector<signed char>& held, VectorXd& y) const {
  const int d = static_cast<int>(M.cols());
  const int m = static_cast<int>(rows.G.rows());
  const double tol = opt.feasibility_tol;
  int k = 0;
  for (int i = 0; i < m; ++i) k += held[i] != 0;
  if (k == 0 || k > d) return false;
  MatrixXd A(k, d);
  VectorXd b(k);
  std::vector<int> idx(k);
  for (int i = 0, j = 0; i < m; ++i)
    if (held[i]) {
      A.row(j) = rows.G.row(i);
      b[j] = held[i] > 0 ? rows.hi[i] : rows.lo[i];
      idx[j++] = i;
    }
  MatrixXd UA, VA;
  VectorXd sA;
  full_svd(A, UA, sA, VA);
  const int rA = rank(sA);
  if (rA == 0) return false;
  const VectorXd yp = VA.leftCols(rA) * ((UA.leftCols(rA).transpose() * b).array() / sA.head(rA).array()).matrix();
  if (((A * yp - b).cwiseAbs().array() > tol).any()) return false;  // held rows that contradict each other
  y = yp;
  if (rA < d) {
    const MatrixXd Z = VA.rightCols(d - rA);
    const MatrixXd MZ = M * Z;
    MatrixXd U, V;
    VectorXd sv;
    full_svd(MZ, U, sv, V);
    const int r = rank(sv);
    if (r > 0) {
      const VectorXd res = e - M * yp;
      y += Z * (V.leftCols(r) * ((U.leftCols(r).transpose() * res).array() / sv.head(r).array()).matrix());
    }
  }
  const VectorXd g = M.transpose() * (M * y - e);
  const VectorXd lam = -(UA.leftCols(rA) * ((VA.leftCols(rA).transpose() * g).array() / sA.head(rA).array()).matrix());
  const double gscale = 1.0 + g.cwiseAbs().maxCoeff() + e.cwiseAbs().maxCoeff();
  if ((g + A.transpose() * lam).cwiseAbs().maxCoeff() > 1e-9 * gscale) return false;
  const double lam_tol = 1e-10 * (1.0 + lam.cwiseAbs().maxCoeff());
  for (int j = 0; j < k; ++j) {
    const double signed_lam = held[idx[j]] > 0 ? lam[j] : -lam[j];  // >= 0 at an optimum
    if (signed_lam < -lam_tol) return false;
  }
  const VectorXd v = rows.G * y;
  for (int i = 0; i < m; ++i)
    if (v[i] - rows.hi[i] - kRound > 0.0 || rows.lo[i] - kRound - v[i] > 0.0) return false;
  return true;
}

// The closed form with binding rows held: min ||M y - e||^2 over lo <= G y <= hi, by a primal active set from
// y = 0 (feasible: the current point meets every row above): each step goes to the minimiser on the rows held so
// far, shortened at the first row it would cross (which is then held at that bound); at a minimiser a held row
// whose multiplier has the wrong sign is released. Accepted only when its KKT conditions hold: every row within
// rounding of its bounds, stationarity M^T (M y - e) + A^T lambda = 0 on the held rows A, and every multiplier
// of the right sign. Returns false (the caller solves the QP) when that does not happen within the iterations.
// The factorisations are one-sided Jacobi SVDs (jacobi_columns): y and lambda are unique, whatever the basis.
bool Cascade::held_rows_step(const MatrixXd& M, const VectorXd& e, const Rows& rows, VectorXd& y) const {
  const int d = static_cast<int>(M.cols());
  const int m = static_cast<int>(rows.G.rows());
  // our choice: 4 + 2 m steps (every row held once and released once, and a margin); the paper's stacks need
  // at most 8 and a QP is cheaper than many more
  const int max_steps = 4 + 2 * m;
  std::vector<signed char> held(m, 0);  // +1 held at hi, -1 held at lo
  std::vector<int> order;                // the held rows, in the order they were taken
  y = VectorXd::Zero(d);
  MatrixXd AT, VA, B, V, Q;
  VectorXd sA, s;
  bool at_min = false;
  for (int step = 0; step < max_steps; ++step) {
    const int k = static_cast<int>(order.size());
    AT.resize(d, k);
    for (int j = 0; j < k; ++j) AT.col(j) = rows.G.row(order[j]).transpose();
    Q = AT;
    jacobi_columns(Q, VA, sA);  // A^T = Q diag(sA) VA^T after normalising Q's columns
    if (rank(sA) < k) return false;  // held rows that depend on each other
    for (int j = 0; j < k; ++j) {
      Eigen::Ref<VectorXd> q = Q.col(j);
      q /= sA[j];
      project_out(Q, j, q);
      q /= q.norm();
    }
    if (!at_min) {
      // p = (M P)^+ (e - M y), P the projector on null(A): the minimiser on y + null(A), minimum norm
      B = M.transpose();
      for (Eigen::Index j = 0; j < B.cols(); ++j) project_out(Q, k, B.col(j));
      jacobi_columns(B, V, s);
      const int r = rank(s);
      const VectorXd res = e - M * y;
      VectorXd p = VectorXd::Zero(d);
      for (int j = 0; j < r; ++j) p.noalias() += B.col(j) * (V.col(j).dot(res) / (s[j] * s[j]));
      const VectorXd v = rows.G * y, dv = rows.G * p;
      double alpha = 1.0;
      int block = -1;
      signed char side = 0;
      for (int i = 0; i < m; ++i) {
        if (held[i]) continue;
        double a = 2.0;
        if (dv[i] > 0.0 && v[i] + dv[i] > rows.hi[i]) a = (rows.hi[i] - v[i]) / dv[i];
        else if (dv[i] < 0.0 && v[i] + dv[i] < rows.lo[i]) a = (rows.lo[i] - v[i]) / dv[i];
        else continue;
        a = std::max(a, 0.0);
        if (a < alpha) {
          alpha = a;
          block = i;
          side = dv[i] > 0.0 ? 1 : -1;
        }
      }
      y.noalias() += alpha * p;
      if (block >= 0) {
        held[block] = side;
        order.push_back(block);
        continue;
      }
      at_min = true;
    }
    // multipliers of the held rows: M^T (M y - e) + A^T lambda = 0
    const VectorXd g = M.transpose() * (M * y - e);
    VectorXd lam = VectorXd::Zero(k);
    if (k > 0) lam = -(VA * ((Q.transpose() * g).array() / sA.array()).matrix());
    const double gscale = 1.0 + g.cwiseAbs().maxCoeff() + e.cwiseAbs().maxCoeff();
    if (k > 0 && (g + AT * lam).cwiseAbs().maxCoeff() > 1e-9 * gscale) return false;
    const double lam_tol = 1e-10 * (1.0 + (k > 0 ? lam.cwiseAbs().maxCoeff() : 0.0));
    int worst = -1;
    double worst_val = -lam_tol;
    for (int j = 0; j < k; ++j) {
      const double signed_lam = held[order[j]] > 0 ? lam[j] : -lam[j];  // >= 0 at an optimum
      if (signed_lam < worst_val) {
        worst_val = signed_lam;
        worst = j;
      }
    }
    if (worst < 0) {
      // signs right: the held set's own point if certified (its held rows sit at their bounds to rounding, where
      // long steps leave y's a little off), else y if every row holds to rounding
      VectorXd yh;
      if (k > 0 && held_set_point(M, e, rows, held, yh)) {
        y = yh;
        return true;
      }
      const VectorXd v = rows.G * y;
      for (int i = 0; i < m; ++i)
        if (v[i] > rows.hi[i] + kRound || v[i] < rows.lo[i] - kRound) return false;
      return true;
    }
    held[order[worst]] = 0;
    order.erase(order.begin() + worst);
    at_min = false;
  }
  return false;
}

bool Cascade::held_rows_level(const CascadeState& st, const LevelRows& level, const Svd& dec, VectorXd& zc) const {
  if (level.has_ineq()) return false;  // own inequality rows (slacks): the QP
  Rows rows;
  if (!reduced_rows(st, rows)) return false;
  const int d = st.free_dim();
  MatrixXd M = st.full ? level.JE : MatrixXd(level.JE * st.N);
  VectorXd e = level.bE - level.JE * st.z;
  if (opt.damping != 0.0) {  // damping ||z + N y||^2 as extra least-squares rows
    const double sl = std::sqrt(opt.damping);
    MatrixXd Ma(M.rows() + d, d);
    Ma.topRows(M.rows()) = M;
    Ma.bottomRows(d) = sl * MatrixXd::Identity(d, d);
    VectorXd ea(e.size() + d);
    ea.head(e.size()) = e;
    ea.tail(d) = -sl * (st.full ? st.z : VectorXd(st.N.transpose() * st.z));
    M.swap(Ma);
    e.swap(ea);
  }
  (void)dec;
  VectorXd y;
  if (!held_rows_step(M, e, rows, y)) return false;
  zc = st.full ? VectorXd(st.z + y) : VectorXd(st.z + st.N * y);
  clip(zc);
  return certify_all(st, zc);
}

int Cascade::verdict(const LevelQP& qp, const VectorXd& x, int status) const {
  if (!std::isfinite(x.squaredNorm())) return -1;
  const QPInfo in = qp.info();
  if (status == status_solved()) return (in.iterations > 0 || qp.complementary()) ? LEVEL_SOLVED : -1;
  if (status == status_max_iter() && opt.accept_tol > 0.0) {
    const double tol = opt.accept_tol;
    const bool gap_ok = std::abs(in.duality_gap) <= std::sqrt(tol) * (1.0 + std::abs(in.objective));
    if (in.primal_residual <= tol && in.dual_residual <= tol && gap_ok) return LEVEL_INACCURATE;
  }
  return -1;
}

namespace {
struct QPFailed {};  // unwinds a cascade whose QP failed (the state carries the details)
}  // namespace

template <class Fill>
VectorXd Cascade::run(const Key& key, int d, int s, int nc, const Fill& fill, CascadeState& st, int index,
                      int& status_out, long& iters) {
  auto it = ws_.find(key);
  LevelQP* ws = it == ws_.end() ? nullptr : it->second.get();
  const bool warm = ws != nullptr && ws->d == d && ws->s == s && ws->nc == nc;
  const int bcl_modes[3] = {-1, 1, 0};  // -1: the kept (warm) workspace
  const int first = warm ? 0 : 1;
  iters = 0;
  std::unique_ptr<LevelQP> spare_ws;
  VectorXd spare_x;
  bool have_spare = false;
  std::unique_ptr<LevelQP> fresh;
  int status = 0;
  for (int a = first; a < 3; ++a) {
    if (bcl_modes[a] >= 0) {
      fresh = std::make_unique<LevelQP>(d, s, nc, opt.eps_abs, opt.max_iter, bcl_modes[a] == 1);
      ++workspaces_built;
      ws = fresh.get();
    }
    fill(*ws);
    ws->run();
    const QPInfo in = ws->info();
    status = in.status;
    VectorXd x = ws->x();
    ++st.qp_count;
    st.total_iterations += in.iterations;
    iters += in.iterations;
    const int v = verdict(*ws, x, status);
    if (v == LEVEL_SOLVED) {
      if (fresh) ws_[key] = std::move(fresh);
      status_out = LEVEL_SOLVED;
      return x;
    }
    if (v == LEVEL_INACCURATE && !have_spare) {
      have_spare = true;
      spare_x = x;
      if (fresh) spare_ws = std::move(fresh);  // else: the kept workspace is the spare
    }
  }
  if (have_spare) {
    if (spare_ws) ws_[key] = std::move(spare_ws);
    status_out = LEVEL_INACCURATE;
    return spare_x;
  }
  const QPInfo in = ws->info();
  Failure& f = st.failure;
  f.failed = true;
  f.index = index;
  f.branch = key.first;
  f.status = status;
  f.iterations = iters;
  f.attempts = 3 - first;
  f.primal_residual = in.primal_residual;
  f.dual_residual = in.dual_residual;
  ws_.erase(key);
  throw QPFailed{};
}

VectorXd Cascade::level_qp(CascadeState& st, const LevelRows& level, const Key& key, const Svd* dec, int& status,
                           long& iters) {
  const VectorXd& z = st.z;
  const int d = st.free_dim();
  const int s = static_cast<int>(level.JI.rows());
  Rows rows;
  const bool have_rows = reduced_rows(st, rows);
  const int m = have_rows ? static_cast<int>(rows.G.rows()) : 0;
  MatrixXd Hy;
  VectorXd gy;
  const bool have_h = dec != nullptr && dec->rank > 0;
  if (have_h) {
    const int r = dec->rank;
    const MatrixXd Vr = dec->V.leftCols(r) * dec->s.head(r).asDiagonal();  // M^T M = Vr Vr^T
    Hy.noalias() = Vr * Vr.transpose();
    const VectorXd e = level.bE - level.JE * z;
    gy.noalias() = -(Vr * (dec->U.leftCols(r).transpose() * e));
  }
  MatrixXd JN;
  if (s > 0) {
    if (st.full) {
      JN = level.JI;
    } else {
      JN.noalias() = level.JI * st.N;
      for (int i = 0; i < s; ++i)
        if (JN.row(i).squaredNorm() <= kDeadRow * level.JI.row(i).squaredNorm()) JN.row(i).setZero();
    }
  }
  const double lam = opt.damping;
  VectorXd Ntz;
  if (lam != 0.0) Ntz = st.full ? z : VectorXd(st.N.transpose() * z);
  VectorXd vI;
  if (s > 0) vI = level.JI * z;
  auto fill = [&](LevelQP& ws) {
    if (have_h) {
      ws.H.topLeftCorner(d, d) = Hy;
      ws.g.head(d) = gy;
    } else {
      ws.H.topLeftCorner(d, d).setZero();
      ws.g.head(d).setZero();
    }
    if (lam != 0.0) {
      for (int i = 0; i < d; ++i) ws.H(i, i) += lam;
      ws.g.head(d) += lam * Ntz;
    }
    if (have_rows) {
      ws.C.topLeftCorner(m, d) = rows.G;
      ws.l.head(m) = rows.lo;
      ws.u.head(m) = rows.hi;
    }
    if (s > 0) {
      ws.C.block(m, 0, s, d) = JN;
      ws.l.segment(m, s) = level.lI - vI;
      ws.u.segment(m, s) = level.uI - vI;
    }
  };
  const VectorXd x = run(key, d, s, m + s, fill, st, st.depth - 1, status, iters);
  VectorXd out = st.full ? VectorXd(z + x.head(d)) : VectorXd(z + st.N * x.head(d));
  clip(out);
  return out;
}

VectorXd Cascade::final_qp(CascadeState& st, const std::string& branch) {
  const VectorXd& z = st.z;
  const int d = st.free_dim();
  Rows rows;
  const bool have_rows = reduced_rows(st, rows);
  const int m = have_rows ? static_cast<int>(rows.G.rows()) : 0;
  const VectorXd g = st.full ? z : VectorXd(st.N.transpose() * z);
  auto fill = [&](LevelQP& ws) {
    for (int i = 0; i < d; ++i) ws.H(i, i) = 1.0;
    ws.g = g;
    if (have_rows) {
      ws.C = rows.G;
      ws.l = rows.lo;
      ws.u = rows.hi;
    }
  };
  int status = 0;
  long iters = 0;
  const VectorXd x = run(Key(branch, -1), d, 0, m, fill, st, -1, status, iters);
  return st.full ? VectorXd(z + x) : VectorXd(z + st.N * x);
}

// The chain of equality relaxations ending in the minimum-norm point, undamped, without a full SVD per level:
// the frozen directions are kept as orthonormal columns W (the complement of N); a level's rows projected on
// the free space, P J^T = J^T - W W^T J^T (twice, for orthogonality), get a one-sided Jacobi SVD. Its singular
// values are those of J N (the SVD path's) to rounding, so the rank decisions are the same; the step is the same
// minimum-norm least-squares step and the end point the same minimum-norm point, to rounding. The new frozen
// directions are orthogonalised against W once more. What stays free is left as W (st.W, basis_pending): a
// minimum-norm advance's state hands no basis to a QP, and one is built from W if the state is advanced again.
// A chain that fails hands nothing to the level pass (which factors its levels itself, as the SVD path's cache
// would have).
void Cascade::chain_fast(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count, VectorXd& z,
                         MatrixXd& W) const {
  z = st.z;
  Eigen::Index k = 0;
  W.resize(n, n);
  if (!st.full) {
    const MatrixXd F = complement(st.N);
    k = F.cols();
    W.leftCols(k) = F;
  }
  MatrixXd B, V;
  VectorXd s;
  for (size_t lv = 0; lv < count; ++lv) {
    const LevelRows& lev = levels[lv];
    if (!lev.has_eq() || k == n) continue;
    B = lev.JE.transpose();
    for (Eigen::Index j = 0; j < B.cols(); ++j) project_out(W, k, B.col(j));
    jacobi_columns(B, V, s);
    const int r = rank(s);
    if (r == 0) continue;
    const VectorXd e = lev.bE - lev.JE * z;
    for (int j = 0; j < r; ++j) {
      // left singular vector u_j = B v_j / s_j: the step's component along it is (v_j . e) / s_j
      VectorXd u = B.col(j) / s[j];
      z.noalias() += u * (V.col(j).dot(e) / s[j]);
      if (k < n) {
        project_out(W, k, u);
        W.col(k++) = u / u.norm();
      }
    }
  }
  W.conservativeResize(n, k);
  z = W * (W.transpose() * z);  // the minimum-norm point of z + span(N): its frozen part
}

bool Cascade::chain(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count, bool minimum_norm,
                    std::vector<Svd>& cache, CascadeState& out) const {
  VectorXd z = st.z;
  bool full = st.full;
  MatrixXd N = st.N;
  const bool fast = minimum_norm && opt.damping == 0.0;
  MatrixXd W;
  if (fast) {
    chain_fast(st, levels, count, z, W);
    full = W.cols() == 0;
  } else {
    cache.assign(count, Svd());
  }
  for (size_t k = 0; k < count && !fast; ++k) {
    const LevelRows& lev = levels[k];
    if (lev.has_eq() && (full || N.cols() > 0)) {
      Svd& e = cache[k];
      e.valid = true;
      full_svd(full ? lev.JE : MatrixXd(lev.JE * N), e.U, e.s, e.V);
      e.rank = rank(e.s);
      e.NV = full ? e.V : MatrixXd(N * e.V);
      z += ls_increment(e.U, e.s, e.NV, e.rank, lev.bE - lev.JE * z, z, opt.damping);
      if (e.rank > 0) {
        N = e.NV.rightCols(e.NV.cols() - e.rank);
        full = false;
      }
    }
  }
  if (minimum_norm && !fast) {
    if (full)
      z.setZero();
    else if (N.cols() > 0)
      z -= N * (N.transpose() * z);
  }
  if (!certify_all(st, z)) return false;
  const double tol = opt.feasibility_tol;
  for (size_t k = 0; k < count; ++k) {
    const LevelRows& lev = levels[k];
    if (!lev.has_ineq()) continue;
    const VectorXd v = lev.JI * z;
    for (Eigen::Index i = 0; i < v.size(); ++i)
      if (v[i] < lev.lI[i] - tol || v[i] > lev.uI[i] + tol) return false;
  }
  out = st;
  if (minimum_norm) clip(z);
  out.z = z;
  out.full = full;
  if (fast && !full) {
    out.W.swap(W);
    out.N.resize(0, 0);
    out.basis_pending = true;
  } else {
    out.N = N;
  }
  out.depth += static_cast<int>(count);
  for (size_t k = 0; k < count; ++k) {
    const LevelRows& lev = levels[k];
    out.methods.push_back(lev.m ? METHOD_CLOSED_FORM : METHOD_EMPTY);
    out.statuses.push_back(LEVEL_SOLVED);
    out.iters.push_back(0);
  }
  for (size_t k = 0; k < count; ++k)
    if (levels[k].has_ineq())
      append_rows(out, levels[k].JI, VectorXd(levels[k].lI.array() - tol), VectorXd(levels[k].uI.array() + tol));
  return true;
}

void Cascade::push(CascadeState& st, const LevelRows& level, const std::string& branch, const Svd* entry) {
  const Key key(branch, st.depth);
  st.depth += 1;
  if (level.m == 0) {
    st.methods.push_back(METHOD_EMPTY);
    st.statuses.push_back(LEVEL_SOLVED);
    st.iters.push_back(0);
    return;
  }
  const bool free = st.full || st.N.cols() > 0;
  int rk = 0;
  MatrixXd N_out;
  Svd local;
  const Svd* dec = nullptr;
  VectorXd zc = st.z;
  bool moved = false;
  if (level.has_eq() && free) {
    if (entry != nullptr && entry->valid) {
      dec = entry;
    } else {
      full_svd(st.full ? level.JE : MatrixXd(level.JE * st.N), local.U, local.s, local.V);
      local.rank = rank(local.s);
      local.NV = st.full ? local.V : MatrixXd(st.N * local.V);
      local.valid = true;
      dec = &local;
    }
    rk = dec->rank;
    N_out = dec->NV.rightCols(dec->NV.cols() - rk);
    if (opt.closed_form) {
      zc = st.z + ls_increment(dec->U, dec->s, dec->NV, rk, level.bE - level.JE * st.z, st.z, opt.damping);
      moved = true;
    }
  }
  const double tol = opt.feasibility_tol;
  if (!free || (opt.closed_form && certify(st, zc, level, moved))) {
    // certified closed-form step (or nothing left free: the level only reads its residual)
    st.z = zc;
    st.methods.push_back(METHOD_CLOSED_FORM);
    st.statuses.push_back(LEVEL_SOLVED);
    st.iters.push_back(0);
    if (level.has_ineq()) {
      const VectorXd w = slack(level.JI * zc, level.lI, level.uI);
      append_rows(st, level.JI, VectorXd((level.lI + w).array() - tol), VectorXd((level.uI + w).array() + tol));
    }
  } else if (opt.closed_form && dec != nullptr && held_rows_level(st, level, *dec, zc)) {
    // closed form with the binding rows above held (the level has equality rows only)
    st.z = zc;
    st.methods.push_back(METHOD_CLOSED_FORM);
    st.statuses.push_back(LEVEL_SOLVED);
    st.iters.push_back(0);
    ++held_;
  } else {
    int status = 0;
    long iters = 0;
    VectorXd zq = level_qp(st, level, key, dec, status, iters);
    st.z = zq;
    st.methods.push_back(METHOD_QP);
    st.statuses.push_back(status);
    st.iters.push_back(iters);
    if (level.has_ineq()) {
      const VectorXd w = slack(level.JI * zq, level.lI, level.uI);
      const Eigen::Index s = w.size();
      std::vector<char> keep(s), viol(s);
      int nviol = 0;
      for (Eigen::Index i = 0; i < s; ++i) {
        viol[i] = std::abs(w[i]) > opt.violation_tol;
        keep[i] = !viol[i];
        nviol += viol[i] ? 1 : 0;
      }
      const VectorXd lo = (level.lI + w).array() - tol, hi = (level.uI + w).array() + tol;
      if (nviol == 0) {
        append_rows(st, level.JI, lo, hi);
      } else if (nviol < s) {
        append_rows(st, select_rows(level.JI, keep), select(lo, keep), select(hi, keep));
      }
      if (nviol > 0) {
        // A violated row sits at bound + w* at every optimal point: freeze its direction
        MatrixXd R(level.JE.rows() + nviol, n);
        R.topRows(level.JE.rows()) = level.JE;
        R.bottomRows(nviol) = select_rows(level.JI, viol);
        MatrixXd U, V;
        VectorXd sv;
        full_svd(st.full ? R : MatrixXd(R * st.N), U, sv, V);
        rk = rank(sv);
        const MatrixXd NV = st.full ? V : MatrixXd(st.N * V);
        N_out = NV.rightCols(NV.cols() - rk);
      }
    }
  }
  if (rk > 0) {
    st.N.swap(N_out);
    st.full = false;
  }
}

void Cascade::finish(CascadeState& st, const std::string& branch) {
  VectorXd z;
  if (!st.full && st.N.cols() == 0) {
    z = st.z;  // nothing left free
  } else {
    const VectorXd zc = st.full ? VectorXd(VectorXd::Zero(n)) : VectorXd(st.z - st.N * (st.N.transpose() * st.z));
    if (opt.closed_form && certify_all(st, zc)) {
      z = zc;
    } else {
      z = final_qp(st, branch);
    }
  }
  clip(z);
  st.z = z;
}

namespace {

// ||w|| of a level at z: the equality rows' residual and the inequality rows' slack.
double residual_norm(const LevelRows& lev, const VectorXd& z) {
  double sq = 0.0;
  if (lev.has_eq()) sq += (lev.JE * z - lev.bE).squaredNorm();
  if (lev.has_ineq()) sq += slack(lev.JI * z, lev.lI, lev.uI).squaredNorm();
  return std::sqrt(sq);
}

}  // namespace

void CascadeState::resolve_basis() {
  if (!basis_pending) return;
  N = complement(W);
  W.resize(0, 0);
  basis_pending = false;
}

CascadeState Cascade::advance(const CascadeState& st_in, const std::vector<LevelRows>& levels, size_t count,
                              const std::string& branch, bool minimum_norm) {
  CascadeState resolved;
  if (st_in.basis_pending) {
    resolved = st_in;
    resolved.resolve_basis();
  }
  const CascadeState& st = st_in.basis_pending ? resolved : st_in;
  CascadeState out = advance_levels(st, levels, count, branch, minimum_norm);
  out.top_residual = count > 0 && !out.failure.failed ? residual_norm(levels[0], out.z) : -1.0;
  return out;
}

CascadeState Cascade::advance_levels(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count,
                                     const std::string& branch, bool minimum_norm) {
  std::vector<Svd> cache;
  const Key ck(branch, st.depth);
  auto it = chain_failed_.find(ck);
  const bool skip = it != chain_failed_.end() && it->second;
  bool have_cache = false;
  if (opt.closed_form && !skip) {
    CascadeState out;
    if (chain(st, levels, count, minimum_norm, cache, out)) return out;
    have_cache = !cache.empty();
  }
  CascadeState nw = st;
  const long qps = nw.qp_count;
  held_ = 0;
  try {
    // the chain's SVDs hold while the level pass keeps the chain's free subspace
    bool on_chain = have_cache;
    for (size_t k = 0; k < count; ++k) {
      const Svd* entry = on_chain ? &cache[k] : nullptr;
      const Eigen::Index cols_before = nw.full ? -1 : nw.N.cols();
      push(nw, levels[k], branch, entry);
      if (on_chain) {
        // the chain moved N only through its SVD; a frozen violated row (a QP level) moves it elsewhere
        const Svd& e = cache[k];
        const Eigen::Index expect = e.valid && e.rank > 0 ? e.NV.cols() - e.rank : cols_before;
        const Eigen::Index now = nw.full ? -1 : nw.N.cols();
        if (now != expect || (nw.methods.back() == METHOD_QP && levels[k].has_ineq())) on_chain = false;
      }
    }
    if (minimum_norm) finish(nw, branch);
  } catch (const QPFailed&) {
    return nw;
  }
  // While inequality rows bind, the whole-chain attempt fails every step: skip it until a level-by-level
  // pass gets through without a QP again (each level is still certified). Our choice: a pass that needed held
  // rows only does not skip the next attempt: rows crossed by a level's own step often do not bind at the
  // answer (the chain then certifies it at a quarter of the pass's cost), and a failed attempt costs ~2 us.
  chain_failed_[ck] = nw.qp_count > qps;
  held_rows_accepted += held_;
  return nw;
}

}  // namespace uvms_wbc
