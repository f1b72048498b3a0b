// SPDX-License-Identifier: Apache-2.0
#include "core/networks/unet_filter.h"

#include "core/image/demodulation.h"
#include "core/util/error.h"
#include "core/image/grey_gate.h"

#include <chrono>
#include <cmath>
#include <map>
#include <sstream>

namespace specden::core {

namespace {

bool overlaps(const ImageView& a, const ImageView& b)
{
    if (a.empty() || b.empty())
        return false;
    const float* a_end = a.at(a.width - 1, a.height - 1) + a.channels;
    const float* b_end = b.at(b.width - 1, b.height - 1) + b.channels;
    return a.data < b_end && b.data < a_end;
}

std::string op_kind(const std::string& name)
{
    if (name.find("conv") != std::string::npos) return "conv";
    if (name.rfind("pool", 0) == 0) return "pool";
    if (name.rfind("upsample", 0) == 0) return "upsample";
    return name;
}

/// Packed RGB with channel c taken from channel (c + r) mod 3 of `v`.
std::vector<float> rotated_channels(const ImageView& v, int r)
{
    std::vector<float> out(size_t(v.width) * v.height * 3);
    for (int y = 0; y < v.height; ++y)
        for (int x = 0; x < v.width; ++x) {
            const float* p = v.at(x, y);
            float* o = &out[(size_t(y) * v.width + x) * 3];
            for (int c = 0; c < 3; ++c) o[c] = p[(c + r) % 3];
        }
    return out;
}

/// dst += the result of a pass on inputs rotated by r, turned back.
void add_rotated_back(const ImageView& pass, int r, const ImageView& dst)
{
    for (int y = 0; y < dst.height; ++y)
        for (int x = 0; x < dst.width; ++x) {
            const float* p = pass.at(x, y);
            float* d = dst.at(x, y);
            for (int c = 0; c < 3; ++c) d[(c + r) % 3] += p[c];
        }
}

}  // namespace

std::string FilterReport::summary() const
{
    std::ostringstream s;
    s << "precision " << name_of(dtype) << ", exposure " << exposure << ", " << tile_count
      << (tile_count == 1 ? " tile" : " tiles") << " of " << tile_width << "x" << tile_height
      << " (overlap " << overlap_px << " px), arena " << (arena_bytes >> 20) << " MiB";
    if (demodulated) s << ", colour demodulated by the albedo";
    if (passes > 1) s << ", averaged over " << passes << " rotations of R, G, B";
    if (grey_gated_pixels > 0) s << ", grey gate on " << grey_gated_pixels << " pixels without colour around them";
    if (anchored_pixels >= 0) s << ", colour anchored to the input on " << anchored_pixels << " pixels";
    if (gamut_compressed_pixels > 0)
        s << ", " << gamut_compressed_pixels << " pixels outside the gamut taken inside for the network (saturation x"
          << min_gamut_scale << " at the least) and back";
    if (emitter_pixels > 0) s << ", " << emitter_pixels << " pixels of emitters seen directly taken from the input";
    if (!precision_probe.empty()) s << "\n  " << precision_probe;
    for (const std::string& k : kernels)
        s << "\n  " << k;
    return s.str();
}

UNetFilter::UNetFilter(Model model, const FilterOptions& options)
    : m_model(std::move(model)), m_options(options), m_dtype(m_engine.resolve(options.precision))
{
}

TensorId UNetFilter::add_head(Network& net, TensorId input) const
{
    const UNetDesc& d = m_model.net();
    const TensorId out = build_unet(net, d, input);
    if (d.history_blend()) return net.add_history_blend(out, input, m_model.features().channels(), d.blend(0, 0));
    return d.kernel_predicting()
               ? net.add_kernel_reconstruction(out, input, d.reconstruction(0, 0, m_model.transfer()))
               : out;
}

std::unique_ptr<Network> UNetFilter::build(int tile_width, int tile_height) const
{
    auto net = std::make_unique<Network>(m_engine, m_dtype, m_model.weights());
    net->set_debug_guards(m_options.debug_guards);
    TensorId in = net->add_input(tile_height, tile_width, m_model.features(), m_model.transfer());
    TensorId out = add_head(*net, in);
    net->add_output(out, m_model.transfer());
    return net;
}

TilePlan UNetFilter::plan(int width, int height)
{
    if (width <= 0 || height <= 0)
        SPECDEN_ERROR("image is ", width, "x", height, ": nothing to denoise");
    const int align = m_model.net().alignment_px();
    if (m_overlap_px < 0) {
        // The receptive radius (half the receptive field) does not depend on the tile
        // size; measure it once, on the smallest network.
        Network probe(m_engine, m_dtype, m_model.weights());
        TensorId in = probe.add_input(align, align, m_model.features(), m_model.transfer());
        m_overlap_px = round_up(probe.receptive_radius_px(add_head(probe, in)), align);
    }
    int tw, th;
    if (m_options.tile_px > 0) {
        tw = th = std::max(round_up(m_options.tile_px, align), 2 * m_overlap_px + align);
    } else {
        std::tie(tw, th) = choose_tile_size(width, height, m_overlap_px, align,
                                            m_options.max_memory_bytes, [&](int w, int h) {
                                                return build(w, h)->plan();
                                            });
    }
    return plan_tiles(width, height, tw, th, m_overlap_px, align);
}

FilterReport UNetFilter::execute(const InputImages& in, const ImageView& out, int nthreads,
                                 const TileProgress& progress)
{
    ThreadCountGuard threads(nthreads);
    const auto start = std::chrono::steady_clock::now();
    const int width = in.color.width, height = in.color.height;
    if (out.width != width || out.height != height)
        SPECDEN_ERROR("output is ", out.width, "x", out.height, " but colour is ", width, "x", height);

    FilterReport report;
    report.dtype = m_dtype;
    if (m_options.precision == Precision::Auto) report.precision_probe = m_engine.precision_probe().summary();
    const Features& f = m_model.features();
    report.color_non_finite = count_non_finite(in.color);
    report.demodulated = m_model.demodulates();
    if ((f.albedo || report.demodulated) && !in.albedo.empty()) report.albedo_non_finite = count_non_finite(in.albedo);
    if (f.normal && !in.normal.empty()) report.normal_non_finite = count_non_finite(in.normal);
    if (f.depth && !in.depth.empty()) report.depth_non_finite = count_non_finite(in.depth);
    if (f.variance && !in.variance.empty()) report.variance_non_finite = count_non_finite(in.variance);

    // Out-of-gamut colour taken inside for the network, the anchor and the gate; the
    // output goes back by the same scales at the end.
    InputImages net_in = in;
    if (!f.history) net_in.history = net_in.history_trust = {};
    // The history is this filter's own kind of output: it takes every step colour does
    // (gamut, demodulation, rotation), so that the network compares like with like.
    std::vector<float> history_buf;
    std::vector<float> gamut_scales_px, compressed;
    if (m_options.compress_gamut) {
        gamut_scales_px = gamut_scales(in.color, m_options.gamut);
        if (any_out_of_gamut(gamut_scales_px)) {
            compressed.resize(size_t(width) * height * 3);
            for (int y = 0; y < height; ++y)
                for (int x = 0; x < width; ++x) std::copy_n(in.color.at(x, y), 3, &compressed[(size_t(y) * width + x) * 3]);
            net_in.color = ImageView::packed(compressed.data(), width, height, 3);
            compress_gamut(net_in.color, gamut_scales_px);
            if (!net_in.history.empty()) {
                history_buf.resize(compressed.size());
                for (int y = 0; y < height; ++y)
                    for (int x = 0; x < width; ++x)
                        std::copy_n(net_in.history.at(x, y), 3, &history_buf[(size_t(y) * width + x) * 3]);
                net_in.history = ImageView::packed(history_buf.data(), width, height, 3);
                compress_gamut(net_in.history, gamut_scales_px);
            }
            for (float s : gamut_scales_px)
                if (s < 1.f) {
                    ++report.gamut_compressed_pixels;
                    report.min_gamut_scale = std::min(report.min_gamut_scale, s);
                }
        } else {
            gamut_scales_px.clear();
        }
    }
    const ImageView colour_in = net_in.color;  // what the anchor and the gate compare with
    // A demodulating network sees colour ÷ albedo everywhere, exposure included.
    std::vector<float> demod;
    if (m_model.demodulates()) {
        demod = demodulated(colour_in, in.albedo);
        net_in.color = ImageView::packed(demod.data(), width, height, 3);
        if (!net_in.history.empty()) {
            history_buf = demodulated(net_in.history, in.albedo);
            net_in.history = ImageView::packed(history_buf.data(), width, height, 3);
        }
    }
    InputScale scale;
    scale.exposure = m_options.exposure > 0 ? m_options.exposure : auto_exposure(net_in.color);
    if (!std::isfinite(scale.exposure) || scale.exposure <= 0)
        SPECDEN_ERROR("exposure ", scale.exposure, " is not a positive finite number");
    if (f.depth && !in.depth.empty()) {
        const float d = max_depth(in.depth);
        scale.depth_scale = d > 0 ? 1.f / d : 1.f;
    }
    report.exposure = scale.exposure;

    const TilePlan tiles = plan(width, height);
    if (!m_network || m_net_width != tiles.tile_width || m_net_height != tiles.tile_height) {
        const auto build_start = std::chrono::steady_clock::now();
        m_network.reset();  // free the old arena before allocating the new one
        m_network = build(tiles.tile_width, tiles.tile_height);
        m_network->finalize();
        m_net_width = tiles.tile_width;
        m_net_height = tiles.tile_height;
        report.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - build_start).count();
    }
    Network& net = *m_network;

    // Tiles read colour around their core; writing into it in place would feed
    // denoised pixels to the next tile, so an aliased output goes through a buffer.
    std::vector<float> staging;
    ImageView dst = out;
    if (overlaps(out, in.color) || overlaps(out, in.albedo) || overlaps(out, in.normal) ||
        overlaps(out, in.depth) || overlaps(out, in.variance) || overlaps(out, in.history_trust)) {
        staging.resize(size_t(width) * height * 3);
        dst = ImageView::packed(staging.data(), width, height, 3);
    }
    // With rotate_channels the network also runs on the inputs with R, G, B turned
    // cyclically (G, B, R and B, R, G), and the three results, turned back, are
    // averaged: the filter then commutes with those rotations, so an input whose
    // channels are equal gives an output whose channels are equal.
    // A kernel-predicting network applies one kernel to R, G and B, so it already
    // commutes with their rotations: one pass.
    const int passes = m_options.rotate_channels && !m_model.net().kernel_predicting() ? 3 : 1;
    const int n_tiles = int(tiles.tiles.size());
    std::vector<float> turned_color, turned_albedo, turned_history, pass_result;
    for (int r = 0; r < passes; ++r) {
        InputImages pass_in = net_in;
        ImageView pass_dst = dst;
        if (r > 0) {
            turned_color = rotated_channels(net_in.color, r);
            pass_in.color = ImageView::packed(turned_color.data(), width, height, 3);
            if (!net_in.albedo.empty()) {
                turned_albedo = rotated_channels(net_in.albedo, r);
                pass_in.albedo = ImageView::packed(turned_albedo.data(), width, height, 3);
            }
            if (!net_in.history.empty()) {
                turned_history = rotated_channels(net_in.history, r);
                pass_in.history = ImageView::packed(turned_history.data(), width, height, 3);
            }
            pass_result.resize(size_t(width) * height * 3);
            pass_dst = ImageView::packed(pass_result.data(), width, height, 3);
        }
        net.input().set_images(pass_in, scale);
        net.output().set_image(pass_dst, scale.exposure);
        for (int i = 0; i < n_tiles; ++i) {
            const Tile& t = tiles.tiles[size_t(i)];
            net.input().set_tile(t.src_x, t.src_y);
            net.output().set_tile(t.src_x, t.src_y, t.core);
            net.execute();
            const TileProgress& report = progress ? progress : m_options.progress;
            if (report && !report(r * n_tiles + i + 1, passes * n_tiles))
                throw Cancelled();
        }
        if (r > 0)
            add_rotated_back(pass_dst, r, dst);
    }
    if (passes > 1)
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x)
                for (int c = 0; c < 3; ++c) dst.at(x, y)[c] /= float(passes);
    if (m_model.demodulates()) remodulate(dst, in.albedo);
    // Before the gate, which then keeps a grey region exactly grey.
    if (m_options.anchor_colour)
        report.anchored_pixels =
            anchor_colour(colour_in, dst, auto_exposure(dst), m_options.anchor, &m_anchor_scratch);
    // After the rotations too: they make a wholly grey input grey, the gate also a
    // grey region beside coloured ones. A kernel-predicting network is grey already.
    if (m_options.keep_grey && !m_model.net().kernel_predicting())
        report.grey_gated_pixels = apply_grey_gate(colour_in, dst);
    if (!gamut_scales_px.empty()) expand_gamut(dst, gamut_scales_px);
    if (m_options.pass_emitters)
        report.emitter_pixels = pass_emitters_through(in.color, dst, auto_exposure(in.color), m_options.emitters);
    if (!staging.empty())
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x)
                std::copy_n(dst.at(x, y), 3, out.at(x, y));

    report.tile_width = tiles.tile_width;
    report.tile_height = tiles.tile_height;
    report.tile_count = int(tiles.tiles.size());
    report.overlap_px = tiles.overlap_px;
    report.arena_bytes = net.arena_byte_size();
    report.flops = net.flops() * report.tile_count * passes;
    report.executed_flops = net.executed_flops() * report.tile_count * passes;
    report.passes = passes;
    std::map<std::string, std::map<std::string, int>> kinds;
    for (const auto& op : net.ops())
        if (op->name() != "input" && op->name() != "output")
            ++kinds[op_kind(op->name())][op->impl_info()];
    for (const auto& [kind, impls] : kinds)
        for (const auto& [impl, n] : impls)
            report.kernels.push_back(kind + ": " + impl + " (" + std::to_string(n) + ")");
    report.run_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return report;
}

}  // namespace specden::core
