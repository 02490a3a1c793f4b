#pragma once
// Forward-mode automatic differentiation for rows written as plain functions: a Dual<N>
// carries a value and its N partial derivatives, and arithmetic propagates both
// exactly (to rounding). A term writes its residual once as a template over the scalar
// type, evaluates it on Dual<N> seeded with the row's support values (variable(i, x)),
// and reads the gradient off the result: derivatives for free, checked by the generic
// suite like hand-written ones (docs/plugins.md).
#include <array>
#include <cmath>

namespace kappa {

template <int N>
struct Dual {
  double v = 0.0;
  std::array<double, N> d{};

  Dual() = default;
  Dual(double value) : v(value) {}  // NOLINT: constants mix with duals
  // The i-th of N independent variables, with value x.
  static Dual variable(int i, double x) {
    Dual r(x);
    r.d[i] = 1.0;
    return r;
  }

  Dual& operator+=(const Dual& b) {
    v += b.v;
    for (int i = 0; i < N; ++i) d[i] += b.d[i];
    return *this;
  }
  Dual& operator-=(const Dual& b) {
    v -= b.v;
    for (int i = 0; i < N; ++i) d[i] -= b.d[i];
    return *this;
  }
  Dual& operator*=(const Dual& b) {
    for (int i = 0; i < N; ++i) d[i] = d[i] * b.v + v * b.d[i];
    v *= b.v;
    return *this;
  }
  Dual& operator/=(const Dual& b) {
    const double inv = 1.0 / b.v, q = v * inv;
    for (int i = 0; i < N; ++i) d[i] = (d[i] - q * b.d[i]) * inv;
    v = q;
    return *this;
  }
  Dual& operator*=(double s) {
    v *= s;
    for (double& x : d) x *= s;
    return *this;
  }
};

template <int N> Dual<N> operator+(Dual<N> a, const Dual<N>& b) { return a += b; }
template <int N> Dual<N> operator-(Dual<N> a, const Dual<N>& b) { return a -= b; }
template <int N> Dual<N> operator*(Dual<N> a, const Dual<N>& b) { return a *= b; }
template <int N> Dual<N> operator/(Dual<N> a, const Dual<N>& b) { return a /= b; }
template <int N> Dual<N> operator+(Dual<N> a, double b) { a.v += b; return a; }
template <int N> Dual<N> operator+(double b, Dual<N> a) { a.v += b; return a; }
template <int N> Dual<N> operator-(Dual<N> a, double b) { a.v -= b; return a; }
template <int N> Dual<N> operator-(double b, const Dual<N>& a) { return Dual<N>(b) - a; }
template <int N> Dual<N> operator*(Dual<N> a, double b) { return a *= b; }
template <int N> Dual<N> operator*(double b, Dual<N> a) { return a *= b; }
template <int N> Dual<N> operator/(Dual<N> a, double b) { return a *= 1.0 / b; }
template <int N> Dual<N> operator/(double b, const Dual<N>& a) { return Dual<N>(b) / a; }
template <int N> Dual<N> operator-(Dual<N> a) { return a *= -1.0; }

template <int N> Dual<N> sqrt(const Dual<N>& a) {
  Dual<N> r(std::sqrt(a.v));
  const double s = r.v > 0 ? 0.5 / r.v : 0.0;
  for (int i = 0; i < N; ++i) r.d[i] = s * a.d[i];
  return r;
}
template <int N> Dual<N> abs(const Dual<N>& a) { return a.v < 0 ? -a : a; }

// The value of a double or a dual, for branches and comparisons.
inline double value(double x) { return x; }
template <int N> double value(const Dual<N>& x) { return x.v; }

// Second-order forward mode: a value, its gradient and its (symmetric) Hessian with
// respect to N independent variables, propagated exactly through + - * / sqrt atan2.
// For energy elements (Term::evaluate_elements) whose exact Hessian is wanted without
// writing it by hand; the generic suite checks both against finite differences.
template <int N>
struct Dual2 {
  double v = 0.0;
  std::array<double, N> g{};
  std::array<double, N * N> h{};

  Dual2() = default;
  Dual2(double value) : v(value) {}  // NOLINT: constants mix with duals
  static Dual2 variable(int i, double x) {
    Dual2 r(x);
    r.g[i] = 1.0;
    return r;
  }
  // f(this) for a scalar function with f(v) = f0, f'(v) = f1, f''(v) = f2 (chain rule).
  Dual2 apply(double f0, double f1, double f2) const {
    Dual2 r(f0);
    for (int i = 0; i < N; ++i) r.g[i] = f1 * g[i];
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) r.h[i * N + j] = f1 * h[i * N + j] + f2 * g[i] * g[j];
    return r;
  }
};

template <int N> Dual2<N> operator+(Dual2<N> a, const Dual2<N>& b) {
  a.v += b.v;
  for (int i = 0; i < N; ++i) a.g[i] += b.g[i];
  for (int i = 0; i < N * N; ++i) a.h[i] += b.h[i];
  return a;
}
template <int N> Dual2<N> operator*(double s, Dual2<N> a) {
  a.v *= s;
  for (double& x : a.g) x *= s;
  for (double& x : a.h) x *= s;
  return a;
}
template <int N> Dual2<N> operator-(const Dual2<N>& a, const Dual2<N>& b) { return a + (-1.0) * b; }
template <int N> Dual2<N> operator*(const Dual2<N>& a, const Dual2<N>& b) {
  Dual2<N> r(a.v * b.v);
  for (int i = 0; i < N; ++i) r.g[i] = a.g[i] * b.v + a.v * b.g[i];
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j)
      r.h[i * N + j] = a.h[i * N + j] * b.v + a.v * b.h[i * N + j] + a.g[i] * b.g[j] + a.g[j] * b.g[i];
  return r;
}
template <int N> Dual2<N> operator/(const Dual2<N>& a, const Dual2<N>& b) {
  return a * b.apply(1.0 / b.v, -1.0 / (b.v * b.v), 2.0 / (b.v * b.v * b.v));
}
template <int N> Dual2<N> sqrt(const Dual2<N>& a) {
  const double s = std::sqrt(a.v);
  return a.apply(s, s > 0 ? 0.5 / s : 0.0, s > 0 ? -0.25 / (s * a.v) : 0.0);
}
// atan2(y, x) with its exact first and second derivatives in (x, y).
template <int N> Dual2<N> atan2(const Dual2<N>& y, const Dual2<N>& x) {
  const double r2 = x.v * x.v + y.v * y.v, r4 = r2 * r2;
  const double tx = -y.v / r2, ty = x.v / r2;
  const double txx = 2 * x.v * y.v / r4, tyy = -txx, txy = (y.v * y.v - x.v * x.v) / r4;
  Dual2<N> r(std::atan2(y.v, x.v));
  for (int i = 0; i < N; ++i) r.g[i] = tx * x.g[i] + ty * y.g[i];
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j)
      r.h[i * N + j] = tx * x.h[i * N + j] + ty * y.h[i * N + j] + txx * x.g[i] * x.g[j] +
                       tyy * y.g[i] * y.g[j] + txy * (x.g[i] * y.g[j] + y.g[i] * x.g[j]);
  return r;
}
template <int N> double value(const Dual2<N>& x) { return x.v; }

}  // namespace kappa
