// The native low level of mrsched's planners: space-time A*, focal A*, the conflict table, MDD construction (full
// and singleton levels), conflict detection, corridor reasoning's searches and WDG's vertex cover.
//
// The shared pieces (the hash map FlatMap, the domain, the conflict table, an agent's constraint space Space,
// the heap entry) are small inline classes in lowlevel.h, which highlevel.cpp (the CBS/ECBS high level) includes
// too, so the successor loop and the hash probes inline into every search of either file; this file has the
// searches and the module's registration. Its sections follow the Python modules they port, in order:
// lowlevel.py, space.py, conflicts.py, reasoning.py's searches, wdg.py's vertex cover.
//
// A line-for-line port of src/mrsched/planning/lowlevel.py and space.py (AgentSpace.successors, AgentSpace.mdd):
// the same integer encodings (vertex t*n+c, move (t*n+u)*n+v), the same successor order (neighbours, then
// waiting), the same heap keys ((f, conflicts, -t, cell) for A*, (conflicts, f, -t, cell) for FOCAL, unique per
// state, so the pop order is a total order) and the same float arithmetic for the focal bound. The two engines
// therefore return identical paths; tests/planning checks it on every instance. See docs/planning.md "Native
// engine" for the data layout, what crosses the Python boundary and how memory is bounded.
#include "lowlevel.h"

#include <cstdlib>
#ifdef __linux__
#include <sys/mman.h>
#endif

// setup.py compiles in the sha256 of the sources it builds from (engine.source_hash); a build without it is stale.
#ifndef MRSCHED_SOURCE_SHA256
#define MRSCHED_SOURCE_SHA256 ""
#endif

// (status, path or None, cost, lb, expanded, peak bytes of the search's tables), as Python takes it
using Result = py::tuple;

static Result to_py(const LLResult& r) {
    py::object path = r.status == SOLVED ? py::object(py::cast(r.path)) : py::object(py::none());
    return py::make_tuple(r.status, path, r.cost, r.lb, r.expanded, r.bytes);
}

static LLResult result(int status, std::vector<int> path, i64 cost, i64 lb, i64 expanded, size_t bytes) {
    return LLResult{status, std::move(path), cost, lb, expanded, bytes};
}

// The tables of A* and focal A* (parents, closed states, open f counts), one set per thread, emptied by each
// search instead of made anew: a high level runs thousands of searches of similar sizes one after another, and
// fresh tables were allocated, faulted in and rehashed as they grew every time (~9 % of ECBS(1.5)'s time on
// warehouse-10-20-10-2-1 with 250 agents). The searches never run inside one another, so one set is enough.
struct Tables {
    FlatMap parent{256}, closed{256}, open_count{64};
    KeyHeap heap;  // empty between searches; its vector keeps its capacity
};
// (not inlined, here and for the other per-thread scratch: inlined, the compiler re-derived the thread-local's
// address inside the search loops, and in a shared library each derivation is a __tls_get_addr call)
__attribute__((noinline)) static Tables& tables() {
    thread_local Tables t;
    t.parent.reset();
    t.closed.reset();
    t.open_count.reset();
    t.heap.clear();  // a search that returned early left entries
    return t;
}

// ---- where a search keeps its parents and closed states ----------------------------------------------------
// A search's states are (t, cell), and every move goes from t to t + 1, so a state's parent is the cell it came
// from at t - 1. Two stores hold the same facts: FlatStore in the hash maps above (keys t*n+c, any size), and
// DenseStore in per-time arrays of n slots (one slice per time step, reused by every search of the thread and
// told apart by a search number, so nothing is cleared). The dense one is the fast one: the successors of a
// state are neighbouring slots of one slice, where the hash map scattered them over the table; it was ~30 % of
// A*'s time on warehouse-10-20-10-2-1. It is bounded (DenseSlices::MAX_BYTES); a search that would need more
// slices than that is run again on the hash maps, which gives the same result.
struct Slot {
    uint32_t pgen, cgen;  // the search that set the parent / closed the state
    int32_t pcell, cval;  // the parent's cell (-1: the start); the closed value (1 for A*, the time for focal)
};

class DenseSlices {
  public:
    static constexpr size_t MAX_BYTES = size_t(192) << 20;  // the range reserved
    static inline size_t limit = MAX_BYTES;  // the bytes a search may use (dense_slice_limit; tests lower it)
    DenseSlices() = default;
    DenseSlices(const DenseSlices&) = delete;
    DenseSlices& operator=(const DenseSlices&) = delete;
    ~DenseSlices() { release(); }
    // Starts a search on a domain of n cells: a new search number (slots of older searches read as empty).
    void begin(int n) {
        if (n != n_) {
            release();
            n_ = n;
        }
        if (++gen_ == 0) {  // the number wrapped: forget every old mark once
            std::fill(base_, base_ + ptrs_.size() * static_cast<size_t>(n_), Slot{0, 0, 0, 0});
            gen_ = 1;
        }
    }
    // Makes the slices of times 0..t exist; false if that would pass the limit.
    bool reserve(i64 t) {
        if (static_cast<i64>(ptrs_.size()) > t) return t < 0 || (static_cast<size_t>(t) + 1) * static_cast<size_t>(n_) * sizeof(Slot) <= limit;
        if (base_ == nullptr && !map()) return false;
        while (static_cast<i64>(ptrs_.size()) <= t) {
            if ((ptrs_.size() + 1) * static_cast<size_t>(n_) * sizeof(Slot) > limit) return false;
            ptrs_.push_back(base_ + ptrs_.size() * static_cast<size_t>(n_));  // zero pages until first written
        }
        return true;
    }
    Slot* const* slices() const { return ptrs_.data(); }
    uint32_t gen() const { return gen_; }
    size_t bytes() const { return ptrs_.size() * static_cast<size_t>(n_) * sizeof(Slot); }

  private:
    // One reserved range of MAX_BYTES, faulted in as it is written, in transparent huge pages where the kernel
    // allows (the slices are read at scattered places, and with 4 KB pages the TLB missed on most of them).
    bool map() {
#ifdef __linux__
        void* p = mmap(nullptr, MAX_BYTES, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
        if (p == MAP_FAILED) return false;
        madvise(p, MAX_BYTES, MADV_HUGEPAGE);
        base_ = static_cast<Slot*>(p);
#else
        base_ = static_cast<Slot*>(std::calloc(MAX_BYTES / sizeof(Slot), sizeof(Slot)));
        if (base_ == nullptr) return false;
#endif
        return true;
    }
    void release() {
        if (base_ != nullptr) {
#ifdef __linux__
            munmap(base_, MAX_BYTES);
#else
            std::free(base_);
#endif
        }
        base_ = nullptr;
        ptrs_.clear();
        gen_ = 0;
    }
    int n_ = -1;
    uint32_t gen_ = 0;
    Slot* base_ = nullptr;
    std::vector<Slot*> ptrs_;
};
__attribute__((noinline)) static DenseSlices& dense_slices() {
    thread_local DenseSlices d;
    return d;
}

struct DenseStore {
    DenseSlices& d;
    uint32_t gen;
    Slot* const* sl = nullptr;
    DenseStore(DenseSlices& slices, int n) : d(slices) {
        d.begin(n);
        gen = d.gen();
    }
    bool reach(i64 t) {  // before touching times up to t
        if (!d.reserve(t)) return false;
        sl = d.slices();
        return true;
    }
    i64 closed_at(i64 tc, int c) const {
        const Slot& x = sl[tc][c];
        return x.cgen == gen ? x.cval : -1;
    }
    void close(i64 tc, int c, i64 v) {
        Slot& x = sl[tc][c];
        x.cgen = gen;
        x.cval = static_cast<int32_t>(v);
    }
    bool add_parent(i64 t1, int v, int c) {  // false if (t1, v) has its parent already
        Slot& x = sl[t1][v];
        if (x.pgen == gen) return false;
        x.pgen = gen;
        x.pcell = c;
        return true;
    }
    std::vector<int> path(i64 t, int c) const {
        std::vector<int> out(static_cast<size_t>(t + 1));
        for (i64 k = t; k >= 0; --k) {
            out[static_cast<size_t>(k)] = c;
            c = sl[k][c].pcell;
        }
        return out;
    }
    size_t bytes() const { return d.bytes(); }
};

struct FlatStore {
    FlatMap &parent, &closed;
    i64 n;
    bool reach(i64) { return true; }
    i64 closed_at(i64 tc, int c) const {
        const i64* p = closed.find(tc * n + c);
        return p ? *p : -1;
    }
    void close(i64 tc, int c, i64 v) { closed.set(tc * n + c, v); }
    bool add_parent(i64 t1, int v, int c) { return parent.insert_new(t1 * n + v, c < 0 ? -1 : (t1 - 1) * n + c); }
    std::vector<int> path(i64 t, int c) const { return rebuild_path(parent, t * n + c, n); }
    size_t bytes() const { return parent.bytes() + closed.bytes(); }
};

// A search that ran out of dense slices (the caller runs it again on FlatStore).
static constexpr int OUT_OF_SLICES = -1;

static bool out_of_slices(const LLResult& r) { return r.status == OUT_OF_SLICES; }
static bool out_of_slices(i64 r) { return r == OUT_OF_SLICES; }

// run(store, tables) on the dense slices, and again on the hash maps if the slices ran out (the same result).
template <class Run>
static auto on_a_store(int n, Run run) {
    {
        DenseStore st(dense_slices(), n);
        auto r = run(st, tables());
        if (!out_of_slices(r)) return r;
    }
    Tables& tab = tables();
    FlatStore st{tab.parent, tab.closed, n};
    return run(st, tab);
}

template <class Store>
static LLResult astar_run(Store& st, Tables& tab, const Space& sp, const NativeCAT* cat, i64 max_expansions,
                          const Deadline& deadline) {
    const std::vector<i64>& hd = *sp.h;
    const int goal = sp.goal;
    const i64 gmin = sp.gmin, ts = sp.ts;
    KeyHeap& heap = tab.heap;
    int s = sp.start;
    if (!st.reach(0)) return result(OUT_OF_SLICES, {}, -1, INF, 0, 0);
    heap.push(pack(std::max(hd[s], gmin), 0, 0, s));
    st.add_parent(0, s, -1);
    i64 expanded = 0;
    while (!heap.empty()) {
        Key e = heap.top();
        heap.pop();
        i64 f = key_a(e), conf = key_b(e), t = key_time(e);
        int c = key_cell(e);
        i64 tc = t < ts ? t : ts;
        if (st.closed_at(tc, c) >= 0) continue;
        if (c == goal && t >= gmin) return result(SOLVED, st.path(t, c), t, t, expanded, st.bytes());
        st.close(tc, c, 1);
        ++expanded;
        if (expanded >= max_expansions) return result(EXPANSION_BUDGET, {}, -1, f, expanded, st.bytes());
        if (!(expanded & 1023) && deadline.expired()) return result(TIMEOUT, {}, -1, f, expanded, st.bytes());
        i64 t1 = t + 1, tc1 = t1 < ts ? t1 : ts;
        if (!st.reach(t1)) return result(OUT_OF_SLICES, {}, -1, f, expanded, st.bytes());
        sp.successors(c, t1, [&](int v) {
            i64 hv = hd[v];  // the same three tests as lowlevel.py, cheapest first; the parent probed once
            if (hv >= INF || st.closed_at(tc1, v) >= 0) return;
            if (!st.add_parent(t1, v, c)) return;
            if (gmin - t1 > hv) hv = gmin - t1;
            heap.push(pack(t1 + hv, cat ? conf + cat->count(c, v, t1) : 0, t1, v));
        });
    }
    return result(INFEASIBLE, {}, -1, INF, expanded, st.bytes());
}

LLResult astar_core(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                    const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                    i64 goal_min_t, i64 t_static, const NativeCAT* cat, i64 max_expansions, double deadline_s) {
    Space sp(dom, start, goal, vertex, edge, block_from, goal_min_t, t_static);
    return astar_space(sp, cat, max_expansions, deadline_s);
}

LLResult astar_space(const Space& sp, const NativeCAT* cat, i64 max_expansions, double deadline_s) {
    if (sp.trivial_infeasible()) return result(INFEASIBLE, {}, -1, INF, 0, 0);
    Deadline deadline(deadline_s);
    return on_a_store(sp.dom.n,
                      [&](auto& st, Tables& tab) { return astar_run(st, tab, sp, cat, max_expansions, deadline); });
}

template <class Store>
static LLResult focal_run(Store& st, Tables& tab, const Space& sp, double w, const NativeCAT* cat,
                          i64 max_expansions, const Deadline& deadline) {
    const std::vector<i64>& hd = *sp.h;
    const int goal = sp.goal;
    const i64 gmin = sp.gmin, ts = sp.ts;
    int s = sp.start;
    i64 f0 = std::max(hd[s], gmin);
    FlatMap& open_count = tab.open_count;
    if (!st.reach(0)) return result(OUT_OF_SLICES, {}, -1, INF, 0, 0);
    open_count.set(f0, 1);
    std::unordered_map<i64, std::vector<Key>> pending;
    KeyHeap& focal = tab.heap;
    focal.push(pack(0, f0, 0, s));
    st.add_parent(0, s, -1);
    i64 fmin = f0;
    i64 bound = static_cast<i64>(w * static_cast<double>(fmin) + 1e-9);
    i64 expanded = 0;
    while (!focal.empty()) {
        Key e = focal.top();
        focal.pop();
        i64 conf = key_a(e), f = key_b(e), t = key_time(e);
        int c = key_cell(e);
        if (c == goal && t >= gmin) return result(SOLVED, st.path(t, c), t, fmin, expanded, st.bytes());
        *open_count.find(f) -= 1;
        i64 tc = t < ts ? t : ts;
        i64 prev = st.closed_at(tc, c);
        if (prev < 0 || t < prev) {
            st.close(tc, c, t);
            ++expanded;
            if (expanded >= max_expansions) return result(EXPANSION_BUDGET, {}, -1, fmin, expanded, st.bytes());
            if (!(expanded & 1023) && deadline.expired()) return result(TIMEOUT, {}, -1, fmin, expanded, st.bytes());
            i64 t1 = t + 1, tc1 = t1 < ts ? t1 : ts;
            if (!st.reach(t1)) return result(OUT_OF_SLICES, {}, -1, fmin, expanded, st.bytes());
            sp.successors(c, t1, [&](int v) {
                i64 hv = hd[v];
                if (hv >= INF) return;
                i64 pc = st.closed_at(tc1, v);
                if (pc >= 0 && pc <= t1) return;
                if (!st.add_parent(t1, v, c)) return;
                if (gmin - t1 > hv) hv = gmin - t1;
                i64 f1 = t1 + hv;
                Key en = pack(cat ? conf + cat->count(c, v, t1) : 0, f1, t1, v);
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
                for (Key en : it->second) focal.push(en);
                pending.erase(it);
            }
            bound = new_bound;
        }
    }
    return result(INFEASIBLE, {}, -1, INF, expanded, st.bytes());
}

LLResult focal_core(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                    const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                    i64 goal_min_t, i64 t_static, double w, const NativeCAT* cat, i64 max_expansions,
                    double deadline_s) {
    Space sp(dom, start, goal, vertex, edge, block_from, goal_min_t, t_static);
    if (sp.trivial_infeasible()) return result(INFEASIBLE, {}, -1, INF, 0, 0);
    Deadline deadline(deadline_s);
    return on_a_store(dom.n,
                      [&](auto& st, Tables& tab) { return focal_run(st, tab, sp, w, cat, max_expansions, deadline); });
}

// AgentSpace.mdd in one flat buffer: level t's cells are cells[off[t] .. off[t+1]), in the order they were found,
// and alive[k] says whether cells[k] stays in the MDD after the backward pass. Per-thread buffers, reused by every
// call (a high level builds an MDD per child node: the vectors of each level were a tenth of CBS's time).
struct MddFlat {
    std::vector<int> cells;
    std::vector<size_t> off;
    std::vector<char> alive;
};

// mark[v] == stamp: v is in the level being built (each level takes a stamp never used before, so nothing is
// cleared); after[] is left all zero; flat: the buffers of mdd_levels and mdd_singletons
struct MddScratch {
    std::vector<uint64_t> mark;
    std::vector<char> after;
    uint64_t stamp = 0;
    MddFlat levels, singles;
};
__attribute__((noinline)) static MddScratch& mdd_scratch() {
    thread_local MddScratch s;
    return s;
}

static bool mdd_flat(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                     const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from, i64 cost,
                     MddFlat& m) {
    Space sp(dom, start, goal, vertex, edge, block_from, 0, 0);
    const std::vector<i64>& hd = *sp.h;
    MddScratch& sc = mdd_scratch();
    std::vector<uint64_t>& mark = sc.mark;
    std::vector<char>& after = sc.after;
    uint64_t stamp = sc.stamp;
    if (mark.size() < static_cast<size_t>(dom.n)) {
        mark.assign(static_cast<size_t>(dom.n), 0);
        after.assign(static_cast<size_t>(dom.n), 0);
    }
    m.cells.assign(1, start);
    m.off.assign({0, 1});
    for (i64 t = 1; t <= cost; ++t) {
        i64 rem = cost - t;
        uint64_t level = ++stamp;
        for (size_t k = m.off[t - 1], e = m.off[t]; k < e; ++k) {
            int c = m.cells[k];
            sp.successors(c, t, [&](int v) {
                if (mark[v] != level && hd[v] <= rem) {
                    mark[v] = level;
                    m.cells.push_back(v);
                }
            });
        }
        m.off.push_back(m.cells.size());
    }
    sc.stamp = stamp;
    size_t last = m.off[cost];
    if (std::find(m.cells.begin() + static_cast<std::ptrdiff_t>(last), m.cells.end(), goal) == m.cells.end()) return false;
    m.cells.resize(last + 1);
    m.cells[last] = goal;
    m.off[cost + 1] = last + 1;
    m.alive.assign(m.cells.size(), 1);
    for (i64 t = cost - 1; t >= 0; --t) {
        size_t b1 = m.off[t + 1], e1 = m.off[t + 2];
        for (size_t k = b1; k < e1; ++k)
            if (m.alive[k]) after[m.cells[k]] = 1;
        for (size_t k = m.off[t]; k < b1; ++k) {
            bool ok = false;
            sp.successors(m.cells[k], t + 1, [&](int v) { ok = ok || after[v]; });
            m.alive[k] = ok;
        }
        for (size_t k = b1; k < e1; ++k) after[m.cells[k]] = 0;
    }
    return true;
}

// AgentSpace.mdd: per time step the cells on some path of exactly `cost` steps (false if there is none).
bool mdd_levels(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from, i64 cost,
                std::vector<std::vector<int>>& levels) {
    MddFlat& m = mdd_scratch().levels;
    levels.clear();
    if (!mdd_flat(dom, start, goal, vertex, edge, block_from, cost, m)) return false;
    levels.resize(static_cast<size_t>(cost + 1));
    for (i64 t = 0; t <= cost; ++t)
        for (size_t k = m.off[t]; k < m.off[t + 1]; ++k)
            if (m.alive[k]) levels[static_cast<size_t>(t)].push_back(m.cells[k]);
    return true;
}

// The MDD's singleton levels only (cell, or -1 where a level has more than one cell); false if there is no MDD.
// All that conflict classification needs.
bool mdd_singletons(NativeDomain& dom, int start, int goal, const std::vector<i64>& vertex,
                    const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from, i64 cost,
                    std::vector<int>& single) {
    MddFlat& m = mdd_scratch().singles;
    single.clear();
    if (!mdd_flat(dom, start, goal, vertex, edge, block_from, cost, m)) return false;
    single.assign(static_cast<size_t>(cost + 1), -1);
    for (i64 t = 0; t <= cost; ++t) {
        int only = -1, alive = 0;
        for (size_t k = m.off[t]; k < m.off[t + 1] && alive < 2; ++k)
            if (m.alive[k]) {
                only = m.cells[k];
                ++alive;
            }
        if (alive == 1) single[static_cast<size_t>(t)] = only;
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
    std::vector<int> single;
    if (!mdd_singletons(dom, start, goal, vertex, edge, block_from, cost, single)) return py::bytes("", 0);
    std::vector<int32_t> packed(single.begin(), single.end());
    return py::bytes(reinterpret_cast<const char*>(packed.data()), packed.size() * sizeof(int32_t));
}

// ---- conflicts (a port of conflicts.py: same conflicts, same order) ----------------------------------------

void pair_conflicts_into(int a, const std::vector<int>& pa, int b, const std::vector<int>& pb, bool first,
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

std::vector<Conflict> all_conflicts(const std::vector<std::vector<int>>& paths, i64 n) {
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
template <class Store>
static i64 first_arrival_run(Store& st, Tables& tab, const Space& sp, const i64* h, const std::vector<char>& bad,
                             const std::vector<char>& inside) {
    const int target = sp.goal;
    const i64 ts = sp.ts;
    KeyHeap& heap = tab.heap;  // (f, t, cell): any order gives the same earliest time
    if (!st.reach(0)) return OUT_OF_SLICES;
    heap.push(pack(h[sp.start], 0, 0, sp.start));
    while (!heap.empty()) {
        Key e = heap.top();
        heap.pop();
        i64 t = key_b(e);
        int c = key_cell(e);
        if (c == target) return t;
        i64 tc = t < ts ? t : ts;
        if (st.closed_at(tc, c) >= 0) continue;
        st.close(tc, c, 1);
        i64 t1 = t + 1;
        if (!st.reach(t1)) return OUT_OF_SLICES;
        bool from_inside = inside[c];
        sp.successors(c, t1, [&](int v) {
            if (bad[v] || (v == target && from_inside)) return;
            if (h[v] < INF) heap.push(pack(t1 + h[v], t1, 0, v));
        });
    }
    return INF;
}

// The earliest time the agent (start, constraints) can be at `target`: space-time A* on the consistent heuristic
// `h`, never entering a cell of `avoid`, never stepping into `target` from a cell of `no_entry_from`; states from
// t_static on are merged, so an exhausted search means INF. The value is the optimum, whatever the tie-breaking.
// `h_obj`: None for the domain's own distances to `target`, a buffer of int64 (array('q'), read in place, not
// copied: a table is 8 bytes a cell), or any sequence of ints.
i64 first_arrival_core(NativeDomain& dom, int start, int target, const std::vector<i64>& vertex,
                       const std::vector<i64>& edge, const std::vector<std::pair<int, i64>>& block_from,
                       i64 t_static, const i64* h, const std::vector<int>& avoid,
                       const std::vector<int>& no_entry_from) {
    if (start == target) return 0;
    if (h[start] >= INF) return INF;
    Space sp(dom, start, target, vertex, edge, block_from, 0, t_static);
    std::vector<char> bad(dom.n, 0), inside(dom.n, 0);
    for (int c : avoid) bad[c] = 1;
    for (int c : no_entry_from) inside[c] = 1;
    return on_a_store(dom.n, [&](auto& st, Tables& tab) { return first_arrival_run(st, tab, sp, h, bad, inside); });
}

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
    return first_arrival_core(dom, start, target, vertex, edge, block_from, t_static, h, avoid, no_entry_from);
}

// Static distances to `target` not passing through `avoid` (BFS; INF where unreachable), as packed int64 bytes
// (Python wraps them in an array('q'), which first_arrival reads without copying).
static py::bytes dist_avoiding_bytes(NativeDomain& dom, int target, const std::vector<int>& avoid);
std::vector<i64> dist_avoiding(NativeDomain& dom, int target, const std::vector<int>& avoid) {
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

i64 min_vertex_cover(const std::vector<std::tuple<int, int, i64>>& edges, int exact_max) {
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
void register_highlevel(py::module_& m);  // highlevel.cpp: the CBS/ECBS high level
void register_lifelong(py::module_& m);  // lifelong.cpp: distance tables carried across lifelong calls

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
        .def_static("from_grid", &NativeDomain::from_grid, py::arg("width"), py::arg("height"), py::arg("free"),
                    py::arg("obstacles"))
        .def_readonly("n", &NativeDomain::n)
        .def("moves_of", &NativeDomain::moves_of, py::arg("cell"))
        .def("dist", &NativeDomain::dist_py, py::arg("goal"))
        .def("cached_tables", &NativeDomain::cached_tables);
    py::class_<NativeCAT>(m, "NativeCAT")
        .def(py::init<int>(), py::arg("n"))
        .def_readonly("n", &NativeCAT::n)
        .def("add", &NativeCAT::add, py::arg("path"), py::arg("sign") = 1)
        .def("count", &NativeCAT::count, py::arg("u"), py::arg("v"), py::arg("t"))
        .def("replace", &NativeCAT::replace, py::arg("old"), py::arg("new"))
        .def(
            "count_without",
            [](NativeCAT& cat, const std::vector<int>& path, int u, int v, i64 t) {
                cat.excluded = &path;
                i64 c = cat.count(u, v, t);
                cat.excluded = nullptr;
                return c;
            },
            py::arg("path"), py::arg("u"), py::arg("v"), py::arg("t"))
        .def("load", &NativeCAT::load);
    m.def(
        "astar",
        [](NativeDomain& d, int s, int g, const std::vector<i64>& vx, const std::vector<i64>& ed,
           const std::vector<std::pair<int, i64>>& bf, i64 gmin, i64 ts, const NativeCAT* cat, i64 maxe,
           double dl) { return to_py(astar_core(d, s, g, vx, ed, bf, gmin, ts, cat, maxe, dl)); },
        py::arg("dom"), py::arg("start"), py::arg("goal"), py::arg("vertex"), py::arg("edge"),
        py::arg("block_from"), py::arg("goal_min_t"), py::arg("t_static"), py::arg("cat").none(true),
        py::arg("max_expansions"), py::arg("deadline_s"));
    m.def(
        "focal_astar",
        [](NativeDomain& d, int s, int g, const std::vector<i64>& vx, const std::vector<i64>& ed,
           const std::vector<std::pair<int, i64>>& bf, i64 gmin, i64 ts, double w, const NativeCAT* cat, i64 maxe,
           double dl) { return to_py(focal_core(d, s, g, vx, ed, bf, gmin, ts, w, cat, maxe, dl)); },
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
    m.def(
        "dense_slice_limit",
        [](py::object bytes) {
            size_t old = DenseSlices::limit;
            if (!bytes.is_none()) DenseSlices::limit = std::min(bytes.cast<size_t>(), DenseSlices::MAX_BYTES);
            return old;
        },
        py::arg("bytes").none(true) = py::none(),
        "The bytes of per-time slices a search may use before it runs on the hash maps instead (the same result); "
        "returns the previous limit. Tests lower it to run the hash-map path.");
    m.def("mdd", &mdd, py::arg("dom"), py::arg("start"), py::arg("goal"), py::arg("vertex"), py::arg("edge"),
          py::arg("block_from"), py::arg("cost"));
    register_pibt(m);
    register_lorr(m);
    register_highlevel(m);
    register_lifelong(m);
    m.def("mdd_singles", &mdd_singles, py::arg("dom"), py::arg("start"), py::arg("goal"), py::arg("vertex"),
          py::arg("edge"), py::arg("block_from"), py::arg("cost"));
}
