// kappa bench curvature: the accuracy and speed of every curvature estimator of
// kappa/curvature.h on meshes with closed-form curvature (kappa/analytic_surfaces.h),
// generated here, at several resolutions; and, with --calibration, the fallback counts of
// the shape operator's quadratic calibration on given meshes. Tables: docs/curvature.md.
//
// Error of an estimate at a vertex with exact k1 >= k2:
//     e_k = max(|k1 - k1*|, |k2 - k2*|) / max(|k1*|, |k2*|),
// e_H = |H - H*| / max(|k1*|, |k2*|) for the H-only cotan method (and reported for all).
// Statistics over the interior vertices: every vertex of a closed surface; on open ones the
// vertices at least 4 rings from the boundary (so that every neighbourhood used is whole).
// An estimator that leaves an interior vertex invalid counts it as e = infinity (reported).
// Order between two resolutions: log(e_coarse / e_fine) / log(h_coarse / h_fine), h the
// mean edge length. Time: wall time of the estimator (all threads) per 100k vertices.
#include "commands.h"

#include <kappa/analytic_surfaces.h>
#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/geometry.h>
#include <kappa/mesh_io.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace kappa::cli {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A method name of the bench: shape-operator, shape-operator-quadratic, shape-operator-area, paraboloid,
// paraboloid-2ring, cotan, jetD (default rings), jetD-Nring, jetD-Xh (radius X times the
// mean edge length).
struct Method {
  std::string name;
  enum class Kind { shape_operator, shape_operator_quadratic, shape_operator_area, paraboloid, jet, cotan } kind;
  int rings = 1;
  JetOptions jet;
  double radius_h = 0;  // jet radius in mean edge lengths
};

Method parse_method(const std::string& name) {
  Method m{name, Method::Kind::paraboloid};
  if (name == "shape-operator") m.kind = Method::Kind::shape_operator;
  else if (name == "shape-operator-quadratic") m.kind = Method::Kind::shape_operator_quadratic;
  else if (name == "shape-operator-area") m.kind = Method::Kind::shape_operator_area;
  else if (name == "paraboloid") m.rings = 1;
  else if (name == "paraboloid-2ring") m.rings = 2;
  else if (name == "cotan") m.kind = Method::Kind::cotan;
  else if (name.rfind("jet", 0) == 0 && name.size() >= 4 && name[3] >= '2' && name[3] <= '4') {
    m.kind = Method::Kind::jet;
    m.jet.degree = name[3] - '0';
    const std::string rest = name.substr(4);
    int n = 0;
    double x = 0;
    char tail[16] = {0};
    if (rest.empty()) {
    } else if (std::sscanf(rest.c_str(), "-%dring%15s", &n, tail) == 1 && n > 0) {
      m.jet.rings = n;
    } else if (std::sscanf(rest.c_str(), "-%lfh%15s", &x, tail) == 1 && x > 0) {
      m.radius_h = x;
    } else {
      throw InputError("bench curvature: method '" + name + "': jetD, jetD-Nring or jetD-Xh expected");
    }
  } else {
    throw InputError("bench curvature: unknown method '" + name +
                     "' (shape-operator, shape-operator-quadratic, shape-operator-area, paraboloid, paraboloid-2ring, cotan, jet2..4, "
                     "jetD-Nring, jetD-Xh)");
  }
  return m;
}

struct MeshKind {
  std::string surface, sampling;
  double noise = 0;
  std::string label() const {
    return surface + " " + sampling + (noise > 0 ? fmt::format(" noise {:g}", noise) : std::string());
  }
};

struct Stats {
  double median = NAN, p90 = NAN, max = NAN, median_h = NAN, max_h = NAN;
  double max_valence5 = NAN;  // the maximum over the measured vertices of valence >= 5
  int invalid = 0, count = 0;
};

double quantile(std::vector<double>& x, double q) {
  if (x.empty()) return NAN;
  std::sort(x.begin(), x.end());
  const double at = q * static_cast<double>(x.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(at)), hi = std::min(x.size() - 1, lo + 1);
  return x[lo] + (at - static_cast<double>(lo)) * (x[hi] - x[lo]);
}

// Vertices at least `rings` + 1 rings away from the boundary (all, on closed meshes).
std::vector<int> measured_vertices(const Mesh& mesh, int rings) {
  std::vector<char> skip(mesh.num_vertices(), 0);
  for (int v = 0; v < mesh.num_vertices(); ++v) skip[v] = !is_interior_vertex(mesh, v);
  for (int r = 0; r < rings; ++r) {
    auto s = skip;
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (skip[v] && !mesh.is_isolated_vertex(v))
        for (int j : mesh.vertex_neighbors(v)) s[j] = 1;
    skip = std::move(s);
  }
  std::vector<int> out;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (!skip[v]) out.push_back(v);
  return out;
}

struct Row {
  MeshKind kind;
  int target = 0, vertices = 0;
  double h = 0;
  std::string method;
  Stats stats;
  double seconds = 0;
};

Row measure(const MeshKind& kind, int target, const Method& method, const AnalyticMesh& am, const Mesh& mesh,
            const std::vector<int>& measured, double h) {
  using Clock = std::chrono::steady_clock;
  const auto& p = mesh.positions();
  std::vector<VertexCurvature> c;
  std::vector<double> hh;
  const auto t0 = Clock::now();
  switch (method.kind) {
    case Method::Kind::shape_operator: c = curvature_shape_operator(mesh, p, ShapeOperatorCalibration::cubic); break;
    case Method::Kind::shape_operator_quadratic:
      c = curvature_shape_operator(mesh, p, ShapeOperatorCalibration::quadratic);
      break;
    case Method::Kind::shape_operator_area: c = curvature_shape_operator(mesh, p, ShapeOperatorCalibration::area); break;
    case Method::Kind::paraboloid: c = curvature_paraboloid(mesh, p, method.rings); break;
    case Method::Kind::cotan: hh = mean_curvature_cotan(mesh, p); break;
    case Method::Kind::jet: {
      JetOptions o = method.jet;
      if (method.radius_h > 0) o.radius = method.radius_h * h;
      c = curvature_jet(mesh, p, o);
      break;
    }
  }
  Row row{kind, target, mesh.num_vertices(), h, method.name, {}, std::chrono::duration<double>(Clock::now() - t0).count()};
  std::vector<double> ek, eh;
  double max5 = 0;
  for (int v : measured) {
    const double scale = std::max(std::abs(am.k1[v]), std::abs(am.k2[v]));
    const double exact_h = 0.5 * (am.k1[v] + am.k2[v]);
    if (method.kind == Method::Kind::cotan) {
      if (!std::isfinite(hh[v])) {
        ++row.stats.invalid;
        eh.push_back(kInf);
      } else {
        eh.push_back(std::abs(hh[v] - exact_h) / scale);
      }
      continue;
    }
    if (!c[v].valid) {
      ++row.stats.invalid;
      ek.push_back(kInf);
      eh.push_back(kInf);
      continue;
    }
    ek.push_back(std::max(std::abs(c[v].k1 - am.k1[v]), std::abs(c[v].k2 - am.k2[v])) / scale);
    eh.push_back(std::abs(c[v].H() - exact_h) / scale);
    if (mesh.valence(v) >= 5) max5 = std::max(max5, ek.back());
  }
  row.stats.count = static_cast<int>(measured.size());
  if (method.kind == Method::Kind::cotan) ek = eh;  // H only: its table columns are e_H
  if (!ek.empty()) {
    row.stats.median = quantile(ek, 0.5);
    row.stats.p90 = quantile(ek, 0.9);
    row.stats.max = ek.back();
  }
  row.stats.max_valence5 = method.kind == Method::Kind::cotan ? NAN : max5;
  row.stats.median_h = quantile(eh, 0.5);
  row.stats.max_h = eh.empty() ? NAN : eh.back();
  return row;
}

double order(double e_coarse, double e_fine, double h_coarse, double h_fine) {
  return std::log(e_coarse / e_fine) / std::log(h_coarse / h_fine);
}

// A table cell in scientific notation; "-" for NaN (no value), "inf" for infinity.
std::string sci_cell(double v) {
  if (std::isnan(v)) return "-";
  if (std::isinf(v)) return "inf";
  return fmt::format("{:.2e}", v);
}
std::string fixed2(double v) { return std::isfinite(v) ? fmt::format("{:.2f}", v) : "-"; }

// Valence histogram of the interior vertices: "3:n 4:n ..." for valences other than 6 and
// the share of valence 6.
std::string valences(const Mesh& mesh) {
  std::map<int, int> count;
  int interior = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (is_interior_vertex(mesh, v)) {
      ++count[mesh.valence(v)];
      ++interior;
    }
  std::string out = fmt::format("valence 6: {:.1f}%", 100.0 * count[6] / std::max(1, interior));
  for (const auto& [k, n] : count)
    if (k != 6 && n > 0) out += fmt::format(", {}: {}", k, n);
  return out;
}

// The fallback counts of the quadratic calibration on one mesh: the rule of this version
// (only folded stars use the area rows) and the rule before it (also stars whose map m had
// a singular value outside [A/4, 4A], in the (xx, xy, yy) entries), the tilted frames and
// the weak stars.
struct CalibrationCounts {
  int interior = 0, fallback = 0, fallback_before = 0, weak = 0, tilted = 0, no_cubic = 0, cubic_capped = 0;
};

CalibrationCounts calibration_counts(const Mesh& mesh, const std::vector<Vec3>& positions) {
  CalibrationCounts out;
  ShapeOperatorCalibrationStats stats;
  curvature_shape_operator(mesh, positions, ShapeOperatorCalibration::cubic, &stats);
  out.interior = stats.interior;
  out.fallback = stats.area_fallback;
  out.weak = stats.weak;
  out.tilted = stats.tilted;
  out.no_cubic = stats.no_cubic;
  out.cubic_capped = stats.cubic_capped;
  GeometryCache g;
  g.update(mesh, positions.data());
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (!is_interior_vertex(mesh, v)) continue;
    const Vec3 n = g.vertex_normal[v];
    const double area = g.vertex_area[v];
    Vec3 t1, t2;
    tangent_basis(n, t1, t2);
    Eigen::Matrix3d m;
    if (!shape_operator_quadratic_map(mesh, positions.data(), v, t1, t2, n, m)) {
      ++out.fallback_before;
      continue;
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m.transpose() * m, Eigen::EigenvaluesOnly);
    const double lo = std::sqrt(std::max(es.eigenvalues()(0), 0.0)), hi = std::sqrt(es.eigenvalues()(2));
    if (!(lo > 0.25 * area && hi < 4.0 * area)) ++out.fallback_before;
  }
  return out;
}

std::vector<int> parse_sizes(const std::vector<std::string>& s) {
  std::vector<int> out;
  for (const auto& x : s) {
    int v = 0;
    if (std::sscanf(x.c_str(), "%d", &v) != 1 || v < 50) throw InputError("--sizes: '" + x + "' is not a count >= 50");
    out.push_back(v);
  }
  return out;
}

}  // namespace

void add_bench_curvature(CLI::App& bench, GlobalOptions&) {
  struct Args {
    std::vector<std::string> sizes{"2000", "8000", "32000"};
    std::vector<std::string> meshes{"sphere:regular", "sphere:random", "sphere:cvt", "ellipsoid:random",
                                    "ellipsoid:cvt", "torus:regular", "torus:random", "torus:cvt",
                                    "saddle:regular", "saddle:random", "saddle:cvt", "cylinder:random",
                                    "sphere:random:0.01", "torus:random:0.01"};
    std::vector<std::string> methods{"shape-operator", "shape-operator-quadratic", "shape-operator-area", "paraboloid", "paraboloid-2ring",
                                     "jet2", "jet3", "jet4", "jet4-3ring", "jet2-5h", "jet3-5h", "jet4-6h", "cotan"};
    std::vector<std::string> calibration;
    std::string json_out, write_dir;
    std::uint64_t seed = 1;
  };
  auto a = std::make_shared<Args>();
  auto* c = bench.add_subcommand(
      "curvature", "curvature estimators on generated meshes with exact curvature: error, convergence order, time");
  c->footer(
      "Meshes SURFACE:SAMPLING[:NOISE] (surfaces sphere, ellipsoid, torus, saddle, cylinder; samplings regular,\n"
      "random, cvt; NOISE: normal noise in mean edge lengths, kappa/analytic_surfaces.h). Methods:\n"
      "shape-operator (the cubic calibration of the shape_operator term, its default),\n"
      "shape-operator-quadratic (the calibration before, without the cubic correction), shape-operator-area,\n"
      "paraboloid, paraboloid-2ring, cotan (H only), jetD (CGAL jet of degree D = 2..4, default rings),\n"
      "jetD-Nring, jetD-Xh (radius X mean edge lengths). Error e_k = max(|dk1|, |dk2|) / max(|k1|, |k2|)\n"
      "over the interior vertices (open surfaces: 4 rings or more from the boundary); order =\n"
      "log(e_coarse / e_fine) / log(h_coarse / h_fine). --calibration MESH... instead counts the vertices\n"
      "where the quadratic calibration falls back to the area rows (now and with the rule before).");
  c->add_option("--sizes", a->sizes, "approximate vertex counts (comma separated)")->delimiter(',');
  c->add_option("--meshes", a->meshes, "SURFACE:SAMPLING[:NOISE] (comma separated)")->delimiter(',');
  c->add_option("--methods", a->methods, "estimators (comma separated)")->delimiter(',');
  c->add_option("--seed", a->seed, "seed of the random samplings and the noise");
  c->add_option("--json", a->json_out, "also write every row as JSON");
  c->add_option("--write-meshes", a->write_dir, "also write each generated mesh into this folder (.obj)");
  c->add_option("--calibration", a->calibration, "mesh files: count the calibration's fallbacks instead")
      ->expected(0, -1);
  c->final_callback([a] {
    if (!a->calibration.empty()) {
      nlohmann::json rows = nlohmann::json::array();
      std::printf("| mesh | interior vertices | fallback before (share) | fallback now (share) | tilted frames | "
                  "weak stars | no cubic correction | cubic correction capped |\n");
      std::printf("|---|---|---|---|---|---|---|---|\n");
      for (const auto& path : a->calibration) {
        LoadedMesh in;
        try {
          in = read_mesh(path);
        } catch (const Error& e) {
          std::printf("| %s | not read: %s | | | | | | |\n", path.c_str(), e.what());
          continue;
        }
        const CalibrationCounts k = calibration_counts(in.mesh, in.mesh.positions());
        const double share = 100.0 / std::max(1, k.interior);
        std::printf(
            "| %s | %d | %d (%.2f%%) | %d (%.2f%%) | %d (%.2f%%) | %d (%.2f%%) | %d (%.2f%%) | %d (%.2f%%) |\n",
            path.c_str(), k.interior, k.fallback_before, share * k.fallback_before, k.fallback, share * k.fallback,
            k.tilted, share * k.tilted, k.weak, share * k.weak, k.no_cubic, share * k.no_cubic, k.cubic_capped,
            share * k.cubic_capped);
        std::fflush(stdout);
        rows.push_back({{"mesh", path}, {"interior", k.interior}, {"fallback_before", k.fallback_before},
                        {"fallback", k.fallback}, {"tilted", k.tilted}, {"weak", k.weak},
                        {"no_cubic", k.no_cubic}, {"cubic_capped", k.cubic_capped}});
      }
      if (!a->json_out.empty()) write_file_atomically(a->json_out, rows.dump(1) + "\n");
      return;
    }
    const std::vector<int> sizes = parse_sizes(a->sizes);
    std::vector<Method> methods;
    for (const auto& m : a->methods) methods.push_back(parse_method(m));
    std::vector<MeshKind> kinds;
    for (const auto& m : a->meshes) {
      MeshKind k;
      char surface[32] = {0}, sampling[32] = {0};
      double noise = 0;
      const int n = std::sscanf(m.c_str(), "%31[^:]:%31[^:]:%lf", surface, sampling, &noise);
      if (n < 2) throw InputError("--meshes: '" + m + "' must be SURFACE:SAMPLING[:NOISE]");
      k.surface = surface;
      k.sampling = sampling;
      k.noise = n == 3 ? noise : 0.0;
      kinds.push_back(k);
    }
    {
      const std::time_t now = std::time(nullptr);
      char date[32];
      std::strftime(date, sizeof date, "%Y-%m-%d", std::localtime(&now));
      std::printf("kappa bench curvature, %s, %u hardware threads, seed %llu\n", date,
                  std::thread::hardware_concurrency(), static_cast<unsigned long long>(a->seed));
    }
    nlohmann::json json = nlohmann::json::array();
    for (const auto& kind : kinds) {
      // rows[method][size]
      std::vector<std::vector<Row>> rows(methods.size());
      std::vector<std::string> notes;
      for (int target : sizes) {
        AnalyticMeshSpec spec;
        spec.surface = kind.surface;
        spec.sampling = kind.sampling;
        spec.vertices = target;
        spec.noise = kind.noise;
        spec.seed = a->seed;
        AnalyticMesh am = analytic_mesh(spec);
        const std::string description = am.description;
        const Mesh mesh = Mesh::build(am.soup, kind.label());
        const double h = mean_edge_length(mesh, mesh.positions().data());
        const std::vector<int> measured = measured_vertices(mesh, 3);
        if (!a->write_dir.empty()) {
          std::string name = fmt::format("{}_{}_{}", kind.surface, kind.sampling, mesh.num_vertices());
          if (kind.noise > 0) name += fmt::format("_noise{:g}", kind.noise);
          write_mesh(a->write_dir + "/" + name + ".obj", mesh);
        }
        notes.push_back(fmt::format("{}; {} measured; {}", description, measured.size(), valences(mesh)));
        for (size_t m = 0; m < methods.size(); ++m) {
          Row r = measure(kind, target, methods[m], am, mesh, measured, h);
          json.push_back({{"surface", kind.surface}, {"sampling", kind.sampling}, {"noise", kind.noise},
                          {"target", target}, {"vertices", r.vertices}, {"h", h}, {"method", r.method},
                          {"median", r.stats.median}, {"p90", r.stats.p90}, {"max", r.stats.max},
                          {"median_H", r.stats.median_h}, {"max_H", r.stats.max_h},
                          {"max_valence5", r.stats.max_valence5},
                          {"invalid", r.stats.invalid}, {"measured", r.stats.count}, {"seconds", r.seconds},
                          {"seconds_per_100k", r.seconds * 1e5 / r.vertices}});
          rows[m].push_back(std::move(r));
        }
      }
      // One table per mesh kind: per size median and max of e_k, orders of the median and
      // the max between the last two sizes, time per 100k vertices on the largest.
      std::printf("\n%s\n", kind.label().c_str());
      for (const auto& n : notes) std::printf("  %s\n", n.c_str());
      std::string head = "| method |", rule = "|---|";
      for (const auto& r : rows[0]) {
        head += fmt::format(" {} median | max |", r.vertices);
        rule += "---|---|";
      }
      head += " order median | order max | max at valence >= 5 (largest) | H median (largest) | s / 100k |";
      rule += "---|---|---|---|---|";
      std::printf("%s\n%s\n", head.c_str(), rule.c_str());
      for (size_t m = 0; m < methods.size(); ++m) {
        const auto& rs = rows[m];
        std::string line = "| " + methods[m].name + (methods[m].kind == Method::Kind::cotan ? " (e_H)" : "") + " |";
        for (const auto& r : rs) line += " " + sci_cell(r.stats.median) + " | " + sci_cell(r.stats.max) + " |";
        std::string om = "-", ox = "-";
        if (rs.size() >= 2) {
          const Row &c0 = rs[rs.size() - 2], &c1 = rs.back();
          om = fixed2(order(c0.stats.median, c1.stats.median, c0.h, c1.h));
          ox = fixed2(order(c0.stats.max, c1.stats.max, c0.h, c1.h));
          if (rs.size() >= 3) {
            const Row& cm = rs[rs.size() - 3];
            om = fixed2(order(cm.stats.median, c0.stats.median, cm.h, c0.h)) + ", " + om;
          }
        }
        line += " " + om + " | " + ox + " | " + sci_cell(rs.back().stats.max_valence5) + " | " +
                sci_cell(rs.back().stats.median_h) + " | " +
                fmt::format("{:.3f}", rs.back().seconds * 1e5 / rs.back().vertices) + " |";
        if (rs.back().stats.invalid) line += fmt::format(" ({} invalid)", rs.back().stats.invalid);
        std::printf("%s\n", line.c_str());
      }
      std::fflush(stdout);
    }
    if (!a->json_out.empty()) write_file_atomically(a->json_out, json.dump(1) + "\n");
  });
}

}  // namespace kappa::cli
