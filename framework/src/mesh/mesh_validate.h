#pragma once
// Private to libkappa: the checks Mesh::build runs on a polygon soup before it builds
// any connectivity (kept apart from mesh.cpp so that file is the only CGAL user).
#include <kappa/mesh.h>

#include <string>

namespace kappa::detail {

// Throws InputError "<source>: <problem>" for the first defect found, checking in this
// order (each check over all elements before the next): non-finite coordinates, index
// out of range, faces of fewer than 3 vertices, a vertex repeated within a face,
// non-manifold edges (more than two faces), inconsistent orientation (an interior edge
// traversed in the same direction by both faces), non-manifold vertices (more than
// one fan of faces), zero-area faces (|Newell vector| / 2 <= 1e-14 * bbox_diagonal^2).
void validate_polygon_soup(const PolygonSoup& soup, const std::string& source);

// The area at or below which a face of `soup` counts as zero-area: 1e-14 x the squared
// diagonal of the bounding box of its points (validate_polygon_soup, repair_polygon_soup).
double zero_area_threshold(const PolygonSoup& soup);

// Newell's vector (twice the vector area) of the polygon p[idx[0]], p[idx[1]], ...;
// computed relative to the first corner for accuracy far from the origin.
Vec3 newell_vector(const Vec3* points, const int* idx, int n);

}  // namespace kappa::detail
