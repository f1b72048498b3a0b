// SPDX-License-Identifier: Apache-2.0
#include "core/train/trainer.h"

#include "core/util/error.h"
#include "core/networks/history_blend.h"
#include "core/networks/kernel_reconstruction.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>

namespace specden::core::train {

// The next step's batch is prepared on a worker thread while this step computes.
struct Trainer::Prefetch {
    int64_t step = -1;
    std::future<std::vector<TrainCrop>> batch;
};

Trainer::Trainer(Model initial, const TrainerOptions& options, const CropSource& source, Collective* collective)
    : m_dtype(m_engine.resolve(options.precision)), m_initial(std::move(initial)), m_options(options),
      m_source(source), m_collective(collective && collective->size() > 1 ? collective : nullptr),
      m_local_batch(options.batch), m_prefetch(std::make_unique<Prefetch>())
{
    m_options.loss.transfer = m_initial.transfer();
    if (m_collective) {
        const int n = m_collective->size();
        if (options.batch % n != 0)
            SPECDEN_ERROR("batch ", options.batch, " does not split evenly over ", n,
                          " processes: give a batch that is a multiple of ", n);
        m_local_batch = options.batch / n;
    }
    m_net = std::make_unique<TrainNetwork>(m_engine, m_initial, m_local_batch, options.crop, options.crop,
                                           m_dtype);
    m_adam = std::make_unique<Adam>(options.adam, m_net->params());
}

Trainer::~Trainer()
{
    if (m_prefetch->batch.valid())
        m_prefetch->batch.wait();
}

void Trainer::discard_prefetch()
{
    if (m_prefetch->batch.valid()) m_prefetch->batch.wait();
    m_prefetch->batch = {};
    m_prefetch->step = -1;
}

void Trainer::fill_batch(int64_t step, std::vector<TrainCrop>& crops) const
{
    // This process's share of the global batch: the same (step, index) pairs one
    // process would draw, so any number of processes trains on the same crops.
    const int first = m_collective ? m_collective->rank() * m_local_batch : 0;
    crops.resize(size_t(m_local_batch));
    for (int i = 0; i < m_local_batch; ++i)
        m_source.sample(step, first + i, m_options.crop, crops[size_t(i)]);
}

double Trainer::average_over_processes(double& loss)
{
    const auto t0 = std::chrono::steady_clock::now();
    auto& params = m_net->params();
    size_t count = 0;
    for (const Param& p : params) count += p.grad_weights.size() + p.grad_bias.size();
    m_gradient_buffer.resize(count);
    float* at = m_gradient_buffer.data();
    for (const Param& p : params) {
        at = std::copy(p.grad_weights.begin(), p.grad_weights.end(), at);
        at = std::copy(p.grad_bias.begin(), p.grad_bias.end(), at);
    }
    // One sum over every gradient: one latency per step instead of one per layer.
    m_collective->sum(m_gradient_buffer.data(), count);
    m_collective->sum(&loss, 1);
    // Each process's gradient is the mean over its crops, so the mean over the
    // global batch is the mean of the processes' gradients.
    const float scale = 1.f / float(m_collective->size());
    const float* from = m_gradient_buffer.data();
    for (Param& p : params) {
        for (float& g : p.grad_weights) g = *from++ * scale;
        for (float& g : p.grad_bias) g = *from++ * scale;
    }
    loss /= double(m_collective->size());
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

StepResult Trainer::step()
{
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<TrainCrop> crops;
    if (m_prefetch->step == m_step && m_prefetch->batch.valid())
        crops = m_prefetch->batch.get();
    else
        fill_batch(m_step, crops);
    const int64_t next = m_step + 1;
    m_prefetch->step = next;
    m_prefetch->batch = std::async(std::launch::async, [this, next] {
        std::vector<TrainCrop> b;
        fill_batch(next, b);
        return b;
    });

    const int s = m_options.crop, batch = m_local_batch;
    const size_t plane = size_t(s) * s;
    const TransferFunction tf(m_initial.transfer());
    std::vector<float> target(size_t(batch) * 3 * plane), no_trust;
    for (int n = 0; n < batch; ++n) {
        const TrainCrop& c = crops[size_t(n)];
        InputImages in;
        in.color = ImageView::packed(const_cast<float*>(c.color.data()), s, s, 3);
        if (!c.albedo.empty()) in.albedo = ImageView::packed(const_cast<float*>(c.albedo.data()), s, s, 3);
        if (!c.normal.empty()) in.normal = ImageView::packed(const_cast<float*>(c.normal.data()), s, s, 3);
        if (!c.depth.empty()) in.depth = ImageView::packed(const_cast<float*>(c.depth.data()), s, s, 1);
        if (!c.variance.empty()) in.variance = ImageView::packed(const_cast<float*>(c.variance.data()), s, s, 3);
        // A still crop for a network that takes the history: its own colour, trusted nowhere,
        // as inference gives it where nothing could be followed.
        if (m_initial.features().history) {
            const bool has = !c.history.empty() && !c.history_trust.empty();
            if (!has) no_trust.assign(plane, 0.f);
            in.history = ImageView::packed(const_cast<float*>(has ? c.history.data() : c.color.data()), s, s, 3);
            in.history_trust =
                ImageView::packed(const_cast<float*>(has ? c.history_trust.data() : no_trust.data()), s, s, 1);
        }
        m_net->set_input(n, in, c.scale);
        // The loss lives in the network's space: the reference goes through the same
        // exposure and transfer function as the input colour.
        std::vector<float> t(c.target);
        for (float& v : t) v *= c.scale.exposure;
        tf.forward_n(t.data(), int(t.size()));
        for (size_t p = 0; p < plane; ++p)
            for (int ch = 0; ch < 3; ++ch)
                target[(size_t(n) * 3 + ch) * plane + p] = t[p * 3 + ch];
    }
    m_net->forward();
    const std::vector<float> out = m_net->output();
    StepResult r;
    r.step = m_step;
    const UNetDesc& net = m_initial.net();
    if (net.kernel_predicting()) {
        // The head's kernels filter the colour's radiance; the loss sees the result
        // in network space.
        const kernel::ReconstructionDesc rd = net.reconstruction(s, s, tf.kind());
        const size_t head = size_t(rd.head_channels()) * plane;
        const std::vector<float> color = m_net->input_values(3);
        std::vector<float> image(size_t(batch) * 3 * plane), grad(image.size()), d_head(out.size());
        std::vector<kernel::ReconstructionState> states(static_cast<size_t>(batch));
        // The reconstruction is scalar code, image by image: one thread each.
#pragma omp parallel for schedule(dynamic, 1)
        for (int n = 0; n < batch; ++n)
            kernel::reconstruct(rd, out.data() + size_t(n) * head, color.data() + size_t(n) * 3 * plane,
                                image.data() + size_t(n) * 3 * plane, &states[size_t(n)]);
        r.loss = loss_and_gradient(m_options.loss, image.data(), target.data(), batch, s, s, grad.data());
#pragma omp parallel for schedule(dynamic, 1)
        for (int n = 0; n < batch; ++n)
            kernel::reconstruct_backward(rd, states[size_t(n)], grad.data() + size_t(n) * 3 * plane,
                                         d_head.data() + size_t(n) * head);
        m_net->backward(d_head);
    } else if (net.history_blend()) {
        // The head's estimate blended with the history the input carries (network
        // space); the loss and the temporal term see the blend.
        const history::BlendDesc bd = net.blend(s, s);
        const int channels = m_initial.features().channels();
        const size_t head = size_t(bd.head_channels()) * plane;
        const std::vector<float> input = m_net->input_values(channels);
        std::vector<float> image(size_t(batch) * 3 * plane), grad(image.size()), d_head(out.size());
        std::vector<history::BlendState> states(static_cast<size_t>(batch));
        auto history_of = [&](int n) { return input.data() + (size_t(n) * channels + size_t(channels - 4)) * plane; };
        auto trust_of = [&](int n) { return input.data() + (size_t(n) * channels + size_t(channels - 1)) * plane; };
#pragma omp parallel for schedule(dynamic, 1)
        for (int n = 0; n < batch; ++n)
            history::blend(bd, out.data() + size_t(n) * head, history_of(n), trust_of(n),
                           image.data() + size_t(n) * 3 * plane, &states[size_t(n)]);
        r.loss = loss_and_gradient(m_options.loss, image.data(), target.data(), batch, s, s, grad.data());
        if (m_options.temporal_weight > 0) r.loss += temporal_term(crops, image, target, grad);
#pragma omp parallel for schedule(dynamic, 1)
        for (int n = 0; n < batch; ++n)
            history::blend_backward(bd, out.data() + size_t(n) * head, history_of(n), trust_of(n),
                                    states[size_t(n)], grad.data() + size_t(n) * 3 * plane,
                                    d_head.data() + size_t(n) * head);
        m_net->backward(d_head);
    } else {
        std::vector<float> grad(out.size());
        r.loss = loss_and_gradient(m_options.loss, out.data(), target.data(), batch, s, s, grad.data());
        if (m_options.temporal_weight > 0 && m_initial.features().history)
            r.loss += temporal_term(crops, out, target, grad);
        m_net->backward(grad);
    }
    if (m_collective)
        r.reduce_seconds = average_over_processes(r.loss);
    // After the sum every process sees the same gradients, so all skip alike.
    r.skipped = !std::isfinite(r.loss) || !gradients_finite(m_net->params());
    if (!r.skipped) {
        m_adam->update(m_net->params(), m_step);
        m_net->upload_weights();
    }
    ++m_step;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
}

double Trainer::temporal_term(const std::vector<TrainCrop>& crops, const std::vector<float>& out,
                              const std::vector<float>& target, std::vector<float>& grad) const
{
    const int s = m_options.crop, batch = m_local_batch;
    const size_t plane = size_t(s) * s;
    // The history as the network saw it (network space: exposure, transfer, and whatever
    // else the input stage did to it), read back from the input tensor.
    const int channels = m_initial.features().channels();
    const std::vector<float> input = m_net->input_values(channels);
    std::vector<float> history(size_t(batch) * 3 * plane), trust(size_t(batch) * plane), change(history.size());
    std::vector<bool> active(size_t(batch), false);
    const TransferFunction tf(m_initial.transfer());
    for (int n = 0; n < batch; ++n) {
        const TrainCrop& c = crops[size_t(n)];
        if (c.history.empty() || c.previous_target.empty()) continue;
        active[size_t(n)] = true;
        const float* in = input.data() + size_t(n) * channels * plane;
        std::copy_n(in + size_t(channels - 4) * plane, 3 * plane, history.data() + size_t(n) * 3 * plane);
        std::copy_n(in + size_t(channels - 1) * plane, plane, trust.data() + size_t(n) * plane);
        std::vector<float> t(c.previous_target);
        for (float& v : t) v *= c.scale.exposure;
        tf.forward_n(t.data(), int(t.size()));
        for (size_t p = 0; p < plane; ++p)
            for (int ch = 0; ch < 3; ++ch) {
                const size_t o = (size_t(n) * 3 + ch) * plane + p;
                change[o] = target[o] - t[p * 3 + ch];
            }
    }
    return temporal_loss_and_gradient(out.data(), history.data(), trust.data(), change.data(), active, s, s,
                                      m_options.temporal_weight, grad.data());
}

Model Trainer::model(const std::map<std::string, std::string>& extra) const
{
    Weights w = m_net->weights();
    w.source = "<training step " + std::to_string(m_step) + ">";
    for (const auto& [k, v] : extra)
        w.metadata[k] = v;
    return Model::from_weights(std::move(w));
}

void Trainer::save_checkpoint(const std::string& path) const
{
    Weights w = m_net->weights();
    w.metadata["checkpoint_step"] = std::to_string(m_step);
    const auto& params = m_net->params();
    for (size_t i = 0; i < params.size(); ++i) {
        const Param& p = params[i];
        for (int part = 0; part < 2; ++part) {
            const std::string key = p.name + (part ? ".bias" : ".weight");
            const std::vector<int64_t> shape = part ? std::vector<int64_t>{p.out_channels}
                                                    : std::vector<int64_t>{p.out_channels, p.in_channels, 3, 3};
            w.tensors["adam_m." + key] = {shape, m_adam->first_moments()[2 * i + part]};
            w.tensors["adam_v." + key] = {shape, m_adam->second_moments()[2 * i + part]};
        }
    }
    w.save(path);
}

void Trainer::load_checkpoint(const std::string& path)
{
    Weights w = Weights::load(path);
    const auto it = w.metadata.find("checkpoint_step");
    if (it == w.metadata.end())
        SPECDEN_ERROR(path, ": not a specden-train checkpoint (no \"checkpoint_step\")");
    // Compared as networks, not as text: files written before and after a change of
    // JSON writer spell the same description differently.
    if (UNetDesc::from_json(w.meta("network"), path + ": network").to_json() != m_initial.net().to_json())
        SPECDEN_ERROR(path, ": checkpoint is for another network (", w.meta("network"), ")");
    auto& params = m_net->params();
    for (size_t i = 0; i < params.size(); ++i) {
        Param& p = params[i];
        const std::vector<int64_t> wshape{p.out_channels, p.in_channels, 3, 3}, bshape{p.out_channels};
        p.weights = w.require(p.name + ".weight", wshape).values;
        p.bias = w.require(p.name + ".bias", bshape).values;
        m_adam->first_moments()[2 * i] = w.require("adam_m." + p.name + ".weight", wshape).values;
        m_adam->first_moments()[2 * i + 1] = w.require("adam_m." + p.name + ".bias", bshape).values;
        m_adam->second_moments()[2 * i] = w.require("adam_v." + p.name + ".weight", wshape).values;
        m_adam->second_moments()[2 * i + 1] = w.require("adam_v." + p.name + ".bias", bshape).values;
    }
    m_net->upload_weights();
    m_step = std::stoll(it->second);
}

}  // namespace specden::core::train
