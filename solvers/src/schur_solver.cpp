// Local elimination before the global solve: groups of unknowns (e.g. the three
// components of one face normal) whose block of the matrix is coupled to no other
// eliminated group (chosen greedily, larger groups first) are eliminated with their own small dense Cholesky factor; the remaining unknowns are
// solved by the wrapped back end on the Schur complement
//   S = H_RR - sum_g C_g^T D_g^{-1} C_g,
// with D_g the group's diagonal block and C_g its coupling to the retained unknowns.
// The pattern of S is fixed by the pattern of H, so S is analysed once, like H would be.
#include <kappa/error.h>
#include <kappa/linear_solver.h>

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <numeric>

#include "solver_detail.h"

namespace kappa {
namespace {

constexpr int kMaxGroupSize = 16;

class SchurSolver final : public LinearSolver {
 public:
  SchurSolver(const SolverOptions& options, std::vector<int> group)
      : options_(options), inner_(make_linear_solver(options)), group_(std::move(group)) {
    if (options.eliminate != "auto" && options.eliminate != "always" && options.eliminate != "never")
      throw SolverError(fmt::format("unknown elimination policy '{}'; valid: auto, always, never", options.eliminate));
  }

  std::string name() const override { return inner_->name(); }
  void set_lines(LineFamilies lines) override { lines_ = std::move(lines); }

  void analyze(const SparsePattern& h) override {
    detail::validate_pattern(h);
    if (static_cast<int>(group_.size()) != h.n)
      throw SolverError(fmt::format("schur: {} group entries for a {} x {} matrix", group_.size(), h.n, h.n));
    direct_.reset();
    if (options_.eliminate == "never") {
      use_direct(h);
      return;
    }
    n_ = h.n;
    h_nnz_ = h.nnz();

    // Dense ids of the candidate groups, then disqualify groups coupled to another group
    // or too large for a dense local factor.
    std::vector<int> dense(n_, -1);
    {
      std::vector<int> ids(group_);
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      ids.erase(ids.begin(), std::lower_bound(ids.begin(), ids.end(), 0));
      for (int k = 0; k < n_; ++k)
        if (group_[k] >= 0) dense[k] = static_cast<int>(std::lower_bound(ids.begin(), ids.end(), group_[k]) - ids.begin());
      const int count = static_cast<int>(ids.size());
      std::vector<int> size(count, 0);
      for (int k = 0; k < n_; ++k)
        if (dense[k] >= 0) ++size[dense[k]];
      // Groups coupled to each other cannot both be eliminated: choose greedily, larger
      // groups first (they remove more unknowns), among those of at most kMaxGroupSize.
      std::vector<std::pair<int, int>> coupled;
      for (int j = 0; j < n_; ++j)
        for (int e = h.col_start[j] + 1; e < h.col_start[j + 1]; ++e) {
          const int gi = dense[h.row_index[e]], gj = dense[j];
          if (gi >= 0 && gj >= 0 && gi != gj) coupled.emplace_back(gi, gj), coupled.emplace_back(gj, gi);
        }
      std::sort(coupled.begin(), coupled.end());
      coupled.erase(std::unique(coupled.begin(), coupled.end()), coupled.end());
      std::vector<int> adj_start(count + 1, 0);
      for (const auto& c : coupled) ++adj_start[c.first + 1];
      std::partial_sum(adj_start.begin(), adj_start.end(), adj_start.begin());
      std::vector<int> order(count);
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return size[a] > size[b]; });
      std::vector<char> chosen(count, 0), bad(count, 1);
      for (int g : order) {
        if (size[g] > kMaxGroupSize) continue;
        bool free = true;
        for (int k = adj_start[g]; k < adj_start[g + 1] && free; ++k) free = !chosen[coupled[k].second];
        if (free) chosen[g] = 1, bad[g] = 0;
      }
      for (int k = 0; k < n_; ++k)
        if (dense[k] >= 0 && bad[dense[k]]) dense[k] = -1;
      // Renumber the surviving groups 0 .. G-1 in order of their first unknown.
      std::vector<int> renumber(ids.size(), -1);
      int groups = 0;
      for (int k = 0; k < n_; ++k)
        if (dense[k] >= 0) {
          if (renumber[dense[k]] < 0) renumber[dense[k]] = groups++;
          dense[k] = renumber[dense[k]];
        }
      groups_ = groups;
    }
    of_ = dense;

    // Retained unknowns and the members of each group (CSR, ascending).
    reduced_of_.assign(n_, -1);
    retained_.clear();
    member_start_.assign(groups_ + 1, 0);
    position_.assign(n_, -1);
    for (int k = 0; k < n_; ++k) {
      if (of_[k] < 0) {
        reduced_of_[k] = static_cast<int>(retained_.size());
        retained_.push_back(k);
      } else {
        ++member_start_[of_[k] + 1];
      }
    }
    std::partial_sum(member_start_.begin(), member_start_.end(), member_start_.begin());
    members_.assign(member_start_.back(), 0);
    {
      std::vector<int> fill(member_start_.begin(), member_start_.end() - 1);
      for (int k = 0; k < n_; ++k)
        if (of_[k] >= 0) {
          position_[k] = fill[of_[k]] - member_start_[of_[k]];
          members_[fill[of_[k]]++] = k;
        }
    }

    // Retained neighbours of each group (reduced indices, CSR, ascending, unique).
    std::vector<std::pair<int, int>> links;  // (group, reduced neighbour)
    for (int j = 0; j < n_; ++j)
      for (int e = h.col_start[j] + 1; e < h.col_start[j + 1]; ++e) {
        const int i = h.row_index[e];
        if (of_[i] >= 0 && of_[j] < 0) links.emplace_back(of_[i], reduced_of_[j]);
        if (of_[j] >= 0 && of_[i] < 0) links.emplace_back(of_[j], reduced_of_[i]);
      }
    std::sort(links.begin(), links.end());
    links.erase(std::unique(links.begin(), links.end()), links.end());
    neighbor_start_.assign(groups_ + 1, 0);
    for (const auto& l : links) ++neighbor_start_[l.first + 1];
    std::partial_sum(neighbor_start_.begin(), neighbor_start_.end(), neighbor_start_.begin());
    neighbors_.resize(links.size());
    for (size_t k = 0; k < links.size(); ++k) neighbors_[k] = links[k].second;

    // Per group: offsets of its D (packed lower, d(d+1)/2), C and X (d x q, row-major).
    d_start_.assign(groups_ + 1, 0);
    c_start_.assign(groups_ + 1, 0);
    pair_start_.assign(groups_ + 1, 0);
    for (int g = 0; g < groups_; ++g) {
      const std::int64_t d = members(g), q = neighbors(g);
      d_start_[g + 1] = d_start_[g] + d * (d + 1) / 2;
      c_start_[g + 1] = c_start_[g] + d * q;
      pair_start_[g + 1] = pair_start_[g] + q * (q + 1) / 2;
    }
    d_index_.assign(d_start_.back(), -1);
    c_index_.assign(c_start_.back(), -1);

    // The pattern of S: H_RR plus every pair of neighbours of a group.
    std::vector<std::vector<int>> rows(retained_.size());
    std::vector<std::pair<std::int64_t, int>> rr;  // (H entry, reduced column) for H_RR entries
    for (int j = 0; j < n_; ++j)
      for (std::int64_t e = h.col_start[j]; e < h.col_start[j + 1]; ++e) {
        const int i = h.row_index[e];
        if (of_[i] < 0 && of_[j] < 0) {
          rows[reduced_of_[j]].push_back(reduced_of_[i]);
          rr.emplace_back(e, reduced_of_[j]);
        } else if (of_[i] >= 0 && of_[i] == of_[j]) {
          const int a = position_[i], b = position_[j];  // a >= b
          d_index_[d_start_[of_[i]] + packed(std::max(a, b), std::min(a, b))] = e;
        } else if (of_[i] >= 0 && of_[j] < 0) {
          c_index_[c_index_of(of_[i], position_[i], reduced_of_[j])] = e;
        } else if (of_[j] >= 0 && of_[i] < 0) {
          c_index_[c_index_of(of_[j], position_[j], reduced_of_[i])] = e;
        }
      }
    for (int g = 0; g < groups_; ++g)
      for (int a = neighbor_start_[g]; a < neighbor_start_[g + 1]; ++a)
        for (int b = a; b < neighbor_start_[g + 1]; ++b) rows[neighbors_[a]].push_back(neighbors_[b]);
    s_.n = static_cast<int>(retained_.size());
    s_.col_start.assign(s_.n + 1, 0);
    s_.row_index.clear();
    for (int c = 0; c < s_.n; ++c) {
      auto& r = rows[c];
      std::sort(r.begin(), r.end());
      r.erase(std::unique(r.begin(), r.end()), r.end());
      s_.row_index.insert(s_.row_index.end(), r.begin(), r.end());
      s_.col_start[c + 1] = static_cast<int>(s_.row_index.size());
      std::vector<int>().swap(r);
    }
    auto s_entry = [&](int row, int col) {
      const auto begin = s_.row_index.begin() + s_.col_start[col], end = s_.row_index.begin() + s_.col_start[col + 1];
      return static_cast<std::int64_t>(std::lower_bound(begin, end, row) - s_.row_index.begin());
    };
    rr_map_.clear();
    for (const auto& [e, c] : rr) rr_map_.emplace_back(e, s_entry(reduced_of_[h.row_index[e]], c));
    pair_index_.assign(pair_start_.back(), 0);
    for (int g = 0; g < groups_; ++g) {
      std::int64_t p = pair_start_[g];
      for (int a = neighbor_start_[g]; a < neighbor_start_[g + 1]; ++a)
        for (int b = a; b < neighbor_start_[g + 1]; ++b) pair_index_[p++] = s_entry(neighbors_[b], neighbors_[a]);
    }

    if (!lines_.empty()) inner_->set_lines(reduced_lines());
    s_values_.assign(s_.nnz(), 0.0);
    l_.assign(d_start_.back(), 0.0);
    x_.assign(c_start_.back(), 0.0);
    g_reduced_.assign(s_.n, 0.0);
    x_reduced_.assign(s_.n, 0.0);
    y_.assign(members_.size(), 0.0);
    inner_->analyze(s_);
    factor_valid_ = false;
    if (options_.eliminate == "auto" && s_.n < n_ && options_.name == "pcg") {
      // No factor to compare: the Schur complement is the smaller, better-conditioned system.
    } else if (options_.eliminate == "auto" && s_.n < n_) {
      // Eliminating can also add fill (the eliminated unknowns' neighbours become a
      // clique): keep the cheaper of the two analyses.
      auto full = make_linear_solver(options_);
      if (!lines_.empty()) full->set_lines(lines_);
      full->analyze(h);
      // nnz(L) decides: it predicted the measured factorisation times of the classes
      // (docs/architecture.md) where CHOLMOD's flop count did not.
      const SolverStats a = inner_->stats(), b = full->stats();
      const bool cheaper = a.factor_nnz > 0 && b.factor_nnz > 0 && a.factor_nnz < b.factor_nnz;
      if (!cheaper) direct_ = std::move(full);
    } else if (s_.n == n_) {
      use_direct(h);
    }
  }

  FactorResult factorize(std::span<const double> values) override {
    if (direct_) return direct_->factorize(values);
    if (n_ < 0) throw SolverError("schur: factorize() before analyze()");
    if (static_cast<std::int64_t>(values.size()) != h_nnz_)
      throw SolverError(fmt::format("schur: {} values for a pattern with {} entries", values.size(), h_nnz_));
    factor_valid_ = false;
    std::fill(s_values_.begin(), s_values_.end(), 0.0);
    for (const auto& [e, s] : rr_map_) s_values_[s] += values[e];
    double local[kMaxGroupSize * (kMaxGroupSize + 1) / 2];
    for (int g = 0; g < groups_; ++g) {
      const int d = members(g), q = neighbors(g);
      for (int k = 0; k < d * (d + 1) / 2; ++k) {
        const std::int64_t e = d_index_[d_start_[g] + k];
        local[k] = e >= 0 ? values[e] : 0.0;
      }
      if (!cholesky(local, d)) {
        FactorResult r;
        r.ok = false;
        r.message = fmt::format("a locally eliminated block (unknowns {}..{}) is not positive definite",
                                members_[member_start_[g]], members_[member_start_[g + 1] - 1]);
        return r;
      }
      std::copy(local, local + d * (d + 1) / 2, l_.begin() + d_start_[g]);
      // X = L^{-1} C, column by column (C is d x q, row-major like X).
      double* x = x_.data() + c_start_[g];
      for (int k = 0; k < d * q; ++k) {
        const std::int64_t e = c_index_[c_start_[g] + k];
        x[k] = e >= 0 ? values[e] : 0.0;
      }
      for (int c = 0; c < q; ++c) forward(local, d, x + c, q);
      // S -= X^T X on the group's neighbour pairs.
      std::int64_t p = pair_start_[g];
      for (int a = 0; a < q; ++a)
        for (int b = a; b < q; ++b) {
          double dot = 0.0;
          for (int m = 0; m < d; ++m) dot += x[m * q + a] * x[m * q + b];
          s_values_[pair_index_[p++]] -= dot;
        }
    }
    const FactorResult r = inner_->factorize(s_values_);
    factor_valid_ = r.ok;
    return r;
  }

  void solve(std::span<const double> rhs, std::span<double> solution) override {
    if (direct_) return direct_->solve(rhs, solution);
    if (!factor_valid_) throw SolverError("schur: solve() without a successful factorize()");
    for (int r = 0; r < s_.n; ++r) g_reduced_[r] = rhs[retained_[r]];
    for (int g = 0; g < groups_; ++g) {
      const int d = members(g), q = neighbors(g);
      double* y = y_.data() + member_start_[g];  // L^{-1} g_e, kept for the second pass
      local_rhs(g, rhs, y);
      forward(l_.data() + d_start_[g], d, y, 1);
      const double* x = x_.data() + c_start_[g];
      for (int c = 0; c < q; ++c) {
        double v = 0.0;
        for (int m = 0; m < d; ++m) v += x[m * q + c] * y[m];
        g_reduced_[neighbors_[neighbor_start_[g] + c]] -= v;
      }
    }
    inner_->solve(g_reduced_, x_reduced_);
    for (int r = 0; r < s_.n; ++r) solution[retained_[r]] = x_reduced_[r];
    for (int g = 0; g < groups_; ++g) {
      const int d = members(g), q = neighbors(g);
      double* y = y_.data() + member_start_[g];
      const double* l = l_.data() + d_start_[g];
      const double* x = x_.data() + c_start_[g];
      for (int m = 0; m < d; ++m)
        for (int c = 0; c < q; ++c) y[m] -= x[m * q + c] * x_reduced_[neighbors_[neighbor_start_[g] + c]];
      backward(l, d, y);
      for (int m = 0; m < d; ++m) solution[members_[member_start_[g] + m]] = y[m];
    }
  }

  SolverStats stats() const override {
    if (direct_) return direct_->stats();
    SolverStats s = inner_->stats();
    s.eliminated = n_ - s_.n;
    return s;
  }

 private:
  int members(int g) const { return member_start_[g + 1] - member_start_[g]; }
  int neighbors(int g) const { return neighbor_start_[g + 1] - neighbor_start_[g]; }
  static int packed(int row, int col) { return row * (row + 1) / 2 + col; }  // row >= col
  std::int64_t c_index_of(int g, int member, int reduced) const {
    const auto begin = neighbors_.begin() + neighbor_start_[g], end = neighbors_.begin() + neighbor_start_[g + 1];
    const int c = static_cast<int>(std::lower_bound(begin, end, reduced) - begin);
    return c_start_[g] + static_cast<std::int64_t>(member) * neighbors(g) + c;
  }
  void local_rhs(int g, std::span<const double> rhs, double* y) const {
    for (int m = 0; m < members(g); ++m) y[m] = rhs[members_[member_start_[g] + m]];
  }
  // In-place Cholesky of a packed lower d x d matrix; false unless positive definite.
  static bool cholesky(double* a, int d) {
    for (int j = 0; j < d; ++j) {
      double diag = a[packed(j, j)];
      for (int k = 0; k < j; ++k) diag -= a[packed(j, k)] * a[packed(j, k)];
      if (!(diag > 0.0) || !std::isfinite(diag)) return false;
      const double ljj = std::sqrt(diag);
      a[packed(j, j)] = ljj;
      for (int i = j + 1; i < d; ++i) {
        double v = a[packed(i, j)];
        for (int k = 0; k < j; ++k) v -= a[packed(i, k)] * a[packed(j, k)];
        a[packed(i, j)] = v / ljj;
      }
    }
    return true;
  }
  // v <- L^{-1} v for the vector v[0], v[stride], ..., v[(d-1) stride].
  static void forward(const double* l, int d, double* v, int stride) {
    for (int i = 0; i < d; ++i) {
      double s = v[i * stride];
      for (int k = 0; k < i; ++k) s -= l[packed(i, k)] * v[k * stride];
      v[i * stride] = s / l[packed(i, i)];
    }
  }
  // v <- L^{-T} v.
  static void backward(const double* l, int d, double* v) {
    for (int i = d - 1; i >= 0; --i) {
      double s = v[i];
      for (int k = i + 1; k < d; ++k) s -= l[packed(k, i)] * v[k];
      v[i] = s / l[packed(i, i)];
    }
  }

  // No elimination: the back end on the whole matrix.
  void use_direct(const SparsePattern& h) {
    direct_ = make_linear_solver(options_);
    if (!lines_.empty()) direct_->set_lines(lines_);
    direct_->analyze(h);
  }
  // The lines in the numbering of the Schur complement; a block with an eliminated
  // unknown (not expected: lines are of vertex coordinates) cuts its line.
  LineFamilies reduced_lines() const {
    LineFamilies out;
    for (const auto& family : lines_) {
      auto& f = out.emplace_back();
      for (const auto& line : family) {
        std::vector<int> piece;
        for (int i : line) {
          const bool kept = i >= 0 && i + 2 < n_ && of_[i] < 0 && of_[i + 1] < 0 && of_[i + 2] < 0 &&
                            reduced_of_[i + 1] == reduced_of_[i] + 1 && reduced_of_[i + 2] == reduced_of_[i] + 2;
          if (kept) {
            piece.push_back(reduced_of_[i]);
            continue;
          }
          if (piece.size() >= 2) f.push_back(piece);
          piece.clear();
        }
        if (piece.size() >= 2) f.push_back(piece);
      }
    }
    return out;
  }

  SolverOptions options_;
  LineFamilies lines_;
  std::unique_ptr<LinearSolver> inner_, direct_;
  std::vector<int> group_;
  int n_ = -1, groups_ = 0;
  std::int64_t h_nnz_ = 0;
  std::vector<int> of_, reduced_of_, retained_, position_;
  std::vector<int> member_start_, members_, neighbor_start_, neighbors_;
  std::vector<std::int64_t> d_start_, c_start_, pair_start_, d_index_, c_index_, pair_index_;
  std::vector<std::pair<std::int64_t, std::int64_t>> rr_map_;
  SparsePattern s_;
  std::vector<double> s_values_, l_, x_, g_reduced_, x_reduced_, y_;
  bool factor_valid_ = false;
};

}  // namespace

std::unique_ptr<LinearSolver> make_schur_solver(const SolverOptions& options, std::vector<int> group) {
  return std::make_unique<SchurSolver>(options, std::move(group));
}

}  // namespace kappa
