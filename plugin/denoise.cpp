// SPDX-License-Identifier: Apache-2.0
// The ImageBufAlgo-style entry points: find channels, resolve the ROI, run the engine.
#include "specden/denoise.h"

#include "plugin/aov.h"
#include "core/error.h"
#include "core/unet_filter.h"

#include <OpenImageIO/imagebufalgo.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

namespace specden {

namespace {

std::string image_name(const OIIO::ImageBuf& buf, const char* fallback)
{
    return buf.name().empty() ? std::string(fallback) : std::string(buf.name());
}

/// The channels `idx` of `buf` over `roi`, packed as floats in that order.
std::vector<float> packed_channels(const OIIO::ImageBuf& buf, const std::vector<int>& idx,
                                   OIIO::ROI roi)
{
    OIIO::ImageBuf picked = OIIO::ImageBufAlgo::channels(buf, int(idx.size()), idx);
    if (picked.has_error())
        SPECDEN_ERROR(image_name(buf, "image"), ": ", picked.geterror());
    roi.chbegin = 0;
    roi.chend = int(idx.size());
    std::vector<float> data(size_t(roi.width()) * roi.height() * idx.size());
    if (!picked.get_pixels(roi, OIIO::TypeDesc::FLOAT, data.data()))
        SPECDEN_ERROR(image_name(buf, "image"), ": ", picked.geterror());
    return data;
}

/// Everything prepared for the engine: packed inputs over the ROI.
struct Prepared {
    OIIO::ROI roi;
    std::vector<int> color_channels;
    std::vector<float> color, albedo, normal, depth;
};

Prepared prepare_denoise(const OIIO::ImageBuf& color, const Aux& aux,
                         const core::Features& features, OIIO::ROI roi)
{
    const std::string color_name = image_name(color, "colour image");
    if (!color.initialized())
        SPECDEN_ERROR(color_name, ": image is not initialised",
                      color.has_error() ? ": " + color.geterror() : std::string());
    // ImageBuf reads lazily; force it so a truncated file fails here, with its name.
    if (!const_cast<OIIO::ImageBuf&>(color).read())
        SPECDEN_ERROR(color_name, ": ", color.geterror());
    Prepared p;
    p.roi = roi.defined() ? OIIO::roi_intersection(roi, color.roi()) : color.roi();
    p.roi.zbegin = 0;
    p.roi.zend = 1;
    if (p.roi.width() <= 0 || p.roi.height() <= 0)
        SPECDEN_ERROR(color_name, ": region to denoise is empty");

    auto find = [&](AovKind kind, const OIIO::ImageBuf& given, const std::string& names,
                    std::vector<float>& out) {
        const OIIO::ImageBuf& src = given.initialized() ? given : color;
        const std::string src_name = image_name(src, name_of(kind));
        if (&src != &color) {
            if (!const_cast<OIIO::ImageBuf&>(src).read())
                SPECDEN_ERROR(src_name, ": ", src.geterror());
            const OIIO::ROI r = src.roi();
            if (r.xbegin > p.roi.xbegin || r.ybegin > p.roi.ybegin || r.xend < p.roi.xend ||
                r.yend < p.roi.yend)
                SPECDEN_ERROR(src_name, ": ", name_of(kind), " data window ", r.width(), "x",
                              r.height(), "+", r.xbegin, "+", r.ybegin,
                              " does not cover the colour image's ", p.roi.width(), "x",
                              p.roi.height(), "+", p.roi.xbegin, "+", p.roi.ybegin);
        }
        std::string tried;
        std::vector<int> idx = find_aov_channels(src.spec(), kind, names, &tried);
        if (idx.empty())
            SPECDEN_ERROR(src_name, ": no ", name_of(kind), " channels (tried ", tried, "; found ",
                          channel_list(src.spec()), ")");
        out = packed_channels(src, idx, p.roi);
        return idx;
    };
    p.color_channels = find(AovKind::Color, OIIO::ImageBuf(), aux.color_channels, p.color);
    if (features.albedo) find(AovKind::Albedo, aux.albedo, aux.albedo_channels, p.albedo);
    if (features.normal) find(AovKind::Normal, aux.normal, aux.normal_channels, p.normal);
    if (features.depth) find(AovKind::Depth, aux.depth, aux.depth_channels, p.depth);
    return p;
}

core::FilterOptions filter_options(const Options& opt)
{
    if (opt.max_memory_mb <= 0)
        SPECDEN_ERROR("maxmem ", opt.max_memory_mb, " MiB: expected a positive size");
    if (opt.tile < 0)
        SPECDEN_ERROR("tile ", opt.tile, ": expected a positive size or 0 for automatic");
    if (!(opt.exposure >= 0) || !std::isfinite(opt.exposure))
        SPECDEN_ERROR("exposure ", opt.exposure, ": expected a positive number or 0 for automatic");
    core::FilterOptions f;
    f.precision = core::parse_precision(opt.precision);
    f.exposure = opt.exposure;
    f.max_memory_bytes = size_t(opt.max_memory_mb) << 20;
    f.tile_px = opt.tile;
    return f;
}

std::string non_finite_line(const char* what, const core::NonFiniteCount& n)
{
    if (n.total() == 0)
        return {};
    return std::string("\nwarning: ") + what + ": " + std::to_string(n.nan) + " NaN and " +
           std::to_string(n.inf) + " Inf values, replaced by 0";
}

}  // namespace

std::string shipped_model_path(const std::string& name)
{
    const std::string file = name + ".safetensors";
    std::vector<std::string> dirs;
    if (const char* env = std::getenv("SPECDEN_MODELS"); env && *env)
        dirs.emplace_back(env);
    dirs.emplace_back(SPECDEN_INSTALL_MODELS_DIR);
    dirs.emplace_back(SPECDEN_SOURCE_MODELS_DIR);
    for (const auto& d : dirs)
        if (std::ifstream(d + "/" + file))
            return d + "/" + file;
    return std::string(SPECDEN_INSTALL_MODELS_DIR) + "/" + file;
}

struct Denoiser::Impl {
    Options opt;
    std::unique_ptr<core::UNetFilter> filter;
    std::string error;
};

Denoiser::Denoiser(const Options& opt) : m_impl(std::make_unique<Impl>())
{
    m_impl->opt = opt;
    try {
        const std::string path = opt.model.empty() ? shipped_model_path("srd") : opt.model;
        m_impl->filter = std::make_unique<core::UNetFilter>(core::Model::load(path),
                                                            filter_options(opt));
    } catch (const std::exception& e) {
        m_impl->error = e.what();
    }
}

Denoiser::~Denoiser() = default;
Denoiser::Denoiser(Denoiser&&) noexcept = default;
Denoiser& Denoiser::operator=(Denoiser&&) noexcept = default;

bool Denoiser::ok() const { return m_impl->filter != nullptr; }
const std::string& Denoiser::error() const { return m_impl->error; }

bool Denoiser::run(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Aux& aux, OIIO::ROI roi,
                   int nthreads, Report* report)
{
    if (!ok()) {
        dst.errorfmt("{}", m_impl->error);
        return false;
    }
    try {
        core::UNetFilter& filter = *m_impl->filter;
        Prepared p = prepare_denoise(color, aux, filter.model().features(), roi);
        const int w = p.roi.width(), h = p.roi.height();
        core::InputImages in;
        in.color = core::ImageView::packed(p.color.data(), w, h, 3);
        if (!p.albedo.empty()) in.albedo = core::ImageView::packed(p.albedo.data(), w, h, 3);
        if (!p.normal.empty()) in.normal = core::ImageView::packed(p.normal.data(), w, h, 3);
        if (!p.depth.empty()) in.depth = core::ImageView::packed(p.depth.data(), w, h, 1);
        std::vector<float> out(size_t(w) * h * 3);
        core::FilterReport r =
            filter.execute(in, core::ImageView::packed(out.data(), w, h, 3), nthreads);

        OIIO::ImageBuf result = OIIO::ImageBufAlgo::crop(color, p.roi);
        if (result.has_error())
            SPECDEN_ERROR(image_name(color, "colour image"), ": ", result.geterror());
        for (int c = 0; c < 3; ++c) {
            OIIO::ROI ch = p.roi;
            ch.chbegin = p.color_channels[c];
            ch.chend = ch.chbegin + 1;
            result.set_pixels(ch, OIIO::TypeDesc::FLOAT, out.data() + c, 3 * sizeof(float),
                              size_t(w) * 3 * sizeof(float));
        }
        if (report) {
            report->summary = filter.model().source() + ": network " + filter.model().net().name +
                              (filter.model().trained() ? "" : " (UNTRAINED weights)") + ", " +
                              r.summary() + non_finite_line("colour", r.color_non_finite) +
                              non_finite_line("albedo", r.albedo_non_finite) +
                              non_finite_line("normal", r.normal_non_finite) +
                              non_finite_line("depth", r.depth_non_finite);
            report->non_finite = r.non_finite_total();
            report->model_trained = filter.model().trained();
        }
        dst = std::move(result);
        return true;
    } catch (const std::exception& e) {
        dst.errorfmt("{}", e.what());
        return false;
    }
}

bool denoise(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Aux& aux, const Options& opt,
             OIIO::ROI roi, int nthreads, Report* report)
{
    Denoiser d(opt);
    return d.run(dst, color, aux, roi, nthreads, report);
}

OIIO::ImageBuf denoise(const OIIO::ImageBuf& color, const Aux& aux, const Options& opt,
                       OIIO::ROI roi, int nthreads, Report* report)
{
    OIIO::ImageBuf dst;
    if (!denoise(dst, color, aux, opt, roi, nthreads, report) && !dst.has_error())
        dst.errorfmt("specden::denoise: unknown error");
    return dst;
}

}  // namespace specden
