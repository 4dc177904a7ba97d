// The browser demo's WebAssembly side: camo::camouflage() behind a plain C interface, so the
// JavaScript (worker.js) needs nothing but malloc'd buffers and a few calls. Not part of the
// library. Built by tools/test_web.sh:
//
//   em++ -std=c++17 -O2 -msimd128 -fno-exceptions -fno-rtti -Iinclude examples/web/camo_web.cpp \
//        -sMODULARIZE=1 -sEXPORT_NAME=createCamo -sALLOW_MEMORY_GROWTH=1 ... -o camo_web.js
//
// Built without exceptions, camo reports every error as a Status (camo::try_camouflage; the
// other entry points return theirs in the Expected when exceptions are off), so a
// bad argument comes back as a message instead of aborting the module.
//
// Interface (all pixel buffers are interleaved 8-bit, rows packed):
//   camo_web_alloc(n) / camo_web_free(p)            buffers for the inputs
//   camo_web_run(bg, bw, bh, bc, fig, fw, fh, fc, x, y, angle, scale, difficulty, seed) -> 0 or
//       the camo::Errc code; progress goes to Module.onCamoProgress(stage, fraction) when set
//       (return false from it to cancel)
//   camo_web_width() / camo_web_height()            the result's size (the background's)
//   camo_web_image() / camo_web_overlay()           RGBA result and answer overlay
//   camo_web_key()                                  the answer key (1 byte per pixel, 0 = background)
//   camo_web_hash()                                 FNV-1a 64 of the RGB result bytes (hex)
//   camo_web_report() / camo_web_error()            the report (JSON) / the last error message
//   camo_web_release()                              frees the result
//   camo_web_warmup(w, h)                           one throw-away run on a small procedural scene
// Several figures (the npm package, examples/npm/): a scene is built, then run:
//   camo_web_scene(bg, bw, bh, bc) -> 0              starts a scene (the pixels are copied)
//   camo_web_scene_figure(fig, fw, fh, fc, x, y, angle, scale) -> the figure's id (1, 2, ...) or < 0
//   camo_web_scene_run(difficulty, seed) -> 0 or the camo::Errc code, as camo_web_run
// The game (the demo's Play mode): the figure hidden `count` times where the placement search
// finds it hides best, in a Session kept for the hints:
//   camo_web_play(bg, bw, bh, bc, fig, fw, fh, fc, count, scale, seed) -> 0 or the Errc code:
//       places the copies (clear of each other) and prepares the Session
//   camo_web_play_run(difficulty) -> 0 or the Errc code: runs the Session at that difficulty
//       (a hint: only the luminance, distractors and synthesis run again); the result as above
//   camo_web_play_figures() / camo_web_play_at(i, xy) -> the copies placed, figure i's centre
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <emscripten/em_js.h>
#include <emscripten/emscripten.h>

// Forwards the library's progress callback to JavaScript: Module.onCamoProgress(stage, fraction).
// Returns 0 to cancel.
EM_JS(int, camo_web_progress_js, (const char* stage, double fraction), {
    if (typeof Module["onCamoProgress"] !== "function") return 1;
    return Module["onCamoProgress"](UTF8ToString(stage), fraction) === false ? 0 : 1;
});

namespace {

struct State {
    int width = 0, height = 0;
    std::vector<std::uint8_t> image, overlay, key;  // RGBA, RGBA, 1 channel
    std::string report, error, hash;
    camo::Scene pending;  // camo_web_scene(): the scene camo_web_scene_run() runs
    bool has_pending = false;
};

/// The Play mode's scene and Session (kept across runs: a hint re-runs it).
struct Play {
    camo::Scene scene;
    std::unique_ptr<camo::Session> session;
};
Play& play() {
    static Play p;
    return p;
}
State& state() {
    static State s;
    return s;
}

std::vector<std::uint8_t> to_rgba(const camo::Image<std::uint8_t>& img) {
    std::vector<std::uint8_t> out(img.pixel_count() * 4, 255);
    const std::vector<std::uint8_t>& in = img.storage();
    const int c = img.channels();
    for (std::size_t i = 0; i < img.pixel_count(); ++i)
        for (int k = 0; k < 3; ++k) out[4 * i + std::size_t(k)] = in[std::size_t(c) * i + std::size_t(c >= 3 ? k : 0)];
    return out;
}

std::string fnv1a64_hex(const std::vector<std::uint8_t>& bytes) {
    std::uint64_t h = 1469598103934665603ull;
    for (std::uint8_t b : bytes) {
        h ^= b;
        h *= 1099511628211ull;
    }
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
}

int fail(State& s, camo::Errc code, const std::string& message) {
    s.error = message;
    const int c = static_cast<int>(code);
    return c != 0 ? c : -1;
}

// A small procedural scene (textured hills under a sky, an elliptic figure with darker eyes)
// for camo_web_warmup().
void synthetic_scene(int bw, int bh, int fw, int fh, camo::Image<std::uint8_t>& bg, camo::Image<std::uint8_t>& fig) {
    camo::detail::Rng rng(7);
    bg = camo::Image<std::uint8_t>(bw, bh, 3, 0);
    for (int y = 0; y < bh; ++y)
        for (int x = 0; x < bw; ++x) {
            const int ridge = bh / 3 + ((x * 7) % 23) - ((x / 9) % 5) * 3;
            const int base = y < ridge ? 200 - y / 2 : 70 + ((x / 6 + y / 5) % 4) * 22;
            const int v = base + static_cast<int>(rng.below(24));
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = static_cast<std::uint8_t>(std::min(255, v + c * 6));
        }
    fig = camo::Image<std::uint8_t>(fw, fh, 4, 0);
    for (int y = 0; y < fh; ++y)
        for (int x = 0; x < fw; ++x) {
            const double u = (x + 0.5) / fw * 2 - 1, v = (y + 0.5) / fh * 2 - 1;
            if (u * u + v * v > 1) continue;
            const bool eye = ((u - 0.4) * (u - 0.4) + (v + 0.2) * (v + 0.2) < 0.04) ||
                             ((u + 0.4) * (u + 0.4) + (v + 0.2) * (v + 0.2) < 0.04);
            const int l = eye ? 30 : (v > 0.3 ? 120 : 190);
            for (int c = 0; c < 3; ++c) fig.at(x, y, c) = static_cast<std::uint8_t>(l);
            fig.at(x, y, 3) = 255;
        }
}

/// Fills the state from a result (RGBA copies, the key, the report and the hash).
void take_result(State& s, const camo::Result& res) {
    s.width = res.image.width();
    s.height = res.image.height();
    s.image = to_rgba(res.image);
    s.overlay = to_rgba(camo::answer_overlay(res));
    s.key = res.answer_key.storage();
    s.report = res.report.to_json();
    s.hash = fnv1a64_hex(res.image.storage());
}

camo::Options web_options(int difficulty, std::uint64_t seed) {
    camo::Options opt;
    opt.difficulty = difficulty == 0 ? camo::Difficulty::easy
                     : difficulty == 1 ? camo::Difficulty::medium
                                       : camo::Difficulty::hard;
    opt.seed = seed;
    // The module's memory can grow to 4 GB (-sMAXIMUM_MEMORY): refuse scenes estimated above 3 GB
    // up front instead of running out of memory half-way.
    opt.context.limits.max_memory_bytes = std::size_t(3) << 30;
    opt.context.progress = [](const char* stage, double fraction) { return camo_web_progress_js(stage, fraction) != 0; };
    return opt;
}

}  // namespace

extern "C" {

/// Runs the pipeline once on a small procedural scene and throws the result away. The browser
/// compiles WebAssembly in tiers (a fast baseline first, optimised code for functions once they
/// are hot), so the first real run would be several times slower than the next ones; the worker
/// calls this while the person is still placing the figure. Returns 0 on success.
EMSCRIPTEN_KEEPALIVE int camo_web_warmup(int bw, int bh) {
    if (bw < 32 || bh < 32 || bw > 1024 || bh > 1024) return -1;
    camo::Image<std::uint8_t> bg, fig;
    synthetic_scene(bw, bh, bw * 3 / 10, bh * 3 / 10, bg, fig);
    camo::Scene scene(bg.cview());
    camo::Placement at;
    at.x = bw * 0.45;
    at.y = bh * 0.6;
    scene.add_figure(fig.cview(), at);
    camo::Options opt;
    opt.context.limits.max_memory_bytes = std::size_t(3) << 30;  // as in camo_web_run()
    const camo::Expected<camo::Result> r = camo::try_camouflage(scene, opt);
    return r.ok() ? 0 : static_cast<int>(r.status().code());
}

EMSCRIPTEN_KEEPALIVE void* camo_web_alloc(int bytes) { return bytes > 0 ? std::malloc(std::size_t(bytes)) : nullptr; }
EMSCRIPTEN_KEEPALIVE void camo_web_free(void* p) { std::free(p); }

EMSCRIPTEN_KEEPALIVE void camo_web_release() {
    State& s = state();
    s = State();
}

EMSCRIPTEN_KEEPALIVE int camo_web_scene(const std::uint8_t* bg, int bw, int bh, int bc) {
    camo_web_release();
    State& s = state();
    if (!bg) return fail(s, camo::Errc::invalid_argument, "no background pixels");
    if (bw <= 0 || bh <= 0 || bc < 1 || bc > 4)
        return fail(s, camo::Errc::invalid_argument,
                    "background of " + std::to_string(bw) + "x" + std::to_string(bh) + "x" + std::to_string(bc) +
                        " is not allowed: width and height must be at least 1, channels 1 to 4");
    s.pending = camo::Scene(camo::ConstImageView<std::uint8_t>(bg, bw, bh, bc));
    s.has_pending = true;
    return 0;
}

EMSCRIPTEN_KEEPALIVE int camo_web_scene_figure(const std::uint8_t* fig, int fw, int fh, int fc, double x, double y,
                                               double angle_deg, double scale) {
    State& s = state();
    if (!s.has_pending) return -fail(s, camo::Errc::invalid_argument, "no scene: call camo_web_scene first");
    if (!fig) return -fail(s, camo::Errc::invalid_argument, "no figure pixels");
    if (fw <= 0 || fh <= 0 || fc < 1 || fc > 4)
        return -fail(s, camo::Errc::invalid_argument,
                     "figure of " + std::to_string(fw) + "x" + std::to_string(fh) + "x" + std::to_string(fc) +
                         " is not allowed: width and height must be at least 1, channels 1 to 4");
    camo::Placement at;
    at.x = x;
    at.y = y;
    at.angle_deg = angle_deg;
    at.scale = scale;
    s.pending.add_figure(camo::ConstImageView<std::uint8_t>(fig, fw, fh, fc), at);
    return static_cast<int>(s.pending.figures.size());
}

EMSCRIPTEN_KEEPALIVE int camo_web_scene_run(int difficulty, double seed) {
    State& s = state();
    if (!s.has_pending) return fail(s, camo::Errc::invalid_argument, "no scene: call camo_web_scene first");
    if (difficulty < 0 || difficulty > 2)
        return fail(s, camo::Errc::invalid_argument,
                    "difficulty = " + std::to_string(difficulty) + " is not allowed: must be 0 (easy), 1 (medium) or 2 (hard)");
    if (!(seed >= 0 && seed <= 9007199254740992.0) || seed != static_cast<double>(static_cast<std::uint64_t>(seed)))
        return fail(s, camo::Errc::invalid_argument, "seed is not allowed: must be an integer in [0, 2^53]");
    const camo::Options opt = web_options(difficulty, static_cast<std::uint64_t>(seed));
    const camo::Scene scene = std::move(s.pending);
    s.pending = camo::Scene();
    s.has_pending = false;
    camo::Expected<camo::Result> r = camo::try_camouflage(scene, opt);
    if (!r.ok()) return fail(s, r.status().code(), r.status().message());
    take_result(s, r.value());
    return 0;
}

EMSCRIPTEN_KEEPALIVE int camo_web_play(const std::uint8_t* bg, int bw, int bh, int bc, const std::uint8_t* fig, int fw,
                                       int fh, int fc, int count, double scale, double seed) {
    camo_web_release();
    State& s = state();
    Play& p = play();
    p = Play();
    if (!bg || !fig) return fail(s, camo::Errc::invalid_argument, "no background or figure pixels");
    if (bw <= 0 || bh <= 0 || fw <= 0 || fh <= 0 || bc < 1 || bc > 4 || fc < 1 || fc > 4)
        return fail(s, camo::Errc::invalid_argument, "bad image size");
    if (count < 1 || count > 8)
        return fail(s, camo::Errc::invalid_argument,
                    "count = " + std::to_string(count) + " is not allowed: must be 1 to 8 copies of the figure");
    if (!(scale > 0) || !std::isfinite(scale))
        return fail(s, camo::Errc::invalid_argument, "scale is not allowed: must be a finite number > 0");
    if (!(seed >= 0 && seed <= 9007199254740992.0) || seed != static_cast<double>(static_cast<std::uint64_t>(seed)))
        return fail(s, camo::Errc::invalid_argument, "seed is not allowed: must be an integer in [0, 2^53]");
    const camo::ConstImageView<std::uint8_t> bgv(bg, bw, bh, bc), figv(fig, fw, fh, fc);
    const camo::Options opt = web_options(2, static_cast<std::uint64_t>(seed));
    // where the figure hides best (the ten best placements of the global search), each copy
    // clear of those placed before it
    camo::Expected<camo::PlacementSearch> ps = camo::PlacementSearch::create(bgv, figv, {}, opt);
    if (!ps.ok()) return fail(s, ps.status().code(), ps.status().message());
    camo::Placement like;
    like.scale = scale;
    camo::Expected<std::vector<camo::PlacementScore>> top = ps->global(like);
    if (!top.ok()) return fail(s, top.status().code(), top.status().message());
    camo::Expected<camo::Mask> m = camo::binarize(figv, fc - 1);
    const camo::Rect b = m.ok() && fc == 4 ? camo::mask_bbox(m->cview()) : camo::Rect{0, 0, fw, fh};
    const double r = 0.5 * scale * std::sqrt(double(b.w) * b.w + double(b.h) * b.h);
    p.scene = camo::Scene(bgv);
    std::vector<camo::Placement> taken;
    for (const camo::PlacementScore& c : top.value()) {
        if (int(taken.size()) == count) break;
        bool clear = true;
        for (const camo::Placement& t : taken) clear = clear && std::hypot(c.at.x - t.x, c.at.y - t.y) > 2 * r + 4;
        if (!clear) continue;
        taken.push_back(c.at);
        p.scene.add_figure(figv, c.at);
    }
    if (taken.empty()) return fail(s, camo::Errc::invalid_argument, "no place found for the figure");
    camo::Expected<camo::Session> session = camo::Session::create(p.scene, opt);
    if (!session.ok()) return fail(s, session.status().code(), session.status().message());
    p.session = std::make_unique<camo::Session>(std::move(session.value()));
    return 0;
}

EMSCRIPTEN_KEEPALIVE int camo_web_play_run(int difficulty) {
    State& s = state();
    s = State();
    Play& p = play();
    if (!p.session) return fail(s, camo::Errc::invalid_argument, "no game: call camo_web_play first");
    if (difficulty < 0 || difficulty > 2)
        return fail(s, camo::Errc::invalid_argument,
                    "difficulty = " + std::to_string(difficulty) + " is not allowed: must be 0 (easy), 1 (medium) or 2 (hard)");
    const camo::Status st = p.session->set_difficulty(difficulty == 0 ? camo::Difficulty::easy
                                                          : difficulty == 1 ? camo::Difficulty::medium
                                                                            : camo::Difficulty::hard);
    if (!st.ok()) return fail(s, st.code(), st.message());
    camo::Expected<camo::Result> r = p.session->run();
    if (!r.ok()) return fail(s, r.status().code(), r.status().message());
    take_result(s, r.value());
    return 0;
}

EMSCRIPTEN_KEEPALIVE int camo_web_play_figures() { return static_cast<int>(play().scene.figures.size()); }
EMSCRIPTEN_KEEPALIVE double camo_web_play_at(int i, int xy) {
    const Play& p = play();
    if (i < 0 || i >= static_cast<int>(p.scene.figures.size())) return -1;
    return xy == 0 ? p.scene.figures[std::size_t(i)].at.x : p.scene.figures[std::size_t(i)].at.y;
}

EMSCRIPTEN_KEEPALIVE int camo_web_run(const std::uint8_t* bg, int bw, int bh, int bc, const std::uint8_t* fig, int fw, int fh,
                                      int fc, double x, double y, double angle_deg, double scale, int difficulty,
                                      double seed) {
    int rc = camo_web_scene(bg, bw, bh, bc);
    if (rc != 0) return rc;
    rc = camo_web_scene_figure(fig, fw, fh, fc, x, y, angle_deg, scale);
    if (rc < 0) return -rc;
    return camo_web_scene_run(difficulty, seed);
}

EMSCRIPTEN_KEEPALIVE int camo_web_width() { return state().width; }
EMSCRIPTEN_KEEPALIVE int camo_web_height() { return state().height; }
EMSCRIPTEN_KEEPALIVE const std::uint8_t* camo_web_image() { return state().image.data(); }
EMSCRIPTEN_KEEPALIVE const std::uint8_t* camo_web_overlay() { return state().overlay.data(); }
EMSCRIPTEN_KEEPALIVE const std::uint8_t* camo_web_key() { return state().key.data(); }
EMSCRIPTEN_KEEPALIVE const char* camo_web_hash() { return state().hash.c_str(); }
EMSCRIPTEN_KEEPALIVE const char* camo_web_report() { return state().report.c_str(); }
EMSCRIPTEN_KEEPALIVE const char* camo_web_error() { return state().error.c_str(); }

}  // extern "C"
