// SPDX-License-Identifier: Apache-2.0
// Properties of the pure tile planner; tiled-vs-untiled output is in network_test.
#include "core/image/tiling.h"

#include <doctest/doctest.h>

#include <vector>

using namespace specden::core;

TEST_CASE("plan_tiles: every pixel written once, tiles aligned and inside the padded image")
{
    const int align = 16, overlap = 32;
    for (int width : {1, 17, 100, 255, 256, 257, 1000})
        for (int height : {1, 31, 160, 333})
            for (int tile : {80, 96, 144, 2048}) {
                CAPTURE(width);
                CAPTURE(height);
                CAPTURE(tile);
                TilePlan plan = plan_tiles(width, height, tile, tile, overlap, align);
                const int pw = (width + align - 1) / align * align;
                const int ph = (height + align - 1) / align * align;
                std::vector<int> writes(size_t(width) * height, 0);
                for (const Tile& t : plan.tiles) {
                    CHECK(t.src_x % align == 0);
                    CHECK(t.src_y % align == 0);
                    CHECK(t.src_x >= 0);
                    CHECK(t.src_x + plan.tile_width <= pw);
                    CHECK(t.src_y + plan.tile_height <= ph);
                    // A core pixel is at least `overlap` from an inner tile edge.
                    CHECK((t.src_x == 0 || t.core.x0 - t.src_x >= overlap));
                    CHECK((t.src_y == 0 || t.core.y0 - t.src_y >= overlap));
                    CHECK((t.src_x + plan.tile_width == pw ||
                           t.src_x + plan.tile_width - t.core.x1 >= overlap));
                    CHECK((t.src_y + plan.tile_height == ph ||
                           t.src_y + plan.tile_height - t.core.y1 >= overlap));
                    for (int y = t.core.y0; y < t.core.y1; ++y)
                        for (int x = t.core.x0; x < t.core.x1; ++x)
                            ++writes[size_t(y) * width + x];
                }
                bool once = true;
                for (int w : writes) once &= w == 1;
                CHECK(once);
            }
}

TEST_CASE("choose_tile_size: whole image when it fits, else the cheapest tiling that fits")
{
    auto bytes = [](int w, int h) { return size_t(w) * size_t(h) * 100; };
    CHECK(choose_tile_size(500, 300, 64, 16, size_t(512) * 304 * 100, bytes) ==
          std::pair<int, int>{512, 304});
    auto [tw, th] = choose_tile_size(3840, 2160, 128, 16, size_t(200) << 20, bytes);
    CHECK(bytes(tw, th) <= size_t(200) << 20);
    CHECK(tw > 2 * 128);
    CHECK(th > 2 * 128);
}
