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

std::vector<double> gaussian(double sigma)
{
    const int r = int(std::ceil(3 * sigma));
    std::vector<double> g(2 * r + 1);
    double sum = 0;
    for (int i = -r; i <= r; ++i)
        sum += g[i + r] = std::exp(-0.5 * i * i / (sigma * sigma));
    for (double& v : g) v /= sum;
    return g;
}

/// Separable Gaussian filter with zero padding. Symmetric kernel and zero padding
/// make it its own adjoint, which the gradient relies on.
void blur(const std::vector<double>& g, const std::vector<double>& in, std::vector<double>& out,
          std::vector<double>& tmp, int h, int w)
{
    const int r = int(g.size() / 2);
    tmp.assign(in.size(), 0.0);
    out.assign(in.size(), 0.0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double s = 0;
            for (int k = std::max(-r, -x); k <= std::min(r, w - 1 - x); ++k)
                s += g[k + r] * in[size_t(y) * w + x + k];
            tmp[size_t(y) * w + x] = s;
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double s = 0;
            for (int k = std::max(-r, -y); k <= std::min(r, h - 1 - y); ++k)
                s += g[k + r] * tmp[size_t(y + k) * w + x];
            out[size_t(y) * w + x] = s;
        }
}

}  // namespace

template <class T>
double ms_ssim_loss(const T* x, const T* y, int planes, int height, int width, T* grad, double scale)
{
    const size_t n = size_t(height) * width;
    const double per_pixel = 1.0 / (double(n) * planes);
    double total = 0;
    std::vector<double> xs(n), ys(n), xx(n), yy(n), xy(n), tmp;
    std::vector<double> m1, m2, m11, m22, m12, d1(n), d11(n), d12(n), b1, b11, b12;
    std::vector<std::vector<double>> g(5);
    for (int j = 0; j < 5; ++j) g[j] = gaussian(sigmas[j]);
    for (int p = 0; p < planes; ++p) {
        const T* xp = x + p * n;
        const T* yp = y + p * n;
        for (size_t i = 0; i < n; ++i) {
            xs[i] = double(xp[i]);
            ys[i] = double(yp[i]);
            xx[i] = xs[i] * xs[i];
            yy[i] = ys[i] * ys[i];
            xy[i] = xs[i] * ys[i];
        }
        // Per scale: the filtered moments, cs_j, and (widest scale) l.
        std::vector<std::vector<double>> cs(5, std::vector<double>(n)), moments_m1(5), moments_m2(5),
            var_x(5), cov(5), denom(5);
        std::vector<double> lum(n), lum_num(n), lum_den(n);
        for (int j = 0; j < 5; ++j) {
            blur(g[j], xs, m1, tmp, height, width);
            blur(g[j], ys, m2, tmp, height, width);
            blur(g[j], xx, m11, tmp, height, width);
            blur(g[j], yy, m22, tmp, height, width);
            blur(g[j], xy, m12, tmp, height, width);
            cov[j].resize(n);
            denom[j].resize(n);
            for (size_t i = 0; i < n; ++i) {
                const double sx = m11[i] - m1[i] * m1[i], sy = m22[i] - m2[i] * m2[i];
                const double sxy = m12[i] - m1[i] * m2[i];
                cov[j][i] = 2 * sxy + c2;
                denom[j][i] = sx + sy + c2;
                cs[j][i] = cov[j][i] / denom[j][i];
                if (j == 4) {
                    lum_num[i] = 2 * m1[i] * m2[i] + c1;
                    lum_den[i] = m1[i] * m1[i] + m2[i] * m2[i] + c1;
                    lum[i] = lum_num[i] / lum_den[i];
                }
            }
            moments_m1[j] = m1;
            moments_m2[j] = m2;
        }
        std::vector<double> ms(n);
        for (size_t i = 0; i < n; ++i) {
            double v = lum[i];
            for (int j = 0; j < 5; ++j) v *= cs[j][i];
            ms[i] = v;
            total += v;
        }
        if (!grad)
            continue;
        // d(loss)/d(MS(p)) = -per_pixel. For each scale, the derivatives of MS with
        // respect to the filtered moments m1 = G*x, m11 = G*x^2, m12 = G*xy give
        // dL/dx = G*D1 + 2x (G*D11) + y (G*D12), G being its own adjoint.
        std::vector<double> gx(n, 0.0);
        for (int j = 0; j < 5; ++j) {
            const std::vector<double>& mu_x = moments_m1[j];
            const std::vector<double>& mu_y = moments_m2[j];
            for (size_t i = 0; i < n; ++i) {
                double others = lum[i];  // product of every factor but cs_j
                for (int k = 0; k < 5; ++k)
                    if (k != j) others *= cs[k][i];
                const double dcs = -per_pixel * others;       // dL/dcs_j
                const double dcs_dsxy = 2 / denom[j][i];       // dcs/d sigma_xy
                const double dcs_dsx = -cov[j][i] / (denom[j][i] * denom[j][i]);  // dcs/d sigma_x^2
                // sigma_x^2 = m11 - m1^2, sigma_xy = m12 - m1 m2
                d1[i] = dcs * (dcs_dsxy * -mu_y[i] + dcs_dsx * -2 * mu_x[i]);
                d11[i] = dcs * dcs_dsx;
                d12[i] = dcs * dcs_dsxy;
                if (j == 4) {
                    double prod = 1;
                    for (int k = 0; k < 5; ++k) prod *= cs[k][i];
                    const double dl = -per_pixel * prod;
                    const double dl_dm1 =
                        (2 * mu_y[i] * lum_den[i] - lum_num[i] * 2 * mu_x[i]) / (lum_den[i] * lum_den[i]);
                    d1[i] += dl * dl_dm1;
                }
            }
            blur(g[j], d1, b1, tmp, height, width);
            blur(g[j], d11, b11, tmp, height, width);
            blur(g[j], d12, b12, tmp, height, width);
            for (size_t i = 0; i < n; ++i)
                gx[i] += b1[i] + 2 * xs[i] * b11[i] + ys[i] * b12[i];
        }
        T* gp = grad + p * n;
        for (size_t i = 0; i < n; ++i)
            gp[i] += T(gx[i] * scale);
    }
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
