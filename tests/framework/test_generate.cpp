// Tests of the example-shape generator (kappa/generate.h): counts from the thesis,
// Euler characteristics, orientation, boundary flags, points on the analytic
// surfaces, the kink_buckle crease angle, deterministic perturbation, errors.
#include <kappa/error.h>
#include <kappa/generate.h>

#include <doctest/doctest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstring>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <utility>

using kappa::GeneratedMesh;
using kappa::ShapeSpec;
using kappa::Vec3;

namespace {


GeneratedMesh gen(const std::string& shape, std::map<std::string, double> params = {}, bool quad = false) {
  ShapeSpec spec;
  spec.shape = shape;
  spec.params = std::move(params);
  spec.quad = quad;
  return kappa::generate(spec);
}

std::vector<int> face(const kappa::PolygonSoup& soup, int f) {
  return {soup.face_vertices.begin() + soup.face_offsets[f], soup.face_vertices.begin() + soup.face_offsets[f + 1]};
}

Vec3 newell(const kappa::PolygonSoup& soup, int f) {  // twice the vector area
  auto vs = face(soup, f);
  Vec3 n = Vec3::Zero();
  for (size_t k = 0; k < vs.size(); ++k) n += soup.points[vs[k]].cross(soup.points[vs[(k + 1) % vs.size()]]);
  return n;
}

Vec3 centroid(const kappa::PolygonSoup& soup, int f) {
  auto vs = face(soup, f);
  Vec3 c = Vec3::Zero();
  for (int v : vs) c += soup.points[v];
  return c / double(vs.size());
}

struct Topology {
  int V, E, F;
  int euler() const { return V - E + F; }
  bool oriented = true;                 // no directed edge used twice
  std::vector<unsigned char> boundary;  // vertices on an edge used by one face
};

Topology topology(const kappa::PolygonSoup& soup) {
  Topology t{static_cast<int>(soup.points.size()), 0, soup.num_faces(), true, {}};
  std::set<std::pair<int, int>> directed;
  std::map<std::pair<int, int>, int> uses;
  for (int f = 0; f < soup.num_faces(); ++f) {
    auto vs = face(soup, f);
    for (size_t k = 0; k < vs.size(); ++k) {
      int a = vs[k], b = vs[(k + 1) % vs.size()];
      if (!directed.insert({a, b}).second) t.oriented = false;
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  t.E = static_cast<int>(uses.size());
  t.boundary.assign(soup.points.size(), 0);
  for (const auto& [e, n] : uses)
    if (n == 1) t.boundary[e.first] = t.boundary[e.second] = 1;
  return t;
}

ShapeSpec spec_of(const std::string& shape, std::map<std::string, double> params = {}) {
  ShapeSpec spec;
  spec.shape = shape;
  spec.params = std::move(params);
  return spec;
}

int count_boundary(const GeneratedMesh& m) { return static_cast<int>(std::count(m.boundary.begin(), m.boundary.end(), 1)); }

double radius_xy(const Vec3& p) { return std::hypot(p.x(), p.y()); }

// Every face points away from the z axis (surfaces of revolution).
void check_away_from_axis(const GeneratedMesh& m) {
  for (int f = 0; f < m.soup.num_faces(); ++f) {
    Vec3 c = centroid(m.soup, f);
    REQUIRE(newell(m.soup, f).dot(Vec3(c.x(), c.y(), 0)) > 0);
  }
}

bool same_bytes(const GeneratedMesh& a, const GeneratedMesh& b) {
  return a.soup.points.size() == b.soup.points.size() &&
         std::memcmp(a.soup.points.data(), b.soup.points.data(), a.soup.points.size() * sizeof(Vec3)) == 0 &&
         a.soup.face_vertices == b.soup.face_vertices && a.soup.face_offsets == b.soup.face_offsets;
}

}  // namespace

TEST_CASE("generate: every shape with defaults is a valid, consistently oriented mesh") {
  std::set<std::string> names;
  for (const auto& info : kappa::generator_shapes()) {
    CAPTURE(info.name);
    CHECK(names.insert(info.name).second);
    for (int quad = 0; quad <= (info.supports_quad ? 1 : 0); ++quad) {
      CAPTURE(quad);
      GeneratedMesh m = gen(info.name, {}, quad == 1);
      REQUIRE(m.boundary.size() == m.soup.points.size());
      Topology t = topology(m.soup);
      CHECK(t.oriented);
      // The flags set by construction are the topological boundary.
      CHECK(t.boundary == m.boundary);
      for (int f = 0; f < m.soup.num_faces(); ++f) {
        REQUIRE(face(m.soup, f).size() == (quad ? 4u : 3u));
        REQUIRE(newell(m.soup, f).norm() > 1e-8);
      }
      CHECK(m.description.find(info.name) == 0);
    }
  }
  CHECK(names.size() == 14);
}

TEST_CASE("generate: cylinder 20x11 is the thesis's 220 vertices, 400 facets, 620 edges") {
  GeneratedMesh m = gen("cylinder");
  Topology t = topology(m.soup);
  CHECK(t.V == 220);
  CHECK(t.F == 400);
  CHECK(t.E == 620);
  CHECK(t.euler() == 0);
  CHECK(count_boundary(m) == 40);
  for (size_t v = 0; v < m.soup.points.size(); ++v) {
    const Vec3& p = m.soup.points[v];
    CHECK(std::abs(radius_xy(p) - 1) < 1e-12);
    CHECK(m.boundary[v] == (std::abs(std::abs(p.z()) - 0.5) < 1e-15 ? 1 : 0));
  }
  check_away_from_axis(m);
  // Odd rings are turned by half a segment: vertex 20 (ring 1, j = 0) at 9 degrees.
  CHECK(std::atan2(m.soup.points[20].y(), m.soup.points[20].x()) == doctest::Approx(std::numbers::pi / 20).epsilon(1e-14));
  CHECK(m.soup.points[21].z() == doctest::Approx(-0.4).epsilon(1e-14));

  GeneratedMesh q = gen("cylinder", {{"radius", 2}, {"segments", 8}, {"rings", 3}}, true);
  Topology tq = topology(q.soup);
  CHECK(tq.V == 24);
  CHECK(tq.F == 16);
  CHECK(tq.E == 40);
  CHECK(tq.euler() == 0);
  check_away_from_axis(q);
  CHECK(std::abs(q.soup.points[8].y()) < 1e-15);  // quads: no stagger
  CHECK(radius_xy(q.soup.points[8]) == doctest::Approx(2));
}

TEST_CASE("generate: surfaces of revolution lie on their profiles") {
  SUBCASE("catenoid r = a cosh(z/a)") {
    const double a = 0.84834;
    GeneratedMesh m = gen("catenoid");
    for (const Vec3& p : m.soup.points) CHECK(std::abs(radius_xy(p) - a * std::cosh(p.z() / a)) < 1e-12);
    // The default passes through the unit circles at z = +-1/2 (to 5 digits of a).
    CHECK(radius_xy(m.soup.points[0]) == doctest::Approx(1).epsilon(1e-5));
    check_away_from_axis(m);
    CHECK(topology(m.soup).euler() == 0);
  }
  SUBCASE("bulgy cylinder r = R (1 + b cos(pi z / h)), exact end circles") {
    GeneratedMesh m = gen("bulgy_cylinder", {{"radius", 1.5}, {"height", 2}, {"bulge", 0.3}});
    double widest = 0;
    for (size_t v = 0; v < m.soup.points.size(); ++v) {
      const Vec3& p = m.soup.points[v];
      if (m.boundary[v]) CHECK(std::abs(radius_xy(p) - 1.5) < 1e-12);
      CHECK(std::abs(radius_xy(p) - 1.5 * (1 + 0.3 * std::cos(std::numbers::pi * p.z() / 2))) < 1e-12);
      widest = std::max(widest, radius_xy(p));
    }
    CHECK(widest == doctest::Approx(1.95).epsilon(1e-12));  // ring 5 is at z = 0
    // The end circles are exactly those of the cylinder of the same radius and height.
    GeneratedMesh cyl = gen("cylinder", {{"radius", 1.5}, {"height", 2}});
    for (size_t v = 0; v < m.soup.points.size(); ++v)
      if (m.boundary[v]) REQUIRE(m.soup.points[v] == cyl.soup.points[v]);
    check_away_from_axis(m);
  }
  SUBCASE("hyperboloid through the end circles") {
    GeneratedMesh m = gen("hyperboloid");
    double narrowest = 10;
    for (size_t v = 0; v < m.soup.points.size(); ++v) {
      const Vec3& p = m.soup.points[v];
      const double r2 = 0.49 + (1 - 0.49) * 4 * p.z() * p.z();
      CHECK(std::abs(radius_xy(p) - std::sqrt(r2)) < 1e-12);
      if (m.boundary[v]) CHECK(std::abs(radius_xy(p) - 1) < 1e-12);
      narrowest = std::min(narrowest, radius_xy(p));
    }
    CHECK(narrowest == doctest::Approx(0.7).epsilon(1e-12));
    check_away_from_axis(m);
  }
  SUBCASE("cone frustum") {
    GeneratedMesh m = gen("cone", {{"radius", 1}, {"top_radius", 0.2}, {"height", 1}});
    for (const Vec3& p : m.soup.points) CHECK(std::abs(radius_xy(p) - (1 - 0.8 * (p.z() + 0.5))) < 1e-12);
    CHECK(radius_xy(m.soup.points[0]) == 1.0);
    CHECK(std::abs(radius_xy(m.soup.points.back()) - 0.2) < 1e-15);
    check_away_from_axis(m);
  }
  SUBCASE("tractricoid r = a sech u, z = a (u - tanh u) - z_mid") {
    const double a = 1.3, u0 = 0.4, u1 = 2.2;
    GeneratedMesh m = gen("tractricoid", {{"a", a}, {"u_min", u0}, {"u_max", u1}});
    const double z_mid = a * (u0 - std::tanh(u0) + u1 - std::tanh(u1)) / 2;
    std::vector<double> arc;  // arc length of each ring's profile point
    for (size_t v = 0; v < m.soup.points.size(); ++v) {
      const Vec3& p = m.soup.points[v];
      const double u = std::acosh(a / radius_xy(p));
      CHECK(std::abs(p.z() + z_mid - a * (u - std::tanh(u))) < 1e-12);
      if (v % 20 == 0) arc.push_back(a * std::log(std::cosh(u)));
    }
    REQUIRE(arc.size() == 11);
    CHECK(std::acosh(a / radius_xy(m.soup.points[0])) == doctest::Approx(u0).epsilon(1e-12));
    for (size_t i = 1; i < arc.size(); ++i) CHECK(arc[i] - arc[i - 1] == doctest::Approx((arc[10] - arc[0]) / 10));
    check_away_from_axis(m);
  }
}

TEST_CASE("generate: closed surfaces") {
  SUBCASE("icosphere s = 4: 2562 vertices on the sphere, outward") {
    GeneratedMesh m = gen("sphere", {{"radius", 2}, {"subdivisions", 4}});
    Topology t = topology(m.soup);
    CHECK(t.V == 2562);
    CHECK(t.F == 5120);
    CHECK(t.E == 7680);
    CHECK(t.euler() == 2);
    CHECK(count_boundary(m) == 0);
    for (const Vec3& p : m.soup.points) CHECK(std::abs(p.norm() - 2) < 1e-12);
    for (int f = 0; f < m.soup.num_faces(); ++f) REQUIRE(newell(m.soup, f).dot(centroid(m.soup, f)) > 0);
    CHECK(gen("sphere", {{"subdivisions", 0}}).soup.points.size() == 12);
    CHECK(gen("sphere").soup.points.size() == 642);
  }
  SUBCASE("torus") {
    GeneratedMesh m = gen("torus", {{"R", 2}, {"r", 0.5}});
    Topology t = topology(m.soup);
    CHECK(t.V == 800);
    CHECK(t.F == 1600);
    CHECK(t.euler() == 0);
    CHECK(count_boundary(m) == 0);
    for (const Vec3& p : m.soup.points) CHECK(std::abs(std::hypot(radius_xy(p) - 2, p.z()) - 0.5) < 1e-12);
    for (int f = 0; f < m.soup.num_faces(); ++f) {
      Vec3 c = centroid(m.soup, f);
      Vec3 tube = 2 * Vec3(c.x(), c.y(), 0).normalized();  // nearest point of the core circle
      REQUIRE(newell(m.soup, f).dot(c - tube) > 0);
    }
    CHECK(topology(gen("torus", {}, true).soup).euler() == 0);
  }
}

TEST_CASE("generate: disc, radial and Delaunay") {
  GeneratedMesh m = gen("disc");
  Topology t = topology(m.soup);
  CHECK(t.V == 331);
  CHECK(t.F == 600);
  CHECK(t.euler() == 1);
  CHECK(count_boundary(m) == 60);
  for (size_t v = 0; v < m.soup.points.size(); ++v) {
    const Vec3& p = m.soup.points[v];
    CHECK(p.z() == 0);
    if (m.boundary[v]) CHECK(std::abs(p.norm() - 1) < 1e-12);
    else CHECK(p.norm() < 0.9 + 1e-12);
  }
  for (int f = 0; f < m.soup.num_faces(); ++f) REQUIRE(newell(m.soup, f).z() > 0);

  GeneratedMesh d = gen("disc", {{"delaunay", 1}});
  Topology td = topology(d.soup);
  CHECK(td.V == 331);
  CHECK(td.F == 2 * 331 - 60 - 2);  // triangulation of n points with h on the hull
  CHECK(td.euler() == 1);
  CHECK(td.oriented);
  CHECK(td.boundary == d.boundary);
  for (int f = 0; f < d.soup.num_faces(); ++f) REQUIRE(newell(d.soup, f).z() > 0);

  ShapeSpec spec = spec_of("disc", {{"delaunay", 1}, {"jitter", 0.5}, {"rings", 4}});
  GeneratedMesh j1 = kappa::generate(spec), j2 = kappa::generate(spec);
  spec.seed = 2;
  GeneratedMesh j3 = kappa::generate(spec);
  CHECK(same_bytes(j1, j2));
  CHECK(!same_bytes(j1, j3));
  GeneratedMesh plain = gen("disc", {{"rings", 4}});
  for (size_t v = 0; v < j1.soup.points.size(); ++v) {
    const double moved = (j1.soup.points[v] - plain.soup.points[v]).norm();
    if (j1.boundary[v]) CHECK(moved == 0);
    else CHECK(moved <= 0.5 * 0.25 / 2 + 1e-15);
  }
  Topology tj = topology(j1.soup);
  CHECK(tj.euler() == 1);
  CHECK(tj.boundary == j1.boundary);
  for (int f = 0; f < j1.soup.num_faces(); ++f) REQUIRE(newell(j1.soup, f).z() > 0);
}

TEST_CASE("generate: sphere cap with boundary circle of radius cap_radius") {
  GeneratedMesh m = gen("sphere_cap");  // sphere radius 1.5, cap radius 0.8, 7 rings
  Topology t = topology(m.soup);
  CHECK(t.V == 169);
  CHECK(t.F == 294);
  CHECK(t.euler() == 1);
  CHECK(count_boundary(m) == 42);
  const Vec3 centre(0, 0, -std::sqrt(1.5 * 1.5 - 0.8 * 0.8));
  for (size_t v = 0; v < m.soup.points.size(); ++v) {
    const Vec3& p = m.soup.points[v];
    CHECK(std::abs((p - centre).norm() - 1.5) < 1e-12);
    if (m.boundary[v]) {
      CHECK(std::abs(radius_xy(p) - 0.8) < 1e-12);
      CHECK(p.z() == 0);
    }
  }
  CHECK(m.soup.points[0].z() == doctest::Approx(1.5 + centre.z()));  // apex of the smaller cap
  for (int f = 0; f < m.soup.num_faces(); ++f) REQUIRE(newell(m.soup, f).dot(centroid(m.soup, f) - centre) > 0);
}

TEST_CASE("generate: helicoid (thesis 5.5: 209 vertices, 568 edges, 360 facets)") {
  GeneratedMesh m = gen("helicoid", {{"width", 2}, {"turns", 0.5}, {"pitch", 1.5}});
  Topology t = topology(m.soup);
  CHECK(t.V == 209);
  CHECK(t.E == 568);
  CHECK(t.F == 360);
  CHECK(t.euler() == 1);
  CHECK(count_boundary(m) == 2 * 11 + 2 * 19 - 4);
  for (const Vec3& p : m.soup.points) {
    const double v = 2 * std::numbers::pi * p.z() / 1.5;
    CHECK(std::abs(p.x() * std::sin(v) - p.y() * std::cos(v)) < 1e-12);  // on the ruling at angle v
    CHECK(std::abs(p.x() * std::cos(v) + p.y() * std::sin(v)) <= 1 + 1e-12);
    CHECK(std::abs(v) <= std::numbers::pi / 2 + 1e-12);
  }
  // Orientation: d/du x d/dv = (c sin v, -c cos v, u) at the face centre.
  for (int f = 0; f < m.soup.num_faces(); ++f) {
    Vec3 c = centroid(m.soup, f);
    const double v = 2 * std::numbers::pi * c.z() / 1.5, u = c.x() * std::cos(v) + c.y() * std::sin(v), k = 1.5 / (2 * std::numbers::pi);
    REQUIRE(newell(m.soup, f).dot(Vec3(k * std::sin(v), -k * std::cos(v), u)) > 0);
  }
}

TEST_CASE("generate: saddle z = a (x^2 - y^2)") {
  GeneratedMesh m = gen("saddle", {{"size", 2}, {"n", 9}, {"a", 0.5}});
  Topology t = topology(m.soup);
  CHECK(t.V == 81);
  CHECK(t.F == 128);
  CHECK(t.euler() == 1);
  CHECK(count_boundary(m) == 32);
  for (const Vec3& p : m.soup.points) CHECK(std::abs(p.z() - 0.5 * (p.x() * p.x() - p.y() * p.y())) < 1e-12);
  CHECK(m.soup.points[0].x() == -1);
  CHECK(m.soup.points.back().y() == 1);
  for (int f = 0; f < m.soup.num_faces(); ++f) REQUIRE(newell(m.soup, f).z() > 0);
}

TEST_CASE("generate: kink_buckle (thesis 5.17/5.18: 561 vertices, 1584 edges, 1024 facets)") {
  GeneratedMesh m = gen("kink_buckle");
  Topology t = topology(m.soup);
  CHECK(t.V == 561);
  CHECK(t.E == 1584);
  CHECK(t.F == 1024);
  CHECK(t.euler() == 1);
  CHECK(count_boundary(m) == 2 * 33 + 2 * 17 - 4);

  const double beta = 30.6 * std::numbers::pi / 360;
  const Vec3 n_minus(std::sin(beta), 0, std::cos(beta)), n_plus(-std::sin(beta), 0, std::cos(beta));
  int crease_vertices = 0;
  double highest_bump = 0;
  for (const Vec3& p : m.soup.points) {
    if (p.x() == 0) {
      ++crease_vertices;
      CHECK(p.z() == 0);
    }
    if (p.x() < 0) CHECK(std::abs(p.dot(n_minus)) < 1e-12);  // left half: the plane through the crease
    if (p.x() > 0) {
      const double height = p.dot(n_plus);  // distance from the right half's plane
      CHECK(height >= -1e-12);
      CHECK(height <= 0.1 + 1e-12);
      highest_bump = std::max(highest_bump, height);
      // The bump is confined to the disc of radius 0.4 around (s, y) = (0.5, 0).
      const double s = p.x() / std::cos(beta);
      if (std::hypot(s - 0.5, p.y()) > 0.4 + 1e-9) CHECK(std::abs(height) < 1e-12);
      // Bump profile buckle (1 - t^2)^3, t = rho / rho0, over the half's plane (the
      // bump moves points along n_plus, so their in-plane coordinates are the grid's).
      const Vec3 e_plus(std::cos(beta), 0, std::sin(beta));
      const double t2 = (std::pow(p.dot(e_plus) - 0.5, 2) + p.y() * p.y()) / (0.4 * 0.4);
      CHECK(std::abs(height - (t2 < 1 ? 0.1 * std::pow(1 - t2, 3) : 0.0)) < 1e-12);
    }
  }
  CHECK(crease_vertices == 17);
  CHECK(highest_bump == doctest::Approx(0.1).epsilon(1e-12));  // bump centre is a grid vertex

  // The crease lies along grid edges: no face has vertices on both sides; the faces
  // next to it away from the bump meet at angle_deg.
  int pairs = 0;
  std::vector<Vec3> left, right;
  for (int f = 0; f < m.soup.num_faces(); ++f) {
    bool has_left = false, has_right = false, on_crease = false;
    for (int v : face(m.soup, f)) {
      has_left |= m.soup.points[v].x() < 0;
      has_right |= m.soup.points[v].x() > 0;
      on_crease |= m.soup.points[v].x() == 0;
    }
    REQUIRE(!(has_left && has_right));
    if (on_crease && std::abs(centroid(m.soup, f).y()) > 0.45) {
      (has_left ? left : right).push_back(newell(m.soup, f).normalized());
    }
  }
  REQUIRE(!left.empty());
  REQUIRE(!right.empty());
  for (const Vec3& nl : left)
    for (const Vec3& nr : right) {
      ++pairs;
      const double angle = std::atan2(nl.cross(nr).norm(), nl.dot(nr)) * 180 / std::numbers::pi;
      CHECK(std::abs(angle - 30.6) < 1e-9);
    }
  CHECK(pairs > 0);

  GeneratedMesh q = gen("kink_buckle", {{"n", 4}, {"angle_deg", 60}, {"buckle", 0}}, true);
  CHECK(q.soup.points.size() == 9 * 5);
  CHECK(q.soup.num_faces() == 32);
  // Right half tilted by +30 degrees: the corner (s, y) = (1, -0.5) is at height sin 30.
  CHECK(q.soup.points[8 * 5].z() == doctest::Approx(0.5).epsilon(1e-14));
}

TEST_CASE("generate: cone sector and its development (thesis 5.11: 121 vertices, 320 edges, 200 facets)") {
  GeneratedMesh cone = gen("cone_sector");
  GeneratedMesh flat = gen("cone_sector", {{"flat", 1}});
  Topology t = topology(cone.soup);
  CHECK(t.V == 121);
  CHECK(t.E == 320);
  CHECK(t.F == 200);
  CHECK(t.euler() == 1);
  CHECK(cone.soup.face_vertices == flat.soup.face_vertices);
  const double psi = std::numbers::pi / 6;
  for (size_t v = 0; v < cone.soup.points.size(); ++v) {
    const Vec3 &c = cone.soup.points[v], &d = flat.soup.points[v];
    CHECK(std::abs(radius_xy(c) - c.z() * std::tan(psi)) < 1e-12);  // on the cone
    CHECK(d.z() == 0);
    CHECK(std::abs(c.norm() - d.norm()) < 1e-12);  // distance from the apex is kept
    CHECK(c.norm() >= 0.5 - 1e-12);                // apex excluded
    // The development maps the angle phi around the axis to phi sin psi.
    CHECK(std::atan2(d.y(), d.x()) == doctest::Approx(std::atan2(c.y(), c.x()) * std::sin(psi)).epsilon(1e-12));
  }
  check_away_from_axis(cone);
  for (int f = 0; f < flat.soup.num_faces(); ++f) REQUIRE(newell(flat.soup, f).z() < 0);
}

TEST_CASE("generate: perturbation is deterministic and moves interior vertices only") {
  ShapeSpec spec = spec_of("cylinder");
  const GeneratedMesh plain = kappa::generate(spec);
  spec.perturb = 0.05;
  spec.seed = 7;
  const GeneratedMesh a = kappa::generate(spec), b = kappa::generate(spec);
  CHECK(same_bytes(a, b));
  spec.seed = 8;
  const GeneratedMesh c = kappa::generate(spec);
  CHECK(!same_bytes(a, c));
  CHECK(a.soup.face_vertices == plain.soup.face_vertices);

  bool outward = false, inward = false;
  double largest = 0;
  for (size_t v = 0; v < plain.soup.points.size(); ++v) {
    const Vec3 d = a.soup.points[v] - plain.soup.points[v];
    if (plain.boundary[v]) {
      CHECK(d.norm() == 0);
      continue;
    }
    CHECK(d.z() == 0);  // along the cylinder's normal (radial)
    CHECK(d.norm() <= 0.05);
    const double radial = radius_xy(a.soup.points[v]) - 1;
    outward |= radial > 0.01;
    inward |= radial < -0.01;
    largest = std::max(largest, d.norm());
  }
  CHECK(outward);
  CHECK(inward);
  CHECK(largest > 0.045);  // 180 uniform draws in [-A, A]

  // The documented mapping: the first interior vertex (20) moves by A (2 u - 1) along
  // its normal, u = (first mt19937_64 output >> 11) 2^-53.
  std::mt19937_64 engine(7);
  const double u = double(engine() >> 11) * 0x1.0p-53;
  const Vec3 n = Vec3(plain.soup.points[20].x(), plain.soup.points[20].y(), 0).normalized();
  CHECK((b.soup.points[20] - (plain.soup.points[20] + 0.05 * (2 * u - 1) * n)).norm() < 1e-15);

  spec.perturb_mode = "random";
  const GeneratedMesh r = kappa::generate(spec);
  bool z_moved = false;
  for (size_t v = 0; v < plain.soup.points.size(); ++v) {
    const Vec3 d = r.soup.points[v] - plain.soup.points[v];
    if (plain.boundary[v]) CHECK(d.norm() == 0);
    else CHECK(d.norm() <= 0.05);
    z_moved |= std::abs(d.z()) > 1e-3;
  }
  CHECK(z_moved);

  spec.perturb = 0;  // amplitude 0 is exactly the plain mesh, whatever the seed
  CHECK(same_bytes(kappa::generate(spec), plain));

  // Along the analytic normal: radial on the sphere, (cos, sin, -sinh(z/a)) on the catenoid.
  ShapeSpec sphere = spec_of("sphere");
  sphere.perturb = 0.02;
  const GeneratedMesh s1 = kappa::generate(sphere), s0 = gen("sphere");
  for (size_t v = 0; v < s0.soup.points.size(); ++v) {
    const Vec3 d = s1.soup.points[v] - s0.soup.points[v];
    CHECK(d.cross(s0.soup.points[v]).norm() < 1e-15);
    CHECK(std::abs(s1.soup.points[v].norm() - 1) <= 0.02);
  }
  ShapeSpec catenoid = spec_of("catenoid");
  catenoid.perturb = 0.02;
  const GeneratedMesh c1 = kappa::generate(catenoid), c0 = gen("catenoid");
  for (size_t v = 0; v < c0.soup.points.size(); ++v) {
    const Vec3& p = c0.soup.points[v];
    const Vec3 n = Vec3(p.x() / radius_xy(p), p.y() / radius_xy(p), -std::sinh(p.z() / 0.84834)).normalized();
    CHECK((c1.soup.points[v] - p).cross(n).norm() < 1e-15);
  }

  // Shapes with mesh-normal fallback (crease of kink_buckle) perturb and stay valid.
  ShapeSpec kink = spec_of("kink_buckle");
  kink.perturb = 0.01;
  const GeneratedMesh k = kappa::generate(kink), k0 = gen("kink_buckle");
  CHECK(topology(k.soup).oriented);
  ShapeSpec blend = spec_of("cone_sector", {{"flat", 0.5}});
  blend.perturb = 0.01;
  const GeneratedMesh bl = kappa::generate(blend), bl0 = gen("cone_sector", {{"flat", 0.5}});
  double moved = 0;
  for (size_t v = 0; v < bl.soup.points.size(); ++v) moved = std::max(moved, (bl.soup.points[v] - bl0.soup.points[v]).norm());
  CHECK(moved > 0.005);
  CHECK(moved <= 0.01);
  for (size_t v = 0; v < k.soup.points.size(); ++v) {
    const Vec3 d = k.soup.points[v] - k0.soup.points[v];
    if (k0.soup.points[v].x() == 0 && !k0.boundary[v]) {
      CHECK(std::abs(d.x()) < 1e-15);  // bisector of the two half normals is +z
      CHECK(std::abs(d.z()) > 0);
    }
  }
}

TEST_CASE("generate: errors name the bad shape, parameter or option") {
  auto message = [](const ShapeSpec& spec) {
    try {
      kappa::generate(spec);
    } catch (const kappa::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string m = message(spec_of("cylindre"));
  CHECK(m.find("'cylindre'") != std::string::npos);
  CHECK(m.find("cylinder, bulgy_cylinder, catenoid") != std::string::npos);
  CHECK(m.find("cone_sector") != std::string::npos);

  m = message(spec_of("cylinder", {{"radius", 1}, {"segmnets", 10}}));
  CHECK(m.find("'segmnets'") != std::string::npos);
  CHECK(m.find("radius, height, segments, rings") != std::string::npos);

  ShapeSpec quad = spec_of("sphere");
  quad.quad = true;
  m = message(quad);
  CHECK(m.find("sphere") != std::string::npos);
  CHECK(m.find("quad") != std::string::npos);
  quad.shape = "disc";
  CHECK(message(quad) != "no error");

  CHECK(message(spec_of("cylinder", {{"segments", 2.5}})).find("'segments'") != std::string::npos);
  CHECK(message(spec_of("cylinder", {{"segments", 2}})).find("'segments'") != std::string::npos);
  CHECK(message(spec_of("cylinder", {{"radius", -1}})).find("'radius'") != std::string::npos);
  CHECK(message(spec_of("cylinder", {{"height", NAN}})).find("'height'") != std::string::npos);
  CHECK(message(spec_of("hyperboloid", {{"waist", 1.2}})).find("'waist'") != std::string::npos);
  CHECK(message(spec_of("torus", {{"r", 1}})).find("'r'") != std::string::npos);
  CHECK(message(spec_of("sphere_cap", {{"cap_radius", 2}})).find("'cap_radius'") != std::string::npos);
  CHECK(message(spec_of("disc", {{"jitter", 0.3}})).find("'jitter'") != std::string::npos);
  CHECK(message(spec_of("disc", {{"delaunay", 2}})).find("'delaunay'") != std::string::npos);
  CHECK(message(spec_of("tractricoid", {{"u_min", 0}})).find("'u_min'") != std::string::npos);
  CHECK(message(spec_of("cone_sector", {{"flat", 1.5}})).find("'flat'") != std::string::npos);
  CHECK(message(spec_of("cylinder", {{"rings", 1e9}})) != "no error");

  ShapeSpec bad = spec_of("cylinder");
  bad.perturb = 0.1;
  bad.perturb_mode = "gaussian";
  m = message(bad);
  CHECK(m.find("'gaussian'") != std::string::npos);
  CHECK(m.find("normal, random") != std::string::npos);
  bad.perturb_mode = "normal";
  bad.perturb = -0.1;
  CHECK(message(bad).find("perturb") != std::string::npos);
}
