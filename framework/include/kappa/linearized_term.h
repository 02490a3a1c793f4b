#pragma once
// Rows that are smooth functions of x but not polynomials (a mean curvature from the
// area gradient over the vertex area, a curvature fitted to a neighbourhood): the term
// computes, at every refresh, each row's value r0 and exact gradient J0 at the current
// x0, and its rows are the first-order expansion r0 + J0 (x - x0). That is linear in x
// for the per-iteration constants (r0, J0, x0), as the Term contract asks, and exact to
// first order at x0, so a Gauss-Newton step on these rows is the Gauss-Newton step of
// the smooth function. The generic suite checks J0 against finite differences of the
// function itself (re-linearised at the displaced points), not only of the expansion.
//
// Rows come in groups that share one support (e.g. the three components of a vector of
// one vertex); a group is linearised by one call.
#include <kappa/term.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstdint>
#include <span>
#include <vector>

namespace kappa {

class LinearizedTerm : public Term {
 public:
  bool linearized() const override { return true; }

  void refresh(const Context& c) override {
    prepare(c);
    const int groups = static_cast<int>(group_row_.size()) - 1;
    tbb::parallel_for(tbb::blocked_range<int>(0, groups, 32), [&](const tbb::blocked_range<int>& range) {
      for (int g = range.begin(); g < range.end(); ++g)
        linearize(c, g, std::span<double>(value_.data() + group_row_[g], group_rows(g)),
                  gradient_.data() + gradient_start_[g]);
    });
    for (size_t k = 0; k < support_.size(); ++k) x0_[k] = c.x[support_[k]];
  }
  void initialize(const Context& c, std::span<double>) override { refresh(c); }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int g = group_of_row_[r];
      const auto s0 = support_start_[g], n = support_start_[g + 1] - s0;
      const double* j = gradient_.data() + gradient_start_[g] + (r - group_row_[g]) * n;
      double v = value_[r];
      double* out_g = out.gradient(r);
      for (std::int64_t k = 0; k < n; ++k) {
        v += j[k] * (c.x[support_[s0 + k]] - x0_[s0 + k]);
        out_g[k] = j[k];
      }
      out.residual(r) = v;
    }
  }

 protected:
  // Declares `rows` rows (as RowSetup::add_row) with one support; returns the group id.
  int add_linearized_group(RowSetup& s, std::span<const int> support, int rows, int vertex = -1) {
    for (int k = 0; k < rows; ++k) {
      s.add_row(support, vertex);
      group_of_row_.push_back(static_cast<int>(group_row_.size()) - 1);
    }
    const int g = static_cast<int>(group_row_.size()) - 1;
    support_.insert(support_.end(), support.begin(), support.end());
    support_start_.push_back(static_cast<std::int64_t>(support_.size()));
    gradient_start_.push_back(gradient_start_.back() + static_cast<std::int64_t>(rows) * support.size());
    group_row_.push_back(group_row_.back() + rows);
    value_.resize(group_row_.back(), 0.0);
    gradient_.resize(gradient_start_.back(), 0.0);
    x0_.resize(support_.size(), 0.0);
    return g;
  }
  // Called once per refresh, before the groups are linearised.
  virtual void prepare(const Context&) {}
  // The values of group g's rows at c.x and their exact gradients, row after row, each
  // at the group's support in the declared order (rows x support, row-major). Called
  // concurrently for different groups.
  virtual void linearize(const Context& c, int group, std::span<double> values, double* gradients) const = 0;
  int group_rows(int g) const { return group_row_[g + 1] - group_row_[g]; }
  std::span<const int> group_support(int g) const {
    return {support_.data() + support_start_[g], static_cast<size_t>(support_start_[g + 1] - support_start_[g])};
  }

 private:
  std::vector<int> group_row_{0}, group_of_row_;
  std::vector<std::int64_t> support_start_{0}, gradient_start_{0};
  std::vector<int> support_;
  std::vector<double> value_, gradient_, x0_;
};

}  // namespace kappa
