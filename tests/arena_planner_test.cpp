// SPDX-License-Identifier: Apache-2.0
#include "core/engine/arena_planner.h"

#include <doctest/doctest.h>

#include <random>

using specden::core::ArenaPlanner;

TEST_CASE("arena planner: random graphs never overlap live blocks and stay aligned")
{
    for (uint32_t seed = 1; seed <= 200; ++seed) {
        CAPTURE(seed);
        std::mt19937 rng(seed);
        const size_t alignment = size_t(64) << (seed % 3);
        ArenaPlanner planner(alignment);
        const int ops = 2 + int(rng() % 30), blocks = 1 + int(rng() % 40);
        struct B { size_t size; int first, last; };
        std::vector<B> bs;
        for (int i = 0; i < blocks; ++i) {
            int a = int(rng() % ops), b = int(rng() % ops);
            B blk{1 + rng() % 100000, std::min(a, b), std::max(a, b)};
            bs.push_back(blk);
            planner.add(blk.size, blk.first, blk.last);
        }
        const size_t total = planner.plan();
        size_t sum = 0, peak_live = 0;
        for (int op = 0; op < ops; ++op) {
            size_t live = 0;
            for (const B& b : bs)
                if (b.first <= op && op <= b.last) live += b.size;
            peak_live = std::max(peak_live, live);
        }
        for (int i = 0; i < blocks; ++i) {
            sum += bs[i].size;
            CHECK(planner.byte_offset(i) % alignment == 0);
            CHECK(planner.byte_offset(i) + bs[i].size <= total);
            for (int j = i + 1; j < blocks; ++j) {
                bool live_together = bs[i].first <= bs[j].last && bs[j].first <= bs[i].last;
                if (!live_together) continue;
                bool disjoint = planner.byte_offset(i) + bs[i].size <= planner.byte_offset(j) ||
                                planner.byte_offset(j) + bs[j].size <= planner.byte_offset(i);
                CHECK(disjoint);
            }
        }
        CHECK(total >= peak_live);
        CHECK(total <= sum + size_t(blocks) * alignment);
    }
}

TEST_CASE("arena planner: blocks with disjoint lifetimes share memory")
{
    ArenaPlanner planner(64);
    planner.add(1000, 0, 1);
    planner.add(1000, 2, 3);
    CHECK(planner.plan() == 1024);
}
