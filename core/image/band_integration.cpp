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
    // The weights of each basis function through the observer: wb[j][c][i] = w[c][i] basis[i][j].
    std::vector<double> wb(size_t(9) * n);
    for (int j = 0; j < 3; ++j)
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < n; ++i) wb[(size_t(j) * 3 + c) * n + i] = weights[size_t(c) * n + i] * basis[3 * i + j];
    long long matched = 0, unreachable = 0;
    double before = 0, after = 0;
#pragma omp parallel num_threads(threads) reduction(+ : matched, unreachable, before, after)
    {
        std::vector<double> b(n);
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
            // a[c][j]: the RGB c of the bands times basis function j. The gain
            // a0 (1 + r1 x + r2 z) is linear in (a0, a0 r1, a0 r2): one 3x3 solve.
            double a[9];
            for (int j = 0; j < 3; ++j)
                for (int c = 0; c < 3; ++c) {
                    const double* row = wb.data() + (size_t(j) * 3 + c) * n;
                    double v = 0;
                    for (int i = 0; i < n; ++i) v += row[i] * b[i];
                    a[3 * c + j] = v;
                }
            const double yb = luminance[0] * a[0] + luminance[1] * a[3] + luminance[2] * a[6];
            before += std::fabs(yb - yt) / yt;
            double r1 = 0, r2 = 0, x[3];
            double m[9];
            std::copy(a, a + 9, m);
            if (solve3(m, t, x) && x[0] > 0) {
                r1 = std::clamp(x[1] / x[0], -max_tilt, max_tilt);
                r2 = std::clamp(x[2] / x[0], -max_tilt, max_tilt);
            }
            // Positive: the gain's shape at least a tenth everywhere there is radiance.
            double low = 0;
            for (int i = 0; i < n; ++i)
                if (b[i] > 0) low = std::min(low, r1 * basis[3 * i + 1] + r2 * basis[3 * i + 2]);
            if (low < -0.9) {
                const double shrink = 0.9 / -low;
                r1 *= shrink;
                r2 *= shrink;
            }
            // The constant: least squares on the RGB, then luminance met within a factor 2 of
            // that (further, the RGB asks for what the bands do not hold: a firefly of the
            // network's at a light's edge).
            double v[3];
            for (int c = 0; c < 3; ++c) v[c] = a[3 * c] + r1 * a[3 * c + 1] + r2 * a[3 * c + 2];
            const double vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            const double yv = luminance[0] * v[0] + luminance[1] * v[1] + luminance[2] * v[2];
            double a0 = vv > 0 ? (v[0] * t[0] + v[1] * t[1] + v[2] * t[2]) / vv : 0;
            if (!(a0 > 0)) a0 = yv > 0 ? yt / yv : 1;
            if (yv > 0) a0 *= std::clamp(yt / (a0 * yv), 0.5, 2.0);
            after += std::fabs(a0 * yv - yt) / yt;
            for (int i = 0; i < n; ++i)
                bands.plane(i)[p] = float(b[i] * a0 * (1 + r1 * basis[3 * i + 1] + r2 * basis[3 * i + 2]));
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
