// SPDX-License-Identifier: Apache-2.0
// Writes a tile of the caller's images into the network's input tensor.
#pragma once

#include "core/networks/features.h"
#include "core/image/image_view.h"
#include "core/engine/op.h"
#include "core/engine/transfer.h"

namespace specden::core {

/// The caller's images; views for features the network does not take stay empty.
struct InputImages {
    ImageView color;   ///< linear RGB radiance
    ImageView albedo;  ///< RGB
    ImageView normal;  ///< XYZ in [-1, 1]
    ImageView depth;   ///< 1 channel, scene units, 0 where nothing was hit
    /// Noise of the pixel mean, sqrt(per-sample variance / spp), 3 channels in the
    /// renderer's variance space; it goes through exposure and transfer as colour does.
    ImageView variance;
    /// A frame of a sequence: the previous output warped to this frame, linear RGB as
    /// colour (it goes through exposure and transfer as colour does), and the warp's
    /// trust, 1 channel in [0, 1]. Both or neither.
    ImageView history;
    ImageView history_trust;
};

/// Per-image constants shared by every tile.
struct InputScale {
    float exposure = 1.f;
    float depth_scale = 1.f;  ///< 1 / max depth, so depth reaches the network in [0, 1]
};

struct InputProcessDesc {
    TensorDesc dst;  ///< the tile's input tensor
    Features features;
    TransferKind transfer = TransferKind::PU;
};

/// Colour: exposure, then the transfer function. Albedo: clamped to [0, 1]. Normals:
/// [-1, 1] mapped to [0, 1]. Depth: scaled to [0, 1]. History: as colour; its trust
/// clamped to [0, 1]. NaN and Inf become 0 (they are
/// counted beforehand, once per image). Pixels outside the image, and padded
/// channels, are written as 0, which is what the untiled network sees there too.
class InputProcess : public Op {
public:
    explicit InputProcess(const InputProcessDesc& desc);

    TensorDesc dst_desc() const override { return m_desc.dst; }

    void set_images(const InputImages& images, const InputScale& scale);
    /// Image coordinates of the tensor's pixel (0, 0); may lie outside the image.
    void set_tile(int src_x, int src_y);

    void execute(Engine& engine) override;

private:
    InputProcessDesc m_desc;
    TransferFunction m_transfer;
    InputImages m_images;
    InputScale m_scale;
    int m_src_x = 0, m_src_y = 0;
};

}  // namespace specden::core
