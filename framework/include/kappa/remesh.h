#pragma once
// Isotropic remeshing of a triangle mesh (the scheme of Botsch and Kobbelt, "A remeshing
// approach to multiresolution modeling", 2004): split edges longer than 4/3 L, collapse
// edges shorter than 4/5 L, flip edges towards valence 6 (4 on the boundary), move
// vertices tangentially towards the centroid of their neighbours; repeated a few times.
// The result is a new Mesh: the connectivity and the vertex count change, so nothing of
// the input's numbering survives. Opt-in only (the recipe key "remesh", docs/recipes.md).
#include <kappa/export.h>
#include <kappa/mesh.h>

#include <vector>

namespace kappa {

struct KAPPA_API RemeshOptions {
  double target_edge_length = 0;  // L, in the units of the positions; must be > 0
  int iterations = 5;             // rounds of split, collapse, flip, smooth
  double smoothing = 0.5;         // fraction of the tangential move towards the centroid (0: none)
};

struct KAPPA_API RemeshStats {
  int splits = 0, collapses = 0, flips = 0;
};

// Remeshes `mesh` at `positions` (one per vertex of `mesh`). Boundary vertices and
// boundary edges stay exactly as they are: never split, flipped, moved, collapsed, or
// collapsed onto. A collapse keeps the link condition (the two end points share exactly
// the two opposite vertices) and is refused when it would turn a face by more than 90
// degrees or create an edge longer than 4/3 L; a flip is refused when it would turn
// either new face against the old ones. Isolated vertices are dropped. Throws InputError
// for a mesh with a face that is not a triangle or for L <= 0.
KAPPA_API Mesh remesh_isotropic(const Mesh& mesh, const std::vector<Vec3>& positions, const RemeshOptions& options,
                                RemeshStats* stats = nullptr);

}  // namespace kappa
