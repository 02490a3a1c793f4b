#pragma once
// Repair of the defects scans and exported meshes commonly have, for inputs that
// Mesh::build would refuse (opt-in: `kappa optimize --repair`, a recipe's
// "mesh": {"file": ..., "repair": true}; docs/formats.md, "Repairing an input").
#include <kappa/export.h>
#include <kappa/mesh.h>

#include <string>
#include <vector>

namespace kappa {

struct KAPPA_API RepairReport {
  int dropped_degenerate = 0;   // faces of fewer than 3 distinct vertices
  int dropped_zero_area = 0;    // faces of zero area (Mesh::build's criterion)
  int dropped_duplicate = 0;    // faces with the vertex set of an earlier face
  int dropped_nonmanifold = 0;  // faces beyond the first two at an edge
  int flipped = 0;              // faces reversed for a consistent orientation
  int split_vertices = 0;       // non-manifold vertices, split into one vertex per fan
  // For each vertex appended by a split (numbered from the input's vertex count on), the
  // input vertex it copies.
  std::vector<int> origin;

  bool changed() const;
  // One line, e.g. "dropped 111 zero-area faces; split 3 non-manifold vertices (+4
  // vertices)"; "nothing to repair" if unchanged.
  std::string summary() const;
};

// Drops degenerate, zero-area and duplicate faces and the faces that make an edge
// non-manifold, orients each connected part consistently where it is orientable, and
// splits vertices whose faces form several fans. The input's vertices keep their
// numbers (vertices left without faces stay, isolated); split vertices are appended.
// Does not fix what it cannot (non-finite coordinates, indices out of range,
// non-orientable parts): Mesh::build still reports those.
KAPPA_API PolygonSoup repair_polygon_soup(PolygonSoup soup, RepairReport* report = nullptr);

}  // namespace kappa
