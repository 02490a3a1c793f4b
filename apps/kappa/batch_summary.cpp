// kappa batch: the summaries (batch.json, batch.csv, index.html) and the thumbnails.
#include "batch.h"

#include <kappa/error.h>
#include <kappa/mesh_io.h>
#include <kappa/render.h>

#include <fmt/format.h>

#include <cmath>
#include <set>

namespace fs = std::filesystem;
using nlohmann::json;

namespace kappa::cli::batch {

bool is_finished(const std::string& status) { return status == "converged" || status == "not_converged"; }

bool write_thumbnail(const fs::path& fields_ply, const fs::path& png) {
  try {
    Fields fields;
    const PolygonSoup soup = read_polygon_soup(fields_ply.string(), &fields);
    std::vector<double> values;
    RenderOptions o;
    o.width = 200, o.height = 150;
    o.color_bar = false;
    o.draw_edges = soup.num_faces() <= 600;
    if (const Field* f = fields.find_vertex("displacement"); f && f->values.size() == soup.points.size()) {
      values = f->values;
      o.field_name = "displacement";
      o.range_min = 0.0;
      double hi = 0.0;
      for (double v : values)
        if (std::isfinite(v)) hi = std::max(hi, v);
      o.range_max = hi > 0 ? hi : 1.0;
    }
    write_png(png.string(), render_mesh(soup, values, false, o));
    return true;
  } catch (const std::exception&) {
    std::error_code ec;
    fs::remove(png, ec);
    return false;
  }
}

namespace {

std::string csv_cell(const json& v) {
  std::string s;
  if (v.is_null()) return "";
  if (v.is_string()) s = v.get<std::string>();
  else if (v.is_number_float()) s = fmt::format("{:.9g}", v.get<double>());
  else s = v.dump();
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return q + "\"";
}

std::string html(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string number(const json& v, const char* format = "{:.3e}") {
  if (!v.is_number()) return "";
  return fmt::format(fmt::runtime(format), v.get<double>());
}

const char* kColumns[] = {"name", "status", "reason", "exit_status", "iterations", "time", "peak_memory", "mesh",
                          "class", "memory_estimate"};
const char* kOutputs[] = {"result", "fields", "history", "report", "thumbnail", "log"};

}  // namespace

void write_summary(const fs::path& outdir, const std::vector<json>& rows) {
  json doc;
  doc["jobs"] = rows;
  json counts = json::object();
  for (const auto& r : rows) counts[r.value("status", std::string("missing"))] = counts.value(r.value("status", std::string("missing")), 0) + 1;
  doc["counts"] = counts;
  write_file_atomically((outdir / "batch.json").string(), doc.dump(1) + "\n");

  // Metric columns: the union over the jobs (classes report different metrics).
  std::set<std::string> metrics;
  for (const auto& r : rows)
    for (const char* k : {"metrics_before", "metrics_after"})
      if (r.contains(k) && r[k].is_object())
        for (const auto& [m, v] : r[k].items()) metrics.insert(m);
  std::string csv;
  for (const char* c : kColumns) csv += std::string(csv.empty() ? "" : ",") + c;
  for (const auto& m : metrics) csv += ",before." + m + ",after." + m;
  for (const char* o : kOutputs) csv += std::string(",") + o;
  csv += "\n";
  for (const auto& r : rows) {
    std::string line;
    bool first = true;
    for (const char* c : kColumns) {
      line += (first ? "" : ",") + csv_cell(r.value(c, json()));
      first = false;
    }
    for (const auto& m : metrics)
      for (const char* k : {"metrics_before", "metrics_after"})
        line += "," + csv_cell(r.contains(k) && r[k].is_object() ? r[k].value(m, json()) : json());
    const json outs = r.value("outputs", json::object());
    for (const char* o : kOutputs) line += "," + csv_cell(outs.value(o, json()));
    csv += line + "\n";
  }
  write_file_atomically((outdir / "batch.csv").string(), csv);

  std::string h =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>kappa batch</title>\n"
      "<style>body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse}"
      "td,th{border:1px solid #ccc;padding:4px 8px;vertical-align:middle;font-size:14px}"
      "th{background:#eee}.converged{color:#070}.not_converged{color:#a60}"
      ".failed,.timeout,.interrupted,.missing{color:#b00}td.num{text-align:right;font-family:monospace}"
      "</style></head><body>\n<h1>kappa batch</h1>\n<p>";
  std::string c;
  for (const auto& [k, v] : counts.items()) c += (c.empty() ? "" : ", ") + fmt::format("{} {}", v.get<int>(), k);
  h += html(fmt::format("{} jobs: {}. Also as batch.csv and batch.json.", rows.size(), c));
  h += "</p>\n<table>\n<tr><th>result</th><th>job</th><th>status</th><th>iterations</th><th>time (s)</th>"
       "<th>peak memory (MiB)</th><th>metrics before &rarr; after</th><th>outputs</th></tr>\n";
  for (const auto& r : rows) {
    const json outs = r.value("outputs", json::object());
    const std::string status = r.value("status", std::string("missing"));
    h += "<tr><td>";
    if (outs.contains("thumbnail"))
      h += fmt::format("<img src=\"{}\" width=\"200\" height=\"150\" alt=\"{}\">",
                       html(outs["thumbnail"].get<std::string>()), html(r.value("name", std::string())));
    h += "</td><td>" + html(r.value("name", std::string()));
    if (r.contains("mesh") && r["mesh"].is_string()) h += "<br><small>" + html(r["mesh"].get<std::string>()) + "</small>";
    if (r.contains("class") && r["class"].is_string()) h += "<br><small>" + html(r["class"].get<std::string>()) + "</small>";
    h += fmt::format("</td><td class=\"{}\">{}<br><small>{}</small></td>", html(status), html(status),
                     html(r.value("reason", std::string())));
    h += "<td class=\"num\">" + (r.contains("iterations") ? html(r["iterations"].dump()) : std::string()) + "</td>";
    h += "<td class=\"num\">" + number(r.value("time", json()), "{:.2f}") + "</td>";
    const json mem = r.value("peak_memory", json());
    h += "<td class=\"num\">" + (mem.is_number() ? fmt::format("{:.1f}", mem.get<double>() / 1048576.0) : "") + "</td><td>";
    const json before = r.value("metrics_before", json::object()), after = r.value("metrics_after", json::object());
    if (after.is_object())
      for (const auto& [m, v] : after.items())
        h += html(m) + " " + number(before.is_object() ? before.value(m, json()) : json()) + " &rarr; " + number(v) +
             "<br>";
    h += "</td><td>";
    for (const char* o : kOutputs) {
      if (!outs.contains(o) || std::string(o) == "thumbnail") continue;
      std::string target = outs[o].get<std::string>();
      if (std::string(o) == "report") target += "/index.html";
      h += fmt::format("<a href=\"{}\">{}</a> ", html(target), o);
    }
    h += "</td></tr>\n";
  }
  h += "</table>\n</body></html>\n";
  write_file_atomically((outdir / "index.html").string(), h);
}

}  // namespace kappa::cli::batch
