// libFuzzer harness: the CLI's image loading (examples/io.hpp camo_io::load_image, stb_image) on
// mutated PNG and JPEG bytes, followed by what the CLI does with a loaded image (binarize as a
// mask, to_lab / to_luminance as a background or figure). load_image only reads from a path, so
// the bytes go to an in-memory file (memfd) opened through /proc/self/fd.
// Build and run: tools/test_fuzz.sh.
#include <camo/camo.hpp>

#include "io.hpp"

#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cstring>
#include <string>

#include <sys/mman.h>
#include <unistd.h>

namespace {

int memfd() {
    static const int fd = ::memfd_create("fuzz_load", 0u);
    return fd;
}

bool is_png(const std::uint8_t* d, std::size_t n) {
    static const std::uint8_t magic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    return n >= 8 && std::memcmp(d, magic, 8) == 0;
}
bool is_jpeg(const std::uint8_t* d, std::size_t n) { return n >= 2 && d[0] == 0xFF && d[1] == 0xD8; }

const bool run_all = [] {
    const char* e = std::getenv("CAMO_FUZZ_ALL");
    return e && e[0] == '1' && e[1] == '\0';
}();

[[noreturn]] void bug(const std::string& what) {
    std::fprintf(stderr, "fuzz_load: %s\n", what.c_str());
    std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    // Bounded runs (the test command) fuzz PNG and JPEG, the formats the issue names. The loader
    // checks their structure before stb_image decodes them (camo_io::detail::sanitize_png /
    // check_jpeg): that is what keeps stb 2.27's known bugs on those paths away (regressions
    // load/stb-*). BMP, the third format the CLI reads, is fuzzed with CAMO_FUZZ_ALL=1 only:
    // stb decodes forged BMPs slowly under the sanitizers.
    if (!run_all && !is_png(data, size) && !is_jpeg(data, size)) return 0;
    // Images the loader accepts by size but that take seconds to decode under the sanitizers
    // (a forged 8000x8000 BMP) only cost fuzzing time: above 4 Mpx they are skipped here (the
    // loader's own size check runs on the header, before decoding).
    {
        int w = 0, h = 0, c = 0;
        std::string why;
        if (camo_io::image_info(data, size, "input", w, h, c, why) && double(w) * double(h) > 4e6) return 0;
    }
    const int fd = memfd();
    if (fd < 0) bug("memfd_create failed");
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) bug("memfd write failed");
    const std::string path = "/proc/self/fd/" + std::to_string(fd);
    camo::Image<std::uint8_t> img;
    std::string err;
    if (!camo_io::load_image(path, img, err)) {
        if (err.empty()) bug("load_image failed without a message");
        if (!img.empty()) bug("load_image failed but filled the image");
        return 0;
    }
    if (img.empty() || img.channels() < 1 || img.channels() > 4) bug("load_image returned a bad image");
    if (img.storage().size() != img.pixel_count() * std::size_t(img.channels())) bug("image storage size");
    // what the CLI does next (bounded: big decoded images are only checked, not converted)
    if (img.pixel_count() <= 128 * 128) {
        camo::Expected<camo::Mask> m = camo::binarize(img.cview(), 0);
        if (!m.ok() || m.value().width() != img.width()) bug("binarize failed on a loaded image");
        camo::Expected<camo::Image<float>> lab = camo::to_lab(img.cview());
        if (!lab.ok()) bug("to_lab failed on a loaded image: " + lab.status().message());
        for (float v : lab.value().storage())
            if (!(v >= -200.0f && v <= 200.0f)) bug("to_lab gave a non-finite or absurd value");
        camo::Expected<camo::Image<float>> L = camo::to_luminance(img.cview());
        if (!L.ok()) bug("to_luminance failed on a loaded image: " + L.status().message());
        for (float v : L.value().storage())
            if (!(v >= 0.0f && v <= 100.0001f)) bug("to_luminance gave a value outside [0, 100]");
    }
    return 0;
}
