// Python bindings of the compiled core (module uvms_wbc._core).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "cascade.hpp"
#include "error_translator.hpp"
#include "level_qp.hpp"
#include "level_residual.hpp"
#include "qp_pool.hpp"
#include "linalg.hpp"

namespace nb = nanobind;
using uvms_wbc::LevelQP;

namespace {

using Array2 = nb::ndarray<nb::numpy, double, nb::ndim<2>>;
using Array1 = nb::ndarray<nb::numpy, double, nb::ndim<1>>;

// A writable numpy view on a row-major buffer that LevelQP owns (it keeps the LevelQP alive).
Array2 view(uvms_wbc::RowMatrix& m) {
  size_t shape[2] = {static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())};
  return Array2(m.data(), 2, shape, nb::handle());
}

Array1 view(Eigen::VectorXd& v) {
  size_t shape[1] = {static_cast<size_t>(v.size())};
  return Array1(v.data(), 1, shape, nb::handle());
}


// A fresh float64 numpy array holding v: numpy.empty and one copy (nanobind's Eigen caster exports through
// numpy.asarray and a capsule, ~10x the cost for a vector of 12; the log is read once per solve).
nb::object to_numpy(const Eigen::VectorXd& v) {
  static nb::object empty = nb::module_::import_("numpy").attr("empty");
  nb::object a = empty(static_cast<size_t>(v.size()));
  Py_buffer view;
  if (PyObject_GetBuffer(a.ptr(), &view, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) != 0) throw nb::python_error();
  if (v.size() > 0) std::memcpy(view.buf, v.data(), sizeof(double) * static_cast<size_t>(v.size()));
  PyBuffer_Release(&view);
  return a;
}

// The method tags of uvms_wbc.solvers.diagnostics.
const char* method_name(int c) {
  switch (c) {
    case uvms_wbc::METHOD_CLOSED_FORM:
      return "closed-form";
    case uvms_wbc::METHOD_QP:
      return "qp";
    default:
      return "empty";
  }
}

// A C-contiguous float64 buffer of a given rank (the buffer protocol: cheaper per call than a DLPack import).
struct DoubleBuffer {
  Py_buffer view{};
  bool held = false;
  DoubleBuffer() = default;
  DoubleBuffer(const DoubleBuffer&) = delete;
  DoubleBuffer& operator=(const DoubleBuffer&) = delete;
  ~DoubleBuffer() {
    if (held) PyBuffer_Release(&view);
  }
  bool get(PyObject* obj, int ndim) {
    if (PyObject_GetBuffer(obj, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
      PyErr_Clear();
      return false;
    }
    held = true;
    const char* f = view.format;
    const bool is_double = f != nullptr && view.itemsize == 8 &&
                           (std::strcmp(f, "d") == 0 || std::strcmp(f, "<d") == 0 || std::strcmp(f, "=d") == 0 ||
                            std::strcmp(f, "@d") == 0);
    return is_double && view.ndim == ndim;
  }
  const double* data() const { return static_cast<const double*>(view.buf); }
  Py_ssize_t shape(int i) const { return view.shape[i]; }
};

// The package's ShapeError (set_error_types): a cascade state of another solver's n is refused with it.
PyObject* g_shape_error = nullptr;

// Are J (m x n), lower and upper (m) C-contiguous float64 arrays (numpy.ndarray exactly) with J finite, no NaN in
// the bounds, lower <= upper and no lower = +inf nor upper = -inf? Level's checked constructor: one pass here; on
// false it takes its slow path, which names what is wrong.
PyObject* g_ndarray_type = nullptr;

bool level_arrays_ok(PyObject* oJ, PyObject* olo, PyObject* ohi) {
  if (g_ndarray_type != nullptr) {
    const PyTypeObject* t = reinterpret_cast<PyTypeObject*>(g_ndarray_type);
    if (Py_TYPE(oJ) != t || Py_TYPE(olo) != t || Py_TYPE(ohi) != t) return false;
  }
  DoubleBuffer J, lo, hi;
  if (!J.get(oJ, 2) || !lo.get(olo, 1) || !hi.get(ohi, 1)) return false;
  const Py_ssize_t m = J.shape(0), n = J.shape(1);
  if (lo.shape(0) != m || hi.shape(0) != m) return false;
  const double* pJ = J.data();
  double acc = 0.0;  // inf or NaN anywhere in J, or entries whose squares overflow (the solvers square J)
  for (Py_ssize_t k = 0; k < m * n; ++k) acc += pJ[k] * pJ[k];
  if (!std::isfinite(acc)) return false;
  const double *pl = lo.data(), *ph = hi.data();
  const double inf = std::numeric_limits<double>::infinity();
  for (Py_ssize_t i = 0; i < m; ++i)
    if (!(pl[i] <= ph[i]) || pl[i] == inf || ph[i] == -inf) return false;  // also false on a NaN
  return true;
}

// The Python Level class (set_level_type): every entry of a stack must be one (nullptr: not set, any object with
// J, lower, upper is read). Checked here so that the wrapper needs no per-call Python loop over the levels.
PyObject* g_level_type = nullptr;

// Copy each Level's J, lower, upper (float64, C-contiguous) into the cascade's own level buffers.
void load_levels(uvms_wbc::Cascade& c, const nb::sequence& levels) {
  const size_t k = nb::len(levels);
  if (c.buffers.size() < k) c.buffers.resize(k);
  static const nb::str sJ("J"), slo("lower"), shi("upper");
  for (size_t i = 0; i < k; ++i) {
    nb::handle lev = levels[i];
    if (g_level_type != nullptr && Py_TYPE(lev.ptr()) != reinterpret_cast<PyTypeObject*>(g_level_type)) {
      const int is = PyObject_IsInstance(lev.ptr(), g_level_type);
      if (is < 0) throw nb::python_error();
      if (is == 0) throw uvms_wbc::ShapeError("cascade: stack entry " + std::to_string(i) + " is not a Level");
    }
    // getattr with a default: an entry without the attributes (not a Level) must raise the ShapeError below;
    // a failed lev.attr() throws nb::python_error, which ended the interpreter (std::terminate) here
    nb::object oJ = nb::getattr(lev, sJ, nb::none()), olo = nb::getattr(lev, slo, nb::none()),
               ohi = nb::getattr(lev, shi, nb::none());
    DoubleBuffer J, lo, hi;
    if (!J.get(oJ.ptr(), 2) || !lo.get(olo.ptr(), 1) || !hi.get(ohi.ptr(), 1))
      throw uvms_wbc::ShapeError("cascade: level " + std::to_string(i) +
                                 "'s J, lower, upper must be C-contiguous float64 arrays");
    const Py_ssize_t m = J.shape(0);
    if (J.shape(1) != c.n || lo.shape(0) != m || hi.shape(0) != m)
      throw uvms_wbc::ShapeError("cascade: level " + std::to_string(i) +
                                 "'s J must have n columns and its bounds one entry per row");
    c.buffers[i].assign(J.data(), lo.data(), hi.data(), static_cast<int>(m), c.n);
  }
}

}  // namespace

NB_MODULE(_core, m) {
  uvms_wbc::register_error_translator();
  m.doc() = "uvms_wbc's compiled core: ProxSuite dense QPs kept and warm-started across calls.";
  m.def(
      "set_level_type",
      [](nb::handle type) {
        if (!PyType_Check(type.ptr())) throw nb::type_error("set_level_type: expected a class");
        Py_XDECREF(g_level_type);
        Py_INCREF(type.ptr());
        g_level_type = type.ptr();
      },
      nb::arg("level_type"), "The class every entry of a stack given to Cascade.advance must be an instance of.");
  m.def(
      "set_error_types",
      [](nb::handle shape_error) {
        if (!PyType_Check(shape_error.ptr())) throw nb::type_error("set_error_types: expected a class");
        Py_XDECREF(g_shape_error);
        Py_INCREF(shape_error.ptr());
        g_shape_error = shape_error.ptr();
      },
      nb::arg("shape_error"), "The exception class a cascade state of another solver's n is refused with.");
  {
    nb::object nd = nb::module_::import_("numpy").attr("ndarray");
    g_ndarray_type = nd.ptr();
    Py_INCREF(g_ndarray_type);
  }
  m.def(
      "level_arrays_ok", [](nb::handle J, nb::handle lower, nb::handle upper) {
        return level_arrays_ok(J.ptr(), lower.ptr(), upper.ptr());
      },
      nb::arg("J").none(), nb::arg("lower").none(), nb::arg("upper").none(),
      "Are J (m x n), lower, upper (m) C-contiguous float64 numpy arrays with J finite (its squares too), no NaN in the bounds, "
      "lower <= upper, no lower = +inf and no upper = -inf? (Level's checked constructor, in one pass.)");
  m.attr("STATUS_SOLVED") = uvms_wbc::status_solved();
  m.attr("STATUS_MAX_ITER") = uvms_wbc::status_max_iter();
  m.def("status_name", &uvms_wbc::status_name, nb::arg("status"), "Name of a ProxSuite status integer.");

  nb::class_<LevelQP>(m, "LevelQP",
                      "One ProxSuite dense QP of fixed sizes over x = (y, w): d free coordinates, s slacks, nc "
                      "inequality rows (the last s carry -I on w). H, g, C, l, u are views on buffers it owns.")
      .def(nb::init<int, int, int, double, int, bool>(), nb::arg("d"), nb::arg("s"), nb::arg("nc"),
           nb::arg("eps_abs"), nb::arg("max_iter"), nb::arg("bcl_update") = true)
      .def_ro("d", &LevelQP::d)
      .def_ro("s", &LevelQP::s)
      .def_ro("nc", &LevelQP::nc)
      .def_rw("fresh", &LevelQP::fresh)
      .def_prop_ro("H", [](LevelQP& q) { return view(q.H); }, nb::rv_policy::reference_internal)
      .def_prop_ro("g", [](LevelQP& q) { return view(q.g); }, nb::rv_policy::reference_internal)
      .def_prop_ro("C", [](LevelQP& q) { return view(q.C); }, nb::rv_policy::reference_internal)
      .def_prop_ro("l", [](LevelQP& q) { return view(q.l); }, nb::rv_policy::reference_internal)
      .def_prop_ro("u", [](LevelQP& q) { return view(q.u); }, nb::rv_policy::reference_internal)
      .def(
          "run",
          [](LevelQP& q) {
            {
              nb::gil_scoped_release release;
              q.run();
            }
            const uvms_wbc::QPInfo in = q.info();
            return nb::make_tuple(Eigen::VectorXd(q.x()), in.status, in.iterations);
          },
          "init (first call) or update, then solve; returns (a copy of x, status, iterations).")
      .def_prop_ro("z", [](const LevelQP& q) { return Eigen::VectorXd(q.z()); }, "Inequality multipliers (copy).")
      .def_prop_ro("iterations", [](const LevelQP& q) { return q.info().iterations; })
      .def_prop_ro("primal_residual", [](const LevelQP& q) { return q.info().primal_residual; })
      .def_prop_ro("dual_residual", [](const LevelQP& q) { return q.info().dual_residual; })
      .def_prop_ro("duality_gap", [](const LevelQP& q) { return q.info().duality_gap; })
      .def_prop_ro("objective", [](const LevelQP& q) { return q.info().objective; })
      .def("complementary", &LevelQP::complementary,
           "Does every clearly nonzero multiplier of the last solve sit on an active bound?");

  nb::class_<uvms_wbc::QPPool>(m, "QPPool",
                               "Warm-started LevelQP workspaces by (branch, index) and their retry policy (cpp/qp_pool.hpp): "
                               "the cascade's own, for the weighted solver.")
      .def(
          "__init__",
          [](uvms_wbc::QPPool* p, double eps_abs, int max_iter, double accept_tol) {
            uvms_wbc::check_non_negative(eps_abs, "QPPool: eps_abs");
            uvms_wbc::check_count(max_iter, 1, uvms_wbc::kMaxIter, "QPPool: max_iter");
            uvms_wbc::check_non_negative(accept_tol, "QPPool: accept_tol");
            new (p) uvms_wbc::QPPool(eps_abs, max_iter, accept_tol);
          },
          nb::arg("eps_abs"), nb::arg("max_iter"), nb::arg("accept_tol"))
      .def(
          "solve",
          [](uvms_wbc::QPPool& p, const std::string& branch, int index, const Eigen::MatrixXd& H,
             const Eigen::VectorXd& g, const Eigen::MatrixXd& C, const Eigen::VectorXd& l, const Eigen::VectorXd& u,
             int s) {
            const long k = H.rows();
            const long nc = C.rows();
            if (H.cols() != k || g.size() != k || (nc > 0 && C.cols() != k) || l.size() != nc || u.size() != nc)
              throw uvms_wbc::ShapeError("QPPool.solve: H must be k x k, g (k,), C (nc, k), l and u (nc,); got H " +
                                         std::to_string(H.rows()) + " x " + std::to_string(H.cols()) + ", g (" +
                                         std::to_string(g.size()) + ",), C " + std::to_string(C.rows()) + " x " +
                                         std::to_string(C.cols()) + ", l (" + std::to_string(l.size()) + ",), u (" +
                                         std::to_string(u.size()) + ",)");
            if (s < 0 || s > k || s > nc)
              throw uvms_wbc::ShapeError("QPPool.solve: s must be in [0, min(k, nc)], got s = " + std::to_string(s) +
                                         " for k = " + std::to_string(k) + ", nc = " + std::to_string(nc));
            if (!H.allFinite() || !g.allFinite() || !C.allFinite())
              throw uvms_wbc::NonFiniteError("QPPool.solve: H, g and C must be finite");
            const int d = static_cast<int>(k) - s;
            auto fill = [&](LevelQP& ws) {
              ws.H = H;
              ws.g = g;
              if (nc > 0) {
                ws.C = C;
                ws.l = l;
                ws.u = u;
              }
            };
            int verdict = uvms_wbc::POOL_FAILED;
            long iters = 0;
            uvms_wbc::PoolFailure why;
            Eigen::VectorXd x;
            {
              nb::gil_scoped_release release;
              try {
                x = p.run(uvms_wbc::QPPool::Key(branch, index), d, s, static_cast<int>(nc), fill, verdict, iters, why);
              } catch (const uvms_wbc::QPFailed&) {
                verdict = uvms_wbc::POOL_FAILED;
              }
            }
            if (verdict == uvms_wbc::POOL_FAILED)
              return nb::make_tuple(nb::none(), verdict, why.iterations, why.status, why.attempts, why.primal_residual,
                                    why.dual_residual);
            return nb::make_tuple(x, verdict, iters, 0, 0, 0.0, 0.0);
          },
          nb::arg("branch"), nb::arg("index"), nb::arg("H"), nb::arg("g"), nb::arg("C"), nb::arg("l"), nb::arg("u"),
          nb::arg("s"),
          "Solve the QP over x (k = d + s; the last s rows of C carry -I on the slacks) on the workspace of "
          "(branch, index) under the retry policy. Returns (x, verdict, iterations, status, attempts, primal "
          "residual, dual residual): verdict 0 solved, 1 inaccurate, -1 failed (x None; the rest say how).")
      .def("clear", &uvms_wbc::QPPool::clear, "Drop every workspace (the next solves start cold).")
      .def("__len__", &uvms_wbc::QPPool::size)
      .def_ro("workspaces_built", &uvms_wbc::QPPool::workspaces_built)
      .def_ro("qp_count", &uvms_wbc::QPPool::qp_count)
      .def_ro("total_iterations", &uvms_wbc::QPPool::total_iterations)
      .def_prop_ro("eps_abs", &uvms_wbc::QPPool::eps_abs)
      .def_prop_ro("max_iter", &uvms_wbc::QPPool::max_iter)
      .def_prop_ro("accept_tol", &uvms_wbc::QPPool::accept_tol);

  using uvms_wbc::Cascade;
  using uvms_wbc::CascadeState;
  // LAPACK's dgesdd from SciPy (a dependency of the package): the SVD the test oracle's svd
  // (tests/_python_null_space.py) calls
  try {
    nb::object capi = nb::module_::import_("scipy.linalg.cython_lapack").attr("__pyx_capi__");
    nb::handle cap = capi[nb::str("dgesdd")];
    void* fn = PyCapsule_GetPointer(cap.ptr(), PyCapsule_GetName(cap.ptr()));
    if (fn != nullptr) uvms_wbc::set_dgesdd(reinterpret_cast<uvms_wbc::DgesddFn>(fn));
    else PyErr_Clear();
  } catch (const nb::python_error&) {
    // no SciPy: Eigen's JacobiSVD (same answers to the QP tolerance, other null-space bases)
  }
  m.def("has_lapack_svd", &uvms_wbc::has_dgesdd, "Does the cascade use LAPACK's dgesdd (from SciPy)?");

  nb::class_<CascadeState>(m, "CascadeState",
                           "What the levels solved so far leave (a value: copy() branches a cascade).")
      .def("copy", [](const CascadeState& s) { return CascadeState(s); }, "An independent copy (a branch).")
      .def_prop_ro("z", [](const CascadeState& s) { return to_numpy(s.z); }, "The current point (copy).")
      .def_prop_ro("free_dim", &CascadeState::free_dim, "Dimension of the directions still free.")
      .def_ro("n", &CascadeState::n, "The variables of the solver whose begin() made it.")
      .def_ro("depth", &CascadeState::depth)
      .def_prop_ro("methods", [](const CascadeState& s) {
        std::vector<std::string> out;
        out.reserve(s.methods.size());
        for (int c : s.methods) out.emplace_back(method_name(c));
        return out;
      }, "Per level: 'closed-form', 'qp' or 'empty'.")
      .def_prop_ro("statuses", [](const CascadeState& s) {
        std::vector<std::string> out;
        out.reserve(s.statuses.size());
        for (int c : s.statuses) out.emplace_back(c == uvms_wbc::LEVEL_INACCURATE ? "inaccurate" : "solved");
        return out;
      }, "Per level: 'solved' or 'inaccurate'.")
      .def_ro("iters", &CascadeState::iters)
      .def_ro("total_iterations", &CascadeState::total_iterations)
      .def_ro("qp_count", &CascadeState::qp_count)
      .def_ro("top_residual", &CascadeState::top_residual,
              "||w|| of the first level of the advance that made this state, at its z (-1: none).")
      .def_prop_ro("log", [](const CascadeState& s) {
        // the tags as shared Python strings (made once): the log is read once per solve
        static const nb::str cf(method_name(uvms_wbc::METHOD_CLOSED_FORM)), qp(method_name(uvms_wbc::METHOD_QP)),
            em(method_name(uvms_wbc::METHOD_EMPTY)), ok("solved"), inacc("inaccurate");
        nb::list methods, statuses;
        for (int c : s.methods)
          methods.append(c == uvms_wbc::METHOD_CLOSED_FORM ? cf : (c == uvms_wbc::METHOD_QP ? qp : em));
        for (int c : s.statuses) statuses.append(c == uvms_wbc::LEVEL_INACCURATE ? inacc : ok);
        return nb::make_tuple(to_numpy(s.z), methods, statuses, s.iters, s.total_iterations, s.qp_count,
                              s.top_residual);
      }, "(z, methods, statuses, iters, total_iterations, qp_count, top_residual) in one call.")
      .def_prop_ro("failed", [](const CascadeState& s) { return s.failure.failed; })
      .def_prop_ro("failure", [](const CascadeState& s) {
        const auto& f = s.failure;
        return nb::make_tuple(f.index, f.branch, f.status, f.iterations, f.attempts, f.primal_residual,
                              f.dual_residual);
      }, "(level index, branch, status, iterations, attempts, primal residual, dual residual) of a failed QP.");

  m.def(
      "level_residual_norm",
      [](nb::handle level, nb::handle zeta) {
        static const nb::str sJ("J"), slo("lower"), shi("upper");
        nb::object oJ = nb::getattr(level, sJ, nb::none()), olo = nb::getattr(level, slo, nb::none()),
                   ohi = nb::getattr(level, shi, nb::none());
        DoubleBuffer J, lo, hi, z;
        if (!J.get(oJ.ptr(), 2) || !lo.get(olo.ptr(), 1) || !hi.get(ohi.ptr(), 1) || !z.get(zeta.ptr(), 1))
          throw uvms_wbc::ShapeError(
              "level_residual_norm: the level's J, lower, upper and zeta must be C-contiguous float64 arrays");
        const Py_ssize_t rows = J.shape(0), n = J.shape(1);
        if (z.shape(0) != n || lo.shape(0) != rows || hi.shape(0) != rows)
          throw uvms_wbc::ShapeError("level_residual_norm: zeta must have n entries and the bounds one per row");
        for (Py_ssize_t j = 0; j < n; ++j)
          if (!std::isfinite(z.data()[j])) throw uvms_wbc::NonFiniteError("level_residual_norm: zeta must be finite");
        // row-major (rows, n) J, the bounds and zeta as flat buffers, read by the one kernel (level_residual.hpp)
        const double *pJ = J.data(), *plo = lo.data(), *phi = hi.data(), *pz = z.data();
        const long cols = static_cast<long>(n);
        return uvms_wbc::level_residual_norm([=](long i, long j) { return pJ[i * cols + j]; },
                                             [=](long i) { return plo[i]; }, [=](long i) { return phi[i]; },
                                             [=](long j) { return pz[j]; }, static_cast<long>(rows), cols);
      },
      nb::arg("level"), nb::arg("zeta"), "||w|| of a level (J, lower, upper) at zeta, as Level.residual_norm.");

  using uvms_wbc::CascadeOptions;
  nb::class_<CascadeOptions>(m, "CascadeOptions",
                             "The cascade's settings (HierarchicalSolver's keyword arguments), read/write fields. "
                             "Row tolerances are in the rows' units (m/s or rad/s for velocity tasks).")
      .def(nb::init<>(), "The defaults (HierarchicalSolver's).")
      .def_rw("damping", &CascadeOptions::damping,
              "lambda >= 0: lambda ||zeta||^2 added to every level's objective (damped least squares; 0: exact).")
      .def_rw("closed_form", &CascadeOptions::closed_form,
              "Try the certified closed-form paths before a QP (False: every level and the final level are QPs).")
      .def_rw("eps_abs", &CascadeOptions::eps_abs, "ProxSuite's absolute tolerance on a QP's residuals.")
      .def_rw("max_iter", &CascadeOptions::max_iter, "ProxSuite's iteration limit per QP attempt (a count).")
      .def_rw("accept_tol", &CascadeOptions::accept_tol,
              "A QP stopped by max_iter is kept ('inaccurate') when its primal and dual residuals are below this "
              "and its duality gap below sqrt(accept_tol) * (1 + |objective|); 0: every such stop fails.")
      .def_rw("feasibility_tol", &CascadeOptions::feasibility_tol,
              "Widening of the fixed inequality rows above and of the bounds; the closed-form certificates' "
              "tolerance (rows' units).")
      .def_rw("rank_tol", &CascadeOptions::rank_tol,
              "Singular values <= rank_tol * max(1, s_max) fix no direction (relative, dimensionless).")
      .def_rw("violation_tol", &CascadeOptions::violation_tol,
              "An inequality row with |w*| above this is frozen as an equality (rows' units).")
      .def_rw("active_set", &CascadeOptions::active_set,
              "With closed_form: binding rows (a level's own inequality rows, the rows above at the final "
              "minimum-norm point) by the primal active set, warm-started from the last call's held set, "
              "KKT-certified; a QP only when the certificate fails.");

  nb::class_<Cascade>(m, "Cascade",
                      "The strict-priority cascade of a stack of levels, on warm-started ProxSuite level QPs.")
      .def("__init__",
           [](Cascade* self, int n, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub, bool has_bounds,
              const CascadeOptions& options) {
             uvms_wbc::check_count(n, 1, 2000, "Cascade: n");   // MAX_VARIABLES (uvms_wbc/solvers/options.py)
             if (has_bounds && (lb.size() != n || ub.size() != n))
               throw uvms_wbc::ShapeError("Cascade: the bounds lb and ub must have n = " + std::to_string(n) +
                                          " entries, got " + std::to_string(lb.size()) + " and " +
                                          std::to_string(ub.size()));
             if (has_bounds && (lb.hasNaN() || ub.hasNaN()))
               throw uvms_wbc::NonFiniteError("Cascade: the bounds lb and ub must not hold NaN (+-inf: no bound)");
             new (self) Cascade(n, lb, ub, has_bounds, options);
           },
           nb::arg("n"), nb::arg("lb"), nb::arg("ub"), nb::arg("has_bounds"), nb::arg("options"),
           "n variables, bounds lb <= zeta <= ub (used only with has_bounds; +-inf allowed), the settings.")
      .def("begin", &Cascade::begin, "S_0: the variable box and its minimum-norm point.")
      .def(
          "advance",
          [](Cascade& c, const CascadeState& st, const nb::sequence& levels, const std::string& branch,
             bool minimum_norm) {
            if (st.n != c.n || st.z.size() != c.n) {
              const std::string msg = "cascade: the state was begun by a solver of n = " + std::to_string(st.n) +
                                      " variables, this one has n = " + std::to_string(c.n) +
                                      " (begin it with this solver's begin())";
              PyErr_SetString(g_shape_error != nullptr ? g_shape_error : PyExc_ValueError, msg.c_str());
              throw nb::python_error();
            }
            load_levels(c, levels);
            const size_t k = nb::len(levels);
            nb::gil_scoped_release release;
            return c.advance(st, c.buffers, k, branch, minimum_norm);
          },
          nb::arg("state"), nb::arg("levels"), nb::arg("branch"), nb::arg("minimum_norm"),
          "Solve the levels (objects with J, lower, upper) below state; returns the new state.")
      .def("reset", &Cascade::reset, "Drop every level QP (the next solve starts cold).")
      .def_prop_ro("workspace_count", &Cascade::workspace_count)
      .def_prop_ro("workspaces_built", &Cascade::workspaces_built)
      .def_ro("held_rows_accepted", &Cascade::held_rows_accepted,
              "Levels solved in closed form with the binding rows above held (no QP), since construction.")
      .def_ro("active_set_accepted", &Cascade::active_set_accepted,
              "Levels with inequality rows and final levels solved by the active set (no QP), since construction.")
      .def_ro("active_set_warm", &Cascade::active_set_warm,
              "Active-set solves (held rows included) certified on the last call's held set, since construction.")
      .def_prop_ro("n", [](const Cascade& c) { return c.n; }, "The number of variables.");
}
