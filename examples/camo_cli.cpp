// camo - the command-line tool. Reads images with stb_image, runs camo::camouflage(), writes the
// camouflage image, its answer key, the report and (optionally) the stage images.
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include "io.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <vector>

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
    "  --difficulty D      easy, medium (default) or hard; after a --figure: that figure only\n"
    "  --lambda L          immersion weight in [0, 1] instead of a difficulty preset\n"
    "  --critical MASK     regions of the preceding figure (its own pixel frame) never covered by\n"
    "                      distracting segments (eyes, nose)\n"
    "  --distractors R     share of the candidate distracting segments to paste, in [0, 1]\n"
    "  --seed N            random seed (same inputs + seed = same image), default 1\n"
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
    "  printed as JSON (or written to --output): [{x, y, angle, scale, energy}, ...] ascending.\n"
    "  With --at, only the local refinement around that placement is run.\n"
    "  --top N             how many placements (default 10)\n"
    "\n"
    "exit codes: 0 success, 2 usage error, 3 unreadable input, 4 processing error, 5 output error\n";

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

bool parse_double(const std::string& s, double& v) {
    if (s.empty()) return false;
    char* end = nullptr;
    errno = 0;
    v = std::strtod(s.c_str(), &end);
    return end && *end == '\0' && errno == 0;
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
            out = argv[++i];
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
        if (opt.rfind("--", 0) != 0) return fail(usage_error, "unexpected argument '" + opt + "'");
        if (!need(v)) return fail(usage_error, "option " + opt + " needs a value");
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
                    return fail(usage_error, "--at " + v + " is not allowed: give the figure's centre as X,Y, e.g. --at 300,200");
                f.has_at = true;
            } else if (opt == "--angle") {
                if (!parse_double(v, f.at.angle_deg)) return fail(usage_error, "--angle " + v + " is not a number");
            } else if (!parse_double(v, f.at.scale)) {
                return fail(usage_error, "--scale " + v + " is not a number");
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
            if (!parse_double(v, a.options.lambda)) return fail(usage_error, "--lambda " + v + " is not a number");
        } else if (opt == "--distractors") {
            if (!parse_double(v, a.options.distractor_ratio)) return fail(usage_error, "--distractors " + v + " is not a number");
        } else if (opt == "--seed") {
            char* end = nullptr;
            const unsigned long long s = std::strtoull(v.c_str(), &end, 10);
            if (v.empty() || !end || *end || v[0] == '-') return fail(usage_error, "--seed " + v + " is not a non-negative integer");
            a.options.seed = s;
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
            char* end = nullptr;
            const long t = std::strtol(v.c_str(), &end, 10);
            if (v.empty() || !end || *end || t < 1 || t > 1000)
                return fail(usage_error, "--top " + v + " is not allowed: give a whole number in [1, 1000]");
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

int write_outputs(const Args& a, const camo::Result& r) {
    std::string err;
    struct Out {
        const std::string* path;
        const camo::Image<std::uint8_t>* img;
    };
    camo::Image<std::uint8_t> overlay;
    if (!a.overlay.empty()) overlay = camo::answer_overlay(r);
    const Out outs[] = {{&a.output, &r.image}, {&a.answer_key, &r.answer_key}, {&a.overlay, &overlay}};
    for (const Out& o : outs) {
        if (o.path->empty()) continue;
        if (!camo_io::write_png(*o.path, o.img->cview(), err)) return fail(output_error, err);
    }
    if (!a.report.empty() && !camo_io::write_text(a.report, r.report.to_json(), err)) return fail(output_error, err);
    if (!a.stages.empty()) {
        if (!camo_io::make_dir(a.stages, err)) return fail(output_error, err);
        for (const camo::StageImage& s : r.stages)
            if (!camo_io::write_png(a.stages + "/" + s.name + ".png", s.image.cview(), err)) return fail(output_error, err);
    }
    return ok;
}

int load_scene(const Args& a, camo::Scene& scene) {
    std::string err;
    camo::Image<std::uint8_t> bg;
    if (!camo_io::load_image(a.background, bg, err)) return fail(input_error, err);
    scene = camo::Scene(bg.cview());
    std::vector<camo::Image<std::uint8_t>> keep;
    keep.reserve(a.figures.size() * 3);
    for (const FigureArg& f : a.figures) {
        camo::Image<std::uint8_t> img, mask, critical;
        if (!camo_io::load_image(f.path, img, err)) return fail(input_error, err);
        if (!f.mask.empty()) {
            if (!camo_io::load_image(f.mask, mask, err)) return fail(input_error, err);
            camo::Expected<camo::Mask> m = camo::binarize(mask.cview(), 0);
            if (!m.ok()) return fail(input_error, f.mask + ": " + m.status().message());
            mask = std::move(m).value();
        }
        if (!f.critical.empty()) {
            if (!camo_io::load_image(f.critical, critical, err)) return fail(input_error, err);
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
    // The CLI never overwrites its inputs.
    std::vector<std::string> inputs{a.background};
    for (const FigureArg& f : a.figures) {
        inputs.push_back(f.path);
        if (!f.mask.empty()) inputs.push_back(f.mask);
        if (!f.critical.empty()) inputs.push_back(f.critical);
    }
    const std::string outs[] = {a.output, a.answer_key, a.overlay, a.report};
    for (const std::string& o : outs)
        for (const std::string& in : inputs)
            if (!o.empty() && camo_io::same_file(o, in))
                return fail(usage_error, "output " + o + " is also an input: refusing to overwrite an input");

    camo::Scene scene;
    const int lc = load_scene(a, scene);
    if (lc != ok) return lc;
    if (!a.quiet) a.options.progress = progress_printer;
    if (a.refine) {
        for (camo::FigureSpec& spec : scene.figures) {
            camo::Expected<camo::PlacementSearch> ps =
                camo::PlacementSearch::create(scene.background.cview(), spec.image.cview(), spec.mask.cview(), a.options, spec);
            if (!ps.ok()) return fail(processing_error, spec.name + ": " + ps.status().message());
            camo::Expected<camo::PlacementScore> best = ps->refine(spec.at);
            if (!best.ok()) return fail(processing_error, spec.name + ": " + best.status().message());
            if (!a.quiet)
                std::fprintf(stderr, "refined %s: (%g, %g) angle %g -> (%.1f, %.1f) angle %.1f, energy %.3f\n", spec.name.c_str(),
                             spec.at.x, spec.at.y, spec.at.angle_deg, best->at.x, best->at.y, best->at.angle_deg, best->energy);
            spec.at = best->at;
        }
    }
    if (!a.quiet) a.options.progress = progress_printer;
    a.options.stage_images = !a.stages.empty();
    camo::Expected<camo::Result> r = [&]() -> camo::Expected<camo::Result> {
        if (!a.use_baseline) return camo::try_camouflage(scene, a.options);
        try {
            return camo::camouflage_baseline(scene, a.method, a.options);
        } catch (const camo::Error& e) {
            return e.status();
        }
    }();
    if (!r.ok()) return fail(r.status().code() == camo::Errc::internal ? processing_error
                             : processing_error, r.status().message());
    const int code = write_outputs(a, r.value());
    if (code == ok && !a.quiet) {
        for (const std::string& w : r->report.warnings) std::fprintf(stderr, "camo: warning: %s\n", w.c_str());
        std::fprintf(stderr, "wrote %s\n", a.output.c_str());
    }
    return code;
}

int run_search(Args& a) {
    if (a.background.empty()) return fail(usage_error, "search needs --background");
    if (a.figures.size() != 1) return fail(usage_error, "search needs exactly one --figure");
    if (!a.output.empty())
        for (const std::string& in : {a.background, a.figures[0].path, a.figures[0].mask})
            if (!in.empty() && camo_io::same_file(a.output, in))
                return fail(usage_error, "output " + a.output + " is also an input: refusing to overwrite an input");
    camo::Scene scene;
    const int lc = load_scene(a, scene);
    if (lc != ok) return lc;
    const camo::FigureSpec& spec = scene.figures[0];
    camo::Expected<camo::PlacementSearch> ps =
        camo::PlacementSearch::create(scene.background.cview(), spec.image.cview(), spec.mask.cview(), a.options, spec);
    if (!ps.ok()) return fail(processing_error, ps.status().message());
    camo::SearchOptions so;
    so.top = a.top;
    std::vector<camo::PlacementScore> found;
    if (a.figures[0].has_at) {
        camo::Expected<camo::PlacementScore> r = ps->refine(spec.at, so);
        if (!r.ok()) return fail(processing_error, r.status().message());
        found.push_back(r.value());
    } else {
        camo::ProgressFn progress;
        if (!a.quiet) progress = progress_printer;
        camo::Expected<std::vector<camo::PlacementScore>> r = ps->global(spec.at, so, progress);
        if (!r.ok()) return fail(processing_error, r.status().message());
        found = std::move(r).value();
    }
    camo::JsonWriter j;
    j.begin_object();
    j.kv("background", a.background).kv("figure", a.figures[0].path);
    j.kv("mode", a.figures[0].has_at ? "local" : "global");
    j.key("placements").begin_array();
    for (const camo::PlacementScore& p : found) {
        j.begin_object().kv("x", p.at.x).kv("y", p.at.y).kv("angle", p.at.angle_deg).kv("scale", p.at.scale);
        j.kv("energy", p.energy).kv("evaluations", p.evaluations).end_object();
    }
    j.end_array();
    j.end_object();
    const std::string text = j.str() + "\n";
    if (a.output.empty()) {
        std::fputs(text.c_str(), stdout);
        return ok;
    }
    std::string err;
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

int main(int argc, char** argv) {
    if (argc >= 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
                      std::strcmp(argv[1], "help") == 0)) {
        std::fputs(kHelp, stdout);
        return ok;
    }
    if (argc >= 2 && std::strcmp(argv[1], "--version") == 0) {
        std::printf("camo %d.%d.%d\n", CAMO_VERSION_MAJOR, CAMO_VERSION_MINOR, CAMO_VERSION_PATCH);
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
        return fail(processing_error, e.what());
    } catch (const std::bad_alloc&) {
        return fail(processing_error, "out of memory");
    }
    return fail(usage_error, "unknown command '" + a.command + "' (generate, search, demo)");
}
