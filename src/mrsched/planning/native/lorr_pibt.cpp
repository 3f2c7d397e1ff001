// The native part of mrsched's LoRR planner (src/mrsched/lorr/): breadth-first distance tables into the shared
// uint16 cache, and the rotation PIBT's inheritance step with the actions it gives, a port of
// src/mrsched/lorr/pibt.py (RotationPIBT.targets and the rest of RotationPIBT.plan after the ranking) that returns
// identical actions. tests/lorr/test_native.py runs both on the same problems and compares every step.
//
// The grid is the lorr Grid's neighbour table: nbr (N + 1, 4) int32, the node one step in heading 0 east,
// 1 south, 2 west, 3 north, N (the sentinel) where blocked; node N is its own neighbour.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace py = pybind11;

namespace lorr {

using i64 = long long;
constexpr int FORWARD = 0, CLOCKWISE = 1, COUNTER = 2, WAIT = 3;  // mrsched.lorr.rules
constexpr int STAY = 4;                                            // mrsched.lorr.pibt.STAY
constexpr uint16_t UNREACHABLE = 65535;                            // mrsched.lorr.distances.UNREACHABLE

using Nbr = py::array_t<int32_t, py::array::c_style | py::array::forcecast>;
using I64s = py::array_t<i64, py::array::c_style | py::array::forcecast>;

static int nodes_of(const Nbr& nbr) {
    if (nbr.ndim() != 2 || nbr.shape(1) != 4 || nbr.shape(0) < 1)
        throw py::value_error("nbr must be an (N + 1) x 4 neighbour table");
    return static_cast<int>(nbr.shape(0)) - 1;
}

// tables[rows[k]] = steps from every node to goals[k] (UNREACHABLE where it cannot be reached, and at the
// sentinel); breadth-first over nbr. tables: the cache's (R, N + 1) uint16 array, written in place; rows distinct.
static void bfs_tables(const Nbr& nbr, const I64s& goals, py::array_t<uint16_t, py::array::c_style> tables,
                       const I64s& rows, int threads) {
    const int n = nodes_of(nbr);
    if (tables.ndim() != 2 || tables.shape(1) != n + 1) throw py::value_error("tables must be R x (N + 1)");
    if (!tables.writeable()) throw py::value_error("tables must be writeable");
    if (goals.size() != rows.size()) throw py::value_error("as many rows as goals");
    const i64 r_max = tables.shape(0);
    const i64 k_max = goals.size();
    const int32_t* nb = nbr.data();
    const i64* g = goals.data();
    const i64* rw = rows.data();
    for (i64 k = 0; k < k_max; ++k) {
        if (g[k] < 0 || g[k] >= n) throw py::value_error("goal " + std::to_string(g[k]) + " is not a node");
        if (rw[k] < 0 || rw[k] >= r_max) throw py::value_error("row " + std::to_string(rw[k]) + " out of range");
    }
    {
        std::vector<char> used(static_cast<size_t>(r_max), 0);
        for (i64 k = 0; k < k_max; ++k) {
            if (used[rw[k]]) throw py::value_error("row " + std::to_string(rw[k]) + " given twice");
            used[rw[k]] = 1;
        }
    }
    uint16_t* base = tables.mutable_data();
    auto work = [=](i64 first, i64 step) {
        std::vector<int32_t> queue(static_cast<size_t>(n) + 1);
        for (i64 k = first; k < k_max; k += step) {
            uint16_t* d = base + rw[k] * static_cast<i64>(n + 1);
            std::fill(d, d + n + 1, UNREACHABLE);
            int32_t head = 0, tail = 0;
            d[g[k]] = 0;
            queue[tail++] = static_cast<int32_t>(g[k]);
            while (head < tail) {
                int32_t v = queue[head++];
                uint16_t next = d[v] + 1;
                if (next == UNREACHABLE) continue;  // farther than uint16 counts: left unreachable
                const int32_t* w = nb + 4 * static_cast<i64>(v);
                for (int h = 0; h < 4; ++h) {
                    int32_t u = w[h];
                    if (u != n && d[u] == UNREACHABLE) {
                        d[u] = next;
                        queue[tail++] = u;
                    }
                }
            }
        }
    };
    py::gil_scoped_release free_gil;
    // distinct rows on up to `threads` threads (one for few goals); each table is the same whoever computes it
    i64 workers = std::max<i64>(1, std::min<i64>(threads, k_max / 16));
    std::vector<std::thread> pool;
    for (i64 w = 1; w < workers; ++w) pool.emplace_back(work, w, workers);
    work(0, workers);
    for (auto& t : pool) t.join();
}

// the action that turns heading k towards d: d == k forward, d clockwise of k (or opposite) clockwise, else counter
static inline int turn_to(int k, int d) {
    if (d == k) return FORWARD;
    if (d == (k + 1) % 4 || d == (k + 2) % 4) return CLOCKWISE;
    return COUNTER;
}

struct Inheritance {  // RotationPIBT.targets
    const int32_t* nb;
    int n_nodes;
    const i64* pos;
    const i64* cand;
    const i64* cand_pushed;
    std::vector<int> occ, reserved;
    std::vector<i64> nxt;

    bool solve(int i, bool pushed) {
        const i64 here = pos[i];
        const i64* cs = (pushed ? cand_pushed : cand) + 5 * static_cast<i64>(i);
        for (int q = 0; q < 5; ++q) {
            const i64 c = cs[q];
            const i64 v = c == STAY ? here : nb[4 * here + c];
            if (v == n_nodes || reserved[v] != -1) continue;
            const int j = occ[v];
            if (j != -1 && j != i && nxt[j] == here) continue;  // j moves into i's cell: a swap
            reserved[v] = i;
            nxt[i] = v;
            if (j != -1 && j != i && nxt[j] == -1 && !solve(j, true)) {
                reserved[v] = -1;
                nxt[i] = -1;
                continue;
            }
            return true;
        }
        return false;
    }
};

struct Chain {  // RotationPIBT.plan's `stands`: a forward move stands if the robot ahead leaves its cell too
    std::vector<int> ahead;  // robot in the target cell of a forward mover (-1: none); -2: not a forward mover
    std::vector<signed char> ok;  // -1 unknown, 0 no, 1 yes (or provisionally yes)

    bool stands(int i) {
        if (ok[i] != -1) return ok[i] == 1;
        ok[i] = 1;  // provisional: a cycle of forward moves all move
        const int j = ahead[i];
        const bool yes = j == -1 || (ahead[j] != -2 && stands(j));
        ok[i] = yes ? 1 : 0;
        return yes;
    }
};

// Actions (rules.ACTIONS codes) for robots at `nodes` facing `headings`, given each robot's candidate order
// (n x 5, best first: 0..3 the neighbour in that heading, 4 stay), its order when pushed, and the robots by
// priority, highest first.
static py::array_t<int8_t> pibt_actions(const Nbr& nbr, const I64s& nodes, const I64s& headings, const I64s& cand,
                                        const I64s& cand_pushed, const I64s& order) {
    const int n_nodes = nodes_of(nbr);
    const i64 n = nodes.size();
    if (headings.size() != n || order.size() != n) throw py::value_error("one heading and one rank per robot");
    if (cand.ndim() != 2 || cand.shape(0) != n || cand.shape(1) != 5 || cand_pushed.ndim() != 2 ||
        cand_pushed.shape(0) != n || cand_pushed.shape(1) != 5)
        throw py::value_error("cand and cand_pushed must be n x 5");
    const i64* pos = nodes.data();
    const i64* h = headings.data();
    const i64* c0 = cand.data();
    const i64* c1 = cand_pushed.data();
    const i64* ord = order.data();
    for (i64 i = 0; i < n; ++i) {
        if (pos[i] < 0 || pos[i] >= n_nodes) throw py::value_error("a robot is not on a node");
        if (h[i] < 0 || h[i] > 3) throw py::value_error("a heading is not 0..3");
        if (ord[i] < 0 || ord[i] >= n) throw py::value_error("order must be a permutation of the robots");
        for (int q = 0; q < 5; ++q)
            if (c0[5 * i + q] < 0 || c0[5 * i + q] > 4 || c1[5 * i + q] < 0 || c1[5 * i + q] > 4)
                throw py::value_error("candidates must be 0..4");
    }
    py::array_t<int8_t> out(n);
    int8_t* act = out.mutable_data();
    {
        py::gil_scoped_release free_gil;
        Inheritance inh{nbr.data(), n_nodes, pos, c0, c1, std::vector<int>(n_nodes + 1, -1),
                        std::vector<int>(n_nodes + 1, -1), std::vector<i64>(n, -1)};
        for (i64 i = 0; i < n; ++i) inh.occ[pos[i]] = static_cast<int>(i);
        for (i64 k = 0; k < n; ++k) {
            const int i = static_cast<int>(ord[k]);
            if (inh.nxt[i] == -1 && !inh.solve(i, false)) {
                inh.reserved[pos[i]] = i;  // a root can always keep its cell; kept as a guard
                inh.nxt[i] = pos[i];
            }
        }
        const int32_t* nb = nbr.data();
        Chain chain{std::vector<int>(n, -2), std::vector<signed char>(n, -1)};
        for (i64 i = 0; i < n; ++i) {
            const i64 here = pos[i], to = inh.nxt[i];
            const int k = static_cast<int>(h[i]);
            const bool moving = to != here;
            int want;
            if (moving) {
                want = 0;
                while (want < 4 && nb[4 * here + want] != to) ++want;
                if (want == 4) want = 0;  // np.argmax of no match (cannot happen: a target is a neighbour)
            } else {
                want = static_cast<int>(c0[5 * i]);
                if (want == STAY) want = k;
            }
            int a = turn_to(k, want);
            if (!moving && a == FORWARD) a = WAIT;
            act[i] = static_cast<int8_t>(a);
            if (a == FORWARD) chain.ahead[i] = inh.occ[to];
        }
        for (i64 i = 0; i < n; ++i)
            if (act[i] == FORWARD && !chain.stands(static_cast<int>(i))) act[i] = WAIT;
    }
    return out;
}

}  // namespace lorr

void register_lorr(py::module_& m) {
    using namespace lorr;
    m.attr("LORR_UNREACHABLE") = static_cast<int>(UNREACHABLE);
    m.def("lorr_bfs_tables", &bfs_tables, py::arg("nbr"), py::arg("goals"), py::arg("tables"), py::arg("rows"),
          py::arg("threads") = 2);
    m.def("lorr_pibt_actions", &pibt_actions, py::arg("nbr"), py::arg("nodes"), py::arg("headings"),
          py::arg("cand"), py::arg("cand_pushed"), py::arg("order"));
}
