// Validation of a polygon soup before Mesh::build builds connectivity. Every message
// names the element at fault so that a user can find it in the file.
#include "mesh_validate.h"

#include <kappa/error.h>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace kappa::detail {

double zero_area_threshold(const PolygonSoup& soup) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec3& p : soup.points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return soup.points.empty() ? 0.0 : 1e-14 * (hi - lo).squaredNorm();
}

Vec3 newell_vector(const Vec3* points, const int* idx, int n) {
  Vec3 sum = Vec3::Zero();
  if (n < 3) return sum;
  const Vec3& origin = points[idx[0]];
  // Fan from the first corner: sum over i of (p_i - p_0) x (p_{i+1} - p_0), which
  // equals Newell's sum_i p_i x p_{i+1} exactly in exact arithmetic.
  for (int i = 1; i + 1 < n; ++i)
    sum += (points[idx[i]] - origin).cross(points[idx[i + 1]] - origin);
  return sum;
}

namespace {

[[noreturn]] void fail(const std::string& source, const std::string& problem) {
  throw InputError(source + ": " + problem);
}

std::string list_faces(const std::vector<int>& faces) {
  std::string s;
  const size_t shown = std::min<size_t>(faces.size(), 8);
  for (size_t i = 0; i < shown; ++i) s += (i ? ", " : "") + std::to_string(faces[i]);
  if (shown < faces.size()) s += ", ...";
  return s;
}

// One side of an edge as seen by one face.
struct EdgeUse {
  int lo, hi;     // the edge's vertices, lo < hi
  int face;
  bool forward;   // the face runs lo -> hi
};

void check_edges(const PolygonSoup& soup, const std::string& source) {
  std::vector<EdgeUse> uses;
  uses.reserve(soup.face_vertices.size());
  for (int f = 0; f < soup.num_faces(); ++f) {
    const int b = soup.face_offsets[f], n = soup.face_offsets[f + 1] - b;
    for (int i = 0; i < n; ++i) {
      const int u = soup.face_vertices[b + i], v = soup.face_vertices[b + (i + 1) % n];
      uses.push_back({std::min(u, v), std::max(u, v), f, u < v});
    }
  }
  std::sort(uses.begin(), uses.end(), [](const EdgeUse& a, const EdgeUse& b) {
    return std::tie(a.lo, a.hi, a.face) < std::tie(b.lo, b.hi, b.face);
  });
  // Report the offending edge whose first face comes first in the input.
  size_t worst_nonmanifold = uses.size(), worst_orientation = uses.size();
  int nonmanifold_face = std::numeric_limits<int>::max();
  int orientation_face = std::numeric_limits<int>::max();
  for (size_t i = 0; i < uses.size();) {
    size_t j = i + 1;
    while (j < uses.size() && uses[j].lo == uses[i].lo && uses[j].hi == uses[i].hi) ++j;
    if (j - i > 2 && uses[i].face < nonmanifold_face) {
      nonmanifold_face = uses[i].face;
      worst_nonmanifold = i;
    } else if (j - i == 2 && uses[i].forward == uses[i + 1].forward &&
               uses[i].face < orientation_face) {
      orientation_face = uses[i].face;
      worst_orientation = i;
    }
    i = j;
  }
  if (worst_nonmanifold < uses.size()) {
    const EdgeUse& e = uses[worst_nonmanifold];
    std::vector<int> faces;
    for (size_t k = worst_nonmanifold; k < uses.size() && uses[k].lo == e.lo && uses[k].hi == e.hi; ++k)
      faces.push_back(uses[k].face);
    fail(source, fmt::format("non-manifold edge between vertices {} and {}: it is shared by {} "
                             "faces ({}), but an edge may border at most two faces",
                             e.lo, e.hi, faces.size(), list_faces(faces)));
  }
  if (worst_orientation < uses.size()) {
    const EdgeUse& a = uses[worst_orientation];
    const EdgeUse& b = uses[worst_orientation + 1];
    const int from = a.forward ? a.lo : a.hi, to = a.forward ? a.hi : a.lo;
    fail(source, fmt::format("inconsistent orientation: faces {} and {} both run along the "
                             "edge from vertex {} to vertex {} in the same direction "
                             "(neighbouring faces must traverse a shared edge oppositely)",
                             a.face, b.face, from, to));
  }
}

// A corner of a face at vertex v: the face runs prev -> v -> next.
struct Corner {
  int prev, next, face;
};

void check_vertex_fans(const PolygonSoup& soup, const std::string& source) {
  const int nv = static_cast<int>(soup.points.size());
  std::vector<int> offsets(nv + 1, 0);
  for (int v : soup.face_vertices) ++offsets[v + 1];
  for (int v = 0; v < nv; ++v) offsets[v + 1] += offsets[v];
  std::vector<Corner> corners(soup.face_vertices.size());
  {
    std::vector<int> fill(offsets.begin(), offsets.end() - 1);
    for (int f = 0; f < soup.num_faces(); ++f) {
      const int b = soup.face_offsets[f], n = soup.face_offsets[f + 1] - b;
      for (int i = 0; i < n; ++i) {
        const int v = soup.face_vertices[b + i];
        corners[fill[v]++] = {soup.face_vertices[b + (i + n - 1) % n],
                              soup.face_vertices[b + (i + 1) % n], f};
      }
    }
  }
  std::vector<int> succ, has_pred;
  std::vector<char> visited;
  for (int v = 0; v < nv; ++v) {
    const int k = offsets[v + 1] - offsets[v];
    if (k <= 1) continue;
    Corner* c = corners.data() + offsets[v];
    std::sort(c, c + k, [](const Corner& a, const Corner& b) { return a.prev < b.prev; });
    // With manifold, consistently oriented edges, the face across edge v -> next is
    // the unique corner whose prev is that vertex: the fan's next face.
    succ.assign(k, -1);
    has_pred.assign(k, 0);
    for (int i = 0; i < k; ++i) {
      auto it = std::lower_bound(c, c + k, c[i].next,
                                 [](const Corner& a, int p) { return a.prev < p; });
      if (it != c + k && it->prev == c[i].next) {
        succ[i] = static_cast<int>(it - c);
        has_pred[succ[i]] = 1;
      }
    }
    visited.assign(k, 0);
    std::vector<int> fan_face;  // one face of each fan
    auto walk = [&](int start) {
      fan_face.push_back(c[start].face);
      for (int i = start; i >= 0 && !visited[i]; i = succ[i]) visited[i] = 1;
    };
    for (int i = 0; i < k; ++i)
      if (!has_pred[i]) walk(i);  // open fans (v on the boundary)
    for (int i = 0; i < k; ++i)
      if (!visited[i]) walk(i);   // closed fans
    if (fan_face.size() > 1) {
      std::sort(fan_face.begin(), fan_face.end());
      fail(source, fmt::format("non-manifold vertex {}: its {} faces form {} separate fans "
                               "(e.g. faces {} and {} meet only at this vertex)",
                               v, k, fan_face.size(), fan_face[0], fan_face[1]));
    }
  }
}

}  // namespace

void validate_polygon_soup(const PolygonSoup& soup, const std::string& source) {
  const int nv = static_cast<int>(soup.points.size());
  const int nf = soup.num_faces();
  if (soup.face_offsets.empty() || soup.face_offsets.front() != 0 ||
      soup.face_offsets.back() != static_cast<int>(soup.face_vertices.size()))
    fail(source, "malformed polygon soup: face offsets do not span the face vertex list");
  for (int f = 0; f < nf; ++f)
    if (soup.face_offsets[f + 1] < soup.face_offsets[f])
      fail(source, fmt::format("malformed polygon soup: face {} has a negative size", f));

  for (int v = 0; v < nv; ++v) {
    const Vec3& p = soup.points[v];
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()))
      fail(source, fmt::format("vertex {} has a non-finite coordinate ({}, {}, {})", v, p.x(),
                               p.y(), p.z()));
  }
  for (int f = 0; f < nf; ++f)
    for (int i = soup.face_offsets[f]; i < soup.face_offsets[f + 1]; ++i) {
      const int v = soup.face_vertices[i];
      if (v < 0 || v >= nv)
        fail(source, fmt::format("face {} refers to vertex {}, but there are {} vertices "
                                 "(indices are 0-based)", f, v, nv));
    }
  for (int f = 0; f < nf; ++f) {
    const int n = soup.face_offsets[f + 1] - soup.face_offsets[f];
    if (n < 3)
      fail(source, fmt::format("face {} has {} vertices; a face needs at least 3", f, n));
  }
  for (int f = 0; f < nf; ++f) {
    const int* b = soup.face_vertices.data() + soup.face_offsets[f];
    const int n = soup.face_offsets[f + 1] - soup.face_offsets[f];
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j)
        if (b[i] == b[j])
          fail(source, fmt::format("face {} lists vertex {} more than once", f, b[i]));
  }
  check_edges(soup, source);
  check_vertex_fans(soup, source);

  if (nf > 0) {
    const double threshold = zero_area_threshold(soup);
    for (int f = 0; f < nf; ++f) {
      const int b = soup.face_offsets[f];
      const double area = 0.5 * newell_vector(soup.points.data(), soup.face_vertices.data() + b,
                                              soup.face_offsets[f + 1] - b).norm();
      if (area <= threshold)
        fail(source, fmt::format("face {} has zero area ({:.3g}, at most 1e-14 x bounding-box "
                                 "diagonal^2 = {:.3g})", f, area, threshold));
    }
  }
}

}  // namespace kappa::detail
