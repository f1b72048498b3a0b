// SPDX-License-Identifier: Apache-2.0
// Writes the core of a tile from the network's output tensor into the caller's image.
#pragma once

#include "core/image/image_view.h"
#include "core/engine/op.h"
#include "core/engine/transfer.h"

namespace specden::core {

struct OutputProcessDesc {
    TensorDesc src;  ///< the network's output; its first 3 channels are RGB
    TransferKind transfer = TransferKind::PU;
};

/// Pixel region in image coordinates, half open.
struct PixelRect {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    int width() const { return x1 - x0; }
    int height() const { return y1 - y0; }
};

/// Inverse transfer function, then the inverse exposure, into RGB of `dst`.
class OutputProcess : public Op {
public:
    explicit OutputProcess(const OutputProcessDesc& desc);

    bool has_dst() const override { return false; }

    void set_image(const ImageView& dst, float exposure);
    /// `src_x, src_y`: image coordinates of the tensor's pixel (0, 0);
    /// `core`: the region of the image this tile is responsible for.
    void set_tile(int src_x, int src_y, const PixelRect& core);

    void execute(Engine& engine) override;

private:
    OutputProcessDesc m_desc;
    TransferFunction m_transfer;
    ImageView m_image;
    float m_inv_exposure = 1.f;
    int m_src_x = 0, m_src_y = 0;
    PixelRect m_core;
};

}  // namespace specden::core
