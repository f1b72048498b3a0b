// SPDX-License-Identifier: Apache-2.0
#include "core/engine/arena_planner.h"

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace specden::core {

int ArenaPlanner::add(size_t byte_size, int first_op, int last_op)
{
    if (first_op > last_op)
        throw std::logic_error("arena planner: block ends before it starts");
    m_blocks.push_back({byte_size, first_op, last_op});
    return int(m_blocks.size()) - 1;
}

size_t ArenaPlanner::plan()
{
    auto align = [&](size_t v) { return (v + m_alignment - 1) / m_alignment * m_alignment; };
    std::vector<int> order(m_blocks.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return m_blocks[a].byte_size > m_blocks[b].byte_size; });

    std::vector<int> placed;
    m_total = 0;
    for (int id : order) {
        Block& b = m_blocks[id];
        // Live neighbours sorted by offset; the gaps between them are candidates.
        std::vector<const Block*> live;
        for (int p : placed) {
            const Block& o = m_blocks[p];
            if (o.first_op <= b.last_op && b.first_op <= o.last_op)
                live.push_back(&o);
        }
        std::sort(live.begin(), live.end(),
                  [](const Block* a, const Block* c) { return a->byte_offset < c->byte_offset; });
        size_t best = std::numeric_limits<size_t>::max(), best_gap = best;
        size_t cursor = 0;
        for (const Block* o : live) {
            if (o->byte_offset >= cursor) {
                size_t gap = o->byte_offset - cursor;
                if (gap >= b.byte_size && gap < best_gap) {
                    best = cursor;
                    best_gap = gap;
                }
            }
            cursor = std::max(cursor, align(o->byte_offset + o->byte_size));
        }
        b.byte_offset = best != std::numeric_limits<size_t>::max() ? best : cursor;
        m_total = std::max(m_total, align(b.byte_offset + b.byte_size));
        placed.push_back(id);
    }
    return m_total;
}

}  // namespace specden::core
