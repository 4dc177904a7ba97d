#include "camo_test.hpp"

#include <algorithm>
#include <limits>
#include <string>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_labeling {

namespace {

// Random problem of the paper's form. Labels may repeat values; edges may be parallel or
// self-loops. Unary: `paper_like` gives each node u*(label - target)^2 (the immersion term of
// eq. 3 against a fixed background value, on the same scale as the pairwise terms); otherwise
// independent values in [-5, 60), so that the pairwise terms (up to ~2e4) dominate.
camo::LabelingProblem random_problem(camo::detail::Rng& r, int max_nodes, int max_labels, bool paper_like = false) {
    camo::LabelingProblem p;
    const int L = int(r.between(1, max_labels));
    p.num_nodes = int(r.between(1, max_nodes));
    for (int l = 0; l < L; ++l) p.labels.push_back(r.below(8) == 0 && l > 0 ? p.labels[0] : 10.0 * r.uniform(0, 10));
    for (int i = 0; i < p.num_nodes; ++i) {
        const double target = r.uniform(0, 100), u = r.uniform(0, 1);
        for (int l = 0; l < L; ++l) {
            const double t = p.labels[std::size_t(l)] - target;
            p.unary.push_back(paper_like ? u * t * t : r.uniform(-5, 60));
        }
    }
    const int m = int(r.between(0, 2 * p.num_nodes));
    for (int k = 0; k < m; ++k) {
        camo::LabelingProblem::Edge e;
        e.a = int(r.below(std::uint64_t(p.num_nodes)));
        e.b = int(r.below(std::uint64_t(p.num_nodes)));
        e.w = r.below(6) == 0 ? 0.0 : r.uniform(0, 1);
        e.d = r.below(3) == 0 ? 0.0 : r.uniform(-50, 50);
        p.edges.push_back(e);
        if (r.below(8) == 0) p.edges.push_back(e);  // parallel edge
    }
    return p;
}

// Naive enumeration of all L^n assignments with labeling_energy().
double brute_min(const camo::LabelingProblem& p, std::vector<int>* argmin = nullptr) {
    const int L = int(p.labels.size());
    std::vector<int> x(std::size_t(p.num_nodes), 0);
    double best = std::numeric_limits<double>::infinity();
    for (;;) {
        const double e = camo::labeling_energy(p, x);
        if (e < best) {
            best = e;
            if (argmin) *argmin = x;
        }
        std::size_t k = 0;
        while (k < x.size() && ++x[k] == L) x[k++] = 0;
        if (k == x.size()) break;
    }
    return best;
}

bool close(double a, double b) { return std::fabs(a - b) <= 1e-9 * (1.0 + std::fabs(a) + std::fabs(b)); }

// True if some swap move (any reassignment of the alpha/beta nodes among {alpha, beta})
// lowers the energy of x by more than rounding. Enumerates all 2^m reassignments.
bool has_improving_swap(const camo::LabelingProblem& p, const std::vector<int>& x) {
    const int L = int(p.labels.size());
    const double e0 = camo::labeling_energy(p, x);
    for (int a = 0; a < L; ++a)
        for (int b = a + 1; b < L; ++b) {
            std::vector<int> nodes;
            for (int i = 0; i < p.num_nodes; ++i)
                if (x[std::size_t(i)] == a || x[std::size_t(i)] == b) nodes.push_back(i);
            REQUIRE(nodes.size() <= 16);
            std::vector<int> y = x;
            for (std::uint32_t mask = 0; mask < (1u << nodes.size()); ++mask) {
                for (std::size_t k = 0; k < nodes.size(); ++k) y[std::size_t(nodes[k])] = (mask >> k) & 1u ? b : a;
                if (camo::labeling_energy(p, y) < e0 - 1e-9 * (1.0 + std::fabs(e0))) return true;
            }
        }
    return false;
}

}  // namespace

TEST_CASE("labeling: solve_exact matches naive enumeration") {
    camo::detail::Rng r(101);
    for (int it = 0; it < 150; ++it) {
        const camo::LabelingProblem p = random_problem(r, 7, 4);
        const camo::LabelingResult ex = camo::solve_exact(p).value();
        const double ref = brute_min(p);
        CHECK(close(ex.energy, ref));
        CHECK(ex.energy == camo::labeling_energy(p, ex.label));
        REQUIRE(ex.label.size() == std::size_t(p.num_nodes));
        for (int l : ex.label) CHECK((l >= 0 && l < int(p.labels.size())));
    }
}

TEST_CASE("labeling: alpha-beta swap vs the exact optimum, and swap local optimality") {
    camo::detail::Rng r(202);
    for (int kind = 0; kind < 2; ++kind) {
        const bool paper_like = kind == 0;
        int optimal = 0, total = 0;
        for (int it = 0; it < (paper_like ? 250 : 150); ++it) {
            const camo::LabelingProblem p = random_problem(r, 8, 4, paper_like);
            const camo::LabelingResult sw = camo::alpha_beta_swap(p).value();
            const camo::LabelingResult ex = camo::solve_exact(p).value();
            REQUIRE(sw.label.size() == std::size_t(p.num_nodes));
            CHECK(sw.energy == camo::labeling_energy(p, sw.label));
            CHECK(sw.energy <= sw.initial_energy);
            CHECK(sw.energy >= ex.energy - 1e-9 * (1.0 + std::fabs(ex.energy)));
            CHECK(!has_improving_swap(p, sw.label));  // every move was an exact min-cut
            ++total;
            if (close(sw.energy, ex.energy)) ++optimal;
        }
        const double rate = double(optimal) / double(total);
        MESSAGE("alpha-beta swap found the exact optimum on " << optimal << " of " << total << " random problems ("
                                                              << rate * 100.0 << "%), "
                                                              << std::string(paper_like ? "paper-like unary" : "pairwise-dominated"));
        // Swap is a local method: strong pairwise terms leave it in local minima more often.
        CHECK(rate >= (paper_like ? 0.9 : 0.8));
    }
}

TEST_CASE("labeling: energy never rises from sweep to sweep") {
    camo::detail::Rng r(303);
    for (int it = 0; it < 20; ++it) {
        // Larger problems so that several sweeps happen.
        camo::LabelingProblem p = random_problem(r, 40, 6);
        camo::SwapOptions o;
        o.initial.resize(std::size_t(p.num_nodes));
        for (auto& v : o.initial) v = int(r.below(p.labels.size()));
        const double e_init = camo::labeling_energy(p, o.initial);
        double prev = e_init;
        int prev_moves = 0;
        for (int k = 0; k <= 8; ++k) {
            o.max_sweeps = k;
            const camo::LabelingResult res = camo::alpha_beta_swap(p, o).value();
            CHECK(res.initial_energy == e_init);
            CHECK(res.energy == camo::labeling_energy(p, res.label));
            CHECK(res.energy <= prev);
            CHECK(res.sweeps <= k);
            CHECK(res.moves_accepted >= prev_moves);
            if (res.moves_accepted > prev_moves) CHECK(res.energy < prev);  // accepted = strictly lower
            if (k == 0) CHECK(res.label == o.initial);
            prev = res.energy;
            prev_moves = res.moves_accepted;
        }
    }
}

TEST_CASE("labeling: limits of the energy") {
    camo::detail::Rng r(404);
    for (int it = 0; it < 30; ++it) {
        camo::LabelingProblem p = random_problem(r, 30, 5);
        // All weights 0: each node takes its unary argmin (lowest index on ties), no moves.
        camo::LabelingProblem p0 = p;
        for (auto& e : p0.edges) e.w = 0;
        const camo::LabelingResult r0 = camo::alpha_beta_swap(p0).value();
        const std::size_t L = p.labels.size();
        for (int i = 0; i < p.num_nodes; ++i) {
            const auto* u = &p.unary[std::size_t(i) * L];
            const auto best = std::size_t(std::min_element(u, u + L) - u);
            CHECK(r0.label[std::size_t(i)] == int(best));
        }
        CHECK(r0.moves_accepted == 0);
        CHECK(r0.sweeps == 1);  // the first sweep finds nothing to improve
        // Unary 0 and d = 0: from any start, swap reaches energy 0 (one value per component):
        // with distinct label values, moving the nodes of the lowest label of a non-constant
        // component to the next higher value present next to them is a strictly improving swap.
        camo::LabelingProblem p1 = p;
        for (std::size_t l = 0; l < L; ++l) p1.labels[l] = 10.0 * double(l) + 0.5;
        std::fill(p1.unary.begin(), p1.unary.end(), 0.0);
        for (auto& e : p1.edges) {
            e.d = 0;
            e.w = 0.5 + e.w;
        }
        camo::SwapOptions o;
        o.initial.resize(std::size_t(p.num_nodes));
        for (auto& v : o.initial) v = int(r.below(L));
        const camo::LabelingResult r1 = camo::alpha_beta_swap(p1, o).value();
        CHECK(r1.energy == 0.0);
        for (const auto& e : p1.edges)
            CHECK(p1.labels[std::size_t(r1.label[std::size_t(e.a)])] == p1.labels[std::size_t(r1.label[std::size_t(e.b)])]);
        CHECK(camo::alpha_beta_swap(p1).value().energy == 0.0);  // default start: all label 0
    }
}

TEST_CASE("labeling: degenerate problems") {
    camo::LabelingProblem p;
    p.labels = {1.0, 2.0};
    p.num_nodes = 0;
    const camo::LabelingResult a = camo::alpha_beta_swap(p).value();
    CHECK(a.label.empty());
    CHECK(a.energy == 0.0);
    CHECK(camo::solve_exact(p).value().label.empty());

    // One label: everything is label 0; energy = unary sum + pairwise constants.
    camo::LabelingProblem q;
    q.labels = {3.0};
    q.num_nodes = 3;
    q.unary = {1, 2, 3};
    q.edges = {{0, 1, 2.0, 1.0}, {1, 1, 1.0, 2.0}};
    const camo::LabelingResult b = camo::alpha_beta_swap(q).value();
    CHECK(b.label == std::vector<int>{0, 0, 0});
    CHECK(b.energy == doctest::Approx(6.0 + 2.0 + 4.0));
    CHECK(camo::solve_exact(q).value().energy == doctest::Approx(12.0));

    // Isolated nodes next to a strongly coupled pair; a self-edge is a constant.
    camo::LabelingProblem s;
    s.labels = {0.0, 10.0};
    s.num_nodes = 4;
    s.unary = {0, 5, 5, 0, 1, 0, 0, 1};
    s.edges = {{0, 1, 100.0, 0.0}, {0, 1, 100.0, 0.0}, {2, 2, 1.0, 3.0}};
    const camo::LabelingResult c = camo::alpha_beta_swap(s).value();
    const camo::LabelingResult ce = camo::solve_exact(s).value();
    CHECK(c.energy == doctest::Approx(ce.energy));
    CHECK(c.label[2] == 1);
    CHECK(c.label[3] == 0);
    CHECK(c.label[0] == c.label[1]);

    // Ties everywhere (all costs 0): a move that does not lower the energy is not accepted.
    camo::LabelingProblem z;
    z.labels = {1.0, 2.0, 3.0};
    z.num_nodes = 6;
    z.unary.assign(18, 0.0);
    z.edges = {{0, 1, 0.0, 0.0}, {2, 3, 0.0, 5.0}};
    const camo::LabelingResult zr = camo::alpha_beta_swap(z).value();
    CHECK(zr.moves_accepted == 0);
    CHECK(zr.sweeps == 1);
    CHECK(zr.label == std::vector<int>(6, 0));

    // Parallel edges with opposite targets and a large problem: local optimality under
    // single-node changes (each is a swap move) and determinism.
    camo::detail::Rng r(505);
    camo::LabelingProblem big;
    big.num_nodes = 300;
    big.labels = {10, 25, 40, 60, 85};
    for (int i = 0; i < 300 * 5; ++i) big.unary.push_back(r.uniform(0, 100));
    for (int k = 0; k < 1500; ++k) {
        const int u = int(r.below(300));
        const int v = int(r.below(300));
        big.edges.push_back({u, v, r.uniform(0, 0.2), r.uniform(-40, 40)});
    }
    const camo::LabelingResult g1 = camo::alpha_beta_swap(big).value();
    const camo::LabelingResult g2 = camo::alpha_beta_swap(big).value();
    CHECK(g1.label == g2.label);
    CHECK(g1.energy == g2.energy);
    CHECK(g1.energy < g1.initial_energy);
    std::vector<int> y = g1.label;
    int improving = 0;
    for (int i = 0; i < 300; ++i) {
        for (int l = 0; l < 5; ++l) {
            y[std::size_t(i)] = l;
            if (camo::labeling_energy(big, y) < g1.energy - 1e-9 * std::fabs(g1.energy)) ++improving;
        }
        y[std::size_t(i)] = g1.label[std::size_t(i)];
    }
    CHECK(improving == 0);
}

TEST_CASE("labeling: invalid problems and options") {
    camo::LabelingProblem ok;
    ok.labels = {0.0, 1.0};
    ok.num_nodes = 2;
    ok.unary = {0, 1, 1, 0};
    ok.edges = {{0, 1, 1.0, 0.0}};
    CHECK(camo::validate(ok).ok());

    auto expect = [](const camo::LabelingProblem& p, camo::Errc code, const char* text) {
        const camo::Status s = camo::validate(p);
        CHECK(s.code() == code);
        CHECK(s.message().find(text) != std::string::npos);
        CAMO_CHECK_ERROR(camo::alpha_beta_swap(p), code);
        CAMO_CHECK_ERROR(camo::solve_exact(p), code);
    };
    camo::LabelingProblem p = ok;
    p.labels.clear();
    p.unary.clear();
    p.num_nodes = 0;
    expect(p, camo::Errc::invalid_argument, "labels.size() = 0");
    p = ok;
    p.num_nodes = -1;
    expect(p, camo::Errc::invalid_argument, "num_nodes = -1");
    p = ok;
    p.unary.pop_back();
    expect(p, camo::Errc::size_mismatch, "unary.size() = 3");
    p = ok;
    p.unary[2] = std::nan("");
    expect(p, camo::Errc::invalid_argument, "unary[2] = NaN");
    p = ok;
    p.labels[1] = std::numeric_limits<double>::infinity();
    expect(p, camo::Errc::invalid_argument, "labels[1] = inf");
    p = ok;
    p.edges[0].b = 2;
    expect(p, camo::Errc::out_of_bounds, "edges[0].b = 2");
    p = ok;
    p.edges[0].a = -1;
    expect(p, camo::Errc::out_of_bounds, "edges[0].a = -1");
    p = ok;
    p.edges[0].w = -0.5;
    expect(p, camo::Errc::invalid_argument, "edges[0].w = -0.5");
    p = ok;
    p.edges[0].d = std::nan("");
    expect(p, camo::Errc::invalid_argument, "edges[0].d = NaN");
    p = ok;
    p.edges[0].w = 1e300;
    p.labels = {-1e200, 1e200};
    expect(p, camo::Errc::limit_exceeded, "overflow");

    camo::SwapOptions o;
    o.max_sweeps = -1;
    CAMO_CHECK_ERROR(camo::alpha_beta_swap(ok, o), camo::Errc::invalid_argument);
    o = camo::SwapOptions();
    o.initial = {0};
    CAMO_CHECK_ERROR(camo::alpha_beta_swap(ok, o), camo::Errc::size_mismatch);
    o.initial = {0, 2};
    CAMO_CHECK_ERROR(camo::alpha_beta_swap(ok, o), camo::Errc::invalid_argument);

    camo::LabelingProblem wide;
    wide.labels = {0, 1, 2, 3};
    wide.num_nodes = 12;  // 4^12 = 16.7M states
    wide.unary.assign(48, 0.0);
    CAMO_CHECK_ERROR(camo::solve_exact(wide), camo::Errc::limit_exceeded);
    CAMO_CHECK_ERROR(camo::solve_exact(wide, 1000), camo::Errc::limit_exceeded);
    wide.num_nodes = 5;  // 1024 states
    wide.unary.assign(20, 0.0);
    CAMO_CHECK_ERROR(camo::solve_exact(wide, 1000), camo::Errc::limit_exceeded);
    CHECK(camo::solve_exact(wide, 1024).ok());
#if CAMO_NOEXCEPTION
    wide.num_nodes = 12;
    wide.unary.assign(48, 0.0);
    CHECK(camo::solve_exact(wide).status().message().find("max_states") != std::string::npos);
#endif
}

TEST_CASE("labeling: progress and cancellation") {
    camo::detail::Rng r(606);
    camo::LabelingProblem p = random_problem(r, 30, 5);
    while (p.labels.size() < 3) p = random_problem(r, 30, 5);
    std::vector<double> seen;
    bool stage_ok = true;
    const camo::SwapOptions o;
    const camo::Context watch = camo_test::with_progress([&](const char* stage, double f) {
        stage_ok = stage_ok && std::string(stage) == "labeling";
        seen.push_back(f);
        return true;
    });
    const camo::LabelingResult res = camo::alpha_beta_swap(p, o, watch).value();
    CHECK(stage_ok);
    CHECK(seen.size() == std::size_t(res.sweeps) + 1);
    CHECK(std::is_sorted(seen.begin(), seen.end()));
    CHECK(seen.front() == 0.0);
    CHECK(seen.back() == 1.0);

    for (int stop_at = 0; stop_at < 2; ++stop_at) {
        int calls = 0;
        const camo::Context stop = camo_test::with_progress([&](const char*, double) { return calls++ < stop_at; });
        CAMO_CHECK_ERROR(camo::alpha_beta_swap(p, o, stop), camo::Errc::cancelled);
        CHECK(calls == stop_at + 1);
    }
}

TEST_CASE("labeling: check(SwapOptions) reports a bad max_sweeps, named with the caller's prefix") {
    CHECK(camo::check(camo::SwapOptions()).ok());
    CHECK(camo::check(camo::SwapOptions(), "labeling").ok());
    camo::SwapOptions o;
    o.max_sweeps = -1;
    const camo::Status s = camo::check(o);
    CHECK(s.code() == camo::Errc::invalid_argument);
    CHECK(s.message() == "options.max_sweeps = -1 is not allowed: must be >= 0");  // alpha_beta_swap's message
    const camo::Status sp = camo::check(o, "labeling");
    CHECK(sp.code() == camo::Errc::invalid_argument);
    CHECK(sp.message() == "labeling.max_sweeps = -1 is not allowed: must be >= 0");
    camo::LabelingProblem p;
    p.labels = {0, 1};
    p.num_nodes = 2;
    p.unary = {0, 1, 1, 0};
    p.edges.push_back({0, 1, 1.0, 0.0});
    CAMO_CHECK_ERROR(camo::alpha_beta_swap(p, o), camo::Errc::invalid_argument);
    CHECK(camo_test::expected_of([&] { return camo::alpha_beta_swap(p, o); }).status().message() == s.message());
    // the initial labels are checked against the problem by alpha_beta_swap(), not by check()
    o = camo::SwapOptions();
    o.initial = {0, 5};
    CHECK(camo::check(o).ok());
    CAMO_CHECK_ERROR(camo::alpha_beta_swap(p, o), camo::Errc::invalid_argument);
}

}  // namespace unit_labeling
