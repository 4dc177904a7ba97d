// Turns fuzz bytes into a small camouflage scene and options, runs camo::try_camouflage and
// checks what must hold for any input. Shared by fuzz_pipeline.cpp (libFuzzer) and the
// deterministic smoke run in tests/test_validation.cpp, so a reproducer means the same scene in
// both. Changing the decoding changes what the saved inputs in tests/fuzz/regressions/ mean: add
// new reads at the end of decode() only (0 bytes = the previous behaviour), and keep a
// hand-written test of every crash in test_validation.cpp (or in its stage's test file) as well.
//
// Shape of a scene: background 8..64 px each side, 1..4 channels (2 is invalid: a quick error),
// 1 or 2 figures of 2..40 px, 1..4 channels, with masks from their alpha or explicit (ellipse,
// box, blobs, all-opaque, all-transparent, one pixel, checkerboard, ring; sometimes of the wrong
// size or depth), placements mostly inside the background and sometimes NaN, infinite or far
// out, and options (levels, k, lambda, distractor share, difficulty, patch size, clusters,
// database rows, seams, smoothing, outline blend, background warp, distractor selection, stage
// images, a cancelling progress callback, tiny limits)
// mostly valid and sometimes not. Zero bytes decode to ordinary values, so an empty input is a
// valid 32x32 scene. Sizes are capped so that one run takes milliseconds: patch sizes 7 and 9 are
// rare and larger ones never tried (build_patch_database diagonalises a (4 P^2)^2 covariance
// matrix: 40 ms at P = 7, 180 ms at P = 9, 2 minutes at P = 31; see the fuzz report, issue #8).
#ifndef CAMO_TESTS_FUZZ_SCENE_HPP
#define CAMO_TESTS_FUZZ_SCENE_HPP

#include <camo/camo.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace camo_fuzz {

/// Reads the fuzz input front to back; past its end every read gives 0.
class Bytes {
public:
    Bytes(const std::uint8_t* data, std::size_t size) : d_(data), n_(size) {}
    std::uint8_t u8() { return pos_ < n_ ? d_[pos_++] : std::uint8_t(0); }
    unsigned u16() {
        const unsigned a = u8();
        return a | (unsigned(u8()) << 8);
    }
    /// Integer in [lo, hi]; 0 bytes give lo.
    int range(int lo, int hi) { return lo + static_cast<int>(u16() % static_cast<unsigned>(hi - lo + 1)); }
    /// Uniform-ish in [0, 1]; 0 bytes give 0.
    double unit() { return u16() / 65535.0; }
    /// In [-1, 1]; 0 bytes give 0.
    double signed_unit() { return static_cast<double>(static_cast<std::int16_t>(u16())) / 32768.0; }
    /// True with probability k/256; 0 bytes give false.
    bool rare(int k) { return u8() >= 256 - k; }
    bool bit() { return (u8() & 1u) != 0; }
    std::size_t left() const { return pos_ < n_ ? n_ - pos_ : 0; }
    const std::uint8_t* here() const { return d_ + (pos_ < n_ ? pos_ : n_); }
    void skip(std::size_t k) { pos_ = k < left() ? pos_ + k : n_; }

private:
    const std::uint8_t* d_;
    std::size_t n_;
    std::size_t pos_ = 0;
};

/// Values that break naive code: NaN, infinities, huge, tiny, negative, denormal, -0.
inline double special_double(Bytes& b) {
    static const double v[] = {std::numeric_limits<double>::quiet_NaN(),
                               std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity(),
                               -1.0,
                               0.0,
                               -0.0,
                               1e300,
                               -1e300,
                               1e-300,
                               4.9e-324,
                               1e15,
                               2147483648.0,
                               -2147483649.0,
                               1.0000001,
                               65.0,
                               3600.5};
    return v[b.u8() % (sizeof v / sizeof v[0])];
}
inline int special_int(Bytes& b) {
    static const int v[] = {0, -1, 1, 2, 63, 64, 65, 1000, 1 << 20, std::numeric_limits<int>::min(),
                            std::numeric_limits<int>::max()};
    return v[b.u8() % (sizeof v / sizeof v[0])];
}

inline std::uint8_t clamp_u8(double v) {
    return static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
}

/// Fills an image with one of a few textures (blocks, gradient + noise, raw input bytes, flat).
inline void fill_pixels(Bytes& b, camo::Image<std::uint8_t>& img) {
    const int W = img.width(), H = img.height(), C = img.channels();
    const int pattern = b.u8() % 4;
    camo::detail::Rng rng(b.u16());
    if (pattern == 0) {  // blocks of random colours
        const int cell = 1 + b.u8() % 12;
        const int cw = (W + cell - 1) / cell, ch = (H + cell - 1) / cell;
        std::vector<std::uint8_t> colours(static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch) * 4);
        for (std::uint8_t& c : colours) c = static_cast<std::uint8_t>(rng.below(256));
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                for (int c = 0; c < C; ++c)
                    img.at(x, y, c) = colours[(static_cast<std::size_t>(y / cell) * static_cast<std::size_t>(cw) +
                                               static_cast<std::size_t>(x / cell)) * 4 + static_cast<std::size_t>(c)];
    } else if (pattern == 1) {  // gradient + noise
        const double gx = b.signed_unit() * 8, gy = b.signed_unit() * 8, noise = b.u8() % 64;
        const double base = b.u8();
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                for (int c = 0; c < C; ++c)
                    img.at(x, y, c) = clamp_u8(base + gx * x + gy * y + 17.0 * c + noise * (rng.uniform() - 0.5));
    } else if (pattern == 2) {  // the input's own bytes, cyclically
        const std::size_t n = b.left() < 256 ? b.left() : 256;
        const std::uint8_t* p = b.here();
        std::size_t k = 0;
        for (std::uint8_t& v : img.storage()) v = n ? p[k++ % n] : std::uint8_t(0);
        b.skip(n);
    } else {
        img.fill(b.u8());
    }
}

/// A mask of one of several shapes.
inline camo::Mask make_mask(Bytes& b, int w, int h) {
    camo::Mask m(w, h, 1, 0);
    const int shape = b.u8() % 8;
    camo::detail::Rng rng(b.u16());
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double dx = (x + 0.5 - w * 0.5) / (w * 0.5), dy = (y + 0.5 - h * 0.5) / (h * 0.5);
            const double r2 = dx * dx + dy * dy;
            bool in = false;
            switch (shape) {
                case 0: in = r2 <= 1.0; break;                                       // ellipse
                case 1: in = x > 0 && y > 0 && x < w - 1 && y < h - 1; break;        // box
                case 2: in = rng.below(4) != 0 && r2 <= 1.2; break;                  // noisy blob
                case 3: in = true; break;                                            // all opaque
                case 4: in = false; break;                                           // all transparent
                case 5: in = x == w / 2 && y == h / 2; break;                        // one pixel
                case 6: in = ((x + y) & 1) != 0; break;                              // checkerboard
                default: in = r2 <= 1.0 && r2 >= 0.3; break;                         // ring
            }
            m.at(x, y) = in ? static_cast<std::uint8_t>(1 + rng.below(255)) : 0;
        }
    return m;
}

struct Case {
    camo::Scene scene;
    camo::Options options;
    int cancel_after = -1;  ///< >= 0: the progress callback says stop at that call
};

inline camo::Placement make_placement(Bytes& b, int W, int H) {
    camo::Placement at;
    at.x = W * (0.5 + 0.4 * b.signed_unit());
    at.y = H * (0.5 + 0.4 * b.signed_unit());
    at.scale = 1.0 + 0.6 * b.signed_unit();
    at.angle_deg = 180.0 * b.signed_unit();
    if (b.rare(12)) at.x = special_double(b);
    if (b.rare(12)) at.y = special_double(b);
    if (b.rare(12)) at.scale = special_double(b);
    if (b.rare(12)) at.angle_deg = special_double(b);
    return at;
}

inline Case decode(const std::uint8_t* data, std::size_t size) {
    Bytes b(data, size);
    Case k;
    camo::Options& o = k.options;
    // options first (so that short inputs still vary them)
    o.levels = b.rare(10) ? special_int(b) : 5 + b.range(-3, 3);
    o.k = b.rare(10) ? special_int(b) : 6 + b.range(-5, 6);
    if (b.bit()) o.lambda = b.rare(16) ? special_double(b) : b.unit();
    if (b.bit()) o.distractor_ratio = b.rare(16) ? special_double(b) : b.unit();
    o.difficulty = static_cast<camo::Difficulty>(b.rare(6) ? 3 : b.u8() % 3);
    o.seed = b.u16();
    const unsigned flags = b.u8();
    o.local_area = !(flags & 1u);
    o.stretch = !(flags & 2u);
    o.local_labels = !(flags & 4u);
    o.stage_images = (flags & 8u) != 0;
    o.synthesis.seams = !(flags & 16u);
    o.segmentation.connectivity = (flags & 32u) ? camo::Connectivity::eight : camo::Connectivity::four;
    if (flags & 64u) o.synthesis.search = camo::SearchMode::exact;
    // patch sizes 3 and 5 mostly, 7 and 9 rarely (their PCA costs 40 and 180 ms), and invalid ones
    static const int patches[] = {5, 3, 5, 3};
    static const int rare_patches[] = {7, 9, 0, 1, 2, 4, 8, -3, 33, 1 << 30};
    o.synthesis.patch_size = b.rare(16) ? rare_patches[b.u8() % 10] : patches[b.u8() % 4];
    o.synthesis.clusters = b.rare(6) ? special_int(b) % 1000 : 1 + b.u8() % 32;
    o.synthesis.max_database_rows = b.rare(6) ? std::size_t(b.u8() % 20) : std::size_t(64 + b.range(0, 448));
    o.synthesis.seam_sweeps = b.rare(6) ? -1 : b.u8() % 3;
    o.synthesis.boundary_stride = 1 + b.u8() % 3;
    o.synthesis.interior_stride = 1 + b.u8() % 6;
    if (b.rare(8)) o.synthesis.alpha_known = special_double(b);
    if (b.rare(8)) o.synthesis.coherence = special_double(b);
    if (b.rare(8)) o.synthesis.covered_bonus = special_double(b);
    if (b.rare(8)) o.synthesis.map_weight = special_double(b);
    if (b.rare(8)) o.synthesis.pca_energy = special_double(b);
    static const double sigmas[] = {1.0, 0.0, 2.0, 0.5};
    o.segmentation.smooth_sigma = b.rare(8) ? special_double(b) : sigmas[b.u8() % 4];
    o.figure_segmentation.smooth_sigma = b.rare(8) ? special_double(b) : 2.0 - sigmas[b.u8() % 4];
    o.segmentation.min_segment_pixels = b.rare(8) ? special_int(b) : 16 - b.range(0, 16);
    o.figure_segmentation.min_segment_pixels = b.rare(8) ? special_int(b) : 24 - b.range(0, 24);
    if (b.rare(8)) o.segmentation.min_segment_fraction = special_double(b);
    if (b.rare(6)) o.context.limits.max_pixels = std::size_t(b.u16());
    if (b.rare(12)) k.cancel_after = b.u8() % 64;

    // background
    const int W = 8 + (b.u8() + 24) % 57, H = 8 + (b.u8() + 24) % 57;
    static const int bg_channels[] = {3, 3, 1, 4, 3, 1, 4, 2};
    camo::Image<std::uint8_t> bg(W, H, bg_channels[b.u8() % 8]);
    fill_pixels(b, bg);
    k.scene.background = std::move(bg);

    // figures
    const int n = b.rare(8) ? (b.bit() ? 0 : 3) : 1 + b.u8() % 2;
    for (int i = 0; i < n; ++i) {
        // mostly at most about 60% of the background's side (so that many placements fit)
        const bool any_size = b.rare(32);
        const int mw = any_size ? 39 : std::max(1, std::min(39, W * 3 / 5 - 1));
        const int mh = any_size ? 39 : std::max(1, std::min(39, H * 3 / 5 - 1));
        const int w = 2 + (b.u8() + 10) % mw, h = 2 + (b.u8() + 10) % mh;
        static const int fig_channels[] = {4, 2, 3, 1};
        const int c = fig_channels[b.u8() % 4];
        camo::FigureSpec f;
        f.image = camo::Image<std::uint8_t>(w, h, c);
        fill_pixels(b, f.image);
        const bool alpha = c == 2 || c == 4;
        const unsigned mode = b.u8();
        if (alpha && (mode & 3u) != 3u) {
            const camo::Mask m = make_mask(b, w, h);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x)
                    f.image.at(x, y, c - 1) = m.at(x, y) ? std::uint8_t(128 + m.at(x, y) / 2) : std::uint8_t((x * 37 + y) % 128);
        } else if (!alpha && (mode & 0x70u) == 0x70u) {
            // no mask on an image without alpha: an error
        } else {
            const bool wrong = b.rare(10);
            f.mask = make_mask(b, wrong ? w + 1 : w, h);
            if (wrong && b.bit()) f.mask = camo::Image<std::uint8_t>(w, h, 3, 255);
        }
        if (b.rare(24)) {
            const bool wrong = b.rare(16);
            f.critical = make_mask(b, w, wrong ? h + 2 : h);
        }
        f.at = make_placement(b, W, H);
        if (b.rare(24)) {
            f.has_difficulty = true;
            f.difficulty = static_cast<camo::Difficulty>(b.u8() % 4);
        }
        if (b.rare(24)) f.lambda = b.rare(64) ? special_double(b) : b.unit();
        f.name = b.rare(8) ? std::string() : "fig" + std::to_string(i + 1);
        k.scene.figures.push_back(std::move(f));
    }
    // Added later: new fields are read here, at the end, so that saved inputs keep their meaning
    // (their bytes run out before this, and 0 bytes give what the options were before).
    // Outline blend, background warp, quality scores, distractor selection:
    static const int blends[] = {6, 0, 2, 12};  // 6: the default
    o.outline_blend = b.rare(8) ? special_int(b) : blends[b.u8() % 4];
    o.warp_background = (b.u8() & 7u) == 7u;
    o.quality_scores = !b.rare(64);
    if (b.rare(8)) o.synthesis.distance_penalty = special_double(b);
    if (b.rare(8)) o.distractors.min_overlap_pixels = special_int(b);
    if (b.rare(8)) o.distractors.max_segment_fraction_of_figure = special_double(b);
    o.distractors.skip_segments_touching_critical = b.rare(64);
    if (b.rare(8)) o.synthesis.foreign_penalty = special_double(b);
    if (b.rare(4)) o.poisson_solver = b.rare(16) ? static_cast<camo::PoissonSolver>(b.u8()) : camo::PoissonSolver::multigrid;
    o.layout_texture_scores = b.rare(4);
    o.scale_synthesis = !b.rare(4);
    if (b.rare(8)) o.synthesis.structure_scale = b.rare(8) ? special_int(b) : 1 + b.u8() % 4;
    if (b.rare(8)) o.synthesis.map_sigma = b.rare(8) ? special_double(b) : double(b.u8() % 12);
    if (b.rare(8)) o.synthesis.smooth_penalty = special_double(b);
    if (b.rare(8)) o.synthesis.smooth_below = b.rare(8) ? special_double(b) : double(b.u8() % 5) / 4.0;
    return k;
}

/// Known open bugs (issue #8) that would stop every fuzz run at the same place: a case that
/// would trigger one is skipped (run() returns "" without running it) unless `all` is set
/// (fuzz_pipeline: environment CAMO_FUZZ_ALL=1). Delete an entry when its bug is fixed.
inline const char* known_open(const Case&) {
    // none open now (fixed: a scale below ~1e-154, regressions/pipeline/tiny-scale-ub)
    return nullptr;
}

/// Known open bugs found by a run's Status (see known_open): skipped like those unless `all`.
inline const char* known_open_status(const camo::Status&) {
    // none open now (fixed: the PCA of a rank-deficient covariance, regressions/pipeline/
    // pca-qr-no-convergence)
    return nullptr;
}

/// validate()'s verdict. It never throws (an exception escaping it aborts the fuzzer: a bug).
inline camo::Status validate_status(const camo::Scene& scene, const camo::Options& opt) {
    return camo::validate(scene, opt);
}

/// Runs one case; returns "" if everything that must hold held, else what broke. Errors are
/// fine (any code but internal, with a message); a crash, UB or hang is what the caller catches.
/// `status` (optional) receives the run's Status, `validated` whether validate() passed.
inline std::string run(const std::uint8_t* data, std::size_t size, camo::Status* status = nullptr,
                       bool* validated = nullptr, bool all = false) {
    Case k = decode(data, size);
    if (!all && known_open(k)) return std::string();
    int calls = 0;
    bool bad_fraction = false;
    if (k.cancel_after >= 0) {
        const int stop = k.cancel_after;
        k.options.context.progress = [&calls, &bad_fraction, stop](const char*, double f) {
            if (!(f >= 0.0 && f <= 1.0)) bad_fraction = true;
            return calls++ < stop;
        };
    }
    const camo::Expected<camo::Result> r = camo::try_camouflage(k.scene, k.options);
    const camo::Status v = validate_status(k.scene, k.options);
    if (status) *status = r.status();
    if (validated) *validated = v.ok();
    if (bad_fraction) return "progress fraction outside [0, 1]";
    if (!r.ok()) {
        const camo::Status& s = r.status();
        if (!all && known_open_status(s)) return std::string();
        if (s.code() == camo::Errc::ok) return "error Expected with an ok code";
        if (s.code() == camo::Errc::internal) return "internal error: " + s.message();
        if (s.message().empty()) return std::string("empty message for ") + camo::errc_name(s.code());
        if (s.code() == camo::Errc::cancelled && k.cancel_after < 0) return "cancelled without a callback";
        // validate() must agree with camouflage() on what it checks: if it fails, camouflage
        // fails with the same code (if it passes, the error came from a later stage).
        if (!v.ok() && v.code() != s.code())
            return std::string("validate says ") + camo::errc_name(v.code()) + " but camouflage says " +
                   camo::errc_name(s.code());
        return std::string();
    }
    if (k.cancel_after >= 0 && calls > k.cancel_after) return "the callback cancelled but a result came back";
    const camo::Result& res = r.value();
    const camo::Image<std::uint8_t>& bg = k.scene.background;
    const int W = bg.width(), H = bg.height();
    if (!v.ok()) return "camouflage succeeded on a scene validate() rejects";
    if (res.image.width() != W || res.image.height() != H || res.image.channels() != 3) return "result image size";
    if (res.answer_key.width() != W || res.answer_key.height() != H || res.answer_key.channels() != 1)
        return "answer key size";
    if (res.provenance.width() != W || res.provenance.height() != H) return "provenance size";
    if (res.figures.size() != k.scene.figures.size() || res.report.figures.size() != k.scene.figures.size())
        return "figure count";
    // without the outline blend, the background warp, a clue shading (the findability loop
    // changes L* where it raises or lowers a figure's layout) and the seam blend (figures where
    // the background cannot hide them, or that score better with it: FigureReport::seam_blended)
    // and the band match (FigureReport::band_matched), figure pixels are background bytes
    bool exact = k.options.outline_blend == 0 && !k.options.warp_background;
    for (const camo::FigureReport& f : res.report.figures) {
        if (f.clue_after != f.clue_before || f.seam_blended || f.band_matched) exact = false;
        if (f.hideability < k.options.seam_blend_below && !f.seam_blended) return "smooth place not seam-blended";
    }
    std::vector<std::size_t> count(k.scene.figures.size() + 1, 0);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::uint8_t id = res.answer_key.at(x, y);
            if (id > k.scene.figures.size()) return "answer key value out of range";
            ++count[id];
            const std::int32_t p = res.provenance.at(x, y);
            if (id == 0 && p != -1) return "provenance outside the figures";
            if (id != 0 && (p < 0 || p >= W * H)) return "provenance of a figure pixel out of range";
            if (id != 0 && exact) {  // every figure pixel is a copied background pixel
                const int sx = p % W, sy = p / W;
                for (int c = 0; c < 3; ++c)
                    if (res.image.at(x, y, c) != bg.at(sx, sy, bg.channels() >= 3 ? c : 0))
                        return "figure pixel differs from its provenance";
            }
        }
    for (std::size_t i = 1; i < count.size(); ++i) {
        if (count[i] == 0) return "a figure has no pixel in the answer key";
        const camo::Rect bb = res.figures[i - 1].bbox;
        if (bb.empty() || bb.x < 0 || bb.y < 0 || bb.right() > W || bb.bottom() > H) return "figure box outside";
    }
    if (res.report.to_json().empty()) return "empty report";
    const camo::Image<std::uint8_t> overlay = camo::answer_overlay(res);
    if (overlay.width() != W || overlay.height() != H) return "overlay size";
    return std::string();
}

}  // namespace camo_fuzz

#endif  // CAMO_TESTS_FUZZ_SCENE_HPP
