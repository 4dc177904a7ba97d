// The optional parallel-for hook (hooks.hpp): chunking, error reporting, and for every stage
// that takes one the same bytes with no hook, with std::thread hooks of 2 and 3 threads, with a
// hook that runs the tasks in reverse order and with a counting hook (which proves it was used).
#include "camo_test.hpp"
#include "hooks.hpp"
#include "pnm.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_parallel {

namespace {

using Bytes = std::vector<unsigned char>;

template <class T>
void append(Bytes& b, const T* p, std::size_t n) {
    const std::size_t at = b.size();
    b.resize(at + n * sizeof(T));
    if (n) std::memcpy(b.data() + at, p, n * sizeof(T));
}
template <class T>
void append(Bytes& b, const std::vector<T>& v) {
    append(b, v.data(), v.size());
}
template <class T>
void append_value(Bytes& b, const T& v) {
    append(b, &v, 1);
}

struct HookCount {
    std::size_t calls = 0, tasks = 0, largest = 0;
};

using camo_test::strided_hook;
using camo_test::thread_hook;
using camo_test::with_parallel;

camo::ParallelFor reverse_hook() {
    return [](std::size_t count, const std::function<void(std::size_t)>& task) {
        for (std::size_t i = count; i-- > 0;) task(i);
    };
}

camo::ParallelFor counting_hook(HookCount* c) {
    return [c](std::size_t count, const std::function<void(std::size_t)>& task) {
        ++c->calls;
        c->tasks += count;
        c->largest = std::max(c->largest, count);
        for (std::size_t i = 0; i < count; ++i) task(i);
    };
}

// A broken hook: never runs the last task.
camo::ParallelFor skipping_hook() {
    return [](std::size_t count, const std::function<void(std::size_t)>& task) {
        for (std::size_t i = 0; i + 1 < count; ++i) task(i);
    };
}

// run(hook) -> bytes of the stage's whole result. The same bytes under every hook; the counting
// hook must have been called with more than one task.
template <class Run>
void check_same_bytes(Run&& run) {
    const Bytes ref = run(camo::ParallelFor());
    REQUIRE(!ref.empty());
    CHECK(run(thread_hook(2)) == ref);
    CHECK(run(thread_hook(3)) == ref);
    CHECK(run(strided_hook(2)) == ref);
    CHECK(run(reverse_hook()) == ref);
    HookCount count;
    CHECK(run(counting_hook(&count)) == ref);
    CHECK(count.calls >= 1);
    CHECK(count.largest >= 2);
}

// The Status of a call in both error modes.
template <class F>
camo::Status status_of_call(F&& f) {
#if CAMO_NOEXCEPTION
    return camo_test::status_of(f());
#else
    try {
        (void)f();
    } catch (const camo::Error& e) {
        return e.status();
    }
    return camo::Status();
#endif
}

camo::Image<std::uint8_t> test_rgb(int w, int h, int channels, std::uint64_t seed) {
    camo::Image<std::uint8_t> img(w, h, channels);
    camo::detail::Rng rng(seed);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < channels; ++c) {
                const double v = 128 + 90 * std::sin(0.05 * x * (c + 1) + 0.03 * y) + 30 * (rng.uniform() - 0.5);
                img.at(x, y, c) = static_cast<std::uint8_t>(std::max(0.0, std::min(255.0, v)));
            }
    return img;
}

camo::Image<float> test_L(int w, int h, std::uint64_t seed) {
    camo::Image<float> L(w, h, 1);
    camo::detail::Rng rng(seed);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            L.at(x, y) = static_cast<float>(50 + 30 * std::sin(x / 17.0) * std::cos(y / 23.0) + 12 * (rng.uniform() - 0.5));
    return L;
}

// Blobs in `dim` dimensions: n rows around `centres` random centres.
std::vector<float> blobs(std::size_t n, int dim, int centres, std::uint64_t seed) {
    camo::detail::Rng rng(seed);
    const std::size_t D = std::size_t(dim);
    std::vector<float> c(std::size_t(centres) * D), x(n * D);
    for (float& v : c) v = static_cast<float>(100 * rng.uniform());
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t k = std::size_t(rng.below(std::uint64_t(centres)));
        for (std::size_t d = 0; d < D; ++d) x[i * D + d] = c[k * D + d] + static_cast<float>(8 * (rng.uniform() - 0.5));
    }
    return x;
}

Bytes kmeans_bytes(const camo::detail::KMeans& km) {
    Bytes b;
    append_value(b, km.k);
    append_value(b, km.iterations);
    append(b, km.centroids);
    append(b, km.assignment);
    append(b, km.objective_history);
    return b;
}

using camo_test::fnv1a;

Bytes segmentation_bytes(const camo::Segmentation& s) {
    Bytes b;
    append(b, s.labels.storage());
    append(b, s.quant.thresholds);
    append(b, s.quant.values);
    append_value(b, s.domain);
    for (const camo::Segment& g : s.segments) {
        append_value(b, g.level);
        append_value(b, g.value);
        append_value(b, g.mean_L);
        append_value(b, g.pixels);
        append_value(b, g.area);
        append_value(b, g.boundary_length);
        append_value(b, g.bbox);
    }
    return b;
}

}  // namespace

TEST_CASE("parallel: chunk boundaries depend on n and grain only") {
    for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(15), std::size_t(16), std::size_t(17), std::size_t(1000)})
        for (std::size_t grain : {std::size_t(0), std::size_t(1), std::size_t(16), std::size_t(64)}) {
            const camo::detail::Chunks ch(n, grain);
            const std::size_t g = grain ? grain : 1;
            CHECK(ch.count() == (n + g - 1) / g);
            std::size_t at = 0;
            for (std::size_t c = 0; c < ch.count(); ++c) {
                CHECK(ch.begin(c) == at);
                CHECK(ch.end(c) > ch.begin(c));
                CHECK(ch.end(c) - ch.begin(c) == (c + 1 < ch.count() ? g : n - at));
                at = ch.end(c);
            }
            CHECK(at == n);
        }
    // every index once, the same (chunk, begin, end) triples under every hook
    auto triples = [](const camo::ParallelFor& hook) {
        std::vector<std::size_t> seen(1003, 0), t(3 * 63, 0);
        const camo::Status s = camo::detail::parallel_chunks(hook, 1003, 16, [&](std::size_t c, std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) ++seen[i];
            t[3 * c] = c + 1;
            t[3 * c + 1] = b;
            t[3 * c + 2] = e;
        });
        CHECK(s.ok());
        for (std::size_t v : seen) CHECK(v == 1);
        return t;
    };
    const std::vector<std::size_t> ref = triples(camo::ParallelFor());
    CHECK(triples(thread_hook(3)) == ref);
    CHECK(triples(reverse_hook()) == ref);
    // one chunk (or none): the hook is not called
    HookCount count;
    int runs = 0;
    CHECK(camo::detail::parallel_chunks(counting_hook(&count), 16, 16, [&](std::size_t, std::size_t, std::size_t) { ++runs; }).ok());
    CHECK(camo::detail::parallel_chunks(counting_hook(&count), 0, 16, [&](std::size_t, std::size_t, std::size_t) { ++runs; }).ok());
    CHECK(runs == 1);
    CHECK(count.calls == 0);
    CHECK(camo::detail::parallel_chunks(counting_hook(&count), 17, 16, [&](std::size_t, std::size_t, std::size_t) { ++runs; }).ok());
    CHECK(count.calls == 1);
    CHECK(count.tasks == 2);
}

TEST_CASE("parallel: failures come back in chunk order, after the hook returns") {
    // chunks 5 and 2 fail: chunk 2's Status is reported with every hook
    auto body = [](std::vector<int>& ran) {
        return [&ran](std::size_t c, std::size_t, std::size_t) -> camo::Status {
            ran[c] = 1;
            if (c == 5 || c == 2) return camo::detail::error(camo::Errc::invalid_argument, "chunk ", c);
            return camo::Status();
        };
    };
    for (int h = 0; h < 4; ++h) {
        const camo::ParallelFor hook = h == 0 ? camo::ParallelFor() : h == 1 ? thread_hook(2) : h == 2 ? thread_hook(3) : reverse_hook();
        std::vector<int> ran(8, 0);
        const camo::Status s = camo::detail::parallel_chunks(hook, 8 * 10, 10, body(ran));
        CHECK(s.code() == camo::Errc::invalid_argument);
        CHECK(s.message() == "chunk 2");
        if (h == 0) {
            CHECK(ran == std::vector<int>{1, 1, 1, 0, 0, 0, 0, 0});  // serially: stops at the failure
        } else {
            CHECK(ran == std::vector<int>(8, 1));  // through the hook: every task ran
        }
    }
    // a hook that skips a task is reported
    const camo::Status skipped =
        camo::detail::parallel_chunks(skipping_hook(), 100, 10, [](std::size_t, std::size_t, std::size_t) {});
    CHECK(skipped.code() == camo::Errc::internal);
    // per-chunk values folded in chunk order (a fold that is not commutative)
    auto fold_text = [](const camo::ParallelFor& hook) {
        std::string acc = "<";
        const camo::Status s = camo::detail::parallel_reduce(
            hook, 95, 10, acc, [](std::size_t c, std::size_t b, std::size_t e) { return std::to_string(c) + ":" + std::to_string(e - b) + ","; },
            [](std::string a, std::string v) { return a + v; });
        CHECK(s.ok());
        return acc;
    };
    const std::string want = "<0:10,1:10,2:10,3:10,4:10,5:10,6:10,7:10,8:10,9:5,";
    CHECK(fold_text(camo::ParallelFor()) == want);
    CHECK(fold_text(thread_hook(3)) == want);
    CHECK(fold_text(reverse_hook()) == want);
#if !CAMO_NOEXCEPTION
    // an exception in a task is caught on its thread and rethrown on the calling one, after all
    // other tasks ran
    std::atomic<int> done{0};
    CHECK_THROWS_AS(camo::detail::parallel_chunks(thread_hook(2), 80, 10,
                                                  [&](std::size_t c, std::size_t, std::size_t) {
                                                      if (c == 3) throw std::runtime_error("chunk 3");
                                                      ++done;
                                                  }),
                    std::runtime_error);
    CHECK(done.load() == 7);
#endif
}

TEST_CASE("parallel: colour conversion of a 300x200 image") {
    for (int channels : {1, 2, 3, 4}) {
        const camo::Image<std::uint8_t> img = test_rgb(300, 200, channels, 7 + std::uint64_t(channels));
        check_same_bytes([&](const camo::ParallelFor& hook) {
            Bytes b;
            const camo::Image<float> lab = camo::to_lab(img.cview(), with_parallel(hook));
            const camo::Image<float> L = camo::to_luminance(img.cview(), with_parallel(hook));
            const camo::Image<std::uint8_t> back = camo::lab_to_srgb(lab.cview(), with_parallel(hook));
            append(b, lab.storage());
            append(b, L.storage());
            append(b, back.storage());
            return b;
        });
    }
    // the chunked conversion agrees with the per-pixel conversion
    const camo::Image<std::uint8_t> img = test_rgb(300, 200, 3, 1);
    const camo::Image<float> lab = camo::to_lab(img.cview(), with_parallel(thread_hook(3)));
    bool same = true;
    for (int y = 0; y < 200; ++y)
        for (int x = 0; x < 300; ++x) {
            float ref[3];
            camo::srgb8_to_lab(img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2), ref);
            same = same && std::memcmp(ref, lab.px(x, y), sizeof ref) == 0;
        }
    CHECK(same);
    CAMO_CHECK_ERROR(camo::to_lab(img.cview(), with_parallel(skipping_hook())), camo::Errc::internal);
    CAMO_CHECK_ERROR(camo::to_luminance(img.cview(), with_parallel(skipping_hook())), camo::Errc::internal);
}

TEST_CASE("parallel: k-means with many points and clusters") {
    const std::size_t n = 6000;
    const int dim = 48;
    const std::vector<float> x = blobs(n, dim, 150, 11);
    auto run = [&](const camo::ParallelFor& hook, int k) {
        camo::detail::KMeansOptions o;
        o.k = k;
        o.max_iterations = 12;
        o.seed = 5;
        return kmeans_bytes(camo::detail::kmeans(x.data(), n, dim, o, with_parallel(hook)));
    };
    check_same_bytes([&](const camo::ParallelFor& hook) { return run(hook, 300); });
    check_same_bytes([&](const camo::ParallelFor& hook) { return run(hook, 40); });
    // The serial bytes are those of the implementation before the hook existed (hashes taken
    // with that code): the per-cluster member lists sum every centroid in the former row order.
    CHECK(fnv1a(run(camo::ParallelFor(), 300)) == 0x86e692c0f36a0ebbull);
    CHECK(fnv1a(run(camo::ParallelFor(), 40)) == 0x56a4b14d1e77adc7ull);
    // the seeding alone goes through the hook too (its first steps are large enough)
    check_same_bytes([&](const camo::ParallelFor& hook) {
        camo::detail::KMeansOptions o;
        o.k = 200;
        o.max_iterations = 0;
        return kmeans_bytes(camo::detail::kmeans(x.data(), n, dim, o, with_parallel(hook)));
    });
    {
        HookCount count;
        camo::detail::KMeansOptions o;
        o.k = 200;
        o.max_iterations = 0;
        (void)camo::detail::kmeans(x.data(), n, dim, o, with_parallel(counting_hook(&count)));
        CHECK(count.calls >= 2);  // the first distances, then at least one seeding step
    }
    // duplicated rows: fewer distinct rows than clusters asked for
    std::vector<float> dup;
    for (int r = 0; r < 40; ++r) dup.insert(dup.end(), x.begin(), x.begin() + 60 * dim);
    check_same_bytes([&](const camo::ParallelFor& hook) {
        camo::detail::KMeansOptions o;
        o.k = 80;
        return kmeans_bytes(camo::detail::kmeans(dup.data(), dup.size() / std::size_t(dim), dim, o, with_parallel(hook)));
    });
    // progress is reported on the calling thread only
    {
        const std::thread::id me = std::this_thread::get_id();
        bool same_thread = true;
        int calls = 0;
        camo::detail::KMeansOptions o;
        o.k = 100;
        camo::Context c = with_parallel(thread_hook(2));
        c.progress = [&](const char*, double) {
            same_thread = same_thread && std::this_thread::get_id() == me;
            ++calls;
            return true;
        };
        (void)camo::detail::kmeans(x.data(), n, dim, o, c);
        CHECK(calls > 2);
        CHECK(same_thread);
    }
    camo::detail::KMeansOptions o;
    o.k = 50;
    CAMO_CHECK_ERROR(camo::detail::kmeans(x.data(), n, dim, o, with_parallel(skipping_hook())), camo::Errc::internal);
}

TEST_CASE("parallel: segmentation") {
    const int w = 300, h = 403;  // several 64-row bands, the last one short
    const camo::Image<float> L = test_L(w, h, 3);
    camo::Image<std::uint8_t> domain(w, h, 1, 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double dx = (x - 150) / 130.0, dy = (y - 190) / 170.0;
            domain.at(x, y) = dx * dx + dy * dy < 1.0 || (y > 300 && x < 40) ? 1 : 0;
        }
    const camo::Quantization given = camo::fit_quantization(L.cview(), {}, 6);
    for (double sigma : {0.0, 1.0, 2.5, 20.0})
        for (int masked = 0; masked < 2; ++masked)
            for (int use_given = 0; use_given < 2; ++use_given) {
                CAPTURE(sigma);
                CAPTURE(masked);
                CAPTURE(use_given);
                check_same_bytes([&](const camo::ParallelFor& hook) {
                    camo::SegmentOptions o;
                    o.smooth_sigma = sigma;
                    o.connectivity = masked ? camo::Connectivity::eight : camo::Connectivity::four;
                    const camo::Segmentation s =
                        camo::segment(L.cview(), masked ? domain.cview() : camo::ConstImageView<std::uint8_t>(), o,
                                      use_given ? &given : nullptr, with_parallel(hook));
                    return segmentation_bytes(s);
                });
            }
    // the banded smoothing gives the bits of the streamed one
    {
        std::vector<char> full(std::size_t(h), 1);
        for (int y = 0; y < h; ++y) full[std::size_t(y)] = y % 5 != 0;
        auto src = [&](int y, float* v, float* m) {
            for (int x = 0; x < w; ++x) {
                const bool in = full[std::size_t(y)] || x % 3 != 0;
                v[x] = in ? L.at(x, y) : 0.0f;
                m[x] = in ? 1.0f : 0.0f;
            }
        };
        std::vector<float> a(std::size_t(w) * std::size_t(h), -1.0f), b(a);
        camo::detail::smooth_rows(w, h, 1.7, full, src,
                                  [&](int y, const float* r) { std::copy(r, r + w, a.begin() + std::ptrdiff_t(y) * w); });
        CHECK(camo::detail::smooth_rows_parallel(thread_hook(3), w, h, 1.7, full, src, [&](int y, const float* r) {
                  std::copy(r, r + w, b.begin() + std::ptrdiff_t(y) * w);
              }).ok());
        CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
        CHECK(a[0] != -1.0f);
    }
    // a non-finite value: the same error with and without the hook (the first in raster order)
    camo::Image<float> bad = L;
    bad.at(20, 350) = std::numeric_limits<float>::quiet_NaN();
    bad.at(250, 100) = std::numeric_limits<float>::infinity();
    const camo::Status ref = status_of_call([&] { return camo::segment(bad.cview()); });
    CHECK(ref.code() == camo::Errc::invalid_argument);
    CHECK(ref.message().find("(250, 100)") != std::string::npos);
    for (const camo::ParallelFor& hook : {thread_hook(2), reverse_hook()}) {
        const camo::Status s =
            status_of_call([&] { return camo::segment(bad.cview(), {}, {}, nullptr, with_parallel(hook)); });
        CHECK(s.code() == ref.code());
        CHECK(s.message() == ref.message());
    }
    CAMO_CHECK_ERROR(camo::segment(L.cview(), {}, {}, nullptr, with_parallel(skipping_hook())), camo::Errc::internal);
}

TEST_CASE("parallel: MLS warp, source map and remap") {
    const camo::Image<std::uint8_t> img = test_rgb(300, 200, 3, 21);
    camo::Image<float> imgf(300, 200, 1);
    for (int y = 0; y < 200; ++y)
        for (int x = 0; x < 300; ++x) imgf.at(x, y) = static_cast<float>(img.at(x, y, 1)) * 0.25f;
    const std::vector<camo::Vec2> from = {{40, 30}, {260, 40}, {150, 100}, {60, 170}, {250, 160}, {150, 20}};
    const std::vector<camo::Vec2> to = {{45, 33}, {250, 45}, {160, 95}, {58, 160}, {255, 170}, {148, 28}};
    for (camo::MlsKind kind : {camo::MlsKind::rigid, camo::MlsKind::similarity, camo::MlsKind::affine})
        for (int step : {0, 5, 8, 16}) {
            CAPTURE(step);
            check_same_bytes([&](const camo::ParallelFor& hook) {
                camo::MlsOptions o;
                o.kind = kind;
                o.grid_step = step;
                const camo::Context c = with_parallel(hook);
                Bytes b;
                append(b, camo::mls_warp(img.cview(), from, to, o, c).value().storage());
                append(b, camo::mls_warp(imgf.cview(), from, to, o, c).value().storage());
                const camo::Image<float> map = camo::mls_source_map(300, 200, from, to, o, c);
                append(b, map.storage());
                append(b, camo::remap(img.cview(), map.cview(), camo::Border::zero, c).value().storage());
                return b;
            });
        }
    // remap with the map gives mls_warp (through hooks as well)
    camo::MlsOptions o;
    o.grid_step = 8;
    const camo::Image<float> map = camo::mls_source_map(300, 200, from, to, o, with_parallel(thread_hook(2)));
    CHECK(camo::remap(img.cview(), map.cview(), camo::Border::clamp, with_parallel(thread_hook(3))).value().storage() ==
          camo::mls_warp(img.cview(), from, to, o, with_parallel(thread_hook(2))).value().storage());
    // progress: on the calling thread, between batches; cancelling works through the hook
    {
        const camo::Image<std::uint8_t> tall = test_rgb(40, 700, 3, 4);
        const std::thread::id me = std::this_thread::get_id();
        bool same_thread = true;
        int calls = 0;
        const camo::MlsOptions p;
        camo::Context c = with_parallel(thread_hook(2));
        c.progress = [&](const char*, double) {
            same_thread = same_thread && std::this_thread::get_id() == me;
            ++calls;
            return true;
        };
        (void)camo::mls_warp(tall.cview(), from, to, p, c);
        CHECK(calls >= 3);  // batches of 256 rows: 0, 256, 512, then done
        CHECK(same_thread);
        c.progress = [&](const char*, double f) { return f < 0.3; };
        CAMO_CHECK_ERROR(camo::mls_warp(tall.cview(), from, to, p, c), camo::Errc::cancelled);
    }
    const camo::MlsOptions s;
    const camo::Context skip = with_parallel(skipping_hook());
    CAMO_CHECK_ERROR(camo::mls_warp(img.cview(), from, to, s, skip), camo::Errc::internal);
    CAMO_CHECK_ERROR(camo::mls_source_map(300, 200, from, to, s, skip), camo::Errc::internal);
    CAMO_CHECK_ERROR(camo::remap(img.cview(), map.cview(), camo::Border::clamp, skip), camo::Errc::internal);
}

TEST_CASE("parallel: quality scores") {
    const int w = 220, h = 180;
    const camo::Image<std::uint8_t> res = test_rgb(w, h, 3, 31);
    camo::Image<std::uint8_t> mask(w, h, 1, 0);
    camo::Image<float> orig(w, h, 1, 0.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double dx = (x - 110) / 60.0, dy = (y - 85) / 45.0;
            mask.at(x, y) = dx * dx + dy * dy < 1.0 ? 1 : 0;
            orig.at(x, y) = static_cast<float>(40 + 20 * std::sin(x * 0.1) + 0.05 * y);
        }
    for (int window : {3, 7})
        for (double sigma : {0.0, 2.5}) {
            check_same_bytes([&](const camo::ParallelFor& hook) {
                camo::QualityOptions o;
                o.window = window;
                o.sigma = sigma;
                const camo::QualityScores q =
                    camo::score_figure(res.cview(), mask.cview(), orig.cview(), o, with_parallel(hook));
                Bytes b;
                for (double v : {q.immersion, q.outline, q.recognisability, q.texture_distance, q.texture_reference,
                                 q.outline_contrast, q.ring_contrast, q.ring_radius, q.reference_distance})
                    append_value(b, v);
                for (std::size_t v : {q.figure_pixels, q.ring_pixels, q.figure_samples, q.ring_samples}) append_value(b, v);
                return b;
            });
        }
    // the chunked distance transform and smoothing agree with the serial ones
    std::vector<std::uint8_t> site(std::size_t(w) * std::size_t(h), 0);
    std::vector<double> v(site.size());
    for (std::size_t i = 0; i < site.size(); ++i) {
        site[i] = (i * 2654435761u) % 97 == 0;
        v[i] = double((i * 40503u) % 1000) * 0.01;
    }
    std::vector<double> d2;
    CHECK(camo::detail::distance_transform_sq(d2, site, w, h, thread_hook(3)).ok());
    CHECK(d2 == camo::detail::distance_transform_sq(site, w, h));
    std::vector<double> g;
    CHECK(camo::detail::masked_gaussian(g, v, site, w, h, 1.5, thread_hook(2)).ok());
    CHECK(g == camo::detail::masked_gaussian(v, site, w, h, 1.5));
    CAMO_CHECK_ERROR(camo::score_figure(res.cview(), mask.cview(), orig.cview(), {}, with_parallel(skipping_hook())),
                     camo::Errc::internal);
}

TEST_CASE("parallel: the whole pipeline gives the golden bytes through the hook") {
    // issue #7: the same image with and without the parallel hook (threads where the platform
    // has them), and the hook is really used
    HookCount count;
    for (int variant = 0; variant < 3; ++variant) {
        camo::Options o = camo_test::golden_options();
        o.context.parallel = variant == 0 ? thread_hook(2) : variant == 1 ? strided_hook(3) : counting_hook(&count);
        const camo::Expected<camo::Result> r = camo::try_camouflage(camo_test::sample_scene(), o);
        REQUIRE(r.ok());
        INFO("variant " << variant);
        CHECK(fnv1a(r.value().image.storage()) == camo_test::golden_sample_hash);
    }
    CHECK(count.calls > 5);
    CHECK(count.largest > 1);
}

}  // namespace unit_parallel
