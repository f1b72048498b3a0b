// SPDX-License-Identifier: Apache-2.0
// Runs a model over whole images of any size, tile by tile.
#pragma once

#include "core/image/colour_anchor.h"
#include "core/image/emitter_passthrough.h"
#include "core/image/gamut_compression.h"
#include "core/engine/engine.h"
#include "core/image/image_stats.h"
#include "core/networks/model.h"
#include "core/engine/network.h"
#include "core/image/tiling.h"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace specden::core {

/// Told (tiles done, tiles in all) after each tile; returning false cancels the run.
using TileProgress = std::function<bool(int, int)>;

struct FilterOptions {
    Precision precision = Precision::Auto;
    /// Multiplies colour before the transfer function; 0 means automatic (from colour).
    float exposure = 0.f;
    /// Cap on the network's working memory (activations and scratch), which sets the
    /// tile size. Weights and the caller's images come on top.
    size_t max_memory_bytes = size_t(1024) << 20;
    /// Forces a square tile of this many pixels (rounded up to the alignment); 0 = auto.
    int tile_px = 0;
    bool debug_guards = false;  ///< NaN-filled arena with guard bytes (tests)
    /// Average the network over the three cyclic rotations of R, G, B (three times
    /// the cost): equal input channels then give exactly equal output channels.
    bool rotate_channels = false;
    /// Where the input's colour window is exactly grey, make the output grey
    /// (grey_gate.h): equal channels stay equal in one pass. Off only to measure
    /// what the network itself does.
    bool keep_grey = true;
    /// Take the output's local mean colour and luminance back to the input's where
    /// they differ by more than its noise (colour_anchor.h).
    bool anchor_colour = false;
    ColourAnchor anchor;
    /// Take colours outside the gamut (a negative channel in the input's local mean)
    /// inside it for the network and back after (gamut_compression.h).
    bool compress_gamut = true;
    GamutCompression gamut;
    /// Light sources seen directly taken from the input, smoothed within themselves
    /// (emitter_passthrough.h).
    bool pass_emitters = true;
    EmitterPassthrough emitters;
    /// Called after each tile; long runs show it, and it may cancel them.
    TileProgress progress;
};

struct FilterReport {
    DataType dtype = DataType::F32;
    float exposure = 1.f;
    bool demodulated = false;  ///< the network saw colour ÷ albedo
    int passes = 1;            ///< 3 with rotate_channels
    int64_t grey_gated_pixels = 0;  ///< output pixels whose chroma the grey gate reduced
    int64_t anchored_pixels = -1;   ///< pixels the colour anchor changed (-1: it did not run)
    int64_t gamut_compressed_pixels = 0;  ///< pixels taken inside the gamut for the network and back
    float min_gamut_scale = 1.f;         ///< the strongest desaturation among them
    int64_t emitter_pixels = 0;          ///< pixels of directly seen emitters taken from the input
    std::string precision_probe;  ///< with Precision::Auto: what was measured and chosen
    double build_seconds = 0;  ///< building and allocating the network (0 when kept from the last run)
    double run_seconds = 0;    ///< the whole execute(), build included
    int tile_width = 0, tile_height = 0, tile_count = 0, overlap_px = 0;
    size_t arena_bytes = 0;
    double flops = 0;           ///< logical FLOPs of all tiles (includes overlap)
    double executed_flops = 0;  ///< FLOPs of the padded channels the kernels ran
    NonFiniteCount color_non_finite, albedo_non_finite, normal_non_finite, depth_non_finite,
        variance_non_finite;
    /// Distinct implementations per op kind, e.g. "conv: brg:avx512_core_bf16 (16)".
    std::vector<std::string> kernels;

    int64_t non_finite_total() const
    {
        return color_non_finite.total() + albedo_non_finite.total() +
               normal_non_finite.total() + depth_non_finite.total() + variance_non_finite.total();
    }
    /// One paragraph for logs and --info.
    std::string summary() const;
};

class UNetFilter {
public:
    UNetFilter(Model model, const FilterOptions& options);

    const Model& model() const { return m_model; }
    const FilterOptions& options() const { return m_options; }
    void set_rotate_channels(bool on) { m_options.rotate_channels = on; }

    /// Denoises `in` into RGB of `out` (same size; may alias the colour input).
    /// The network for a tile size is built once and kept for the next frame.
    /// `nthreads` 0 uses all cores. `progress`, when given, replaces the options' one
    /// for this call; when it returns false, execute throws specden::Cancelled.
    FilterReport execute(const InputImages& in, const ImageView& out, int nthreads = 0,
                         const TileProgress& progress = {});

    /// The tiling this filter would use for an image, without running it.
    TilePlan plan(int width, int height);

private:
    std::unique_ptr<Network> build(int tile_width, int tile_height) const;
    /// The U-Net and, for a kernel-predicting one, the reconstruction after it.
    TensorId add_head(Network& net, TensorId input) const;

    Model m_model;
    FilterOptions m_options;
    mutable Engine m_engine;
    DataType m_dtype;
    std::unique_ptr<Network> m_network;
    ColourAnchorScratch m_anchor_scratch;  ///< kept from frame to frame, as the network's arena
    int m_net_width = 0, m_net_height = 0;
    int m_overlap_px = -1;
};

}  // namespace specden::core
