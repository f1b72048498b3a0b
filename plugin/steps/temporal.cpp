// SPDX-License-Identifier: Apache-2.0
#include "plugin/steps/temporal.h"

#include "core/image/demodulation.h"
#include "core/image/reprojection.h"
#include "core/image/temporal_accumulation.h"
#include "core/util/error.h"
#include "plugin/steps/aov.h"

#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <cmath>
#include <optional>

namespace specden {

namespace {

/// A history followed by fewer pixels than this is a cut, not a sequence: the frame runs
/// as a still rather than blend the few that match by chance.
constexpr double kCutFraction = 0.25;

/// Blender's depth is the distance along the view axis, and its Vector pass carries no
/// camera: the depth a point should have had is taken as this frame's, which a frame's
/// move changes little; 10 % for that. The camera's motion gives that depth exactly: 1 %
/// is half precision's margin, and tight enough to catch an object that moved a few
/// centimetres (pbrt's camera matrices know nothing of moving objects).
constexpr float kVectorDepthTolerance = 0.1f;
constexpr float kCameraDepthTolerance = 0.01f;

/// The 4x4 matrix attribute `name` (OpenEXR m44f, row-major as pbrt-v4 writes it).
std::optional<std::array<double, 16>> matrix_attribute(const OIIO::ImageSpec& spec, const char* name)
{
    float m[16];
    if (!spec.getattribute(name, OIIO::TypeMatrix44, m)) return std::nullopt;
    std::array<double, 16> out;
    for (int i = 0; i < 16; ++i) out[size_t(i)] = m[i];
    return out;
}

std::optional<core::CameraMatrices> camera_of(const OIIO::ImageSpec& spec)
{
    auto to_camera = matrix_attribute(spec, "worldToCamera"), to_ndc = matrix_attribute(spec, "worldToNDC");
    if (!to_camera || !to_ndc) return std::nullopt;
    return core::CameraMatrices{*to_camera, *to_ndc};
}

/// Motion channels: the explicit names (2 in specden's convention, or 4 in Blender's
/// Vector layout), else Blender's Vector.X/Y/Z/W in the layer, then at the top level.
std::vector<int> motion_channels(const OIIO::ImageSpec& spec, const std::string& names, const std::string& layer,
                                 const std::string& image)
{
    std::vector<std::vector<std::string>> sets;
    if (!names.empty()) {
        std::vector<std::string> set;
        for (auto n : OIIO::Strutil::splits(names, ",")) set.emplace_back(OIIO::Strutil::strip(n));
        if (set.size() != 2 && set.size() != 4)
            SPECDEN_ERROR("motion channels \"", names, "\": expected 2 names (x, y towards the previous frame, "
                          "pixels, y down) or 4 (Blender's Vector.X,Y,Z,W)");
        sets.push_back(set);
    } else {
        const std::vector<std::string> vector = {"Vector.X", "Vector.Y", "Vector.Z", "Vector.W"};
        if (!layer.empty()) {
            std::vector<std::string> in_layer;
            for (const auto& n : vector) in_layer.push_back(layer + "." + n);
            sets.push_back(in_layer);
        }
        sets.push_back(vector);
    }
    for (const auto& set : sets) {
        std::vector<int> idx;
        for (const auto& n : set)
            if (const int c = spec.channelindex(n); c >= 0) idx.push_back(c);
        if (idx.size() == set.size()) return idx;
    }
    if (!names.empty())
        SPECDEN_ERROR(image, ": no motion channels \"", names, "\" (found ", channel_list(spec), ")");
    return {};
}

/// The raw depth of `image` (P.Z, Z, Depth.Z ...), or empty.
std::vector<float> raw_depth(const OIIO::ImageBuf& image, const std::string& names, const std::string& layer,
                             const OIIO::ROI& roi)
{
    const std::vector<int> idx = find_aov_channels(image.spec(), AovKind::Depth, names, nullptr, layer);
    if (idx.empty()) return {};
    return packed_channels(image, idx, roi);
}

/// Per pixel, the demodulation factor of the albedo's mean over R, G, B.
std::vector<float> albedo_factors(const std::vector<float>& albedo)
{
    std::vector<float> f(albedo.size() / 3);
    for (size_t i = 0; i < f.size(); ++i)
        f[i] = core::demodulation_factor((albedo[3 * i] + albedo[3 * i + 1] + albedo[3 * i + 2]) / 3.f);
    return f;
}

void divide(std::vector<float>& rgb, const std::vector<float>& factors)
{
    for (size_t i = 0; i < rgb.size(); ++i) rgb[i] /= factors[i / 3];
}

std::string percent(long long part, long long whole)
{
    return OIIO::Strutil::fmt::format("{:.1f} %", whole ? 100.0 * double(part) / double(whole) : 0.0);
}

}  // namespace

std::vector<float> History::radiance(const std::vector<float>& colour) const
{
    if (colour.size() != warped.size())
        SPECDEN_ERROR("history: this frame's colour has ", colour.size() / 3, " pixels, the history ", warped.size() / 3);
    std::vector<float> r = warped;
    for (size_t i = 0; i < r.size(); ++i)
        r[i] = trust[i / 3] > 0.5f ? (albedo.empty() ? r[i] : r[i] * albedo[i / 3]) : colour[i];
    return r;
}

std::optional<History> follow_history(const OIIO::ImageBuf& color, const Prepared& p, const Aux& aux,
                                      const std::string& layer, std::string& why)
{
    why.clear();
    if (!aux.previous.initialized()) return std::nullopt;
    const OIIO::ImageBuf& previous = aux.previous;
    const std::string previous_name = image_name(previous, "the previous frame's output");
    // A previous output that is there but cannot be read is an error, not a still: the
    // sequence would jump at this frame.
    if (previous.spec().nchannels == 0 || previous.has_error())
        SPECDEN_ERROR(previous_name, ": the previous frame's output cannot be read: ", previous.geterror());
    const OIIO::ROI all = color.roi();
    if (p.roi.xbegin != all.xbegin || p.roi.ybegin != all.ybegin || p.roi.xend != all.xend ||
        p.roi.yend != all.yend) {
        why = "temporal: off: a region of the frame was denoised, and the history needs the whole frame";
        return std::nullopt;
    }
    const int w = p.roi.width(), h = p.roi.height();
    const OIIO::ROI prev_roi = previous.roi();
    if (prev_roi.width() != w || prev_roi.height() != h) {
        why = OIIO::Strutil::fmt::format("temporal: off: the previous output {} is {}x{}, this frame {}x{} (a cut?)",
                                         previous_name, prev_roi.width(), prev_roi.height(), w, h);
        return std::nullopt;
    }
    OIIO::ROI roi = p.roi;
    roi.xbegin = prev_roi.xbegin, roi.xend = prev_roi.xend, roi.ybegin = prev_roi.ybegin, roi.yend = prev_roi.yend;

    // The history: the previous output's result channels, named as this frame's result is.
    std::vector<int> hist_idx;
    std::string wanted;
    for (int i = 0; i < 3; ++i) {
        const std::string name = layer.empty() ? std::string(color.spec().channel_name(p.color_channels[size_t(i)]))
                                               : layer + "." + "RGB"[i];
        wanted += (i ? "," : "") + name;
        hist_idx.push_back(previous.spec().channelindex(name));
    }
    for (int c : hist_idx)
        if (c < 0)
            SPECDEN_ERROR(previous_name, ": the previous frame's output has no channels ", wanted, " (found ",
                          channel_list(previous.spec()), ")");

    // Motion to the previous frame.
    const std::string& in_layer = p.layer;
    const OIIO::ImageBuf& motion_image = aux.motion.initialized() ? aux.motion : color;
    const std::string motion_name = image_name(motion_image, "motion image");
    if (&motion_image != &color) {
        force_read(motion_image, motion_name);
        if (motion_image.roi().width() != w || motion_image.roi().height() != h)
            SPECDEN_ERROR(motion_name, ": motion image is ", motion_image.roi().width(), "x",
                          motion_image.roi().height(), ", the frame ", w, "x", h);
    }
    const OIIO::ROI motion_roi = &motion_image == &color ? p.roi : motion_image.roi();
    std::vector<float> motion(size_t(w) * h * 2), expected_depth;
    std::string source;
    float depth_tolerance = kCameraDepthTolerance;
    // Raw depth (not the networks' normalised input): from Aux::depth where given.
    const OIIO::ImageBuf& depth_image = aux.depth.initialized() ? aux.depth : color;
    const std::vector<float> depth = raw_depth(depth_image, aux.depth_channels, in_layer,
                                               p.roi);
    const std::vector<int> motion_idx = motion_channels(motion_image.spec(), aux.motion_channels, in_layer, motion_name);
    const core::ImageView motion_view = core::ImageView::packed(motion.data(), w, h, 2);
    if (!motion_idx.empty()) {
        std::vector<float> m = packed_channels(motion_image, motion_idx, motion_roi);
        std::string names;
        for (int c : motion_idx) names += (names.empty() ? "" : ",") + std::string(motion_image.spec().channel_name(c));
        if (motion_idx.size() == 4) {
            core::motion_from_blender_vector(core::ImageView::packed(m.data(), w, h, 4), motion_view);
            source = "Blender's Vector pass (" + names + ")";
        } else {
            std::copy(m.begin(), m.end(), motion.begin());  // motion_view points into `motion`
            source = "motion channels " + names;
        }
        if (!depth.empty()) {
            expected_depth = depth;
            depth_tolerance = kVectorDepthTolerance;
        }
    } else {
        const auto now = camera_of(color.spec()), before = camera_of(previous.spec());
        if (!now || !before || depth.empty()) {
            why = "temporal: off: no motion (give a Vector pass or --motion, or render with pbrt-v4, whose "
                  "camera matrices and P.Z give it)";
            return std::nullopt;
        }
        const core::ImageView depth_view = core::ImageView::packed(const_cast<float*>(depth.data()), w, h, 1);
        expected_depth.resize(size_t(w) * h);
        core::motion_from_cameras(depth_view, *now, *before, motion_view,
                                  core::ImageView::packed(expected_depth.data(), w, h, 1));
        source = "the camera matrices and depth";
    }

    // Its pixels only now that they are needed: a file given lazily (the command's) is read
    // only for a frame that has motion, and once.
    force_read(previous, previous_name);
    std::vector<float> history = packed_channels(previous, hist_idx, roi);

    // With albedo in both frames, the history is illumination (colour / albedo): smooth, so
    // resampling it every frame loses nothing, and the texture comes back from this frame's
    // own albedo, exactly as the albedo shows it.
    const OIIO::ImageBuf& albedo_image = aux.albedo.initialized() ? aux.albedo : color;
    const std::vector<int> albedo_idx = find_aov_channels(albedo_image.spec(), AovKind::Albedo, aux.albedo_channels,
                                                          nullptr, in_layer);
    const std::vector<int> prev_albedo_idx =
        find_aov_channels(previous.spec(), AovKind::Albedo, aux.albedo_channels, nullptr, in_layer);
    History out;
    if (!albedo_idx.empty() && !prev_albedo_idx.empty()) {
        out.albedo = albedo_factors(packed_channels(albedo_image, albedo_idx, p.roi));
        const std::vector<float> prev_albedo = albedo_factors(packed_channels(previous, prev_albedo_idx, roi));
        divide(history, prev_albedo);
    }

    // The warp, with the depth test where the previous output kept its depth.
    std::vector<float> previous_depth = raw_depth(previous, aux.depth_channels, in_layer, roi);
    const bool depth_test = !previous_depth.empty() && !expected_depth.empty();
    out.warped.resize(size_t(w) * h * 3);
    out.trust.resize(size_t(w) * h);
    core::WarpOptions warp_options;
    warp_options.depth_tolerance = depth_tolerance;
    // Resampled every frame, a bilinear history loses texture frame after frame.
    warp_options.filter = core::WarpFilter::CatmullRom;
    core::warp_previous(core::ImageView::packed(const_cast<float*>(history.data()), w, h, 3), motion_view,
                        core::ImageView::packed(out.warped.data(), w, h, 3),
                        core::ImageView::packed(out.trust.data(), w, h, 1),
                        depth_test ? core::ImageView::packed(previous_depth.data(), w, h, 1) : core::ImageView{},
                        depth_test ? core::ImageView::packed(expected_depth.data(), w, h, 1) : core::ImageView{},
                        warp_options);
    for (float t : out.trust) out.trusted += t > 0.5f;
    out.pixels = (long long)w * h;
    out.width = w;
    out.height = h;
    if (double(out.trusted) < kCutFraction * double(out.pixels)) {
        why = "temporal: history of " + previous_name + " dropped: only " + percent(out.trusted, out.pixels) +
              " of the pixels could be followed to it (a cut?); ran as a still";
        return std::nullopt;
    }
    out.description = "history from " + previous_name +
                      (out.albedo.empty() ? "" : " (illumination: divided by albedo)") + ", motion from " + source +
                      (depth_test ? "" : " (no depth in the previous output: no disocclusion test)");
    return out;
}

std::string blend_history(std::vector<float>& rgb, const History& history)
{
    const int w = history.width, h = history.height;
    if (rgb.size() != size_t(w) * h * 3)
        SPECDEN_ERROR("temporal blend: the result has ", rgb.size() / 3, " pixels, the history ", size_t(w) * h);
    std::vector<float> current = rgb;
    if (!history.albedo.empty()) divide(current, history.albedo);
    std::vector<float> result(rgb.size());
    const core::TemporalStats stats = core::accumulate_temporal(
        core::ImageView::packed(current.data(), w, h, 3),
        core::ImageView::packed(const_cast<float*>(history.warped.data()), w, h, 3),
        core::ImageView::packed(const_cast<float*>(history.trust.data()), w, h, 1),
        core::ImageView::packed(result.data(), w, h, 3));
    if (!history.albedo.empty())
        for (size_t i = 0; i < result.size(); ++i) result[i] *= history.albedo[i / 3];
    rgb = std::move(result);
    return "temporal: " + history.description + "; " + percent(stats.followed, stats.pixels) +
           " of the pixels followed it, " + percent(stats.clamped, stats.pixels) +
           " clamped to this frame's neighbourhood";
}

std::string apply_temporal(std::vector<float>& rgb, const OIIO::ImageBuf& color, const Prepared& p, const Aux& aux,
                           const std::string& layer)
{
    std::string why;
    const std::optional<History> history = follow_history(color, p, aux, layer, why);
    if (!history) return why;
    return blend_history(rgb, *history);
}

}  // namespace specden
