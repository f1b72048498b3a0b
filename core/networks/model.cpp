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
