// camo-peers: camo's kernels against OpenCV's on the same inputs, interleaved in one process
// (this machine is shared and noisy: only ratios within one run mean anything). Built by
// tools/peers_bench.sh where Debian's libopencv-dev is installed; never a dependency of the
// library. Prints one line per kernel: both medians and camo's time over OpenCV's (< 1 = camo is
// faster), with a note on what the two compute.
//   camo-peers [--reps N] [--json]
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

namespace {

double now_ms() {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
}

struct Row {
    std::string kernel, note;
    double camo_ms = 0, cv_ms = 0;
};

/// Runs a and b alternately `reps` times (after one warm-up each) and returns their medians.
void interleave(int reps, const std::function<void()>& a, const std::function<void()>& b, double& ma, double& mb) {
    a();
    b();
    std::vector<double> ta, tb;
    for (int r = 0; r < reps; ++r) {
        double t0 = now_ms();
        a();
        ta.push_back(now_ms() - t0);
        t0 = now_ms();
        b();
        tb.push_back(now_ms() - t0);
    }
    ma = median(ta);
    mb = median(tb);
}

/// A photo-like RGB test image: smooth gradients, blobs and 8-bit noise (fixed seed).
camo::Image<std::uint8_t> test_image(int w, int h, std::uint64_t seed) {
    camo::Image<std::uint8_t> img(w, h, 3);
    camo::detail::Rng rng(seed);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) {
                const double v = 120 + 60 * std::sin(x * (0.011 + 0.004 * c)) * std::cos(y * 0.017) +
                                 40 * std::sin((x + y) * 0.05) + rng.uniform(-20, 20);
                img.at(x, y, c) = static_cast<std::uint8_t>(std::min(255.0, std::max(0.0, v)));
            }
    return img;
}

cv::Mat as_mat(const camo::Image<std::uint8_t>& img) {
    return cv::Mat(img.height(), img.width(), CV_8UC(img.channels()), const_cast<std::uint8_t*>(img.data()));
}

Row colour(int reps, int n) {
    const camo::Image<std::uint8_t> img = test_image(n, n, 1);
    const cv::Mat rgb = as_mat(img);
    cv::Mat rgbf;
    rgb.convertTo(rgbf, CV_32FC3, 1.0 / 255.0);
    cv::Mat lab;
    Row r;
    r.kernel = "colour sRGB -> CIELab " + std::to_string(n) + "^2 (float out)";
    interleave(
        reps, [&] { (void)camo::to_lab(img.cview()).value(); }, [&] { cv::cvtColor(rgbf, lab, cv::COLOR_RGB2Lab); },
        r.camo_ms, r.cv_ms);
    // accuracy of both against the double-precision formula on the same pixels
    const camo::Image<float> mine = camo::to_lab(img.cview()).value();
    double e_camo = 0, e_cv = 0;
    for (int y = 0; y < n; y += 7)
        for (int x = 0; x < n; x += 5) {
            const std::uint8_t* p = img.px(x, y);
            double lin[3];
            for (int c = 0; c < 3; ++c) {
                const double s = p[c] / 255.0;
                lin[c] = s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
            }
            const double Y = 0.2126729 * lin[0] + 0.7151522 * lin[1] + 0.0721750 * lin[2];
            const double L = Y > 216.0 / 24389.0 ? 116.0 * std::cbrt(Y) - 16.0 : Y * 24389.0 / 27.0;
            e_camo = std::max(e_camo, std::fabs(double(mine.at(x, y, 0)) - L));
            e_cv = std::max(e_cv, std::fabs(double(lab.at<cv::Vec3f>(y, x)[0]) - L));
        }
    char note[200];
    std::snprintf(note, sizeof note,
                  "camo from 8-bit, OpenCV from float [0, 1] (its float path); max L* error %.1e vs %.1e", e_camo,
                  e_cv);
    r.note = note;
    return r;
}

Row colour_fast(int reps, int n) {
    const camo::Image<std::uint8_t> img = test_image(n, n, 1);
    const cv::Mat rgb = as_mat(img);
    cv::Mat rgbf;
    rgb.convertTo(rgbf, CV_32FC3, 1.0 / 255.0);
    cv::Mat lab;
    Row r;
    r.kernel = "colour sRGB -> CIELab " + std::to_string(n) + "^2 (float path: to_lab_fast)";
    camo::Image<float> fast(n, n, 3);  // (both write into an output they reuse)
    interleave(
        reps, [&] { (void)camo::to_lab_fast(img.cview(), fast.view()); },
        [&] { cv::cvtColor(rgbf, lab, cv::COLOR_RGB2Lab); }, r.camo_ms, r.cv_ms);
    const camo::Image<float> exact = camo::to_lab(img.cview()).value();
    double e_fast = 0, e_cv = 0;
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            e_fast = std::max(e_fast, std::fabs(double(fast.at(x, y, 0)) - double(exact.at(x, y, 0))));
            e_cv = std::max(e_cv, std::fabs(double(lab.at<cv::Vec3f>(y, x)[0]) - double(exact.at(x, y, 0))));
        }
    char note[200];
    std::snprintf(note, sizeof note,
                  "camo single precision from 8-bit into its buffer, OpenCV from float [0, 1]; max L* off to_lab's %.1e vs %.1e",
                  e_fast, e_cv);
    r.note = note;
    return r;
}

Row colour_u8(int reps, int n) {
    const camo::Image<std::uint8_t> img = test_image(n, n, 2);
    const cv::Mat rgb = as_mat(img);
    cv::Mat lab;
    Row r;
    r.kernel = "colour sRGB -> CIELab " + std::to_string(n) + "^2 (OpenCV 8-bit out)";
    interleave(
        reps, [&] { (void)camo::to_lab(img.cview()).value(); }, [&] { cv::cvtColor(rgb, lab, cv::COLOR_RGB2Lab); },
        r.camo_ms, r.cv_ms);
    r.note = "OpenCV's 8-bit path: integer tables, Lab rounded to 8 bits (camo keeps float)";
    return r;
}

Row poisson(int reps, int n, int radius, camo::PoissonSolver solver = camo::PoissonSolver::ssor) {
    const camo::Image<std::uint8_t> bg = test_image(n, n, 3), fig = test_image(n, n, 4);
    camo::Mask mask(n, n, 1, 0);
    const int c = n / 2;
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) mask.at(x, y) = (x - c) * (x - c) + (y - c) * (y - c) < radius * radius ? 255 : 0;
    const cv::Mat dst = as_mat(bg), src = as_mat(fig), m = as_mat(mask);
    cv::Mat out;
    // seamlessClone centres the mask's bounding box at `p`: the same place as camo's
    const camo::Rect b = camo::mask_bbox(mask.cview());
    const cv::Point p(b.x + b.w / 2, b.y + b.h / 2);
    Row r;
    const bool mg = solver == camo::PoissonSolver::multigrid;
    r.kernel = "poisson clone, disc r " + std::to_string(radius) + " in " + std::to_string(n) + "^2" + (mg ? ", multigrid" : "");
    camo::PoissonOptions po;
    po.solver = solver;
    interleave(
        reps, [&] { (void)camo::poisson_clone(bg.cview(), fig.cview(), mask.cview(), po).value(); },
        [&] { cv::seamlessClone(src, dst, m, p, out, cv::NORMAL_CLONE); }, r.camo_ms, r.cv_ms);
    r.note = mg ? "camo: multigrid-preconditioned CG to 1e-6 (PoissonSolver::multigrid)"
                : "camo: SSOR-PCG to 1e-6 on the mask, 3 channels together; OpenCV: NORMAL_CLONE (DST solver on the box)";
    return r;
}

std::vector<float> rows_data(std::size_t rows, int dim, std::uint64_t seed) {
    // clustered rows, as patch features are: 64 centres, spread
    camo::detail::Rng rng(seed);
    std::vector<float> centres(64 * std::size_t(dim)), data(rows * std::size_t(dim));
    for (float& v : centres) v = float(rng.uniform(-10, 10));
    for (std::size_t i = 0; i < rows; ++i) {
        const std::size_t k = std::size_t(rng.below(64));
        for (int j = 0; j < dim; ++j)
            data[i * std::size_t(dim) + std::size_t(j)] =
                centres[k * std::size_t(dim) + std::size_t(j)] + float(rng.uniform(-3, 3));
    }
    return data;
}

Row kmeans(int reps, std::size_t rows, int dim, int k, int candidates) {
    const std::vector<float> data = rows_data(rows, dim, 5);
    const cv::Mat m(int(rows), dim, CV_32F, const_cast<float*>(data.data()));
    camo::detail::KMeansOptions o;
    o.k = k;
    o.max_iterations = 10;
    o.tolerance = 0;
    o.seed_candidates = candidates;
    double camo_obj = 0, cv_obj = 0;
    Row r;
    r.kernel = "k-means " + std::to_string(rows) + " x " + std::to_string(dim) + ", k = " + std::to_string(k) +
               (candidates > 1 ? ", greedy " + std::to_string(candidates) : "");
    interleave(
        reps,
        [&] {
            const camo::detail::KMeans km = camo::detail::kmeans(data.data(), rows, dim, o).value();
            camo_obj = km.objective_history.back();
        },
        [&] {
            cv::Mat labels, centres;
            cv::setRNGSeed(1);
            cv_obj = cv::kmeans(m, k, labels, cv::TermCriteria(cv::TermCriteria::MAX_ITER, 10, 0), 1,
                                cv::KMEANS_PP_CENTERS, centres);
        },
        r.camo_ms, r.cv_ms);
    char note[200];
    std::snprintf(note, sizeof note,
                  "k-means++ (camo: best of %d draws per seed; OpenCV: of 3) then 10 Lloyd iterations each; "
                  "objective camo / OpenCV %.4f",
                  candidates, camo_obj / cv_obj);
    r.note = note;
    return r;
}

Row pca_fit(int reps, std::size_t rows, int dim) {
    const std::vector<float> data = rows_data(rows, dim, 6);
    const cv::Mat m(int(rows), dim, CV_32F, const_cast<float*>(data.data()));
    int kept = 0, cv_kept = 0;
    Row r;
    r.kernel = "PCA fit " + std::to_string(rows) + " x " + std::to_string(dim) + ", 80% energy";
    interleave(
        reps, [&] { kept = camo::detail::fit_pca(data.data(), rows, dim, 0.8).value().components; },
        [&] {
            cv::PCA p(m, cv::noArray(), cv::PCA::DATA_AS_ROW, 0.8);
            cv_kept = p.eigenvectors.rows;
        },
        r.camo_ms, r.cv_ms);
    r.note = "components kept: camo " + std::to_string(kept) + ", OpenCV " + std::to_string(cv_kept);
    return r;
}

Row pca_project(int reps, std::size_t rows, int dim) {
    const std::vector<float> data = rows_data(rows, dim, 7);
    const cv::Mat m(int(rows), dim, CV_32F, const_cast<float*>(data.data()));
    const camo::detail::Pca pc = camo::detail::fit_pca(data.data(), rows, dim, 0.8).value();
    cv::PCA p(m, cv::noArray(), cv::PCA::DATA_AS_ROW, pc.components);
    std::vector<float> out(rows * std::size_t(pc.components));
    cv::Mat proj;
    Row r;
    r.kernel = "PCA project " + std::to_string(rows) + " x " + std::to_string(dim) + " -> " +
               std::to_string(pc.components);
    interleave(
        reps,
        [&] {
            for (std::size_t i = 0; i < rows; ++i)
                pc.project(data.data() + i * std::size_t(dim), out.data() + i * std::size_t(pc.components));
        },
        [&] { p.project(m, proj); }, r.camo_ms, r.cv_ms);
    r.note = "camo's Pca::project row by row (double sums); OpenCV one GEMM";
    return r;
}

Row segments(int reps, int n) {
    const camo::Image<std::uint8_t> img = test_image(n, n, 8);
    const camo::Image<float> L = camo::to_luminance(img.cview()).value();
    const cv::Mat Lm(n, n, CV_32F, const_cast<float*>(L.data()));
    const camo::Quantization q = camo::fit_quantization(L.cview(), {}, 5).value();
    std::size_t camo_n = 0;
    int cv_n = 0;
    Row r;
    r.kernel = "quantize + segment " + std::to_string(n) + "^2, 5 levels";
    camo::SegmentOptions so;
    so.min_segment_fraction = 0;
    so.min_segment_pixels = 0;  // (no merging: OpenCV has none)
    interleave(
        reps, [&] { camo_n = camo::segment(L.cview(), {}, so).value().size(); },
        [&] {
            // the same steps: Gaussian pre-smoothing (sigma 1), 5 levels, the 4-connected
            // components of each level
            cv::Mat s, lv(n, n, CV_8U), cc;
            cv::GaussianBlur(Lm, s, cv::Size(7, 7), 1.0, 1.0, cv::BORDER_REPLICATE);
            for (int y = 0; y < n; ++y) {
                const float* a = s.ptr<float>(y);
                std::uint8_t* o = lv.ptr<std::uint8_t>(y);
                for (int x = 0; x < n; ++x) o[x] = std::uint8_t(q.level_of(a[x]));
            }
            cv_n = 0;
            for (int l = 0; l < 5; ++l) cv_n += cv::connectedComponents(lv == l, cc, 4, CV_32S) - 1;
        },
        r.camo_ms, r.cv_ms);
    r.note = "segments: camo " + std::to_string(camo_n) + ", OpenCV " + std::to_string(cv_n) +
             " (GaussianBlur, a level per pixel, connectedComponents per level)";
    return r;
}

}  // namespace

int main(int argc, char** argv) {
    int reps = 7;
    bool json = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--json")) json = true;
        else {
            std::fprintf(stderr, "usage: camo-peers [--reps N] [--json]\n");
            return 2;
        }
    }
    cv::setNumThreads(1);  // (camo's kernels run on one thread here too)
    std::vector<Row> rows;
    rows.push_back(colour(reps, 1024));
    rows.push_back(colour(reps, 2048));
    rows.push_back(colour_fast(reps, 1024));
    rows.push_back(colour_fast(reps, 2048));
    rows.push_back(colour_u8(reps, 2048));
    rows.push_back(poisson(reps, 512, 100));
    rows.push_back(poisson(reps, 1024, 250));
    rows.push_back(poisson(reps, 512, 100, camo::PoissonSolver::multigrid));
    rows.push_back(poisson(reps, 1024, 250, camo::PoissonSolver::multigrid));
    rows.push_back(kmeans(std::max(1, reps / 2), 24000, 16, 1000, 1));
    rows.push_back(kmeans(std::max(1, reps / 2), 24000, 16, 1000, 3));
    rows.push_back(pca_fit(reps, 24000, 49));
    rows.push_back(pca_project(reps, 24000, 49));
    rows.push_back(segments(reps, 1024));
    if (json) {
        std::printf("[\n");
        for (std::size_t i = 0; i < rows.size(); ++i)
            std::printf("  {\"kernel\": \"%s\", \"camo_ms\": %.3f, \"opencv_ms\": %.3f, \"ratio\": %.3f}%s\n",
                        rows[i].kernel.c_str(), rows[i].camo_ms, rows[i].cv_ms,
                        rows[i].cv_ms > 0 ? rows[i].camo_ms / rows[i].cv_ms : 0.0, i + 1 < rows.size() ? "," : "");
        std::printf("]\n");
        return 0;
    }
    std::printf("camo-peers: median ms over %d interleaved runs, one thread, OpenCV %s\n\n", reps, CV_VERSION);
    std::printf("%-46s %10s %10s %8s  %s\n", "kernel", "camo", "OpenCV", "ratio", "note");
    for (const Row& r : rows)
        std::printf("%-46s %10.2f %10.2f %7.2fx  %s\n", r.kernel.c_str(), r.camo_ms, r.cv_ms,
                    r.cv_ms > 0 ? r.camo_ms / r.cv_ms : 0.0, r.note.c_str());
    return 0;
}
