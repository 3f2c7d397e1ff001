// The native PIBT and LaCAM of mrsched: a port of src/mrsched/planning/pibt.py (PIBTCore, pibt_solve) and
// src/mrsched/planning/lacam.py (lacam_solve) that returns identical plans, plus the distance tables they share.
//
// Identical, not just equivalent: the same candidate order (the cell, then its neighbours in the grid's order,
// sorted stably by distance plus a draw of Python's random.Random(0) -- reimplemented here, MT19937 seeded by
// init_by_array as CPython does), the same priority arithmetic in doubles (compiled with -ffp-contract=off), the
// same recursion and the same LaCAM* swap operation, the same depth-first high level with re-insertion of known
// configurations. tests/planning/test_engines.py compares both engines' plans and counters.
//
// Memory: one distance table per goal cell, over the grid's free cells only (2 bytes a free cell when the grid has
// fewer than 65,535 free cells, else 4), a breadth-first search grown lazily as far as it is asked about and shared
// by every search on the same PIBTGrid through shared pointers; the grid keeps at most `max_tables` of them cached (least recently used out),
// a search holds the ones its agents need. A LaCAM node keeps its configuration, priorities and order
// (16 bytes an agent); constraint nodes are 16 bytes each.

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <sys/mman.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <new>
#include <cstdint>
#include <deque>
#include <list>
#include <memory>
#include <string>
#include <thread>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

namespace py = pybind11;

namespace pibt {

using i64 = long long;
static const int32_t UNREACHABLE = 2147483647;  // mrsched.world.grid.UNREACHABLE (numpy int32 max)

// ---- Python's random.Random(seed).random(): MT19937 with CPython's seeding ---------------------------------
class PyRandom {
  public:
    explicit PyRandom(uint64_t seed) {
        std::vector<uint32_t> key;
        if (seed == 0) key.push_back(0);
        while (seed) {
            key.push_back(static_cast<uint32_t>(seed & 0xffffffffULL));
            seed >>= 32;
        }
        init_by_array(key);
    }
    double random() {
        uint32_t a = next() >> 5, b = next() >> 6;
        return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0);
    }

  private:
    static constexpr int N = 624, M = 397;
    uint32_t mt_[N];
    int index_ = N;
    void init_genrand(uint32_t s) {
        mt_[0] = s;
        for (int i = 1; i < N; ++i) mt_[i] = 1812433253U * (mt_[i - 1] ^ (mt_[i - 1] >> 30)) + static_cast<uint32_t>(i);
        index_ = N;
    }
    void init_by_array(const std::vector<uint32_t>& key) {
        init_genrand(19650218U);
        int i = 1, j = 0;
        int len = static_cast<int>(key.size());
        for (int k = (N > len ? N : len); k; --k) {
            mt_[i] = (mt_[i] ^ ((mt_[i - 1] ^ (mt_[i - 1] >> 30)) * 1664525U)) + key[j] + static_cast<uint32_t>(j);
            ++i;
            ++j;
            if (i >= N) {
                mt_[0] = mt_[N - 1];
                i = 1;
            }
            if (j >= len) j = 0;
        }
        for (int k = N - 1; k; --k) {
            mt_[i] = (mt_[i] ^ ((mt_[i - 1] ^ (mt_[i - 1] >> 30)) * 1566083941U)) - static_cast<uint32_t>(i);
            ++i;
            if (i >= N) {
                mt_[0] = mt_[N - 1];
                i = 1;
            }
        }
        mt_[0] = 0x80000000U;
    }
    uint32_t next() {
        static const uint32_t mag01[2] = {0x0U, 0x9908b0dfU};
        uint32_t y;
        if (index_ >= N) {
            int kk = 0;
            for (; kk < N - M; ++kk) {
                y = (mt_[kk] & 0x80000000U) | (mt_[kk + 1] & 0x7fffffffU);
                mt_[kk] = mt_[kk + M] ^ (y >> 1) ^ mag01[y & 0x1U];
            }
            for (; kk < N - 1; ++kk) {
                y = (mt_[kk] & 0x80000000U) | (mt_[kk + 1] & 0x7fffffffU);
                mt_[kk] = mt_[kk + (M - N)] ^ (y >> 1) ^ mag01[y & 0x1U];
            }
            y = (mt_[N - 1] & 0x80000000U) | (mt_[0] & 0x7fffffffU);
            mt_[N - 1] = mt_[M - 1] ^ (y >> 1) ^ mag01[y & 0x1U];
            index_ = 0;
        }
        y = mt_[index_++];
        y ^= (y >> 11);
        y ^= (y << 7) & 0x9d2c5680U;
        y ^= (y << 15) & 0xefc60000U;
        y ^= (y >> 18);
        return y;
    }
};

// pibt._tiebreak: Knuth's multiplicative hash of the agent as a fraction in [0, 1)
static inline double tiebreak(i64 agent) {
    uint64_t x = (static_cast<uint64_t>(agent) * 2654435761ULL) % 4294967296ULL;
    return static_cast<double>(x) / 4294967296.0;
}

// ---- the grid and its shared per-goal distance tables ---------------------------------------------------------
// A table is a breadth-first search from its goal over the free cells, run lazily: it is grown a layer at a time
// only until the cell asked for has its distance (PIBT asks about the cells around an agent, which nears its goal,
// so about half a map's cells are ever reached on random instances), and it keeps only its last layer to go on.
// Tables of one grid all have one size, so they live in fixed-size blocks carved from large slabs (advised for
// transparent huge pages where the system has them: thousands of tables read at random cost far fewer TLB misses)
// and go back to the slab's free list when their last holder drops them.
class TablePool {
  public:
    explicit TablePool(size_t bytes) : block_((std::max<size_t>(bytes, 1) + 63) & ~static_cast<size_t>(63)) {}
    ~TablePool() {
        for (void* s : slabs_) std::free(s);
    }
    TablePool(const TablePool&) = delete;
    TablePool& operator=(const TablePool&) = delete;
    void* get() {
        if (free_.empty()) grow();
        void* p = free_.back();
        free_.pop_back();
        return p;
    }
    void put(void* p) { free_.push_back(p); }

  private:
    static constexpr size_t HUGE_PAGE = 2u << 20, SLAB = 32u << 20;
    size_t block_;
    std::vector<void*> slabs_, free_;
    void grow() {
        size_t per = std::max<size_t>(1, SLAB / block_);
        size_t bytes = (per * block_ + HUGE_PAGE - 1) / HUGE_PAGE * HUGE_PAGE;
        void* s = std::aligned_alloc(HUGE_PAGE, bytes);
        if (s == nullptr) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
        madvise(s, bytes, MADV_HUGEPAGE);  // a hint: without huge pages the tables work the same
#endif
        slabs_.push_back(s);
        char* base = static_cast<char*>(s);
        for (size_t i = per; i-- > 0;) free_.push_back(base + i * block_);
    }
};

struct Table {
    uint16_t* d16 = nullptr;    // narrow grids; 0xFFFF: not reached (yet)
    int32_t* d32 = nullptr;     // wide grids; UNREACHABLE: not reached (yet)
    std::vector<int> frontier;  // free-cell indices at distance `radius`
    int32_t radius = 0;
    bool complete = false;      // the search is over: a cell not reached is unreachable
    const int32_t* ext = nullptr;  // a table kept by Python (int32 per cell, e.g. Grid.dist), read in place
    std::shared_ptr<TablePool> pool;
    Table() = default;
    Table(const Table&) = delete;
    Table& operator=(const Table&) = delete;
    ~Table() {
        if (pool) pool->put(d16 != nullptr ? static_cast<void*>(d16) : static_cast<void*>(d32));
    }
};
using TablePtr = std::shared_ptr<Table>;

class PIBTGrid {
  public:
    int n;
    std::vector<int> off, nb;     // neighbours of cell c: nb[off[c] .. off[c+1]) in the grid's order
    std::vector<int> fidx;        // cell -> index among the free cells (-1: a wall)
    std::vector<int> foff, fnb;   // the same adjacency over free-cell indices (the searches' inner loop)
    int nfree = 0;
    bool wide = false;

    PIBTGrid(const std::vector<std::vector<int>>& neighbors, const std::vector<int>& is_free, size_t max_tables)
        : n(static_cast<int>(neighbors.size())), fidx(neighbors.size(), -1), cap_(max_tables) {
        if (is_free.size() != neighbors.size()) throw py::value_error("PIBTGrid: one free flag per cell");
        off.reserve(n + 1);
        off.push_back(0);
        for (int c = 0; c < n; ++c) {
            for (int v : neighbors[c]) {
                if (v < 0 || v >= n) throw py::value_error("PIBTGrid: a neighbour outside the grid");
                nb.push_back(v);
            }
            off.push_back(static_cast<int>(nb.size()));
            if (is_free[c]) fidx[c] = nfree++;
        }
        foff.reserve(nfree + 1);
        foff.push_back(0);
        for (int c = 0; c < n; ++c) {
            if (fidx[c] < 0) continue;
            for (int k = off[c]; k < off[c + 1]; ++k)
                if (fidx[nb[k]] >= 0) fnb.push_back(fidx[nb[k]]);
            foff.push_back(static_cast<int>(fnb.size()));
        }
        wide = nfree >= 0xFFFF;
        pool_ = std::make_shared<TablePool>(static_cast<size_t>(std::max(nfree, 1)) * (wide ? 4 : 2));
    }

    // The table to `goal` (cached, least recently used dropped beyond the cap; holders keep theirs alive).
    TablePtr table(int goal) {
        auto it = cache_.find(goal);
        if (it != cache_.end()) {
            lru_.splice(lru_.begin(), lru_, it->second.second);
            return it->second.first;
        }
        auto t = std::make_shared<Table>();
        void* block = pool_->get();
        t->pool = pool_;
        if (wide) {
            t->d32 = static_cast<int32_t*>(block);
            std::fill(t->d32, t->d32 + nfree, UNREACHABLE);
        } else {
            t->d16 = static_cast<uint16_t*>(block);
            std::fill(t->d16, t->d16 + nfree, static_cast<uint16_t>(0xFFFF));
        }
        int g = (0 <= goal && goal < n) ? fidx[goal] : -1;
        if (g >= 0) {
            set(*t, g, 0);
            t->frontier.push_back(g);
        } else {
            t->complete = true;
        }
        lru_.push_front(goal);
        cache_.emplace(goal, std::make_pair(t, lru_.begin()));
        while (cache_.size() > cap_ && !lru_.empty()) {
            cache_.erase(lru_.back());
            lru_.pop_back();
        }
        return t;
    }

    // The distance from cell `c` to the table's goal (UNREACHABLE if there is no way), growing the search if needed.
    inline int32_t at(Table& t, int c) {
        if (t.ext != nullptr) return t.ext[c];
        int i = fidx[c];
        if (i < 0) return UNREACHABLE;
        int32_t v = get(t, i);
        if (v != UNREACHABLE || t.complete) return v;
        grow(t, i);
        return get(t, i);
    }

    std::vector<int32_t> dist_py(int goal) {
        TablePtr t = table(goal);
        grow(*t, -1);
        std::vector<int32_t> out(n);
        for (int c = 0; c < n; ++c) out[c] = at(*t, c);
        return out;
    }
    size_t cached_tables() const { return cache_.size(); }
    size_t table_bytes() const { return static_cast<size_t>(nfree) * (wide ? 4 : 2); }

  private:
    size_t cap_;
    std::shared_ptr<TablePool> pool_;
    std::list<int> lru_;
    std::unordered_map<int, std::pair<TablePtr, std::list<int>::iterator>> cache_;
    std::vector<int> next_;

    inline int32_t get(const Table& t, int i) const {
        if (wide) return t.d32[i];
        uint16_t v = t.d16[i];
        return v == 0xFFFF ? UNREACHABLE : static_cast<int32_t>(v);
    }
    inline void set(Table& t, int i, int32_t d) {
        if (wide)
            t.d32[i] = d;
        else
            t.d16[i] = static_cast<uint16_t>(d);
    }
    // Grow the search a layer at a time until free cell `target` is reached (-1: to the end).
    void grow(Table& t, int target) { grow(t, target, next_); }

  public:
    // The same with the caller's scratch vector: distinct tables may grow on distinct threads at once (the state
    // a table reaches depends only on how far it is grown, not on who grows it or in which order).
    void grow_to_cell(Table& t, int c, std::vector<int>& scratch) {
        if (t.ext != nullptr || c < 0 || c >= n || fidx[c] < 0) return;
        grow(t, fidx[c], scratch);
    }

  private:
    void grow(Table& t, int target, std::vector<int>& next_) {
        while (!t.complete && (target < 0 || get(t, target) == UNREACHABLE)) {
            next_.clear();
            int32_t d = t.radius + 1;
            for (int c : t.frontier)
                for (int k = foff[c]; k < foff[c + 1]; ++k) {
                    int v = fnb[k];
                    if (get(t, v) == UNREACHABLE) {
                        set(t, v, d);
                        next_.push_back(v);
                    }
                }
            t.frontier.assign(next_.begin(), next_.end());
            t.radius = d;
            if (t.frontier.empty()) {
                t.complete = true;
                std::vector<int>().swap(t.frontier);
            }
        }
    }
};

// ---- PIBTCore.step: one PIBT step for all agents -------------------------------------------------------------
class Core {
  public:
    i64 expanded = 0;

    Core(PIBTGrid& g, uint64_t seed)
        : g_(g), rnd_(seed), occ_now_(g.n, -1), occ_next_(g.n, -1), blocked_(g.n, 0), taken_(g.n, 0) {}

    // Next cells of the agents at `cur` (`order`: priority order, highest first), into `nxt`; false if the
    // `fixed` moves are inconsistent. `goals` non-null: LaCAM*'s swap operation on.
    bool step(const std::vector<int>& cur, const std::vector<Table*>& dist, const std::vector<int>& order,
              const std::vector<std::pair<int, int>>& fixed, const std::vector<int>* goals, std::vector<int>& nxt) {
        size_t n = cur.size();
        cur_ = &cur;
        dist_ = &dist;
        goals_ = goals;
        nxt_ = &nxt;
        nxt.assign(n, -1);
        for (size_t a = 0; a < n; ++a) occ_now_[cur[a]] = static_cast<int>(a);
        bool ok = true;
        for (const auto& av : fixed) {
            int a = av.first, v = av.second;
            int b = occ_now_[v];
            if (occ_next_[v] >= 0 || blocked_[v] || (b >= 0 && b != a && nxt[b] == cur[a])) {
                ok = false;  // two agents in one cell, a blocked cell, or a swap
                break;
            }
            nxt[a] = v;
            occ_next_[v] = a;
        }
        if (ok) {
            for (const auto& av : fixed) taken_[av.second] = 1;
            for (int a : order) {
                if (nxt[a] < 0 && !pibt(a) && taken_[cur[a]]) {
                    ok = false;  // it must stay, but a constrained agent moves into its cell
                    break;
                }
            }
            for (const auto& av : fixed) taken_[av.second] = 0;
        }
        for (size_t a = 0; a < n; ++a) {  // reset the touched cells
            occ_now_[cur[a]] = -1;
            if (nxt[a] >= 0) occ_next_[nxt[a]] = -1;
        }
        return ok;
    }

    void set_blocked(const std::vector<int>& cells, char value) {
        for (int c : cells)
            if (0 <= c && c < g_.n) blocked_[c] = value;
    }

  private:
    PIBTGrid& g_;
    PyRandom rnd_;
    std::vector<int> occ_now_, occ_next_;
    std::vector<char> blocked_, taken_;
    const std::vector<int>* cur_ = nullptr;
    const std::vector<Table*>* dist_ = nullptr;
    const std::vector<int>* goals_ = nullptr;
    std::vector<int>* nxt_ = nullptr;

    inline int32_t d(int agent, int c) { return g_.at(*(*dist_)[agent], c); }

    bool pibt(int a) {
        ++expanded;
        const std::vector<int>& cur = *cur_;
        std::vector<int>& nxt = *nxt_;
        int here = cur[a];
        // candidates: the cell, then its neighbours; sorted stably by distance plus a seeded draw
        int cands[8];
        double keys[8];
        int k = 0;
        cands[k] = here;
        keys[k] = static_cast<double>(d(a, here)) + rnd_.random();
        ++k;
        for (int j = g_.off[here]; j < g_.off[here + 1] && k < 8; ++j) {
            cands[k] = g_.nb[j];
            keys[k] = static_cast<double>(d(a, g_.nb[j])) + rnd_.random();
            ++k;
        }
        for (int i = 1; i < k; ++i) {  // insertion sort: stable, as list.sort
            int c = cands[i];
            double key = keys[i];
            int j = i - 1;
            while (j >= 0 && key < keys[j]) {
                cands[j + 1] = cands[j];
                keys[j + 1] = keys[j];
                --j;
            }
            cands[j + 1] = c;
            keys[j + 1] = key;
        }
        int swap = goals_ != nullptr ? swap_agent(a, cands[0]) : -1;
        if (swap >= 0) std::reverse(cands, cands + k);  // step back and pull the other agent along
        for (int i = 0; i < k; ++i) {
            int v = cands[i];
            int o = occ_now_[v];
            if (occ_next_[v] >= 0 || blocked_[v] || (o >= 0 && o != a && nxt[o] == here)) continue;
            occ_next_[v] = a;
            nxt[a] = v;
            if (o >= 0 && o != a && nxt[o] < 0 && !pibt(o)) continue;  // o stays at v; try the next cell
            if (i == 0 && swap >= 0 && nxt[swap] < 0 && occ_next_[here] < 0) {
                nxt[swap] = here;
                occ_next_[here] = swap;
            }
            return true;
        }
        nxt[a] = here;
        occ_next_[here] = a;
        return false;
    }

    // --- LaCAM*'s swap operation (PIBTCore._open_nbrs, _degree, _swap_required, _swap_possible, _swap_agent) ---
    int degree(int v) {
        int out = 0;
        for (int j = g_.off[v]; j < g_.off[v + 1]; ++j)
            if (!blocked_[g_.nb[j]]) ++out;
        return out;
    }

    std::pair<int, int> open_nbrs(int v, int prev) {
        int count = 0, other = -1;
        for (int j = g_.off[v]; j < g_.off[v + 1]; ++j) {
            int u = g_.nb[j];
            if (u == prev || blocked_[u]) continue;
            int b = occ_now_[u];
            if (b >= 0 && goals_ != nullptr && (*goals_)[b] == u && degree(u) == 1) continue;
            ++count;
            other = u;
        }
        return {count, other};
    }

    bool swap_required(int pusher, int puller, int v_pusher, int v_puller) {
        int steps = 0;
        while (d(pusher, v_puller) < d(pusher, v_pusher) && steps < 10000) {
            auto [count, other] = open_nbrs(v_puller, v_pusher);
            if (count >= 2) return false;  // a fork: they can pass there without swapping
            if (count <= 0) break;
            v_pusher = v_puller;
            v_puller = other;
            ++steps;
        }
        return d(puller, v_pusher) < d(puller, v_puller) &&
               (d(pusher, v_pusher) == 0 || d(pusher, v_puller) < d(pusher, v_pusher));
    }

    bool swap_possible(int v_pusher, int v_puller) {
        int origin = v_pusher;
        int steps = 0;
        while (v_puller != origin && steps < 10000) {
            auto [count, other] = open_nbrs(v_puller, v_pusher);
            if (count >= 2) return true;
            if (count <= 0) return false;
            v_pusher = v_puller;
            v_puller = other;
            ++steps;
        }
        return false;
    }

    int swap_agent(int a, int best) {
        int here = (*cur_)[a];
        if (best == here) return -1;
        const std::vector<int>& nxt = *nxt_;
        int b = occ_now_[best];
        if (b >= 0 && nxt[b] < 0 && swap_required(a, b, here, best) && swap_possible(best, here)) return b;
        for (int j = g_.off[here]; j < g_.off[here + 1]; ++j) {  // clear the way for an agent behind us
            int u = g_.nb[j];
            int o = occ_now_[u];
            if (o < 0 || u == best || blocked_[u]) continue;
            if (swap_required(o, a, here, best) && swap_possible(best, here)) return o;
        }
        return -1;
    }
};

// ---- the lifelong PIBTPlanner's step (pibt.PIBTPlanner.plan): its own core and draws, Python's tables ---------
class Stepper {
  public:
    Stepper(PIBTGrid& g, uint64_t seed) : g_(g), core_(g, seed) {}

    // PIBTCore.step(cur, dist, order, goals=goals) with `blocked` cells blocked for this step; `dist`: one int32
    // buffer per agent indexed by cell (memoryviews of the grid's tables or of detour tables).
    std::vector<int> step(const std::vector<int>& cur, const py::list& dist, const std::vector<int>& order,
                          const std::vector<int>& goals, const std::vector<int>& blocked) {
        size_t n = cur.size();
        if (dist.size() != n || goals.size() != n || order.size() != n)
            throw py::value_error("Stepper.step: one table, goal and rank per agent");
        for (size_t a = 0; a < n; ++a)
            if (cur[a] < 0 || cur[a] >= g_.n || goals[a] < 0 || goals[a] >= g_.n || order[a] < 0 ||
                order[a] >= static_cast<int>(n))
                throw py::value_error("Stepper.step: a cell outside the grid or a rank out of range");
        std::vector<py::buffer_info> views;
        views.reserve(n);
        while (ext_.size() < n) ext_.emplace_back();
        std::vector<Table*> tabs(n);
        for (size_t a = 0; a < n; ++a) {
            views.push_back(py::reinterpret_borrow<py::buffer>(dist[a]).request());
            const py::buffer_info& v = views.back();
            if (v.itemsize != 4 || v.ndim != 1 || v.shape[0] < g_.n || v.strides[0] != 4)
                throw py::value_error("Stepper.step: a distance table is not a contiguous int32 table of the grid");
            ext_[a].ext = static_cast<const int32_t*>(v.ptr);
            tabs[a] = &ext_[a];
        }
        core_.set_blocked(blocked, 1);
        std::vector<int> nxt;
        try {
            core_.step(cur, tabs, order, {}, &goals, nxt);
        } catch (...) {
            core_.set_blocked(blocked, 0);
            throw;
        }
        core_.set_blocked(blocked, 0);
        for (size_t a = 0; a < n; ++a) ext_[a].ext = nullptr;
        return nxt;
    }
    i64 expanded() const { return core_.expanded; }

  private:
    PIBTGrid& g_;
    Core core_;
    std::deque<Table> ext_;
};

// ---- the one-shot solvers --------------------------------------------------------------------------------------
struct Clock {
    std::chrono::steady_clock::time_point end;
    bool on;
    explicit Clock(double seconds)
        : end(std::chrono::steady_clock::now() +
              std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                  std::chrono::duration<double>(seconds < 0 ? 0 : seconds))),
          on(seconds >= 0) {}
    bool expired() const { return on && std::chrono::steady_clock::now() >= end; }
};

// (status, paths or None, lower bound, high-level expanded, high-level generated, low-level expanded, reason)
using Outcome = py::tuple;

static Outcome outcome(const char* status, py::object paths, i64 lb, i64 high, i64 generated, i64 low,
                       const std::string& reason) {
    return py::make_tuple(status, paths, lb, high, generated, low, reason);
}

// Grow every agent's table until its start has its distance, the distinct tables split over the machine's cores
// (at most 4 threads; one below 256 agents). The same tables as growing them one by one.
static void grow_in_parallel(PIBTGrid& g, const std::vector<int>& starts, const std::vector<Table*>& dist) {
    size_t n = starts.size();
    std::unordered_map<Table*, size_t> slot;
    std::vector<Table*> tables;
    std::vector<std::vector<int>> cells;  // the start cells each distinct table must reach
    for (size_t a = 0; a < n; ++a) {
        auto it = slot.find(dist[a]);
        if (it == slot.end()) {
            it = slot.emplace(dist[a], tables.size()).first;
            tables.push_back(dist[a]);
            cells.emplace_back();
        }
        cells[it->second].push_back(starts[a]);
    }
    unsigned hw = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
    unsigned workers = n < 256 ? 1u : hw;
    auto work = [&](unsigned k) {
        std::vector<int> scratch;
        for (size_t i = k; i < tables.size(); i += workers)
            for (int c : cells[i]) g.grow_to_cell(*tables[i], c, scratch);
    };
    if (workers == 1) {
        work(0);
        return;
    }
    py::gil_scoped_release free_gil;
    std::vector<std::thread> pool;
    for (unsigned k = 1; k < workers; ++k) pool.emplace_back(work, k);
    work(0);
    for (auto& t : pool) t.join();
}

// pibt.goal_distances: each agent's table; the first agent whose goal is out of reach, or -1
static int tables_for(PIBTGrid& g, const std::vector<int>& starts, const std::vector<int>& goals,
                      std::vector<TablePtr>& hold, std::vector<Table*>& dist, i64& lb) {
    size_t n = starts.size();
    if (goals.size() != n) throw py::value_error("as many goals as starts");
    for (size_t a = 0; a < n; ++a)
        if (starts[a] < 0 || starts[a] >= g.n || goals[a] < 0 || goals[a] >= g.n)
            throw py::value_error("a start or goal outside the grid");
    hold.reserve(n);
    dist.reserve(n);
    for (size_t a = 0; a < n; ++a) {
        hold.push_back(g.table(goals[a]));
        dist.push_back(hold.back().get());
    }
    grow_in_parallel(g, starts, dist);
    lb = 0;
    for (size_t a = 0; a < n; ++a) {
        int32_t x = g.at(*dist[a], starts[a]);
        if (x == UNREACHABLE) return static_cast<int>(a);
        lb += x;
    }
    return -1;
}

// The agents' paths as Python lists; one int object per cell, shared by every path (a 10,000-agent plan of 500
// steps is then 40 MB of list slots, not 180 MB of ints as well).
static py::list paths_of(const std::vector<const std::vector<int>*>& configs, size_t n, int cells) {
    std::vector<py::object> cell(cells);
    py::list out(n);
    for (size_t a = 0; a < n; ++a) {
        py::list p(configs.size());
        for (size_t t = 0; t < configs.size(); ++t) {
            int c = (*configs[t])[a];
            if (!cell[c]) cell[c] = py::int_(c);
            p[t] = cell[c];
        }
        out[a] = std::move(p);
    }
    return out;
}

// pibt.pibt_solve: repeated PIBT steps until every agent stands on its goal.
static Outcome pibt_solve(PIBTGrid& g, const std::vector<int>& starts, const std::vector<int>& goals,
                          i64 max_steps, double deadline_s) {
    Clock clock(deadline_s);
    size_t n = starts.size();
    std::vector<TablePtr> hold;
    std::vector<Table*> dist;
    i64 lb = 0;
    int bad = tables_for(g, starts, goals, hold, dist, lb);
    if (bad >= 0)
        return outcome("infeasible", py::none(), -1, 0, 0, 0,
                       "agent " + std::to_string(bad) + ": goal unreachable from its start");
    Core core(g, 0);
    std::vector<std::vector<int>> history{starts};
    std::vector<double> elapsed(n, 0.0), tie(n), key(n);
    for (size_t a = 0; a < n; ++a) tie[a] = tiebreak(static_cast<i64>(a));
    std::vector<int> order(n), nxt;
    i64 steps = 0;
    for (;;) {
        const std::vector<int>& cur = history.back();
        bool done = true;
        for (size_t a = 0; a < n && done; ++a) done = cur[a] == goals[a];
        if (done) break;
        if (steps >= max_steps || clock.expired()) {
            bool timed_out = clock.expired();
            return outcome(timed_out ? "timeout" : "node_budget", py::none(), lb, steps, 0, core.expanded,
                           "not all agents at their goals after " + std::to_string(steps) +
                               " PIBT steps (PIBT is incomplete; try lacam)");
        }
        for (size_t a = 0; a < n; ++a) {
            elapsed[a] = cur[a] == goals[a] ? 0.0 : elapsed[a] + 1.0;
            key[a] = elapsed[a] + tie[a];
            order[a] = static_cast<int>(a);
        }
        std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return key[x] > key[y]; });
        core.step(cur, dist, order, {}, &goals, nxt);
        history.push_back(nxt);
        ++steps;
    }
    std::vector<const std::vector<int>*> configs;
    for (const auto& c : history) configs.push_back(&c);
    return outcome("solved", paths_of(configs, n, g.n), lb, steps, 0, core.expanded, "");
}

struct Constraint {  // lacam._Constraint: agent `who` goes to `where` next, on top of `parent`
    int parent, who, where, depth;
};

struct Node {  // lacam._Node
    std::vector<int> config;
    int parent;
    std::vector<double> priority;
    std::vector<int> order;
    std::deque<int> tree;
};

struct ConfigHash {
    size_t operator()(const std::vector<int>& c) const {
        uint64_t h = 1469598103934665603ULL;
        for (int x : c) h = (h ^ static_cast<uint32_t>(x)) * 1099511628211ULL;
        return static_cast<size_t>(h ^ (h >> 29));
    }
};

// lacam.lacam_solve: LaCAM's depth-first search over configurations, successors generated lazily by PIBT.
static Outcome lacam_solve(PIBTGrid& g, const std::vector<int>& starts, const std::vector<int>& goals,
                           i64 max_nodes, double deadline_s) {
    Clock clock(deadline_s);
    size_t n = starts.size();
    std::vector<TablePtr> hold;
    std::vector<Table*> dist;
    i64 lb = 0;
    int bad = tables_for(g, starts, goals, hold, dist, lb);
    if (bad >= 0)
        return outcome("infeasible", py::none(), -1, 0, 0, 0,
                       "agent " + std::to_string(bad) + ": goal unreachable from its start");
    {
        std::vector<char> s(g.n, 0), t(g.n, 0);
        for (size_t a = 0; a < n; ++a) {
            if (s[starts[a]] || t[goals[a]])
                return outcome("infeasible", py::none(), -1, 0, 0, 0, "two agents share a start or a goal cell");
            s[starts[a]] = t[goals[a]] = 1;
        }
    }
    Core core(g, 0);
    std::vector<double> tie(n);
    for (size_t a = 0; a < n; ++a) tie[a] = tiebreak(static_cast<i64>(a));
    std::vector<Node> nodes;
    std::vector<Constraint> cons{{-1, -1, -1, 0}};
    auto make_node = [&](std::vector<int> config, int parent, std::vector<double> priority) {
        Node nd;
        nd.config = std::move(config);
        nd.parent = parent;
        nd.priority = std::move(priority);
        nd.order.resize(n);
        for (size_t a = 0; a < n; ++a) nd.order[a] = static_cast<int>(a);
        const std::vector<double>& p = nd.priority;
        std::stable_sort(nd.order.begin(), nd.order.end(), [&](int x, int y) { return p[x] > p[y]; });
        nd.tree.push_back(0);
        nodes.push_back(std::move(nd));
        return static_cast<int>(nodes.size() - 1);
    };
    {
        std::vector<double> pr(n);
        double size = static_cast<double>(std::max(1, g.n));
        for (size_t a = 0; a < n; ++a)
            pr[a] = static_cast<double>(g.at(*dist[a], starts[a])) / size + tie[a] * 1e-3;
        make_node(starts, -1, std::move(pr));
    }
    std::unordered_map<std::vector<int>, int, ConfigHash> explored;
    explored.emplace(starts, 0);
    std::vector<int> open{0};
    i64 generated = 1, expanded = 0;
    std::vector<int> nxt;
    std::vector<std::pair<int, int>> fixed;
    while (!open.empty()) {
        if (clock.expired())
            return outcome("timeout", py::none(), lb, expanded, generated, core.expanded, "deadline reached");
        if (generated >= max_nodes)
            return outcome("node_budget", py::none(), lb, expanded, generated, core.expanded,
                           std::to_string(max_nodes) + " high-level nodes");
        int id = open.back();
        if (nodes[id].config == goals) {
            std::vector<const std::vector<int>*> configs;
            for (int x = id; x >= 0; x = nodes[x].parent) configs.push_back(&nodes[x].config);
            std::reverse(configs.begin(), configs.end());
            return outcome("solved", paths_of(configs, n, g.n), lb, expanded, generated, core.expanded, "");
        }
        if (nodes[id].tree.empty()) {
            open.pop_back();
            continue;
        }
        ++expanded;
        int low = nodes[id].tree.front();
        nodes[id].tree.pop_front();
        Constraint lc = cons[low];
        if (lc.depth < static_cast<int>(n)) {  // lazily add the next agent's possible moves as constraints
            int i = nodes[id].order[lc.depth];
            int here = nodes[id].config[i];
            cons.push_back({low, i, here, lc.depth + 1});
            nodes[id].tree.push_back(static_cast<int>(cons.size() - 1));
            for (int j = g.off[here]; j < g.off[here + 1]; ++j) {
                cons.push_back({low, i, g.nb[j], lc.depth + 1});
                nodes[id].tree.push_back(static_cast<int>(cons.size() - 1));
            }
        }
        fixed.clear();
        for (int c = low; c >= 0 && cons[c].parent >= 0; c = cons[c].parent) fixed.emplace_back(cons[c].who, cons[c].where);
        std::reverse(fixed.begin(), fixed.end());
        if (!core.step(nodes[id].config, dist, nodes[id].order, fixed, &goals, nxt)) continue;
        auto seen = explored.find(nxt);
        if (seen != explored.end()) {
            open.push_back(seen->second);  // LaCAM*'s re-insertion: resume from the known configuration
            continue;
        }
        std::vector<double> pr(n);
        const std::vector<double>& pp = nodes[id].priority;
        for (size_t a = 0; a < n; ++a) {
            double p = nxt[a] == goals[a] ? 0.0 : pp[a] + 1.0;
            pr[a] = p > 0 ? p : tie[a] * 1e-3;
        }
        int child = make_node(nxt, id, std::move(pr));
        explored.emplace(nodes[child].config, child);
        open.push_back(child);
        ++generated;
    }
    return outcome("infeasible", py::none(), lb, expanded, generated, core.expanded,
                   "every reachable configuration explored");
}

// ---- the plan validator (conflicts.validate's checks; Python words the findings) ------------------------------
// A finding is (code, k, t, x, y, z): 0 empty path (agent index k); 1 wrong start; 2 wrong goal; 3 a cell x that
// is not free at t; 4 an obstacle x at t; 5 a jump x -> y at t; 6 a vertex conflict at t of agents x and k at
// cell y; 7 a swap at t of agents x and k over y <-> z. In the reference's order.
using Finding = std::tuple<int, int, i64, i64, i64, i64>;

static std::vector<Finding> validate(PIBTGrid& g, const std::vector<int>& starts, const std::vector<int>& goals,
                                     bool check_goals, const std::vector<std::vector<i64>>& paths,
                                     const std::vector<int>& obstacles) {
    std::vector<Finding> out;
    size_t m = paths.size();
    std::vector<char> obs(g.n, 0);
    for (int c : obstacles)
        if (0 <= c && c < g.n) obs[c] = 1;
    auto is_free = [&](i64 c) { return 0 <= c && c < g.n && g.fidx[c] >= 0; };
    auto adjacent = [&](i64 u, i64 v) {
        for (int k = g.off[u]; k < g.off[u + 1]; ++k)
            if (g.nb[k] == v) return true;
        return false;
    };
    for (size_t k = 0; k < m; ++k) {
        const auto& p = paths[k];
        int kk = static_cast<int>(k);
        if (p.empty()) {
            out.emplace_back(0, kk, 0, 0, 0, 0);
            continue;
        }
        if (p[0] != starts[k]) out.emplace_back(1, kk, 0, 0, 0, 0);
        if (check_goals && p.back() != goals[k]) out.emplace_back(2, kk, 0, 0, 0, 0);
        for (size_t t = 0; t < p.size(); ++t) {
            i64 c = p[t];
            if (!is_free(c)) {
                out.emplace_back(3, kk, static_cast<i64>(t), c, 0, 0);
                break;
            }
            if (obs[c]) {
                out.emplace_back(4, kk, static_cast<i64>(t), c, 0, 0);
                break;
            }
            if (t && c != p[t - 1] && !adjacent(p[t - 1], c)) {
                out.emplace_back(5, kk, static_cast<i64>(t), p[t - 1], c, 0);
                break;
            }
        }
    }
    if (!out.empty()) return out;
    size_t horizon = 0;
    for (const auto& p : paths) horizon = std::max(horizon, p.size());
    std::vector<int> owner(g.n, -1);
    std::vector<i64> stamp(g.n, -1);
    std::unordered_map<i64, int> moved;
    i64 nn = g.n;
    for (size_t t = 0; t <= horizon; ++t) {
        i64 tt = static_cast<i64>(t);
        for (size_t k = 0; k < m; ++k) {
            const auto& p = paths[k];
            i64 c = p[std::min(t, p.size() - 1)];
            if (stamp[c] == tt) {
                out.emplace_back(6, static_cast<int>(k), tt, owner[c], c, 0);
            } else {
                stamp[c] = tt;
                owner[c] = static_cast<int>(k);
            }
        }
        if (t == 0) continue;
        moved.clear();
        for (size_t k = 0; k < m; ++k) {
            const auto& p = paths[k];
            i64 u = p[std::min(t - 1, p.size() - 1)], v = p[std::min(t, p.size() - 1)];
            if (u == v) continue;
            auto it = moved.find(v * nn + u);
            if (it != moved.end()) out.emplace_back(7, static_cast<int>(k), tt, it->second, u, v);
            moved[u * nn + v] = static_cast<int>(k);
        }
    }
    return out;
}

}  // namespace pibt

void register_pibt(py::module_& m) {
    using namespace pibt;
    m.attr("UNREACHABLE") = UNREACHABLE;
    py::class_<PIBTGrid>(m, "PIBTGrid")
        .def(py::init<const std::vector<std::vector<int>>&, const std::vector<int>&, size_t>(), py::arg("neighbors"),
             py::arg("free"), py::arg("max_tables"))
        .def_readonly("n", &PIBTGrid::n)
        .def("dist", &PIBTGrid::dist_py, py::arg("goal"))
        .def("cached_tables", &PIBTGrid::cached_tables)
        .def("table_bytes", &PIBTGrid::table_bytes);
    py::class_<Stepper>(m, "PIBTStepper")
        .def(py::init<PIBTGrid&, uint64_t>(), py::arg("grid"), py::arg("seed"), py::keep_alive<1, 2>())
        .def("step", &Stepper::step, py::arg("cur"), py::arg("dist"), py::arg("order"), py::arg("goals"),
             py::arg("blocked"))
        .def_property_readonly("expanded", &Stepper::expanded);
    m.def("pibt_solve", &pibt_solve, py::arg("grid"), py::arg("starts"), py::arg("goals"), py::arg("max_steps"),
          py::arg("deadline_s"));
    m.def("lacam_solve", &lacam_solve, py::arg("grid"), py::arg("starts"), py::arg("goals"), py::arg("max_nodes"),
          py::arg("deadline_s"));
    m.def("validate", &validate, py::arg("grid"), py::arg("starts"), py::arg("goals"), py::arg("check_goals"),
          py::arg("paths"), py::arg("obstacles"));
    m.def(
        "py_random", [](uint64_t seed, int k) {
            PyRandom r(seed);
            std::vector<double> out(k);
            for (auto& x : out) x = r.random();
            return out;
        },
        py::arg("seed"), py::arg("k"));
}
