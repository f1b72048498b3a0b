// SPDX-License-Identifier: Apache-2.0
// A U-Net in training mode: forward with the engine's own op classes (built by the
// same build_unet as inference), then backward through every op.
#pragma once

#include "core/image/input_process.h"
#include "core/networks/model.h"
#include "core/train/backward.h"

#include <memory>
#include <vector>

namespace specden::core::train {

/// One conv's parameters and gradients, logical OIHW as in the weights file.
struct Param {
    std::string name;
    int in_channels = 0, out_channels = 0;
    std::vector<float> weights, bias, grad_weights, grad_bias;
};

/// Activations (and their gradients) in `dtype` — fp32, or bf16 for mixed precision
/// with fp32 master weights and fp32 weight gradients — for a batch of `batch` crops of `height` x `width` pixels (a
/// multiple of the network's alignment). Every tensor keeps its value and its
/// gradient for the whole step. Unlike inference, a concatenation is a copy
/// forward and a split backward: with the batch outermost, a batch of
/// concatenated images is not two whole tensors back to back.
class TrainNetwork {
public:
    TrainNetwork(Engine& engine, const Model& model, int batch, int height, int width,
                 DataType dtype = DataType::F32);
    ~TrainNetwork();

    int batch() const { return m_batch; }
    int height() const { return m_height; }
    int width() const { return m_width; }
    const Model& model() const { return m_model; }

    /// Writes crop `n` of the batch through the inference InputProcess, so that
    /// training sees exactly what inference will.
    void set_input(int n, const InputImages& crop, const InputScale& scale);
    /// Network-space input directly, planar [batch][channels][height][width] (tests).
    void set_input_planar(const std::vector<float>& values);
    void forward();
    /// Network-space output, planar [batch][out_channels][height][width].
    std::vector<float> output() const;
    /// Back-propagates `diff_output` (same layout as output()) into every Param's
    /// gradients; gradients are overwritten, not accumulated across calls.
    void backward(const std::vector<float>& diff_output);
    /// The first `channels` channels of the network-space input, planar
    /// [batch][channels][height][width]: the colour a kernel-predicting head filters.
    std::vector<float> input_values(int channels) const;
    /// Gradient of the input, planar like set_input_planar (tests).
    std::vector<float> input_gradient() const;

    std::vector<Param>& params() { return m_params; }
    const std::vector<Param>& params() const { return m_params; }
    /// Pushes Param weights into the convs after they changed.
    void upload_weights();
    /// The current parameters as weights with the model's metadata.
    Weights weights() const;
    /// Logical FLOPs of one forward pass of the batch (backward costs about twice).
    double forward_flops() const;

    // Builder interface of build_unet.
    int add_conv(const std::string& name, int src, int channels, Activation act, float slope);
    int add_pool(const std::string& name, int src);
    int add_upsample(const std::string& name, int src);
    int add_concat(int a, int b);

private:
    struct TensorInfo;
    struct Node;
    void allocate();
    /// Adds `n` with its forward op and a new destination tensor; returns its id.
    int push_node(Node n, std::unique_ptr<Op> fwd, std::vector<int> segments);
    Tensor value(int id) const;
    Tensor diff(int id) const;

    Engine& m_engine;
    Model m_model;
    int m_batch, m_height, m_width;
    std::vector<TensorInfo> m_tensors;
    std::vector<Node> m_nodes;
    std::vector<Param> m_params;
    std::unique_ptr<InputProcess> m_input;
    int m_input_id = -1, m_output_id = -1;
    std::vector<std::unique_ptr<char, void (*)(void*)>> m_blocks;
    std::vector<float> m_scratch;
    std::vector<char> m_accumulate;  // bytes of the largest tensor
};

}  // namespace specden::core::train
