// Image and file I/O for the examples and the CLI (stb_image / stb_image_write). Not part of the
// library: the core in include/camo never touches files.
// SPDX-License-Identifier: MIT
#ifndef CAMO_EXAMPLES_IO_HPP
#define CAMO_EXAMPLES_IO_HPP

#include <camo/image.hpp>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

#include <stb_image.h>
#include <stb_image_write.h>

namespace camo_io {

namespace detail {

inline std::uint32_t be32(const unsigned char* p) {
    return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | std::uint32_t(p[3]);
}

/// PNG structure check before stb sees the bytes: the signature, then chunks of
/// length (< 2^31) + type (letters) + data + CRC, each inside the file, up to IEND. Copies the
/// file to `out` without empty IDAT chunks: they are legal, but stb_image 2.27 then calls
/// memcpy(NULL, ..., 0) (undefined behaviour, found by tests/fuzz/fuzz_load.cpp).
inline bool sanitize_png(const unsigned char* d, std::size_t n, std::vector<unsigned char>& out, std::string& why) {
    out.assign(d, d + 8);
    std::size_t p = 8;
    bool first = true;
    while (true) {
        if (n - p < 12) {
            why = "truncated PNG: the chunk at byte " + std::to_string(p) + " needs 12 bytes, " +
                  std::to_string(n - p) + " are left (no IEND chunk)";
            return false;
        }
        const std::uint32_t len = be32(d + p);
        const unsigned char* type = d + p + 4;
        for (int i = 0; i < 4; ++i)
            if (!((type[i] >= 'A' && type[i] <= 'Z') || (type[i] >= 'a' && type[i] <= 'z'))) {
                why = "corrupt PNG: the chunk at byte " + std::to_string(p) + " has no valid type";
                return false;
            }
        const std::string name(reinterpret_cast<const char*>(type), 4);
        if (len > 0x7FFFFFFFu || std::size_t(len) > n - p - 12) {
            why = "truncated or corrupt PNG: chunk " + name + " at byte " + std::to_string(p) + " says " +
                  std::to_string(len) + " bytes, the file has " + std::to_string(n - p - 12) + " left";
            return false;
        }
        if (first && name != "IHDR") {
            why = "corrupt PNG: the first chunk is " + name + ", not IHDR";
            return false;
        }
        first = false;
        if (!(name == "IDAT" && len == 0)) out.insert(out.end(), d + p, d + p + 12 + len);
        p += 12 + std::size_t(len);
        if (name == "IEND") return true;  // anything after IEND is ignored
    }
}

/// JPEG structure check before stb sees the bytes, for what stb_image 2.27 does not check
/// itself: Huffman tables whose 16 code counts sum past 256 (it writes past its tables:
/// nothings/stb #1289) and scans that use a Huffman table no DHT defined (it decodes with
/// uninitialised tables: "index out of bounds" under UBSan, found by tests/fuzz/fuzz_load.cpp).
/// Walks the markers the way stb does: segments by their length, entropy-coded data after SOS
/// up to the next marker that is not a restart or a stuffed zero.
inline bool check_jpeg(const unsigned char* d, std::size_t n, std::string& why) {
    bool defined[2][4] = {{false, false, false, false}, {false, false, false, false}};
    bool progressive = false;
    std::size_t p = 2;
    while (p < n) {
        if (d[p] != 0xFF) {  // entropy-coded data: on to the next marker
            ++p;
            continue;
        }
        if (p + 1 >= n) break;
        const unsigned char m = d[p + 1];
        if (m == 0xFF) {  // fill byte
            ++p;
            continue;
        }
        if (m == 0x00 || (m >= 0xD0 && m <= 0xD7) || m == 0x01 || m == 0xD8) {
            p += 2;
            continue;
        }
        if (m == 0xD9) return true;  // EOI
        if (p + 4 > n) break;
        const std::size_t len = (std::size_t(d[p + 2]) << 8) | d[p + 3];
        if (len < 2 || len > n - p - 2) {
            why = "truncated or corrupt JPEG: the segment at byte " + std::to_string(p) + " says " + std::to_string(len) +
                  " bytes, the file has " + std::to_string(n - p - 2) + " left";
            return false;
        }
        const unsigned char* s = d + p + 4;
        const std::size_t sl = len - 2;
        if (m == 0xC2 || m == 0xC6 || m == 0xCA || m == 0xCE) progressive = true;
        if (m == 0xC4) {  // DHT: one or more tables
            std::size_t q = 0;
            while (q < sl) {
                if (sl - q < 17) {
                    why = "corrupt JPEG: a Huffman table at byte " + std::to_string(p) + " is cut short";
                    return false;
                }
                const int tc = s[q] >> 4, th = s[q] & 15;
                if (tc > 1 || th > 3) {
                    why = "corrupt JPEG: Huffman table class " + std::to_string(tc) + ", id " + std::to_string(th);
                    return false;
                }
                std::size_t sum = 0;
                for (int i = 1; i <= 16; ++i) sum += s[q + std::size_t(i)];
                if (sum > 256 || sum > sl - q - 17) {
                    why = "corrupt JPEG: a Huffman table at byte " + std::to_string(p) + " has " + std::to_string(sum) +
                          " codes (at most 256, and within its segment)";
                    return false;
                }
                defined[tc][th] = true;
                q += 17 + sum;
            }
        } else if (m == 0xDA) {  // SOS: the tables each component of the scan uses
            if (sl < 1 || sl < 1 + 2 * std::size_t(s[0]) + 3) {
                why = "corrupt JPEG: the scan header at byte " + std::to_string(p) + " is cut short";
                return false;
            }
            const int ns = s[0];
            const int ss = s[1 + 2 * ns];  // spectral selection start: 0 = a DC scan
            for (int c = 0; c < ns; ++c) {
                const int td = s[2 + 2 * c] >> 4, ta = s[2 + 2 * c] & 15;
                const bool need_dc = !progressive || ss == 0, need_ac = !progressive || ss != 0;
                if ((need_dc && (td > 3 || !defined[0][td])) || (need_ac && (ta > 3 || !defined[1][ta]))) {
                    why = "corrupt JPEG: the scan at byte " + std::to_string(p) + " uses a Huffman table no DHT defined";
                    return false;
                }
            }
        }
        p += 2 + len;
    }
    return true;  // no EOI: stb decides (a truncated scan decodes as far as it goes)
}

}  // namespace detail

/// Reads a whole file into memory (at most max_bytes). On failure returns false and sets `err`.
inline bool read_file(const std::string& path, std::vector<unsigned char>& bytes, std::string& err,
                      std::size_t max_bytes = std::size_t(1) << 30) {
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) {
        err = path + ": cannot open the file for reading";
        return false;
    }
    bytes.clear();
    unsigned char buf[1 << 16];
    std::size_t got;
    while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) {
        if (bytes.size() + got > max_bytes) {
            std::fclose(f);
            bytes.clear();
            err = path + ": the file is larger than " + std::to_string(max_bytes >> 20) + " MB";
            return false;
        }
        bytes.insert(bytes.end(), buf, buf + got);
    }
    const bool failed = std::ferror(f) != 0;
    std::fclose(f);
    if (failed) {
        bytes.clear();
        err = path + ": reading failed";
        return false;
    }
    return true;
}

namespace detail {
/// The structure checks of decode_image; on success `data`/`size` name the bytes to decode
/// (possibly `clean`, a repaired copy).
inline bool checked_bytes(const unsigned char*& data, std::size_t& size, const std::string& name,
                          std::vector<unsigned char>& clean, std::string& err) {
    static const unsigned char png_magic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    std::string why;
    if (size >= 8 && std::memcmp(data, png_magic, 8) == 0) {
        if (!sanitize_png(data, size, clean, why)) {
            err = name + ": " + why;
            return false;
        }
        data = clean.data();
        size = clean.size();
    } else if (size >= 2 && data[0] == 0xFF && data[1] == 0xD8) {
        if (!check_jpeg(data, size, why)) {
            err = name + ": " + why;
            return false;
        }
    }
    if (size > std::size_t(0x7FFFFFFF)) {
        err = name + ": the file is too large to decode (over 2 GB)";
        return false;
    }
    return true;
}
}  // namespace detail

/// The size and channel count from an image's header (after the structure checks of
/// decode_image), without decoding the pixels. False (with `err`) if it is not readable.
inline bool image_info(const unsigned char* data, std::size_t size, const std::string& name, int& w, int& h, int& c,
                       std::string& err) {
    std::vector<unsigned char> clean;
    if (!detail::checked_bytes(data, size, name, clean, err)) return false;
    if (!stbi_info_from_memory(data, static_cast<int>(size), &w, &h, &c)) {
        const char* reason = stbi_failure_reason();
        err = name + ": not a readable image (" + (reason ? reason : "unknown reason") + ")";
        return false;
    }
    return true;
}

/// Decodes a PNG, JPEG or BMP held in memory with its own channel count (1..4; 16-bit files are
/// reduced to 8 bits). `name` prefixes the error messages. The structure is checked first (see
/// detail::sanitize_png / check_jpeg) and the size from the header against camo's pixel limit
/// (Limits::max_pixels) before anything is decoded. On failure returns false, leaves `out`
/// untouched and sets `err` to "<name>: <reason>".
inline bool decode_image(const unsigned char* data, std::size_t size, const std::string& name,
                         camo::Image<std::uint8_t>& out, std::string& err) {
    std::vector<unsigned char> clean;
    if (!detail::checked_bytes(data, size, name, clean, err)) return false;
    const int n = static_cast<int>(size);
    int w = 0, h = 0, c = 0;
    // the size from the header first: a forged header must not make stb decode gigapixels
    if (stbi_info_from_memory(data, n, &w, &h, &c)) {
        const camo::Status big = camo::detail::check_dims(name.c_str(), w, h, c, 1);
        if (!big.ok()) {
            err = big.message();
            return false;
        }
    }
    unsigned char* px = stbi_load_from_memory(data, n, &w, &h, &c, 0);
    if (!px) {
        const char* reason = stbi_failure_reason();
        err = name + ": not a readable image (" + (reason ? reason : "unknown reason") + ")";
        return false;
    }
    const camo::Status st = camo::detail::check_dims(name.c_str(), w, h, c, 1);
    if (!st.ok()) {
        stbi_image_free(px);
        err = st.message();
        return false;
    }
    out = camo::Image<std::uint8_t>::copy_of(camo::ConstImageView<std::uint8_t>(px, w, h, c));
    stbi_image_free(px);
    return true;
}

/// Loads a PNG, JPEG or BMP file (see decode_image). On failure returns false and sets `err` to
/// "<path>: <reason>".
inline bool load_image(const std::string& path, camo::Image<std::uint8_t>& out, std::string& err) {
    std::vector<unsigned char> bytes;
    if (!read_file(path, bytes, err)) return false;
    if (bytes.empty()) {
        err = path + ": the file is empty";
        return false;
    }
    return decode_image(bytes.data(), bytes.size(), path, out, err);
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
