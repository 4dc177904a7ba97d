// camo-gallery: renders the bundled sample and (when present) photo scenes at the three
// difficulties and with each of the paper's baselines, scores every result, and writes a contact
// sheet (PNG), an HTML page with the scores and a JSON of the numbers.
//   camo-gallery [--data DIR] [--output-dir DIR] [--quick] [--seed N]
// Rows: one scene each. Columns: the figure pasted as is, camo easy, medium, hard, then the
// baselines alpha, poisson, texture-transfer, poisson-texture (crops around the figure).
// Figures of photo scenes are placed by the global placement search. --data defaults to
// ../shared/data beside the project when it exists.
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include "io.hpp"

#include <algorithm>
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

struct SceneDef {
    std::string name, background, figure;
    double figure_share;    // figure box side / background's shorter side (photo scenes)
    bool fixed = false;     // the sample: fixed placement
    camo::Placement at;
    camo::Rect crop;  // of the background file (empty: all of it)
    int upscale = 1;  // the background (after the crop) shown this many times larger
};

/// The background of a scene: the crop of the file, scaled up (bilinear), as RGB.
camo::Image<std::uint8_t> scene_background(const camo::Image<std::uint8_t>& file, const SceneDef& sd) {
    const camo::Rect r = sd.crop.empty() ? camo::Rect{0, 0, file.width(), file.height()} : sd.crop;
    const int f = std::max(1, sd.upscale);
    camo::Image<std::uint8_t> out(r.w * f, r.h * f, 3);
    for (int y = 0; y < out.height(); ++y)
        for (int x = 0; x < out.width(); ++x) {
            float px[4];
            camo::detail::sample_bilinear(file.cview(), r.x + (x + 0.5) / f, r.y + (y + 0.5) / f, px,
                                          camo::Border::clamp);
            for (int c = 0; c < 3; ++c) out.at(x, y, c) = camo::detail::to_u8(px[std::min(c, file.channels() - 1)]);
        }
    return out;
}

struct Column {
    std::string name;
    bool baseline;
    camo::Baseline method;
    camo::Difficulty difficulty;
};

struct Cell {
    camo::QualityScores q;
    camo::Findability f;
    double layout_texture = 0, fill_texture = 0;  // camo's columns (FigureReport)
    double ms = 0;
    camo::Image<std::uint8_t> tile;
};

camo::Image<std::uint8_t> crop_scale(const camo::Image<std::uint8_t>& img, camo::Rect r, int th) {
    const int tw = std::max(1, int(std::lround(double(r.w) * th / std::max(1, r.h))));
    camo::Image<std::uint8_t> out(tw, th, 3);
    for (int y = 0; y < th; ++y)
        for (int x = 0; x < tw; ++x) {
            float px[4];
            camo::detail::sample_bilinear(img.cview(), r.x + (x + 0.5) * r.w / tw, r.y + (y + 0.5) * r.h / th, px, camo::Border::clamp);
            for (int c = 0; c < 3; ++c) out.at(x, y, c) = camo::detail::to_u8(px[c]);
        }
    return out;
}

std::string fmt(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3f", v);
    return b;
}

}  // namespace

int main(int argc, char** argv) {
    std::string data = "", out_dir = "camo-gallery";
    bool quick = false;
    std::uint64_t seed = 1;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--quick") quick = true;
        else if (a == "--data" && i + 1 < argc) data = argv[++i];
        else if (a == "--output-dir" && i + 1 < argc) out_dir = argv[++i];
        else if (a == "--seed" && i + 1 < argc) seed = std::strtoull(argv[++i], nullptr, 10);
        else {
            std::fprintf(stderr, "usage: camo-gallery [--data DIR] [--output-dir DIR] [--quick] [--seed N]\n");
            return 2;
        }
    }
    if (data.empty()) {
        const std::string guess = std::string(CAMO_ASSET_DIR) + "/../../../shared/data";
        std::string err;
        camo::Image<std::uint8_t> probe;
        if (camo_io::load_image(guess + "/fg_horse.png", probe, err)) data = guess;
    }
    std::vector<SceneDef> scenes;
    {
        SceneDef s;
        s.name = "sample: canyon + cat face";
        s.background = std::string(CAMO_ASSET_DIR) + "/background.png";
        s.figure = std::string(CAMO_ASSET_DIR) + "/cat_face.png";
        s.fixed = true;
        s.at.x = 150;
        s.at.y = 182;
        s.at.scale = 0.6;
        scenes.push_back(s);
    }
    if (!data.empty() && !quick) {
        const char* pairs[][3] = {{"canyon + lion", "bg_black_canyon.jpg", "fg_lion.png"},
                                  {"cliff + horse", "bg_rock_cliff.jpg", "fg_horse.png"},
                                  {"mudstone + dog", "bg_mudstone.jpg", "fg_dog.png"},
                                  {"alps + horse", "bg_alpine_landscape.jpg", "fg_horse.png"},
                                  {"bark + lion", "bg_burnt_bark.jpg", "fg_lion.png"},
                                  {"meadow + dog", "bg_grass_meadow.jpg", "fg_dog.png"}};
        for (const auto& p : pairs) {
            SceneDef s;
            s.name = p[0];
            s.background = data + "/" + p[1];
            s.figure = data + "/" + p[2];
            s.figure_share = 0.3;
            scenes.push_back(s);
        }
        // large structures: stones about 50 px across (the bundled CC0 gravel at 2x)
        SceneDef gravel;
        gravel.name = "gravel + dog";
        gravel.background = std::string(CAMO_ASSET_DIR) + "/gravel.png";
        gravel.figure = data + "/fg_dog.png";
        gravel.figure_share = 0.3;
        gravel.upscale = 2;
        scenes.push_back(gravel);
        // a smooth background: the out-of-focus leaves left of the squirrel, at 2x
        SceneDef bokeh;
        bokeh.name = "bokeh + horse";
        bokeh.background = data + "/fg_squirrel.jpg";
        bokeh.figure = data + "/fg_horse.png";
        bokeh.figure_share = 0.3;
        bokeh.crop = camo::Rect{0, 0, 300, 426};
        bokeh.upscale = 2;
        // (placed by hand on the smoothest part: the search would keep off it, rightly, and the
        // scene is here to show what the fill does on a smooth background; the report warns)
        bokeh.fixed = true;
        bokeh.at.x = 212;
        bokeh.at.y = 428;
        bokeh.at.scale = 0.9;
        scenes.push_back(bokeh);
    }
    const std::vector<Column> cols = {
        {"pasted", true, camo::Baseline::alpha, camo::Difficulty::easy},
        {"camo easy", false, camo::Baseline::alpha, camo::Difficulty::easy},
        {"camo medium", false, camo::Baseline::alpha, camo::Difficulty::medium},
        {"camo hard", false, camo::Baseline::alpha, camo::Difficulty::hard},
        {"alpha", true, camo::Baseline::alpha, camo::Difficulty::easy},
        {"poisson", true, camo::Baseline::poisson, camo::Difficulty::easy},
        {"texture-transfer", true, camo::Baseline::texture_transfer, camo::Difficulty::easy},
        {"poisson-texture", true, camo::Baseline::poisson_texture, camo::Difficulty::easy}};
    const int th = 180;
    std::vector<std::vector<Cell>> grid;
    std::vector<std::string> names;
    std::string err;
    for (const SceneDef& sd : scenes) {
        camo::Image<std::uint8_t> bg_file, fg;
        if (!camo_io::load_image(sd.background, bg_file, err) || !camo_io::load_image(sd.figure, fg, err)) {
            std::fprintf(stderr, "camo-gallery: skipping %s: %s\n", sd.name.c_str(), err.c_str());
            continue;
        }
        const camo::Image<std::uint8_t> bg =
            sd.crop.empty() && sd.upscale == 1 ? std::move(bg_file) : scene_background(bg_file, sd);
        camo::Placement at = sd.at;
        camo::Options opt;
        opt.layout_texture_scores = true;  // (FigureReport::layout_texture_ratio, fill_texture_ratio)
        opt.seed = seed;
        if (!sd.fixed) {
            camo::Expected<camo::Mask> m = camo::binarize(fg.cview(), fg.channels() - 1);
            const camo::Rect b = m.ok() ? camo::mask_bbox(m->cview()) : camo::Rect{0, 0, fg.width(), fg.height()};
            at.scale = sd.figure_share * std::min(bg.width(), bg.height()) / std::max(b.w, b.h);
            camo::Expected<camo::PlacementSearch> ps = camo::PlacementSearch::create(bg.cview(), fg.cview(), {}, opt);
            camo::SearchOptions so;
            so.top = 1;
            camo::Expected<std::vector<camo::PlacementScore>> best =
                ps.ok() ? ps->global(at, so) : camo::Expected<std::vector<camo::PlacementScore>>(ps.status());
            if (!best.ok() || best->empty()) {
                std::fprintf(stderr, "camo-gallery: %s: %s\n", sd.name.c_str(), best.status().message().c_str());
                continue;
            }
            at = best->front().at;
        }
        std::fprintf(stderr, "%s: figure at (%.0f, %.0f) angle %.1f scale %.3f\n", sd.name.c_str(), at.x, at.y,
                     at.angle_deg, at.scale);
        camo::Scene scene(bg.cview());
        scene.add_figure(fg.cview(), at);
        std::vector<Cell> row;
        camo::Rect box;
        // findability of every column against the same two ends: the background alone and the
        // figure pasted as is
        camo::Expected<camo::PlacedFigure> placed = camo::place_figure(fg.cview(), {}, at, bg.width(), bg.height());
        camo::Expected<camo::Image<float>> fig_L = camo::to_luminance(placed->rgb.cview());
        camo::Expected<camo::Image<float>> bg_L = camo::to_luminance(bg.cview());
        for (const Column& c : cols) {
            camo::Expected<camo::Result> r = [&]() -> camo::Expected<camo::Result> {
                try {
                    if (c.name == "pasted") {
                        camo::Options o = opt;
                        return camo::camouflage_baseline(scene, camo::Baseline::alpha, o);
                    }
                    if (c.baseline) return camo::camouflage_baseline(scene, c.method, opt);
                    camo::Options o = opt;
                    o.difficulty = c.difficulty;
                    return camo::camouflage(scene, o);
                } catch (const camo::Error& e) {
                    return e.status();
                }
            }();
            if (!r.ok()) {
                std::fprintf(stderr, "camo-gallery: %s / %s: %s\n", sd.name.c_str(), c.name.c_str(), r.status().message().c_str());
                return 4;
            }
            Cell cell;
            cell.q = r->report.figures[0].quality;
            cell.layout_texture = r->report.figures[0].layout_texture_ratio;
            cell.fill_texture = r->report.figures[0].fill_texture_ratio;
            const auto find_of = [&](const camo::Image<std::uint8_t>& img) {
                camo::Expected<camo::Image<float>> L = camo::to_luminance(img.cview());
                camo::Expected<camo::Findability> f =
                    camo::score_findability(L->cview(), placed->mask.cview(), fig_L->cview(), bg_L->cview());
                return f.ok() ? f.value() : camo::Findability();
            };
            cell.ms = r->report.total_ms;
            if (c.name == "pasted") {
                // the figure as is: its own pixels over the background, scored the same way
                camo::Expected<camo::PlacedFigure> pf = camo::place_figure(fg.cview(), {}, at, bg.width(), bg.height());
                camo::Image<std::uint8_t> img = camo::Image<std::uint8_t>::copy_of(r->image.cview());
                for (int y = 0; y < img.height(); ++y)
                    for (int x = 0; x < img.width(); ++x)
                        if (pf->mask.at(x, y))
                            for (int ch = 0; ch < 3; ++ch) img.at(x, y, ch) = pf->rgb.at(x, y, ch);
                camo::Expected<camo::Image<float>> L = camo::to_luminance(pf->rgb.cview());
                camo::Expected<camo::QualityContext> qc = camo::QualityContext::try_create(pf->mask.cview(), L->cview());
                if (qc.ok() && qc->try_set_background(bg.cview()).ok()) {
                    camo::Expected<camo::QualityScores> q = qc->try_score(img.cview());
                    if (q.ok()) cell.q = q.value();
                    cell.layout_texture = cell.fill_texture = 0;  // (the camo run's, not this image's)
                }
                r->image = std::move(img);
            }
            cell.f = find_of(r->image);
            if (box.empty()) {
                const camo::Rect b = r->figures[0].bbox;
                const int m = std::max(b.w, b.h) / 3;
                box.x = std::max(0, b.x - m);
                box.y = std::max(0, b.y - m);
                box.w = std::min(bg.width(), b.right() + m) - box.x;
                box.h = std::min(bg.height(), b.bottom() + m) - box.y;
            }
            cell.tile = crop_scale(r->image, box, th);
            std::fprintf(stderr,
                         "  %-17s immersion %.3f outline %.3f recognisability %.3f findability %.3f rank %zu texture %.2f "
                         "outline/own %.2f layout %.2f fill %.2f smooth %.2f busy %.2f (%.0f ms)\n",
                         c.name.c_str(), cell.q.immersion, cell.q.outline, cell.q.recognisability, cell.f.normalised,
                         cell.f.rank, cell.q.texture_ratio, cell.q.outline_ratio, cell.layout_texture, cell.fill_texture,
                         cell.q.smooth_share, cell.q.busy_share, cell.ms);
            row.push_back(std::move(cell));
        }
        grid.push_back(std::move(row));
        names.push_back(sd.name);
    }
    if (grid.empty()) return 3;
    // contact sheet: rows of tiles, 4 px gaps
    int sheet_w = 0;
    for (const auto& row : grid) {
        int w = 4;
        for (const Cell& c : row) w += c.tile.width() + 4;
        sheet_w = std::max(sheet_w, w);
    }
    const int sheet_h = 4 + int(grid.size()) * (th + 4);
    camo::Image<std::uint8_t> sheet(sheet_w, sheet_h, 3, 255);
    for (std::size_t r = 0; r < grid.size(); ++r) {
        int x0 = 4;
        const int y0 = 4 + int(r) * (th + 4);
        for (const Cell& c : grid[r]) {
            for (int y = 0; y < c.tile.height(); ++y)
                for (int x = 0; x < c.tile.width(); ++x)
                    for (int ch = 0; ch < 3; ++ch) sheet.at(x0 + x, y0 + y, ch) = c.tile.at(x, y, ch);
            x0 += c.tile.width() + 4;
        }
    }
    if (!camo_io::make_dir(out_dir, err) || !camo_io::write_png(out_dir + "/contact_sheet.png", sheet.cview(), err))
        return std::fprintf(stderr, "camo-gallery: %s\n", err.c_str()), 5;
    for (std::size_t r = 0; r < grid.size(); ++r)
        for (std::size_t c = 0; c < cols.size(); ++c) {
            std::string fn = "tile_" + std::to_string(r) + "_" + cols[c].name + ".png";
            for (char& ch : fn)
                if (ch == ' ') ch = '_';
            if (!camo_io::write_png(out_dir + "/" + fn, grid[r][c].tile.cview(), err))
                return std::fprintf(stderr, "camo-gallery: %s\n", err.c_str()), 5;
        }
    // HTML and JSON with the scores, plus the means per column
    std::string html = "<!doctype html><meta charset=utf-8><title>camo gallery</title>\n"
                       "<style>body{font:14px sans-serif;margin:2em}td,th{padding:4px 8px;text-align:center}"
                       "img{height:180px}</style>\n<h1>camo gallery</h1>\n"
                       "<p>Each row a scene, each column a method. Scores: immersion (1 = the figure's texture "
                       "is as close to its surroundings as they are to themselves; higher hides better), outline "
                       "(edge strength along the figure's outline over the background's own, about 1 = no "
                       "visible outline; lower hides better), recognisability (correlation of the smoothed "
                       "luminance with the figure's own), findability (how much the figure's blurred luminance "
                       "layout stands out at its place against every other place: 0 = the background alone, "
                       "1 = the figure pasted as is; rank 1 = the best response in the image).</p>\n";
    camo::detail::JsonWriter j;
    j.begin_object().kv("seed", double(seed)).key("scenes").begin_array();
    std::vector<double> mi(cols.size(), 0), mo(cols.size(), 0), mr(cols.size(), 0), mf(cols.size(), 0);
    std::vector<int> first(cols.size(), 0);
    for (std::size_t r = 0; r < grid.size(); ++r) {
        html += "<h2>" + names[r] + "</h2>\n<table><tr>";
        for (const Column& c : cols) html += "<th>" + c.name + "</th>";
        html += "</tr>\n<tr>";
        j.begin_object().kv("name", names[r]).key("results").begin_array();
        for (std::size_t c = 0; c < cols.size(); ++c) {
            std::string fn = "tile_" + std::to_string(r) + "_" + cols[c].name + ".png";
            for (char& ch : fn)
                if (ch == ' ') ch = '_';
            html += "<td><img src=\"" + fn + "\"></td>";
            const camo::QualityScores& q = grid[r][c].q;
            const camo::Findability& f = grid[r][c].f;
            j.begin_object().kv("method", cols[c].name).kv("immersion", q.immersion).kv("outline", q.outline)
                .kv("recognisability", q.recognisability).kv("findability", f.normalised).kv("rank", f.rank)
                .kv("multiscale_immersion", q.multiscale_immersion).kv("texture_ratio", q.texture_ratio)
                .kv("outline_ratio", q.outline_ratio).kv("layout_texture_ratio", grid[r][c].layout_texture)
                .kv("fill_texture_ratio", grid[r][c].fill_texture).kv("ms", grid[r][c].ms).end_object();
            mf[c] += f.normalised / double(grid.size());
            first[c] += f.rank == 1;
            mi[c] += q.immersion / double(grid.size());
            mo[c] += q.outline / double(grid.size());
            mr[c] += q.recognisability / double(grid.size());
        }
        j.end_array().end_object();
        html += "</tr>\n<tr>";
        for (std::size_t c = 0; c < cols.size(); ++c) {
            const camo::QualityScores& q = grid[r][c].q;
            html += "<td>imm " + fmt(q.immersion) + "<br>outl " + fmt(q.outline) + "<br>rec " + fmt(q.recognisability) +
                    "<br>tex/own " + fmt(q.texture_ratio) + "<br>outl/own " + fmt(q.outline_ratio) +
                    (grid[r][c].fill_texture > 0 ? "<br>tex/layout " + fmt(grid[r][c].fill_texture) : std::string()) +
                    "<br>find " + fmt(grid[r][c].f.normalised) + " (rank " + std::to_string(grid[r][c].f.rank) + ")</td>";
        }
        html += "</tr></table>\n";
    }
    j.end_array().key("means").begin_array();
    html += "<h2>Means over " + std::to_string(grid.size()) + " scenes</h2>\n<table><tr><th>method</th><th>immersion</th>"
            "<th>outline</th><th>recognisability</th><th>findability</th><th>rank 1</th></tr>\n";
    std::printf("%-18s %10s %10s %16s %12s %7s   (means over %zu scenes)\n", "method", "immersion", "outline",
                "recognisability", "findability", "rank 1", grid.size());
    for (std::size_t c = 0; c < cols.size(); ++c) {
        j.begin_object().kv("method", cols[c].name).kv("immersion", mi[c]).kv("outline", mo[c]).kv("recognisability", mr[c])
            .kv("findability", mf[c]).kv("rank_first", first[c]).end_object();
        html += "<tr><td>" + cols[c].name + "</td><td>" + fmt(mi[c]) + "</td><td>" + fmt(mo[c]) + "</td><td>" + fmt(mr[c]) +
                "</td><td>" + fmt(mf[c]) + "</td><td>" + std::to_string(first[c]) + "/" + std::to_string(grid.size()) +
                "</td></tr>\n";
        std::printf("%-18s %10.3f %10.3f %16.3f %12.3f %4d/%zu\n", cols[c].name.c_str(), mi[c], mo[c], mr[c], mf[c],
                    first[c], grid.size());
    }
    html += "</table>\n<p><img src=\"contact_sheet.png\" style=\"height:auto;max-width:100%\"></p>\n";
    j.end_array().end_object();
    if (!camo_io::write_text(out_dir + "/index.html", html, err) || !camo_io::write_text(out_dir + "/scores.json", j.str() + "\n", err))
        return std::fprintf(stderr, "camo-gallery: %s\n", err.c_str()), 5;
    std::fprintf(stderr, "gallery written to %s/ (contact_sheet.png, index.html, scores.json)\n", out_dir.c_str());
    return 0;
}
