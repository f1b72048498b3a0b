// SPDX-License-Identifier: Apache-2.0
#include "core/train/loss.h"

#include "core/util/error.h"
#include "core/util/vector_clones.h"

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
    case LossKind::MixLumaChroma: return "mix-luma-chroma";
    case LossKind::RelL2: return "rel-l2";
    }
    return "?";
}

LossKind parse_loss(const std::string& text)
{
    for (LossKind k : {LossKind::Mix, LossKind::L1, LossKind::L2, LossKind::LumaChroma, LossKind::MixLumaChroma,
                       LossKind::RelL2})
        if (text == name_of(k))
            return k;
    SPECDEN_ERROR("unknown loss \"", text, "\" (expected mix, l1, l2, luma-chroma, mix-luma-chroma or rel-l2)");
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

// The filter loops keep a block of outputs in 4 vector registers while the taps
// run, instead of sending every tap through memory. GCC lowers the 64-byte vector
// type to whatever the clone's ISA has (one AVX-512 register, two AVX2, four SSE).
template <class A>
struct Lanes {
    typedef A vec __attribute__((vector_size(64)));
    typedef A unaligned_vec __attribute__((vector_size(64), aligned(alignof(A)), may_alias));
    static constexpr int n = int(64 / sizeof(A));
    static constexpr int block = 4 * n;
};

/// out[i] = sum_k g[k] * rows[k][x0 + i] for one block of 4 vectors, with
/// rows[k] = base + k * stride.
template <class A>
SPECDEN_INLINE void filter_block(const A* g, int taps, const A* base, size_t stride, A* out)
{
    using V = typename Lanes<A>::unaligned_vec;
    typename Lanes<A>::vec a0 = {}, a1 = {}, a2 = {}, a3 = {};
    for (int k = 0; k < taps; ++k) {
        const V* t = reinterpret_cast<const V*>(base + k * stride);
        const A gk = g[k];
        a0 += gk * t[0];
        a1 += gk * t[1];
        a2 += gk * t[2];
        a3 += gk * t[3];
    }
    V* o = reinterpret_cast<V*>(out);
    o[0] = a0;
    o[1] = a1;
    o[2] = a2;
    o[3] = a3;
}

/// Vertical pass with zero padding: out(y) = sum_k g(k) in(y + k).
template <class A>
SPECDEN_INLINE void vertical_pass(const A* g, int r, const A* in, A* out, int h, int w)
{
    constexpr int block = Lanes<A>::block;
    for (int y = 0; y < h; ++y) {
        const int k0 = std::max(-r, -y), k1 = std::min(r, h - 1 - y);
        A* o = out + size_t(y) * w;
        int x0 = 0;
        for (; x0 + block <= w; x0 += block)
            filter_block(g + k0 + r, k1 - k0 + 1, in + size_t(y + k0) * w + x0, size_t(w), o + x0);
        for (; x0 < w; ++x0) {
            A acc = 0;
            for (int k = k0; k <= k1; ++k) acc += g[k + r] * in[size_t(y + k) * w + x0];
            o[x0] = acc;
        }
    }
}

/// Horizontal pass: each row is copied into the middle of a zero-bordered buffer
/// (`row`, w + 2r + block long), so that every tap is an unaligned vector load and
/// the zero padding costs no bounds checks.
template <class A>
SPECDEN_INLINE void horizontal_pass(const A* g, int r, const A* in, A* out, int h, int w, A* row)
{
    constexpr int block = Lanes<A>::block;
    std::fill(row, row + w + 2 * r + block, A(0));
    for (int y = 0; y < h; ++y) {
        std::copy_n(in + size_t(y) * w, w, row + r);
        A* o = out + size_t(y) * w;
        int x0 = 0;
        for (; x0 + block <= w; x0 += block)
            filter_block(g, 2 * r + 1, row + x0, 1, o + x0);
        if (x0 < w) {
            alignas(64) A last[block];
            filter_block(g, 2 * r + 1, row + x0, 1, last);
            std::copy_n(last, w - x0, o + x0);
        }
    }
}

/// Separable Gaussian filter with zero padding. Symmetric kernel and zero padding
/// make it its own adjoint, which the gradient relies on.
template <class A>
SPECDEN_INLINE void blur(const std::vector<A>& g, const std::vector<A>& in, std::vector<A>& out,
                         std::vector<A>& tmp, int h, int w)
{
    const int r = int(g.size() / 2);
    const size_t n = size_t(h) * w;
    const size_t row = size_t(w) + 2 * r + Lanes<A>::block;
    if (tmp.size() < n + row) tmp.resize(n + row);
    if (out.size() < n) out.resize(n);
    vertical_pass(g.data(), r, in.data(), tmp.data(), h, w);
    horizontal_pass(g.data(), r, tmp.data(), out.data(), h, w, tmp.data() + n);
}

/// Sum over one plane of MS-SSIM(p); adds the gradient (times `scale`) to `gp` when
/// given. Arithmetic is in T: float in training, double in the gradient tests.
template <class T>
SPECDEN_INLINE double ms_ssim_plane(const T* xp, const T* yp, int height, int width, double per_pixel, T* gp, double scale)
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
    // The pointwise loops below go through raw pointers so that they vectorise:
    // through vectors of vectors the compiler cannot rule out aliasing.
    A *xs_p = xs.data(), *ys_p = ys.data(), *xx_p = xx.data(), *yy_p = yy.data(), *xy_p = xy.data();
#pragma omp simd
    for (size_t i = 0; i < n; ++i) {
        xs_p[i] = xp[i];
        ys_p[i] = yp[i];
        xx_p[i] = xs_p[i] * xs_p[i];
        yy_p[i] = ys_p[i] * ys_p[i];
        xy_p[i] = xs_p[i] * ys_p[i];
    }
    const A *c[5], *mx[5], *my[5], *cv[5], *dn[5];
    for (int j = 0; j < 5; ++j) {
        blur(g[j], xs, mu_x[j], tmp, height, width);
        blur(g[j], ys, mu_y[j], tmp, height, width);
        blur(g[j], xx, m11, tmp, height, width);
        blur(g[j], yy, m22, tmp, height, width);
        blur(g[j], xy, m12, tmp, height, width);
        const A *m1 = mu_x[j].data(), *m2 = mu_y[j].data(), *s11 = m11.data(), *s22 = m22.data(),
                *s12 = m12.data();
        A *cov_j = cov[j].data(), *denom_j = denom[j].data(), *cs_j = cs[j].data();
#pragma omp simd
        for (size_t i = 0; i < n; ++i) {
            const A sx = s11[i] - m1[i] * m1[i], sy = s22[i] - m2[i] * m2[i];
            const A sxy = s12[i] - m1[i] * m2[i];
            cov_j[i] = 2 * sxy + A(c2);
            denom_j[i] = sx + sy + A(c2);
            cs_j[i] = cov_j[i] / denom_j[i];
        }
        c[j] = cs_j;
        mx[j] = m1;
        my[j] = m2;
        cv[j] = cov_j;
        dn[j] = denom_j;
    }
    A *lum_p = lum.data(), *lum_num_p = lum_num.data(), *lum_den_p = lum_den.data();
    double total = 0;
#pragma omp simd reduction(+ : total)
    for (size_t i = 0; i < n; ++i) {
        lum_num_p[i] = 2 * mx[4][i] * my[4][i] + A(c1);
        lum_den_p[i] = mx[4][i] * mx[4][i] + my[4][i] * my[4][i] + A(c1);
        lum_p[i] = lum_num_p[i] / lum_den_p[i];
        total += double(lum_p[i] * c[0][i] * c[1][i] * c[2][i] * c[3][i] * c[4][i]);
    }
    if (!gp)
        return total;
    // d(loss)/d(MS(p)) = -per_pixel. For each scale, the derivatives of MS with
    // respect to the filtered moments m1 = G*x, m11 = G*x^2, m12 = G*xy give
    // dL/dx = G*D1 + 2x (G*D11) + y (G*D12), G being its own adjoint.
    A *gx_p = gx.data(), *d1_p = d1.data(), *d11_p = d11.data(), *d12_p = d12.data();
    std::fill(gx.begin(), gx.end(), A(0));
    for (int j = 0; j < 5; ++j) {
        const A* other[4];  // the contrast-structure maps of the other scales
        for (int k = 0, m = 0; k < 5; ++k)
            if (k != j) other[m++] = c[k];
        const A *o0 = other[0], *o1 = other[1], *o2 = other[2], *o3 = other[3];
        const A *mx_j = mx[j], *my_j = my[j], *cv_j = cv[j], *dn_j = dn[j];
#pragma omp simd
        for (size_t i = 0; i < n; ++i) {
            const A others = lum_p[i] * o0[i] * o1[i] * o2[i] * o3[i];  // every factor but cs_j
            const A dcs = A(-per_pixel) * others;               // dL/dcs_j
            const A dcs_dsxy = 2 / dn_j[i];                    // dcs/d sigma_xy
            const A dcs_dsx = -cv_j[i] / (dn_j[i] * dn_j[i]);  // dcs/d sigma_x^2
            // sigma_x^2 = m11 - m1^2, sigma_xy = m12 - m1 m2
            d1_p[i] = dcs * (dcs_dsxy * -my_j[i] + dcs_dsx * -2 * mx_j[i]);
            d11_p[i] = dcs * dcs_dsx;
            d12_p[i] = dcs * dcs_dsxy;
        }
        if (j == 4) {
#pragma omp simd
            for (size_t i = 0; i < n; ++i) {
                const A dl = A(-per_pixel) * c[0][i] * c[1][i] * c[2][i] * c[3][i] * c[4][i];
                const A dl_dm1 = (2 * my[4][i] * lum_den_p[i] - lum_num_p[i] * 2 * mx[4][i]) /
                                 (lum_den_p[i] * lum_den_p[i]);
                d1_p[i] += dl * dl_dm1;
            }
        }
        blur(g[j], d1, b1, tmp, height, width);
        blur(g[j], d11, b11, tmp, height, width);
        blur(g[j], d12, b12, tmp, height, width);
        const A *b1_p = b1.data(), *b11_p = b11.data(), *b12_p = b12.data();
#pragma omp simd
        for (size_t i = 0; i < n; ++i)
            gx_p[i] += b1_p[i] + 2 * xs_p[i] * b11_p[i] + ys_p[i] * b12_p[i];
    }
#pragma omp simd
    for (size_t i = 0; i < n; ++i)
        gp[i] += T(double(gx_p[i]) * scale);
    return total;
}

// The float version, which training runs, in one clone per vector width; the
// double version serves the gradient tests.
SPECDEN_VECTOR_CLONES double ms_ssim_plane_vectorised(const float* xp, const float* yp, int height, int width,
                                                      double per_pixel, float* gp, double scale)
{
    return ms_ssim_plane<float>(xp, yp, height, width, per_pixel, gp, scale);
}

double ms_ssim_plane_vectorised(const double* xp, const double* yp, int height, int width, double per_pixel,
                                double* gp, double scale)
{
    return ms_ssim_plane<double>(xp, yp, height, width, per_pixel, gp, scale);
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
        total += ms_ssim_plane_vectorised(x + p * n, y + p * n, height, width, per_pixel, grad ? grad + p * n : nullptr,
                                  scale);
    return 1.0 - total * per_pixel;
}

namespace {

/// L1 on Y and on U, V after the YUV matrix; adds the gradient times `scale`.
template <class T>
double luma_chroma_l1(const LossOptions& o, const T* x, const T* y, int batch, int height, int width, T* grad,
                      double scale)
{
    const size_t plane = size_t(height) * width;
    const auto& m = o.yuv_from_rgb;
    double luma = 0, chroma = 0;
    const double weights[3] = {scale * o.luma_weight / double(batch * plane),
                               scale * 0.5 * o.chroma_weight / double(batch * plane),
                               scale * 0.5 * o.chroma_weight / double(batch * plane)};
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
    return scale * (o.luma_weight * luma + o.chroma_weight * chroma) / double(batch * plane);
}

/// One row of the YUV matrix applied to the difference x - y of one planar RGB image:
/// the Y, U or V plane of the error, which the blur-based terms filter.
template <class T>
void yuv_row_of_difference(const double* row, const T* x0, const T* y0, size_t plane, std::vector<T>& out)
{
    out.resize(plane);
    for (size_t i = 0; i < plane; ++i)
        out[i] = T(row[0] * (double(x0[i]) - y0[i]) + row[1] * (double(x0[plane + i]) - y0[plane + i]) +
                   row[2] * (double(x0[2 * plane + i]) - y0[2 * plane + i]));
}

/// detail_weight * mean |HP(Y(x)) - HP(Y(y))| with HP = I - G (sigma 2, zero padding);
/// adds its gradient. HP is linear, so it acts on the difference; G is its own adjoint,
/// so the gradient is HP applied to the signs.
template <class T>
double detail_l1(const LossOptions& o, const T* x, const T* y, int batch, int height, int width, T* grad)
{
    const size_t plane = size_t(height) * width;
    const auto& m = o.yuv_from_rgb;
    static const std::vector<T> g = gaussian<T>(2.0);
    static thread_local std::vector<T> diff, blurred, tmp, sign;
    sign.resize(plane);
    const double k = o.detail_weight / double(batch * plane);
    double sum = 0;
    for (int b = 0; b < batch; ++b) {
        const T *x0 = x + size_t(b) * 3 * plane, *y0 = y + size_t(b) * 3 * plane;
        yuv_row_of_difference(m.data(), x0, y0, plane, diff);
        blur(g, diff, blurred, tmp, height, width);
        for (size_t i = 0; i < plane; ++i) {
            const double hp = double(diff[i]) - blurred[i];
            sum += std::fabs(hp);
            sign[i] = T((hp > 0) - (hp < 0));
        }
        if (!grad) continue;
        blur(g, sign, blurred, tmp, height, width);
        T* g0 = grad + size_t(b) * 3 * plane;
        for (size_t i = 0; i < plane; ++i) {
            const double d = k * (double(sign[i]) - blurred[i]);
            for (int c = 0; c < 3; ++c) g0[c * plane + i] += T(d * m[c]);
        }
    }
    return k * sum;
}

/// colour_shift_weight * mean over U, V of (G(U(x) - U(y)))^2 with G the sigma-4 Gaussian
/// (zero padding); adds its gradient 2 k G(G(dU)) back through the matrix rows of U, V.
template <class T>
double colour_shift_l2(const LossOptions& o, const T* x, const T* y, int batch, int height, int width, T* grad)
{
    const size_t plane = size_t(height) * width;
    const auto& m = o.yuv_from_rgb;
    static const std::vector<T> g = gaussian<T>(4.0);
    static thread_local std::vector<T> diff, blurred, tmp, back;
    const double k = o.colour_shift_weight / double(2 * batch * plane);
    double sum = 0;
    for (int b = 0; b < batch; ++b) {
        const T *x0 = x + size_t(b) * 3 * plane, *y0 = y + size_t(b) * 3 * plane;
        T* g0 = grad ? grad + size_t(b) * 3 * plane : nullptr;
        for (int r = 1; r < 3; ++r) {
            const double* row = m.data() + 3 * r;
            yuv_row_of_difference(row, x0, y0, plane, diff);
            blur(g, diff, blurred, tmp, height, width);
            for (size_t i = 0; i < plane; ++i) sum += double(blurred[i]) * blurred[i];
            if (!g0) continue;
            blur(g, blurred, back, tmp, height, width);
            for (size_t i = 0; i < plane; ++i) {
                const double d = 2 * k * back[i];
                for (int c = 0; c < 3; ++c) g0[c * plane + i] += T(d * row[c]);
            }
        }
    }
    return k * sum;
}

/// rel-l2 (see LossKind): on radiance decoded from the network space; the gradient
/// goes back through the decoding as 1 / slope of the encoding.
template <class T>
double relative_l2(const LossOptions& o, const T* x, const T* y, size_t count, T* grad)
{
    constexpr double eps = 0.01;
    const TransferFunction tf(o.transfer);
    // Decoded in bulk: the scalar inverse() runs a whole vector block per value.
    static thread_local std::vector<float> out, target;
    out.assign(x, x + count);
    target.assign(y, y + count);
    tf.inverse_n(out.data(), int(count));
    tf.inverse_n(target.data(), int(count));
    double sum = 0;
    for (size_t i = 0; i < count; ++i) {
        const double d = double(out[i]) - double(target[i]), a = std::fabs(double(out[i])) + eps;
        const double w = 1.0 / (a * a);
        sum += d * d * w;
        if (grad) {
            const float slope = tf.slope(out[i]);
            // Outside the encoding's domain the decoding is clamped: no gradient there.
            if (slope > 0 && std::fabs(double(x[i])) <= 1.0) grad[i] += T(2 * d * w / double(slope) / double(count));
        }
    }
    return sum / double(count);
}

/// The kind's own loss; adds its gradient to `grad` (already zeroed).
template <class T>
double loss_without_detail(const LossOptions& o, const T* x, const T* y, int batch, int height, int width,
                           T* grad)
{
    const size_t count = size_t(batch) * 3 * height * width;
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
    case LossKind::LumaChroma:
        return luma_chroma_l1(o, x, y, batch, height, width, grad, 1.0);
    case LossKind::RelL2:
        return relative_l2(o, x, y, count, grad);
    case LossKind::MixLumaChroma: {
        double loss = luma_chroma_l1(o, x, y, batch, height, width, grad, 1 - o.alpha);
        // Planes [channel][batch], so that each channel's planes are contiguous.
        const size_t plane = size_t(height) * width;
        const auto& m = o.yuv_from_rgb;
        // Reused across steps, as the MS-SSIM workspace is: fresh buffers would
        // page-fault every step.
        static thread_local std::vector<T> xs, ys, gs;
        xs.resize(count);
        ys.resize(count);
        gs.assign(count, T(0));
        for (int b = 0; b < batch; ++b)
            for (int r = 0; r < 3; ++r) {
                const double offset = r == 0 ? 0.0 : 0.5;
                T* xo = xs.data() + (size_t(r) * batch + b) * plane;
                T* yo = ys.data() + (size_t(r) * batch + b) * plane;
                const T *x0 = x + size_t(b) * 3 * plane, *y0 = y + size_t(b) * 3 * plane;
                for (size_t i = 0; i < plane; ++i) {
                    xo[i] = T(m[r * 3] * x0[i] + m[r * 3 + 1] * x0[plane + i] + m[r * 3 + 2] * x0[2 * plane + i] + offset);
                    yo[i] = T(m[r * 3] * y0[i] + m[r * 3 + 1] * y0[plane + i] + m[r * 3 + 2] * y0[2 * plane + i] + offset);
                }
            }
        for (int r = 0; r < 3; ++r) {
            // ms_ssim_loss averages over its planes; the weights make Y count
            // luma_weight and U, V half of chroma_weight each, as in luma-chroma.
            const double w = o.alpha * (r == 0 ? o.luma_weight : 0.5 * o.chroma_weight);
            const size_t at = size_t(r) * batch * plane;
            loss += w * ms_ssim_loss(xs.data() + at, ys.data() + at, batch, height, width,
                                     grad ? gs.data() + at : nullptr, w);
        }
        if (grad)  // back through the matrix: dL/dRGB = M^T dL/dYUV
            for (int b = 0; b < batch; ++b)
                for (int c = 0; c < 3; ++c) {
                    T* g = grad + (size_t(b) * 3 + c) * plane;
                    for (int r = 0; r < 3; ++r) {
                        const T* gr = gs.data() + (size_t(r) * batch + b) * plane;
                        const T k = T(m[r * 3 + c]);
                        for (size_t i = 0; i < plane; ++i) g[i] += k * gr[i];
                    }
                }
        return loss;
    }
    }
    return 0;
}

}  // namespace

template <class T>
double loss_and_gradient(const LossOptions& o, const T* x, const T* y, int batch, int height, int width,
                         T* grad)
{
    const size_t count = size_t(batch) * 3 * height * width;
    if (grad)
        std::fill(grad, grad + count, T(0));
    double loss = loss_without_detail(o, x, y, batch, height, width, grad);
    if (o.detail_weight > 0)
        loss += detail_l1(o, x, y, batch, height, width, grad);
    if (o.colour_shift_weight > 0)
        loss += colour_shift_l2(o, x, y, batch, height, width, grad);
    return loss;
}

double temporal_loss_and_gradient(const float* x, const float* history, const float* trust,
                                  const float* target_change, const std::vector<bool>& active, int height,
                                  int width, double weight, float* grad)
{
    const size_t plane = size_t(height) * width;
    const int batch = int(active.size());
    const double count = double(batch) * 3 * double(plane);
    double sum = 0;
    for (int n = 0; n < batch; ++n) {
        if (!active[size_t(n)]) continue;
        const float* t = trust + size_t(n) * plane;
        for (int c = 0; c < 3; ++c) {
            const size_t o = (size_t(n) * 3 + c) * plane;
            for (size_t p = 0; p < plane; ++p) {
                const double d = double(x[o + p]) - history[o + p] - target_change[o + p];
                sum += t[p] * d * d;
                if (grad) grad[o + p] += float(weight * 2.0 * t[p] * d / count);
            }
        }
    }
    return weight * sum / count;
}

template double ms_ssim_loss<float>(const float*, const float*, int, int, int, float*, double);
template double ms_ssim_loss<double>(const double*, const double*, int, int, int, double*, double);
template double loss_and_gradient<float>(const LossOptions&, const float*, const float*, int, int, int, float*);
template double loss_and_gradient<double>(const LossOptions&, const double*, const double*, int, int, int, double*);

}  // namespace specden::core::train
