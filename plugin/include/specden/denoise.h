// SPDX-License-Identifier: Apache-2.0
/// @file denoise.h
/// specden's library entry points, in the shape of OIIO's ImageBufAlgo:
///  - each function has a `dst`-first form returning bool, and a form returning a new
///    ImageBuf; the returning form wraps the other;
///  - errors never throw: they are recorded on `dst` (dst.has_error(), dst.geterror());
///  - `roi = {}` means the whole colour image; `nthreads = 0` means all cores;
///  - `dst` receives a copy of `color` over the ROI with R, G, B denoised, so the
///    input's other channels (AOVs) and metadata are kept; `dst` may be `color`
///    itself, and then a float image in memory is changed in place (no copy).
#pragma once

#include "specden/options.h"

#include <OpenImageIO/imagebuf.h>

#include <memory>
#include <string>
#include <vector>

namespace specden {

/// Denoises `color` (with `aux`) into `dst`. Returns false with the error on `dst`.
bool denoise(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Aux& aux = {},
             const Options& opt = {}, OIIO::ROI roi = {}, int nthreads = 0,
             Report* report = nullptr);
OIIO::ImageBuf denoise(const OIIO::ImageBuf& color, const Aux& aux = {}, const Options& opt = {},
                       OIIO::ROI roi = {}, int nthreads = 0, Report* report = nullptr);

/// An emissive band of a spectral image (the OpenEXR spectral layout of Fichet et al. 2021,
/// pbrt-v4's spectral film): its channel and its wavelength.
struct SpectralChannel {
    int channel = -1;
    double wavelength_nm = 0;
};
/// The S0 bands of `spec` by increasing wavelength; empty for an RGB image. denoise()
/// denoises them with the RGB (Options::spectral). Throws specden::Error (a
/// std::runtime_error) naming the channel for a malformed name or a repeated wavelength.
std::vector<SpectralChannel> spectral_channels(const OIIO::ImageSpec& spec);

/// Row-major 3 x N weights taking bands at `wavelengths_nm` (increasing) to linear RGB:
/// the CIE 1931 observer over each band's bucket, to the primaries of `spec`'s
/// chromaticities (Rec.709 without them, or without `spec`), at pbrt-v4's scale (its bands
/// hold radiance times the observer's y-bar integral). What denoise() holds the bands to,
/// calibrated there on each image; here for viewing bands and scoring them.
std::vector<double> spectral_rgb_weights(const std::vector<double>& wavelengths_nm,
                                         const OIIO::ImageSpec* spec = nullptr);

/// Path of a shipped model by name ("srd", "mc"): $SPECDEN_MODELS, then the install
/// location, then the source tree. Returns the first that exists, else the install path.
std::string shipped_model_path(const std::string& name);

/// Loads the models once and denoises many frames, for hosts that run per frame
/// and for sequences: the networks built for a frame size are kept for the next.
///
/// Threads: Denoisers are independent, so two on two threads run in parallel and
/// give the results they give one after the other. One Denoiser shared by several
/// threads is safe too: its runs are serialised (each waits for the one before),
/// with the same results as sequential calls.
class Denoiser {
public:
    explicit Denoiser(const Options& opt = {});
    ~Denoiser();
    Denoiser(Denoiser&&) noexcept;
    Denoiser& operator=(Denoiser&&) noexcept;

    /// False (with error()) if the model could not be loaded.
    bool ok() const;
    const std::string& error() const;
    /// The auxiliary inputs some loaded model reads besides colour, by name
    /// ("albedo", "normal", "depth"), so a host can ask for them up front. A frame
    /// without some of them runs the model trained for what it has.
    std::vector<std::string> inputs() const;
    /// Those of inputs() that every model of a network needs: a frame without them
    /// cannot run (none for the default mode, which has a colour-only model).
    std::vector<std::string> required_inputs() const;
    bool run(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Aux& aux = {},
             OIIO::ROI roi = {}, int nthreads = 0, Report* report = nullptr);
    /// As above, with `progress` in place of Options::progress for this run.
    bool run(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Aux& aux, OIIO::ROI roi,
             int nthreads, Report* report, const Progress& progress);

private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
};

}  // namespace specden
