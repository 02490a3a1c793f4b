// The report folder of a run: snapshots, pictures, convergence plot, results table, HTML.
#include <kappa/error.h>
#include <kappa/mesh_io.h>
#include <kappa/recipe.h>
#include <kappa/render.h>
#include <kappa/report.h>
#include <kappa/svg_plot.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace fs = std::filesystem;

namespace kappa {

namespace {


// "1.23e-04" as "1.23 &middot; 10<sup>-4</sup>", like the thesis's tables.
std::string sci_html(double v) {
  if (!std::isfinite(v)) return xml_escape(fmt::format("{}", v));
  if (v == 0.0) return "0";
  const std::string s = fmt::format("{:.2e}", v);
  const auto e = s.find('e');
  const int exponent = std::stoi(s.substr(e + 1));
  return fmt::format("{} &middot; 10<sup>{}</sup>", s.substr(0, e), exponent);
}

std::string full(double v) { return fmt::format("{:.17g}", v); }

// A table cell with a machine-readable value, or "n/a".
std::string cell(const std::string& key, const char* column, std::optional<double> v, bool integer = false) {
  if (!v) return "<td class=\"na\">n/a</td>";
  const std::string shown = integer ? fmt::format("{}", static_cast<long long>(*v)) : sci_html(*v);
  return fmt::format("<td data-key=\"{}\" data-column=\"{}\" data-value=\"{}\">{}</td>", xml_escape(key), column,
                     integer ? fmt::format("{}", static_cast<long long>(*v)) : full(*v), shown);
}

std::string row(const std::string& label, const std::string& key, std::optional<double> initial,
                std::optional<double> result, bool integer = false) {
  return fmt::format("<tr><th scope=\"row\">{}</th>{}{}</tr>\n", label, cell(key, "initial", initial, integer),
                     cell(key, "result", result, integer));
}

PolygonSoup soup_at(const Mesh& mesh, const std::vector<Vec3>& positions) {
  PolygonSoup s = mesh.soup();
  s.points = positions;
  return s;
}

// Pictures are coloured from 0 to the picture's own maximum (thesis: "maximum of scale in
// image caption"), so the distribution stays visible as the energy falls.
void render_field(const std::string& path, const Mesh& mesh, const std::vector<Vec3>& positions,
                  const std::vector<double>& field, const std::string& name, const ReportInputs& in) {
  RenderOptions o;
  o.width = in.image_width, o.height = in.image_height;
  o.view = in.view;
  o.field_name = name;
  double hi = 0.0;
  for (double v : field)
    if (std::isfinite(v)) hi = std::max(hi, v);
  o.range_min = 0.0;
  o.range_max = hi > 0 ? hi : 1.0;
  o.draw_edges = mesh.num_faces() <= 600;  // denser wireframes hide the colours
  write_png(path, render_mesh(soup_at(mesh, positions), field, false, o));
}

double max_of(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v)
    if (std::isfinite(x)) m = std::max(m, x);
  return m;
}

std::vector<Series> convergence_series(const RunReport& r) {
  Series total{"total", {}, {}, "#222222"}, hard{"hard", {}, {}, "#d6604d"},
      fairness{"fairness", {}, {}, "#2166ac"}, target{"target", {}, {}, "#1b9e77"};
  auto add = [&](double x, const Energies& e) {
    for (Series* s : {&total, &hard, &fairness, &target}) s->x.push_back(x);
    total.y.push_back(e.total), hard.y.push_back(e.hard), fairness.y.push_back(e.fairness),
        target.y.push_back(e.target);
  };
  add(0, r.initial);
  for (const auto& it : r.iterations) add(it.iteration, it.energy);
  return {total, hard, fairness, target};
}

PlotOptions convergence_options() {
  PlotOptions o;
  o.title = "energies per class";
  o.x_label = "iteration";
  o.y_label = "energy";
  o.log_y = true;
  return o;
}

}  // namespace

std::vector<int> pick_intermediate(const std::vector<int>& captured, int iterations) {
  std::vector<int> usable;
  for (int c : captured)
    if (c >= 1 && c < iterations) usable.push_back(c);
  std::vector<int> out;
  if (usable.empty()) return out;
  for (double frac : {0.25, 0.5, 0.75}) {
    const double goal = frac * iterations;
    int best = usable.front();
    for (int c : usable)
      if (std::abs(c - goal) < std::abs(best - goal)) best = c;
    if (std::find(out.begin(), out.end(), best) == out.end()) out.push_back(best);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string convergence_svg(const RunReport& report) {
  return svg_line_plot(convergence_options(), convergence_series(report));
}

ReportBuilder::ReportBuilder(const Problem& problem, const OptimizerOptions& options)
    : problem_(&problem), options_(&options) {}

std::vector<double> ReportBuilder::weights(int it) const {
  std::vector<double> w(problem_->terms().size());
  for (size_t t = 0; t < w.size(); ++t) {
    const auto& term = problem_->terms()[t];
    w[t] = term.weight.at(it) * options_->class_weight[static_cast<int>(term.row_class)].at(it);
  }
  return w;
}

ReportSnapshot ReportBuilder::snapshot(const Problem& problem, int iteration, int weight_iteration) const {
  ReportSnapshot s;
  s.iteration = iteration;
  s.positions = problem.model_positions();
  problem.vertex_energy(RowClass::target, weights(weight_iteration), s.target_energy);
  return s;
}

void ReportBuilder::capture_initial(Problem& problem) {
  problem.refresh(0);
  problem.evaluate(0);
  initial_ = snapshot(problem, 0, 0);
  have_initial_ = true;
}

void ReportBuilder::on_iteration(const IterationRecord& record, const Problem& problem) {
  const int k = record.iteration;
  if (k < 1 || (k & (k - 1)) != 0) return;  // 1, 2, 4, 8, ...
  // The step of iteration k used the weights of k - 1 (optimizer.cpp).
  candidates_.push_back(snapshot(problem, k, k - 1));
}

void ReportBuilder::capture_result(const Problem& problem, const RunReport& report) {
  const int last = report.iterations.empty() ? 0 : report.iterations.back().iteration;
  result_ = snapshot(problem, report.best_iteration, std::max(0, last - 1));
  have_result_ = true;
}

std::vector<std::string> ReportBuilder::write(const std::string& folder, const RunReport& r, const Mesh& mesh,
                                              const ReportInputs& in) const {
  if (!have_initial_ || !have_result_)
    throw InputError("report: capture_initial() and capture_result() must be called before write()");
  std::error_code ec;
  fs::path dir(folder);
  if (!dir.has_filename()) dir = dir.parent_path();  // "report/" is the folder report
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw InputError(fmt::format("report: '{}' exists and is not a folder", folder));
  } else {
    const fs::path parent = dir.parent_path();
    if (!parent.empty() && !fs::is_directory(parent, ec))
      throw InputError(fmt::format("report: cannot create '{}': folder '{}' does not exist", folder, parent.string()));
    fs::create_directory(dir, ec);
    if (ec) throw InputError(fmt::format("report: cannot create folder '{}': {}", folder, ec.message()));
  }
  auto at = [&](const std::string& name) { return (dir / name).string(); };
  std::vector<std::string> written;

  // Pictures.
  struct Picture {
    std::string file, caption;
  };
  std::vector<Picture> pictures;
  const char letters[] = "abcdefghij";
  auto caption = [&](const std::string& what, double max) {
    return fmt::format("({}) {} ({} max.)", letters[pictures.size()], what, sci_html(max));
  };
  render_field(at("initial.png"), mesh, initial_.positions, initial_.target_energy, "target energy", in);
  pictures.push_back({"initial.png", caption("the initial mesh, target energy", max_of(initial_.target_energy))});
  std::vector<int> captured;
  for (const auto& c : candidates_) captured.push_back(c.iteration);
  const int n_it = static_cast<int>(r.iterations.size());
  for (int k : pick_intermediate(captured, n_it)) {
    const auto& s = *std::find_if(candidates_.begin(), candidates_.end(),
                                  [&](const ReportSnapshot& c) { return c.iteration == k; });
    const std::string file = fmt::format("iteration_{:04d}.png", k);
    render_field(at(file), mesh, s.positions, s.target_energy, "target energy", in);
    pictures.push_back({file, caption(fmt::format("after iteration {}, target energy", k), max_of(s.target_energy))});
  }
  render_field(at("result.png"), mesh, result_.positions, result_.target_energy, "target energy", in);
  pictures.push_back({"result.png", caption(fmt::format("the result (best iterate, iteration {}), target energy",
                                                        result_.iteration),
                                            max_of(result_.target_energy))});
  if (const Field* d = in.result_fields.find_vertex("displacement")) {
    render_field(at("result_displacement.png"), mesh, result_.positions, d->values, "displacement", in);
    pictures.push_back({"result_displacement.png", caption("the result, displacement from the input", max_of(d->values))});
  }
  for (const auto& p : pictures) written.push_back(at(p.file));

  // Plot, history, result mesh.
  write_file_atomically(at("convergence.svg"), convergence_svg(r));
  written.push_back(at("convergence.svg"));
  PlotOptions po = convergence_options();
  write_png(at("convergence.png"), raster_line_plot(po, convergence_series(r)));
  written.push_back(at("convergence.png"));
  write_file_atomically(at("history.csv"), history_csv(r));
  written.push_back(at("history.csv"));
  write_file_atomically(at("history.json"), in.history.dump(1) + "\n");
  written.push_back(at("history.json"));
  write_mesh(at("result.ply"), mesh, result_.positions, in.result_fields);
  written.push_back(at("result.ply"));

  // The table (thesis chapter 5: "Original" and "Result").
  std::string table;
  table += row("Total energy", "total", r.initial.total, r.best.total);
  table += row("Hard constraints energy", "hard", r.initial.hard, r.best.hard);
  table += row("Fairness energy", "fairness", r.initial.fairness, r.best.fairness);
  table += row("Target energy", "target", r.initial.target, r.best.target);
  table += row("&ndash; max. at vertex", "max_target", r.initial_max_target, r.best_max_target);
  for (const auto& m : r.best_metrics) {
    std::optional<double> before;
    for (const auto& i : r.initial_metrics)
      if (i.name == m.name) before = i.value;
    table += row(xml_escape(m.name), "metric:" + m.name, before, m.value);
  }
  for (const auto& e : in.extra_rows) table += row(xml_escape(e.label), "extra:" + e.label, e.initial, e.result);
  table += fmt::format("<tr><th scope=\"row\">Computation time</th><td></td>"
                       "<td data-key=\"seconds\" data-column=\"result\" data-value=\"{}\">{:.3f} s</td></tr>\n",
                       full(r.seconds), r.seconds);
  table += fmt::format("<tr><th scope=\"row\">Number of iterations</th><td></td>"
                       "<td data-key=\"iterations\" data-column=\"result\" data-value=\"{0}\">{0}</td></tr>\n",
                       n_it);
  table += fmt::format(
      "<tr class=\"mesh\"><td colspan=\"3\"><span data-key=\"vertices\" data-column=\"result\" data-value=\"{0}\">"
      "{0} vertices</span> <span data-key=\"edges\" data-column=\"result\" data-value=\"{1}\">{1} edges</span> "
      "<span data-key=\"faces\" data-column=\"result\" data-value=\"{2}\">{2} facets</span></td></tr>\n",
      mesh.num_vertices(), mesh.num_edges(), mesh.num_faces());

  std::string figures;
  for (const auto& p : pictures)
    figures += fmt::format("<figure><img src=\"{0}\" width=\"{1}\" height=\"{2}\" alt=\"{0}\"><figcaption>{3}"
                           "</figcaption></figure>\n",
                           p.file, in.image_width, in.image_height, p.caption);

  const std::string status = fmt::format(
      "<p class=\"{}\">{}. Best iterate: iteration {} of {}.</p>\n", r.converged ? "ok" : "warn",
      xml_escape(r.reason), r.best_iteration, n_it);
  std::string html;
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  html += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  html += fmt::format("<title>kappa report: {}</title>\n", xml_escape(in.title));
  html += R"(<style>
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1100px; color: #222; padding: 0 1em; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; }
h2 { font-size: 1.15em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
p.ok { color: #1a7f37; } p.warn { color: #b35900; }
table.results { border-collapse: collapse; margin: 0.5em 0; }
table.results th, table.results td { padding: 0.25em 0.9em; border-bottom: 1px solid #e5e5e5; text-align: right; }
table.results th[scope=row] { text-align: left; font-weight: normal; }
table.results thead th { border-bottom: 2px solid #888; }
table.results tr.mesh td { text-align: left; }
td.na { color: #888; }
.figures { display: flex; flex-wrap: wrap; gap: 1em; }
figure { margin: 0; max-width: 480px; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.9em; color: #444; }
img.plot { max-width: 100%; height: auto; }
</style>
</head>
<body>
)";
  html += fmt::format("<h1>{}</h1>\n", xml_escape(in.title));
  if (!in.description.empty()) html += fmt::format("<p>{}</p>\n", xml_escape(in.description));
  html += status;
  html += "<h2>Results</h2>\n<table class=\"results\">\n<thead><tr><th></th><th>Initial</th><th>Result</th></tr>"
          "</thead>\n<tbody>\n" + table + "</tbody>\n</table>\n";
  html += "<h2>Pictures</h2>\n<p>Colours show the weighted target energy per vertex (green: low, red: high), "
          "each picture on its own scale from 0 to the maximum given in its caption.</p>\n";
  html += "<div class=\"figures\">\n" + figures + "</div>\n";
  html += "<h2>Energies during the optimisation</h2>\n";
  html += "<img class=\"plot\" src=\"convergence.svg\" width=\"720\" height=\"450\" alt=\"energies per class "
          "against iteration, log scale\">\n";
  html += "<h2>Files</h2>\n<ul>\n"
          "<li><a href=\"history.csv\">history.csv</a>: energies, step, regularisation and times per iteration</li>\n"
          "<li><a href=\"history.json\">history.json</a>: the full history and the resolved recipe</li>\n"
          "<li><a href=\"result.ply\">result.ply</a>: the result with per-vertex fields</li>\n"
          "<li><a href=\"convergence.svg\">convergence.svg</a>, <a href=\"convergence.png\">convergence.png</a>: "
          "the plot above</li>\n</ul>\n";
  html += "</body>\n</html>\n";
  write_file_atomically(at("index.html"), html);
  written.insert(written.begin(), at("index.html"));
  return written;
}

}  // namespace kappa
