// Repair of polygon soups (kappa/mesh_repair.h). Each step works on the soup the
// previous one left, in the order of the header's list.
#include <kappa/mesh_repair.h>

#include "mesh_validate.h"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <map>
#include <numeric>
#include <queue>
#include <span>

namespace kappa {

bool RepairReport::changed() const {
  return dropped_degenerate + dropped_zero_area + dropped_duplicate + dropped_nonmanifold + flipped +
             split_vertices > 0;
}

std::string RepairReport::summary() const {
  if (!changed()) return "nothing to repair";
  std::vector<std::string> parts;
  const auto faces = [](int n, const char* what) { return fmt::format("{} {} face{}", n, what, n == 1 ? "" : "s"); };
  std::vector<std::string> dropped;
  if (dropped_degenerate) dropped.push_back(faces(dropped_degenerate, "degenerate"));
  if (dropped_zero_area) dropped.push_back(faces(dropped_zero_area, "zero-area"));
  if (dropped_duplicate) dropped.push_back(faces(dropped_duplicate, "duplicate"));
  if (dropped_nonmanifold) dropped.push_back(faces(dropped_nonmanifold, "non-manifold"));
  if (!dropped.empty()) {
    std::string s = "dropped ";
    for (size_t i = 0; i < dropped.size(); ++i) s += (i ? ", " : "") + dropped[i];
    parts.push_back(s);
  }
  if (flipped) parts.push_back(fmt::format("reversed {} face{} for a consistent orientation", flipped, flipped == 1 ? "" : "s"));
  if (split_vertices)
    parts.push_back(fmt::format("split {} non-manifold vertex{} (+{} vertices)", split_vertices,
                                split_vertices == 1 ? "" : "es", origin.size()));
  std::string s;
  for (size_t i = 0; i < parts.size(); ++i) s += (i ? "; " : "") + parts[i];
  return s;
}

namespace {

using Face = std::vector<int>;

std::vector<Face> faces_of(const PolygonSoup& soup) {
  std::vector<Face> faces(soup.num_faces());
  for (int f = 0; f < soup.num_faces(); ++f)
    faces[f].assign(soup.face_vertices.begin() + soup.face_offsets[f],
                    soup.face_vertices.begin() + soup.face_offsets[f + 1]);
  return faces;
}

PolygonSoup soup_of(std::vector<Vec3> points, const std::vector<Face>& faces) {
  PolygonSoup s;
  s.points = std::move(points);
  for (const Face& f : faces) s.add_face(f);
  return s;
}

// Keeps the faces for which keep(face) is true; counts the others.
template <class Keep>
void filter(std::vector<Face>& faces, int& dropped, Keep keep) {
  const size_t before = faces.size();
  faces.erase(std::remove_if(faces.begin(), faces.end(), [&](const Face& f) { return !keep(f); }), faces.end());
  dropped += static_cast<int>(before - faces.size());
}

// One face's use of an undirected edge; sorted by (lo, hi, face), the faces of each edge
// are a run in face order.
struct EdgeUse {
  int lo, hi, face;
  auto operator<=>(const EdgeUse&) const = default;
};

std::vector<EdgeUse> edge_uses(const std::vector<Face>& faces) {
  std::vector<EdgeUse> uses;
  for (int f = 0; f < static_cast<int>(faces.size()); ++f)
    for (size_t i = 0; i < faces[f].size(); ++i) {
      const int u = faces[f][i], v = faces[f][(i + 1) % faces[f].size()];
      uses.push_back({std::min(u, v), std::max(u, v), f});
    }
  std::sort(uses.begin(), uses.end());
  return uses;
}

// The run of `uses` on edge {u, v}.
std::span<const EdgeUse> faces_at(const std::vector<EdgeUse>& uses, int u, int v) {
  const EdgeUse lo{std::min(u, v), std::max(u, v), std::numeric_limits<int>::min()};
  const EdgeUse hi{lo.lo, lo.hi, std::numeric_limits<int>::max()};
  const auto b = std::lower_bound(uses.begin(), uses.end(), lo), e = std::upper_bound(b, uses.end(), hi);
  return {uses.data() + (b - uses.begin()), static_cast<size_t>(e - b)};
}

bool runs(const Face& f, int u, int v) {  // f traverses u -> v
  for (size_t i = 0; i < f.size(); ++i)
    if (f[i] == u && f[(i + 1) % f.size()] == v) return true;
  return false;
}

// Breadth-first over faces sharing manifold edges: each face reversed where it runs
// an edge the same way as the neighbour it was reached from. A part where that
// contradicts itself (not orientable) is left as it was.
int orient(std::vector<Face>& faces) {
  const auto uses = edge_uses(faces);
  const int nf = static_cast<int>(faces.size());
  std::vector<int> part(nf, -1);
  std::vector<char> flip(nf, 0);
  int flipped = 0;
  for (int seed = 0; seed < nf; ++seed) {
    if (part[seed] >= 0) continue;
    std::vector<int> members{seed};
    part[seed] = seed;
    bool orientable = true;
    std::queue<int> q;
    q.push(seed);
    while (!q.empty()) {
      const int f = q.front();
      q.pop();
      const Face& a = faces[f];
      for (size_t i = 0; i < a.size(); ++i) {
        int u = a[i], v = a[(i + 1) % a.size()];
        if (flip[f]) std::swap(u, v);  // f's direction after its reversal
        const auto around = faces_at(uses, u, v);
        if (around.size() != 2) continue;
        const int g = around[0].face == f ? around[1].face : around[0].face;
        const bool same = runs(faces[g], u, v);  // g, as stored, runs u -> v too
        const char want = same ? 1 : 0;
        if (part[g] < 0) {
          part[g] = seed;
          flip[g] = want;
          members.push_back(g);
          q.push(g);
        } else if (flip[g] != want) {
          orientable = false;
        }
      }
    }
    for (int f : members) {
      if (!orientable) flip[f] = 0;
      if (flip[f]) {
        std::reverse(faces[f].begin(), faces[f].end());
        ++flipped;
      }
    }
  }
  return flipped;
}

// Splits each vertex whose corners form several fans (faces that meet only at the
// vertex) into one vertex per fan; the first fan keeps the vertex.
void split_fans(std::vector<Vec3>& points, std::vector<Face>& faces, RepairReport& r) {
  const int nv = static_cast<int>(points.size());
  struct Corner {
    int face;
    size_t slot;
  };
  std::vector<std::vector<Corner>> corners(nv);
  for (int f = 0; f < static_cast<int>(faces.size()); ++f)
    for (size_t i = 0; i < faces[f].size(); ++i) corners[faces[f][i]].push_back({f, i});
  for (int v = 0; v < nv; ++v) {
    auto& c = corners[v];
    if (c.size() < 2) continue;
    // Corners are in one fan when their faces share an edge at v.
    std::vector<int> parent(c.size());
    std::iota(parent.begin(), parent.end(), 0);
    const auto find = [&](int i) {
      while (parent[i] != i) i = parent[i] = parent[parent[i]];
      return i;
    };
    std::map<int, int> first_at;  // neighbour vertex -> the first corner seen next to it
    for (size_t k = 0; k < c.size(); ++k) {
      const Face& f = faces[c[k].face];
      const size_t n = f.size();
      for (int w : {f[(c[k].slot + 1) % n], f[(c[k].slot + n - 1) % n]}) {
        auto [it, fresh] = first_at.emplace(w, static_cast<int>(k));
        if (!fresh) parent[find(static_cast<int>(k))] = find(it->second);
      }
    }
    std::map<int, int> vertex_of_root;
    vertex_of_root[find(0)] = v;
    bool split = false;
    for (size_t k = 0; k < c.size(); ++k) {
      const int root = find(static_cast<int>(k));
      auto it = vertex_of_root.find(root);
      if (it == vertex_of_root.end()) {
        it = vertex_of_root.emplace(root, static_cast<int>(points.size())).first;
        points.push_back(points[v]);
        r.origin.push_back(v);
        split = true;
      }
      faces[c[k].face][c[k].slot] = it->second;
    }
    if (split) ++r.split_vertices;
  }
}

}  // namespace

PolygonSoup repair_polygon_soup(PolygonSoup soup, RepairReport* report) {
  RepairReport local;
  RepairReport& r = report ? *report : local;
  r = RepairReport{};
  std::vector<Face> faces = faces_of(soup);
  const int nv = static_cast<int>(soup.points.size());
  // Indices out of range stay for Mesh::build to report.
  const auto in_range = [nv](const Face& f) {
    return std::all_of(f.begin(), f.end(), [nv](int v) { return v >= 0 && v < nv; });
  };
  for (Face& f : faces) {  // a vertex repeated in a row ("a b b c") is one corner
    if (!in_range(f)) continue;
    f.erase(std::unique(f.begin(), f.end()), f.end());
    while (f.size() > 1 && f.front() == f.back()) f.pop_back();
  }
  filter(faces, r.dropped_degenerate, [&](const Face& f) {
    if (!in_range(f)) return true;
    Face s = f;
    std::sort(s.begin(), s.end());
    return s.size() >= 3 && std::adjacent_find(s.begin(), s.end()) == s.end();
  });
  if (!faces.empty()) {
    const double threshold = detail::zero_area_threshold(soup);  // as validate_polygon_soup
    filter(faces, r.dropped_zero_area, [&](const Face& f) {
      if (!in_range(f)) return true;
      return 0.5 * detail::newell_vector(soup.points.data(), f.data(), static_cast<int>(f.size())).norm() > threshold;
    });
  }
  {
    std::map<Face, int> seen;
    filter(faces, r.dropped_duplicate, [&](const Face& f) {
      Face s = f;
      std::sort(s.begin(), s.end());
      return seen.emplace(std::move(s), 0).second;
    });
  }
  {
    const auto uses = edge_uses(faces);
    std::vector<char> drop(faces.size(), 0);
    for (size_t i = 0; i < uses.size();) {
      size_t j = i + 1;
      while (j < uses.size() && uses[j].lo == uses[i].lo && uses[j].hi == uses[i].hi) ++j;
      for (size_t k = i + 2; k < j; ++k) drop[uses[k].face] = 1;
      i = j;
    }
    std::vector<Face> kept;
    kept.reserve(faces.size());
    for (size_t f = 0; f < faces.size(); ++f)
      if (!drop[f]) kept.push_back(std::move(faces[f]));
    r.dropped_nonmanifold = static_cast<int>(faces.size() - kept.size());
    faces.swap(kept);
  }
  r.flipped = orient(faces);
  split_fans(soup.points, faces, r);
  return soup_of(std::move(soup.points), faces);
}

}  // namespace kappa
