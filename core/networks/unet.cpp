// SPDX-License-Identifier: Apache-2.0
#include "core/networks/unet.h"

#include "core/util/error.h"
#include "core/util/json_fields.h"
#include "core/networks/kernel_reconstruction.h"

#include <algorithm>
#include <utility>

namespace specden::core {

UNetDesc UNetDesc::srd()
{
    UNetDesc d;
    d.name = "srd";
    d.enc_channels = {32, 43, 57, 76, 101};
    d.dec_channels = {76, 57, 43, 32, 32};
    d.activation = Activation::LeakyReLU;
    d.slope = 0.1f;
    return d;
}

UNetDesc UNetDesc::balanced()
{
    UNetDesc d;
    d.name = "balanced";
    d.enc_channels = {32, 48, 64, 80, 96};
    d.dec_channels = {112, 96, 64, 64, 32};
    d.activation = Activation::ReLU;
    return d;
}

UNetDesc UNetDesc::fast()
{
    // srd's five levels (so the same receptive field) at a quarter of its FLOPs per
    // pixel. Full resolution dominates the cost, so those layers get 16 channels,
    // one oneDNN block; the coarse levels keep more.
    UNetDesc d;
    d.name = "fast";
    d.enc_channels = {16, 16, 32, 32, 48};
    d.dec_channels = {32, 32, 16, 16, 16};
    d.activation = Activation::LeakyReLU;
    d.slope = 0.1f;
    return d;
}

UNetDesc UNetDesc::balanced_kernel()
{
    UNetDesc d = balanced();
    d.name = "balanced-kernel";
    d.kernel_size = 5;
    d.kernel_scales = 3;
    d.out_channels = d.kernel_head_channels();
    return d;
}

UNetDesc UNetDesc::balanced_kernel_yxy()
{
    UNetDesc d = balanced();
    d.name = "balanced-kernel-yxy";
    d.kernel_size = 5;
    d.kernel_scales = 2;
    d.kernel_chroma_size = 3;
    d.kernel_chroma_scales = 5;
    d.out_channels = d.kernel_head_channels();
    return d;
}

namespace {
// The built-in networks, in one list that names() and by_name() both read.
const std::vector<std::pair<std::string, UNetDesc (*)()>>& builtins()
{
    static const std::vector<std::pair<std::string, UNetDesc (*)()>> all{
        {"srd", &UNetDesc::srd},
        {"balanced", &UNetDesc::balanced},
        {"fast", &UNetDesc::fast},
        {"balanced-kernel", &UNetDesc::balanced_kernel},
        {"balanced-kernel-yxy", &UNetDesc::balanced_kernel_yxy}};
    return all;
}
}  // namespace

const std::vector<std::string>& UNetDesc::names()
{
    static const std::vector<std::string> all = [] {
        std::vector<std::string> n;
        for (const auto& b : builtins()) n.push_back(b.first);
        return n;
    }();
    return all;
}

UNetDesc UNetDesc::by_name(const std::string& name)
{
    for (const auto& [n, make] : builtins())
        if (n == name) return make();
    std::string expected;
    for (const std::string& n : names()) expected += (expected.empty() ? "" : ", ") + n;
    SPECDEN_ERROR("unknown network \"", name, "\" (expected one of ", expected, ")");
}

void UNetDesc::validate() const
{
    if (levels() < 2 || levels() > 7)
        SPECDEN_ERROR("network \"", name, "\": ", levels(), " levels, expected 2 to 7");
    if (dec_channels.size() != enc_channels.size())
        SPECDEN_ERROR("network \"", name, "\": ", dec_channels.size(), " decoder channel counts for ",
                      levels(), " levels, expected ", levels());
    for (int c : enc_channels)
        if (c < 1 || c > 4096) SPECDEN_ERROR("network \"", name, "\": encoder channel count ", c);
    for (int c : dec_channels)
        if (c < 1 || c > 4096) SPECDEN_ERROR("network \"", name, "\": decoder channel count ", c);
    if (out_channels < 1 || out_channels > 256)
        SPECDEN_ERROR("network \"", name, "\": output channel count ", out_channels);
    if (kernel_size < 0 || (kernel_size > 0 && (kernel_size % 2 == 0 || kernel_size > 15)))
        SPECDEN_ERROR("network \"", name, "\": kernel size ", kernel_size, ", expected 0 or an odd size up to 15");
    if (history_kernel_size < 0 || (history_kernel_size > 0 && (history_kernel_size % 2 == 0 || history_kernel_size > 7)))
        SPECDEN_ERROR("network \"", name, "\": history kernel size ", history_kernel_size,
                      ", expected 0 or an odd size up to 7");
    if (history_blend() && kernel_predicting())
        SPECDEN_ERROR("network \"", name, "\": a kernel-predicting head cannot also blend the history");
    if (history_blend() && out_channels != blend(1, 1).head_channels())
        SPECDEN_ERROR("network \"", name, "\": a history-blending head with a ", history_kernel_size, "x",
                      history_kernel_size, " kernel needs ", blend(1, 1).head_channels(), " output channels, not ",
                      out_channels);
    if (kernel_predicting()) {
        // Tiles start at multiples of the U-Net's alignment; the coarsest scale's
        // box grid must be the image's.
        if (kernel_scales < 1 || (1 << (kernel_scales - 1)) > alignment_px())
            SPECDEN_ERROR("network \"", name, "\": ", kernel_scales, " kernel scales, expected 1 to ",
                          levels());
        if (kernel_chroma_scales < 0 || (1 << std::max(kernel_chroma_scales - 1, 0)) > alignment_px())
            SPECDEN_ERROR("network \"", name, "\": ", kernel_chroma_scales, " chroma kernel scales, expected 0 to ",
                          levels());
        const bool odd = kernel_chroma_size % 2 == 1;
        if (kernel_chroma_scales > 0 && (kernel_chroma_size < 1 || !odd || kernel_chroma_size > 15))
            SPECDEN_ERROR("network \"", name, "\": chroma kernel size ", kernel_chroma_size,
                          ", expected an odd size up to 15");
        if (out_channels != kernel_head_channels())
            SPECDEN_ERROR("network \"", name, "\": a kernel-predicting head of ", kernel_scales, " scales of ",
                          kernel_size, "x", kernel_size, " needs ", kernel_head_channels(),
                          " output channels, not ", out_channels);
    }
}

std::string UNetDesc::to_json() const
{
    const char* act = activation == Activation::ReLU        ? "relu"
                      : activation == Activation::LeakyReLU ? "leaky_relu"
                                                            : "none";
    Json j{{"name", name},
           {"enc_channels", enc_channels},
           {"dec_channels", dec_channels},
           {"activation", act},
           {"slope", slope},
           {"linear_output", linear_output},
           {"out_channels", out_channels}};
    // Only kernel-predicting networks carry the keys, so that every description
    // written before them reads back as the same text.
    if (history_blend()) j["history_kernel"] = history_kernel_size;
    if (kernel_predicting()) {
        j["kernel_size"] = kernel_size;
        j["kernel_scales"] = kernel_scales;
        j["kernel_reconstruction"] = kernel::reconstruction_version;
        if (kernel_chroma_scales > 0) {
            j["kernel_chroma_size"] = kernel_chroma_size;
            j["kernel_chroma_scales"] = kernel_chroma_scales;
        }
    }
    return dump_json(j);
}

UNetDesc UNetDesc::from_json(const std::string& text, const std::string& what)
{
    const Json j = parse_json(text, what);
    json_object(j, what);
    auto field = [&](const char* key) -> const Json& {
        const Json* v = json_find(j, key);
        if (!v) SPECDEN_ERROR(what, ": no \"", key, "\"");
        return *v;
    };
    auto ints = [&](const char* key) {
        std::vector<int> out;
        for (const Json& v : json_array(field(key), what + " " + key)) {
            const uint64_t c = json_index(v, what + " " + key);
            if (c > 4096) SPECDEN_ERROR(what, ": ", key, " has a channel count of ", c);
            out.push_back(int(c));
        }
        return out;
    };
    UNetDesc d;
    d.name = json_string(field("name"), what + " name");
    d.enc_channels = ints("enc_channels");
    d.dec_channels = ints("dec_channels");
    const std::string& act = json_string(field("activation"), what + " activation");
    if (act == "relu") d.activation = Activation::ReLU;
    else if (act == "leaky_relu") d.activation = Activation::LeakyReLU;
    else if (act == "none") d.activation = Activation::None;
    else SPECDEN_ERROR(what, ": unknown activation \"", act, "\"");
    d.slope = float(json_number(field("slope"), what + " slope"));
    d.linear_output = json_bool(field("linear_output"), what + " linear_output");
    const uint64_t out_channels = json_index(field("out_channels"), what + " out_channels");
    if (out_channels > 256) SPECDEN_ERROR(what, ": output channel count ", out_channels);
    d.out_channels = int(out_channels);
    if (const Json* k = json_find(j, "kernel_size")) {
        const uint64_t size = json_index(*k, what + " kernel_size");
        const Json* scales = json_find(j, "kernel_scales");
        const uint64_t n = scales ? json_index(*scales, what + " kernel_scales") : 1;
        if (size > 15 || n > 7) SPECDEN_ERROR(what, ": kernel size ", size, " at ", n, " scales");
        d.kernel_size = int(size);
        d.kernel_scales = int(n);
        if (const Json* ck = json_find(j, "kernel_chroma_size")) {
            const Json* cs = json_find(j, "kernel_chroma_scales");
            if (!cs) SPECDEN_ERROR(what, ": kernel_chroma_size without kernel_chroma_scales");
            const uint64_t csize = json_index(*ck, what + " kernel_chroma_size");
            const uint64_t cn = json_index(*cs, what + " kernel_chroma_scales");
            if (csize > 15 || cn > 7) SPECDEN_ERROR(what, ": chroma kernel size ", csize, " at ", cn, " scales");
            d.kernel_chroma_size = int(csize);
            d.kernel_chroma_scales = int(cn);
        }
        // A head means what its reconstruction did in training: one trained for
        // another would run without error and come out wrong.
        const Json* version = json_find(j, "kernel_reconstruction");
        const uint64_t v = version ? json_index(*version, what + " kernel_reconstruction") : 1;
        if (v != uint64_t(kernel::reconstruction_version))
            SPECDEN_ERROR(what, ": a kernel-predicting network trained for reconstruction ", v,
                          " (1: kernels averaging network-space colour, nearest upsampling); this build runs ",
                          kernel::reconstruction_version, " (linear radiance, bilinear upsampling): retrain it");
    }
    if (const Json* k = json_find(j, "history_kernel")) {
        const uint64_t size = json_index(*k, what + " history_kernel");
        if (size > 7) SPECDEN_ERROR(what, ": history kernel size ", size);
        d.history_kernel_size = int(size);
    }
    d.validate();
    return d;
}

namespace {
// Tracks logical channel counts through build_unet to list its convs.
struct ShapeRecorder {
    std::vector<UNetDesc::ConvLayer> layers;
    int add_conv(const std::string& name, int src, int channels, Activation, float)
    {
        layers.push_back({name, src, channels});
        return channels;
    }
    int add_pool(const std::string&, int src) { return src; }
    int add_upsample(const std::string&, int src) { return src; }
    int add_concat(int a, int b) { return a + b; }
};
}  // namespace

std::vector<UNetDesc::ConvLayer> UNetDesc::conv_layers(int in_channels) const
{
    validate();
    ShapeRecorder r;
    build_unet(r, *this, in_channels);
    return r.layers;
}

}  // namespace specden::core
