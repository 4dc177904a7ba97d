// camo - the command-line tool. Reads images with stb_image, runs camo::camouflage(), writes the
// camouflage image, its answer key, the report and (optionally) the stage images.
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include "io.hpp"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

#ifndef CAMO_ASSET_DIR
#define CAMO_ASSET_DIR "examples/assets"
#endif

namespace {

// Exit codes: distinct per failure class.
enum Exit { ok = 0, usage_error = 2, input_error = 3, processing_error = 4, output_error = 5 };

const char* kHelp =
    "camo - hide figures in photographs (camouflage images, Chu et al. 2010)\n"
    "\n"
    "usage:\n"
    "  camo generate --background BG --figure FG [--mask M] --at X,Y [--angle DEG] [--scale S]\n"
    "                [--difficulty easy|medium|hard | --lambda L] [--critical MASK]\n"
    "                [--figure FG2 --at X2,Y2 ...] [--seed N] [--distractors R]\n"
    "                [--target F | --clue A | --open-loop]\n"
    "                --output OUT.png [--answer-key KEY.png] [--answer-overlay OVERLAY.png]\n"
    "                [--report REPORT.json] [--stages DIR] [--quiet]\n"
    "  camo search --background BG --figure FG [--mask M] [--scale S] [--angle DEG]\n"
    "              [--top N] [--difficulty D | --lambda L] [--at X,Y] [--output RESULT.json]\n"
    "  camo demo [--output-dir DIR] [--difficulty easy|medium|hard] [--seed N] [--quiet]\n"
    "  camo --help | --version\n"
    "\n"
    "generate options:\n"
    "  --background BG     background photograph (PNG, JPEG, ...)\n"
    "  --figure FG         a figure to hide; its mask is its alpha channel unless --mask follows\n"
    "  --mask M            mask of the preceding figure (nonzero/bright = figure)\n"
    "  --at X,Y            centre of the preceding figure in background pixels\n"
    "  --angle DEG         rotation of the preceding figure (counter-clockwise), default 0\n"
    "  --scale S           uniform scale of the preceding figure, default 1\n"
    "  --difficulty D      easy, medium (default) or hard; after a --figure: that figure only. A\n"
    "                      difficulty is a band of normalised findability (easy >= 0.6 and the\n"
    "                      best response in the image, medium 0.26-0.48, hard 0.08-0.19 and not\n"
    "                      the best): each figure's clue amplitude is chosen to land in it\n"
    "  --target F          aim at normalised findability F in [-1, 2] instead (0 = erased, 1 = as\n"
    "                      findable as the figure pasted as is)\n"
    "  --clue A            the clue amplitude in L* in [0, 100] (the paper's open loop otherwise)\n"
    "  --open-loop         the paper's fixed presets, no findability loop (also implied by\n"
    "                      --lambda and --distractors)\n"
    "  --lambda L          immersion weight in [0, 1] instead of a difficulty preset\n"
    "  --critical MASK     regions of the preceding figure (its own pixel frame) never covered by\n"
    "                      distracting segments (eyes, nose)\n"
    "  --distractors R     share of the candidate distracting segments to paste, in [0, 1]\n"
    "  --seed N            random seed in [0, 2^64-1] (same inputs + seed = same image), default 1\n"
    "  --output OUT.png    the camouflage image\n"
    "  --answer-key K.png  8-bit map: 0 background, k for the pixels of figure k\n"
    "  --answer-overlay F  the image dimmed with each figure outlined and numbered\n"
    "  --report R.json     timings, segment counts, energies, quality scores\n"
    "  --stages DIR        write the intermediate images of every stage into DIR\n"
    "  --method M          camo (default), or one of the paper's baselines: alpha, poisson,\n"
    "                      texture-transfer, poisson-texture\n"
    "  --warp              bend background contours the figures protrude across (MLS warp)\n"
    "  --refine            move each figure to the best place within 1% of the image diagonal\n"
    "                      and 10 degrees of where --at/--angle put it (local placement search)\n"
    "  --quiet             no progress on stderr\n"
    "\n"
    "search: the best places to hide FG in BG by the luminance energy (global placement search),\n"
    "  printed as JSON (or written to --output): [{x, y, angle, scale, energy, hideability}, ...]\n"
    "  ascending by energy.\n"
    "  With --at, only the local refinement around that placement is run.\n"
    "  --top N             how many placements (default 10)\n"
    "\n"
    "outputs: '-' is stdout; devices and FIFOs are written into, regular files replaced only when\n"
    "  every output is complete (see README.md, The CLI)\n"
    "\n"
    "exit codes: 0 success, 2 usage error, 3 unreadable input, 4 processing error, 5 output error,\n"
    "  130/143/153 interrupted (SIGINT/SIGTERM/SIGXFSZ)\n";

struct FigureArg {
    std::string path, mask, critical;
    bool has_at = false;
    camo::Placement at;
    bool has_difficulty = false;
    camo::Difficulty difficulty = camo::Difficulty::medium;
};

struct Args {
    std::string command, background, output, answer_key, overlay, report, stages, output_dir;
    std::vector<FigureArg> figures;
    camo::Options options;
    bool quiet = false;
    bool refine = false;
    bool use_baseline = false;
    camo::Baseline method = camo::Baseline::alpha;
    int top = 10;
};

int fail(int code, const std::string& msg) {
    std::fprintf(stderr, "camo: %s\n", msg.c_str());
    if (code == usage_error) std::fprintf(stderr, "run 'camo --help' for the usage\n");
    return code;
}

/// A strict decimal number: digits, one optional sign, '.', an exponent; no spaces, no hex, no
/// NaN or infinity, nothing after it, nothing that overflows (or underflows to a denormal).
bool parse_double(const std::string& s, double& v) {
    if (s.empty() || s.size() > 64) return false;
    for (const char c : s)
        if (!((c >= '0' && c <= '9') || c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-')) return false;
    char* end = nullptr;
    errno = 0;
    const double d = std::strtod(s.c_str(), &end);
    if (!end || *end != '\0' || errno != 0 || !std::isfinite(d)) return false;
    v = d;
    return true;
}

/// A strict decimal number for FLAG within [lo, hi]; a usage message naming the flag if not.
bool number_arg(const std::string& flag, const std::string& s, double lo, double hi, double& v, std::string& msg) {
    double d = 0;
    if (!parse_double(s, d)) {
        msg = flag + " '" + s + "' is not allowed: give a finite decimal number in [" + camo::detail::num(lo) + ", " +
              camo::detail::num(hi) + "]";
        return false;
    }
    if (d < lo || d > hi) {
        msg = flag + " " + s + " is not allowed: give a number in [" + camo::detail::num(lo) + ", " + camo::detail::num(hi) + "]";
        return false;
    }
    v = d;
    return true;
}

/// A strict unsigned decimal integer (digits only: no sign, no spaces) in [lo, hi].
bool parse_uint(const std::string& s, unsigned long long lo, unsigned long long hi, unsigned long long& v) {
    if (s.empty() || s.size() > 40) return false;
    for (const char c : s)
        if (c < '0' || c > '9') return false;
    char* end = nullptr;
    errno = 0;
    const unsigned long long u = std::strtoull(s.c_str(), &end, 10);
    if (!end || *end != '\0' || errno != 0 || u < lo || u > hi) return false;
    v = u;
    return true;
}

/// The library's names of the options the CLI sets, as the CLI's flags.
std::string cli_names(std::string m) {
    const char* const map[][2] = {{"distractor_ratio = ", "--distractors "}, {"angle_deg = ", "--angle "},
                                  {"scale = ", "--scale "},                {"lambda = ", "--lambda "},
                                  {"findability_target = ", "--target "},  {"clue = ", "--clue "},
                                  {"(Limits::max_memory_bytes)", "(the memory limit)"},
                                  {"(Limits::max_pixels)", "(the pixel limit)"},
                                  {"synthesis.patch_size", "the patch size"}};
    for (const auto& p : map)
        for (std::size_t at = m.find(p[0]); at != std::string::npos; at = m.find(p[0], at + std::strlen(p[1])))
            m.replace(at, std::strlen(p[0]), p[1]);
    return m;
}

/// A library error as the CLI's exit code: a flag's value out of range (the message names the
/// flag) is a usage error, the rest processing errors.
int fail_status(const camo::Status& s, const std::string& prefix = std::string()) {
    const std::string m = cli_names(s.message());
    const bool flag = s.code() == camo::Errc::invalid_argument && m.find("--") != std::string::npos;
    return fail(flag ? usage_error : processing_error, prefix + m);
}

bool parse_difficulty(const std::string& s, camo::Difficulty& d) {
    if (s == "easy") d = camo::Difficulty::easy;
    else if (s == "medium") d = camo::Difficulty::medium;
    else if (s == "hard") d = camo::Difficulty::hard;
    else return false;
    return true;
}

// Returns an exit code != ok on a usage error.
int parse(int argc, char** argv, Args& a) {
    if (argc < 2) return fail(usage_error, "no command given");
    a.command = argv[1];
    for (int i = 2; i < argc; ++i) {
        const std::string opt = argv[i];
        auto need = [&](std::string& out) -> bool {
            if (i + 1 >= argc) return false;
            const std::string next = argv[i + 1];
            if (next.size() > 2 && next.rfind("--", 0) == 0) return false;  // the next option, not a value
            out = next;
            ++i;
            return true;
        };
        std::string v;
        if (opt == "--quiet") {
            a.quiet = true;
            continue;
        }
        if (opt == "--refine") {
            a.refine = true;
            continue;
        }
        if (opt == "--warp") {
            a.options.warp_background = true;
            continue;
        }
        if (opt == "--open-loop") {
            a.options.closed_loop = false;
            continue;
        }
        if (opt.rfind("--", 0) != 0) return fail(usage_error, "unexpected argument '" + opt + "'");
        if (!need(v))
            return fail(usage_error, "option " + opt + " needs a value" +
                                         (i + 1 < argc ? std::string(", not the option ") + argv[i + 1] +
                                                             " (a file whose name starts with -- can be given as ./--name)"
                                                       : std::string()));
        if (opt == "--background") a.background = v;
        else if (opt == "--figure") {
            a.figures.push_back(FigureArg());
            a.figures.back().path = v;
        } else if (opt == "--mask" || opt == "--at" || opt == "--angle" || opt == "--scale" || opt == "--critical") {
            if (a.figures.empty()) return fail(usage_error, opt + " must follow the --figure it belongs to");
            FigureArg& f = a.figures.back();
            if (opt == "--mask") f.mask = v;
            else if (opt == "--critical") f.critical = v;
            else if (opt == "--at") {
                const std::size_t comma = v.find(',');
                if (comma == std::string::npos || !parse_double(v.substr(0, comma), f.at.x) ||
                    !parse_double(v.substr(comma + 1), f.at.y))
                    return fail(usage_error, "--at " + v +
                                                 " is not allowed: give the figure's centre as X,Y (finite decimal numbers), e.g. --at 300,200");
                f.has_at = true;
            } else if (opt == "--angle") {
                std::string msg;
                if (!number_arg("--angle", v, -3600, 3600, f.at.angle_deg, msg)) return fail(usage_error, msg);
            } else {
                std::string msg;
                if (!number_arg("--scale", v, 1e-6, 64, f.at.scale, msg)) return fail(usage_error, msg);
            }
        } else if (opt == "--difficulty") {
            camo::Difficulty d;
            if (!parse_difficulty(v, d)) return fail(usage_error, "--difficulty " + v + " is not allowed: easy, medium or hard");
            if (a.figures.empty()) {
                a.options.difficulty = d;
            } else {
                a.figures.back().has_difficulty = true;
                a.figures.back().difficulty = d;
            }
        } else if (opt == "--lambda") {
            std::string msg;
            if (!number_arg("--lambda", v, 0, 1, a.options.lambda, msg)) return fail(usage_error, msg);
        } else if (opt == "--distractors") {
            std::string msg;
            if (!number_arg("--distractors", v, 0, 1, a.options.distractor_ratio, msg)) return fail(usage_error, msg);
        } else if (opt == "--target") {
            std::string msg;
            if (!number_arg("--target", v, -1, 2, a.options.findability_target, msg)) return fail(usage_error, msg);
        } else if (opt == "--clue") {
            std::string msg;
            if (!number_arg("--clue", v, 0, 100, a.options.clue, msg)) return fail(usage_error, msg);
        } else if (opt == "--seed") {
            unsigned long long s = 0;
            if (!parse_uint(v, 0, std::numeric_limits<std::uint64_t>::max(), s))
                return fail(usage_error, "--seed '" + v + "' is not allowed: give a whole number in [0, " +
                                             std::to_string(std::numeric_limits<std::uint64_t>::max()) + "] (digits only)");
            a.options.seed = static_cast<std::uint64_t>(s);
        } else if (opt == "--output") a.output = v;
        else if (opt == "--answer-key") a.answer_key = v;
        else if (opt == "--answer-overlay") a.overlay = v;
        else if (opt == "--report") a.report = v;
        else if (opt == "--stages") a.stages = v;
        else if (opt == "--output-dir") a.output_dir = v;
        else if (opt == "--method") {
            if (v == "camo") a.use_baseline = false;
            else if (camo::parse_baseline(v, a.method)) a.use_baseline = true;
            else return fail(usage_error, "--method " + v + " is not allowed: camo, alpha, poisson, texture-transfer or poisson-texture");
        }
        else if (opt == "--top") {
            unsigned long long t = 0;
            if (!parse_uint(v, 1, 1000, t))
                return fail(usage_error, "--top '" + v + "' is not allowed: give a whole number in [1, 1000]");
            a.top = static_cast<int>(t);
        }
        else return fail(usage_error, "unknown option " + opt);
    }
    return ok;
}

bool progress_printer(const char* stage, double fraction) {
    std::fprintf(stderr, "\r%-24s %3d%%", stage, static_cast<int>(fraction * 100 + 0.5));
    if (fraction >= 1.0) std::fprintf(stderr, "\n");
    std::fflush(stderr);
    return true;
}

/// One output path and the flag that named it.
struct OutArg {
    const char* flag;
    std::string path;
};

/// True if `name` is the name of a stage image ("05_scaffold.png": two digits, '_', ".png").
bool stage_like(const std::string& name) {
    return name.size() > 7 && name[0] >= '0' && name[0] <= '9' && name[1] >= '0' && name[1] <= '9' && name[2] == '_' &&
           name.compare(name.size() - 4, 4, ".png") == 0;
}

/// The checks of every output before any work: each can be written (its directory is there and
/// writable, it is not a directory), no two name the same file, none names an input, and the
/// stage directory can be created and holds no input (or other output) a stage image could
/// overwrite. Returns ok or the exit code (after the message).
int check_outputs(const std::vector<OutArg>& outs, const std::string& stages, const std::vector<OutArg>& inputs) {
    std::string err;
    std::vector<camo_io::FileId> ids;
    for (const OutArg& o : outs) {
        camo_io::OutputTarget t;
        if (!camo_io::check_output(o.path, t, err)) return fail(output_error, err + " (" + o.flag + ")");
        ids.push_back(camo_io::file_id(o.path));
    }
    for (std::size_t i = 0; i < outs.size(); ++i)
        for (std::size_t j = i + 1; j < outs.size(); ++j)
            if (camo_io::same_id(ids[i], ids[j]) && !ids[i].is_char_device)
                return fail(usage_error, std::string(outs[i].flag) + " " + outs[i].path + " and " + outs[j].flag + " " +
                                             outs[j].path + " name the same file: give each output its own");
    std::vector<camo_io::FileId> in_ids;
    for (const OutArg& in : inputs) in_ids.push_back(camo_io::file_id(in.path));
    for (std::size_t i = 0; i < outs.size(); ++i)
        for (std::size_t k = 0; k < inputs.size(); ++k)
            if (outs[i].path == inputs[k].path || camo_io::same_id(ids[i], in_ids[k]))
                return fail(usage_error, "output " + outs[i].path + " (" + outs[i].flag + ") is also an input (" +
                                             inputs[k].flag + " " + inputs[k].path + "): refusing to overwrite an input");
    if (stages.empty()) return ok;
    struct stat st;
    if (::stat(stages.c_str(), &st) == 0) {
        if (!S_ISDIR(st.st_mode)) return fail(output_error, stages + ": exists and is not a directory (--stages)");
        if (::access(stages.c_str(), W_OK | X_OK) != 0)
            return fail(output_error, stages + ": cannot write in the directory: " + std::strerror(errno) + " (--stages)");
        const camo_io::FileId dir = camo_io::file_id(stages);
        auto inside = [&](const std::string& p) {
            return stage_like(camo_io::detail::base_of(p)) && camo_io::same_id(camo_io::file_id(camo_io::detail::dir_of(p)), dir);
        };
        for (const OutArg& in : inputs)
            if (inside(in.path))
                return fail(usage_error, "--stages " + stages + " holds the input " + in.path + " (" + in.flag +
                                             "), which a stage image would overwrite: choose another --stages directory");
        for (const OutArg& o : outs)
            if (o.path != "-" && inside(o.path))
                return fail(usage_error, "--stages " + stages + " would overwrite " + o.path + " (" + o.flag +
                                             "): choose another --stages directory or output name");
    } else {
        if (errno != ENOENT) return fail(output_error, stages + ": cannot use the path: " + std::strerror(errno) + " (--stages)");
        camo_io::OutputTarget t;  // the directory can be created: its parent is there and writable
        std::string p = stages;
        while (p.size() > 1 && p.back() == '/') p.pop_back();
        if (!camo_io::check_output(p, t, err)) return fail(output_error, err + " (--stages)");
        const camo_io::FileId sid = camo_io::file_id(p);
        for (std::size_t i = 0; i < outs.size(); ++i)
            if (camo_io::same_id(ids[i], sid))
                return fail(usage_error, std::string("--stages ") + stages + " and " + outs[i].flag + " " + outs[i].path +
                                             " name the same path: give each output its own");
    }
    return ok;
}

std::vector<OutArg> generate_outputs(const Args& a) {
    std::vector<OutArg> outs;
    const OutArg all[] = {{"--output", a.output}, {"--answer-key", a.answer_key}, {"--answer-overlay", a.overlay},
                          {"--report", a.report}};
    for (const OutArg& o : all)
        if (!o.path.empty()) outs.push_back(o);
    return outs;
}

std::vector<OutArg> inputs_of(const Args& a) {
    std::vector<OutArg> in;
    if (!a.background.empty()) in.push_back({"--background", a.background});
    for (const FigureArg& f : a.figures) {
        in.push_back({"--figure", f.path});
        if (!f.mask.empty()) in.push_back({"--mask", f.mask});
        if (!f.critical.empty()) in.push_back({"--critical", f.critical});
    }
    return in;
}

/// Writes every output completely or none of them (camo_io::OutputBatch).
int write_outputs(const Args& a, const camo::Result& r) {
    std::string err;
    camo_io::OutputBatch batch;
    struct Out {
        const std::string* path;
        const camo::Image<std::uint8_t>* img;
    };
    camo::Image<std::uint8_t> overlay;
    if (!a.overlay.empty()) overlay = camo::answer_overlay(r);
    const Out outs[] = {{&a.output, &r.image}, {&a.answer_key, &r.answer_key}, {&a.overlay, &overlay}};
    for (const Out& o : outs) {
        if (o.path->empty()) continue;
        std::vector<unsigned char> png;
        if (!camo_io::encode_png(o.img->cview(), png, *o.path, err) || !batch.add(*o.path, std::move(png), err))
            return fail(output_error, err);
    }
    if (!a.report.empty()) {
        const std::string json = r.report.to_json();
        if (!batch.add(a.report, std::vector<unsigned char>(json.begin(), json.end()), err)) return fail(output_error, err);
    }
    if (!a.stages.empty()) {
        if (!batch.make_dir(a.stages, err)) return fail(output_error, err);
        std::vector<camo_io::FileId> in_ids;
        for (const OutArg& in : inputs_of(a)) in_ids.push_back(camo_io::file_id(in.path));
        for (const camo::StageImage& s : r.stages) {
            const std::string path = a.stages + "/" + s.name + ".png";
            const camo_io::FileId id = camo_io::file_id(path);
            for (const camo_io::FileId& in : in_ids)
                if (camo_io::same_id(id, in)) return fail(output_error, path + ": is an input: refusing to overwrite it");
            std::vector<unsigned char> png;
            if (!camo_io::encode_png(s.image.cview(), png, path, err) || !batch.add(path, std::move(png), err))
                return fail(output_error, err);
        }
    }
    if (!batch.commit(err)) return fail(output_error, err);
    return ok;
}

/// The peak memory of camouflage() from the image headers alone (before anything is decoded):
/// the estimate of camo::estimate_peak_bytes (pipeline.hpp), which validate() checks again
/// after decoding.
double estimate_peak_bytes(int bw, int bh, const std::vector<std::pair<int, int>>& figures, const camo::Options& opt) {
    const double px = double(bw) * double(bh);
    const double P = double(opt.synthesis.patch_size);
    const double rows = double(opt.synthesis.max_database_rows);
    const double database = rows * (P * P * 4.0) * 4.0 * 3.0;
    double fig = 0;
    for (const auto& f : figures) fig += 12.0 * px + 16.0 * double(f.first) * double(f.second);
    return 100.0 * px + fig + database + 24.0 * 1024 * 1024;
}

int load_scene(const Args& a, camo::Scene& scene, bool check_memory) {
    std::string err;
    // every file read and its header checked first: a file too large for the memory limit is
    // refused before anything is decoded
    const std::vector<OutArg> ins = inputs_of(a);
    std::vector<std::vector<unsigned char>> bytes(ins.size());
    std::vector<std::pair<int, int>> dims(ins.size());
    for (std::size_t k = 0; k < ins.size(); ++k) {
        if (!camo_io::read_file(ins[k].path, bytes[k], err)) return fail(input_error, err);
        if (bytes[k].empty()) return fail(input_error, ins[k].path + ": the file is empty");
        int w = 0, h = 0, c = 0;
        if (!camo_io::image_info(bytes[k].data(), bytes[k].size(), ins[k].path, w, h, c, err)) return fail(input_error, err);
        const camo::Status big = camo::detail::check_dims(ins[k].path.c_str(), w, h, c, 1, a.options.context.limits);
        if (!big.ok()) return fail(input_error, cli_names(big.message()));
        dims[k] = {w, h};
    }
    if (check_memory) {
        std::vector<std::pair<int, int>> figs;
        for (std::size_t k = 0; k < ins.size(); ++k)
            if (std::strcmp(ins[k].flag, "--figure") == 0) figs.push_back(dims[k]);
        const double need = estimate_peak_bytes(dims[0].first, dims[0].second, figs, a.options);
        if (need > double(a.options.context.limits.max_memory_bytes))
            return fail(input_error, a.background + ": the " + std::to_string(dims[0].first) + "x" +
                                         std::to_string(dims[0].second) + " background with " + std::to_string(figs.size()) +
                                         " figure(s) needs about " + camo::detail::num(need / 1048576.0) +
                                         " MB at its peak; the limit is " +
                                         camo::detail::num(double(a.options.context.limits.max_memory_bytes) / 1048576.0) +
                                         " MB (refused from the image headers, before decoding)");
    }
    std::size_t next = 0;
    auto decode = [&](camo::Image<std::uint8_t>& out) -> bool {
        const std::size_t k = next++;
        const bool done = camo_io::decode_image(bytes[k].data(), bytes[k].size(), ins[k].path, out, err);
        bytes[k] = std::vector<unsigned char>();
        return done;
    };
    camo::Image<std::uint8_t> bg;
    if (!decode(bg)) return fail(input_error, err);
    scene = camo::Scene(bg.cview());
    for (const FigureArg& f : a.figures) {
        camo::Image<std::uint8_t> img, mask, critical;
        if (!decode(img)) return fail(input_error, err);
        if (!f.mask.empty()) {
            if (!decode(mask)) return fail(input_error, err);
            camo::Expected<camo::Mask> m = camo::binarize(mask.cview(), 0);
            if (!m.ok()) return fail(input_error, f.mask + ": " + m.status().message());
            if (camo::count_nonzero(m->cview()) == 0)
                return fail(input_error, f.mask + ": no pixel of the mask is 128 or more (--mask: pixels of 128 and "
                                                  "above, in its first channel, are the figure)");
            mask = std::move(m).value();
        } else if (img.channels() == 2 || img.channels() == 4) {
            const int c = img.channels() - 1;
            bool inside = false;
            for (int y = 0; y < img.height() && !inside; ++y)
                for (int x = 0; x < img.width() && !inside; ++x) inside = img.at(x, y, c) >= 128;
            if (!inside)
                return fail(input_error, f.path + ": no pixel has alpha 128 or more: the figure's mask is its alpha "
                                                  "channel thresholded at 128 (or give --mask M)");
        }
        if (!f.critical.empty()) {
            if (!decode(critical)) return fail(input_error, err);
            camo::Expected<camo::Mask> m = camo::binarize(critical.cview(), 0);
            if (!m.ok()) return fail(input_error, f.critical + ": " + m.status().message());
            critical = std::move(m).value();
        }
        camo::FigureSpec spec;
        spec.image = std::move(img);
        spec.mask = std::move(mask);
        spec.critical = std::move(critical);
        spec.at = f.at;
        spec.name = f.path;
        if (f.has_difficulty) {
            spec.has_difficulty = true;
            spec.difficulty = f.difficulty;
        }
        scene.figures.push_back(std::move(spec));
    }
    return ok;
}

int run_generate(Args& a) {
    if (a.background.empty()) return fail(usage_error, "generate needs --background");
    if (a.figures.empty()) return fail(usage_error, "generate needs at least one --figure");
    if (a.output.empty()) return fail(usage_error, "generate needs --output");
    for (std::size_t k = 0; k < a.figures.size(); ++k)
        if (!a.figures[k].has_at)
            return fail(usage_error, "figure " + std::to_string(k + 1) + " (" + a.figures[k].path + ") needs --at X,Y");
    // every output checked before any work; the CLI never overwrites its inputs
    const int oc = check_outputs(generate_outputs(a), a.stages, inputs_of(a));
    if (oc != ok) return oc;

    camo::Scene scene;
    const int lc = load_scene(a, scene, true);
    if (lc != ok) return lc;
    if (a.refine) {
        for (camo::FigureSpec& spec : scene.figures) {
            camo::Expected<camo::PlacementSearch> ps =
                camo::PlacementSearch::create(scene.background.cview(), spec.image.cview(), spec.mask.cview(), a.options, spec);
            if (!ps.ok()) return fail_status(ps.status(), spec.name + ": ");
            camo::Expected<camo::PlacementScore> best = ps->refine(spec.at);
            if (!best.ok()) return fail_status(best.status(), spec.name + ": ");
            if (!a.quiet)
                std::fprintf(stderr, "refined %s: (%g, %g) angle %g -> (%.1f, %.1f) angle %.1f, energy %.3f\n", spec.name.c_str(),
                             spec.at.x, spec.at.y, spec.at.angle_deg, best->at.x, best->at.y, best->at.angle_deg, best->energy);
            spec.at = best->at;
        }
    }
    if (!a.quiet) a.options.context.progress = progress_printer;
    a.options.stage_images = !a.stages.empty();
    a.options.layout_texture_scores = true;  // (the summary prints them)
    camo::Expected<camo::Result> r = [&]() -> camo::Expected<camo::Result> {
        if (!a.use_baseline) return camo::try_camouflage(scene, a.options);
        try {
            return camo::camouflage_baseline(scene, a.method, a.options);
        } catch (const camo::Error& e) {
            return e.status();
        }
    }();
    if (!r.ok()) return fail_status(r.status());
    const int code = write_outputs(a, r.value());
    if (code == ok && !a.quiet) {
        for (const camo::FigureReport& f : r->report.figures) {
            if (!f.has_findability) continue;
            std::fprintf(stderr, "camo: %s: findability %.2f (rank %zu of %zu places)", f.name.c_str(),
                         f.findability.normalised, f.findability.rank, f.findability.places + 1);
            if (f.closed_loop)
                std::fprintf(stderr, ", %s band [%.2f, %.2f]%s %s in %d tries, clue %.1f L*", f.difficulty.c_str(),
                             f.band_low, f.band_high, f.band_rank > 0 ? " at rank 1" : (f.band_rank < 0 ? " below rank 1" : ""),
                             f.band_reached ? "reached" : "NOT reached", f.findability_tries, f.clue_after);
            std::fprintf(stderr, "\n");
            if (f.has_quality && f.layout_texture_ratio > 0)
                std::fprintf(stderr,
                             "camo: %s: texture %.2f of the background's own there (its layout alone %.2f, the fill "
                             "%.2f beyond it; about 1 = none)\n",
                             f.name.c_str(), f.quality.texture_ratio, f.layout_texture_ratio, f.fill_texture_ratio);
        }
        for (const std::string& w : r->report.warnings) std::fprintf(stderr, "camo: warning: %s\n", w.c_str());
        std::fprintf(stderr, "wrote %s\n", a.output.c_str());
    }
    return code;
}

int run_search(Args& a) {
    if (a.background.empty()) return fail(usage_error, "search needs --background");
    if (a.figures.size() != 1) return fail(usage_error, "search needs exactly one --figure");
    std::vector<OutArg> outs;
    if (!a.output.empty()) outs.push_back({"--output", a.output});
    const int oc = check_outputs(outs, std::string(), inputs_of(a));
    if (oc != ok) return oc;
    camo::Scene scene;
    const int lc = load_scene(a, scene, false);
    if (lc != ok) return lc;
    const camo::FigureSpec& spec = scene.figures[0];
    if (!a.quiet) a.options.context.progress = progress_printer;  // (the global search reports to it)
    camo::Expected<camo::PlacementSearch> ps =
        camo::PlacementSearch::create(scene.background.cview(), spec.image.cview(), spec.mask.cview(), a.options, spec);
    if (!ps.ok()) return fail_status(ps.status());
    camo::SearchOptions so;
    so.top = a.top;
    std::vector<camo::PlacementScore> found;
    if (a.figures[0].has_at) {
        camo::Expected<camo::PlacementScore> r = ps->refine(spec.at, so);
        if (!r.ok()) return fail_status(r.status());
        found.push_back(r.value());
    } else {
        camo::Expected<std::vector<camo::PlacementScore>> r = ps->global(spec.at, so);
        if (!r.ok()) return fail_status(r.status());
        found = std::move(r).value();
    }
    camo::detail::JsonWriter j;
    j.begin_object();
    j.kv("background", a.background).kv("figure", a.figures[0].path);
    j.kv("mode", a.figures[0].has_at ? "local" : "global");
    j.key("placements").begin_array();
    for (const camo::PlacementScore& p : found) {
        j.begin_object().kv("x", p.at.x).kv("y", p.at.y).kv("angle", p.at.angle_deg).kv("scale", p.at.scale);
        j.kv("energy", p.energy).kv("evaluations", p.evaluations).kv("hideability", p.hideability).end_object();
    }
    j.end_array();
    j.end_object();
    const std::string text = j.str() + "\n";
    std::string err;
    if (a.output.empty()) {
        if (!camo_io::write_stdout(text, err)) return fail(output_error, err);
        return ok;
    }
    if (!camo_io::write_text(a.output, text, err)) return fail(output_error, err);
    return ok;
}

int run_demo(Args& a) {
    const std::string dir = a.output_dir.empty() ? "camo-demo" : a.output_dir;
    std::string err;
    if (!camo_io::make_dir(dir, err)) return fail(output_error, err);
    Args g;
    g.command = "generate";
    g.background = std::string(CAMO_ASSET_DIR) + "/background.png";
    FigureArg f;
    f.path = std::string(CAMO_ASSET_DIR) + "/cat_face.png";
    f.has_at = true;
    f.at.x = 150;
    f.at.y = 182;
    f.at.scale = 0.6;
    f.at.angle_deg = 0;
    g.figures.push_back(f);
    g.options = a.options;
    g.quiet = a.quiet;
    g.output = dir + "/camouflage.png";
    g.answer_key = dir + "/answer_key.png";
    g.overlay = dir + "/answer_overlay.png";
    g.report = dir + "/report.json";
    g.stages = a.stages;
    const int code = run_generate(g);
    if (code == ok && !a.quiet) std::fprintf(stderr, "demo written to %s/ (camouflage.png, answer_key.png, answer_overlay.png, report.json)\n", dir.c_str());
    return code;
}

}  // namespace

/// A run that starts cold faults in every page it touches: some 14,700 first touches of 4 KB
/// for a 512 x 512 scene with a 200 px figure (about 10 us each on a virtual machine), and a
/// process that runs once has nothing to reuse (issue #15). With glibc 2.35 or later the tunable
/// glibc.malloc.hugetlb=1 makes malloc advise transparent huge pages for its heap and its large
/// blocks, which then fault in 2 MB at a time; blocks up to 32 MB come from the heap
/// (mmap_threshold), which is kept (trim_threshold) rather than given back and faulted in again.
/// The same run: 830-1,080 faults, 48-49 MB resident instead of 46, the same bytes out.
/// Tunables are read when a process starts, so the CLI sets them and runs itself again, once;
/// it leaves a GLIBC_TUNABLES of the caller's as it is, and goes on as it is if the exec fails.
/// Off with CAMO_CLI_NO_HUGE_PAGES=1 (and where glibc is not the C library).
void use_huge_pages(char** argv) {
#if defined(__linux__) && defined(__GLIBC__)
    if (std::getenv("GLIBC_TUNABLES") != nullptr || std::getenv("CAMO_CLI_NO_HUGE_PAGES") != nullptr) return;
    const char* tunables =
        "glibc.malloc.hugetlb=1:glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=268435456";
    if (setenv("GLIBC_TUNABLES", tunables, 1) != 0) return;
    execv("/proc/self/exe", argv);
    unsetenv("GLIBC_TUNABLES");  // the exec failed: go on as we are
#else
    (void)argv;
#endif
}

int main(int argc, char** argv) {
    use_huge_pages(argv);
    camo_io::install_signal_handlers();
    std::string err;
    if (argc >= 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
                      std::strcmp(argv[1], "help") == 0)) {
        if (!camo_io::write_stdout(kHelp, err)) return fail(output_error, err);
        return ok;
    }
    if (argc >= 2 && std::strcmp(argv[1], "--version") == 0) {
        const std::string v = "camo " + std::to_string(CAMO_VERSION_MAJOR) + "." + std::to_string(CAMO_VERSION_MINOR) + "." +
                              std::to_string(CAMO_VERSION_PATCH) + "\n";
        if (!camo_io::write_stdout(v, err)) return fail(output_error, err);
        return ok;
    }
    Args a;
    const int pc = parse(argc, argv, a);
    if (pc != ok) return pc;
    try {  // the library throws camo::Error where a call does not return an Expected
        if (a.command == "generate") return run_generate(a);
        if (a.command == "demo") return run_demo(a);
        if (a.command == "search") return run_search(a);
    } catch (const camo::Error& e) {
        return fail_status(e.status());
    } catch (const std::bad_alloc&) {
        return fail(processing_error, "out of memory");
    }
    return fail(usage_error, "unknown command '" + a.command + "' (generate, search, demo)");
}
