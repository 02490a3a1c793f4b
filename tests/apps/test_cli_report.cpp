// `kappa optimize --report`, recipes' output.report and `kappa demo`: the report folder
// is complete, self-contained (links only to files inside it), its table shows exactly
// the history's numbers, it leaves other files alone, and a headless Chromium (when
// installed) loads it without errors.
#include <doctest/doctest.h>

#include <kappa/mesh_io.h>
#include <nlohmann/json.hpp>

#include "cli_run.h"

#include <algorithm>
#include <cstdlib>
#include <map>
#include <regex>
#include <set>

namespace fs = std::filesystem;

// In the namespace of cli_run.h, not `using namespace`: a unity batch of the suite also
// holds the files of tests/support/cli.h, whose names (TempDir, read_text, ...) would clash.
namespace kappa::cli_test {

namespace {

// One small run shared by the cases: a 12 x 7 cylinder to a minimal surface.
struct SmallRun {
  TempDir dir{"report"};
  CommandResult result;
  SmallRun() {
    const auto g = run_kappa("gen cylinder --segments 12 --rings 7 -o " + shell_quote(dir / "c.obj"));
    REQUIRE_MESSAGE(g.status == 0, g.output);
    result = run_kappa("optimize " + shell_quote(dir / "c.obj") + " --class minimal -o " + shell_quote(dir / "out.obj") +
                       " --history " + shell_quote(dir / "h.json") + " --report " + shell_quote(dir / "R"));
  }
};

SmallRun& small_run() {
  static SmallRun run;
  return run;
}

nlohmann::json read_json(const fs::path& p) { return nlohmann::json::parse(read_text(p)); }

// Every src="..." and href="..." of a document.
std::vector<std::string> references(const std::string& html) {
  std::vector<std::string> out;
  const std::regex re(R"re(\b(?:src|href)\s*=\s*"([^"]*)")re", std::regex::icase);
  for (auto it = std::sregex_iterator(html.begin(), html.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back((*it)[1].str());
  return out;
}

// data-key / data-column / data-value triples of the results table.
std::map<std::pair<std::string, std::string>, std::string> table_values(const std::string& html) {
  std::map<std::pair<std::string, std::string>, std::string> out;
  const std::regex re(R"re(data-key="([^"]+)" data-column="([^"]+)" data-value="([^"]+)")re");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), re); it != std::sregex_iterator(); ++it)
    out[{(*it)[1].str(), (*it)[2].str()}] = (*it)[3].str();
  return out;
}

}  // namespace

TEST_CASE("kappa optimize --report writes a complete folder") {
  auto& run = small_run();
  REQUIRE_MESSAGE(run.result.status == 0, run.result.output);
  const fs::path R = run.dir / "R";
  CHECK(run.result.output.find((R / "index.html").string()) != std::string::npos);
  for (const char* f : {"index.html", "convergence.svg", "convergence.png", "history.csv", "history.json",
                        "result.ply", "initial.png", "result.png", "result_displacement.png"}) {
    CAPTURE(f);
    CHECK(fs::is_regular_file(R / f));
  }
  // The report's history is the --history document.
  CHECK(read_json(R / "history.json") == read_json(run.dir / "h.json"));
  const auto h = read_json(R / "history.json");
  const size_t n = h["iterations"].size();
  REQUIRE(n >= 2);
  // CSV: header, the initial state, one line per iteration.
  const std::string csv = read_text(R / "history.csv");
  CHECK(std::count(csv.begin(), csv.end(), '\n') == static_cast<long>(n + 2));
  // Pictures at the default size; intermediate iterations are powers of two below the last.
  const Png initial = read_png(R / "initial.png");
  CHECK(initial.width == 480);
  CHECK(initial.height == 360);
  int intermediate = 0;
  for (const auto& e : fs::directory_iterator(R)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("iteration_", 0) != 0) continue;
    const int k = std::stoi(name.substr(10, 4));
    CHECK((k & (k - 1)) == 0);
    CHECK(k < static_cast<int>(n));
    CHECK(read_png(e.path()).width == 480);
    ++intermediate;
  }
  CHECK(intermediate >= 1);
  CHECK(intermediate <= 3);
  // The plot: one path per class.
  const std::string svg = read_text(R / "convergence.svg");
  size_t paths = 0;
  for (size_t p = svg.find("class=\"series\""); p != std::string::npos; p = svg.find("class=\"series\"", p + 1)) ++paths;
  CHECK(paths == 4);
  const Png plot = read_png(R / "convergence.png");
  CHECK(plot.width == 720);
  CHECK(plot.height == 450);
}

TEST_CASE("the report references only files inside its folder and fetches nothing") {
  auto& run = small_run();
  REQUIRE(run.result.status == 0);
  const fs::path R = run.dir / "R";
  const std::string html = read_text(R / "index.html");
  const auto refs = references(html);
  CHECK(refs.size() >= 8);
  std::set<std::string> seen;
  for (const auto& r : refs) {
    CAPTURE(r);
    CHECK(!r.empty());
    CHECK(r.find(':') == std::string::npos);  // no scheme (http:, file:, data:)
    CHECK(r.front() != '/');
    CHECK(r.find("..") == std::string::npos);
    CHECK(fs::is_regular_file(R / r));
    seen.insert(r);
  }
  for (const char* f : {"initial.png", "result.png", "convergence.svg", "history.csv", "history.json"}) {
    CAPTURE(f);
    CHECK(seen.count(f) == 1);
  }
  // Nothing that loads from elsewhere: no scripts, stylesheets, fonts, imports or URLs.
  for (const char* bad : {"<script", "<link", "@import", "url(", "http:", "https:", "//"}) {
    CAPTURE(bad);
    CHECK(html.find(bad) == std::string::npos);
  }
  // The SVG's only URL is its namespace.
  std::string svg = read_text(R / "convergence.svg");
  const std::string ns = "xmlns=\"http://www.w3.org/2000/svg\"";
  REQUIRE(svg.find(ns) != std::string::npos);
  svg.erase(svg.find(ns), ns.size());
  CHECK(svg.find("http") == std::string::npos);
  CHECK(svg.find("href") == std::string::npos);
}

TEST_CASE("the report's table shows the history's numbers") {
  auto& run = small_run();
  REQUIRE(run.result.status == 0);
  const fs::path R = run.dir / "R";
  const auto h = read_json(R / "history.json");
  const auto t = table_values(read_text(R / "index.html"));
  auto value = [&](const std::string& key, const std::string& column) {
    const auto it = t.find({key, column});
    REQUIRE_MESSAGE(it != t.end(), key, " ", column);
    return std::strtod(it->second.c_str(), nullptr);
  };
  for (const char* k : {"total", "hard", "fairness", "target", "max_target"}) {
    CAPTURE(k);
    CHECK(value(k, "initial") == h["initial"][k].get<double>());
    CHECK(value(k, "result") == h["best"][k].get<double>());
  }
  // The result is better than the start (the minimal class's target is the area, which
  // falls by a few percent here): the table is not a copy of one column.
  CHECK(value("target", "result") < 0.99 * value("target", "initial"));
  CHECK(value("seconds", "result") == h["seconds"].get<double>());
  CHECK(value("iterations", "result") == static_cast<double>(h["iterations"].size()));
  CHECK(value("vertices", "result") == h["mesh"]["vertices"].get<double>());
  CHECK(value("edges", "result") == h["mesh"]["edges"].get<double>());
  CHECK(value("faces", "result") == h["mesh"]["faces"].get<double>());
  // 12 x 7 cylinder of triangles: |V| 84, |F| 2 * 12 * 6, |E| = |V| + |F| (Euler: 0 for an annulus).
  CHECK(value("vertices", "result") == 84);
  CHECK(value("faces", "result") == 144);
  CHECK(value("edges", "result") == 228);
  // Term metrics appear with their values.
  if (h["best"].contains("metrics"))
    for (auto it = h["best"]["metrics"].begin(); it != h["best"]["metrics"].end(); ++it) {
      CAPTURE(it.key());
      CHECK(value("metric:" + it.key(), "result") == it.value().get<double>());
    }
  // The pictured result field is the one the optimizer measured: its maximum is max_target.
  const kappa::LoadedMesh result = kappa::read_mesh((R / "result.ply").string());
  const kappa::Field* te = result.fields.find_vertex("target_energy");
  REQUIRE(te != nullptr);
  CHECK(*std::max_element(te->values.begin(), te->values.end()) ==
        doctest::Approx(h["best"]["max_target"].get<double>()).epsilon(1e-12));
  // The target quantity's estimate (the history's "paraboloid" entry names its method).
  const std::string est = "extra:" + h["paraboloid"]["quantity"].get<std::string>() + " estimated by " +
                          h["paraboloid"]["method"].get<std::string>();
  CHECK(value(est, "initial") == h["paraboloid"]["initial"].get<double>());
  CHECK(value(est, "result") == h["paraboloid"]["result"].get<double>());
  CHECK(value(est, "result") < value(est, "initial"));
  CHECK(value(est + ", median", "initial") == h["paraboloid"]["initial_median"].get<double>());
  CHECK(value(est + ", median", "result") == h["paraboloid"]["result_median"].get<double>());
}

TEST_CASE("a report folder keeps files kappa does not own; a file in its place is an error") {
  TempDir t("report_reuse");
  auto r = run_kappa("gen cylinder --segments 12 --rings 7 -o " + shell_quote(t / "c.obj"));
  REQUIRE(r.status == 0);
  fs::create_directories(t / "R");
  {
    std::ofstream notes(t / "R" / "notes.txt");
    notes << "mine";
    std::ofstream old(t / "R" / "index.html");
    old << "old";
  }
  r = run_kappa("optimize " + shell_quote(t / "c.obj") + " --class minimal --iterations 3 -o " + shell_quote(t / "o.obj") +
                " --report " + shell_quote(t / "R"));
  REQUIRE_MESSAGE(r.status == 0, r.output);
  CHECK(read_text(t / "R" / "notes.txt") == "mine");
  CHECK(read_text(t / "R" / "index.html").find("<!DOCTYPE html>") == 0);
  CHECK(read_json(t / "R" / "history.json")["iterations"].size() == 3);
  // No temporary files left behind.
  for (const auto& e : fs::directory_iterator(t / "R")) CHECK(e.path().filename().string().find(".tmp") == std::string::npos);

  {
    std::ofstream file(t / "F");
    file << "a file";
  }
  r = run_kappa("optimize " + shell_quote(t / "c.obj") + " --class minimal --iterations 2 -o " + shell_quote(t / "o2.obj") +
                " --report " + shell_quote(t / "F"));
  CHECK(r.status != 0);
  CHECK(r.output.find("not a folder") != std::string::npos);
  CHECK(read_text(t / "F") == "a file");
  CHECK(!fs::exists(t / "o2.obj"));  // refused before the run
  r = run_kappa("optimize " + shell_quote(t / "c.obj") + " --class minimal --iterations 2 -o " + shell_quote(t / "o3.obj") +
                " --report " + shell_quote(t / "no" / "such" / "R"));
  CHECK(r.status != 0);
  CHECK(r.output.find("does not exist") != std::string::npos);
}

TEST_CASE("recipes' output.report writes a report (relative to the working folder)") {
  TempDir t("report_recipe");
  std::ofstream(t / "r.json") << R"({"mesh": {"generate": "cylinder", "segments": 12, "rings": 7},
    "class": "minimal", "stop": {"max_iterations": 4}, "output": {"report": "rep"}})";
  const auto r = run_command(fmt::format("cd {} && '{}' run r.json", shell_quote(t.path), KAPPA_EXECUTABLE));
  REQUIRE_MESSAGE(r.status == 0, r.output);
  CHECK(fs::is_regular_file(t / "rep" / "index.html"));
  CHECK(read_json(t / "rep" / "history.json")["iterations"].size() == 4);
}

TEST_CASE("headless Chromium loads the report and takes a screenshot") {
  const char* chromium = "/usr/bin/chromium";
  if (!fs::exists(chromium)) {
    MESSAGE("SKIPPED: /usr/bin/chromium is absent (apt-get install chromium to run this test)");
    return;
  }
  auto& run = small_run();
  REQUIRE(run.result.status == 0);
  const fs::path index = fs::absolute(run.dir / "R" / "index.html");
  TempDir profile("chromium_profile");
  const fs::path shot = run.dir / "screenshot.png";
  // With --v=1 Chromium logs every file it loads ("FileURLLoader::Start: URL"): the
  // page must load its pictures and plot, all from the report folder. (The browser's
  // own network attempts, e.g. gaia, fail offline and are not the page's.)
  const std::string cmd = fmt::format(
      "{} --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking"
      " --disable-component-update --disable-sync --enable-logging=stderr --v=1 --user-data-dir={}"
      " --screenshot={} --window-size=1200,900 {}",
      chromium, shell_quote(profile.path), shell_quote(shot), shell_quote("file://" + index.string()));
  const auto r = run_command("timeout 120 " + cmd);
  REQUIRE_MESSAGE(r.status == 0, r.output.substr(r.output.size() > 4000 ? r.output.size() - 4000 : 0));
  const std::string folder = index.parent_path().string();
  std::set<std::string> loaded;
  const std::regex start(R"re(FileURLLoader::Start: file://(\S+))re");
  for (auto it = std::sregex_iterator(r.output.begin(), r.output.end(), start); it != std::sregex_iterator(); ++it) {
    const std::string path = (*it)[1].str();
    CAPTURE(path);
    CHECK(path.rfind(folder + "/", 0) == 0);
    CHECK(fs::is_regular_file(path));
    loaded.insert(fs::path(path).filename().string());
  }
  for (const char* f : {"index.html", "initial.png", "result.png", "result_displacement.png", "convergence.svg"}) {
    CAPTURE(f);
    CHECK(loaded.count(f) == 1);
  }
  std::istringstream lines(r.output);
  for (std::string line; std::getline(lines, line);) {
    if (line.find(folder) == std::string::npos) continue;
    CAPTURE(line);
    CHECK(line.find("ERR_") == std::string::npos);
    CHECK(line.find("Uncaught") == std::string::npos);
  }
  const Png im = read_png(shot);
  REQUIRE(im.width == 1200);
  REQUIRE(im.height == 900);
  // Not blank: the page shows text, the table and pictures: many distinct colours,
  // some of them the green-red of the pictures.
  std::set<int> colours;
  int non_white = 0;
  for (int y = 0; y < im.height; y += 2)
    for (int x = 0; x < im.width; x += 2) {
      const auto c = im.at(x, y);
      colours.insert((c[0] << 16) | (c[1] << 8) | c[2]);
      non_white += !(c[0] > 245 && c[1] > 245 && c[2] > 245);
    }
  CHECK(colours.size() > 50);
  CHECK(non_white > 2000);
}

TEST_CASE("kappa demo writes a report and prints its path") {
  TempDir t("demo");
  const auto r = run_kappa("demo -o " + shell_quote(t / "d"));
  REQUIRE_MESSAGE(r.status == 0, r.output);
  const fs::path index = fs::absolute(t / "d" / "report" / "index.html").lexically_normal();
  CHECK(fs::is_regular_file(index));
  CHECK(r.output.find("report: " + index.string()) != std::string::npos);
}

}  // namespace kappa::cli_test
