// Plugin "normals": face normals of polygons of any degree as unknowns (thesis 4.2):
//   n_f . (v_j - v_i) = 0   for every edge (v_i, v_j) of f     (deg(f) rows)
//   n_f . n_f - 1     = 0                                      (1 row)
// Block "face_normal" (face, 3), initialised to the unit Newell normal.
// Variable projection (Term::project, when no other term reads the normals): after a
// step each n_f becomes the exact minimiser of its own rows for the new positions,
// n = sqrt(1 - lambda/2) u with (lambda, u) the smallest eigenpair of sum_e s_e^2 e e^T.
// The bilinear rows n . e then no longer carry the second-order error of a long step
// (measured on planarisation: most rejected steps were that error).
// With scale_by_length, each edge row is divided by the edge's current length (a
// per-iteration constant): the residual is then the sine of the angle between edge and
// face plane, so shrinking a face no longer lowers it (planarisation needs this).
#include <kappa/kappa.h>

#include <nlohmann/json.hpp>
#include <Eigen/Eigenvalues>
#include <tbb/parallel_for.h>

#include <cmath>

namespace {

using namespace kappa;

class FaceNormals final : public Term {
 public:
  explicit FaceNormals(bool scale_by_length) : scale_by_length_(scale_by_length) {}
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
    inv_length_.assign(rows_.size(), 1.0);
  }
  void refresh(const Context& c) override {
    if (!scale_by_length_) return;
    const Mesh& m = *c.mesh;
    const Vec3* p = c.positions();
    for (size_t r = 0; r < rows_.size(); ++r) {
      const auto [f, k] = rows_[r];
      if (k < 0) continue;
      const auto fv = m.face_vertices(f);
      const double l = (p[fv[(k + 1) % fv.size()]] - p[fv[k]]).norm();
      inv_length_[r] = l > 0 ? 1.0 / l : 1.0;
    }
  }
  void initialize(const Context& c, std::span<double> x) override {
    const Mesh& m = *c.mesh;
    for (int f = 0; f < m.num_faces(); ++f)
      for (int i = 0; i < 3; ++i) x[offset_ + 3 * f + i] = c.geometry->face_normal[f][i];
  }
  void project(const Context& c, std::span<double> x) const override {
    const Mesh& m = *c.mesh;
    const Vec3* p = c.positions();
    tbb::parallel_for(tbb::blocked_range<int>(0, m.num_faces(), 1024), [&](const tbb::blocked_range<int>& range) {
      for (int f = range.begin(); f < range.end(); ++f) {
        const int i0 = offset_ + 3 * f;
        if (c.variables->is_fixed(i0) || c.variables->is_fixed(i0 + 1) || c.variables->is_fixed(i0 + 2)) continue;
        const auto fv = m.face_vertices(f);
        const int d = static_cast<int>(fv.size());
        Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
        for (int k = 0; k < d; ++k) {
          const Vec3 e = p[fv[(k + 1) % d]] - p[fv[k]];
          const double l2 = e.squaredNorm();
          scatter += (scale_by_length_ ? (l2 > 0 ? 1.0 / l2 : 1.0) : 1.0) * e * e.transpose();
        }
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
        if (eig.info() != Eigen::Success) continue;
        const double lambda = eig.eigenvalues()[0];
        Vec3 u = eig.eigenvectors().col(0);
        const Eigen::Map<const Vec3> old(x.data() + i0);
        if (u.dot(old) < 0) u = -u;
        const Vec3 n = std::sqrt(std::max(0.0, 1.0 - 0.5 * lambda)) * u;
        if (!n.allFinite()) continue;
        for (int i = 0; i < 3; ++i) x[i0 + i] = n[i];
      }
    });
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
      const double s = inv_length_[r];
      const Vec3 e = p[b] - p[a];
      out.residual(r) = s * n.dot(e);
      for (int i = 0; i < 3; ++i) {
        g[i] = s * e[i];
        g[3 + i] = -s * n[i];
        g[6 + i] = s * n[i];
      }
    }
  }

 private:
  struct RowRef {
    int face, edge;  // edge -1: the unit-length row
  };
  bool scale_by_length_;
  int block_ = -1, offset_ = 0;
  std::vector<RowRef> rows_;
  std::vector<double> inv_length_;
};

void register_normals(Registry* r) {
  r->add_term({"face_normals", RowClass::hard,
               "face normals as unknowns: orthogonal to every edge, unit length (thesis 4.2)",
               {{"scale_by_length", false, "divide each edge row by the edge's current length"}},
               [](const nlohmann::json& p) { return std::make_unique<FaceNormals>(p.at("scale_by_length").get<bool>()); }});
}

}  // namespace

KAPPA_PLUGIN("normals", "0.1.0", register_normals)
