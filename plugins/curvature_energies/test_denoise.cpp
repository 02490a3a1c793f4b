// Denoising by total absolute curvature (classes total-absolute-curvature and denoise) on the noisy / ground-truth pairs
// of ../shared/data/features (same connectivity), against Laplacian smoothing at equal
// vertex error. Skips with a message when the data are absent.
#include <doctest/doctest.h>

#include <kappa/geometry.h>
#include <kappa/mesh_io.h>
#include <kappa/optimizer.h>

#include <kappa/testing/plugins.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

using namespace kappa;

namespace {


double angle_deg(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / std::numbers::pi; }

// Faces next to an edge whose dihedral angle in the ground truth exceeds 30 degrees.
std::vector<int> crease_faces(const Mesh& m, const std::vector<Vec3>& truth) {
  std::vector<char> crease(m.num_faces(), 0);
  for (int e = 0; e < m.num_edges(); ++e) {
    if (m.is_boundary_edge(e)) continue;
    const int h = m.edge_halfedge(e), f = m.face(h), g = m.face(Mesh::twin(h));
    const Vec3 nf = face_vector_area2(m, truth.data(), f).normalized();
    const Vec3 ng = face_vector_area2(m, truth.data(), g).normalized();
    if (angle_deg(nf, ng) > 30) crease[f] = crease[g] = 1;
  }
  std::vector<int> out;
  for (int f = 0; f < m.num_faces(); ++f)
    if (crease[f]) out.push_back(f);
  return out;
}

// Mean vertex distance to the ground truth (model units), mean angle between the face
// normals of `p` and of the ground truth over all faces and over the crease faces (deg).
struct Errors {
  double vertex = 0, normal = 0, crease = 0;
};

Errors errors(const Mesh& m, const std::vector<Vec3>& p, const std::vector<Vec3>& truth,
              const std::vector<int>& crease) {
  Errors e;
  for (size_t v = 0; v < p.size(); ++v) e.vertex += (p[v] - truth[v]).norm();
  e.vertex /= static_cast<double>(p.size());
  std::vector<double> a(m.num_faces());
  for (int f = 0; f < m.num_faces(); ++f) {
    a[f] = angle_deg(face_vector_area2(m, p.data(), f).normalized(),
                     face_vector_area2(m, truth.data(), f).normalized());
    e.normal += a[f];
  }
  e.normal /= m.num_faces();
  for (int f : crease) e.crease += a[f];
  e.crease /= static_cast<double>(crease.size());
  return e;
}

// One explicit uniform Laplacian step v += lambda L(v), L(v) = mean of the neighbours - v;
// with `along_normal`, only its component along the area-weighted vertex normal (no
// tangential drift, which the vertex error would count).
std::vector<Vec3> laplacian_step(const Mesh& m, const std::vector<Vec3>& p, double lambda, bool along_normal) {
  std::vector<Vec3> normal(p.size(), Vec3::Zero());
  if (along_normal)
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      Vec3 area2 = Vec3::Zero();
      for (size_t i = 0; i < fv.size(); ++i) area2 += p[fv[i]].cross(p[fv[(i + 1) % fv.size()]]);
      for (int v : fv) normal[v] += area2;
    }
  std::vector<Vec3> out(p.size());
  for (int v = 0; v < m.num_vertices(); ++v) {
    Vec3 mean = Vec3::Zero();
    const auto ring = m.vertex_neighbors(v);
    for (int j : ring) mean += p[j];
    Vec3 l = ring.empty() ? Vec3::Zero() : Vec3(mean / static_cast<double>(ring.size()) - p[v]);
    if (along_normal) {
      const Vec3 n = normal[v].normalized();
      l = n.dot(l) * n;
    }
    out[v] = p[v] + lambda * l;
  }
  return out;
}

// Laplacian smoothing (lambda 0.25) stopped at the first step whose vertex error is at or
// below `vertex_error` (the least smoothing that reaches it); when no step reaches it, the
// step of smallest vertex error.
struct Baseline {
  Errors errors;
  bool reached = false;  // some step got as close as `vertex_error`
  int steps = 0;
};

Baseline laplacian_at(const Mesh& m, std::vector<Vec3> p, const std::vector<Vec3>& truth,
                                    const std::vector<int>& crease, double vertex_error, bool along_normal) {
  Errors best{std::numeric_limits<double>::infinity(), 0, 0};
  int best_step = 0;
  for (int step = 1; step <= 400; ++step) {
    p = laplacian_step(m, p, 0.25, along_normal);
    const Errors e = errors(m, p, truth, crease);
    if (e.vertex <= vertex_error) return {e, true, step};
    if (e.vertex < best.vertex) {
      best = e;
      best_step = step;
    }
    if (e.vertex > 1.5 * best.vertex) break;  // past the minimum: only shrinking from here
  }
  return {best, false, best_step};
}

// Runs `recipe` (a denoising class on the noisy mesh) and compares with the ground truth and
// with Laplacian smoothing of the noisy mesh `m`.
void check_denoising(const std::string& name, const Mesh& m, const std::vector<Vec3>& gt,
                     const nlohmann::json& recipe) {
  const std::vector<int> crease = crease_faces(m, gt);
  REQUIRE(!crease.empty());
  Job job = test::job(recipe);
  REQUIRE(job.problem->mesh().num_vertices() == m.num_vertices());
  // Errors of every iterate, for the comparison at equal vertex error below.
  std::vector<Errors> per_iteration;
  const RunReport rep = optimize(*job.problem, job.options, [&](const IterationRecord&, const Problem& p) {
    per_iteration.push_back(errors(m, p.model_positions(), gt, crease));
  });
  const std::vector<Vec3> result = job.problem->model_positions();
  REQUIRE(result.size() == gt.size());

  const Errors e0 = errors(m, m.positions(), gt, crease);
  const Errors e = errors(m, result, gt, crease);
  // Two baselines: the plain uniform Laplacian and its normal component only.
  const Baseline plain = laplacian_at(m, m.positions(), gt, crease, e.vertex, false);
  const Baseline normal = laplacian_at(m, m.positions(), gt, crease, e.vertex, true);
  const Errors &lap = plain.errors, &nlap = normal.errors;
  MESSAGE(name << " (" << m.num_vertices() << " V, " << crease.size() << " crease faces), " << rep.iterations.size()
          << " iterations, " << rep.seconds << " s (" << rep.reason << ")\n"
          << "  mean vertex distance  " << e0.vertex << " -> " << e.vertex << "; Laplacian " << lap.vertex << " ("
          << plain.steps << " steps), along the normal " << nlap.vertex << " (" << normal.steps << " steps)\n"
          << "  normal error (deg)    " << e0.normal << " -> " << e.normal << "; Laplacian " << lap.normal
          << ", along the normal " << nlap.normal << "\n"
          << "  crease normal error   " << e0.crease << " -> " << e.crease << "; Laplacian " << lap.crease
          << ", along the normal " << nlap.crease);
  CHECK(e.vertex < e0.vertex);
  CHECK(e.normal < e0.normal);
  CHECK(e.crease < e0.crease);
  // At equal vertex error the creases are sharper than after Laplacian smoothing: at the
  // first Laplacian step as close to the ground truth as denoise's result or, when no step
  // gets that close, at the Laplacian's closest step compared with the first iterate of
  // denoise that is as close.
  for (const Baseline& b : {plain, normal}) {
    const Errors& l = b.errors;
    if (b.reached) {
      CHECK(e.crease < l.crease);
      continue;
    }
    CHECK(e.crease < l.crease);
    const auto early = std::find_if(per_iteration.begin(), per_iteration.end(),
                                    [&](const Errors& x) { return x.vertex <= l.vertex; });
    REQUIRE(early != per_iteration.end());
    MESSAGE("  iteration " << (early - per_iteration.begin()) + 1 << " of the run: vertex distance "
                           << early->vertex << ", normal error " << early->normal << ", crease normal error "
                           << early->crease << " (Laplacian at its closest, vertex distance " << l.vertex << ": "
                           << l.crease << ")");
    CHECK(early->crease < l.crease);
  }
}

// A noisy / ground-truth pair of ../shared/data/features (same connectivity) under class
// `cls`; the class's iteration count unless `iterations` > 0.
void check_file_pair(const std::string& cls, const std::string& noisy_file, const std::string& truth_file,
                     int iterations = 0) {
  const std::string noisy = "features/" + noisy_file, truth = "features/" + truth_file;
  if (!test::have_shared_data(noisy) || !test::have_shared_data(truth)) {
    MESSAGE("skipped: " << test::shared_data(noisy) << " or " << truth_file << " is absent");
    return;
  }
  const LoadedMesh input = read_mesh(test::shared_data(noisy));
  const LoadedMesh ground = read_mesh(test::shared_data(truth));
  REQUIRE(ground.mesh.num_vertices() == input.mesh.num_vertices());
  REQUIRE(ground.mesh.num_faces() == input.mesh.num_faces());
  nlohmann::json recipe = {{"mesh", {{"file", test::shared_data(noisy)}}}, {"class", cls}};
  if (iterations > 0) recipe["stop"]["max_iterations"] = iterations;
  check_denoising(cls + ": " + noisy_file, input.mesh, ground.mesh.positions(), recipe);
}

}  // namespace

TEST_CASE("total-absolute-curvature: twelve (impulsive noise) gets closer to the ground truth, creases sharper "
          "than Laplacian" *
          test::needs_shared("features/twelve_impulsive_noisy.obj")) {
  // The command, kappa optimize noisy.obj --class total-absolute-curvature;
  // 15 iterations to keep the suite short (the class's 30: docs/examples.md).
  check_file_pair("total-absolute-curvature", "twelve_impulsive_noisy.obj", "twelve_original.obj", 15);
}

TEST_CASE("denoise: twelve (impulsive noise) gets closer to the ground truth, creases sharper than Laplacian" *
          test::needs_shared("features/twelve_impulsive_noisy.obj")) {
  check_file_pair("denoise", "twelve_impulsive_noisy.obj", "twelve_original.obj", 8);
}

TEST_CASE("denoise: fandisk (Gaussian noise 0.3) gets closer to the ground truth, creases sharper than Laplacian" *
          test::needs_shared("features/fandisk_noisy0.3.obj")) {
  check_file_pair("denoise", "fandisk_noisy0.3.obj", "fandisk_original.obj", 8);
}

TEST_CASE("denoise: block (Gaussian noise 0.4, genus 3) gets closer to the ground truth, creases sharper" *
          test::needs_shared("features/block_noisy.obj")) {
  check_file_pair("denoise", "block_noisy.obj", "block_original.obj", 8);
}

TEST_CASE("denoise: an open mesh (kink-and-buckle, interior perturbed along the normal) keeps its crease") {
  // Interior vertices moved by up to 0.02 (a third of the edge length) along the normal.
  const nlohmann::json noisy = {{"generate", "kink_buckle"}, {"perturb", 0.02}, {"seed", 3}};
  const Job clean = test::job({{"mesh", {{"generate", "kink_buckle"}}}, {"class", "denoise"}});
  const Job start = test::job({{"mesh", noisy}, {"class", "denoise"}});
  Mesh m = start.problem->mesh();
  m.positions() = start.problem->model_positions();
  check_denoising("kink_buckle perturbed 0.02", m, clean.problem->model_positions(),
                  {{"mesh", noisy}, {"class", "denoise"}});
}
