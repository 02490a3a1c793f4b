// Lookup of named vertex and face fields.
#include <kappa/fields.h>

namespace kappa {

namespace {
const Field* find_in(const std::vector<Field>& fields, const std::string& name) {
  for (const Field& f : fields)
    if (f.name == name) return &f;
  return nullptr;
}
}  // namespace

const Field* Fields::find_vertex(const std::string& name) const { return find_in(vertex, name); }
const Field* Fields::find_face(const std::string& name) const { return find_in(face, name); }

}  // namespace kappa
