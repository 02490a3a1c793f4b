// Mesh::build: validation, then connectivity from CGAL::Surface_mesh flattened into
// plain arrays. This is the only translation unit that includes CGAL.
#include <kappa/error.h>
#include <kappa/mesh.h>

#include "mesh_validate.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <fmt/format.h>

#include <algorithm>

namespace kappa {

void PolygonSoup::add_face(std::initializer_list<int> vertices) {
  add_face(std::span<const int>(vertices.begin(), vertices.size()));
}

void PolygonSoup::add_face(std::span<const int> vertices) {
  face_vertices.insert(face_vertices.end(), vertices.begin(), vertices.end());
  face_offsets.push_back(static_cast<int>(face_vertices.size()));
}

PolygonSoup Mesh::soup() const {
  PolygonSoup s;
  s.points = points_;
  s.face_offsets = face_offsets_;
  s.face_vertices = face_vertices_;
  return s;
}

// Fills the private arrays of Mesh from a validated soup.
struct MeshBuilder {
  using Point = CGAL::Exact_predicates_inexact_constructions_kernel::Point_3;
  using SurfaceMesh = CGAL::Surface_mesh<Point>;
  using VI = SurfaceMesh::Vertex_index;
  using HI = SurfaceMesh::Halfedge_index;
  using FI = SurfaceMesh::Face_index;

  static void build(Mesh& m, PolygonSoup& soup, const std::string& source,
                    std::vector<std::string>* warnings) {
    const int nv = static_cast<int>(soup.points.size());
    const int nf = soup.num_faces();

    SurfaceMesh sm;
    sm.reserve(nv, soup.face_vertices.size(), nf);
    for (const Vec3& p : soup.points) sm.add_vertex(Point(p.x(), p.y(), p.z()));
    std::vector<VI> corner;
    for (int f = 0; f < nf; ++f) {
      corner.clear();
      for (int i = soup.face_offsets[f]; i < soup.face_offsets[f + 1]; ++i)
        corner.push_back(VI(soup.face_vertices[i]));
      const FI fi = sm.add_face(corner);
      // The soup passed validation, so this only fails on a defect of ours.
      if (fi == SurfaceMesh::null_face() || static_cast<int>(fi) != f)
        throw InputError(fmt::format("{}: internal error: face {} could not be added to the "
                                     "halfedge structure", source, f));
    }

    const int nh = static_cast<int>(sm.number_of_halfedges());
    m.to_.resize(nh);
    m.next_.resize(nh);
    m.prev_.resize(nh);
    m.face_.resize(nh);
    for (int h = 0; h < nh; ++h) {
      const HI hi(h);
      m.to_[h] = static_cast<int>(sm.target(hi));
      m.next_[h] = static_cast<int>(sm.next(hi));
      m.prev_[h] = static_cast<int>(sm.prev(hi));
      m.face_[h] = sm.is_border(hi) ? -1 : static_cast<int>(sm.face(hi));
      if (static_cast<int>(sm.opposite(hi)) != (h ^ 1))
        throw InputError(source + ": internal error: halfedge pairs are not (h, h^1)");
    }

    m.points_ = std::move(soup.points);
    m.face_offsets_ = std::move(soup.face_offsets);
    m.face_vertices_ = std::move(soup.face_vertices);

    // Face halfedges, degrees.
    m.face_halfedge_.assign(nf, -1);
    m.min_degree_ = nf ? std::numeric_limits<int>::max() : 0;
    m.max_degree_ = 0;
    for (int f = 0; f < nf; ++f) {
      const int v0 = m.face_vertices_[m.face_offsets_[f]];
      const int v1 = m.face_vertices_[m.face_offsets_[f] + 1];
      const int h = static_cast<int>(sm.halfedge(VI(v0), VI(v1)));
      if (h < 0 || m.face_[h] != f)
        throw InputError(fmt::format("{}: internal error: face {} lost its first edge", source, f));
      m.face_halfedge_[f] = h;
      m.min_degree_ = std::min(m.min_degree_, m.face_degree(f));
      m.max_degree_ = std::max(m.max_degree_, m.face_degree(f));
    }

    // One-rings in rotational order: h -> twin(prev(h)) turns around from(h) with
    // face(h) between h and its successor. A boundary vertex starts right after its
    // outgoing boundary halfedge and ends with it, so the ring runs from one boundary
    // neighbour to the other and the faces are face(h) of all but the last.
    m.ring_offsets_.assign(nv + 1, 0);
    m.vertex_face_offsets_.assign(nv + 1, 0);
    m.vertex_flags_.assign(nv, 0);
    m.ring_vertices_.clear();
    m.ring_halfedges_.clear();
    m.vertex_face_list_.clear();
    m.ring_vertices_.reserve(nh);
    m.ring_halfedges_.reserve(nh);
    m.vertex_face_list_.reserve(m.face_vertices_.size());
    // The smallest outgoing halfedge of each vertex, and its boundary one if any.
    std::vector<int> first_out(nv, -1), boundary_out(nv, -1);
    for (int h = nh - 1; h >= 0; --h) {
      const int v = m.to_[h ^ 1];
      first_out[v] = h;
      if (m.face_[h] < 0) boundary_out[v] = h;
    }
    m.num_interior_ = 0;
    for (int v = 0; v < nv; ++v) {
      if (first_out[v] < 0) {
        m.vertex_flags_[v] = Mesh::kIsolated;
      } else {
        int start = first_out[v];
        if (boundary_out[v] >= 0) {
          m.vertex_flags_[v] = Mesh::kBoundary;
          start = m.prev_[boundary_out[v]] ^ 1;
        } else {
          ++m.num_interior_;
        }
        int h = start;
        do {
          m.ring_halfedges_.push_back(h);
          m.ring_vertices_.push_back(m.to_[h]);
          if (m.face_[h] >= 0) m.vertex_face_list_.push_back(m.face_[h]);
          h = m.prev_[h] ^ 1;
        } while (h != start);
      }
      m.ring_offsets_[v + 1] = static_cast<int>(m.ring_vertices_.size());
      m.vertex_face_offsets_[v + 1] = static_cast<int>(m.vertex_face_list_.size());
    }

    // Boundary loops: vertex sequences along boundary halfedges, ordered by their
    // smallest boundary halfedge.
    m.boundary_loops_.clear();
    std::vector<char> seen(nh, 0);
    for (int h0 = 0; h0 < nh; ++h0) {
      if (m.face_[h0] >= 0 || seen[h0]) continue;
      std::vector<int> loop;
      for (int h = h0; !seen[h]; h = m.next_[h]) {
        seen[h] = 1;
        loop.push_back(m.to_[h ^ 1]);
      }
      m.boundary_loops_.push_back(std::move(loop));
    }

    int isolated = 0, first_isolated = -1;
    for (int v = 0; v < nv; ++v)
      if (m.vertex_flags_[v] & Mesh::kIsolated) {
        if (isolated++ == 0) first_isolated = v;
      }
    if (isolated > 0 && warnings) {
      if (isolated == 1)
        warnings->push_back(fmt::format("{}: 1 vertex is referenced by no face ({}); it is kept "
                                        "in place and not optimised", source, first_isolated));
      else
        warnings->push_back(fmt::format("{}: {} vertices are referenced by no face (first: {}); "
                                        "they are kept in place and not optimised",
                                        source, isolated, first_isolated));
    }
  }
};

Mesh Mesh::build(PolygonSoup soup, const std::string& source, std::vector<std::string>* warnings) {
  detail::validate_polygon_soup(soup, source);
  Mesh m;
  MeshBuilder::build(m, soup, source, warnings);
  return m;
}

}  // namespace kappa
