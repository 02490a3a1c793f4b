// Plugin "boundary": boundary conditions on vertex positions (thesis 4.2.1).
//   fixed_boundary, mode "eliminate" (method 1): the chosen vertices' coordinates are
//     removed from the unknowns of the linear solve; no rows.
//   fixed_boundary, mode "weight" (method 2): rows strength * (v_i - v_i^0) = 0.
// Which vertices: all boundary vertices (default) or the list "vertices".
#include <kappa/kappa.h>

#include <fmt/format.h>

namespace {

using namespace kappa;

class FixedBoundary final : public Term {
 public:
  explicit FixedBoundary(const nlohmann::json& p)
      : eliminate_(p.at("mode").get<std::string>() == "eliminate"),
        strength_(p.at("strength").get<double>()),
        listed_(p.at("vertices").get<std::vector<int>>()) {
    const auto mode = p.at("mode").get<std::string>();
    if (mode != "eliminate" && mode != "weight")
      throw RecipeError("fixed_boundary: mode must be 'eliminate' or 'weight', not '" + mode + "'");
  }
  void declare_variables(VariableSetup& s) override {
    const Mesh& m = s.mesh();
    if (listed_.empty()) {
      for (int v = 0; v < m.num_vertices(); ++v)
        if (m.is_boundary_vertex(v)) vertices_.push_back(v);
    } else {
      for (int v : listed_) {
        if (v < 0 || v >= m.num_vertices())
          throw RecipeError(fmt::format("fixed_boundary: vertex {} is out of range (the mesh has {})", v,
                                        m.num_vertices()));
        vertices_.push_back(v);
      }
    }
    if (eliminate_)
      for (int v : vertices_)
        for (int c = 0; c < 3; ++c) s.fix(s.variables().block(Variables::kVertexBlock).index(v, c));
  }
  void declare_rows(RowSetup& s) override {
    if (eliminate_) return;
    for (int v : vertices_)
      for (int c = 0; c < 3; ++c) s.add_row({3 * v + c}, v);
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int i = 3 * vertices_[r / 3] + r % 3;
      out.residual(r) = strength_ * (c.x[i] - c.x_initial[i]);
      out.gradient(r)[0] = strength_;
    }
  }

 private:
  bool eliminate_;
  double strength_;
  std::vector<int> listed_, vertices_;
};

void register_boundary(Registry* r) {
  r->add_term({"fixed_boundary", RowClass::hard,
               "boundary vertices stay where they are: eliminated or held by strong rows (thesis 4.2.1)",
               {{"mode", "eliminate", "'eliminate' (removed from the unknowns) or 'weight' (rows strength*(v - v0))"},
                {"strength", 100.0, "row factor in mode 'weight'"},
                {"vertices", nlohmann::json::array(), "vertex indices to fix; empty: all boundary vertices"}},
               [](const nlohmann::json& p) { return std::make_unique<FixedBoundary>(p); }});
}

}  // namespace

KAPPA_PLUGIN("boundary", "0.1.0", register_boundary)
