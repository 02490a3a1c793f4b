// kappa optimize / run / demo.
#include "commands.h"
#include "run_job.h"
#include "session.h"

#include <kappa/error.h>
#include <kappa/mesh_io.h>
#include <kappa/recipe.h>

#include <CLI/CLI.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace kappa::cli {

namespace {

struct OptimizeArgs {
  std::string input, class_name, output, solver, history, fields, report, recipe_out;
  std::string boundary, reference;  // class planar (params of glide_boundary / closeness_reference)
  int iterations = -1;
  std::vector<std::string> params, sets;
  bool verbose = false, strict = false;
};

// "solver.motion=full": sets r["solver"]["motion"] to the value (JSON if it parses, else
// a string). Only object members; the resolved recipe validates keys and types.
void apply_set(nlohmann::json& r, const std::string& assignment) {
  auto [path, value] = parse_param(assignment);
  nlohmann::json* node = &r;
  size_t start = 0;
  for (;;) {
    const size_t dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (key.empty()) throw InputError("--set '" + assignment + "': empty key in '" + path + "'");
    if (!node->is_object() && !node->is_null())
      throw InputError("--set '" + assignment + "': '" + key + "' is inside a value that is not an object");
    if (dot == std::string::npos) {
      (*node)[key] = value;
      return;
    }
    node = &(*node)[key];
    start = dot + 1;
  }
}

std::string default_output(const std::string& input, const std::string& cls) {
  fs::path p(input);
  return (p.stem().string() + "." + cls + ".obj");
}

}  // namespace

void add_optimize(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<OptimizeArgs>();
  auto* c = app.add_subcommand("optimize", "optimise a mesh to a surface class (boundary fixed by default)");
  c->add_option("input", a->input, "input mesh (.obj, .off, .ply)")->required()->type_name("MESH");
  c->add_option("--class", a->class_name, "surface class (see `kappa plugins`)")->required();
  c->add_option("-o,--output", a->output, "result mesh (.obj or .ply); default: <input stem>.<class>.obj");
  c->add_option("--iterations", a->iterations, "maximum number of iterations");
  c->add_option("--solver", a->solver, "linear solver: cholmod (default), ldlt, cg, pcg");
  c->add_option("--param", a->params, "KEY=VALUE parameter of the class or its terms (repeatable)");
  c->add_option("--set", a->sets,
                "PATH=VALUE recipe setting over the class's, e.g. solver.motion=full or stop.max_iterations=50 "
                "(repeatable; docs/recipes.md)");
  c->add_option("--boundary", a->boundary, "boundary vertices (class planar): glide (default), fixed or free")
      ->check(CLI::IsMember({"glide", "fixed", "free"}));
  c->add_option("--reference", a->reference, "reference surface to stay close to (class planar); default: the input")
      ->type_name("REF");
  c->add_option("--history", a->history, "write the convergence history as JSON")->type_name("H.json");
  c->add_option("--fields", a->fields, "write the result with per-vertex fields as PLY")->type_name("F.ply");
  c->add_option("--report", a->report, "write a report folder (index.html, pictures, plot, history)")
      ->type_name("DIR");
  c->add_option("--recipe-out", a->recipe_out, "write the resolved recipe as JSON")->type_name("R.json");
  c->add_flag("--verbose", a->verbose, "one line per iteration on stderr, even when not a terminal");
  c->add_flag("--strict", a->strict, "exit with status 3 if the run does not converge");
  c->final_callback([a, &g] {
    Session s;
    s.load(g.plugin_dirs);
    nlohmann::json r;
    r["mesh"] = {{"file", a->input}};
    r["class"] = a->class_name;
    for (const auto& p : a->params) {
      auto [k, v] = parse_param(p);
      r["params"][k] = v;
    }
    // Shorthands for parameters; a class none of whose terms declares them rejects them.
    if (!a->boundary.empty()) r["params"]["boundary"] = a->boundary;
    if (!a->reference.empty()) r["params"]["reference"] = a->reference;
    for (const auto& set : a->sets) apply_set(r, set);
    if (!a->solver.empty()) r["solver"]["name"] = a->solver;
    if (a->iterations >= 0) r["stop"]["max_iterations"] = a->iterations;
    r["output"]["mesh"] = a->output.empty() ? default_output(a->input, a->class_name) : a->output;
    if (!a->history.empty()) r["output"]["history"] = a->history;
    if (!a->fields.empty()) r["output"]["fields"] = a->fields;
    if (!a->report.empty()) r["output"]["report"] = a->report;
    Job job = make_job(r, s.registry, ".");
    if (!a->recipe_out.empty()) write_file_atomically(a->recipe_out, job.recipe.dump(2) + "\n");
    const int code = run_job(job, {a->verbose || g.verbose, a->strict});
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

void add_run(CLI::App& app, GlobalOptions& g) {
  auto file = std::make_shared<std::string>();
  auto verbose = std::make_shared<bool>(false);
  auto strict = std::make_shared<bool>(false);
  auto* c = app.add_subcommand("run", "run a recipe (JSON; see docs/recipes.md)");
  c->add_option("recipe", *file, "recipe file")->required()->type_name("RECIPE.json");
  c->add_flag("--verbose", *verbose, "one line per iteration on stderr");
  c->add_flag("--strict", *strict, "exit with status 3 if the run does not converge");
  c->final_callback([file, verbose, strict, &g] {
    std::ifstream in(*file);
    if (!in) throw InputError("cannot read recipe '" + *file + "'");
    std::stringstream ss;
    ss << in.rdbuf();
    nlohmann::json r = nlohmann::json::parse(ss.str(), nullptr, false);
    if (r.is_discarded()) throw RecipeError("'" + *file + "' is not valid JSON");
    Session s;
    s.load(g.plugin_dirs);
    const std::string base = fs::path(*file).parent_path().string();
    // The mesh path is relative to the recipe's folder; outputs to the working folder.
    Job job = make_job(r, s.registry, base.empty() ? "." : base);
    const int code = run_job(job, {*verbose || g.verbose, *strict});
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

void add_demo(CLI::App& app, GlobalOptions& g) {
  auto out = std::make_shared<std::string>("kappa-demo");
  auto* c = app.add_subcommand("demo", "built-in example: a cylinder optimised to a minimal surface (a catenoid)");
  c->add_option("-o,--out", *out, "folder for the results")->type_name("DIR");
  c->add_flag("--verbose", g.verbose, "one line per iteration on stderr");
  c->final_callback([out, &g] {
    Session s;
    s.load(g.plugin_dirs);
    std::error_code ec;
    fs::create_directories(*out, ec);
    if (ec) throw InputError("cannot create folder '" + *out + "': " + ec.message());
    nlohmann::json r;
    r["description"] = "cylinder of radius 1 and height 1, both boundary circles fixed, to a minimal surface";
    r["mesh"] = {{"generate", "cylinder"}, {"radius", 1.0}, {"height", 1.0}, {"segments", 40}, {"rings", 21}};
    r["class"] = "minimal";
    r["output"] = {{"mesh", (fs::path(*out) / "catenoid.obj").string()},
                   {"fields", (fs::path(*out) / "catenoid_fields.ply").string()},
                   {"history", (fs::path(*out) / "history.json").string()},
                   {"report", (fs::path(*out) / "report").string()}};
    Job job = make_job(r, s.registry, ".");
    write_mesh((fs::path(*out) / "cylinder.obj").string(), job.problem->mesh());
    write_file_atomically((fs::path(*out) / "recipe.json").string(), job.recipe.dump(2) + "\n");
    run_job(job, {g.verbose, false});
    // Compare with the analytic catenoid r(z) = a cosh(z/a), a cosh(1/(2a)) = 1.
    double a = 0.84834;
    for (int i = 0; i < 60; ++i) a -= (a * std::cosh(0.5 / a) - 1.0) / (std::cosh(0.5 / a) - 0.5 / a * std::sinh(0.5 / a));
    double err = 0.0;
    for (const auto& p : job.problem->model_positions()) {
      const double r_exact = a * std::cosh(p.z() / a);
      err = std::max(err, std::abs(std::hypot(p.x(), p.y()) - r_exact) / r_exact);
    }
    std::printf("  max relative radial error against the catenoid a cosh(z/a), a = %.5f: %.3f%%\n", a, 100 * err);
    std::printf("results in %s\n", fs::absolute(*out).lexically_normal().c_str());
    std::printf("report: %s\n", (fs::absolute(*out) / "report" / "index.html").lexically_normal().c_str());
  });
}

}  // namespace kappa::cli
