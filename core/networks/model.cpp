// SPDX-License-Identifier: Apache-2.0
#include "core/networks/model.h"

#include "core/util/error.h"

#include <cmath>
#include <random>
#include <set>

namespace specden::core {

Model Model::load(const std::string& path) { return from_weights(Weights::load(path)); }

Model Model::from_weights(Weights weights)
{
    const std::string& src = weights.source;
    if (weights.meta("format") != format_name)
        SPECDEN_ERROR(src, ": format \"", weights.meta("format"), "\", expected \"", format_name, "\"");
    const std::string& version = weights.meta("format_version");
    if (version != std::to_string(format_version))
        SPECDEN_ERROR(src, ": format_version \"", version, "\" is not supported (this build reads ",
                      format_version, ")");
    Model m;
    try {
        m.m_net = UNetDesc::from_json(weights.meta("network"), src + ": network");
        m.m_features = Features::parse(weights.meta("features"));
        m.m_transfer = parse_transfer(weights.meta("transfer"));
    } catch (const Error& e) {
        const std::string msg = e.what();
        if (msg.rfind(src, 0) == 0) throw;
        SPECDEN_ERROR(src, ": ", msg);
    }
    m.m_trained = weights.meta("trained") == "true";
    const auto demod_it = weights.metadata.find("albedo_demodulation");
    const std::string demod = demod_it == weights.metadata.end() ? "" : demod_it->second;
    if (demod != "" && demod != "true" && demod != "false")
        SPECDEN_ERROR(src, ": albedo_demodulation \"", demod, "\", expected \"true\" or \"false\"");
    m.m_demodulates = demod == "true";
    if (m.m_net.history_blend() && !m.m_features.history)
        SPECDEN_ERROR(src, ": its head blends the history, but its features (", m.m_features.to_string(),
                      ") take none");

    std::set<std::string> expected;
    for (const auto& layer : m.m_net.conv_layers(m.m_features.channels())) {
        weights.require(layer.name + ".weight", {layer.out_channels, layer.in_channels, 3, 3});
        weights.require(layer.name + ".bias", {layer.out_channels});
        expected.insert(layer.name + ".weight");
        expected.insert(layer.name + ".bias");
    }
    for (const auto& [name, t] : weights.tensors)
        if (!expected.count(name))
            SPECDEN_ERROR(src, ": unexpected tensor \"", name, "\" (not a layer of network \"",
                          m.m_net.name, "\")");
    m.m_weights = std::move(weights);
    return m;
}

Model Model::untrained(const UNetDesc& net, const Features& features, TransferKind transfer,
                       uint32_t seed)
{
    // std::normal_distribution differs between standard libraries; Box-Muller over
    // mt19937 gives the same weights everywhere.
    std::mt19937 rng(seed);
    auto uniform = [&] { return (double(rng()) + 0.5) / 4294967296.0; };
    auto normal = [&] {
        return std::sqrt(-2.0 * std::log(uniform())) * std::cos(2.0 * M_PI * uniform());
    };
    Weights w;
    w.source = "<untrained " + net.name + ">";
    for (const auto& layer : net.conv_layers(features.channels())) {
        WeightTensor k{{layer.out_channels, layer.in_channels, 3, 3}, {}};
        const double stddev = std::sqrt(2.0 / (9.0 * layer.in_channels));  // He et al. 2015
        k.values.resize(size_t(layer.out_channels) * layer.in_channels * 9);
        for (float& v : k.values)
            v = float(normal() * stddev);
        // A kernel-predicting head starts at zero: equal logits, so every kernel is a
        // box filter and every blend weight 1/2, the same filter at every pixel.
        if (net.kernel_predicting() && layer.name == "dec_conv0") std::fill(k.values.begin(), k.values.end(), 0.f);
        w.tensors[layer.name + ".weight"] = std::move(k);
        w.tensors[layer.name + ".bias"] =
            WeightTensor{{layer.out_channels}, std::vector<float>(layer.out_channels, 0.f)};
    }
    w.metadata = {{"format", format_name},
                  {"format_version", std::to_string(format_version)},
                  {"network", net.to_json()},
                  {"features", features.to_string()},
                  {"transfer", name_of(transfer)},
                  {"trained", "false"},
                  {"provenance", "untrained: He-normal initialisation, seed " +
                                     std::to_string(seed) + "; not fit to any data"}};
    return from_weights(std::move(w));
}

Model Model::with_history_blend(float alpha) const
{
    if (!m_features.history) SPECDEN_ERROR(source(), ": takes no history (features ", m_features.to_string(), ")");
    if (!(alpha >= 0.f && alpha <= 1.f)) SPECDEN_ERROR("history blend ", alpha, ": expected 0 to 1");
    const int in = m_features.channels(), history = in - 4;  // colour is input channels 0-2
    Weights w = m_weights;
    const auto layers = m_net.conv_layers(in), wider = m_net.conv_layers(in + 1);
    for (size_t l = 0; l < layers.size(); ++l) {
        if (wider[l].in_channels == layers[l].in_channels) continue;  // not fed by the input
        const int a = layers[l].in_channels, prefix = a - in;  // the input comes last
        WeightTensor& t = w.tensors.at(layers[l].name + ".weight");
        for (int o = 0; o < layers[l].out_channels; ++o)
            for (int c = 0; c < 3; ++c) {
                float* col = &t.values[(size_t(o) * a + prefix + c) * 9];
                float* his = &t.values[(size_t(o) * a + prefix + history + c) * 9];
                for (int k = 0; k < 9; ++k) {
                    his[k] = alpha * col[k];
                    col[k] *= 1.f - alpha;
                }
            }
    }
    w.metadata["provenance"] = w.metadata["provenance"] +
                               "; then its input layers given " + std::to_string(alpha) + " x history for colour";
    return from_weights(std::move(w));
}

namespace {

/// `w`'s dec_conv0 with `out` outputs: the first min(out, now) kept, new ones 0.
void resize_head(Weights& w, int out)
{
    WeightTensor& k = w.tensors.at("dec_conv0.weight");
    WeightTensor& b = w.tensors.at("dec_conv0.bias");
    const int64_t in = k.shape[1];
    k.values.resize(size_t(out * in * 9), 0.f);
    k.shape[0] = out;
    b.values.resize(size_t(out), 0.f);
    b.shape[0] = out;
}

}  // namespace

Model Model::with_history_head(int kernel_size, float history_weight, float moved_weight) const
{
    if (!m_features.history) SPECDEN_ERROR(source(), ": takes no history (features ", m_features.to_string(), ")");
    if (m_net.kernel_predicting() || m_net.history_blend() || m_net.out_channels != 3)
        SPECDEN_ERROR(source(), ": a history-blending head replaces a direct one (3 outputs); network \"",
                      m_net.name, "\" has ", m_net.out_channels);
    for (float v : {history_weight, moved_weight})
        if (!(v > 0.f && v < 1.f)) SPECDEN_ERROR("history weight ", v, ": expected between 0 and 1");
    auto logit = [](float v) { return std::log(v / (1.f - v)); };
    UNetDesc net = m_net;
    net.history_kernel_size = kernel_size;
    net.out_channels = net.blend(1, 1).head_channels();
    net.validate();
    Weights w = m_weights;
    resize_head(w, net.out_channels);
    // e^4 / (e^4 + 8): 87 % of a 3x3 kernel on the history's own pixel, the rest
    // around it, so the kernel starts near the warp's own resampling.
    constexpr float centre_logit = 4.f;
    const int taps = kernel_size * kernel_size;
    std::vector<float>& bias = w.tensors.at("dec_conv0.bias").values;
    bias[size_t(3 + taps / 2)] = centre_logit;
    bias[size_t(3 + taps)] = logit(history_weight);
    bias[size_t(3 + taps + 1)] = logit(moved_weight) - logit(history_weight);
    w.metadata["network"] = net.to_json();
    w.metadata["provenance"] = w.metadata["provenance"] +
                               "; then given a head blending its estimate with the history (" + std::to_string(kernel_size) + "x" +
                                   std::to_string(kernel_size) + " kernel, history weight " +
                                   std::to_string(history_weight) + " where trusted, " + std::to_string(moved_weight) +
                                   " where the clamp moved it)";
    return from_weights(std::move(w));
}

Model Model::without_history() const
{
    if (!m_features.history) SPECDEN_ERROR(source(), ": takes no history (features ", m_features.to_string(), ")");
    const int in = m_features.channels(), history = in - 4;
    Weights w = m_weights;
    if (m_net.history_blend()) {
        UNetDesc net = m_net;
        net.history_kernel_size = 0;
        net.out_channels = 3;
        resize_head(w, 3);
        w.metadata["network"] = net.to_json();
    }
    const auto layers = m_net.conv_layers(in), wider = m_net.conv_layers(in + 1);
    for (size_t l = 0; l < layers.size(); ++l) {
        if (wider[l].in_channels == layers[l].in_channels) continue;  // not fed by the input
        const int a = layers[l].in_channels, prefix = a - in;
        WeightTensor& t = w.tensors.at(layers[l].name + ".weight");
        for (int o = 0; o < layers[l].out_channels; ++o)
            for (int c = 0; c < 3; ++c) {
                float* col = &t.values[(size_t(o) * a + prefix + c) * 9];
                const float* his = &t.values[(size_t(o) * a + prefix + history + c) * 9];
                for (int k = 0; k < 9; ++k) col[k] += his[k];
            }
    }
    w.metadata["provenance"] = w.metadata["provenance"] + "; then its history's weights folded into colour's";
    Features still = m_features;
    still.history = false;
    return from_weights(std::move(w)).with_features(still);
}

Model Model::with_features(const Features& features) const
{
    const Features& f = m_features;
    if (!features.color) SPECDEN_ERROR(source(), ": features ", features.to_string(), " lack colour");
    if (m_demodulates && !features.albedo)
        SPECDEN_ERROR(source(), ": demodulates by the albedo, so its features keep albedo (not ",
                      features.to_string(), ")");
    // Where each old input channel goes among the new ones (both in feature order),
    // -1 where its feature is dropped; and which new channels are new.
    std::vector<int> moved;
    int at = 0;
    const bool old_has[] = {f.color, f.albedo, f.normal, f.depth, f.variance, f.history};
    const bool new_has[] = {features.color,    features.albedo,   features.normal,
                            features.depth,    features.variance, features.history};
    const int width[] = {3, 3, 3, 1, 3, 4};
    for (int k = 0; k < 6; ++k) {
        for (int c = 0; c < width[k]; ++c) {
            if (old_has[k]) moved.push_back(new_has[k] ? at + c : -1);
        }
        if (new_has[k]) at += width[k];
    }
    const int old_in = f.channels(), new_in = features.channels();
    Weights w = m_weights;
    // The layers that read the input are those whose width follows the input's.
    const auto old_layers = m_net.conv_layers(old_in), new_layers = m_net.conv_layers(new_in),
               wider = m_net.conv_layers(old_in + 1);
    for (size_t l = 0; l < old_layers.size(); ++l) {
        if (wider[l].in_channels == old_layers[l].in_channels) continue;
        const int a = old_layers[l].in_channels, b = new_layers[l].in_channels;
        // The input comes last in a layer's concatenation (after the decoder's).
        const int prefix = a - old_in;
        const int out = old_layers[l].out_channels;
        WeightTensor& t = w.tensors.at(old_layers[l].name + ".weight");
        std::vector<float> v(size_t(out) * b * 9, 0.f);
        for (int o = 0; o < out; ++o)
            for (int i = 0; i < a; ++i) {
                const int j = i < prefix ? i : moved[size_t(i - prefix)] < 0 ? -1 : prefix + moved[size_t(i - prefix)];
                if (j >= 0) std::copy_n(&t.values[(size_t(o) * a + i) * 9], 9, &v[(size_t(o) * b + j) * 9]);
            }
        t = WeightTensor{{out, b, 3, 3}, std::move(v)};
    }
    std::string dropped, added;
    const char* names[] = {"color", "albedo", "normal", "depth", "variance", "history"};
    for (int k = 0; k < 6; ++k) {
        if (old_has[k] && !new_has[k]) dropped += std::string(dropped.empty() ? "" : ",") + names[k];
        if (!old_has[k] && new_has[k]) added += std::string(added.empty() ? "" : ",") + names[k];
    }
    w.metadata["features"] = features.to_string();
    std::string change = "; then given features " + features.to_string();
    if (!added.empty()) change += " (" + added + " new, weighted 0)";
    if (!dropped.empty()) change += " (" + dropped + " dropped with their weights)";
    w.metadata["provenance"] = w.metadata["provenance"] + change;
    return from_weights(std::move(w));
}

}  // namespace specden::core
