// SPDX-License-Identifier: Apache-2.0
#include "ocio/spectral_observer.h"

#include "core/util/error.h"

#include <algorithm>
#include <cmath>

namespace specden::ocio {

namespace {

// CIE 1931 2-degree colour-matching functions, 360-830 nm every 5 nm (CIE 018:2019;
// the same values as Debian's colord-data, /usr/share/colord/cmf/CIE1931-2deg-XYZ.cmf).
constexpr double table_start_nm = 360, table_step_nm = 5;
constexpr int table_size = 95;
constexpr double cmf[table_size][3] = {
    {0.0001299, 3.917e-06, 0.0006061},  // 360 nm
    {0.0002321, 6.965e-06, 0.001086},  // 365 nm
    {0.0004149, 1.239e-05, 0.001946},  // 370 nm
    {0.0007416, 2.202e-05, 0.003486},  // 375 nm
    {0.001368, 3.9e-05, 0.006450001},  // 380 nm
    {0.002236, 6.4e-05, 0.01054999},  // 385 nm
    {0.004243, 0.00012, 0.02005001},  // 390 nm
    {0.00765, 0.000217, 0.03621},  // 395 nm
    {0.01431, 0.000396, 0.06785001},  // 400 nm
    {0.02319, 0.00064, 0.1102},  // 405 nm
    {0.04351, 0.00121, 0.2074},  // 410 nm
    {0.07763, 0.00218, 0.3713},  // 415 nm
    {0.13438, 0.004, 0.6456},  // 420 nm
    {0.21477, 0.0073, 1.0390501},  // 425 nm
    {0.2839, 0.0116, 1.3856},  // 430 nm
    {0.3285, 0.01684, 1.62296},  // 435 nm
    {0.34828, 0.023, 1.74706},  // 440 nm
    {0.34806, 0.0298, 1.7826},  // 445 nm
    {0.3362, 0.038, 1.77211},  // 450 nm
    {0.3187, 0.048, 1.7441},  // 455 nm
    {0.2908, 0.06, 1.6692},  // 460 nm
    {0.2511, 0.0739, 1.5281},  // 465 nm
    {0.19536, 0.09098, 1.28764},  // 470 nm
    {0.1421, 0.1126, 1.0419},  // 475 nm
    {0.09564, 0.13902, 0.8129501},  // 480 nm
    {0.05795001, 0.1693, 0.6162},  // 485 nm
    {0.03201, 0.20802, 0.46518},  // 490 nm
    {0.0147, 0.2586, 0.3533},  // 495 nm
    {0.0049, 0.323, 0.272},  // 500 nm
    {0.0024, 0.4073, 0.2123},  // 505 nm
    {0.0093, 0.503, 0.1582},  // 510 nm
    {0.0291, 0.6082, 0.1117},  // 515 nm
    {0.06327, 0.71, 0.07824999},  // 520 nm
    {0.1096, 0.7932, 0.05725001},  // 525 nm
    {0.1655, 0.862, 0.04216},  // 530 nm
    {0.2257499, 0.9148501, 0.02984},  // 535 nm
    {0.2904, 0.954, 0.0203},  // 540 nm
    {0.3597, 0.9803, 0.0134},  // 545 nm
    {0.4334499, 0.9949501, 0.008749999},  // 550 nm
    {0.5120501, 1.0, 0.005749999},  // 555 nm
    {0.5945, 0.995, 0.0039},  // 560 nm
    {0.6784, 0.9786, 0.002749999},  // 565 nm
    {0.7621, 0.952, 0.0021},  // 570 nm
    {0.8425, 0.9154, 0.0018},  // 575 nm
    {0.9163, 0.87, 0.001650001},  // 580 nm
    {0.9786, 0.8163, 0.0014},  // 585 nm
    {1.0263, 0.757, 0.0011},  // 590 nm
    {1.0567, 0.6949, 0.001},  // 595 nm
    {1.0622, 0.631, 0.0008},  // 600 nm
    {1.0456, 0.5668, 0.0006},  // 605 nm
    {1.0026, 0.503, 0.00034},  // 610 nm
    {0.9384, 0.4412, 0.00024},  // 615 nm
    {0.8544499, 0.381, 0.00019},  // 620 nm
    {0.7514, 0.321, 0.0001},  // 625 nm
    {0.6424, 0.265, 4.999999e-05},  // 630 nm
    {0.5419, 0.217, 3e-05},  // 635 nm
    {0.4479, 0.175, 2e-05},  // 640 nm
    {0.3608, 0.1382, 1e-05},  // 645 nm
    {0.2835, 0.107, 0.0},  // 650 nm
    {0.2187, 0.0816, 0.0},  // 655 nm
    {0.1649, 0.061, 0.0},  // 660 nm
    {0.1212, 0.04458, 0.0},  // 665 nm
    {0.0874, 0.032, 0.0},  // 670 nm
    {0.0636, 0.0232, 0.0},  // 675 nm
    {0.04677, 0.017, 0.0},  // 680 nm
    {0.0329, 0.01192, 0.0},  // 685 nm
    {0.0227, 0.00821, 0.0},  // 690 nm
    {0.01584, 0.005723, 0.0},  // 695 nm
    {0.01135916, 0.004102, 0.0},  // 700 nm
    {0.008110916, 0.002929, 0.0},  // 705 nm
    {0.005790346, 0.002091, 0.0},  // 710 nm
    {0.004109457, 0.001484, 0.0},  // 715 nm
    {0.002899327, 0.001047, 0.0},  // 720 nm
    {0.00204919, 0.00074, 0.0},  // 725 nm
    {0.001439971, 0.00052, 0.0},  // 730 nm
    {0.0009999493, 0.0003611, 0.0},  // 735 nm
    {0.0006900786, 0.0002492, 0.0},  // 740 nm
    {0.0004760213, 0.0001719, 0.0},  // 745 nm
    {0.0003323011, 0.00012, 0.0},  // 750 nm
    {0.0002348261, 8.48e-05, 0.0},  // 755 nm
    {0.0001661505, 6e-05, 0.0},  // 760 nm
    {0.000117413, 4.24e-05, 0.0},  // 765 nm
    {8.307527e-05, 3e-05, 0.0},  // 770 nm
    {5.870652e-05, 2.12e-05, 0.0},  // 775 nm
    {4.150994e-05, 1.499e-05, 0.0},  // 780 nm
    {2.935326e-05, 1.06e-05, 0.0},  // 785 nm
    {2.067383e-05, 7.4657e-06, 0.0},  // 790 nm
    {1.455977e-05, 5.2578e-06, 0.0},  // 795 nm
    {1.025398e-05, 3.7029e-06, 0.0},  // 800 nm
    {7.221456e-06, 2.6078e-06, 0.0},  // 805 nm
    {5.085868e-06, 1.8366e-06, 0.0},  // 810 nm
    {3.581652e-06, 1.2934e-06, 0.0},  // 815 nm
    {2.522525e-06, 9.1093e-07, 0.0},  // 820 nm
    {1.776509e-06, 6.4153e-07, 0.0},  // 825 nm
    {1.251141e-06, 4.5181e-07, 0.0},  // 830 nm
};

bool invert3(const std::array<double, 9>& m, std::array<double, 9>& inv)
{
    const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                       m[2] * (m[3] * m[7] - m[4] * m[6]);
    if (!(std::fabs(det) > 1e-12)) return false;
    inv = {(m[4] * m[8] - m[5] * m[7]) / det, (m[2] * m[7] - m[1] * m[8]) / det, (m[1] * m[5] - m[2] * m[4]) / det,
           (m[5] * m[6] - m[3] * m[8]) / det, (m[0] * m[8] - m[2] * m[6]) / det, (m[2] * m[3] - m[0] * m[5]) / det,
           (m[3] * m[7] - m[4] * m[6]) / det, (m[1] * m[6] - m[0] * m[7]) / det, (m[0] * m[4] - m[1] * m[3]) / det};
    return true;
}

}  // namespace

std::array<double, 3> cie1931_at(double nm)
{
    const double u = (nm - table_start_nm) / table_step_nm;
    if (!(u >= 0) || u > table_size - 1) return {0, 0, 0};
    const int i = std::min(int(u), table_size - 2);
    const double f = u - i;
    return {cmf[i][0] + f * (cmf[i + 1][0] - cmf[i][0]), cmf[i][1] + f * (cmf[i + 1][1] - cmf[i][1]),
            cmf[i][2] + f * (cmf[i + 1][2] - cmf[i][2])};
}

std::array<double, 3> cie1931_integral(double lo_nm, double hi_nm)
{
    std::array<double, 3> sum{0, 0, 0};
    if (!(hi_nm > lo_nm)) return sum;
    const double end = table_start_nm + table_step_nm * (table_size - 1);
    lo_nm = std::max(lo_nm, table_start_nm);
    hi_nm = std::min(hi_nm, end);
    // Trapezoids between the table's knots and the limits: exact for a piecewise-linear function.
    double a = lo_nm;
    while (a < hi_nm) {
        const double knot = table_start_nm + table_step_nm * (std::floor((a - table_start_nm) / table_step_nm) + 1);
        const double b = std::min(knot, hi_nm);
        const auto fa = cie1931_at(a), fb = cie1931_at(b);
        for (int c = 0; c < 3; ++c) sum[c] += 0.5 * (fa[c] + fb[c]) * (b - a);
        a = b;
    }
    return sum;
}

std::vector<double> band_edges(const std::vector<double>& centres_nm)
{
    const size_t n = centres_nm.size();
    if (n == 0) return {};
    std::vector<double> e(n + 1);
    if (n == 1) {
        // One band: a bucket over the observer's whole range.
        e[0] = table_start_nm;
        e[1] = table_start_nm + table_step_nm * (table_size - 1);
        return e;
    }
    for (size_t i = 1; i < n; ++i) e[i] = 0.5 * (centres_nm[i - 1] + centres_nm[i]);
    e[0] = centres_nm[0] - (e[1] - centres_nm[0]);
    e[n] = centres_nm[n - 1] + (centres_nm[n - 1] - e[n - 1]);
    return e;
}

Chromaticities rec709_chromaticities() { return {0.64f, 0.33f, 0.30f, 0.60f, 0.15f, 0.06f, 0.3127f, 0.3290f}; }

std::array<double, 9> xyz_from_rgb(const Chromaticities& c)
{
    // Columns of RGB-to-XYZ: each primary's XYZ (Y = 1), scaled so that RGB = 1 is the white.
    auto xyz = [](double x, double y) { return std::array<double, 3>{x / y, 1.0, (1 - x - y) / y}; };
    for (int i = 1; i < 8; i += 2)
        if (!(c[i] > 1e-6f)) SPECDEN_ERROR("chromaticities: a y of ", c[i], " is not a colour");
    const auto r = xyz(c[0], c[1]), g = xyz(c[2], c[3]), b = xyz(c[4], c[5]), w = xyz(c[6], c[7]);
    const std::array<double, 9> p = {r[0], g[0], b[0], r[1], g[1], b[1], r[2], g[2], b[2]};
    std::array<double, 9> pinv{};
    if (!invert3(p, pinv)) SPECDEN_ERROR("chromaticities: the primaries are not independent");
    double s[3];
    for (int i = 0; i < 3; ++i) s[i] = pinv[3 * i] * w[0] + pinv[3 * i + 1] * w[1] + pinv[3 * i + 2] * w[2];
    std::array<double, 9> rgb_to_xyz{};
    for (int row = 0; row < 3; ++row)
        for (int col = 0; col < 3; ++col) rgb_to_xyz[3 * row + col] = p[3 * row + col] * s[col];
    return rgb_to_xyz;
}

std::array<double, 9> rgb_from_xyz(const Chromaticities& c)
{
    std::array<double, 9> m{};
    if (!invert3(xyz_from_rgb(c), m)) SPECDEN_ERROR("chromaticities: the white is not a mix of the primaries");
    return m;
}

std::vector<double> band_rgb_weights(const std::vector<double>& centres_nm, const std::array<double, 9>& m)
{
    const size_t n = centres_nm.size();
    const std::vector<double> e = band_edges(centres_nm);
    std::vector<double> w(3 * n);
    for (size_t i = 0; i < n; ++i) {
        const auto xyz = cie1931_integral(e[i], e[i + 1]);
        for (int c = 0; c < 3; ++c) w[c * n + i] = m[3 * c] * xyz[0] + m[3 * c + 1] * xyz[1] + m[3 * c + 2] * xyz[2];
    }
    return w;
}

}  // namespace specden::ocio
