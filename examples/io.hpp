// Image and file I/O for the examples and the CLI (stb_image / stb_image_write). Not part of the
// library: the core in include/camo never touches files.
// SPDX-License-Identifier: MIT
#ifndef CAMO_EXAMPLES_IO_HPP
#define CAMO_EXAMPLES_IO_HPP

#include <camo/image.hpp>

#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include <climits>
#include <fcntl.h>
#include <sys/random.h>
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
/// up to the next marker that is not a restart or a stuffed zero. At most max_jpeg_scans scans.
constexpr int max_jpeg_scans = 256;

inline bool check_jpeg(const unsigned char* d, std::size_t n, std::string& why) {
    bool defined[2][4] = {{false, false, false, false}, {false, false, false, false}};
    bool progressive = false;
    int scans = 0;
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
        if (m == 0xDA && ++scans > max_jpeg_scans) {  // stb re-decodes per scan: 12,000 scans took 24 s
            why = "corrupt JPEG: more than " + std::to_string(max_jpeg_scans) +
                  " scans (a real progressive JPEG has about 10; this one would take minutes to decode)";
            return false;
        }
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

/// The largest file worth reading for an image within `lim`: 8 bytes a pixel (16-bit RGBA,
/// stored uncompressed) plus 16 MB for the container.
inline std::size_t read_cap(const camo::Limits& lim = camo::Limits()) {
    const std::size_t slack = std::size_t(16) << 20;
    const std::size_t maxs = static_cast<std::size_t>(-1);
    if (lim.max_pixels > (maxs - slack) / 8) return maxs;
    return lim.max_pixels * 8 + slack;
}

/// What kind of file a mode is, for messages ("a directory", "a FIFO", ...).
inline const char* file_kind(mode_t m) {
    if (S_ISDIR(m)) return "a directory";
    if (S_ISFIFO(m)) return "a FIFO (named pipe)";
    if (S_ISCHR(m)) return "a character device";
    if (S_ISBLK(m)) return "a block device";
    if (S_ISSOCK(m)) return "a socket";
    if (S_ISREG(m)) return "a regular file";
    return "not a regular file";
}

/// Reads a whole regular file into memory (at most max_bytes, by default read_cap()). FIFOs,
/// devices and directories are refused without reading (a FIFO without a writer would block,
/// /dev/zero never ends). On failure returns false and sets `err` ("<path>: <reason>").
inline bool read_file(const std::string& path, std::vector<unsigned char>& bytes, std::string& err,
                      std::size_t max_bytes = read_cap()) {
    bytes.clear();
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    if (fd < 0) {
        err = path + ": cannot open the file for reading: " + std::strerror(errno);
        return false;
    }
    struct stat st;
    if (::fstat(fd, &st) != 0) {
        err = path + ": cannot read the file: " + std::strerror(errno);
        ::close(fd);
        return false;
    }
    if (!S_ISREG(st.st_mode)) {
        err = path + ": is " + file_kind(st.st_mode) + ", not a regular file: give an image file";
        ::close(fd);
        return false;
    }
    if (st.st_size > 0 && static_cast<unsigned long long>(st.st_size) > max_bytes) {
        err = path + ": the file has " + std::to_string(static_cast<long long>(st.st_size) >> 20) +
              " MB, more than any image within the pixel limit needs (" + std::to_string(max_bytes >> 20) + " MB)";
        ::close(fd);
        return false;
    }
    const int flags = ::fcntl(fd, F_GETFL);
    if (flags >= 0) (void)::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
    if (st.st_size > 0) bytes.reserve(static_cast<std::size_t>(st.st_size));
    unsigned char buf[1 << 16];
    while (true) {
        const ssize_t got = ::read(fd, buf, sizeof buf);
        if (got < 0) {
            if (errno == EINTR) continue;
            err = path + ": reading failed: " + std::strerror(errno);
            ::close(fd);
            bytes.clear();
            return false;
        }
        if (got == 0) break;
        if (bytes.size() + static_cast<std::size_t>(got) > max_bytes) {  // (a file that grows while read)
            ::close(fd);
            bytes.clear();
            err = path + ": the file is larger than " + std::to_string(max_bytes >> 20) + " MB";
            return false;
        }
        bytes.insert(bytes.end(), buf, buf + got);
    }
    ::close(fd);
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
        bool truncated_jpeg = size >= 2 && data[0] == 0xFF && data[1] == 0xD8;
        for (std::size_t i = 0; truncated_jpeg && i + 1 < size; ++i)
            if (data[i] == 0xFF && data[i + 1] == 0xD9) truncated_jpeg = false;
        err = name + ": " + (truncated_jpeg ? "truncated JPEG (no end-of-image marker): " : "") +
              "not a readable image (" + (reason ? reason : "unknown reason") + ")";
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

// ---------------------------------------------------------------------------------------------
// Writing outputs: nothing lost, nothing overwritten.
//  * A regular file (or a path that does not exist yet) is written to a temporary file in the
//    same directory, created exclusively (O_CREAT|O_EXCL|O_NOFOLLOW, a random 16-character name,
//    so it fits NAME_MAX beside any valid target name), written with checked write() calls,
//    fsync'ed and closed (checked), then renamed over the target. A symbolic link to a regular
//    file keeps the link: the file it points to is replaced. The new file's mode is the old
//    file's, or 0666 minus the umask.
//  * A character device or a FIFO (/dev/null, /dev/stdout, a pipe) is written straight into,
//    never replaced; a FIFO without a reader is refused (it would block). "-" is stdout.
//    Directories, block devices, sockets and dangling links are refused.
//  * An OutputBatch writes every regular output to its temporary file first, then the streams,
//    then renames: a failure (ENOSPC, EFBIG, ...) anywhere leaves no output and no temporary file.
//  * install_signal_handlers(): SIGINT, SIGTERM and SIGXFSZ remove the temporary files (and a
//    directory the batch created) and exit 128 + the signal (130, 143, 153). SIGXFSZ raised by
//    our own write past `ulimit -f` turns into EFBIG for that write instead. SIGPIPE is ignored:
//    a closed pipe is EPIPE, an output error.

namespace detail {

/// The files to remove on a signal: fixed storage, read by the signal handler.
struct CleanupRegistry {
    static constexpr int n = 64;
    char path[n][PATH_MAX];
    volatile std::sig_atomic_t used[n];
    char dir[PATH_MAX];
    volatile std::sig_atomic_t dir_used;
    volatile std::sig_atomic_t in_write;
    volatile std::sig_atomic_t xfsz;
};
inline CleanupRegistry g_cleanup;  // zero-initialised

inline void remove_registered() {  // async-signal-safe
    for (int i = 0; i < CleanupRegistry::n; ++i)
        if (g_cleanup.used[i]) {
            ::unlink(g_cleanup.path[i]);
            g_cleanup.used[i] = 0;
        }
    if (g_cleanup.dir_used) {
        ::rmdir(g_cleanup.dir);
        g_cleanup.dir_used = 0;
    }
}

inline void on_signal(int sig) {
    if (sig == SIGXFSZ && g_cleanup.in_write) {  // our write went past the file size limit: EFBIG
        g_cleanup.xfsz = 1;
        return;
    }
    remove_registered();
    ::_exit(128 + sig);
}

/// Blocks the cleanup signals while a registry entry and the file it names change together.
struct SignalBlock {
    sigset_t old;
    SignalBlock() {
        sigset_t s;
        sigemptyset(&s);
        sigaddset(&s, SIGINT);
        sigaddset(&s, SIGTERM);
        sigaddset(&s, SIGXFSZ);
        sigprocmask(SIG_BLOCK, &s, &old);
    }
    ~SignalBlock() { sigprocmask(SIG_SETMASK, &old, nullptr); }
    SignalBlock(const SignalBlock&) = delete;
    SignalBlock& operator=(const SignalBlock&) = delete;
};

inline int register_temp(const std::string& p) {  // with the signals blocked
    if (p.size() >= PATH_MAX) return -1;
    for (int i = 0; i < CleanupRegistry::n; ++i)
        if (!g_cleanup.used[i]) {
            std::memcpy(g_cleanup.path[i], p.c_str(), p.size() + 1);
            g_cleanup.used[i] = 1;
            return i;
        }
    return -1;
}

inline std::uint64_t random_u64() {
    std::uint64_t v = 0;
    if (::getrandom(&v, sizeof v, GRND_NONBLOCK) == static_cast<ssize_t>(sizeof v)) return v;
    static std::uint64_t counter = 0;  // fallback: time, pid and a counter, mixed (splitmix64)
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    v = static_cast<std::uint64_t>(ts.tv_nsec) ^ (static_cast<std::uint64_t>(ts.tv_sec) << 30) ^
        (static_cast<std::uint64_t>(::getpid()) << 48) ^ (++counter * 0x9E3779B97F4A7C15ull);
    v = (v ^ (v >> 30)) * 0xBF58476D1CE4E5B9ull;
    v = (v ^ (v >> 27)) * 0x94D049BB133111EBull;
    return v ^ (v >> 31);
}

inline mode_t current_umask() {
    static const mode_t m = [] {
        const mode_t u = ::umask(022);
        ::umask(u);
        return u;
    }();
    return m;
}

inline std::string dir_of(const std::string& p) {
    const std::size_t slash = p.find_last_of('/');
    if (slash == std::string::npos) return ".";
    if (slash == 0) return "/";
    return p.substr(0, slash);
}
inline std::string base_of(const std::string& p) {
    const std::size_t slash = p.find_last_of('/');
    return slash == std::string::npos ? p : p.substr(slash + 1);
}

inline std::string os_error(int e) {
    std::string s = std::strerror(e);
    if (e == EFBIG) s += " (the file size limit, ulimit -f)";
    return s;
}

/// write() until done; false with `e` = errno on an error.
inline bool write_all(int fd, const unsigned char* p, std::size_t n, int& e) {
    g_cleanup.xfsz = 0;
    g_cleanup.in_write = 1;
    bool ok = true;
    while (n > 0) {
        const ssize_t k = ::write(fd, p, n < (std::size_t(1) << 30) ? n : (std::size_t(1) << 30));
        if (k < 0) {
            if (errno == EINTR && !g_cleanup.xfsz) continue;
            e = g_cleanup.xfsz ? EFBIG : errno;
            ok = false;
            break;
        }
        if (k == 0) {
            e = EIO;
            ok = false;
            break;
        }
        p += k;
        n -= static_cast<std::size_t>(k);
    }
    g_cleanup.in_write = 0;
    return ok;
}

inline void png_to_vector(void* ctx, void* data, int size) {
    std::vector<unsigned char>& v = *static_cast<std::vector<unsigned char>*>(ctx);
    const unsigned char* p = static_cast<const unsigned char*>(data);
    v.insert(v.end(), p, p + size);
}

}  // namespace detail

/// Installs the signal handlers described above (once, at the start of main()).
inline void install_signal_handlers() {
    struct sigaction sa;
    std::memset(&sa, 0, sizeof sa);
    sa.sa_handler = detail::on_signal;
    sigemptyset(&sa.sa_mask);
    sigaddset(&sa.sa_mask, SIGINT);
    sigaddset(&sa.sa_mask, SIGTERM);
    sigaddset(&sa.sa_mask, SIGXFSZ);
    sa.sa_flags = 0;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGXFSZ, &sa, nullptr);
    std::signal(SIGPIPE, SIG_IGN);
    (void)detail::current_umask();
}

/// Encodes an image as PNG into memory. False (with `err`) if stb_image_write fails.
inline bool encode_png(const camo::ConstImageView<std::uint8_t>& img, std::vector<unsigned char>& out,
                       const std::string& name, std::string& err) {
    out.clear();
    if (img.empty() || !stbi_write_png_to_func(detail::png_to_vector, &out, img.width(), img.height(), img.channels(),
                                               img.data(), static_cast<int>(img.stride()))) {
        err = name + ": cannot encode the PNG image";
        return false;
    }
    return true;
}

/// How an output path will be written (see the top of this section).
struct OutputTarget {
    enum Kind { file, stream, standard_output };
    std::string path;      ///< as given
    std::string resolved;  ///< file: the path the file is renamed to (symbolic links resolved)
    Kind kind = file;
    bool exists = false;
    mode_t mode = 0666;
};

/// The checks before any work: the parent directory exists and can be written, the target is
/// a regular file, a new name, a character device, a FIFO or "-". False (with `err`) if not.
inline bool check_output(const std::string& path, OutputTarget& t, std::string& err) {
    t = OutputTarget();
    t.path = path;
    if (path == "-") {
        t.kind = OutputTarget::standard_output;
        return true;
    }
    if (path.empty() || path.back() == '/') {
        err = (path.empty() ? std::string("''") : path) + ": is not a file name";
        return false;
    }
    struct stat ls, st;
    std::string target = path;
    if (::lstat(path.c_str(), &ls) == 0) {
        if (::stat(path.c_str(), &st) != 0) {
            err = path + ": is a symbolic link to a missing file (" + std::strerror(errno) + "): refusing to create it";
            return false;
        }
        if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
            if (::access(path.c_str(), W_OK) != 0) {
                err = path + ": cannot write to " + file_kind(st.st_mode) + ": " + std::strerror(errno);
                return false;
            }
            t.kind = OutputTarget::stream;
            t.exists = true;
            return true;
        }
        if (!S_ISREG(st.st_mode)) {
            err = path + ": is " + file_kind(st.st_mode) + ": refusing to write an output there";
            return false;
        }
        if (S_ISLNK(ls.st_mode)) {  // replace the file the link points to, keep the link
            char buf[PATH_MAX];
            if (!::realpath(path.c_str(), buf)) {
                err = path + ": cannot resolve the symbolic link: " + std::strerror(errno);
                return false;
            }
            target = buf;
        }
        t.exists = true;
        t.mode = st.st_mode & 07777;
    } else if (errno != ENOENT) {
        err = path + ": cannot use the path: " + std::strerror(errno);
        return false;
    } else {
        t.mode = 0666 & ~detail::current_umask();
    }
    const std::string dir = detail::dir_of(target);
    struct stat ds;
    if (::stat(dir.c_str(), &ds) != 0) {
        err = path + ": the directory " + dir + " is not there (" + std::strerror(errno) + ")";
        return false;
    }
    if (!S_ISDIR(ds.st_mode)) {
        err = path + ": " + dir + " is not a directory";
        return false;
    }
    if (::access(dir.c_str(), W_OK | X_OK) != 0) {
        err = path + ": cannot write in the directory " + dir + ": " + std::strerror(errno);
        return false;
    }
    if (detail::base_of(target).size() > NAME_MAX) {
        err = path + ": the file name has " + std::to_string(detail::base_of(target).size()) + " bytes, more than " +
              std::to_string(NAME_MAX) + " (NAME_MAX)";
        return false;
    }
    t.resolved = target;
    return true;
}

/// Writes a set of outputs completely or not at all (see the top of this section).
class OutputBatch {
public:
    OutputBatch() = default;
    OutputBatch(const OutputBatch&) = delete;
    OutputBatch& operator=(const OutputBatch&) = delete;
    ~OutputBatch() { abort(); }

    /// Creates `dir` (if it is not there) for outputs added later; removed again on abort.
    bool make_dir(const std::string& dir, std::string& err) {
        struct stat st;
        if (::stat(dir.c_str(), &st) == 0) {
            if (S_ISDIR(st.st_mode)) return true;
            err = dir + ": exists and is not a directory";
            return false;
        }
        if (dir.size() >= PATH_MAX) {
            err = dir + ": the path is too long";
            return false;
        }
        detail::SignalBlock block;
        if (::mkdir(dir.c_str(), 0777) != 0) {
            err = dir + ": cannot create the directory: " + std::strerror(errno);
            return false;
        }
        if (!detail::g_cleanup.dir_used) {
            std::memcpy(detail::g_cleanup.dir, dir.c_str(), dir.size() + 1);
            detail::g_cleanup.dir_used = 1;
            created_dir_ = dir;
        }
        return true;
    }

    /// A regular target is written to its temporary file now; a stream when commit() runs.
    bool add(const std::string& path, std::vector<unsigned char> bytes, std::string& err) {
        OutputTarget t;
        if (!check_output(path, t, err)) return false;
        Item it;
        it.target = t;
        if (t.kind != OutputTarget::file) {
            it.bytes = std::move(bytes);
            items_.push_back(std::move(it));
            return true;
        }
        const std::string dir = detail::dir_of(t.resolved);
        int fd = -1;
        {
            detail::SignalBlock block;
            for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
                static const char digits[] = "abcdefghijklmnopqrstuvwxyz0123456789";
                std::uint64_t r = detail::random_u64();
                std::string name = ".camo-";
                for (int i = 0; i < 10; ++i, r /= 36) name += digits[r % 36];
                it.temp = dir + "/" + name;
                fd = ::open(it.temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY, 0600);
                if (fd < 0 && errno != EEXIST) break;
            }
            if (fd < 0) {
                err = path + ": cannot create a temporary file in " + dir + ": " + std::strerror(errno);
                return false;
            }
            it.slot = detail::register_temp(it.temp);
        }
        if (it.slot < 0) {
            ::close(fd);
            ::unlink(it.temp.c_str());
            err = path + ": too many outputs";
            return false;
        }
        int e = 0;
        bool ok = ::fchmod(fd, t.mode) == 0 || (e = errno, false);
        ok = ok && detail::write_all(fd, bytes.data(), bytes.size(), e);
        // test hook (tools/test_cli.sh): a signal right after a temporary file is written
        if (ok && std::getenv("CAMO_CLI_TEST_RAISE")) ::raise(std::atoi(std::getenv("CAMO_CLI_TEST_RAISE")));
        ok = ok && (::fsync(fd) == 0 || (e = errno, false));
        const bool closed = ::close(fd) == 0;
        if (ok && !closed) e = errno;
        if (!ok || !closed) {
            drop(it);
            err = path + ": cannot write the file: " + detail::os_error(e);
            return false;
        }
        items_.push_back(std::move(it));
        return true;
    }

    /// Writes the streams, then renames every temporary file over its target.
    bool commit(std::string& err) {
        for (Item& it : items_) {
            if (it.target.kind == OutputTarget::file) continue;
            int fd = 1;
            if (it.target.kind == OutputTarget::stream) {
                fd = ::open(it.target.path.c_str(), O_WRONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
                if (fd < 0) {
                    err = it.target.path + ": cannot open for writing: " +
                          (errno == ENXIO ? std::string("the FIFO has no reader") : std::string(std::strerror(errno)));
                    abort();
                    return false;
                }
                const int flags = ::fcntl(fd, F_GETFL);
                if (flags >= 0) (void)::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
            }
            int e = 0;
            bool ok = detail::write_all(fd, it.bytes.data(), it.bytes.size(), e);
            if (fd != 1) {
                if (::close(fd) != 0 && ok) {
                    ok = false;
                    e = errno;
                }
            }
            if (!ok) {
                err = (it.target.kind == OutputTarget::standard_output ? std::string("standard output") : it.target.path) +
                      ": writing failed: " + detail::os_error(e);
                abort();
                return false;
            }
        }
        for (Item& it : items_) {
            if (it.target.kind != OutputTarget::file) continue;
            detail::SignalBlock block;
            if (::rename(it.temp.c_str(), it.target.resolved.c_str()) != 0) {
                err = it.target.path + ": cannot replace the file: " + std::strerror(errno);
                abort();
                return false;
            }
            detail::g_cleanup.used[it.slot] = 0;
            it.slot = -1;
        }
        items_.clear();
        if (!created_dir_.empty()) {
            detail::g_cleanup.dir_used = 0;
            created_dir_.clear();
        }
        return true;
    }

    /// Removes every temporary file (and the directory make_dir created, if now empty).
    void abort() {
        for (Item& it : items_) drop(it);
        items_.clear();
        if (!created_dir_.empty()) {
            detail::SignalBlock block;
            ::rmdir(created_dir_.c_str());
            detail::g_cleanup.dir_used = 0;
            created_dir_.clear();
        }
    }

private:
    struct Item {
        OutputTarget target;
        std::string temp;
        int slot = -1;
        std::vector<unsigned char> bytes;  ///< streams only
    };
    static void drop(Item& it) {
        if (it.slot < 0) return;
        detail::SignalBlock block;
        ::unlink(it.temp.c_str());
        detail::g_cleanup.used[it.slot] = 0;
        it.slot = -1;
    }
    std::vector<Item> items_;
    std::string created_dir_;
};

/// Writes bytes to stdout completely (checked); false with `err` on an error (EPIPE, ENOSPC).
inline bool write_stdout(const std::string& text, std::string& err) {
    int e = 0;
    if (!detail::write_all(1, reinterpret_cast<const unsigned char*>(text.data()), text.size(), e)) {
        err = "standard output: writing failed: " + detail::os_error(e);
        return false;
    }
    return true;
}

/// Where a path leads, to compare paths: the device and inode of an existing file, else the
/// real path of its directory plus its name.
struct FileId {
    bool exists = false;
    dev_t dev = 0;
    ino_t ino = 0;
    std::string name;
    bool is_char_device = false;
};
inline FileId file_id(const std::string& path) {
    FileId id;
    struct stat st;
    if (path == "-") {
        id.name = "-";
        return id;
    }
    if (::stat(path.c_str(), &st) == 0) {
        id.exists = true;
        id.dev = st.st_dev;
        id.ino = st.st_ino;
        id.is_char_device = S_ISCHR(st.st_mode);
        return id;
    }
    char buf[PATH_MAX];
    const std::string dir = detail::dir_of(path);
    id.name = (::realpath(dir.c_str(), buf) ? std::string(buf) : dir) + "/" + detail::base_of(path);
    return id;
}
inline bool same_id(const FileId& a, const FileId& b) {
    if (a.exists != b.exists) return false;
    return a.exists ? a.dev == b.dev && a.ino == b.ino : a.name == b.name;
}

/// Writes a PNG completely or not at all (see OutputBatch).
inline bool write_png(const std::string& path, const camo::ConstImageView<std::uint8_t>& img, std::string& err) {
    std::vector<unsigned char> bytes;
    if (!encode_png(img, bytes, path, err)) return false;
    OutputBatch b;
    return b.add(path, std::move(bytes), err) && b.commit(err);
}

/// Writes a text file completely or not at all.
inline bool write_text(const std::string& path, const std::string& text, std::string& err) {
    OutputBatch b;
    return b.add(path, std::vector<unsigned char>(text.begin(), text.end()), err) && b.commit(err);
}

inline bool make_dir(const std::string& path, std::string& err) {
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) {
        if (S_ISDIR(st.st_mode)) return true;
        err = path + ": exists and is not a directory";
        return false;
    }
    if (::mkdir(path.c_str(), 0777) != 0) {
        err = path + ": cannot create the directory: " + std::strerror(errno);
        return false;
    }
    return true;
}

}  // namespace camo_io

#endif  // CAMO_EXAMPLES_IO_HPP
