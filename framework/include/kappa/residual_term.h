#pragma once
// Terms written as residuals only: the author declares groups of R rows that share one
// support of at most N unknowns and writes ONE function template
//
//   template <class T>
//   void residual(const Context& c, int group, const T* in, T* out) const;
//
// `in[k]` is the value of x at the k-th index of the group's support (k < the support's
// size; entries beyond it are 0 and must not be read), `out[0..R)` receives the group's
// R residuals. The base evaluates it on Dual<N> (kappa/autodiff.h) seeded with the support
// values and fills the values and the R x support gradient: derivatives for free, checked
// by the generic suite (kappa/term_check.h) like hand-written ones. Plain doubles, the
// constants of the term (per group data, per-iteration constants computed in prepare() or
// refresh()) and the functions of kappa/autodiff.h (+ - * /, sqrt, abs, value()) mix with T.
//
// Two kinds of rows (docs/plugins.md, "Residual-only terms"):
// - ResidualTerm: any smooth residual (a length, a ratio, an angle). The rows are its
//   first-order expansion about the last refresh (kappa/linearized_term.h): the residual
//   is evaluated with its gradient once per refresh, evaluate() only applies the
//   expansion. The generic suite checks the gradient against finite differences of the
//   residual itself, so the residual must be one fixed function of x: its constants come
//   from the input (initialize(), Context::x_initial), not from the current x. Override
//   prepare(const Context&) for constants computed once per refresh before the groups.
// - QuadraticResidualTerm: a residual at most quadratic in x for fixed per-iteration
//   constants (the Term contract, kappa/term.h), evaluated exactly in every evaluate():
//   the rows are the residual itself, so a hand-written quadratic term can be re-expressed
//   without changing what the optimizer sees. Constants computed from the current x (a
//   vertex area) belong in refresh(); the quadratic check catches a residual of higher
//   degree.
//
// Supports of different sizes: N is the largest; a group declares any support of 1 .. N
// indices and the duals carry N partials whatever its size (padding), so the cost of a
// group is that of N unknowns. Keep N tight, or split a term whose supports vary widely
// into one term per size class. No heap allocation per group or row: the duals live on
// the stack (N * (R + support) doubles for the inputs and outputs).
//
// Use (CRTP):
//   class MyTerm final : public kappa::ResidualTerm<MyTerm, 6> {   // N = 6, R = 1
//    public:  // residual() is called by the base
//     void declare_rows(RowSetup& s) override { ... add_residual_group(s, {3 * a, ..., 3 * b + 2}); }
//     template <class T> void residual(const Context&, int group, const T* in, T* out) const { ... }
//   };
// declare_rows must declare every row through add_residual_group (R rows per group, in
// group order: row r belongs to group r / R). examples/weingarten/weingarten.cpp
// (edge_strain) and plugins/fairness/fairness.cpp (fairness_edge_length_autodiff) use them.
#include <kappa/autodiff.h>
#include <kappa/error.h>
#include <kappa/linearized_term.h>
#include <kappa/term.h>

#include <array>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>
#include <vector>

namespace kappa {

namespace detail {

// Residual and gradient of one group: `support` (n <= N entries) indexes c.x; writes the R
// values and the R x n gradient (row-major).
template <class Derived, int N, int R>
void residual_with_gradient(const Derived& term, const Context& c, int group, const int* support, int n,
                            double* values, double* gradients) {
  using D = Dual<N>;
  std::array<D, N> in;  // zero values and partials (Dual's initialisers); seeded in place
  for (int k = 0; k < n; ++k) {
    in[k].v = c.x[support[k]];
    in[k].d[k] = 1.0;
  }
  std::array<D, R> out;
  term.residual(c, group, in.data(), out.data());
  for (int r = 0; r < R; ++r) {
    values[r] = out[r].v;
    for (int k = 0; k < n; ++k) gradients[r * n + k] = out[r].d[k];
  }
}

// Throws InputError (set-up misuse) unless 1 <= size <= N.
inline void check_residual_support(const char* base, size_t size, int n) {
  if (size == 0 || size > static_cast<size_t>(n))
    throw InputError(std::string(base) + ": a group's support has " + std::to_string(size) +
                     " indices; it must have 1 to N = " + std::to_string(n) + " (the term's template argument)");
}

}  // namespace detail

// Smooth residuals, rows linearised at every refresh (see the top of this file).
template <class Derived, int N, int R = 1>
class ResidualTerm : public LinearizedTerm {
  static_assert(N >= 1 && R >= 1, "ResidualTerm<Derived, N, R>: N (support) and R (rows) must be positive");

 public:
  static constexpr int kSupport = N;
  static constexpr int kRows = R;

 protected:
  // Declares the R rows of the next group; returns its id (0, 1, ...), the `group`
  // argument of residual(). `vertex` attributes the rows' energy (RowSetup::add_row).
  int add_residual_group(RowSetup& s, std::span<const int> support, int vertex = -1) {
    detail::check_residual_support("ResidualTerm", support.size(), N);
    return add_linearized_group(s, support, R, vertex);
  }
  int add_residual_group(RowSetup& s, std::initializer_list<int> support, int vertex = -1) {
    return add_residual_group(s, std::span<const int>(support.begin(), support.size()), vertex);
  }

  void linearize(const Context& c, int group, std::span<double> values, double* gradients) const override {
    const auto support = group_support(group);
    detail::residual_with_gradient<Derived, N, R>(static_cast<const Derived&>(*this), c, group, support.data(),
                                                  static_cast<int>(support.size()), values.data(), gradients);
  }
};

// Residuals at most quadratic in x, evaluated exactly in every evaluate() (see the top).
template <class Derived, int N, int R = 1>
class QuadraticResidualTerm : public Term {
  static_assert(N >= 1 && R >= 1, "QuadraticResidualTerm<Derived, N, R>: N (support) and R (rows) must be positive");

 public:
  static constexpr int kSupport = N;
  static constexpr int kRows = R;

  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    if (begin >= end) return;
    std::array<double, R> values;
    std::array<double, R * N> gradients;
    for (int g = begin / R; g <= (end - 1) / R; ++g) {
      const int n = size_[g];
      detail::residual_with_gradient<Derived, N, R>(static_cast<const Derived&>(*this), c, g,
                                                    support_.data() + static_cast<std::int64_t>(g) * N, n,
                                                    values.data(), gradients.data());
      for (int k = 0; k < R; ++k) {
        const int row = g * R + k;
        if (row < begin || row >= end) continue;
        out.residual(row) = values[k];
        double* gradient = out.gradient(row);
        for (int j = 0; j < n; ++j) gradient[j] = gradients[k * n + j];
      }
    }
  }

 protected:
  // As ResidualTerm::add_residual_group.
  int add_residual_group(RowSetup& s, std::span<const int> support, int vertex = -1) {
    detail::check_residual_support("QuadraticResidualTerm", support.size(), N);
    for (int k = 0; k < R; ++k) s.add_row(support, vertex);
    const int g = static_cast<int>(size_.size());
    size_.push_back(static_cast<int>(support.size()));
    support_.insert(support_.end(), support.begin(), support.end());
    support_.resize(static_cast<size_t>(g + 1) * N, 0);  // padding, never read
    return g;
  }
  int add_residual_group(RowSetup& s, std::initializer_list<int> support, int vertex = -1) {
    return add_residual_group(s, std::span<const int>(support.begin(), support.size()), vertex);
  }
  int num_groups() const { return static_cast<int>(size_.size()); }

 private:
  std::vector<int> support_;  // N entries per group (the first size_[g] used)
  std::vector<int> size_;
};

}  // namespace kappa
