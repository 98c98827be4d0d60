// A square grid of side x side ED nodes `spacing` apart with 8-neighbour edges (the shape of the
// trackers' graphs), for the solver's and the linear solvers' unit tests.
#pragma once
#include <cstdint>

#include "semsuper/tracker/ed_graph.h"

namespace semsuper::test {

inline tracker::EdGraph grid_graph(int side, float spacing) {
  tracker::EdGraph g;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x)
      g.positions.emplace_back(spacing * static_cast<float>(x), spacing * static_cast<float>(y),
                               0.1f + 0.2f * spacing * static_cast<float>(x % 3));
  auto id = [&](int x, int y) { return static_cast<std::uint32_t>(y * side + x); };
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      if (x + 1 < side) g.edges.push_back({id(x, y), id(x + 1, y)});
      if (y + 1 < side) g.edges.push_back({id(x, y), id(x, y + 1)});
      if (x + 1 < side && y + 1 < side) g.edges.push_back({id(x, y), id(x + 1, y + 1)});
      if (x > 0 && y + 1 < side) g.edges.push_back({id(x, y), id(x - 1, y + 1)});
    }
  g.radius.assign(g.size(), spacing);
  return g;
}

}  // namespace semsuper::test
