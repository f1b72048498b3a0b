// SPDX-License-Identifier: Apache-2.0
#include "core/image/band_integration.h"

#include "core/util/error.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

namespace specden::core {

namespace {

/// Solves the 3x3 system a x = b (a symmetric positive definite after damping); false if singular.
bool solve3(double a[9], const double b[3], double x[3])
{
    const double det = a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) +
                       a[2] * (a[3] * a[7] - a[4] * a[6]);
    if (!(std::fabs(det) > 1e-300)) return false;
    const double inv[9] = {(a[4] * a[8] - a[5] * a[7]), (a[2] * a[7] - a[1] * a[8]), (a[1] * a[5] - a[2] * a[4]),
                           (a[5] * a[6] - a[3] * a[8]), (a[0] * a[8] - a[2] * a[6]), (a[2] * a[3] - a[0] * a[5]),
                           (a[3] * a[7] - a[4] * a[6]), (a[1] * a[6] - a[0] * a[7]), (a[0] * a[4] - a[1] * a[3])};
    for (int i = 0; i < 3; ++i) x[i] = (inv[3 * i] * b[0] + inv[3 * i + 1] * b[1] + inv[3 * i + 2] * b[2]) / det;
    return true;
}

}  // namespace

BandMatchStats match_bands_to_rgb(const Planes& bands, const std::vector<double>& weights,
                                  const std::vector<double>& basis, const float* target,
                                  const double luminance[3], int threads, double max_tilt)
{
    const int n = bands.count;
    if (weights.size() != size_t(3) * n || basis.size() != size_t(3) * n)
        SPECDEN_ERROR("band match: ", n, " bands, ", weights.size(), " weights and ", basis.size(),
                      " basis values (3 per band each)");
    const long long pixels = (long long)bands.plane_size();
    BandMatchStats stats;
    stats.pixels = pixels;
    if (n == 0 || pixels == 0) return stats;
    if (threads <= 0) threads = omp_get_max_threads();
    long long matched = 0, unreachable = 0;
    double before = 0, after = 0;
#pragma omp parallel num_threads(threads) reduction(+ : matched, unreachable, before, after)
    {
        std::vector<double> b(n), g(n);
#pragma omp for schedule(static)
        for (long long p = 0; p < pixels; ++p) {
            double bsum = 0;
            for (int i = 0; i < n; ++i) {
                b[i] = std::max(0.f, bands.plane(i)[p]);
                bsum += b[i];
            }
            const double t[3] = {target[3 * p], target[3 * p + 1], target[3 * p + 2]};
            const double yt = luminance[0] * t[0] + luminance[1] * t[1] + luminance[2] * t[2];
            if (!(yt > 0)) continue;  // a black target: nothing to hold the bands to
            if (!(bsum > 0)) {
                ++unreachable;
                continue;
            }
            auto rgb_of = [&](const std::vector<double>& v, double out[3]) {
                for (int c = 0; c < 3; ++c) {
                    double s = 0;
                    for (int i = 0; i < n; ++i) s += weights[size_t(c) * n + i] * v[i];
                    out[c] = s;
                }
            };
            double f[3];
            rgb_of(b, f);
            const double yb = luminance[0] * f[0] + luminance[1] * f[1] + luminance[2] * f[2];
            before += std::fabs(yb - yt) / yt;
            // Levenberg-Marquardt on the three log-gain coefficients, in units of the target's
            // luminance. Start from the constant gain that matches luminance.
            double c[3] = {yb > 0 ? std::log(yt / yb) : 0.0, 0, 0};
            c[0] = std::clamp(c[0], -8.0, 8.0);
            double mu = 1e-3;
            auto evaluate = [&](const double cc[3], double r[3]) {
                for (int i = 0; i < n; ++i) {
                    const double e = basis[3 * i] * cc[0] + basis[3 * i + 1] * cc[1] + basis[3 * i + 2] * cc[2];
                    g[i] = b[i] * double(std::exp(float(std::clamp(e, -30.0, 30.0))));
                }
                double v[3];
                rgb_of(g, v);
                double err = 0;
                for (int k = 0; k < 3; ++k) {
                    r[k] = (v[k] - t[k]) / yt;
                    err += r[k] * r[k];
                }
                return err;
            };
            double r[3];
            double err = evaluate(c, r);
            for (int it = 0; it < 8 && err > 1e-8; ++it) {
                // J[k][j] = sum_i w[k i] g_i basis[i j] / yt, with g at the current c.
                double jac[9] = {0};
                for (int k = 0; k < 3; ++k)
                    for (int i = 0; i < n; ++i) {
                        const double wg = weights[size_t(k) * n + i] * g[i] / yt;
                        for (int j = 0; j < 3; ++j) jac[3 * k + j] += wg * basis[3 * i + j];
                    }
                double jtj[9], jtr[3];
                for (int a = 0; a < 3; ++a) {
                    jtr[a] = 0;
                    for (int k = 0; k < 3; ++k) jtr[a] -= jac[3 * k + a] * r[k];
                    for (int bb = 0; bb < 3; ++bb) {
                        double s = 0;
                        for (int k = 0; k < 3; ++k) s += jac[3 * k + a] * jac[3 * k + bb];
                        jtj[3 * a + bb] = s;
                    }
                }
                bool stepped = false;
                for (int tries = 0; tries < 3 && !stepped; ++tries) {
                    double m[9];
                    for (int k = 0; k < 9; ++k) m[k] = jtj[k];
                    for (int k = 0; k < 3; ++k) m[4 * k] += mu * (jtj[4 * k] + 1e-9);
                    double d[3];
                    if (!solve3(m, jtr, d)) {
                        mu *= 10;
                        continue;
                    }
                    double trial[3], rt[3];
                    trial[0] = std::clamp(c[0] + d[0], -8.0, 8.0);
                    for (int k = 1; k < 3; ++k) trial[k] = std::clamp(c[k] + d[k], -max_tilt, max_tilt);
                    const double e = evaluate(trial, rt);
                    if (e < err) {
                        for (int k = 0; k < 3; ++k) {
                            c[k] = trial[k];
                            r[k] = rt[k];
                        }
                        // A bound reached: the fit stops gaining; its last percent is not worth
                        // the iterations (luminance is met exactly below).
                        if (e > 0.99 * err) it = 8;
                        err = e;
                        mu = std::max(mu * 0.3, 1e-9);
                        stepped = true;
                    } else {
                        mu *= 10;
                    }
                }
                if (!stepped) break;
                evaluate(c, r);  // g back at the accepted coefficients for the next Jacobian
            }
            evaluate(c, r);
            double v[3];
            rgb_of(g, v);
            double ya = luminance[0] * v[0] + luminance[1] * v[1] + luminance[2] * v[2];
            // A bounded shape leaves some of the RGB unmet: luminance is then met by a constant
            // gain, within a factor 2 of the fit's (further, and the RGB asks for what the bands
            // do not hold: a firefly of the network's at a light's edge).
            if (ya > 0) {
                const double k = std::clamp(yt / ya, 0.5, 2.0);
                for (int i = 0; i < n; ++i) g[i] *= k;
                ya *= k;
            }
            after += std::fabs(ya - yt) / yt;
            for (int i = 0; i < n; ++i) bands.plane(i)[p] = float(g[i]);
            ++matched;
        }
    }
    stats.matched = matched;
    stats.unreachable = unreachable;
    stats.luminance_error_before = matched ? before / double(matched) : 0;
    stats.luminance_error_after = matched ? after / double(matched) : 0;
    return stats;
}

}  // namespace specden::core
