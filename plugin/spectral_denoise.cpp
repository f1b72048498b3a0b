// SPDX-License-Identifier: Apache-2.0
#include "plugin/spectral_denoise.h"

#include "core/image/band_filter.h"
#include "core/image/band_integration.h"
#include "core/util/error.h"
#include "ocio/spectral_observer.h"

#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <cmath>

namespace specden {

namespace {

std::vector<double> centres_of(const SpectralLayout& layout)
{
    std::vector<double> c;
    for (const SpectralBand& b : layout.bands) c.push_back(b.wavelength_nm);
    return c;
}

/// The log-gain basis of band_integration.h: 1, then x-bar and z-bar averaged over each
/// band's bucket, each over its largest value. Bands outside the observer's range get the
/// constant alone: the RGB says nothing else about them.
std::vector<double> gain_basis(const std::vector<double>& centres)
{
    const size_t n = centres.size();
    const std::vector<double> e = ocio::band_edges(centres);
    std::vector<double> basis(3 * n, 0.0);
    double xmax = 0, zmax = 0;
    for (size_t i = 0; i < n; ++i) {
        const auto v = ocio::cie1931_integral(e[i], e[i + 1]);
        const double width = e[i + 1] - e[i];
        basis[3 * i] = 1;
        basis[3 * i + 1] = v[0] / width;
        basis[3 * i + 2] = v[2] / width;
        xmax = std::max(xmax, basis[3 * i + 1]);
        zmax = std::max(zmax, basis[3 * i + 2]);
    }
    for (size_t i = 0; i < n; ++i) {
        basis[3 * i + 1] = xmax > 0 ? basis[3 * i + 1] / xmax : 0;
        basis[3 * i + 2] = zmax > 0 ? basis[3 * i + 2] / zmax : 0;
    }
    return basis;
}

ocio::Chromaticities chromaticities_of(const OIIO::ImageSpec& spec)
{
    ocio::Chromaticities c = ocio::rec709_chromaticities();
    const OIIO::ParamValue* p = spec.find_attribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8));
    if (p)
        for (int i = 0; i < 8; ++i) c[i] = p->get<float>(i);
    return c;
}

}  // namespace

std::vector<double> spectral_rgb_weights(const std::vector<double>& wavelengths_nm, const OIIO::ImageSpec* spec)
{
    for (size_t i = 0; i < wavelengths_nm.size(); ++i)
        if (!(wavelengths_nm[i] > 0) || (i && !(wavelengths_nm[i] > wavelengths_nm[i - 1])))
            SPECDEN_ERROR("spectral_rgb_weights: wavelengths must be positive and increasing (", wavelengths_nm[i],
                          " nm at ", i, ")");
    const ocio::Chromaticities c = spec ? chromaticities_of(*spec) : ocio::rec709_chromaticities();
    std::vector<double> w = ocio::band_rgb_weights(wavelengths_nm, ocio::rgb_from_xyz(c));
    for (double& v : w) v /= ocio::cie1931_y_integral;
    return w;
}

std::vector<float> band_planes(const OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi)
{
    const size_t plane = size_t(roi.width()) * roi.height();
    std::vector<float> planes(plane * layout.bands.size());
    for (size_t i = 0; i < layout.bands.size(); ++i) {
        OIIO::ROI r = roi;
        r.chbegin = layout.bands[i].channel;
        r.chend = r.chbegin + 1;
        if (!image.get_pixels(r, OIIO::TypeDesc::FLOAT, planes.data() + i * plane))
            SPECDEN_ERROR("reading band ", image.spec().channel_name(r.chbegin), ": ", image.geterror());
    }
    return planes;
}

void set_bands(OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi, const std::vector<float>& planes)
{
    const size_t plane = size_t(roi.width()) * roi.height();
    if (planes.size() != plane * layout.bands.size())
        SPECDEN_ERROR("set_bands: ", planes.size(), " values for ", layout.bands.size(), " bands of ", roi.width(),
                      "x", roi.height());
    for (size_t i = 0; i < layout.bands.size(); ++i) {
        OIIO::ROI r = roi;
        r.chbegin = layout.bands[i].channel;
        r.chend = r.chbegin + 1;
        if (!image.set_pixels(r, OIIO::TypeDesc::FLOAT, planes.data() + i * plane))
            SPECDEN_ERROR("writing band ", image.spec().channel_name(r.chbegin), ": ", image.geterror());
    }
}

BandWeights band_weights(const OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi,
                         const std::vector<float>& planes, const std::vector<float>& rgb)
{
    BandWeights bw;
    const ocio::Chromaticities chroma = chromaticities_of(image.spec());
    const auto to_xyz = ocio::xyz_from_rgb(chroma);
    for (int c = 0; c < 3; ++c) bw.luminance[c] = to_xyz[3 + c];
    const std::vector<double> centres = centres_of(layout);
    std::vector<double> w = ocio::band_rgb_weights(centres, ocio::rgb_from_xyz(chroma));
    const size_t n = centres.size(), pixels = size_t(roi.width()) * roi.height();
    // pbrt-v4's scale: its bands hold radiance times cie1931_y_integral (its lights are
    // specified photometrically), and its RGB is the observer's integral of radiance.
    const double pbrt = 1.0 / ocio::cie1931_y_integral;
    // Each band's luminance weight, then the image's luminance from its bands and its RGB.
    std::vector<double> yw(n);
    for (size_t i = 0; i < n; ++i)
        yw[i] = bw.luminance[0] * w[i] + bw.luminance[1] * w[n + i] + bw.luminance[2] * w[2 * n + i];
    double y_bands = 0, y_rgb = 0;
    for (size_t p = 0; p < pixels; ++p) {
        double yb = 0;
        bool finite = true;
        for (size_t i = 0; i < n; ++i) {
            const float v = planes[i * pixels + p];
            finite &= std::isfinite(v);
            yb += yw[i] * v;
        }
        const double yr = bw.luminance[0] * rgb[3 * p] + bw.luminance[1] * rgb[3 * p + 1] + bw.luminance[2] * rgb[3 * p + 2];
        if (!finite || !std::isfinite(yr)) continue;
        y_bands += yb;
        y_rgb += yr;
    }
    double scale = pbrt;
    if (y_bands > 0 && y_rgb > 0 && std::isfinite(y_rgb / y_bands)) {
        scale = y_rgb / y_bands;
        bw.calibrated = true;
    }
    bw.scale_vs_pbrt = scale / pbrt;
    for (double& v : w) v *= scale;
    bw.weights = std::move(w);
    return bw;
}

DenoisedBands denoise_bands(const OIIO::ImageBuf& color, const SpectralLayout& layout, const Prepared& p,
                            const std::vector<float>& rgb, const BandOptions& opt)
{
    if (opt.method != "shared" && opt.method != "per-band")
        SPECDEN_ERROR("spectral method '", opt.method, "' (shared, per-band or off)");
    const int w = p.roi.width(), h = p.roi.height();
    const size_t pixels = size_t(w) * h;
    const int n = int(layout.bands.size());
    DenoisedBands out;
    std::vector<float> noisy = band_planes(color, layout, p.roi);
    long long non_finite = 0;
    for (float& v : noisy)
        if (!std::isfinite(v)) {
            v = 0;
            ++non_finite;
        }
    // The input's own RGB: its difference from its bands' RGB (the buckets' discretisation,
    // about 2 % for 16 bands) is the renderer's, and stays in the output.
    std::vector<float> noisy_rgb = packed_channels(color, p.color_channels, p.roi);
    for (float& v : noisy_rgb)
        if (!std::isfinite(v)) v = 0;
    const BandWeights bw = band_weights(color, layout, p.roi, noisy, noisy_rgb);

    // Planes: the bands, then the input's RGB minus its bands' RGB (filtered alike).
    const int planes = n + (opt.match_rgb ? 3 : 0);
    std::vector<float> in(pixels * planes), filtered(pixels * planes);
    std::copy(noisy.begin(), noisy.end(), in.begin());
    if (opt.match_rgb)
        for (size_t q = 0; q < pixels; ++q)
            for (int c = 0; c < 3; ++c) {
                double s = 0;
                for (int i = 0; i < n; ++i) s += bw.weights[size_t(c) * n + i] * noisy[size_t(i) * pixels + q];
                in[size_t(n + c) * pixels + q] = float(noisy_rgb[3 * q + c] - s);
            }
    noisy.clear();
    noisy.shrink_to_fit();

    core::BandFilterOptions fo;
    fo.threads = opt.threads;
    const int radius = core::band_filter_radius(fo.levels);
    // Working memory: the planes in and out (whole frame: the match needs every band of a
    // pixel), and two strips of every plane with their overlap, sized to fit what the cap
    // leaves (at least 16 rows: a cap below the planes themselves is exceeded, and said).
    const double plane_bytes = double(pixels) * sizeof(float);
    const double whole = 2.0 * planes * plane_bytes;
    const double bytes_per_row = 2.0 * planes * w * sizeof(float);
    const double cap = double(opt.max_memory_mb) * 1024 * 1024;
    const int rows = int(std::max(16.0, (cap - whole) / bytes_per_row - 2 * radius));
    fo.strip_rows = rows >= h ? 0 : rows;
    const int strip_rows = fo.strip_rows ? fo.strip_rows : h;
    const int strips = (h + strip_rows - 1) / strip_rows;
    const double working_mb =
        (whole + bytes_per_row * std::min(h, strip_rows + 2 * radius)) / (1024.0 * 1024.0);
    std::vector<float> guide_rgb(rgb);
    for (float& v : guide_rgb)
        if (!std::isfinite(v)) v = 0;
    auto aux_view = [&](const std::vector<float>& v, int channels) {
        return v.size() == pixels * size_t(channels) ? core::ImageView::packed(const_cast<float*>(v.data()), w, h, channels)
                                                     : core::ImageView{};
    };
    core::BandGuide guide;
    guide.albedo = aux_view(p.albedo, 3);
    guide.normal = aux_view(p.normal, 3);
    guide.depth = aux_view(p.depth, 1);
    core::Planes pin{in.data(), planes, w, h}, pout{filtered.data(), planes, w, h};
    std::vector<float> summary;
    if (opt.method == "shared") {
        guide.colour = core::ImageView::packed(guide_rgb.data(), w, h, 3);
        core::filter_bands_shared(pin, pout, guide, fo);
    } else {
        int k = 0;
        summary = core::band_summary(core::Planes{in.data(), n, w, h}, 3, k);
        if (k > 0) guide.colour = core::ImageView::packed(summary.data(), w, h, k);
        guide.colour_is_log = false;
        core::filter_bands_per_band(pin, pout, n, guide, fo);
    }
    in.clear();
    in.shrink_to_fit();

    std::string s = "spectral: " + layout.summary() + "; bands denoised (" + opt.method + " weights, " +
                    OIIO::Strutil::fmt::format("{} strip{}, {:.0f} MiB of working memory{}", strips,
                                               strips == 1 ? "" : "s", working_mb,
                                               working_mb > opt.max_memory_mb ? ", over the cap" : "");
    if (opt.match_rgb) {
        std::vector<float> target(pixels * 3);
        for (size_t q = 0; q < pixels; ++q)
            for (int c = 0; c < 3; ++c) target[3 * q + c] = guide_rgb[3 * q + c] - filtered[size_t(n + c) * pixels + q];
        const core::BandMatchStats m = core::match_bands_to_rgb(core::Planes{filtered.data(), n, w, h}, bw.weights,
                                                                gain_basis(centres_of(layout)), target.data(),
                                                                bw.luminance, opt.threads, opt.max_tilt);
        s += OIIO::Strutil::fmt::format(
            "), held to the denoised RGB: luminance {:.1f} % off before, {:.2f} % after",
            100 * m.luminance_error_before, 100 * m.luminance_error_after);
        if (m.unreachable) s += OIIO::Strutil::fmt::format(" ({} lit pixels with no radiance in any band)", m.unreachable);
    } else {
        s += "), not held to the RGB";
    }
    s += bw.calibrated ? OIIO::Strutil::fmt::format("; band scale {:.4f} x pbrt-v4's", bw.scale_vs_pbrt)
                       : "; too little light to calibrate the bands' scale: pbrt-v4's taken";
    if (non_finite) s += OIIO::Strutil::fmt::format("; {} non-finite band values taken as 0", non_finite);
    filtered.resize(pixels * n);
    out.planes = std::move(filtered);
    out.summary = std::move(s);
    return out;
}

}  // namespace specden
