// kappa curvature MESH: per-vertex principal curvatures and directions, mean and
// Gaussian curvature by the calibrated shape operator, the osculating paraboloid, CGAL's
// jet fitting, or H alone by the cotangent Laplacian (kappa/curvature.h), as PLY vertex
// properties and a summary on stdout.
#include "commands.h"
#include "run_job.h"  // check_outputs

#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/mesh_io.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

namespace kappa::cli {

namespace {

void print_summary(const std::string& title, const std::vector<VertexCurvature>& c) {
  const size_t n = c.size();
  std::vector<double> k1(n), k2(n), h(n), k(n);
  for (size_t v = 0; v < n; ++v) {
    k1[v] = c[v].k1;
    k2[v] = c[v].k2;
    h[v] = c[v].H();
    k[v] = c[v].K();
  }
  const auto s = summarize(h, c);
  std::printf("%s (%d of %zu vertices estimated)\n", title.c_str(), s.count, n);
  std::printf("  %-3s %13s %13s %13s %13s\n", "", "min", "median", "max", "mean |.|");
  for (const auto& [name, values] : {std::pair<const char*, const std::vector<double>*>{"k1", &k1},
                                     {"k2", &k2}, {"H", &h}, {"K", &k}}) {
    const auto q = summarize(*values, c);
    std::printf("  %-3s %13.6e %13.6e %13.6e %13.6e\n", name, q.min, q.median, q.max, q.mean_abs);
  }
}

void print_h_summary(const std::string& title, const std::vector<double>& h) {
  std::vector<VertexCurvature> valid(h.size());
  for (size_t v = 0; v < h.size(); ++v) valid[v].valid = std::isfinite(h[v]);
  const auto q = summarize(h, valid);
  std::printf("%s (%d of %zu vertices estimated)\n", title.c_str(), q.count, h.size());
  std::printf("  %-3s %13s %13s %13s %13s\n", "", "min", "median", "max", "mean |.|");
  std::printf("  %-3s %13.6e %13.6e %13.6e %13.6e\n", "H", q.min, q.median, q.max, q.mean_abs);
}

}  // namespace

void add_curvature(CLI::App& app, GlobalOptions&) {
  struct Args {
    std::string mesh, output, method = "both", calibration = "cubic";
    int rings = 0, degree = 4;
    double radius = 0;
  };
  auto a = std::make_shared<Args>();
  auto* c = app.add_subcommand("curvature", "per-vertex principal curvatures, directions, H and K of a mesh");
  c->footer(
      "Per-vertex principal curvatures k1 >= k2, directions d1 d2, H = (k1+k2)/2 and K = k1 k2 (sign: a\n"
      "sphere with outward normals has H = +1/R; units: 1/model length). Methods: shape-operator (the\n"
      "operator W of the shape_operator term, --calibration cubic (default), quadratic or area), paraboloid\n"
      "(one-ring osculating paraboloid, --rings 1 or 2), both (these two), jet (CGAL Monge jet fitting,\n"
      "--degree 2|3|4, neighbourhood --rings N (default 2) or --radius R in model units; noisy meshes\n"
      "want a radius of a few mean edge lengths), cotan (H alone from the cotangent Laplacian, signed\n"
      "against the vertex normal). Prints min/median/max per method. With -o, writes a PLY with the\n"
      "vertex properties k1 k2 H K d1x d1y d1z d2x d2y d2z valid (cotan: H valid); with --method both\n"
      "the shape-operator values carry these names and the paraboloid ones the prefix 'paraboloid_'.\n"
      "Boundary and isolated vertices are not estimated: NaN and valid = 0. Accuracy of each method:\n"
      "docs/curvature.md (kappa bench curvature).");
  c->add_option("mesh", a->mesh, "input mesh (.obj, .off, .ply, .stl; also gzip-compressed, e.g. .ply.gz)")->required();
  c->add_option("-o,--output", a->output, "output PLY with the per-vertex fields")->type_name("FIELDS.ply");
  c->add_option("--method", a->method, "shape-operator, paraboloid, both (default), jet or cotan")
      ->check(CLI::IsMember({"shape-operator", "paraboloid", "both", "jet", "cotan"}));
  c->add_option("--rings", a->rings,
                "neighbourhood rings: paraboloid 1 (default; two-ring at valence < 5) or 2; jet N >= 1 "
                "(default 2)");
  c->add_option("--degree", a->degree, "jet degree: 2, 3 or 4 (default 4)")->check(CLI::IsMember({2, 3, 4}));
  c->add_option("--radius", a->radius, "jet neighbourhood: the vertices within this distance (model units)")
      ->check(CLI::PositiveNumber);
  c->add_option("--calibration", a->calibration, "shape operator calibration: cubic (default), quadratic or area")
      ->check(CLI::IsMember({"cubic", "quadratic", "area"}));
  c->final_callback([a] {
    check_outputs({{a->output, OutputPath::fields, "-o"}}, {a->mesh});
    if (!std::filesystem::exists(a->mesh)) throw InputError("cannot read '" + a->mesh + "': no such file");
    LoadedMesh in = read_mesh(a->mesh);
    for (const auto& w : in.warnings) std::fprintf(stderr, "kappa: warning: %s\n", w.c_str());
    const Mesh& mesh = in.mesh;
    std::printf("kappa: curvature of %s (|V| %d, |E| %d, |F| %d, %d interior vertices)\n", a->mesh.c_str(),
                mesh.num_vertices(), mesh.num_edges(), mesh.num_faces(), mesh.num_interior_vertices());
    CurvatureRequest request;
    request.method = a->method;
    request.calibration = a->calibration;
    request.rings = a->rings;
    request.degree = a->degree;
    request.radius = a->radius;
    Fields fields;
    for (const auto& e : estimate_curvatures(mesh, mesh.positions(), request, fields)) {
      if (request.method == "cotan") {
        print_h_summary(e.title, e.mean_curvature_only);
        continue;
      }
      print_summary(e.title, e.curvatures);
      if (e.has_calibration_stats) {
        const auto& stats = e.calibration_stats;
        std::printf("  calibration: %d of %d interior vertices use the area rows (no unfolded frame), %d tilted "
                    "frames (the star folds in the plane of the vertex normal), %d weak stars (blended)%s\n",
                    stats.area_fallback, stats.interior, stats.tilted, stats.weak,
                    request.calibration == "cubic"
                        ? fmt::format(", {} without a cubic correction (no full-rank fit), {} with it capped at "
                                      "{:g} of N_t",
                                      stats.no_cubic, stats.cubic_capped, kShapeOperatorCubicCap)
                              .c_str()
                        : "");
      }
    }
    if (!a->output.empty()) {
      write_mesh(a->output, mesh, fields);
      std::printf("wrote %s\n", a->output.c_str());
    }
  });
}

}  // namespace kappa::cli
