// SPDX-License-Identifier: Apache-2.0
#include "naive.h"

#include <algorithm>
#include <cmath>

namespace specden::reference {

Chw conv3x3(const Chw& src, const std::vector<float>& weights_oihw, const std::vector<float>& bias,
            int out_channels, core::Activation act, float slope)
{
    Chw dst(out_channels, src.h, src.w);
    for (int o = 0; o < out_channels; ++o)
        for (int y = 0; y < src.h; ++y)
            for (int x = 0; x < src.w; ++x) {
                double sum = bias[o];
                for (int i = 0; i < src.c; ++i)
                    for (int ky = 0; ky < 3; ++ky)
                        for (int kx = 0; kx < 3; ++kx) {
                            int sy = y + ky - 1, sx = x + kx - 1;
                            if (sy < 0 || sx < 0 || sy >= src.h || sx >= src.w)
                                continue;
                            sum += double(weights_oihw[((size_t(o) * src.c + i) * 3 + ky) * 3 + kx]) *
                                   src.at(i, sy, sx);
                        }
                float v = float(sum);
                if (act == core::Activation::ReLU) v = std::max(v, 0.f);
                if (act == core::Activation::LeakyReLU && v < 0) v *= slope;
                dst.at(o, y, x) = v;
            }
    return dst;
}

Chw maxpool2x2(const Chw& src)
{
    Chw dst(src.c, src.h / 2, src.w / 2);
    for (int c = 0; c < src.c; ++c)
        for (int y = 0; y < dst.h; ++y)
            for (int x = 0; x < dst.w; ++x)
                dst.at(c, y, x) = std::max({src.at(c, 2 * y, 2 * x), src.at(c, 2 * y, 2 * x + 1),
                                            src.at(c, 2 * y + 1, 2 * x),
                                            src.at(c, 2 * y + 1, 2 * x + 1)});
    return dst;
}

Chw upsample2x(const Chw& src)
{
    Chw dst(src.c, src.h * 2, src.w * 2);
    for (int c = 0; c < dst.c; ++c)
        for (int y = 0; y < dst.h; ++y)
            for (int x = 0; x < dst.w; ++x)
                dst.at(c, y, x) = src.at(c, y / 2, x / 2);
    return dst;
}

Chw concat(const Chw& a, const Chw& b)
{
    Chw dst(a.c + b.c, a.h, a.w);
    std::copy(a.v.begin(), a.v.end(), dst.v.begin());
    std::copy(b.v.begin(), b.v.end(), dst.v.begin() + long(a.v.size()));
    return dst;
}

int NaiveUNet::add_conv(const std::string& name, int src, int channels, core::Activation act,
                        float slope)
{
    const Chw& s = tensors.at(src);
    const auto& w = weights.require(name + ".weight", {channels, s.c, 3, 3});
    const auto& b = weights.require(name + ".bias", {channels});
    tensors.push_back(conv3x3(s, w.values, b.values, channels, act, slope));
    return int(tensors.size()) - 1;
}

int NaiveUNet::add_pool(const std::string&, int src)
{
    tensors.push_back(maxpool2x2(tensors.at(src)));
    return int(tensors.size()) - 1;
}

int NaiveUNet::add_upsample(const std::string&, int src)
{
    tensors.push_back(upsample2x(tensors.at(src)));
    return int(tensors.size()) - 1;
}

int NaiveUNet::add_concat(int a, int b)
{
    tensors.push_back(concat(tensors.at(a), tensors.at(b)));
    return int(tensors.size()) - 1;
}

Chw unet_forward(const core::UNetDesc& desc, const core::Weights& weights, const Chw& input)
{
    NaiveUNet net{weights, {input}};
    int out = core::build_unet(net, desc, 0);
    return net.tensors[out];
}

double normalised_mse(const std::vector<float>& got, const std::vector<float>& want)
{
    double err = 0, sig = 0;
    for (size_t i = 0; i < want.size(); ++i) {
        err += double(got[i] - want[i]) * (got[i] - want[i]);
        sig += double(want[i]) * want[i];
    }
    return sig > 0 ? err / sig : err;
}

double max_abs_diff(const std::vector<float>& got, const std::vector<float>& want)
{
    double m = 0;
    for (size_t i = 0; i < want.size(); ++i)
        m = std::max(m, double(std::fabs(got[i] - want[i])));
    return m;
}

}  // namespace specden::reference
