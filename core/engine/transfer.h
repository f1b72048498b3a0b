// SPDX-License-Identifier: Apache-2.0
// Transfer functions that compress HDR colour into the range the network sees.
#pragma once

#include <string>

namespace specden::core {

/// PU is the perceptually uniform encoding (Aydin et al. 2008) in Open Image
/// Denoise's fit; Log is ln(1+x). Both are normalised so that the half-float maximum
/// 65504 maps to 1, and applied sign-symmetrically: spectral renders with
/// single-wavelength paths produce negative Rec.709 values, and mirroring keeps them
/// as signal the network can use instead of clamping them away.
enum class TransferKind { Linear, PU, Log };

const char* name_of(TransferKind t);
/// Parses "linear", "pu", "log"; throws specden::Error naming the value.
TransferKind parse_transfer(const std::string& text);

class TransferFunction {
public:
    explicit TransferFunction(TransferKind kind = TransferKind::PU);

    TransferKind kind() const { return m_kind; }
    /// Network space from finite linear radiance (already exposed).
    float forward(float linear) const;
    /// Linear radiance from network space; clamps to the domain [-1, 1] of forward()
    /// first, so that a network output outside it cannot produce Inf.
    float inverse(float encoded) const;

    /// The same on `n` contiguous values, in place. These are the definitions (the
    /// scalar forms call them): their loops vectorise, which matters because the
    /// input and output stages otherwise spend ~15% of a 720p frame in powf/logf.
    void forward_n(float* values, int n) const;
    void inverse_n(float* values, int n) const;

    /// d forward / d linear at `linear`: what a gradient taken in network space is
    /// multiplied by on its way back to linear radiance (0 beyond the clamp).
    float slope(float linear) const;

private:
    TransferKind m_kind;
    float m_norm;  // 1 / unnormalised forward(65504)
};

}  // namespace specden::core
