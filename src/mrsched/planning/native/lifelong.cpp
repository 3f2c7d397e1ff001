// The lifelong planners' distance tables carried from one call's domain to the next (planners._DomainCache).
//
// Every lifelong call has a new set of obstacles (the stationary robots), hence a new domain whose distance
// tables would all be searched again, though from one call to the next only a few cells change. adopt_tables
// repairs the previous domain's table of a goal for the new obstacles when the change is provably local, and
// leaves the goal to the domain's own breadth-first search otherwise; a repaired table is the one that search
// would have made, value for value (tests/planning/test_lifelong_tables.py checks it on random grids).
//
// Why local checks suffice (unit moves, distances to the goal): blocking a set A of cells can only raise the
// distance of a cell whose every shortest step (a neighbour one closer) is in A; the changed cell with the
// smallest old distance is then a neighbour of A, so if every neighbour of A keeps a shortest step outside A,
// nothing but A changes. Freeing a set R of cells can only lower distances through R: the improved cell with
// the smallest new distance is in R or next to it, so once R's own distances are known (relaxed among R from
// their other neighbours), nothing else changes if no neighbour of R is more than one step beyond it.

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <vector>

#include "lowlevel.h"

namespace py = pybind11;

namespace {

// The neighbours of c in dom (its moves without the last one, waiting).
template <class F>
inline void each_neighbour(const NativeDomain& dom, int c, F f) {
    for (int k = dom.off[c]; k < dom.off[c + 1] - 1; ++k) f(dom.mv[k]);
}

// src's table for goal, repaired for dst (dst's obstacles = src's + added - removed) into out; false when the
// change is not provably local (or the goal was not free in src, or is blocked in dst).
bool repair(const NativeDomain& dst, const NativeDomain& src, const std::vector<i64>& table, int goal,
            const std::vector<int>& added, const std::vector<int>& removed, const std::vector<char>& is_added,
            const std::vector<char>& is_removed, std::vector<i64>& out) {
    if (table[goal] != 0 || is_added[goal] || !dst.free[goal]) return false;
    out = table;
    for (int a : added) out[a] = INF;
    for (int a : added) {
        bool ok = true;
        each_neighbour(src, a, [&](int x) {  // a was free in src: its moves there are its neighbours then
            if (!ok || is_added[x] || x == goal || out[x] >= INF) return;
            i64 want = out[x] - 1;
            bool kept = false;
            each_neighbour(dst, x, [&](int y) { kept = kept || out[y] == want; });
            ok = kept;
        });
        if (!ok) return false;
    }
    if (removed.empty()) return true;
    for (int r : removed) {  // first from the neighbours outside R, then relaxed among R
        if (!dst.free[r]) return false;
        i64 best = INF;
        each_neighbour(dst, r, [&](int y) {
            if (!is_removed[y] && out[y] < INF && out[y] + 1 < best) best = out[y] + 1;
        });
        out[r] = best;
    }
    for (size_t round = 0, changed = 1; changed && round <= removed.size(); ++round) {
        changed = 0;
        for (int r : removed)
            each_neighbour(dst, r, [&](int y) {
                if (is_removed[y] && out[y] < INF && out[y] + 1 < out[r]) {
                    out[r] = out[y] + 1;
                    changed = 1;
                }
            });
    }
    for (int r : removed) {
        if (out[r] >= INF) continue;
        bool ok = true;
        each_neighbour(dst, r, [&](int y) { ok = ok && (is_removed[y] || out[y] <= out[r] + 1); });
        if (!ok) return false;
    }
    return true;
}

// For each goal dst has no table of and src has: repair src's table into dst's cache when the change is local.
// Returns (tables adopted, tables left to dst's own search).
std::pair<int, int> adopt_tables(NativeDomain& dst, const NativeDomain& src, const std::vector<int>& goals,
                                 const std::vector<int>& added, const std::vector<int>& removed) {
    if (dst.n != src.n) throw py::value_error("adopt_tables: the domains are of different grids");
    for (int c : added)
        if (c < 0 || c >= dst.n) throw py::value_error("adopt_tables: a cell outside the grid");
    for (int c : removed)
        if (c < 0 || c >= dst.n) throw py::value_error("adopt_tables: a cell outside the grid");
    std::vector<char> is_added(dst.n, 0), is_removed(dst.n, 0);
    for (int c : added) is_added[c] = 1;
    for (int c : removed) is_removed[c] = 1;
    int adopted = 0, left = 0;
    std::vector<i64> out;
    for (int g : goals) {
        if (g < 0 || g >= dst.n || dst.dist.count(g)) continue;
        auto it = src.dist.find(g);
        if (it == src.dist.end()) continue;
        if (repair(dst, src, it->second, g, added, removed, is_added, is_removed, out)) {
            dst.dist.emplace(g, std::move(out));
            out = std::vector<i64>();
            ++adopted;
        } else {
            ++left;
        }
    }
    return {adopted, left};
}

// One distance (the domain's cached table of goal, searched if it has none), without copying the table out.
i64 dist_at(NativeDomain& dom, int goal, int cell) {
    if (cell < 0 || cell >= dom.n) throw py::value_error("dist_at: a cell outside the grid");
    return dom.h(goal)[cell];
}

}  // namespace

void register_lifelong(py::module_& m) {
    m.def("adopt_tables", &adopt_tables, py::arg("dst"), py::arg("src"), py::arg("goals"), py::arg("added"),
          py::arg("removed"),
          "Repair src's distance tables of goals for dst's obstacles (src's + added - removed) where the change "
          "is provably local; (adopted, left to dst's own search)");
    m.def("dist_at", &dist_at, py::arg("dom"), py::arg("goal"), py::arg("cell"),
          "The distance from cell to goal in dom (its cached table, searched once)");
}
