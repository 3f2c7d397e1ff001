// The native low level of mrsched's planners: space-time A*, focal A*, the conflict table, MDD construction (full
// and singleton levels), conflict detection, corridor reasoning's searches and WDG's vertex cover.
//
// Why one file of ~850 lines (the style guide asks for ~500): it is one translation unit on purpose. The hash map
// (FlatMap), the domain and an agent's constraint space (Space) are small inline classes that every search uses
// in its hot loop; kept beside the searches the compiler inlines the successor loop and the hash probes without a
// header shared between objects, and setup.py builds one source. Its sections follow the Python modules they
// port, in order: lowlevel.py, space.py, conflicts.py, reasoning.py's searches, wdg.py's vertex cover.
//
// A line-for-line port of src/mrsched/planning/lowlevel.py and space.py (AgentSpace.successors, AgentSpace.mdd):
// the same integer encodings (vertex t*n+c, move (t*n+u)*n+v), the same successor order (neighbours, then
// waiting), the same heap keys ((f, conflicts, -t, cell) for A*, (conflicts, f, -t, cell) for FOCAL, unique per
// state, so the pop order is a total order) and the same float arithmetic for the focal bound. The two engines
// therefore return identical paths; tests/planning checks it on every instance. See docs/planning.md "Native
// engine" for the data layout, what crosses the Python boundary and how memory is bounded.

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <map>
#include <queue>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

namespace py = pybind11;
using i64 = long long;

// The constants and encodings the Python side shares; exported below and checked against it when the module is
// loaded (mrsched.planning.engine.check_constants), so they cannot drift apart silently.
static const i64 INF = 1LL << 60;  // mrsched.planning.space.INF
enum StatusCode { SOLVED = 0, INFEASIBLE = 1, EXPANSION_BUDGET = 2, TIMEOUT = 3 };  // lowlevel.STATUS, by number
static inline i64 vertex_key(i64 n, i64 t, i64 c) { return t * n + c; }               // space.Domain.vertex_key
static inline i64 edge_key(i64 n, i64 t, i64 u, i64 v) { return (t * n + u) * n + v; }  // space.Domain.edge_key

// setup.py compiles in the sha256 of the sources it builds from (engine.source_hash); a build without it is stale.
#ifndef MRSCHED_SOURCE_SHA256
#define MRSCHED_SOURCE_SHA256 ""
#endif

// ---- an open-addressing hash map i64 -> i64 for non-negative keys (linear probing, power-of-two capacity) ----
class FlatMap {
  public:
    explicit FlatMap(size_t hint = 16) { rehash(std::max<size_t>(16, next_pow2(hint * 2))); }
    i64* find(i64 key) {
        size_t i = slot(key);
        while (keys_[i] != EMPTY) {
            if (keys_[i] == key) return &vals_[i];
            i = (i + 1) & mask_;
        }
        return nullptr;
    }
    const i64* find(i64 key) const { return const_cast<FlatMap*>(this)->find(key); }
    bool contains(i64 key) const { return find(key) != nullptr; }
    // Inserts key with value if absent; returns a reference to the stored value.
    i64& get_or_insert(i64 key, i64 value) {
        if ((size_ + 1) * 2 > keys_.size()) rehash(keys_.size() * 2);
        size_t i = slot(key);
        while (keys_[i] != EMPTY) {
            if (keys_[i] == key) return vals_[i];
            i = (i + 1) & mask_;
        }
        keys_[i] = key;
        vals_[i] = value;
        ++size_;
        return vals_[i];
    }
    void set(i64 key, i64 value) { get_or_insert(key, value) = value; }
    // Inserts key -> value unless key is there; whether it inserted (one probe for "if absent, add").
    bool insert_new(i64 key, i64 value) {
        size_t before = size_;
        get_or_insert(key, value);
        return size_ != before;
    }
    bool erase(i64 key) {  // backward-shift deletion keeps probe chains intact
        size_t i = slot(key);
        while (keys_[i] != EMPTY && keys_[i] != key) i = (i + 1) & mask_;
        if (keys_[i] == EMPTY) return false;
        size_t j = i;
        for (;;) {
            j = (j + 1) & mask_;
            if (keys_[j] == EMPTY) break;
            size_t home = slot(keys_[j]);
            bool between = (i <= j) ? (i < home && home <= j) : (i < home || home <= j);
            if (!between) {
                keys_[i] = keys_[j];
                vals_[i] = vals_[j];
                i = j;
            }
        }
        keys_[i] = EMPTY;
        --size_;
        return true;
    }
    size_t size() const { return size_; }
    size_t bytes() const { return keys_.size() * 2 * sizeof(i64); }
    template <class F> void for_each(F f) const {
        for (size_t i = 0; i < keys_.size(); ++i)
            if (keys_[i] != EMPTY) f(keys_[i], vals_[i]);
    }

  private:
    static constexpr i64 EMPTY = -1;
    static size_t next_pow2(size_t x) {
        size_t p = 1;
        while (p < x) p <<= 1;
        return p;
    }
    size_t slot(i64 key) const {
        uint64_t h = static_cast<uint64_t>(key) * 0x9E3779B97F4A7C15ULL;
        return static_cast<size_t>(h >> 20) & mask_;
    }
    void rehash(size_t cap) {
        std::vector<i64> ok(std::move(keys_)), ov(std::move(vals_));
        keys_.assign(cap, EMPTY);
        vals_.assign(cap, 0);
        mask_ = cap - 1;
        size_ = 0;
        for (size_t i = 0; i < ok.size(); ++i)
            if (ok[i] != EMPTY) get_or_insert(ok[i], ov[i]);
    }
    std::vector<i64> keys_, vals_;
    size_t mask_ = 0, size_ = 0;
};

// ---- the grid domain: moves in CSR form and cached BFS distance tables ------------------------------------
struct NativeDomain {
    int n;
    std::vector<int> off, mv;  // moves of cell c: mv[off[c] .. off[c+1]) = free neighbours, then c
    std::vector<char> free;
    std::unordered_map<int, std::vector<i64>> dist;

    NativeDomain(const std::vector<std::vector<int>>& moves, const std::vector<int>& is_free)
        : n(static_cast<int>(moves.size())), free(is_free.begin(), is_free.end()) {
        off.reserve(n + 1);
        off.push_back(0);
        for (const auto& m : moves) {
            mv.insert(mv.end(), m.begin(), m.end());
            off.push_back(static_cast<int>(mv.size()));
        }
    }

    const std::vector<i64>& h(int goal) {
        auto it = dist.find(goal);
        if (it != dist.end()) return it->second;
        std::vector<i64> table(n, INF);
        if (0 <= goal && goal < n && free[goal]) {
            table[goal] = 0;
            std::vector<int> q{goal};
            for (size_t qi = 0; qi < q.size(); ++qi) {
                int c = q[qi];
                i64 d = table[c] + 1;
                for (int k = off[c]; k < off[c + 1] - 1; ++k) {  // the last move is waiting
                    int v = mv[k];
                    if (table[v] == INF) {
                        table[v] = d;
                        q.push_back(v);
                    }
                }
            }
        }
        return dist.emplace(goal, std::move(table)).first->second;
    }

    std::vector<i64> dist_py(int goal) { return h(goal); }
    size_t cached_tables() const { return dist.size(); }
};

// ---- the conflict table (CAT / focal heuristic): counts per vertex, move and resting cell -----------------
struct NativeCAT {
    int n;
    FlatMap vertex, edge;
    std::vector<std::vector<i64>> hold;  // cell -> times from which some agent rests there (indexed by cell)

    explicit NativeCAT(int n_) : n(n_), vertex(1024), edge(1024), hold(std::max(n_, 0)) {}

    // A count that drops to zero is erased, so a table kept across many nodes holds only the paths now in it.
    static void bump(FlatMap& m, i64 key, int sign) {
        i64& v = m.get_or_insert(key, 0);
        v += sign;
        if (v == 0) m.erase(key);
    }

    void add(const std::vector<int>& path, int sign) {
        if (path.empty()) return;
        i64 nn = n;
        size_t last = path.size() - 1;
        int prev = path[0];
        for (size_t t = 0; t < last; ++t) {
            int c = path[t];
            bump(vertex, vertex_key(nn, static_cast<i64>(t), c), sign);
            if (t && c != prev) bump(edge, edge_key(nn, static_cast<i64>(t), prev, c), sign);
            prev = c;
        }
        int c = path[last];
        if (last && c != prev) bump(edge, edge_key(nn, static_cast<i64>(last), prev, c), sign);
        auto& lst = hold[c];
        if (sign > 0) {
            lst.push_back(static_cast<i64>(last));
        } else {
            auto it = std::find(lst.begin(), lst.end(), static_cast<i64>(last));
            if (it == lst.end()) throw py::value_error("removing a path that is not in the conflict table");
            lst.erase(it);
        }
    }

    i64 count(int u, int v, i64 t) const {
        i64 nn = n;
        const i64* p = vertex.find(vertex_key(nn, t, v));
        i64 c = p ? *p : 0;
        for (i64 T : hold[v])
            if (T <= t) ++c;
        if (u != v) {
            const i64* e = edge.find(edge_key(nn, t, v, u));
            if (e) c += *e;
        }
        return c;
    }

    void load(const py::dict& vx, const py::dict& ed, const py::dict& hd) {
        for (auto item : vx) vertex.set(item.first.cast<i64>(), item.second.cast<i64>());
        for (auto item : ed) edge.set(item.first.cast<i64>(), item.second.cast<i64>());
        for (auto item : hd) hold[item.first.cast<int>()] = item.second.cast<std::vector<i64>>();
    }
};

// ---- one agent's constraints, as the searches need them ---------------------------------------------------
struct Space {
    NativeDomain& dom;
    int start, goal;
    i64 gmin, ts;
    FlatMap vc, ec, bf;
    const std::vector<i64>* h;

    Space(NativeDomain& d, int s, int g, const std::vector<i64>& vertex, const std::vector<i64>& edge,
          const std::vector<std::pair<int, i64>>& block_from, i64 goal_min_t, i64 t_static)
        : dom(d), start(s), goal(g), gmin(goal_min_t), ts(t_static), vc(vertex.size()), ec(edge.size()),
          bf(block_from.size()), h(&d.h(g)) {
        for (i64 k : vertex) vc.set(k, 1);
        for (i64 k : edge) ec.set(k, 1);
        for (auto& cb : block_from) bf.set(cb.first, cb.second);
    }

    i64 block(int v) const {
        const i64* p = bf.find(v);
        return p ? *p : INF;
    }

    // AgentSpace.successors: the moves from c arriving at t1 that no constraint forbids, in domain order.
    template <class F> void successors(int c, i64 t1, F f) const {
        i64 nn = dom.n;
        i64 base = t1 * nn;
        i64 ebase = (base + c) * nn;
        bool any_v = vc.size() > 0, any_e = ec.size() > 0, any_b = bf.size() > 0;
        for (int k = dom.off[c]; k < dom.off[c + 1]; ++k) {
            int v = dom.mv[k];
            if (any_v && vc.contains(base + v)) continue;
            if (any_b && block(v) <= t1) continue;
            if (any_e && ec.contains(ebase + v)) continue;
            f(v);
        }
    }

    bool trivial_infeasible() const {
        const i64* p = bf.find(start);
        return (*h)[start] >= INF || gmin >= INF || (p ? *p : 1) <= 0;
    }
};

struct Deadline {
    bool on;
    std::chrono::steady_clock::time_point end;
    explicit Deadline(double seconds) : on(seconds >= 0) {
        if (on) end = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                              std::chrono::duration<double>(seconds));
    }
    bool expired() const { return on && std::chrono::steady_clock::now() >= end; }
};

static py::object rebuild(const FlatMap& parent, i64 key, i64 n) {
    std::vector<int> out;
    while (key >= 0) {
        out.push_back(static_cast<int>(key % n));
        key = *parent.find(key);
    }
    std::reverse(out.begin(), out.end());
    return py::cast(out);
}

struct Entry {  // a heap entry; compared lexicographically on (a, b, c, d)
    i64 a, b, c;
    int d;
    bool operator>(const Entry& o) const {
        if (a != o.a) return a > o.a;
        if (b != o.b) return b > o.b;
        if (c != o.c) return c > o.c;
        return d > o.d;
    }
};
using MinHeap = std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>>;

// (status, path or None, cost, lb, expanded, peak bytes of the search's tables)
using Result = py::tuple;

static Result result(int status, py::object path, i64 cost, i64 lb, i64 expanded, size_t bytes) {
    return py::make_tuple(status, path, cost, lb, expanded, bytes);
}

static Result astar(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                    const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                    i64 goal_min_t, i64 t_static, const NativeCAT* cat, i64 max_expansions, double deadline_s) {
    Space sp(dom, start, goal, vertex, edge, block_from, goal_min_t, t_static);
    if (sp.trivial_infeasible()) return result(INFEASIBLE, py::none(), -1, INF, 0, 0);
    Deadline deadline(deadline_s);
    const std::vector<i64>& hd = *sp.h;
    const i64 n = dom.n, gmin = sp.gmin, ts = sp.ts;
    MinHeap heap;
    FlatMap parent(256), closed(256);  // small: most searches are short, and the tables double as they fill
    int s = start;
    heap.push({std::max(hd[s], gmin), 0, 0, s});
    parent.set(s, -1);
    i64 expanded = 0;
    while (!heap.empty()) {
        Entry e = heap.top();
        heap.pop();
        i64 f = e.a, conf = e.b, t = -e.c;
        int c = e.d;
        i64 ck = (t < ts ? t : ts) * n + c;
        if (closed.contains(ck)) continue;
        if (c == goal && t >= gmin) {
            return result(SOLVED, rebuild(parent, t * n + c, n), t, t, expanded, parent.bytes() + closed.bytes());
        }
        closed.set(ck, 1);
        ++expanded;
        if (expanded >= max_expansions) {
            return result(EXPANSION_BUDGET, py::none(), -1, f, expanded, parent.bytes() + closed.bytes());
        }
        if (!(expanded & 1023) && deadline.expired()) {
            return result(TIMEOUT, py::none(), -1, f, expanded, parent.bytes() + closed.bytes());
        }
        i64 t1 = t + 1, base = t1 * n, pkey = t * n + c, ct1 = (t1 < ts ? t1 : ts) * n;
        sp.successors(c, t1, [&](int v) {
            i64 key = base + v;
            i64 hv = hd[v];  // the same three tests as lowlevel.py, cheapest first; parent probed once
            if (hv >= INF || closed.contains(ct1 + v)) return;
            if (!parent.insert_new(key, pkey)) return;
            if (gmin - t1 > hv) hv = gmin - t1;
            heap.push({t1 + hv, cat ? conf + cat->count(c, v, t1) : 0, -t1, v});
        });
    }
    return result(INFEASIBLE, py::none(), -1, INF, expanded, parent.bytes() + closed.bytes());
}

static Result focal_astar(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                          const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                          i64 goal_min_t, i64 t_static, double w, const NativeCAT* cat, i64 max_expansions,
                          double deadline_s) {
    Space sp(dom, start, goal, vertex, edge, block_from, goal_min_t, t_static);
    if (sp.trivial_infeasible()) return result(INFEASIBLE, py::none(), -1, INF, 0, 0);
    Deadline deadline(deadline_s);
    const std::vector<i64>& hd = *sp.h;
    const i64 n = dom.n, gmin = sp.gmin, ts = sp.ts;
    int s = start;
    i64 f0 = std::max(hd[s], gmin);
    FlatMap open_count(64);
    open_count.set(f0, 1);
    std::unordered_map<i64, std::vector<Entry>> pending;
    MinHeap focal;
    focal.push({0, f0, 0, s});
    FlatMap parent(256), closed(256);
    parent.set(s, -1);
    i64 fmin = f0;
    i64 bound = static_cast<i64>(w * static_cast<double>(fmin) + 1e-9);
    i64 expanded = 0;
    auto bytes = [&]() { return parent.bytes() + closed.bytes(); };
    while (!focal.empty()) {
        Entry e = focal.top();
        focal.pop();
        i64 conf = e.a, f = e.b, t = -e.c;
        int c = e.d;
        if (c == goal && t >= gmin) {
            return result(SOLVED, rebuild(parent, t * n + c, n), t, fmin, expanded, bytes());
        }
        *open_count.find(f) -= 1;
        i64 ck = (t < ts ? t : ts) * n + c;
        const i64* prev = closed.find(ck);
        if (prev == nullptr || t < *prev) {
            closed.set(ck, t);
            ++expanded;
            if (expanded >= max_expansions) {
                return result(EXPANSION_BUDGET, py::none(), -1, fmin, expanded, bytes());
            }
            if (!(expanded & 1023) && deadline.expired()) {
                return result(TIMEOUT, py::none(), -1, fmin, expanded, bytes());
            }
            i64 t1 = t + 1, base = t1 * n, pkey = t * n + c, ct1 = (t1 < ts ? t1 : ts) * n;
            sp.successors(c, t1, [&](int v) {
                i64 key = base + v;
                i64 hv = hd[v];
                if (hv >= INF) return;
                const i64* pc = closed.find(ct1 + v);
                if (pc != nullptr && *pc <= t1) return;
                if (!parent.insert_new(key, pkey)) return;
                if (gmin - t1 > hv) hv = gmin - t1;
                i64 f1 = t1 + hv;
                Entry en{cat ? conf + cat->count(c, v, t1) : 0, f1, -t1, v};
                open_count.get_or_insert(f1, 0) += 1;
                if (f1 <= bound)
                    focal.push(en);
                else
                    pending[f1].push_back(en);
            });
        }
        // Raise f_min past empty f values and move newly admitted buckets into FOCAL (as lowlevel.py does).
        const i64* cnt = open_count.find(fmin);
        if (cnt == nullptr || *cnt == 0) {
            for (;;) {
                if (open_count.size() == 0) break;
                cnt = open_count.find(fmin);
                if (cnt != nullptr && *cnt != 0) break;
                open_count.erase(fmin);
                if (open_count.size() == 0) break;
                ++fmin;
            }
            if (open_count.size() == 0) break;
            i64 new_bound = static_cast<i64>(w * static_cast<double>(fmin) + 1e-9);
            for (i64 fv = bound + 1; fv <= new_bound; ++fv) {
                auto it = pending.find(fv);
                if (it == pending.end()) continue;
                for (const Entry& en : it->second) focal.push(en);
                pending.erase(it);
            }
            bound = new_bound;
        }
    }
    return result(INFEASIBLE, py::none(), -1, INF, expanded, bytes());
}

// AgentSpace.mdd: per time step the cells on some path of exactly `cost` steps (false if there is none).
static bool mdd_levels(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                       const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from, i64 cost,
                       std::vector<std::vector<int>>& levels) {
    Space sp(dom, start, goal, vertex, edge, block_from, 0, 0);
    const std::vector<i64>& hd = *sp.h;
    levels.clear();
    levels.reserve(cost + 1);
    levels.push_back({start});
    std::vector<i64> mark(dom.n, -1);  // mark[v] == t: v already in level t
    for (i64 t = 1; t <= cost; ++t) {
        std::vector<int> nxt;
        i64 rem = cost - t;
        for (int c : levels.back())
            sp.successors(c, t, [&](int v) {
                if (mark[v] != t && hd[v] <= rem) {
                    mark[v] = t;
                    nxt.push_back(v);
                }
            });
        levels.push_back(std::move(nxt));
    }
    if (std::find(levels[cost].begin(), levels[cost].end(), goal) == levels[cost].end()) return false;
    levels[cost] = {goal};
    std::vector<char> after(dom.n, 0);
    for (i64 t = cost - 1; t >= 0; --t) {
        for (int v : levels[t + 1]) after[v] = 1;
        std::vector<int> keep;
        for (int c : levels[t]) {
            bool ok = false;
            sp.successors(c, t + 1, [&](int v) { ok = ok || after[v]; });
            if (ok) keep.push_back(c);
        }
        for (int v : levels[t + 1]) after[v] = 0;
        levels[t] = std::move(keep);
    }
    return true;
}

static py::object mdd(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                      const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from, i64 cost) {
    std::vector<std::vector<int>> levels;
    if (!mdd_levels(dom, start, goal, vertex, edge, block_from, cost, levels)) return py::none();
    py::list out;
    for (auto& lv : levels) {
        py::set st;
        for (int c : lv) st.add(py::int_(c));
        out.append(st);
    }
    return out;
}

// AgentSpace.mdd_singles: the MDD's singleton levels only, as packed int32 (cell, or -1 where a level has more
// than one cell); empty bytes if there is no MDD. All that conflict classification needs, at 4 bytes a level.
static py::bytes mdd_singles(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                             const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                             i64 cost) {
    std::vector<std::vector<int>> levels;
    if (!mdd_levels(dom, start, goal, vertex, edge, block_from, cost, levels)) return py::bytes("", 0);
    std::vector<int32_t> single(levels.size());
    for (size_t t = 0; t < levels.size(); ++t) single[t] = levels[t].size() == 1 ? levels[t][0] : -1;
    return py::bytes(reinterpret_cast<const char*>(single.data()), single.size() * sizeof(int32_t));
}

// ---- conflicts (a port of conflicts.py: same conflicts, same order) ----------------------------------------
enum { VERTEX = 0, EDGE = 1, TARGET = 2 };
using Conflict = std::tuple<int, int, int, i64, int, int>;

static void pair_conflicts_into(int a, const std::vector<int>& pa, int b, const std::vector<int>& pb, bool first,
                                std::vector<Conflict>& out) {
    i64 la = pa.size(), lb = pb.size();
    if (pa[0] == pb[0]) {
        out.emplace_back(VERTEX, a, b, 0, pa[0], pa[0]);
        if (first) return;
    }
    i64 ea = la - 1, eb = lb - 1;
    if (ea == 0 && eb == 0) return;
    int ga = pa[ea], gb = pb[eb];
    int prev_a = pa[0], prev_b = pb[0];
    i64 hi = std::max(la, lb);
    for (i64 t = 1; t < hi; ++t) {
        int x = t < la ? pa[t] : ga;
        int y = t < lb ? pb[t] : gb;
        if (x == y) {
            if (t >= ea)
                out.emplace_back(TARGET, a, b, t, x, x);
            else if (t >= eb)
                out.emplace_back(TARGET, b, a, t, x, x);
            else
                out.emplace_back(VERTEX, a, b, t, x, x);
            if (first) return;
        } else if (x == prev_b && y == prev_a) {
            out.emplace_back(EDGE, a, b, t, prev_a, x);
            if (first) return;
        }
        prev_a = x;
        prev_b = y;
    }
}

static std::vector<Conflict> pair_conflicts(int a, const std::vector<int>& pa, int b, const std::vector<int>& pb,
                                            bool first) {
    std::vector<Conflict> out;
    pair_conflicts_into(a, pa, b, pb, first, out);
    return out;
}

// Conflicts of agent i's path with every other agent's (the list the high level keeps for a re-planned agent).
// The paths are read straight from the Python lists into one reused buffer (no per-path vectors): the high level
// calls this once per child with every agent's path.
static void read_path(PyObject* seq, std::vector<int>& buf) {
    PyObject* fast = PySequence_Fast(seq, "a path must be a sequence of cells");
    if (fast == nullptr) throw py::error_already_set();
    Py_ssize_t len = PySequence_Fast_GET_SIZE(fast);
    PyObject** items = PySequence_Fast_ITEMS(fast);
    buf.resize(static_cast<size_t>(len));
    for (Py_ssize_t k = 0; k < len; ++k) {
        long v = PyLong_AsLong(items[k]);
        if (v == -1 && PyErr_Occurred()) {
            Py_DECREF(fast);
            throw py::error_already_set();
        }
        buf[static_cast<size_t>(k)] = static_cast<int>(v);
    }
    Py_DECREF(fast);
}

static std::vector<Conflict> agent_conflicts(int i, const py::sequence& paths) {
    std::vector<Conflict> out;
    Py_ssize_t k = static_cast<Py_ssize_t>(py::len(paths));
    std::vector<int> pi, pj;
    read_path(paths[static_cast<size_t>(i)].ptr(), pi);
    for (Py_ssize_t j = 0; j < k; ++j) {
        if (j == i) continue;
        read_path(paths[static_cast<size_t>(j)].ptr(), pj);
        if (pi.empty() || pj.empty()) throw py::value_error("agent_conflicts: an empty path");
        pair_conflicts_into(i, pi, static_cast<int>(j), pj, false, out);
    }
    return out;
}

static std::vector<Conflict> all_conflicts(const std::vector<std::vector<int>>& paths, i64 n) {
    std::unordered_map<i64, std::vector<int>> occ, moves;
    std::unordered_map<int, std::vector<std::pair<i64, int>>> visits;  // cell -> (t, agent) while moving
    std::unordered_map<int, std::vector<std::pair<int, i64>>> hold;    // cell -> (agent, rest-from time)
    std::vector<Conflict> out;
    for (size_t ii = 0; ii < paths.size(); ++ii) {
        int i = static_cast<int>(ii);
        const auto& p = paths[ii];
        i64 last = static_cast<i64>(p.size()) - 1;
        std::vector<int> seen_hold;
        auto seen = [&](int j) { return std::find(seen_hold.begin(), seen_hold.end(), j) != seen_hold.end(); };
        for (i64 t = 0; t <= last; ++t) {
            int c = p[t];
            if (t > 0) {
                int u = p[t - 1];
                if (u != c) {
                    auto it = moves.find(edge_key(n, t, c, u));
                    if (it != moves.end())
                        for (int j : it->second) out.emplace_back(EDGE, j, i, t, c, u);
                    moves[edge_key(n, t, u, c)].push_back(i);
                }
            }
            auto ht = hold.find(c);
            if (ht != hold.end())
                for (auto& jt : ht->second)
                    if (jt.second <= t && !seen(jt.first)) {
                        seen_hold.push_back(jt.first);
                        out.emplace_back(TARGET, jt.first, i, t, c, c);
                    }
            if (t < last) {
                auto& lst = occ[vertex_key(n, t, c)];
                for (int j : lst) out.emplace_back(VERTEX, j, i, t, c, c);
                lst.push_back(i);
                visits[c].emplace_back(t, i);
            }
        }
        int c = p[last];
        std::vector<int> reported;
        auto vt = visits.find(c);
        if (vt != visits.end())
            for (auto& tj : vt->second)
                if (tj.first >= last && std::find(reported.begin(), reported.end(), tj.second) == reported.end()) {
                    reported.push_back(tj.second);
                    out.emplace_back(TARGET, i, tj.second, tj.first, c, c);
                }
        auto ht = hold.find(c);
        if (ht != hold.end())
            for (auto& jt : ht->second)
                if (!seen(jt.first)) out.emplace_back(VERTEX, jt.first, i, std::max(jt.second, last), c, c);
        hold[c].emplace_back(i, last);
    }
    return out;
}

// ---- corridor reasoning's searches (reasoning.py: earliest_arrival, earliest_outside_arrival, _dist_avoiding) ----
// The earliest time the agent (start, constraints) can be at `target`: space-time A* on the consistent heuristic
// `h`, never entering a cell of `avoid`, never stepping into `target` from a cell of `no_entry_from`; states from
// t_static on are merged, so an exhausted search means INF. The value is the optimum, whatever the tie-breaking.
// `h_obj`: None for the domain's own distances to `target`, a buffer of int64 (array('q'), read in place, not
// copied: a table is 8 bytes a cell), or any sequence of ints.
static i64 first_arrival(NativeDomain& dom, int start, int target, const std::vector<i64>& vertex,
                         const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                         i64 t_static, py::object h_obj, const std::vector<int>& avoid,
                         const std::vector<int>& no_entry_from) {
    if (start == target) return 0;
    std::vector<i64> copied;
    const i64* h;
    if (h_obj.is_none()) {
        h = dom.h(target).data();
    } else if (PyObject_CheckBuffer(h_obj.ptr())) {
        py::buffer_info info = py::reinterpret_borrow<py::buffer>(h_obj).request();
        if (info.itemsize != 8 || info.ndim != 1 || info.shape[0] < dom.n)
            throw py::value_error("first_arrival: h must be int64, one entry a cell");
        h = static_cast<const i64*>(info.ptr);
    } else {
        copied = h_obj.cast<std::vector<i64>>();
        if (static_cast<int>(copied.size()) < dom.n) throw py::value_error("first_arrival: h must have one entry a cell");
        h = copied.data();
    }
    if (h[start] >= INF) return INF;
    Space sp(dom, start, target, vertex, edge, block_from, 0, t_static);
    std::vector<char> bad(dom.n, 0), inside(dom.n, 0);
    for (int c : avoid) bad[c] = 1;
    for (int c : no_entry_from) inside[c] = 1;
    const i64 n = dom.n, ts = t_static;
    MinHeap heap;
    FlatMap closed(256);
    heap.push({h[start], 0, 0, start});
    while (!heap.empty()) {
        Entry e = heap.top();
        heap.pop();
        i64 t = e.b;
        int c = e.d;
        if (c == target) return t;
        i64 key = (t < ts ? t : ts) * n + c;
        if (closed.contains(key)) continue;
        closed.set(key, 1);
        i64 t1 = t + 1;
        bool from_inside = inside[c];
        sp.successors(c, t1, [&](int v) {
            if (bad[v] || (v == target && from_inside)) return;
            if (h[v] < INF) heap.push({t1 + h[v], t1, 0, v});
        });
    }
    return INF;
}

// Static distances to `target` not passing through `avoid` (BFS; INF where unreachable), as packed int64 bytes
// (Python wraps them in an array('q'), which first_arrival reads without copying).
static py::bytes dist_avoiding_bytes(NativeDomain& dom, int target, const std::vector<int>& avoid);
static std::vector<i64> dist_avoiding(NativeDomain& dom, int target, const std::vector<int>& avoid) {
    std::vector<i64> table(dom.n, INF);
    std::vector<char> bad(dom.n, 0);
    for (int c : avoid) bad[c] = 1;
    table[target] = 0;
    std::vector<int> q{target};
    for (size_t qi = 0; qi < q.size(); ++qi) {
        int c = q[qi];
        i64 d = table[c] + 1;
        for (int k = dom.off[c]; k < dom.off[c + 1] - 1; ++k) {
            int v = dom.mv[k];
            if (table[v] == INF && !bad[v]) {
                table[v] = d;
                q.push_back(v);
            }
        }
    }
    return table;
}

static py::bytes dist_avoiding_bytes(NativeDomain& dom, int target, const std::vector<int>& avoid) {
    std::vector<i64> t = dist_avoiding(dom, target, avoid);
    return py::bytes(reinterpret_cast<const char*>(t.data()), t.size() * sizeof(i64));
}

// ---- the WDG's edge-weighted minimum vertex cover (a port of wdg.min_vertex_cover: the same value) ---------
// min sum x with x_a + x_b >= w on every edge, x >= 0: exact (branch and bound) on connected components of up to
// `exact_max` agents, the greedy weighted matching (heaviest edge first, ties by larger (a, b)) on larger ones.
struct CoverBB {
    std::vector<std::vector<std::pair<int, i64>>> adj;  // local index -> (neighbour, weight)
    std::vector<int> order;
    std::vector<i64> hi, x;
    i64 best = 0;
    void rec(size_t i, i64 cost) {
        if (cost >= best) return;
        if (i == order.size()) {
            best = cost;
            return;
        }
        int v = order[i];
        i64 lo = 0;
        for (auto& uw : adj[v])
            if (x[uw.first] >= 0 && uw.second - x[uw.first] > lo) lo = uw.second - x[uw.first];
        for (i64 val = lo; val <= hi[v]; ++val) {
            x[v] = val;
            rec(i + 1, cost + val);
        }
        x[v] = -1;
    }
};

static i64 min_vertex_cover(const std::vector<std::tuple<int, int, i64>>& edges, int exact_max) {
    std::map<int, std::map<int, i64>> adj;
    for (auto& e : edges) {
        int a = std::get<0>(e), b = std::get<1>(e);
        i64 w = std::get<2>(e);
        if (w <= 0) continue;
        i64& ab = adj[a][b];
        ab = std::max(ab, w);
        i64& ba = adj[b][a];
        ba = std::max(ba, w);
    }
    std::map<int, char> seen;
    i64 total = 0;
    for (auto& kv : adj) {
        int s0 = kv.first;
        if (seen.count(s0)) continue;
        std::vector<int> comp, stack{s0};
        seen[s0] = 1;
        while (!stack.empty()) {
            int v = stack.back();
            stack.pop_back();
            comp.push_back(v);
            for (auto& uw : adj[v])
                if (!seen.count(uw.first)) {
                    seen[uw.first] = 1;
                    stack.push_back(uw.first);
                }
        }
        if (static_cast<int>(comp.size()) > exact_max) {
            std::vector<std::tuple<i64, int, int>> pairs;
            for (int a : comp)
                for (auto& bw : adj[a])
                    if (a < bw.first) pairs.emplace_back(bw.second, a, bw.first);
            std::sort(pairs.rbegin(), pairs.rend());
            std::map<int, char> used;
            for (auto& p : pairs) {
                int a = std::get<1>(p), b = std::get<2>(p);
                if (!used.count(a) && !used.count(b)) {
                    used[a] = used[b] = 1;
                    total += std::get<0>(p);
                }
            }
            continue;
        }
        std::map<int, int> local;
        std::vector<int> ids(comp);
        std::sort(ids.begin(), ids.end(), [&](int p, int q) {
            size_t dp = adj[p].size(), dq = adj[q].size();
            return dp != dq ? dp > dq : p < q;
        });
        for (size_t k = 0; k < ids.size(); ++k) local[ids[k]] = static_cast<int>(k);
        CoverBB bb;
        bb.adj.resize(ids.size());
        bb.hi.assign(ids.size(), 0);
        bb.x.assign(ids.size(), -1);
        for (size_t k = 0; k < ids.size(); ++k) {
            for (auto& uw : adj[ids[k]]) {
                bb.adj[k].emplace_back(local[uw.first], uw.second);
                bb.hi[k] = std::max(bb.hi[k], uw.second);
            }
            bb.order.push_back(static_cast<int>(k));
            bb.best += bb.hi[k];
        }
        bb.rec(0, 0);
        total += bb.best;
    }
    return total;
}

void register_pibt(py::module_& m);  // pibt.cpp: PIBT, LaCAM and their distance tables
void register_lorr(py::module_& m);  // lorr_pibt.cpp: the LoRR rotation PIBT and its distance tables

PYBIND11_MODULE(_native, m) {
    m.doc() = "mrsched's native low level: space-time A*, focal A*, conflict table, MDDs (docs/planning.md)";
    m.attr("INF") = INF;
    m.attr("VERTEX") = static_cast<int>(VERTEX);
    m.attr("EDGE") = static_cast<int>(EDGE);
    m.attr("TARGET") = static_cast<int>(TARGET);
    m.attr("STATUS_SOLVED") = static_cast<int>(SOLVED);
    m.attr("STATUS_INFEASIBLE") = static_cast<int>(INFEASIBLE);
    m.attr("STATUS_EXPANSION_BUDGET") = static_cast<int>(EXPANSION_BUDGET);
    m.attr("STATUS_TIMEOUT") = static_cast<int>(TIMEOUT);
    m.attr("SOURCE_SHA256") = MRSCHED_SOURCE_SHA256;
    m.def("vertex_key", &vertex_key, py::arg("n"), py::arg("t"), py::arg("c"));
    m.def("edge_key", &edge_key, py::arg("n"), py::arg("t"), py::arg("u"), py::arg("v"));
    py::class_<NativeDomain>(m, "NativeDomain")
        .def(py::init<const std::vector<std::vector<int>>&, const std::vector<int>&>(), py::arg("moves"),
             py::arg("free"))
        .def_readonly("n", &NativeDomain::n)
        .def("dist", &NativeDomain::dist_py, py::arg("goal"))
        .def("cached_tables", &NativeDomain::cached_tables);
    py::class_<NativeCAT>(m, "NativeCAT")
        .def(py::init<int>(), py::arg("n"))
        .def_readonly("n", &NativeCAT::n)
        .def("add", &NativeCAT::add, py::arg("path"), py::arg("sign") = 1)
        .def("count", &NativeCAT::count, py::arg("u"), py::arg("v"), py::arg("t"))
        .def("load", &NativeCAT::load);
    m.def(
        "astar",
        [](NativeDomain& d, int s, int g, const std::vector<i64>& vx, const std::vector<i64>& ed,
           const std::vector<std::pair<int, i64>>& bf, i64 gmin, i64 ts, const NativeCAT* cat, i64 maxe,
           double dl) { return astar(d, s, g, vx, ed, bf, gmin, ts, cat, maxe, dl); },
        py::arg("dom"), py::arg("start"), py::arg("goal"), py::arg("vertex"), py::arg("edge"),
        py::arg("block_from"), py::arg("goal_min_t"), py::arg("t_static"), py::arg("cat").none(true),
        py::arg("max_expansions"), py::arg("deadline_s"));
    m.def(
        "focal_astar",
        [](NativeDomain& d, int s, int g, const std::vector<i64>& vx, const std::vector<i64>& ed,
           const std::vector<std::pair<int, i64>>& bf, i64 gmin, i64 ts, double w, const NativeCAT* cat, i64 maxe,
           double dl) { return focal_astar(d, s, g, vx, ed, bf, gmin, ts, w, cat, maxe, dl); },
        py::arg("dom"), py::arg("start"), py::arg("goal"), py::arg("vertex"), py::arg("edge"),
        py::arg("block_from"), py::arg("goal_min_t"), py::arg("t_static"), py::arg("w"), py::arg("cat").none(true),
        py::arg("max_expansions"), py::arg("deadline_s"));
    m.def("pair_conflicts", &pair_conflicts, py::arg("a"), py::arg("pa"), py::arg("b"), py::arg("pb"),
          py::arg("first") = false);
    m.def("agent_conflicts", &agent_conflicts, py::arg("i"), py::arg("paths"));
    m.def("all_conflicts", &all_conflicts, py::arg("paths"), py::arg("n"));
    m.def("min_vertex_cover", &min_vertex_cover, py::arg("edges"), py::arg("exact_max"));
    m.def("first_arrival", &first_arrival, py::arg("dom"), py::arg("start"), py::arg("target"), py::arg("vertex"),
          py::arg("edge"), py::arg("block_from"), py::arg("t_static"), py::arg("h").none(true), py::arg("avoid"),
          py::arg("no_entry_from"));
    m.def("dist_avoiding", &dist_avoiding, py::arg("dom"), py::arg("target"), py::arg("avoid"));
    m.def("dist_avoiding_bytes", &dist_avoiding_bytes, py::arg("dom"), py::arg("target"), py::arg("avoid"));
    m.def("mdd", &mdd, py::arg("dom"), py::arg("start"), py::arg("goal"), py::arg("vertex"), py::arg("edge"),
          py::arg("block_from"), py::arg("cost"));
    register_pibt(m);
    register_lorr(m);
    m.def("mdd_singles", &mdd_singles, py::arg("dom"), py::arg("start"), py::arg("goal"), py::arg("vertex"),
          py::arg("edge"), py::arg("block_from"), py::arg("cost"));
}
