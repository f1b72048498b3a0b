// SPDX-License-Identifier: Apache-2.0
/// @file options.h
/// What a denoise is given and what it reports: Aux, Options, Progress, Report. The types
/// of denoise.h, apart from its calls (as OIIO keeps ImageBuf in imagebuf.h and the
/// functions over it in imagebufalgo.h), so that the steps a denoise runs can take them
/// without seeing the calls that run them. <specden/denoise.h> includes it.
#pragma once

#include <OpenImageIO/imagebuf.h>

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace specden {

/// Auxiliary feature images. Each may be left uninitialised: then its channels are
/// looked for in the colour image (multi-layer EXRs from pbrt-v4 carry them).
struct Aux {
    OIIO::ImageBuf albedo;
    OIIO::ImageBuf normal;
    OIIO::ImageBuf depth;
    /// Per-sample variance (pbrt-v4's Variance.*), for networks that take it.
    OIIO::ImageBuf variance;
    /// Samples per pixel of the render, which turns per-sample variance into the
    /// noise of the pixel mean; 0 = the variance image's "samplesPerPixel" attribute.
    int samples_per_pixel = 0;
    /// Luminance source for mode "external-luma" (e.g. another denoiser's output).
    OIIO::ImageBuf luma;
    /// The render layer of a multilayer EXR to read ("ViewLayer" for Blender's
    /// "ViewLayer.Combined.R", "ViewLayer.Denoising Albedo.R", ...). Empty: the only
    /// layer that holds colour; a file with several is an error listing them.
    std::string input_layer;
    /// Explicit channel names, comma separated ("Albedo.R,Albedo.G,Albedo.B"), that
    /// override discovery; they refer to the aux image if given, else to colour.
    std::string color_channels, albedo_channels, normal_channels, depth_channels, luma_channels,
        variance_channels;
    /// A frame of a sequence: the previous frame's output as it was written (its result
    /// channels: the colour channels, or "<layer>.R/G/B" with Options::layer; its depth
    /// and, for a pbrt-v4 render, its camera matrices in the header, which the output
    /// keeps). It is warped to this frame and blended into the result, so that the
    /// residual error does not change from frame to frame (docs/design.md, "Temporal
    /// mode"). Uninitialised: the frame runs as a still (a sequence's first frame, or
    /// the frame after a cut).
    OIIO::ImageBuf previous;
    /// Motion to the previous frame: an image with the motion channels (else they are
    /// looked for in the colour image). `motion_channels` names them: 2 (x, y in pixels
    /// towards where the point was in the previous frame, y down) or 4 (Blender's
    /// Vector.X,Y,Z,W). Neither given: Blender's Vector pass if the frame has one, else
    /// the camera matrices pbrt-v4 writes and depth (static geometry).
    OIIO::ImageBuf motion;
    std::string motion_channels;
};

/// Told the network running ("srd", "mc", "single", "fast"), tiles done and tiles in all,
/// after each tile. Returning false cancels the run, as Open Image Denoise's progress
/// monitor does: the call then fails with the error "cancelled" and `dst` is left
/// as it was.
using Progress = std::function<bool(const char* network, int done, int total)>;

struct Options {
    /// "single" (default: the all-in-one network alone, from single_model, with no
    /// second denoiser and no merge; it beats the merge on the validation scenes and
    /// keeps the texture the albedo shows, see the README), "merged" (SRd colour +
    /// secondary denoiser luminance, the paper's pipeline), "srd", "mc" (secondary
    /// alone, colour only), "keep-luma" (SRd colour + the input's own luminance),
    /// "external-luma" (SRd colour + luminance of Aux::luma) or "fast" (the preview
    /// network alone, from fast_model: a quarter of srd's FLOPs, for interactive use).
    std::string mode = "single";
    /// SRd weights file; empty = the shipped models/srd.safetensors.
    std::string model;
    /// SRd weights for renders that carry a variance AOV, picked per frame when the
    /// variance channels are found (as Open Image Denoise picks weights by the
    /// features present); empty = the shipped models/srd_var.safetensors if there
    /// is one (only while `model` is empty too), "none" = always `model`.
    std::string variance_model;
    /// Secondary denoiser weights; empty = the shipped models/mc.safetensors.
    std::string mc_model;
    /// All-in-one network weights for mode "single"; empty = models/aio.safetensors
    /// (shipped).
    std::string single_model;
    /// Preview network weights for mode "fast"; empty = the shipped models/fast.safetensors.
    std::string fast_model;
    /// OCIO config for the YUV merge; empty = $OCIO, else specden's own.
    std::string ocio_config;
    /// Working colour space of the images, and the YUV space of the merge.
    std::string working_space = "lin_rec709";
    std::string yuv_space = "yxy_bt709";
    /// "auto" (bf16 where the CPU has it), "fp32" or "bf16".
    std::string precision = "auto";
    /// Exposure applied before the network; 0 = automatic.
    float exposure = 0.f;
    /// Cap on the network's working memory in MiB; it sets the tile size.
    int max_memory_mb = 1024;
    /// Force a square tile size in pixels; 0 = automatic.
    int tile = 0;
    /// Empty: the result replaces R, G, B. Otherwise it is added as the channels
    /// "<layer>.R", "<layer>.G", "<layer>.B" and the input's RGB is kept.
    std::string layer;
    /// Run the colour network over the three cyclic rotations of R, G, B and average
    /// the results turned back: an ensemble that estimates colour better (see the
    /// README's Results) at three times the colour network's cost (SRd in the merge:
    /// 1.7x the merge). A grey input (R = G = B) comes out exactly grey either way
    /// (the grey gate). -1 (default): on in every mode but "fast", whose point is
    /// speed; 0: off; 1: on.
    int symmetric = -1;
    /// Take the colour network's local mean colour and luminance back to the input's
    /// where the two differ by more than the input's noise (a weighted average of the
    /// input's own pixels is an unbiased estimate; see the README's Results). -1 (default)
    /// and 1: on in every mode ("fast" with wider gain bounds, at about 1.7x the preview's
    /// time); 0: off.
    int anchor = -1;
    /// Take colours outside the working space's gamut (a negative channel in the
    /// input's local mean: narrow-band light) inside it for the networks, and the
    /// output back out by the same amount; off, the networks brighten such light.
    bool gamut = true;
    /// Take light sources seen directly (a pixel and three of its neighbours hundreds
    /// of times mid-grey) from the input, smoothed within themselves, where the
    /// networks would dim or tint them.
    bool emitters = true;
    /// Use Aux::previous where it is given (a frame of a sequence); false: every frame
    /// runs as a still.
    bool temporal = true;
    /// How a frame with a history uses it: "network" (default: the temporal network,
    /// which reads the warped previous output beside the noisy frame, where one is loaded
    /// for the mode; else the blend) or "blend" (the training-free blend of the result
    /// with the warped previous output).
    std::string temporal_method = "network";
    /// Temporal network weights (features with "history") for mode "single"; empty = the
    /// shipped models/aio_temporal.safetensors where there is one and single_model is
    /// empty too.
    std::string temporal_model;
    /// A spectral image's emissive bands (the OpenEXR spectral layout, pbrt-v4's spectral
    /// film): "shared" (default: one set of weights for every band, from the denoised RGB
    /// and the AOVs), "per-band" (each band its own, from a whitened summary of the bands),
    /// or "off" (they pass through as they came, and disagree with the denoised RGB).
    std::string spectral = "shared";
    /// Hold the denoised bands, per pixel, to the denoised RGB through the CIE 1931
    /// observer (the renderer's own difference between the two is kept), so the two outputs
    /// tell one story.
    bool spectral_match = true;
    /// Progress and cancellation for every run (see Progress).
    Progress progress;
};

/// What a run did: precision, tiling, kernels, non-finite inputs. One paragraph.
struct Report {
    std::string summary;
    long long non_finite = 0;
    bool model_trained = false;
    /// AOVs ("albedo", "normal", "depth", "variance") the frame lacked that a
    /// richer model of a network that ran would have taken: a host's notice of the
    /// passes that would improve the result. Empty when the frame had them all.
    std::vector<std::string> missing_inputs;
    /// Seconds of each stage of the run, in order: "input" (channel discovery and
    /// packing), each network ("single", "srd", "mc", "fast"; of which "... build" was
    /// building it for this size), "merge", "temporal" (warping and blending the previous
    /// output, in a sequence), "output" (the result image).
    std::vector<std::pair<std::string, double>> stage_seconds;
};

}  // namespace specden
