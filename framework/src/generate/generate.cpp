// The thesis's example-shape generator (contract and formulas: kappa/generate.h).
// Builders return positions, faces, boundary flags and, where the parametrisation
// gives one, the analytic unit normal of each vertex (used by the perturbation).
#include <kappa/error.h>
#include <kappa/generate.h>

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <numbers>
#include <random>
#include <unordered_map>

namespace kappa {
namespace detail {
// generate_disc.cpp (the one CGAL translation unit of the generator).
std::vector<std::array<int, 3>> delaunay_triangles(const std::vector<Eigen::Vector2d>& points);
}  // namespace detail

namespace {

// Largest number of vertices a spec may ask for (guards against typos like rings=1e9).
constexpr double kMaxVertices = 2e7;

// What a builder returns; `normals` holds unit analytic normals, a zero vector where
// none is known (the perturbation then uses the mesh vertex normal).
struct Shape {
  PolygonSoup soup;
  std::vector<unsigned char> boundary;
  std::vector<Vec3> normals;

  int add_vertex(const Vec3& p, const Vec3& n, bool on_boundary) {
    soup.points.push_back(p);
    normals.push_back(n);
    boundary.push_back(on_boundary ? 1 : 0);
    return static_cast<int>(soup.points.size()) - 1;
  }
  // PolygonSoup::add_face without depending on mesh.cpp.
  void add_face(std::initializer_list<int> vertices) {
    soup.face_vertices.insert(soup.face_vertices.end(), vertices.begin(), vertices.end());
    soup.face_offsets.push_back(static_cast<int>(soup.face_vertices.size()));
  }
};

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& name : names) out += (out.empty() ? "" : ", ") + name;
  return out;
}

// The parameters of one shape: the given values over the defaults, with checks that
// name the shape and the parameter.
class Params {
 public:
  Params(const ShapeInfo& info, const std::map<std::string, double>& given) : info_(info) {
    for (const auto& [given_name, value] : given) {
      const std::string& name = given_name;  // (clang 14, the fuzz build, cannot capture a binding)
      bool known = std::any_of(info.params.begin(), info.params.end(),
                               [&](const auto& p) { return p.first == name; });
      if (!known) {
        std::vector<std::string> valid;
        for (const auto& p : info.params) valid.push_back(p.first);
        throw InputError(fmt::format("generate: unknown parameter '{}' for shape '{}' (valid: {})", name,
                                     info.name, join_names(valid)));
      }
      if (!std::isfinite(value))
        throw InputError(fmt::format("generate: {}: parameter '{}' is not finite", info.name, name));
    }
    for (const auto& [name, fallback] : info.params) {
      auto it = given.find(name);
      values_[name] = it == given.end() ? fallback : it->second;
    }
  }

  const std::string& shape() const { return info_.name; }
  bool has(const std::string& name) const { return values_.count(name) != 0; }
  double value(const std::string& name) const { return values_.at(name); }

  [[noreturn]] void fail(const std::string& name, const std::string& requirement) const {
    throw InputError(fmt::format("generate: {}: parameter '{}' must be {}, got {}", info_.name, name,
                                 requirement, value(name)));
  }
  double positive(const std::string& name) const {
    double v = value(name);
    if (!(v > 0)) fail(name, "> 0");
    return v;
  }
  double non_negative(const std::string& name) const {
    double v = value(name);
    if (v < 0) fail(name, ">= 0");
    return v;
  }
  double in_range(const std::string& name, double lo, double hi) const {  // [lo, hi]
    double v = value(name);
    if (v < lo || v > hi) fail(name, fmt::format("in [{}, {}]", lo, hi));
    return v;
  }
  int count(const std::string& name, int min) const {
    double v = value(name);
    if (v != std::floor(v) || v < min || v > kMaxVertices)
      fail(name, fmt::format("a whole number >= {}", min));
    return static_cast<int>(v);
  }
  bool flag(const std::string& name) const {
    double v = value(name);
    if (v != 0 && v != 1) fail(name, "0 or 1");
    return v == 1;
  }
  void check_size(double vertices) const {
    if (vertices > kMaxVertices)
      throw InputError(fmt::format("generate: {}: {} vertices requested, more than the limit {}", info_.name,
                                   vertices, kMaxVertices));
  }

  std::string summary() const {
    std::string out;
    for (const auto& [name, fallback] : info_.params)
      out += fmt::format("{}{}={}", out.empty() ? "" : " ", name, value(name));
    return out;
  }

 private:
  const ShapeInfo& info_;
  std::map<std::string, double> values_;
};

// ---------------------------------------------------------------------------------
// Patterns shared by several shapes.

// One ring of a surface of revolution: profile point (rho, z) and its derivative
// (drho, dz) along the profile parameter, which increases with the ring index.
struct ProfilePoint {
  double rho, z, drho, dz;
};

// Rings of `segments` vertices around the z axis; vertex (ring i, j) has index
// i * segments + j at angle 2 pi (j + o_i) / segments with o_i = 1/2 on odd rings in
// triangle mode (staggered; a shape with the parameter "stagger" = 0 keeps the rings
// aligned and splits each quad along its diagonal a0-b1), else 0. Faces are counter-clockwise in (angle, profile
// parameter), so their normals point away from the axis when dz > 0. The first and
// last ring are the boundary. Analytic normal: (dz cos, dz sin, -drho) normalised.
Shape revolution(const Params& params, bool quad, const std::function<ProfilePoint(int ring, int rings)>& profile) {
  const int segments = params.count("segments", 3);
  const int rings = params.count("rings", 2);
  const bool stagger = !quad && (!params.has("stagger") || params.flag("stagger"));
  params.check_size(double(segments) * rings);
  Shape shape;
  for (int i = 0; i < rings; ++i) {
    const ProfilePoint q = profile(i, rings);
    const double offset = (stagger && i % 2 == 1) ? 0.5 : 0.0;
    for (int j = 0; j < segments; ++j) {
      const double angle = 2 * std::numbers::pi * (j + offset) / segments;
      const double c = std::cos(angle), s = std::sin(angle);
      shape.add_vertex({q.rho * c, q.rho * s, q.z}, Vec3(q.dz * c, q.dz * s, -q.drho).normalized(),
                       i == 0 || i == rings - 1);
    }
  }
  for (int i = 0; i + 1 < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const int jn = (j + 1) % segments;
      const int a0 = i * segments + j, a1 = i * segments + jn;
      const int b0 = (i + 1) * segments + j, b1 = (i + 1) * segments + jn;
      if (quad) {
        shape.add_face({a0, a1, b1, b0});
      } else if (!stagger) {
        shape.add_face({a0, a1, b1});
        shape.add_face({a0, b1, b0});
      } else if (i % 2 == 0) {  // upper ring turned by +1/2: b0 lies between a0 and a1
        shape.add_face({a0, a1, b0});
        shape.add_face({b0, a1, b1});
      } else {  // lower ring turned by +1/2: b1 lies between a0 and a1
        shape.add_face({a0, a1, b1});
        shape.add_face({a0, b1, b0});
      }
    }
  }
  return shape;
}

// Uniform parameter of ring i of n in [lo, hi], with exact end values.
double ring_parameter(int i, int n, double lo, double hi) {
  if (i == 0) return lo;
  if (i == n - 1) return hi;
  return lo + (hi - lo) * i / (n - 1);
}

// nu x nv vertices, index i * nv + j, from `point(i, j)` -> {position, normal}.
// Faces are counter-clockwise in (i, j) (normal along d/di x d/dj); triangles split
// each cell along the diagonal (i, j)-(i+1, j+1). A periodic direction wraps around
// (its last grid line connects to the first); the non-periodic border is boundary.
Shape grid(const Params& params, int nu, int nv, bool periodic_u, bool periodic_v, bool quad,
           const std::function<std::pair<Vec3, Vec3>(int i, int j)>& point) {
  params.check_size(double(nu) * nv);
  Shape shape;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      auto [p, n] = point(i, j);
      bool border = (!periodic_u && (i == 0 || i == nu - 1)) || (!periodic_v && (j == 0 || j == nv - 1));
      shape.add_vertex(p, n, border);
    }
  const int cells_u = periodic_u ? nu : nu - 1, cells_v = periodic_v ? nv : nv - 1;
  for (int i = 0; i < cells_u; ++i)
    for (int j = 0; j < cells_v; ++j) {
      const int in = (i + 1) % nu, jn = (j + 1) % nv;
      const int v00 = i * nv + j, v10 = in * nv + j, v11 = in * nv + jn, v01 = i * nv + jn;
      if (quad) {
        shape.add_face({v00, v10, v11, v01});
      } else {
        shape.add_face({v00, v10, v11});
        shape.add_face({v00, v11, v01});
      }
    }
  return shape;
}

// The radial disc pattern: a centre vertex (index 0) and rings k = 1..rings of 6k
// vertices, vertex m of ring k at angle 2 pi m / (6k) with index 1 + 3k(k-1) + m.
// `point(k, angle)` gives {position, normal}. Consecutive rings are zipped by angle
// into 6(2k-1) triangles, counter-clockwise seen from the side where rings turn
// counter-clockwise. The outer ring is the boundary.
Shape radial_disc(const Params& params, int rings, const std::function<std::pair<Vec3, Vec3>(int k, double angle)>& point) {
  params.check_size(1 + 3.0 * rings * (rings + 1));
  Shape shape;
  auto [p0, n0] = point(0, 0.0);
  shape.add_vertex(p0, n0, rings == 0);
  auto start = [](int k) { return k == 0 ? 0 : 1 + 3 * k * (k - 1); };
  auto size = [](int k) { return k == 0 ? 1 : 6 * k; };
  for (int k = 1; k <= rings; ++k)
    for (int m = 0; m < 6 * k; ++m) {
      auto [p, n] = point(k, 2 * std::numbers::pi * m / (6 * k));
      shape.add_vertex(p, n, k == rings);
    }
  for (int k = 1; k <= rings; ++k) {
    const int n_in = size(k - 1), n_out = size(k), s_in = start(k - 1), s_out = start(k);
    // Both rings have a vertex at angle 0; the centre (n_in = 1) never advances.
    int i = n_in == 1 ? 1 : 0, j = 0;
    while (i < n_in || j < n_out) {
      const int in0 = s_in + i % n_in, out0 = s_out + j % n_out;
      // Advance on the ring whose next vertex comes first (exact: compare
      // (j+1)/n_out with (i+1)/n_in; ties advance the outer ring).
      const bool advance_outer = j < n_out && (i == n_in || int64_t(j + 1) * n_in <= int64_t(i + 1) * n_out);
      if (advance_outer) {
        shape.add_face({in0, out0, s_out + (j + 1) % n_out});
        ++j;
      } else {
        shape.add_face({in0, out0, s_in + (i + 1) % n_in});
        ++i;
      }
    }
  }
  return shape;
}

// ---------------------------------------------------------------------------------
// The shapes.

Shape make_cylinder(const Params& p, const ShapeSpec& spec) {
  const double radius = p.positive("radius"), height = p.positive("height");
  return revolution(p, spec.quad, [&](int i, int n) {
    return ProfilePoint{radius, ring_parameter(i, n, -height / 2, height / 2), 0.0, 1.0};
  });
}

Shape make_bulgy_cylinder(const Params& p, const ShapeSpec& spec) {
  const double radius = p.positive("radius"), height = p.positive("height"), bulge = p.value("bulge");
  if (bulge <= -1) p.fail("bulge", "> -1");
  return revolution(p, spec.quad, [&](int i, int n) {
    const double z = ring_parameter(i, n, -height / 2, height / 2);
    const bool end = i == 0 || i == n - 1;  // cos(+-pi/2) is not exactly 0 in doubles
    const double c = end ? 0.0 : std::cos(std::numbers::pi * z / height);
    const double s = std::sin(std::numbers::pi * z / height);
    return ProfilePoint{radius * (1 + bulge * c), z, -radius * bulge * std::numbers::pi / height * s, 1.0};
  });
}

Shape make_catenoid(const Params& p, const ShapeSpec& spec) {
  const double a = p.positive("a"), height = p.positive("height");
  return revolution(p, spec.quad, [&](int i, int n) {
    const double z = ring_parameter(i, n, -height / 2, height / 2);
    return ProfilePoint{a * std::cosh(z / a), z, std::sinh(z / a), 1.0};
  });
}

Shape make_hyperboloid(const Params& p, const ShapeSpec& spec) {
  const double radius = p.positive("radius"), waist = p.positive("waist"), height = p.positive("height");
  if (waist >= radius) p.fail("waist", fmt::format("< radius ({})", radius));
  const double slope2 = (radius * radius - waist * waist) / (height * height / 4);  // r^2 = w^2 + slope2 z^2
  return revolution(p, spec.quad, [&](int i, int n) {
    const double z = ring_parameter(i, n, -height / 2, height / 2);
    const bool end = i == 0 || i == n - 1;
    const double rho = end ? radius : std::sqrt(waist * waist + slope2 * z * z);
    return ProfilePoint{rho, z, slope2 * z / rho, 1.0};
  });
}

Shape make_cone(const Params& p, const ShapeSpec& spec) {
  const double radius = p.positive("radius"), top = p.positive("top_radius"), height = p.positive("height");
  return revolution(p, spec.quad, [&](int i, int n) {
    const double z = ring_parameter(i, n, -height / 2, height / 2);
    const double rho = i == 0 ? radius : i == n - 1 ? top : radius + (top - radius) * (z + height / 2) / height;
    return ProfilePoint{rho, z, (top - radius) / height, 1.0};
  });
}

Shape make_tractricoid(const Params& p, const ShapeSpec& spec) {
  const double a = p.positive("a"), u_min = p.positive("u_min"), u_max = p.value("u_max");
  if (u_max <= u_min) p.fail("u_max", fmt::format("> u_min ({})", u_min));
  auto z_of = [&](double u) { return a * (u - std::tanh(u)); };
  const double z_mid = (z_of(u_min) + z_of(u_max)) / 2;
  // Arc length of the tractrix from the cusp: s(u) = a ln cosh u, so u(s) = acosh(e^(s/a)).
  const double s_min = a * std::log(std::cosh(u_min)), s_max = a * std::log(std::cosh(u_max));
  return revolution(p, spec.quad, [&](int i, int n) {
    const double s = ring_parameter(i, n, s_min, s_max);
    const double u = i == 0 ? u_min : i == n - 1 ? u_max : std::acosh(std::exp(s / a));
    const double sech = 1 / std::cosh(u), tanh = std::tanh(u);
    return ProfilePoint{a * sech, z_of(u) - z_mid, -a * sech * tanh, a * tanh * tanh};
  });
}

Shape make_helicoid(const Params& p, const ShapeSpec& spec) {
  const double width = p.positive("width"), turns = p.positive("turns"), pitch = p.positive("pitch");
  const int nu = p.count("nu", 2), nv = p.count("nv", 2);
  const double c = pitch / (2 * std::numbers::pi);
  return grid(p, nu, nv, false, false, spec.quad, [&](int i, int j) {
    const double u = ring_parameter(i, nu, -width / 2, width / 2);
    const double v = ring_parameter(j, nv, -std::numbers::pi * turns, std::numbers::pi * turns);
    const Vec3 x(u * std::cos(v), u * std::sin(v), c * v);
    const Vec3 n = Vec3(c * std::sin(v), -c * std::cos(v), u).normalized();  // d/du x d/dv
    return std::pair{x, n};
  });
}

Shape make_disc(const Params& p, const ShapeSpec& spec) {
  const double radius = p.positive("radius");
  const int rings = p.count("rings", 1);
  const bool delaunay = p.flag("delaunay");
  const double jitter = p.value("jitter");
  if (jitter < 0 || jitter >= 1) p.fail("jitter", "in [0, 1)");
  if (jitter > 0 && !delaunay) p.fail("jitter", "0 unless delaunay = 1");
  Shape shape = radial_disc(p, rings, [&](int k, double angle) {
    const double r = k == rings ? radius : radius * k / rings;
    return std::pair{Vec3(r * std::cos(angle), r * std::sin(angle), 0.0), Vec3(0, 0, 1)};
  });
  if (!delaunay) return shape;

  // Same points (interior ones jittered), faces from the Delaunay triangulation. The
  // jitter keeps interior points strictly inside the boundary polygon (see header).
  std::mt19937_64 engine(spec.seed ^ 0x6a09e667f3bcc908ULL);
  auto uniform = [&] { return double(engine() >> 11) * 0x1.0p-53; };
  const double max_offset = jitter * (radius / rings) / 2;
  std::vector<Eigen::Vector2d> planar;
  for (size_t v = 0; v < shape.soup.points.size(); ++v) {
    Vec3& x = shape.soup.points[v];
    if (max_offset > 0 && !shape.boundary[v]) {
      Eigen::Vector2d d;
      do d = {2 * uniform() - 1, 2 * uniform() - 1};
      while (d.squaredNorm() > 1);
      x.x() += max_offset * d.x();
      x.y() += max_offset * d.y();
    }
    planar.emplace_back(x.x(), x.y());
  }
  shape.soup.face_offsets = {0};
  shape.soup.face_vertices.clear();
  for (const auto& t : detail::delaunay_triangles(planar)) shape.add_face({t[0], t[1], t[2]});
  return shape;
}

Shape make_sphere_cap(const Params& p, const ShapeSpec& spec) {
  const double R = p.positive("sphere_radius"), c = p.positive("cap_radius");
  if (c > R) p.fail("cap_radius", fmt::format("<= sphere_radius ({})", R));
  const int rings = p.count("rings", 1);
  const double h = std::sqrt(R * R - c * c);  // centre at (0, 0, -h); boundary in z = 0
  const double phi0 = std::asin(c / R);
  const Vec3 centre(0, 0, -h);
  return radial_disc(p, rings, [&](int k, double angle) {
    const double phi = phi0 * k / rings;
    const double rho = k == rings ? c : R * std::sin(phi);
    const double z = k == rings ? 0.0 : R * std::cos(phi) - h;
    const Vec3 x(rho * std::cos(angle), rho * std::sin(angle), z);
    return std::pair{x, Vec3((x - centre) / R)};
  });
}

Shape make_sphere(const Params& p, const ShapeSpec& spec) {
  const double radius = p.positive("radius");
  const int subdivisions = p.count("subdivisions", 0);
  p.check_size(2 + 10 * std::pow(4.0, subdivisions));
  // Icosahedron: the cyclic permutations of (0, +-1, +-g), g the golden ratio.
  const double g = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vec3> x = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
                         {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  std::vector<std::array<int, 3>> faces = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                           {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                           {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                           {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& t : faces)  // orient outward (the table is, this keeps it honest)
    if ((x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).dot(x[t[0]] + x[t[1]] + x[t[2]]) < 0) std::swap(t[1], t[2]);
  for (auto& v : x) v.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::unordered_map<std::uint64_t, int> midpoint;
    auto middle = [&](int a, int b) {
      const std::uint64_t key = (std::uint64_t(std::min(a, b)) << 32) | std::uint64_t(std::max(a, b));
      auto [it, inserted] = midpoint.try_emplace(key, static_cast<int>(x.size()));
      if (inserted) x.push_back((x[a] + x[b]).normalized());
      return it->second;
    };
    std::vector<std::array<int, 3>> finer;
    finer.reserve(4 * faces.size());
    for (const auto& [a, b, c] : faces) {
      const int ab = middle(a, b), bc = middle(b, c), ca = middle(c, a);
      finer.push_back({a, ab, ca});
      finer.push_back({b, bc, ab});
      finer.push_back({c, ca, bc});
      finer.push_back({ab, bc, ca});
    }
    faces = std::move(finer);
  }
  Shape shape;
  for (const auto& v : x) shape.add_vertex(radius * v, v, false);
  for (const auto& t : faces) shape.add_face({t[0], t[1], t[2]});
  return shape;
}

Shape make_torus(const Params& p, const ShapeSpec& spec) {
  const double R = p.positive("R"), r = p.positive("r");
  if (r >= R) p.fail("r", fmt::format("< R ({})", R));
  const int segments = p.count("segments", 3), rings = p.count("rings", 3);
  return grid(p, segments, rings, true, true, spec.quad, [&](int i, int j) {
    const double u = 2 * std::numbers::pi * i / segments, v = 2 * std::numbers::pi * j / rings;
    const Vec3 n(std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v));
    const Vec3 x(R * std::cos(u) + r * n.x(), R * std::sin(u) + r * n.y(), r * n.z());
    return std::pair{x, n};
  });
}

Shape make_saddle(const Params& p, const ShapeSpec& spec) {
  const double size = p.positive("size"), a = p.value("a");
  const int n = p.count("n", 2);
  return grid(p, n, n, false, false, spec.quad, [&](int i, int j) {
    const double x = ring_parameter(i, n, -size / 2, size / 2), y = ring_parameter(j, n, -size / 2, size / 2);
    return std::pair{Vec3(x, y, a * (x * x - y * y)), Vec3(-2 * a * x, 2 * a * y, 1).normalized()};
  });
}

Shape make_kink_buckle(const Params& p, const ShapeSpec& spec) {
  const double width = p.positive("width"), length = p.positive("length");
  const int n = p.count("n", 1);
  const double angle_deg = p.in_range("angle_deg", 0, 179);
  const double buckle = p.value("buckle");
  const int m = std::max(1, static_cast<int>(std::lround(n * length / (2 * width))));
  const double beta = angle_deg * std::numbers::pi / 360;  // each half tilted by angle / 2
  const double cb = std::cos(beta), sb = std::sin(beta);
  const Vec3 e_plus(cb, 0, sb), n_plus(-sb, 0, cb), n_minus(sb, 0, cb);
  const double s_centre = length / 4, rho0 = 0.4 * std::min(length / 2, width);
  return grid(p, 2 * m + 1, n + 1, false, false, spec.quad, [&](int i, int j) {
    const double s = (i - m) * (length / (2 * m));  // exactly 0 on the crease column i = m
    const double y = ring_parameter(j, n + 1, -width / 2, width / 2);
    Vec3 x(s * cb, y, std::abs(s) * sb);
    if (s < 0) return std::pair{x, n_minus};
    if (s == 0) return std::pair{x, Vec3(0, 0, 0)};  // crease: mesh vertex normal
    const double ds = s - s_centre, t2 = (ds * ds + y * y) / (rho0 * rho0);
    if (t2 >= 1) return std::pair{x, n_plus};
    // Height f = buckle (1 - t^2)^3 along n_plus; normal of a graph over the half's plane.
    const double w = 1 - t2;
    x += buckle * w * w * w * n_plus;
    const double df = -6 * buckle * w * w / (rho0 * rho0);  // df/ds = df * ds, df/dy = df * y
    return std::pair{x, Vec3(n_plus - df * ds * e_plus - df * y * Vec3::UnitY()).normalized()};
  });
}

Shape make_cone_sector(const Params& p, const ShapeSpec& spec) {
  const double psi = p.value("half_angle_deg") * std::numbers::pi / 180;
  if (!(psi > 0 && psi < std::numbers::pi / 2)) p.fail("half_angle_deg", "in (0, 90)");
  const double t_min = p.positive("t_min"), t_max = p.value("t_max");
  if (t_max <= t_min) p.fail("t_max", fmt::format("> t_min ({})", t_min));
  const double sector = p.value("sector_deg") * std::numbers::pi / 180;
  if (!(sector > 0 && sector < 2 * std::numbers::pi)) p.fail("sector_deg", "in (0, 360)");
  const int nt = p.count("nt", 2), nphi = p.count("nphi", 2);
  const double flat = p.in_range("flat", 0, 1);
  const double sp = std::sin(psi), cp = std::cos(psi);
  // Grid in (phi, t) so that d/dphi x d/dt points away from the axis.
  return grid(p, nphi, nt, false, false, spec.quad, [&](int i, int j) {
    const double phi = ring_parameter(i, nphi, -sector / 2, sector / 2);
    const double t = ring_parameter(j, nt, t_min, t_max);
    const Vec3 cone(t * sp * std::cos(phi), t * sp * std::sin(phi), t * cp);
    const double theta = phi * sp;  // developed angle
    const Vec3 plane(t * std::cos(theta), t * std::sin(theta), 0);
    if (flat == 0) return std::pair{cone, Vec3(cp * std::cos(phi), cp * std::sin(phi), -sp)};
    if (flat == 1) return std::pair{plane, Vec3(0, 0, -1)};
    return std::pair{Vec3((1 - flat) * cone + flat * plane), Vec3(0, 0, 0)};
  });
}

// ---------------------------------------------------------------------------------

struct ShapeEntry {
  ShapeInfo info;
  Shape (*build)(const Params&, const ShapeSpec&);
};

const std::vector<ShapeEntry>& shape_table() {
  using P = std::vector<std::pair<std::string, double>>;
  static const std::vector<ShapeEntry> table = {
      {{"cylinder", "open cylinder about z, staggered rings (thesis 5.2, 5.3, 5.7)",
        P{{"radius", 1}, {"height", 1}, {"segments", 20}, {"rings", 11}}, true},
       make_cylinder},
      {{"bulgy_cylinder", "cylinder with r(z) = radius (1 + bulge cos(pi z / h)) (thesis 5.4, 5.15)",
        P{{"radius", 1}, {"height", 1}, {"bulge", 0.3}, {"segments", 20}, {"rings", 11}}, true},
       make_bulgy_cylinder},
      {{"catenoid", "catenoid r(z) = a cosh(z / a)",
        P{{"a", 0.84834}, {"height", 1}, {"segments", 20}, {"rings", 11}}, true},
       make_catenoid},
      {{"hyperboloid", "one-sheeted hyperboloid through the end circles (thesis 5.10)",
        P{{"radius", 1}, {"waist", 0.7}, {"height", 1}, {"segments", 20}, {"rings", 11}, {"stagger", 0}}, true},
       make_hyperboloid},
      {{"cone", "cone frustum between two circles (thesis 5.14)",
        P{{"radius", 1}, {"top_radius", 0.2}, {"height", 1}, {"segments", 20}, {"rings", 11}}, true},
       make_cone},
      {{"tractricoid", "pseudosphere band, K = -1/a^2, u in [u_min, u_max] (thesis 5.12)",
        P{{"a", 1}, {"u_min", 0.5}, {"u_max", 2}, {"segments", 20}, {"rings", 11}}, true},
       make_tractricoid},
      {{"helicoid", "helicoid (u cos v, u sin v, pitch v / 2 pi) (thesis 5.5)",
        P{{"width", 2}, {"turns", 0.5}, {"pitch", 1}, {"nu", 11}, {"nv", 19}}, true},
       make_helicoid},
      {{"disc", "planar disc, radial rings of 6k vertices, optionally Delaunay (thesis 5.8)",
        P{{"radius", 1}, {"rings", 10}, {"delaunay", 0}, {"jitter", 0}}, false},
       make_disc},
      {{"sphere_cap", "spherical cap with boundary circle of radius cap_radius (thesis 5.13)",
        P{{"sphere_radius", 1.5}, {"cap_radius", 0.8}, {"rings", 7}}, false},
       make_sphere_cap},
      {{"sphere", "icosphere, 2 + 10 4^s vertices, closed", P{{"radius", 1}, {"subdivisions", 3}}, false},
       make_sphere},
      {{"torus", "torus of radii R, r, closed", P{{"R", 1}, {"r", 0.4}, {"segments", 40}, {"rings", 20}}, true},
       make_torus},
      {{"saddle", "z = a (x^2 - y^2) on a square grid", P{{"size", 1}, {"n", 21}, {"a", 1}}, true}, make_saddle},
      {{"kink_buckle", "folded sheet with a sharp crease and a smooth bump (thesis 5.17, 5.18)",
        P{{"width", 1}, {"length", 2}, {"n", 16}, {"angle_deg", 30.6}, {"buckle", 0.1}}, true},
       make_kink_buckle},
      {{"cone_sector", "cone sector or its planar development (flat = 1) (thesis 5.11)",
        P{{"half_angle_deg", 30}, {"t_min", 0.5}, {"t_max", 1.5}, {"sector_deg", 90}, {"nt", 11}, {"nphi", 11},
          {"flat", 0}},
        true},
       make_cone_sector},
  };
  return table;
}

// Area-weighted vertex normals (sum of Newell vectors of incident faces), unit.
std::vector<Vec3> mesh_vertex_normals(const PolygonSoup& soup) {
  std::vector<Vec3> normals(soup.points.size(), Vec3::Zero());
  for (int f = 0; f < soup.num_faces(); ++f) {
    const int begin = soup.face_offsets[f], end = soup.face_offsets[f + 1];
    Vec3 area2 = Vec3::Zero();
    for (int k = begin; k < end; ++k) {
      const Vec3& a = soup.points[soup.face_vertices[k]];
      const Vec3& b = soup.points[soup.face_vertices[k + 1 < end ? k + 1 : begin]];
      area2 += a.cross(b);
    }
    for (int k = begin; k < end; ++k) normals[soup.face_vertices[k]] += area2;
  }
  for (auto& n : normals)
    if (n.norm() > 0) n.normalize();
  return normals;
}

void perturb(Shape& shape, const ShapeSpec& spec) {
  std::mt19937_64 engine(spec.seed);
  auto uniform = [&] { return double(engine() >> 11) * 0x1.0p-53; };  // [0, 1), 53 bits
  const double amplitude = spec.perturb;
  std::vector<Vec3> fallback;
  if (spec.perturb_mode == "normal" &&
      std::any_of(shape.normals.begin(), shape.normals.end(), [](const Vec3& n) { return n.isZero(); }))
    fallback = mesh_vertex_normals(shape.soup);
  for (size_t v = 0; v < shape.soup.points.size(); ++v) {
    if (shape.boundary[v]) continue;
    if (spec.perturb_mode == "normal") {
      const Vec3& n = shape.normals[v].isZero() ? fallback[v] : shape.normals[v];
      shape.soup.points[v] += amplitude * (2 * uniform() - 1) * n;
    } else {
      Vec3 d;
      do d = {2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1};
      while (d.squaredNorm() > 1);
      shape.soup.points[v] += amplitude * d;
    }
  }
}

}  // namespace

const std::vector<ShapeInfo>& generator_shapes() {
  static const std::vector<ShapeInfo> shapes = [] {
    std::vector<ShapeInfo> out;
    for (const auto& entry : shape_table()) out.push_back(entry.info);
    return out;
  }();
  return shapes;
}

GeneratedMesh generate(const ShapeSpec& spec) {
  const auto& table = shape_table();
  auto entry = std::find_if(table.begin(), table.end(), [&](const ShapeEntry& e) { return e.info.name == spec.shape; });
  if (entry == table.end()) {
    std::vector<std::string> names;
    for (const auto& e : table) names.push_back(e.info.name);
    throw InputError(fmt::format("generate: unknown shape '{}' (valid: {})", spec.shape, join_names(names)));
  }
  const ShapeInfo& info = entry->info;
  if (spec.quad && !info.supports_quad) {
    std::vector<std::string> names;
    for (const auto& e : table)
      if (e.info.supports_quad) names.push_back(e.info.name);
    throw InputError(fmt::format("generate: shape '{}' has no quad version (quad = true works for: {})", info.name,
                                 join_names(names)));
  }
  if (!(spec.perturb >= 0) || !std::isfinite(spec.perturb))
    throw InputError(fmt::format("generate: perturb must be a finite amplitude >= 0, got {}", spec.perturb));
  if (spec.perturb_mode != "normal" && spec.perturb_mode != "random")
    throw InputError(fmt::format("generate: unknown perturb_mode '{}' (valid: normal, random)", spec.perturb_mode));

  const Params params(info, spec.params);
  Shape shape = entry->build(params, spec);
  if (spec.perturb > 0) perturb(shape, spec);

  GeneratedMesh out;
  const int boundary_count = static_cast<int>(std::count(shape.boundary.begin(), shape.boundary.end(), 1));
  out.description = fmt::format("{} ({}), {}: {} vertices, {} faces, {} boundary vertices", info.name,
                                params.summary(), spec.quad ? "quads" : "triangles", shape.soup.points.size(),
                                shape.soup.num_faces(), boundary_count);
  if (spec.perturb > 0)
    out.description += fmt::format("; perturbed {} by {} (seed {})", spec.perturb_mode, spec.perturb, spec.seed);
  out.soup = std::move(shape.soup);
  out.boundary = std::move(shape.boundary);
  return out;
}

}  // namespace kappa
