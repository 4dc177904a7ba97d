// camo-game: a hidden-object game with SDL2, the example an engine programmer copies. The
// figures are hidden hard first (the paper's user-study protocol); the player clicks where they
// see one: a hit shows its outline, a miss is counted; H asks for a hint, which re-runs the
// Session one difficulty easier (only labelling, distractors and synthesis run again). The
// window title shows the time, the figures found and the misses.
//
// What it shows of the library: the placement search picking the spots, a Session kept for fast
// re-runs, the progress callback driving a loading bar and cancelling (Esc or closing the window
// while it generates), and Options::context.parallel over a small persistent job pool.
//
//   camo-game [--background BG] [--figure FG [--scale S]]... [--difficulty D] [--seed N]
//             [--threads N] [--autoplay SHOT.bmp] [--cancel-test]
//
// Without --figure it hides the bundled cat face twice in the bundled canyon. --autoplay plays a
// scripted round through the same event handling (a miss, a hit, a hint, the last hit), checks
// every step, saves a screenshot and compares it with the answer key: tools/test_game.sh runs it
// under SDL's offscreen video driver. --cancel-test closes the window during the first
// generation and expects the run to stop cleanly. Exit 0 when the round (or test) passed.
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include "../io.hpp"
#include "../spots.hpp"

#include <SDL.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#ifndef CAMO_ASSET_DIR
#define CAMO_ASSET_DIR "examples/assets"
#endif

namespace {

/// A persistent pool of worker threads behind camo's ParallelFor: the calling thread takes
/// tasks too, and run() returns when all are done (what Context::parallel asks of a hook).
class JobPool {
public:
    explicit JobPool(int threads) {
        for (int i = 0; i < threads - 1; ++i) workers_.emplace_back([this] { work(); });
    }
    ~JobPool() {
        {
            std::lock_guard<std::mutex> lock(m_);
            stop_ = true;
        }
        cv_.notify_all();
        for (std::thread& t : workers_) t.join();
    }
    void run(std::size_t count, const std::function<void(std::size_t)>& task) {
        if (workers_.empty() || count < 2) {
            for (std::size_t i = 0; i < count; ++i) task(i);
            return;
        }
        {
            std::lock_guard<std::mutex> lock(m_);
            task_ = &task;
            count_ = count;
            next_ = 0;
            done_ = 0;
            ++generation_;
        }
        cv_.notify_all();
        take();
        std::unique_lock<std::mutex> lock(m_);
        done_cv_.wait(lock, [&] { return done_ == count_; });
        task_ = nullptr;
    }
    camo::ParallelFor hook() {
        return [this](std::size_t n, const std::function<void(std::size_t)>& t) { run(n, t); };
    }

private:
    std::vector<std::thread> workers_;
    std::mutex m_;
    std::condition_variable cv_, done_cv_;
    const std::function<void(std::size_t)>* task_ = nullptr;
    std::size_t count_ = 0, done_ = 0;
    std::atomic<std::size_t> next_{0};
    std::uint64_t generation_ = 0;
    bool stop_ = false;

    void take() {  // runs tasks until none is left
        for (;;) {
            const std::size_t i = next_.fetch_add(1);
            if (i >= count_) return;
            (*task_)(i);
            std::lock_guard<std::mutex> lock(m_);
            if (++done_ == count_) done_cv_.notify_all();
        }
    }
    void work() {
        std::uint64_t seen = 0;
        for (;;) {
            {
                std::unique_lock<std::mutex> lock(m_);
                cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
                if (stop_) return;
                seen = generation_;
                if (!task_) continue;
            }
            take();
        }
    }
};

struct FigureArg {
    std::string path;
    double scale = 0.5;
};

int usage(const char* msg) {
    std::fprintf(stderr,
                 "camo-game: %s\nusage: camo-game [--background BG] [--figure FG [--scale S]]... "
                 "[--difficulty easy|medium|hard] [--seed N] [--threads N] [--autoplay SHOT.bmp] [--cancel-test]\n",
                 msg);
    return 2;
}

std::uint64_t fnv1a(const std::vector<std::uint8_t>& bytes) {
    std::uint64_t h = 1469598103934665603ull;
    for (std::uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
    return h;
}

/// The game: its window, the generation thread and the round's state.
class Game {
public:
    Game(SDL_Renderer* r, SDL_Window* w, camo::Session& s, camo::Difficulty d) : ren_(r), win_(w), session_(s), difficulty_(d) {}

    /// Generates on a worker thread while the loading bar runs; false if cancelled or failed.
    bool generate(bool cancel_at_first_progress = false) {
        std::atomic<bool> finished{false}, cancel{false};
        std::atomic<double> fraction{0};
        std::atomic<int> stages{0};
        std::string last_stage;  // (the generation thread's alone)
        session_.set_progress([&](const char* stage, double f) {
            if (last_stage != stage) {
                last_stage = stage;
                stages.fetch_add(1);
            }
            fraction = f;
            if (cancel_at_first_progress) cancel = true;
            return !cancel.load();
        });
        (void)session_.set_difficulty(difficulty_);
        camo::Expected<camo::Result> out = camo::Status();
        std::thread worker([&] {
            try {  // (with exceptions on, Session::run() raises its error as a camo::Error)
                out = session_.run();
            } catch (const camo::Error& e) {
                out = e.status();
            }
            finished = true;
        });
        while (!finished) {
            SDL_Event e;
            while (SDL_PollEvent(&e))
                if (e.type == SDL_QUIT || (e.type == SDL_KEYDOWN && e.key.keysym.sym == SDLK_ESCAPE)) cancel = true;
            draw_loading(stages.load(), fraction.load());
            SDL_Delay(15);
        }
        worker.join();
        session_.set_progress(nullptr);
        if (!out.ok()) {
            status_ = out.status();
            return false;
        }
        res_ = std::move(out.value());
        rgb_ = res_.image.storage();
        found_.resize(res_.figures.size(), false);
        upload();
        return true;
    }

    const camo::Status& status() const { return status_; }
    const camo::Result& result() const { return res_; }
    int misses() const { return misses_; }
    bool found(std::size_t i) const { return found_[i]; }
    std::size_t found_count() const { return std::size_t(std::count(found_.begin(), found_.end(), true)); }
    camo::Difficulty difficulty() const { return difficulty_; }
    std::uint64_t image_hash() const { return fnv1a(rgb_); }

    /// One event of the round; false when the player quits.
    bool handle(const SDL_Event& e) {
        if (e.type == SDL_QUIT || (e.type == SDL_KEYDOWN && e.key.keysym.sym == SDLK_ESCAPE)) return false;
        if (e.type == SDL_MOUSEBUTTONDOWN && e.button.button == SDL_BUTTON_LEFT) click(e.button.x, e.button.y);
        if (e.type == SDL_KEYDOWN && e.key.keysym.sym == SDLK_h) hint();
        return true;
    }

    void click(int x, int y) {
        const camo::Image<std::uint8_t>& key = res_.answer_key;
        if (x < 0 || y < 0 || x >= key.width() || y >= key.height()) return;
        const int id = key.at(x, y);
        if (id > 0 && !found_[std::size_t(id - 1)]) {
            found_[std::size_t(id - 1)] = true;
        } else if (id == 0) {
            ++misses_;
            miss_at_ = {x, y};
            miss_until_ = SDL_GetTicks() + 600;
        }
    }

    /// One difficulty easier for the figures still hidden (the found ones stay outlined).
    void hint() {
        if (difficulty_ == camo::Difficulty::easy || found_count() == found_.size()) return;
        difficulty_ = difficulty_ == camo::Difficulty::hard ? camo::Difficulty::medium : camo::Difficulty::easy;
        ++hints_;
        if (!generate()) std::fprintf(stderr, "camo-game: the hint failed: %s\n", status_.message().c_str());
    }

    void draw() {
        SDL_SetRenderDrawColor(ren_, 0, 0, 0, 255);
        SDL_RenderClear(ren_);
        SDL_RenderCopy(ren_, tex_, nullptr, nullptr);
        SDL_SetRenderDrawColor(ren_, 255, 230, 0, 255);  // the outlines of the figures found
        for (std::size_t i = 0; i < res_.figures.size(); ++i) {
            if (!found_[i]) continue;
            const std::vector<camo::Vec2>& o = res_.figures[i].outline;
            for (std::size_t k = 0; k < o.size(); ++k) {
                const camo::Vec2& a = o[k];
                const camo::Vec2& b = o[(k + 1) % o.size()];
                SDL_RenderDrawLine(ren_, int(std::lround(a.x)), int(std::lround(a.y)), int(std::lround(b.x)),
                                   int(std::lround(b.y)));
            }
        }
        if (SDL_GetTicks() < miss_until_) {  // a red cross where the last miss was
            SDL_SetRenderDrawColor(ren_, 230, 30, 30, 255);
            SDL_RenderDrawLine(ren_, miss_at_.x - 6, miss_at_.y - 6, miss_at_.x + 6, miss_at_.y + 6);
            SDL_RenderDrawLine(ren_, miss_at_.x - 6, miss_at_.y + 6, miss_at_.x + 6, miss_at_.y - 6);
        }
        SDL_RenderPresent(ren_);
        char title[160];
        const double secs = double(SDL_GetTicks() - start_ms_) / 1000.0;
        std::snprintf(title, sizeof title, "camo: %zu of %zu found, %d misses, %d hints, %s, %.0f s%s", found_count(),
                      found_.size(), misses_, hints_, camo::difficulty_name(difficulty_), secs,
                      found_count() == found_.size() ? " - solved!" : "");
        SDL_SetWindowTitle(win_, title);
    }

    void start_clock() { start_ms_ = SDL_GetTicks(); }

private:
    SDL_Renderer* ren_;
    SDL_Window* win_;
    camo::Session& session_;
    camo::Difficulty difficulty_;
    camo::Result res_;
    camo::Status status_;
    std::vector<std::uint8_t> rgb_;
    std::vector<bool> found_;
    SDL_Texture* tex_ = nullptr;
    int misses_ = 0, hints_ = 0;
    SDL_Point miss_at_{0, 0};
    Uint32 miss_until_ = 0, start_ms_ = 0;

    void upload() {
        if (tex_) SDL_DestroyTexture(tex_);
        const int w = res_.image.width(), h = res_.image.height();
        tex_ = SDL_CreateTexture(ren_, SDL_PIXELFORMAT_RGB24, SDL_TEXTUREACCESS_STATIC, w, h);
        SDL_UpdateTexture(tex_, nullptr, rgb_.data(), w * 3);
    }

    void draw_loading(int stages, double fraction) {
        int w = 0, h = 0;
        SDL_GetRendererOutputSize(ren_, &w, &h);
        SDL_SetRenderDrawColor(ren_, 24, 24, 28, 255);
        SDL_RenderClear(ren_);
        const int bw = w * 2 / 3, x0 = (w - bw) / 2, y0 = h / 2 - 12;
        const double overall = std::min(1.0, (stages - 1 + fraction) / 16.0);  // about 16 stages a run
        SDL_Rect frame{x0 - 2, y0 - 2, bw + 4, 28}, all{x0, y0, int(bw * overall), 14}, stage{x0, y0 + 16, int(bw * fraction), 8};
        SDL_SetRenderDrawColor(ren_, 90, 90, 100, 255);
        SDL_RenderDrawRect(ren_, &frame);
        SDL_SetRenderDrawColor(ren_, 120, 200, 120, 255);
        SDL_RenderFillRect(ren_, &all);
        SDL_SetRenderDrawColor(ren_, 200, 200, 120, 255);
        SDL_RenderFillRect(ren_, &stage);
        SDL_RenderPresent(ren_);
        SDL_SetWindowTitle(win_, "camo: hiding the figures...");
    }
};

/// The pixel of figure `id` nearest the centre of its pixels (a click that must hit it).
SDL_Point figure_centre(const camo::Image<std::uint8_t>& key, int id) {
    double sx = 0, sy = 0, n = 0;
    for (int y = 0; y < key.height(); ++y)
        for (int x = 0; x < key.width(); ++x)
            if (key.at(x, y) == id) sx += x, sy += y, n += 1;
    SDL_Point best{-1, -1};
    double bd = 1e300;
    for (int y = 0; y < key.height(); ++y)
        for (int x = 0; x < key.width(); ++x) {
            if (key.at(x, y) != id) continue;
            const double d = (x - sx / n) * (x - sx / n) + (y - sy / n) * (y - sy / n);
            if (d < bd) bd = d, best = {x, y};
        }
    return best;
}

/// A background pixel at least 12 px from every figure pixel (a click that must miss).
SDL_Point far_from_figures(const camo::Image<std::uint8_t>& key) {
    for (int y = 12; y + 12 < key.height(); y += 7)
        for (int x = 12; x + 12 < key.width(); x += 7) {
            bool clear = true;
            for (int v = -12; v <= 12 && clear; ++v)
                for (int u = -12; u <= 12 && clear; ++u) clear = key.at(x + u, y + v) == 0;
            if (clear) return {x, y};
        }
    return {-1, -1};
}

void push_click(int x, int y) {
    SDL_Event e{};
    e.type = SDL_MOUSEBUTTONDOWN;
    e.button.button = SDL_BUTTON_LEFT;
    e.button.x = x;
    e.button.y = y;
    SDL_PushEvent(&e);
}
void push_key(SDL_Keycode k) {
    SDL_Event e{};
    e.type = SDL_KEYDOWN;
    e.key.keysym.sym = k;
    SDL_PushEvent(&e);
}

/// Drains the event queue through the game (as its main loop does) and draws a frame.
void pump(Game& g) {
    SDL_Event e;
    while (SDL_PollEvent(&e)) g.handle(e);
    g.draw();
}

int fail(const char* what) {
    std::fprintf(stderr, "camo-game: autoplay FAILED: %s\n", what);
    return 1;
}

/// The scripted round of --autoplay (see the file comment).
int autoplay(Game& g, SDL_Renderer* ren, const std::string& shot) {
    const camo::Image<std::uint8_t>& key0 = g.result().answer_key;
    const std::size_t n = g.result().figures.size();
    const SDL_Point miss = far_from_figures(key0);
    if (miss.x < 0) return fail("no background spot far from the figures");
    push_click(miss.x, miss.y);
    pump(g);
    if (g.misses() != 1 || g.found_count() != 0) return fail("a click on the background is not a miss");
    std::printf("autoplay: click (%d, %d) on the background: miss\n", miss.x, miss.y);
    for (std::size_t i = 0; i < n; ++i) {
        if (i + 1 == n && n > 1) {  // a hint before the last figure: one difficulty easier, a new image
            const std::uint64_t before = g.image_hash();
            const camo::Difficulty d = g.difficulty();
            push_key(SDLK_h);
            pump(g);
            if (g.difficulty() == d) return fail("the hint did not make the round easier");
            if (g.image_hash() == before) return fail("the hint did not change the image");
            std::printf("autoplay: hint: %s -> %s, image %016llx -> %016llx\n", camo::difficulty_name(d),
                        camo::difficulty_name(g.difficulty()), static_cast<unsigned long long>(before),
                        static_cast<unsigned long long>(g.image_hash()));
        }
        const SDL_Point c = figure_centre(g.result().answer_key, int(i + 1));
        push_click(c.x, c.y);
        pump(g);
        if (!g.found(i)) return fail("a click on a figure's centre is not a hit");
        std::printf("autoplay: click (%d, %d) on figure %zu: hit\n", c.x, c.y, i + 1);
    }
    if (g.found_count() != n || g.misses() != 1) return fail("the round's count is wrong");
    // the screenshot: the image where nothing is drawn over it, the outline colour on every
    // figure's outline
    SDL_Delay(650);  // (the miss cross has gone)
    g.draw();
    const camo::Result& r = g.result();
    const int w = r.image.width(), h = r.image.height();
    SDL_Surface* s = SDL_CreateRGBSurfaceWithFormat(0, w, h, 24, SDL_PIXELFORMAT_RGB24);
    if (!s || SDL_RenderReadPixels(ren, nullptr, SDL_PIXELFORMAT_RGB24, s->pixels, s->pitch) != 0)
        return fail(SDL_GetError());
    std::vector<std::uint8_t> near(std::size_t(w) * std::size_t(h), 0);  // within 2 px of an outline
    std::size_t on_outline = 0, outline_px = 0;
    for (const camo::FigureKey& k : r.figures)
        for (std::size_t j = 0; j < k.outline.size(); ++j) {
            const camo::Vec2& a = k.outline[j];
            const camo::Vec2& b = k.outline[(j + 1) % k.outline.size()];
            const double len = std::hypot(b.x - a.x, b.y - a.y);
            for (double t = 0; t <= len; t += 0.5) {  // the segment as drawn, and 2 px around it
                const int px = int(std::lround(a.x + (b.x - a.x) * t / std::max(len, 1e-9)));
                const int py = int(std::lround(a.y + (b.y - a.y) * t / std::max(len, 1e-9)));
                for (int v = -2; v <= 2; ++v)
                    for (int u = -2; u <= 2; ++u)
                        if (px + u >= 0 && py + v >= 0 && px + u < w && py + v < h) near[std::size_t((py + v) * w + px + u)] = 1;
            }
            const int ax = int(std::lround(a.x)), ay = int(std::lround(a.y));
            if (ax >= 0 && ay >= 0 && ax < w && ay < h) {
                const std::uint8_t* p = static_cast<const std::uint8_t*>(s->pixels) + ay * s->pitch + ax * 3;
                ++outline_px;
                on_outline += p[0] == 255 && p[1] == 230 && p[2] == 0;
            }
        }
    std::size_t same = 0, other = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (near[std::size_t(y * w + x)]) continue;
            const std::uint8_t* p = static_cast<const std::uint8_t*>(s->pixels) + y * s->pitch + x * 3;
            const bool eq = p[0] == r.image.at(x, y, 0) && p[1] == r.image.at(x, y, 1) && p[2] == r.image.at(x, y, 2);
            (eq ? same : other)++;
        }
    const bool saved = SDL_SaveBMP(s, shot.c_str()) == 0;
    SDL_FreeSurface(s);
    std::printf("autoplay: screenshot %s: %zu of %zu outline vertices drawn, %zu of %zu other pixels the image's\n",
                shot.c_str(), on_outline, outline_px, same, same + other);
    if (!saved) return fail("cannot save the screenshot");
    if (outline_px == 0 || on_outline * 10 < outline_px * 9) return fail("the found figures' outlines are not drawn");
    if (other != 0) return fail("the screenshot is not the image away from the outlines");
    std::printf("autoplay: ok (%zu figures found, 1 miss, 1 hint)\n", n);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    std::string background = std::string(CAMO_ASSET_DIR) + "/background.png", shot;
    std::vector<FigureArg> figures;
    camo::Options options;
    options.difficulty = camo::Difficulty::hard;  // hard first; hints make it easier
    int threads = int(std::max(1u, std::thread::hardware_concurrency()));
    bool cancel_test = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--cancel-test") {
            cancel_test = true;
            continue;
        }
        if (i + 1 >= argc) return usage(("option " + a + " needs a value").c_str());
        const std::string v = argv[++i];
        char* end = nullptr;
        if (a == "--background") background = v;
        else if (a == "--figure") figures.push_back({v, 0.5});
        else if (a == "--scale") {
            if (figures.empty()) return usage("--scale must follow its --figure");
            figures.back().scale = std::strtod(v.c_str(), &end);
            if (!end || *end || !(figures.back().scale > 0)) return usage(("--scale " + v + " is not a positive number").c_str());
        } else if (a == "--difficulty") {
            if (v == "easy") options.difficulty = camo::Difficulty::easy;
            else if (v == "medium") options.difficulty = camo::Difficulty::medium;
            else if (v == "hard") options.difficulty = camo::Difficulty::hard;
            else return usage(("--difficulty " + v + " is not allowed: easy, medium or hard").c_str());
        } else if (a == "--seed") {
            options.seed = std::strtoull(v.c_str(), &end, 10);
            if (v.empty() || !end || *end || v[0] == '-') return usage(("--seed " + v + " is not a non-negative integer").c_str());
        } else if (a == "--threads") {
            threads = int(std::strtol(v.c_str(), &end, 10));
            if (!end || *end || threads < 1 || threads > 64) return usage(("--threads " + v + " is not allowed: 1 to 64").c_str());
        } else if (a == "--autoplay") shot = v;
        else return usage(("unknown option " + a).c_str());
    }
    if (figures.empty())
        figures = {{std::string(CAMO_ASSET_DIR) + "/cat_face.png", 0.45}, {std::string(CAMO_ASSET_DIR) + "/cat_face.png", 0.35}};

    // the scene: each figure where it hides best, clear of the others (examples/spots.hpp)
    std::string err;
    camo::Image<std::uint8_t> bg;
    if (!camo_io::load_image(background, bg, err)) return std::fprintf(stderr, "camo-game: %s\n", err.c_str()), 3;
    camo::Scene scene(bg.cview());
    camo_spots::Taken taken;
    for (const FigureArg& f : figures) {
        camo::Image<std::uint8_t> img;
        if (!camo_io::load_image(f.path, img, err)) return std::fprintf(stderr, "camo-game: %s\n", err.c_str()), 3;
        camo::Expected<camo::PlacementSearch> ps = camo::PlacementSearch::create(bg.cview(), img.cview(), {}, options);
        camo::Placement like;
        like.scale = f.scale;
        camo::Expected<std::vector<camo::PlacementScore>> top =
            ps.ok() ? ps->global(like) : camo::Expected<std::vector<camo::PlacementScore>>(ps.status());
        if (!top.ok()) return std::fprintf(stderr, "camo-game: %s: %s\n", f.path.c_str(), top.status().message().c_str()), 4;
        const double r = camo_spots::figure_radius(img, f.scale);
        const camo::PlacementScore* pick = camo_spots::pick_clear(top.value(), r, taken);
        if (!pick) return std::fprintf(stderr, "camo-game: no free place left for %s\n", f.path.c_str()), 4;
        taken.push_back({pick->at, r});
        scene.add_figure(img.cview(), pick->at).name = f.path;
    }

    if (SDL_Init(SDL_INIT_VIDEO) != 0) return std::fprintf(stderr, "camo-game: SDL_Init: %s\n", SDL_GetError()), 5;
    SDL_Window* win = SDL_CreateWindow("camo", SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED, bg.width(), bg.height(), 0);
    SDL_Renderer* ren = win ? SDL_CreateRenderer(win, -1, SDL_RENDERER_SOFTWARE) : nullptr;
    if (!ren) return std::fprintf(stderr, "camo-game: SDL: %s\n", SDL_GetError()), 5;

    JobPool pool(threads);
    options.context.parallel = pool.hook();
    camo::Expected<camo::Session> session = camo::Session::create(scene, options);
    if (!session.ok()) return std::fprintf(stderr, "camo-game: %s\n", session.status().message().c_str()), 4;
    Game game(ren, win, session.value(), options.difficulty);
    int rc = 0;
    if (cancel_test) {
        // closing the window while it generates stops the run cleanly, and the session stays usable
        const bool ran = game.generate(true);
        if (ran || game.status().code() != camo::Errc::cancelled) {
            std::fprintf(stderr, "camo-game: cancel test FAILED: %s\n", ran ? "the run was not cancelled" : game.status().message().c_str());
            rc = 1;
        } else if (!game.generate()) {
            std::fprintf(stderr, "camo-game: cancel test FAILED: the session does not run after a cancel: %s\n",
                         game.status().message().c_str());
            rc = 1;
        } else {
            std::printf("cancel test: cancelled (%s), then the same session ran (%zu figures)\n",
                        game.status().message().c_str(), game.result().figures.size());
        }
    } else if (!game.generate()) {
        std::fprintf(stderr, "camo-game: %s\n", game.status().message().c_str());
        rc = game.status().code() == camo::Errc::cancelled ? 0 : 4;
    } else {
        game.start_clock();
        if (!shot.empty()) {
            rc = autoplay(game, ren, shot);
        } else {
            bool running = true;
            while (running) {
                SDL_Event e;
                while (SDL_PollEvent(&e)) running = running && game.handle(e);
                game.draw();
                SDL_Delay(16);
            }
        }
    }
    SDL_DestroyRenderer(ren);
    SDL_DestroyWindow(win);
    SDL_Quit();
    return rc;
}
