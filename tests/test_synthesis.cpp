#include "camo_test.hpp"
#include "hooks.hpp"

#include <atomic>
#include <functional>
#include <limits>
#include <set>
#include <string>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_synthesis {

namespace {

// Cost of a seam labelling recomputed from the definition (the oracle).
double seam_cost_of(const std::vector<float>& a, const std::vector<float>& b,
                    const std::vector<camo::SeamConstraint>& con, const std::vector<std::uint8_t>& lab, int w, int h) {
    double c = 0;
    auto present = [&](int i) { return con[std::size_t(i)] != camo::SeamConstraint::absent; };
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int p = y * w + x;
            if (!present(p)) continue;
            const int qs[2] = {x + 1 < w ? p + 1 : -1, y + 1 < h ? p + w : -1};
            for (int q : qs) {
                if (q < 0 || !present(q) || lab[std::size_t(p)] == lab[std::size_t(q)]) continue;
                c +=
                    std::fabs(a[std::size_t(p)] - b[std::size_t(p)]) + std::fabs(a[std::size_t(q)] - b[std::size_t(q)]);
            }
        }
    return c;
}

// Components of equal labels (4-connected, present pixels): each must hold a forced pixel.
bool islands_have_anchor(const std::vector<camo::SeamConstraint>& con, const std::vector<std::uint8_t>& lab, int w,
                         int h) {
    std::vector<int> comp(std::size_t(w * h), -1);
    for (int s = 0; s < w * h; ++s) {
        if (comp[std::size_t(s)] >= 0 || con[std::size_t(s)] == camo::SeamConstraint::absent) continue;
        std::vector<int> stack{s};
        comp[std::size_t(s)] = s;
        bool anchored = false;
        while (!stack.empty()) {
            const int p = stack.back();
            stack.pop_back();
            const camo::SeamConstraint c = con[std::size_t(p)];
            if ((c == camo::SeamConstraint::force_a && lab[std::size_t(p)] == 0) ||
                (c == camo::SeamConstraint::force_b && lab[std::size_t(p)] == 1))
                anchored = true;
            const int x = p % w, y = p / w;
            const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
            for (const auto& d : nb) {
                const int xx = x + d[0], yy = y + d[1];
                if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                const int q = yy * w + xx;
                if (comp[std::size_t(q)] >= 0 || con[std::size_t(q)] == camo::SeamConstraint::absent) continue;
                if (lab[std::size_t(q)] != lab[std::size_t(p)]) continue;
                comp[std::size_t(q)] = s;
                stack.push_back(q);
            }
        }
        if (!anchored) return false;
    }
    return true;
}

// A two-region procedural background: dark noisy left, light noisy right, a mid band.
struct Scene {
    camo::Image<std::uint8_t> rgb;
    camo::Image<float> lab, map, target;
    camo::Mask region;
};

Scene make_scene(int w, int h, std::uint64_t seed) {
    Scene s;
    camo::detail::Rng rng(seed);
    s.rgb = camo::Image<std::uint8_t>(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int base = x < w / 3 ? 50 : (x < 2 * w / 3 ? 120 : 200);
            const int v = base + int(rng.below(41)) - 20 + ((x / 3 + y / 3) % 2) * 10;
            std::uint8_t* p = s.rgb.px(x, y);
            p[0] = std::uint8_t(std::min(255, std::max(0, v)));
            p[1] = std::uint8_t(std::min(255, std::max(0, v - 10)));
            p[2] = std::uint8_t(std::min(255, std::max(0, v - 25)));
        }
    s.lab = camo::to_lab(s.rgb.cview());
    s.map = camo::Image<float>(w, h, 1);
    // the map: the mean L* of each third
    double sum[3] = {0, 0, 0}, n[3] = {0, 0, 0};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int k = x < w / 3 ? 0 : (x < 2 * w / 3 ? 1 : 2);
            sum[k] += s.lab.at(x, y, 0);
            n[k] += 1;
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int k = x < w / 3 ? 0 : (x < 2 * w / 3 ? 1 : 2);
            s.map.at(x, y) = float(sum[k] / n[k]);
        }
    // the figure: a disc in the middle third whose upper half wants the dark level and lower
    // half the light one
    s.region = camo::Mask(w, h, 1, 0);
    s.target = camo::Image<float>::copy_of(s.map.cview());
    const double cx = w / 2.0, cy = h / 2.0, r = std::min(w, h) * 0.3;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
            if (dx * dx + dy * dy > r * r) continue;
            s.region.at(x, y) = 255;
            s.target.at(x, y) = float(dy < 0 ? sum[0] / n[0] : sum[2] / n[2]);
        }
    return s;
}

camo::SynthesisInput input_of(const Scene& s) {
    camo::SynthesisInput in;
    in.background_rgb = s.rgb.cview();
    in.background_lab = s.lab.cview();
    in.background_map = s.map.cview();
    in.target_map = s.target.cview();
    in.region = s.region.cview();
    return in;
}

// A ParallelFor on three threads (hooks.hpp); `calls` counts the hook's uses (a test that never
// reaches the hook could not fail).
camo::ParallelFor thread_hook(std::atomic<int>& calls) { return camo_test::thread_hook(3, &calls); }

bool same_db(const camo::PatchDatabase& a, const camo::PatchDatabase& b) {
    if (a.centres != b.centres || a.covered != b.covered || a.index.rows() != b.index.rows() ||
        a.index.clusters() != b.index.clusters() || a.index.dim() != b.index.dim())
        return false;
    const std::size_t D = std::size_t(a.index.dim());
    for (std::size_t i = 0; i < a.index.rows(); ++i) {
        if (!std::equal(a.index.row(i), a.index.row(i) + D, b.index.row(i))) return false;
        if (a.index.clusters() > 0 && a.index.cluster_of(i) != b.index.cluster_of(i)) return false;
    }
    for (int c = 0; c < a.index.clusters(); ++c)
        if (!std::equal(a.index.cluster_mean(c), a.index.cluster_mean(c) + D, b.index.cluster_mean(c))) return false;
    return true;
}

bool same_result(const camo::SynthesisResult& a, const camo::SynthesisResult& b) {
    return a.image == b.image && a.provenance == b.provenance && a.scaffold == b.scaffold && a.seams == b.seams &&
           a.database_rows == b.database_rows && a.clusters == b.clusters && a.scaffold_patches == b.scaffold_patches &&
           a.interior_patches == b.interior_patches && a.coherent_patches == b.coherent_patches &&
           a.mean_match_distance == b.mean_match_distance;
}

// Chamfer 3-4 distance between two pixels: the cheapest path of 3 per axial and 4 per diagonal step.
int chamfer_metric(int dx, int dy) {
    dx = std::abs(dx);
    dy = std::abs(dy);
    return 4 * std::min(dx, dy) + 3 * (std::max(dx, dy) - std::min(dx, dy));
}

}  // namespace

TEST_CASE("synthesis: min-cut seam is optimal against brute force and respects constraints") {
    camo::detail::Rng rng(17);
    int beats_both_trivial = 0;  // cases where the best seam mixes the two sources among the free pixels
    for (int t = 0; t < 300; ++t) {
        const int w = int(1 + rng.below(4)), h = int(1 + rng.below(4));
        const std::size_t n = std::size_t(w * h);
        std::vector<float> a(n), b(n);
        std::vector<camo::SeamConstraint> con(n);
        std::vector<int> free_px;
        for (std::size_t i = 0; i < n; ++i) {
            a[i] = float(rng.below(100));
            b[i] = rng.below(4) == 0 ? a[i] : float(rng.below(100));  // some zero differences
            const auto k = rng.below(10);
            con[i] = k < 5 ? camo::SeamConstraint::free
                           : (k < 7 ? camo::SeamConstraint::force_a
                                    : (k < 9 ? camo::SeamConstraint::force_b : camo::SeamConstraint::absent));
            if (con[i] == camo::SeamConstraint::free) free_px.push_back(int(i));
        }
        camo::Expected<std::vector<std::uint8_t>> got = camo::min_cut_seam(a.data(), b.data(), con.data(), w, h, 1);
        REQUIRE(got.ok());
        const std::vector<std::uint8_t>& lab = *got;
        for (std::size_t i = 0; i < n; ++i) {
            if (con[i] == camo::SeamConstraint::force_a) CHECK(lab[i] == 0);
            if (con[i] == camo::SeamConstraint::force_b) CHECK(lab[i] == 1);
        }
        double best = 1e300, all_a = 0, all_b = 0;
        std::vector<std::uint8_t> trial(n);
        for (std::size_t i = 0; i < n; ++i) trial[i] = con[i] == camo::SeamConstraint::force_b ? 1 : 0;
        const std::uint32_t full = (1u << free_px.size()) - 1u;
        for (std::uint32_t m = 0; m <= full; ++m) {
            for (std::size_t k = 0; k < free_px.size(); ++k) trial[std::size_t(free_px[k])] = (m >> k) & 1u;
            const double c = seam_cost_of(a, b, con, trial, w, h);
            best = std::min(best, c);
            if (m == 0) all_a = c;
            if (m == full) all_b = c;
        }
        CHECK(seam_cost_of(a, b, con, lab, w, h) == doctest::Approx(best).epsilon(1e-9));
        if (best < std::min(all_a, all_b) - 1e-9) ++beats_both_trivial;
    }
    // the oracle is not vacuous: in many cases the optimum is neither trivial labelling
    CHECK(beats_both_trivial >= 30);  // 51 of 300 with this seed
}

TEST_CASE("synthesis: the seam separates the two sources (no island without an anchor)") {
    camo::detail::Rng rng(5);
    for (int t = 0; t < 100; ++t) {
        const int w = 9, h = 9;
        std::vector<float> a(81 * 3), b(81 * 3);
        for (auto& v : a) v = float(rng.uniform(0, 100));
        for (auto& v : b) v = float(rng.uniform(0, 100));
        std::vector<camo::SeamConstraint> con(81, camo::SeamConstraint::free);
        for (int y = 0; y < h; ++y) {
            con[std::size_t(y * w)] = camo::SeamConstraint::force_a;
            con[std::size_t(y * w + w - 1)] = camo::SeamConstraint::force_b;
        }
        std::vector<std::uint8_t> lab = camo::min_cut_seam(a.data(), b.data(), con.data(), w, h, 3);
        CHECK(islands_have_anchor(con, lab, w, h));
    }
}

TEST_CASE("synthesis: the figure wears only background pixels and follows the target map") {
    const Scene s = make_scene(96, 72, 3);
    const camo::SynthesisInput in = input_of(s);
    camo::SynthesisOptions o;
    o.clusters = 40;
    camo::SynthesisResult r = camo::synthesize(in, o);
    const int w = 96, h = 72;
    double sum_top = 0, n_top = 0, sum_bot = 0, n_bot = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::int32_t p = r.provenance.at(x, y);
            if (!s.region.at(x, y)) {
                CHECK(p == -1);
                for (int c = 0; c < 3; ++c) CHECK(r.image.at(x, y, c) == s.rgb.at(x, y, c));
                continue;
            }
            REQUIRE(p >= 0);
            REQUIRE(p < w * h);
            for (int c = 0; c < 3; ++c) CHECK(r.image.at(x, y, c) == s.rgb.at(p % w, p / w, c));
            const float L = s.lab.at(p % w, p / w, 0);
            if (s.target.at(x, y) < 50)
                sum_top += L, n_top += 1;
            else
                sum_bot += L, n_bot += 1;
        }
    // mean L* of each target segment within a few units of its assigned level
    const double want_top = s.target.at(w / 2, h / 2 - 10), want_bot = s.target.at(w / 2, h / 2 + 10);
    CHECK(std::fabs(sum_top / n_top - want_top) < 4.0);
    CHECK(std::fabs(sum_bot / n_bot - want_bot) < 4.0);
    CHECK(r.database_rows > 0);
    CHECK(r.clusters >= 1);
    CHECK(r.scaffold_patches > 0);
}

TEST_CASE("synthesis: deterministic, both search modes, seam refinement never raises the energy") {
    const Scene s = make_scene(80, 60, 9);
    const camo::SynthesisInput in = input_of(s);
    camo::SynthesisOptions o;
    o.clusters = 30;
    camo::SynthesisResult r1 = camo::synthesize(in, o);
    camo::SynthesisResult r2 = camo::synthesize(in, o);
    CHECK(r1.image == r2.image);
    CHECK(r1.provenance == r2.provenance);
    o.search = camo::SearchMode::exact;
    camo::SynthesisResult re = camo::synthesize(in, o);
    CHECK(re.image.width() == 80);
    CHECK(same_result(re, camo::synthesize(in, o).value()));  // the exact scan is deterministic too
    // it finds each query's true nearest row, so its matches are no worse on the whole than the
    // accelerated search's (README: +0.11% for the accelerated one on the sample)
    CHECK(re.mean_match_distance > 0);
    CHECK(re.mean_match_distance <= r1.mean_match_distance * 1.02);
    o.search = camo::SearchMode::accelerated;
    // each expansion move is optimal among its moves: no sweep raises the energy
    double e[3];
    for (int sw = 0; sw < 3; ++sw) {
        o.seam_sweeps = sw;
        e[sw] = camo::synthesis_energy(in, camo::synthesize(in, o).value().provenance.cview(), o.map_weight);
    }
    CHECK(r1.provenance == camo::synthesize(in,
                                            [&] {
                                                camo::SynthesisOptions d = o;
                                                d.seam_sweeps = camo::SynthesisOptions().seam_sweeps;
                                                return d;
                                            }())
                               .value()
                               .provenance);
    MESSAGE("synthesis energy without refinement " << e[0] << ", 1 sweep " << e[1] << ", 2 sweeps " << e[2]);
    CHECK(e[1] < e[0]);
    CHECK(e[2] <= e[1] + 1e-6);
}

TEST_CASE("synthesis: bad input gets specific errors") {
    const Scene s = make_scene(40, 30, 1);
    camo::SynthesisInput in = input_of(s);
    camo::SynthesisOptions o;
    o.patch_size = 6;
    CAMO_CHECK_ERROR(camo::synthesize(in, o), camo::Errc::invalid_argument);
    o.patch_size = 41;
    CAMO_CHECK_ERROR(camo::synthesize(in, o), camo::Errc::invalid_argument);
    o.patch_size = 7;
    o.alpha_known = std::nan("");
    CAMO_CHECK_ERROR(camo::synthesize(in, o), camo::Errc::invalid_argument);
    o.alpha_known = 0.7;
    camo::Mask none(40, 30, 1, 0);
    in.region = none.cview();
    CAMO_CHECK_ERROR(camo::synthesize(in, o), camo::Errc::empty_input);
    camo::Mask small(20, 30, 1, 255);
    in.region = small.cview();
    CAMO_CHECK_ERROR(camo::synthesize(in, o), camo::Errc::size_mismatch);
    const camo::Status st = camo::validate(input_of(s), [] {
        camo::SynthesisOptions b;
        b.patch_size = 4;
        return b;
    }());
    CHECK(st.message().find("patch_size = 4") != std::string::npos);
}

TEST_CASE("synthesis: synthesis_energy refuses images of another size and provenance outside the background") {
    const Scene s = make_scene(40, 30, 1);
    const camo::SynthesisInput in = input_of(s);
    camo::SynthesisOptions o;
    const camo::SynthesisResult r = camo::synthesize(in, o);
    const double energy = camo::synthesis_energy(in, r.provenance.cview(), o.map_weight);
    CHECK(std::isfinite(energy));
    CHECK(energy > 0);
    // the status of synthesis_energy(bad, prov, weight), raised or returned
    auto status = [&](const camo::SynthesisInput& bad, const camo::Image<std::int32_t>& prov, double weight) {
        return camo_test::status_of(
            camo_test::expected_of([&] { return camo::synthesis_energy(bad, prov.cview(), weight); }));
    };
    auto refuses = [&](const camo::SynthesisInput& bad, const camo::Image<std::int32_t>& prov, camo::Errc code,
                       const std::string& starts) {
        const camo::Status st = status(bad, prov, o.map_weight);
        CHECK(st.code() == code);
        CHECK_MESSAGE(st.message().rfind(starts, 0) == 0, st.message());
        CAMO_CHECK_ERROR(camo::synthesis_energy(bad, prov.cview(), o.map_weight), code);
    };
    // each image the energy reads, smaller than the background (read past its end before)
    const camo::Mask small_region(20, 15, 1, 255);
    const camo::Image<float> small_map(20, 15, 1, 50.0f);
    camo::SynthesisInput bad = in;
    bad.region = small_region.cview();
    refuses(bad, r.provenance, camo::Errc::size_mismatch, "region is 20x15 but background_lab is 40x30");
    bad = in;
    bad.background_map = small_map.cview();
    refuses(bad, r.provenance, camo::Errc::size_mismatch, "background_map is 20x15 but background_lab is 40x30");
    bad = in;
    bad.target_map = small_map.cview();
    refuses(bad, r.provenance, camo::Errc::size_mismatch, "target_map is 20x15 but background_lab is 40x30");
    bad = in;
    bad.region = camo::ConstImageView<std::uint8_t>();
    refuses(bad, r.provenance, camo::Errc::empty_input, "region is empty");
    const camo::Image<float> map3(40, 30, 3, 50.0f);
    bad = in;
    bad.target_map = map3.cview();
    refuses(bad, r.provenance, camo::Errc::invalid_argument, "target_map has 3 channels: 1 allowed");
    // a region pixel's provenance: -1 or an index inside the 40x30 background
    int rx = -1, ry = -1;
    for (int y = 0; y < 30 && rx < 0; ++y)
        for (int x = 0; x < 40 && rx < 0; ++x)
            if (s.region.at(x, y)) rx = x, ry = y;
    REQUIRE(rx >= 0);
    const std::string at = "provenance at (" + std::to_string(rx) + ", " + std::to_string(ry) + ") = ";
    for (const std::int32_t v : {40 * 30, 40 * 30 + 7, -2, std::numeric_limits<std::int32_t>::min(),
                                 std::numeric_limits<std::int32_t>::max()}) {
        camo::Image<std::int32_t> prov = camo::Image<std::int32_t>::copy_of(r.provenance.cview());
        prov.at(rx, ry) = v;
        refuses(in, prov, camo::Errc::out_of_bounds, at + std::to_string(v) + " is not allowed");
        CHECK(status(in, prov, o.map_weight).message().find("-1 or a background pixel index y*width+x in [0, 1200)") !=
              std::string::npos);
    }
    // the edges of what is allowed, and values outside the region (never read)
    camo::Image<std::int32_t> prov = camo::Image<std::int32_t>::copy_of(r.provenance.cview());
    prov.at(rx, ry) = -1;
    CHECK(status(in, prov, o.map_weight).ok());
    prov.at(rx, ry) = 40 * 30 - 1;
    CHECK(status(in, prov, o.map_weight).ok());
    prov = camo::Image<std::int32_t>::copy_of(r.provenance.cview());
    for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 40; ++x)
            if (!s.region.at(x, y)) prov.at(x, y) = 1 << 30;
    CHECK(camo::synthesis_energy(in, prov.cview(), o.map_weight).value() == energy);
    // map_weight
    const camo::Status nan_weight = status(in, r.provenance, std::nan(""));
    CHECK(nan_weight.code() == camo::Errc::invalid_argument);
    CHECK_MESSAGE(nan_weight.message().rfind("map_weight = NaN is not allowed", 0) == 0, nan_weight.message());
}

TEST_CASE("synthesis: a database built with another region gives the covered bonus of this input's region") {
    const Scene s = make_scene(96, 64, 5);
    // region A on the left, region B on the right (the scene's target map is kept)
    const camo::Mask a = camo_test::disc_mask(96, 64, 24, 32, 12), b = camo_test::disc_mask(96, 64, 70, 32, 14);
    camo::SynthesisInput in_a = input_of(s), in_b = input_of(s);
    in_a.region = a.cview();
    in_b.region = b.cview();
    for (const camo::SearchMode mode : {camo::SearchMode::accelerated, camo::SearchMode::exact}) {
        camo::SynthesisOptions o;
        o.clusters = 20;
        o.search = mode;
        o.covered_bonus = 1e3;  // a bonus that decides the sources
        const camo::PatchDatabase db_a = camo::build_patch_database(in_a, o);
        const camo::PatchDatabase db_b = camo::build_patch_database(in_b, o);
        CHECK(db_a.covered != db_b.covered);  // the databases differ only there
        const camo::SynthesisResult own = camo::synthesize(in_b, o);
        CHECK(same_result(own, camo::synthesize(in_b, o, &db_b).value()));
        // before, the rows under region A kept the bonus and region B's lost it
        CHECK(same_result(own, camo::synthesize(in_b, o, &db_a).value()));
        // and the bonus matters here: without it the result differs
        camo::SynthesisOptions none = o;
        none.covered_bonus = 0;
        CHECK_FALSE(same_result(own, camo::synthesize(in_b, none, &db_b).value()));
    }
}

TEST_CASE("synthesis: the same bytes with a threaded parallel hook") {
    const Scene s = make_scene(160, 120, 21);
    const camo::SynthesisInput in = input_of(s);
    for (const camo::SearchMode mode : {camo::SearchMode::accelerated, camo::SearchMode::exact}) {
        camo::SynthesisOptions o;
        o.clusters = 40;
        o.search = mode;
        o.interior_stride = 1;
        o.max_database_rows = 6000;  // several chunks of rows everywhere
        const camo::PatchDatabase serial_db = camo::build_patch_database(in, o);
        const camo::SynthesisResult serial = camo::synthesize(in, o, &serial_db);
        std::atomic<int> calls{0};
        const camo::Context hooked = camo_test::with_parallel(thread_hook(calls));
        const camo::PatchDatabase par_db = camo::build_patch_database(in, o, hooked);
        const int db_calls = calls.load();
        CHECK(db_calls >= 2);  // the centres and the rows (and the projection and boxes when accelerated)
        if (mode == camo::SearchMode::accelerated) CHECK(db_calls >= 4);
        CHECK(serial_db.index.rows() > 4096);  // the exact scan is spread too
        CHECK(same_db(serial_db, par_db));
        const camo::SynthesisResult par = camo::synthesize(in, o, &par_db, hooked);
        CHECK(calls.load() > db_calls);
        CHECK(same_result(serial, par));
        // and the serial result of the database built in parallel
        CHECK(same_result(serial, camo::synthesize(in, o, &par_db)));
    }
}

TEST_CASE("synthesis: regions at the image border and a one-pixel region") {
    Scene s = make_scene(90, 70, 4);
    const int w = 90, h = 70;
    for (int shape = 0; shape < 3; ++shape) {
        s.region = camo::Mask(w, h, 1, 0);
        s.target = camo::Image<float>::copy_of(s.map.cview());
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                bool in = false;
                if (shape == 0) in = x < 20 && y >= 30;  // left and bottom edges
                if (shape == 1)
                    in = (x - w + 1) * (x - w + 1) + y * y < 300 || x == 45;  // top right corner + a full column
                if (shape == 2) in = x == 0 && y == h - 1;                    // one corner pixel
                if (!in) continue;
                s.region.at(x, y) = 255;
                s.target.at(x, y) = s.map.at(std::min(w - 1, x + 30), y);
            }
        const camo::SynthesisInput in = input_of(s);
        camo::SynthesisOptions o;
        o.clusters = 20;
        const camo::SynthesisResult r = camo::synthesize(in, o);
        std::size_t filled = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::int32_t p = r.provenance.at(x, y);
                if (!s.region.at(x, y)) {
                    CHECK(p == -1);
                    for (int c = 0; c < 3; ++c) {
                        CHECK(r.image.at(x, y, c) == s.rgb.at(x, y, c));
                        CHECK(r.scaffold.at(x, y, c) == s.rgb.at(x, y, c) / 3);
                    }
                    continue;
                }
                REQUIRE(p >= 0);
                REQUIRE(p < w * h);
                ++filled;
                for (int c = 0; c < 3; ++c) CHECK(r.image.at(x, y, c) == s.rgb.at(p % w, p / w, c));
            }
        CHECK(filled == camo::count_nonzero(s.region.cview()));
        CHECK(r.scaffold_patches + r.interior_patches >= 1);
        if (shape == 2) CHECK(r.scaffold_patches + r.interior_patches == 1);
    }
}

TEST_CASE("synthesis: the distance penalty's transform is the chamfer 3-4 distance to the region (brute force)") {
    camo::detail::Rng rng(8);
    for (int t = 0; t < 40; ++t) {
        camo::detail::SynthState st;
        st.w = int(1 + rng.below(t < 20 ? 23 : 70));  // (wide rows: the 8-wide path)
        st.h = int(1 + rng.below(17));
        std::vector<std::pair<int, int>> px;
        const int n = int(1 + rng.below(4));
        for (int k = 0; k < n; ++k)
            px.push_back({int(rng.below(std::uint64_t(st.w))), int(rng.below(std::uint64_t(st.h)))});
        int x0 = st.w, y0 = st.h, x1 = -1, y1 = -1;
        for (const auto& p : px) {
            x0 = std::min(x0, p.first), x1 = std::max(x1, p.first);
            y0 = std::min(y0, p.second), y1 = std::max(y1, p.second);
        }
        st.set_box(x0, y0, x1, y1, int(rng.below(3)));
        for (const auto& p : px) st.region[st.li(p.first, p.second)] = 1;
        std::vector<std::uint16_t> d16;
        std::vector<std::int32_t> d32;
        camo::detail::chamfer_to_region<std::uint16_t>(st, std::uint16_t(65531), d16);
        camo::detail::chamfer_to_region<std::int32_t>(st, std::numeric_limits<std::int32_t>::max() / 2, d32);
        for (int y = 0; y < st.h; ++y)
            for (int x = 0; x < st.w; ++x) {
                int best = std::numeric_limits<int>::max();
                for (const auto& p : px) best = std::min(best, chamfer_metric(x - p.first, y - p.second));
                const std::size_t i = std::size_t(y) * std::size_t(st.w) + std::size_t(x);
                CHECK(int(d16[i]) == best);
                CHECK(d32[i] == best);
            }
    }
}

// One bad value per checked field of SynthesisOptions, with the text its message starts with.
struct BadSynthesisOption {
    const char* field;
    void (*set)(camo::SynthesisOptions&);
};

const BadSynthesisOption bad_synthesis_options[] = {
    {"patch_size = 4", [](camo::SynthesisOptions& o) { o.patch_size = 4; }},
    {"patch_size = 17", [](camo::SynthesisOptions& o) { o.patch_size = 17; }},
    {"alpha_known = ", [](camo::SynthesisOptions& o) { o.alpha_known = 1.5; }},
    {"covered_bonus = ", [](camo::SynthesisOptions& o) { o.covered_bonus = -1; }},
    {"distance_penalty = ", [](camo::SynthesisOptions& o) { o.distance_penalty = std::nan(""); }},
    {"foreign_penalty = ", [](camo::SynthesisOptions& o) { o.foreign_penalty = -1; }},
    {"smooth_penalty = ", [](camo::SynthesisOptions& o) { o.smooth_penalty = std::nan(""); }},
    {"smooth_below = ", [](camo::SynthesisOptions& o) { o.smooth_below = 1.5; }},
    {"map_weight = ", [](camo::SynthesisOptions& o) { o.map_weight = -0.5; }},
    {"structure_scale = ", [](camo::SynthesisOptions& o) { o.structure_scale = 0; }},
    {"structure_scale = ", [](camo::SynthesisOptions& o) { o.structure_scale = 9; }},
    {"map_sigma = ", [](camo::SynthesisOptions& o) { o.map_sigma = -1; }},
    {"map_sigma = ", [](camo::SynthesisOptions& o) { o.map_sigma = std::nan(""); }},
    {"seam_band = ", [](camo::SynthesisOptions& o) { o.seam_band = -1; }},
    {"seam_band = ", [](camo::SynthesisOptions& o) { o.seam_band = 1025; }},
    {"seam_sweeps = ", [](camo::SynthesisOptions& o) { o.seam_sweeps = -1; }},
    {"coherence = ", [](camo::SynthesisOptions& o) { o.coherence = 11; }},
    {"clusters = ", [](camo::SynthesisOptions& o) { o.clusters = 0; }},
    {"boundary_stride = ", [](camo::SynthesisOptions& o) { o.boundary_stride = 0; }},
    {"boundary_stride = ", [](camo::SynthesisOptions& o) { o.interior_stride = 0; }},
    {"max_database_rows = ", [](camo::SynthesisOptions& o) { o.max_database_rows = 15; }},
    {"search = ", [](camo::SynthesisOptions& o) { o.search = static_cast<camo::SearchMode>(7); }},
    {"pca_energy = ", [](camo::SynthesisOptions& o) { o.pca_energy = 0; }},
    {"pca_energy = ", [](camo::SynthesisOptions& o) { o.pca_energy = std::numeric_limits<double>::infinity(); }},
};

TEST_CASE("synthesis: check(SynthesisOptions) refuses a bad value of every field, naming it with the prefix") {
    CHECK(camo::check(camo::SynthesisOptions()).ok());
    CHECK(camo::check(camo::SynthesisOptions(), "synthesis").ok());
    const Scene s = make_scene(40, 30, 1);
    const camo::SynthesisInput in = input_of(s);
    for (const BadSynthesisOption& b : bad_synthesis_options) {
        CAPTURE(b.field);
        camo::SynthesisOptions o;
        o.clusters = 16;
        o.max_database_rows = 500;
        b.set(o);
        const camo::Status plain = camo_test::expected_of([&] { return camo::check(o); });
        CHECK(plain.code() == camo::Errc::invalid_argument);
        CHECK(plain.message().rfind(b.field, 0) == 0);
        const camo::Status prefixed = camo_test::expected_of([&] { return camo::check(o, "p"); });
        CHECK(prefixed.code() == camo::Errc::invalid_argument);
        CHECK(prefixed.message().rfind(std::string("p.") + b.field, 0) == 0);
        std::string unprefixed = prefixed.message();  // every field named "p.field"
        for (std::size_t at = unprefixed.find("p."); at != std::string::npos; at = unprefixed.find("p.", at))
            unprefixed.erase(at, 2);
        CHECK(unprefixed == plain.message());
        // the stage entry points check them, with the same message
        CAMO_CHECK_ERROR(camo::synthesize(in, o), camo::Errc::invalid_argument);
        CAMO_CHECK_ERROR(camo::build_patch_database(in, o), camo::Errc::invalid_argument);
        CHECK(camo::validate(in, o).message() == plain.message());
    }
}

TEST_CASE("synthesis: check(SynthesisOptions, \"synthesis\") gives camouflage()'s validate() messages") {
    camo::Image<std::uint8_t> bg(64, 64, 3, 100);
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) bg.at(x, y, 0) = static_cast<std::uint8_t>(40 + (x / 8) * 20);
    camo::Image<std::uint8_t> fig(16, 16, 4, 255);
    camo::Scene scene(bg.cview());
    camo::Placement at;
    at.x = 32;
    at.y = 32;
    scene.add_figure(fig.cview(), at);
    camo::Options ok;
    ok.synthesis.patch_size = 5;
    REQUIRE(camo::validate(scene, ok).ok());
    for (const BadSynthesisOption& b : bad_synthesis_options) {
        CAPTURE(b.field);
        camo::Options opt = ok;
        b.set(opt.synthesis);
        const camo::Status mine = camo::check(opt.synthesis, "synthesis");
        const camo::Status pipeline = camo::validate(scene, opt);
        CHECK(mine.code() == pipeline.code());
        CHECK(mine.message() == pipeline.message());
    }
}

// ---------------------------------------------------------------------------------------------
// Regressions (issues #8 and 13; moved from test_validation.cpp, where the pipeline-level ones
// stay): each "fixed: ..." case says what went wrong before. Helpers from camo_test.hpp.

using camo::Errc;
using camo_test::contains;
using camo_test::SmallSynthesis;

TEST_CASE("fixed: synthesis validate() returns every error, synthesize() raises it once (issue 13)") {
    // validate(SynthesisInput, SynthesisOptions) threw for an empty view or alpha_known = 2
    // (CAMO_TRY inside) and returned a Status for patch_size = 4.
    const SmallSynthesis s;
    camo::Status st;
    CHECK_RETURNS_STATUS(st, camo::validate(s.input(), s.options()));
    CHECK(st.ok());
    CHECK_RETURNS_STATUS(st, camo::validate(camo::SynthesisInput(), s.options()));
    CHECK(st.code() == Errc::empty_input);
    CHECK(contains(st.message(), "background_rgb"));
    camo::SynthesisOptions o = s.options();
    o.alpha_known = 2;
    CHECK_RETURNS_STATUS(st, camo::validate(s.input(), o));
    CHECK(st.code() == Errc::invalid_argument);
    CHECK(contains(st.message(), "alpha_known"));
    CHECK_ERROR_NAMING(camo::synthesize(s.input(), o), Errc::invalid_argument, "alpha_known");
    CHECK_ERROR_NAMING(camo::build_patch_database(s.input(), o), Errc::invalid_argument, "alpha_known");
    o = s.options();
    o.patch_size = 4;
    CHECK_RETURNS_STATUS(st, camo::validate(s.input(), o));
    CHECK(st.code() == Errc::invalid_argument);
    CHECK(contains(st.message(), "patch_size"));
    CHECK_ERROR_NAMING(camo::synthesize(s.input(), o), Errc::invalid_argument, "patch_size");
    camo::SynthesisInput in = s.input();
    const camo::Mask small(8, 8, 1, 255);
    in.region = small.cview();
    CHECK_RETURNS_STATUS(st, camo::validate(in, s.options()));
    CHECK(st.code() == Errc::size_mismatch);
    CHECK_ERROR_NAMING(camo::synthesize(in, s.options()), Errc::size_mismatch, "region");
}

TEST_CASE("synthesis: texture energy (texture_weight) keeps a busy region busy") {
    // the window energy: the L* standard deviation of the clipped P x P window (brute force)
    camo::detail::Rng rng(21);
    const int w = 11, h = 9;
    std::vector<float> lab(std::size_t(w * h * 3), 0.0f);
    for (std::size_t i = 0; i < lab.size(); i += 3) lab[i] = float(rng.uniform() * 100);
    const std::vector<float> en5 = camo::detail::window_energy(lab.data(), w, h, 5);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double s1 = 0, s2 = 0, n = 0;
            for (int v = std::max(0, y - 2); v <= std::min(h - 1, y + 2); ++v)
                for (int u = std::max(0, x - 2); u <= std::min(w - 1, x + 2); ++u) {
                    const double L = lab[std::size_t(3 * (v * w + u))];
                    s1 += L;
                    s2 += L * L;
                    n += 1;
                }
            CHECK(en5[std::size_t(y * w + x)] ==
                  doctest::Approx(std::sqrt(s2 / n - (s1 / n) * (s1 / n))).epsilon(1e-4));
        }
    // the wanted energy: a constant outside is carried in unchanged
    {
        const int W = 60, H = 40;
        const std::vector<float> c(std::size_t(W * H), 7.5f);
        const camo::Mask m = camo_test::disc_mask(W, H, 30, 20, 12);
        const std::vector<float> t = camo::detail::wanted_energy(c, m.cview(), W, H, 14, 30);
        for (float v : t) CHECK(v == doctest::Approx(7.5).epsilon(1e-5));
    }
    // busy on the left, smooth on the right, one map level everywhere; the region in the busy part
    const int W = 120, H = 80;
    camo::Image<std::uint8_t> rgb(W, H, 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int v = x < 60 ? 60 + int(rng.below(120)) : 118 + int(rng.below(5));
            for (int c = 0; c < 3; ++c) rgb.at(x, y, c) = std::uint8_t(v);
        }
    const camo::Image<float> labi = camo::to_lab(rgb.cview());
    const camo::Image<float> map(W, H, 1, 50.0f);
    const camo::Mask region = camo_test::disc_mask(W, H, 30, 40, 16);
    camo::SynthesisInput in;
    in.background_rgb = rgb.cview();
    in.background_lab = labi.cview();
    in.background_map = map.cview();
    in.target_map = map.cview();
    in.region = region.cview();
    auto inside_energy = [&](const camo::Image<std::uint8_t>& img) {
        const camo::Image<float> l = camo::to_lab(img.cview());
        std::vector<float> packed(l.storage().begin(), l.storage().end());
        const std::vector<float> en = camo::detail::window_energy(packed.data(), W, H, 7);
        double s = 0, n = 0;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                if (region.at(x, y)) {
                    s += en[std::size_t(y * W + x)];
                    n += 1;
                }
        return s / n;
    };
    const camo::Image<float> bl = camo::to_lab(rgb.cview());
    std::vector<float> packed(bl.storage().begin(), bl.storage().end());
    const std::vector<float> own = camo::detail::window_energy(packed.data(), W, H, 7);
    double ring = 0, rn = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (!region.at(x, y) && x < 50) {
                ring += own[std::size_t(y * W + x)];
                rn += 1;
            }
    ring /= rn;
    camo::SynthesisOptions o;
    o.search = camo::SearchMode::exact;
    o.distance_penalty = 0;  // anywhere is as good: only the texture term keeps to the busy half
    o.covered_bonus = 0;
    o.smooth_penalty = 0;  // (the smooth-source penalty would keep to it too: its own test)
    const double plain = inside_energy(camo::synthesize(in, o).value().image);
    o.texture_weight = 0.7;
    const camo::SynthesisResult kept = camo::synthesize(in, o).value();
    const double with = inside_energy(kept.image);
    INFO("ring energy " << ring << ", without the term " << plain << ", with it " << with);
    CHECK(std::fabs(with - ring) < std::fabs(plain - ring));
    CHECK(with > 0.7 * ring);
    // the same bytes through a parallel hook
    std::atomic<int> calls{0};
    CHECK(camo::synthesize(in, o, nullptr, camo_test::with_parallel(thread_hook(calls))).value().image == kept.image);
    CHECK(calls.load() > 0);
    // a database built without the energies does not fit, and says so
    camo::SynthesisOptions plain_o = o;
    plain_o.texture_weight = 0;
    const camo::PatchDatabase db = camo::build_patch_database(in, plain_o);
    CHECK_ERROR_NAMING(camo::synthesize(in, o, &db), Errc::invalid_argument, "texture energies");
    camo_test::check_refuses(
        [] {
            camo::SynthesisOptions bad;
            bad.texture_weight = -1;
            return bad;
        }(),
        "texture_weight");
}

namespace {
camo::SynthesisOptions unpenalised(camo::SynthesisOptions o) {
    o.smooth_penalty = 0;
    return o;
}

// The input of a whole-image test scene: views of its images (the target map its own).
camo::SynthesisInput scene_input(const camo::Image<std::uint8_t>& rgb, const camo::Image<float>& lab,
                                 const camo::Image<float>& bmap, const camo::Image<float>& tmap,
                                 const camo::Mask& region) {
    camo::SynthesisInput in;
    in.background_rgb = rgb.cview();
    in.background_lab = lab.cview();
    in.background_map = bmap.cview();
    in.target_map = tmap.cview();
    in.region = region.cview();
    return in;
}

// The share of the region's pixels whose source pixel (x, y) has from(x, y).
template <class From>
double source_share(const camo::SynthesisResult& r, const camo::Mask& region, From&& from) {
    const int W = region.width();
    double k = 0, n = 0;
    for (int y = 0; y < region.height(); ++y)
        for (int x = 0; x < W; ++x)
            if (region.at(x, y)) {
                const std::int32_t p = r.provenance.at(x, y);
                k += from(p % W, p / W) ? 1 : 0;
                n += 1;
            }
    return k / n;
}
}  // namespace

TEST_CASE("synthesis: the smooth-source penalty keeps flat pieces out of a busy place") {
    // busy noise on the left at map level 45, with a busy band at 57 below; flat on the right,
    // at 60 from x = 66. The region lies in the busy part and its target is 60: the flat part matches the map
    // exactly, the band is 3 L* off, and the penalty outweighs that mismatch
    camo::detail::Rng rng(34);
    const int W = 120, H = 80;
    auto scene = [&](bool flat_right, camo::Image<float>& bmap) {
        camo::Image<std::uint8_t> rgb(W, H, 3);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const bool flat = flat_right && x >= 60;
                const int v = flat ? 118 + int(rng.below(5)) : 60 + int(rng.below(120));
                for (int c = 0; c < 3; ++c) rgb.at(x, y, c) = std::uint8_t(v);
                // (the flat part's first 6 columns at the busy level: a window across its edge
                // is busy, but does not match the target)
                bmap.at(x, y) = x >= 66 ? 60.0f : (y >= 58 ? 57.0f : 45.0f);
            }
        return rgb;
    };
    camo::Image<float> bmap(W, H, 1);
    const camo::Image<std::uint8_t> rgb = scene(true, bmap);
    const camo::Image<float> lab = camo::to_lab(rgb.cview());
    const camo::Mask region = camo_test::disc_mask(W, H, 30, 28, 12);
    camo::Image<float> tmap = camo::Image<float>::copy_of(bmap.cview());
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (region.at(x, y)) tmap.at(x, y) = 60;
    const camo::SynthesisInput in = scene_input(rgb, lab, bmap, tmap, region);
    auto flat_share = [&](const camo::SynthesisResult& r) {
        return source_share(r, region, [](int x, int) { return x >= 66; });
    };
    camo::SynthesisOptions o;
    o.search = camo::SearchMode::exact;
    o.distance_penalty = 0;  // near and far are alike: only the penalty tells the flat part apart
    o.covered_bonus = 0;
    CHECK(o.smooth_penalty > 0);  // on by default
    const camo::SynthesisResult by_default = camo::synthesize(in, o).value();
    o.smooth_penalty = 0;
    const double plain = flat_share(camo::synthesize(in, o).value());
    o.smooth_penalty = 1000;
    const double strong = flat_share(camo::synthesize(in, o).value());
    INFO("flat share without the penalty " << plain << ", by default " << flat_share(by_default) << ", at 1000 "
                                           << strong);
    CHECK(plain > 0.3);
    CHECK(flat_share(by_default) < 0.5 * plain);
    CHECK(strong < 0.02);
    // off below the bar: at smooth_below 0 nothing is smooth, the bytes of no penalty
    o.smooth_below = 0;
    const camo::SynthesisResult below0 = camo::synthesize(in, o).value();
    o.smooth_below = 0.5;
    o.smooth_penalty = 0;
    CHECK(below0.image == camo::synthesize(in, o).value().image);
    // noise everywhere: no window is below half the median spread, so the penalty changes nothing
    camo::Image<float> busy_map(W, H, 1);
    const camo::Image<std::uint8_t> busy = scene(false, busy_map);
    const camo::Image<float> busy_lab = camo::to_lab(busy.cview());
    camo::SynthesisInput bin = in;
    bin.background_rgb = busy.cview();
    bin.background_lab = busy_lab.cview();
    const camo::SynthesisResult busy_plain = camo::synthesize(bin, o).value();
    o.smooth_penalty = 1000;
    CHECK(camo::synthesize(bin, o).value().image == busy_plain.image);
    // keep_smooth over the whole region: the bytes of no penalty; over none of it: the default's
    o = camo::SynthesisOptions();
    o.search = camo::SearchMode::exact;
    o.distance_penalty = 0;
    o.covered_bonus = 0;
    {
        camo::SynthesisInput kept = in;
        kept.keep_smooth = region.cview();
        CHECK(camo::synthesize(kept, o).value().image == camo::synthesize(in, unpenalised(o)).value().image);
        const camo::Mask none(W, H, 1, 0);
        kept.keep_smooth = none.cview();
        CHECK(camo::synthesize(kept, o).value().image == by_default.image);
        const camo::Mask small(8, 8, 1, 255);
        kept.keep_smooth = small.cview();
        CHECK_ERROR_NAMING(camo::synthesize(kept, o), Errc::size_mismatch, "keep_smooth");
    }
    // the accelerated search too (against its own fill without the penalty), and the same bytes
    // through a parallel hook
    o.search = camo::SearchMode::accelerated;
    o.clusters = 64;
    const camo::SynthesisResult fast = camo::synthesize(in, o).value();
    const double fast_plain = flat_share(camo::synthesize(in, unpenalised(o)).value());
    INFO("accelerated: flat share " << flat_share(fast) << " against " << fast_plain << " without the penalty");
    CHECK(fast_plain > 0.3);
    CHECK(flat_share(fast) < 0.5 * fast_plain);
    std::atomic<int> calls{0};
    CHECK(camo::synthesize(in, o, nullptr, camo_test::with_parallel(thread_hook(calls))).value().image == fast.image);
    CHECK(calls.load() > 0);
    // with the texture energy term too (its energies are the penalty's): still no flat pieces
    o.texture_weight = 0.05;
    CHECK(flat_share(camo::synthesize(in, o).value()) < 0.5 * fast_plain);
    for (const char* field : {"smooth_penalty", "smooth_below"}) {
        camo::SynthesisOptions bad;
        (std::string(field) == "smooth_penalty" ? bad.smooth_penalty : bad.smooth_below) = -1;
        camo_test::check_refuses(bad, field);
    }
    camo::SynthesisOptions over;
    over.smooth_below = 1.5;
    camo_test::check_refuses(over, "smooth_below");
}

TEST_CASE("synthesis: ForeignColours marks the colours the ring around the region lacks (brute force)") {
    camo::detail::Rng rng(5);
    const int w = 40, h = 30;
    std::vector<float> lab(std::size_t(w * h * 3));
    for (std::size_t i = 0; i < lab.size(); i += 3) {
        lab[i] = float(rng.uniform() * 100);
        // two clusters of colour and a few strays, some beyond the bins' range
        const bool stray = rng.below(20) == 0;
        lab[i + 1] = float(stray ? rng.uniform() * 160 - 80 : (i % 2 ? -10 : 12) + rng.uniform() * 6);
        lab[i + 2] = float(stray ? rng.uniform() * 160 - 80 : (i % 2 ? 20 : -3) + rng.uniform() * 6);
    }
    const camo::Mask region = camo_test::disc_mask(w, h, 20, 15, 6);
    // the distance functor: Euclidean distance to the region in chamfer units (3 per pixel)
    std::vector<double> dist(std::size_t(w * h), 1e9);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int v = 0; v < h; ++v)
                for (int u = 0; u < w; ++u)
                    if (region.at(u, v))
                        dist[std::size_t(y * w + x)] =
                            std::min(dist[std::size_t(y * w + x)], 3.0 * std::hypot(double(x - u), double(y - v)));
    const double radius = 7;
    camo::detail::ForeignColours fc;
    fc.build(lab.data(), w, 0, 0, w, h, radius, [&](std::size_t i) { return dist[i]; });
    auto bin = [](double v) { return std::min(31, std::max(0, int(std::floor((v + 64) / 4)))); };
    std::size_t ring = 0;
    for (int i = 0; i < w * h; ++i) ring += dist[std::size_t(i)] > 0 && dist[std::size_t(i)] <= 3 * radius;
    REQUIRE(ring > 100);
    int foreign = 0, native = 0;
    for (int t = 0; t < 400; ++t) {
        const float p[3] = {50.0f, float(rng.uniform() * 160 - 80), float(rng.uniform() * 160 - 80)};
        std::size_t near = 0;
        for (int i = 0; i < w * h; ++i) {
            const double d = dist[std::size_t(i)];
            if (d <= 0 || d > 3 * radius) continue;
            const float* q = lab.data() + 3 * std::size_t(i);
            near += std::abs(bin(q[1]) - bin(p[1])) <= 1 && std::abs(bin(q[2]) - bin(p[2])) <= 1;
        }
        const bool want = double(near) < camo::detail::ForeignColours::kRare * double(ring);
        CHECK(fc.foreign(p) == want);
        (want ? foreign : native)++;
    }
    CHECK(foreign > 50);  // both answers are tried
    CHECK(native > 10);
    // the share of a window: its foreign pixels counted one by one
    for (int t = 0; t < 20; ++t) {
        const int cx = 2 + int(rng.below(std::uint64_t(w - 4))), cy = 2 + int(rng.below(std::uint64_t(h - 4)));
        int k = 0;
        for (int y = cy - 2; y <= cy + 2; ++y)
            for (int x = cx - 2; x <= cx + 2; ++x) k += fc.foreign(lab.data() + 3 * std::size_t(y * w + x));
        CHECK(fc.share(lab.data(), w, cx, cy, 5) == doctest::Approx(k / 25.0));
    }
    // no ring at all: nothing is foreign
    camo::detail::ForeignColours none;
    none.build(lab.data(), w, 0, 0, w, h, radius, [](std::size_t) { return 0.0; });
    const float sky[3] = {80, -20, -40};
    CHECK_FALSE(none.foreign(sky));
}

TEST_CASE("synthesis: the foreign-colour penalty keeps a patch of sky out of a grey cliff") {
    // grey rock around the region, a brighter grey band far below it, and a patch of blue sky
    // whose map level is the bright target's exactly: without the penalty the sky wins
    camo::detail::Rng rng(8);
    const int W = 120, H = 90;
    camo::Image<std::uint8_t> rgb(W, H, 3);
    camo::Image<float> bmap(W, H, 1);
    auto sky = [](int x, int y) { return x >= 85 && y < 25; };
    auto band = [](int, int y) { return y >= 72; };
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int n = int(rng.below(40)) - 20;
            if (sky(x, y)) {
                rgb.at(x, y, 0) = std::uint8_t(110 + n / 4);
                rgb.at(x, y, 1) = std::uint8_t(165 + n / 4);
                rgb.at(x, y, 2) = std::uint8_t(235 + n / 4);
                bmap.at(x, y) = 68;
            } else {
                const int v = (band(x, y) ? 165 : 100) + n;
                for (int c = 0; c < 3; ++c) rgb.at(x, y, c) = std::uint8_t(v);
                bmap.at(x, y) = band(x, y) ? 62.0f : 45.0f;
            }
        }
    const camo::Image<float> lab = camo::to_lab(rgb.cview());
    const camo::Mask region = camo_test::disc_mask(W, H, 35, 35, 13);
    camo::Image<float> tmap = camo::Image<float>::copy_of(bmap.cview());
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (region.at(x, y)) tmap.at(x, y) = 68;
    const camo::SynthesisInput in = scene_input(rgb, lab, bmap, tmap, region);
    auto sky_share = [&](const camo::SynthesisResult& r) { return source_share(r, region, sky); };
    camo::SynthesisOptions o;
    o.search = camo::SearchMode::exact;
    o.distance_penalty = 0;        // near and far are alike: only the colour tells the sky from the band
    o.smooth_penalty = 0;          // (the sky is smoother than the rock: the colour alone here)
    CHECK(o.foreign_penalty > 0);  // on by default
    const double by_default = sky_share(camo::synthesize(in, o).value());
    o.foreign_penalty = 0;
    const double plain = sky_share(camo::synthesize(in, o).value());
    // a window of sky costs the penalty; the band's windows cost their map mismatch (6 L* off
    // the target): once the penalty outweighs it, the sky is left out
    o.foreign_penalty = 200;
    const double strong = sky_share(camo::synthesize(in, o).value());
    INFO("sky share without the penalty " << plain << ", by default " << by_default << ", at 200 " << strong);
    CHECK(plain > 0.5);
    CHECK(by_default < 0.75 * plain);
    CHECK(strong < 0.05);
    // the accelerated search too, and the same bytes through a parallel hook
    o.search = camo::SearchMode::accelerated;
    o.clusters = 64;
    const camo::SynthesisResult fast = camo::synthesize(in, o).value();
    CHECK(sky_share(fast) < 0.05);
    std::atomic<int> calls{0};
    CHECK(camo::synthesize(in, o, nullptr, camo_test::with_parallel(thread_hook(calls))).value().image == fast.image);
}

namespace {

// The offsets (source - pixel) of the region pixels of a result.
struct Offsets {
    std::vector<int> x, y, ox, oy;
};
Offsets offsets_of(const camo::SynthesisResult& r, const camo::Mask& region) {
    Offsets o;
    const int w = region.width();
    for (int y = 0; y < region.height(); ++y)
        for (int x = 0; x < w; ++x) {
            if (!region.at(x, y)) continue;
            const std::int32_t p = r.provenance.at(x, y);
            o.x.push_back(x);
            o.y.push_back(y);
            o.ox.push_back(p % w - x);
            o.oy.push_back(p / w - y);
        }
    return o;
}

// Pairs of 4-neighbours in the region whose offsets differ (the seams' length).
std::size_t seam_pairs(const camo::SynthesisResult& r, const camo::Mask& region) {
    const int w = region.width(), h = region.height();
    std::size_t n = 0;
    auto off = [&](int x, int y) { return std::int64_t(r.provenance.at(x, y)) - (std::int64_t(y) * w + x); };
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (!region.at(x, y)) continue;
            if (x + 1 < w && region.at(x + 1, y) && off(x + 1, y) != off(x, y)) ++n;
            if (y + 1 < h && region.at(x, y + 1) && off(x, y + 1) != off(x, y)) ++n;
        }
    return n;
}

// The result copies background pixels at its provenance, and only in the region.
void check_wears_background(const camo::SynthesisResult& r, const Scene& s) {
    const int w = s.rgb.width(), h = s.rgb.height();
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::int32_t p = r.provenance.at(x, y);
            if (!s.region.at(x, y)) {
                REQUIRE(p == -1);
                continue;
            }
            REQUIRE(p >= 0);
            REQUIRE(p < w * h);
            for (int c = 0; c < 3; ++c) REQUIRE(r.image.at(x, y, c) == s.rgb.at(p % w, p / w, c));
        }
}

}  // namespace

TEST_CASE("synthesis: structure_scale's coarse images are the box averages of each block (brute force)") {
    const Scene s = make_scene(23, 17, 5);  // sides not divisible by 3: the last blocks are partial
    const camo::SynthesisInput in = input_of(s);
    for (int f : {2, 3}) {
        CAPTURE(f);
        const camo::detail::CoarseInput ci(in, f);
        const int W = (23 + f - 1) / f, H = (17 + f - 1) / f;
        REQUIRE(ci.rgb.width() == W);
        REQUIRE(ci.rgb.height() == H);
        for (int Y = 0; Y < H; ++Y)
            for (int X = 0; X < W; ++X) {
                double rgb[3] = {0, 0, 0}, lab[3] = {0, 0, 0}, bm = 0, tm = 0;
                int n = 0;
                bool any = false;
                for (int y = Y * f; y < std::min(17, Y * f + f); ++y)
                    for (int x = X * f; x < std::min(23, X * f + f); ++x) {
                        for (int c = 0; c < 3; ++c) rgb[c] += s.rgb.at(x, y, c), lab[c] += s.lab.at(x, y, c);
                        bm += s.map.at(x, y);
                        tm += s.target.at(x, y);
                        any = any || s.region.at(x, y) != 0;
                        ++n;
                    }
                for (int c = 0; c < 3; ++c) {
                    CHECK(ci.rgb.at(X, Y, c) == std::lround(rgb[c] / n));
                    CHECK(ci.lab.at(X, Y, c) == doctest::Approx(lab[c] / n).epsilon(1e-6));
                }
                CHECK(ci.bmap.at(X, Y) == doctest::Approx(bm / n).epsilon(1e-6));
                CHECK(ci.tmap.at(X, Y) == doctest::Approx(tm / n).epsilon(1e-6));
                CHECK((ci.region.at(X, Y) != 0) == any);
            }
    }
}

TEST_CASE("synthesis: structure_scale copies larger pieces at full resolution, by offsets of whole blocks") {
    const Scene s = make_scene(144, 108, 11);
    const camo::SynthesisInput in = input_of(s);
    camo::SynthesisOptions o;
    o.clusters = 40;
    const camo::SynthesisResult r1 = camo::synthesize(in, o);
    std::size_t seams1 = seam_pairs(r1, s.region);
    for (int f : {2, 3}) {
        CAPTURE(f);
        o.structure_scale = f;
        const camo::SynthesisResult rf = camo::synthesize(in, o);
        check_wears_background(rf, s);
        CHECK(same_result(rf, camo::synthesize(in, o).value()));  // deterministic
        // every offset is f times a coarse one (the disc keeps off the image border, so no source
        // was clamped), and the seam refinement only chooses among them
        const Offsets of = offsets_of(rf, s.region);
        for (std::size_t i = 0; i < of.x.size(); ++i) {
            REQUIRE(of.ox[i] % f == 0);
            REQUIRE(of.oy[i] % f == 0);
        }
        // larger pieces: fewer seams than the paper's 7x7 fill
        const std::size_t seams = seam_pairs(rf, s.region);
        MESSAGE("seam pairs: f = 1 " << seams1 << ", f = " << f << " " << seams);
        CHECK(seams < seams1);
        // a database of the coarse images fits it; one of the full resolution does not
        const camo::PatchDatabase db = camo::build_patch_database(in, o);
        CHECK(db.width == (144 + f - 1) / f);
        CHECK(same_result(rf, camo::synthesize(in, o, &db).value()));
        camo::SynthesisOptions full = o;
        full.structure_scale = 1;
        const camo::PatchDatabase db1 = camo::build_patch_database(in, full);
        CAMO_CHECK_ERROR(camo::synthesize(in, o, &db1), camo::Errc::invalid_argument);
        std::atomic<int> calls{0};
        camo::Context ctx;
        ctx.parallel = thread_hook(calls);
        CHECK(same_result(rf, camo::synthesize(in, o, nullptr, ctx).value()));
        CHECK(calls.load() > 0);
    }
}

TEST_CASE("synthesis: seam_band is the box pixels within Chebyshev distance d of a seam (brute force)") {
    camo::detail::Rng rng(31);
    for (int t = 0; t < 30; ++t) {
        camo::detail::SynthState st;
        st.w = int(4 + rng.below(30));
        st.h = int(4 + rng.below(20));
        const int x0 = int(rng.below(std::uint64_t(st.w))), y0 = int(rng.below(std::uint64_t(st.h)));
        const int x1 = std::min(st.w - 1, x0 + int(rng.below(12))), y1 = std::min(st.h - 1, y0 + int(rng.below(9)));
        st.set_box(x0, y0, x1, y1, int(rng.below(4)));
        // region pixels take one of three offsets, in blocks (or pixel by pixel); outside: 0
        const int blk = int(1 + rng.below(4));
        for (int y = st.by; y < st.by + st.bh; ++y)
            for (int x = st.bx; x < st.bx + st.bw; ++x) {
                const std::size_t l = st.li(x, y);
                if (x < x0 || x > x1 || y < y0 || y > y1 || rng.below(8) == 0) continue;
                st.region[l] = 1;
                const int k = ((x / blk) * 7 + (y / blk) * 3) % 3;
                st.offx[l] = k == 0 ? 0 : k == 1 ? 5 : -2;
                st.offy[l] = k == 2 ? 4 : 0;
            }
        for (int d : {0, 1, 2, 3, 5}) {
            CAPTURE(t);
            CAPTURE(d);
            const std::vector<std::uint8_t> band = camo::detail::seam_band(st, d);
            REQUIRE(band.size() == st.region.size());
            auto differs = [&](int ax, int ay, int bx, int by) {
                const std::size_t a = st.li(ax, ay), b = st.li(bx, by);
                return st.offx[a] != st.offx[b] || st.offy[a] != st.offy[b];
            };
            for (int y = st.by; y < st.by + st.bh; ++y)
                for (int x = st.bx; x < st.bx + st.bw; ++x) {
                    bool near = false;  // some pixel within d has a 4-neighbour in the box with another offset
                    for (int v = std::max(st.by, y - d); v <= std::min(st.by + st.bh - 1, y + d) && !near; ++v)
                        for (int u = std::max(st.bx, x - d); u <= std::min(st.bx + st.bw - 1, x + d) && !near; ++u)
                            near = (u + 1 < st.bx + st.bw && differs(u, v, u + 1, v)) ||
                                   (u > st.bx && differs(u, v, u - 1, v)) ||
                                   (v + 1 < st.by + st.bh && differs(u, v, u, v + 1)) ||
                                   (v > st.by && differs(u, v, u, v - 1));
                    CHECK(band[st.li(x, y)] == (near ? 1 : 0));
                }
        }
    }
}

TEST_CASE("synthesis: seam_band limits the full-resolution refinement; a band over every pixel is no band") {
    const Scene s = make_scene(120, 90, 12);
    const camo::SynthesisInput in = input_of(s);
    camo::SynthesisOptions o;
    o.clusters = 30;
    o.structure_scale = 2;
    o.seam_band = 0;
    const camo::SynthesisResult all = camo::synthesize(in, o);
    o.seam_band = 1024;  // wider than the box: every pixel may switch, in the same order
    CHECK(same_result(all, camo::synthesize(in, o).value()));
    // a narrow band: fewer pixels may switch (another fill), still whole blocks' offsets
    o.seam_band = 1;
    const camo::SynthesisResult narrow = camo::synthesize(in, o);
    check_wears_background(narrow, s);
    const Offsets of = offsets_of(narrow, s.region);
    for (std::size_t i = 0; i < of.x.size(); ++i) {
        REQUIRE(of.ox[i] % 2 == 0);
        REQUIRE(of.oy[i] % 2 == 0);
    }
    CHECK(!same_result(all, narrow));
}

TEST_CASE("synthesis: map_sigma blurs both maps before the matching (database rows = the blurred map)") {
    const Scene s = make_scene(60, 44, 4);
    const camo::SynthesisInput in = input_of(s);
    camo::SynthesisOptions o;
    o.clusters = 16;
    o.map_sigma = 3;
    const camo::PatchDatabase db = camo::build_patch_database(in, o);
    // the blur: three box passes of radius 3 (variance r (r + 1) = 12 ~ sigma^2 = 9) per axis,
    // borders clamped, by brute force
    const int w = 60, h = 44, R = 3;
    std::vector<double> v(std::size_t(w * h));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) v[std::size_t(y * w + x)] = s.map.at(x, y);
    for (int pass = 0; pass < 3; ++pass)
        for (int axis = 0; axis < 2; ++axis) {
            std::vector<double> out(v.size());
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    double sum = 0;
                    for (int k = -R; k <= R; ++k) {
                        const int xx = axis == 0 ? std::min(w - 1, std::max(0, x + k)) : x;
                        const int yy = axis == 1 ? std::min(h - 1, std::max(0, y + k)) : y;
                        sum += v[std::size_t(yy * w + xx)];
                    }
                    out[std::size_t(y * w + x)] = sum / (2 * R + 1);
                }
            v.swap(out);
        }
    const int P = o.patch_size, r = P / 2;
    REQUIRE(db.index.rows() > 0);
    for (std::size_t k = 0; k < db.index.rows(); k += 7) {
        const int c = db.centres[k], cx = c % w, cy = c / w;
        const float* row = db.index.row(k);
        for (int dy = -r; dy <= r; ++dy)
            for (int dx = -r; dx <= r; ++dx)
                REQUIRE(row[(dy + r) * P + dx + r] ==
                        doctest::Approx(v[std::size_t((cy + dy) * w + cx + dx)]).epsilon(1e-5));
    }
    // a synthesis with it wears the background and is deterministic
    const camo::SynthesisResult rs = camo::synthesize(in, o);
    check_wears_background(rs, s);
    CHECK(same_result(rs, camo::synthesize(in, o, &db).value()));
    // a database of another blur does not fit, and says why
    camo::SynthesisOptions other = o;
    other.map_sigma = 2;
    const camo::Status st = camo_test::status_of_call([&] { return camo::synthesize(in, other, &db); });
    CHECK(st.code() == camo::Errc::invalid_argument);
    CHECK(st.message().find("map_sigma = 3") != std::string::npos);
}

TEST_CASE("synthesis: the detail pixels are filled again at full resolution against the map as it is") {
    Scene s = make_scene(144, 108, 13);
    // in a square in the disc's middle the target map has stripes 4 px wide of the dark and the
    // light level: finer than the coarse fill (3 x 7 px pieces, the map blurred by 4 px) follows
    const float dark = s.map.at(5, 5), light = s.map.at(140, 5);
    camo::Mask detail(144, 108, 1, 0);
    for (int y = 42; y < 66; ++y)
        for (int x = 60; x < 84; ++x) {
            detail.at(x, y) = 255;
            s.target.at(x, y) = (x / 4) % 2 ? dark : light;
        }
    camo::SynthesisInput in = input_of(s);
    camo::SynthesisOptions o;
    o.clusters = 40;
    o.structure_scale = 3;
    o.map_sigma = 4;
    // the mean |map(source) - target| over the square
    auto mismatch = [&](const camo::SynthesisResult& r) {
        double sum = 0;
        for (int y = 42; y < 66; ++y)
            for (int x = 60; x < 84; ++x) {
                const std::int32_t p = r.provenance.at(x, y);
                sum += std::fabs(double(s.map.at(p % 144, p / 144)) - double(s.target.at(x, y)));
            }
        return sum / (24.0 * 24.0);
    };
    const camo::SynthesisResult coarse = camo::synthesize(in, o);
    in.detail = detail.cview();
    const camo::SynthesisResult r = camo::synthesize(in, o);
    check_wears_background(r, s);
    CHECK(same_result(r, camo::synthesize(in, o).value()));
    MESSAGE("map mismatch in the square: coarse fill " << mismatch(coarse) << ", with the detail pass " << mismatch(r));
    CHECK(mismatch(r) < 0.6 * mismatch(coarse));
    // far from the square (beyond the seam refinement's reach) the coarse fill is untouched
    const int reach = 3 * (o.patch_size / 2 + 1) + 2 + o.patch_size;
    for (int y = 0; y < 108; ++y)
        for (int x = 0; x < 144; ++x)
            if (s.region.at(x, y) && (x < 60 - reach || x >= 84 + reach || y < 42 - reach || y >= 66 + reach))
                REQUIRE(r.provenance.at(x, y) == coarse.provenance.at(x, y));
    // a detail mask of another size is refused, naming it
    camo::Mask small(40, 30, 1, 0);
    in.detail = small.cview();
    const camo::Status st = camo::validate(in, o);
    CHECK(st.code() == camo::Errc::size_mismatch);
    CHECK(st.message().find("detail") != std::string::npos);
}

}  // namespace unit_synthesis
