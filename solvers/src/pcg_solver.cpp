// "pcg": preconditioned conjugate gradients for systems whose Cholesky factor does not
// fit in memory or takes too long (a million-face planarisation). Unlike "cg" (Eigen's,
// the thesis's baseline) it
//   - multiplies by the matrix in parallel, row by row, from a full CSR copy;
//   - preconditions with block Jacobi: the dense 3 x 3 diagonal blocks of consecutive
//     unknowns (a vertex's coordinates), 1 x 1 where there is none;
//   - starts from the previous solution when that is a better guess than zero (the
//     Levenberg-Marquardt steps of consecutive iterations are alike);
//   - is eliminated onto by make_schur_solver with eliminate "auto" (the face normals'
//     3 x 3 blocks are solved exactly, cg then runs on the vertex system);
//   - given lines (set_lines: the quad net's polylines in two families), preconditions
//     with line relaxation instead: M^-1 = sum over the two families of the exact
//     block-tridiagonal solves along that family's lines (block Jacobi for blocks on no
//     line of it). The planarity rows measure each quad's twist, and every normal
//     displacement f(u) + g(v) has none: those modes, smooth along one polyline family
//     and arbitrary along the other, are held only by the damping, and block Jacobi
//     needs ~sqrt(planarity weight / damping) times more iterations for them; a line
//     solve along the family in which a mode is arbitrary removes it. Measured on a 16k
//     quad saddle: 3531 -> 316 cg iterations over the run (docs/benchmarks.md).
// Tolerance: ||b - A x|| <= cg_tolerance ||b||, at most cg_max_iterations (0: 2 n).
#include <kappa/error.h>
#include <kappa/linear_solver.h>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>

#include "solver_detail.h"

namespace kappa::detail {
namespace {

constexpr int kGrain = 4096;

// Deterministic: the same parts added in the same order on every run and thread count.
double parallel_dot(const std::vector<double>& a, const std::vector<double>& b) {
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, a.size(), kGrain), 0.0,
      [&](const tbb::blocked_range<std::size_t>& r, double s) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) s += a[i] * b[i];
        return s;
      },
      [](double x, double y) { return x + y; });
}

class PcgSolver final : public LinearSolver {
 public:
  explicit PcgSolver(const SolverOptions& options)
      : tolerance_(options.cg_tolerance), max_iterations_(options.cg_max_iterations) {
    if (!(tolerance_ > 0.0)) throw SolverError(fmt::format("pcg: tolerance must be positive, got {}", tolerance_));
    if (max_iterations_ < 0)
      throw SolverError(fmt::format("pcg: max iterations must be >= 0, got {}", max_iterations_));
  }

  std::string name() const override { return "pcg"; }
  void set_lines(LineFamilies lines) override { lines_in_ = std::move(lines); }

  void analyze(const SparsePattern& pattern) override {
    validate_pattern(pattern);
    pattern_ = pattern;
    ready_ = false;
    const int n = pattern.n;
    // Full CSR (both triangles); slot_lower / slot_upper: where pattern entry k goes.
    full_ = full_pattern(pattern);
    value_.assign(full_.start[n], 0.0);
    // Diagonal blocks: j, j+1, j+2 form one when the 3 x 3 block is dense in the pattern.
    block_start_.clear();
    for (int j = 0; j < n;) {
      block_start_.push_back(j);
      const auto has = [&](int row, int col) {
        const auto b = pattern.row_index.begin() + pattern.col_start[col];
        const auto e = pattern.row_index.begin() + pattern.col_start[col + 1];
        return std::binary_search(b, e, row);
      };
      j += (j + 2 < n && has(j + 1, j) && has(j + 2, j) && has(j + 2, j + 1)) ? 3 : 1;
    }
    block_start_.push_back(n);
    inverse_.assign(9 * (block_start_.size() - 1), 0.0);
    diagonal_entry_.assign(n, 0);
    for (int j = 0; j < n; ++j) diagonal_entry_[j] = pattern.col_start[j];
    x_.assign(n, 0.0);
    r_.assign(n, 0.0);
    z_.assign(n, 0.0);
    p_.assign(n, 0.0);
    q_.assign(n, 0.0);
    have_previous_ = false;
    build_lines();
    ++stats_.analyze_count;
    stats_.ordering = "none";
    stats_.factor_nnz = 0;
  }

  FactorResult factorize(std::span<const double> values) override {
    if (stats_.analyze_count == 0) throw SolverError("pcg: factorize() before analyze()");
    check_value_count("pcg", pattern_, values);
    ready_ = false;
    ++stats_.factorize_count;
    // As cg: no factor, so only a positive diagonal can be checked (shifted where not).
    const FactorResult result = load_full("pcg", pattern_, full_, values, value_.data());
    if (!result.ok) return result;
    // Block inverses; a block that is not positive definite falls back to its diagonal.
    const int blocks = static_cast<int>(block_start_.size()) - 1;
    tbb::parallel_for(tbb::blocked_range<int>(0, blocks, 1024), [&](const tbb::blocked_range<int>& r) {
      for (int b = r.begin(); b < r.end(); ++b) {
        const int j0 = block_start_[b], d = block_start_[b + 1] - j0;
        double* inv = inverse_.data() + 9 * b;
        std::fill(inv, inv + 9, 0.0);
        if (d == 3) {
          Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
          for (int c = 0; c < 3; ++c)
            for (int k = pattern_.col_start[j0 + c]; k < pattern_.col_start[j0 + c + 1]; ++k) {
              const int row = pattern_.row_index[k] - j0;
              if (row >= 3) break;
              a(row, c) = a(c, row) = values[k] + (row == c ? result.shift : 0.0);
            }
          const Eigen::LLT<Eigen::Matrix3d> llt(a);
          if (llt.info() == Eigen::Success) {
            const Eigen::Matrix3d inverse = llt.solve(Eigen::Matrix3d::Identity());
            std::copy(inverse.data(), inverse.data() + 9, inv);
            continue;
          }
        }
        for (int c = 0; c < d; ++c) inv[4 * c] = 1.0 / (values[diagonal_entry_[j0 + c]] + result.shift);
      }
    });
    factor_lines();
    ready_ = true;
    return result;
  }

  void solve(std::span<const double> rhs, std::span<double> solution) override {
    if (!ready_) throw SolverError("pcg: solve() without a successful factorize()");
    const auto n = static_cast<std::size_t>(pattern_.n);
    if (rhs.size() != n || solution.size() != n)
      throw SolverError(fmt::format("pcg: solve() needs vectors of size {}, got {} and {}", n, rhs.size(),
                                    solution.size()));
    std::vector<double> b(rhs.begin(), rhs.end());
    const double b_norm = std::sqrt(parallel_dot(b, b));
    if (b_norm == 0.0) {
      std::fill(solution.begin(), solution.end(), 0.0);
      stats_.last_iterations = 0;
      stats_.last_residual = 0.0;
      return;
    }
    // Warm start from the previous solution when it beats zero: r = b - A x.
    bool warm = false;
    if (have_previous_) {
      multiply(x_, q_);
      for (std::size_t i = 0; i < n; ++i) r_[i] = b[i] - q_[i];
      warm = parallel_dot(r_, r_) < b_norm * b_norm;
    }
    if (!warm) {
      std::fill(x_.begin(), x_.end(), 0.0);
      r_ = b;
    }
    precondition(r_, z_);
    p_ = z_;
    double rz = parallel_dot(r_, z_);
    const int limit = max_iterations_ > 0 ? max_iterations_ : 2 * pattern_.n;
    double residual = std::sqrt(parallel_dot(r_, r_)) / b_norm;
    int it = 0;
    while (residual > tolerance_ && it < limit) {
      multiply(p_, q_);
      const double pq = parallel_dot(p_, q_);
      if (!(pq > 0.0)) break;  // not positive definite along p (or p = 0): keep x
      const double alpha = rz / pq;
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          x_[i] += alpha * p_[i];
          r_[i] -= alpha * q_[i];
        }
      });
      ++it;
      residual = std::sqrt(parallel_dot(r_, r_)) / b_norm;
      if (residual <= tolerance_) break;
      precondition(r_, z_);
      const double rz_next = parallel_dot(r_, z_);
      const double beta = rz_next / rz;
      rz = rz_next;
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) p_[i] = z_[i] + beta * p_[i];
      });
    }
    stats_.last_iterations = it;
    stats_.last_residual = residual;
    stats_.total_iterations += it;
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isfinite(x_[i])) throw SolverError("pcg: solve produced a non-finite result");
    std::copy(x_.begin(), x_.end(), solution.begin());
    have_previous_ = true;
  }

  SolverStats stats() const override { return stats_; }

 private:
  void multiply(const std::vector<double>& v, std::vector<double>& out) const {
    tbb::parallel_for(tbb::blocked_range<int>(0, pattern_.n, 2048), [&](const tbb::blocked_range<int>& r) {
      for (int i = r.begin(); i < r.end(); ++i) {
        double s = 0.0;
        for (std::int64_t k = full_.start[i]; k < full_.start[i + 1]; ++k) s += value_[k] * v[full_.index[k]];
        out[i] = s;
      }
    });
  }
  using Block = Eigen::Matrix3d;
  struct Line {
    std::vector<int> blocks;  // along the line
    std::size_t offset = 0;   // of its first position in line_inverse_ / line_lower_
    bool ok = true;           // false: not positive definite, its blocks fall back to block Jacobi
  };

  // Lines of blocks from the given lines of unknowns (a line is cut where an index does
  // not start a 3 x 3 block).
  void build_lines() {
    families_.clear();
    covered_.clear();
    positions_ = 0;
    const int blocks = static_cast<int>(block_start_.size()) - 1;
    std::vector<int> block_at(pattern_.n, -1);
    for (int b = 0; b < blocks; ++b)
      if (block_start_[b + 1] - block_start_[b] == 3) block_at[block_start_[b]] = b;
    int count = 0;
    for (const auto& family : lines_in_) {
      auto& lines = families_.emplace_back();
      auto& covered = covered_.emplace_back(blocks, 0);
      for (const auto& in : family) {
        Line line;
        auto flush = [&] {
          if (line.blocks.size() >= 2) {
            line.offset = positions_;
            positions_ += line.blocks.size();
            for (int b : line.blocks) covered[b] = 1;
            lines.push_back(std::move(line));
            ++count;
          }
          line = Line{};
        };
        for (int i : in) {
          const int b = i >= 0 && i < pattern_.n ? block_at[i] : -1;
          if (b < 0 || covered[b]) {
            flush();
            continue;
          }
          line.blocks.push_back(b);
        }
        flush();
      }
    }
    line_inverse_.assign(positions_, Block::Zero());
    line_lower_.assign(positions_, Block::Zero());
    stats_.lines = count;
  }

  Block block_of(int bi, int bj) const {
    Block m = Block::Zero();
    for (int a = 0; a < 3; ++a) {
      const int row = block_start_[bi] + a;
      const auto begin = full_.index.begin() + full_.start[row], end = full_.index.begin() + full_.start[row + 1];
      auto it = std::lower_bound(begin, end, block_start_[bj]);
      for (; it != end && *it < block_start_[bj] + 3; ++it) m(a, *it - block_start_[bj]) = value_[it - full_.index.begin()];
    }
    return m;
  }

  // Block LDL^T along each line: S_0 = A_00, S_k = A_kk - E_k S_{k-1}^-1 E_k^T with
  // E_k = A_{k,k-1}; keeps S_k^-1 and E_k.
  void factor_lines() {
    for (auto& lines : families_)
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, lines.size(), 16), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t l = r.begin(); l < r.end(); ++l) {
          Line& line = lines[l];
          line.ok = true;
          Block s = block_of(line.blocks[0], line.blocks[0]);
          for (std::size_t k = 0; k < line.blocks.size() && line.ok; ++k) {
            if (k > 0) {
              const Block e = block_of(line.blocks[k], line.blocks[k - 1]);
              line_lower_[line.offset + k] = e;
              s = block_of(line.blocks[k], line.blocks[k]) - e * line_inverse_[line.offset + k - 1] * e.transpose();
            }
            const Eigen::LLT<Block> llt(s);
            line.ok = llt.info() == Eigen::Success;
            if (line.ok) line_inverse_[line.offset + k] = llt.solve(Block::Identity());
          }
        }
      });
    // A line that is not positive definite (not expected: its matrix is a principal
    // submatrix of a positive definite one) falls back to block Jacobi.
    for (std::size_t f = 0; f < families_.size(); ++f) {
      std::fill(covered_[f].begin(), covered_[f].end(), 0);
      for (const auto& line : families_[f])
        if (line.ok)
          for (int b : line.blocks) covered_[f][b] = 1;
    }
  }

  // z += the exact solve along one line of A_line z_line = r_line.
  void line_solve(const Line& line, const std::vector<double>& r, std::vector<double>& z,
                  std::vector<Eigen::Vector3d>& y) const {
    const std::size_t m = line.blocks.size(), o = line.offset;
    y.resize(m);
    for (std::size_t k = 0; k < m; ++k) {
      const int j = block_start_[line.blocks[k]];
      y[k] = Eigen::Vector3d(r[j], r[j + 1], r[j + 2]);
      if (k > 0) y[k] -= line_lower_[o + k] * (line_inverse_[o + k - 1] * y[k - 1]);
    }
    Eigen::Vector3d x = line_inverse_[o + m - 1] * y[m - 1];
    for (std::size_t k = m; k-- > 0;) {
      if (k + 1 < m) x = line_inverse_[o + k] * (y[k] - line_lower_[o + k + 1].transpose() * x);
      const int j = block_start_[line.blocks[k]];
      for (int a = 0; a < 3; ++a) z[j + a] += x[a];
    }
  }

  void precondition(const std::vector<double>& r, std::vector<double>& z) const {
    if (families_.empty()) {
      block_jacobi(r, z, false, nullptr);
      return;
    }
    std::fill(z.begin(), z.end(), 0.0);
    for (std::size_t f = 0; f < families_.size(); ++f) {
      const auto& lines = families_[f];
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, lines.size(), 16), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<Eigen::Vector3d> y;
        for (std::size_t l = range.begin(); l < range.end(); ++l)
          if (lines[l].ok) line_solve(lines[l], r, z, y);
      });
      block_jacobi(r, z, true, &covered_[f]);
    }
  }

  // Block Jacobi: z = D^-1 r, or z += D^-1 r on the blocks `skip` does not mark (or
  // whose line failed).
  void block_jacobi(const std::vector<double>& r, std::vector<double>& z, bool add, const std::vector<char>* skip) const {
    const int blocks = static_cast<int>(block_start_.size()) - 1;
    tbb::parallel_for(tbb::blocked_range<int>(0, blocks, 4096), [&](const tbb::blocked_range<int>& range) {
      for (int b = range.begin(); b < range.end(); ++b) {
        if (skip && (*skip)[b]) continue;
        const int j0 = block_start_[b], d = block_start_[b + 1] - j0;
        const double* inv = inverse_.data() + 9 * b;
        for (int c = 0; c < d; ++c) {
          double s = 0.0;
          for (int k = 0; k < d; ++k) s += inv[3 * k + c] * r[j0 + k];  // column-major, symmetric
          z[j0 + c] = add ? z[j0 + c] + s : s;
        }
      }
    });
  }

  double tolerance_;
  int max_iterations_;
  LineFamilies lines_in_;
  std::vector<std::vector<Line>> families_;
  std::vector<std::vector<char>> covered_;  // per family and block: on one of its lines
  std::vector<Block> line_inverse_, line_lower_;
  std::size_t positions_ = 0;
  SparsePattern pattern_;
  FullPattern full_;  // the CSR of both triangles: full_.start, full_.index
  std::vector<int> block_start_, diagonal_entry_;
  std::vector<double> value_, inverse_, x_, r_, z_, p_, q_;
  bool have_previous_ = false, ready_ = false;
  SolverStats stats_;
};

}  // namespace

std::unique_ptr<LinearSolver> make_pcg_solver(const SolverOptions& options) {
  return std::make_unique<PcgSolver>(options);
}

}  // namespace kappa::detail
