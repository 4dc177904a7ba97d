// Image and file I/O for the examples and the CLI (stb_image / stb_image_write). Not part of the
// library: the core in include/camo never touches files.
// SPDX-License-Identifier: MIT
#ifndef CAMO_EXAMPLES_IO_HPP
#define CAMO_EXAMPLES_IO_HPP

#include <camo/image.hpp>

#include <cstdint>
#include <cstdio>
#include <string>

#include <sys/stat.h>
#include <unistd.h>

#include <stb_image.h>
#include <stb_image_write.h>

namespace camo_io {

/// Loads PNG/JPEG/... with its own channel count (1..4; 16-bit files are reduced to 8 bits).
/// On failure returns false and sets `err` to "<path>: <reason>".
inline bool load_image(const std::string& path, camo::Image<std::uint8_t>& out, std::string& err) {
    int w = 0, h = 0, c = 0;
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) {
        err = path + ": cannot open the file for reading";
        return false;
    }
    // the size from the header first: a forged header must not make stb decode gigapixels
    // (camo's pixel limit, Limits::max_pixels, applies before any decoding)
    if (stbi_info_from_file(f, &w, &h, &c)) {
        const camo::Status big = camo::detail::check_dims(path.c_str(), w, h, c, 1);
        if (!big.ok()) {
            std::fclose(f);
            err = big.message();
            return false;
        }
    }
    unsigned char* data = stbi_load_from_file(f, &w, &h, &c, 0);
    std::fclose(f);
    if (!data) {
        const char* why = stbi_failure_reason();
        err = path + ": not a readable image (" + (why ? why : "unknown reason") + ")";
        return false;
    }
    const camo::Status st = camo::detail::check_dims(path.c_str(), w, h, c, 1);
    if (!st.ok()) {
        stbi_image_free(data);
        err = st.message();
        return false;
    }
    out = camo::Image<std::uint8_t>::copy_of(camo::ConstImageView<std::uint8_t>(data, w, h, c));
    stbi_image_free(data);
    return true;
}

/// True if both paths name the same existing file (same device and inode), or are equal strings.
inline bool same_file(const std::string& a, const std::string& b) {
    if (a == b) return true;
    struct stat sa, sb;
    if (::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0) return false;
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

namespace detail {
inline std::string temp_name(const std::string& path) {
    return path + ".tmp" + std::to_string(static_cast<long long>(::getpid()));
}
inline bool commit(const std::string& tmp, const std::string& path, std::string& err) {
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        err = path + ": cannot write the file (rename of the temporary file failed)";
        return false;
    }
    return true;
}
}  // namespace detail

/// Writes a PNG completely or not at all: to a temporary file beside it, then renamed.
inline bool write_png(const std::string& path, const camo::ConstImageView<std::uint8_t>& img, std::string& err) {
    const std::string tmp = detail::temp_name(path);
    const int ok = stbi_write_png(tmp.c_str(), img.width(), img.height(), img.channels(), img.data(),
                                  static_cast<int>(img.stride()));
    if (!ok) {
        std::remove(tmp.c_str());
        err = path + ": cannot write the PNG file (is the directory there and writable?)";
        return false;
    }
    return detail::commit(tmp, path, err);
}

/// Writes a text file completely or not at all.
inline bool write_text(const std::string& path, const std::string& text, std::string& err) {
    const std::string tmp = detail::temp_name(path);
    FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) {
        err = path + ": cannot open the file for writing";
        return false;
    }
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    const bool closed = std::fclose(f) == 0;
    if (!ok || !closed) {
        std::remove(tmp.c_str());
        err = path + ": writing failed (disk full?)";
        return false;
    }
    return detail::commit(tmp, path, err);
}

inline bool make_dir(const std::string& path, std::string& err) {
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) {
        if (S_ISDIR(st.st_mode)) return true;
        err = path + ": exists and is not a directory";
        return false;
    }
    if (::mkdir(path.c_str(), 0755) != 0) {
        err = path + ": cannot create the directory";
        return false;
    }
    return true;
}

}  // namespace camo_io

#endif  // CAMO_EXAMPLES_IO_HPP
