// PLY reading (ascii, binary_little_endian, binary_big_endian) and binary little-endian
// writing. Vertex x y z of any numeric type; every other scalar vertex/face property
// becomes a Field (as double); the face list is vertex_indices or vertex_index of any
// integer type; other elements and list properties are skipped.
//
// Vertex attributes carried to the output (mesh_io.h, VertexAttributes) are read from
// the vertex properties red green blue (integer types scaled by their maximum, e.g.
// uchar / 255; float as is), s t (or u v, texture_u texture_v) and nx ny nz (only
// their presence: normals are recomputed). They stay in the fields too.
#include "io_formats.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

namespace kappa::detail {

namespace {

enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::optional<Type> parse_type(std::string_view t) {
  if (t == "char" || t == "int8") return Type::kInt8;
  if (t == "uchar" || t == "uint8") return Type::kUint8;
  if (t == "short" || t == "int16") return Type::kInt16;
  if (t == "ushort" || t == "uint16") return Type::kUint16;
  if (t == "int" || t == "int32") return Type::kInt32;
  if (t == "uint" || t == "uint32") return Type::kUint32;
  if (t == "float" || t == "float32") return Type::kFloat32;
  if (t == "double" || t == "float64") return Type::kFloat64;
  return std::nullopt;
}

bool is_integer(Type t) { return t != Type::kFloat32 && t != Type::kFloat64; }

struct Property {
  std::string name;
  Type type;             // the value type (of the items for a list)
  bool list = false;
  Type count_type{};     // for a list
};

struct Element {
  std::string name;
  long long count = 0;
  std::vector<Property> props;
};

// Reads values from the body, ascii or binary, naming the position in errors.
class BodyReader {
 public:
  BodyReader(const std::string& path, std::string_view bytes, size_t start, int line, bool ascii,
             bool big)
      : path_(path), ascii_(ascii), text_(bytes, start, line, false), bin_(bytes, start, big) {}

  double value(Type t, const char* element, long long index) {
    if (ascii_) {
      std::string_view tok;
      if (!text_.next(tok))
        throw InputError(fmt::format("{}: line {}: file ends inside {} {} (truncated file)", path_,
                                     text_.current_line(), element, index));
      double x;
      if (!parse_double(tok, x) || (is_integer(t) && x != std::floor(x)))
        throw InputError(fmt::format("{}: line {}: {} {}: expected a number of type {}, found {}",
                                     path_, text_.line(), element, index, type_name(t),
                                     quoted(tok)));
      return x;
    }
    double x = 0;
    bool ok = false;
    switch (t) {
      case Type::kInt8: { int8_t v; ok = bin_.get(v); x = v; break; }
      case Type::kUint8: { uint8_t v; ok = bin_.get(v); x = v; break; }
      case Type::kInt16: { int16_t v; ok = bin_.get(v); x = v; break; }
      case Type::kUint16: { uint16_t v; ok = bin_.get(v); x = v; break; }
      case Type::kInt32: { int32_t v; ok = bin_.get(v); x = v; break; }
      case Type::kUint32: { uint32_t v; ok = bin_.get(v); x = v; break; }
      case Type::kFloat32: { float v; ok = bin_.get(v); x = v; break; }
      case Type::kFloat64: { double v; ok = bin_.get(v); x = v; break; }
    }
    if (!ok)
      throw InputError(fmt::format("{}: byte {}: binary data ends inside {} {} (truncated file)",
                                   path_, bin_.position(), element, index));
    return x;
  }
  // A list length (non-negative integer).
  long long count(Type t, const char* element, long long index) {
    const double n = value(t, element, index);
    if (n < 0 || n > 1e6)
      throw InputError(fmt::format("{}: {}: {} {} has an implausible list length {}", path_,
                                   where(), element, index, n));
    return static_cast<long long>(n);
  }
  std::string where() {
    return ascii_ ? fmt::format("line {}", text_.line()) : fmt::format("byte {}", bin_.position());
  }

  static const char* type_name(Type t) {
    static const char* names[] = {"char", "uchar", "short", "ushort", "int", "uint", "float", "double"};
    return names[static_cast<int>(t)];
  }

 private:
  const std::string& path_;
  bool ascii_;
  TextCursor text_;
  BinaryCursor bin_;
};

}  // namespace

namespace {

double type_max(Type t) {
  switch (t) {
    case Type::kInt8: return 127;
    case Type::kUint8: return 255;
    case Type::kInt16: return 32767;
    case Type::kUint16: return 65535;
    case Type::kInt32: return 2147483647.0;
    case Type::kUint32: return 4294967295.0;
    default: return 1;
  }
}

// Colours, UVs and normals among the vertex fields; the other properties noted as dropped.
void collect_attributes(const std::vector<Element>& elements, const Fields& found, size_t nv,
                        VertexAttributes& a) {
  auto type_of = [&](const std::string& name) -> std::optional<Type> {
    for (const Element& e : elements)
      if (e.name == "vertex")
        for (const Property& p : e.props)
          if (!p.list && p.name == name) return p.type;
    return std::nullopt;
  };
  std::vector<std::string> used;
  auto all = [&](std::initializer_list<const char*> names) {
    for (const char* n : names)
      if (!found.find_vertex(n)) return false;
    for (const char* n : names) used.push_back(n);
    return true;
  };
  if (all({"red", "green", "blue"})) {
    a.colour.assign(nv, Vec3::Zero());
    int c = 0;
    for (const char* n : {"red", "green", "blue"}) {
      const double max = type_max(*type_of(n));
      const auto& values = found.find_vertex(n)->values;
      for (size_t v = 0; v < nv; ++v) a.colour[v][c] = values[v] / max;
      ++c;
    }
  }
  for (auto [u, v] : {std::pair{"s", "t"}, std::pair{"u", "v"}, std::pair{"texture_u", "texture_v"}}) {
    if (!all({u, v})) continue;
    const auto &us = found.find_vertex(u)->values, &vs = found.find_vertex(v)->values;
    a.uv.resize(nv);
    for (size_t i = 0; i < nv; ++i) a.uv[i] = {us[i], vs[i]};
    break;
  }
  a.normals = all({"nx", "ny", "nz"});
  std::string other;
  for (const Field& f : found.vertex)
    if (std::find(used.begin(), used.end(), f.name) == used.end()) other += (other.empty() ? "" : ", ") + f.name;
  if (!other.empty()) a.dropped.push_back("vertex properties " + other);
  other.clear();
  for (const Field& f : found.face) other += (other.empty() ? "" : ", ") + f.name;
  for (const Element& e : elements)
    if (e.name == "face")
      for (const Property& p : e.props)
        if (p.list && p.name != "vertex_indices" && p.name != "vertex_index")
          other += (other.empty() ? "" : ", ") + p.name;
  if (!other.empty()) a.dropped.push_back("face properties " + other);
  for (const Element& e : elements)
    if (e.name != "vertex" && e.name != "face") a.dropped.push_back("element " + e.name);
}

}  // namespace

PolygonSoup read_ply(const std::string& path, const std::string& bytes, Fields* fields,
                     VertexAttributes* attributes) {
  // Header: lines up to "end_header".
  size_t pos = 0;
  int line = 0;
  auto header_error = [&](const std::string& what) {
    return InputError(fmt::format("{}: line {}: {}", path, line, what));
  };
  std::vector<Element> elements;
  std::string format;
  bool ended = false;
  while (pos < bytes.size()) {
    ++line;
    size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    std::string text = bytes.substr(pos, end - pos);
    pos = std::min(end + 1, bytes.size());
    if (!text.empty() && text.back() == '\r') text.pop_back();
    std::istringstream ls(text);
    std::string word;
    ls >> word;
    if (line == 1) {
      if (word != "ply") throw header_error("not a PLY file (the first line must be 'ply')");
      continue;
    }
    if (word.empty() || word == "comment" || word == "obj_info") continue;
    if (word == "format") {
      std::string version;
      ls >> format >> version;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        throw header_error(fmt::format("unknown PLY format {}", quoted(format)));
    } else if (word == "element") {
      Element e;
      if (!(ls >> e.name >> e.count) || e.count < 0)
        throw header_error("malformed element line (expected 'element NAME COUNT')");
      for (const Element& other : elements)
        if (other.name == e.name)
          throw header_error(fmt::format("element {} is declared twice", quoted(e.name)));
      elements.push_back(std::move(e));
    } else if (word == "property") {
      if (elements.empty()) throw header_error("property before any element");
      std::string a, b, c, d;
      ls >> a;
      Property p;
      if (a == "list") {
        ls >> b >> c >> d;
        const auto ct = parse_type(b), it = parse_type(c);
        if (!ct || !it || !is_integer(*ct) || d.empty())
          throw header_error(fmt::format("malformed list property (types {} {})", quoted(b), quoted(c)));
        p = {d, *it, true, *ct};
      } else {
        ls >> b;
        const auto t = parse_type(a);
        if (!t || b.empty()) throw header_error(fmt::format("unknown property type {}", quoted(a)));
        p = {b, *t, false, {}};
      }
      for (const Property& other : elements.back().props)
        if (other.name == p.name)
          throw header_error(fmt::format("property {} is declared twice in element {}",
                                         quoted(p.name), quoted(elements.back().name)));
      elements.back().props.push_back(std::move(p));
    } else if (word == "end_header") {
      ended = true;
      break;
    } else {
      throw header_error(fmt::format("unexpected header line starting with {}", quoted(word)));
    }
  }
  if (!ended) throw InputError(path + ": PLY header has no end_header line");
  if (format.empty()) throw InputError(path + ": PLY header has no format line");
  // Refuse counts that cannot fit the file (at least one byte per element record).
  for (const Element& e : elements)
    if (e.count > static_cast<long long>(bytes.size()))
      throw InputError(fmt::format("{}: element {} claims {} records, more than the file's {} "
                                   "bytes", path, e.name, e.count, bytes.size()));

  BodyReader in(path, bytes, pos, line + 1, format == "ascii", format == "binary_big_endian");
  PolygonSoup soup;
  Fields found;
  bool have_vertices = false;
  for (const Element& e : elements) {
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    // Per property: its role, or a field slot.
    std::vector<int> role(e.props.size(), -1);  // 0,1,2 = x,y,z; 3 = face list; 10+k = field k
    int list_prop = -1;
    if (is_vertex || is_face) {
      for (size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        if (is_vertex && !p.list && (p.name == "x" || p.name == "y" || p.name == "z")) {
          role[k] = p.name[0] - 'x';
        } else if (is_face && p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
          if (list_prop < 0) {
            role[k] = 3;
            list_prop = static_cast<int>(k);
          }
        } else if (!p.list) {
          auto& group = is_vertex ? found.vertex : found.face;
          group.push_back({p.name, {}});
          group.back().values.reserve(e.count);
          role[k] = 10 + static_cast<int>(group.size()) - 1;
        }
      }
      if (is_face && list_prop < 0)
        throw InputError(path + ": the face element has no vertex_indices list property");
      if (is_vertex) {
        for (char axis : {'x', 'y', 'z'}) {
          bool has = false;
          for (int r : role) has |= r == axis - 'x';
          if (!has) throw InputError(fmt::format("{}: the vertex element has no {} property", path, axis));
        }
        have_vertices = true;
        soup.points.resize(e.count);
      }
    }
    auto& group = is_vertex ? found.vertex : found.face;
    const char* what = is_vertex ? "vertex" : is_face ? "face" : e.name.c_str();
    for (long long i = 0; i < e.count; ++i) {
      for (size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        if (p.list) {
          const long long n = in.count(p.count_type, what, i);
          for (long long j = 0; j < n; ++j) {
            const double x = in.value(p.type, what, i);
            if (role[k] == 3) {
              if (!is_integer(p.type) && x != std::floor(x))
                throw InputError(fmt::format("{}: {}: face {} has a non-integer vertex index {}",
                                             path, in.where(), i, x));
              soup.face_vertices.push_back(x > INT32_MAX ? INT32_MAX : x < INT32_MIN ? INT32_MIN : static_cast<int>(x));
            }
          }
          if (role[k] == 3) soup.face_offsets.push_back(static_cast<int>(soup.face_vertices.size()));
        } else {
          const double x = in.value(p.type, what, i);
          const int r = role[k];
          if (r >= 0 && r < 3) soup.points[i][r] = x;
          else if (r >= 10) group[r - 10].values.push_back(x);
        }
      }
    }
  }
  if (!have_vertices) throw InputError(path + ": the PLY file has no vertex element");
  if (attributes) collect_attributes(elements, found, soup.points.size(), *attributes);
  if (fields) *fields = std::move(found);
  return soup;
}

namespace {

void append_le(std::string& out, const void* p, size_t n) {
  const auto* b = static_cast<const char*>(p);
  if constexpr (std::endian::native == std::endian::little) {
    out.append(b, n);
  } else {
    for (size_t i = n; i-- > 0;) out.push_back(b[i]);
  }
}

void check_fields(const std::string& path, const std::vector<Field>& fields, size_t count,
                  const char* kind, std::initializer_list<const char*> reserved) {
  for (size_t i = 0; i < fields.size(); ++i) {
    const Field& f = fields[i];
    if (f.name.empty() || f.name.find_first_of(" \t\r\n") != std::string::npos)
      throw InputError(fmt::format("{}: {} field {} has the name {}, which is not a valid PLY "
                                   "property name", path, kind, i, quoted(f.name)));
    for (const char* r : reserved)
      if (f.name == r)
        throw InputError(fmt::format("{}: {} field {} clashes with the property '{}'", path,
                                     kind, quoted(f.name), r));
    for (size_t j = 0; j < i; ++j)
      if (fields[j].name == f.name)
        throw InputError(fmt::format("{}: two {} fields are named {}", path, kind, quoted(f.name)));
    if (f.values.size() != count)
      throw InputError(fmt::format("{}: {} field {} has {} values, but the mesh has {} {}", path,
                                   kind, quoted(f.name), f.values.size(), count,
                                   std::string(kind) == "vertex" ? "vertices" : "faces"));
  }
}

}  // namespace

std::string ply_bytes(const std::string& path, const Mesh& mesh, const std::vector<Vec3>& positions,
                      const Fields& fields, const VertexAttributes& attributes) {
  const size_t nv = mesh.num_vertices(), nf = mesh.num_faces();
  const bool colour = !attributes.colour.empty(), uv = !attributes.uv.empty();
  const bool normals = attributes.normals;
  check_fields(path, fields.vertex, nv, "vertex", {"x", "y", "z"});
  for (const Field& f : fields.vertex) {
    const bool clash = (colour && (f.name == "red" || f.name == "green" || f.name == "blue")) ||
                       (uv && (f.name == "s" || f.name == "t")) ||
                       (normals && (f.name == "nx" || f.name == "ny" || f.name == "nz"));
    if (clash)
      throw InputError(fmt::format("{}: vertex field {} clashes with the vertex attribute of that name",
                                   path, quoted(f.name)));
  }
  const std::vector<Vec3> vn = normals ? vertex_normals(mesh, positions) : std::vector<Vec3>{};
  check_fields(path, fields.face, nf, "face", {"vertex_indices"});
  const bool small = mesh.max_face_degree() <= 255;
  std::string out = fmt::format("ply\nformat binary_little_endian 1.0\ncomment written by kappa\n"
                                "element vertex {}\nproperty double x\nproperty double y\n"
                                "property double z\n", nv);
  for (const Field& f : fields.vertex) out += "property double " + f.name + "\n";
  if (normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colour) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (uv) out += "property float s\nproperty float t\n";
  out += fmt::format("element face {}\nproperty list {} int vertex_indices\n", nf,
                     small ? "uchar" : "int");
  for (const Field& f : fields.face) out += "property double " + f.name + "\n";
  out += "end_header\n";
  out.reserve(out.size() + nv * 8 * (3 + fields.vertex.size()) +
              nf * (1 + 8 * fields.face.size()) + 4 * nf * mesh.max_face_degree());
  for (size_t v = 0; v < nv; ++v) {
    for (int c = 0; c < 3; ++c) append_le(out, &positions[v][c], 8);
    for (const Field& f : fields.vertex) append_le(out, &f.values[v], 8);
    if (normals)
      for (int c = 0; c < 3; ++c) {
        const float x = static_cast<float>(vn[v][c]);
        append_le(out, &x, 4);
      }
    if (colour)
      for (int c = 0; c < 3; ++c) {
        const double x = attributes.colour[v][c];
        const uint8_t b = static_cast<uint8_t>(std::lround(std::clamp(std::isfinite(x) ? x : 0.0, 0.0, 1.0) * 255));
        append_le(out, &b, 1);
      }
    if (uv)
      for (int c = 0; c < 2; ++c) {
        const float x = static_cast<float>(attributes.uv[v][c]);
        append_le(out, &x, 4);
      }
  }
  for (size_t f = 0; f < nf; ++f) {
    const auto fv = mesh.face_vertices(static_cast<int>(f));
    if (small) {
      const uint8_t n = static_cast<uint8_t>(fv.size());
      append_le(out, &n, 1);
    } else {
      const int32_t n = static_cast<int32_t>(fv.size());
      append_le(out, &n, 4);
    }
    for (int v : fv) {
      const int32_t i = v;
      append_le(out, &i, 4);
    }
    for (const Field& fl : fields.face) append_le(out, &fl.values[f], 8);
  }
  return out;
}

}  // namespace kappa::detail
