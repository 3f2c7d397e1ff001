// The native CBS/ECBS high level: a port of src/mrsched/planning/highlevel.py, cbs.py and ecbs.py for the option
// combinations listed in docs/planning.md ("Native high level"); every other combination is refused on the Python
// side (cbs.CBS.native_refusal, ecbs.ECBS.native_refusal) and runs the Python high level, never a different search.
//
// Same tie-breaking as the Python code, step by step: the root planned agent by agent against a conflict table of
// the ones before, its conflicts found pair by pair in sorted pair order; a child's conflicts = the parent's without
// the re-planned agent's, then that agent's against every other in agent order; the same conflict choice (first
// minimum of the same keys in list order), the same bypass loop, the same heap keys ((f, conflicts, id) for CBS,
// (lb, id) and (conflicts, cost, id) for ECBS, unique per node) and the same limit checks at the same points. So
// both high levels return the same paths, costs, bounds and node and expansion counts (tests/planning/
// test_engines.py).
//
// Data layout (docs/planning.md "Memory"): a node holds per agent a shared pointer to its path, its constraint set
// and its MDD's singleton levels (16 bytes each) plus its lower bound; a child copies the pointer vectors and
// replaces the re-planned agent's, so unchanged agents' paths, constraint sets and MDDs are shared with the
// parent. A constraint set is sorted vectors of keys (vertex, move), (cell, time) range constraints and a length
// constraint, with its goal_min_t and t_static computed once when it is made.

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "lowlevel.h"

namespace {

using Path = std::vector<int>;
using PathP = std::shared_ptr<const Path>;
using Single = std::vector<int>;
using SingleP = std::shared_ptr<const Single>;

// High-level statuses (mrsched.types.Status; the Python side maps them by number, HL_STATUS in cbs.py).
enum HLStatus { HL_SOLVED = 0, HL_INFEASIBLE = 1, HL_EXPANSION = 2, HL_TIMEOUT = 3, HL_NODES = 4, HL_MEMORY = 5 };

struct Cons {  // space.Constraints for one agent, immutable once made
    std::vector<i64> vertex, edge;            // sorted, unique
    std::vector<std::pair<int, i64>> block;   // sorted by cell, one entry a cell
    i64 min_arrival = 0;
    i64 gmin = 0, ts = 1;                     // AgentSpace.goal_min_t, t_static for the agent's goal

    void times(i64 n, int goal) {  // as AgentSpace.__init__ computes them
        gmin = min_arrival;
        i64 tmax = std::max<i64>(0, min_arrival - 1);
        for (i64 k : vertex) {
            i64 t = k / n, c = k % n;
            if (t > tmax) tmax = t;
            if (c == goal && t + 1 > gmin) gmin = t + 1;
        }
        for (i64 k : edge) tmax = std::max(tmax, k / n / n);
        for (auto& b : block) {
            if (b.second > tmax) tmax = b.second;
            if (b.first == goal) gmin = INF;
        }
        ts = tmax + 1;
    }
    size_t bytes() const {
        return sizeof(Cons) + (vertex.capacity() + edge.capacity()) * sizeof(i64) + block.capacity() * 16;
    }
};
using ConsP = std::shared_ptr<const Cons>;

static void insert_sorted(std::vector<i64>& v, i64 key) {
    auto it = std::lower_bound(v.begin(), v.end(), key);
    if (it == v.end() || *it != key) v.insert(it, key);
}

using Positives = std::vector<std::vector<std::pair<i64, int>>>;  // per agent, sorted (t, cell): disjoint splitting

struct Node {
    std::vector<PathP> paths;
    std::vector<ConsP> cons;
    std::vector<i64> lbs;
    std::vector<Conflict> conflicts;
    i64 cost = 0, lb = 0, h = 0, id = 0;
    std::vector<SingleP> mdds;  // nullptr: not computed yet
    std::vector<int> classes;
    bool classified = false;
    std::shared_ptr<const Positives> pos;             // nullptr: no positive constraints
    std::shared_ptr<const std::map<int, i64>> claims;  // target claims: goal cell -> time; nullptr: none
};
using NodeP = std::shared_ptr<Node>;

struct Branch {  // HighLevel._branches: (agent, kind, key, extra)
    int agent;
    char kind;  // 'v' vertex, 'e' move, 'l' length, 'b' range from a time on, 'r' not at cell key in [0, extra],
                // 'V' the vertex keys in keys (rectangle barriers)
    i64 key, extra;
    std::vector<i64> keys;
};

struct Stop {
    int status;
};
struct Infeasible {
    int agent;
};

static double rss_mb() {
    FILE* f = std::fopen("/proc/self/statm", "r");
    if (f == nullptr) return 0.0;
    long size = 0, res = 0;
    int got = std::fscanf(f, "%ld %ld", &size, &res);
    std::fclose(f);
    if (got != 2) return 0.0;
    return static_cast<double>(res) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1048576.0;
}

struct Settings {
    bool ecbs = false;
    double w = 1.0;
    i64 max_nodes = 200000, max_expansions = 20000000;
    double max_memory_mb = 1536.0, deadline_s = -1.0;
    bool target_reasoning = true, prioritize = true, bypass = true, heuristic = true, disjoint = false,
         target_first = false, target_claim = false, memo_infeasible = false, corridor = false, rectangle = false;
    int width = 1;  // the grid's width (rectangle reasoning's coordinates)
    // windowed ECBS (wecbs.WindowedECBS): only conflicts at times <= window count (-1: every conflict), and the
    // base cells are barred for every agent for all time (merged into each agent's range constraints)
    i64 window = -1;
    std::vector<int> base;  // sorted, unique
    // CBS's WDG heuristic (wdg.py): pair searches of at most wdg_nodes nodes each
    bool wdg = false;
    i64 wdg_nodes = 100;
    i64 mdd_levels_cap = 512;  // full MDDs cached for rectangle reasoning (HighLevel._mdd_levels)
    bool ees = false;  // ECBS: explicit estimation search in place of FOCAL (ECBS._search_ees, EECBS)
};

// wdg.DEAD: a node's h (and a pair's weight) when two of its agents have no joint plan
static constexpr i64 DEAD = INF;

class Search {
  public:
    // roots: a WDG pair search's (wdg.PairCBS) root constraint sets, the owner node's sets of its two agents
    // (PairCBS._space merges them into each call; here they are the sets the pair's constraints are added to)
    Search(NativeDomain& dom, std::vector<int> starts, std::vector<int> goals, const Settings& s,
           std::vector<ConsP> roots = {})
        : dom_(dom), starts_(std::move(starts)), goals_(std::move(goals)), k_(static_cast<int>(starts_.size())),
          s_(s), deadline_(s.deadline_s), cat_(dom.n), roots_(std::move(roots)) {}

    py::tuple run() {
        NodeP found;
        std::string reason;
        double lb = 0.0;
        int status = solve(found, lb, reason);
        return out(status, found, lb, reason);
    }

    // HighLevel.solve after the precheck: the status, the solution node (if solved), the bound and why not
    int solve(NodeP& found, double& lb, std::string& reason) {
        int status;
        try {
            NodeP root;
            try {
                root = make_root();
            } catch (const Infeasible& e) {
                reason = "agent " + std::to_string(e.agent) + " has no path";
                return HL_INFEASIBLE;
            }
            if (s_.ecbs && s_.ees)
                status = search_ees(root, found, lb);
            else if (s_.ecbs)
                status = search_ecbs(root, found, lb);
            else
                status = search_cbs(root, found, lb, reason);
            if (status == HL_INFEASIBLE && reason.empty()) reason = "every branch is infeasible";
        } catch (const Stop& st) {
            static const char* names[] = {"solved", "infeasible", "expansion_budget", "timeout", "node_budget",
                                          "memory"};
            found = nullptr;
            lb = lb_on_stop_;
            reason = std::string("limit reached (") + names[st.status] + ")";
            return st.status;
        }
        return status;
    }

    i64 low_level_expanded() const { return ll_expanded_; }

  private:
    NativeDomain& dom_;
    std::vector<int> starts_, goals_;
    int k_;
    Settings s_;
    Deadline deadline_;
    NativeCAT cat_;                 // the one conflict table, moved from node to node by diffs (HighLevel._cat)
    std::vector<PathP> cat_paths_;  // the paths it holds now
    bool cat_made_ = false;
    std::vector<ConsP> roots_;      // a pair search's root constraint sets (empty: a search of its own)
    i64 ll_expanded_ = 0, generated_ = 0, expanded_ = 0, ids_ = 0, bypasses_ = 0;
    double lb_on_stop_ = 0.0;
    // bytes allocated for the nodes generated: each node's own part (its pointer vectors, bounds and conflict
    // list) plus what it does not share (the re-planned agent's path and constraint set, MDDs computed for it)
    i64 node_bytes_ = 0;
    static constexpr i64 SHARED = 16;  // a shared_ptr's control block, allocated with the object (make_shared)

    i64 own_bytes(const Node& nd) const {
        return static_cast<i64>(sizeof(Node) + SHARED) +
               static_cast<i64>(k_) * static_cast<i64>(sizeof(PathP) + sizeof(ConsP) + sizeof(i64) + sizeof(SingleP)) +
               static_cast<i64>(nd.conflicts.capacity() * sizeof(Conflict) + nd.classes.capacity() * sizeof(int));
    }
    std::unordered_map<int, std::pair<std::vector<i64>, std::vector<int>>> by_dist_;  // disjoint: cells by distance

    double remaining() const { return deadline_.remaining(); }

    py::tuple out(int status, const NodeP& node, double lb, const std::string& reason) {
        py::object paths = py::none();
        if (node) {
            py::list ps;
            for (auto& p : node->paths) ps.append(py::cast(*p));
            paths = ps;
        }
        return py::make_tuple(status, paths, lb, expanded_, generated_, ll_expanded_, bypasses_, reason, node_bytes_);
    }

    // --- low level ----------------------------------------------------------------------------------------
    std::string memo_key(int i, const Cons& c) const {
        std::string key;
        auto put = [&key](i64 x) { key.append(reinterpret_cast<const char*>(&x), sizeof(x)); };
        put(starts_[i]);
        put(goals_[i]);
        put(static_cast<i64>(c.vertex.size()));
        for (i64 x : c.vertex) put(x);
        put(static_cast<i64>(c.edge.size()));
        for (i64 x : c.edge) put(x);
        put(static_cast<i64>(c.block.size()));
        for (auto& b : c.block) {
            put(b.first);
            put(b.second);
        }
        put(c.min_arrival);
        return key;
    }

    // HighLevel._low: plan agent i under c against the conflict table (which holds every other agent's path).
    LLResult low(int i, const Cons& c, const NativeCAT& cat) {
        std::string key;
        if (s_.memo_infeasible) {
            key = memo_key(i, c);
            if (dom_.infeasible_memo.count(key)) return LLResult{INFEASIBLE, {}, -1, INF, 0, 0};
        }
        i64 budget = std::max<i64>(1, s_.max_expansions - ll_expanded_);
        LLResult r = s_.ecbs ? focal_core(dom_, starts_[i], goals_[i], c.vertex, c.edge, c.block, c.gmin, c.ts, s_.w,
                                          &cat, budget, remaining())
                             : astar_core(dom_, starts_[i], goals_[i], c.vertex, c.edge, c.block, c.gmin, c.ts,
                                          &cat, budget, remaining());
        ll_expanded_ += r.expanded;
        if (s_.memo_infeasible && r.status == INFEASIBLE) {
            if (dom_.infeasible_memo.size() >= 65536) dom_.infeasible_memo.clear();
            dom_.infeasible_memo.insert(std::move(key));
        }
        return r;
    }

    // HighLevel._low_first: a pair search's first agent at the root (an empty conflict table), memoised on the
    // domain by its constraint set; only budget-independent results are kept.
    LLResult low_first(const ConsP& c) {
        auto key = std::make_tuple(starts_[0], goals_[0], static_cast<const void*>(c.get()));
        auto it = dom_.plan_memo.find(key);
        if (it != dom_.plan_memo.end() && it->second.cons == c) {
            const auto& hit = it->second;
            return LLResult{hit.status, hit.path, hit.cost, hit.lb, hit.expanded, 0};
        }
        i64 budget = std::max<i64>(1, s_.max_expansions - ll_expanded_);
        LLResult r = astar_core(dom_, starts_[0], goals_[0], c->vertex, c->edge, c->block, c->gmin, c->ts, nullptr,
                                budget, remaining());
        ll_expanded_ += r.expanded;
        if (r.status == SOLVED || r.status == INFEASIBLE) {
            if (dom_.plan_memo.size() >= 4096) dom_.plan_memo.clear();
            dom_.plan_memo[key] = NativeDomain::FirstPlan{c, r.status, r.path, r.cost, r.lb, r.expanded};
        }
        return r;
    }

    static int ll_stop(int st) { return st == EXPANSION_BUDGET ? HL_EXPANSION : HL_TIMEOUT; }

    // HighLevel._cat: the table brought from the last node's paths to these by the paths that differ.
    NativeCAT& cat_for(const std::vector<PathP>& paths) {
        if (!cat_made_) {
            cat_made_ = true;
            cat_paths_ = paths;
            for (auto& p : paths)
                if (!p->empty()) cat_.add(*p, 1);
            return cat_;
        }
        for (int i = 0; i < k_; ++i) {
            if (cat_paths_[i] != paths[i]) {
                cat_.replace(*cat_paths_[i], *paths[i]);
                cat_paths_[i] = paths[i];
            }
        }
        return cat_;
    }

    void check_limits() {
        if (deadline_.expired()) throw Stop{HL_TIMEOUT};
        if (generated_ >= s_.max_nodes) throw Stop{HL_NODES};
        if (ll_expanded_ >= s_.max_expansions) throw Stop{HL_EXPANSION};
        if (!(expanded_ & 63) && rss_mb() > s_.max_memory_mb) throw Stop{HL_MEMORY};
    }

    // --- root ------------------------------------------------------------------------------------------------
    NodeP make_root() {
        auto root = std::make_shared<Node>();
        root->paths.resize(k_);
        root->cons.assign(k_, nullptr);
        root->lbs.assign(k_, 0);
        root->mdds.assign(k_, nullptr);
        NativeCAT cat(dom_.n);
        std::vector<std::vector<int>> plain(k_);
        std::vector<std::pair<int, i64>> base;
        for (int cell : s_.base) base.emplace_back(cell, 0);
        for (int i = 0; i < k_; ++i) {
            ConsP c;
            if (!roots_.empty()) {
                c = roots_[i];
            } else {
                auto made = std::make_shared<Cons>();
                made->block = base;
                made->times(dom_.n, goals_[i]);
                c = made;
            }
            root->cons[i] = c;
            LLResult r = !roots_.empty() && i == 0 ? low_first(c) : low(i, *c, cat);
            if (r.status != SOLVED) {
                if (r.status == EXPANSION_BUDGET || r.status == TIMEOUT) throw Stop{ll_stop(r.status)};
                throw Infeasible{i};
            }
            root->lbs[i] = r.lb;
            cat.add(r.path, 1);
            plain[i] = r.path;
            root->paths[i] = std::make_shared<const Path>(std::move(r.path));
        }
        // every agent's root set is the empty set: share one object, as Python's EMPTY (the memo keys are equal)
        root->cost = 0;
        for (auto& p : root->paths) root->cost += static_cast<i64>(p->size()) - 1;
        root->lb = 0;
        for (i64 x : root->lbs) root->lb += x;
        std::vector<Conflict> found = all_conflicts(plain, dom_.n);
        std::vector<std::pair<int, int>> pairs;
        for (auto& c : found) {
            int a = std::get<1>(c), b = std::get<2>(c);
            pairs.emplace_back(std::min(a, b), std::max(a, b));
        }
        std::sort(pairs.begin(), pairs.end());
        pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
        for (auto& ab : pairs) pair_conflicts_into(ab.first, plain[ab.first], ab.second, plain[ab.second], false,
                                                   root->conflicts);
        windowed(root->conflicts, 0);
        generated_ = 1;
        node_bytes_ += own_bytes(*root);
        for (int i = 0; i < k_; ++i)
            node_bytes_ += static_cast<i64>(sizeof(Path) + 2 * SHARED + root->paths[i]->capacity() * sizeof(int) +
                                            root->cons[i]->bytes());
        return root;
    }

    // --- children --------------------------------------------------------------------------------------------
    std::vector<Branch> branches(const Conflict& c) const {
        auto [kind, a, b, t, u, v] = c;
        i64 n = dom_.n;
        if (kind == EDGE) return {{a, 'e', edge_key(n, t, u, v), 0}, {b, 'e', edge_key(n, t, v, u), 0}};
        if (kind == TARGET && s_.target_reasoning) return {{a, 'l', t + 1, 0}, {b, 'b', u, t}};
        return {{a, 'v', vertex_key(n, t, u), 0}, {b, 'v', vertex_key(n, t, u), 0}};
    }

    ConsP apply(const Cons& old, const Branch& br, int goal) const {
        auto c = std::make_shared<Cons>(old);
        if (br.kind == 'v') {
            insert_sorted(c->vertex, br.key);
        } else if (br.kind == 'e') {
            insert_sorted(c->edge, br.key);
        } else if (br.kind == 'l') {
            c->min_arrival = std::max(c->min_arrival, br.key);
        } else if (br.kind == 'r' || br.kind == 'V') {
            if (br.kind == 'r')
                for (i64 t = 0; t <= br.extra; ++t) c->vertex.push_back(vertex_key(dom_.n, t, br.key));
            else
                c->vertex.insert(c->vertex.end(), br.keys.begin(), br.keys.end());
            std::sort(c->vertex.begin(), c->vertex.end());
            c->vertex.erase(std::unique(c->vertex.begin(), c->vertex.end()), c->vertex.end());
        } else {  // 'b': not at cell key from time extra on (the earlier of two such constraints on one cell)
            int cell = static_cast<int>(br.key);
            auto it = std::lower_bound(c->block.begin(), c->block.end(), std::make_pair(cell, static_cast<i64>(-1)));
            if (it != c->block.end() && it->first == cell)
                it->second = std::min(it->second, br.extra);
            else
                c->block.insert(it, {cell, br.extra});
        }
        c->times(dom_.n, goal);
        return c;
    }

    // WindowedECBS._agent_conflicts / _root: drop the conflicts in out[from:] after the window (in order)
    void windowed(std::vector<Conflict>& out, size_t from) const {
        if (s_.window < 0) return;
        i64 w = s_.window;
        out.erase(std::remove_if(out.begin() + static_cast<std::ptrdiff_t>(from), out.end(),
                                 [w](const Conflict& c) { return std::get<3>(c) > w; }),
                  out.end());
    }

    void agent_conflicts(int i, const std::vector<PathP>& paths, std::vector<Conflict>& out) const {
        const Path& pi = *paths[i];
        size_t from = out.size();
        for (int j = 0; j < k_; ++j)
            if (j != i) pair_conflicts_into(i, pi, j, *paths[j], false, out);
        windowed(out, from);
    }

    // HighLevel._child: re-plan the branch's agent under its new constraint (nullptr: it has no path).
    NodeP child(const Node& node, const Branch& br, NativeCAT& cat) {
        int i = br.agent;
        ConsP nc = apply(*node.cons[i], br, goals_[i]);
        cat.excluded = node.paths[i]->empty() ? nullptr : node.paths[i].get();  // the table of the others
        LLResult r;
        try {
            r = low(i, *nc, cat);
        } catch (...) {
            cat.excluded = nullptr;
            throw;
        }
        cat.excluded = nullptr;
        if (r.status != SOLVED) {
            if (r.status == EXPANSION_BUDGET || r.status == TIMEOUT) throw Stop{ll_stop(r.status)};
            return nullptr;
        }
        auto ch = std::make_shared<Node>();
        ch->paths = node.paths;
        i64 old_cost = static_cast<i64>(node.paths[i]->size()) - 1;
        ch->paths[i] = std::make_shared<const Path>(std::move(r.path));
        ch->cons = node.cons;
        ch->cons[i] = nc;
        i64 lb_i = std::max(r.lb, node.lbs[i]);
        ch->lbs = node.lbs;
        ch->lbs[i] = lb_i;
        ch->cost = node.cost - old_cost + r.cost;
        ch->lb = node.lb - node.lbs[i] + lb_i;
        ch->conflicts.reserve(node.conflicts.size() + 4);
        for (auto& c : node.conflicts)
            if (std::get<1>(c) != i && std::get<2>(c) != i) ch->conflicts.push_back(c);
        agent_conflicts(i, ch->paths, ch->conflicts);
        ch->mdds = node.mdds;
        ch->mdds[i] = nullptr;
        ch->pos = node.pos;
        ch->claims = node.claims;
        ch->id = ++ids_;
        ++generated_;
        node_bytes_ += own_bytes(*ch) + static_cast<i64>(sizeof(Path) + SHARED + ch->paths[i]->capacity() * sizeof(int)) +
                       static_cast<i64>(nc->bytes() + SHARED);
        return ch;
    }

    // --- MDDs and conflict classes ------------------------------------------------------------------------------
    const Single& mdd(Node& node, int i) {
        if (!node.mdds[i]) {
            const Cons& c = *node.cons[i];
            auto single = std::make_shared<Single>();
            i64 cost = static_cast<i64>(node.paths[i]->size()) - 1;
            mdd_singletons(dom_, starts_[i], goals_[i], c.vertex, c.edge, c.block, cost, *single);
            node_bytes_ += static_cast<i64>(sizeof(Single) + SHARED + single->capacity() * sizeof(int));
            node.mdds[i] = single;
        }
        return *node.mdds[i];
    }

    // HighLevel._mdd_cardinal
    bool mdd_cardinal(Node& node, int agent, const Conflict& c) {
        auto [kind, a, b, t, u, v] = c;
        (void)b;
        if (kind == TARGET && agent == a) return true;
        const Single& s = mdd(node, agent);
        i64 len = static_cast<i64>(s.size());
        if (kind == EDGE) {
            int x = agent == a ? u : v, y = agent == a ? v : u;
            return t < len && s[t - 1] == x && s[t] == y;
        }
        return t < len && s[t] == u;
    }

    // CBS._classify: classes (2 cardinal, 1 semi-cardinal, 0 non-cardinal) and the CG heuristic.
    void classify(Node& node) {
        node.classified = true;
        node.classes.assign(node.conflicts.size(), 0);
        if (!s_.prioritize) {
            if (s_.wdg) node.h = wdg_h(node);
            return;
        }
        for (size_t j = 0; j < node.conflicts.size(); ++j) {
            auto [kind, a, b, t, u, v] = node.conflicts[j];
            const Single& sa = mdd(node, a);
            const Single& sb = mdd(node, b);
            i64 la = static_cast<i64>(sa.size()), lb = static_cast<i64>(sb.size());
            int cl;
            if (kind == EDGE)
                cl = (t < la && sa[t - 1] == u && sa[t] == v) + (t < lb && sb[t - 1] == v && sb[t] == u);
            else
                cl = (kind == TARGET || (t < la && sa[t] == u)) + (t < lb && sb[t] == u);
            node.classes[j] = cl;
        }
        if (s_.wdg) {
            node.h = wdg_h(node);
        } else if (s_.heuristic) {
            std::vector<char> matched(k_, 0);
            i64 m = 0;
            for (size_t j = 0; j < node.conflicts.size(); ++j) {
                int a = std::get<1>(node.conflicts[j]), b = std::get<2>(node.conflicts[j]);
                if (node.classes[j] == 2 && !matched[a] && !matched[b]) {
                    matched[a] = matched[b] = 1;
                    ++m;
                }
            }
            node.h = m;
        }
    }

    // --- the WDG heuristic (wdg.py) -----------------------------------------------------------------------------
    // PairWeights._cache: (a, b, their constraint sets) -> weight, holding the sets (so the addresses stay unique)
    std::map<std::tuple<int, int, const Cons*, const Cons*>, std::tuple<ConsP, ConsP, i64>> pair_weights_;

    // wdg.wdg_h: the edge-weighted vertex cover of the node's pairs with a conflict (DEAD: a pair has no plan)
    i64 wdg_h(const Node& node) {
        std::vector<std::pair<int, int>> pairs;  // in the order of their first conflict
        std::vector<char> card;
        std::map<std::pair<int, int>, size_t> at;
        for (size_t j = 0; j < node.conflicts.size(); ++j) {
            int a = std::get<1>(node.conflicts[j]), b = std::get<2>(node.conflicts[j]);
            std::pair<int, int> ab = a < b ? std::make_pair(a, b) : std::make_pair(b, a);
            auto it = at.find(ab);
            if (it == at.end()) {
                at.emplace(ab, pairs.size());
                pairs.push_back(ab);
                card.push_back(node.classes[j] == 2);
            } else if (node.classes[j] == 2) {
                card[it->second] = 1;
            }
        }
        std::vector<std::tuple<int, int, i64>> edges;
        for (size_t q = 0; q < pairs.size(); ++q) {
            i64 w = pair_weight(node, pairs[q].first, pairs[q].second, card[q] != 0);
            if (w >= DEAD) return DEAD;
            edges.emplace_back(pairs[q].first, pairs[q].second, w);
        }
        return min_vertex_cover(edges, WDG_EXACT_MAX);
    }
    static constexpr int WDG_EXACT_MAX = 10;  // wdg.EXACT_MAX

    // PairWeights.weight: only a pair with a cardinal conflict is searched (the others weigh 0)
    i64 pair_weight(const Node& node, int a, int b, bool cardinal) {
        if (!cardinal) return 0;
        const ConsP& ca = node.cons[a];
        const ConsP& cb = node.cons[b];
        auto key = std::make_tuple(a, b, ca.get(), cb.get());
        auto it = pair_weights_.find(key);
        if (it != pair_weights_.end()) return std::get<2>(it->second);
        i64 w = pair_search(node, a, b);
        if (w < 1) w = 1;  // a cardinal conflict alone costs at least one more step
        pair_weights_[key] = std::make_tuple(ca, cb, w);
        return w;
    }

    // PairWeights._pair: CBS on agents a and b alone under the node's constraints (PairCBS): the extra cost of the
    // pair over its two paths, DEAD if it has no plan, from its lower bound if a limit ended it
    i64 pair_search(const Node& node, int a, int b) {
        Settings ps;
        ps.max_nodes = s_.wdg_nodes;
        ps.max_expansions = std::max<i64>(1, s_.max_expansions - ll_expanded_);
        ps.max_memory_mb = s_.max_memory_mb;
        ps.deadline_s = remaining();
        ps.target_reasoning = s_.target_reasoning;
        ps.corridor = s_.corridor;
        ps.rectangle = s_.rectangle;
        ps.memo_infeasible = true;  // a sub-search memoises infeasible low-level searches (HighLevel._low)
        ps.width = s_.width;
        ps.mdd_levels_cap = s_.mdd_levels_cap;
        Search sub(dom_, {starts_[a], starts_[b]}, {goals_[a], goals_[b]}, ps, {node.cons[a], node.cons[b]});
        NodeP found;
        double lb = 0.0;
        std::string why;
        int st = sub.solve(found, lb, why);
        ll_expanded_ += sub.low_level_expanded();
        i64 alone = static_cast<i64>(node.paths[a]->size() + node.paths[b]->size()) - 2;
        if (st == HL_SOLVED) {
            i64 soc = static_cast<i64>(found->paths[0]->size() + found->paths[1]->size()) - 2;
            return std::max<i64>(0, soc - alone);
        }
        if (st == HL_INFEASIBLE) return DEAD;
        return std::max<i64>(0, static_cast<i64>(std::ceil(lb - 1e-9)) - alone);
    }

    // --- CBS's splitting: claims, positive constraints, disjoint splitting -------------------------------------
    static void must(const Conflict& c, bool a_side, std::vector<std::pair<i64, int>>& out) {
        auto [kind, a, b, t, u, v] = c;
        (void)a;
        (void)b;
        out.clear();
        if (kind != EDGE) {
            out.emplace_back(t, u);
        } else if (a_side) {
            out.emplace_back(t - 1, u);
            out.emplace_back(t, v);
        } else {
            out.emplace_back(t - 1, v);
            out.emplace_back(t, u);
        }
    }

    static bool holds(const std::vector<std::pair<i64, int>>& pos, const std::vector<std::pair<i64, int>>& need) {
        for (auto& x : need)
            if (!std::binary_search(pos.begin(), pos.end(), x)) return false;
        return true;
    }

    // CBS._settled: 0 nothing settled, 1 one branch (in br), -1 no branch (the node has no solution)
    int settled(const Node& node, const Conflict& c, Branch& br) const {
        auto [kind, a, b, t, u, v] = c;
        (void)v;
        if (kind == TARGET) {
            if (!node.claims) return 0;
            auto it = node.claims->find(u);
            if (it == node.claims->end() || it->second > t) return 0;
            br = Branch{b, 'b', u, it->second};
            return 1;
        }
        if (!node.pos) return 0;
        std::vector<std::pair<i64, int>> need;
        must(c, true, need);
        bool fa = holds((*node.pos)[a], need);
        must(c, false, need);
        bool fb = holds((*node.pos)[b], need);
        if (!(fa || fb)) return 0;
        if (fa && fb) return -1;
        auto brs = branches(c);
        br = fa ? brs[1] : brs[0];
        return 1;
    }

    std::vector<NodeP> split(Node& node, size_t j, NativeCAT& cat) {
        const Conflict c = node.conflicts[j];
        if (node.pos || node.claims) {
            Branch br{};
            int st = settled(node, c, br);
            if (st < 0) return {};
            if (st > 0) return {child(node, br, cat)};
        }
        std::vector<Branch> sym;
        if ((s_.corridor && corridor_branches(node, c, sym)) || (s_.rectangle && rectangle_branches(node, j, sym))) {
            std::vector<NodeP> out;
            for (auto& br : sym) out.push_back(child(node, br, cat));
            return out;
        }
        auto brs = branches(c);
        int kind = std::get<0>(c);
        if (kind == TARGET && s_.target_claim && s_.target_reasoning) {  // CBS._target_children
            NodeP first = child(node, brs[0], cat);
            NodeP second = child(node, brs[1], cat);
            if (second) {
                auto cl = node.claims ? std::make_shared<std::map<int, i64>>(*node.claims)
                                      : std::make_shared<std::map<int, i64>>();
                (*cl)[std::get<4>(c)] = std::get<3>(c);
                second->claims = cl;
            }
            return {first, second};
        }
        if (s_.disjoint && kind != TARGET) {  // CBS._disjoint_children
            int p = std::get<1>(c);
            NodeP first = child(node, brs[0], cat);
            NodeP second = child(node, brs[1], cat);
            if (second) {
                std::vector<std::pair<i64, int>> need;
                must(c, true, need);
                auto nc = std::make_shared<Cons>(*second->cons[p]);
                for (auto& tu : need) positive_keys(p, tu.first, tu.second, nc->vertex);
                std::sort(nc->vertex.begin(), nc->vertex.end());
                nc->vertex.erase(std::unique(nc->vertex.begin(), nc->vertex.end()), nc->vertex.end());
                nc->times(dom_.n, goals_[p]);
                second->cons[p] = nc;
                auto pos = node.pos ? std::make_shared<Positives>(*node.pos) : std::make_shared<Positives>(k_);
                auto& mine = (*pos)[p];
                for (auto& x : need) mine.push_back(x);
                std::sort(mine.begin(), mine.end());
                mine.erase(std::unique(mine.begin(), mine.end()), mine.end());
                second->pos = pos;
                second->mdds[p] = nullptr;
            }
            return {first, second};
        }
        return {child(node, brs[0], cat), child(node, brs[1], cat)};
    }

    // CBS._positive_keys: the vertex keys of every cell but u that agent i could be at at time t (appended).
    void positive_keys(int i, i64 t, int u, std::vector<i64>& out) {
        auto it = by_dist_.find(i);
        if (it == by_dist_.end()) {
            const std::vector<i64>& d = dom_.h(starts_[i]);
            std::vector<int> cells;
            for (int c = 0; c < dom_.n; ++c)
                if (d[c] < INF) cells.push_back(c);
            std::stable_sort(cells.begin(), cells.end(), [&d](int x, int y) { return d[x] < d[y]; });
            std::vector<i64> ds;
            ds.reserve(cells.size());
            for (int c : cells) ds.push_back(d[c]);
            it = by_dist_.emplace(i, std::make_pair(std::move(ds), std::move(cells))).first;
        }
        const auto& ds = it->second.first;
        const auto& cells = it->second.second;
        size_t end = std::upper_bound(ds.begin(), ds.end(), t) - ds.begin();
        i64 base = t * dom_.n;
        for (size_t j = 0; j < end; ++j)
            if (cells[j] != u) out.push_back(base + cells[j]);
    }

    // CBS._choose: the index of the conflict to split on.
    size_t choose(Node& node) {
        if (!node.classified) classify(node);
        size_t best = 0;
        bool have = false;
        std::tuple<int, int, i64> best_key{};
        for (size_t j = 0; j < node.conflicts.size(); ++j) {
            const Conflict& c = node.conflicts[j];
            int kind = std::get<0>(c);
            i64 t = std::get<3>(c);
            if (kind == TARGET) {
                if (node.claims) {
                    auto it = node.claims->find(std::get<4>(c));
                    if (it != node.claims->end() && it->second <= t) return j;
                }
            } else if (node.pos) {
                Branch br{};
                if (settled(node, c, br) != 0) return j;
            }
            int cl = node.classes[j];
            std::tuple<int, int, i64> key = s_.target_first ? std::make_tuple(-cl, int(kind != TARGET), t)
                                                              : std::make_tuple(-cl, static_cast<int>(t), i64(kind != TARGET));
            if (!have || key < best_key) {
                best = j;
                best_key = key;
                have = true;
            }
        }
        return best;
    }


    // --- corridor reasoning (reasoning.py) ---------------------------------------------------------------------
    std::unordered_map<i64, std::vector<i64>> outside_;  // _outside's tables, by (target, stretch), bounded

    int degree(int c) const { return dom_.off[c + 1] - dom_.off[c] - 1; }
    int nb(int c, int k) const { return dom_.mv[dom_.off[c] + k]; }

    // reasoning.corridor: the chain of degree-2 cells through `cell` and its endpoints (false: none)
    bool corridor(int cell, std::vector<int>& chain, int& e1, int& e2) const {
        if (degree(cell) != 2) return false;
        std::vector<int> sides[2];
        int ends[2];
        for (int s = 0; s < 2; ++s) {
            int prev = cell, cur = nb(cell, s);
            while (degree(cur) == 2) {
                if (cur == cell) return false;
                sides[s].push_back(cur);
                int nxt = nb(cur, 0) == prev ? nb(cur, 1) : nb(cur, 0);
                prev = cur;
                cur = nxt;
            }
            ends[s] = cur;
        }
        if (ends[0] == ends[1]) return false;
        e1 = ends[0];
        e2 = ends[1];
        chain.assign(sides[0].rbegin(), sides[0].rend());
        chain.push_back(cell);
        chain.insert(chain.end(), sides[1].begin(), sides[1].end());
        return true;
    }

    i64 earliest(int i, const Cons& c, int target, const std::vector<int>& avoid, const i64* h,
                 const std::vector<int>& no_entry) const {
        return first_arrival_core(dom_, starts_[i], target, c.vertex, c.edge, c.block, c.ts, h, avoid, no_entry);
    }

    const std::vector<i64>& outside(const std::vector<int>& chain, int e1, int e2, int target) {
        i64 key = (static_cast<i64>(target) * dom_.n + chain.front()) * dom_.n + chain.back();
        auto it = outside_.find(key);
        if (it != outside_.end()) return it->second;
        if (outside_.size() >= 256) outside_.clear();
        std::vector<i64> table = dist_avoiding(dom_, target, chain);
        i64 k = static_cast<i64>(chain.size());
        int other = target == e2 ? e1 : e2;
        if (table[other] < INF)
            for (i64 j = 0; j < k; ++j) table[chain[j]] = (other == e1 ? j + 1 : k - j) + table[other];
        return outside_.emplace(key, std::move(table)).first->second;
    }

    static bool at_within(const Path& path, int cell, i64 last_t) {
        i64 len = static_cast<i64>(path.size());
        for (i64 t = 0; t <= last_t && t < len; ++t)
            if (path[t] == cell) return true;
        return len <= last_t && path.back() == cell;
    }

    // reasoning._heading: (the end agent i enters by, where it heads); false if not known
    bool heading(const Node& node, int i, const std::vector<int>& chain, int e1, int e2, int& came, int& to) {
        int goal = goals_[i];
        if (std::find(chain.begin(), chain.end(), goal) != chain.end()) {
            const Path& path = *node.paths[i];
            size_t at = std::find(path.begin(), path.end(), goal) - path.begin();
            for (size_t q = at; q-- > 0;)
                if (path[q] == e1 || path[q] == e2) {
                    came = path[q];
                    to = goal;
                    return true;
                }
            return false;
        }
        const std::vector<i64>& h = dom_.h(goal);
        if (h[e2] < h[e1]) {
            came = e1;
            to = e2;
            return true;
        }
        if (h[e1] < h[e2]) {
            came = e2;
            to = e1;
            return true;
        }
        return false;
    }

    bool head_on(const Node& node, int a, int b, const std::vector<int>& chain, int e1, int e2,
                 std::vector<Branch>& out) {
        int ca, xa, cb, xb;
        if (!heading(node, a, chain, e1, e2, ca, xa) || !heading(node, b, chain, e1, e2, cb, xb) || ca == cb)
            return false;
        int a1 = a, x1 = xa, a2 = b, x2 = xb;
        if (ca != e1) {
            a1 = b;
            x1 = xb;
            a2 = a;
            x2 = xa;
        }
        i64 k = static_cast<i64>(chain.size());
        auto pos = [&](int x) -> i64 {
            if (x == e1) return -1;
            if (x == e2) return k;
            return std::find(chain.begin(), chain.end(), x) - chain.begin();
        };
        i64 p1 = pos(x1), p2 = pos(x2);
        if (p2 >= p1 - 1) return false;
        std::vector<int> sub(chain.begin() + (p2 + 1), chain.begin() + p1);
        auto inside = [&sub](int c) { return std::find(sub.begin(), sub.end(), c) != sub.end(); };
        int s1c = starts_[a1], s2c = starts_[a2];
        if (s1c == x1 || s1c == x2 || s2c == x1 || s2c == x2 || (inside(s1c) && inside(s2c))) return false;
        i64 ks = static_cast<i64>(sub.size());
        const Cons& c1 = *node.cons[a1];
        const Cons& c2 = *node.cons[a2];
        static const std::vector<int> none;
        i64 t1 = starts_[a1] == x1 ? 0 : earliest(a1, c1, x1, none, dom_.h(x1).data(), none);
        i64 t2 = starts_[a2] == x2 ? 0 : earliest(a2, c2, x2, none, dom_.h(x2).data(), none);
        if (t1 >= INF || t2 >= INF) return false;
        const std::vector<i64>& h1 = outside(sub, x2, x1, x1);
        i64 o1 = earliest(a1, c1, x1, none, h1.data(), sub);
        const std::vector<i64>& h2 = outside(sub, x2, x1, x2);
        i64 o2 = earliest(a2, c2, x2, none, h2.data(), sub);
        i64 r1 = std::min(o1 - 1, t2 + ks), r2 = std::min(o2 - 1, t1 + ks);
        if (r1 < 0 || r2 < 0) return false;
        if (!(at_within(*node.paths[a1], x1, r1) && at_within(*node.paths[a2], x2, r2))) return false;
        out = {Branch{a1, 'r', x1, r1, {}}, Branch{a2, 'r', x2, r2, {}}};
        return true;
    }

    bool corridor_target(const Node& node, int a, int b, const std::vector<int>& chain, int e1, int e2,
                         std::vector<Branch>& out) {
        auto in_chain = [&chain](int c) { return std::find(chain.begin(), chain.end(), c) != chain.end(); };
        static const std::vector<int> none;
        for (int side = 0; side < 2; ++side) {
            int g = side == 0 ? a : b, p = side == 0 ? b : a;
            int goal = goals_[g];
            if (!in_chain(goal) || in_chain(starts_[p])) continue;
            const Path& path = *node.paths[p];
            auto at = std::find(path.begin(), path.end(), goal);
            if (at == path.end()) continue;
            int outc = -1;
            for (auto q = at + 1; q != path.end(); ++q)
                if (*q == e1 || *q == e2) {
                    outc = *q;
                    break;
                }
            if (outc < 0) continue;
            const Cons& cp = *node.cons[p];
            i64 tg = starts_[p] == goal ? 0 : earliest(p, cp, goal, none, dom_.h(goal).data(), none);
            if (tg >= INF) continue;
            i64 last = tg + 1;
            const std::vector<i64>& ho = outside(chain, e1, e2, outc);
            i64 r = (starts_[p] == outc ? 0 : earliest(p, cp, outc, none, ho.data(), chain)) - 1;
            r = std::min(r, static_cast<i64>(path.size() + node.paths[g]->size() + chain.size()));
            if (r < 0 || static_cast<i64>(node.paths[g]->size()) - 1 >= last || !at_within(path, outc, r)) continue;
            out = {Branch{g, 'l', last, 0, {}}, Branch{p, 'r', outc, r, {}}};
            return true;
        }
        return false;
    }

    // reasoning.corridor_branches
    bool corridor_branches(const Node& node, const Conflict& c, std::vector<Branch>& out) {
        auto [kind, a, b, t, u, v] = c;
        (void)t;
        std::vector<int> chain;
        int e1 = -1, e2 = -1;
        if (!corridor(u, chain, e1, e2) && !(kind == EDGE && corridor(v, chain, e1, e2))) return false;
        if (kind != TARGET && head_on(node, a, b, chain, e1, e2, out)) return true;
        return corridor_target(node, a, b, chain, e1, e2, out);
    }

    // --- rectangle reasoning (rectangle.py) --------------------------------------------------------------------
    static constexpr size_t MAX_FRONT = 4000, MAX_CANDIDATES = 3, MAX_SCAN = 12, MAX_MEMO = 20000;
    static constexpr int SCAN_BELOW = 1;
    using Levels = std::vector<std::vector<int>>;
    using Barrier = std::map<i64, int>;  // time -> cell
    struct LevelsHit {
        ConsP cons;
        std::shared_ptr<Levels> levels;  // nullptr: no MDD
    };
    std::map<std::tuple<int, const Cons*, i64>, LevelsHit> levels_;  // HighLevel._mdd_levels
    std::map<std::tuple<int, i64, int, int, i64>, std::shared_ptr<std::vector<std::pair<int, int>>>> fronts_;
    struct RectHit {
        PathP pa, pb;
        ConsP ca, cb;
        bool found;
        std::pair<int, i64> score;
        std::vector<Branch> branches;
    };
    std::map<std::tuple<Conflict, const Path*, const Path*, const Cons*, const Cons*>, RectHit> rects_;

    // shared, not a raw pointer: a later call may clear the cache (mdd_levels_cap entries, 512 unless a test
    // lowers highlevel.MDD_LEVELS_CAP) while the caller still reads
    std::shared_ptr<Levels> full_levels(const Node& node, int i) {
        const ConsP& cons = node.cons[i];
        i64 cost = static_cast<i64>(node.paths[i]->size()) - 1;
        auto key = std::make_tuple(i, cons.get(), cost);
        auto it = levels_.find(key);
        if (it != levels_.end() && it->second.cons == cons) return it->second.levels;
        if (static_cast<i64>(levels_.size()) >= s_.mdd_levels_cap) levels_.clear();
        auto lv = std::make_shared<Levels>();
        if (!mdd_levels(dom_, starts_[i], goals_[i], cons->vertex, cons->edge, cons->block, cost, *lv)) lv = nullptr;
        levels_[key] = LevelsHit{cons, lv};
        return lv;
    }

    i64 md(int c, int d) const {
        int w = s_.width;
        return std::abs(c % w - d % w) + std::abs(c / w - d / w);
    }

    std::vector<std::pair<i64, i64>> candidates(const Path& path, i64 t, int v, const Levels* levels) const {
        i64 lo = t;
        while (lo > 0 && md(path[lo - 1], v) == t - lo + 1) --lo;
        std::vector<i64> starts{lo};
        if (levels)
            for (i64 s = lo + 1; s < t && starts.size() < MAX_CANDIDATES; ++s)
                if ((*levels)[s].size() == 1) starts.push_back(s);
        i64 last = static_cast<i64>(path.size()) - 1;
        std::vector<std::pair<i64, i64>> out;
        for (i64 s : starts) {
            int src = path[s];
            i64 hi = t;
            while (hi < last && md(path[hi + 1], src) == hi + 1 - s) ++hi;
            out.emplace_back(s, hi);
            if (levels) {
                size_t added = 0;
                for (i64 g = hi - 1; g > t && added < MAX_CANDIDATES - 1; --g)
                    if ((*levels)[g].size() == 1) {
                        out.emplace_back(s, g);
                        ++added;
                    }
            }
        }
        return out;
    }

    // rectangle._front: frame coordinates of the cells the agent can hold at t0 with phi >= phi0 (nullptr: too many)
    const std::vector<std::pair<int, int>>* front(int start, i64 t0, int sx, int sy, i64 phi0) {
        auto key = std::make_tuple(start, t0, sx, sy, phi0);
        auto it = fronts_.find(key);
        if (it != fronts_.end()) return it->second.get();
        int w = s_.width;
        auto phi = [&](int c) -> i64 { return static_cast<i64>(sx) * (c % w) + static_cast<i64>(sy) * (c / w); };
        auto out = std::make_shared<std::vector<std::pair<int, int>>>();
        std::unordered_set<int> seen{start};
        std::vector<int> layer{start};
        bool too_many = false;
        for (i64 d = 0; d <= t0; ++d) {
            std::vector<int> nxt;
            for (int c : layer) {
                if (phi(c) >= phi0) out->emplace_back(sx * (c % w), sy * (c / w));
                if (d == t0) continue;
                for (int q = 0; q < degree(c); ++q) {
                    int u = nb(c, q);
                    if (!seen.count(u) && phi(u) + t0 - d - 1 >= phi0) {
                        seen.insert(u);
                        nxt.push_back(u);
                    }
                }
            }
            if (seen.size() > MAX_FRONT) {
                too_many = true;
                break;
            }
            layer = std::move(nxt);
        }
        if (too_many) out = nullptr;
        fronts_[key] = out;
        return out.get();
    }

    struct BCell {
        i64 X, Y, tb;
    };

    static std::vector<BCell> sound_barrier(const std::vector<std::pair<int, int>>& fr, i64 phi0, i64 t0, bool west,
                                            std::pair<i64, i64> rs, const std::vector<BCell>& barrier) {
        std::vector<char> bad(barrier.size(), 0);
        bool any = false;
        for (auto& xy : fr) {
            i64 X = xy.first, Y = xy.second;
            if (X + Y == phi0 && (west ? (X <= rs.first && Y >= rs.second) : (Y <= rs.second && X >= rs.first)))
                continue;
            for (size_t j = 0; j < barrier.size(); ++j)
                if (!bad[j] && std::abs(barrier[j].X - X) + std::abs(barrier[j].Y - Y) <= barrier[j].tb - t0) {
                    bad[j] = 1;
                    any = true;
                }
        }
        if (!any) return barrier;
        std::vector<BCell> kept;
        for (size_t j = 0; j < barrier.size(); ++j)
            if (!bad[j]) kept.push_back(barrier[j]);
        return kept;
    }

    static int at(const Path& p, i64 t) {
        i64 len = static_cast<i64>(p.size());
        if (t >= len) return p.back();
        return t >= 0 ? p[t] : p[len + t];
    }

    bool cuts(const Levels* levels, const Barrier& barrier) const {
        if (!levels) return false;
        i64 last = static_cast<i64>(levels->size()) - 1;
        int goal = (*levels)[last][0];
        for (auto& tc : barrier)
            if (tc.first >= last && tc.second == goal) return true;
        std::vector<int> reach;
        auto bt0 = barrier.find(0);
        for (int c : (*levels)[0])
            if (bt0 == barrier.end() || bt0->second != c) reach.push_back(c);
        std::vector<char> in(dom_.n, 0);
        for (i64 t = 1; t <= last; ++t) {
            for (int c : reach) in[c] = 1;
            auto bt = barrier.find(t);
            std::vector<int> nxt;
            for (int c : (*levels)[t]) {
                if (bt != barrier.end() && bt->second == c) continue;
                bool ok = false;
                for (int q = dom_.off[c]; q < dom_.off[c + 1] && !ok; ++q) ok = in[dom_.mv[q]];
                if (ok) nxt.push_back(c);
            }
            for (int c : reach) in[c] = 0;
            reach = std::move(nxt);
            if (reach.empty()) return true;
        }
        return false;
    }

    static bool turns(const Path& p, i64 t, int& into, int& out) {
        if (t < 1 || t + 1 >= static_cast<i64>(p.size())) return false;
        into = p[t] - p[t - 1];
        out = p[t + 1] - p[t];
        return !(into == 0 || out == 0 || into == -out);
    }

    // rectangle._rectangle: one choice of start and goal times -> (area, each agent's barrier)
    bool rectangle(const int agents[2], const Path* paths[2], const i64 ts[2], const i64 tg[2], i64 t, int v,
                   i64& area, Barrier out[2]) {
        int w = s_.width, h = dom_.n / w;
        int S[2] = {(*paths[0])[ts[0]], (*paths[1])[ts[1]]};
        int G[2] = {(*paths[0])[tg[0]], (*paths[1])[tg[1]]};
        if (S[0] == S[1]) return false;
        i64 dx[2], dy[2];
        for (int k = 0; k < 2; ++k) {
            dx[k] = G[k] % w - S[k] % w;
            dy[k] = G[k] / w - S[k] / w;
        }
        if (dx[0] * dx[1] < 0 || dy[0] * dy[1] < 0) return false;
        int sx = dx[0] + dx[1] < 0 ? -1 : 1, sy = dy[0] + dy[1] < 0 ? -1 : 1;
        i64 SX[2], SY[2], GX[2], GY[2];
        for (int k = 0; k < 2; ++k) {
            SX[k] = sx * (S[k] % w);
            SY[k] = sy * (S[k] / w);
            GX[k] = sx * (G[k] % w);
            GY[k] = sy * (G[k] / w);
        }
        std::pair<i64, i64> rs{std::max(SX[0], SX[1]), std::max(SY[0], SY[1])};
        std::pair<i64, i64> rg{std::min(GX[0], GX[1]), std::min(GY[0], GY[1])};
        if (rs == rg) return false;
        int wk = -1;
        for (int k = 0; k < 2 && wk < 0; ++k)
            if (SY[k] == rs.second && SX[1 - k] == rs.first) wk = k;
        if (wk < 0) return false;
        int sk = 1 - wk;
        i64 off = t - (static_cast<i64>(sx) * (v % w) + static_cast<i64>(sy) * (v / w));
        std::vector<BCell> col, row;
        for (i64 Y = rs.second; Y <= rg.second; ++Y) col.push_back({rg.first, Y, off + rg.first + Y});
        for (i64 X = rs.first; X <= rg.first; ++X) row.push_back({X, rg.second, off + X + rg.second});
        out[0].clear();
        out[1].clear();
        for (int pass = 0; pass < 2; ++pass) {
            int k = pass == 0 ? wk : sk;
            const std::vector<BCell>& line = pass == 0 ? col : row;
            bool west = pass == 0;
            auto cell_of = [&](const BCell& b) { return static_cast<int>(sy * b.Y * w + sx * b.X); };
            std::vector<BCell> fr;
            for (auto& b : line) {
                i64 x = sx * b.X, y = sy * b.Y;
                if (0 <= x && x < w && 0 <= y && y < h && dom_.free[y * w + x]) fr.push_back(b);
            }
            bool hit = false;
            for (auto& b : fr) hit = hit || at(*paths[k], b.tb) == cell_of(b);
            if (!hit) return false;
            i64 phi0 = SX[k] + SY[k];
            const std::vector<std::pair<int, int>>* f = front(starts_[agents[k]], ts[k], sx, sy, phi0);
            if (f == nullptr) return false;
            std::vector<BCell> kept = sound_barrier(*f, phi0, ts[k], west, rs, fr);
            Barrier cells;
            for (auto& b : kept) cells[b.tb] = cell_of(b);
            hit = false;
            for (auto& tc : cells) hit = hit || at(*paths[k], tc.first) == tc.second;
            if (!hit) return false;
            out[k] = std::move(cells);
        }
        if (out[0].size() + out[1].size() <= 2) return false;
        area = (rg.first - rs.first + 1) * (rg.second - rs.second + 1);
        return true;
    }

    // rectangle.find_rectangle (memoised by the conflict, the two paths and the two constraint sets)
    bool find_rectangle(const Node& node, const Conflict& c, std::pair<int, i64>& score, std::vector<Branch>& brs) {
        auto [kind, a, b, t, v, v2] = c;
        (void)v2;
        if (kind != VERTEX || t == 0) return false;
        auto key = std::make_tuple(c, node.paths[a].get(), node.paths[b].get(), node.cons[a].get(), node.cons[b].get());
        auto it = rects_.find(key);
        if (it != rects_.end() && it->second.pa == node.paths[a] && it->second.pb == node.paths[b] &&
            it->second.ca == node.cons[a] && it->second.cb == node.cons[b]) {
            score = it->second.score;
            brs = it->second.branches;
            return it->second.found;
        }
        bool found = find(node, c, score, brs);
        if (rects_.size() > MAX_MEMO) rects_.clear();
        rects_[key] = RectHit{node.paths[a], node.paths[b], node.cons[a], node.cons[b], found, score, brs};
        return found;
    }

    bool find(const Node& node, const Conflict& c, std::pair<int, i64>& score, std::vector<Branch>& brs) {
        auto [kind, a, b, t, v, v2] = c;
        (void)kind;
        (void)v2;
        const Path* paths[2] = {node.paths[a].get(), node.paths[b].get()};
        int ia, oa, ib, ob;
        if (!turns(*paths[0], t, ia, oa) || !turns(*paths[1], t, ib, ob)) return false;
        std::vector<int> moves;
        for (int m : {ia, oa, ib, ob})
            if (std::find(moves.begin(), moves.end(), m) == moves.end()) moves.push_back(m);
        if (moves.size() > 2) return false;
        for (int m : moves)
            if (std::find(moves.begin(), moves.end(), -m) != moves.end()) return false;
        const int agents[2] = {a, b};
        const std::shared_ptr<Levels> held[2] = {full_levels(node, a), full_levels(node, b)};
        const Levels* levels[2] = {held[0].get(), held[1].get()};
        auto c0 = candidates(*paths[0], t, v, levels[0]);
        auto c1 = candidates(*paths[1], t, v, levels[1]);
        if (fronts_.size() > MAX_MEMO) fronts_.clear();
        // shapes, first found first (a dict's insertion order), by their two barriers
        std::vector<std::pair<i64, std::array<Barrier, 2>>> shapes;
        for (auto& sg1 : c0)
            for (auto& sg2 : c1) {
                i64 ts[2] = {sg1.first, sg2.first}, tg[2] = {sg1.second, sg2.second};
                i64 area = 0;
                Barrier cells[2];
                if (!rectangle(agents, paths, ts, tg, t, v, area, cells)) continue;
                bool known = false;
                for (auto& sh : shapes) known = known || (sh.second[0] == cells[0] && sh.second[1] == cells[1]);
                if (!known) shapes.push_back({area, {std::move(cells[0]), std::move(cells[1])}});
            }
        std::stable_sort(shapes.begin(), shapes.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
        int best = -1;
        std::pair<int, i64> bk{};
        for (size_t q = 0; q < shapes.size(); ++q) {
            int klass = int(cuts(levels[0], shapes[q].second[0])) + int(cuts(levels[1], shapes[q].second[1]));
            std::pair<int, i64> key{klass, shapes[q].first};
            if (best < 0 || key > bk) {
                best = static_cast<int>(q);
                bk = key;
                if (klass == 2) break;
            }
        }
        if (best < 0) return false;
        score = bk;
        brs.clear();
        for (int k = 0; k < 2; ++k) {
            Branch br{agents[k], 'V', 0, 0, {}};
            for (auto& tc : shapes[best].second[k]) br.keys.push_back(vertex_key(dom_.n, tc.first, tc.second));
            brs.push_back(std::move(br));
        }
        return true;
    }

    // rectangle.rectangle_branches: the barrier branches of the node's best rectangle if it beats splitting
    // conflict j as usual
    bool rectangle_branches(const Node& node, size_t j, std::vector<Branch>& out) {
        const std::vector<int>& classes = node.classes;
        double score = classes.empty() ? 0.0 : classes[j];
        bool have = false;
        std::pair<int, i64> sc;
        std::vector<Branch> brs;
        if (find_rectangle(node, node.conflicts[j], sc, brs) && sc.first + 0.5 > score) {
            score = sc.first + 0.5;
            out = brs;
            have = true;
        }
        if (score >= SCAN_BELOW || classes.empty()) return have;
        std::vector<size_t> order;
        for (size_t q = 0; q < node.conflicts.size(); ++q)
            if (std::get<0>(node.conflicts[q]) == VERTEX && q != j) order.push_back(q);
        std::stable_sort(order.begin(), order.end(), [&classes](size_t x, size_t y) { return classes[x] > classes[y]; });
        if (order.size() > MAX_SCAN) order.resize(MAX_SCAN);
        for (size_t q : order) {
            if (find_rectangle(node, node.conflicts[q], sc, brs) && sc.first + 0.5 > score) {
                score = sc.first + 0.5;
                out = brs;
                have = true;
                if (score >= 2.5) break;
            }
        }
        return have;
    }

    // --- CBS's node order ---------------------------------------------------------------------------------------
    struct CEntry {
        i64 f, nc, id;
        NodeP node;
        bool operator>(const CEntry& o) const {
            if (f != o.f) return f > o.f;
            if (nc != o.nc) return nc > o.nc;
            return id > o.id;
        }
    };

    int search_cbs(NodeP root, NodeP& found, double& lb, std::string& reason) {
        classify(*root);
        if (root->h >= DEAD) {
            reason = "two agents have no joint plan (WDG)";
            return HL_INFEASIBLE;
        }
        std::priority_queue<CEntry, std::vector<CEntry>, std::greater<CEntry>> heap;
        heap.push({root->cost + root->h, static_cast<i64>(root->conflicts.size()), root->id, root});
        // With WDG (an expensive h) a child's classes and h are computed when it is popped, not when it is
        // generated (CBS._search, as CBSH2-RTC does): it enters OPEN with the parent's f (pathmax), and goes back
        // if its own f is larger.
        const bool lazy = s_.wdg;
        while (!heap.empty()) {
            lb_on_stop_ = static_cast<double>(heap.top().f);
            i64 f = heap.top().f;
            NodeP node = heap.top().node;
            heap.pop();
            if (!node->classified && !node->conflicts.empty()) {
                i64 bound = node->h;
                classify(*node);
                if (node->h >= DEAD) continue;
                node->h = std::max(node->h, bound);
                if (node->cost + node->h > f) {
                    heap.push({node->cost + node->h, static_cast<i64>(node->conflicts.size()), node->id, node});
                    continue;
                }
            }
            if (node->conflicts.empty()) {
                ++expanded_;
                found = node;
                lb = static_cast<double>(node->cost);
                return HL_SOLVED;
            }
            check_limits();
            ++expanded_;
            NativeCAT* cat = &cat_for(node->paths);
            std::vector<NodeP> children;
            for (int round = 0; round < 64; ++round) {
                size_t j = choose(*node);
                children = split(*node, j, *cat);
                if (!s_.bypass || node->classes[j] == 2) break;
                bool adopted = false;
                for (auto& ch : children) {
                    if (ch && ch->cost == node->cost && ch->conflicts.size() < node->conflicts.size()) {
                        node->paths = ch->paths;
                        cat = &cat_for(node->paths);
                        node->lbs = ch->lbs;
                        node->conflicts = ch->conflicts;
                        node->classified = false;
                        node->classes.clear();
                        ++bypasses_;
                        adopted = true;
                        break;
                    }
                }
                if (!adopted || node->conflicts.empty()) break;
                check_limits();
            }
            if (node->conflicts.empty()) {
                heap.push({node->cost + node->h, 0, node->id, node});
                continue;
            }
            for (auto& ch : children) {
                if (!ch) continue;
                if (lazy) {
                    ch->h = std::max<i64>(0, node->cost + node->h - ch->cost);
                    heap.push({ch->cost + ch->h, static_cast<i64>(ch->conflicts.size()), ch->id, ch});
                    continue;
                }
                classify(*ch);
                ch->h = std::max(ch->h, node->cost + node->h - ch->cost);
                heap.push({ch->cost + ch->h, static_cast<i64>(ch->conflicts.size()), ch->id, ch});
            }
        }
        return HL_INFEASIBLE;
    }

    // --- ECBS ---------------------------------------------------------------------------------------------------
    bool cardinal_side(Node& node, int agent, const Conflict& c) {  // ECBS._cardinal_side
        if (static_cast<i64>(node.paths[agent]->size()) - 1 != node.lbs[agent]) return false;
        return mdd_cardinal(node, agent, c);
    }

    size_t choose_ecbs(Node& node, int& cls) {  // ECBS._choose
        size_t best = 0;
        cls = 0;
        if (!s_.prioritize) {
            std::pair<i64, int> bk{};
            for (size_t j = 0; j < node.conflicts.size(); ++j) {
                const Conflict& c = node.conflicts[j];
                std::pair<i64, int> key{std::get<3>(c), std::get<0>(c) != TARGET};
                if (j == 0 || key < bk) {
                    bk = key;
                    best = j;
                }
            }
            return best;
        }
        std::tuple<int, i64, int> bk{};
        for (size_t j = 0; j < node.conflicts.size(); ++j) {
            const Conflict& c = node.conflicts[j];
            int cl = int(cardinal_side(node, std::get<1>(c), c)) + int(cardinal_side(node, std::get<2>(c), c));
            std::tuple<int, i64, int> key{-cl, std::get<3>(c), std::get<0>(c) != TARGET};
            if (j == 0 || key < bk) {
                bk = key;
                best = j;
                cls = cl;
            }
        }
        return best;
    }

    // ECBS._expand: the children; with bypass, adopt children's paths first while that is allowed.
    std::vector<NodeP> expand_ecbs(const NodeP& node, double bound, bool& bypassed) {
        NativeCAT* cat = &cat_for(node->paths);
        bypassed = false;
        std::vector<NodeP> children;
        for (int round = 0; round < 64; ++round) {
            int cl = 0;
            size_t j = choose_ecbs(*node, cl);
            Conflict c = node->conflicts[j];
            children.clear();
            for (auto& br : branches(c)) {
                NodeP ch = child(*node, br, *cat);
                if (ch) children.push_back(ch);
            }
            if (!s_.bypass || cl == 2) return children;
            NodeP best;
            for (auto& ch : children) {
                if (static_cast<double>(ch->cost) <= bound && ch->conflicts.size() < node->conflicts.size()) {
                    if (!best || std::make_pair(ch->conflicts.size(), ch->cost) <
                                     std::make_pair(best->conflicts.size(), best->cost))
                        best = ch;
                }
            }
            if (!best) return children;
            int i = 0;
            while (i < k_ && best->paths[i] == node->paths[i]) ++i;
            node->paths = best->paths;
            cat = &cat_for(node->paths);
            node->cost = best->cost;
            node->conflicts = best->conflicts;
            node->mdds[i] = nullptr;
            ++bypasses_;
            if (!bypassed) node->id = ++ids_;
            bypassed = true;
            if (node->conflicts.empty()) return {};
            check_limits();
        }
        return children;
    }

    // ECBS and EES take a node: conflict-free, it is the solution (true); else the limits are checked and it counts
    // as expanded (ECBS._search, ECBS._search_ees)
    bool taken(const NodeP& node, i64 lb_min, NodeP& found, double& lb_out) {
        if (node->conflicts.empty()) {
            ++expanded_;
            found = node;
            lb_out = static_cast<double>(lb_min);
            return true;
        }
        check_limits();  // before the count: it reads the memory every 64 expansions
        ++expanded_;
        return false;
    }

    int search_ecbs(NodeP root, NodeP& found, double& lb_out) {
        const double w = s_.w;
        using LE = std::pair<i64, i64>;                // (lb, id)
        using FE = std::tuple<i64, i64, i64>;          // (conflicts, cost, id)
        std::priority_queue<LE, std::vector<LE>, std::greater<LE>> open, outside;  // outside: (cost, id), not in FOCAL
        std::priority_queue<FE, std::vector<FE>, std::greater<FE>> focal;
        std::unordered_map<i64, NodeP> nodes;
        nodes[root->id] = root;
        open.push({root->lb, root->id});
        outside.push({root->cost, root->id});
        i64 lb_min = root->lb;
        auto admit = [&](double bound) {  // every alive node outside FOCAL with cost <= bound goes in
            while (!outside.empty() && static_cast<double>(outside.top().first) <= bound) {
                i64 id = outside.top().second;
                outside.pop();
                auto it = nodes.find(id);
                if (it == nodes.end()) continue;
                focal.push({static_cast<i64>(it->second->conflicts.size()), it->second->cost, id});
            }
        };
        auto clean_open = [&]() {
            while (!open.empty() && !nodes.count(open.top().second)) open.pop();
        };
        admit(w * static_cast<double>(lb_min));
        while (!nodes.empty()) {
            clean_open();
            if (open.top().first > lb_min) {
                lb_min = open.top().first;
                admit(w * static_cast<double>(lb_min));
            }
            lb_on_stop_ = static_cast<double>(lb_min);
            i64 nid = std::get<2>(focal.top());
            focal.pop();
            NodeP node = nodes[nid];
            nodes.erase(nid);
            if (taken(node, lb_min, found, lb_out)) return HL_SOLVED;
            bool bypassed = false;
            double bound = w * static_cast<double>(lb_min);
            std::vector<NodeP> children = expand_ecbs(node, bound, bypassed);
            if (bypassed && node->conflicts.empty()) children = {node};
            for (auto& ch : children) {
                nodes[ch->id] = ch;
                open.push({ch->lb, ch->id});
                if (static_cast<double>(ch->cost) <= w * static_cast<double>(lb_min))
                    focal.push({static_cast<i64>(ch->conflicts.size()), ch->cost, ch->id});
                else
                    outside.push({ch->cost, ch->id});
            }
            if (nodes.empty()) break;
            clean_open();
            i64 new_lb = open.top().first;
            if (new_lb != lb_min) {
                lb_min = new_lb;
                admit(w * static_cast<double>(lb_min));
            }
        }
        return HL_INFEASIBLE;
    }

    // ECBS._search_ees: explicit estimation search over the nodes (Thayer, Dionne & Ruml 2011, as EECBS uses it):
    // CLEANUP by lb, OPEN by f^ = cost + h^, FOCAL by conflicts among the nodes with f^ <= w * min f^. The
    // estimate h^ = d / (1 - e_d) * e_h (d the node's conflicts; e_h, e_d the one-step errors averaged online)
    // steers which node is taken, never the bound: a node is taken only if its cost is <= w * LB, or it is
    // CLEANUP's head. The same heaps, ties (by id) and float arithmetic as the Python one, so the same nodes.
    int search_ees(NodeP root, NodeP& found, double& lb_out) {
        const double w = s_.w;
        using IE = std::pair<i64, i64>;                  // CLEANUP: (lb, id)
        using DE = std::pair<double, i64>;               // OPEN and the pending list: (f^, id)
        using FE = std::tuple<i64, double, i64>;         // FOCAL: (conflicts, f^, id)
        std::priority_queue<IE, std::vector<IE>, std::greater<IE>> cleanup;
        std::priority_queue<DE, std::vector<DE>, std::greater<DE>> open, pending;  // pending: alive, not in FOCAL
        std::priority_queue<FE, std::vector<FE>, std::greater<FE>> focal;
        std::unordered_map<i64, NodeP> alive;
        alive[root->id] = root;
        cleanup.push({root->lb, root->id});
        open.push({static_cast<double>(root->cost), root->id});
        pending.push({static_cast<double>(root->cost), root->id});
        double err_h = 0.0, err_d = 0.0;
        i64 n_err = 0;
        auto clean = [&](auto& heap, auto id_of) {
            while (!alive.count(id_of(heap.top()))) heap.pop();
        };
        auto pair_id = [](const auto& e) { return e.second; };
        while (!alive.empty()) {
            clean(cleanup, pair_id);
            i64 lb_min = cleanup.top().first;
            lb_on_stop_ = static_cast<double>(lb_min);
            clean(open, pair_id);
            double bound_f = w * open.top().first + 1e-9;
            while (!pending.empty() && pending.top().first <= bound_f) {
                DE e = pending.top();
                pending.pop();
                auto it = alive.find(e.second);
                if (it != alive.end()) focal.push({static_cast<i64>(it->second->conflicts.size()), e.first, e.second});
            }
            while (!focal.empty() && (!alive.count(std::get<2>(focal.top())) || std::get<1>(focal.top()) > bound_f)) {
                FE e = focal.top();
                focal.pop();
                if (alive.count(std::get<2>(e))) pending.push({std::get<1>(e), std::get<2>(e)});  // waits to be within w
            }
            double bound = w * static_cast<double>(lb_min);
            NodeP node;
            if (!focal.empty() && static_cast<double>(alive[std::get<2>(focal.top())]->cost) <= bound)
                node = alive[std::get<2>(focal.top())];
            else if (static_cast<double>(alive[open.top().second]->cost) <= bound)
                node = alive[open.top().second];
            else
                node = alive[cleanup.top().second];
            alive.erase(node->id);
            if (taken(node, lb_min, found, lb_out)) return HL_SOLVED;
            i64 parent_cost = node->cost, parent_d = static_cast<i64>(node->conflicts.size());
            bool bypassed = false;
            std::vector<NodeP> children = expand_ecbs(node, bound, bypassed);
            if (bypassed && node->conflicts.empty()) {
                children = {node};
            } else if (!children.empty()) {
                const NodeP* best = &children[0];  // the first of the least (cost, conflicts)
                for (const NodeP& ch : children)
                    if (std::make_pair(ch->cost, ch->conflicts.size()) <
                        std::make_pair((*best)->cost, (*best)->conflicts.size()))
                        best = &ch;
                ++n_err;
                err_h += (static_cast<double>(std::max<i64>(0, (*best)->cost - parent_cost)) - err_h) /
                         static_cast<double>(n_err);
                err_d += (static_cast<double>(std::max<i64>(0, static_cast<i64>((*best)->conflicts.size()) - parent_d + 1)) -
                          err_d) / static_cast<double>(n_err);
            }
            double e_d = std::min(err_d, 0.99);
            for (const NodeP& ch : children) {
                double d = static_cast<double>(ch->conflicts.size());
                double fv = static_cast<double>(ch->cost) + (d / (1.0 - e_d)) * err_h;
                alive[ch->id] = ch;
                cleanup.push({ch->lb, ch->id});
                open.push({fv, ch->id});
                pending.push({fv, ch->id});
            }
        }
        return HL_INFEASIBLE;
    }
};

py::tuple high_level(NativeDomain& dom, const std::vector<int>& starts, const std::vector<int>& goals,
                     const py::dict& opts) {
    Settings s;
    s.ecbs = opts["ecbs"].cast<bool>();
    s.w = opts["w"].cast<double>();
    s.max_nodes = opts["max_nodes"].cast<i64>();
    s.max_expansions = opts["max_expansions"].cast<i64>();
    s.max_memory_mb = opts["max_memory_mb"].cast<double>();
    s.deadline_s = opts["deadline_s"].cast<double>();
    s.target_reasoning = opts["target_reasoning"].cast<bool>();
    s.prioritize = opts["prioritize"].cast<bool>();
    s.bypass = opts["bypass"].cast<bool>();
    s.heuristic = opts["heuristic"].cast<bool>();
    s.disjoint = opts["disjoint"].cast<bool>();
    s.target_first = opts["target_first"].cast<bool>();
    s.target_claim = opts["target_claim"].cast<bool>();
    s.memo_infeasible = opts["memo_infeasible"].cast<bool>();
    s.corridor = opts["corridor"].cast<bool>();
    s.rectangle = opts["rectangle"].cast<bool>();
    s.width = opts["width"].cast<int>();
    if (opts.contains("wdg")) s.wdg = opts["wdg"].cast<bool>();
    if (opts.contains("wdg_nodes")) s.wdg_nodes = opts["wdg_nodes"].cast<i64>();
    if (opts.contains("mdd_levels_cap")) s.mdd_levels_cap = std::max<i64>(1, opts["mdd_levels_cap"].cast<i64>());
    if (opts.contains("window")) s.window = opts["window"].cast<i64>();
    if (opts.contains("ees")) s.ees = opts["ees"].cast<bool>();
    if (opts.contains("base")) {
        s.base = opts["base"].cast<std::vector<int>>();
        std::sort(s.base.begin(), s.base.end());
        s.base.erase(std::unique(s.base.begin(), s.base.end()), s.base.end());
    }
    Search search(dom, starts, goals, s);
    return search.run();
}

}  // namespace

void register_highlevel(py::module_& m) {
    m.def("high_level", &high_level, py::arg("dom"), py::arg("starts"), py::arg("goals"), py::arg("options"),
          "CBS or ECBS(w) over dom (cbs.py, ecbs.py): (status, paths | None, lower bound, expanded, generated, "
          "low-level expanded, bypasses, reason, bytes allocated for its nodes)");
}
