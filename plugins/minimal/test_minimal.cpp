// The minimal class against the analytic catenoid (thesis 5.1, figure 5.2).
#include <doctest/doctest.h>

#include <kappa/curvature.h>
#include <kappa/optimizer.h>

#include <kappa/testing/analytic.h>
#include <kappa/generate.h>
#include <kappa/recipe.h>
#include <kappa/testing/plugins.h>
#include <kappa/testing/meshes.h>
#include <kappa/term_check.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>

using namespace kappa;
using test::catenoid_neck;

namespace {

struct Result {
  double max_error = 0;
  RunReport report;
};

Result catenoid_run(int segments, int rings, const nlohmann::json& extra = {}, const char* cls = "minimal-thesis") {
  nlohmann::json r = {{"mesh", {{"generate", "cylinder"}, {"radius", 1.0}, {"height", 1.0},
                                 {"segments", segments}, {"rings", rings}}},
                      {"class", cls}};
  if (extra.is_object()) r.update(extra);
  Job job = test::job(r);
  Result out;
  out.report = optimize(*job.problem, job.options);
  const double a = catenoid_neck(1.0, 1.0);
  for (const auto& p : job.problem->model_positions()) {
    const double exact = a * std::cosh(p.z() / a);
    out.max_error = std::max(out.max_error, std::abs(std::hypot(p.x(), p.y()) - exact) / exact);
  }
  return out;
}

// Least-squares sphere through the points (test::fit_sphere): centre, radius, RMS distance / radius.
struct SphereFit {
  Vec3 centre = Vec3::Zero();
  double radius = 0, rms = 0;
};
SphereFit sphere_fit(const std::vector<Vec3>& p) {
  SphereFit fit;
  std::tie(fit.centre, fit.radius) = test::fit_sphere(p);
  for (const auto& q : p) fit.rms += std::pow((q - fit.centre).norm() - fit.radius, 2);
  fit.rms = std::sqrt(fit.rms / static_cast<double>(p.size())) / fit.radius;
  return fit;
}

}  // namespace

TEST_CASE("catenoid neck parameter") { CHECK(catenoid_neck(1.0, 1.0) == doctest::Approx(0.84834).epsilon(1e-5)); }

TEST_CASE("minimal-thesis: a cylinder with fixed boundary circles becomes the catenoid") {
  const Result r20 = catenoid_run(20, 11);
  const Result r40 = catenoid_run(40, 21);
  const Result r80 = catenoid_run(80, 41);
  MESSAGE("max radial error 20x11: " << 100 * r20.max_error << "%, 40x21: " << 100 * r40.max_error
                                      << "%, 80x41: " << 100 * r80.max_error << "%; iterations "
                                      << r20.report.iterations.size() << ", " << r40.report.iterations.size() << ", "
                                      << r80.report.iterations.size());
  CHECK(r20.max_error <= 0.02);
  CHECK(r40.max_error <= 0.005);
  CHECK(r40.max_error / r80.max_error >= 3.0);
  for (const Result* r : {&r20, &r40, &r80}) {
    CHECK(r->report.converged);
    CHECK(r->report.analyze_count == 1);
    CHECK(r->report.best.target < 1e-12);
  }
}

TEST_CASE("minimal-thesis: the symbolic analysis runs once in a 20-iteration run") {
  const Result r = catenoid_run(20, 11, {{"stop", {{"max_iterations", 20}, {"energy_rtol", 0.0}, {"step_tol", 0.0}}}});
  CHECK(r.report.iterations.size() == 20);
  CHECK(r.report.analyze_count == 1);
  CHECK(r.report.solver.factorize_count >= 20);
}

TEST_CASE("minimal-thesis: the same result with every linear solver") {
  const Result ref = catenoid_run(20, 11);
  for (const char* s : {"ldlt", "cg"}) {
    CAPTURE(s);
    const Result r = catenoid_run(20, 11, {{"solver", {{"name", s}}}});
    CHECK(r.max_error == doctest::Approx(ref.max_error).epsilon(0.01));
  }
}

TEST_CASE("minimal-thesis: results do not depend on the model's units (internal normalisation)") {
  auto run = [](double scale) {
    Job job = test::job({{"mesh", {{"generate", "cylinder"}, {"radius", scale}, {"height", scale},
                                   {"segments", 20}, {"rings", 11}, {"perturb", 0.03 * scale}, {"seed", 5}}},
                         {"class", "minimal-thesis"}});
    const RunReport r = optimize(*job.problem, job.options);
    auto p = job.problem->model_positions();
    for (auto& q : p) q /= scale;
    return std::make_pair(r, p);
  };
  const auto [r1, p1] = run(1.0);
  const auto [r2, p2] = run(1000.0);
  CHECK(r1.iterations.size() == r2.iterations.size());
  double diff = 0;
  for (size_t v = 0; v < p1.size(); ++v) diff = std::max(diff, (p1[v] - p2[v]).norm());
  CHECK(diff < 1e-8);
}

// ---------------------------------------------------------------------------------------
// The class minimal: Newton on the area.

TEST_CASE("minimal: Newton's method reaches the discrete catenoid in a few iterations, the area falling at every step") {
  const Result r20 = catenoid_run(20, 11, {}, "minimal");
  const Result r40 = catenoid_run(40, 21, {}, "minimal");
  const Result r80 = catenoid_run(80, 41, {}, "minimal");
  MESSAGE("minimal: max radial error 20x11: " << 100 * r20.max_error << "%, 40x21: " << 100 * r40.max_error
                                               << "%, 80x41: " << 100 * r80.max_error << "%; iterations "
                                               << r20.report.iterations.size() << ", " << r40.report.iterations.size()
                                               << ", " << r80.report.iterations.size());
  // The discrete area minimisers (with normal steps; Surface Evolver's hessian reaches the
  // same surfaces): 1.30%, 0.320%, 0.080%. The error falls as h^2.
  CHECK(r20.max_error <= 0.0131);
  CHECK(r40.max_error <= 0.0033);
  CHECK(r40.max_error / r80.max_error >= 3.5);
  for (const Result* r : {&r20, &r40, &r80}) {
    CHECK(r->report.converged);
    CHECK(r->report.termination == Termination::converged);
    CHECK(r->report.iterations.size() <= 10);
    double area = r->report.initial.total;
    for (const auto& it : r->report.iterations) {
      CHECK(it.energy.total <= area);
      area = it.energy.total;
    }
  }
}

TEST_CASE("minimal: a jittered helicoid comes back to the helicoid; small faces at the axis are no reason to stop") {
  // With tangential relaxation: normal steps alone leave a jittered mesh's tangential
  // disorder, and a disordered mesh's normal-critical surface is bumpy (docs/surface-classes.md).
  // Distance of a point to the helicoid (u cos v, u sin v, c v): |F| / |grad F| with
  // F = y cos(z / c) - x sin(z / c), zero on it.
  auto distance = [](const Vec3& q, double c) {
    const double v = q.z() / c, f = q.y() * std::cos(v) - q.x() * std::sin(v);
    const double u = q.x() * std::cos(v) + q.y() * std::sin(v);
    return std::abs(f) / std::sqrt(1.0 + u * u / (c * c));
  };
  auto run = [&](double perturb) {
    Job job = test::job({{"mesh", {{"generate", "helicoid"}, {"nu", 21}, {"nv", 61}, {"perturb", perturb},
                                   {"perturb_mode", "normal"}, {"seed", 4}}},
                         {"class", "minimal"}});
    const double c = 1.0 / (2 * std::numbers::pi);  // pitch 1
    // RMS distance: the vertices on the axis, between needle triangles, are barely held by
    // the area (moving one along its normal changes the area at fourth order).
    auto rms = [&](const std::vector<Vec3>& p) {
      double sum = 0;
      for (const auto& q : p) sum += distance(q, c) * distance(q, c);
      return std::sqrt(sum / static_cast<double>(p.size()));
    };
    const double before = rms(job.problem->model_positions());
    const RunReport rep = optimize(*job.problem, job.options);
    return std::make_tuple(rep, before, rms(job.problem->model_positions()));
  };
  const auto [exact, b0, d0] = run(0.0);
  const auto [jitter, b1, d1] = run(0.05);
  MESSAGE("helicoid (width 2): exact input " << exact.iterations.size() << " iterations, distance to the helicoid "
                                             << d0 << " (RMS); jittered by " << b1 << " (RMS): " << jitter.iterations.size()
                                             << " iterations (" << jitter.reason << "), RMS distance " << d1);
  CHECK(exact.converged);
  CHECK(jitter.converged);
  CHECK(d0 < 1e-2);  // the discrete minimiser of this 21 x 61 grid, not the smooth helicoid
  CHECK(d1 < 0.2 * b1);
}

TEST_CASE("minimal: the shared hemisphere becomes flat within its boundary's z-range (convex hull property)" *
          test::needs_shared("open/hemisphere.off")) {
  const std::string path = test::shared_data("open/hemisphere.off");
  Job job = test::job({{"mesh", path}, {"class", "minimal"}});
  const RunReport rep = optimize(*job.problem, job.options);
  const auto p = job.problem->model_positions();
  double zlo = 1e300, zhi = -1e300, lo = 1e300, hi = -1e300;
  Vec3 bmin = Vec3::Constant(1e300), bmax = -bmin;
  for (const auto& loop : job.problem->mesh().boundary_loops())
    for (int v : loop) {
      zlo = std::min(zlo, p[v].z());
      zhi = std::max(zhi, p[v].z());
    }
  for (const auto& q : p) {
    lo = std::min(lo, q.z());
    hi = std::max(hi, q.z());
    bmin = bmin.cwiseMin(q);
    bmax = bmax.cwiseMax(q);
  }
  const double diameter = (bmax - bmin).norm();
  MESSAGE("hemisphere: " << rep.iterations.size() << " iterations, " << rep.reason << "; z in [" << lo << ", " << hi
                         << "], boundary z in [" << zlo << ", " << zhi << "]");
  CHECK(rep.converged);
  CHECK(lo >= zlo - 1e-3 * diameter);
  CHECK(hi <= zhi + 1e-3 * diameter);
}

namespace {

// The measure of a soap film: RMS of the one-ring osculating paraboloid's H over
// the interior vertices at least two rings from the boundary.
double rms_paraboloid_h(const Mesh& m, const std::vector<Vec3>& p) {
  std::vector<int> ring(m.num_vertices(), -1);
  std::vector<int> front;
  for (int v = 0; v < m.num_vertices(); ++v)
    if (m.is_boundary_vertex(v)) {
      ring[v] = 0;
      front.push_back(v);
    }
  for (int r = 1; r <= 2; ++r) {
    std::vector<int> next;
    for (int v : front)
      for (int w : m.vertex_neighbors(v))
        if (ring[w] < 0) {
          ring[w] = r;
          next.push_back(w);
        }
    front.swap(next);
  }
  const auto c = curvature_paraboloid(m, p);
  double sum = 0;
  int n = 0;
  for (int v = 0; v < m.num_vertices(); ++v)
    if (ring[v] < 0 && !m.is_isolated_vertex(v) && c[v].valid) {
      const double h = 0.5 * (c[v].k1 + c[v].k2);
      sum += h * h;
      ++n;
    }
  return n ? std::sqrt(sum / n) : 0.0;
}

// Energy (the area) falls at every accepted step: the history's totals never rise.
bool energy_falls(const RunReport& rep) {
  double e = rep.initial.total;
  for (const auto& it : rep.iterations) {
    if (it.energy.total > e * (1 + 1e-12)) return false;
    e = it.energy.total;
  }
  return true;
}

}  // namespace

TEST_CASE("minimal: the harmonic start holds the boundary, and is used only where it is better") {
  // A hemisphere: the soap film of its rim is the flat disc, and the graph-Laplace start
  // (every free vertex the mean of its neighbours) is already flat.
  {
    Job job = test::job({{"mesh", {{"generate", "sphere_cap"}, {"sphere_radius", 1.0}, {"cap_radius", 1.0}, {"rings", 8}}},
                         {"class", "minimal"}});
    CHECK(job.recipe["start"] == "harmonic");
    CHECK(job.start.used);
    CHECK(job.start.moved == job.problem->mesh().num_interior_vertices());
    CHECK(job.start.folds == 0);
    CHECK(job.start.energy_start < 0.7 * job.start.energy_input);  // area 2 pi -> pi, less the discretisation
    const auto start = job.problem->model_positions();
    double z_spread = 0;
    for (int v = 0; v < job.problem->mesh().num_vertices(); ++v) {
      if (job.problem->mesh().is_boundary_vertex(v)) CHECK(start[v] == job.problem->mesh().position(v));
      z_spread = std::max(z_spread, std::abs(start[v].z() - start[0].z()));
    }
    const Mesh& m = job.problem->mesh();
    const double before = rms_paraboloid_h(m, m.positions());
    const RunReport rep = optimize(*job.problem, job.options);
    const double after = rms_paraboloid_h(m, job.problem->model_positions());
    MESSAGE("hemisphere from the harmonic start: " << rep.iterations.size() << " iterations, " << rep.reason
                                                   << "; start z spread " << z_spread << "; RMS H " << before << " -> "
                                                   << after);
    CHECK(rep.converged);
    CHECK(rep.iterations.size() <= 6);
    CHECK(energy_falls(rep));
    CHECK(after < before / 20);
  }
  // The 20 x 11 cylinder: the graph-Laplace surface has more area than the input, so the
  // run starts from the input, exactly as with "start": "input".
  {
    const nlohmann::json cyl = {{"generate", "cylinder"}, {"segments", 20}, {"rings", 11}};
    Job a = test::job({{"mesh", cyl}, {"class", "minimal"}});
    Job b = test::job({{"mesh", cyl}, {"class", "minimal"}, {"start", "input"}});
    CHECK_FALSE(a.start.used);
    CHECK(a.start.reason.find("does not lower the energy") != std::string::npos);
    CHECK(a.problem->x() == b.problem->x());
    CHECK(optimize(*a.problem, a.options).best.total == optimize(*b.problem, b.options).best.total);
  }
  // An L-shaped planar boundary fanned from one interior vertex: the mean of the boundary
  // lies outside the L, so the harmonic start folds faces and is not used.
  {
    PolygonSoup soup;
    soup.points = {{0, 0, 0}, {4, 0, 0}, {4, 1, 0}, {1, 1, 0}, {1, 4, 0}, {0, 4, 0}, {0.5, 0.5, 0.3}};
    for (int k = 0; k < 6; ++k) soup.add_face({k, (k + 1) % 6, 6});
    Job job = make_job({{"class", "minimal"}}, test::plugins().registry, Mesh::build(soup), "L fan");
    CHECK_FALSE(job.start.used);
    CHECK(job.start.folds > 0);
    CHECK(job.start.reason.find("folds") != std::string::npos);
    CHECK(job.problem->model_positions()[6] == Vec3(0.5, 0.5, 0.3));
  }
  CHECK_THROWS_WITH_AS(test::job({{"mesh", {{"generate", "disc"}}}, {"class", "minimal"}, {"start", "tutte"}}),
                       doctest::Contains("start"), RecipeError);
}

TEST_CASE("minimal: soap films of the shared closed-looking discs (one small boundary loop) converge flat" *
          test::needs_shared("open/camelhead.off")) {
  // camelhead (56 boundary edges), mannequin-devil (64) and face (96): the film spanning the
  // loop is a small, nearly flat disc, so every vertex must come into it. From the input
  // the area flow gets there crumpled (faces of 1e-8 of the mean, folded); from the
  // harmonic start, which is such a disc already, it converges in a few steps.
  for (const std::string name : {"open/camelhead.off", "open/mannequin-devil.off", "open/face.obj"}) {
    if (!test::have_shared_data(name)) continue;
    CAPTURE(name);
    Job job = test::job({{"mesh", test::shared_data(name)}, {"class", "minimal"}});
    CHECK(job.start.used);
    const Mesh& m = job.problem->mesh();
    const double before = rms_paraboloid_h(m, m.positions());
    const RunReport rep = optimize(*job.problem, job.options);
    const double after = rms_paraboloid_h(m, job.problem->model_positions());
    MESSAGE(name << ": " << rep.iterations.size() << " iterations, " << rep.reason << "; RMS H (paraboloid, two rings "
                 << "in) " << before << " -> " << after);
    CHECK(rep.converged);
    CHECK(energy_falls(rep));
    CHECK(after < before / 20);
  }
}

TEST_CASE("cmc: a unit disc with H = 1 or with the hemisphere's volume prescribed") {
  // H = 1 on a unit boundary circle sits at the fold of the family of spherical caps
  // (H(h) = 2h / (1 + h^2) is flat at h = 1): prescribing H lands on a cap whose H is 1
  // to a fraction of a percent but whose height is not the hemisphere's. Prescribing the
  // volume 2 pi / 3 (a multiplier, applied by a rank-one update) reaches the hemisphere.
  auto run = [](const nlohmann::json& params) {
    Job job = test::job({{"mesh", {{"generate", "disc"}, {"radius", 1.0}, {"rings", 10}}},
                         {"class", "cmc"},
                         {"params", params}});
    const RunReport rep = optimize(*job.problem, job.options);
    const auto p = job.problem->model_positions();
    const SphereFit fit = sphere_fit(p);
    double apex = -1e300;
    for (const auto& q : p) apex = std::max(apex, q.z());
    const double radius = fit.radius, rms = fit.rms;
    return std::make_tuple(rep, radius, apex, rms);
  };
  const auto [by_h, r_h, apex_h, rms_h] = run({{"H", 1.0}});
  const auto [by_v, r_v, apex_v, rms_v] = run({{"H", 1.0}, {"volume", 2.0 * std::numbers::pi / 3.0}});
  MESSAGE("cmc H=1: " << by_h.iterations.size() << " iterations, sphere fit R " << r_h << " (rms " << rms_h
                      << "), apex " << apex_h << "; volume 2pi/3: " << by_v.iterations.size()
                      << " iterations, R " << r_v << " (rms " << rms_v << "), apex " << apex_v);
  CHECK(by_h.converged);
  CHECK(rms_h < 2e-3);
  CHECK(std::abs(1.0 / r_h - 1.0) < 2e-2);  // H within 2% of the target
  CHECK(by_v.converged);
  CHECK(rms_v < 2e-3);
  CHECK(std::abs(r_v - 1.0) < 2e-3);
  CHECK(std::abs(apex_v - 1.0) < 2e-2);  // the 60-gon encloses less than the circle: a little taller
  double volume_error = 1.0;
  for (const auto& m : by_v.iterations.back().metrics)
    if (m.name == "volume_error") volume_error = m.value;
  CHECK(std::abs(volume_error) < 1e-6);
}

TEST_CASE("gauss_bonnet: -2 sum K A from the boundary angles (Gauss-Bonnet), total-curvature on a closed mesh") {
  auto energy = [](const nlohmann::json& mesh) {
    Job job = test::job({{"mesh", mesh}, {"terms", {{{"term", "fixed_boundary"}}, {{"term", "gauss_bonnet"}}}}});
    job.options.max_iterations = 1;
    return optimize(*job.problem, job.options).initial.total;
  };
  // A planar disc: no interior curvature; the boundary turns by 2 pi, chi = 1.
  CHECK(std::abs(energy({{"generate", "disc"}, {"rings", 6}})) < 1e-10);
  // A closed sphere: -2 * 4 pi whatever the shape.
  CHECK(energy({{"generate", "sphere"}, {"subdivisions", 2}}) == doctest::Approx(-8 * std::numbers::pi).epsilon(1e-12));
  // A spherical cap: -e / 2 is the sum of the interior angle defects, computed here directly.
  {
    const nlohmann::json cap = {{"generate", "sphere_cap"}, {"sphere_radius", 1.5}, {"cap_radius", 0.8}, {"rings", 7}};
    Job job = test::job({{"mesh", cap}, {"class", "minimal"}});
    const Mesh& m = job.problem->mesh();
    const auto& p = m.positions();  // the cap as given (the class's harmonic start flattens the iterate)
    std::vector<double> angle_sum(m.num_vertices(), 0.0);
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      for (size_t k = 0; k < fv.size(); ++k) {
        const Vec3 u = p[fv[(k + 1) % fv.size()]] - p[fv[k]], w = p[fv[(k + fv.size() - 1) % fv.size()]] - p[fv[k]];
        angle_sum[fv[k]] += std::atan2(u.cross(w).norm(), u.dot(w));
      }
    }
    double defects = 0;
    for (int v = 0; v < m.num_vertices(); ++v)
      if (!m.is_boundary_vertex(v)) defects += 2 * std::numbers::pi - angle_sum[v];
    CHECK(defects > 0.5);
    CHECK(-energy(cap) / 2 == doctest::Approx(defects).epsilon(1e-10));
  }

  // total-curvature rounds a perturbed sphere: on closed meshes it is 4 x Willmore - 8 pi
  // (the same iterates as willmore). 642 vertices: on the 162-vertex icosphere both lower
  // the discrete energy below 4 pi by crumpling (docs/surface-classes.md, known limits).
  Job job = test::job({{"mesh", {{"generate", "sphere"}, {"subdivisions", 3}, {"perturb", 0.08}, {"seed", 2}}},
                       {"class", "total-curvature"}});
  const RunReport rep = optimize(*job.problem, job.options);
  const double rms = sphere_fit(job.problem->model_positions()).rms;
  double fairness = rep.best.fairness, willmore = (rep.best.target + 8 * std::numbers::pi) / 4;
  MESSAGE("total-curvature on a perturbed icosphere: " << rep.iterations.size() << " iterations (" << rep.reason
                                                       << "), energy " << rep.initial.total << " -> " << rep.best.total
                                                       << ", Willmore energy / 4 pi " << willmore / (4 * std::numbers::pi)
                                                       << ", radial rms " << rms << ", barrier " << fairness);
  CHECK(rms < 1e-2);
  CHECK(std::abs(willmore / (4 * std::numbers::pi) - 1) < 2e-2);
}

TEST_CASE("willmore: the run ends on a plateau of the energy, with the round sphere") {
  // On the perturbed icosphere the flow reaches the sphere, then crawls along nearly equal
  // energies (the vertices drift along it): the plateau rule (20 iterations, 1e-4) ends it.
  // In full motion throughout: the class's switch to normal motion stops the drift, and
  // that run ends on the energy's own tolerance (121 iterations), not on the plateau.
  const nlohmann::json mesh = {{"generate", "sphere"}, {"subdivisions", 3}, {"perturb", 0.08}, {"seed", 2}};
  const nlohmann::json full = {{"motion", "full"}};
  Job job = test::job({{"mesh", mesh}, {"class", "willmore"}, {"solver", full}});
  CHECK(job.options.plateau_iterations == 20);
  CHECK(job.options.plateau_rtol == 1e-4);
  const RunReport rep = optimize(*job.problem, job.options);
  MESSAGE("willmore on a perturbed icosphere: " << rep.iterations.size() << " iterations (" << rep.reason << ")");
  REQUIRE(rep.converged);
  CHECK(rep.reason.starts_with("converged: a plateau"));
  const size_t n = rep.iterations.size();
  REQUIRE(n > 20);
  CHECK(n < 300);
  // What the rule read: at most 1e-4 of the energy gained over the last 20 iterations.
  const double then = rep.iterations[n - 21].energy.total, now = rep.iterations[n - 1].energy.total;
  CHECK(then - now <= 1e-4 * std::abs(now));
  CHECK(sphere_fit(job.problem->model_positions()).rms < 1e-2);
  CHECK(std::abs(rep.best.target / (4 * std::numbers::pi) - 1) < 2e-2);
  // Off (0 iterations), the same run goes on past that iteration with the same iterates.
  Job off = test::job({{"mesh", mesh},
                       {"class", "willmore"},
                       {"solver", full},
                       {"stop", {{"plateau_iterations", 0}, {"max_iterations", static_cast<int>(n) + 5}}}});
  const RunReport longer = optimize(*off.problem, off.options);
  REQUIRE(longer.iterations.size() > n);
  CHECK(longer.iterations[n - 1].energy.total == rep.iterations[n - 1].energy.total);
  // Malformed: a negative window, a rule that is not a number.
  CHECK_THROWS_AS(test::job({{"mesh", mesh}, {"class", "willmore"}, {"stop", {{"plateau_iterations", -1}}}}), RecipeError);
  CHECK_THROWS_AS(test::job({{"mesh", mesh}, {"class", "willmore"}, {"stop", {{"plateau_rtol", "small"}}}}), RecipeError);
}

namespace {

// A Problem of the one term mean_curvature_energy with `area` on `mesh`.
Problem willmore_rows(const Mesh& mesh, const std::string& area) {
  const TermInfo* info = test::plugins().registry.find_term("mean_curvature_energy");
  REQUIRE(info != nullptr);
  Problem p(mesh);
  p.add_term("mean_curvature_energy", info->row_class,
             info->create(Registry::resolve_params(info->params, {{"area", area}}, "mean_curvature_energy")));
  p.setup();
  return p;
}

double willmore_metric(Problem& p) {
  p.refresh(0);
  std::vector<Metric> m;
  p.metrics(0, m);
  for (const auto& x : m)
    if (x.name == "willmore_energy_h2") return x.value;
  FAIL("no willmore_energy_h2 metric");
  return 0;
}

}  // namespace

TEST_CASE("mean_curvature_energy: the effective area (exact gradients, quadratic rows; a spike does not pay)") {
  // The generic term checks run the default (barycentric) area; the effective one here.
  for (const auto& m : test::small_meshes()) {
    CAPTURE(m.name);
    const Mesh mesh = Mesh::build(m.soup, m.name);
    Problem p = willmore_rows(mesh, "effective");
    for (const auto& r : check_terms(p)) CHECK(term_check_failures(r) == "");
  }
  // A tent: the centre of a unit hexagon raised by h, its only interior vertex. With the
  // barycentric area the centre's energy g^2 / 4A peaks near h = 1 and falls toward 0 as
  // the spike grows (its faces' area grows with h, its area gradient does not): measured
  // 0.97 at h = 1, 0.22 at h = 10. The effective area (the hexagon's, whatever h) rises
  // monotonically to its limit (1.48, 2.58).
  auto tent = [](double h, const std::string& area) {
    PolygonSoup s;
    s.points.push_back(Vec3(0, 0, h));
    for (int k = 0; k < 6; ++k)
      s.points.push_back(Vec3(std::cos(k * std::numbers::pi / 3), std::sin(k * std::numbers::pi / 3), 0));
    for (int k = 0; k < 6; ++k) s.add_face({0, 1 + k, 1 + (k + 1) % 6});
    Problem p = willmore_rows(Mesh::build(s, "tent"), area);
    return willmore_metric(p);
  };
  CHECK(tent(1, "barycentric") == doctest::Approx(0.9719).epsilon(1e-3));
  CHECK(tent(10, "barycentric") < 0.25 * tent(1, "barycentric"));
  double last = 0;
  for (const double h : {0.1, 0.5, 1.0, 2.0, 5.0, 10.0}) {
    const double e = tent(h, "effective");
    CHECK(e > last);
    last = e;
  }
  CHECK(tent(10, "effective") == doctest::Approx(2.5787).epsilon(1e-3));
  // Smooth and fine: the two areas differ by O(h^2). On the icospheres of 162 and 642
  // vertices the effective energy is within 1.6% and then 0.4% of the barycentric one.
  auto gap = [](int subdivisions) {
    Job j = test::job({{"mesh", {{"generate", "sphere"}, {"subdivisions", subdivisions}}}, {"class", "minimal"}});
    Problem b = willmore_rows(j.problem->mesh(), "barycentric"), e = willmore_rows(j.problem->mesh(), "effective");
    return std::abs(willmore_metric(e) / willmore_metric(b) - 1);
  };
  const double g2 = gap(2), g3 = gap(3);
  MESSAGE("effective against barycentric on icospheres: " << g2 << ", " << g3);
  CHECK(g2 < 0.02);
  CHECK(g3 < 0.3 * g2);  // second order: a quarter for half the edge length
  CHECK_THROWS_AS(willmore_rows(Mesh::build(test::bump_triangles(), "bump"), "voronoi"), RecipeError);
}

TEST_CASE("willmore: the closed-mesh area barrier has no rows on an open mesh and holds no stop back") {
  // Its weight falls over 120 iterations; a term without rows must not keep the weights
  // "unsettled" (which delays every stop rule that waits for them) on a mesh it does not touch.
  const nlohmann::json mesh = {{"generate", "cylinder"}, {"height", 1.5}, {"segments", 20}, {"rings", 15}};
  Job ramped = test::job({{"mesh", mesh}, {"class", "willmore"}});
  Job flat = test::job({{"mesh", mesh}, {"class", "willmore"}, {"terms", {{{"term", "area_distortion"}, {"weight", 1.0}}}}});
  const RunReport a = optimize(*ramped.problem, ramped.options), b = optimize(*flat.problem, flat.options);
  MESSAGE("open cylinder: " << a.iterations.size() << " iterations (" << a.reason << ")");
  CHECK(a.converged);
  CHECK(a.iterations.size() < 120);
  CHECK(a.iterations.size() == b.iterations.size());
  CHECK(a.best.total == b.best.total);
}

namespace {

// `willmore` with its defaults on a shared closed mesh: the report, sum H^2 A / 4 pi by the
// run's own measure and the result's sphere-fit rms (logged).
struct SphereRun {
  RunReport report;
  double willmore = 0, rms = 0;
};
SphereRun willmore_on_shared(const std::string& relative) {
  Job job = test::job({{"mesh", test::shared_data(relative)}, {"class", "willmore"}});
  SphereRun r{optimize(*job.problem, job.options)};
  r.willmore = r.report.best.target / (4 * std::numbers::pi);
  r.rms = sphere_fit(job.problem->model_positions()).rms;
  MESSAGE(relative << ": " << r.report.iterations.size() << " iterations (" << r.report.reason
                   << "), sum H^2 A / 4 pi " << r.willmore << ", sphere-fit rms " << r.rms);
  return r;
}

}  // namespace

TEST_CASE("willmore: the shared decimated knight becomes a round sphere without remeshing" *
          test::needs_shared("closed/decimated-knight.off")) {
  // 502 vertices, many of valence 3 and 4. With the barycentric area its flow grows
  // spikes at those vertices and ends at 2.36 x 4 pi (docs/surface-classes.md).
  const SphereRun r = willmore_on_shared("closed/decimated-knight.off");
  CHECK(r.willmore < 1.05);
  CHECK(r.rms < 0.02);
}

TEST_CASE("willmore: the shared cow ends round because the last steps move the vertices along their normals" *
          test::needs_shared("closed/cow.off")) {
  // 2,762 vertices. In full motion the flow slides vertices along the surface once the
  // shape is nearly round and stops on its plateau at 2.2% sphere-fit rms; the class's
  // full-then-normal motion ends at 0.4% (docs/surface-classes.md, "Normal motion at the
  // end and an area floor").
  const SphereRun r = willmore_on_shared("closed/cow.off");
  CHECK(r.report.converged);
  CHECK(r.report.motion_switch_iteration > 0);
  CHECK(std::abs(r.willmore - 1) < 0.02);
  CHECK(r.rms < 0.01);
}

namespace {

// Median over the estimated vertices of |H - c| / c, H from `estimates`.
double median_relative_h_error(const std::vector<VertexCurvature>& estimates, double c) {
  std::vector<double> e;
  for (const auto& k : estimates)
    if (k.valid) e.push_back(std::abs(0.5 * (k.k1 + k.k2) - c) / c);
  REQUIRE(!e.empty());
  std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(e.size() / 2), e.end());
  return e[e.size() / 2];
}

}  // namespace

TEST_CASE("cmc: the polish makes the fitted H exact, from a converged run only, and not with a prescribed volume") {
  const nlohmann::json mesh = {{"generate", "disc"}, {"radius", 1.0}, {"rings", 10},
                               {"perturb", 0.3},     {"perturb_mode", "random"}, {"seed", 3}};
  auto run = [&](nlohmann::json extra) {
    nlohmann::json r = {{"mesh", mesh}, {"class", "cmc"}, {"params", {{"H", 0.5}}}};
    if (extra.is_object()) r.update(extra);
    Job job = test::job(r);
    JobRun out = execute_job(job, false);
    return std::make_pair(std::move(out), job.problem->model_positions());
  };
  const auto [polished, p] = run({});
  const auto [plain, q] = run({{"polish", false}});
  REQUIRE(polished.polish.ran);
  CHECK(polished.polish.used);
  CHECK(polished.polish.report.converged);
  CHECK(!plain.polish.ran);
  // The run before the polish is the same run: its iterations and best energy agree.
  CHECK(polished.report.iterations.size() == plain.report.iterations.size());
  CHECK(polished.report.best.total == doctest::Approx(plain.report.best.total).epsilon(1e-12));
  const Job reference = test::job({{"mesh", mesh}, {"class", "cmc"}});
  const Mesh& m = reference.problem->mesh();
  const double fitted = median_relative_h_error(curvature_paraboloid(m, p), 0.5);
  const double fitted_plain = median_relative_h_error(curvature_paraboloid(m, q), 0.5);
  MESSAGE("one-ring paraboloid median |H - c| / c: " << fitted_plain << " -> " << fitted << " ("
                                                     << polished.polish.report.iterations.size() << " polish iterations)");
  CHECK(fitted < 1e-8);
  CHECK(fitted_plain > 1e-5);  // the cotangent critical point is not the fitted one
  // Both are the cap of radius 2 on the unit circle; the boundary stays where it was.
  CHECK(std::abs(sphere_fit(p).radius - 2.0) < 2e-2);
  for (const auto& loop : m.boundary_loops())
    for (int v : loop) CHECK(p[v] == q[v]);

  // A run that does not converge is not polished; nor one with a prescribed volume.
  const auto [short_run, s] = run({{"stop", {{"max_iterations", 1}, {"require_improvement", false}}}});
  CHECK(!short_run.polish.ran);
  CHECK(short_run.polish.reason.find("did not converge") != std::string::npos);
  const auto [by_volume, v] = run({{"params", {{"H", 0.5}, {"volume", 0.4}}}});
  CHECK(!by_volume.polish.ran);
  CHECK(by_volume.polish.reason.find("volume") != std::string::npos);
  // A polish the recipe writes is checked like a recipe.
  CHECK_THROWS_WITH_AS(test::job({{"mesh", mesh}, {"class", "cmc"}, {"polish", {{"sweeps", 3}}}}),
                       doctest::Contains("sweeps"), RecipeError);
  CHECK_THROWS_WITH_AS(test::job({{"mesh", mesh}, {"class", "cmc"}, {"polish", {{"class", "no-such-class"}}}}),
                       doctest::Contains("polish"), RecipeError);
}

TEST_CASE("cmc: on the shared bump-domain (an irregular triangulation) the paraboloid H is within 2% of c" *
          test::needs_shared("open/bump-domain.obj")) {
  // The cotangent critical point of A - 2 c V is bumpy at the scale of one ring on this
  // mesh (one-ring paraboloid median |H - c| 8% of c, cotangent RMS H 0.4999); the polish
  // on the fitted H removes that, as the independent jet estimate confirms.
  Job job = test::job({{"mesh", test::shared_data("open/bump-domain.obj")}, {"class", "cmc"}, {"params", {{"H", 0.5}}}});
  const JobRun run = execute_job(job, false);
  REQUIRE(run.polish.used);
  CHECK(run.report.converged);
  const Mesh& m = job.problem->mesh();
  const auto p = job.problem->model_positions();
  const double paraboloid = median_relative_h_error(curvature_paraboloid(m, p), 0.5);
  const double jet = median_relative_h_error(curvature_jet(m, p, {4, 3, 0.0}), 0.5);
  MESSAGE("bump-domain cmc H = 0.5: median |H - c| / c, one-ring paraboloid " << paraboloid << ", jet (degree 4, 3 rings) "
                                                                            << jet);
  CHECK(paraboloid < 0.02);
  CHECK(jet < 0.02);
}
