// Small dense linear algebra the cascade is built from: row and entry selection by a mask, appending rows,
// the full SVD (LAPACK's dgesdd when the bindings hand it over, else Eigen's JacobiSVD), the least-squares
// increment in a free subspace, the orthonormal complement of a set of columns, the one-sided Jacobi column
// factorisation and the projection out of a set of orthonormal columns. Eigen only; no cascade state here.
#pragma once

#include <Eigen/Core>

#include <vector>

namespace uvms_wbc {

/// LAPACK's dgesdd (Fortran calling convention). The bindings take it from SciPy (scipy.linalg.cython_lapack),
/// the routine the Python oracle's svd (tests/_python_null_space.py) calls through scipy.linalg.lapack; without
/// it full_svd falls back to Eigen's JacobiSVD.
using DgesddFn = void (*)(char* jobz, int* m, int* n, double* a, int* lda, double* s, double* u, int* ldu,
                          double* vt, int* ldvt, double* work, int* lwork, int* iwork, int* info);
void set_dgesdd(DgesddFn fn);
bool has_dgesdd();

/// Rows of M where mask is nonzero, in order.
Eigen::MatrixXd select_rows(const Eigen::MatrixXd& M, const std::vector<char>& mask);
/// Entries of v where mask is nonzero, in order.
Eigen::VectorXd select(const Eigen::VectorXd& v, const std::vector<char>& mask);
/// A's rows followed by B's (A empty: A = B, whatever its column count).
void append(Eigen::MatrixXd& A, const Eigen::MatrixXd& B);
/// a's entries followed by b's.
void append(Eigen::VectorXd& a, const Eigen::VectorXd& b);

/// A level's slack w = v - clip(v, lo, hi), in the rows' units.
Eigen::VectorXd slack(const Eigen::VectorXd& v, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi);

/// Full SVD of M (r x d) into U (r x r), s (min(r, d), descending), V (d x d; V, not V^T).
void full_svd(const Eigen::MatrixXd& M, Eigen::MatrixXd& U, Eigen::VectorXd& s, Eigen::MatrixXd& V);

/// Increment N y minimising ||M y - e||^2 + lam ||z + N y||^2, from the SVD M = U diag(s) V^T (NV = N V,
/// n x d; rank: the singular values that count). Mirrors ls_increment of tests/_python_null_space.py.
Eigen::VectorXd ls_increment(const Eigen::MatrixXd& U, const Eigen::VectorXd& s, const Eigen::MatrixXd& NV,
                             int rank, const Eigen::VectorXd& e, const Eigen::VectorXd& z, double lam);

/// An orthonormal basis (n x (n - k)) of the complement of the k orthonormal columns of W (n x k).
Eigen::MatrixXd complement(const Eigen::MatrixXd& W);

/// One-sided Jacobi SVD of B (n x m): on return B holds U diag(s) (columns sorted by s, descending), V the
/// rotations (m x m), so that B_in V = U diag(s).
void jacobi_columns(Eigen::MatrixXd& B, Eigen::MatrixXd& V, Eigen::VectorXd& s);

/// v minus its part along the first k columns of W (orthonormal), twice (for orthogonality to rounding).
void project_out(const Eigen::MatrixXd& W, Eigen::Index k, Eigen::Ref<Eigen::VectorXd> v);

}  // namespace uvms_wbc
