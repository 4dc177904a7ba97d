// camo - the stage images (Options::stage_images) and the answer overlay.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_STAGE_IMAGES_HPP
#define CAMO_DETAIL_STAGE_IMAGES_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/stage_images.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {

inline Image<std::uint8_t> grey_map(const ConstImageView<float>& m, const ConstImageView<std::uint8_t>& region,
                                    std::uint8_t outside) {
    Image<std::uint8_t> out = image_like<std::uint8_t>(m, 3, outside);
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x) {
            if (!region.empty() && !region.at(x, y)) continue;
            const std::uint8_t v = to_u8(m.at(x, y) * 2.55f);
            std::uint8_t* p = out.px(x, y);
            p[0] = p[1] = p[2] = v;
        }
    return out;
}

}  // namespace detail

inline Status Session::add_stage_images(const Image<float>& target, SynthesisResult& sr, Result& res) const {
    const int W = W_, H = H_;
    const ConstImageView<std::uint8_t> bg = bg_rgb_.cview();
    auto add = [&](const char* name, Image<std::uint8_t> img) {
        res.stages.push_back(StageImage{name, std::move(img)});
    };
    if (!warp_stage_.empty()) add("00_background_warped", Image<std::uint8_t>::copy_of(warp_stage_.cview()));
    add("01_background_quantized", detail::grey_map(bg_map_.cview(), ConstImageView<std::uint8_t>(), 0));
    add("02_background_segments", false_colour(bg_seg_));
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        const std::string p = "03_figure" + detail::num(double(i + 1));
        const Segmentation& fs = prepared_[i].segmentation;
        Image<float> own;
        CAMO_DETAIL_ASSIGN(own, detail::create_image<float>(W, H, 1, 0.0f, opt_.context.limits));
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const std::int32_t id = fs.labels.at(x, y);
                if (id >= 0) own.at(x, y) = fs.segments[std::size_t(id)].value;
            }
        res.stages.push_back({p + "_quantized", detail::grey_map(own.cview(), placed_[i].mask.cview(), 0)});
        res.stages.push_back({p + "_segments", false_colour(fs)});
        res.stages.push_back({p + "_graph", draw_luminance_graph(bg, prepared_[i], bg_seg_)});
        if (!critical_[i].empty()) {
            // the key features kept clear of distractors (red) over the figure's quantized map
            Image<std::uint8_t> crit = Image<std::uint8_t>::copy_of(res.stages[res.stages.size() - 3].image.cview());
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x)
                    if (critical_[i].at(x, y)) {
                        std::uint8_t* d = crit.px(x, y);
                        d[0] = 255;
                        d[1] = static_cast<std::uint8_t>(d[1] / 2);
                        d[2] = static_cast<std::uint8_t>(d[2] / 2);
                    }
            res.stages.push_back({p + "_critical", std::move(crit)});
        }
    }
    add("04_optimised_map", detail::grey_map(target.cview(), ConstImageView<std::uint8_t>(), 0));
    add("05_scaffold", std::move(sr.scaffold));
    add("06_seams", std::move(sr.seams));
    Image<std::uint8_t> prov;  // source x in red, source y in green
    CAMO_DETAIL_ASSIGN(prov, detail::create_image<std::uint8_t>(W, H, 3, 0, opt_.context.limits));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::int32_t p = res.provenance.at(x, y);
            std::uint8_t* d = prov.px(x, y);
            if (p < 0) {
                d[0] = d[1] = d[2] = static_cast<std::uint8_t>(res.image.at(x, y, 0) / 4);
                continue;
            }
            d[0] = static_cast<std::uint8_t>(255 * (p % W) / std::max(1, W - 1));
            d[1] = static_cast<std::uint8_t>(255 * (p / W) / std::max(1, H - 1));
            d[2] = 128;
        }
    add("06_provenance", std::move(prov));
    add("07_result", Image<std::uint8_t>::copy_of(res.image.cview()));
    return Status();
}

/// The result dimmed, each figure outlined and numbered (for people checking the answer).
inline Image<std::uint8_t> answer_overlay(const Result& r) {
    Image<std::uint8_t> out = Image<std::uint8_t>::copy_of(r.image.cview());
    for (auto& v : out.storage()) v = static_cast<std::uint8_t>(v * 2 / 5);
    ImageView<std::uint8_t> ov = out.view();
    for (int y = 0; y < out.height(); ++y)
        for (int x = 0; x < out.width(); ++x)
            if (r.answer_key.at(x, y)) {
                const std::uint8_t* s = r.image.px(x, y);
                std::uint8_t* d = out.px(x, y);
                for (int c = 0; c < 3; ++c) d[c] = s[c];
            }
    for (const FigureKey& k : r.figures) {
        const Rgb c = Rgb{255, 220, 0};
        for (std::size_t i = 0; i < k.outline.size(); ++i) {
            const Vec2 a = k.outline[i], b = k.outline[(i + 1) % k.outline.size()];
            detail::draw_line(ov, a.x, a.y, b.x, b.y, 2.0, c);
        }
        detail::draw_number(ov, k.bbox.x, std::max(0, k.bbox.y - 14), k.id, 2, c);
    }
    return out;
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_STAGE_IMAGES_HPP
