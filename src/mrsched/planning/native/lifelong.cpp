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

// ---- prioritized planning against a growing reservation table (planners.prioritized_fallback) ----------------
// The table of repair.Reservations: vertex keys t*n+c of every step but a path's last, the reverse of every move
// (no swap), per cell the time from which a path rests there, per cell the latest non-resting time, and the
// latest time of any vertex or edge reservation. Kept across the searches of one call, never copied per search.
struct Reserved {
    i64 n;
    FlatMap vertex, edge, hold;
    std::vector<i64> cell_latest;
    i64 latest = 0;
    explicit Reserved(i64 cells) : n(cells), cell_latest(static_cast<size_t>(cells), -1) {}

    void add(const std::vector<int>& p) {  // Reservations.add
        i64 last = static_cast<i64>(p.size()) - 1;
        i64& h = hold.get_or_insert(p[last], INF);
        if (last < h) h = last;
        if (last == 0) return;
        for (i64 t = 0; t < last; ++t) {
            vertex.set(t * n + p[t], 1);
            if (t > cell_latest[p[t]]) cell_latest[p[t]] = t;
        }
        for (i64 t = 1; t <= last; ++t)
            if (p[t] != p[t - 1]) edge.set((t * n + p[t]) * n + p[t - 1], 1);
        i64 top = p[last] != p[last - 1] ? last : last - 1;
        if (top > latest) latest = top;
    }
};

static void check_cells(const std::vector<int>& cells, i64 n, const char* what) {
    for (int c : cells)
        if (c < 0 || c >= n) throw py::value_error(std::string("a cell outside the grid in ") + what);
}
static void check_path(const std::vector<int>& p, i64 n, const char* what) {
    if (p.empty()) throw py::value_error(std::string("an empty ") + what);
    check_cells(p, n, what);
}

// prioritized_fallback's passes: the kept paths reserved first, then the todo robots (in the order given) planned
// one at a time by space-time A* against the reservations, each avoiding for all time the starts of the todo
// robots other than itself (with protect_waiting; then passes repeat while some robot gets routed). The same
// sets, times and A* as the Python loop, so the same paths. Returns (the todo robots' paths, empty for one left
// waiting; the indices of the routed ones in the order they were routed; low-level expansions; searches).
py::tuple prioritized(NativeDomain& dom, const std::vector<std::vector<int>>& keep, const std::vector<int>& starts,
                      const std::vector<int>& goals, bool protect_waiting, i64 max_expansions, double deadline_s) {
    const i64 n = dom.n;
    if (starts.size() != goals.size()) throw py::value_error("prioritized: starts and goals differ in length");
    for (auto& p : keep) check_path(p, n, "kept path");
    check_cells(starts, n, "the starts");
    check_cells(goals, n, "the goals");
    Deadline deadline(deadline_s);
    Reserved table(n);
    for (auto& p : keep) table.add(p);
    const size_t k = starts.size();
    std::vector<std::vector<int>> out(k);
    std::vector<char> todo(k, 1);
    size_t left = k;
    i64 expanded = 0, searches = 0;
    std::vector<int> routed;  // the order the robots got their paths in
    FlatMap blocked;
    bool progress = true;
    while (left && progress) {
        progress = false;
        for (size_t r = 0; r < k; ++r) {
            if (!todo[r]) continue;
            if (deadline.expired()) continue;  // as the Python loop: no search once the deadline has passed
            blocked.reset();
            i64 top = 0;
            table.hold.for_each([&](i64 c, i64 t) {
                blocked.set(c, t);
                if (t > top) top = t;
            });
            if (protect_waiting)
                for (size_t o = 0; o < k; ++o)
                    if (todo[o] && o != r) blocked.set(starts[o], 0);
            int g = goals[r];
            i64 gmin = blocked.contains(g) ? INF : table.cell_latest[g] + 1;
            i64 ts = std::max(table.latest, top) + 1;
            Space sp(dom, starts[r], g, table.vertex, table.edge, blocked, gmin, ts);
            LLResult res = astar_space(sp, nullptr, max_expansions, deadline.remaining());
            expanded += res.expanded;
            ++searches;
            if (res.status == SOLVED) {
                table.add(res.path);
                out[r] = std::move(res.path);
                routed.push_back(static_cast<int>(r));
                todo[r] = 0;
                --left;
                progress = protect_waiting;
            }
        }
    }
    py::list paths;
    for (auto& p : out) paths.append(py::cast(p));
    return py::make_tuple(paths, routed, expanded, searches);
}

// ConflictBasedPlanner._intact's test of one path: inside the grid, through free cells, one 4-neighbour step (or
// a wait) at a time.
static bool intact(const std::vector<int>& p, i64 n, i64 width, const std::string& free) {
    for (int c : p)
        if (c < 0 || c >= n || !free[static_cast<size_t>(c)]) return false;
    for (size_t t = 1; t < p.size(); ++t) {
        i64 d = p[t] - p[t - 1];
        bool side = (d == 1 || d == -1) && p[t] / width == p[t - 1] / width;
        if (!(d == 0 || side || d == width || d == -width)) return false;
    }
    return true;
}

// ConflictBasedPlanner._valid_current's loop: which candidate paths (in robot order; each starts at its robot's
// cell and ends at its goal) to keep. A path that is not intact (_intact: free cells of `free`, one step at a time)
// is dropped first. A path is kept unless it enters a cell where a robot outside the kept set stands (`others`:
// the starts of the robots that were never candidates, and of the candidates dropped so far) or conflicts with a
// path kept before it (_Kept.conflicts); repeated until nothing more is dropped. Returns the kept indices.
std::vector<int> keep_valid(i64 n, i64 width, const std::string& free, const std::vector<std::vector<int>>& cand,
                            const std::vector<int>& stand) {
    if (static_cast<i64>(free.size()) != n || width <= 0) throw py::value_error("keep_valid: a free mask of another grid");
    for (auto& p : cand)
        if (p.empty() || p[0] < 0 || p[0] >= n) throw py::value_error("keep_valid: a candidate path without a start");
    check_cells(stand, n, "the standing robots' cells");
    std::vector<int> alive;
    std::vector<char> in(cand.size(), 0);
    for (size_t i = 0; i < cand.size(); ++i)
        if (intact(cand[i], n, width, free)) {
            alive.push_back(static_cast<int>(i));
            in[i] = 1;
        }
    std::vector<char> other(static_cast<size_t>(n), 0);
    std::vector<i64> rest, latest;
    FlatMap vertex, edge;
    std::vector<int> kept;
    for (;;) {
        std::fill(other.begin(), other.end(), 0);
        for (int c : stand) other[c] = 1;
        for (size_t i = 0; i < cand.size(); ++i)
            if (!in[i]) other[cand[i][0]] = 1;
        rest.assign(static_cast<size_t>(n), INF);
        latest.assign(static_cast<size_t>(n), -1);
        vertex.reset();
        edge.reset();
        kept.clear();
        for (int i : alive) {
            const std::vector<int>& p = cand[i];
            const i64 len = static_cast<i64>(p.size());
            bool bad = false;
            for (i64 t = 1; t < len && !bad; ++t) bad = other[p[t]] != 0;
            for (i64 t = 0; t < len && !bad; ++t) bad = vertex.contains(t * n + p[t]) || rest[p[t]] <= t;
            for (i64 t = 1; t < len && !bad; ++t)
                bad = p[t] != p[t - 1] && edge.contains((t * n + p[t]) * n + p[t - 1]);
            if (bad || latest[p[len - 1]] >= len - 1) continue;
            kept.push_back(i);
            for (i64 t = 0; t < len; ++t) {  // _Kept.add
                vertex.set(t * n + p[t], 1);
                if (t > latest[p[t]]) latest[p[t]] = t;
                if (t && p[t] != p[t - 1]) edge.set((t * n + p[t - 1]) * n + p[t], 1);
            }
            if (len - 1 < rest[p[len - 1]]) rest[p[len - 1]] = len - 1;
        }
        if (kept.size() == alive.size()) break;
        std::fill(in.begin(), in.end(), 0);
        for (int i : kept) in[i] = 1;
        alive = kept;
    }
    return kept;
}

}  // namespace

void register_lifelong(py::module_& m) {
    m.def("prioritized", &prioritized, py::arg("dom"), py::arg("keep"), py::arg("starts"), py::arg("goals"),
          py::arg("protect_waiting"), py::arg("max_expansions"), py::arg("deadline_s"),
          "prioritized_fallback's passes: (paths of the robots to plan, [] for one left waiting; the routed "
          "ones' indices in routing order; expansions; searches)");
    m.def("keep_valid", &keep_valid, py::arg("n"), py::arg("width"), py::arg("free"), py::arg("cand"), py::arg("stand"),
          "ConflictBasedPlanner._valid_current's loop: the indices of the candidate paths to keep");
    m.def("adopt_tables", &adopt_tables, py::arg("dst"), py::arg("src"), py::arg("goals"), py::arg("added"),
          py::arg("removed"),
          "Repair src's distance tables of goals for dst's obstacles (src's + added - removed) where the change "
          "is provably local; (adopted, left to dst's own search)");
    m.def("dist_at", &dist_at, py::arg("dom"), py::arg("goal"), py::arg("cell"),
          "The distance from cell to goal in dom (its cached table, searched once)");
}
