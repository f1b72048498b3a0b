// SPDX-License-Identifier: Apache-2.0
#include "plugin/steps/spectral_denoise.h"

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

std::vector<double> observer_rgb_weights(const std::vector<double>& wavelengths_nm, const OIIO::ImageSpec* spec)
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

namespace {

/// `io(roi of band i's channel, its plane)` for every band of `layout` over `roi`.
template <typename Io>
void each_band(const OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi, float* planes,
               const char* what, Io io)
{
    const size_t plane = size_t(roi.width()) * roi.height();
    for (size_t i = 0; i < layout.bands.size(); ++i) {
        OIIO::ROI r = roi;
        r.chbegin = layout.bands[i].channel;
        r.chend = r.chbegin + 1;
        if (!io(r, planes + i * plane))
            SPECDEN_ERROR(what, " band ", image.spec().channel_name(r.chbegin), ": ", image.geterror());
    }
}

}  // namespace

std::vector<float> band_planes(const OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi,
                               size_t capacity_planes)
{
    const size_t plane = size_t(roi.width()) * roi.height(), n = layout.bands.size();
    std::vector<float> planes;
    planes.reserve(plane * std::max(n, capacity_planes));
    planes.resize(plane * n);
    // Bands in adjacent channels (pbrt-v4 writes them so) in one read, then split: a read a
    // band would walk the whole interleaved image once a band.
    std::vector<float> run;
    for (size_t i = 0; i < n;) {
        size_t k = 1;
        while (i + k < n && layout.bands[i + k].channel == layout.bands[i].channel + int(k)) ++k;
        OIIO::ROI r = roi;
        r.chbegin = layout.bands[i].channel;
        r.chend = r.chbegin + int(k);
        run.resize(plane * k);
        if (!image.get_pixels(r, OIIO::TypeDesc::FLOAT, run.data()))
            SPECDEN_ERROR("reading band ", image.spec().channel_name(r.chbegin), ": ", image.geterror());
        for (size_t q = 0; q < plane; ++q)
            for (size_t j = 0; j < k; ++j) planes[(i + j) * plane + q] = run[q * k + j];
        i += k;
    }
    return planes;
}

void set_bands(OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi, const std::vector<float>& planes)
{
    if (planes.size() != size_t(roi.width()) * roi.height() * layout.bands.size())
        SPECDEN_ERROR("set_bands: ", planes.size(), " values for ", layout.bands.size(), " bands of ", roi.width(),
                      "x", roi.height());
    each_band(image, layout, roi, const_cast<float*>(planes.data()), "writing", [&](OIIO::ROI r, float* p) {
        return image.set_pixels(r, OIIO::TypeDesc::FLOAT, p);
    });
}

BandWeights unscaled_band_weights(const OIIO::ImageSpec& spec, const SpectralLayout& layout)
{
    BandWeights bw;
    const ocio::Chromaticities chroma = chromaticities_of(spec);
    const auto to_xyz = ocio::xyz_from_rgb(chroma);
    for (int c = 0; c < 3; ++c) bw.luminance[c] = to_xyz[3 + c];
    bw.weights = ocio::band_rgb_weights(centres_of(layout), ocio::rgb_from_xyz(chroma));
    return bw;
}

void LuminanceSums::add(const BandWeights& unscaled, const core::Planes& bands, const float* rgb)
{
    const size_t n = size_t(bands.count), pixels = bands.plane_size();
    const std::vector<double>& w = unscaled.weights;
    const double* l = unscaled.luminance;
    std::vector<double> yw(n);
    for (size_t i = 0; i < n; ++i) yw[i] = l[0] * w[i] + l[1] * w[n + i] + l[2] * w[2 * n + i];
    for (size_t p = 0; p < pixels; ++p) {
        double yb = 0;
        bool finite = true;
        for (size_t i = 0; i < n; ++i) {
            const float v = bands.plane(int(i))[p];
            finite &= std::isfinite(v);
            yb += yw[i] * v;
        }
        const double yr = l[0] * rgb[3 * p] + l[1] * rgb[3 * p + 1] + l[2] * rgb[3 * p + 2];
        if (!finite || !std::isfinite(yr)) continue;
        this->bands += yb;
        this->rgb += yr;
    }
}

void calibrate(BandWeights& bw, const LuminanceSums& sums)
{
    // pbrt-v4's scale: its bands hold radiance times cie1931_y_integral (its lights are
    // specified photometrically), and its RGB is the observer's integral of radiance.
    const double pbrt = 1.0 / ocio::cie1931_y_integral;
    double scale = pbrt;
    if (sums.bands > 0 && sums.rgb > 0 && std::isfinite(sums.rgb / sums.bands)) {
        scale = sums.rgb / sums.bands;
        bw.calibrated = true;
    }
    bw.scale_vs_pbrt = scale / pbrt;
    for (double& v : bw.weights) v *= scale;
}

BandWeights band_weights(const OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi,
                         const std::vector<float>& planes, const std::vector<float>& rgb)
{
    BandWeights bw = unscaled_band_weights(image.spec(), layout);
    LuminanceSums sums;
    sums.add(bw, {const_cast<float*>(planes.data()), int(layout.bands.size()), roi.width(), roi.height()}, rgb.data());
    calibrate(bw, sums);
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
    const bool per_band = opt.method == "per-band";
    core::BandFilterOptions fo;
    fo.threads = opt.threads;
    const int radius = core::band_filter_radius(fo.levels);
    // Planes: the bands, then the input's RGB minus its bands' RGB (filtered alike): that
    // difference (the buckets' discretisation, about 2 % for 16 bands) is the renderer's,
    // and stays in the output.
    // Then each pixel's confidence: low where the bands hold far more light than the denoised
    // RGB (a firefly the network removed); the planes before it are weighted by it, and the
    // sums divided by its own filtered value, so a firefly no longer spreads its spectrum.
    const int planes = n + (opt.match_rgb ? 3 : 0) + 1;
    // Strips of rows, overlapping by the filter's support: a strip's planes, the filter's two
    // copies of them (it ping-pongs between levels) and its guide's features fit max_memory_mb
    // (at least 16 rows), and the result does not depend on the strip height. The whole
    // frame's bands are only the result itself (and, per band, the summary's single pass).
    const int features = 10;
    const double bytes_per_row = double(3 * planes + features) * w * sizeof(float);
    const double cap = double(opt.max_memory_mb) * 1024 * 1024;
    const int budget_rows = int(std::max(16.0, cap / bytes_per_row - 2 * radius));
    const int strip_rows = std::min(h, budget_rows);
    const int strips = (h + strip_rows - 1) / strip_rows;
    const double working_mb = bytes_per_row * std::min(h, strip_rows + 2 * radius) / (1024.0 * 1024.0);
    auto rows_roi = [&](int y0, int y1) {
        OIIO::ROI r = p.roi;
        r.ybegin = p.roi.ybegin + y0;
        r.yend = p.roi.ybegin + y1;
        return r;
    };
    auto read_bands = [&](int y0, int y1, long long* non_finite) {
        std::vector<float> b = band_planes(color, layout, rows_roi(y0, y1), planes);
        for (float& v : b)
            if (!std::isfinite(v)) {
                v = 0;
                if (non_finite) ++*non_finite;
            }
        return b;
    };
    auto read_rgb = [&](int y0, int y1) {
        std::vector<float> c = packed_channels(color, p.color_channels, rows_roi(y0, y1));
        for (float& v : c)
            if (!std::isfinite(v)) v = 0;
        return c;
    };

    // First pass, strip by strip: the bands' scale against the RGB over the frame, the
    // non-finite values, and for per-band weights the summary of all bands.
    BandWeights bw = unscaled_band_weights(color.spec(), layout);
    LuminanceSums sums;
    long long non_finite = 0;
    std::vector<float> first, first_rgb;  // one strip: the frame, read once
    for (int y0 = 0; y0 < h; y0 += strip_rows) {
        const int y1 = std::min(h, y0 + strip_rows);
        std::vector<float> b = read_bands(y0, y1, &non_finite), c = read_rgb(y0, y1);
        sums.add(bw, {b.data(), n, w, y1 - y0}, c.data());
        if (strips == 1) first.swap(b), first_rgb.swap(c);
    }
    calibrate(bw, sums);
    std::vector<float> summary;
    int summary_channels = 0;
    if (per_band) {
        std::vector<float> all = read_bands(0, h, nullptr);
        summary = core::band_summary({all.data(), n, w, h}, 3, summary_channels);
    }

    // The confidence's width, in natural-log units of the bands' light over the RGB's: 1 lets
    // a pixel with e times the RGB's light count 0.39 as much, ten times 0.02. On the validation
    // scenes it took the bands' luminance from 4.6 % to 1.4 % from the RGB at 16 spp (the
    // reference's own: 2.4 %), and the green of a narrow-band caustic's fireflies off a floor.
    constexpr double firefly_sigma = 1.0;
    std::vector<float> guide_rgb(rgb);
    for (float& v : guide_rgb)
        if (!std::isfinite(v)) v = 0;
    const float floor = core::log_floor(core::ImageView::packed(guide_rgb.data(), w, h, 3));
    // Views of rows ys.. of a packed, frame-sized buffer.
    auto rows_view = [&](const std::vector<float>& v, int channels, int ys, int rows) {
        if (v.size() != pixels * size_t(channels)) return core::ImageView{};
        core::ImageView view = core::ImageView::packed(const_cast<float*>(v.data()), w, h, channels);
        view.data += ptrdiff_t(ys) * view.row_stride;
        view.height = rows;
        return view;
    };
    DenoisedBands out;
    out.planes.assign(pixels * n, 0.f);
    std::vector<float> target;
    core::BandMatchStats match;
    double before = 0, after = 0;
    const std::vector<double> basis = gain_basis(centres_of(layout));
    for (int y0 = 0; y0 < h; y0 += strip_rows) {
        const int y1 = std::min(h, y0 + strip_rows);
        const int ys = std::max(0, y0 - radius), ye = std::min(h, y1 + radius), rows = ye - ys;
        const size_t sp = size_t(w) * rows;
        std::vector<float> in = strips == 1 ? std::move(first) : read_bands(ys, ye, nullptr);
        in.resize(sp * planes);
        const std::vector<float> noisy_rgb = strips == 1 ? std::move(first_rgb) : read_rgb(ys, ye);
        // Plane by plane (each loop one pass in memory order): the bands' RGB, their luminance
        // against the denoised RGB's, the confidence, then every plane weighted by it.
        std::vector<float> band_rgb(3 * sp, 0.f), conf(sp);
        for (int i = 0; i < n; ++i) {
            const float w0 = float(bw.weights[i]), w1 = float(bw.weights[size_t(n) + i]),
                        w2 = float(bw.weights[2 * size_t(n) + i]);
            const float* b = &in[size_t(i) * sp];
            float *v0 = band_rgb.data(), *v1 = v0 + sp, *v2 = v1 + sp;
            for (size_t q = 0; q < sp; ++q) {
                v0[q] += w0 * b[q];
                v1[q] += w1 * b[q];
                v2[q] += w2 * b[q];
            }
        }
        for (size_t q = 0; q < sp; ++q) {
            const float* g = &guide_rgb[(size_t(ys) * w + q) * 3];
            const double y = bw.luminance[0] * band_rgb[q] + bw.luminance[1] * band_rgb[sp + q] +
                             bw.luminance[2] * band_rgb[2 * sp + q];
            const double yg = bw.luminance[0] * g[0] + bw.luminance[1] * g[1] + bw.luminance[2] * g[2];
            const double ratio = (y + floor) / (std::max(0.0, yg) + floor);
            // The band filter's own falloff of the squared log ratio.
            const float l = ratio > 1 ? float(std::log(ratio) / firefly_sigma) : 0.f;
            conf[q] = core::falloff(l * l);
        }
        for (int i = 0; i < n; ++i) {
            float* b = &in[size_t(i) * sp];
            for (size_t q = 0; q < sp; ++q) b[q] *= conf[q];
        }
        if (opt.match_rgb)
            for (int c = 0; c < 3; ++c) {
                float* d = &in[size_t(n + c) * sp];
                const float* v = &band_rgb[size_t(c) * sp];
                for (size_t q = 0; q < sp; ++q) d[q] = (noisy_rgb[3 * q + c] - v[q]) * conf[q];
            }
        std::copy(conf.begin(), conf.end(), in.begin() + size_t(planes - 1) * sp);
        // Filtered in place: the strip is the filter's one strip (its copy of the input
        // comes first), so no second buffer of every plane.
        std::vector<float>& filtered = in;
        core::BandGuide guide;
        guide.albedo = rows_view(p.albedo, 3, ys, rows);
        guide.normal = rows_view(p.normal, 3, ys, rows);
        guide.depth = rows_view(p.depth, 1, ys, rows);
        const core::Planes pin{in.data(), planes, w, rows}, pout = pin;
        if (!per_band) {
            guide.colour = rows_view(guide_rgb, 3, ys, rows);
            guide.colour_floor = floor;  // the frame's: every strip compares alike
            core::filter_bands_shared(pin, pout, guide, fo);
        } else {
            guide.colour = rows_view(summary, summary_channels, ys, rows);
            guide.colour_is_log = false;
            core::filter_bands_per_band(pin, pout, n, guide, fo);
        }
        // This strip's own rows into the result (the sums over the confidence's), then held to
        // the RGB there.
        const size_t skip = size_t(y0 - ys) * w, core_pixels = size_t(y1 - y0) * w;
        std::vector<float> inv(core_pixels);
        for (size_t q = 0; q < core_pixels; ++q) {
            const float c = filtered[size_t(planes - 1) * sp + skip + q];
            inv[q] = c > 0 ? 1.f / c : 0.f;
        }
        for (int i = 0; i < planes - 1; ++i) {
            float* f = &filtered[size_t(i) * sp + skip];
            for (size_t q = 0; q < core_pixels; ++q) f[q] *= inv[q];
            if (i < n) std::copy(f, f + core_pixels, out.planes.begin() + i * pixels + size_t(y0) * w);
        }
        if (opt.match_rgb) {
            target.resize(core_pixels * 3);
            for (size_t q = 0; q < core_pixels; ++q)
                for (int c = 0; c < 3; ++c)
                    target[3 * q + c] =
                        guide_rgb[(size_t(y0) * w + q) * 3 + c] - filtered[size_t(n + c) * sp + skip + q];
            const core::Planes result{out.planes.data() + size_t(y0) * w, n, w, y1 - y0, pixels};
            const core::BandMatchStats m = core::match_bands_to_rgb(result, bw.weights, basis, target.data(),
                                                                    bw.luminance, opt.threads, opt.max_tilt);
            before += m.luminance_error_before * m.matched;
            after += m.luminance_error_after * m.matched;
            match.matched += m.matched;
            match.unreachable += m.unreachable;
        }
    }

    std::string s = "spectral: " + layout.summary() + "; bands denoised (" + opt.method + " weights, " +
                    OIIO::Strutil::fmt::format("{} strip{}, {:.0f} MiB of working memory{}", strips,
                                               strips == 1 ? "" : "s", working_mb,
                                               working_mb > opt.max_memory_mb ? ", over the cap" : "");
    if (opt.match_rgb) {
        const double m = std::max<long long>(1, match.matched);
        s += OIIO::Strutil::fmt::format("), held to the denoised RGB: luminance {:.1f} % off before, {:.2f} % after",
                                        100 * before / m, 100 * after / m);
        if (match.unreachable)
            s += OIIO::Strutil::fmt::format(" ({} lit pixels with no radiance in any band)", match.unreachable);
    } else {
        s += "), not held to the RGB";
    }
    s += bw.calibrated ? OIIO::Strutil::fmt::format("; band scale {:.4f} x pbrt-v4's", bw.scale_vs_pbrt)
                       : "; too little light to calibrate the bands' scale: pbrt-v4's taken";
    if (non_finite) s += OIIO::Strutil::fmt::format("; {} non-finite band values taken as 0", non_finite);
    out.summary = std::move(s);
    return out;
}

}  // namespace specden
