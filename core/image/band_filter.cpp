// SPDX-License-Identifier: Apache-2.0
#include "core/image/band_filter.h"

#include "core/util/error.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

namespace specden::core {

namespace {

constexpr float spline[5] = {1.f / 16, 1.f / 4, 3.f / 8, 1.f / 4, 1.f / 16};

/// The guide as planes of pre-scaled features over the whole image: the edge-stopping
/// weight of two pixels is falloff(sum of squared feature differences + the depth term).
struct Features {
    int width = 0, height = 0, count = 0;
    std::vector<float> planes;  // count planes
    std::vector<float> depth;   // log depth / depth_sigma, empty without depth
    const float* plane(int k) const { return planes.data() + size_t(k) * width * height; }
};

Features make_features(const BandGuide& g, const BandFilterOptions& opt, int w, int h)
{
    Features f;
    f.width = w;
    f.height = h;
    auto check = [&](const ImageView& v, const char* what, int channels) {
        if (v.empty()) return false;
        if (v.width != w || v.height != h || v.channels < channels)
            SPECDEN_ERROR("band filter: the ", what, " guide is ", v.width, "x", v.height, "x", v.channels,
                          ", the bands ", w, "x", h);
        return true;
    };
    const bool colour = check(g.colour, "colour", 1), albedo = check(g.albedo, "albedo", 3),
               normal = check(g.normal, "normal", 3), depth = check(g.depth, "depth", 1);
    const int colour_channels = colour ? g.colour.channels : 0;
    f.count = colour_channels + (albedo ? 3 : 0) + (normal ? 3 : 0);
    f.planes.assign(size_t(f.count) * w * h, 0.f);
    const size_t n = size_t(w) * h;
    int k = 0;
    if (colour) {
        // Log space: a difference is relative, so a dim region is compared as finely as a
        // bright one. The floor keeps black pixels (and negative, out-of-gamut ones) from
        // reaching -inf.
        const float floor = g.colour_floor >= 0 ? g.colour_floor : log_floor(g.colour);
        for (int c = 0; c < colour_channels; ++c, ++k)
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const float v = g.colour.at(x, y)[c];
                    f.planes[k * n + size_t(y) * w + x] =
                        g.colour_is_log ? std::log(std::max(v, 0.f) + floor) / opt.colour_sigma : v / opt.colour_sigma;
                }
    }
    if (albedo)
        for (int c = 0; c < 3; ++c, ++k)
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) f.planes[k * n + size_t(y) * w + x] = g.albedo.at(x, y)[c] / opt.albedo_sigma;
    if (normal) {
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float* v = g.normal.at(x, y);
                const float len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
                const float s = len > 1e-6f ? 1.f / (len * opt.normal_sigma) : 0.f;
                for (int c = 0; c < 3; ++c) f.planes[(k + c) * n + size_t(y) * w + x] = v[c] * s;
            }
        k += 3;
    }
    if (depth) {
        // No surface (0, negative or infinite depth): one far value, so the background
        // averages with itself and not with what is in front of it.
        f.depth.resize(n);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float z = g.depth.at(x, y)[0];
                f.depth[size_t(y) * w + x] =
                    (z > 0 && std::isfinite(z) ? std::log(z) : 1e4f) / opt.depth_sigma;
            }
    }
    return f;
}

/// One level of the wavelet at step `step` over a strip of `rows` rows starting at image
/// row `row0`: src and dst hold `count` planes of width x rows. The first `own` planes get
/// their own term (per-band filtering).
void level(const float* src, float* dst, int count, int own, int width, int rows, int row0, int step,
           const Features& f, float band_sigma, int threads)
{
    const size_t plane = size_t(width) * rows;
    const float inv_band = 1.f / (band_sigma * band_sigma);
    const int weight_sets = own + 1;  // one per own plane, and the guide's for the rest
#pragma omp parallel num_threads(threads)
    {
        std::vector<float> w(width), wo(width), sums(size_t(weight_sets) * width), acc(size_t(count) * width);
#pragma omp for schedule(static)
        for (int y = 0; y < rows; ++y) {
            std::fill(sums.begin(), sums.end(), 0.f);
            std::fill(acc.begin(), acc.end(), 0.f);
            const size_t frow = size_t(row0 + y) * width;
            for (int dy = -2; dy <= 2; ++dy) {
                const int yq = y + dy * step;
                if (yq < 0 || yq >= rows) continue;
                const size_t fqrow = size_t(row0 + yq) * width;
                for (int dx = -2; dx <= 2; ++dx) {
                    const int off = dx * step;
                    const int x0 = std::max(0, -off), x1 = std::min(width, width - off);
                    if (x0 >= x1) continue;
                    const float hk = spline[dx + 2] * spline[dy + 2];
                    const int r2 = dx * dx + dy * dy;
                    const float inv_dist2 = r2 ? 1.f / (float(step) * step * r2) : 0.f;
                    // Feature by feature over the row, so that each loop is one vector pass.
                    std::fill(w.begin(), w.end(), 0.f);
                    float* d = wo.data();
                    std::fill(d + x0, d + x1, 0.f);
                    for (int k = 0; k < f.count; ++k) {
                        const float* p = f.plane(k) + frow;
                        const float* pq = f.plane(k) + fqrow + off;
                        for (int x = x0; x < x1; ++x) {
                            const float e = p[x] - pq[x];
                            d[x] += e * e;
                        }
                    }
                    if (!f.depth.empty()) {
                        const float* p = f.depth.data() + frow;
                        const float* pq = f.depth.data() + fqrow + off;
                        for (int x = x0; x < x1; ++x) {
                            const float e = p[x] - pq[x];
                            d[x] += e * e * inv_dist2;
                        }
                    }
                    for (int x = x0; x < x1; ++x) w[x] = hk * falloff(d[x]);
                    float* guide_sum = sums.data() + size_t(own) * width;
                    for (int x = x0; x < x1; ++x) guide_sum[x] += w[x];
                    for (int c = 0; c < count; ++c) {
                        const float* s = src + c * plane + size_t(y) * width;
                        const float* q = src + c * plane + size_t(yq) * width + off;
                        float* a = acc.data() + size_t(c) * width;
                        if (c < own) {
                            float* sum = sums.data() + size_t(c) * width;
                            for (int x = x0; x < x1; ++x) {
                                const float e = (s[x] - q[x]) / (std::fabs(s[x]) + std::fabs(q[x]) + 1e-20f);
                                const float v = w[x] * falloff(e * e * inv_band);
                                sum[x] += v;
                                a[x] += v * q[x];
                            }
                        } else {
                            for (int x = x0; x < x1; ++x) a[x] += w[x] * q[x];
                        }
                    }
                }
            }
            for (int c = 0; c < count; ++c) {
                const float* sum = sums.data() + size_t(std::min(c, own)) * width;
                const float* a = acc.data() + size_t(c) * width;
                float* o = dst + c * plane + size_t(y) * width;
                // The centre tap's weight is never 0, so neither is the sum.
                for (int x = 0; x < width; ++x) o[x] = a[x] / sum[x];
            }
        }
    }
}

void check_planes(const Planes& in, const Planes& out)
{
    if (in.count != out.count || in.width != out.width || in.height != out.height)
        SPECDEN_ERROR("band filter: ", in.count, " planes of ", in.width, "x", in.height, " in, ", out.count,
                      " of ", out.width, "x", out.height, " out");
}

void filter(const Planes& in, const Planes& out, int own, const BandGuide& guide, const BandFilterOptions& opt)
{
    check_planes(in, out);
    if (in.count == 0 || in.plane_size() == 0) return;
    if (opt.levels < 1 || opt.levels > 10) SPECDEN_ERROR("band filter: ", opt.levels, " levels (1 to 10)");
    const int w = in.width, h = in.height;
    const Features f = make_features(guide, opt, w, h);
    const int threads = opt.threads > 0 ? opt.threads : omp_get_max_threads();
    const int radius = band_filter_radius(opt.levels);
    const int strip = opt.strip_rows > 0 ? opt.strip_rows : h;
    // In one strip the input is copied before anything is written: `out` may be `in`. In
    // several, a strip reads rows the one before has written.
    if (in.data == out.data && strip < h)
        SPECDEN_ERROR("band filter: the output is the input, and ", (h + strip - 1) / strip,
                      " strips would read rows already written");
    std::vector<float> a, b;
    for (int y0 = 0; y0 < h; y0 += strip) {
        const int y1 = std::min(h, y0 + strip);
        const int ys = std::max(0, y0 - radius), ye = std::min(h, y1 + radius), rows = ye - ys;
        const size_t plane = size_t(w) * rows;
        a.resize(plane * in.count);
        b.resize(plane * in.count);
        for (int c = 0; c < in.count; ++c)
            std::memcpy(a.data() + c * plane, in.plane(c) + size_t(ys) * w, plane * sizeof(float));
        for (int l = 0; l < opt.levels; ++l) {
            level(a.data(), b.data(), in.count, own, w, rows, ys, 1 << l, f, opt.band_sigma, threads);
            a.swap(b);
        }
        for (int c = 0; c < in.count; ++c)
            std::memcpy(out.plane(c) + size_t(y0) * w, a.data() + c * plane + size_t(y0 - ys) * w,
                        size_t(w) * (y1 - y0) * sizeof(float));
    }
}

}  // namespace

float log_floor(const ImageView& colour)
{
    double mean = 0;
    for (int y = 0; y < colour.height; ++y)
        for (int x = 0; x < colour.width; ++x)
            for (int c = 0; c < colour.channels; ++c) mean += std::max(0.f, colour.at(x, y)[c]);
    const double count = double(colour.width) * colour.height * std::max(1, colour.channels);
    return float(1e-3 * mean / std::max(1.0, count) + 1e-12);
}

int band_filter_radius(int levels) { return 2 * ((1 << levels) - 1); }

void filter_bands_shared(const Planes& in, const Planes& out, const BandGuide& guide, const BandFilterOptions& opt)
{
    filter(in, out, 0, guide, opt);
}

void filter_bands_per_band(const Planes& in, const Planes& out, int own_planes, const BandGuide& guide,
                           const BandFilterOptions& opt)
{
    if (own_planes < 0 || own_planes > in.count)
        SPECDEN_ERROR("band filter: ", own_planes, " own planes of ", in.count);
    filter(in, out, own_planes, guide, opt);
}

std::vector<float> band_summary(const Planes& bands, int components, int& components_out)
{
    const int n = bands.count;
    const size_t pixels = bands.plane_size();
    components_out = std::max(0, std::min(components, n));
    if (components_out == 0 || pixels == 0) return {};
    // Mean and covariance of the bands over the image, in double: sums of a million terms.
    std::vector<double> mean(n, 0.0), cov(size_t(n) * n, 0.0);
    for (int i = 0; i < n; ++i) {
        const float* p = bands.plane(i);
        double s = 0;
        for (size_t j = 0; j < pixels; ++j) s += p[j];
        mean[i] = s / double(pixels);
    }
    for (int i = 0; i < n; ++i)
        for (int k = i; k < n; ++k) {
            const float* p = bands.plane(i);
            const float* q = bands.plane(k);
            double s = 0;
            for (size_t j = 0; j < pixels; ++j) s += (p[j] - mean[i]) * (q[j] - mean[k]);
            cov[size_t(i) * n + k] = cov[size_t(k) * n + i] = s / double(pixels);
        }
    // Cyclic Jacobi: n is at most a few dozen bands.
    std::vector<double> v(size_t(n) * n, 0.0);
    for (int i = 0; i < n; ++i) v[size_t(i) * n + i] = 1;
    for (int sweep = 0; sweep < 60; ++sweep) {
        double off = 0, diag = 0;
        for (int i = 0; i < n; ++i)
            for (int k = 0; k < n; ++k) (i == k ? diag : off) += cov[size_t(i) * n + k] * cov[size_t(i) * n + k];
        if (off <= 1e-24 * diag || off == 0) break;
        for (int p = 0; p < n; ++p)
            for (int q = p + 1; q < n; ++q) {
                const double apq = cov[size_t(p) * n + q];
                if (std::fabs(apq) < 1e-300) continue;
                const double theta = (cov[size_t(q) * n + q] - cov[size_t(p) * n + p]) / (2 * apq);
                const double t = (theta >= 0 ? 1 : -1) / (std::fabs(theta) + std::sqrt(theta * theta + 1));
                const double c = 1 / std::sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < n; ++k) {
                    const double akp = cov[size_t(k) * n + p], akq = cov[size_t(k) * n + q];
                    cov[size_t(k) * n + p] = c * akp - s * akq;
                    cov[size_t(k) * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; ++k) {
                    const double apk = cov[size_t(p) * n + k], aqk = cov[size_t(q) * n + k];
                    cov[size_t(p) * n + k] = c * apk - s * aqk;
                    cov[size_t(q) * n + k] = s * apk + c * aqk;
                }
                for (int k = 0; k < n; ++k) {
                    const double vkp = v[size_t(k) * n + p], vkq = v[size_t(k) * n + q];
                    v[size_t(k) * n + p] = c * vkp - s * vkq;
                    v[size_t(k) * n + q] = s * vkp + c * vkq;
                }
            }
    }
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return cov[size_t(a) * n + a] > cov[size_t(b) * n + b]; });
    const int m = components_out, w = bands.width, h = bands.height;
    std::vector<float> coeff(pixels * m, 0.f);
    for (int k = 0; k < m; ++k) {
        const int e = order[k];
        const double lambda = cov[size_t(e) * n + e];
        const double scale = lambda > 0 ? 1 / std::sqrt(lambda) : 0;
        for (int i = 0; i < n; ++i) {
            const float u = float(v[size_t(i) * n + e] * scale);
            const float mu = float(mean[i]);
            const float* p = bands.plane(i);
            for (size_t j = 0; j < pixels; ++j) coeff[j * m + k] += u * (p[j] - mu);
        }
    }
    // A 5x5 box: the summary pools every band, yet a pixel's is still noisy at low spp.
    std::vector<float> boxed(coeff.size());
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int k = 0; k < m; ++k) {
                float s = 0;
                int cnt = 0;
                for (int yy = std::max(0, y - 2); yy <= std::min(h - 1, y + 2); ++yy)
                    for (int xx = std::max(0, x - 2); xx <= std::min(w - 1, x + 2); ++xx, ++cnt)
                        s += coeff[(size_t(yy) * w + xx) * m + k];
                boxed[(size_t(y) * w + x) * m + k] = s / float(cnt);
            }
    return boxed;
}

}  // namespace specden::core
