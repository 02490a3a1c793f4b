// Plugin "normals": face normals of polygons of any degree as unknowns (thesis 4.2):
//   n_f . (v_j - v_i) = 0   for every edge (v_i, v_j) of f     (deg(f) rows)
//   n_f . n_f - 1     = 0                                      (1 row)
// Block "face_normal" (face, 3), initialised to the unit Newell normal.
#include <kappa/kappa.h>

namespace {

using namespace kappa;

class FaceNormals final : public Term {
 public:
  void declare_variables(VariableSetup& s) override {
    block_ = s.create_block("face_normal", ElementKind::face, 3);
  }
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    const VariableBlock& n = s.variables().block(block_);
    const VariableBlock& v = s.variables().block(Variables::kVertexBlock);
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      const int d = static_cast<int>(fv.size());
      for (int k = 0; k < d; ++k) {
        const int a = fv[k], b = fv[(k + 1) % d];
        s.add_row({n.index(f, 0), n.index(f, 1), n.index(f, 2), v.index(a, 0), v.index(a, 1),
                   v.index(a, 2), v.index(b, 0), v.index(b, 1), v.index(b, 2)});
        rows_.push_back({f, k});
      }
      s.add_row({n.index(f, 0), n.index(f, 1), n.index(f, 2)});
      rows_.push_back({f, -1});
    }
    offset_ = n.offset;
  }
  void initialize(const Context& c, std::span<double> x) override {
    const Mesh& m = *c.mesh;
    for (int f = 0; f < m.num_faces(); ++f)
      for (int i = 0; i < 3; ++i) x[offset_ + 3 * f + i] = c.geometry->face_normal[f][i];
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    const Mesh& m = *c.mesh;
    const Vec3* p = c.positions();
    for (int r = begin; r < end; ++r) {
      const auto [f, k] = rows_[r];
      const Eigen::Map<const Vec3> n(c.x + offset_ + 3 * f);
      double* g = out.gradient(r);
      if (k < 0) {
        out.residual(r) = n.squaredNorm() - 1.0;
        for (int i = 0; i < 3; ++i) g[i] = 2.0 * n[i];
        continue;
      }
      const auto fv = m.face_vertices(f);
      const int a = fv[k], b = fv[(k + 1) % fv.size()];
      const Vec3 e = p[b] - p[a];
      out.residual(r) = n.dot(e);
      for (int i = 0; i < 3; ++i) {
        g[i] = e[i];
        g[3 + i] = -n[i];
        g[6 + i] = n[i];
      }
    }
  }

 private:
  struct RowRef {
    int face, edge;  // edge -1: the unit-length row
  };
  int block_ = -1, offset_ = 0;
  std::vector<RowRef> rows_;
};

void register_normals(Registry* r) {
  r->add_term({"face_normals", RowClass::hard,
               "face normals as unknowns: orthogonal to every edge, unit length (thesis 4.2)",
               {},
               [](const nlohmann::json&) { return std::make_unique<FaceNormals>(); }});
}

}  // namespace

KAPPA_PLUGIN("normals", "0.1.0", register_normals)
