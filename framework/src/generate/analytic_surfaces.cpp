// Meshes of surfaces with closed-form curvature (contract and formulas:
// kappa/analytic_surfaces.h). Regular triangulations come from the generator
// (kappa/generate.h); random and CVT-like ones from points relaxed by Lloyd iterations and
// triangulated by a convex hull (analytic_surfaces_hull.cpp) or a 2D Delaunay
// triangulation in a chart (generate_disc.cpp).
#include <kappa/analytic_surfaces.h>

#include <kappa/error.h>
#include <kappa/generate.h>
#include <kappa/geometry.h>

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <utility>

namespace kappa {
namespace detail {
// generate_disc.cpp: counter-clockwise Delaunay triangles of points in the plane.
std::vector<std::array<int, 3>> delaunay_triangles(const std::vector<Eigen::Vector2d>& points);
// analytic_surfaces_hull.cpp: the triangles of the convex hull.
std::vector<std::array<int, 3>> convex_hull_triangles(const std::vector<Vec3>& points);
}  // namespace detail

namespace {


class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return double(engine_() >> 11) * 0x1.0p-53; }  // [0, 1), 53 bits
  double normal() {                                                   // Box-Muller
    double u = 0;
    while (u <= 0) u = uniform();
    return std::sqrt(-2 * std::log(u)) * std::cos(2 * std::numbers::pi * uniform());
  }

 private:
  std::mt19937_64 engine_;
};

using Vec2 = Eigen::Vector2d;
using Triangles = std::vector<std::array<int, 3>>;

// A surface: its implicit function's gradient and Hessian (curvatures), area-uniform
// samples, a retraction onto it, and how its points are triangulated.
class Surface {
 public:
  virtual ~Surface() = default;
  virtual void implicit(const Vec3& p, Vec3& grad, Eigen::Matrix3d& hess) const = 0;
  virtual Vec3 sample(Random& random) const = 0;
  virtual Vec3 project(const Vec3& p) const = 0;
  virtual double area() const = 0;
  // Convex closed surfaces are triangulated by the convex hull, the others in a chart.
  virtual bool convex() const { return false; }
  virtual Vec2 chart(const Vec3&) const { return Vec2::Zero(); }
  // Periods of the chart coordinates (0: not periodic).
  virtual Vec2 period() const { return Vec2::Zero(); }
  // Fixed boundary vertices of an open surface, spaced about h apart.
  virtual std::vector<Vec3> border(double) const { return {}; }
  // Keeps a relaxed interior point of an open surface inside its domain, at least
  // `margin` from the border (no sliver triangles along the fixed boundary vertices).
  virtual Vec3 clamp(const Vec3& p, double) const { return p; }
  // The regular triangulation with about `vertices` vertices.
  virtual GeneratedMesh regular(int vertices) const = 0;
};

GeneratedMesh generated(const std::string& shape, std::map<std::string, double> params) {
  ShapeSpec spec;
  spec.shape = shape;
  spec.params = std::move(params);
  return generate(spec);
}

int icosphere_subdivisions(int vertices) {
  int best = 0;
  double best_ratio = INFINITY;
  for (int s = 0; s <= 9; ++s) {
    const double v = 2 + 10 * std::pow(4.0, s);
    const double ratio = std::abs(std::log(v / vertices));
    if (ratio < best_ratio) {
      best_ratio = ratio;
      best = s;
    }
  }
  return best;
}

class Sphere final : public Surface {
 public:
  void implicit(const Vec3& p, Vec3& grad, Eigen::Matrix3d& hess) const override {
    grad = 2 * p;
    hess = 2 * Eigen::Matrix3d::Identity();
  }
  Vec3 sample(Random& random) const override {
    Vec3 g;
    do g = Vec3(random.normal(), random.normal(), random.normal());
    while (g.norm() < 1e-6);
    return radius_ * g.normalized();
  }
  Vec3 project(const Vec3& p) const override { return radius_ * p.normalized(); }
  double area() const override { return 4 * std::numbers::pi * radius_ * radius_; }
  bool convex() const override { return true; }
  GeneratedMesh regular(int vertices) const override {
    return generated("sphere", {{"radius", radius_}, {"subdivisions", icosphere_subdivisions(vertices)}});
  }

 private:
  double radius_ = 1;
};

class Ellipsoid final : public Surface {
 public:
  void implicit(const Vec3& p, Vec3& grad, Eigen::Matrix3d& hess) const override {
    const Vec3 inv2 = axes_.cwiseProduct(axes_).cwiseInverse();
    grad = 2 * p.cwiseProduct(inv2);
    hess = (2 * inv2).asDiagonal();
  }
  // A point s of the unit sphere maps to D s (D = diag(a, b, c)), which stretches the area
  // at s by det(D) |D^-1 s|: accept s with probability |D^-1 s| min(a, b, c).
  Vec3 sample(Random& random) const override {
    for (;;) {
      Vec3 g(random.normal(), random.normal(), random.normal());
      if (g.norm() < 1e-6) continue;
      const Vec3 s = g.normalized();
      if (random.uniform() < s.cwiseQuotient(axes_).norm() * axes_.minCoeff()) return s.cwiseProduct(axes_);
    }
  }
  Vec3 project(const Vec3& p) const override { return p / p.cwiseQuotient(axes_).norm(); }
  double area() const override {  // Thomsen's approximation (1% at most): only for spacing
    const double q = 1.6075, a = std::pow(axes_.x(), q), b = std::pow(axes_.y(), q), c = std::pow(axes_.z(), q);
    return 4 * std::numbers::pi * std::pow((a * b + a * c + b * c) / 3, 1 / q);
  }
  bool convex() const override { return true; }
  GeneratedMesh regular(int vertices) const override {
    GeneratedMesh g = generated("sphere", {{"radius", 1.0}, {"subdivisions", icosphere_subdivisions(vertices)}});
    for (Vec3& p : g.soup.points) p = p.cwiseProduct(axes_);
    return g;
  }

 private:
  Vec3 axes_{1.0, 0.75, 0.5};
};

class Torus final : public Surface {
 public:
  // F = (rho - R)^2 + z^2 - r^2, rho = |(x, y)|.
  void implicit(const Vec3& p, Vec3& grad, Eigen::Matrix3d& hess) const override {
    const double rho = std::hypot(p.x(), p.y()), q = rho - big_;
    const Eigen::Vector2d e(p.x() / rho, p.y() / rho);
    grad = Vec3(2 * q * e.x(), 2 * q * e.y(), 2 * p.z());
    hess.setZero();
    const Eigen::Matrix2d block =
        2 * e * e.transpose() + 2 * q * (Eigen::Matrix2d::Identity() - e * e.transpose()) / rho;
    hess.topLeftCorner<2, 2>() = block;
    hess(2, 2) = 2;
  }
  Vec3 sample(Random& random) const override {
    const double u = 2 * std::numbers::pi * random.uniform();
    double v;
    do v = 2 * std::numbers::pi * random.uniform();
    while (random.uniform() * (big_ + small_) > big_ + small_ * std::cos(v));
    return point(u, v);
  }
  Vec3 project(const Vec3& p) const override {
    const double rho = std::hypot(p.x(), p.y());
    const Vec3 centre(big_ * p.x() / rho, big_ * p.y() / rho, 0);
    return centre + small_ * (p - centre).normalized();
  }
  double area() const override { return 4 * std::numbers::pi * std::numbers::pi * big_ * small_; }
  // Conformal coordinates: u and w(v) = integral of r / (R + r cos v) dv, so that the
  // metric is (R + r cos v)^2 (du^2 + dw^2) and Delaunay triangles in (u, w) are well
  // shaped on the surface.
  Vec2 chart(const Vec3& p) const override {
    const double rho = std::hypot(p.x(), p.y());
    double u = std::atan2(p.y(), p.x());
    if (u < 0) u += 2 * std::numbers::pi;
    const double v = std::atan2(p.z(), rho - big_);  // (-pi, pi]
    const double s = std::sqrt(big_ * big_ - small_ * small_);
    double w = 2 * small_ / s * std::atan(std::sqrt((big_ - small_) / (big_ + small_)) * std::tan(v / 2));
    if (w < 0) w += period().y();
    return {u, w};
  }
  Vec2 period() const override {
    return {2 * std::numbers::pi, 2 * std::numbers::pi * small_ / std::sqrt(big_ * big_ - small_ * small_)};
  }
  GeneratedMesh regular(int vertices) const override {
    const int rings = std::max(3, static_cast<int>(std::lround(std::sqrt(vertices / 2.5))));
    const int segments = static_cast<int>(std::lround(2.5 * rings));
    return generated("torus", {{"R", big_}, {"r", small_}, {"segments", segments}, {"rings", rings}});
  }

 private:
  Vec3 point(double u, double v) const {
    return {(big_ + small_ * std::cos(v)) * std::cos(u), (big_ + small_ * std::cos(v)) * std::sin(u),
            small_ * std::sin(v)};
  }
  double big_ = 1, small_ = 0.4;
};

class Saddle final : public Surface {
 public:
  // F = z - a (x^2 - y^2): grad F points towards +z.
  void implicit(const Vec3& p, Vec3& grad, Eigen::Matrix3d& hess) const override {
    grad = Vec3(-2 * a_ * p.x(), 2 * a_ * p.y(), 1);
    hess = Vec3(-2 * a_, 2 * a_, 0).asDiagonal();
  }
  Vec3 sample(Random& random) const override {
    const double half = size_ / 2, slope_max = std::sqrt(1 + 8 * a_ * a_ * half * half);
    for (;;) {
      const double x = size_ * (random.uniform() - 0.5), y = size_ * (random.uniform() - 0.5);
      if (random.uniform() * slope_max < std::sqrt(1 + 4 * a_ * a_ * (x * x + y * y))) return lift(x, y);
    }
  }
  Vec3 project(const Vec3& p) const override { return lift(p.x(), p.y()); }
  double area() const override {  // midpoint rule, 200 x 200 cells
    const int n = 200;
    double sum = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const double x = size_ * ((i + 0.5) / n - 0.5), y = size_ * ((j + 0.5) / n - 0.5);
        sum += std::sqrt(1 + 4 * a_ * a_ * (x * x + y * y));
      }
    return sum * size_ * size_ / (n * n);
  }
  Vec2 chart(const Vec3& p) const override { return {p.x(), p.y()}; }
  std::vector<Vec3> border(double h) const override {
    const int n = std::max(2, static_cast<int>(std::lround(size_ / h)));
    std::vector<Vec3> out;
    const double half = size_ / 2;
    for (int side = 0; side < 4; ++side)
      for (int k = 0; k < n; ++k) {
        const double t = -half + size_ * k / n;  // corners once each
        const double x = side == 0 ? t : side == 1 ? half : side == 2 ? -t : -half;
        const double y = side == 0 ? -half : side == 1 ? t : side == 2 ? half : -t;
        out.push_back(lift(x, y));
      }
    return out;
  }
  Vec3 clamp(const Vec3& p, double margin) const override {
    const double lim = 0.5 * size_ - margin;
    return lift(std::clamp(p.x(), -lim, lim), std::clamp(p.y(), -lim, lim));
  }
  GeneratedMesh regular(int vertices) const override {
    const int n = std::max(3, static_cast<int>(std::lround(std::sqrt(vertices))));
    return generated("saddle", {{"size", size_}, {"n", n}, {"a", a_}});
  }

 private:
  Vec3 lift(double x, double y) const { return {x, y, a_ * (x * x - y * y)}; }
  double a_ = 1, size_ = 1;
};

class Cylinder final : public Surface {
 public:
  void implicit(const Vec3& p, Vec3& grad, Eigen::Matrix3d& hess) const override {
    grad = Vec3(2 * p.x(), 2 * p.y(), 0);
    hess = Vec3(2, 2, 0).asDiagonal();
  }
  Vec3 sample(Random& random) const override {
    const double t = 2 * std::numbers::pi * random.uniform();
    return {radius_ * std::cos(t), radius_ * std::sin(t), height_ * (random.uniform() - 0.5)};
  }
  Vec3 project(const Vec3& p) const override {
    const double rho = std::hypot(p.x(), p.y());
    return {radius_ * p.x() / rho, radius_ * p.y() / rho, p.z()};
  }
  double area() const override { return 2 * std::numbers::pi * radius_ * height_; }
  Vec2 chart(const Vec3& p) const override {  // (R theta, z): an isometry
    double t = std::atan2(p.y(), p.x());
    if (t < 0) t += 2 * std::numbers::pi;
    return {radius_ * t, p.z()};
  }
  Vec2 period() const override { return {2 * std::numbers::pi * radius_, 0}; }
  std::vector<Vec3> border(double h) const override {
    const int n = std::max(3, static_cast<int>(std::lround(2 * std::numbers::pi * radius_ / h)));
    std::vector<Vec3> out;
    for (int end = 0; end < 2; ++end)
      for (int k = 0; k < n; ++k) {
        const double t = 2 * std::numbers::pi * (k + 0.5 * end) / n;
        out.emplace_back(radius_ * std::cos(t), radius_ * std::sin(t), height_ * (end - 0.5));
      }
    return out;
  }
  Vec3 clamp(const Vec3& p, double margin) const override {
    const double lim = 0.5 * height_ - margin;
    return {p.x(), p.y(), std::clamp(p.z(), -lim, lim)};
  }
  GeneratedMesh regular(int vertices) const override {
    // Staggered rings with spacing sqrt(3)/2 times the chord: near-equilateral triangles.
    const int segments = std::max(6, static_cast<int>(std::lround(std::sqrt(vertices * 2 * std::numbers::pi * radius_ /
                                                                               (height_ * std::sqrt(0.75))))));
    const double chord = 2 * radius_ * std::sin(std::numbers::pi / segments);
    const int rings = std::max(3, static_cast<int>(std::lround(height_ / (chord * std::sqrt(0.75)))) + 1);
    return generated("cylinder", {{"radius", radius_}, {"height", height_}, {"segments", segments}, {"rings", rings}});
  }

 private:
  double radius_ = 0.5, height_ = 2;
};

std::unique_ptr<Surface> make_surface(const std::string& name) {
  if (name == "sphere") return std::make_unique<Sphere>();
  if (name == "ellipsoid") return std::make_unique<Ellipsoid>();
  if (name == "torus") return std::make_unique<Torus>();
  if (name == "saddle") return std::make_unique<Saddle>();
  if (name == "cylinder") return std::make_unique<Cylinder>();
  return nullptr;
}

// Triangles of `points`: the convex hull (oriented by the outward direction from the
// origin, the centre of the convex surfaces) or the Delaunay triangulation in the chart,
// periodic directions handled by copies of the points near the chart's borders and by
// keeping each triangle whose centroid lies in the fundamental domain.
Triangles triangulate(const Surface& surface, const std::vector<Vec3>& points) {
  Triangles out;
  if (surface.convex()) {
    out = detail::convex_hull_triangles(points);
    for (auto& t : out) {
      const Vec3 &a = points[t[0]], &b = points[t[1]], &c = points[t[2]];
      if ((b - a).cross(c - a).dot(a + b + c) < 0) std::swap(t[1], t[2]);
    }
    return out;
  }
  const Vec2 period = surface.period();
  std::vector<Vec2> uv(points.size());
  for (size_t i = 0; i < points.size(); ++i) uv[i] = surface.chart(points[i]);
  std::vector<Vec2> extended = uv;
  std::vector<int> original(points.size());
  for (size_t i = 0; i < points.size(); ++i) original[i] = static_cast<int>(i);
  // Copies within a quarter period of a border, shifted by one period (both directions
  // periodic: also the corner copies).
  for (size_t i = 0; i < points.size(); ++i) {
    for (int sx = -1; sx <= 1; ++sx)
      for (int sy = -1; sy <= 1; ++sy) {
        if (sx == 0 && sy == 0) continue;
        if ((sx != 0 && period.x() == 0) || (sy != 0 && period.y() == 0)) continue;
        const Vec2 q = uv[i] + Vec2(sx * period.x(), sy * period.y());
        const bool near_x = period.x() == 0 || (q.x() > -0.25 * period.x() && q.x() < 1.25 * period.x());
        const bool near_y = period.y() == 0 || (q.y() > -0.25 * period.y() && q.y() < 1.25 * period.y());
        if (near_x && near_y) {
          extended.push_back(q);
          original.push_back(static_cast<int>(i));
        }
      }
  }
  for (const auto& t : detail::delaunay_triangles(extended)) {
    const Vec2 c = (extended[t[0]] + extended[t[1]] + extended[t[2]]) / 3;
    if (period.x() > 0 && !(c.x() >= 0 && c.x() < period.x())) continue;
    if (period.y() > 0 && !(c.y() >= 0 && c.y() < period.y())) continue;
    out.push_back({original[t[0]], original[t[1]], original[t[2]]});
  }
  return out;
}

// One Lloyd iteration: each free vertex moves to the centroid of its Voronoi cell within
// the triangulation, summed over its triangles as the signed quads (vertex, midpoint of
// the next edge, circumcentre, midpoint of the previous edge), then back onto the surface.
void lloyd_step(const Surface& surface, std::vector<Vec3>& points, const Triangles& triangles,
                const std::vector<unsigned char>& fixed, double margin) {
  std::vector<Vec3> moment(points.size(), Vec3::Zero());
  std::vector<double> mass(points.size(), 0.0);
  for (const auto& t : triangles) {
    const Vec3 &a = points[t[0]], &b = points[t[1]], &c = points[t[2]];
    const Vec3 u = b - a, v = c - a, w = u.cross(v);
    const double w2 = w.squaredNorm();
    if (!(w2 > 0)) continue;
    const Vec3 centre = a + (u.squaredNorm() * v.cross(w) + v.squaredNorm() * w.cross(u)) / (2 * w2);
    const Vec3 n = w / std::sqrt(w2);
    for (int k = 0; k < 3; ++k) {
      const Vec3& p = points[t[k]];
      const Vec3 next = 0.5 * (p + points[t[(k + 1) % 3]]), prev = 0.5 * (p + points[t[(k + 2) % 3]]);
      const double a1 = 0.5 * (next - p).cross(centre - p).dot(n);
      const double a2 = 0.5 * (centre - p).cross(prev - p).dot(n);
      moment[t[k]] += a1 * (p + next + centre) / 3 + a2 * (p + centre + prev) / 3;
      mass[t[k]] += a1 + a2;
    }
  }
  for (size_t i = 0; i < points.size(); ++i)
    if (!fixed[i] && mass[i] > 0) {
      // A centroid outside the margin keeps the old point: clamping it would put the
      // points of neighbouring cells on the same spot (a corner of the saddle's square),
      // and the Delaunay triangulation rejects coinciding points.
      const Vec3 c = surface.project(moment[i] / mass[i]);
      if (surface.clamp(c, margin) == c) points[i] = c;
    }
}

double mean_edge(const std::vector<Vec3>& points, const Triangles& triangles) {
  std::vector<std::pair<int, int>> edges;
  edges.reserve(3 * triangles.size());
  for (const auto& t : triangles)
    for (int k = 0; k < 3; ++k) edges.emplace_back(std::minmax(t[k], t[(k + 1) % 3]));
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  double sum = 0;
  for (const auto& [i, j] : edges) sum += (points[i] - points[j]).norm();
  return edges.empty() ? 0.0 : sum / static_cast<double>(edges.size());
}

}  // namespace

const std::vector<std::string>& analytic_surface_names() {
  static const std::vector<std::string> names = {"sphere", "ellipsoid", "torus", "saddle", "cylinder"};
  return names;
}

const std::vector<std::string>& analytic_sampling_names() {
  static const std::vector<std::string> names = {"regular", "random", "cvt"};
  return names;
}

AnalyticMesh analytic_mesh(const AnalyticMeshSpec& spec) {
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
    return out;
  };
  const auto surface = make_surface(spec.surface);
  if (!surface)
    throw InputError(fmt::format("analytic surface: unknown surface '{}' (valid: {})", spec.surface,
                                 join(analytic_surface_names())));
  const auto& samplings = analytic_sampling_names();
  if (std::find(samplings.begin(), samplings.end(), spec.sampling) == samplings.end())
    throw InputError(fmt::format("analytic surface: unknown sampling '{}' (valid: {})", spec.sampling,
                                 join(samplings)));
  if (spec.vertices < 50 || spec.vertices > 20000000)
    throw InputError(fmt::format("analytic surface: vertices must be in [50, 2e7], got {}", spec.vertices));
  if (spec.relax < -1) throw InputError(fmt::format("analytic surface: relax must be >= 0 (-1: default), got {}", spec.relax));
  if (!(spec.noise >= 0) || !std::isfinite(spec.noise))
    throw InputError(fmt::format("analytic surface: noise must be finite and >= 0, got {}", spec.noise));

  AnalyticMesh out;
  std::vector<Vec3> points;
  Triangles triangles;
  int relax = 0;
  if (spec.sampling == "regular") {
    GeneratedMesh g = surface->regular(spec.vertices);
    points = g.soup.points;
    out.boundary = g.boundary;
    for (int f = 0; f < g.soup.num_faces(); ++f) {
      const int b = g.soup.face_offsets[f];
      triangles.push_back({g.soup.face_vertices[b], g.soup.face_vertices[b + 1], g.soup.face_vertices[b + 2]});
    }
  } else {
    relax = spec.relax >= 0 ? spec.relax : (spec.sampling == "cvt" ? 50 : 3);
    Random random(spec.seed);
    const double spacing = std::sqrt(2 * surface->area() / spec.vertices / std::sqrt(3.0));
    points = surface->border(spacing);
    out.boundary.assign(points.size(), 1);
    const int interior = std::max(10, spec.vertices - static_cast<int>(points.size()));
    for (int i = 0; i < interior; ++i) {
      // Samples outside the margin are drawn again (clamping them could make two coincide).
      Vec3 q = surface->sample(random);
      while (surface->clamp(q, 0.5 * spacing) != q) q = surface->sample(random);
      points.push_back(q);
      out.boundary.push_back(0);
    }
    triangles = triangulate(*surface, points);
    for (int it = 0; it < relax; ++it) {
      lloyd_step(*surface, points, triangles, out.boundary, 0.5 * spacing);
      triangles = triangulate(*surface, points);
    }
  }
  const int nv = static_cast<int>(points.size());
  out.normal.resize(nv);
  out.k1.resize(nv);
  out.k2.resize(nv);
  for (int v = 0; v < nv; ++v) {
    Vec3 grad;
    Eigen::Matrix3d hess;
    surface->implicit(points[v], grad, hess);
    const double g = grad.norm();
    const Vec3 n = grad / g;
    Vec3 t1, t2;
    tangent_basis(n, t1, t2);
    Eigen::Matrix2d s;
    s << t1.dot(hess * t1), t1.dot(hess * t2), t2.dot(hess * t1), t2.dot(hess * t2);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(s / g, Eigen::EigenvaluesOnly);
    out.normal[v] = n;
    out.k1[v] = es.eigenvalues()(1);
    out.k2[v] = es.eigenvalues()(0);
  }
  const double h = mean_edge(points, triangles);
  if (spec.noise > 0) {
    Random random(spec.seed ^ 0x9e3779b97f4a7c15ULL);
    for (int v = 0; v < nv; ++v)
      if (!out.boundary[v]) points[v] += spec.noise * h * random.normal() * out.normal[v];
  }
  out.soup.points = std::move(points);
  for (const auto& t : triangles) out.soup.add_face({t[0], t[1], t[2]});
  out.description = fmt::format("{} {} ({} Lloyd iterations): {} vertices, {} triangles, mean edge {:.4g}",
                                spec.surface, spec.sampling, relax, nv, triangles.size(), h);
  if (spec.noise > 0) out.description += fmt::format("; normal noise {} h (seed {})", spec.noise, spec.seed);
  return out;
}

}  // namespace kappa
