// SPDX-License-Identifier: Apache-2.0
#include "loss.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>

namespace specden::core::train {

const char* name_of(LossKind k)
{
    switch (k) {
    case LossKind::Mix: return "mix";
    case LossKind::L1: return "l1";
    case LossKind::L2: return "l2";
    case LossKind::LumaChroma: return "luma-chroma";
    }
    return "?";
}

LossKind parse_loss(const std::string& text)
{
    for (LossKind k : {LossKind::Mix, LossKind::L1, LossKind::L2, LossKind::LumaChroma})
        if (text == name_of(k))
            return k;
    SPECDEN_ERROR("unknown loss \"", text, "\" (expected mix, l1, l2 or luma-chroma)");
}

namespace {

constexpr double sigmas[5] = {0.5, 1.0, 2.0, 4.0, 8.0};
constexpr double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;

template <class A>
std::vector<A> gaussian(double sigma)
{
    const int r = int(std::ceil(3 * sigma));
    std::vector<double> g(2 * r + 1);
    double sum = 0;
    for (int i = -r; i <= r; ++i)
        sum += g[i + r] = std::exp(-0.5 * i * i / (sigma * sigma));
    std::vector<A> out(g.size());
    for (size_t i = 0; i < g.size(); ++i) out[i] = A(g[i] / sum);
    return out;
}

/// One vertical pass, row by row, so that the inner loop runs along x and vectorises.
template <class A>
void vertical_pass(const std::vector<A>& g, const A* in, A* out, int h, int w)
{
    const int r = int(g.size() / 2);
    for (int y = 0; y < h; ++y) {
        A* o = out + size_t(y) * w;
        const int k0 = std::max(-r, -y), k1 = std::min(r, h - 1 - y);
        const A* t0 = in + size_t(y + k0) * w;
        for (int x = 0; x < w; ++x)
            o[x] = g[k0 + r] * t0[x];
        for (int k = k0 + 1; k <= k1; ++k) {
            const A gk = g[k + r];
            const A* t = in + size_t(y + k) * w;
            for (int x = 0; x < w; ++x)
                o[x] += gk * t[x];
        }
    }
}

template <class A>
void transpose(const A* in, A* out, int h, int w)
{
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            out[size_t(x) * h + y] = in[size_t(y) * w + x];
}

/// Separable Gaussian filter with zero padding. Symmetric kernel and zero padding
/// make it its own adjoint, which the gradient relies on. Both passes run
/// vertically (with transposes between), which vectorises where a horizontal pass
/// with per-tap bounds does not.
template <class A>
void blur(const std::vector<A>& g, const std::vector<A>& in, std::vector<A>& out, std::vector<A>& tmp,
          int h, int w)
{
    const size_t n = size_t(h) * w;
    if (tmp.size() < 2 * n) tmp.resize(2 * n);
    if (out.size() < n) out.resize(n);
    vertical_pass(g, in.data(), tmp.data(), h, w);
    transpose(tmp.data(), tmp.data() + n, h, w);
    vertical_pass(g, tmp.data() + n, tmp.data(), w, h);
    transpose(tmp.data(), out.data(), w, h);
}

/// Sum over one plane of MS-SSIM(p); adds the gradient (times `scale`) to `gp` when
/// given. Arithmetic is in T: float in training, double in the gradient tests.
template <class T>
double ms_ssim_plane(const T* xp, const T* yp, int height, int width, double per_pixel, T* gp, double scale)
{
    using A = T;
    const size_t n = size_t(height) * width;
    // Reused across calls: a training step calls this for every plane, and fresh
    // buffers each time cost more in page faults than the filtering itself.
    struct Workspace {
        std::vector<A> xs, ys, xx, yy, xy, tmp, m11, m22, m12, d1, d11, d12, b1, b11, b12, lum, lum_num,
            lum_den, gx;
        std::vector<std::vector<A>> g, cs, mu_x, mu_y, cov, denom;
    };
    static thread_local Workspace ws;
    for (auto* v : {&ws.xs, &ws.ys, &ws.xx, &ws.yy, &ws.xy, &ws.m11, &ws.m22, &ws.m12, &ws.d1, &ws.d11, &ws.d12,
                    &ws.b1, &ws.b11, &ws.b12, &ws.lum, &ws.lum_num, &ws.lum_den, &ws.gx})
        v->resize(n);
    for (auto* v : {&ws.cs, &ws.mu_x, &ws.mu_y, &ws.cov, &ws.denom}) {
        v->resize(5);
        for (auto& e : *v) e.resize(n);
    }
    if (ws.g.size() != 5) {
        ws.g.resize(5);
        for (int j = 0; j < 5; ++j) ws.g[j] = gaussian<A>(sigmas[j]);
    }
    auto& [xs, ys, xx, yy, xy, tmp, m11, m22, m12, d1, d11, d12, b1, b11, b12, lum, lum_num, lum_den, gx, g, cs,
           mu_x, mu_y, cov, denom] = ws;
    for (size_t i = 0; i < n; ++i) {
        xs[i] = xp[i];
        ys[i] = yp[i];
        xx[i] = xs[i] * xs[i];
        yy[i] = ys[i] * ys[i];
        xy[i] = xs[i] * ys[i];
    }
    for (int j = 0; j < 5; ++j) {
        std::vector<A>&m1 = mu_x[j], &m2 = mu_y[j];
        blur(g[j], xs, m1, tmp, height, width);
        blur(g[j], ys, m2, tmp, height, width);
        blur(g[j], xx, m11, tmp, height, width);
        blur(g[j], yy, m22, tmp, height, width);
        blur(g[j], xy, m12, tmp, height, width);
        for (size_t i = 0; i < n; ++i) {
            const A sx = m11[i] - m1[i] * m1[i], sy = m22[i] - m2[i] * m2[i];
            const A sxy = m12[i] - m1[i] * m2[i];
            cov[j][i] = 2 * sxy + A(c2);
            denom[j][i] = sx + sy + A(c2);
            cs[j][i] = cov[j][i] / denom[j][i];
            if (j == 4) {
                lum_num[i] = 2 * m1[i] * m2[i] + A(c1);
                lum_den[i] = m1[i] * m1[i] + m2[i] * m2[i] + A(c1);
                lum[i] = lum_num[i] / lum_den[i];
            }
        }
    }
    double total = 0;
    for (size_t i = 0; i < n; ++i) {
        double v = lum[i];
        for (int j = 0; j < 5; ++j) v *= cs[j][i];
        total += v;
    }
    if (!gp)
        return total;
    // d(loss)/d(MS(p)) = -per_pixel. For each scale, the derivatives of MS with
    // respect to the filtered moments m1 = G*x, m11 = G*x^2, m12 = G*xy give
    // dL/dx = G*D1 + 2x (G*D11) + y (G*D12), G being its own adjoint.
    std::fill(gx.begin(), gx.end(), A(0));
    for (int j = 0; j < 5; ++j) {
        for (size_t i = 0; i < n; ++i) {
            A others = lum[i];  // product of every factor but cs_j
            for (int k = 0; k < 5; ++k)
                if (k != j) others *= cs[k][i];
            const A dcs = A(-per_pixel) * others;                        // dL/dcs_j
            const A dcs_dsxy = 2 / denom[j][i];                          // dcs/d sigma_xy
            const A dcs_dsx = -cov[j][i] / (denom[j][i] * denom[j][i]);  // dcs/d sigma_x^2
            // sigma_x^2 = m11 - m1^2, sigma_xy = m12 - m1 m2
            d1[i] = dcs * (dcs_dsxy * -mu_y[j][i] + dcs_dsx * -2 * mu_x[j][i]);
            d11[i] = dcs * dcs_dsx;
            d12[i] = dcs * dcs_dsxy;
            if (j == 4) {
                A prod = 1;
                for (int k = 0; k < 5; ++k) prod *= cs[k][i];
                const A dl = A(-per_pixel) * prod;
                const A dl_dm1 =
                    (2 * mu_y[j][i] * lum_den[i] - lum_num[i] * 2 * mu_x[j][i]) / (lum_den[i] * lum_den[i]);
                d1[i] += dl * dl_dm1;
            }
        }
        blur(g[j], d1, b1, tmp, height, width);
        blur(g[j], d11, b11, tmp, height, width);
        blur(g[j], d12, b12, tmp, height, width);
        for (size_t i = 0; i < n; ++i)
            gx[i] += b1[i] + 2 * xs[i] * b11[i] + ys[i] * b12[i];
    }
    for (size_t i = 0; i < n; ++i)
        gp[i] += T(double(gx[i]) * scale);
    return total;
}

}  // namespace

template <class T>
double ms_ssim_loss(const T* x, const T* y, int planes, int height, int width, T* grad, double scale)
{
    const size_t n = size_t(height) * width;
    const double per_pixel = 1.0 / (double(n) * planes);
    double total = 0;
    // Planes are independent: one per thread.
#pragma omp parallel for reduction(+ : total) schedule(dynamic)
    for (int p = 0; p < planes; ++p)
        total += ms_ssim_plane<T>(x + p * n, y + p * n, height, width, per_pixel, grad ? grad + p * n : nullptr,
                                  scale);
    return 1.0 - total * per_pixel;
}

template <class T>
double loss_and_gradient(const LossOptions& o, const T* x, const T* y, int batch, int height, int width,
                         T* grad)
{
    const size_t count = size_t(batch) * 3 * height * width;
    if (grad)
        std::fill(grad, grad + count, T(0));
    switch (o.kind) {
    case LossKind::L1:
    case LossKind::L2:
    case LossKind::Mix: {
        const bool l2 = o.kind == LossKind::L2;
        const double weight = o.kind == LossKind::Mix ? 1 - o.alpha : 1.0;
        double sum = 0;
        for (size_t i = 0; i < count; ++i) {
            const double d = double(x[i]) - double(y[i]);
            sum += l2 ? d * d : std::fabs(d);
            if (grad)
                grad[i] += T(weight * (l2 ? 2 * d : (d > 0) - (d < 0)) / double(count));
        }
        double loss = weight * sum / double(count);
        if (o.kind == LossKind::Mix)
            loss += o.alpha * ms_ssim_loss(x, y, batch * 3, height, width, grad, o.alpha);
        return loss;
    }
    case LossKind::LumaChroma: {
        const size_t plane = size_t(height) * width;
        const auto& m = o.yuv_from_rgb;
        double luma = 0, chroma = 0;
        const double weights[3] = {o.luma_weight / double(batch * plane),
                                   0.5 * o.chroma_weight / double(batch * plane),
                                   0.5 * o.chroma_weight / double(batch * plane)};
        for (int b = 0; b < batch; ++b)
            for (size_t i = 0; i < plane; ++i) {
                double d[3];
                for (int c = 0; c < 3; ++c)
                    d[c] = double(x[(b * 3 + c) * plane + i]) - double(y[(b * 3 + c) * plane + i]);
                for (int r = 0; r < 3; ++r) {
                    const double dy = m[r * 3] * d[0] + m[r * 3 + 1] * d[1] + m[r * 3 + 2] * d[2];
                    (r == 0 ? luma : chroma) += std::fabs(dy) * (r == 0 ? 1 : 0.5);
                    if (grad) {
                        const double s = weights[r] * ((dy > 0) - (dy < 0));
                        for (int c = 0; c < 3; ++c)
                            grad[(b * 3 + c) * plane + i] += T(s * m[r * 3 + c]);
                    }
                }
            }
        return (o.luma_weight * luma + o.chroma_weight * chroma) / double(batch * plane);
    }
    }
    return 0;
}

template double ms_ssim_loss<float>(const float*, const float*, int, int, int, float*, double);
template double ms_ssim_loss<double>(const double*, const double*, int, int, int, double*, double);
template double loss_and_gradient<float>(const LossOptions&, const float*, const float*, int, int, int, float*);
template double loss_and_gradient<double>(const LossOptions&, const double*, const double*, int, int, int, double*);

}  // namespace specden::core::train
