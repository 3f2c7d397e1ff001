// The shared core of the native planning engine: the constants and encodings both sides agree on, the
// open-addressing hash map, the grid domain, the conflict table, one agent's constraint space, deadlines and the
// heap entry. Included by lowlevel.cpp (the low-level searches) and highlevel.cpp (the CBS/ECBS high level); every
// class is inline, so the searches' hot loops inline across both (see lowlevel.cpp's header comment).
#pragma once


#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <queue>
#include <stdexcept>
#include <tuple>
#include <unordered_map>
#include <string>
#include <unordered_set>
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
        if (used_.size() < (keys_.size() >> 4)) used_.push_back(static_cast<uint32_t>(i));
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
    // Empty it for the next search. It keeps its table while that is at most 8 times what the largest of the
    // last 64 searches needed (so the next one of a similar size neither allocates nor rehashes as it grows; a
    // high level alternates small and large searches, and shrinking after each small one made the next large one
    // regrow through every doubling: ~10 % of CBS's time on warehouse-10-20-10-2-1). A larger table, left by an
    // unusually large search, is freed after 64 searches and replaced by one the size they needed.
    void reset() {
        size_t want = std::max<size_t>(16, next_pow2(std::max<size_t>(size_, 8) * 2));
        recent_ = std::max(recent_, want);
        if (++resets_ >= 64) {
            if (keys_.size() > recent_ * 8) {
                std::vector<i64>(recent_, EMPTY).swap(keys_);
                std::vector<i64>(recent_, 0).swap(vals_);
                mask_ = recent_ - 1;
                size_ = 0;
            }
            resets_ = 0;
            recent_ = 0;
        }
        if (size_ == 0) {
        } else if (used_.size() < (keys_.size() >> 4)) {  // few slots were filled: empty just those
            for (uint32_t i : used_) keys_[i] = EMPTY;
        } else {
            std::fill(keys_.begin(), keys_.end(), EMPTY);
        }
        used_.clear();
        size_ = 0;
    }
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
        used_.clear();
        keys_.assign(cap, EMPTY);
        vals_.assign(cap, 0);
        mask_ = cap - 1;
        size_ = 0;
        for (size_t i = 0; i < ok.size(); ++i)
            if (ok[i] != EMPTY) get_or_insert(ok[i], ov[i]);
    }
    std::vector<i64> keys_, vals_;
    size_t mask_ = 0, size_ = 0;
    size_t recent_ = 0, resets_ = 0;  // reset(): the largest need of the searches since the last shrink check
    // the slots filled since the last reset, while they are under 1/16 of the table (a slot emptied by erase's
    // backward shift stays listed: clearing a superset is still right); once full, reset() clears the whole table
    std::vector<uint32_t> used_;
};

// ---- the grid domain: moves in CSR form and cached BFS distance tables ------------------------------------
struct NativeDomain {
    int n;
    std::vector<int> off, mv;  // moves of cell c: mv[off[c] .. off[c+1]) = free neighbours, then c
    std::vector<char> free;
    std::unordered_map<int, std::vector<i64>> dist;
    // the native high level's memo of (start, goal, constraint set) that have no path (HighLevel._low's
    // Domain.infeasible_memo; highlevel.cpp keys and bounds it)
    std::unordered_set<std::string> infeasible_memo;
    // WDG pair searches' plans of their first agent at the root (HighLevel._low_first's Domain.plan_memo): by
    // (start, goal, the constraint set's address), holding the set (so the address stays unique) and the plan
    struct FirstPlan {
        std::shared_ptr<const void> cons;
        int status;
        std::vector<int> path;
        i64 cost, lb, expanded;
    };
    std::map<std::tuple<int, int, const void*>, FirstPlan> plan_memo;

    NativeDomain() : n(0) {}
    NativeDomain(const std::vector<std::vector<int>>& moves, const std::vector<int>& is_free)
        : n(static_cast<int>(moves.size())), free(is_free.begin(), is_free.end()) {
        off.reserve(n + 1);
        off.push_back(0);
        for (const auto& m : moves) {
            mv.insert(mv.end(), m.begin(), m.end());
            off.push_back(static_cast<int>(mv.size()));
        }
    }

    // The domain of a width x height grid (free: one 0/1 byte a cell) without the cells `obstacles`: the moves
    // space.Domain lists (a cell's free 4-neighbours up, right, down, left, then the cell; a blocked cell only
    // itself), made here rather than converted from Python's lists (~4 ms a domain of 10,000 cells).
    static NativeDomain from_grid(int width, int height, const std::string& grid_free, const std::vector<int>& obstacles) {
        size_t n = static_cast<size_t>(width) * static_cast<size_t>(height);
        if (width <= 0 || height <= 0 || grid_free.size() != n) throw py::value_error("from_grid: free must have one byte a cell");
        std::vector<char> ok(n);
        for (size_t c = 0; c < n; ++c) ok[c] = grid_free[c] != 0;
        std::vector<char> open(ok);
        for (int o : obstacles) {
            if (o < 0 || static_cast<size_t>(o) >= n) throw py::value_error("from_grid: an obstacle outside the grid");
            open[static_cast<size_t>(o)] = 0;
        }
        NativeDomain d;
        d.n = static_cast<int>(n);
        d.free.assign(open.begin(), open.end());
        d.off.reserve(n + 1);
        d.mv.reserve(n * 3);
        d.off.push_back(0);
        for (int c = 0; c < d.n; ++c) {
            if (ok[static_cast<size_t>(c)]) {
                int r = c / width, q = c % width;
                if (r > 0 && open[static_cast<size_t>(c - width)]) d.mv.push_back(c - width);
                if (q + 1 < width && open[static_cast<size_t>(c + 1)]) d.mv.push_back(c + 1);
                if (r + 1 < height && open[static_cast<size_t>(c + width)]) d.mv.push_back(c + width);
                if (q > 0 && open[static_cast<size_t>(c - 1)]) d.mv.push_back(c - 1);
            }
            d.mv.push_back(c);
            d.off.push_back(static_cast<int>(d.mv.size()));
        }
        return d;
    }
    std::vector<int> moves_of(int c) const {
        if (c < 0 || c >= n) throw py::value_error("moves_of: a cell outside the domain");
        return std::vector<int>(mv.begin() + off[c], mv.begin() + off[c + 1]);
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

    // add(old, -1) then add(now, 1), touching only the entries in which the two paths differ (a re-planned path
    // mostly keeps its old cells; the kept table moves from node to node by such replacements).
    void replace(const std::vector<int>& old, const std::vector<int>& now) {
        if (old.empty() || now.empty()) {
            add(old, -1);
            add(now, 1);
            return;
        }
        i64 nn = n;
        size_t lo = old.size() - 1, ln = now.size() - 1, common = std::min(lo, ln);
        size_t t = 0;
        while (t < common && old[t] == now[t]) ++t;  // vertices (t < last) and moves (1 <= t < last) shared
        for (size_t k = t; k < lo; ++k) {
            bump(vertex, vertex_key(nn, static_cast<i64>(k), old[k]), -1);
            if (k && old[k] != old[k - 1]) bump(edge, edge_key(nn, static_cast<i64>(k), old[k - 1], old[k]), -1);
        }
        if (lo && old[lo] != old[lo - 1] && (lo < t || lo > ln || now[lo] != old[lo] || now[lo - 1] != old[lo - 1] || lo != ln))
            bump(edge, edge_key(nn, static_cast<i64>(lo), old[lo - 1], old[lo]), -1);
        for (size_t k = t; k < ln; ++k) {
            bump(vertex, vertex_key(nn, static_cast<i64>(k), now[k]), 1);
            if (k && now[k] != now[k - 1]) bump(edge, edge_key(nn, static_cast<i64>(k), now[k - 1], now[k]), 1);
        }
        if (ln && now[ln] != now[ln - 1] && (ln < t || ln > lo || now[ln] != old[ln] || now[ln - 1] != old[ln - 1] || lo != ln))
            bump(edge, edge_key(nn, static_cast<i64>(ln), now[ln - 1], now[ln]), 1);
        if (lo != ln || old[lo] != now[ln]) {
            auto& ho = hold[old[lo]];
            auto it = std::find(ho.begin(), ho.end(), static_cast<i64>(lo));
            if (it == ho.end()) throw py::value_error("removing a path that is not in the conflict table");
            ho.erase(it);
            hold[now[ln]].push_back(static_cast<i64>(ln));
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
        if (excluded) c -= own(*excluded, u, v, t);
        return c;
    }

    // The table without one of its paths, for the search that re-plans that path's agent: count() leaves out
    // what the path adds (the same numbers as taking it out with add(path, -1) and putting it back after, which
    // rehashed both tables twice per child node). nullptr: every path counts.
    const std::vector<int>* excluded = nullptr;
    // what add(path, 1) contributed to count(u, v, t)
    static i64 own(const std::vector<int>& path, int u, int v, i64 t) {
        i64 last = static_cast<i64>(path.size()) - 1;
        if (last < 0) return 0;
        i64 c = 0;
        if (t < last ? path[static_cast<size_t>(t)] == v : path[static_cast<size_t>(last)] == v) ++c;  // vertex/hold
        if (u != v && t >= 1 && t <= last && path[static_cast<size_t>(t - 1)] == v && path[static_cast<size_t>(t)] == u)
            ++c;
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

  private:
    FlatMap own_v_, own_e_, own_b_;  // the constraint sets of a space made from vectors

  public:
    const FlatMap *vc, *ec, *bf;  // the sets the searches test: its own, or tables the caller keeps
    const std::vector<i64>* h;

    Space(NativeDomain& d, int s, int g, const std::vector<i64>& vertex, const std::vector<i64>& edge,
          const std::vector<std::pair<int, i64>>& block_from, i64 goal_min_t, i64 t_static)
        : dom(d), start(s), goal(g), gmin(goal_min_t), ts(t_static), own_v_(vertex.size()), own_e_(edge.size()),
          own_b_(block_from.size()), vc(&own_v_), ec(&own_e_), bf(&own_b_), h(&d.h(g)) {
        for (i64 k : vertex) own_v_.set(k, 1);
        for (i64 k : edge) own_e_.set(k, 1);
        for (auto& cb : block_from) own_b_.set(cb.first, cb.second);
    }
    // A space over tables the caller keeps and fills (prioritized planning's growing reservations: no copy of
    // their keys per search); they must outlive the space.
    Space(NativeDomain& d, int s, int g, const FlatMap& vertex, const FlatMap& edge, const FlatMap& block_from,
          i64 goal_min_t, i64 t_static)
        : dom(d), start(s), goal(g), gmin(goal_min_t), ts(t_static), own_v_(1), own_e_(1), own_b_(1), vc(&vertex),
          ec(&edge), bf(&block_from), h(&d.h(g)) {}
    Space(const Space&) = delete;
    Space& operator=(const Space&) = delete;

    i64 block(int v) const {
        const i64* p = bf->find(v);
        return p ? *p : INF;
    }

    // AgentSpace.successors: the moves from c arriving at t1 that no constraint forbids, in domain order.
    template <class F> void successors(int c, i64 t1, F f) const {
        i64 nn = dom.n;
        i64 base = t1 * nn;
        i64 ebase = (base + c) * nn;
        const FlatMap& v_ = *vc;
        const FlatMap& e_ = *ec;
        bool any_v = v_.size() > 0, any_e = e_.size() > 0, any_b = bf->size() > 0;
        for (int k = dom.off[c]; k < dom.off[c + 1]; ++k) {
            int v = dom.mv[k];
            if (any_v && v_.contains(base + v)) continue;
            if (any_b && block(v) <= t1) continue;
            if (any_e && e_.contains(ebase + v)) continue;
            f(v);
        }
    }

    bool trivial_infeasible() const {
        const i64* p = bf->find(start);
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
    // the seconds left (0 once passed), or -1 for no deadline: how a search called from here takes it
    double remaining() const {
        if (!on) return -1.0;
        double left = std::chrono::duration<double>(end - std::chrono::steady_clock::now()).count();
        return left > 0 ? left : 0.0;
    }
};

static inline std::vector<int> rebuild_path(const FlatMap& parent, i64 key, i64 n) {
    std::vector<int> out;
    while (key >= 0) {
        out.push_back(static_cast<int>(key % n));
        key = *parent.find(key);
    }
    std::reverse(out.begin(), out.end());
    return out;
}

// The open lists of A* and focal A*: a heap entry (a, b, -t, cell) packed into one 128-bit unsigned integer, a
// and b in the high word, -t (as 2^32-1-t) and the cell in the low one, so that comparing two keys as integers is
// comparing the tuples lexicographically. Half the bytes of a four-field entry and one comparison instead of four: the heap was
// a quarter of CBS's time on warehouse-10-20-10-2-1. Every field fits in 32 bits (a search stops long before 2^31
// steps or conflicts); pack() checks it.
using Key = unsigned __int128;
static inline Key pack(i64 a, i64 b, i64 t, int cell) {
    if ((a | b | t) >> 31) throw std::overflow_error("native search: a value beyond 2^31 in an open-list key");
    uint64_t hi = (static_cast<uint64_t>(a) << 32) | static_cast<uint64_t>(b);
    uint64_t lo = ((0xFFFFFFFFULL - static_cast<uint64_t>(t)) << 32) | static_cast<uint32_t>(cell);
    return (static_cast<Key>(hi) << 64) | lo;
}
static inline i64 key_a(Key k) { return static_cast<i64>(static_cast<uint64_t>(k >> 64) >> 32); }
static inline i64 key_b(Key k) { return static_cast<i64>(static_cast<uint64_t>(k >> 64) & 0xFFFFFFFFULL); }
static inline i64 key_time(Key k) { return static_cast<i64>(0xFFFFFFFFULL - (static_cast<uint64_t>(k) >> 32)); }
static inline int key_cell(Key k) { return static_cast<int>(static_cast<uint64_t>(k) & 0xFFFFFFFFULL); }
struct KeyHeap : std::priority_queue<Key, std::vector<Key>, std::greater<Key>> {
    void clear() { c.clear(); }  // keeps the vector's capacity for the next search
};

// ---- the low level as the high level calls it (lowlevel.cpp) ----------------------------------------------
// A search's outcome: status code, path (empty unless SOLVED), cost, lower bound, expansions, table bytes.
struct LLResult {
    int status;
    std::vector<int> path;
    i64 cost, lb, expanded;
    size_t bytes;
};
LLResult astar_core(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                    const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                    i64 goal_min_t, i64 t_static, const NativeCAT* cat, i64 max_expansions, double deadline_s);
// astar_core over a space the caller made (Space's second constructor)
LLResult astar_space(const Space& sp, const NativeCAT* cat, i64 max_expansions, double deadline_s);
LLResult focal_core(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                    const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                    i64 goal_min_t, i64 t_static, double w, const NativeCAT* cat, i64 max_expansions,
                    double deadline_s);
bool mdd_levels(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from, i64 cost,
                std::vector<std::vector<int>>& levels);
bool mdd_singletons(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                    const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from, i64 cost,
                    std::vector<int>& single);

// corridor reasoning's searches (reasoning.py): the earliest arrival at `target` under the constraints with the
// consistent heuristic h (INF: none), and static distances to `target` not passing through `avoid`
i64 first_arrival_core(NativeDomain& dom, int start, int target, const std::vector<i64>& vertex,
                       const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                       i64 t_static, const i64* h, const std::vector<int>& avoid,
                       const std::vector<int>& no_entry_from);
std::vector<i64> dist_avoiding(NativeDomain& dom, int target, const std::vector<int>& avoid);
// WDG's edge-weighted minimum vertex cover (wdg.min_vertex_cover): edges (a, b, weight)
i64 min_vertex_cover(const std::vector<std::tuple<int, int, i64>>& edges, int exact_max);

// ---- conflicts (conflicts.py's tuples: kind, a, b, t, u, v) ------------------------------------------------
enum { VERTEX = 0, EDGE = 1, TARGET = 2 };
using Conflict = std::tuple<int, int, int, i64, int, int>;
void pair_conflicts_into(int a, const std::vector<int>& pa, int b, const std::vector<int>& pb, bool first,
                         std::vector<Conflict>& out);
std::vector<Conflict> all_conflicts(const std::vector<std::vector<int>>& paths, i64 n);
