// Tests of the linear solver back ends (solvers/include/kappa/linear_solver.h): every
// back end against a dense Cholesky reference and against each other, reuse of the
// symbolic analysis, recovery from indefinite matrices, explicit zeros, option errors.
#include <doctest/doctest.h>
#include <kappa/error.h>
#include <kappa/linear_solver.h>

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace {

using kappa::FactorResult;
using kappa::LinearSolver;
using kappa::SolverOptions;
using kappa::SparsePattern;
using Sparse = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

// A symmetric matrix as the solvers receive it: lower triangle pattern plus values.
struct LowerMatrix {
  SparsePattern pattern;
  std::vector<double> values;
};

// Lower triangle of the symmetric `full` (every diagonal entry must be stored).
LowerMatrix lower_of(const Sparse& full) {
  Sparse lower = full.triangularView<Eigen::Lower>();
  lower.makeCompressed();
  LowerMatrix out;
  out.pattern.n = static_cast<int>(lower.cols());
  out.pattern.col_start.assign(lower.outerIndexPtr(), lower.outerIndexPtr() + lower.cols() + 1);
  out.pattern.row_index.assign(lower.innerIndexPtr(), lower.innerIndexPtr() + lower.nonZeros());
  out.values.assign(lower.valuePtr(), lower.valuePtr() + lower.nonZeros());
  return out;
}

// The full symmetric matrix of `m` (explicit zeros dropped).
Sparse full_of(const LowerMatrix& m) {
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < m.pattern.n; ++j)
    for (int k = m.pattern.col_start[j]; k < m.pattern.col_start[j + 1]; ++k) {
      const int i = m.pattern.row_index[k];
      t.emplace_back(i, j, m.values[k]);
      if (i != j) t.emplace_back(j, i, m.values[k]);
    }
  Sparse a(m.pattern.n, m.pattern.n);
  a.setFromTriplets(t.begin(), t.end());
  return a;
}

// 5-point Laplacian of an nx x ny grid with Dirichlet boundary, plus eps I.
Sparse grid_laplacian(int nx, int ny, double eps) {
  std::vector<Eigen::Triplet<double>> t;
  auto id = [nx](int x, int y) { return y * nx + x; };
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) {
      t.emplace_back(id(x, y), id(x, y), 4.0 + eps);
      if (x + 1 < nx) {
        t.emplace_back(id(x, y), id(x + 1, y), -1.0);
        t.emplace_back(id(x + 1, y), id(x, y), -1.0);
      }
      if (y + 1 < ny) {
        t.emplace_back(id(x, y), id(x, y + 1), -1.0);
        t.emplace_back(id(x, y + 1), id(x, y), -1.0);
      }
    }
  Sparse a(nx * ny, nx * ny);
  a.setFromTriplets(t.begin(), t.end());
  return a;
}

// The 7-point Laplacian of an n x n x n grid plus eps I: a pattern whose AMD factor is
// dense (fill grows as n^4), where nested dissection orders better.
Sparse grid_laplacian_3d(int n, double eps) {
  std::vector<Eigen::Triplet<double>> t;
  auto id = [n](int x, int y, int z) { return (z * n + y) * n + x; };
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        t.emplace_back(id(x, y, z), id(x, y, z), 6.0 + eps);
        const int nb[3][3] = {{x + 1, y, z}, {x, y + 1, z}, {x, y, z + 1}};
        for (const auto& q : nb) {
          if (q[0] >= n || q[1] >= n || q[2] >= n) continue;
          t.emplace_back(id(x, y, z), id(q[0], q[1], q[2]), -1.0);
          t.emplace_back(id(q[0], q[1], q[2]), id(x, y, z), -1.0);
        }
      }
  Sparse a(n * n * n, n * n * n);
  a.setFromTriplets(t.begin(), t.end());
  return a;
}

// J^T J + damping I for the m x n matrix J given by its triplets (rows of the least
// squares problem, as the optimizer assembles them).
Sparse normal_matrix(int m, int n, const std::vector<Eigen::Triplet<double>>& rows, double damping) {
  Sparse j(m, n);
  j.setFromTriplets(rows.begin(), rows.end());
  Sparse identity(n, n);
  identity.setIdentity();
  Sparse a = Sparse(j.transpose()) * j + damping * identity;
  a.makeCompressed();
  return a;
}

// J^T J + eps^2 I for a random m x n sparse J with `per_row` entries in [-1, 1] per row.
Sparse random_normal_matrix(int m, int n, int per_row, double eps, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> column(0, n - 1);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  std::vector<Eigen::Triplet<double>> t;
  for (int r = 0; r < m; ++r)
    for (int k = 0; k < per_row; ++k) t.emplace_back(r, column(rng), value(rng));
  return normal_matrix(m, n, t, eps * eps);
}

std::vector<double> random_vector(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  std::vector<double> v(n);
  for (auto& x : v) x = value(rng);
  return v;
}

Eigen::Map<const Eigen::VectorXd> as_vector(const std::vector<double>& v) {
  return {v.data(), static_cast<Eigen::Index>(v.size())};
}

double relative_error(const std::vector<double>& x, const Eigen::VectorXd& reference) {
  return (as_vector(x) - reference).norm() / reference.norm();
}

double relative_residual(const Sparse& a, const std::vector<double>& x,
                         const std::vector<double>& b) {
  return (a * as_vector(x) - as_vector(b)).norm() / as_vector(b).norm();
}

Eigen::VectorXd dense_reference(const Sparse& a, const std::vector<double>& b) {
  Eigen::MatrixXd dense(a);
  Eigen::LLT<Eigen::MatrixXd> llt(dense);
  REQUIRE(llt.info() == Eigen::Success);
  return llt.solve(as_vector(b));
}

// cg and pcg solve to a relative residual (1e-10 by default), not to rounding.
bool iterative(const std::string& name) { return name == "cg" || name == "pcg"; }

SolverOptions options_for(const std::string& name, const std::string& ordering = "amd") {
  SolverOptions o;
  o.name = name;
  o.ordering = ordering;
  return o;
}

// analyze + factorize + solve; `result` receives the factorisation report.
std::vector<double> solve_once(LinearSolver& solver, const LowerMatrix& m,
                               const std::vector<double>& b, FactorResult* result = nullptr) {
  solver.analyze(m.pattern);
  FactorResult r = solver.factorize(m.values);
  if (result) *result = r;
  std::vector<double> x(b.size(), 0.0);
  if (r.ok) solver.solve(b, x);
  return x;
}

bool all_finite(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

std::string thrown_message(auto&& f) {
  try {
    f();
  } catch (const kappa::SolverError& e) {
    return e.what();
  }
  return "<nothing thrown>";
}

}  // namespace

TEST_CASE("solver names and factory") {
  CHECK(kappa::linear_solver_names() == std::vector<std::string>{"auto", "cholmod", "ldlt", "cg", "pcg"});
  for (const auto& name : kappa::linear_solver_names())
    CHECK(kappa::make_linear_solver(options_for(name))->name() == (name == "auto" ? "cholmod" : name));
  // The default is "auto": cholmod here, the optimizer takes pcg when the factor does not fit.
  CHECK(SolverOptions{}.name == "auto");
  CHECK(kappa::make_linear_solver(SolverOptions{})->name() == "cholmod");

  const std::string unknown = thrown_message([] { kappa::make_linear_solver(options_for("lu")); });
  CHECK(unknown.find("'lu'") != std::string::npos);
  CHECK(unknown.find("cholmod, ldlt, cg") != std::string::npos);

  const std::string ordering =
      thrown_message([] { kappa::make_linear_solver(options_for("cholmod", "rcm")); });
  CHECK(ordering.find("'rcm'") != std::string::npos);
  CHECK(ordering.find("amd, metis, nesdis") != std::string::npos);

  const std::string ldlt_ordering =
      thrown_message([] { kappa::make_linear_solver(options_for("ldlt", "metis")); });
  CHECK(ldlt_ordering.find("amd, natural") != std::string::npos);
}

TEST_CASE("grid Laplacian: every back end matches dense Cholesky") {
  const Sparse a = grid_laplacian(50, 50, 1e-3);  // n = 2500
  const LowerMatrix m = lower_of(a);
  const auto b = random_vector(m.pattern.n, 1);
  const Eigen::VectorXd reference = dense_reference(a, b);

  std::vector<std::vector<double>> solutions;
  for (const auto& name : kappa::linear_solver_names()) {
    CAPTURE(name);
    auto solver = kappa::make_linear_solver(options_for(name));
    FactorResult r;
    solutions.push_back(solve_once(*solver, m, b, &r));
    CHECK(r.ok);
    CHECK(r.shift == 0.0);
    CHECK(r.attempts == 1);
    CHECK(r.message.empty());
    CHECK(relative_error(solutions.back(), reference) < (iterative(name) ? 1e-6 : 1e-8));
    const auto s = solver->stats();
    CHECK(s.analyze_count == 1);
    CHECK(s.factorize_count == 1);
    if (iterative(name)) {
      CHECK(s.factor_nnz == 0);
      CHECK(s.last_iterations > 10);  // a 2500-unknown Laplacian takes real CG work
      CHECK(s.last_iterations <= 2 * m.pattern.n);
      CHECK(s.last_residual < 1e-10);
    } else {
      // The factor holds at least A's lower triangle plus fill, far below dense.
      CHECK(s.factor_nnz > m.pattern.nnz());
      CHECK(s.factor_nnz < std::int64_t{m.pattern.n} * (m.pattern.n + 1) / 10);
      CHECK(s.ordering == "amd");
    }
  }
  CHECK(relative_error(solutions[0], as_vector(solutions[1])) < 1e-10);  // cholmod vs ldlt
}

TEST_CASE("random normal equations J^T J + eps^2 I: every back end matches dense Cholesky") {
  const Sparse a = random_normal_matrix(3000, 1500, 5, 1e-2, 7);
  const LowerMatrix m = lower_of(a);
  const auto b = random_vector(m.pattern.n, 2);
  const Eigen::VectorXd reference = dense_reference(a, b);
  for (const auto& name : kappa::linear_solver_names()) {
    CAPTURE(name);
    auto solver = kappa::make_linear_solver(options_for(name));
    FactorResult r;
    const auto x = solve_once(*solver, m, b, &r);
    CHECK(r.ok);
    CHECK(r.shift == 0.0);
    CHECK(relative_error(x, reference) < (iterative(name) ? 1e-6 : 1e-8));
  }
}

TEST_CASE("tridiagonal matrix: no fill, exact factor size for ldlt natural") {
  const int n = 200;
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, 2.5);
    if (i + 1 < n) {
      t.emplace_back(i, i + 1, -1.0);
      t.emplace_back(i + 1, i, -1.0);
    }
  }
  Sparse a(n, n);
  a.setFromTriplets(t.begin(), t.end());
  const LowerMatrix m = lower_of(a);
  const auto b = random_vector(n, 3);
  const Eigen::VectorXd reference = dense_reference(a, b);

  auto ldlt = kappa::make_linear_solver(options_for("ldlt", "natural"));
  CHECK(relative_error(solve_once(*ldlt, m, b), reference) < 1e-12);
  CHECK(ldlt->stats().factor_nnz == 2 * n - 1);
  CHECK(ldlt->stats().ordering == "natural");

  auto cholmod = kappa::make_linear_solver(options_for("cholmod"));
  CHECK(relative_error(solve_once(*cholmod, m, b), reference) < 1e-12);
  // Relaxed supernodal amalgamation stores zeros: below 20000 unknowns chains of columns
  // are merged into dense supernodes aggressively (solvers/src/cholmod_solver.cpp;
  // measured 9452 entries here, 47 per column), so nnz(L) as stored exceeds the exact
  // 2n - 1 but stays below half the dense n (n + 1) / 2 = 20100.
  CHECK(cholmod->stats().factor_nnz > 2 * n - 1);
  CHECK(cholmod->stats().factor_nnz <= 50 * n);
}

TEST_CASE("symbolic analysis is reused over 20 factorize/solve cycles with new values") {
  const Sparse base = grid_laplacian(40, 40, 1e-3);
  LowerMatrix m = lower_of(base);
  const int n = m.pattern.n;
  const auto b = random_vector(n, 4);
  for (const auto& name : kappa::linear_solver_names()) {
    CAPTURE(name);
    auto solver = kappa::make_linear_solver(options_for(name));
    solver->analyze(m.pattern);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> scale(0.2, 1.0);
    for (int cycle = 0; cycle < 20; ++cycle) {
      CAPTURE(cycle);
      // New values on the same pattern: off-diagonals scaled per entry (some exactly
      // zero on even cycles), diagonal kept dominant so the matrix stays SPD.
      LowerMatrix current = m;
      for (int j = 0; j < n; ++j)
        for (int k = m.pattern.col_start[j] + 1; k < m.pattern.col_start[j + 1]; ++k)
          current.values[k] = (cycle % 2 == 0 && k % 3 == 0) ? 0.0 : m.values[k] * scale(rng);
      for (int j = 0; j < n; ++j) current.values[m.pattern.col_start[j]] = 4.0 + 0.01 * cycle;
      const FactorResult r = solver->factorize(current.values);
      REQUIRE(r.ok);
      CHECK(r.shift == 0.0);
      std::vector<double> x(n);
      solver->solve(b, x);
      CHECK(relative_residual(full_of(current), x, b) < (iterative(name) ? 1e-9 : 1e-13));
    }
    CHECK(solver->stats().analyze_count == 1);
    CHECK(solver->stats().factorize_count == 20);

    // A second analyze() is allowed, counted, and leaves a working solver.
    solver->analyze(m.pattern);
    CHECK(solver->stats().analyze_count == 2);
    REQUIRE(solver->factorize(m.values).ok);
    std::vector<double> x(n);
    solver->solve(b, x);
    CHECK(relative_residual(base, x, b) < (iterative(name) ? 1e-9 : 1e-13));
  }
}

TEST_CASE("indefinite matrix: shifted, reported with its column, finite solution") {
  const Sparse base = grid_laplacian(30, 30, 1e-3);
  LowerMatrix m = lower_of(base);
  const int bad_column = 417;
  m.values[m.pattern.col_start[bad_column]] = -0.5;  // max |diag| stays 4.001
  const auto b = random_vector(m.pattern.n, 6);
  const double scale = 4.001;

  for (const auto& name : kappa::linear_solver_names()) {
    CAPTURE(name);
    auto solver = kappa::make_linear_solver(options_for(name));
    FactorResult r;
    const auto x = solve_once(*solver, m, b, &r);
    CAPTURE(r.message);
    REQUIRE(r.ok);
    CHECK(r.shift > 0.0);
    CHECK(r.message.find("column " + std::to_string(bad_column)) != std::string::npos);
    CHECK(r.message.find("shifted by") != std::string::npos);
    CHECK(all_finite(x));
    if (!iterative(name)) {
      // The pivot -0.5 - l^T l needs a shift > 0.5: of 1e-10 s ... s (s = max|diag|)
      // only the last, s itself, is enough: 7 factorisations (1 plain + 6 shifted).
      CHECK(r.shift == doctest::Approx(scale).epsilon(1e-12));
      CHECK(r.attempts == 7);
    } else {
      CHECK(r.shift == doctest::Approx(scale).epsilon(1e-12));  // smallest making diag > 0
    }
    // The solution is that of the shifted matrix.
    Sparse identity(m.pattern.n, m.pattern.n);
    identity.setIdentity();
    const Sparse shifted = full_of(m) + r.shift * identity;
    CHECK(relative_residual(shifted, x, b) < (iterative(name) ? 1e-9 : 1e-12));
  }
}

TEST_CASE("slightly indefinite matrix needs only a small shift") {
  // diag(1, 1, ..., -1e-9) is fixed by the schedule's second shift, 1e-8 * max|diag|.
  const int n = 50;
  LowerMatrix m;
  m.pattern.n = n;
  for (int j = 0; j < n; ++j) {
    m.pattern.row_index.push_back(j);
    m.pattern.col_start.push_back(j + 1);
    m.values.push_back(j == 31 ? -1e-9 : 1.0);
  }
  for (const std::string name : {"cholmod", "ldlt"}) {
    CAPTURE(name);
    auto solver = kappa::make_linear_solver(options_for(name));
    solver->analyze(m.pattern);
    const FactorResult r = solver->factorize(m.values);
    CAPTURE(r.message);
    CHECK(r.ok);
    CHECK(r.shift == doctest::Approx(1e-8).epsilon(1e-12));
    CHECK(r.attempts == 3);  // plain, 1e-10 (pivot still -9e-10), 1e-8
    CHECK(r.message.find("column 31") != std::string::npos);
  }
}

TEST_CASE("hopelessly indefinite matrix: ok = false, solve refuses") {
  LowerMatrix m = lower_of(grid_laplacian(20, 20, 0.0));
  m.values[m.pattern.col_start[123]] = -400.0;  // even a shift of 400 leaves pivot < 0
  for (const auto& name : kappa::linear_solver_names()) {
    CAPTURE(name);
    auto solver = kappa::make_linear_solver(options_for(name));
    solver->analyze(m.pattern);
    const FactorResult r = solver->factorize(m.values);
    CAPTURE(r.message);
    if (iterative(name)) {
      // cg only checks the diagonal: -400 + 400 = 0 is still not positive.
      CHECK_FALSE(r.ok);
    } else {
      CHECK_FALSE(r.ok);
      CHECK(r.attempts == 7);
    }
    CHECK(r.shift == doctest::Approx(400.0));
    CHECK(r.message.find("column 123") != std::string::npos);
    CHECK(r.message.find("failed") != std::string::npos);
    std::vector<double> x(m.pattern.n);
    CHECK_THROWS_AS(solver->solve(m.values, x), kappa::SolverError);
  }
}

TEST_CASE("explicit zeros in the pattern are kept and harmless") {
  const Sparse a = grid_laplacian(25, 25, 1e-3);
  const LowerMatrix plain = lower_of(a);
  const int n = plain.pattern.n;
  // Same matrix with extra pattern entries (j + 7, j) and (j + 60, j) holding zero.
  LowerMatrix padded;
  padded.pattern.n = n;
  for (int j = 0; j < n; ++j) {
    std::vector<std::pair<int, double>> column;
    for (int k = plain.pattern.col_start[j]; k < plain.pattern.col_start[j + 1]; ++k)
      column.emplace_back(plain.pattern.row_index[k], plain.values[k]);
    for (int offset : {7, 60})
      if (j + offset < n) column.emplace_back(j + offset, 0.0);
    std::sort(column.begin(), column.end());
    for (auto [row, value] : column) {
      padded.pattern.row_index.push_back(row);
      padded.values.push_back(value);
    }
    padded.pattern.col_start.push_back(static_cast<int>(padded.pattern.row_index.size()));
  }
  REQUIRE(padded.pattern.nnz() > plain.pattern.nnz() + n);
  const auto b = random_vector(n, 8);
  const Eigen::VectorXd reference = dense_reference(a, b);
  for (const auto& name : kappa::linear_solver_names()) {
    CAPTURE(name);
    auto with_zeros = kappa::make_linear_solver(options_for(name));
    FactorResult r;
    const auto x = solve_once(*with_zeros, padded, b, &r);
    CHECK(r.ok);
    CHECK(r.shift == 0.0);
    CHECK(relative_error(x, reference) < (iterative(name) ? 1e-6 : 1e-10));
    if (!iterative(name)) {
      auto without = kappa::make_linear_solver(options_for(name));
      solve_once(*without, plain, b);
      // The structural zeros are part of the analysed pattern, so they may only add fill.
      CHECK(with_zeros->stats().factor_nnz >= without->stats().factor_nnz);
    }
  }
}

TEST_CASE("cholmod orderings amd, metis, nesdis") {
  const Sparse a = grid_laplacian(45, 45, 1e-3);  // n = 2025 < metis_nswitch (3000)
  const LowerMatrix m = lower_of(a);
  const auto b = random_vector(m.pattern.n, 9);
  const Eigen::VectorXd reference = dense_reference(a, b);
  for (const std::string ordering : {"amd", "metis", "nesdis"}) {
    CAPTURE(ordering);
    auto solver = kappa::make_linear_solver(options_for("cholmod", ordering));
    try {
      solver->analyze(m.pattern);
    } catch (const kappa::SolverError& e) {
      const std::string what = e.what();
      if (what.find("NOT_INSTALLED") != std::string::npos) {
        MESSAGE("ordering " << ordering << " is not compiled into this CHOLMOD: " << what);
        continue;
      }
      throw;
    }
    REQUIRE(solver->factorize(m.values).ok);
    std::vector<double> x(m.pattern.n);
    solver->solve(b, x);
    CHECK(relative_error(x, reference) < 1e-8);
    CHECK(solver->stats().ordering == ordering);
    MESSAGE("cholmod " << ordering << ": nnz(L) = " << solver->stats().factor_nnz);
  }
}

TEST_CASE("cholmod ordering auto (the default): AMD where its factor is sparse, METIS too where it is dense") {
  CHECK(kappa::SolverOptions{}.ordering == "auto");
  auto analysed = [](const LowerMatrix& m, const std::string& ordering) {
    auto solver = kappa::make_linear_solver(options_for("cholmod", ordering));
    solver->analyze(m.pattern);
    return solver;
  };
  // A 2D grid: AMD's factor is sparse (flops / nnz(L) < 500), so auto is AMD itself.
  const LowerMatrix grid = lower_of(grid_laplacian(45, 45, 1e-3));
  const auto amd2 = analysed(grid, "amd"), auto2 = analysed(grid, "auto");
  CHECK(auto2->stats().ordering == "amd");
  CHECK(auto2->stats().factor_nnz == amd2->stats().factor_nnz);
  // A 3D grid of 27,000 unknowns: AMD's factor is dense enough that auto also tries METIS
  // and keeps the better factor (on a 22^3 grid flops / nnz(L) is still below 500: AMD).
  const Sparse a3 = grid_laplacian_3d(30, 1e-3);
  const LowerMatrix cube = lower_of(a3);
  auto amd3 = analysed(cube, "amd"), metis3 = analysed(cube, "metis"), auto3 = analysed(cube, "auto");
  MESSAGE("3D grid, n = " << cube.pattern.n << ": flops amd " << amd3->stats().factor_flops << ", metis "
                          << metis3->stats().factor_flops << ", auto (" << auto3->stats().ordering << ") "
                          << auto3->stats().factor_flops);
  REQUIRE(metis3->stats().factor_flops < amd3->stats().factor_flops);  // the premise of the case
  CHECK(auto3->stats().ordering == "metis");
  CHECK(auto3->stats().factor_flops == metis3->stats().factor_flops);
  // And it solves.
  const auto b = random_vector(cube.pattern.n, 3);
  std::vector<double> x(cube.pattern.n);
  REQUIRE(auto3->factorize(cube.values).ok);
  auto3->solve(b, x);
  CHECK(relative_residual(a3, x, b) < 1e-10);
}

TEST_CASE("misuse is reported as SolverError") {
  for (const auto& name : kappa::linear_solver_names()) {
    CAPTURE(name);
    auto solver = kappa::make_linear_solver(options_for(name));
    const LowerMatrix m = lower_of(grid_laplacian(5, 5, 0.1));
    std::vector<double> x(m.pattern.n);
    CHECK_THROWS_AS(solver->factorize(m.values), kappa::SolverError);  // before analyze
    solver->analyze(m.pattern);
    CHECK_THROWS_AS(solver->solve(m.values, x), kappa::SolverError);  // before factorize
    std::vector<double> short_values(m.values.begin(), m.values.end() - 1);
    CHECK_THROWS_AS(solver->factorize(short_values), kappa::SolverError);
    REQUIRE(solver->factorize(m.values).ok);
    std::vector<double> short_x(3);
    CHECK_THROWS_AS(solver->solve(m.values, short_x), kappa::SolverError);

    // A non-finite value is a numerical status, not an exception.
    std::vector<double> nan_values = m.values;
    nan_values[m.pattern.col_start[7] + 1] = std::nan("");
    const FactorResult r = solver->factorize(nan_values);
    CHECK_FALSE(r.ok);
    CHECK(r.message.find("column 7") != std::string::npos);

    // Pattern whose column 2 lacks its diagonal.
    SparsePattern broken;
    broken.n = 3;
    broken.col_start = {0, 2, 3, 4};
    broken.row_index = {0, 1, 1, 1};
    const std::string what = thrown_message([&] { solver->analyze(broken); });
    CHECK(what.find("column 2 does not start with its diagonal") != std::string::npos);
  }
}

TEST_CASE("local elimination (schur): same solution, uncoupled groups eliminated, of a coupled pair one") {
  // Unknowns 0..199 are kept (group -1); then 60 groups of 3 unknowns. Each row touches
  // one group and a few kept unknowns, or only kept ones; one row couples groups 0 and 1,
  // so only one of them can be eliminated.
  const int kept = 200, groups = 60, n = kept + 3 * groups;
  std::vector<int> group(n, -1);
  for (int g = 0; g < groups; ++g)
    for (int c = 0; c < 3; ++c) group[kept + 3 * g + c] = 1000 + 7 * g;  // ids need not be dense
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> any_kept(0, kept - 1), any_group(0, groups - 1);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  std::vector<Eigen::Triplet<double>> t;
  int row = 0;
  for (int r = 0; r < 600; ++r, ++row) {
    for (int k = 0; k < 3; ++k) t.emplace_back(row, any_kept(rng), value(rng));
    if (r % 2 == 0) {
      const int g = any_group(rng);
      for (int c = 0; c < 3; ++c) t.emplace_back(row, kept + 3 * g + c, value(rng));
    }
  }
  t.emplace_back(row, kept + 0, 1.0);
  t.emplace_back(row++, kept + 3, 1.0);
  const Sparse a = normal_matrix(row, n, t, 1e-2);
  const LowerMatrix m = lower_of(a);
  const auto b = random_vector(n, 5);
  const Eigen::VectorXd reference = dense_reference(a, b);
  for (const auto& name : {"cholmod", "ldlt"}) {
    CAPTURE(name);
    SolverOptions o = options_for(name);
    o.eliminate = "always";
    auto solver = kappa::make_schur_solver(o, group);
    FactorResult r;
    auto x = solve_once(*solver, m, b, &r);
    CHECK(r.ok);
    CHECK(relative_error(x, reference) < 1e-9);
    CHECK(solver->stats().eliminated == 3 * (groups - 1));  // one of the coupled pair stays
    CHECK(solver->stats().analyze_count == 1);
    // New values on the same pattern.
    LowerMatrix m2 = m;
    for (double& v : m2.values) v *= 3.0;
    REQUIRE(solver->factorize(m2.values).ok);
    solver->solve(b, x);
    CHECK(relative_error(x, reference / 3.0) < 1e-9);
  }
  // Without groups, or with "never", nothing is eliminated and the result is the same;
  // "auto" keeps whichever analysis predicts fewer flops.
  SolverOptions never = options_for("cholmod");
  never.eliminate = "never";
  auto off = kappa::make_schur_solver(never, group);
  CHECK(relative_error(solve_once(*off, m, b), reference) < 1e-9);
  CHECK(off->stats().eliminated == 0);
  auto automatic = kappa::make_schur_solver(options_for("cholmod"), group);
  CHECK(relative_error(solve_once(*automatic, m, b), reference) < 1e-9);
  CHECK(automatic->stats().factor_flops > 0);
  SolverOptions bad = options_for("cholmod");
  bad.eliminate = "sometimes";
  CHECK_THROWS_AS(kappa::make_schur_solver(bad, group), kappa::SolverError);
  auto plain = kappa::make_schur_solver(options_for("cholmod"), std::vector<int>(n, -1));
  const auto x = solve_once(*plain, m, b);
  CHECK(plain->stats().eliminated == 0);
  CHECK(relative_error(x, reference) < 1e-9);
  CHECK_THROWS_AS(kappa::make_schur_solver(options_for("cholmod"), {1, 2})->analyze(m.pattern), kappa::SolverError);
}

TEST_CASE("pcg: 3 x 3 block Jacobi beats the diagonal on coupled blocks, warm starts, eliminates with auto") {
  // A vector Laplacian whose three components are strongly coupled at every node (as a
  // vertex's coordinates are through the face-normal rows): K = L (x) I3 + D (x) C with
  // C a dense SPD 3 x 3 block of large entries.
  const Sparse lap = grid_laplacian(30, 30, 1e-3);
  const int nodes = lap.rows(), n = 3 * nodes;
  Eigen::Matrix3d c;
  c << 100, 99.5, 99, 99.5, 100, 99.5, 99, 99.5, 100;  // condition number ~ 1e3
  std::vector<Eigen::Triplet<double>> t;
  for (int k = 0; k < lap.outerSize(); ++k)
    for (Sparse::InnerIterator it(lap, k); it; ++it)
      for (int a = 0; a < 3; ++a) t.emplace_back(3 * it.row() + a, 3 * it.col() + a, it.value());
  for (int v = 0; v < nodes; ++v)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) t.emplace_back(3 * v + a, 3 * v + b, c(a, b));
  Sparse a(n, n);
  a.setFromTriplets(t.begin(), t.end());
  const LowerMatrix m = lower_of(a);
  const auto b = random_vector(n, 9);
  const Eigen::VectorXd reference = dense_reference(a, b);

  SolverOptions o = options_for("pcg");
  o.cg_tolerance = 1e-10;
  auto pcg = kappa::make_linear_solver(o);
  const auto x = solve_once(*pcg, m, b);
  CHECK(relative_error(x, reference) < 1e-7);
  const int block_iterations = pcg->stats().last_iterations;
  auto cg = kappa::make_linear_solver(options_for("cg"));
  solve_once(*cg, m, b);
  const int diagonal_iterations = cg->stats().last_iterations;
  MESSAGE("pcg (3 x 3 blocks) " << block_iterations << " iterations, cg (diagonal) " << diagonal_iterations);
  CHECK(block_iterations < 0.6 * diagonal_iterations);  // measured 52 against 107

  // The same system again starts from the previous solution: nothing left to do.
  std::vector<double> again(n);
  REQUIRE(pcg->factorize(m.values).ok);
  pcg->solve(b, again);
  CHECK(pcg->stats().last_iterations == 0);
  CHECK(pcg->stats().total_iterations == block_iterations);
  // A nearby right-hand side takes fewer iterations than from zero.
  auto near = b;
  for (size_t i = 0; i < near.size(); i += 7) near[i] *= 1.01;
  pcg->solve(near, again);
  CHECK(pcg->stats().last_iterations < block_iterations);
  // A right-hand side unlike the last one falls back to a zero start (the residual of
  // the previous solution would be larger than ||b||).
  auto opposite = b;
  for (double& v : opposite) v = -v;
  pcg->solve(opposite, again);
  CHECK(relative_error(again, -reference) < 1e-7);

  // Lines (rows and columns of the grid) on the planarity model problem: the normal
  // component h of every node, 9 x (quad twist h00 - h10 + h11 - h01)^2 summed over the
  // quads, plus a damping of 1e-4 on every unknown. Every h = f(x) + g(y) has no twist,
  // so block Jacobi needs hundreds of iterations; solving along the rows and along the
  // columns removes those modes.
  {
    const int g = 30, unknowns = 3 * g * g;
    std::vector<Eigen::Triplet<double>> rows;
    int row = 0;
    for (int y = 0; y + 1 < g; ++y)
      for (int x = 0; x + 1 < g; ++x, ++row) {
        const int q[4] = {y * g + x, y * g + x + 1, (y + 1) * g + x + 1, (y + 1) * g + x};
        for (int k = 0; k < 4; ++k) rows.emplace_back(row, 3 * q[k], 3.0 * (k % 2 == 0 ? 1.0 : -1.0));
      }
    for (int v = 0; v < g * g; ++v, row += 2)  // a node's three components coupled weakly
      for (int c = 0; c < 3; ++c) {
        rows.emplace_back(row, 3 * v + c, 0.1);
        if (c > 0) rows.emplace_back(row + 1, 3 * v + c, c == 1 ? 0.1 : -0.1);
      }
    const Sparse twist = normal_matrix(row, unknowns, rows, 1e-4);
    const LowerMatrix tm = lower_of(twist);
    const auto tb = random_vector(unknowns, 13);
    const Eigen::VectorXd tref = dense_reference(twist, tb);
    kappa::LineFamilies lines(2);
    for (int y = 0; y < g; ++y) {
      std::vector<int> along_x, along_y;
      for (int x = 0; x < g; ++x) {
        along_x.push_back(3 * (y * g + x));
        along_y.push_back(3 * (x * g + y));
      }
      lines[0].push_back(along_x);
      lines[1].push_back(along_y);
    }
    SolverOptions lo = options_for("pcg");
    lo.cg_tolerance = 1e-8;
    auto blocks = kappa::make_linear_solver(lo);
    CHECK(relative_error(solve_once(*blocks, tm, tb), tref) < 1e-5);
    auto lined = kappa::make_linear_solver(lo);
    lined->set_lines(lines);
    CHECK(relative_error(solve_once(*lined, tm, tb), tref) < 1e-5);
    CHECK(lined->stats().lines == 2 * g);
    CHECK(blocks->stats().lines == 0);
    MESSAGE("twist model: block Jacobi " << blocks->stats().last_iterations << " iterations, lines "
                                         << lined->stats().last_iterations);
    CHECK(lined->stats().last_iterations * 5 < blocks->stats().last_iterations);
  }

  // With eliminate "auto" make_schur_solver eliminates for pcg (there is no factor size
  // to compare): the groups are every third node's coordinates.
  std::vector<int> group(n, -1);
  for (int v = 0; v < nodes; v += 3)
    for (int k = 0; k < 3; ++k) group[3 * v + k] = v;
  auto schur = kappa::make_schur_solver(o, group);
  const auto xs = solve_once(*schur, m, b);
  CHECK(schur->stats().eliminated > 0);
  CHECK(relative_error(xs, reference) < 1e-7);
}

TEST_CASE("reuse: a stale factor solves nearby matrices to the tolerance, renews where they drift") {
  const Sparse base = grid_laplacian_3d(12, 1e-2);
  const LowerMatrix m = lower_of(base);
  const int n = m.pattern.n;
  const auto b = random_vector(n, 7);
  kappa::ReuseOptions ro;
  ro.tolerance = 1e-10;
  ro.budget_fraction = 10.0;  // this small factor: allow a few preconditioner applications
  auto solver = kappa::make_reusing_solver(kappa::make_linear_solver(options_for("cholmod")), ro);
  solver->analyze(m.pattern);
  solver->set_reuse_allowed(true);
  std::vector<double> x(n);
  REQUIRE(solver->factorize(m.values).ok);  // no factor yet: factorised
  solver->solve(b, x);
  CHECK(relative_residual(base, x, b) < 1e-13);
  CHECK(solver->stats().factorize_count == 1);
  // 2% more on the diagonal: the old factor serves.
  LowerMatrix near = m;
  for (int j = 0; j < n; ++j) near.values[m.pattern.col_start[j]] *= 1.02;
  const FactorResult r = solver->factorize(near.values);
  CHECK(r.ok);
  solver->solve(b, x);
  CHECK(relative_residual(full_of(near), x, b) < 1e-10);
  CHECK(solver->stats().factorize_count == 1);
  CHECK(solver->stats().reused == 1);
  CHECK(solver->stats().reuse_applications >= 2);
  // Not allowed: factorised, and the solve is direct.
  solver->set_reuse_allowed(false);
  REQUIRE(solver->factorize(near.values).ok);
  solver->solve(b, x);
  CHECK(relative_residual(full_of(near), x, b) < 1e-13);
  CHECK(solver->stats().factorize_count == 2);
  // Far away (the diagonal 30 times larger): the budget runs out, the solve factorises
  // at once and is still exact.
  solver->set_reuse_allowed(true);
  LowerMatrix far = m;
  for (int j = 0; j < n; ++j) far.values[m.pattern.col_start[j]] *= (j % 2 ? 30.0 : 1.0);
  REQUIRE(solver->factorize(far.values).ok);
  solver->solve(b, x);
  CHECK(relative_residual(full_of(far), x, b) < 1e-12);
  CHECK(solver->stats().reuse_renewed == 1);
  CHECK(solver->stats().factorize_count == 3);
  // After a renewal the next factorisation is not tried on an old factor (backoff).
  REQUIRE(solver->factorize(far.values).ok);
  CHECK(solver->stats().factorize_count == 4);
}

TEST_CASE("reuse: an indefinite matrix on a stale factor gives no step, then its factorisation says why") {
  const Sparse base = grid_laplacian_3d(8, 1e-2);
  const LowerMatrix m = lower_of(base);
  const int n = m.pattern.n;
  const auto b = random_vector(n, 9);
  SolverOptions o = options_for("cholmod");
  o.shift_on_failure = false;  // as under adaptive damping
  kappa::ReuseOptions ro;
  ro.budget_fraction = 10.0;
  auto solver = kappa::make_reusing_solver(kappa::make_linear_solver(o), ro);
  solver->analyze(m.pattern);
  solver->set_reuse_allowed(true);
  REQUIRE(solver->factorize(m.values).ok);
  LowerMatrix bad = m;
  for (int j = 0; j < n; ++j) bad.values[m.pattern.col_start[j]] -= 4.0;  // half the spectrum below zero
  CHECK(solver->factorize(bad.values).ok);  // kept the stale factor: not checked yet
  std::vector<double> x(n, 0.0);
  solver->solve(b, x);
  CHECK_FALSE(all_finite(x));  // the renewal failed: no step
  const FactorResult r = solver->factorize(bad.values);
  CHECK_FALSE(r.ok);
  CHECK(r.not_positive_definite);
}
