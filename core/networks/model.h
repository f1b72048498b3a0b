// SPDX-License-Identifier: Apache-2.0
// A denoising model: a U-Net description, its input convention and its weights.
#pragma once

#include "core/networks/features.h"
#include "core/engine/transfer.h"
#include "core/networks/unet.h"
#include "core/networks/weights.h"

#include <cstdint>

namespace specden::core {

/// Weights files written by specden carry, in __metadata__ (all strings, as
/// safetensors requires): "format" = "specden.unet", "format_version" = "1",
/// "network" (UNetDesc JSON), "features", "transfer", "trained" ("true"/"false") and
/// "provenance" (free text: dataset, steps, loss, scores, or how it was initialised),
/// and optionally "albedo_demodulation" ("true": the network sees colour ÷ albedo).
class Model {
public:
    static constexpr const char* format_name = "specden.unet";
    static constexpr int format_version = 1;

    /// Loads and checks a weights file: metadata, network, and that the tensors are
    /// exactly those the network needs, with the right shapes.
    static Model load(const std::string& path);
    static Model from_weights(Weights weights);
    /// He-initialised weights (fixed seed, so reproducible), marked untrained.
    static Model untrained(const UNetDesc& net, const Features& features, TransferKind transfer,
                           uint32_t seed);
    /// This model taking `features`: the layers that read the input get zero weights
    /// for new channels, so a wider model computes exactly what this one does until
    /// training gives the new features weight; a dropped feature's weights go with
    /// it, a start for training a network for renders that lack that AOV.
    Model with_features(const Features& features) const;
    /// This temporal model (features with history) with the layers that read the input
    /// seeing (1 - alpha) x colour + alpha x history in place of colour, as far as their
    /// weights go: a start that already leans on the history. Where the warp is not
    /// trusted the history is the frame's own colour (plugin/steps/temporal.h), so there it
    /// computes what it did. Throws specden::Error for a model without history.
    Model with_history_blend(float alpha) const;
    /// The still network this temporal model is where nothing follows (the history the
    /// frame's own colour, trust 0, as a first frame or a still crop gives it): the
    /// history's weights folded into colour's, the trust's dropped. Exact, since the
    /// input layers are linear and the history is processed as colour is; a head that
    /// blends the history gives its estimate there, which is what is kept. Throws
    /// specden::Error for a model without history.
    Model without_history() const;
    /// This temporal model (features with history, a direct head) with the head that
    /// blends its estimate with the history (history_blend.h): its 3 outputs kept as
    /// the estimate, a k x k kernel on the history's own pixel, the history's blend weight
    /// `history_weight` where the warp is trusted and `moved_weight` where the clamp moved
    /// the history (their weights 0, their biases set), so it starts as the training-free
    /// blend of its estimate. Throws specden::Error for a model without history or whose
    /// head is not direct, or weights outside (0, 1).
    Model with_history_head(int kernel_size, float history_weight, float moved_weight) const;

    const UNetDesc& net() const { return m_net; }
    const Features& features() const { return m_features; }
    TransferKind transfer() const { return m_transfer; }
    const Weights& weights() const { return m_weights; }
    Weights& weights() { return m_weights; }
    bool trained() const { return m_trained; }
    /// True when the network denoises colour ÷ albedo (see demodulation.h); it then
    /// needs an albedo image even if it does not take albedo as a feature.
    bool demodulates() const { return m_demodulates; }
    /// The images a run needs: the features, plus albedo for demodulation.
    Features images_needed() const
    {
        Features f = m_features;
        f.albedo |= m_demodulates;
        return f;
    }
    const std::string& source() const { return m_weights.source; }

private:
    UNetDesc m_net;
    Features m_features;
    TransferKind m_transfer = TransferKind::PU;
    bool m_trained = false;
    bool m_demodulates = false;
    Weights m_weights;
};

}  // namespace specden::core
