// The Python module `kappa` (docs/python.md): numpy arrays in and out over the framework's
// own functions: make_job / execute_job / job_history_json (kappa/recipe.h) for a run,
// estimate_curvatures (kappa/curvature.h), read_mesh / write_mesh (kappa/mesh_io.h),
// generate (kappa/generate.h) and the plugin registry (kappa/plugin.h). The GIL is
// released while the framework computes. Errors of the framework become ValueError
// (bad input, recipe, parameter) or RuntimeError (plugins, solver, a run without a
// result) with the framework's one-line message.
#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/generate.h>
#include <kappa/mesh_io.h>
#include <kappa/plugin.h>
#include <kappa/recipe.h>
#include <kappa/version.h>

#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <climits>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace py = pybind11;

namespace {

using kappa::Vec3;

// Plugin sets by their extra folders, loaded once per process. Never destroyed: closing
// the plugin libraries while the interpreter shuts down (in an unknown order with other
// modules) would gain nothing.
kappa::PluginSet& plugins(const std::vector<std::string>& plugin_dirs) {
  static auto* sets = new std::map<std::vector<std::string>, std::unique_ptr<kappa::PluginSet>>();
  auto it = sets->find(plugin_dirs);
  if (it != sets->end()) return *it->second;
  auto set = std::make_unique<kappa::PluginSet>();
  set->load(plugin_dirs, "plugin_dirs");
  return *sets->emplace(plugin_dirs, std::move(set)).first->second;
}

std::vector<std::string> dirs_from(const py::object& plugin_dirs) {
  std::vector<std::string> dirs;
  if (plugin_dirs.is_none()) return dirs;
  if (py::isinstance<py::str>(plugin_dirs)) return {plugin_dirs.cast<std::string>()};
  for (const auto& d : plugin_dirs) dirs.push_back(py::str(d).cast<std::string>());
  return dirs;
}

// Python objects <-> JSON through the json module (numpy scalars and arrays via tolist()).
nlohmann::json to_json(const py::object& obj, const std::string& what) {
  const py::module_ json = py::module_::import("json");
  const py::cpp_function fallback([](const py::object& o) -> py::object {
    if (py::hasattr(o, "tolist")) return o.attr("tolist")();
    throw py::type_error(fmt::format("cannot convert a {} to JSON", py::str(py::type::of(o).attr("__name__")).cast<std::string>()));
  });
  const std::string text = json.attr("dumps")(obj, py::arg("default") = fallback).cast<std::string>();
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) throw py::value_error(what + " is not valid JSON");
  return j;
}

py::object to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

py::array_t<double> positions_array(const std::vector<Vec3>& p) {
  py::array_t<double> a({static_cast<py::ssize_t>(p.size()), py::ssize_t{3}});
  auto m = a.mutable_unchecked<2>();
  for (size_t v = 0; v < p.size(); ++v)
    for (int k = 0; k < 3; ++k) m(v, k) = p[v][k];
  return a;
}

// V: an (n, 3) array of numbers.
std::vector<Vec3> positions_from(const py::object& V) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(V);
  if (!a) throw py::value_error("V must be an (n, 3) array of numbers");
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw py::value_error(fmt::format("V must be an (n, 3) array, got shape ({})", [&] {
      std::string s;
      for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? ", " : "") + std::to_string(a.shape(d));
      return s;
    }()));
  const auto r = a.unchecked<2>();
  std::vector<Vec3> p(static_cast<size_t>(a.shape(0)));
  for (py::ssize_t v = 0; v < a.shape(0); ++v) p[v] = Vec3(r(v, 0), r(v, 1), r(v, 2));
  return p;
}

int index_from(const py::handle& x, py::ssize_t face) {
  if (!PyIndex_Check(x.ptr()) || py::isinstance<py::bool_>(x))
    throw py::value_error(fmt::format("F: face {} has a vertex index that is not an integer ({})", face,
                                      py::repr(x).cast<std::string>()));
  const long long i = py::int_(py::reinterpret_borrow<py::object>(x)).cast<long long>();
  if (i < INT_MIN || i > INT_MAX) throw py::value_error(fmt::format("F: face {} has the vertex index {}, out of range", face, i));
  return static_cast<int>(i);
}

// F: an (m, k) integer array (k >= 3: triangles, quads, ...) or a list of polygons (each a
// list of vertex indices). Indices are checked by Mesh::build.
kappa::PolygonSoup soup_from(const py::object& F) {
  kappa::PolygonSoup soup;
  if (py::isinstance<py::array>(F)) {
    const auto raw = py::reinterpret_borrow<py::array>(F);
    const char kind = raw.dtype().kind();
    if (kind != 'i' && kind != 'u' && !(raw.size() == 0 && kind == 'f'))
      throw py::value_error(fmt::format("F must hold integer vertex indices, got an array of dtype {}",
                                        py::str(raw.dtype()).cast<std::string>()));
    const auto a = py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(raw);
    if (a.ndim() != 2) throw py::value_error(fmt::format("F must be an (m, k) array, got {} dimension(s)", a.ndim()));
    const auto r = a.unchecked<2>();
    std::vector<int> face(static_cast<size_t>(a.shape(1)));
    for (py::ssize_t f = 0; f < a.shape(0); ++f) {
      for (py::ssize_t k = 0; k < a.shape(1); ++k) {
        if (r(f, k) < INT_MIN || r(f, k) > INT_MAX)
          throw py::value_error(fmt::format("F: face {} has the vertex index {}, out of range", f, r(f, k)));
        face[k] = static_cast<int>(r(f, k));
      }
      soup.add_face(face);
    }
    return soup;
  }
  if (!py::isinstance<py::sequence>(F) || py::isinstance<py::str>(F))
    throw py::value_error("F must be an (m, k) integer array or a list of polygons (lists of vertex indices)");
  const auto faces = py::reinterpret_borrow<py::sequence>(F);
  std::vector<int> face;
  for (py::ssize_t f = 0; f < static_cast<py::ssize_t>(faces.size()); ++f) {
    const py::object polygon = faces[f];
    if (!py::isinstance<py::sequence>(polygon) || py::isinstance<py::str>(polygon))
      throw py::value_error(fmt::format("F: face {} is not a list of vertex indices", f));
    face.clear();
    for (const auto& x : py::reinterpret_borrow<py::sequence>(polygon)) face.push_back(index_from(x, f));
    soup.add_face(face);
  }
  return soup;
}

void warn(const std::vector<std::string>& warnings) {
  for (const auto& w : warnings)
    if (PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 2) != 0) throw py::error_already_set();
}

kappa::Mesh mesh_from(const py::object& V, const py::object& F, const std::string& source) {
  kappa::PolygonSoup soup = soup_from(F);
  soup.points = positions_from(V);
  std::vector<std::string> warnings;
  kappa::Mesh mesh = kappa::Mesh::build(std::move(soup), source, &warnings);
  warn(warnings);
  return mesh;
}

// Faces as an (m, k) int64 array when all have k vertices, else a list of lists.
py::object faces_object(const kappa::Mesh& mesh) {
  const int m = mesh.num_faces();
  if (m > 0 && mesh.min_face_degree() == mesh.max_face_degree()) {
    const int k = mesh.max_face_degree();
    py::array_t<long long> a({static_cast<py::ssize_t>(m), static_cast<py::ssize_t>(k)});
    auto w = a.mutable_unchecked<2>();
    for (int f = 0; f < m; ++f)
      for (int c = 0; c < k; ++c) w(f, c) = mesh.face_vertices(f)[c];
    return a;
  }
  if (m == 0) return py::array_t<long long>(std::vector<py::ssize_t>{0, 3});
  py::list faces;
  for (int f = 0; f < m; ++f) {
    py::list polygon;
    for (int v : mesh.face_vertices(f)) polygon.append(v);
    faces.append(polygon);
  }
  return faces;
}

// Vertex fields by name, then face fields (a face field whose name a vertex field has
// gets the prefix "face_").
py::dict fields_dict(const kappa::Fields& fields) {
  py::dict d;
  for (const auto& f : fields.vertex) d[py::str(f.name)] = py::array_t<double>(f.values.size(), f.values.data());
  for (const auto& f : fields.face) {
    const std::string name = d.contains(f.name) ? "face_" + f.name : f.name;
    d[py::str(name)] = py::array_t<double>(f.values.size(), f.values.data());
  }
  return d;
}

std::string mesh_description(const kappa::Mesh& mesh) {
  return fmt::format("numpy arrays (|V| {}, |F| {})", mesh.num_vertices(), mesh.num_faces());
}

// kappa.Interrupted (a KeyboardInterrupt carrying the run's result), created at import.
PyObject* g_interrupted_type = nullptr;

// The per-iteration hook of kappa.optimize, called with the GIL re-acquired: `progress`
// (a callable gets the iteration's history record as a dict; True prints the CLI's progress
// line to sys.stderr), then Python's signal handlers (Ctrl-C raises KeyboardInterrupt in
// them). The first exception of either is kept as Python's pending error and raises the
// optimizer's interrupt flag, so the run ends at this iteration with the best iterate;
// afterwards the hook does nothing.
struct ProgressHook {
  py::object progress;  // None, True or a callable
  int max_iterations = 0;
  std::atomic<bool> interrupt{false};
  bool failed = false;
  std::vector<std::string> term_names;  // the problem's, collected at the first call

  void operator()(const kappa::IterationRecord& record, const kappa::Problem& problem) {
    py::gil_scoped_acquire acquire;
    if (failed) return;
    try {
      if (py::isinstance<py::bool_>(progress)) {
        if (progress.cast<bool>()) {
          const py::object err = py::module_::import("sys").attr("stderr");
          err.attr("write")(kappa::iteration_progress_line(record, max_iterations) + "\n");
          err.attr("flush")();
        }
      } else if (!progress.is_none()) {
        if (term_names.empty() && !record.polish)
          for (const auto& t : problem.terms()) term_names.push_back(t.name);
        std::vector<std::string> polish_names;  // the polish stage's problem has its own terms
        if (record.polish)
          for (const auto& t : problem.terms()) polish_names.push_back(t.name);
        progress(to_python(kappa::iteration_json(record, record.polish ? polish_names : term_names)));
      }
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    } catch (py::error_already_set& e) {
      e.restore();
      failed = true;
    } catch (const py::builtin_exception& e) {
      e.set_error();
      failed = true;
    }
    if (failed) interrupt = true;
  }
};

// kappa.optimize: the recipe the CLI's `kappa optimize` builds, on the arrays.
py::tuple optimize(const py::object& V, const py::object& F, const py::object& cls, const py::object& params,
                   const py::object& boundary, const py::object& iterations, const py::object& recipe,
                   const py::object& plugin_dirs, const py::object& progress) {
  if (!progress.is_none() && !py::isinstance<py::bool_>(progress) && !PyCallable_Check(progress.ptr()))
    throw py::type_error("progress must be True, False, None or a callable taking the iteration's dict");
  nlohmann::json r = recipe.is_none() ? nlohmann::json::object() : to_json(recipe, "recipe");
  if (!r.is_object()) throw py::value_error("recipe must be a dict (the recipe format of docs/recipes.md)");
  if (r.contains("output"))
    throw py::value_error("recipe: 'output' is not used by kappa.optimize (it returns the results; write them "
                          "with kappa.write_mesh)");
  if (r.contains("mesh")) throw py::value_error("recipe: 'mesh' is not used by kappa.optimize (the mesh is V, F)");
  if (r.contains("remesh"))
    throw py::value_error("recipe: 'remesh' is not available from kappa.optimize yet (it returns positions for the "
                          "input's faces; remeshing makes new ones); use `kappa optimize --remesh`");
  if (!cls.is_none())
    r["class"] = cls.cast<std::string>();
  else if (!r.contains("class") && !r.contains("terms"))
    r["class"] = "minimal";
  if (!params.is_none()) {
    const nlohmann::json p = to_json(params, "params");
    if (!p.is_object()) throw py::value_error("params must be a dict of parameter name to value");
    for (const auto& [k, v] : p.items()) r["params"][k] = v;
  }
  if (!boundary.is_none()) r["params"]["boundary"] = boundary.cast<std::string>();
  if (!iterations.is_none()) r["stop"]["max_iterations"] = iterations.cast<int>();

  kappa::PluginSet& set = plugins(dirs_from(plugin_dirs));
  kappa::Mesh mesh = mesh_from(V, F, "V, F");
  if (mesh.num_faces() == 0) throw py::value_error("V, F: the mesh has no faces");
  const std::string source = mesh_description(mesh);
  ProgressHook hook{progress};
  kappa::Job job;
  kappa::JobRun run;
  {
    py::gil_scoped_release release;
    job = kappa::make_job(r, set.registry, std::move(mesh), source);
    job.options.interrupt = &hook.interrupt;
    hook.max_iterations = job.options.max_iterations;
    run = kappa::execute_job(job, true, std::ref(hook));
  }
  if (hook.failed) {
    // Ctrl-C: kappa.Interrupted carrying the result; another exception of the callback:
    // raised again, the result as its attribute `kappa_result` where it takes attributes.
    py::error_already_set pending;
    if (run.defect != kappa::RunDefect::none) throw pending;
    const py::tuple result = py::make_tuple(positions_array(run.positions), to_python(kappa::job_history_json(job, run)),
                                            fields_dict(*run.fields));
    if (pending.matches(PyExc_KeyboardInterrupt)) {
      const py::object exc = py::reinterpret_borrow<py::object>(g_interrupted_type)(fmt::format(
          "interrupted at iteration {}; the result (best iterate {}) is this exception's .result",
          run.report.iterations.size(), run.report.best_iteration));
      exc.attr("result") = result;
      PyErr_SetObject(g_interrupted_type, exc.ptr());
      throw py::error_already_set();
    }
    if (PyObject_SetAttrString(pending.value().ptr(), "kappa_result", result.ptr()) != 0) PyErr_Clear();
    throw pending;
  }
  warn(job.warnings);
  if (run.defect != kappa::RunDefect::none) throw std::runtime_error(run.defect_message);
  return py::make_tuple(positions_array(run.positions), to_python(kappa::job_history_json(job, run)),
                        fields_dict(*run.fields));
}

py::dict curvature(const py::object& V, const py::object& F, const std::string& method,
                   const std::string& calibration, int rings, int degree, double radius) {
  kappa::Mesh mesh = mesh_from(V, F, "V, F");
  kappa::CurvatureRequest request;
  request.method = method;
  request.calibration = calibration;
  request.rings = rings;
  request.degree = degree;
  request.radius = radius;
  kappa::Fields fields;
  {
    py::gil_scoped_release release;
    kappa::estimate_curvatures(mesh, mesh.positions(), request, fields);
  }
  return fields_dict(fields);
}

py::tuple read_mesh_arrays(const std::string& path) {
  kappa::LoadedMesh in;
  {
    py::gil_scoped_release release;
    in = kappa::read_mesh(path);
  }
  warn(in.warnings);
  return py::make_tuple(positions_array(in.mesh.positions()), faces_object(in.mesh));
}

void write_mesh_arrays(const std::string& path, const py::object& V, const py::object& F, const py::object& fields) {
  const kappa::Mesh mesh = mesh_from(V, F, "V, F");
  kappa::Fields out;
  if (!fields.is_none())
    for (const auto& [key, value] : py::reinterpret_borrow<py::dict>(fields)) {
      const std::string name = py::str(key).cast<std::string>();
      const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(value);
      if (!a || a.ndim() != 1)
        throw py::value_error(fmt::format("fields['{}'] must be a one-dimensional array of numbers", name));
      std::vector<double> values(a.data(), a.data() + a.size());
      if (a.size() == mesh.num_vertices())
        out.add_vertex(name, std::move(values));
      else if (a.size() == mesh.num_faces())
        out.add_face(name, std::move(values));
      else
        throw py::value_error(fmt::format("fields['{}'] has {} values; the mesh has {} vertices and {} faces", name,
                                          a.size(), mesh.num_vertices(), mesh.num_faces()));
    }
  py::gil_scoped_release release;
  kappa::write_mesh(path, mesh, mesh.positions(), out);
}

py::tuple generate(const std::string& shape, const py::kwargs& options) {
  nlohmann::json spec = to_json(options, "the shape's parameters");
  spec["generate"] = shape;
  kappa::GeneratedMesh g = kappa::generate(kappa::shape_spec_from_json(spec));
  std::vector<std::string> warnings;
  const kappa::Mesh mesh = kappa::Mesh::build(std::move(g.soup), "generated " + g.description, &warnings);
  warn(warnings);
  return py::make_tuple(positions_array(mesh.positions()), faces_object(mesh));
}

}  // namespace

PYBIND11_MODULE(kappa, m) {
  m.doc() = "kappa: discrete surfaces under curvature constraints by guided projection (docs/python.md)";
  m.attr("__version__") = kappa::version();

  g_interrupted_type = PyErr_NewExceptionWithDoc(
      "kappa.Interrupted",
      "Ctrl-C ended kappa.optimize at an iteration boundary; .result is its (V, history, fields) with the best "
      "iterate so far and history['termination'] == 'interrupted'.",
      PyExc_KeyboardInterrupt, nullptr);
  if (!g_interrupted_type) throw py::error_already_set();
  m.attr("Interrupted") = py::reinterpret_borrow<py::object>(g_interrupted_type);

  // Bad input, recipes and parameters: ValueError; the rest: RuntimeError.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const kappa::InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const kappa::RecipeError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const kappa::Error& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });

  m.def("optimize", &optimize, py::arg("V"), py::arg("F"), py::arg("cls") = py::none(),
        py::arg("params") = py::none(), py::arg("boundary") = py::none(), py::arg("iterations") = py::none(),
        py::arg("recipe") = py::none(), py::arg("plugin_dirs") = py::none(), py::arg("progress") = py::none(),
        R"(Optimises the mesh (V, F) to a surface class; the same run as `kappa optimize`.

V: (n, 3) float array. F: (m, k) integer array or a list of polygons.
cls: surface class (default "minimal" unless `recipe` names a class or terms);
params: dict of class or term parameters (--param); boundary: "glide", "fixed" or
"free" for classes that take it (--boundary); iterations: maximum number of
iterations; recipe: a recipe dict (docs/recipes.md) without "mesh" and "output";
plugin_dirs: extra plugin folders (--plugin-dir); progress: True prints the CLI's
progress line per iteration to stderr, a callable is called once per iteration with the
iteration's entry of history["iterations"] (default: silent).
Returns (V_result, history, fields): the best iterate as an (n, 3) array, the history
dict of `--history`, and the per-vertex (and face) fields of `--fields` by name.
Ctrl-C ends the run at the next iteration and raises kappa.Interrupted (a
KeyboardInterrupt) whose .result is that tuple, termination "interrupted"; an exception
of the progress callable ends the run the same way and is raised again, the tuple as its
.kappa_result.)");
  m.def("curvature", &curvature, py::arg("V"), py::arg("F"), py::arg("method") = "both",
        py::arg("calibration") = "cubic", py::arg("rings") = 0, py::arg("degree") = 4, py::arg("radius") = 0.0,
        R"(Per-vertex curvature fields, as `kappa curvature`: method "shape-operator", "paraboloid",
"both" (paraboloid fields prefixed "paraboloid_"), "jet" or "cotan". Returns a dict of
arrays k1 k2 H K d1x d1y d1z d2x d2y d2z valid (cotan: H valid); NaN where not estimated.)");
  m.def("read_mesh", &read_mesh_arrays, py::arg("path"),
        "Reads OBJ, OFF, PLY or STL (also .gz); returns (V, F), F an (m, k) array or a list of polygons.");
  m.def("write_mesh", &write_mesh_arrays, py::arg("path"), py::arg("V"), py::arg("F"), py::arg("fields") = py::none(),
        "Writes (V, F) by the path's extension; `fields` (name -> array of |V| or |F| values) go into a PLY.");
  m.def("generate", &generate, py::arg("shape"),
        R"(The generator of `kappa gen`: generate("cylinder", radius=1, height=1, segments=40, rings=21);
also quad=True, perturb=A, perturb_mode="normal"|"random", seed=N. Returns (V, F).)");
  m.def(
      "classes",
      [](const py::object& plugin_dirs) { return to_python(plugins(dirs_from(plugin_dirs)).registry.classes_json()); },
      py::arg("plugin_dirs") = py::none(),
      "The surface classes as `kappa plugins --json` lists them: {name: {summary, plugin, recipe, params}}.");
  m.def(
      "terms",
      [](const py::object& plugin_dirs) { return to_python(plugins(dirs_from(plugin_dirs)).registry.terms_json()); },
      py::arg("plugin_dirs") = py::none(),
      "The terms as `kappa plugins --json` lists them: {name: {class, summary, plugin, params}}.");
}
