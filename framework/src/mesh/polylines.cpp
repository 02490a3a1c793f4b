// The straight polylines of a quad net (geometry.h, quad_polylines): the lines of the
// line preconditioner of solver "pcg" (solvers/src/pcg_solver.cpp).
#include <kappa/geometry.h>

#include <algorithm>
#include <deque>

namespace kappa {
namespace {

// Position of w in the ring of v, -1 if not a neighbour.
int ring_index(const Mesh& m, int v, int w) {
  const auto ring = m.vertex_neighbors(v);
  const auto it = std::find(ring.begin(), ring.end(), w);
  return it == ring.end() ? -1 : static_cast<int>(it - ring.begin());
}

// The neighbour straight across v from w, or -1 where v is not a regular vertex of the net.
int opposite(const Mesh& m, int v, int w) {
  const auto faces = m.vertex_faces(v);
  for (int f : faces)
    if (m.face_degree(f) != 4) return -1;
  const auto ring = m.vertex_neighbors(v);
  const int k = ring_index(m, v, w);
  if (k < 0) return -1;
  if (!m.is_boundary_vertex(v) && ring.size() == 4 && faces.size() == 4) return ring[(k + 2) % 4];
  if (m.is_boundary_vertex(v) && ring.size() == 3 && faces.size() == 2) {
    if (k == 0) return ring[2];
    if (k == 2) return ring[0];
  }
  return -1;
}

int edge_between(const Mesh& m, int v, int w) {
  const int k = ring_index(m, v, w);
  return k < 0 ? -1 : Mesh::edge(m.vertex_out_halfedges(v)[k]);
}

}  // namespace

std::array<std::vector<std::vector<int>>, 2> quad_polylines(const Mesh& m) {
  // 1. Every edge in exactly one chain, extended straight through regular vertices.
  const int ne = m.num_edges();
  std::vector<int> chain_of_edge(ne, -1);
  std::vector<std::vector<int>> chains;
  for (int e = 0; e < ne; ++e) {
    if (chain_of_edge[e] >= 0) continue;
    const int id = static_cast<int>(chains.size());
    const int h = m.edge_halfedge(e);
    std::deque<int> chain{m.from(h), m.to(h)};
    chain_of_edge[e] = id;
    for (int direction = 0; direction < 2; ++direction) {
      int prev = direction == 0 ? chain[0] : chain[chain.size() - 1];
      int cur = direction == 0 ? chain[1] : chain[chain.size() - 2];
      std::swap(prev, cur);  // walk outwards: cur is the end, prev its neighbour on the chain
      for (;;) {
        const int next = opposite(m, cur, prev);
        if (next < 0) break;
        const int e2 = edge_between(m, cur, next);
        if (e2 < 0 || chain_of_edge[e2] >= 0) break;
        chain_of_edge[e2] = id;
        if (direction == 0)
          chain.push_front(next);
        else
          chain.push_back(next);
        prev = cur;
        cur = next;
      }
    }
    chains.emplace_back(chain.begin(), chain.end());
  }

  // 2. Two colours: the chains meeting at a vertex differ where the net allows it
  // (breadth first over the graph of chains that share a vertex).
  const int nc = static_cast<int>(chains.size());
  std::vector<std::vector<int>> meets(nc);
  {
    std::vector<std::vector<int>> at(m.num_vertices());
    for (int c = 0; c < nc; ++c)
      for (int v : chains[c]) at[v].push_back(c);
    for (const auto& list : at)
      for (size_t a = 0; a < list.size(); ++a)
        for (size_t b = a + 1; b < list.size(); ++b)
          if (list[a] != list[b]) meets[list[a]].push_back(list[b]), meets[list[b]].push_back(list[a]);
  }
  std::vector<int> colour(nc, -1);
  for (int start = 0; start < nc; ++start) {
    if (colour[start] >= 0) continue;
    colour[start] = 0;
    std::deque<int> queue{start};
    while (!queue.empty()) {
      const int c = queue.front();
      queue.pop_front();
      for (int d : meets[c])
        if (colour[d] < 0) {
          colour[d] = 1 - colour[c];
          queue.push_back(d);
        }
    }
  }

  // 3. Each family's chains disjoint: a chain is cut where it meets a vertex its family
  // already has (odd cycles of chains around irregular vertices, closed loops).
  std::array<std::vector<std::vector<int>>, 2> families;
  std::array<std::vector<char>, 2> taken{std::vector<char>(m.num_vertices(), 0), std::vector<char>(m.num_vertices(), 0)};
  for (int c = 0; c < nc; ++c) {
    const int f = colour[c];
    std::vector<int> piece;
    auto flush = [&] {
      if (piece.size() >= 2) families[f].push_back(piece);
      piece.clear();
    };
    for (int v : chains[c]) {
      if (taken[f][v]) {
        flush();
        continue;
      }
      taken[f][v] = 1;
      piece.push_back(v);
    }
    flush();
  }
  return families;
}

}  // namespace kappa
