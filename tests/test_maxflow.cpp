#include "camo_test.hpp"

#include <algorithm>
#include <limits>
#include <string>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_maxflow {

namespace {

// ---- Independent oracles -------------------------------------------------------------------

// Edmonds-Karp on a dense capacity matrix (node ids 0..n-1, source n, sink n+1).
template <class T>
struct DenseEK {
    int n = 0;  // including the two terminals
    std::vector<T> cap;
    explicit DenseEK(int inner) : n(inner + 2), cap(std::size_t(n) * std::size_t(n), T(0)) {}
    int s() const { return n - 2; }
    int t() const { return n - 1; }
    T& at(int i, int j) { return cap[std::size_t(i) * std::size_t(n) + std::size_t(j)]; }
    T run() {
        T total = 0;
        std::vector<int> pred(static_cast<std::size_t>(n));
        std::vector<int> queue(static_cast<std::size_t>(n));
        for (;;) {
            std::fill(pred.begin(), pred.end(), -1);
            pred[std::size_t(s())] = s();
            std::size_t qh = 0, qt = 0;
            queue[qt++] = s();
            while (qh < qt && pred[std::size_t(t())] < 0) {
                const int u = queue[qh++];
                for (int v = 0; v < n; ++v)
                    if (pred[std::size_t(v)] < 0 && at(u, v) > 0) {
                        pred[std::size_t(v)] = u;
                        queue[qt++] = v;
                    }
            }
            if (pred[std::size_t(t())] < 0) return total;
            T b = std::numeric_limits<T>::max();
            for (int v = t(); v != s(); v = pred[std::size_t(v)]) b = std::min(b, at(pred[std::size_t(v)], v));
            for (int v = t(); v != s(); v = pred[std::size_t(v)]) {
                at(pred[std::size_t(v)], v) -= b;
                at(v, pred[std::size_t(v)]) += b;
            }
            total += b;
        }
    }
    // After run(): which inner nodes are reachable from the source in the residual graph.
    std::vector<char> reachable() {
        std::vector<char> seen(std::size_t(n), 0);
        std::vector<int> stack{s()};
        seen[std::size_t(s())] = 1;
        while (!stack.empty()) {
            const int u = stack.back();
            stack.pop_back();
            for (int v = 0; v < n; ++v)
                if (!seen[std::size_t(v)] && at(u, v) > 0) {
                    seen[std::size_t(v)] = 1;
                    stack.push_back(v);
                }
        }
        seen.resize(std::size_t(n - 2));
        return seen;
    }
};

// Edmonds-Karp on adjacency lists, for graphs too large for a matrix (the grid test).
struct SparseEK {
    struct E {
        int to;
        long long c;
    };
    int n;
    std::vector<E> e;
    std::vector<std::vector<int>> adj;
    explicit SparseEK(int inner) : n(inner + 2), adj(std::size_t(inner + 2)) {}
    void add(int i, int j, long long c) {
        adj[std::size_t(i)].push_back(int(e.size()));
        e.push_back(E{j, c});
        adj[std::size_t(j)].push_back(int(e.size()));
        e.push_back(E{i, 0});
    }
    long long run() {
        const int s = n - 2, t = n - 1;
        long long total = 0;
        std::vector<int> pred_edge(static_cast<std::size_t>(n));
        for (;;) {
            std::fill(pred_edge.begin(), pred_edge.end(), -1);
            std::vector<int> q{s};
            std::vector<char> seen(std::size_t(n), 0);
            seen[std::size_t(s)] = 1;
            for (std::size_t h = 0; h < q.size() && !seen[std::size_t(t)]; ++h)
                for (int id : adj[std::size_t(q[h])]) {
                    const int v = e[std::size_t(id)].to;
                    if (!seen[std::size_t(v)] && e[std::size_t(id)].c > 0) {
                        seen[std::size_t(v)] = 1;
                        pred_edge[std::size_t(v)] = id;
                        q.push_back(v);
                    }
                }
            if (!seen[std::size_t(t)]) return total;
            long long b = std::numeric_limits<long long>::max();
            for (int v = t; v != s; v = e[std::size_t(pred_edge[std::size_t(v)] ^ 1)].to)
                b = std::min(b, e[std::size_t(pred_edge[std::size_t(v)])].c);
            for (int v = t; v != s; v = e[std::size_t(pred_edge[std::size_t(v)] ^ 1)].to) {
                e[std::size_t(pred_edge[std::size_t(v)])].c -= b;
                e[std::size_t(pred_edge[std::size_t(v)] ^ 1)].c += b;
            }
            total += b;
        }
    }
};

// A random graph description, replayed into MaxFlow and into the oracles.
template <class T>
struct RandGraph {
    int n = 0;
    struct Ed {
        int i, j;
        T cij, cji;
    };
    struct Tw {
        int i;
        T cs, ct;
    };
    std::vector<Ed> edges;
    std::vector<Tw> tws;  // possibly several per node
};

template <class T>
T draw_cap(camo::detail::Rng& r, int kind) {
    // kind 0: small integers with many zeros, 1: large (sums stay below 2^31), 2: fractional
    // (floating types only), 3: very large (long long only)
    if (r.below(4) == 0) return T(0);
    if (kind == 0) return T(r.below(10));
    if (kind == 1) return T(r.between(100000, 1500000));
    if (kind == 3) return T(r.between(1000000000000LL, 1000000000000000LL));
    return T(double(r.below(1000)) / 3.0 + 0.1 * double(r.below(7)));
}

template <class T>
RandGraph<T> random_graph(camo::detail::Rng& r, int kind) {
    RandGraph<T> g;
    g.n = int(r.between(2, 30));
    const double density = std::vector<double>{0.05, 0.2, 0.5, 0.9}[static_cast<std::size_t>(r.below(4))];
    for (int i = 0; i < g.n; ++i)
        for (int j = i + 1; j < g.n; ++j)
            if (r.uniform() < density) {
                if (r.below(2)) {
                    g.edges.push_back({i, j, draw_cap<T>(r, kind), draw_cap<T>(r, kind)});
                } else {
                    g.edges.push_back({j, i, draw_cap<T>(r, kind), draw_cap<T>(r, kind)});
                }
                if (r.below(10) == 0) g.edges.push_back({i, j, draw_cap<T>(r, kind), T(0)});  // parallel edge
            }
    for (int i = 0; i < g.n; ++i) {
        const int reps = int(r.below(3));  // 0, 1 or 2 calls: exercises the accumulation
        for (int k = 0; k < reps; ++k) g.tws.push_back({i, draw_cap<T>(r, kind), draw_cap<T>(r, kind)});
    }
    return g;
}

template <class T>
void load(camo::detail::MaxFlow<T>& mf, const RandGraph<T>& g) {
    mf.add_node(g.n);
    for (const auto& e : g.edges) mf.add_edge(e.i, e.j, e.cij, e.cji);
    for (const auto& t : g.tws) mf.add_tweights(t.i, t.cs, t.ct);
}

template <class T>
DenseEK<T> dense_of(const RandGraph<T>& g) {
    DenseEK<T> ek(g.n);
    for (const auto& e : g.edges) {
        ek.at(e.i, e.j) += e.cij;
        ek.at(e.j, e.i) += e.cji;
    }
    for (const auto& t : g.tws) {
        ek.at(ek.s(), t.i) += t.cs;
        ek.at(t.i, ek.t()) += t.ct;
    }
    return ek;
}

// Capacity of the cut (S = nodes with on_source_side) computed from the input capacities.
template <class T>
T cut_capacity(const RandGraph<T>& g, const camo::detail::MaxFlow<T>& mf) {
    T c = 0;
    for (const auto& e : g.edges) {
        const bool si = mf.on_source_side(e.i), sj = mf.on_source_side(e.j);
        if (si && !sj) c += e.cij;
        if (sj && !si) c += e.cji;
    }
    for (const auto& t : g.tws) c += mf.on_source_side(t.i) ? t.ct : t.cs;
    return c;
}

// Returns how many of the graphs had a non-trivial answer: a positive flow and a cut with inner
// nodes on both sides (so agreeing with the oracle says something).
template <class T>
int check_random_graphs(std::uint64_t seed, int count, int kind, bool exact) {
    camo::detail::Rng r(seed);
    int nontrivial = 0;
    camo::detail::MaxFlow<T> mf;
    for (int it = 0; it < count; ++it) {
        const RandGraph<T> g = random_graph<T>(r, kind);
        mf.clear();
        load(mf, g);
        REQUIRE(mf.status().ok());
        const T flow = mf.solve().value();
        DenseEK<T> ek = dense_of(g);
        const T ref = ek.run();
        const T cut = cut_capacity(g, mf);
        if (exact) {
            CHECK(flow == ref);
            CHECK(cut == ref);
            // The source side is exactly the residual-reachable set, which is the same for every
            // maximum flow, so it must match the oracle's.
            const std::vector<char> reach = ek.reachable();
            int mismatches = 0;
            for (int i = 0; i < g.n; ++i) mismatches += (reach[std::size_t(i)] != 0) != mf.on_source_side(i);
            CHECK(mismatches == 0);
        } else {
            const double tol = 1e-9 * (1.0 + std::fabs(double(ref)));
            CHECK(std::fabs(double(flow) - double(ref)) <= tol);
            CHECK(std::fabs(double(cut) - double(ref)) <= tol);
        }
        int source_side = 0;
        for (int i = 0; i < g.n; ++i) source_side += mf.on_source_side(i) ? 1 : 0;
        if (ref > T(0) && source_side > 0 && source_side < g.n) ++nontrivial;
    }
    return nontrivial;
}

}  // namespace

TEST_CASE("maxflow: random graphs vs dense Edmonds-Karp (int, long long, float, double)") {
    int total = 0;  // graphs with a positive flow and inner nodes on both sides of the cut (of 340)
    total += check_random_graphs<int>(1, 100, 0, true);
    total += check_random_graphs<int>(2, 40, 1, true);  // large capacities (totals < 2^31)
    total += check_random_graphs<long long>(3, 40, 3, true);
    total += check_random_graphs<double>(4, 60, 0, true);   // integer-valued doubles are exact
    total += check_random_graphs<double>(5, 80, 2, false);  // fractional capacities
    total += check_random_graphs<float>(6, 20, 0, true);
    CHECK(total >= 150);  // 170 with these seeds
}

TEST_CASE("maxflow: fractional doubles terminate and saturate without epsilon drift") {
    // Capacities like 0.1, 0.2, 1/3 do not add up exactly; the solver must still stop and
    // agree with the oracle. A chain with many parallel near-equal paths stresses this.
    camo::detail::Rng r(11);
    for (int rep = 0; rep < 20; ++rep) {
        const int n = 12;
        RandGraph<double> g;
        g.n = n;
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j)
                if (i != j && r.below(3) == 0) g.edges.push_back({i, j, 0.1 * double(1 + r.below(5)), 1.0 / 3.0});
        for (int i = 0; i < n; ++i) g.tws.push_back({i, 0.1 + 0.2 * double(r.below(3)), 0.3 * double(r.below(3))});
        g.tws.push_back({0, 1e-300, 0.0});  // a tiny capacity is still a capacity
        camo::detail::MaxFlow<double> mf;
        load(mf, g);
        const double flow = mf.solve().value();
        DenseEK<double> ek = dense_of(g);
        const double ref = ek.run();
        CHECK(std::fabs(flow - ref) <= 1e-12);
        CHECK(std::fabs(cut_capacity(g, mf) - ref) <= 1e-12);
    }
    // Exact saturation: 0.1 + 0.2 on the source side against 0.3 on the sink side.
    camo::detail::MaxFlow<double> mf(2);
    mf.add_tweights(0, 0.1, 0);
    mf.add_tweights(0, 0.2, 0);
    mf.add_edge(0, 1, 0.3, 0);
    mf.add_tweights(1, 0, 0.3);
    const double f = mf.solve().value();
    CHECK(f == doctest::Approx(0.3).epsilon(1e-15));
}

TEST_CASE("maxflow: 40x40 grid with random weights vs Edmonds-Karp") {
    const int W = 40, H = 40;
    camo::detail::Rng r(21);
    for (int rep = 0; rep < 2; ++rep) {
        camo::detail::MaxFlow<long long> mf(W * H, 2 * W * H);
        camo::detail::MaxFlow<double> md(W * H, 2 * W * H);
        SparseEK ek(W * H);
        const int s = W * H, t = W * H + 1;
        std::vector<long long> cs(std::size_t(W * H), 0), ct(std::size_t(W * H), 0);
        struct Ed {
            int i, j;
            long long a, b;
        };
        std::vector<Ed> edges;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const int i = y * W + x;
                if (x + 1 < W) edges.push_back({i, i + 1, (long long)r.between(1, 100), (long long)r.between(1, 100)});
                if (y + 1 < H) edges.push_back({i, i + W, (long long)r.between(1, 100), (long long)r.between(1, 100)});
                // Seam-like terminals: left column from the source, right column to the sink,
                // plus scattered random links.
                if (x == 0) cs[std::size_t(i)] += 1000;
                if (x == W - 1) ct[std::size_t(i)] += 1000;
                if (r.below(10) == 0) cs[std::size_t(i)] += r.between(0, 200);
                if (r.below(10) == 0) ct[std::size_t(i)] += r.between(0, 200);
            }
        for (const auto& e : edges) {
            mf.add_edge(e.i, e.j, e.a, e.b);
            md.add_edge(e.i, e.j, double(e.a), double(e.b));
            ek.add(e.i, e.j, e.a);
            ek.add(e.j, e.i, e.b);
        }
        for (int i = 0; i < W * H; ++i) {
            mf.add_tweights(i, cs[std::size_t(i)], ct[std::size_t(i)]);
            md.add_tweights(i, double(cs[std::size_t(i)]), double(ct[std::size_t(i)]));
            if (cs[std::size_t(i)] > 0) ek.add(s, i, cs[std::size_t(i)]);
            if (ct[std::size_t(i)] > 0) ek.add(i, t, ct[std::size_t(i)]);
        }
        const long long ref = ek.run();
        const long long flow = mf.solve().value();
        CHECK(flow == ref);
        CHECK(md.solve().value() == double(ref));
        long long cut = 0;
        for (const auto& e : edges) {
            const bool si = mf.on_source_side(e.i), sj = mf.on_source_side(e.j);
            if (si && !sj) cut += e.a;
            if (sj && !si) cut += e.b;
            CHECK(si == md.on_source_side(e.i));
        }
        for (int i = 0; i < W * H; ++i) cut += mf.on_source_side(i) ? ct[std::size_t(i)] : cs[std::size_t(i)];
        CHECK(cut == ref);
    }
}

TEST_CASE("maxflow: the sparse oracle agrees with the dense one") {
    camo::detail::Rng r(31);
    for (int it = 0; it < 30; ++it) {
        const RandGraph<long long> g = random_graph<long long>(r, 0);
        SparseEK sp(g.n);
        for (const auto& e : g.edges) {
            sp.add(e.i, e.j, e.cij);
            sp.add(e.j, e.i, e.cji);
        }
        for (const auto& t : g.tws) {
            sp.add(g.n, t.i, t.cs);
            sp.add(t.i, g.n + 1, t.ct);
        }
        CHECK(sp.run() == dense_of(g).run());
    }
}

TEST_CASE("maxflow: clear() and reuse, incremental solve, small cases") {
    camo::detail::Rng r(41);
    const RandGraph<int> g1 = random_graph<int>(r, 0);
    const RandGraph<int> g2 = random_graph<int>(r, 0);
    camo::detail::MaxFlow<int> a;
    load(a, g1);
    const int f1 = a.solve().value();
    std::vector<char> side1;
    for (int i = 0; i < g1.n; ++i) side1.push_back(a.on_source_side(i));
    a.clear();
    CHECK(a.node_count() == 0);
    CHECK(a.edge_count() == 0);
    load(a, g2);
    camo::detail::MaxFlow<int> fresh;
    load(fresh, g2);
    CHECK(a.solve().value() == fresh.solve().value());
    for (int i = 0; i < g2.n; ++i) CHECK(a.on_source_side(i) == fresh.on_source_side(i));
    a.clear();
    load(a, g1);
    CHECK(a.solve().value() == f1);
    for (int i = 0; i < g1.n; ++i) CHECK(a.on_source_side(i) == (side1[std::size_t(i)] != 0));

    // Adding links after solve() continues from the residual graph.
    RandGraph<int> first = g2, rest = g2;
    first.edges.resize(g2.edges.size() / 2);
    rest.edges.erase(rest.edges.begin(), rest.edges.begin() + std::ptrdiff_t(g2.edges.size() / 2));
    first.tws.resize(g2.tws.size() / 2);
    rest.tws.erase(rest.tws.begin(), rest.tws.begin() + std::ptrdiff_t(g2.tws.size() / 2));
    camo::detail::MaxFlow<int> inc;
    load(inc, first);
    (void)inc.solve();
    for (const auto& e : rest.edges) inc.add_edge(e.i, e.j, e.cij, e.cji);
    for (const auto& t : rest.tws) inc.add_tweights(t.i, t.cs, t.ct);
    CHECK(inc.solve().value() == dense_of(g2).run());

    // Closed forms.
    camo::detail::MaxFlow<int> empty;
    CHECK(empty.solve().value() == 0);
    camo::detail::MaxFlow<int> one(1);
    one.add_tweights(0, 5, 3);  // min(5, 3) is paid by every cut
    CHECK(one.solve().value() == 3);
    CHECK(one.on_source_side(0));  // residual 2 from the source
    one.add_tweights(0, 0, 4);     // now 5 vs 7
    CHECK(one.solve().value() == 5);
    CHECK(!one.on_source_side(0));
    camo::detail::MaxFlow<int> chain(3);
    CHECK(chain.add_node(2) == 3);
    CHECK(chain.node_count() == 5);
    chain.add_tweights(0, 10, 0);
    for (int i = 0; i + 1 < 5; ++i) chain.add_edge(i, i + 1, 10 - i, 0);
    chain.add_edge(2, 2, 100, 100);  // self-loop: no effect
    chain.add_tweights(4, 0, 10);
    CHECK(chain.solve().value() == 7);  // bottleneck edge 3 -> 4
    for (int i = 0; i < 5; ++i) CHECK(chain.on_source_side(i) == (i <= 3));
    CHECK(!chain.on_source_side(-1));
    CHECK(!chain.on_source_side(5));
}

TEST_CASE("maxflow: bad calls are recorded and reported by solve()") {
    {
        camo::detail::MaxFlow<int> g(3);
        g.add_edge(0, 3, 1, 1);
        CHECK(g.status().code() == camo::Errc::out_of_bounds);
        CHECK(g.status().message().find("j = 3") != std::string::npos);
        CHECK(g.status().message().find("[0, 3)") != std::string::npos);
        g.add_edge(0, 1, -1, 0);  // second error: does not replace the first
        CHECK(g.status().message().find("j = 3") != std::string::npos);
        CAMO_CHECK_ERROR(g.solve(), camo::Errc::out_of_bounds);
        g.clear();
        CHECK(g.status().ok());
        g.add_node(2);
        g.add_edge(0, 1, 3, 0);
        g.add_tweights(0, 3, 0);
        g.add_tweights(1, 0, 3);
        CHECK(g.solve().value() == 3);
    }
    {
        camo::detail::MaxFlow<int> g(2);
        g.add_edge(-1, 1, 1, 1);
        CAMO_CHECK_ERROR(g.solve(), camo::Errc::out_of_bounds);
    }
    {
        camo::detail::MaxFlow<int> g(2);
        g.add_tweights(2, 1, 1);
        CHECK(g.status().message().find("i = 2") != std::string::npos);
        CAMO_CHECK_ERROR(g.solve(), camo::Errc::out_of_bounds);
    }
    {
        camo::detail::MaxFlow<int> g(2);
        g.add_edge(0, 1, 1, -2);
        CHECK(g.status().message().find("cap_ji = -2") != std::string::npos);
        CAMO_CHECK_ERROR(g.solve(), camo::Errc::invalid_argument);
    }
    {
        camo::detail::MaxFlow<double> g(2);
        g.add_tweights(0, std::nan(""), 0);
        CHECK(g.status().message().find("cap_source = NaN") != std::string::npos);
        CAMO_CHECK_ERROR(g.solve(), camo::Errc::invalid_argument);
    }
    {
        camo::detail::MaxFlow<double> g(2);
        g.add_edge(0, 1, 1, std::numeric_limits<double>::infinity());
        CAMO_CHECK_ERROR(g.solve(), camo::Errc::invalid_argument);
    }
    {
        camo::detail::MaxFlow<float> g(2);
        g.add_tweights(1, 0, -0.5f);
        CAMO_CHECK_ERROR(g.solve(), camo::Errc::invalid_argument);
    }
    {
        camo::detail::MaxFlow<int> g(2);
        g.add_tweights(0, std::numeric_limits<int>::max(), 0);
        CHECK(g.status().ok());
        g.add_tweights(1, 0, 1);  // the total would overflow int
        CHECK(g.status().code() == camo::Errc::limit_exceeded);
        CAMO_CHECK_ERROR(g.solve(), camo::Errc::limit_exceeded);
    }
    {
        camo::detail::MaxFlow<int> g(1);
        CHECK(g.add_node(-1) == 1);
        CAMO_CHECK_ERROR(g.solve(), camo::Errc::invalid_argument);
    }
}

TEST_CASE("maxflow: try_solve() returns the recorded error without raising, else what solve() returns") {
    camo::detail::MaxFlow<double> g(2);
    g.add_edge(0, 1, 1, std::nan(""));
    const camo::Expected<double> r = g.try_solve();  // never throws, in either mode
    CHECK(r.status().code() == camo::Errc::invalid_argument);
    CHECK(r.status().message() == g.status().message());
    CAMO_CHECK_ERROR(g.solve(), camo::Errc::invalid_argument);
    g.clear();
    g.add_node(2);
    g.add_edge(0, 1, 2.5, 0);
    g.add_tweights(0, 4, 0);
    g.add_tweights(1, 0, 3);
    const camo::Expected<double> f = g.try_solve();
    REQUIRE(f.ok());
    CHECK(*f == 2.5);
    CHECK(g.on_source_side(0));
    CHECK(!g.on_source_side(1));
    camo::detail::MaxFlow<double> h(2);
    h.add_edge(0, 1, 2.5, 0);
    h.add_tweights(0, 4, 0);
    h.add_tweights(1, 0, 3);
    CHECK(h.solve().value() == *f);
}

}  // namespace unit_maxflow
