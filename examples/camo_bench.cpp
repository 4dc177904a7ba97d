// camo-bench: times each stage of the pipeline on the bundled sample and on generated scenes of
// 512^2, 1024^2 and 2048^2 pixels (median of several runs, each case in its own process so its
// peak memory is its own), plus a few stage micro-benchmarks. Prints a table, or JSON with --json.
//   camo-bench [--json] [--reps N] [--quick] [--cases A,B,...] [--poisson-solver ssor|multigrid]
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include "io.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <condition_variable>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#ifndef CAMO_ASSET_DIR
#define CAMO_ASSET_DIR "examples/assets"
#endif

namespace {

double now_ms() {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// Value noise with a few octaves: a stand-in for a textured photograph.
camo::Image<std::uint8_t> noise_image(int w, int h, std::uint64_t seed, int channels) {
    camo::detail::Rng rng(seed);
    camo::Image<std::uint8_t> img(w, h, channels, 0);
    std::vector<double> acc(std::size_t(w) * std::size_t(h), 0.0);
    double amp = 1.0, total = 0;
    for (int cell = std::max(w, h) / 4; cell >= 2; cell /= 2) {
        const int gw = w / cell + 2, gh = h / cell + 2;
        std::vector<double> grid(std::size_t(gw) * std::size_t(gh));
        for (auto& g : grid) g = rng.uniform();
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const double fx = double(x) / cell, fy = double(y) / cell;
                const int ix = int(fx), iy = int(fy);
                const double ax = fx - ix, ay = fy - iy;
                auto G = [&](int i, int j) { return grid[std::size_t(j) * std::size_t(gw) + std::size_t(i)]; };
                const double v = (1 - ay) * ((1 - ax) * G(ix, iy) + ax * G(ix + 1, iy)) +
                                 ay * ((1 - ax) * G(ix, iy + 1) + ax * G(ix + 1, iy + 1));
                acc[std::size_t(y) * std::size_t(w) + std::size_t(x)] += amp * v;
            }
        total += amp;
        amp *= 0.6;
    }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double v = acc[std::size_t(y) * std::size_t(w) + std::size_t(x)] / total;
            std::uint8_t* p = img.px(x, y);
            p[0] = camo::detail::to_u8(float(255 * v));
            if (channels >= 3) {
                p[1] = camo::detail::to_u8(float(235 * v));
                p[2] = camo::detail::to_u8(float(200 * v));
            }
        }
    return img;
}

// A figure: an RGBA ellipse with noise texture inside.
camo::Image<std::uint8_t> figure_image(int w, int h, std::uint64_t seed) {
    camo::Image<std::uint8_t> rgb = noise_image(w, h, seed, 3);
    camo::Image<std::uint8_t> f(w, h, 4, 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double dx = (x + 0.5 - w / 2.0) / (w / 2.0), dy = (y + 0.5 - h / 2.0) / (h / 2.0);
            std::uint8_t* d = f.px(x, y);
            for (int c = 0; c < 3; ++c) d[c] = rgb.at(x, y, c);
            d[3] = dx * dx + dy * dy <= 0.95 ? 255 : 0;
        }
    return f;
}

// --poisson-solver: the blends' preconditioner in every case's run (Options::poisson_solver)
camo::PoissonSolver g_poisson_solver = camo::PoissonSolver::ssor;

struct Case {
    std::string name;
    camo::Scene scene;
};

Case make_case(const std::string& name) {
    Case c;
    c.name = name;
    if (name == "sample") {
        std::string err;
        camo::Image<std::uint8_t> bg, fg;
        if (!camo_io::load_image(std::string(CAMO_ASSET_DIR) + "/background.png", bg, err) ||
            !camo_io::load_image(std::string(CAMO_ASSET_DIR) + "/cat_face.png", fg, err)) {
            std::fprintf(stderr, "camo-bench: %s\n", err.c_str());
            std::exit(1);
        }
        c.scene = camo::Scene(bg.cview());
        camo::Placement at;
        at.x = 150;
        at.y = 182;
        at.scale = 0.6;
        c.scene.add_figure(fg.cview(), at);
        return c;
    }
    const int n = std::atoi(name.c_str());  // "512", "1024x3", "2048"
    c.scene = camo::Scene(noise_image(n, n, 1, 3).cview());
    const int figures = name.find("x3") != std::string::npos ? 3 : 1;
    const int fs = n * 200 / 512 / (figures == 3 ? 2 : 1);
    for (int k = 0; k < figures; ++k) {
        camo::Placement at;
        at.x = figures == 1 ? n / 2.0 : n * (0.2 + 0.3 * k);
        at.y = figures == 1 ? n / 2.0 : n * (0.3 + 0.2 * k);
        c.scene.add_figure(figure_image(fs, fs, 10 + std::uint64_t(k)).cview(), at);
    }
    return c;
}

struct Timing {
    std::map<std::string, double> stages;  // medians
    std::vector<std::string> order;
    double peak_mb = 0;
    double faults = 0;  // median minor page faults per run
    int reps = 0;
};

// Runs one case `reps` times in a child process; the child writes its medians into a pipe.
Timing run_case(const std::string& name, int reps) {
    int fd[2];
    Timing t;
    if (pipe(fd) != 0) return t;
    const pid_t pid = fork();
    if (pid == 0) {
        close(fd[0]);
        Case c = make_case(name);
        camo::Options o;
        o.poisson_solver = g_poisson_solver;
        std::map<std::string, std::vector<double>> all;
        std::vector<std::string> order;
        std::vector<double> faults;  // minor page faults of each run (first touches of fresh pages)
        for (int r = 0; r < reps; ++r) {
            struct rusage before, after;
            getrusage(RUSAGE_SELF, &before);
            camo::Expected<camo::Result> res = camo::try_camouflage(c.scene, o);
            getrusage(RUSAGE_SELF, &after);
            faults.push_back(double(after.ru_minflt - before.ru_minflt));
            if (!res.ok()) {
                std::fprintf(stderr, "camo-bench %s: %s\n", name.c_str(), res.status().message().c_str());
                _exit(1);
            }
            if (order.empty())
                for (const auto& s : res->report.timings_ms) order.push_back(s.first);
            for (const auto& s : res->report.timings_ms) all[s.first].push_back(s.second);
            all["total"].push_back(res->report.total_ms);
        }
        order.push_back("total");
        std::string out;
        for (const std::string& k : order) out += k + " " + std::to_string(median(all[k])) + "\n";
        out += "@faults " + std::to_string(median(faults)) + "\n";
        if (write(fd[1], out.data(), out.size()) < 0) _exit(1);
        close(fd[1]);
        _exit(0);
    }
    close(fd[1]);
    std::string buf;
    char chunk[512];
    ssize_t n;
    while ((n = read(fd[0], chunk, sizeof chunk)) > 0) buf.append(chunk, std::size_t(n));
    close(fd[0]);
    int status = 0;
    struct rusage ru;
    wait4(pid, &status, 0, &ru);
    t.peak_mb = double(ru.ru_maxrss) / 1024.0;
    t.reps = reps;
    std::size_t pos = 0;
    while (pos < buf.size()) {
        const std::size_t e = buf.find('\n', pos);
        const std::string line = buf.substr(pos, e - pos);
        const std::size_t sp = line.rfind(' ');  // (stage names hold spaces: "seam blend test 12.5")
        if (sp != std::string::npos && line.compare(0, sp, "@faults") == 0) {
            t.faults = std::atof(line.c_str() + sp + 1);
        } else if (sp != std::string::npos) {
            t.order.push_back(line.substr(0, sp));
            t.stages[line.substr(0, sp)] = std::atof(line.c_str() + sp + 1);
        }
        pos = e == std::string::npos ? buf.size() : e + 1;
    }
    return t;
}

struct Micro {
    std::string name;
    double ms;
    std::string note;
};

std::vector<Micro> micro_benchmarks(int reps) {
    std::vector<Micro> out;
    // MLS warp, 1024^2 RGB, 64 handles, grid fast mode and exact
    {
        camo::Image<std::uint8_t> img = noise_image(1024, 1024, 3, 3);
        std::vector<camo::Vec2> from, to;
        camo::detail::Rng rng(4);
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) {
                const camo::Vec2 p(64 + i * 128 + rng.uniform(-20, 20), 64 + j * 128 + rng.uniform(-20, 20));
                from.push_back(p);
                to.push_back(p + camo::Vec2(10 * std::sin(p.y / 200.0), 10 * std::cos(p.x / 200.0)));
            }
        for (int step : {8, 0}) {
            std::vector<double> ts;
            camo::MlsOptions mo;
            mo.grid_step = step;
            for (int r = 0; r < (step ? reps : 1); ++r) {
                const double t0 = now_ms();
                camo::Expected<camo::Image<std::uint8_t>> w = camo::mls_warp(img.cview(), from, to, mo);
                ts.push_back(now_ms() - t0);
                if (!w.ok()) std::fprintf(stderr, "mls: %s\n", w.status().message().c_str());
            }
            out.push_back({step ? "mls_warp 1024^2, 64 handles, grid 8" : "mls_warp 1024^2, 64 handles, exact", median(ts), "rigid"});
        }
    }
    // the Poisson solve of the seam and outline blends and the poisson baseline: three channels
    // as three solves against the three lanes of one (the same bits), discs of 60, 150 px radius
    for (const int R : {60, 150}) {
        const int W = 2 * R + 20;
        camo::Mask m(W, W, 1, 0);
        for (int y = 0; y < W; ++y)
            for (int x = 0; x < W; ++x) m.at(x, y) = (x - W / 2) * (x - W / 2) + (y - W / 2) * (y - W / 2) < R * R ? 255 : 0;
        const camo::detail::PoissonSystem sys = camo::detail::poisson_system(m.cview());
        const std::size_t n = sys.pixel.size();
        camo::detail::Rng rng(7);
        std::array<std::vector<double>, 3> b;
        for (auto& v : b) {
            v.resize(n);
            for (double& e : v) e = rng.uniform(-3, 3);
        }
        std::vector<double> apart, together;
        bool same = true;
        for (int r = 0; r < reps; ++r) {
            std::array<std::vector<double>, 3> x1, x3;
            for (int c = 0; c < 3; ++c) x1[std::size_t(c)] = x3[std::size_t(c)] = std::vector<double>(n, 0.0);
            double t0 = now_ms();
            for (std::size_t c = 0; c < 3; ++c) (void)camo::detail::poisson_pcg(sys, b[c], x1[c], 4000, 1e-6);
            apart.push_back(now_ms() - t0);
            t0 = now_ms();
            (void)camo::detail::poisson_pcg_lanes<3>(sys, {&b[0], &b[1], &b[2]}, {&x3[0], &x3[1], &x3[2]}, 4000, 1e-6);
            together.push_back(now_ms() - t0);
            same = same && x1 == x3;
        }
        char note[160];
        std::snprintf(note, sizeof note, "%zu unknowns; one channel at a time %.2f ms: %.2fx faster, %s", n, median(apart),
                      median(together) > 0 ? median(apart) / median(together) : 0.0, same ? "same bits" : "BITS DIFFER");
        out.push_back({"poisson 3 channels, disc r " + std::to_string(R) + " (lanes)", median(together), note});
    }
    // fast re-runs: a Session's first run vs a difficulty change (the sample and the 512 case)
    for (const char* name : {"sample", "512"}) {
        Case c = make_case(name);
        std::vector<double> first, rerun;
        for (int r = 0; r < reps; ++r) {
            camo::Options o;
            o.difficulty = camo::Difficulty::easy;
            const double t0 = now_ms();
            camo::Expected<camo::Session> s = camo::Session::create(c.scene, o);
            if (!s.ok() || !s->run().ok()) {
                std::fprintf(stderr, "session %s failed\n", name);
                break;
            }
            const double t1 = now_ms();
            (void)s->set_difficulty(camo::Difficulty::hard);
            if (!s->run().ok()) break;
            const double t2 = now_ms();
            first.push_back(t1 - t0);
            rerun.push_back(t2 - t1);
        }
        char note[120];
        std::snprintf(note, sizeof note, "first run %.1f ms; re-run %.1fx faster", median(first),
                      median(rerun) > 0 ? median(first) / median(rerun) : 0.0);
        out.push_back({std::string("session difficulty re-run (") + name + ")", median(rerun), note});
    }
    // difficulty as a target: the closed loop (the default) against the paper's open loop with
    // the same presets, interleaved in one process (the sample and the 512 case, medium)
    for (const char* name : {"sample", "512"}) {
        Case c = make_case(name);
        std::vector<double> closed, open;
        std::size_t tries = 0;
        for (int r = 0; r < reps; ++r) {
            for (int loop = 0; loop < 2; ++loop) {
                camo::Options o;
                o.closed_loop = loop == 0;
                const double t0 = now_ms();
                camo::Expected<camo::Result> res = camo::try_camouflage(c.scene, o);
                const double t = now_ms() - t0;
                if (!res.ok()) {
                    std::fprintf(stderr, "loop %s failed: %s\n", name, res.status().message().c_str());
                    break;
                }
                (loop == 0 ? closed : open).push_back(t);
                if (loop == 0) tries += std::size_t(res->report.figures[0].findability_tries);
            }
        }
        char note[160];
        std::snprintf(note, sizeof note, "open loop %.1f ms: closed/open %.2fx, %.1f findability tries per run",
                      median(open), median(open) > 0 ? median(closed) / median(open) : 0.0,
                      closed.empty() ? 0.0 : double(tries) / double(closed.size()));
        out.push_back({std::string("closed-loop difficulty, whole run (") + name + ")", median(closed), note});
    }
    // placement search on a 1024^2 background, a 300^2 figure
    {
        camo::Image<std::uint8_t> bg = noise_image(1024, 1024, 5, 3), fg = figure_image(300, 300, 6);
        camo::Expected<camo::PlacementSearch> ps = camo::PlacementSearch::create(bg.cview(), fg.cview(), {}, camo::Options());
        if (ps.ok()) {
            camo::Placement at;
            at.x = 500;
            at.y = 480;
            std::vector<double> ts;
            int evals = 0;
            for (int r = 0; r < reps; ++r) {
                const double t0 = now_ms();
                camo::Expected<camo::PlacementScore> best = ps->refine(at);
                ts.push_back(now_ms() - t0);
                if (best.ok()) evals = best->evaluations;
            }
            out.push_back({"local placement refinement 1024^2, 300^2 figure", median(ts),
                           std::to_string(evals) + " energy evaluations"});
            const double t0 = now_ms();
            camo::Expected<std::vector<camo::PlacementScore>> top = ps->global(at);
            const double t1 = now_ms();
            int total = 0;
            if (top.ok())
                for (const auto& p : top.value()) total += p.evaluations;
            out.push_back({"global placement search 1024^2, 300^2 figure", t1 - t0,
                           std::to_string(top.ok() ? top->size() : 0) + " placements returned, " +
                               std::to_string(total) + " energy evaluations in their refinements"});
        }
    }
    // patch search: exact vs accelerated on the sample's database
    {
        Case c = make_case("sample");
        const camo::ConstImageView<std::uint8_t> bg = c.scene.background.cview();
        camo::Image<float> lab = camo::to_lab(bg), L = camo::to_luminance(bg);
        camo::Segmentation seg = camo::segment(L.cview());
        camo::Image<float> map(bg.width(), bg.height(), 1);
        for (int y = 0; y < bg.height(); ++y)
            for (int x = 0; x < bg.width(); ++x) map.at(x, y) = seg.segments[std::size_t(seg.labels.at(x, y))].value;
        camo::Mask region(bg.width(), bg.height(), 1, 0);
        for (int y = 140; y < 230; ++y)
            for (int x = 80; x < 220; ++x) region.at(x, y) = 255;
        camo::SynthesisInput in;
        in.background_rgb = bg;
        in.background_lab = lab.cview();
        in.background_map = map.cview();
        in.target_map = map.cview();
        in.region = region.cview();
        double t_exact = 0, t_acc = 0, d_exact = 0, d_acc = 0;
        for (camo::SearchMode mode : {camo::SearchMode::exact, camo::SearchMode::accelerated}) {
            camo::SynthesisOptions so;
            so.search = mode;
            const double t0 = now_ms();
            camo::PatchDatabase db = camo::build_patch_database(in, so);
            const double t1 = now_ms();
            // queries: real patch rows with half the texture unknown
            const int dim = db.index.dim();
            std::vector<float> q(static_cast<std::size_t>(dim)), wt(static_cast<std::size_t>(dim));
            camo::detail::Rng rng(11);
            const int nq = 400;
            double dsum = 0;
            const double t2 = now_ms();
            for (int k = 0; k < nq; ++k) {
                const std::size_t row = std::size_t(rng.below(db.index.rows()));
                const float* v = db.index.row(row);
                for (int d = 0; d < dim; ++d) {
                    q[std::size_t(d)] = v[d] + float(rng.uniform(-3, 3));
                    wt[std::size_t(d)] = (d >= dim / 4 && (d % 2)) ? 0.0f : 1.0f;
                }
                dsum += double(db.index.nearest(q.data(), wt.data()).distance);
            }
            const double t3 = now_ms();
            if (mode == camo::SearchMode::exact) {
                t_exact = (t3 - t2) / nq;
                d_exact = dsum / nq;
            } else {
                t_acc = (t3 - t2) / nq;
                d_acc = dsum / nq;
                out.push_back({"patch database + PCA + k-means (sample)", t1 - t0,
                               std::to_string(db.index.rows()) + " rows, " + std::to_string(db.index.clusters()) + " clusters"});
            }
        }
        char note[160];
        std::snprintf(note, sizeof note, "exact %.3f ms/query; speed-up %.1fx; mean distance +%.2f%%", t_exact,
                      t_acc > 0 ? t_exact / t_acc : 0.0, d_exact > 0 ? 100.0 * (d_acc - d_exact) / d_exact : 0.0);
        out.push_back({"accelerated patch search, per query", t_acc, note});
    }
    return out;
}

// A small persistent thread pool behind a ParallelFor, as an engine's job system would be: the
// workers wait on a condition variable, each call hands them the task count, and all (the
// calling thread included) take indices from a shared counter until none are left.
class Pool {
public:
    explicit Pool(unsigned threads) {
        for (unsigned t = 1; t < threads; ++t) workers_.emplace_back([this] { loop(); });
    }
    ~Pool() {
        {
            std::lock_guard<std::mutex> lk(m_);
            stop_ = true;
        }
        cv_.notify_all();
        for (std::thread& t : workers_) t.join();
    }
    void run(std::size_t count, const std::function<void(std::size_t)>& task) {
        {
            std::lock_guard<std::mutex> lk(m_);
            task_ = &task;
            count_ = count;
            next_ = 0;
            busy_ = workers_.size();
            ++generation_;
        }
        cv_.notify_all();
        work();
        std::unique_lock<std::mutex> lk(m_);
        done_.wait(lk, [this] { return busy_ == 0; });
        task_ = nullptr;
    }

private:
    void work() {
        for (std::size_t i; (i = next_.fetch_add(1)) < count_;) (*task_)(i);
    }
    void loop() {
        std::uint64_t seen = 0;
        for (;;) {
            {
                std::unique_lock<std::mutex> lk(m_);
                cv_.wait(lk, [&] { return stop_ || generation_ != seen; });
                if (stop_) return;
                seen = generation_;
            }
            work();
            std::lock_guard<std::mutex> lk(m_);
            if (--busy_ == 0) done_.notify_one();
        }
    }
    std::vector<std::thread> workers_;
    std::mutex m_;
    std::condition_variable cv_, done_;
    const std::function<void(std::size_t)>* task_ = nullptr;
    std::size_t count_ = 0, busy_ = 0;
    std::atomic<std::size_t> next_{0};
    std::uint64_t generation_ = 0;
    bool stop_ = false;
};

// The whole pipeline with and without a 2-thread hook: time and whether the bytes agree.
void parallel_benchmarks(int reps, std::vector<Micro>& out) {
    for (const char* name : {"512", "2048"}) {
        Case c = make_case(name);
        Pool pool(2);
        std::vector<double> serial, hooked;
        bool same = true;
        const int n = std::string(name) == "2048" ? std::max(1, reps / 2) : reps;
        for (int r = 0; r < n; ++r) {
            camo::Options o;
            double t0 = now_ms();
            camo::Expected<camo::Result> a = camo::try_camouflage(c.scene, o);
            serial.push_back(now_ms() - t0);
            o.context.parallel = [&pool](std::size_t count, const std::function<void(std::size_t)>& task) { pool.run(count, task); };
            t0 = now_ms();
            camo::Expected<camo::Result> b = camo::try_camouflage(c.scene, o);
            hooked.push_back(now_ms() - t0);
            same = same && a.ok() && b.ok() && a->image.storage() == b->image.storage();
        }
        char note[160];
        std::snprintf(note, sizeof note, "serial %.1f ms; speed-up %.2fx; same bytes: %s", median(serial),
                      median(hooked) > 0 ? median(serial) / median(hooked) : 0.0, same ? "yes" : "NO");
        out.push_back({std::string("pipeline with a 2-thread parallel hook (") + name + ")", median(hooked), note});
    }
}

}  // namespace

int main(int argc, char** argv) {
    bool json = false, quick = false;
    int reps = 5;
    std::string only;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--json")) json = true;
        else if (!std::strcmp(argv[i], "--quick")) quick = true;
        else if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--cases") && i + 1 < argc) only = argv[++i];
        else if (!std::strcmp(argv[i], "--poisson-solver") && i + 1 < argc && !std::strcmp(argv[i + 1], "ssor")) ++i;
        else if (!std::strcmp(argv[i], "--poisson-solver") && i + 1 < argc && !std::strcmp(argv[i + 1], "multigrid")) {
            g_poisson_solver = camo::PoissonSolver::multigrid;
            ++i;
        } else {
            std::fprintf(stderr,
                         "usage: camo-bench [--json] [--reps N] [--quick] [--cases A,B,...] "
                         "[--poisson-solver ssor|multigrid]\n"
                         "  cases: sample, 512, 1024x3, 2048\n");
            return 2;
        }
    }
    std::vector<std::string> cases = {"sample", "512", "1024x3", "2048"};
    if (quick) cases = {"sample", "512"};
    if (!only.empty()) {
        std::vector<std::string> picked;
        for (const std::string& c : cases)
            if (("," + only + ",").find("," + c + ",") != std::string::npos) picked.push_back(c);
        if (picked.empty()) {
            std::fprintf(stderr, "camo-bench: --cases %s names none of sample, 512, 1024x3, 2048\n", only.c_str());
            return 2;
        }
        cases = picked;
    }
    std::vector<std::pair<std::string, Timing>> results;
    for (const std::string& c : cases) {
        if (!json) std::fprintf(stderr, "running %s ...\n", c.c_str());
        results.push_back({c, run_case(c, c == "2048" ? std::max(1, reps / 2) : reps)});
    }
    std::vector<Micro> micro;  // (not with --cases: the cases alone)
    if (only.empty()) {
        micro = micro_benchmarks(reps);
        parallel_benchmarks(reps, micro);
    }
    if (json) {
        camo::detail::JsonWriter j;
        j.begin_object().key("pipeline").begin_array();
        for (const auto& r : results) {
            j.begin_object().kv("case", r.first).kv("reps", r.second.reps).kv("peak_mb", r.second.peak_mb);
            j.kv("minor_faults_per_run", r.second.faults);
            j.key("median_ms").begin_object();
            for (const std::string& k : r.second.order) j.kv(k, r.second.stages.at(k));
            j.end_object().end_object();
        }
        j.end_array().key("micro").begin_array();
        for (const Micro& m : micro) j.begin_object().kv("name", m.name).kv("ms", m.ms).kv("note", m.note).end_object();
        j.end_array().end_object();
        std::printf("%s\n", j.str().c_str());
        return 0;
    }
    std::printf("camo-bench: median milliseconds per stage (one thread), peak resident memory per case, median minor\n"
                "page faults per run (first touches of fresh pages)\n\n");
    std::vector<std::string> cols;
    for (const auto& r : results)
        for (const std::string& k : r.second.order)
            if (std::find(cols.begin(), cols.end(), k) == cols.end()) cols.push_back(k);
    auto width = [](const std::string& k) { return std::max(12, int(k.size())); };
    std::printf("%-8s", "case");
    for (const std::string& k : cols) std::printf(" %*s", width(k), k.c_str());
    std::printf(" %9s %12s\n", "peak MB", "faults/run");
    for (const auto& r : results) {
        std::printf("%-8s", r.first.c_str());
        for (const std::string& k : cols) {
            auto it = r.second.stages.find(k);
            std::printf(" %*.1f", width(k), it == r.second.stages.end() ? 0.0 : it->second);
        }
        std::printf(" %9.1f %12.0f\n", r.second.peak_mb, r.second.faults);
    }
    std::printf("\n");
    for (const Micro& m : micro) std::printf("%-45s %9.3f ms  %s\n", m.name.c_str(), m.ms, m.note.c_str());
    return 0;
}
