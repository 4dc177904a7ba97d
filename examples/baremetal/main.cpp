// camo on a microcontroller: the whole pipeline with pixels in memory, no files, no threads, no
// exceptions, no RTTI, no clock. Cross-compiled for a Cortex-M4 by tools/test_baremetal.sh
// (arm-none-eabi-g++ -mcpu=cortex-m4 -mthumb -Os, newlib-nano) to show that the core builds for
// bare metal and how much code it takes; the same file builds natively (g++), where it also
// runs and checks its result.
//
// A 96x96 background (textured hills under a sky) and a 32x32 figure (a face-like disc with an
// alpha mask) are drawn procedurally into static buffers, camo::camouflage() runs on them, and
// the camouflage image is copied into the static buffer g_output. The FNV-1a hash of g_output,
// the peak heap use and a status code are left in globals a debugger (or the host) can read.
// camo_baremetal_run() (and main()) return 0 when the run succeeded and the result passes its
// checks.
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <string>

namespace {

constexpr int kBgW = 96, kBgH = 96, kFigW = 32, kFigH = 32;

std::uint8_t g_background[kBgW * kBgH * 3];
std::uint8_t g_figure[kFigW * kFigH * 4];

// Deterministic value noise without libm: a hashed lattice, bilinearly blended in integers.
std::uint32_t lattice(int x, int y, std::uint32_t seed) {
    std::uint32_t h = static_cast<std::uint32_t>(x) * 0x8da6b343u ^ static_cast<std::uint32_t>(y) * 0xd8163841u ^ seed;
    h ^= h >> 13;
    h *= 0x85ebca6bu;
    h ^= h >> 16;
    return h & 255u;
}
int noise(int x, int y, int cell, std::uint32_t seed) {
    const int gx = x / cell, gy = y / cell, fx = x % cell, fy = y % cell;
    const int a = static_cast<int>(lattice(gx, gy, seed)), b = static_cast<int>(lattice(gx + 1, gy, seed));
    const int c = static_cast<int>(lattice(gx, gy + 1, seed)), d = static_cast<int>(lattice(gx + 1, gy + 1, seed));
    const int top = a * (cell - fx) + b * fx, bottom = c * (cell - fx) + d * fx;
    return (top * (cell - fy) + bottom * fy) / (cell * cell);  // 0..255
}
std::uint8_t clamp_u8(int v) { return static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v)); }

void draw_scene() {
    for (int y = 0; y < kBgH; ++y)
        for (int x = 0; x < kBgW; ++x) {
            const int ridge = 30 + noise(x, 0, 16, 11u) / 8;
            int r, g, b;
            if (y < ridge) {  // sky: a vertical gradient
                r = 170 + y;
                g = 185 + y;
                b = 215 + y / 2;
            } else {  // hills: two octaves of noise, darker further down
                const int t = noise(x, y, 12, 3u) / 2 + noise(x, y, 4, 5u) / 3 - (y - ridge) / 2;
                r = 60 + t;
                g = 70 + t;
                b = 40 + t / 2;
            }
            std::uint8_t* p = g_background + 3 * (y * kBgW + x);
            p[0] = clamp_u8(r);
            p[1] = clamp_u8(g);
            p[2] = clamp_u8(b);
        }
    for (int y = 0; y < kFigH; ++y)
        for (int x = 0; x < kFigW; ++x) {
            const int dx = 2 * x + 1 - kFigW, dy = 2 * y + 1 - kFigH;  // doubled offsets from the centre
            const int r2 = dx * dx + dy * dy, R = kFigW - 2;
            std::uint8_t* p = g_figure + 4 * (y * kFigW + x);
            const auto eye = [&](int ex, int ey) { return (dx - ex) * (dx - ex) + (dy - ey) * (dy - ey) < 36; };
            int l = 200 - r2 / 16;                         // bright face, darker rim
            if (eye(-9, -6) || eye(9, -6)) l = 30;         // dark eyes
            if (dy > 10 && dx > -10 && dx < 10) l = 90;    // a darker mouth band
            p[0] = clamp_u8(l + 10);
            p[1] = clamp_u8(l);
            p[2] = clamp_u8(l - 20);
            p[3] = r2 <= R * R ? 255 : 0;
        }
}

// Heap accounting: every C++ allocation of the library goes through these.
std::size_t g_heap_now = 0, g_heap_peak = 0;

}  // namespace

// Not inlined: GCC 12 would otherwise see through the size header and warn (array-bounds,
// mismatched-new-delete) about what is a plain malloc/free pair.
__attribute__((noinline)) void* operator new(std::size_t n) {
    void* p = std::malloc(n + sizeof(std::max_align_t));
    if (!p) std::abort();  // no exceptions: out of memory is fatal
    *static_cast<std::size_t*>(p) = n;
    g_heap_now += n;
    if (g_heap_now > g_heap_peak) g_heap_peak = g_heap_now;
    return static_cast<char*>(p) + sizeof(std::max_align_t);
}
__attribute__((noinline)) void operator delete(void* p) noexcept {
    if (!p) return;
    char* base = static_cast<char*>(p) - sizeof(std::max_align_t);
    g_heap_now -= *reinterpret_cast<std::size_t*>(base);
    std::free(base);
}
void operator delete(void* p, std::size_t) noexcept { operator delete(p); }

// Results, readable by a debugger or the host.
extern "C" {
std::uint8_t g_output[kBgW * kBgH * 3];
volatile std::uint32_t g_status = 0xffffffffu;  ///< 0 ok, else camo::Errc, or 100+ a failed check
volatile std::uint32_t g_hash_lo = 0, g_hash_hi = 0;
volatile std::uint32_t g_heap_peak_bytes = 0;
volatile std::uint32_t g_figure_pixels = 0;
char g_error[160] = {0};  ///< the library's message when g_status is a camo::Errc
}

extern "C" int camo_baremetal_run() {
    draw_scene();
    camo::Scene scene(camo::ConstImageView<std::uint8_t>(g_background, kBgW, kBgH, 3));
    camo::Placement at;
    at.x = 40;
    at.y = 62;
    scene.add_figure(camo::ConstImageView<std::uint8_t>(g_figure, kFigW, kFigH, 4), at);

    camo::Options opt;
    opt.difficulty = camo::Difficulty::medium;
    opt.seed = 1;
    opt.synthesis.clusters = 64;              // a small database needs few clusters
    opt.synthesis.patch_size = 5;             // smaller patches: a quarter of the PCA matrices
    opt.synthesis.max_database_rows = 1500;   // and a database that fits a few hundred KB
    // Limits::max_memory_bytes is compared with the library's estimate of the peak, which for this
    // scene is about 27 MB while the measured peak (g_heap_peak_bytes) is about 1.7 MB: the limit
    // has to admit the estimate. (Its default, 4 GiB, is 0 where size_t has 32 bits.)
    opt.context.limits.max_memory_bytes = 32u << 20;

    std::uint32_t status = 0;
    {
        camo::Expected<camo::Result> r = camo::try_camouflage(scene, opt);
        if (!r.ok()) {
            status = static_cast<std::uint32_t>(r.status().code());
            const std::string& m = r.status().message();
            const std::size_t n = m.size() < sizeof g_error - 1 ? m.size() : sizeof g_error - 1;
            for (std::size_t i = 0; i < n; ++i) g_error[i] = m[i];
            g_error[n] = 0;
        } else {
            const camo::Result& res = r.value();
            const std::vector<std::uint8_t>& px = res.image.storage();
            if (res.image.width() != kBgW || res.image.height() != kBgH || px.size() != sizeof g_output) status = 101;
            std::uint64_t h = 1469598103934665603ull;
            std::uint32_t inside = 0, changed = 0, changed_outside = 0;
            for (std::size_t i = 0; i < px.size() && status == 0; ++i) {
                g_output[i] = px[i];
                h = (h ^ px[i]) * 1099511628211ull;
                const bool in = res.answer_key.storage()[i / 3] != 0;
                const bool diff = px[i] != g_background[i];
                if (in && i % 3 == 0) ++inside;
                if (diff && in) ++changed;
                if (diff && !in) ++changed_outside;
            }
            g_hash_lo = static_cast<std::uint32_t>(h);
            g_hash_hi = static_cast<std::uint32_t>(h >> 32);
            g_figure_pixels = inside;
            if (status == 0 && (inside < 300 || inside > 1024)) status = 102;  // the disc is about 700 pixels
            if (status == 0 && changed < inside) status = 103;                // the figure was re-synthesised
            if (status == 0 && changed_outside != 0) status = 104;            // and nothing else changed
        }
    }
    g_heap_peak_bytes = static_cast<std::uint32_t>(g_heap_peak);
    g_status = status;
    return status == 0 ? 0 : 1;
}

// Hosted builds and newlib's own crt0 start here; startup_mps2.cpp calls camo_baremetal_run().
int main() { return camo_baremetal_run(); }

#ifdef CAMO_BAREMETAL_HOST_REPORT
// Native builds (tools/test_baremetal.sh) print what the globals hold.
#include <cstdio>
struct HostReport {
    ~HostReport() {
        if (const char* path = std::getenv("CAMO_BAREMETAL_PPM")) {  // input and output side by side
            if (FILE* f = std::fopen(path, "wb")) {
                std::fprintf(f, "P6\n%d %d\n255\n", 2 * kBgW, kBgH);
                for (int y = 0; y < kBgH; ++y) {
                    std::fwrite(g_background + 3 * y * kBgW, 1, 3 * kBgW, f);
                    std::fwrite(g_output + 3 * y * kBgW, 1, 3 * kBgW, f);
                }
                std::fclose(f);
            }
        }
        if (g_error[0]) std::printf("error: %s\n", g_error);
        std::printf("status: %u\nhash_image: %08x%08x\nfigure_pixels: %u\nheap_peak_bytes: %u\n",
                    static_cast<unsigned>(g_status), static_cast<unsigned>(g_hash_hi), static_cast<unsigned>(g_hash_lo),
                    static_cast<unsigned>(g_figure_pixels), static_cast<unsigned>(g_heap_peak_bytes));
    }
} g_host_report;
#endif
