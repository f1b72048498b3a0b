// SPDX-License-Identifier: Apache-2.0
#include "core/image/tiling.h"

#include "core/util/error.h"
#include "core/engine/tensor_desc.h"

#include <algorithm>

namespace specden::core {

namespace {

struct Span {
    int src, out0, out1;
};

std::vector<Span> plan_axis(int extent, int& tile, int overlap, int align)
{
    const int padded = round_up(extent, align);
    if (tile >= padded) {
        tile = padded;
        return {{0, 0, extent}};
    }
    const int core = tile - 2 * overlap;
    SPECDEN_CHECK(core > 0);
    const int n = (padded - 2 * overlap + core - 1) / core;
    std::vector<Span> spans;
    for (int i = 0; i < n; ++i) {
        Span s;
        s.src = std::min(i * core, padded - tile);
        s.out0 = i == 0 ? 0 : i * core + overlap;
        s.out1 = i == n - 1 ? extent : std::min(extent, (i + 1) * core + overlap);
        if (s.out0 < s.out1)
            spans.push_back(s);
    }
    return spans;
}

}  // namespace

TilePlan plan_tiles(int width, int height, int tile_width, int tile_height, int overlap_px,
                    int alignment_px)
{
    SPECDEN_CHECK(width > 0 && height > 0 && alignment_px > 0);
    SPECDEN_CHECK(tile_width % alignment_px == 0 && tile_height % alignment_px == 0);
    SPECDEN_CHECK(overlap_px % alignment_px == 0);
    TilePlan plan;
    plan.overlap_px = overlap_px;
    const auto xs = plan_axis(width, tile_width, overlap_px, alignment_px);
    const auto ys = plan_axis(height, tile_height, overlap_px, alignment_px);
    plan.tile_width = tile_width;
    plan.tile_height = tile_height;
    for (const Span& y : ys)
        for (const Span& x : xs)
            plan.tiles.push_back({x.src, y.src, {x.out0, y.out0, x.out1, y.out1}});
    return plan;
}

std::pair<int, int> choose_tile_size(int width, int height, int overlap_px, int alignment_px,
                                     size_t max_bytes,
                                     const std::function<size_t(int, int)>& bytes_for)
{
    const int pw = round_up(width, alignment_px), ph = round_up(height, alignment_px);
    const size_t whole = bytes_for(pw, ph);
    if (whole <= max_bytes)
        return {pw, ph};
    const int min_tile = 2 * overlap_px + alignment_px;
    const auto tiles_along = [&](int extent, int tile) {
        return tile >= extent ? 1 : (extent - 2 * overlap_px + tile - 2 * overlap_px - 1) /
                                        (tile - 2 * overlap_px);
    };
    double bytes_per_px = double(whole) / (double(pw) * ph);
    for (int attempt = 0; attempt < 8; ++attempt) {
        int best_w = 0, best_h = 0;
        double best_cost = 0;
        for (int tw = std::min(min_tile, pw); tw <= pw; tw += alignment_px)
            for (int th = std::min(min_tile, ph); th <= ph; th += alignment_px) {
                if (bytes_per_px * tw * th > double(max_bytes))
                    break;
                const double cost = double(tiles_along(pw, tw)) * tiles_along(ph, th) * tw * th;
                if (best_w == 0 || cost < best_cost) {
                    best_cost = cost;
                    best_w = tw;
                    best_h = th;
                }
            }
        if (best_w == 0)
            break;
        const size_t bytes = bytes_for(best_w, best_h);
        if (bytes <= max_bytes)
            return {best_w, best_h};
        bytes_per_px = double(bytes) / (double(best_w) * best_h) * 1.05;  // prediction was low
    }
    const int sw = std::min(min_tile, pw), sh = std::min(min_tile, ph);
    SPECDEN_ERROR("memory limit of ", max_bytes >> 20, " MiB is too small: the smallest tile (", sw,
                  "x", sh, " px) needs ", (bytes_for(sw, sh) + (1 << 20) - 1) >> 20, " MiB");
}

}  // namespace specden::core
