// Isotropic remeshing (framework/include/kappa/remesh.h) on a small editable halfedge
// structure of our own: kappa's Mesh is immutable, so the work copy below is the
// flattened halfedge arrays of the input (twin(h) == h ^ 1) plus deletion marks, and the
// result is compacted into a PolygonSoup and validated by Mesh::build.
#include <kappa/error.h>
#include <kappa/remesh.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace kappa {

namespace {

struct EditableMesh {
  std::vector<Vec3> p;
  std::vector<int> to, next, prev, face;  // per halfedge; face -1 on the boundary
  std::vector<int> out;                    // per vertex: an outgoing halfedge, -1 when deleted or isolated
  std::vector<int> face_halfedge;          // per face, -1 when deleted
  std::vector<char> edge_deleted;          // per edge
  std::vector<char> fixed;                 // per vertex: on the boundary (never moved, never removed)
  int alive_vertices = 0;

  static int twin(int h) { return h ^ 1; }
  int from(int h) const { return to[h ^ 1]; }
  int num_edges() const { return static_cast<int>(to.size()) / 2; }
  bool boundary_edge(int e) const { return face[2 * e] < 0 || face[2 * e + 1] < 0; }
  double length(int e) const { return (p[to[2 * e]] - p[to[2 * e + 1]]).norm(); }

  // Outgoing halfedges of v in rotational order (through boundary halfedges too).
  template <class F>
  void for_each_out(int v, F f) const {
    const int start = out[v];
    int h = start, guard = 0;
    do {
      f(h);
      h = twin(prev[h]);
    } while (h != start && ++guard < 1 << 20);
  }
  int valence(int v) const {
    int n = 0;
    for_each_out(v, [&](int) { ++n; });
    return n;
  }
  bool adjacent(int v, int w) const {
    bool found = false;
    for_each_out(v, [&](int h) { found = found || to[h] == w; });
    return found;
  }
  int new_vertex(const Vec3& x) {
    p.push_back(x);
    out.push_back(-1);
    fixed.push_back(0);
    ++alive_vertices;
    return static_cast<int>(p.size()) - 1;
  }
  // A new edge a - b; returns its halfedge a -> b (the twin runs b -> a).
  int new_edge(int a, int b) {
    const int h = static_cast<int>(to.size());
    to.push_back(b);
    to.push_back(a);
    for (auto* v : {&next, &prev, &face}) v->insert(v->end(), 2, -1);
    edge_deleted.push_back(0);
    return h;
  }
  int new_face() {
    face_halfedge.push_back(-1);
    return static_cast<int>(face_halfedge.size()) - 1;
  }
  void set_triangle(int f, int h0, int h1, int h2) {
    const int hs[3] = {h0, h1, h2};
    for (int i = 0; i < 3; ++i) {
      next[hs[i]] = hs[(i + 1) % 3];
      prev[hs[i]] = hs[(i + 2) % 3];
      face[hs[i]] = f;
    }
    face_halfedge[f] = h0;
  }
  Vec3 triangle_normal(const Vec3& a, const Vec3& b, const Vec3& c) const { return (b - a).cross(c - a); }
};

EditableMesh editable(const Mesh& mesh, const std::vector<Vec3>& positions) {
  EditableMesh m;
  m.p = positions;
  const int nh = mesh.num_halfedges();
  m.to.resize(nh);
  m.next.resize(nh);
  m.prev.resize(nh);
  m.face.resize(nh);
  for (int h = 0; h < nh; ++h) {
    m.to[h] = mesh.to(h);
    m.next[h] = mesh.next(h);
    m.prev[h] = mesh.prev(h);
    m.face[h] = mesh.face(h);
  }
  m.out.assign(mesh.num_vertices(), -1);
  m.fixed.assign(mesh.num_vertices(), 0);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (mesh.is_isolated_vertex(v)) continue;
    m.out[v] = mesh.vertex_out_halfedges(v)[0];
    m.fixed[v] = mesh.is_boundary_vertex(v);
    ++m.alive_vertices;
  }
  m.face_halfedge.resize(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) m.face_halfedge[f] = mesh.face_halfedge(f);
  m.edge_deleted.assign(mesh.num_edges(), 0);
  return m;
}

// Splits interior edge e at its midpoint: its two triangles become four.
void split(EditableMesh& m, int e) {
  const int h = 2 * e, o = h + 1;
  const int hn = m.next[h], hp = m.prev[h], on = m.next[o], op = m.prev[o];
  const int a = m.to[o], b = m.to[h], c = m.to[hn], d = m.to[on];
  const int f0 = m.face[h], f1 = m.face[o];
  const int v = m.new_vertex(0.5 * (m.p[a] + m.p[b]));
  const int h1 = m.new_edge(v, b), o1 = h1 + 1;  // v -> b, b -> v
  const int g = m.new_edge(v, c), gt = g + 1;    // v -> c, c -> v
  const int k = m.new_edge(v, d), kt = k + 1;    // v -> d, d -> v
  m.to[h] = v;                                   // h: a -> v; o now runs v -> a
  m.set_triangle(f0, h, g, hp);                  // a v c
  m.set_triangle(m.new_face(), h1, hn, gt);      // v b c
  m.set_triangle(f1, o, on, kt);                 // v a d
  m.set_triangle(m.new_face(), o1, k, op);       // b v d
  m.out[v] = h1;
  m.out[b] = hn;
}

// Flips interior edge e (a - b between triangles a b c and b a d) to c - d.
void flip(EditableMesh& m, int e) {
  const int h = 2 * e, o = h + 1;
  const int hn = m.next[h], hp = m.prev[h], on = m.next[o], op = m.prev[o];
  const int a = m.to[o], b = m.to[h], c = m.to[hn], d = m.to[on];
  const int f0 = m.face[h], f1 = m.face[o];
  m.to[h] = c;  // h: d -> c
  m.to[o] = d;  // o: c -> d
  m.set_triangle(f0, h, hp, on);  // d c a
  m.set_triangle(f1, o, op, hn);  // c d b
  if (m.out[a] == h) m.out[a] = on;
  if (m.out[b] == o) m.out[b] = hn;
}

// Removes vertex a of halfedge h (a -> b) into b, which moves to `position`; the two
// triangles of the edge go, and each one's other two edges merge into one.
void collapse(EditableMesh& m, int h, const Vec3& position) {
  const int o = h ^ 1;
  const int hn = m.next[h], hp = m.prev[h], on = m.next[o], op = m.prev[o];
  const int a = m.to[o], b = m.to[h], c = m.to[hn], d = m.to[on];
  const int f0 = m.face[h], f1 = m.face[o];
  std::vector<int> incoming;
  m.for_each_out(a, [&](int x) { incoming.push_back(x ^ 1); });
  for (const int x : incoming) m.to[x] = b;
  // hp (c -> b now) takes the place of hn's twin (c -> b) in the face beyond edge b - c.
  auto take_place = [&m](int keep, int gone) {
    const int fx = m.face[gone], xn = m.next[gone], xp = m.prev[gone];
    m.next[xp] = keep;
    m.prev[keep] = xp;
    m.next[keep] = xn;
    m.prev[xn] = keep;
    m.face[keep] = fx;
    if (fx >= 0 && m.face_halfedge[fx] == gone) m.face_halfedge[fx] = keep;
  };
  take_place(hp, hn ^ 1);
  take_place(on, op ^ 1);  // on (b -> d now) replaces op's twin (b -> d)
  m.edge_deleted[h / 2] = m.edge_deleted[hn / 2] = m.edge_deleted[op / 2] = 1;
  m.face_halfedge[f0] = m.face_halfedge[f1] = -1;
  m.out[a] = -1;
  --m.alive_vertices;
  m.out[b] = hp ^ 1;
  m.out[c] = hp;
  m.out[d] = on ^ 1;
  m.p[b] = position;
}

bool interior_edge_with_free_ends(const EditableMesh& m, int e) {
  return !m.edge_deleted[e] && !m.boundary_edge(e) && !m.fixed[m.to[2 * e]] && !m.fixed[m.to[2 * e + 1]];
}

// May halfedge h (a -> b) collapse into the midpoint? Link condition, no face turned by
// 90 degrees or more, no new edge longer than `max_length`.
bool collapse_ok(const EditableMesh& m, int h, const Vec3& x, double max_length) {
  if (m.alive_vertices <= 4) return false;
  const int o = h ^ 1, a = m.to[o], b = m.to[h];
  const int c = m.to[m.next[h]], d = m.to[m.next[o]];
  if (c == d) return false;
  int common = 0;
  bool link_ok = true;
  m.for_each_out(a, [&](int x1) {
    const int w = m.to[x1];
    if (w != b && m.adjacent(b, w)) {
      ++common;
      if (w != c && w != d) link_ok = false;
    }
  });
  if (!link_ok || common != 2) return false;
  const int f0 = m.face[h], f1 = m.face[o];
  bool ok = true;
  for (const int v : {a, b}) {
    m.for_each_out(v, [&](int x1) {
      if (!ok) return;
      const int w = m.to[x1];
      if (w != a && w != b && (m.p[w] - x).norm() > max_length) ok = false;
      const int f = m.face[x1];
      if (f < 0 || f == f0 || f == f1) return;
      // The triangle v, to(x1), to(next(x1)) with v moved to x.
      const Vec3& q1 = m.p[m.to[x1]];
      const Vec3& q2 = m.p[m.to[m.next[x1]]];
      const Vec3 before = m.triangle_normal(m.p[v], q1, q2);
      const Vec3 after = m.triangle_normal(x, q1, q2);
      if (!(before.dot(after) > 0.0)) ok = false;
    });
  }
  return ok;
}

int valence_target(const EditableMesh& m, int v) { return m.fixed[v] ? 4 : 6; }

bool flip_improves(const EditableMesh& m, int e) {
  const int h = 2 * e, o = h + 1;
  const int a = m.to[o], b = m.to[h], c = m.to[m.next[h]], d = m.to[m.next[o]];
  if (c == d || m.adjacent(c, d)) return false;
  const int va = m.valence(a), vb = m.valence(b), vc = m.valence(c), vd = m.valence(d);
  if (va <= 3 || vb <= 3) return false;
  auto dev = [&](int v, int n) { return std::abs(n - valence_target(m, v)); };
  const int before = dev(a, va) + dev(b, vb) + dev(c, vc) + dev(d, vd);
  const int after = dev(a, va - 1) + dev(b, vb - 1) + dev(c, vc + 1) + dev(d, vd + 1);
  if (after >= before) return false;
  // The new triangles d c a and c d b must face the way the old ones do.
  const Vec3 n = m.triangle_normal(m.p[a], m.p[b], m.p[c]).normalized() +
                 m.triangle_normal(m.p[b], m.p[a], m.p[d]).normalized();
  return m.triangle_normal(m.p[d], m.p[c], m.p[a]).dot(n) > 0 && m.triangle_normal(m.p[c], m.p[d], m.p[b]).dot(n) > 0;
}

void smooth(EditableMesh& m, double lambda) {
  std::vector<Vec3> moved = m.p;
  for (int v = 0; v < static_cast<int>(m.p.size()); ++v) {
    if (m.out[v] < 0 || m.fixed[v]) continue;
    Vec3 centroid = Vec3::Zero(), normal = Vec3::Zero();
    int n = 0;
    m.for_each_out(v, [&](int h) {
      centroid += m.p[m.to[h]];
      ++n;
      if (m.face[h] >= 0) normal += m.triangle_normal(m.p[v], m.p[m.to[h]], m.p[m.to[m.next[h]]]);
    });
    if (n == 0 || normal.norm() == 0) continue;
    normal.normalize();
    const Vec3 move = centroid / n - m.p[v];
    moved[v] = m.p[v] + lambda * (move - normal.dot(move) * normal);
  }
  m.p = std::move(moved);
}

Mesh compact(const EditableMesh& m) {
  PolygonSoup soup;
  std::vector<int> index(m.p.size(), -1);
  for (size_t v = 0; v < m.p.size(); ++v)
    if (m.out[v] >= 0) {
      index[v] = static_cast<int>(soup.points.size());
      soup.points.push_back(m.p[v]);
    }
  for (const int h : m.face_halfedge) {
    if (h < 0) continue;
    soup.add_face({index[m.from(h)], index[m.to[h]], index[m.to[m.next[h]]]});
  }
  return Mesh::build(std::move(soup), "remeshed mesh");
}

}  // namespace

Mesh remesh_isotropic(const Mesh& mesh, const std::vector<Vec3>& positions, const RemeshOptions& options,
                      RemeshStats* stats) {
  const double L = options.target_edge_length;
  if (!(L > 0) || !std::isfinite(L))
    throw InputError(fmt::format("remeshing: the target edge length must be > 0, not {}", L));
  if (positions.size() != static_cast<size_t>(mesh.num_vertices()))
    throw InputError(fmt::format("remeshing: {} positions for {} vertices", positions.size(), mesh.num_vertices()));
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (mesh.face_degree(f) != 3)
      throw InputError(fmt::format("remeshing needs a triangle mesh; face {} has {} vertices", f, mesh.face_degree(f)));
  RemeshStats local;
  RemeshStats& s = stats ? *stats : local;
  EditableMesh m = editable(mesh, positions);
  const double hi = 4.0 / 3.0 * L, lo = 4.0 / 5.0 * L;
  for (int round = 0; round < options.iterations; ++round) {
    // Edges a split makes wait for the next pass: splitting them at once can chase a fan
    // of slivers without end (seen on decimated-knight at L = half its mean edge length).
    for (int pass = 0; pass < 10; ++pass) {
      int done = 0;
      for (int e = 0, n = m.num_edges(); e < n; ++e)
        if (!m.edge_deleted[e] && !m.boundary_edge(e) && m.length(e) > hi) {
          split(m, e);
          ++done;
        }
      s.splits += done;
      if (done == 0) break;
    }
    // A speck (a region shrunk far below L) needs many collapses in a row.
    for (int pass = 0; pass < 64; ++pass) {
      int done = 0;
      for (int e = 0; e < m.num_edges(); ++e) {
        if (!interior_edge_with_free_ends(m, e) || m.length(e) >= lo) continue;
        const Vec3 x = 0.5 * (m.p[m.to[2 * e]] + m.p[m.to[2 * e + 1]]);
        if (!collapse_ok(m, 2 * e, x, hi)) continue;
        collapse(m, 2 * e, x);
        ++done;
      }
      s.collapses += done;
      if (done == 0) break;
    }
    for (int e = 0; e < m.num_edges(); ++e)
      if (!m.edge_deleted[e] && !m.boundary_edge(e) && flip_improves(m, e)) {
        flip(m, e);
        ++s.flips;
      }
    if (options.smoothing > 0) smooth(m, options.smoothing);
  }
  return compact(m);
}

}  // namespace kappa
