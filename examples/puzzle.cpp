// camo-puzzle: a hidden-object puzzle generator, as a game would use the library. It picks where
// each figure hides best with the global placement search, hides them all at one difficulty and
// writes the puzzle image, the answer key and a JSON of hit regions (box, outline polygon, centre)
// that a game loads to check the player's clicks.
//   camo-puzzle [--background BG] [--figure FG [--scale S]]... [--difficulty D] [--seed N]
//               [--output-dir DIR] [--quiet]
// Without --figure it hides the bundled cat face twice in the bundled canyon.
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include "io.hpp"
#include "spots.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#ifndef CAMO_ASSET_DIR
#define CAMO_ASSET_DIR "examples/assets"
#endif

namespace {

struct FigureArg {
    std::string path;
    double scale = 0.5;
};

int usage(const char* msg) {
    std::fprintf(stderr, "camo-puzzle: %s\nusage: camo-puzzle [--background BG] [--figure FG [--scale S]]... "
                         "[--difficulty easy|medium|hard] [--seed N] [--output-dir DIR] [--quiet]\n", msg);
    return 2;
}

}  // namespace

int main(int argc, char** argv) {
    std::string background = std::string(CAMO_ASSET_DIR) + "/background.png", out_dir = "camo-puzzle";
    std::vector<FigureArg> figures;
    camo::Options options;
    bool quiet = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--quiet") {
            quiet = true;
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
        } else if (a == "--output-dir") out_dir = v;
        else return usage(("unknown option " + a).c_str());
    }
    if (figures.empty()) figures = {{std::string(CAMO_ASSET_DIR) + "/cat_face.png", 0.45}, {std::string(CAMO_ASSET_DIR) + "/cat_face.png", 0.35}};

    std::string err;
    camo::Image<std::uint8_t> bg;
    if (!camo_io::load_image(background, bg, err)) return std::fprintf(stderr, "camo-puzzle: %s\n", err.c_str()), 3;
    camo::Scene scene(bg.cview());
    camo_spots::Taken taken;
    for (const FigureArg& f : figures) {
        camo::Image<std::uint8_t> img;
        if (!camo_io::load_image(f.path, img, err)) return std::fprintf(stderr, "camo-puzzle: %s\n", err.c_str()), 3;
        // 1. where does it hide best? (global search: the ten best placements, best first)
        camo::Expected<camo::PlacementSearch> ps = camo::PlacementSearch::create(bg.cview(), img.cview(), {}, options);
        if (!ps.ok()) return std::fprintf(stderr, "camo-puzzle: %s: %s\n", f.path.c_str(), ps.status().message().c_str()), 4;
        camo::Placement like;
        like.scale = f.scale;
        camo::Expected<std::vector<camo::PlacementScore>> top = ps->global(like);
        if (!top.ok()) return std::fprintf(stderr, "camo-puzzle: %s: %s\n", f.path.c_str(), top.status().message().c_str()), 4;
        // 2. the best one that keeps clear of the figures already placed
        const double r = camo_spots::figure_radius(img, f.scale);
        const camo::PlacementScore* pick = camo_spots::pick_clear(top.value(), r, taken);
        if (!pick) return std::fprintf(stderr, "camo-puzzle: no free place left for %s\n", f.path.c_str()), 4;
        if (!quiet)
            std::fprintf(stderr, "%s: hiding at (%.0f, %.0f), angle %.1f, energy %.2f, hideability %.2f\n", f.path.c_str(),
                         pick->at.x, pick->at.y, pick->at.angle_deg, pick->energy, pick->hideability);
        taken.push_back({pick->at, r});
        scene.add_figure(img.cview(), pick->at).name = f.path;
    }
    // 3. hide them all
    camo::Expected<camo::Result> res = camo::try_camouflage(scene, options);
    if (!res.ok()) return std::fprintf(stderr, "camo-puzzle: %s\n", res.status().message().c_str()), 4;
    // 4. the puzzle, its answer key and the hit regions
    camo::detail::JsonWriter j;
    j.begin_object().kv("image", "puzzle.png").kv("answer_key", "answer_key.png");
    j.kv("width", res->image.width()).kv("height", res->image.height());
    j.kv("difficulty", camo::difficulty_name(options.difficulty)).kv("seed", double(options.seed));
    j.key("figures").begin_array();
    for (std::size_t i = 0; i < res->figures.size(); ++i) {
        const camo::FigureKey& k = res->figures[i];
        j.begin_object().kv("id", k.id).kv("name", scene.figures[i].name);
        j.key("centre").numbers(std::vector<double>{scene.figures[i].at.x, scene.figures[i].at.y});
        j.key("bbox").numbers(std::vector<int>{k.bbox.x, k.bbox.y, k.bbox.w, k.bbox.h});
        std::vector<double> poly;
        for (const camo::Vec2& p : k.outline) {
            poly.push_back(p.x);
            poly.push_back(p.y);
        }
        j.key("outline_xy").numbers(poly);
        j.end_object();
    }
    j.end_array().end_object();
    if (!camo_io::make_dir(out_dir, err) || !camo_io::write_png(out_dir + "/puzzle.png", res->image.cview(), err) ||
        !camo_io::write_png(out_dir + "/answer_key.png", res->answer_key.cview(), err) ||
        !camo_io::write_png(out_dir + "/answer_overlay.png", camo::answer_overlay(res.value()).cview(), err) ||
        !camo_io::write_text(out_dir + "/hits.json", j.str() + "\n", err))
        return std::fprintf(stderr, "camo-puzzle: %s\n", err.c_str()), 5;
    if (!quiet) std::fprintf(stderr, "puzzle written to %s/ (puzzle.png, answer_key.png, answer_overlay.png, hits.json)\n", out_dir.c_str());
    return 0;
}
