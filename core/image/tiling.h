// SPDX-License-Identifier: Apache-2.0
// Splits an image into overlapping tiles whose stitched output equals untiled output.
#pragma once

#include "core/image/output_process.h"

#include <cstddef>
#include <functional>
#include <vector>

namespace specden::core {

struct Tile {
    int src_x = 0, src_y = 0;  ///< image coordinates of the tile's pixel (0, 0)
    PixelRect core;            ///< the output pixels this tile writes
};

struct TilePlan {
    int tile_width = 0, tile_height = 0;
    int overlap_px = 0;
    std::vector<Tile> tiles;
};

/// Pure. The image is padded to a multiple of `alignment_px` (the network's
/// pooling factor). Tiles are `tile_width` x `tile_height` (clamped to the padded
/// image), start on multiples of the alignment so every tile pools on the same grid
/// as the whole image, and are shifted inward at the image border rather than
/// clipped. Each output pixel is written by exactly one tile, at least `overlap_px`
/// from that tile's edges unless the edge is the padded image's edge, so with an
/// overlap of at least the receptive radius a tile sees all that the untiled network
/// would. Sizes and overlap must be multiples of the alignment.
TilePlan plan_tiles(int width, int height, int tile_width, int tile_height, int overlap_px,
                    int alignment_px);

/// The tile size that computes the fewest pixels in all (tiles x tile area, so
/// overlap counts) while `bytes_for(tile_width, tile_height)` fits `max_bytes`; the
/// whole padded image when it fits. Memory is predicted as proportional to the tile
/// area, then confirmed with `bytes_for`. Throws specden::Error when even the
/// smallest tile (2 * overlap + alignment) does not fit, with both sizes.
std::pair<int, int> choose_tile_size(int width, int height, int overlap_px, int alignment_px,
                                     size_t max_bytes,
                                     const std::function<size_t(int, int)>& bytes_for);

}  // namespace specden::core
