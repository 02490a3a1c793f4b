// kappa gen SHAPE: the thesis's example shapes (kappa/generate.h).
#include "commands.h"
#include "session.h"  // parse_param

#include <kappa/error.h>
#include <kappa/generate.h>
#include <kappa/mesh_io.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <optional>

namespace kappa::cli {

void add_gen(CLI::App& app, GlobalOptions&) {
  struct Args {
    std::string shape, output;
    std::vector<std::string> params;
    // Unset unless given; generate() checks what is given (a negative count, a NaN radius).
    std::optional<double> radius, height;
    std::optional<int> segments, rings;
    double perturb = 0;
    std::uint64_t seed = 1;
    std::string perturb_mode = "normal";
    bool quad = false, list = false;
  };
  auto a = std::make_shared<Args>();
  auto* c = app.add_subcommand("gen", "generate an example mesh (cylinder, catenoid, helicoid, sphere, ...)");
  c->add_option("shape", a->shape, "shape name (--list shows all with their parameters)");
  c->add_option("-o,--output", a->output, "output mesh (.obj, .ply, .off or .stl)");
  c->add_option("--radius", a->radius, "radius (shapes that have one)");
  c->add_option("--height", a->height, "height (surfaces of revolution)");
  c->add_option("--segments", a->segments, "vertices around");
  c->add_option("--rings", a->rings, "vertex rings along the axis");
  c->add_option("--param", a->params, "KEY=VALUE shape parameter (repeatable)");
  c->add_flag("--quad", a->quad, "quads instead of triangles");
  c->add_option("--perturb", a->perturb, "displace interior vertices by up to this amount (model units)");
  c->add_option("--perturb-mode", a->perturb_mode, "normal (along the surface normal) or random");
  c->add_option("--seed", a->seed, "seed of the perturbation");
  c->add_flag("--list", a->list, "list the shapes and their parameters");
  c->final_callback([a] {
    if (a->list || a->shape.empty()) {
      for (const auto& s : generator_shapes()) {
        std::printf("%-16s %s%s\n", s.name.c_str(), s.summary.c_str(), s.supports_quad ? " (--quad)" : "");
        std::string p;
        for (const auto& [k, v] : s.params) p += fmt::format(" {}={:g}", k, v);
        std::printf("%-16s%s\n", "", p.c_str());
      }
      if (!a->list) throw InputError("gen needs a SHAPE (see the list above)");
      return;
    }
    if (a->output.empty()) throw InputError("gen needs -o OUT.obj");
    ShapeSpec spec;
    spec.shape = a->shape;
    if (a->radius) spec.params["radius"] = *a->radius;
    if (a->height) spec.params["height"] = *a->height;
    if (a->segments) spec.params["segments"] = *a->segments;
    if (a->rings) spec.params["rings"] = *a->rings;
    for (const auto& p : a->params) {
      auto [k, v] = parse_param(p);
      if (!v.is_number()) throw InputError("--param " + k + " needs a number");
      spec.params[k] = v.get<double>();
    }
    spec.quad = a->quad;
    spec.perturb = a->perturb;
    spec.perturb_mode = a->perturb_mode;
    spec.seed = a->seed;
    GeneratedMesh g = generate(spec);
    Mesh mesh = Mesh::build(std::move(g.soup), a->shape);
    write_mesh(a->output, mesh);
    std::printf("wrote %s: %s\n", a->output.c_str(), g.description.c_str());
  });
}

}  // namespace kappa::cli
