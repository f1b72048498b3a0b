// SPDX-License-Identifier: Apache-2.0
#include "plugin/steps/prepare.h"

#include "core/util/error.h"
#include "plugin/steps/aov.h"
#include "plugin/steps/shipped_models.h"

#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <fstream>

namespace specden {

std::string image_name(const OIIO::ImageBuf& buf, const char* fallback)
{
    return buf.name().empty() ? std::string(fallback) : std::string(buf.name());
}

std::vector<float> packed_channels(const OIIO::ImageBuf& buf, const std::vector<int>& idx,
                                   OIIO::ROI roi)
{
    // Straight from the image into the packed buffer, one channel at a time with
    // the packed pixel stride: one copy, in any channel order, from any layout
    // (files, and arrays wrapped with their own strides).
    const size_t n = idx.size();
    std::vector<float> data(size_t(roi.width()) * roi.height() * n);
    // Channels that follow each other in the image (R, G, B; Albedo.R, .G, .B) are
    // taken in one pass over the frame, not one pass each.
    for (size_t c = 0; c < n;) {
        size_t run = 1;
        while (c + run < n && idx[c + run] == idx[c] + int(run)) ++run;
        roi.chbegin = idx[c];
        roi.chend = idx[c] + int(run);
        if (!buf.get_pixels(roi, OIIO::TypeDesc::FLOAT, data.data() + c, OIIO::stride_t(n * sizeof(float)),
                            OIIO::stride_t(n * sizeof(float) * size_t(roi.width()))))
            SPECDEN_ERROR(image_name(buf, "image"), ": ", buf.geterror());
        c += run;
    }
    return data;
}

void force_read(const OIIO::ImageBuf& buf, const std::string& name)
{
    // ImageBuf reads lazily through the image cache, and a truncated file then
    // yields zeros without an error; a forced read fails here, with the file's name.
    if (!buf.initialized())
        SPECDEN_ERROR(name, ": image is not initialised",
                      buf.has_error() ? ": " + buf.geterror() : std::string());
    // Buffers already in memory (read, or edited by the caller) are left alone.
    const bool in_memory =
        buf.storage() == OIIO::ImageBuf::LOCALBUFFER || buf.storage() == OIIO::ImageBuf::APPBUFFER;
    if (!in_memory && !const_cast<OIIO::ImageBuf&>(buf).read(buf.subimage(), buf.miplevel(), true,
                                                              OIIO::TypeDesc::FLOAT))
        SPECDEN_ERROR(name, ": ", buf.geterror());
}

namespace {

/// AOVs in the other parts of a multi-part EXR: a part may hold bare channels ("X")
/// under a part name ("N"), matched as "<part>.<channel>", or the names renderers
/// write ("Albedo.R"). Prefixed names are tried in every part first, so that a bare
/// "Z" of a normal part is not taken for depth.
std::vector<int> find_in_parts(const OIIO::ImageBuf& color, AovKind kind, const std::string& names,
                               OIIO::ImageBuf& part, std::string& part_name)
{
    const std::string file(color.name());
    if (file.empty())
        return {};
    for (bool prefixed : {true, false})
        for (int s = 0; s < color.nsubimages(); ++s) {
            if (s == color.subimage())
                continue;
            OIIO::ImageBuf candidate(file, s, 0);
            if (!candidate.init_spec(file, s, 0))
                continue;
            OIIO::ImageSpec spec = candidate.spec();
            if (prefixed) {
                const std::string prefix = spec.get_string_attribute("oiio:subimagename");
                if (prefix.empty())
                    continue;
                for (auto& n : spec.channelnames)
                    n = prefix + "." + n;
            }
            std::vector<int> idx = find_aov_channels(spec, kind, names);
            if (!idx.empty()) {
                part = std::move(candidate);
                part_name = file + " (part " + std::to_string(s) + ")";
                return idx;
            }
        }
    return {};
}

core::Model load_model(const std::string& path, const char* shipped)
{
    return core::Model::load(path.empty() ? find_shipped_model(shipped) : path);
}

}  // namespace

core::InputImages Prepared::images()
{
    const int w = roi.width(), h = roi.height();
    core::InputImages in;
    in.color = core::ImageView::packed(color.data(), w, h, 3);
    if (!albedo.empty()) in.albedo = core::ImageView::packed(albedo.data(), w, h, 3);
    if (!normal.empty()) in.normal = core::ImageView::packed(normal.data(), w, h, 3);
    if (!depth.empty()) in.depth = core::ImageView::packed(depth.data(), w, h, 1);
    if (!variance.empty()) in.variance = core::ImageView::packed(variance.data(), w, h, 3);
    return in;
}

core::ImageView Prepared::luma_view()
{
    if (luma.empty()) return {};
    return core::ImageView::packed(luma.data(), roi.width(), roi.height(), 3);
}

Prepared prepare_denoise(const OIIO::ImageBuf& color, const Aux& aux, const core::Features& features,
                         OIIO::ROI roi, bool want_luma, const core::Features& if_present)
{
    const std::string color_name = image_name(color, "colour image");
    force_read(color, color_name);
    Prepared p;
    p.roi = roi.defined() ? OIIO::roi_intersection(roi, color.roi()) : color.roi();
    p.roi.zbegin = 0;
    p.roi.zend = 1;
    if (p.roi.width() <= 0 || p.roi.height() <= 0)
        SPECDEN_ERROR(color_name, ": region to denoise is empty");

    // Explicit colour channels need no layer unless one was asked for; AOVs are
    // then still looked for in the only layer, if there is one.
    std::string& layer = p.layer;
    if (aux.color_channels.empty() || !aux.input_layer.empty()) {
        layer = choose_layer(color.spec(), aux.input_layer, color_name);
    } else {
        const std::vector<std::string> layers = colour_layers(color.spec());
        if (layers.size() == 1) layer = layers[0];
    }
    auto find = [&](AovKind kind, const OIIO::ImageBuf& given, const std::string& names,
                    std::vector<float>& out, bool optional = false) {
        const OIIO::ImageBuf& src = given.initialized() ? given : color;
        const std::string src_name = image_name(src, name_of(kind));
        if (&src != &color) {
            force_read(src, src_name);
            const OIIO::ROI r = src.roi();
            if (r.xbegin > p.roi.xbegin || r.ybegin > p.roi.ybegin || r.xend < p.roi.xend ||
                r.yend < p.roi.yend)
                SPECDEN_ERROR(src_name, ": ", name_of(kind), " data window ", r.width(), "x",
                              r.height(), "+", r.xbegin, "+", r.ybegin,
                              " does not cover the colour image's ", p.roi.width(), "x",
                              p.roi.height(), "+", p.roi.xbegin, "+", p.roi.ybegin);
        }
        std::string tried;
        std::vector<int> idx = find_aov_channels(src.spec(), kind, names, &tried, layer);
        const OIIO::ImageBuf* from = &src;
        std::string from_name = src_name;
        OIIO::ImageBuf part;
        if (idx.empty() && &src == &color && kind != AovKind::Color)
            idx = find_in_parts(color, kind, names, part, from_name);
        if (!idx.empty() && from_name != src_name) {
            from = &part;
            force_read(part, from_name);
            const OIIO::ROI r = part.roi();
            if (r.xbegin > p.roi.xbegin || r.ybegin > p.roi.ybegin || r.xend < p.roi.xend || r.yend < p.roi.yend)
                SPECDEN_ERROR(from_name, ": data window does not cover the colour part's");
        }
        if (idx.empty() && optional) return idx;
        if (idx.empty()) {
            // Cycles writes its Denoising passes only when asked to: say where.
            const bool blender = channel_list(src.spec()).find("Combined.") != std::string::npos;
            SPECDEN_ERROR(src_name, ": no ", name_of(kind), " channels (tried ", tried, "; found ",
                          channel_list(src.spec()), color.nsubimages() > 1 ? ", and in its other parts" : "",
                          ")",
                          blender && kind != AovKind::Color
                              ? "; in Blender, turn on View Layer Properties > Passes > Data > Denoising Data, "
                                "or denoise with the default mode (single) and its shipped models, which run on "
                                "colour alone"
                              : kind != AovKind::Color
                                    ? "; the default mode (single) with its shipped models runs without it"
                                    : "");
        }
        out = packed_channels(*from, idx, p.roi);
        std::string taken;
        for (int c : idx)
            taken += (taken.empty() ? "" : ", ") + std::string(from->spec().channel_name(c));
        p.chosen.push_back(std::string(name_of(kind)) + ": " + taken + " of " + from_name);
        return idx;
    };
    p.color_channels = find(AovKind::Color, OIIO::ImageBuf(), aux.color_channels, p.color);
    // An AOV that only some model reads is looked for, and its absence is no error,
    // unless the caller named its image or channels: then it was meant to be there.
    auto optional = [](bool needed, const OIIO::ImageBuf& given, const std::string& names) {
        return !needed && !given.initialized() && names.empty();
    };
    if (features.albedo || if_present.albedo)
        find(AovKind::Albedo, aux.albedo, aux.albedo_channels, p.albedo,
             optional(features.albedo, aux.albedo, aux.albedo_channels));
    if (features.normal || if_present.normal)
        find(AovKind::Normal, aux.normal, aux.normal_channels, p.normal,
             optional(features.normal, aux.normal, aux.normal_channels));
    if (features.depth || if_present.depth)
        find(AovKind::Depth, aux.depth, aux.depth_channels, p.depth,
             optional(features.depth, aux.depth, aux.depth_channels));
    if (features.variance || if_present.variance) {
        // Optional wherever no model needs it, even when named: hosts pass it to
        // every mode alike.
        const bool found = !find(AovKind::Variance, aux.variance, aux.variance_channels, p.variance,
                                 !features.variance)
                                .empty();
        if (found) {
            const OIIO::ImageBuf& src = aux.variance.initialized() ? aux.variance : color;
            p.samples_per_pixel = aux.samples_per_pixel > 0 ? aux.samples_per_pixel
                                                            : src.spec().get_int_attribute("samplesPerPixel", 0);
            if (p.samples_per_pixel <= 0)
                SPECDEN_ERROR(image_name(src, "variance image"),
                              ": no samplesPerPixel attribute, which turns the per-sample variance into the "
                              "noise of the pixel; give it (--denoise:spp=N, Aux::samples_per_pixel)");
            // pbrt-v4's Variance.* is the per-sample variance; the network takes the
            // standard deviation of the pixel mean, which is in colour's units.
            const float inv_spp = 1.f / float(p.samples_per_pixel);
            for (float& v : p.variance)
                v = std::isfinite(v) ? std::sqrt(std::max(v, 0.f) * inv_spp) : v;
            p.chosen.back() += " (per sample, over " + std::to_string(p.samples_per_pixel) + " spp)";
        }
    }
    if (want_luma) {
        if (!aux.luma.initialized())
            SPECDEN_ERROR("mode external-luma needs a luminance image (--luma FILE)");
        find(AovKind::Color, aux.luma, aux.luma_channels, p.luma);
    }
    return p;
}

OIIO::ImageBuf image_with_rgb(const OIIO::ImageBuf& color, const Prepared& p,
                              const std::vector<float>& rgb, const std::string& layer)
{
    // Float, whatever the input's pixel type: half would overflow a bright result.
    OIIO::ImageBuf result;
    OIIO::ImageBufAlgo::copy(result, color, OIIO::TypeDesc::FLOAT, p.roi);
    if (result.has_error())
        SPECDEN_ERROR(image_name(color, "colour image"), ": ", result.geterror());
    if (!layer.empty()) {
        for (const char* c : {".R", ".G", ".B"})
            if (result.spec().channelindex(layer + c) >= 0)
                SPECDEN_ERROR(image_name(color, "colour image"), ": already has a channel \"", layer + c,
                              "\"; choose another layer name");
        OIIO::ImageSpec spec(p.roi.width(), p.roi.height(), 3, OIIO::TypeDesc::FLOAT);
        spec.x = p.roi.xbegin;
        spec.y = p.roi.ybegin;
        spec.channelnames = {layer + ".R", layer + ".G", layer + ".B"};
        OIIO::ImageBuf added(spec);
        added.set_pixels(p.roi_rgb(), OIIO::TypeDesc::FLOAT, rgb.data());
        OIIO::ImageBuf joined = OIIO::ImageBufAlgo::channel_append(result, added);
        if (joined.has_error())
            SPECDEN_ERROR(image_name(color, "colour image"), ": ", joined.geterror());
        joined.specmod().extra_attribs = result.spec().extra_attribs;
        return joined;
    }
    set_rgb(result, p, rgb);
    return result;
}

void set_rgb(OIIO::ImageBuf& image, const Prepared& p, const std::vector<float>& rgb)
{
    const int w = p.roi.width();
    for (int c = 0; c < 3; ++c) {
        OIIO::ROI ch = p.roi;
        ch.chbegin = p.color_channels[c];
        ch.chend = ch.chbegin + 1;
        if (!image.set_pixels(ch, OIIO::TypeDesc::FLOAT, rgb.data() + c, 3 * sizeof(float),
                              size_t(w) * 3 * sizeof(float)))
            SPECDEN_ERROR(image_name(image, "image"), ": ", image.geterror());
    }
}

bool can_write_in_place(const OIIO::ImageBuf& image, const Prepared& p, const std::string& layer)
{
    // Only a float buffer in memory covering the ROI exactly: anything else would
    // change the image's type or extent, which the copy keeps as documented.
    const OIIO::ROI all = image.roi();
    return layer.empty() && image.localpixels() != nullptr && image.spec().format == OIIO::TypeDesc::FLOAT &&
           all.xbegin == p.roi.xbegin && all.xend == p.roi.xend && all.ybegin == p.roi.ybegin &&
           all.yend == p.roi.yend && all.depth() == 1;
}

bool can_refill(const OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Prepared& p, const std::string& layer)
{
    if (!can_write_in_place(dst, p, layer)) return false;
    const OIIO::ImageSpec &d = dst.spec(), &c = color.spec();
    return d.channelformats.empty() && d.channelnames == c.channelnames && d.full_x == c.full_x &&
           d.full_y == c.full_y && d.full_width == c.full_width && d.full_height == c.full_height &&
           d.full_z == c.full_z && d.full_depth == c.full_depth && d.z == c.z && d.tile_width == 0;
}

void refill_with_rgb(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Prepared& p,
                     const std::vector<float>& rgb)
{
    if (!OIIO::ImageBufAlgo::copy(dst, color, OIIO::TypeDesc::FLOAT, p.roi))
        SPECDEN_ERROR(image_name(color, "colour image"), ": ", dst.geterror());
    // The metadata is this frame's, not the last one's.
    dst.specmod().extra_attribs = color.spec().extra_attribs;
    dst.specmod().alpha_channel = color.spec().alpha_channel;
    dst.specmod().z_channel = color.spec().z_channel;
    set_rgb(dst, p, rgb);
}

NetworksWanted networks_for(const std::string& mode)
{
    const pipeline::Mode m = pipeline::parse_mode(mode);
    NetworksWanted wanted;
    for (const pipeline::RoleInfo& role : pipeline::roles()) wanted[role.role] = pipeline::needs(m, role.role);
    return wanted;
}

namespace {

/// The weights file the options name for a role (empty: the shipped ones).
const std::string& named_model(const Options& opt, pipeline::Role role)
{
    switch (role) {
    case pipeline::Role::Colour: return opt.model;
    case pipeline::Role::Luminance: return opt.mc_model;
    case pipeline::Role::AllInOne: return opt.single_model;
    case pipeline::Role::Preview: return opt.fast_model;
    }
    SPECDEN_ERROR("role ", int(role), " has no model option");
}

}  // namespace

pipeline::PipelineOptions pipeline_options(const Options& opt)
{
    if (opt.max_memory_mb <= 0)
        SPECDEN_ERROR("maxmem ", opt.max_memory_mb, " MiB: expected a positive size");
    if (opt.tile < 0)
        SPECDEN_ERROR("tile ", opt.tile, ": expected a positive size or 0 for automatic");
    if (!(opt.exposure >= 0) || !std::isfinite(opt.exposure))
        SPECDEN_ERROR("exposure ", opt.exposure, ": expected a positive number or 0 for automatic");
    pipeline::PipelineOptions po;
    po.filter.precision = core::parse_precision(opt.precision);
    po.filter.exposure = opt.exposure;
    po.filter.max_memory_bytes = size_t(opt.max_memory_mb) << 20;
    po.filter.tile_px = opt.tile;
    po.progress = opt.progress;
    po.ocio_config = opt.ocio_config;
    po.working_space = opt.working_space;
    po.yuv_space = opt.yuv_space;
    // Symmetric by default everywhere but where the role's row says otherwise (the
    // preview, whose point is speed); symmetric=0 / 1 sets every role.
    for (const pipeline::RoleInfo& role : pipeline::roles())
        po.roles[role.role].symmetric = opt.symmetric < 0 ? role.symmetric_by_default : opt.symmetric > 0;
    po.anchor_colour = opt.anchor != 0;
    po.filter.compress_gamut = opt.gamut;
    po.filter.pass_emitters = opt.emitters;
    return po;
}

std::unique_ptr<pipeline::Pipeline> load_pipeline(const Options& opt, NetworksWanted wanted)
{
    const pipeline::PipelineOptions po = pipeline_options(opt);
    pipeline::PipelineModels models;
    for (const pipeline::RoleInfo& role : pipeline::roles()) {
        if (!wanted[role.role]) continue;
        std::vector<core::Model>& set = models[role.role];
        const std::string& named = named_model(opt, role.role);
        set.push_back(load_model(named, role.shipped));
        // With the shipped weights come the role's shipped weights for renders with fewer AOVs.
        if (named.empty())
            for (const char* name : role.shipped_feature_sets)
                if (name && std::ifstream(find_shipped_model(name))) set.push_back(load_model({}, name));
    }
    if (wanted[pipeline::Role::AllInOne]) {
        // The temporal network: named, or shipped beside the shipped all-in-one network.
        std::vector<core::Model>& set = models[pipeline::Role::AllInOne];
        std::string temporal = opt.temporal_model;
        if (temporal.empty() && opt.single_model.empty() && std::ifstream(find_shipped_model("aio_temporal")))
            temporal = find_shipped_model("aio_temporal");
        if (!temporal.empty()) {
            set.push_back(core::Model::load(temporal));
            if (!set.back().features().history)
                SPECDEN_ERROR(temporal, ": the temporal model does not take the history (features ",
                              set.back().features().to_string(), ")");
        }
    }
    if (wanted[pipeline::Role::Colour]) {
        // SRd's variance model: named, or the shipped one where the plain one is too.
        std::vector<core::Model>& srd = models[pipeline::Role::Colour];
        std::string variance = opt.variance_model;
        if (variance.empty() && opt.model.empty() && std::ifstream(find_shipped_model("srd_var")))
            variance = find_shipped_model("srd_var");
        if (!variance.empty() && variance != "none") {
            srd.push_back(core::Model::load(variance));
            if (!srd.back().features().variance)
                SPECDEN_ERROR(variance, ": the variance model does not take variance (features ",
                              srd.back().features().to_string(), ")");
        }
    }
    return std::make_unique<pipeline::Pipeline>(std::move(models), po);
}

}  // namespace specden
