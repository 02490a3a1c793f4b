// kappa optimize / run / demo.
#include "batch.h"
#include "commands.h"
#include "interrupt.h"
#include "run_job.h"
#include "session.h"

#include <kappa/error.h>
#include <kappa/mesh_io.h>
#include <kappa/recipe.h>

#include <CLI/CLI.hpp>

#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

namespace fs = std::filesystem;

namespace kappa::cli {

namespace {

struct OptimizeArgs {
  std::string input, class_name, output, solver, max_memory, history, fields, report, recipe_out;
  std::string boundary, reference;  // class planar (params of glide_boundary / closeness_reference)
  std::optional<int> iterations;  // stop.max_iterations when given (validated with the recipe)
  std::vector<std::string> params, sets;
  bool verbose = false, strict = false, quiet = false, repair = false, remesh = false;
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
      (*node)[key] = std::move(value);
      return;
    }
    node = &(*node)[key];
    start = dot + 1;
  }
}

// `file` (relative to the working folder, or absolute) as a path from `folder`: relative
// when both are, so that the pair can move together.
std::string path_from_folder(const std::string& file, const fs::path& folder) {
  if (fs::path(file).is_absolute()) return file;
  std::error_code ec;
  const fs::path target = fs::weakly_canonical(fs::absolute(file), ec);
  const fs::path from = fs::weakly_canonical(fs::absolute(folder.empty() ? fs::path(".") : folder), ec);
  const fs::path rel = target.lexically_relative(from);
  return ec || rel.empty() ? target.string() : rel.string();
}

std::string default_output(const std::string& input, const std::string& cls) {
  fs::path p(input);
  if (p.extension() == ".gz" || p.extension() == ".GZ") p = p.stem();  // x.obj.gz -> x
  return (p.stem().string() + "." + cls + ".obj");
}

}  // namespace

void add_optimize(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<OptimizeArgs>();
  auto* c = app.add_subcommand("optimize", "optimise a mesh to a surface class (boundary fixed by default)");
  c->add_option("input", a->input, "input mesh (.obj, .off, .ply, .stl; also gzip-compressed, e.g. .obj.gz)")->required()->type_name("MESH");
  c->add_option("--class", a->class_name, "surface class (see `kappa plugins`)")->required();
  c->add_option("-o,--output", a->output, "result mesh (.obj, .ply, .off or .stl; .obj and .ply keep the input's colours, UVs and normals); default: <input stem>.<class>.obj");
  c->add_option("--iterations", a->iterations, "maximum number of iterations");
  c->add_option("--solver", a->solver,
                "linear solver: auto (default: cholmod where its factor fits the memory budget, else pcg), "
                "cholmod, ldlt, cg, pcg");
  c->add_option("--max-memory", a->max_memory,
                "memory budget of the factorisation, e.g. 4G or 512M (default: 80% of the available memory)")
      ->type_name("SIZE");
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
  auto* verbose = c->add_flag("--verbose", a->verbose, "one line per iteration on stderr, also on a terminal");
  c->add_flag("--quiet", a->quiet, "no progress lines on stderr (warnings and errors still)")->excludes(verbose);
  c->add_flag("--strict", a->strict, "exit with status 3 if the run does not converge");
  c->add_flag("--repair", a->repair,
              "drop degenerate, zero-area, duplicate and non-manifold faces, orient consistently, split "
              "non-manifold vertices before validating the input (docs/formats.md)");
  c->add_flag("--remesh", a->remesh,
              "remesh (split, collapse, flip, smooth) every 20 iterations; the result's vertices and faces are new "
              "(recipe key \"remesh\", docs/recipes.md; tune with --set remesh.every=N)");
  c->final_callback([a, &g] {
    install_interrupt_handlers();
    const RunSettings settings{a->verbose || g.verbose, a->strict, a->quiet || g.quiet};
    Session s;
    s.load(g.plugin_dirs);
    nlohmann::json r;
    r["mesh"] = {{"file", a->input}};
    if (a->repair) r["mesh"]["repair"] = true;
    r["class"] = a->class_name;
    for (const auto& p : a->params) {
      auto [k, v] = parse_param(p);
      r["params"][k] = v;
    }
    // Shorthands for parameters; a class none of whose terms declares them rejects them.
    if (!a->boundary.empty()) r["params"]["boundary"] = a->boundary;
    if (!a->reference.empty()) r["params"]["reference"] = a->reference;
    if (a->remesh) r["remesh"] = nlohmann::json::object();
    for (const auto& set : a->sets) apply_set(r, set);
    if (!a->solver.empty()) r["solver"]["name"] = a->solver;
    if (!a->max_memory.empty()) r["solver"]["max_memory"] = a->max_memory;
    if (a->iterations) r["stop"]["max_iterations"] = *a->iterations;
    r["output"]["mesh"] = a->output.empty() ? default_output(a->input, a->class_name) : a->output;
    if (!a->history.empty()) r["output"]["history"] = a->history;
    if (!a->fields.empty()) r["output"]["fields"] = a->fields;
    if (!a->report.empty()) r["output"]["report"] = a->report;
    resolve_recipe(r, s.registry);  // recipe errors before any progress line: one line, exit 2
    // Every output checked before the mesh is read (exit 2, nothing written).
    auto outputs = recipe_outputs(r["output"].value("mesh", ""), a->fields, a->history, a->report, true);
    outputs.push_back({a->recipe_out, OutputPath::json, "--recipe-out"});
    check_outputs(outputs, {a->input, a->reference});
    progress_phase(settings, "setting up " + a->class_name + " on " + a->input);
    Job job = make_job(r, s.registry, ".");
    const int code = run_job(job, settings);
    // Written with the other outputs (not after a failed run). Its mesh path and file
    // parameters (a reference surface) are relative to the recipe's own folder, where
    // `kappa run` reads them from.
    if (!a->recipe_out.empty()) {
      nlohmann::json recipe = job.recipe;
      const fs::path folder = fs::path(a->recipe_out).parent_path();
      recipe["mesh"]["file"] = path_from_folder(a->input, folder);
      map_recipe_files(recipe, s.registry, [&](const std::string& f) { return path_from_folder(f, folder); });
      write_file_atomically(a->recipe_out, recipe.dump(2) + "\n");
    }
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

void add_run(CLI::App& app, GlobalOptions& g) {
  auto file = std::make_shared<std::string>();
  auto verbose = std::make_shared<bool>(false);
  auto strict = std::make_shared<bool>(false);
  auto quiet = std::make_shared<bool>(false);
  auto estimate = std::make_shared<std::string>();
  auto* c = app.add_subcommand("run", "run a recipe (JSON; see docs/recipes.md)");
  c->add_option("recipe", *file, "recipe file")->required()->type_name("RECIPE.json");
  auto* verbose_flag = c->add_flag("--verbose", *verbose, "one line per iteration on stderr, also on a terminal");
  c->add_flag("--quiet", *quiet, "no progress lines on stderr (warnings and errors still)")->excludes(verbose_flag);
  c->add_flag("--strict", *strict, "exit with status 3 if the run does not converge");
  c->add_option("--estimate-memory", *estimate,
                "only set the run up and write its estimated peak memory as JSON (what kappa batch "
                "gates job starts by; docs/batch.md)")
      ->type_name("E.json");
  c->final_callback([file, verbose, strict, quiet, estimate, &g] {
    install_interrupt_handlers();
    const RunSettings settings{*verbose || g.verbose, *strict, *quiet || g.quiet};
    std::ifstream in(*file);
    if (!in) throw InputError("cannot read recipe '" + *file + "'");
    std::stringstream ss;
    ss << in.rdbuf();
    nlohmann::json r = parse_recipe_text(ss.str(), *file);
    Session s;
    s.load(g.plugin_dirs);
    const std::string base = fs::path(*file).parent_path().string();
    // The mesh path and file parameters are relative to the recipe's folder; outputs to
    // the working folder. No output may be one of those inputs.
    nlohmann::json resolved = resolve_recipe(r, s.registry);  // recipe errors before any progress line
    const nlohmann::json& out = resolved["output"];
    std::vector<std::string> inputs{recipe_mesh_path(resolved["mesh"], base.empty() ? "." : base), *file};
    map_recipe_files(resolved, s.registry, [&](const std::string& f) {
      inputs.push_back(recipe_file_path(f, base));
      return f;
    });
    // With --estimate-memory the estimate is the only output.
    check_outputs(estimate->empty() ? recipe_outputs(out.value("mesh", ""), out.value("fields", ""),
                                                     out.value("history", ""), out.value("report", ""), false)
                                    : std::vector<OutputPath>{{*estimate, OutputPath::json, "--estimate-memory"}},
                  inputs);
    const bool named = r.is_object() && r.contains("class") && r["class"].is_string();
    progress_phase(settings, "setting up " + (named ? r["class"].get<std::string>() : "the recipe") + " from " + *file);
    if (!estimate->empty()) {
      const nlohmann::json e = batch::estimate_peak_memory(r, s.registry, base.empty() ? "." : base);
      write_file_atomically(*estimate, e.dump(1) + "\n");
      return;
    }
    Job job = make_job(r, s.registry, base.empty() ? "." : base);
    const int code = run_job(job, settings);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

void add_demo(CLI::App& app, GlobalOptions& g) {
  auto out = std::make_shared<std::string>("kappa-demo");
  auto* c = app.add_subcommand("demo", "built-in example: a cylinder optimised to a minimal surface (a catenoid)");
  c->add_option("-o,--out", *out, "folder for the results")->type_name("DIR");
  c->add_flag("--verbose", g.verbose, "one line per iteration on stderr");
  c->add_flag("--quiet", g.quiet, "no progress lines on stderr");
  c->final_callback([out, &g] {
    install_interrupt_handlers();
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
    if (const int code = run_job(job, {g.verbose, false, g.quiet}); code != 0) throw CLI::RuntimeError(code);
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
