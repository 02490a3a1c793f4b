// Problem set-up and the per-iteration pipeline (docs/architecture.md, The method and Data flow of one run).
//
// Storage: J is kept row by row (one contiguous slot range per row, in the order the term
// declared its support), which is what terms write into. For assembly each row also has
// its free entries sorted by free index, and every free column of J lists its entries
// (row, rank in that row's sorted list). Column j of H = J^T W^2 J (lower part) is then
//   H(k, j) = sum over rows i in column j of w_i^2 J(i, j) J(i, k),  k >= j,
// where the k >= j entries of row i are exactly those ranked at or after j: every column
// is assembled by one task without locks, into a pattern fixed at set-up.
#include <kappa/error.h>
#include <kappa/problem.h>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace kappa {

struct Problem::Impl {
  std::vector<std::int64_t> rel_start;   // per row: row_start - row_start of the term's first row
  std::vector<int> term_of_row;
  std::vector<std::int64_t> sorted_start;  // per row, into sorted_free / sorted_slot
  std::vector<int> sorted_free;            // free index, ascending within a row
  std::vector<std::int64_t> sorted_slot;   // slot in gradient_
  std::vector<std::int64_t> col_start;     // per free column, into col_entry / col_row
  std::vector<std::int64_t> col_entry;     // index into sorted_* of the (row, column) entry
  std::vector<int> col_row;
  struct Chunk {
    int term, begin, end;  // global rows (or elements, in element_chunks)
  };
  std::vector<Chunk> chunks, element_chunks;
  // Energy elements, arranged like the rows: free entries of each element sorted by free
  // index (with their local position in the support), and per free column the entries
  // (element, rank) that touch it.
  std::vector<std::int64_t> element_rel_start, element_rel_hessian_start;
  std::vector<int> term_of_element;
  std::vector<std::int64_t> esorted_start;
  std::vector<int> esorted_free, esorted_local;
  std::vector<std::int64_t> ecol_start, ecol_entry;
  std::vector<int> ecol_element;
  tbb::enumerable_thread_specific<std::vector<int>> scratch;
  std::vector<double> w2;  // squared term weights of the current assembly
};

namespace {

// For `count` supports (support[start[i]] .. support[start[i + 1] - 1], x indices), their
// free entries sorted by free index within each support: out_start (count + 1) into
// out_free (the free indices) and out_slot (the entry's position q in `support`, or
// q - start[i] with `local`). Supports are short: insertion sort.
template <class Slot>
void sort_free_entries(int count, const std::vector<std::int64_t>& start, const std::vector<int>& support,
                       const std::vector<int>& free_of, bool local, std::vector<std::int64_t>& out_start,
                       std::vector<int>& out_free, std::vector<Slot>& out_slot) {
  out_start.assign(count + 1, 0);
  for (int i = 0; i < count; ++i) {
    std::int64_t c = 0;
    for (auto q = start[i]; q < start[i + 1]; ++q) c += free_of[support[q]] >= 0;
    out_start[i + 1] = out_start[i] + c;
  }
  out_free.resize(out_start.back());
  out_slot.resize(out_start.back());
  tbb::parallel_for(0, count, [&](int i) {
    auto o = out_start[i];
    for (auto q = start[i]; q < start[i + 1]; ++q)
      if (free_of[support[q]] >= 0) {
        out_free[o] = free_of[support[q]];
        out_slot[o] = static_cast<Slot>(local ? q - start[i] : q);
        ++o;
      }
    for (auto a = out_start[i] + 1; a < out_start[i + 1]; ++a)
      for (auto b = a; b > out_start[i] && out_free[b - 1] > out_free[b]; --b) {
        std::swap(out_free[b - 1], out_free[b]);
        std::swap(out_slot[b - 1], out_slot[b]);
      }
  });
}

// The sorted entries above by free column (counting sort): col_start (n + 1) into
// col_entry (the entry's index in the sorted arrays) and col_owner (its support).
void entries_by_column(int n, int count, const std::vector<std::int64_t>& sorted_start,
                       const std::vector<int>& sorted_free, std::vector<std::int64_t>& col_start,
                       std::vector<std::int64_t>& col_entry, std::vector<int>& col_owner) {
  col_start.assign(n + 1, 0);
  for (auto f : sorted_free) ++col_start[f + 1];
  for (int j = 0; j < n; ++j) col_start[j + 1] += col_start[j];
  col_entry.resize(sorted_free.size());
  col_owner.resize(sorted_free.size());
  std::vector<std::int64_t> fill(col_start.begin(), col_start.end() - 1);
  for (int i = 0; i < count; ++i)
    for (auto e = sorted_start[i]; e < sorted_start[i + 1]; ++e) {
      const auto o = fill[sorted_free[e]]++;
      col_entry[o] = e;
      col_owner[o] = i;
    }
}

class VariableSetupImpl final : public VariableSetup {
 public:
  VariableSetupImpl(const Mesh& mesh, Variables& vars, std::string owner)
      : mesh_(mesh), vars_(vars), owner_(std::move(owner)) {}
  const Mesh& mesh() const override { return mesh_; }
  const Variables& variables() const override { return vars_; }
  int create_block(const std::string& name, ElementKind kind, int dimension) override {
    int count = 0;
    switch (kind) {
      case ElementKind::vertex: count = mesh_.num_vertices(); break;
      case ElementKind::face: count = mesh_.num_faces(); break;
      case ElementKind::edge: count = mesh_.num_edges(); break;
      case ElementKind::halfedge: count = mesh_.num_halfedges(); break;
      case ElementKind::global: count = 1; break;
    }
    return vars_.add_block(name, kind, dimension, count, owner_);
  }
  void fix(int index) override {
    if (index < 0 || index >= vars_.size())
      throw RecipeError(fmt::format("term '{}' fixes variable {} outside x (size {})", owner_, index, vars_.size()));
    vars_.fix(index);
  }

 private:
  const Mesh& mesh_;
  Variables& vars_;
  std::string owner_;
};

class RowSetupImpl final : public RowSetup {
 public:
  struct ElementStore {
    std::vector<std::int64_t>& start;
    std::vector<std::int64_t>& hessian_start;
    std::vector<int>& support;
    std::vector<int>& vertex;
  };
  RowSetupImpl(const Mesh& mesh, const Variables& vars, std::string owner,
               std::vector<std::int64_t>& row_start, std::vector<int>& support,
               std::vector<int>& row_vertex, ElementStore elements)
      : mesh_(mesh), vars_(vars), owner_(std::move(owner)), row_start_(row_start),
        support_(support), row_vertex_(row_vertex), elements_(elements) {}
  const Mesh& mesh() const override { return mesh_; }
  const Variables& variables() const override { return vars_; }
  int require_block(const std::string& name) override {
    const int id = vars_.find(name);
    if (id < 0) {
      std::string have;
      for (const auto& b : vars_.blocks()) have += (have.empty() ? "" : ", ") + b.name;
      throw MissingBlockError(name, fmt::format(
          "term '{}' needs the variable block '{}', which no earlier term creates (blocks: {}); "
          "add the term that creates it before '{}'",
          owner_, name, have, owner_));
    }
    return id;
  }
  void add_row(std::span<const int> support, int vertex) override {
    check_support(support, "row");
    support_.insert(support_.end(), support.begin(), support.end());
    row_start_.push_back(static_cast<std::int64_t>(support_.size()));
    row_vertex_.push_back(vertex);
    ++rows_;
  }
  void add_element(std::span<const int> support, int vertex) override {
    check_support(support, "energy element");
    elements_.support.insert(elements_.support.end(), support.begin(), support.end());
    elements_.start.push_back(static_cast<std::int64_t>(elements_.support.size()));
    const auto k = static_cast<std::int64_t>(support.size());
    elements_.hessian_start.push_back(elements_.hessian_start.back() + k * k);
    elements_.vertex.push_back(vertex);
    ++elements_count_;
  }
  int rows() const { return rows_; }
  int elements() const { return elements_count_; }

 private:
  const Mesh& mesh_;
  const Variables& vars_;
  std::string owner_;
  std::vector<std::int64_t>& row_start_;
  std::vector<int>& support_;
  std::vector<int>& row_vertex_;
  ElementStore elements_;
  std::vector<int> tmp_;
  int rows_ = 0, elements_count_ = 0;

  void check_support(std::span<const int> support, const char* what) {
    tmp_.assign(support.begin(), support.end());
    std::sort(tmp_.begin(), tmp_.end());
    for (size_t k = 0; k < tmp_.size(); ++k) {
      if (tmp_[k] < 0 || tmp_[k] >= vars_.size())
        throw RecipeError(fmt::format("term '{}' declares a {} touching x[{}], outside x (size {})", owner_, what,
                                      tmp_[k], vars_.size()));
      if (k > 0 && tmp_[k] == tmp_[k - 1])
        throw RecipeError(fmt::format("term '{}' declares a {} touching x[{}] twice", owner_, what, tmp_[k]));
    }
  }
};

}  // namespace

Problem::Problem(Mesh mesh, bool normalize)
    : mesh_(std::move(mesh)), normalize_(normalize), impl_(std::make_unique<Impl>()) {
  variables_.add_block("vertex", ElementKind::vertex, 3, mesh_.num_vertices(), "framework");
  const auto& p = mesh_.positions();
  if (normalize_ && mesh_.num_edges() > 0) {
    scale_ = mean_edge_length(mesh_, p.data());
    if (!(scale_ > 0) || !std::isfinite(scale_)) throw InputError("mesh has no edge of positive length");
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (const auto& q : p) {
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    center_ = 0.5 * (lo + hi);
  }
  x_.resize(3 * p.size());
  for (size_t v = 0; v < p.size(); ++v)
    for (int c = 0; c < 3; ++c) x_[3 * v + c] = (p[v][c] - center_[c]) / scale_;
  row_start_.push_back(0);
  element_start_.push_back(0);
  element_hessian_start_.push_back(0);
}

Problem::~Problem() = default;
Problem::Problem(Problem&&) noexcept = default;

void Problem::add_term(std::string name, RowClass row_class, std::unique_ptr<Term> term, Schedule weight) {
  if (set_up_) throw RecipeError("terms must be added before Problem::setup()");
  for (const auto& t : terms_)
    if (t.name == name) throw RecipeError(fmt::format("term '{}' is added twice", name));
  TermInstance ti;
  ti.name = std::move(name);
  ti.row_class = row_class;
  ti.weight = std::move(weight);
  ti.term = std::move(term);
  terms_.push_back(std::move(ti));
}

void Problem::set_vertex_motion(VertexMotion motion) {
  if (set_up_) throw RecipeError("the vertex motion must be chosen before Problem::setup()");
  motion_ = motion;
  normal_active_ = motion == VertexMotion::normal;
}

void Problem::use_normal_motion() {
  if (motion_ == VertexMotion::full) throw RecipeError("use_normal_motion() needs VertexMotion::full_then_normal");
  normal_active_ = true;
}

Context Problem::context(int iteration) const {
  Context c;
  c.mesh = &mesh_;
  c.variables = &variables_;
  c.x = x_.data();
  c.x_initial = x_initial_.empty() ? x_.data() : x_initial_.data();
  c.geometry = &geometry_;
  c.length_scale = scale_;
  c.iteration = iteration;
  return c;
}

void Problem::setup() {
  if (set_up_) throw RecipeError("Problem::setup() called twice");
  std::vector<int> block_owner(variables_.blocks().size(), -1);  // term index, -1: framework
  for (size_t ti = 0; ti < terms_.size(); ++ti) {
    VariableSetupImpl vs(mesh_, variables_, terms_[ti].name);
    terms_[ti].term->declare_variables(vs);
    block_owner.resize(variables_.blocks().size(), static_cast<int>(ti));
  }
  x_.resize(variables_.size(), 0.0);
  for (auto& t : terms_) {
    RowSetupImpl rs(mesh_, variables_, t.name, row_start_, support_, row_vertex_,
                    {element_start_, element_hessian_start_, element_support_, element_vertex_});
    t.first_row = num_rows_;
    t.first_element = num_elements_;
    t.term->declare_rows(rs);
    t.row_count = rs.rows();
    t.element_count = rs.elements();
    num_rows_ += t.row_count;
    num_elements_ += t.element_count;
  }
  set_up_ = true;
  geometry_.update(mesh_, reinterpret_cast<const Vec3*>(x_.data()));
  x_initial_ = x_;
  reinitialize();
  x_initial_ = x_;

  // Vertices of no face are kept in place (kappa/mesh.h): no term reads them, and under
  // normal motion they would be unknowns along a zero normal.
  for (int v = 0; v < mesh_.num_vertices(); ++v)
    if (mesh_.is_isolated_vertex(v))
      for (int c = 0; c < 3; ++c) variables_.fix(3 * v + c);
  // Free unknowns.
  const int n_all = variables_.size();
  free_of_.assign(n_all, -1);
  x_of_free_.clear();
  for (int i = 0; i < n_all; ++i)
    if (!variables_.is_fixed(i)) {
      free_of_[i] = static_cast<int>(x_of_free_.size());
      x_of_free_.push_back(i);
    }
  const int n = static_cast<int>(x_of_free_.size());

  Impl& m = *impl_;
  m.rel_start.resize(num_rows_);
  m.term_of_row.resize(num_rows_);
  for (size_t ti = 0; ti < terms_.size(); ++ti) {
    const auto& t = terms_[ti];
    for (int r = t.first_row; r < t.first_row + t.row_count; ++r) {
      m.rel_start[r] = row_start_[r] - row_start_[t.first_row];
      m.term_of_row[r] = static_cast<int>(ti);
    }
    constexpr int kChunk = 512;
    for (int b = t.first_row; b < t.first_row + t.row_count; b += kChunk)
      m.chunks.push_back({static_cast<int>(ti), b, std::min(b + kChunk, t.first_row + t.row_count)});
  }

  // Sorted free entries per row, and by column (the columns of J).
  sort_free_entries(num_rows_, row_start_, support_, free_of_, false, m.sorted_start, m.sorted_free, m.sorted_slot);
  entries_by_column(n, num_rows_, m.sorted_start, m.sorted_free, m.col_start, m.col_entry, m.col_row);

  // Energy elements: sorted free entries and columns, as for the rows.
  m.element_rel_start.resize(num_elements_);
  m.element_rel_hessian_start.resize(num_elements_);
  m.term_of_element.resize(num_elements_);
  for (size_t ti = 0; ti < terms_.size(); ++ti) {
    const auto& t = terms_[ti];
    for (int e = t.first_element; e < t.first_element + t.element_count; ++e) {
      m.element_rel_start[e] = element_start_[e] - element_start_[t.first_element];
      m.element_rel_hessian_start[e] = element_hessian_start_[e] - element_hessian_start_[t.first_element];
      m.term_of_element[e] = static_cast<int>(ti);
    }
    constexpr int kChunk = 256;
    for (int b = t.first_element; b < t.first_element + t.element_count; b += kChunk)
      m.element_chunks.push_back({static_cast<int>(ti), b, std::min(b + kChunk, t.first_element + t.element_count)});
  }
  sort_free_entries(num_elements_, element_start_, element_support_, free_of_, true, m.esorted_start, m.esorted_free,
                    m.esorted_local);
  entries_by_column(n, num_elements_, m.esorted_start, m.esorted_free, m.ecol_start, m.ecol_entry, m.ecol_element);

  // Pattern of the lower triangle of H (symbolic product), diagonal always present.
  pattern_ = SparsePattern{};
  pattern_.n = n;
  std::vector<int> count(n, 0);
  tbb::enumerable_thread_specific<std::vector<int>> markers([n] { return std::vector<int>(n, -1); });
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 256), [&](const tbb::blocked_range<int>& range) {
    auto& mark = markers.local();
    for (int j = range.begin(); j < range.end(); ++j) {
      int c = 1;
      mark[j] = j;
      for (auto o = m.col_start[j]; o < m.col_start[j + 1]; ++o) {
        const int r = m.col_row[o];
        for (auto e = m.col_entry[o]; e < m.sorted_start[r + 1]; ++e) {
          const int k = m.sorted_free[e];
          if (mark[k] != j) {
            mark[k] = j;
            ++c;
          }
        }
      }
      for (auto o = m.ecol_start[j]; o < m.ecol_start[j + 1]; ++o) {
        const int el = m.ecol_element[o];
        for (auto e = m.ecol_entry[o]; e < m.esorted_start[el + 1]; ++e) {
          const int k = m.esorted_free[e];
          if (mark[k] != j) {
            mark[k] = j;
            ++c;
          }
        }
      }
      count[j] = c;
    }
  });
  pattern_.col_start.assign(n + 1, 0);
  std::int64_t total = 0;
  for (int j = 0; j < n; ++j) {
    total += count[j];
    if (total > 2000000000LL) throw SolverError("the normal matrix has more than 2e9 entries");
    pattern_.col_start[j + 1] = static_cast<int>(total);
  }
  pattern_.row_index.resize(total);
  for (auto& mk : markers) std::fill(mk.begin(), mk.end(), -1);
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 256), [&](const tbb::blocked_range<int>& range) {
    auto& mark = markers.local();
    for (int j = range.begin(); j < range.end(); ++j) {
      int* out = pattern_.row_index.data() + pattern_.col_start[j];
      int c = 0;
      mark[j] = j;
      out[c++] = j;
      for (auto o = m.col_start[j]; o < m.col_start[j + 1]; ++o) {
        const int r = m.col_row[o];
        for (auto e = m.col_entry[o]; e < m.sorted_start[r + 1]; ++e) {
          const int k = m.sorted_free[e];
          if (mark[k] != j) {
            mark[k] = j;
            out[c++] = k;
          }
        }
      }
      for (auto o = m.ecol_start[j]; o < m.ecol_start[j + 1]; ++o) {
        const int el = m.ecol_element[o];
        for (auto e = m.ecol_entry[o]; e < m.esorted_start[el + 1]; ++e) {
          const int k = m.esorted_free[e];
          if (mark[k] != j) {
            mark[k] = j;
            out[c++] = k;
          }
        }
      }
      std::sort(out + 1, out + c);
    }
  });

  build_reduction();

  residual_.assign(num_rows_, 0.0);
  gradient_.assign(support_.size(), 0.0);
  energy_.assign(num_elements_, 0.0);
  element_gradient_.assign(element_support_.size(), 0.0);
  element_hessian_.assign(element_hessian_start_.back(), 0.0);

  // Terms that may project their blocks: they own at least one block and no row of
  // another term reads it.
  std::vector<int> owner_of(n_all, -1);
  for (size_t b = 0; b < block_owner.size(); ++b) {
    const auto& block = variables_.block(static_cast<int>(b));
    for (int i = block.offset; i < block.offset + block.size(); ++i) owner_of[i] = block_owner[b];
  }
  projecting_.assign(terms_.size(), 0);
  for (int i = 0; i < n_all; ++i)
    if (owner_of[i] >= 0) projecting_[owner_of[i]] = 1;
  for (int r = 0; r < num_rows_; ++r)
    for (auto q = row_start_[r]; q < row_start_[r + 1]; ++q) {
      const int o = owner_of[support_[q]];
      if (o >= 0 && o != m.term_of_row[r]) projecting_[o] = 0;
    }
  for (int e = 0; e < num_elements_; ++e)
    for (auto q = element_start_[e]; q < element_start_[e + 1]; ++q) {
      const int o = owner_of[element_support_[q]];
      if (o >= 0 && o != m.term_of_element[e]) projecting_[o] = 0;
    }
}

void Problem::build_reduction() {
  const int n = pattern_.n;
  solver_of_free_.assign(n, -1);
  component_of_free_.assign(n, -1);
  vertex_of_solver_.clear();
  reduced_pattern_ = SparsePattern{};
  reduced_slot_.clear();
  if (motion_ == VertexMotion::full) return;
  // Free indices of the vertex block come first, three per vertex with all coordinates free.
  int next = 0;
  for (int f = 0; f < n;) {
    const int xi = x_of_free_[f];
    const bool vertex_triple = xi < 3 * mesh_.num_vertices() && xi % 3 == 0 && f + 2 < n &&
                               x_of_free_[f + 1] == xi + 1 && x_of_free_[f + 2] == xi + 2;
    if (vertex_triple) {
      for (int c = 0; c < 3; ++c) {
        solver_of_free_[f + c] = next;
        component_of_free_[f + c] = c;
      }
      vertex_of_solver_.push_back(xi / 3);
      f += 3;
    } else {
      solver_of_free_[f] = next;
      vertex_of_solver_.push_back(-1);
      f += 1;
    }
    ++next;
  }
  // Reduced pattern: the images of the lower-triangle entries (monotone map, so the lower
  // triangle maps to the lower triangle), diagonal first, rows sorted.
  std::vector<std::vector<int>> rows(next);
  for (int j = 0; j < n; ++j)
    for (int p = pattern_.col_start[j]; p < pattern_.col_start[j + 1]; ++p)
      rows[solver_of_free_[j]].push_back(solver_of_free_[pattern_.row_index[p]]);
  reduced_pattern_.n = next;
  reduced_pattern_.col_start.assign(next + 1, 0);
  for (int J = 0; J < next; ++J) {
    auto& r = rows[J];
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    reduced_pattern_.col_start[J + 1] = reduced_pattern_.col_start[J] + static_cast<int>(r.size());
  }
  reduced_pattern_.row_index.reserve(reduced_pattern_.col_start[next]);
  for (const auto& r : rows) reduced_pattern_.row_index.insert(reduced_pattern_.row_index.end(), r.begin(), r.end());
  reduced_slot_.resize(pattern_.row_index.size());
  for (int j = 0; j < n; ++j) {
    const int J = solver_of_free_[j];
    const int* first = reduced_pattern_.row_index.data() + reduced_pattern_.col_start[J];
    const int* last = reduced_pattern_.row_index.data() + reduced_pattern_.col_start[J + 1];
    for (int p = pattern_.col_start[j]; p < pattern_.col_start[j + 1]; ++p) {
      const int K = solver_of_free_[pattern_.row_index[p]];
      reduced_slot_[p] = static_cast<int>(std::lower_bound(first, last, K) - reduced_pattern_.row_index.data());
    }
  }
}

void Problem::restrict_system(const std::vector<double>& hx, const std::vector<double>& rhs,
                              std::vector<double>& hs, std::vector<double>& rs) const {
  if (!normal_active_) {
    hs = hx;
    rs = rhs;
    return;
  }
  const auto& normal = geometry_.vertex_normal;
  auto coefficient = [&](int f) {
    const int c = component_of_free_[f];
    return c < 0 ? 1.0 : normal[vertex_of_solver_[solver_of_free_[f]]][c];
  };
  hs.assign(reduced_pattern_.row_index.size(), 0.0);
  rs.assign(reduced_pattern_.n, 0.0);
  const int n = pattern_.n;
  for (int j = 0; j < n; ++j) {
    const double bj = coefficient(j);
    rs[solver_of_free_[j]] += bj * rhs[j];
    for (int p = pattern_.col_start[j]; p < pattern_.col_start[j + 1]; ++p) {
      const int k = pattern_.row_index[p];
      // An off-diagonal entry inside one reduced unknown stands for both triangles.
      const double twice = (k != j && solver_of_free_[k] == solver_of_free_[j]) ? 2.0 : 1.0;
      hs[reduced_slot_[p]] += twice * bj * coefficient(k) * hx[p];
    }
  }
}

void Problem::rank_one_parts(const std::vector<double>& w, std::vector<RankOne>& out) const {
  out.clear();
  const Context c = context(0);
  std::vector<std::pair<int, double>> u;
  for (size_t t = 0; t < terms_.size(); ++t) {
    double weight = 0.0;
    u.clear();
    if (!terms_[t].term->rank_one(c, weight, u)) continue;
    RankOne r;
    r.term = static_cast<int>(t);
    r.weight = weight * w[t] * w[t];
    r.u.assign(pattern_.n, 0.0);
    for (const auto& [index, value] : u)
      if (index >= 0 && index < static_cast<int>(free_of_.size()) && free_of_[index] >= 0) r.u[free_of_[index]] += value;
    out.push_back(std::move(r));
  }
}

void Problem::restrict_vector(const std::vector<double>& v, std::vector<double>& out) const {
  if (!normal_active_) {
    out = v;
    return;
  }
  out.assign(reduced_pattern_.n, 0.0);
  const auto& normal = geometry_.vertex_normal;
  for (int f = 0; f < pattern_.n; ++f) {
    const int s = solver_of_free_[f], c = component_of_free_[f];
    out[s] += (c < 0 ? 1.0 : normal[vertex_of_solver_[s]][c]) * v[f];
  }
}

void Problem::accept(int iteration) {
  const Context c = context(iteration);
  for (auto& t : terms_) t.term->accept(c);
}

void Problem::expand_step(const std::vector<double>& ds, std::vector<double>& dx) const {
  if (!normal_active_) {
    dx = ds;
    return;
  }
  dx.resize(pattern_.n);
  const auto& normal = geometry_.vertex_normal;
  for (int f = 0; f < pattern_.n; ++f) {
    const int s = solver_of_free_[f], c = component_of_free_[f];
    dx[f] = c < 0 ? ds[s] : normal[vertex_of_solver_[s]][c] * ds[s];
  }
}

LineFamilies Problem::solver_lines() const {
  LineFamilies out;
  for (const auto& family : quad_polylines(mesh_)) {
    auto& f = out.emplace_back();
    for (const auto& chain : family) {
      std::vector<int> piece;
      auto flush = [&] {
        if (piece.size() >= 2) f.push_back(piece);
        piece.clear();
      };
      for (int v : chain) {
        const int a = free_of_[3 * v], b = free_of_[3 * v + 1], c = free_of_[3 * v + 2];
        if (a >= 0 && b == a + 1 && c == a + 2) {
          piece.push_back(a);
        } else {
          flush();
        }
      }
      flush();
    }
  }
  return out;
}

bool Problem::project(int iteration) {
  const Context c = context(iteration);
  bool any = false;
  for (size_t t = 0; t < terms_.size(); ++t)
    if (projecting_[t]) {
      terms_[t].term->project(c, std::span<double>(x_));
      any = true;
    }
  return any;
}

void Problem::reinitialize() {
  Context c = context(0);
  geometry_.update(mesh_, reinterpret_cast<const Vec3*>(x_.data()));
  for (auto& t : terms_) t.term->initialize(c, std::span<double>(x_));
}

std::vector<Vec3> Problem::model_positions() const { return model_positions(x_); }

void Problem::set_model_positions(const std::vector<Vec3>& p) {
  if (p.size() != static_cast<size_t>(mesh_.num_vertices()))
    throw Error(fmt::format("set_model_positions: {} positions for {} vertices", p.size(), mesh_.num_vertices()));
  for (size_t v = 0; v < p.size(); ++v) {
    const bool unmoved = !x_initial_.empty() && p[v] == mesh_.position(v);
    for (int c = 0; c < 3; ++c) x_[3 * v + c] = unmoved ? x_initial_[3 * v + c] : (p[v][c] - center_[c]) / scale_;
  }
}

std::vector<Vec3> Problem::model_positions(const std::vector<double>& x) const {
  // Vertices the run did not move come back bit for bit (no normalisation round-off).
  std::vector<Vec3> p(mesh_.num_vertices());
  for (size_t v = 0; v < p.size(); ++v) {
    const bool unmoved = !x_initial_.empty() && x[3 * v] == x_initial_[3 * v] &&
                         x[3 * v + 1] == x_initial_[3 * v + 1] && x[3 * v + 2] == x_initial_[3 * v + 2];
    p[v] = unmoved ? mesh_.position(v) : Vec3(x[3 * v], x[3 * v + 1], x[3 * v + 2]) * scale_ + center_;
  }
  return p;
}

void Problem::refresh(int iteration) {
  geometry_.update(mesh_, reinterpret_cast<const Vec3*>(x_.data()));
  const Context c = context(iteration);
  for (auto& t : terms_) t.term->refresh(c);
}

void Problem::evaluate(int iteration) {
  const Context c = context(iteration);
  const Impl& m = *impl_;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, m.chunks.size(), 1), [&](const tbb::blocked_range<size_t>& range) {
    for (size_t k = range.begin(); k < range.end(); ++k) {
      const auto& ch = m.chunks[k];
      const auto& t = terms_[ch.term];
      const RowOutput out(residual_.data() + t.first_row, gradient_.data() + row_start_[t.first_row],
                          m.rel_start.data() + t.first_row);
      t.term->evaluate(c, ch.begin - t.first_row, ch.end - t.first_row, out);
    }
  });
  if (m.element_chunks.empty()) return;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, m.element_chunks.size(), 1),
                    [&](const tbb::blocked_range<size_t>& range) {
                      for (size_t k = range.begin(); k < range.end(); ++k) {
                        const auto& ch = m.element_chunks[k];
                        const auto& t = terms_[ch.term];
                        const ElementOutput out(energy_.data() + t.first_element,
                                                element_gradient_.data() + element_start_[t.first_element],
                                                element_hessian_.data() + element_hessian_start_[t.first_element],
                                                m.element_rel_start.data() + t.first_element,
                                                m.element_rel_hessian_start.data() + t.first_element);
                        t.term->evaluate_elements(c, ch.begin - t.first_element, ch.end - t.first_element, out);
                      }
                    });
}

namespace {
// sums[t] = sum of square(value(i)) over the rows i of term t. The deterministic reduce
// splits the range the same way and adds the parts in the same order whatever the
// threads do: the same sums on every run and for every thread count (docs/numerics.md,
// "Determinism"); tbb::parallel_reduce's parts follow the work stealing.
template <class RowValue>
void sum_squares_per_term(const std::vector<TermInstance>& terms, std::vector<double>& sums, const RowValue& value) {
  sums.assign(terms.size(), 0.0);
  for (size_t ti = 0; ti < terms.size(); ++ti) {
    const auto& t = terms[ti];
    sums[ti] = tbb::parallel_deterministic_reduce(
        tbb::blocked_range<int>(t.first_row, t.first_row + t.row_count, 4096), 0.0,
        [&](const tbb::blocked_range<int>& r, double acc) {
          for (int i = r.begin(); i < r.end(); ++i) {
            const double v = value(i);
            acc += v * v;
          }
          return acc;
        },
        [](double a, double b) { return a + b; });
  }
}
// sums[t] += sum of value(e) over the energy elements e of term t.
template <class ElementValue>
void add_element_sums(const std::vector<TermInstance>& terms, std::vector<double>& sums, const ElementValue& value) {
  for (size_t ti = 0; ti < terms.size(); ++ti) {
    const auto& t = terms[ti];
    if (t.element_count == 0) continue;
    sums[ti] += tbb::parallel_deterministic_reduce(
        tbb::blocked_range<int>(t.first_element, t.first_element + t.element_count, 1024), 0.0,
        [&](const tbb::blocked_range<int>& r, double acc) {
          for (int e = r.begin(); e < r.end(); ++e) acc += value(e);
          return acc;
        },
        [](double a, double b) { return a + b; });
  }
}

}  // namespace

void Problem::term_sums(std::vector<double>& sums) const {
  sum_squares_per_term(terms_, sums, [&](int i) { return residual_[i]; });
  add_element_sums(terms_, sums, [&](int e) { return energy_[e]; });
}

std::vector<int> Problem::elimination_groups() const {
  // One group per mesh element across the blocks of its kind (e.g. the shape operator,
  // eigenvectors and eigenvalues of one vertex together), so that blocks coupled only
  // within their element can be eliminated as one.
  std::vector<int> group(pattern_.n, -1);
  if (normal_active_) {
    std::vector<int> full = [&] {
      std::vector<int> g(pattern_.n, -1);
      const int stride = mesh_.num_vertices() + mesh_.num_faces() + mesh_.num_halfedges() + 1;
      for (const auto& b : variables_.blocks()) {
        if (&b == &variables_.block(Variables::kVertexBlock)) continue;
        for (int e = 0; e < b.count; ++e)
          for (int c = 0; c < b.dimension; ++c) {
            const int f = free_of_[b.index(e, c)];
            if (f >= 0) g[f] = static_cast<int>(b.kind) * stride + e;
          }
      }
      return g;
    }();
    std::vector<int> reduced(reduced_pattern_.n, -1);
    for (int f = 0; f < pattern_.n; ++f)
      if (component_of_free_[f] < 0) reduced[solver_of_free_[f]] = full[f];
    return reduced;
  }
  const int stride = mesh_.num_vertices() + mesh_.num_faces() + mesh_.num_halfedges() + 1;
  for (const auto& b : variables_.blocks()) {
    if (&b == &variables_.block(Variables::kVertexBlock)) continue;
    for (int e = 0; e < b.count; ++e)
      for (int c = 0; c < b.dimension; ++c) {
        const int f = free_of_[b.index(e, c)];
        if (f >= 0) group[f] = static_cast<int>(b.kind) * stride + e;
      }
  }
  return group;
}

void Problem::predicted_term_sums(const std::vector<double>& dx, std::vector<double>& sums) const {
  sum_squares_per_term(terms_, sums, [&](int i) {
    double v = residual_[i];
    for (std::int64_t k = row_start_[i]; k < row_start_[i + 1]; ++k) {
      const int f = free_of_[support_[k]];
      if (f >= 0) v += gradient_[k] * dx[f];
    }
    return v;
  });
  add_element_sums(terms_, sums, [&](int e) {
    const std::int64_t s0 = element_start_[e], k = element_start_[e + 1] - s0;
    const double* g = element_gradient_.data() + s0;
    const double* h = element_hessian_.data() + element_hessian_start_[e];
    double v = energy_[e];
    for (std::int64_t a = 0; a < k; ++a) {
      const int fa = free_of_[element_support_[s0 + a]];
      if (fa < 0) continue;
      double ha = 0.0;
      for (std::int64_t b = 0; b < k; ++b) {
        const int fb = free_of_[element_support_[s0 + b]];
        if (fb >= 0) ha += h[a * k + b] * dx[fb];
      }
      v += dx[fa] * (g[a] + 0.5 * ha);
    }
    return v;
  });
}

void Problem::vertex_energy(RowClass cls, const std::vector<double>& w, std::vector<double>& out) const {
  out.assign(mesh_.num_vertices(), 0.0);
  for (size_t ti = 0; ti < terms_.size(); ++ti) {
    const auto& t = terms_[ti];
    if (t.row_class != cls) continue;
    const double w2 = w[ti] * w[ti];
    for (int i = t.first_row; i < t.first_row + t.row_count; ++i)
      if (row_vertex_[i] >= 0) out[row_vertex_[i]] += w2 * residual_[i] * residual_[i];
    for (int e = t.first_element; e < t.first_element + t.element_count; ++e)
      if (element_vertex_[e] >= 0) out[element_vertex_[e]] += w2 * energy_[e];
  }
}

namespace {

constexpr int kSmallElement = 12;
using SmallElementMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kSmallElement, kSmallElement>;

// Per-thread workspace of Problem::assemble's projection of element Hessians.
template <class M>
struct ConvexWorkspace {
  M basis, reduced, u;
  Eigen::SelfAdjointEigenSolver<M> es;
  std::vector<std::pair<int, Eigen::Index>> column_of_solver;  // (solver unknown, column)
};

}  // namespace

void Problem::assemble(const std::vector<double>& term_weights, double eps,
                       std::vector<double>& hx, std::vector<double>& rhs, bool convex_elements) const {
  Impl& m = *impl_;
  const double* element_h = element_hessian_.data();
  if (convex_elements && num_elements_ > 0) {
    element_hessian_convex_.resize(element_hessian_.size());
    const bool normal = normal_active_;
    // Projects element e's Hessian onto the positive semidefinite matrices in its step
    // subspace (orthonormal columns, one per solver unknown it touches), with the
    // workspace ws of matrix type M.
    auto project = [&]<class M>(int e, ConvexWorkspace<M>& ws) {
      const auto k = static_cast<Eigen::Index>(element_start_[e + 1] - element_start_[e]);
      const double* src = element_hessian_.data() + element_hessian_start_[e];
      double* dst = element_hessian_convex_.data() + element_hessian_start_[e];
      ws.basis.setZero(k, k);
      ws.column_of_solver.clear();
      Eigen::Index columns = 0;
      for (Eigen::Index a = 0; a < k; ++a) {
        const int f = free_of_[element_support_[element_start_[e] + a]];
        if (f < 0) continue;
        if (!normal || component_of_free_[f] < 0) {
          ws.basis(a, columns++) = 1.0;
          continue;
        }
        const int s = solver_of_free_[f];
        auto it = std::find_if(ws.column_of_solver.begin(), ws.column_of_solver.end(),
                               [s](const auto& c) { return c.first == s; });
        Eigen::Index col;
        if (it == ws.column_of_solver.end()) {
          col = columns++;
          ws.column_of_solver.emplace_back(s, col);
        } else {
          col = it->second;
        }
        ws.basis(a, col) = geometry_.vertex_normal[vertex_of_solver_[s]][component_of_free_[f]];
      }
      if (columns == 0) {  // every unknown of the element is fixed
        std::copy(src, src + k * k, dst);
        return;
      }
      const Eigen::Map<const Eigen::MatrixXd> h(src, k, k);
      ws.reduced.noalias() = ws.basis.leftCols(columns).transpose() * h * ws.basis.leftCols(columns);
      ws.es.compute(ws.reduced);
      if (ws.es.info() != Eigen::Success || ws.es.eigenvalues().minCoeff() >= 0.0) {
        std::copy(src, src + k * k, dst);
        return;
      }
      ws.u.noalias() = ws.basis.leftCols(columns) * ws.es.eigenvectors();
      Eigen::Map<Eigen::MatrixXd>(dst, k, k).noalias() =
          ws.u * ws.es.eigenvalues().cwiseMax(0.0).asDiagonal() * ws.u.transpose();
    };
    tbb::parallel_for(tbb::blocked_range<int>(0, num_elements_, 256), [&](const tbb::blocked_range<int>& r) {
      // Elements of up to kSmallElement unknowns (a triangle's 9) use matrices of fixed
      // capacity: no heap allocation per element.
      ConvexWorkspace<SmallElementMatrix> small;
      ConvexWorkspace<Eigen::MatrixXd> large;
      for (int e = r.begin(); e < r.end(); ++e) {
        if (element_start_[e + 1] - element_start_[e] <= kSmallElement)
          project(e, small);
        else
          project(e, large);
      }
    });
    element_h = element_hessian_convex_.data();
  }
  const int n = pattern_.n;
  hx.resize(pattern_.row_index.size());
  rhs.resize(n);
  m.w2.resize(terms_.size());
  for (size_t t = 0; t < terms_.size(); ++t) m.w2[t] = term_weights[t] * term_weights[t];
  const double* w2p = m.w2.data();
  const double eps2 = eps * eps;
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 128), [&](const tbb::blocked_range<int>& range) {
    auto& pos = m.scratch.local();
    if (static_cast<int>(pos.size()) < n) pos.assign(n, -1);
    for (int j = range.begin(); j < range.end(); ++j) {
      const int p0 = pattern_.col_start[j], p1 = pattern_.col_start[j + 1];
      for (int p = p0; p < p1; ++p) {
        pos[pattern_.row_index[p]] = p;
        hx[p] = 0.0;
      }
      hx[p0] += eps2;  // diagonal is first
      double b = 0.0;
      for (auto o = m.col_start[j]; o < m.col_start[j + 1]; ++o) {
        const int r = m.col_row[o];
        const auto e0 = m.col_entry[o];
        const double a = w2p[m.term_of_row[r]] * gradient_[m.sorted_slot[e0]];
        b -= a * residual_[r];
        for (auto e = e0; e < m.sorted_start[r + 1]; ++e)
          hx[pos[m.sorted_free[e]]] += a * gradient_[m.sorted_slot[e]];
      }
      for (auto o = m.ecol_start[j]; o < m.ecol_start[j + 1]; ++o) {
        const int el = m.ecol_element[o];
        const auto e0 = m.ecol_entry[o];
        const double w2e = w2p[m.term_of_element[el]];
        const std::int64_t k = element_start_[el + 1] - element_start_[el];
        const int la = m.esorted_local[e0];
        b -= w2e * element_gradient_[element_start_[el] + la];
        const double* h = element_h + element_hessian_start_[el] + la * k;
        for (auto e = e0; e < m.esorted_start[el + 1]; ++e) hx[pos[m.esorted_free[e]]] += w2e * h[m.esorted_local[e]];
      }
      rhs[j] = b;
    }
  });
}

void Problem::apply_step(const std::vector<double>& dx, double scale) {
  tbb::parallel_for(tbb::blocked_range<int>(0, static_cast<int>(x_of_free_.size()), 8192),
                    [&](const tbb::blocked_range<int>& r) {
                      for (int k = r.begin(); k < r.end(); ++k) x_[x_of_free_[k]] += scale * dx[k];
                    });
}

void Problem::relax_tangentially(double lambda) {
  if (!(lambda > 0)) return;
  const int nv = mesh_.num_vertices();
  std::vector<Vec3> move(nv, Vec3::Zero());
  const Vec3* p = reinterpret_cast<const Vec3*>(x_.data());
  tbb::parallel_for(tbb::blocked_range<int>(0, nv, 512), [&](const tbb::blocked_range<int>& r) {
    for (int v = r.begin(); v < r.end(); ++v) {
      if (!is_interior_vertex(mesh_, v)) continue;
      if (free_of_[3 * v] < 0 || free_of_[3 * v + 1] < 0 || free_of_[3 * v + 2] < 0) continue;
      Vec3 c = Vec3::Zero();
      double w = 0.0;
      for (int f : mesh_.vertex_faces(v)) {
        const auto fv = mesh_.face_vertices(f);
        Vec3 centroid = Vec3::Zero();
        for (int u : fv) centroid += p[u];
        centroid /= static_cast<double>(fv.size());
        c += geometry_.face_area[f] * centroid;
        w += geometry_.face_area[f];
      }
      if (!(w > 0)) continue;
      const Vec3 d = c / w - p[v];
      const Vec3& n = geometry_.vertex_normal[v];
      move[v] = lambda * (d - d.dot(n) * n);
    }
  });
  for (int v = 0; v < nv; ++v)
    for (int c = 0; c < 3; ++c) x_[3 * v + c] += move[v][c];
}

double Problem::max_abs_step(const std::vector<double>& dx) const {
  double s = 0.0;
  for (double d : dx) s = std::max(s, std::abs(d));
  return s;
}

void Problem::metrics(int iteration, std::vector<Metric>& out) const {
  out.clear();
  const Context c = context(iteration);
  for (const auto& t : terms_) t.term->metrics(c, out);
}

void Problem::term_fields(Fields& out) const {
  const Context c = context(0);
  for (const auto& t : terms_) t.term->fields(c, out);
}

}  // namespace kappa
