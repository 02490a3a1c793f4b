// Generic checks for every registered term (docs/architecture.md, Parts): finite-difference gradients
// and exact quadratic rows, on small meshes of several kinds. A new plugin's terms are
// covered without a new test; a term that needs blocks of other terms gets them
// automatically (the providers are found by setting each term up alone).
#include <doctest/doctest.h>

#include <kappa/term_check.h>

#include <kappa/testing/meshes.h>
#include <kappa/testing/plugins.h>

using namespace kappa;

namespace {

Mesh build(const PolygonSoup& s) { return Mesh::build(s, "test mesh"); }

}  // namespace

TEST_CASE("every registered term has exact gradients and at most quadratic rows") {
  const auto& reg = test::plugins().registry;
  REQUIRE(reg.terms().size() >= 6);
  for (const auto& m : test::small_meshes()) {
    const Mesh mesh = build(m.soup);
    const TermCheckSetup setup(reg, mesh);
    for (const auto& [name, info] : reg.terms()) {
      std::string why;
      auto p = setup.problem_for(name, why);
      if (!p) {
        MESSAGE("term " << name << " does not apply to " << m.name << ": " << why);
        continue;
      }
      for (const auto& r : check_terms(*p)) {
        CAPTURE(m.name);
        CAPTURE(r.term);
        CHECK(term_check_failures(r) == "");
      }
    }
  }
}

namespace {
// Deliberately wrong terms: the checker must catch both kinds of mistake.
class WrongGradient final : public Term {
 public:
  void declare_rows(RowSetup& s) override { s.add_row({0, 1}); }
  void evaluate(const Context& c, int, int, const RowOutput& out) const override {
    out.residual(0) = c.x[0] * c.x[1];
    out.gradient(0)[0] = c.x[1];
    out.gradient(0)[1] = 1.1 * c.x[0];  // should be x[0]
  }
};
class Cubic final : public Term {
 public:
  void declare_rows(RowSetup& s) override { s.add_row({0}); }
  void evaluate(const Context& c, int, int, const RowOutput& out) const override {
    out.residual(0) = c.x[0] * c.x[0] * c.x[0];
    out.gradient(0)[0] = 3 * c.x[0] * c.x[0];
  }
};
}  // namespace

TEST_CASE("the term checker detects wrong gradients and non-quadratic rows") {
  Problem p(build(test::bump_triangles()));
  p.add_term("wrong_gradient", RowClass::hard, std::make_unique<WrongGradient>());
  p.add_term("cubic", RowClass::hard, std::make_unique<Cubic>());
  p.setup();
  const auto r = check_terms(p);
  REQUIRE(r.size() == 2);
  CHECK(r[0].gradient_error > 1e-3);
  CHECK(r[0].quadratic_error < 1e-9);
  CHECK(r[1].gradient_error < 1e-6);
  CHECK(r[1].quadratic_error > 1e-3);
}
