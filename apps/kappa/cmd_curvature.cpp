// kappa curvature MESH: per-vertex principal curvatures and directions, mean and
// Gaussian curvature by the calibrated shape operator and/or the osculating paraboloid
// (kappa/curvature.h), as PLY vertex properties and a summary on stdout.
#include "commands.h"

#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/mesh_io.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>

namespace kappa::cli {

namespace {

// Adds k1 k2 H K d1x d1y d1z d2x d2y d2z valid under `prefix`; invalid (boundary,
// isolated) vertices get NaN and valid = 0.
void add_fields(Fields& fields, const std::string& prefix, const std::vector<VertexCurvature>& c) {
  const size_t n = c.size();
  std::vector<double> k1(n), k2(n), h(n), k(n), valid(n);
  std::vector<std::vector<double>> d(6, std::vector<double>(n));
  for (size_t v = 0; v < n; ++v) {
    const bool ok = c[v].valid;
    k1[v] = ok ? c[v].k1 : NAN;
    k2[v] = ok ? c[v].k2 : NAN;
    h[v] = ok ? c[v].H() : NAN;
    k[v] = ok ? c[v].K() : NAN;
    valid[v] = ok ? 1 : 0;
    for (int a = 0; a < 3; ++a) {
      d[a][v] = ok ? c[v].d1[a] : NAN;
      d[3 + a][v] = ok ? c[v].d2[a] : NAN;
    }
  }
  fields.add_vertex(prefix + "k1", std::move(k1));
  fields.add_vertex(prefix + "k2", std::move(k2));
  fields.add_vertex(prefix + "H", std::move(h));
  fields.add_vertex(prefix + "K", std::move(k));
  const char* names[6] = {"d1x", "d1y", "d1z", "d2x", "d2y", "d2z"};
  for (int a = 0; a < 6; ++a) fields.add_vertex(prefix + names[a], std::move(d[a]));
  fields.add_vertex(prefix + "valid", std::move(valid));
}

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

}  // namespace

void add_curvature(CLI::App& app, GlobalOptions&) {
  struct Args {
    std::string mesh, output, method = "both";
    int rings = 1;
  };
  auto a = std::make_shared<Args>();
  auto* c = app.add_subcommand("curvature", "per-vertex principal curvatures, directions, H and K of a mesh");
  c->footer(
      "Per-vertex principal curvatures k1 >= k2, directions d1 d2, H = (k1+k2)/2 and K = k1 k2\n"
      "(calibrated discrete shape operator and/or osculating paraboloid; sign: a sphere with outward\n"
      "normals has H = +1/R; units: 1/model length). Prints min/median/max per method. With -o, writes a\n"
      "PLY with the vertex properties k1 k2 H K d1x d1y d1z d2x d2y d2z valid; with --method both the\n"
      "shape-operator values carry these names and the paraboloid ones the prefix 'paraboloid_'.\n"
      "Boundary and isolated vertices are not estimated: NaN and valid = 0.");
  c->add_option("mesh", a->mesh, "input mesh (.obj, .off, .ply, .stl; also gzip-compressed, e.g. .ply.gz)")->required();
  c->add_option("-o,--output", a->output, "output PLY with the per-vertex fields")->type_name("FIELDS.ply");
  c->add_option("--method", a->method, "shape-operator, paraboloid or both (default both)")
      ->check(CLI::IsMember({"shape-operator", "paraboloid", "both"}));
  c->add_option("--rings", a->rings, "paraboloid neighbourhood: 1 (one-ring, two-ring at valence < 5) or 2")
      ->check(CLI::IsMember({1, 2}));
  c->final_callback([a] {
    if (!a->output.empty()) {
      const auto ext = std::filesystem::path(a->output).extension().string();
      if (ext != ".ply") throw InputError("curvature: -o needs a .ply file (fields are PLY properties), got '" +
                                          a->output + "'");
    }
    if (!std::filesystem::exists(a->mesh)) throw InputError("cannot read '" + a->mesh + "': no such file");
    LoadedMesh in = read_mesh(a->mesh);
    for (const auto& w : in.warnings) std::fprintf(stderr, "kappa: warning: %s\n", w.c_str());
    const Mesh& mesh = in.mesh;
    std::printf("kappa: curvature of %s (|V| %d, |E| %d, |F| %d, %d interior vertices)\n", a->mesh.c_str(),
                mesh.num_vertices(), mesh.num_edges(), mesh.num_faces(), mesh.num_interior_vertices());
    Fields fields;
    if (a->method != "paraboloid") {
      const auto so = curvature_shape_operator(mesh, mesh.positions());
      print_summary("shape operator (calibrated, thesis (4.5))", so);
      add_fields(fields, "", so);
    }
    if (a->method != "shape-operator") {
      const auto pb = curvature_paraboloid(mesh, mesh.positions(), a->rings);
      print_summary(fmt::format("osculating paraboloid ({}-ring fit)", a->rings), pb);
      add_fields(fields, a->method == "both" ? "paraboloid_" : "", pb);
    }
    if (!a->output.empty()) {
      write_mesh(a->output, mesh, fields);
      std::printf("wrote %s\n", a->output.c_str());
    }
  });
}

}  // namespace kappa::cli
