// Terms written as residuals only (kappa/residual_term.h): the generic checks of
// kappa/term_check.h pass for them on the standard test meshes, the same checks catch a
// wrong hand-written gradient of the same rows, and the rows and gradients agree with
// hand-written references (a test term here, and the shipped fairness_edge_length).
#include <doctest/doctest.h>

#include <kappa/error.h>
#include <kappa/residual_term.h>
#include <kappa/term_check.h>

#include <kappa/testing/meshes.h>
#include <kappa/testing/plugins.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace kappa;

namespace {

// The unit Newell normal of every triangle and quad (3 rows per face): a smooth function of
// the positions that is not a polynomial, with supports of 9 and 12 unknowns (N = 12:
// triangles are padded).
std::vector<int> face_support(const Mesh& m, int f) {
  std::vector<int> support;
  for (int v : m.face_vertices(f))
    for (int c = 0; c < 3; ++c) support.push_back(3 * v + c);
  return support;
}

class UnitNormal final : public ResidualTerm<UnitNormal, 12, 3> {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for (int f = 0; f < m.num_faces(); ++f) {
      if (m.face_degree(f) > 4) continue;
      add_residual_group(s, face_support(m, f));
      degree_.push_back(m.face_degree(f));
    }
  }
  template <class T>
  void residual(const Context&, int face, const T* in, T* out) const {
    const int d = degree_[face];
    T n[3] = {0.0, 0.0, 0.0};
    for (int k = 0; k < d; ++k) {
      const T *p = in + 3 * k, *q = in + 3 * ((k + 1) % d);
      n[0] += p[1] * q[2] - p[2] * q[1];
      n[1] += p[2] * q[0] - p[0] * q[2];
      n[2] += p[0] * q[1] - p[1] * q[0];
    }
    const T length = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int i = 0; i < 3; ++i) out[i] = n[i] / length;
  }

 private:
  std::vector<int> degree_;
};

// The same rows with the gradient written by hand: N = sum_k p_k x p_{k+1}, dN/dp_k =
// [p_{k-1} - p_{k+1}]_x, d(N/|N|) = (I - n n^T) dN / |N|. With `wrong`, the x column of
// every vertex is off by 10%.
class UnitNormalByHand final : public LinearizedTerm {
 public:
  explicit UnitNormalByHand(bool wrong = false) : wrong_(wrong) {}
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for (int f = 0; f < m.num_faces(); ++f)
      if (m.face_degree(f) <= 4) add_linearized_group(s, face_support(m, f), 3);
  }
  void linearize(const Context& c, int group, std::span<double> values, double* jac) const override {
    const auto support = group_support(group);
    const int d = static_cast<int>(support.size()) / 3, n = 3 * d;
    auto p = [&](int k) {
      const int i = support[3 * ((k + d) % d)];
      return Vec3(c.x[i], c.x[i + 1], c.x[i + 2]);
    };
    Vec3 normal = Vec3::Zero();
    for (int k = 0; k < d; ++k) normal += p(k).cross(p(k + 1));
    const double length = normal.norm();
    const Vec3 u = normal / length;
    const Eigen::Matrix3d projector = (Eigen::Matrix3d::Identity() - u * u.transpose()) / length;
    for (int k = 0; k < d; ++k) {
      const Vec3 w = p(k - 1) - p(k + 1);
      Eigen::Matrix3d cross;
      cross << 0, -w[2], w[1], w[2], 0, -w[0], -w[1], w[0], 0;
      Eigen::Matrix3d block = projector * cross;
      if (wrong_) block.col(0) *= 1.1;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) jac[i * n + 3 * k + j] = block(i, j);
    }
    for (int i = 0; i < 3; ++i) values[i] = u[i];
  }

 private:
  bool wrong_;
};

Problem one_term(const Mesh& mesh, std::unique_ptr<Term> term, const std::string& name) {
  Problem p(mesh);
  p.add_term(name, RowClass::target, std::move(term));
  p.setup();
  return p;
}

// Largest difference of the residuals and the gradients of two problems with the same rows,
// at the same perturbed state.
std::pair<double, double> row_difference(Problem& a, Problem& b) {
  REQUIRE(a.num_rows() == b.num_rows());
  REQUIRE(a.row_support() == b.row_support());
  for (size_t k = 0; k < a.x().size(); ++k) a.x()[k] += 0.03 * std::sin(1.7 * k);
  b.x() = a.x();
  for (Problem* p : {&a, &b}) {
    p->refresh(0);
    p->evaluate(0);
  }
  double dr = 0, dg = 0;
  for (int i = 0; i < a.num_rows(); ++i) dr = std::max(dr, std::abs(a.residuals()[i] - b.residuals()[i]));
  for (size_t i = 0; i < a.gradients().size(); ++i) dg = std::max(dg, std::abs(a.gradients()[i] - b.gradients()[i]));
  return {dr, dg};
}

}  // namespace

TEST_CASE("a term written as a residual only passes the generic checks and matches its hand-written twin") {
  for (const auto& m : test::small_meshes()) {
    CAPTURE(m.name);
    const Mesh mesh = Mesh::build(m.soup, m.name);
    Problem autodiff = one_term(mesh, std::make_unique<UnitNormal>(), "unit_normal");
    REQUIRE(autodiff.num_rows() > 0);
    const auto r = check_terms(autodiff);
    REQUIRE(r.size() == 1);
    CHECK(term_check_failures(r[0]) == "");
    CHECK(r[0].linearization_error > 0);  // the re-linearised check ran

    Problem hand = one_term(mesh, std::make_unique<UnitNormalByHand>(), "unit_normal_by_hand");
    CHECK(term_check_failures(check_terms(hand)[0]) == "");
    const auto [dr, dg] = row_difference(autodiff, hand);
    CHECK(dr < 1e-12);
    CHECK(dg < 1e-12);

    // The same check catches a wrong hand-written gradient of the same rows.
    Problem wrong = one_term(mesh, std::make_unique<UnitNormalByHand>(true), "unit_normal_wrong");
    const auto w = check_terms(wrong);
    CHECK(w[0].linearization_error > 1e-3);
    CHECK(term_check_failures(w[0]) != "");
  }
}

TEST_CASE("fairness_edge_length_autodiff has the rows of fairness_edge_length to 1e-12 and passes the checks") {
  const auto& reg = test::plugins().registry;
  const TermInfo* hand = reg.find_term("fairness_edge_length");
  const TermInfo* autodiff = reg.find_term("fairness_edge_length_autodiff");
  REQUIRE(hand);
  REQUIRE(autodiff);
  for (const auto& m : test::small_meshes()) {
    CAPTURE(m.name);
    const Mesh mesh = Mesh::build(m.soup, m.name);
    Problem a = one_term(mesh, hand->create(Registry::resolve_params(hand->params, {}, hand->name)), hand->name);
    Problem b = one_term(mesh, autodiff->create(Registry::resolve_params(autodiff->params, {}, autodiff->name)),
                         autodiff->name);
    const auto r = check_terms(b);
    CHECK(term_check_failures(r[0]) == "");
    CHECK(r[0].linearization_error == 0);  // exact rows, not an expansion: that check does not apply
    const auto [dr, dg] = row_difference(a, b);
    CHECK(dr < 1e-12);
    CHECK(dg < 1e-12);
  }
}

namespace {
class TooWide final : public QuadraticResidualTerm<TooWide, 2> {
 public:
  void declare_rows(RowSetup& s) override { add_residual_group(s, {0, 1, 2}); }
  template <class T>
  void residual(const Context&, int, const T* in, T* out) const {
    out[0] = in[0] * in[1];
  }
};
}  // namespace

TEST_CASE("a residual group wider than N is refused at set-up") {
  Problem p(Mesh::build(test::bump_triangles(), "bump"));
  p.add_term("too_wide", RowClass::target, std::make_unique<TooWide>());
  CHECK_THROWS_WITH_AS(p.setup(), doctest::Contains("a group's support has 3 indices; it must have 1 to N = 2"),
                       InputError);
}

TEST_CASE("the worked example of docs/plugins.md is the example plugin's code, which example_weingarten compiles") {
  const auto read = [](const std::string& path) {
    std::ifstream in(std::string(KAPPA_SOURCE_DIR) + "/" + path);
    REQUIRE(in);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  const std::string doc = read("docs/plugins.md"), source = read("examples/weingarten/weingarten.cpp");
  const std::string marker = "<!-- the code of examples/weingarten/weingarten.cpp -->\n```cpp\n";
  const auto begin = doc.find(marker);
  REQUIRE(begin != std::string::npos);
  const auto start = begin + marker.size(), end = doc.find("```", start);
  REQUIRE(end != std::string::npos);
  const std::string block = doc.substr(start, end - start);
  CHECK(block.size() > 200);
  CHECK(source.find(block) != std::string::npos);
}

namespace {
// The Newell vector of every triangle and quad (3 rows per face, quadratic in x).
class NewellVector final : public QuadraticResidualTerm<NewellVector, 12, 3> {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for (int f = 0; f < m.num_faces(); ++f)
      if (m.face_degree(f) <= 4) {
        add_residual_group(s, face_support(m, f));
        degree_.push_back(m.face_degree(f));
      }
  }
  template <class T>
  void residual(const Context&, int face, const T* in, T* out) const {
    const int d = degree_[face];
    for (int i = 0; i < 3; ++i) out[i] = 0.0;
    for (int k = 0; k < d; ++k) {
      const T *p = in + 3 * k, *q = in + 3 * ((k + 1) % d);
      out[0] += p[1] * q[2] - p[2] * q[1];
      out[1] += p[2] * q[0] - p[0] * q[2];
      out[2] += p[0] * q[1] - p[1] * q[0];
    }
  }

 private:
  std::vector<int> degree_;
};
}  // namespace

TEST_CASE("QuadraticResidualTerm: exact quadratic rows of groups of 3, the same for any split of the row range") {
  for (const auto& m : test::small_meshes()) {
    CAPTURE(m.name);
    Problem p = one_term(Mesh::build(m.soup, m.name), std::make_unique<NewellVector>(), "newell_vector");
    const auto r = check_terms(p);
    CHECK(term_check_failures(r[0]) == "");
    p.refresh(0);
    p.evaluate(0);
    const int rows = p.num_rows();
    REQUIRE(rows % 3 == 0);
    std::vector<double> residual(rows), gradient(p.row_start().back());
    const RowOutput out(residual.data(), gradient.data(), p.row_start().data());
    // Ranges that start and end inside groups.
    for (int begin = 0, step = 1; begin < rows; begin += step, step = step % 4 + 1)
      p.terms()[0].term->evaluate(p.context(0), begin, std::min(rows, begin + step), out);
    CHECK(residual == p.residuals());
    CHECK(gradient == p.gradients());
  }
}
